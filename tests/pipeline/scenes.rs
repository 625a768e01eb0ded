//! VBSPC on each scenario class, sparse passes and noise alone, independent of the thread count.

use super::*;

#[test]
fn each_scenario_class_is_found() {
    // Bounds sit below what the detector reaches on these seeds (see the README's table), so a
    // regression fails while seed noise does not.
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
    // up to 0.07 m/s^2, which a quadratic grown over it cannot follow. Each seed holds a stage
    // to its principle (docs/algorithm.md): on seeds 3 and 5 a track grown as a quadratic
    // finds half the target, so the growth must take a cubic term on strong evidence (7.2);
    // seed 18's one cubic follows the target over the pass's first half and then runs on over
    // noise, which must be cut from the track's ends (8.4); seed 14's target comes as two
    // fragments, one whose ends took in noise photons decimetres off, which merge only
    // without the union's gross outliers (9.2).
    // At -25 dB it is beyond the windows' votes and turns faster than the track-before-detect
    // grid follows (sections 10.2 and 13). Seed 2 needs the window of 5.12 s, within the pair
    // budget only where the pairs are counted exactly (3.3); seed 19 a track cut back to its
    // good segments and regrown (9.5); seeds 1 and 22 a track judged without its end segments
    // on noise (8.5). F1 at least 0.9 at -20 dB, 0.8 at -25 dB.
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
    // at least 0.6 on the preset's seeds 3 and 4, the oracle's best band about 0.75. Seed 3's
    // best-scoring chain leaves the target for the pass's last 3 s; only the second turn's
    // chain, smoothed too, follows it to the end (docs/algorithm.md section 10.4).
    for seed in [3, 4] {
        let (f1, n) = f1_of("m30db", Some(seed), &CpuVote);
        assert!(f1 >= 0.6, "m30db seed {seed}: F1 {f1:.3} ({n} targets)");
    }
    // Two targets too faint for the windows (-27 dB, 100 noise photons a pulse): the chain
    // finds one, and the search again without its photons the other (section 10.8): two
    // tracks, F1 at least 0.6.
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
    // seconds, bridged only by the growth's sparse-noise extension (docs/algorithm.md section
    // 7.3) and followed by the squared model (11.2). F1 at least 0.95; noise alone, nothing.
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

/// An input longer than a pass can be at its first window is cut at its gap into passes, each
/// searched: two passes 7 hours apart, at a first window of two pulses (limit 5.8 h).
#[test]
fn an_input_longer_than_a_pass_is_searched_as_passes() {
    let a = simulate(&Scenario::preset("table1").unwrap());
    let later = Scenario {
        seed: 2,
        t_start: 25_200.0,
        ..Scenario::preset("table1").unwrap()
    };
    let b = simulate(&later);
    let mut photons = a.photons.clone();
    for i in 0..b.photons.len() {
        photons.push(b.photons.t[i], b.photons.range[i]);
    }
    let truth: Vec<u32> = a
        .truth
        .iter()
        .chain(&b.truth)
        .map(|&k| u32::from(k != 0))
        .collect();
    let cfg = Config {
        min_pulses: 2.0,
        ..Config::default()
    };
    let ex = extract(&photons, &cfg, &CpuVote).unwrap();
    assert!(
        ex.notes.iter().any(|n| n.contains("searched as 2 passes")),
        "{:?}",
        ex.notes
    );
    assert_eq!(ex.tracks.len(), 2);
    let ours: Vec<u32> = ex.labels.iter().map(|&k| u32::from(k != 0)).collect();
    let f1 = classify(&truth, &ours).f1;
    assert!(f1 >= 0.95, "F1 {f1}");
}
