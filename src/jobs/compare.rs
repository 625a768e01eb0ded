//! `vbspc compare`: O-C, Hough (at each grid size asked for) and VBSPC, on each backend, on the
//! same simulated passes, beside the row the paper published for each in its Table 1 (Recall,
//! Accuracy, Precision, Time). The baselines run as the paper describes them; with `refine`
//! also through VBSPC's back end, so the user sees what that adds.

use std::time::Instant;

use crate::baselines::hough::cpu::CpuHough;
use crate::baselines::hough::gpu::GpuHough;
use crate::baselines::hough::spec::HoughBackend;
use crate::baselines::oc::Prediction;
use crate::config::Config;
use crate::error::Result;
use crate::extract::search::Finish;
use crate::gpu::Gpu;
use crate::jobs::progress;
use crate::method::Method;
use crate::score::classify;
use crate::sim::scenario::Scenario;
use crate::sim::simulate;
use crate::vote::cpu::CpuVote;
use crate::vote::gpu::GpuVote;
use crate::vote::spec::VoteBackend;

/// The paper's Table 1: recall, accuracy, precision, time (ms).
pub const PAPER: [(&str, [f64; 4]); 3] = [
    ("O-C", [0.94, 0.92, 0.71, 1.0]),
    ("Hough", [0.95, 0.85, 0.89, 980.0]),
    ("VBSPC", [0.85, 0.97, 0.96, 5.0]),
];

/// One method's means over the runs.
#[derive(Clone, Debug)]
pub struct Row {
    pub method: String,
    pub recall: f64,
    pub accuracy: f64,
    pub precision: f64,
    pub f1: f64,
    /// Standard deviation of F1 over the runs.
    pub f1_sd: f64,
    pub ms: f64,
    /// The paper's row for this method.
    pub paper: [f64; 4],
}

pub struct Comparison {
    pub rows: Vec<Row>,
    /// What the user should know: the Hough grid and its memory, the prediction's bias.
    pub notes: Vec<String>,
}

/// What `compare` needs to know beyond the scene.
pub struct Setup {
    pub runs: usize,
    /// The O-C prediction's time bias (s): predictions are never exact.
    pub bias: f64,
    /// The Hough accumulator's budgets (bytes), a row each: the grid's resolution.
    pub memories: Vec<u64>,
    /// The GPU rows run here; `None`: CPU rows only.
    pub gpu: Option<Gpu>,
    /// Also the baselines through VBSPC's back end.
    pub refine: bool,
}

/// A method of the comparison, before its prediction (O-C's differs per run) is known.
enum Runner<'a> {
    Oc(Finish),
    Hough(&'a dyn HoughBackend, u64, Finish),
    Vbspc(&'a dyn VoteBackend),
}

/// Every method on runs of `sc` with seeds `sc.seed + run`.
pub fn compare(sc: &Scenario, cfg: &Config, setup: &Setup) -> Result<Comparison> {
    let gpus = match &setup.gpu {
        Some(g) => Some((GpuVote::on(g.clone())?, GpuHough::on(g.clone())?)),
        None => None,
    };
    let biased = Scenario {
        time_bias: setup.bias,
        ..sc.clone()
    };
    let cpu_hough = CpuHough;
    let mut houghs: Vec<(&str, &dyn HoughBackend)> = vec![("cpu", &cpu_hough)];
    let mut votes: Vec<(&str, &dyn VoteBackend)> = vec![("cpu", &CpuVote)];
    if let Some((v, h)) = &gpus {
        houghs.push(("gpu", h));
        votes.push(("gpu", v));
    }
    let mib = |m: u64| m as f64 / (1u64 << 20) as f64;
    let mut finishes = vec![(Finish::Published, "")];
    if setup.refine {
        finishes.push((Finish::Refined, " + VBSPC back end"));
    }
    let mut methods: Vec<(String, usize, Runner)> = Vec::new();
    for &(finish, suffix) in &finishes {
        methods.push((format!("O-C{suffix} (cpu)"), 0, Runner::Oc(finish)));
        for &m in &setup.memories {
            for &(name, b) in &houghs {
                let row = format!("Hough {:.0} MiB{suffix} ({name})", mib(m));
                methods.push((row, 1, Runner::Hough(b, m, finish)));
            }
        }
    }
    for (name, b) in votes {
        methods.push((format!("VBSPC ({name})"), 2, Runner::Vbspc(b)));
    }
    // Per method: recall, accuracy, precision, f1, ms of every run.
    let mut runs: Vec<Vec<[f64; 5]>> = vec![Vec::new(); methods.len()];
    let mut notes = Vec::new();
    let bar = progress::bar(
        (setup.runs * methods.len()) as u64,
        "compare {bar:40} {pos}/{len} runs x methods, eta {eta}",
    );
    for run in 0..setup.runs {
        let sc = Scenario {
            seed: sc.seed + run as u64,
            ..sc.clone()
        };
        let sim = simulate(&sc);
        let (t0, t1) = (sc.t_start, sc.t_start + sc.duration);
        let prediction = Prediction::sampled(t0, t1, |t| biased.prediction(t).unwrap_or(0.0));
        for (m, (_, _, runner)) in methods.iter().enumerate() {
            let method = match runner {
                Runner::Oc(finish) => Method::Oc {
                    prediction: &prediction,
                    finish: *finish,
                },
                Runner::Hough(b, memory, finish) => Method::Hough {
                    memory: *memory,
                    backend: *b,
                    finish: *finish,
                },
                Runner::Vbspc(b) => Method::Vbspc(*b),
            };
            let clock = Instant::now();
            let ex = method.run(&sim.photons, cfg)?;
            bar.inc(1);
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            let s = classify(&sim.truth, &ex.labels);
            runs[m].push([s.recall, s.accuracy, s.precision, s.f1, ms]);
            if run == 0 {
                notes.extend(ex.notes.into_iter().filter(|n| n.starts_with("Hough grid")));
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    notes.retain(|n| seen.insert(n.clone()));
    notes.push(format!(
        "O-C predictions carry a time bias of {} s; means over {} runs (seeds {} to {})",
        setup.bias,
        setup.runs,
        sc.seed,
        sc.seed + setup.runs as u64 - 1
    ));
    let rows = methods
        .iter()
        .zip(&runs)
        .map(|((name, paper, _), r)| {
            let n = r.len().max(1) as f64;
            // A run without any photon called signal has no precision: it counts as 0.
            let mean = |k: usize| {
                r.iter()
                    .map(|v| if v[k].is_nan() { 0.0 } else { v[k] })
                    .sum::<f64>()
                    / n
            };
            let f1 = mean(3);
            let sd = (r.iter().map(|v| (v[3] - f1).powi(2)).sum::<f64>() / n).sqrt();
            Row {
                method: name.clone(),
                recall: mean(0),
                accuracy: mean(1),
                precision: mean(2),
                f1,
                f1_sd: sd,
                ms: mean(4),
                paper: PAPER[*paper].1,
            }
        })
        .collect();
    Ok(Comparison { rows, notes })
}

impl Comparison {
    /// The table for a terminal.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<34} {:>7} {:>8} {:>9} {:>6} {:>6} {:>9}   | paper: {:>6} {:>8} {:>9} {:>7}\n",
            "method",
            "recall",
            "accuracy",
            "precision",
            "F1",
            "+-",
            "time_ms",
            "recall",
            "accuracy",
            "precision",
            "time_ms"
        );
        for r in &self.rows {
            s += &format!(
                "{:<34} {:>7.3} {:>8.3} {:>9.3} {:>6.3} {:>6.3} {:>9.1}   |        {:>6.2} {:>8.2} {:>9.2} {:>7.0}\n",
                r.method, r.recall, r.accuracy, r.precision, r.f1, r.f1_sd, r.ms, r.paper[0],
                r.paper[1], r.paper[2], r.paper[3]
            );
        }
        for n in &self.notes {
            s += &format!("note: {n}\n");
        }
        s
    }

    /// The rows as the methods figure draws them; the paper's F1 from its recall and
    /// precision.
    pub fn results(&self) -> Vec<crate::plot::MethodResult> {
        (self.rows.iter())
            .map(|r| {
                let [recall, _, precision, ms] = r.paper;
                crate::plot::MethodResult {
                    name: r.method.clone(),
                    f1: r.f1,
                    f1_sd: r.f1_sd,
                    ms: r.ms,
                    paper: Some((2.0 * recall * precision / (recall + precision), ms)),
                }
            })
            .collect()
    }

    /// The same as CSV, one row per method.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "method,recall,accuracy,precision,f1,f1_sd,time_ms,paper_recall,paper_accuracy,paper_precision,paper_time_ms\n",
        );
        for r in &self.rows {
            s += &format!(
                "{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{},{},{},{}\n",
                r.method,
                r.recall,
                r.accuracy,
                r.precision,
                r.f1,
                r.f1_sd,
                r.ms,
                r.paper[0],
                r.paper[1],
                r.paper[2],
                r.paper[3]
            );
        }
        s
    }
}
