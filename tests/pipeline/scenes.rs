//! VBSPC on each scenario class, sparse passes and noise alone, independent of the thread count.

use super::*;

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
