//! Whole-file jobs behind the CLI: read a photon CSV or a CRD file, extract each pass, write the
//! labels, trajectories and (for CRD) the re-flagged file.

use std::path::Path;

use crate::config::Config;
use crate::error::Result;
use crate::io::crd;
use crate::io::output::{write_atomically, Trajectories};
use crate::jobs::blocks;
use crate::jobs::report::{Outputs, PassReport, Reading, Report};
use crate::method::Method;
use crate::photons::Photons;

/// Extracts every pass of `input` (`-`: a photon table on standard input) and writes `out`.
/// Target ids run on across passes.
pub fn extract_file(
    input: &Path,
    out: &Outputs,
    cfg: &Config,
    method: &Method,
    reading: Reading,
) -> Result<Report> {
    if crd::is_crd_path(input) {
        extract_crd(input, out, cfg, method, reading.lenient)
    } else {
        blocks::extract_csv(input, out, cfg, method, reading.block)
    }
}

/// A CRD LABELS.csv row: epoch, range, station flag, our label, line.
pub type CrdRow = (f64, f64, u8, u32, u32);

/// The rows of a CRD pass with its labels.
pub fn crd_rows<'a>(
    pass: &'a crd::CrdPass,
    labels: &'a [u32],
) -> impl Iterator<Item = CrdRow> + 'a {
    (0..pass.t.len()).map(move |i| {
        (
            pass.t[i],
            pass.range[i],
            pass.flag[i],
            labels[i],
            pass.line[i],
        )
    })
}

/// LABELS.csv for CRD input: `t,range,station_flag,line,target`, one row per range record.
pub fn write_crd_rows(path: &Path, rows: &[CrdRow]) -> Result<()> {
    write_atomically(path, |w| {
        writeln!(w, "t,range,station_flag,line,target")?;
        for (t, r, f, l, line) in rows {
            writeln!(w, "{t:.9},{r:.6},{f},{line},{l}")?;
        }
        Ok(())
    })
}

fn extract_crd(
    input: &Path,
    out: &Outputs,
    cfg: &Config,
    method: &Method,
    lenient: bool,
) -> Result<Report> {
    let (file, warnings) = crd::read(input, lenient)?;
    let mut passes = Vec::new();
    let mut trajectories = Trajectories {
        targets: Vec::new(),
    };
    let (mut rows, mut next_id) = (Vec::new(), 1u32);
    for pass in &file.passes {
        let photons = Photons {
            t: pass.t.clone(),
            range: pass.range.clone(),
        };
        let mut ex = method.run(&photons, cfg)?;
        for l in ex.labels.iter_mut().filter(|l| **l != 0) {
            *l += next_id - 1;
        }
        trajectories
            .targets
            .extend(Trajectories::from_tracks(&ex.tracks, next_id).targets);
        next_id += ex.tracks.len() as u32;
        rows.extend(crd_rows(pass, &ex.labels));
        passes.push(PassReport {
            name: format!("{} {} {}", pass.station, pass.target, pass.start),
            photons: pass.t.len(),
            signal: ex.labels.iter().filter(|&&l| l != 0).count(),
            ex,
        });
    }
    write_crd_rows(&out.labels, &rows)?;
    if let Some(p) = &out.trajectories {
        trajectories.write(p)?;
    }
    if let Some(p) = &out.crd_out {
        let text = std::fs::read_to_string(input).map_err(|e| crate::error::Error::io(input, e))?;
        let flags: Vec<u8> = rows
            .iter()
            .map(|row| if row.3 != 0 { 2 } else { 1 })
            .collect();
        let text = crd::rewrite_flags(input, &text, &flags)?;
        write_atomically(p, |w| w.write_all(text.as_bytes()))?;
    }
    Ok(Report { passes, warnings })
}
