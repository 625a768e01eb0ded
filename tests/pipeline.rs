//! End-to-end tests: the CLI's contract and its errors, VBSPC on each scenario class, and the
//! GPU backend held equal to the CPU backend (on lavapipe in CI).

use std::path::{Path, PathBuf};
use std::process::Command;

use vbspc::extract::{extract, Config};
use vbspc::gpu::GpuVote;
use vbspc::hough::{extract_hough, CpuHough, GpuHough, HoughBackend, HoughParams};
use vbspc::oc::{extract_oc, Prediction};
use vbspc::photons::Photons;
use vbspc::score::classify;
use vbspc::sim::{simulate, GateMode, Scenario};
use vbspc::vote::{anchor_histograms, CpuVote, VoteBackend, VoteInput, VoteParams};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vbspc"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vbspc-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The GPU backend, or `None` off CI when this machine has no adapter. In CI (CI=true) a
/// missing adapter fails the test: the GPU path must never be skipped silently there.
fn gpu() -> Option<GpuVote> {
    match GpuVote::new(None) {
        Ok(g) => Some(g),
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true but no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping the GPU comparison: {e}");
            None
        }
    }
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

#[test]
fn each_scenario_class_is_found() {
    // Bounds sit below what the detector reaches today on these seeds (see the README's table),
    // so a regression fails while seed noise does not.
    for (preset, min_f1) in [
        ("table1", 0.95),
        ("straight", 0.95),
        ("cubic", 0.95),
        ("three", 0.9),
        ("geo", 0.95),
        ("lunar", 0.95),
    ] {
        let (f1, n) = f1_of(preset, None, &CpuVote);
        assert!(
            f1 >= min_f1,
            "{preset}: F1 {f1:.3} < {min_f1} ({n} targets)"
        );
    }
    // The cubic at -20 dB, its noise three times denser: the first half of the pass turns at
    // up to 0.07 m/s^2, which a quadratic grown over it cannot follow. Seeds 3 and 5 found
    // half of the track (F1 0.62 and 0.70) until the growth took a cubic term on strong
    // evidence; now 0.93 and 0.94. Seed 18's one cubic followed the target over the pass's
    // first half and ran on over noise (F1 0.58) until the noise at a track's ends was cut
    // (docs/algorithm.md section 9); now 0.95. Seed 14's target was found as two tracks that
    // were not merged (F1 0.77): one's ends had taken in seven noise photons, 4 to 27 cm off
    // the target, and the joint fit through them erred by 2.2 cm against 7 mm alone. Fitted
    // without the union's gross outliers, they merge: 0.93.
    // At -25 dB it is beyond the windows' votes and turns faster than the track-before-detect
    // grid follows (docs/algorithm.md sections 9 and 10). With the window of 5.12 s, which the
    // pair budget refused while it estimated the pairs (seed 2: F1 0.23), each seed failed for
    // one reason more: 19, a track cut back to its good segments was not regrown (0.75); 1
    // and 22, a track was judged with its end segments on noise and refused (0.34 and 0). Now
    // 0.85, 0.83, 0.84 and 0.86.
    let cubic = [
        (-20.0, 3),
        (-20.0, 5),
        (-20.0, 18),
        (-20.0, 14),
        (-25.0, 2),
        (-25.0, 19),
        (-25.0, 1),
        (-25.0, 22),
    ];
    for (snr_db, seed) in cubic {
        let sc = Scenario {
            seed,
            snr_db: Some(snr_db),
            ..Scenario::preset("cubic").unwrap()
        };
        let (f1, n) = f1_on(&sc, &CpuVote);
        let min_f1 = if snr_db > -25.0 { 0.9 } else { 0.8 };
        assert!(
            f1 >= min_f1,
            "cubic at {snr_db} dB, seed {seed}: F1 {f1:.3} ({n} targets)"
        );
    }
    // -30 dB, found by the track-before-detect search (the window search finds nothing): F1
    // 0.730 on the preset's seed 3 and 0.714 on seed 4, the oracle's best band about 0.75.
    // Seed 3's best-scoring chain leaves the target for the pass's last 3 s; it went unfound (F1
    // 0) until the second turn's chain was smoothed too.
    for seed in [3, 4] {
        let (f1, n) = f1_of("m30db", Some(seed), &CpuVote);
        assert!(f1 >= 0.6, "m30db seed {seed}: F1 {f1:.3} ({n} targets)");
    }
    // Two targets too faint for the windows (-27 dB, 100 noise photons a pulse): the chain
    // finds one, and the search again without its photons the other (F1 0.700; one target,
    // 0.492, before the second search).
    let two = Scenario {
        seed: 4,
        snr_db: Some(-27.0),
        targets: vec![vec![16.0, -0.1, 0.01], vec![8.0, 0.25, -0.008]],
        ..Scenario::preset("m30db").unwrap()
    };
    let sim = simulate(&two);
    let ex = extract(&sim.photons, &Config::default(), &CpuVote).unwrap();
    let f1 = classify(&sim.truth, &ex.labels).f1;
    assert!(
        ex.tracks.len() == 2 && f1 >= 0.6,
        "two faint targets: F1 {f1:.3}, {} tracks",
        ex.tracks.len()
    );
    // A fixed window asks for its own votes alone: at -30 dB they find nothing.
    let sim = simulate(&Scenario {
        seed: 4,
        ..Scenario::preset("m30db").unwrap()
    });
    let fixed = Config {
        window: Some(0.32),
        ..Config::default()
    };
    let ex = extract(&sim.photons, &fixed, &CpuVote).unwrap();
    assert!(
        ex.tracks.is_empty(),
        "{} tracks at T = 0.32 s",
        ex.tracks.len()
    );
}

#[test]
fn a_chance_alignment_does_not_end_the_search_for_a_sparse_target() {
    // The last 55 363 photons (93.8-120 s) of the night scene, as its CSV holds them: seven
    // noise photons line up within 20 ms (found at the first T), while the target (20 signal
    // photons a second) needs T near 0.5 s.
    let mut sc = Scenario::preset("night").unwrap();
    sc.duration = 120.0;
    let sim = simulate(&sc);
    let keep: Vec<usize> = (187_502..sim.photons.len()).collect();
    let round = |x: f64, d: usize| format!("{x:.d$}").parse::<f64>().unwrap();
    let photons = Photons {
        t: keep.iter().map(|&i| round(sim.photons.t[i], 9)).collect(),
        range: keep
            .iter()
            .map(|&i| round(sim.photons.range[i], 6))
            .collect(),
    };
    let truth: Vec<u32> = keep.iter().map(|&i| sim.truth[i]).collect();
    let ex = extract(&photons, &Config::default(), &CpuVote).unwrap();
    let s = classify(&truth, &ex.labels);
    assert!(
        s.recall > 0.9,
        "recall {:.3} precision {:.3}, {} tracks",
        s.recall,
        s.precision,
        ex.tracks.len()
    );
}

#[test]
fn a_sparse_station_pass_is_found_whole_and_its_noise_alone_is_nothing() {
    // A station's well-gated 10 Hz LEO pass: 5 % of the pulses return signal, 0.03 noise photons
    // a pulse over a 2 km tracking gate, 5 km/s with a cubic's curvature; signal gaps of many
    // seconds. Seeds 1 and 3 were found in a fraction only (F1 0.136 and 0.140) before the
    // growth's sparse-noise extension and the squared model.
    let pass = |seed: u64, ps: f64| Scenario {
        seed,
        rep_rate: 10.0,
        duration: 300.0,
        ps,
        snr_db: None,
        lam: Some(0.03),
        gate: 2000.0,
        gate_mode: GateMode::Tracking,
        jitter: 0.015,
        targets: vec![vec![1.2e6, -5000.0, 10.0, 0.03]],
        ..Scenario::default()
    };
    for seed in [1, 2, 3] {
        let sim = simulate(&pass(seed, 0.05));
        let ex = extract(&sim.photons, &Config::default(), &CpuVote).unwrap();
        let f1 = classify(&sim.truth, &ex.labels).f1;
        assert!(
            f1 >= 0.95,
            "seed {seed}: F1 {f1:.3}, {} tracks",
            ex.tracks.len()
        );
        let noise = simulate(&pass(seed, 0.0));
        let ex = extract(&noise.photons, &Config::default(), &CpuVote).unwrap();
        assert!(
            ex.tracks.is_empty(),
            "noise-only seed {seed}: {} tracks",
            ex.tracks.len()
        );
    }
}

#[test]
fn noise_only_input_reports_no_target() {
    for seed in [11, 12] {
        let (_, n) = f1_of("noise", Some(seed), &CpuVote);
        assert_eq!(n, 0, "noise-only seed {seed} gave {n} targets");
    }
}

#[test]
fn labels_do_not_depend_on_the_thread_count() {
    let sim = simulate(&Scenario::preset("two").unwrap());
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            extract(&sim.photons, &Config::default(), &CpuVote)
                .unwrap()
                .labels
        })
    };
    assert_eq!(run(1), run(2));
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

#[test]
fn gpu_votes_equal_cpu_votes_bit_for_bit() {
    let Some(gpu) = gpu() else { return };
    for seed in 0..6 {
        let (p, input) = random_input(seed, 600 + 300 * seed as usize);
        // No floor, and one that hides at least half the anchors' scores.
        let mut scores = CpuVote
            .vote(&VoteParams { floor: 0, ..p }, &input)
            .unwrap()
            .score;
        scores.sort_unstable();
        for floor in [0, scores[scores.len() / 2] + 1] {
            let p = VoteParams { floor, ..p };
            assert_eq!(
                gpu.vote(&p, &input).unwrap(),
                CpuVote.vote(&p, &input).unwrap(),
                "votes differ, seed {seed}, floor {floor}"
            );
        }
        let nb = 2 * p.n_bins as usize;
        let on_gpu = gpu.histograms(&p, &input).unwrap();
        let mut h = vec![0u32; nb];
        for a in 0..input.anchor.len() {
            anchor_histograms(&p, &input, a, &mut h);
            assert_eq!(
                &on_gpu[a * nb..(a + 1) * nb],
                &h[..],
                "histograms differ, seed {seed}, anchor {a}"
            );
        }
    }
}

#[test]
fn gpu_labels_equal_cpu_labels() {
    let Some(gpu) = gpu() else { return };
    // Every scenario class of the CPU tests, and a night's first 10 s (a tracking gate at GEO
    // range, 1 kHz).
    for preset in [
        "table1", "straight", "cubic", "two", "three", "leo", "geo", "lunar", "noise", "night",
    ] {
        let mut sc = Scenario::preset(preset).unwrap();
        sc.duration = sc.duration.min(if preset == "night" { 10.0 } else { 20.0 });
        let sim = simulate(&sc);
        let cfg = Config::default();
        let cpu = extract(&sim.photons, &cfg, &CpuVote).unwrap();
        let on_gpu = extract(&sim.photons, &cfg, &gpu).unwrap();
        assert_eq!(cpu.labels, on_gpu.labels, "{preset}: labels differ");
    }
}

#[test]
fn auto_votes_on_the_cpu_where_the_adapter_found_renders_in_software() {
    // lavapipe (CI's adapter) runs the votes on the CPU's own cores, far slower than the CPU
    // backend: `--backend auto` passes over a software adapter that nobody named, and says so;
    // named, it is taken. The labels are the same either way.
    let Some(gpu) = gpu() else { return };
    let info = gpu.gpu().adapter().clone();
    let d = scratch("auto-software");
    let input = d.join("in.csv");
    let sim = bin()
        .args(["simulate", "--preset", "table1", "--duration", "3", "-o"])
        .arg(&input)
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let run = |name: &str, extra: &[&str]| {
        let out = d.join(name);
        let o = bin()
            .arg("extract")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--backend", "auto"])
            .args(extra)
            .env_remove("WGPU_ADAPTER_NAME")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{err}");
        (err, std::fs::read(out).unwrap())
    };
    let (named, on_gpu) = run("named.csv", &["--adapter", &info.name]);
    assert!(named.contains("backend gpu"), "{named}");
    assert!(!named.contains("renders in software"), "{named}");
    // `gpu()` took the adapter WGPU_ADAPTER_NAME names, if any: then it is not the default.
    if std::env::var_os("WGPU_ADAPTER_NAME").is_none() {
        let software = info.device_type == wgpu::DeviceType::Cpu;
        let (found, labels) = run("found.csv", &[]);
        assert_eq!(found.contains("renders in software"), software, "{found}");
        assert_eq!(found.contains("backend cpu"), software, "{found}");
        assert_eq!(labels, on_gpu);
    }
}

#[test]
fn gpu_hough_accumulator_equals_cpu_accumulator() {
    let Some(gpu) = gpu() else { return };
    let hough = GpuHough::on(gpu.gpu().clone()).unwrap();
    for seed in 0..3 {
        let mut next = lcg(100 + seed);
        let n = 500 + next(3000) as usize;
        let u: Vec<i32> = (0..n).map(|_| next(2049) as i32 - 1024).collect();
        let y: Vec<i32> = (0..n).map(|_| next(20_000) as i32).collect();
        let p = HoughParams {
            n_a: 20 + next(40) as u32,
            n_b: 20 + next(40) as u32,
            n_c: 30 + next(60) as u32,
            n_photons: n as u32,
            a0: -(next(20_000) as i32),
            da: 50 + next(500) as i32,
            b0: -(next(20_000) as i32),
            db: 50 + next(500) as i32,
            c0: next(3000) as i32,
            cw: 20 + next(300) as i32,
            _pad: [0; 2],
        };
        let cpu = CpuHough.accumulate(&p, &u, &y).unwrap();
        assert!(
            cpu.iter().any(|&v| v > 1),
            "seed {seed}: a trivial accumulator"
        );
        assert_eq!(cpu, hough.accumulate(&p, &u, &y).unwrap(), "seed {seed}");
    }
}

#[test]
fn opening_the_gpu_on_a_headless_machine_prints_no_wayland_error() {
    // Without XDG_RUNTIME_DIR, lavapipe's Wayland probe printed "error: XDG_RUNTIME_DIR is
    // invalid or not set" twice on every command that opened the GPU, the README's demo too.
    if gpu().is_none() {
        return;
    }
    let out = bin()
        .arg("devices")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !err.contains("XDG_RUNTIME_DIR"),
        "{err}"
    );
}

#[test]
fn baselines_find_the_target_and_oc_survives_a_time_bias() {
    let cfg = Config::default();
    let sc = Scenario::preset("table1").unwrap();
    let sim = simulate(&sc);
    // A 2 s bias moves the signal's O-C residual by about a metre over the pass.
    for bias in [0.0, 2.0] {
        let biased = Scenario {
            time_bias: bias,
            ..sc.clone()
        };
        let p = Prediction::sampled(0.0, sc.duration, |t| biased.prediction(t).unwrap());
        let ex = extract_oc(&sim.photons, &p, &cfg).unwrap();
        let f1 = classify(&sim.truth, &ex.labels).f1;
        assert!(f1 >= 0.95, "O-C with a {bias} s bias: F1 {f1}");
    }
    let ex = extract_hough(&sim.photons, &cfg, 16 << 20, &CpuHough).unwrap();
    let f1 = classify(&sim.truth, &ex.labels).f1;
    assert!(f1 >= 0.95, "Hough: F1 {f1}");
    assert!(ex.notes[0].starts_with("Hough grid"), "{:?}", ex.notes);
    let noise = simulate(&Scenario::preset("noise").unwrap());
    let ex = extract_hough(&noise.photons, &cfg, 16 << 20, &CpuHough).unwrap();
    assert!(ex.tracks.is_empty(), "Hough found a target in noise");
}

#[test]
fn compare_lists_every_method_beside_the_paper() {
    let d = scratch("compare");
    let csv = d.join("compare.csv");
    let o = bin()
        .args(["compare", "--runs", "1", "--csv", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows[0].starts_with("method,recall,accuracy,precision,f1"));
    let methods: Vec<&str> = rows[1..]
        .iter()
        .map(|r| r.split(',').next().unwrap())
        .collect();
    // In CI the GPU rows must be there (lavapipe); elsewhere they appear when an adapter does.
    let want: &[&str] = if std::env::var("CI").is_ok_and(|v| v == "true") {
        &[
            "O-C (cpu)",
            "Hough (cpu)",
            "Hough (gpu)",
            "VBSPC (cpu)",
            "VBSPC (gpu)",
        ]
    } else {
        &["O-C (cpu)", "Hough (cpu)", "VBSPC (cpu)"]
    };
    for m in want {
        assert!(methods.contains(m), "{m} missing from {methods:?}");
    }
    for r in &rows[1..] {
        let f1: f64 = r.split(',').nth(4).unwrap().parse().unwrap();
        assert!(f1 >= 0.9, "{r}");
    }
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("paper:") && table.contains("Hough grid"),
        "{table}"
    );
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

#[test]
fn every_parameter_has_a_flag_and_a_bad_value_is_named() {
    let d = scratch("flags");
    let input = write(&d, "in.csv", "t,range\n0,1.0\n0.02,1.1\n");
    let out = d.join("labels.csv");
    for (flag, value) in [
        ("--core-alpha", "1.5"),
        ("--min-pulses", "1"),
        ("--max-curv", "9"),
        ("--max-targets", "0"),
        ("--max-degree", "0"),
        ("--false-alarm", "0"),
        ("--jitter", "0"),
        ("--max-pairs", "nan"),
        ("--window", "0"),
    ] {
        let o = extract_cli(&input, &out, &[flag, value]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{flag} {value} was accepted");
        assert!(err.contains(flag), "{flag} {value}: {err}");
        assert!(!out.exists(), "{flag} {value}: an output was written");
    }
    let o = extract_cli(
        &input,
        &out,
        &[
            "--core-alpha",
            "0.02",
            "--min-pulses",
            "8",
            "--max-curv",
            "2",
            "--max-targets",
            "3",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_input_names_the_file_line_and_column() {
    let e = extract_fails("missing", "t,rng\n1,2\n");
    assert!(e.contains("in.csv:1: field 'range'"), "{e}");
    let e = extract_fails("text", "t,range\n0.0,14.1\n0.02,abc\n");
    assert!(
        e.contains("in.csv:3: field 'range'") && e.contains("not a number"),
        "{e}"
    );
    let e = extract_fails("nan", "range,t\n14.0,0\n14.0,NaN\n");
    assert!(
        e.contains("in.csv:3: field 't'") && e.contains("finite"),
        "{e}"
    );
    let e = extract_fails("inf", "t,range\n0,inf\n");
    assert!(e.contains("in.csv:2: field 'range'"), "{e}");
    let e = extract_fails("empty", "");
    assert!(e.contains("in.csv") && e.contains("empty"), "{e}");
    let e = extract_fails("header-only", "t,range\n");
    assert!(e.contains("no photon rows"), "{e}");
    let e = extract_fails("ragged", "t,range\n0,14\n0.02,14,extra\n");
    assert!(e.contains("in.csv:3") && e.contains("3 fields"), "{e}");
    let d = scratch("absent");
    let o = bin()
        .args([
            "extract",
            d.join("nope.csv").to_str().unwrap(),
            "-o",
            d.join("l.csv").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("nope.csv"));
}

#[test]
fn simulate_extract_score_round_trip_keeps_rows_and_columns() {
    let d = scratch("cli");
    let (photons, truth, labels, traj) = (
        d.join("p.csv"),
        d.join("truth.json"),
        d.join("l.csv"),
        d.join("traj.json"),
    );
    let s = |p: &Path| p.to_str().unwrap().to_string();
    assert!(bin()
        .args([
            "simulate",
            "--preset",
            "table1",
            "-o",
            &s(&photons),
            "--truth",
            &s(&truth)
        ])
        .status()
        .unwrap()
        .success());
    // Unsorted input with an extra column: labels keep input order and carry the column.
    let text = std::fs::read_to_string(&photons).unwrap();
    let mut rows: Vec<&str> = text.lines().skip(1).collect();
    rows.reverse();
    let shuffled = format!("t,range,truth\r\n{}\r\n", rows.join("\r\n"));
    std::fs::write(&photons, format!("\u{feff}{shuffled}")).unwrap();
    let o = bin()
        .args([
            "extract",
            &s(&photons),
            "-o",
            &s(&labels),
            "--trajectories",
            &s(&traj),
            "--backend",
            "cpu",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = std::fs::read_to_string(&labels).unwrap();
    assert_eq!(out.lines().count(), rows.len() + 1);
    assert!(out.lines().next().unwrap().ends_with("truth,target"));
    for (a, b) in out.lines().skip(1).zip(&rows) {
        assert!(a.starts_with(b), "row order changed: {a} vs {b}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&traj).unwrap()).unwrap();
    assert_eq!(v["targets"][0]["id"], 1);
    assert!(
        v["targets"][0]["segments"][0]["coeffs"]
            .as_array()
            .unwrap()
            .len()
            >= 2
    );
    let o = bin()
        .args([
            "score",
            &s(&photons),
            &s(&labels),
            "--truth",
            &s(&truth),
            "--trajectories",
            &s(&traj),
        ])
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && report.contains("F1") && report.contains("trajectory RMS error"),
        "{report}"
    );
    // The labelled photons as a figure; an unknown figure format is an error naming the file.
    let fig = d.join("fig.png");
    let plot = |out: &Path| {
        bin()
            .args([
                "plot",
                &s(&labels),
                "--trajectories",
                &s(&traj),
                "-o",
                &s(out),
            ])
            .output()
            .unwrap()
    };
    let o = plot(&fig);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(&fig)
        .unwrap()
        .starts_with(b"\x89PNG\r\n\x1a\n"));
    let o = plot(&d.join("fig.txt"));
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("fig.txt"));
    // The baselines write the same formats; O-C takes a TRAJ.json as its prediction.
    let vbspc_header = out.lines().next().unwrap().to_string();
    for extra in [
        &["--method", "hough"][..],
        &["--method", "oc", "--prediction", &s(&traj)],
    ] {
        let (l2, t2) = (d.join("l2.csv"), d.join("t2.json"));
        let o = extract_cli(
            &photons,
            &l2,
            &[&["--trajectories", &s(&t2)][..], extra].concat(),
        );
        assert!(
            o.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(&l2).unwrap();
        assert_eq!(text.lines().next().unwrap(), vbspc_header, "{extra:?}");
        assert_eq!(text.lines().count(), rows.len() + 1, "{extra:?}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&t2).unwrap()).unwrap();
        assert_eq!(v["targets"][0]["id"], 1, "{extra:?}");
    }
    let o = extract_cli(&photons, &d.join("l3.csv"), &["--method", "oc"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--prediction"), "{err}");
}

#[test]
fn a_long_table_streams_in_time_blocks_through_pipes() {
    let d = scratch("blocks");
    let (photons, truth) = (d.join("p.csv"), d.join("truth.json"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let sim = |out: &str| {
        let mut c = bin();
        c.args([
            "simulate",
            "--preset",
            "night",
            "--duration",
            "20",
            "-o",
            out,
        ]);
        c
    };
    assert!(sim(&s(&photons))
        .args(["--truth", &s(&truth)])
        .status()
        .unwrap()
        .success());
    let input = std::fs::read_to_string(&photons).unwrap();
    // simulate | extract - -o - in blocks of 10 000 photons (the scene has about 40 000).
    let mut producer = sim("-")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let traj = d.join("traj.json");
    let o = bin()
        .args(["extract", "-", "-o", "-", "--backend", "cpu"])
        .args(["--block-photons", "10000", "--trajectories", &s(&traj)])
        .stdin(producer.stdout.take().unwrap())
        .output()
        .unwrap();
    assert!(producer.wait().unwrap().success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches(" signal photons").count(), 4, "{err}");
    let out = String::from_utf8(o.stdout).unwrap();
    assert_eq!(out.lines().count(), input.lines().count());
    for (a, b) in out.lines().zip(input.lines()).skip(1) {
        assert!(a.starts_with(b), "row order changed: {a} vs {b}");
    }
    // One target, one id across the blocks, as good as the whole pass.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&traj).unwrap()).unwrap();
    assert_eq!(v["targets"].as_array().unwrap().len(), 1, "{v}");
    assert!(v["targets"][0]["segments"].as_array().unwrap().len() >= 4);
    let labels = d.join("l.csv");
    std::fs::write(&labels, &out).unwrap();
    let whole = d.join("whole.csv");
    assert!(extract_cli(&photons, &whole, &[]).status.success());
    let f1 = |l: &Path| {
        let t = vbspc::table::read_targets(&photons, "truth").unwrap();
        classify(&t, &vbspc::table::read_targets(l, "target").unwrap()).f1
    };
    let (blocked, whole) = (f1(&labels), f1(&whole));
    assert!(
        blocked > 0.85 && blocked > whole - 0.02,
        "{blocked} vs {whole}"
    );
    // Beyond one block, time order is required: an earlier epoch after a finished block fails.
    let mut rows: Vec<&str> = input.lines().collect();
    let early = rows.remove(100);
    rows.insert(30_000, early);
    let shuffled = write(&d, "shuffled.csv", &(rows.join("\n") + "\n"));
    let o = extract_cli(&shuffled, &d.join("x.csv"), &["--block-photons", "10000"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("shuffled.csv:30001: field 't'")
            && err.contains("time order"),
        "{err}"
    );
    assert!(!d.join("x.csv").exists());
}

#[test]
fn crd_input_is_labelled_record_by_record() {
    let d = scratch("crd");
    let input =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/7080_lageos1_crd_20071202_16_00.frd");
    let (labels, flagged) = (d.join("l.csv"), d.join("out.frd"));
    let o = extract_cli(&input, &labels, &["--crd-out", flagged.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = std::fs::read_to_string(&labels).unwrap();
    assert_eq!(out.lines().count(), 728 + 1);
    assert!(out.starts_with("t,range,station_flag,line,target"));
    let (a, b) = (
        std::fs::read_to_string(&input).unwrap(),
        std::fs::read_to_string(&flagged).unwrap(),
    );
    assert_eq!(a.len(), b.len(), "only flag bytes may change");
}

#[test]
fn batch_streams_every_pass_resumes_and_agrees_with_the_station() {
    let d = scratch("batch");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd");
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    inputs.sort();
    let run = || {
        let mut args = vec!["batch".to_string(), "--out".into(), d.display().to_string()];
        args.extend(inputs.iter().map(|p| p.display().to_string()));
        args.extend(["--backend".into(), "cpu".into()]);
        let o = bin().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    run();
    let summary = std::fs::read_to_string(d.join("summary.csv")).unwrap();
    let rows: Vec<Vec<&str>> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // Agreement with the station's flags (issue target: >= 0.95 on every pass with >= 50
    // station-signal records, all of which meet it; so do YARL's pass of 40, all signal, and
    // Beacon-C's pass 2 of 47, whose part before a two-minute pause is detrended on its own
    // (0.321 until 2026-12-17). `None`:
    // the station flagged nothing (SISL); its records lie on smooth tracks, so nearly all
    // must be found.
    let j = "jason2_20180105.frd";
    let floors = [
        ("7080_STELLA_crd_071220_2128_0.frd", 1, Some(0.95)),
        ("7080_etalon2_crd_20080506_10_00.frd", 1, Some(0.95)),
        ("7080_lageos1_crd_20071202_16_00.frd", 1, Some(0.95)),
        ("beaconc_20070511.frd", 1, Some(0.95)),
        ("beaconc_20070511.frd", 2, Some(0.95)),
        ("beaconc_20070511.frd", 3, Some(0.95)),
        (j, 1, None),
        (j, 2, None),
        (j, 3, None),
        (j, 4, None),
        (j, 5, None),
        (j, 6, None),
        (j, 7, None),
        (j, 8, None),
        (j, 9, None),
        (j, 10, Some(0.95)),
        (j, 11, Some(0.95)),
        (j, 12, Some(0.95)),
        (j, 13, Some(0.95)),
        (j, 14, Some(0.95)),
        (j, 15, Some(0.95)),
        (j, 16, Some(0.95)),
        (j, 17, Some(0.95)),
        (j, 18, Some(0.95)),
    ];
    assert_eq!(rows.len(), floors.len(), "{summary}");
    for (row, (file, pass, floor)) in rows.iter().zip(floors) {
        assert_eq!((row[0], row[1]), (file, pass.to_string().as_str()));
        if let Some(floor) = floor {
            let f1: f64 = row[9].parse().unwrap();
            assert!(f1 >= floor, "{file} pass {pass}: agreement {f1} < {floor}");
        } else {
            let (photons, found): (f64, f64) = (row[5].parse().unwrap(), row[7].parse().unwrap());
            assert!(
                found >= 0.95 * photons,
                "{file} pass {pass}: {found} of {photons} found"
            );
        }
    }
    let labels = d.join("beaconc_20070511.frd.002.labels.csv");
    let first = std::fs::read(&labels).unwrap();
    assert!(first.starts_with(b"t,range,station_flag,line,target\n"));
    // A rerun skips every complete pass; one whose summary is gone (a run killed before it
    // finished that pass) is redone, to the same bytes.
    assert!(run().contains("24 resumed"));
    std::fs::remove_file(d.join("beaconc_20070511.frd.002.summary.json")).unwrap();
    assert!(run().contains("23 resumed"));
    assert_eq!(std::fs::read(&labels).unwrap(), first);
    assert_eq!(
        std::fs::read_to_string(d.join("summary.csv"))
            .unwrap()
            .lines()
            .count(),
        25
    );
}

/// The stated behaviour for each odd input (docs/reliability.md): a result or a clear error.
#[test]
fn hostile_inputs_give_a_result_or_a_clear_error() {
    let cfg = Config::default();
    let run = |t: Vec<f64>, range: Vec<f64>| extract(&Photons { t, range }, &cfg, &CpuVote);
    let mut next = lcg(7);
    let mut uniform = |n: usize, lo: f64, w: f64| -> Vec<f64> {
        (0..n)
            .map(|_| lo + w * next(1 << 20) as f64 / (1 << 20) as f64)
            .collect()
    };
    // Every photon in one pulse (here 200 000): no pair of pulses, no target.
    let ex = run(vec![5.0; 200_000], uniform(200_000, 0.0, 30.0)).unwrap();
    assert!(ex.tracks.is_empty() && ex.labels.iter().all(|&l| l == 0));
    // Duplicate photons (same epoch and range), zero and negative ranges: accepted as numbers.
    let t: Vec<f64> = (0..3000).map(|i| (i / 3) as f64 * 0.02).collect();
    let ex = run(t.clone(), uniform(3000, -30.0, 30.0)).unwrap();
    assert_eq!(ex.labels.len(), 3000);
    let dup: Vec<f64> = t
        .iter()
        .map(|&x| if x < 10.0 { 0.0 } else { 1.5 })
        .collect();
    assert!(run(t.clone(), dup).is_ok());
    // A gate of zero width: every photon at one range, nothing to tell signal from noise by.
    let ex = run(t.clone(), vec![12.5; 3000]).unwrap();
    assert!(ex.tracks.is_empty());
    // Two detections 10^7 pulses apart: a clear error, not an overflow.
    let (mut tg, mut rg) = (
        (0..2000).map(|i| i as f64 * 0.02).collect::<Vec<_>>(),
        uniform(2000, 0.0, 30.0),
    );
    tg.push(2e5);
    rg.push(10.0);
    let e = run(tg, rg).unwrap_err().to_string();
    assert!(
        e.contains("too long") && e.contains("split the input"),
        "{e}"
    );
    // A non-finite epoch: an error naming the photon.
    let e = run(vec![0.0, f64::NAN, 1.0], vec![1.0; 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("photon 2"), "{e}");
}

#[test]
fn a_killed_writer_leaves_the_old_file_or_the_complete_new_one() {
    let d = scratch("kill");
    let out = d.join("night.csv");
    std::fs::write(&out, "old\n").unwrap();
    let mut child = bin()
        .args([
            "simulate",
            "--preset",
            "night",
            "--duration",
            "600",
            "-o",
            out.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    // Kill it once its temporary file has grown: mid-write.
    let started = std::time::Instant::now();
    loop {
        let growing = std::fs::read_dir(&d).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().starts_with(".night.csv.")
                && e.metadata().unwrap().len() > 1 << 20
        });
        if growing || started.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "old\n",
        "the old file was touched"
    );
    // Run to the end: the new file is complete (every pulse's photons, one header).
    let o = bin()
        .args([
            "simulate",
            "--preset",
            "table1",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("t,range,truth\n") && text.ends_with('\n'));
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    fn short_table1(seed: u64) -> vbspc::sim::Simulation {
        simulate(&Scenario {
            seed,
            duration: 6.0,
            ..Scenario::preset("table1").unwrap()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

        #[test]
        fn labels_do_not_depend_on_row_order(seed in 0u64..1000, shuffle in any::<u64>()) {
            let sim = short_table1(seed);
            let n = sim.photons.len();
            let mut next = lcg(shuffle);
            let mut order: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                order.swap(i, next(i as u64 + 1) as usize);
            }
            let permuted = Photons {
                t: order.iter().map(|&i| sim.photons.t[i]).collect(),
                range: order.iter().map(|&i| sim.photons.range[i]).collect(),
            };
            let cfg = Config::default();
            let a = extract(&sim.photons, &cfg, &CpuVote).unwrap().labels;
            let b = extract(&permuted, &cfg, &CpuVote).unwrap().labels;
            for (k, &i) in order.iter().enumerate() {
                prop_assert_eq!(b[k], a[i]);
            }
        }

        #[test]
        fn gpu_votes_equal_cpu_votes_on_random_photon_sets(seed in any::<u64>(), n in 2usize..600) {
            let Some(gpu) = gpu() else { return Ok(()) };
            let (params, input) = random_input(seed, n);
            prop_assert_eq!(gpu.vote(&params, &input).unwrap(), CpuVote.vote(&params, &input).unwrap());
        }

        #[test]
        fn crd_flags_written_are_the_flags_read(flags in proptest::collection::vec(1u8..=2, 728)) {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/7080_lageos1_crd_20071202_16_00.frd");
            let text = std::fs::read_to_string(&path).unwrap();
            let (before, _) = vbspc::crd::parse(&path, &text, false).unwrap();
            let out = vbspc::crd::rewrite_flags(&path, &text, &flags).unwrap();
            let (after, _) = vbspc::crd::parse(&path, &out, false).unwrap();
            let p = &after.passes[0];
            prop_assert_eq!(&p.flag, &flags);
            prop_assert_eq!(&p.t, &before.passes[0].t);
            prop_assert_eq!(&p.range, &before.passes[0].range);
        }
    }

    proptest! {
        // Parsing is cheap: many cases, as a stand-in for a fuzzer (see docs/reliability.md).
        #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

        #[test]
        fn parsers_never_panic_on_mutated_or_arbitrary_input(
            junk in proptest::collection::vec(any::<u8>(), 0..300),
            edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..12),
        ) {
            let crd = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/beaconc_20070511.frd");
            let mut real = std::fs::read(&crd).unwrap()[..3000].to_vec();
            for (at, b) in &edits {
                let n = real.len();
                real[at % n] = *b;
            }
            let csv = b"t,range,truth\n0.02,12.5,0\n0.04,13.25,1\n".to_vec();
            let d = scratch("parsers");
            for bytes in [&junk, &real, &[csv, junk.clone()].concat()] {
                let text = String::from_utf8_lossy(bytes);
                for lenient in [false, true] {
                    let _ = vbspc::crd::parse(&crd, &text, lenient);
                }
                let _ = Scenario::from_toml(Path::new("fuzz.toml"), &text);
                let file = d.join("in.csv");
                std::fs::write(&file, bytes).unwrap();
                let _ = vbspc::table::read_photons(&file);
                let _ = vbspc::table::read_targets(&file, "truth");
            }
        }

    }
}

#[test]
fn a_sharded_study_merges_to_the_unsharded_bytes_and_resumes() {
    let d = scratch("study");
    let spec = write(
        &d,
        "spec.toml",
        "seed = 3\nruns = 3\n[scene]\nduration = 6.0\n[[sweep]]\nparameter = \"window\"\nvalues = [0.2, 0.8]\n[[sweep]]\nparameter = \"ps\"\nvalues = [0.1, 0.2]\n",
    );
    let study_with = |out: &Path, extra: &[&str]| {
        let o = bin()
            .args([
                "study",
                spec.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let study = |out: &Path, shard: &str| study_with(out, &["--shard", shard]);
    let whole = d.join("whole");
    study(&whole, "0/1");
    let shards: Vec<PathBuf> = (0..3).map(|i| d.join(format!("shard{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        study(s, &format!("{i}/3"));
    }
    let merged = d.join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|s| s.display().to_string()));
    args.extend(["--out".into(), merged.display().to_string()]);
    assert!(bin().args(&args).status().unwrap().success());
    let read = |dir: &Path, name: &str| std::fs::read(dir.join(name)).unwrap();
    for name in [
        "runs.csv",
        "summary.csv",
        "summary.svg",
        "summary.png",
        "example.svg",
        "example.png",
    ] {
        assert_eq!(
            read(&whole, name),
            read(&merged, name),
            "{name} differs after merge"
        );
    }
    // The figures: SVG with the series named, PNG that decodes at the figure's size.
    let svg = String::from_utf8(read(&whole, "summary.svg")).unwrap();
    assert!(
        svg.contains("F1, ps = 0.1") && svg.contains("F1, ps = 0.2"),
        "{svg}"
    );
    assert!(String::from_utf8(read(&whole, "example.svg"))
        .unwrap()
        .contains("target 1"));
    for name in ["summary.png", "example.png"] {
        let png = read(&whole, name);
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().expect("a PNG");
        let mut pixels = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut pixels).expect("PNG pixels");
        assert_eq!((info.width, info.height), (720, 460), "{name}");
        // Not blank: many distinct colours (lines, bands, text).
        let mut colours: Vec<&[u8]> = pixels.chunks(4).collect();
        colours.sort_unstable();
        colours.dedup();
        assert!(colours.len() > 50, "{name}: {} colours", colours.len());
    }
    // On a GPU the runs of a point share dispatches; the votes, so the files, are the same.
    if gpu().is_some() {
        let on_gpu = d.join("gpu");
        study_with(&on_gpu, &["--backend", "gpu"]);
        for name in ["runs.csv", "summary.csv", "summary.png"] {
            assert_eq!(
                read(&whole, name),
                read(&on_gpu, name),
                "{name} differs on the GPU"
            );
        }
    }
    let runs = String::from_utf8(read(&whole, "runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 4 * 3);
    assert!(runs.starts_with("point,window,ps,run,seed,photons,recall,precision,accuracy,f1\n"));
    // A part lost to a kill is run again, to the same bytes; complete ones are skipped.
    let before = read(&whole, "runs.csv");
    std::fs::remove_file(whole.join("parts/p0002-s0of1.csv")).unwrap();
    assert!(study(&whole, "0/1").contains(": 1 point part(s) run"));
    assert_eq!(read(&whole, "runs.csv"), before);
    // Another study into the same folder is refused.
    std::fs::write(
        &spec,
        "runs = 2\n[[sweep]]\nparameter = \"ps\"\nvalues = [0.1]\n",
    )
    .unwrap();
    let o = bin()
        .args([
            "study",
            spec.to_str().unwrap(),
            "--out",
            whole.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("another study"));
}
