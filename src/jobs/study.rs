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

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::Deserialize;

use crate::config::{Config, MAX_DEGREE};
use crate::error::{Error, Result};
use crate::extract::search::extract;
use crate::io::output::write_atomically;
use crate::jobs::shared::Shared;
use crate::plot;
use crate::score::classify;
use crate::sim::scenario::Scenario;
use crate::sim::simulate;
use crate::vote::cpu::CpuVote;
use crate::vote::spec::VoteBackend;

/// A study as read from its TOML file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    #[serde(default = "one")]
    pub seed: u64,
    pub runs: usize,
    /// A preset name; `[scene]` keys override its fields.
    #[serde(default = "table1")]
    pub preset: String,
    #[serde(default)]
    pub scene: toml::Table,
    pub sweep: Vec<Sweep>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub parameter: String,
    pub values: Vec<toml::Value>,
}

fn one() -> u64 {
    1
}

fn table1() -> String {
    "table1".into()
}

/// The built-in specs: the paper's Fig. 8 (a) accuracy against T, (b) against P_s per SNR.
pub const BUILTIN: [(&str, &str); 2] = [
    (
        "fig8a",
        "seed = 8\nruns = 100\npreset = \"table1\"\n[scene]\nsnr_db = -20.0\n[[sweep]]\nparameter = \"window\"\nvalues = [0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.24, 0.26, 0.28, 0.3, 0.32, 0.34, 0.36, 0.38, 0.4]\n",
    ),
    (
        "fig8b",
        "seed = 9\nruns = 20\npreset = \"table1\"\n[[sweep]]\nparameter = \"snr_db\"\nvalues = [-10.0, -20.0, -30.0]\n[[sweep]]\nparameter = \"ps\"\nvalues = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3]\n",
    ),
];

/// More points than this is a mistake in a spec (and would take long just to check).
const MAX_POINTS: usize = 100_000;

/// More runs a point than this is a mistake in a spec: a million runs of even the smallest scene
/// take days on one machine.
const MAX_RUNS: usize = 1_000_000;

impl Spec {
    pub fn parse(path: &Path, text: &str) -> Result<Spec> {
        let spec: Spec = toml::from_str(text)
            .map_err(|e| Error::file(path, format!("not a study spec: {}", e.message().trim())))?;
        if spec.runs == 0 || spec.sweep.is_empty() || spec.sweep.iter().any(|s| s.values.is_empty())
        {
            return Err(Error::file(
                path,
                "a study needs runs >= 1 and at least one [[sweep]], each with values",
            ));
        }
        if spec.runs > MAX_RUNS {
            return Err(Error::file(
                path,
                format!(
                    "runs = {} is more than {MAX_RUNS} a point; split the study",
                    spec.runs
                ),
            ));
        }
        let points = spec.sweep.iter().try_fold(1usize, |n, s| {
            n.checked_mul(s.values.len()).filter(|&n| n <= MAX_POINTS)
        });
        if points.is_none() {
            return Err(Error::file(
                path,
                format!("the sweeps make more than {MAX_POINTS} points; split the study"),
            ));
        }
        // Every point must make a valid scene and config: find out now, not mid-study.
        for p in 0..spec.points() {
            spec.point(p).map_err(|m| Error::file(path, m))?;
        }
        Ok(spec)
    }

    /// The text of a built-in spec, or an error listing them.
    pub fn builtin(name: &str) -> Result<&'static str> {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                Error::new(format!(
                    "no built-in study '{name}'; there are {}",
                    names.join(", ")
                ))
            })
    }

    pub fn points(&self) -> usize {
        self.sweep.iter().map(|s| s.values.len()).product()
    }

    /// The swept values of point `p` (the last sweep varies fastest).
    fn values(&self, mut p: usize) -> Vec<&toml::Value> {
        let mut out = vec![&self.sweep[0].values[0]; self.sweep.len()];
        for (k, s) in self.sweep.iter().enumerate().rev() {
            out[k] = &s.values[p % s.values.len()];
            p /= s.values.len();
        }
        out
    }

    /// The scene and config of point `p`.
    pub fn point(&self, p: usize) -> std::result::Result<(Scenario, Config), String> {
        let base = Scenario::preset(&self.preset).ok_or(format!("no preset '{}'", self.preset))?;
        let mut table = toml::Table::try_from(&base).map_err(|e| e.to_string())?;
        let mut cfg = Config::default();
        for (k, v) in &self.scene {
            table.insert(k.clone(), v.clone());
        }
        for (s, v) in self.sweep.iter().zip(self.values(p)) {
            let number = || v.as_float().or(v.as_integer().map(|i| i as f64));
            match s.parameter.as_str() {
                "window" => cfg.window = Some(number().ok_or("window must be a number")?),
                "false_alarm" => {
                    cfg.false_alarm = number().ok_or("false_alarm must be a number")?
                }
                "max_degree" => {
                    let d = v.as_integer().ok_or("max_degree must be an integer")?;
                    cfg.max_degree = usize::try_from(d)
                        .map_err(|_| format!("max_degree must be 1 to {MAX_DEGREE}, not {d}"))?
                }
                name => {
                    table.insert(name.to_string(), v.clone());
                }
            }
        }
        let sc: Scenario = table
            .try_into()
            .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
        sc.validate()?;
        cfg.validate().map_err(|e| e.to_string())?;
        Ok((sc, cfg))
    }

    /// The seed of run `r` of point `p`: splitmix64 of the three, so shards agree.
    pub fn run_seed(&self, p: usize, r: usize) -> u64 {
        let mut z = self.seed ^ ((p as u64) << 32) ^ r as u64;
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn label(&self, p: usize) -> String {
        self.values(p)
            .iter()
            .map(|v| v.to_string().replace(',', ";"))
            .collect::<Vec<_>>()
            .join(",")
    }

    fn header(&self) -> String {
        self.sweep
            .iter()
            .map(|s| s.parameter.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// `--shard i/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn parse(s: &str) -> std::result::Result<Shard, String> {
        let (i, n) = s.split_once('/').ok_or("--shard takes i/N, e.g. 0/4")?;
        let (index, count) = (
            i.trim()
                .parse::<usize>()
                .map_err(|_| "--shard: i is not a number")?,
            n.trim()
                .parse::<usize>()
                .map_err(|_| "--shard: N is not a number")?,
        );
        if count == 0 || index >= count {
            return Err("--shard i/N needs 0 <= i < N".into());
        }
        Ok(Shard { index, count })
    }

    /// Whether run `r` of point `p` is this shard's: runs are dealt out round-robin.
    fn owns(&self, spec: &Spec, p: usize, r: usize) -> bool {
        (p * spec.runs + r) % self.count == self.index
    }
}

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
    let m = |v: f64| if v.is_nan() { 0.0 } else { v };
    Ok((
        format!(
            "{p},{},{r},{seed},{},{:.6},{:.6},{:.6},{:.6}",
            spec.label(p),
            sim.photons.len(),
            m(s.recall),
            m(s.precision),
            m(s.accuracy),
            m(s.f1)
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
        "point,{head},run,seed,photons,recall,precision,accuracy,f1\n{}",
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
        "point,{head},runs,recall,recall_sd,precision,precision_sd,accuracy,accuracy_sd,f1,f1_sd\n"
    );
    let metric_at = 4 + spec.sweep.len();
    let mut stats: Vec<(usize, [f64; 8])> = Vec::new();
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
        let n = rows.len() as f64;
        summary += &format!("{p},{},{}", spec.label(p), rows.len());
        let mut st = [0.0; 8];
        for k in 0..4 {
            let mean = rows.iter().map(|r| r[k]).sum::<f64>() / n;
            let sd = (rows.iter().map(|r| (r[k] - mean).powi(2)).sum::<f64>() / n).sqrt();
            summary += &format!(",{mean:.6},{sd:.6}");
            (st[2 * k], st[2 * k + 1]) = (mean, sd);
        }
        stats.push((p, st));
        summary += "\n";
    }
    if let Some(series) = figure(spec, &stats) {
        let axes = plot::Axes {
            title: "mean +- 1 sigma over the runs of each point",
            x: &spec.sweep[0].parameter,
            y: "score",
        };
        plot::write(&out.join("summary"), &plot::bands(&axes, &series)?)?;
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

/// Means with +-1 standard deviation bands against the first swept parameter, as in the paper's
/// Fig. 8: recall, precision and F1 for a single sweep, else F1 for each value of the others.
/// `None` when the first parameter is not a number.
fn figure(spec: &Spec, stats: &[(usize, [f64; 8])]) -> Option<Vec<plot::Band>> {
    let x_of = |p: usize| {
        let v = spec.values(p)[0];
        v.as_float().or(v.as_integer().map(|i| i as f64))
    };
    let xs: Vec<f64> = stats.iter().map(|s| x_of(s.0)).collect::<Option<_>>()?;
    // (name, metric index, the points of the series).
    let mut series: Vec<(String, usize, Vec<usize>)> = Vec::new();
    if spec.sweep.len() == 1 {
        for (name, k) in [("recall", 0), ("precision", 1), ("F1", 3)] {
            series.push((name.into(), k, (0..stats.len()).collect()));
        }
    } else {
        for (i, s) in stats.iter().enumerate() {
            let others: Vec<String> = spec.values(s.0)[1..]
                .iter()
                .map(|v| v.to_string())
                .collect();
            let name = format!(
                "F1, {}",
                spec.sweep[1..]
                    .iter()
                    .zip(&others)
                    .map(|(w, v)| format!("{} = {v}", w.parameter))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            match series.iter_mut().find(|x| x.0 == name) {
                Some(x) => x.2.push(i),
                None => series.push((name, 3, vec![i])),
            }
        }
    }
    let band = |(name, k, points): (String, usize, Vec<usize>)| plot::Band {
        name,
        x: points.iter().map(|&i| xs[i]).collect(),
        mean: points.iter().map(|&i| stats[i].1[2 * k]).collect(),
        sd: points.iter().map(|&i| stats[i].1[2 * k + 1]).collect(),
    };
    Some(series.into_iter().map(band).collect())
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
