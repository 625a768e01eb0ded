//! `vbspc batch`: every pass of every input, one pass in memory at a time (CRD files are read as
//! a stream of passes; a photon CSV is one pass). Each pass's outputs go into the output folder
//! under `NAME.PASS.*`, each written to a temporary file and renamed, the summary last: a pass
//! whose summary exists is complete and a rerun skips it, and a killed run leaves only complete
//! files. At the end `summary.csv` holds one row per pass.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::checksum::fnv1a;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::track::Extraction;
use crate::io::crd::{self, CrdPass};
use crate::io::normal_points;
use crate::io::output::{same_file, write_atomically, RunOutputs, Trajectories};
use crate::io::table;
use crate::jobs::job::{crd_rows, pass_id, write_crd_rows, CrdRow};
use crate::jobs::progress;
use crate::jobs::study::Shard;
use crate::method::Method;
use crate::photons::Photons;
use crate::products::normal_points::{form, NpSettings, PassFacts};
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
    /// The pass statistics of its main target (the most returns kept): the residuals about
    /// its pass trend (m), returns per pulse fired over its span (%); and the normal points
    /// formed, all targets together.
    pub rms_m: Option<f64>,
    pub skew: Option<f64>,
    pub kurtosis: Option<f64>,
    pub peak_minus_mean_m: Option<f64>,
    pub return_rate: Option<f64>,
    pub normal_points: usize,
    /// Wall time of the pass's extraction: kept apart from the summaries (`STEM.seconds`,
    /// `times.csv`), which are the same on every machine.
    #[serde(skip)]
    pub seconds: f64,
}

/// How `batch` runs beyond the method: reading, resuming, its share of the work.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// Count malformed CRD records as warnings.
    pub lenient: bool,
    /// Redo every pass of a folder made with other settings.
    pub force: bool,
    /// A folder for the re-flagged copy of each CRD file.
    pub crd_out: Option<PathBuf>,
    /// This run's share of the passes (`--shard i/N`).
    pub shard: Shard,
    /// Normal points: how they are formed, and whether each pass's are written.
    pub np: NpSettings,
    pub np_out: bool,
}

/// What `batch` did.
pub struct BatchReport {
    pub rows: Vec<PassRow>,
    /// Passes skipped because their outputs were complete.
    pub resumed: usize,
    pub warnings: usize,
}

/// Runs `method` over every pass of `inputs` into `out`.
/// The files to batch: each file as given, and under each folder (recursively, in path order)
/// every CRD full-rate file, told by its extension in any case (`frd`, `fr2`, `crd`, `v2c`;
/// normal-point files, `.npt`, left out).
pub fn files_of(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| Error::io(dir, e))?
            .map(|e| e.map(|e| e.path()).map_err(|e| Error::io(dir, e)))
            .collect::<Result<_>>()?;
        entries.sort();
        for p in entries {
            let name = p.file_name().map(|n| n.to_string_lossy().to_lowercase());
            let full_rate = name.is_some_and(|n| {
                !n.contains(".npt")
                    && [".frd", ".fr2", ".crd", ".v2c"]
                        .iter()
                        .any(|x| n.ends_with(x))
            });
            if p.is_dir() {
                walk(&p, out)?;
            } else if full_rate {
                out.push(p);
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let before = out.len();
            walk(p, &mut out)?;
            if out.len() == before {
                return Err(Error::file(
                    p,
                    "a folder with no CRD full-rate file (.frd, .fr2, .crd, .v2c) in it",
                ));
            }
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

pub fn batch(
    inputs: &[PathBuf],
    out: &Path,
    cfg: &Config,
    method: &Method,
    opts: &BatchOptions,
) -> Result<BatchReport> {
    let (lenient, force, crd_out) = (opts.lenient, opts.force, opts.crd_out.as_deref());
    if crd_out.is_some() && opts.shard.count > 1 {
        return Err(Error::usage(
            "--crd-out needs every pass of a file: run it on the merged folder's inputs unsharded",
        ));
    }
    let inputs = &files_of(inputs)?;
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
    // Where each CRD file's re-flagged copy goes: never over an input.
    let copies: Vec<Option<PathBuf>> = (inputs.iter())
        .map(|p| match crd_out {
            Some(dir) => file_name(p).map(|n| Some(dir.join(n))),
            None => Ok(None),
        })
        .collect::<Result<_>>()?;
    let refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let named: Vec<(&str, Option<&Path>)> =
        copies.iter().map(|c| ("--crd-out", c.as_deref())).collect();
    RunOutputs::check(&refs, &named)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    if let Some(dir) = crd_out {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let resume = settled(out, cfg, method, opts, force)?;
    let sizes: Vec<u64> = inputs
        .iter()
        .map(|p| {
            std::fs::metadata(p)
                .map(|m| m.len())
                .map_err(|e| Error::io(p, e))
        })
        .collect::<Result<_>>()?;
    let bar = progress::bar(
        sizes.iter().sum(),
        "{bar:40} {bytes}/{total_bytes} eta {eta} {msg}",
    );
    let mut report = BatchReport {
        rows: Vec::new(),
        resumed: 0,
        warnings: 0,
    };
    let mut done_bytes = 0;
    for ((input, size), copy) in inputs.iter().zip(sizes).zip(&copies) {
        let name = file_name(input)?;
        let mut k = 0;
        let mut each = |photons: Photons, pass: Option<&CrdPass>, read: u64| -> Result<()> {
            k += 1;
            bar.set_message(format!("{name} pass {k}"));
            if !owns(opts.shard, &name, k) {
                return Ok(());
            }
            let stem = pass_stem(out, &name, k);
            let summary = with_suffix(&stem, "summary.json");
            if let Some(row) = complete(&summary).filter(|_| resume) {
                report.resumed += 1;
                report.rows.push(row);
            } else {
                let row = run_pass(
                    input,
                    (&name, k, &stem),
                    &photons,
                    pass,
                    (cfg, method),
                    opts,
                )?;
                let json = serde_json::to_string_pretty(&row).map_err(std::io::Error::other);
                write_atomically(&with_suffix(&stem, "seconds"), |w| {
                    writeln!(w, "{:.3}", row.seconds)
                })?;
                write_atomically(&summary, |w| w.write_all(json?.as_bytes()))?;
                report.rows.push(row);
            }
            bar.set_position(done_bytes + read);
            Ok(())
        };
        let warnings = if crd::is_crd_input(input) {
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
        if let Some(copy) = copy.as_deref().filter(|_| crd::is_crd_input(input)) {
            reflag(input, copy, out, &name, k, lenient)?;
        }
        report.warnings += warnings;
        done_bytes += size;
    }
    bar.finish_and_clear();
    summarise(out)?;
    Ok(report)
}

/// Whether pass `k` of the file `name` is this shard's: by a hash of both, so that a file's
/// passes spread over the shards and adding files moves no pass of the others.
fn owns(shard: Shard, name: &str, k: usize) -> bool {
    fnv1a(format!("{name}\u{0}{k}").as_bytes()) % shard.count as u64 == shard.index as u64
}

/// `summary.csv` of every pass in the folder, this run's and earlier runs' of other files
/// alike, and `times.csv` of their wall times; the passes' count.
fn summarise(out: &Path) -> Result<usize> {
    let all = every_pass(out)?;
    write_atomically(&out.join("summary.csv"), |w| {
        w.write_all(summary_csv(&all).as_bytes())
    })?;
    write_atomically(&out.join("times.csv"), |w| {
        writeln!(w, "file,pass,seconds")?;
        for r in &all {
            let stem = pass_stem(out, &r.file, r.pass);
            let t = std::fs::read_to_string(with_suffix(&stem, "seconds")).unwrap_or_default();
            writeln!(w, "{},{},{}", r.file, r.pass, t.trim())?;
        }
        Ok(())
    })?;
    Ok(all.len())
}

/// Joins the folders of a sharded batch (`--shard i/N`, one folder each) into what one
/// unsharded run writes: every pass's files, the settings (which must agree) and the summary.
/// Returns the passes merged.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    let first = dirs
        .first()
        .ok_or_else(|| Error::usage("merge needs a shard folder"))?;
    let settings_of = |d: &Path| {
        let p = d.join("settings.json");
        std::fs::read(&p).map_err(|e| Error::io(&p, e))
    };
    let settings = settings_of(first)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    for d in dirs {
        if settings_of(d)? != settings {
            return Err(Error::file(
                &d.join("settings.json"),
                "made with other settings than the first folder's; merge only the shards of one batch",
            ));
        }
        if same_file(d, out) {
            continue;
        }
        for e in std::fs::read_dir(d).map_err(|e| Error::io(d, e))? {
            let path = e.map_err(|e| Error::io(d, e))?.path();
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            let per_pass = name
                .as_deref()
                .is_some_and(|n| PER_PASS.iter().any(|x| n.ends_with(x)));
            if per_pass {
                let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
                write_atomically(&out.join(path.file_name().expect("a name")), |w| {
                    w.write_all(&bytes)
                })?;
            }
        }
    }
    write_atomically(&out.join("settings.json"), |w| w.write_all(&settings))?;
    summarise(out)
}

/// The suffixes of a pass's own files in a batch folder.
const PER_PASS: [&str; 7] = [
    ".labels.csv",
    ".traj.json",
    ".npt",
    ".np.csv",
    ".residuals.png",
    ".summary.json",
    ".seconds",
];

/// The settings a folder's results were made with (`settings.json`): the tool's version, the
/// method and the detector's configuration. A folder made with others is an error, so that a
/// rerun never passes off earlier results as its own; `force` redoes every pass instead. True
/// where the passes already done may be kept.
fn settled(
    out: &Path,
    cfg: &Config,
    method: &Method,
    opts: &BatchOptions,
    force: bool,
) -> Result<bool> {
    let path = out.join("settings.json");
    let now = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "method": method.settings(),
        "config": format!("{cfg:?}"),
        "normal_points": format!("{:?}, written: {}", opts.np, opts.np_out),
    });
    let before: Option<serde_json::Value> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let any_done = !every_pass(out)?.is_empty();
    let same = before.as_ref() == Some(&now);
    if !same && any_done && !force {
        let was = before.map_or("unrecorded settings".to_string(), |b| b.to_string());
        return Err(Error::file(
            out,
            format!(
                "holds results made with other settings ({was}; this run: {now}); write to another --out, or --force to redo every pass"
            ),
        )
        .as_usage());
    }
    let text = serde_json::to_string_pretty(&now).map_err(std::io::Error::other);
    write_atomically(&path, |w| w.write_all(text?.as_bytes()))?;
    Ok(same)
}

/// Every pass summary in the folder, in file and pass order.
fn every_pass(out: &Path) -> Result<Vec<PassRow>> {
    let mut rows: Vec<PassRow> = std::fs::read_dir(out)
        .map_err(|e| Error::io(out, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".summary.json"))
        .filter_map(|p| complete(&p))
        .collect();
    rows.sort_by(|a, b| a.file.cmp(&b.file).then(a.pass.cmp(&b.pass)));
    Ok(rows)
}

/// A copy of the CRD file `input` with each range record's filter flag set from the labels of its
/// `passes` passes in `out` (`NAME.001.labels.csv`, ...: this run's or an earlier one's).
fn reflag(
    input: &Path,
    copy: &Path,
    out: &Path,
    name: &str,
    passes: usize,
    lenient: bool,
) -> Result<()> {
    let mut flags = Vec::new();
    for k in 1..=passes {
        let labels = with_suffix(&pass_stem(out, name, k), "labels.csv");
        let targets = table::read_targets(&labels, "target")?;
        flags.extend(targets.iter().map(|&t| if t != 0 { 2u8 } else { 1 }));
    }
    let bytes = std::fs::read(input).map_err(|e| Error::io(input, e))?;
    let text =
        crd::rewrite_flags_as_read(input, &String::from_utf8_lossy(&bytes), &flags, lenient)?;
    write_atomically(copy, |w| w.write_all(text.as_bytes()))
}

/// A pass's summary, if a previous run completed it (and it still parses).
fn complete(summary: &Path) -> Option<PassRow> {
    let text = std::fs::read_to_string(summary).ok()?;
    serde_json::from_str(&text).ok()
}

fn run_pass(
    input: &Path,
    (name, k, stem): (&str, usize, &Path),
    photons: &Photons,
    pass: Option<&CrdPass>,
    (cfg, method): (&Config, &Method),
    opts: &BatchOptions,
) -> Result<PassRow> {
    let clock = Instant::now();
    let ex = method.run(photons, cfg)?;
    let labels = with_suffix(stem, "labels.csv");
    let id = pass.map(|p| pass_id(p, k));
    match (pass, &id) {
        (Some(p), Some(id)) => {
            let rows: Vec<CrdRow> = crd_rows(p, k, &ex.labels).collect();
            write_crd_rows(&labels, &rows, std::slice::from_ref(id))?;
        }
        _ => table::write_labels(input, &labels, &ex.labels)?,
    }
    let mut traj = Trajectories::from_tracks(&ex.tracks, 1);
    for t in &mut traj.targets {
        t.pass = id.clone();
    }
    traj.write(&with_suffix(stem, "traj.json"))?;
    let facts = pass.map_or(PassFacts::default(), |p| p.setup.facts());
    let products = form((&photons.t, &photons.range, &ex.labels), facts, &opts.np);
    if opts.np_out {
        match pass {
            Some(p) => {
                let path = with_suffix(stem, "npt");
                write_atomically(&path, |w| {
                    normal_points::write_crd(w, &path, p.setup.version, &[(p, &products)])
                        .map_err(std::io::Error::other)
                })?;
            }
            None => {
                let path = with_suffix(stem, "np.csv");
                write_atomically(&path, |w| {
                    normal_points::write_csv(w, &path, &products).map_err(std::io::Error::other)
                })?;
            }
        }
    }
    let title = match &id {
        Some(id) => format!(
            "pass {k}, {} {} {}: residuals",
            id.station, id.object, id.start
        ),
        None => format!("{name}: residuals"),
    };
    let axes = crate::plot::Axes {
        title: &title,
        x: "t (s of the pass's first day)",
        y: "range minus the pass trend (m)",
    };
    let labelled = (&photons.t[..], &photons.range[..], &ex.labels[..]);
    let figure = crate::plot::residuals(&axes, labelled, &products)?;
    crate::plot::write_as(&with_suffix(stem, "residuals.png"), &figure)?;
    let main = products
        .iter()
        .max_by_key(|p| p.stats.kept)
        .map(|p| &p.stats);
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
        rms_m: main.map(|s| s.spread.rms),
        skew: main.map(|s| s.spread.skew),
        kurtosis: main.map(|s| s.spread.kurtosis),
        peak_minus_mean_m: main.map(|s| s.spread.peak_minus_mean),
        return_rate: main.map(|s| s.return_rate),
        normal_points: products.iter().map(|p| p.stats.normal_points).sum(),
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

/// Where pass `k` of the file `name` keeps its files in `out`: `OUT/NAME.00K`, then a suffix.
fn pass_stem(out: &Path, name: &str, k: usize) -> PathBuf {
    out.join(format!("{name}.{k:03}"))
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
        "file,pass,station,target,start,photons,station_signal,found,targets,agreement_f1,rms_m,skew,kurtosis,peak_minus_mean_m,return_rate,normal_points\n",
    );
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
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
            opt(&r.rms_m.map(|v| format!("{v:.5}"))),
            opt(&r.skew.map(|v| format!("{v:.3}"))),
            opt(&r.kurtosis.map(|v| format!("{v:.3}"))),
            opt(&r.peak_minus_mean_m.map(|v| format!("{v:.5}"))),
            opt(&r.return_rate.map(|v| format!("{v:.3}"))),
            r.normal_points,
        );
    }
    s
}

/// The summary for a terminal.
pub fn summary_table(rows: &[PassRow]) -> String {
    let w = rows.iter().map(|r| r.file.len()).max().unwrap_or(4).max(4);
    let mut s = format!(
        "{:<w$} {:>4} {:<8} {:<10} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} {:>4}\n",
        "file",
        "pass",
        "station",
        "target",
        "photons",
        "station",
        "found",
        "agree",
        "rms_mm",
        "skew",
        "kurt",
        "pmm_mm",
        "rate%",
        "np"
    );
    for r in rows {
        s += &format!(
            "{:<w$} {:>4} {:<8} {:<10} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} {:>4}\n",
            r.file,
            r.pass,
            r.station,
            r.target,
            r.photons,
            opt(&r.station_signal),
            r.found,
            opt(&r.agreement_f1.map(|v| format!("{v:.3}"))),
            opt(&r.rms_m.map(|v| format!("{:.1}", v * 1e3))),
            opt(&r.skew.map(|v| format!("{v:.2}"))),
            opt(&r.kurtosis.map(|v| format!("{v:.2}"))),
            opt(&r.peak_minus_mean_m.map(|v| format!("{:.1}", v * 1e3))),
            opt(&r.return_rate.map(|v| format!("{v:.1}"))),
            r.normal_points
        );
    }
    s
}
