//! End-to-end tests: the CLI's contract and its errors, VBSPC on each scenario class, and the
//! GPU backend held equal to the CPU backend (on lavapipe in CI).

use std::path::{Path, PathBuf};
use std::process::Command;
use vbspc::baselines::hough::cpu::CpuHough;
use vbspc::baselines::hough::extract_hough;
use vbspc::baselines::hough::gpu::GpuHough;
use vbspc::baselines::hough::spec::{HoughBackend, HoughParams};
use vbspc::baselines::oc::{extract_oc, Prediction};
use vbspc::config::Config;
use vbspc::extract::search::{extract, Finish};
use vbspc::photons::Photons;
use vbspc::score::classify;
use vbspc::sim::scenario::{GateMode, Scenario};
use vbspc::sim::simulate;
use vbspc::vote::cpu::CpuVote;
use vbspc::vote::gpu::{GpuVote, GPU_LANES, SOFTWARE_LANES};
use vbspc::vote::reference::anchor_histograms;
use vbspc::vote::spec::{VoteBackend, VoteInput, VoteParams, MAX_BINS, MAX_CURV};

mod baselines;
mod cli;

mod layout;

mod products;
mod properties;
mod safety;
mod scenes;
mod sparse;
mod study;
mod twins;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vbspc"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vbspc-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The GPU backend; a GPU test that runs without an adapter fails, saying why. The GPU tests are
/// `#[ignore]`d: `scripts/test` (and so CI) includes them wherever a Vulkan driver is present,
/// lavapipe too, so without one they are counted as ignored, never as passed.
fn gpu() -> GpuVote {
    GpuVote::new(None).unwrap_or_else(|e| {
        panic!("this test needs a GPU adapter (for a software one, Mesa's lavapipe: mesa-vulkan-drivers): {e}")
    })
}

fn f1_of(preset: &str, seed: Option<u64>, backend: &dyn VoteBackend) -> (f64, usize) {
    let mut sc = Scenario::preset(preset).unwrap();
    if let Some(s) = seed {
        sc.seed = s;
    }
    f1_on(&sc, backend)
}

fn f1_on(sc: &Scenario, backend: &dyn VoteBackend) -> (f64, usize) {
    let sim = simulate(sc);
    let ex = extract(&sim.photons, &Config::default(), backend).unwrap();
    (classify(&sim.truth, &ex.labels).f1, ex.tracks.len())
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `vbspc extract INPUT --output OUT --backend cpu EXTRA...`
fn extract_cli(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "extract",
        input.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    args.extend_from_slice(extra);
    bin().args(&args).output().unwrap()
}

/// Runs `extract` on `text`; returns its stderr, and asserts it failed and left no output.
fn extract_fails(name: &str, text: &str) -> String {
    let d = scratch(name);
    let input = write(&d, "in.csv", text);
    let out = d.join("labels.csv");
    let o = extract_cli(&input, &out, &[]);
    assert!(!o.status.success(), "{name}: extract succeeded");
    assert!(!out.exists(), "{name}: an output file was left behind");
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        1,
        "{name}: a temporary file was left behind"
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Random photons, some on a line, quantised like the pipeline does.
/// A small deterministic generator: `next(m)` is uniform-ish in `0..m`.
fn lcg(seed: u64) -> impl FnMut(u64) -> u64 {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    move |m| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) % m
    }
}

fn random_input(seed: u64, n: usize) -> (VoteParams, VoteInput) {
    let mut next = lcg(seed);
    let mut tq: Vec<i32> = (0..n).map(|_| next(20_000) as i32).collect();
    tq.sort_unstable();
    let yq: Vec<i32> = tq
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            if i % 5 == 0 {
                3000 + t / 7
            } else {
                next(12_000) as i32
            }
        })
        .collect();
    let params = VoteParams {
        n_bins: 2 * (64 + next(400) as u32),
        bin_width: 1 + next(8) as u32,
        half: 1024,
        min_dt: 256,
        max_curv: next(5) as u32,
        n_anchors: n as u32,
        // Every other input wants only the higher scores.
        floor: next(2) as u32 * (2 + next(12) as u32),
        _pad: 0,
    };
    (params, VoteInput::with_all_anchors(tq, yq, 1024, 256))
}
