//! Whole-extract cost per method and backend over input size (photons/s), on 1 kHz scenes whose
//! noise rate sets the size: `cargo bench --bench extract`. The GPU rows appear when an adapter
//! exists. Hough stops at 10^4 photons (at 10^5 one extract takes half a minute here), and no
//! row goes past 10^5: a single criterion sample at 10^6 photons takes minutes on two cores
//! (see docs/performance.md for the larger runs, timed once). `issue scene` is the 60 s, 1 kHz,
//! -20 dB scene of about 60 000 photons that issue 3 sizes its speed target by;
//! `track-before-detect` times that search alone, `faint scene` the whole extract where only it
//! finds the target.

use criterion::{criterion_group, BenchmarkId, Criterion, Throughput};

use vbspc::baselines::hough::cpu::CpuHough;
use vbspc::baselines::hough::gpu::GpuHough;
use vbspc::baselines::oc::Prediction;
use vbspc::config::Config;
use vbspc::extract::search::Finish;
use vbspc::gpu::Gpu;
use vbspc::method::Method;
use vbspc::sim::scenario::Scenario;
use vbspc::sim::simulate;
use vbspc::vote::cpu::CpuVote;
use vbspc::vote::gpu::GpuVote;

/// A 10 s, 1 kHz pass with about `n` photons.
fn scene(n: usize) -> (Scenario, vbspc::sim::Simulation) {
    let sc = Scenario {
        seed: 31,
        rep_rate: 1000.0,
        duration: 10.0,
        ps: 0.05,
        snr_db: None,
        lam: Some((n as f64 / 10_000.0 - 0.05).max(0.01)),
        jitter: 0.01,
        targets: vec![vec![15.0, 0.3, -0.002]],
        ..Scenario::default()
    };
    let sim = simulate(&sc);
    (sc, sim)
}

fn bench(c: &mut Criterion) {
    let gpu = Gpu::new(None).ok();
    let gpus = gpu.map(|g| (GpuVote::on(g.clone()).unwrap(), GpuHough::on(g).unwrap()));
    let cfg = Config::default();
    let mut g = c.benchmark_group("extract");
    g.sample_size(10);
    for n in [1_000usize, 10_000, 100_000] {
        let (sc, sim) = scene(n);
        let prediction = Prediction::sampled(0.0, sc.duration, |t| sc.prediction(t).unwrap());
        g.throughput(Throughput::Elements(sim.photons.len() as u64));
        let mut methods = vec![
            ("vbspc cpu", Method::Vbspc(&CpuVote)),
            (
                "oc cpu",
                Method::Oc {
                    prediction: &prediction,
                    finish: Finish::Published,
                },
            ),
        ];
        if n <= 10_000 {
            methods.push((
                "hough cpu",
                Method::Hough {
                    memory: 64 << 20,
                    backend: &CpuHough,
                    finish: Finish::Published,
                },
            ));
        }
        if let Some((v, h)) = &gpus {
            methods.push(("vbspc gpu", Method::Vbspc(v)));
            if n <= 10_000 {
                methods.push((
                    "hough gpu",
                    Method::Hough {
                        memory: 64 << 20,
                        backend: h,
                        finish: Finish::Published,
                    },
                ));
            }
        }
        for (name, m) in &methods {
            g.bench_with_input(BenchmarkId::new(*name, n), &sim.photons, |b, p| {
                b.iter(|| m.run(p, &cfg).unwrap())
            });
        }
    }
    g.finish();
}

/// The issue's size: 60 s at 1 kHz, -20 dB, about 60 000 photons (the `night` preset at
/// P_s 1 % for a minute), VBSPC on the CPU from photons in memory to labels and trajectories.
fn issue_scene(c: &mut Criterion) {
    let mut sc = Scenario::preset("night").unwrap();
    sc.duration = 60.0;
    sc.ps = 0.01;
    whole_extract(c, "issue scene", "vbspc cpu, 60 s at 1 kHz", &sc);
}

/// One group timing VBSPC on the CPU over a whole simulated scene.
fn whole_extract(c: &mut Criterion, group: &str, name: &str, sc: &Scenario) {
    let sim = simulate(sc);
    let cfg = Config::default();
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    g.throughput(Throughput::Elements(sim.photons.len() as u64));
    g.bench_function(name, |b| {
        b.iter(|| Method::Vbspc(&CpuVote).run(&sim.photons, &cfg).unwrap())
    });
    g.finish();
}

/// The track-before-detect search alone (`docs/algorithm.md` section 10), where `extract` runs
/// it: the -30 dB preset (150 000 photons, a target no window finds) and the noise-only preset
/// (4 photons a pulse, nothing to find). Its cost follows its grid, about `(extent / J)^2`
/// cells, more than the photon count.
fn track_before_detect(c: &mut Criterion) {
    let cfg = Config::default();
    let mut g = c.benchmark_group("track-before-detect");
    g.sample_size(10);
    for preset in ["m30db", "noise"] {
        let sim = simulate(&Scenario::preset(preset).unwrap());
        g.throughput(Throughput::Elements(sim.photons.len() as u64));
        g.bench_with_input(BenchmarkId::new("search", preset), &sim.photons, |b, p| {
            b.iter(|| vbspc::extract::track_before_detect::search::seed_of(p, &cfg).unwrap())
        });
    }
    g.finish();
}

/// The whole extract where only the track-before-detect search finds the target: the -30 dB
/// preset, where after the chain's target the search runs once more for another.
fn faint_scene(c: &mut Criterion) {
    let sc = Scenario::preset("m30db").unwrap();
    whole_extract(c, "faint scene", "vbspc cpu, m30db", &sc);
}

/// The whole extract where the rigid curve's count lies between the first null's best and its
/// tail, so that 16 nulls judge it: the -30 dB preset at seed 10.
fn gray_scene(c: &mut Criterion) {
    let sc = Scenario {
        seed: 10,
        ..Scenario::preset("m30db").unwrap()
    };
    whole_extract(c, "gray scene", "vbspc cpu, m30db seed 10", &sc);
}

/// The whole extract on noise alone (the `noise` preset, 4 photons a pulse): every search
/// runs, and where its best rigid curve beats the first null's best, more nulls judge it.
fn noise_scene(c: &mut Criterion) {
    let sc = Scenario::preset("noise").unwrap();
    whole_extract(c, "noise scene", "vbspc cpu, noise", &sc);
}

/// The whole extract on two targets at -20 dB (the `two` preset, 20 noise photons a pulse):
/// the windows find sparse tracks, so the search runs and its rigid curves contest them.
fn two_targets(c: &mut Criterion) {
    let sc = Scenario {
        snr_db: Some(-20.0),
        ..Scenario::preset("two").unwrap()
    };
    whole_extract(c, "two targets", "vbspc cpu, two at -20 dB", &sc);
}

criterion_group!(
    benches,
    bench,
    issue_scene,
    track_before_detect,
    faint_scene,
    gray_scene,
    noise_scene,
    two_targets
);
// `criterion_main!` with the CLI's headless fix first: lavapipe's Wayland probe would print
// two error lines into the report.
fn main() {
    vbspc::gpu::quiet_headless_vulkan();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
