//! `vbspc batch`: every pass of every input, one pass in memory at a time (CRD files are read as
//! a stream of passes; a photon CSV is one pass). Each pass's outputs go into the output folder
//! under `NAME.PASS.*`, each written to a temporary file and renamed, the summary last: a pass
//! whose summary exists is complete and a rerun skips it, and a killed run leaves only complete
//! files. At the end `summary.csv` holds one row per pass.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::track::Extraction;
use crate::io::crd::{self, CrdPass};
use crate::io::output::{write_atomically, Trajectories};
use crate::io::table;
use crate::jobs::job::{crd_rows, write_crd_rows, CrdRow};
use crate::method::Method;
use crate::photons::Photons;
use crate::score::classify;

/// One pass in the summary.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PassRow {
    pub file: String,
    /// 1-based pass number within the file.
    pub pass: usize,
    pub station: String,
    pub target: String,
    pub start: String,
    pub photons: usize,
    /// Records the station flagged signal (2), where it flagged any.
    pub station_signal: Option<usize>,
    /// Photons we label signal, and in how many targets.
    pub found: usize,
    pub targets: usize,
    /// F1 of our labels against the station's flags (records flagged 1 or 2).
    pub agreement_f1: Option<f64>,
    /// Largest RMS residual of a fitted segment (m).
    pub fit_rms_m: Option<f64>,
    pub seconds: f64,
}

/// What `batch` did.
pub struct BatchReport {
    pub rows: Vec<PassRow>,
    /// Passes skipped because their outputs were complete.
    pub resumed: usize,
    pub warnings: usize,
}

/// Runs `method` over every pass of `inputs` into `out`.
pub fn batch(
    inputs: &[PathBuf],
    out: &Path,
    cfg: &Config,
    method: &Method,
    lenient: bool,
) -> Result<BatchReport> {
    let mut names = BTreeSet::new();
    for p in inputs {
        let name = file_name(p)?;
        if !names.insert(name.clone()) {
            return Err(Error::file(
                p,
                format!("two inputs are named '{name}'; their outputs would collide, so batch them into separate folders"),
            ));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let sizes: Vec<u64> = inputs
        .iter()
        .map(|p| {
            std::fs::metadata(p)
                .map(|m| m.len())
                .map_err(|e| Error::io(p, e))
        })
        .collect::<Result<_>>()?;
    let bar = ProgressBar::new(sizes.iter().sum());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes} eta {eta} {msg}")
            .expect("a valid template"),
    );
    let mut report = BatchReport {
        rows: Vec::new(),
        resumed: 0,
        warnings: 0,
    };
    let mut done_bytes = 0;
    for (input, size) in inputs.iter().zip(sizes) {
        let name = file_name(input)?;
        let mut k = 0;
        let mut each = |photons: Photons, pass: Option<&CrdPass>, read: u64| -> Result<()> {
            k += 1;
            bar.set_message(format!("{name} pass {k}"));
            let stem = out.join(format!("{name}.{k:03}"));
            let summary = with_suffix(&stem, "summary.json");
            if let Some(row) = complete(&summary) {
                report.resumed += 1;
                report.rows.push(row);
            } else {
                let row = run_pass(input, &name, k, &stem, &photons, pass, cfg, method)?;
                let json = serde_json::to_string_pretty(&row).map_err(std::io::Error::other);
                write_atomically(&summary, |w| w.write_all(json?.as_bytes()))?;
                report.rows.push(row);
            }
            bar.set_position(done_bytes + read);
            Ok(())
        };
        let warnings = if crd::is_crd_path(input) {
            crd::for_each_pass(input, lenient, |pass, read| {
                let photons = Photons {
                    t: pass.t.clone(),
                    range: pass.range.clone(),
                };
                each(photons, Some(&pass), read)
            })?
        } else {
            each(table::read_photons(input)?, None, size)?;
            0
        };
        report.warnings += warnings;
        done_bytes += size;
    }
    bar.finish_and_clear();
    write_atomically(&out.join("summary.csv"), |w| {
        w.write_all(summary_csv(&report.rows).as_bytes())
    })?;
    Ok(report)
}

/// A pass's summary, if a previous run completed it (and it still parses).
fn complete(summary: &Path) -> Option<PassRow> {
    let text = std::fs::read_to_string(summary).ok()?;
    serde_json::from_str(&text).ok()
}

#[allow(clippy::too_many_arguments)]
fn run_pass(
    input: &Path,
    name: &str,
    k: usize,
    stem: &Path,
    photons: &Photons,
    pass: Option<&CrdPass>,
    cfg: &Config,
    method: &Method,
) -> Result<PassRow> {
    let clock = Instant::now();
    let ex = method.run(photons, cfg)?;
    let labels = with_suffix(stem, "labels.csv");
    match pass {
        Some(p) => {
            let rows: Vec<CrdRow> = crd_rows(p, &ex.labels).collect();
            write_crd_rows(&labels, &rows)?;
        }
        None => table::write_labels(input, &labels, &ex.labels)?,
    }
    let traj = Trajectories::from_tracks(&ex.tracks, 1);
    traj.write(&with_suffix(stem, "traj.json"))?;
    let fit_rms_m = traj
        .targets
        .iter()
        .flat_map(|t| &t.segments)
        .map(|s| s.rms_m)
        .reduce(f64::max);
    let (station_signal, agreement_f1) = pass.map_or((None, None), |p| agreement(p, &ex));
    Ok(PassRow {
        file: name.to_string(),
        pass: k,
        station: pass.map_or("-".into(), |p| p.station.clone()),
        target: pass.map_or("-".into(), |p| p.target.clone()),
        start: pass.map_or("-".into(), |p| p.start.clone()),
        photons: photons.len(),
        station_signal,
        found: ex.labels.iter().filter(|&&l| l != 0).count(),
        targets: ex.tracks.len(),
        agreement_f1,
        fit_rms_m,
        seconds: clock.elapsed().as_secs_f64(),
    })
}

/// Station-signal count and the F1 of our labels against the flags, over the records the
/// station flagged (1 or 2); `None` where it flagged none.
fn agreement(pass: &CrdPass, ex: &Extraction) -> (Option<usize>, Option<f64>) {
    let (truth, ours): (Vec<u32>, Vec<u32>) = pass
        .flag
        .iter()
        .zip(&ex.labels)
        .filter(|(&f, _)| f != 0)
        .map(|(&f, &l)| (u32::from(f == 2), u32::from(l != 0)))
        .unzip();
    if truth.is_empty() {
        return (None, None);
    }
    let s = classify(&truth, &ours);
    (Some(s.signal), Some(if s.tp == 0 { 0.0 } else { s.f1 }))
}

fn file_name(p: &Path) -> Result<String> {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::file(p, "not a file name"))
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(suffix);
    PathBuf::from(s)
}

fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref().map_or(String::new(), |v| v.to_string())
}

/// `summary.csv`: one row per pass, in input and pass order.
pub fn summary_csv(rows: &[PassRow]) -> String {
    let mut s = String::from(
        "file,pass,station,target,start,photons,station_signal,found,targets,agreement_f1,fit_rms_m,seconds\n",
    );
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{:.3}\n",
            r.file,
            r.pass,
            r.station,
            r.target,
            r.start,
            r.photons,
            opt(&r.station_signal),
            r.found,
            r.targets,
            opt(&r.agreement_f1.map(|v| format!("{v:.4}"))),
            opt(&r.fit_rms_m.map(|v| format!("{v:.5}"))),
            r.seconds
        );
    }
    s
}

/// The summary for a terminal.
pub fn summary_table(rows: &[PassRow]) -> String {
    let w = rows.iter().map(|r| r.file.len()).max().unwrap_or(4).max(4);
    let mut s = format!(
        "{:<w$} {:>4} {:<8} {:<10} {:>8} {:>8} {:>8} {:>7} {:>9}\n",
        "file", "pass", "station", "target", "photons", "station", "found", "agree", "fit_mm"
    );
    for r in rows {
        s += &format!(
            "{:<w$} {:>4} {:<8} {:<10} {:>8} {:>8} {:>8} {:>7} {:>9}\n",
            r.file,
            r.pass,
            r.station,
            r.target,
            r.photons,
            opt(&r.station_signal),
            r.found,
            opt(&r.agreement_f1.map(|v| format!("{v:.3}"))),
            opt(&r.fit_rms_m.map(|v| format!("{:.1}", v * 1e3)))
        );
    }
    s
}
