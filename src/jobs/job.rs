//! Whole-file jobs behind the CLI: read a photon CSV or a CRD file, extract each pass, write the
//! labels, trajectories and (for CRD) the re-flagged file.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::io::crd;
use crate::io::normal_points;
use crate::io::output::{
    is_csv_name, is_std, write_atomically, write_output, PassId, RunOutputs, Target, Trajectories,
};
use crate::jobs::blocks;
use crate::jobs::report::{Format, Outputs, PassReport, Reading, Report};
use crate::method::Method;
use crate::photons::Photons;
use crate::products::normal_points::form;

/// Extracts every pass of `input` (`-`: a photon table on standard input) and writes `out`.
/// Target ids run on across passes. An output that would overwrite the input or another output
/// is an error before any work; after any other error no output of the run is left.
pub fn extract_file(
    input: &Path,
    out: &Outputs,
    cfg: &Config,
    method: &Method,
    reading: Reading,
) -> Result<Report> {
    // In place, the input takes its new flags only once its original is kept.
    let crd_out = out.crd_out.as_deref().filter(|_| out.backup.is_none());
    let written = RunOutputs::check(
        &[input],
        &[
            ("--output", Some(&out.labels)),
            ("--trajectories", out.trajectories.as_deref()),
            ("--crd-out", crd_out),
            ("--in-place's backup", out.backup.as_deref()),
            ("--np-out", out.normal_points.as_deref()),
        ],
    )?;
    if let Some(b) = out.backup.as_deref().filter(|b| b.exists()) {
        return Err(Error::file(
            b,
            "the backup of an --in-place run exists already; move it away first",
        )
        .as_usage());
    }
    written.undo_on_error(if is_std(input) {
        // Standard input is told by its first bytes, which the CSV reader then reads again.
        let mut stdin = BufReader::with_capacity(1 << 16, std::io::stdin().lock());
        let head = stdin.fill_buf().map_err(|e| Error::io(input, e))?;
        let format = reading.format.unwrap_or(if crd::starts_as_crd(head) {
            Format::Crd
        } else {
            Format::Csv
        });
        match format {
            Format::Crd => {
                let mut bytes = Vec::new();
                stdin
                    .read_to_end(&mut bytes)
                    .map_err(|e| Error::io(input, e))?;
                let text = String::from_utf8_lossy(&bytes).into_owned();
                extract_crd(input, &text, out, cfg, method, reading.lenient)
            }
            Format::Csv => {
                blocks::extract_csv(input, Box::new(stdin), out, cfg, method, reading.block)
            }
        }
    } else {
        let crd = match reading.format {
            Some(f) => f == Format::Crd,
            None => crd::is_crd_input(input),
        };
        if crd {
            let bytes = std::fs::read(input).map_err(|e| Error::io(input, e))?;
            // Stray non-UTF-8 bytes (station comments) must not make the whole file unreadable.
            let text = String::from_utf8_lossy(&bytes).into_owned();
            extract_crd(input, &text, out, cfg, method, reading.lenient)
        } else {
            let file = crate::io::table::open(input)?;
            blocks::extract_csv(input, Box::new(file), out, cfg, method, reading.block)
        }
    })
}

/// A CRD LABELS.csv row: epoch, range, station flag, our label, line, pass index.
pub type CrdRow = (f64, f64, u8, u32, u32, usize);

/// The identity of pass `index` (1-based) of a CRD file.
pub fn pass_id(pass: &crd::CrdPass, index: usize) -> PassId {
    PassId {
        index,
        station: pass.station.clone(),
        object: pass.target.clone(),
        start: pass.start.clone(),
    }
}

/// The rows of a CRD pass (the `index`-th of its file) with its labels.
pub fn crd_rows<'a>(
    pass: &'a crd::CrdPass,
    index: usize,
    labels: &'a [u32],
) -> impl Iterator<Item = CrdRow> + 'a {
    (0..pass.t.len()).map(move |i| {
        (
            pass.t[i],
            pass.range[i],
            pass.flag[i],
            labels[i],
            pass.line[i],
            index,
        )
    })
}

/// LABELS.csv for CRD input, one row per range record:
/// `t,range,station_flag,line,target,pass,station,object,start`, the last four the pass's
/// identity (of `passes`, by index), so that passes of different days never share a time
/// axis. `-` writes standard output.
pub fn write_crd_rows(path: &Path, rows: &[CrdRow], passes: &[PassId]) -> Result<()> {
    write_output(path, |w| {
        let io = |e| Error::io(path, e);
        writeln!(
            w,
            "t,range,station_flag,line,target,pass,station,object,start"
        )
        .map_err(io)?;
        for (t, r, f, l, line, k) in rows {
            let Some(id) = passes.iter().find(|p| p.index == *k) else {
                return Err(Error::file(path, format!("no identity for pass {k}")));
            };
            let (station, object, start) = (&id.station, &id.object, &id.start);
            writeln!(
                w,
                "{t:.9},{r:.6},{f},{line},{l},{k},{station},{object},{start}"
            )
            .map_err(io)?;
        }
        Ok(())
    })
}

/// Every pass of a CRD file's `text` (`input` names it in messages).
fn extract_crd(
    input: &Path,
    text: &str,
    out: &Outputs,
    cfg: &Config,
    method: &Method,
    lenient: bool,
) -> Result<Report> {
    let (file, warnings) = crd::parse(input, text, lenient)?;
    let mut passes = Vec::new();
    let mut trajectories = Trajectories {
        targets: Vec::new(),
    };
    let (mut rows, mut next_id) = (Vec::new(), 1u32);
    let ids: Vec<PassId> = (file.passes.iter().enumerate())
        .map(|(k, p)| pass_id(p, k + 1))
        .collect();
    for (pass, id) in file.passes.iter().zip(&ids) {
        let photons = Photons {
            t: pass.t.clone(),
            range: pass.range.clone(),
        };
        let mut ex = method.run(&photons, cfg)?;
        for l in ex.labels.iter_mut().filter(|l| **l != 0) {
            *l += next_id - 1;
        }
        trajectories.targets.extend(
            (Trajectories::from_tracks(&ex.tracks, next_id)
                .targets
                .into_iter())
            .map(|t| Target {
                pass: Some(id.clone()),
                ..t
            }),
        );
        next_id += ex.tracks.len() as u32;
        rows.extend(crd_rows(pass, id.index, &ex.labels));
        let products = match out.normal_points {
            Some(_) => form(
                (&pass.t, &pass.range, &ex.labels),
                pass.setup.facts(),
                &out.np,
            ),
            None => Vec::new(),
        };
        passes.push(PassReport {
            name: format!("{} {} {}", pass.station, pass.target, pass.start),
            photons: pass.t.len(),
            signal: ex.labels.iter().filter(|&&l| l != 0).count(),
            ex,
            products,
        });
    }
    write_crd_rows(&out.labels, &rows, &ids)?;
    if let Some(p) = &out.normal_points {
        write_output(p, |w| {
            if is_csv_name(p) {
                let all: Vec<_> = passes.iter().flat_map(|r| r.products.clone()).collect();
                normal_points::write_csv(w, p, &all)
            } else {
                let each: Vec<_> = (file.passes.iter())
                    .zip(&passes)
                    .map(|(pass, r)| (pass, r.products.as_slice()))
                    .collect();
                normal_points::write_crd(w, p, file.version, &each)
            }
        })?;
    }
    if let Some(p) = &out.trajectories {
        trajectories.write(p)?;
    }
    if let Some(p) = &out.crd_out {
        let flags: Vec<u8> = rows
            .iter()
            .map(|row| if row.3 != 0 { 2 } else { 1 })
            .collect();
        let text = crd::rewrite_flags_as_read(input, text, &flags, lenient)?;
        if let Some(b) = &out.backup {
            let original = std::fs::read(input).map_err(|e| Error::io(input, e))?;
            write_atomically(b, |w| w.write_all(&original))?;
        }
        write_output(p, |w| {
            w.write_all(text.as_bytes()).map_err(|e| Error::io(p, e))
        })?;
    }
    Ok(Report { passes, warnings })
}
