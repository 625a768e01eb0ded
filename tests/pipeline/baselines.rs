//! The baselines, and `compare` beside the paper.

use super::*;

#[test]
fn baselines_find_the_target_and_oc_survives_a_time_bias() {
    let cfg = Config::default();
    let sc = Scenario::preset("table1").unwrap();
    let sim = simulate(&sc);
    // A 2 s bias moves the signal's O-C residual by about a metre over the pass: as published,
    // O-C takes only the peak bins' photons, and loses the signal the drift moves out of them
    // (the paper: it "is unable to deal with" a prediction's deviation); VBSPC's back end grows
    // the seed back along the track.
    for bias in [0.0, 2.0] {
        let biased = Scenario {
            time_bias: bias,
            ..sc.clone()
        };
        let p = Prediction::sampled(0.0, sc.duration, |t| biased.prediction(t).unwrap());
        let f1 = |finish| {
            let ex = extract_oc(&sim.photons, &p, &cfg, finish).unwrap();
            classify(&sim.truth, &ex.labels).f1
        };
        let (published, refined) = (f1(Finish::Published), f1(Finish::Refined));
        assert!(
            refined >= 0.95,
            "O-C refined with a {bias} s bias: F1 {refined}"
        );
        if bias == 0.0 {
            assert!(published >= 0.95, "O-C published, no bias: F1 {published}");
        } else {
            assert!(
                published < refined,
                "O-C with a {bias} s bias: {published} >= {refined}"
            );
        }
    }
    let hough = |finish| extract_hough(&sim.photons, &cfg, (16 << 20, &CpuHough), finish).unwrap();
    let refined = hough(Finish::Refined);
    let s = classify(&sim.truth, &refined.labels);
    assert!(s.f1 >= 0.95, "Hough refined: F1 {}", s.f1);
    assert!(
        refined.notes[0].starts_with("Hough grid"),
        "{:?}",
        refined.notes
    );
    // As published, the peak cell's band holds the signal and the noise that shares it: the
    // paper's pattern, recall as high and precision lower.
    let published = classify(&sim.truth, &hough(Finish::Published).labels);
    assert!(
        published.recall >= 0.95,
        "Hough published: recall {}",
        published.recall
    );
    assert!(
        published.precision < s.precision,
        "{published:?} against {s:?}"
    );
    let noise = simulate(&Scenario::preset("noise").unwrap());
    for finish in [Finish::Published, Finish::Refined] {
        let ex = extract_hough(&noise.photons, &cfg, (16 << 20, &CpuHough), finish).unwrap();
        assert!(
            ex.tracks.is_empty(),
            "Hough ({finish:?}) found a target in noise"
        );
    }
}

#[test]
fn compare_lists_every_method_beside_the_paper() {
    let d = scratch("compare");
    let (csv, fig) = (d.join("compare.csv"), d.join("compare.svg"));
    let o = bin()
        .args([
            "compare",
            "--runs",
            "1",
            "--refine",
            "--csv",
            csv.to_str().unwrap(),
        ])
        .args(["--figure", fig.to_str().unwrap()])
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
    let mut want = vec![
        "O-C (cpu)",
        "Hough 8 MiB (cpu)",
        "Hough 64 MiB (cpu)",
        "O-C + VBSPC back end (cpu)",
        "Hough 64 MiB + VBSPC back end (cpu)",
        "VBSPC (cpu)",
    ];
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        want.extend(["Hough 64 MiB (gpu)", "VBSPC (gpu)"]);
    }
    for m in &want {
        assert!(methods.contains(m), "{m} missing from {methods:?}");
    }
    let field = |m: &str, k: usize| -> f64 {
        let r = rows
            .iter()
            .find(|r| r.starts_with(&format!("{m},")))
            .unwrap();
        r.split(',').nth(k).unwrap().parse().unwrap()
    };
    // VBSPC, O-C (given the prediction) and every refined row find the target; Hough as
    // published takes the noise in its band, the coarser grid more of it.
    for m in [
        "VBSPC (cpu)",
        "O-C (cpu)",
        "O-C + VBSPC back end (cpu)",
        "Hough 64 MiB + VBSPC back end (cpu)",
    ] {
        assert!(field(m, 4) >= 0.9, "{m}: F1 {}", field(m, 4));
    }
    assert!(field("Hough 64 MiB (cpu)", 1) >= 0.9);
    assert!(field("Hough 8 MiB (cpu)", 3) < field("Hough 64 MiB (cpu)", 3));
    assert!(field("Hough 64 MiB (cpu)", 3) < field("VBSPC (cpu)", 3));
    let svg = std::fs::read_to_string(&fig).unwrap();
    for m in &want {
        assert!(svg.contains(m), "the figure lacks {m}");
    }
    assert!(svg.contains("time per pass (ms, log scale)"));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("paper:") && table.contains("Hough grid"),
        "{table}"
    );
}
