//! The baselines, and `compare` beside the paper.

use super::*;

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
