//! The GPU backends held equal to the CPU backends, bit for bit (on lavapipe in CI).

use super::*;

#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn gpu_votes_equal_cpu_votes_bit_for_bit() {
    // At the workgroup width of a GPU and of a software adapter, whichever the adapter is.
    for gpu in widths() {
        // Dense inputs, and sparse ones whose anchors have too few partners to fill the bins
        // (the kernel's sparse path).
        for (seed, n) in (0..6)
            .map(|s| (s, 600 + 300 * s as usize))
            .chain([(6, 150), (7, 300)])
        {
            let (p, input) = random_input(seed, n);
            // No floor, and one that hides at least half the anchors' scores.
            let mut scores = CpuVote
                .vote(&VoteParams { floor: 0, ..p }, &input)
                .unwrap()
                .score;
            scores.sort_unstable();
            for floor in [0, scores[scores.len() / 2] + 1] {
                let p = VoteParams { floor, ..p };
                same_votes(&gpu, &p, &input, &format!("seed {seed}, floor {floor}"));
            }
            same_histograms(&gpu, &p, &input, &format!("seed {seed}"));
            // The null model's tail, from the GPU's sample and the CPU's running floor.
            for k in [1, n / 100, n / 5, n] {
                assert_eq!(
                    gpu.largest(&p, &input, k).unwrap(),
                    CpuVote.largest(&p, &input, k).unwrap(),
                    "largest differ, seed {seed}, k {k}"
                );
            }
        }
        // The track whose votes lie on the edges of the bins and of the chunks' bands.
        let (p, input) = vbspc::vote::chunks::steepest_track();
        same_votes(&gpu, &p, &input, "the steepest track");
        same_histograms(&gpu, &p, &input, "the steepest track");
    }
}

/// The vote kernel at a GPU's workgroup width and at a software adapter's.
fn widths() -> Vec<GpuVote> {
    let device = gpu().gpu().clone();
    [GPU_LANES, SOFTWARE_LANES]
        .map(|lanes| GpuVote::with_lanes(device.clone(), lanes).unwrap())
        .into()
}

/// The GPU's votes equal the CPU backend's.
fn same_votes(gpu: &GpuVote, p: &VoteParams, input: &VoteInput, what: &str) {
    assert_eq!(
        gpu.vote(p, input).unwrap(),
        CpuVote.vote(p, input).unwrap(),
        "votes differ, {what}"
    );
}

/// The GPU's histograms of every anchor equal the reference loop's.
fn same_histograms(gpu: &GpuVote, p: &VoteParams, input: &VoteInput, what: &str) {
    let nb = 2 * p.n_bins as usize;
    let on_gpu = gpu.histograms(p, input).unwrap();
    let mut h = vec![0u32; nb];
    for a in 0..input.anchor.len() {
        anchor_histograms(p, input, a, &mut h);
        assert_eq!(
            &on_gpu[a * nb..(a + 1) * nb],
            &h[..],
            "histograms differ, {what}, anchor {a}"
        );
    }
}

#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn gpu_votes_equal_cpu_votes_at_each_edge_of_the_histogram_pipelines() {
    // The pipelines' workgroup histograms hold 256, 1024 and MAX_BINS bins a side: each edge,
    // and one bin pair past it, where the next pipeline takes over.
    let (p, input) = random_input(21, 1500);
    for gpu in widths() {
        for n_bins in [2, 256, 258, 1024, 1026, MAX_BINS] {
            let p = VoteParams { n_bins, ..p };
            let what = format!("n_bins {n_bins}");
            same_votes(&gpu, &p, &input, &what);
            same_histograms(&gpu, &p, &input, &what);
        }
    }
}

#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn gpu_labels_equal_cpu_labels() {
    let gpu = gpu();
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
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn auto_votes_on_the_cpu_where_the_adapter_found_renders_in_software() {
    // lavapipe (CI's adapter) runs the votes on the CPU's own cores, far slower than the CPU
    // backend: `--backend auto` passes over a software adapter that nobody named, and says so;
    // named, it is taken. The labels are the same either way.
    let gpu = gpu();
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
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn hough_on_the_gpu_labels_as_on_the_cpu_published_and_refined() {
    let gpu = gpu();
    let hough = GpuHough::on(gpu.gpu().clone()).unwrap();
    let sim = simulate(&Scenario::preset("table1").unwrap());
    let cfg = Config::default();
    for finish in [Finish::Published, Finish::Refined] {
        let on = |b: &dyn HoughBackend| {
            extract_hough(&sim.photons, &cfg, (8 << 20, b), finish)
                .unwrap()
                .labels
        };
        assert_eq!(on(&CpuHough), on(&hough), "{finish:?}");
    }
}

#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn gpu_hough_accumulator_and_peak_equal_the_cpus() {
    // Random grids and photons; one of more photons than a dispatch takes (two chunks
    // accumulate into the buffer on the device), and one whose photons all miss the grid (every
    // cell ties at zero: the lowest wins).
    let gpu = gpu();
    let hough = GpuHough::on(gpu.gpu().clone()).unwrap();
    for seed in 0..5 {
        let mut next = lcg(100 + seed);
        let n = match seed {
            3 => 65535 * 64 + 1000,
            _ => 500 + next(3000) as usize,
        };
        let u: Vec<i32> = (0..n).map(|_| next(2049) as i32 - 1024).collect();
        let y: Vec<i32> = (0..n).map(|_| next(20_000) as i32).collect();
        let small = seed == 3;
        let p = HoughParams {
            n_a: if small { 3 } else { 20 + next(40) as u32 },
            n_b: if small { 3 } else { 20 + next(40) as u32 },
            n_c: 30 + next(60) as u32,
            n_photons: n as u32,
            a0: -(next(20_000) as i32),
            da: 50 + next(500) as i32,
            b0: -(next(20_000) as i32),
            db: 50 + next(500) as i32,
            c0: if seed == 4 {
                1 << 30
            } else {
                next(3000) as i32
            },
            cw: 20 + next(300) as i32,
            _pad: [0; 2],
        };
        let acc = CpuHough.accumulate(&p, &u, &y).unwrap();
        assert_eq!(
            acc.iter().any(|&v| v > 1),
            seed != 4,
            "seed {seed}: a trivial accumulator"
        );
        assert_eq!(acc, hough.accumulator(&p, &u, &y).unwrap(), "seed {seed}");
        let cpu = CpuHough.peak(&p, &u, &y).unwrap();
        assert_eq!(cpu.1 == 0, seed == 4, "seed {seed}: {cpu:?}");
        assert_eq!(cpu, hough.peak(&p, &u, &y).unwrap(), "seed {seed}");
    }
}

#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn opening_the_gpu_on_a_headless_machine_prints_no_wayland_error() {
    // Without XDG_RUNTIME_DIR, lavapipe's Wayland probe prints "error: XDG_RUNTIME_DIR is
    // invalid or not set" twice on every command that opens the GPU, the README's demo too.
    gpu();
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
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn gpu_votes_equal_cpu_votes_in_many_chunks_at_the_largest_histogram_and_curvature() {
    // A binding limit far under the input's size puts its anchors in many dispatches (each at
    // least 1024 photons wide); the histograms at MAX_BINS and every curvature offset up to
    // MAX_CURV are the kernel's largest loops.
    let mut device = gpu().gpu().clone();
    device.max_binding = 0;
    for (lanes, (seed, n)) in [GPU_LANES, SOFTWARE_LANES]
        .into_iter()
        .zip([(11, 5000), (12, 9000)])
    {
        let chunked = GpuVote::with_lanes(device.clone(), lanes).unwrap();
        let (p, input) = random_input(seed, n);
        for (n_bins, max_curv) in [(MAX_BINS, MAX_CURV), (MAX_BINS, 0), (p.n_bins, MAX_CURV)] {
            let p = VoteParams {
                n_bins,
                max_curv,
                ..p
            };
            assert_eq!(
                chunked.vote(&p, &input).unwrap(),
                CpuVote.vote(&p, &input).unwrap(),
                "votes differ, {lanes} lanes, seed {seed}, n_bins {n_bins}, max_curv {max_curv}"
            );
        }
    }
}
