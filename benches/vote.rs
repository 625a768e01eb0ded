//! Vote throughput (photon pairs per second): the CPU backend and the GPU backend on identical
//! inputs, beside a plain single-threaded loop over the same pairs as the yardstick; and the CPU
//! backend as `extract` calls it, wanting only the scores past a threshold.
//! `cargo bench --bench vote`; the GPU rows appear when an adapter exists.

use criterion::{criterion_group, Criterion, Throughput};

use vbspc::vote::cpu::CpuVote;
use vbspc::vote::gpu::GpuVote;
use vbspc::vote::reference::{anchor_histograms, anchor_peak};
use vbspc::vote::spec::{VoteBackend, VoteInput, VoteParams};

/// A 60 s, 1 kHz, -20 dB scene's worth of photons, quantised for a 0.4 s window.
fn input() -> (VoteParams, VoteInput) {
    let sc = vbspc::sim::Scenario {
        rep_rate: 1000.0,
        duration: 60.0,
        ps: 0.02,
        snr_db: Some(-20.0),
        targets: vec![vec![15.0, 0.2, 0.001]],
        ..Default::default()
    };
    let sim = vbspc::sim::simulate(&sc);
    let mut order: Vec<usize> = (0..sim.photons.len()).collect();
    order.sort_by(|&a, &b| sim.photons.t[a].total_cmp(&sim.photons.t[b]));
    let q_t = 0.4 / 2048.0;
    let tq = order
        .iter()
        .map(|&i| (sim.photons.t[i] / q_t).round() as i32)
        .collect();
    let yq = order
        .iter()
        .map(|&i| (sim.photons.range[i] / 0.005).round() as i32)
        .collect();
    let input = VoteInput::with_all_anchors(tq, yq, 1024, 256);
    let params = VoteParams {
        n_bins: 376,
        bin_width: 4,
        half: 1024,
        min_dt: 256,
        max_curv: 4,
        n_anchors: input.anchor.len() as u32,
        floor: 0,
        _pad: 0,
    };
    (params, input)
}

fn bench(c: &mut Criterion) {
    let (params, input) = input();
    let pairs: u64 = input
        .part
        .iter()
        .map(|r| (r[1] - r[0] + r[3] - r[2]) as u64)
        .sum();
    let mut g = c.benchmark_group("vote");
    g.throughput(Throughput::Elements(pairs));
    g.sample_size(10);
    g.bench_function("plain single-threaded loop", |b| {
        let mut hist = vec![0u32; 2 * params.n_bins as usize];
        b.iter(|| {
            (0..input.anchor.len())
                .map(|a| {
                    anchor_histograms(&params, &input, a, &mut hist);
                    anchor_peak(&params, &hist).0 as u64
                })
                .sum::<u64>()
        })
    });
    g.bench_function("cpu backend", |b| {
        b.iter(|| CpuVote.vote(&params, &input).unwrap())
    });
    // As `extract` votes a pass: scores wanted from a threshold on, here the top 1 % of this
    // input's own (where the null model's lands at `--core-alpha 0.01` on a pass of noise).
    let floored = {
        let mut s = CpuVote.vote(&params, &input).unwrap().score;
        s.sort_unstable();
        VoteParams {
            floor: s[s.len() - s.len() / 100],
            ..params
        }
    };
    g.bench_function("cpu backend, floor at the top 1 %", |b| {
        b.iter(|| CpuVote.vote(&floored, &input).unwrap())
    });
    if let Ok(gpu) = GpuVote::new(None) {
        let name = format!("gpu backend ({})", gpu.gpu().adapter().name);
        g.bench_function(name, |b| b.iter(|| gpu.vote(&params, &input).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, bench);
// `criterion_main!` with the CLI's headless fix first: lavapipe's Wayland probe would print
// two error lines into the report.
fn main() {
    vbspc::gpu::quiet_headless_vulkan();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
