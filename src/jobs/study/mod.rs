//! `vbspc study`: Monte Carlo sweeps. A spec names a scene, the runs per point and one or more
//! swept parameters (any scenario field, or the search window `window`, `false_alarm`,
//! `max_degree`); every point of their product is simulated `runs` times with per-run seeds
//! derived from (study seed, point, run) and extracted with VBSPC on the CPU.
//!
//! Work is cut into parts, one per (point, shard): `DIR/parts/pPPPP-sIofN.csv`, each written
//! atomically when its runs are done, so an interrupted study leaves complete parts and a rerun
//! skips them. `runs.csv` (one row per run) and `summary.csv` (one row per point: mean and
//! standard deviation) are assembled from whatever parts the folder holds, in (point, run)
//! order, from the parts' text: shards run anywhere (`--shard i/N`, a Slurm job array) and
//! `vbspc merge` gives exactly the bytes one unsharded run writes. Wall times, which differ from
//! machine to machine, go to `times.csv` only.

mod figure;
mod spec;

pub use spec::{PaperMark, Shard, Spec, Sweep, BUILTIN};

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::search::extract;
use crate::io::output::write_atomically;
use crate::jobs::shared::Shared;
use crate::plot;
use crate::score::{classify, oracle_f1};
use crate::sim::scenario::Scenario;
use crate::sim::simulate;
use crate::vote::cpu::CpuVote;
use crate::vote::spec::VoteBackend;
use figure::{figure, PointStats, METRICS};

/// Runs of a point that share one GPU dispatch: bounded so that their joined input stays well
/// inside a device's storage-buffer limit (128 MiB on lavapipe) for passes of 10^5 photons.
const SHARED: usize = 16;

/// One run: simulate, extract, score; its runs.csv and times.csv rows.
fn one_run(
    spec: &Spec,
    p: usize,
    r: usize,
    sc: &Scenario,
    cfg: &Config,
    backend: &dyn VoteBackend,
) -> Result<(String, String)> {
    let seed = spec.run_seed(p, r);
    let sim = simulate(&Scenario { seed, ..sc.clone() });
    let clock = Instant::now();
    let ex = extract(&sim.photons, cfg, backend)?;
    let ms = clock.elapsed().as_secs_f64() * 1e3;
    let s = classify(&sim.truth, &ex.labels);
    let oracle = oracle_f1(
        &sim.photons,
        &sim.truth,
        &sc.targets,
        sc.reference_epoch(),
        sc.jitter,
    );
    let m = |v: f64| if v.is_nan() { 0.0 } else { v };
    Ok((
        format!(
            "{p},{},{r},{seed},{},{:.6},{:.6},{:.6},{:.6},{oracle:.6},{},{}",
            spec.label(p),
            sim.photons.len(),
            m(s.recall),
            m(s.precision),
            m(s.accuracy),
            m(s.f1),
            ex.window.map_or(String::new(), |w| format!("{w:.6}")),
            ex.pairs,
        ),
        format!("{p},{r},{ms:.3}"),
    ))
}

/// Runs this shard's runs of `spec` into `out`, skipping complete parts, then assembles. With a
/// `gpu` backend the runs of a point share its dispatches (`shared`); else the CPU runs them
/// in parallel. The votes are identical either way, so are the files.
pub fn run(
    spec: &Spec,
    text: &str,
    out: &Path,
    shard: Shard,
    progress: bool,
    gpu: Option<&dyn VoteBackend>,
) -> Result<usize> {
    let parts = out.join("parts");
    let spec_path = out.join("spec.toml");
    if std::fs::read_to_string(&spec_path).is_ok_and(|t| t != text) {
        return Err(Error::file(
            &spec_path,
            "this folder holds another study; give a new --out",
        ));
    }
    std::fs::create_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
    write_atomically(&spec_path, |w| w.write_all(text.as_bytes()))?;
    let todo: Vec<usize> = (0..spec.points())
        .filter(|&p| !part_path(&parts, p, shard).exists())
        .collect();
    let total: u64 = todo
        .iter()
        .map(|&p| (0..spec.runs).filter(|&r| shard.owns(spec, p, r)).count() as u64)
        .sum();
    let bar = if progress {
        indicatif::ProgressBar::new(total)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, eta {eta}")
            .expect("a valid template"),
    );
    for &p in &todo {
        let (sc, cfg) = spec.point(p).map_err(Error::new)?;
        let runs: Vec<usize> = (0..spec.runs).filter(|&r| shard.owns(spec, p, r)).collect();
        let one = |r: usize, backend: &dyn VoteBackend| {
            let row = one_run(spec, p, r, &sc, &cfg, backend);
            bar.inc(1);
            row
        };
        let rows: Vec<Result<(String, String)>> = match gpu {
            // The CPU runs them in parallel; a GPU takes up to SHARED runs in each dispatch.
            None => runs.par_iter().map(|&r| one(r, &CpuVote)).collect(),
            Some(gpu) => runs
                .chunks(SHARED)
                .flat_map(|chunk| {
                    let shared = Shared::new(gpu, chunk.len());
                    std::thread::scope(|scope| {
                        let handles: Vec<_> = chunk
                            .iter()
                            .map(|&r| {
                                let (shared, one) = (&shared, &one);
                                scope.spawn(move || {
                                    let _member = shared.member();
                                    one(r, shared)
                                })
                            })
                            .collect();
                        handles
                            .into_iter()
                            .map(|h| h.join().expect("a study run panicked"))
                            .collect::<Vec<_>>()
                    })
                })
                .collect(),
        };
        let rows: Vec<(String, String)> = rows.into_iter().collect::<Result<_>>()?;
        let body: String = rows.iter().map(|(a, b)| format!("{a}|{b}\n")).collect();
        write_atomically(&part_path(&parts, p, shard), |w| {
            w.write_all(body.as_bytes())
        })?;
    }
    bar.finish_and_clear();
    assemble(spec, out)?;
    Ok(todo.len())
}

fn part_path(parts: &Path, p: usize, shard: Shard) -> PathBuf {
    parts.join(format!("p{p:04}-s{}of{}.csv", shard.index, shard.count))
}

/// `runs.csv`, `summary.csv` and `times.csv` from every part in `out/parts`.
pub fn assemble(spec: &Spec, out: &Path) -> Result<()> {
    let parts = out.join("parts");
    let mut lines: Vec<(usize, usize, String, String)> = Vec::new();
    let entries = std::fs::read_dir(&parts).map_err(|e| Error::io(&parts, e))?;
    for e in entries {
        let path = e.map_err(|e| Error::io(&parts, e))?.path();
        if path.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        for (k, line) in text.lines().enumerate() {
            let bad = || Error::at(&path, k + 1, None, "not a study part row");
            let (row, time) = line.split_once('|').ok_or_else(bad)?;
            let f: Vec<&str> = row.split(',').collect();
            let r_at = 1 + spec.sweep.len();
            let p = f[0].parse().map_err(|_| bad())?;
            let r = f.get(r_at).and_then(|v| v.parse().ok()).ok_or_else(bad)?;
            lines.push((p, r, row.to_string(), time.to_string()));
        }
    }
    lines.sort_by_key(|l| (l.0, l.1));
    lines.dedup_by(|a, b| (a.0, a.1) == (b.0, b.1));
    let head = spec.header();
    let runs = format!(
        "point,{head},run,seed,photons,recall,precision,accuracy,f1,oracle_f1,window,pairs\n{}",
        lines
            .iter()
            .map(|l| format!("{}\n", l.2))
            .collect::<String>()
    );
    let times = format!(
        "point,run,ms\n{}",
        lines
            .iter()
            .map(|l| format!("{}\n", l.3))
            .collect::<String>()
    );
    let mut summary = format!(
        "point,{head},runs,recall,recall_sd,precision,precision_sd,accuracy,accuracy_sd,f1,f1_sd,oracle_f1,window,pairs\n"
    );
    let metric_at = 4 + spec.sweep.len();
    let mut stats: Vec<PointStats> = Vec::new();
    for p in 0..spec.points() {
        let rows: Vec<Vec<f64>> = lines
            .iter()
            .filter(|l| l.0 == p)
            .map(|l| {
                l.2.split(',')
                    .skip(metric_at)
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        if rows.is_empty() {
            continue;
        }
        // Mean and spread of each metric over the runs that have it (a window only where the
        // search found a target).
        let (mut mean, mut sd) = ([f64::NAN; METRICS], [f64::NAN; METRICS]);
        for k in 0..METRICS {
            let v: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.get(k).copied())
                .filter(|x| x.is_finite())
                .collect();
            if v.is_empty() {
                continue;
            }
            let n = v.len() as f64;
            mean[k] = v.iter().sum::<f64>() / n;
            sd[k] = (v.iter().map(|x| (x - mean[k]).powi(2)).sum::<f64>() / n).sqrt();
        }
        let ms: Vec<f64> = (lines.iter())
            .filter(|l| l.0 == p)
            .filter_map(|l| l.3.rsplit(',').next().and_then(|v| v.parse::<f64>().ok()))
            .collect();
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:.6}")
            } else {
                String::new()
            }
        };
        summary += &format!("{p},{},{}", spec.label(p), rows.len());
        for k in 0..4 {
            summary += &format!(",{},{}", f(mean[k]), f(sd[k]));
        }
        summary += &format!(",{},{},{}\n", f(mean[4]), f(mean[5]), f(mean[6]));
        stats.push(PointStats {
            point: p,
            mean,
            sd,
            ms: ms.iter().sum::<f64>() / ms.len().max(1) as f64,
        });
    }
    if let Some(fig) = figure(spec, &stats) {
        plot::write(&out.join("summary"), &plot::study::study(&fig)?)?;
    }
    // A typical run to show: the upper median of F1 over every run (ties: the first).
    let f1 = |l: &(usize, usize, String, String)| {
        l.2.rsplit(',')
            .next()
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let mut order: Vec<usize> = (0..lines.len()).collect();
    order.sort_by(|&a, &b| f1(&lines[a]).total_cmp(&f1(&lines[b])).then(a.cmp(&b)));
    if let Some(&k) = order.get(order.len() / 2) {
        let svg = example(spec, lines[k].0, lines[k].1)?;
        plot::write(&out.join("example"), &svg)?;
    }
    for (name, text) in [
        ("runs.csv", runs),
        ("summary.csv", summary),
        ("times.csv", times),
    ] {
        write_atomically(&out.join(name), |w| w.write_all(text.as_bytes()))?;
    }
    Ok(())
}

/// The photons of run `r` of point `p` coloured by label, with the fitted trajectories (the
/// paper's Fig. 5 and 6), simulated and extracted again from its seed.
fn example(spec: &Spec, p: usize, r: usize) -> Result<String> {
    let (sc, cfg) = spec.point(p).map_err(Error::new)?;
    let sim = simulate(&Scenario {
        seed: spec.run_seed(p, r),
        ..sc
    });
    let ex = extract(&sim.photons, &cfg, &CpuVote)?;
    let at: Vec<String> = spec
        .sweep
        .iter()
        .zip(spec.values(p))
        .map(|(s, v)| format!("{} = {v}", s.parameter))
        .collect();
    let title = format!("{}, run {r}: photons by label, fits", at.join(", "));
    let axes = plot::Axes {
        title: &title,
        x: "t (s)",
        y: "range",
    };
    plot::photons(
        &axes,
        &sim.photons.t,
        &sim.photons.range,
        &ex.labels,
        &plot::curves(&ex.tracks),
    )
}

/// `vbspc merge DIRS... --out DIR`: the parts of every shard folder into one study folder.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Spec> {
    let first = dirs
        .first()
        .ok_or_else(|| Error::new("merge needs a shard folder"))?;
    let spec_path = first.join("spec.toml");
    let text = std::fs::read_to_string(&spec_path).map_err(|e| Error::io(&spec_path, e))?;
    let spec = Spec::parse(&spec_path, &text)?;
    let parts = out.join("parts");
    std::fs::create_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
    for d in dirs {
        let other = d.join("spec.toml");
        let t = std::fs::read_to_string(&other).map_err(|e| Error::io(&other, e))?;
        if t != text {
            return Err(Error::file(
                &other,
                "a different study than the first folder's",
            ));
        }
        if d.join("parts") == parts {
            continue;
        }
        for e in std::fs::read_dir(d.join("parts")).map_err(|e| Error::io(d, e))? {
            let path = e.map_err(|e| Error::io(d, e))?.path();
            let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
            let name = path.file_name().expect("a part has a name");
            write_atomically(&parts.join(name), |w| w.write_all(&bytes))?;
        }
    }
    write_atomically(&out.join("spec.toml"), |w| w.write_all(text.as_bytes()))?;
    assemble(&spec, out)?;
    Ok(spec)
}
