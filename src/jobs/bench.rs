//! `vbspc bench`: identical simulated inputs through every method and backend, timed in one
//! run so that the ratios compare like with like on a noisy machine; and a sweep of VBSPC's
//! cost over duration, window and noise rate against the photon pairs it votes.

use std::time::Instant;

use crate::baselines::hough::cpu::CpuHough;
use crate::baselines::hough::gpu::GpuHough;
use crate::baselines::hough::spec::HoughBackend;
use crate::baselines::oc::Prediction;
use crate::config::Config;
use crate::error::Result;
use crate::extract::search::extract;
use crate::extract::search::Finish;
use crate::gpu::Gpu;
use crate::jobs::progress;
use crate::method::Method;
use crate::plot;
use crate::score::classify;
use crate::sim::scenario::Scenario;
use crate::sim::simulate;
use crate::vote::cpu::CpuVote;
use crate::vote::gpu::GpuVote;
use crate::vote::spec::VoteBackend;

/// One method on one scene: the median over the runs.
#[derive(Clone, Debug)]
pub struct MethodTime {
    pub scene: String,
    pub photons: usize,
    pub method: String,
    pub ms: f64,
    /// `ms` over VBSPC on the CPU for the same scene.
    pub ratio: f64,
    pub f1: f64,
}

/// One point of the scaling sweep: VBSPC with a fixed window.
#[derive(Clone, Debug)]
pub struct ScalePoint {
    pub duration: f64,
    pub window: f64,
    pub noise: f64,
    pub photons: usize,
    pub pairs: u64,
    pub ms: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every method on the scenes `table1`, `headline` and `leo` (2 000 to 20 000 photons).
pub fn methods(runs: usize, gpu: Option<&Gpu>, memory: u64) -> Result<Vec<MethodTime>> {
    let gpus = match gpu {
        Some(g) => Some((GpuVote::on(g.clone())?, GpuHough::on(g.clone())?)),
        None => None,
    };
    let cfg = Config::default();
    let mut out = Vec::new();
    let per_scene = if gpus.is_some() { 5 } else { 3 };
    let bar = progress::bar(
        (3 * per_scene * runs.max(1)) as u64,
        "bench methods {bar:40} {pos}/{len} runs, eta {eta}",
    );
    for scene in ["table1", "headline", "leo"] {
        let sc = Scenario::preset(scene).expect("a preset");
        let sim = simulate(&sc);
        let (t0, t1) = (sc.t_start, sc.t_start + sc.duration);
        let prediction = Prediction::sampled(t0, t1, |t| sc.prediction(t).unwrap_or(0.0));
        let mut list: Vec<(String, Method)> = vec![
            ("VBSPC (cpu)".into(), Method::Vbspc(&CpuVote)),
            (
                "O-C (cpu)".into(),
                Method::Oc {
                    prediction: &prediction,
                    finish: Finish::Published,
                },
            ),
            (
                "Hough (cpu)".into(),
                Method::Hough {
                    memory,
                    backend: &CpuHough,
                    finish: Finish::Published,
                },
            ),
        ];
        if let Some((v, h)) = &gpus {
            list.push(("VBSPC (gpu)".into(), Method::Vbspc(v as &dyn VoteBackend)));
            list.push((
                "Hough (gpu)".into(),
                Method::Hough {
                    memory,
                    backend: h as &dyn HoughBackend,
                    finish: Finish::Published,
                },
            ));
        }
        let mut base = None;
        for (name, method) in &list {
            let mut times = Vec::new();
            let mut f1 = 0.0;
            for _ in 0..runs.max(1) {
                let clock = Instant::now();
                let ex = method.run(&sim.photons, &cfg)?;
                times.push(clock.elapsed().as_secs_f64() * 1e3);
                bar.inc(1);
                f1 = classify(&sim.truth, &ex.labels).f1;
            }
            let ms = median(times);
            let b = *base.get_or_insert(ms);
            out.push(MethodTime {
                scene: scene.into(),
                photons: sim.photons.len(),
                method: name.clone(),
                ms,
                ratio: ms / b,
                f1,
            });
        }
    }
    Ok(out)
}

/// VBSPC (CPU) with a fixed window over 1 kHz scenes: duration, window and noise rate varied,
/// then a size series from 10^3 to 10^7 photons at fixed rates (duration 1 s to 10^4 s).
pub fn scaling(runs: usize) -> Result<Vec<ScalePoint>> {
    let mut points = Vec::new();
    let grid = [
        (1.0, 0.05, 1.0),
        (10.0, 0.05, 1.0),
        (100.0, 0.05, 1.0),
        (1000.0, 0.05, 1.0),
        (10000.0, 0.05, 1.0),
        (5.0, 0.05, 2.0),
        (20.0, 0.05, 2.0),
        (80.0, 0.05, 2.0),
        (5.0, 0.2, 2.0),
        (20.0, 0.2, 2.0),
        (80.0, 0.2, 2.0),
        (20.0, 0.2, 0.5),
        (20.0, 0.2, 8.0),
        (20.0, 0.8, 2.0),
    ];
    let bar = progress::bar(
        grid.len() as u64,
        "bench scaling {bar:40} {pos}/{len} points, eta {eta}",
    );
    for (duration, window, noise) in grid {
        let sc = Scenario {
            seed: 21,
            rep_rate: 1000.0,
            duration,
            ps: 0.02,
            snr_db: None,
            lam: Some(noise),
            jitter: 0.01,
            targets: vec![vec![15.0, 0.2, 0.001]],
            ..Scenario::default()
        };
        let sim = simulate(&sc);
        let cfg = Config {
            window: Some(window),
            ..Config::default()
        };
        let mut times = Vec::new();
        let mut pairs = 0;
        // The largest inputs once: their run time dwarfs the machine's noise.
        let runs = if sim.photons.len() > 1_000_000 {
            1
        } else {
            runs
        };
        for _ in 0..runs.max(1) {
            let clock = Instant::now();
            let ex = extract(&sim.photons, &cfg, &CpuVote)?;
            times.push(clock.elapsed().as_secs_f64() * 1e3);
            pairs = ex.pairs;
        }
        bar.inc(1);
        points.push(ScalePoint {
            duration,
            window,
            noise,
            photons: sim.photons.len(),
            pairs,
            ms: median(times),
        });
    }
    Ok(points)
}

pub fn methods_csv(rows: &[MethodTime]) -> String {
    let mut s = String::from("scene,photons,method,ms,ratio_to_vbspc_cpu,f1\n");
    for r in rows {
        s += &format!(
            "{},{},{},{:.3},{:.3},{:.4}\n",
            r.scene, r.photons, r.method, r.ms, r.ratio, r.f1
        );
    }
    s
}

pub fn methods_table(rows: &[MethodTime]) -> String {
    let mut s = format!(
        "{:<9} {:>8} {:<12} {:>10} {:>8} {:>6}\n",
        "scene", "photons", "method", "ms", "x vbspc", "F1"
    );
    for r in rows {
        s += &format!(
            "{:<9} {:>8} {:<12} {:>10.1} {:>8.2} {:>6.3}\n",
            r.scene, r.photons, r.method, r.ms, r.ratio, r.f1
        );
    }
    s
}

pub fn scaling_csv(points: &[ScalePoint]) -> String {
    let mut s = String::from("duration_s,window_s,noise_per_pulse,photons,pairs,ms,mpairs_per_s\n");
    for p in points {
        s += &format!(
            "{},{},{},{},{},{:.3},{:.2}\n",
            p.duration,
            p.window,
            p.noise,
            p.photons,
            p.pairs,
            p.ms,
            p.pairs as f64 / p.ms / 1e3
        );
    }
    s
}

/// Time against pairs on log-log axes, with the line of the median throughput: points on the
/// line mean the cost is the pairs and nothing else.
pub fn scaling_figure(points: &[ScalePoint]) -> Result<String> {
    let xy: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.pairs.max(1) as f64, p.ms.max(1e-3)))
        .collect();
    let per = median(xy.iter().map(|(x, y)| (y / x).log10()).collect());
    let axes = plot::Axes {
        title: "extract: time against the pairs voted",
        x: "photon pairs voted",
        y: "extract time (ms)",
    };
    plot::loglog(&axes, &xy, 10f64.powf(per))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scaling_figure_has_a_point_per_measurement_inside_the_axes() {
        let points: Vec<ScalePoint> = [(3e6, 96.0), (5e7, 1100.0), (2e8, 1150.0)]
            .iter()
            .map(|&(pairs, ms)| ScalePoint {
                duration: 20.0,
                window: 0.2,
                noise: 2.0,
                photons: 1000,
                pairs: pairs as u64,
                ms,
            })
            .collect();
        let svg = scaling_figure(&points).unwrap();
        let cx: Vec<f64> = svg
            .match_indices("<circle cx=\"")
            .map(|(i, m)| {
                let rest = &svg[i + m.len()..];
                rest[..rest.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        assert_eq!(cx.len(), 3, "{svg}");
        assert!(cx.iter().all(|&x| (60.0..=710.0).contains(&x)), "{cx:?}");
        assert_eq!(scaling_csv(&points).lines().count(), 4);
    }
}
