//! The CLI's contract: flags, errors naming file and line, round trips, streams, CRD, batch, hostile input, atomic writes.

use super::*;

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
        let t = vbspc::io::table::read_targets(&photons, "truth").unwrap();
        classify(&t, &vbspc::io::table::read_targets(l, "target").unwrap()).f1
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
        args.extend(["--backend".into(), "cpu".into(), "--np-out".into()]);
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
    // Agreement with the station's flags: at least 0.95 on every pass with at least 50
    // station-signal records, and on YARL's pass of 40, all signal, and Beacon-C's pass 2 of
    // 47, whose part before a two-minute pause is detrended on its own (docs/algorithm.md
    // section 2.4). `None`: the station flagged nothing (SISL); its records lie on smooth
    // tracks, so nearly all must be found.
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
    // The pass statistics: each MLRS pass's RMS about its trend within a tenth of the
    // station's own (record 50 of its normal-point file, two-way ps), and normal points
    // written for every pass.
    let station_rms_ps = [
        ("7080_STELLA_crd_071220_2128_0.frd", 1, 80.1),
        ("7080_etalon2_crd_20080506_10_00.frd", 1, 125.0),
        ("7080_lageos1_crd_20071202_16_00.frd", 1, 102.6),
        ("beaconc_20070511.frd", 1, 88.4),
        ("beaconc_20070511.frd", 2, 88.7),
        ("beaconc_20070511.frd", 3, 102.2),
    ];
    let header: Vec<&str> = summary.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (file, pass, station) in station_rms_ps {
        let row = rows
            .iter()
            .find(|r| (r[0], r[1]) == (file, &pass.to_string()[..]))
            .unwrap();
        let ours = row[col("rms_m")].parse::<f64>().unwrap() * 2.0 / 299_792_458.0 * 1e12;
        assert!(
            (ours / station - 1.0).abs() < 0.1,
            "{file} {pass}: {ours} ps, station {station}"
        );
        assert!(row[col("normal_points")].parse::<usize>().unwrap() > 0);
    }
    for row in &rows {
        let npt = d.join(format!(
            "{}.{:03}.npt",
            row[0],
            row[1].parse::<usize>().unwrap()
        ));
        let text = std::fs::read_to_string(&npt).unwrap();
        vbspc::io::normal_points::read_crd(&npt, &text).unwrap();
    }
    let labels = d.join("beaconc_20070511.frd.002.labels.csv");
    let first = std::fs::read(&labels).unwrap();
    assert!(first.starts_with(b"t,range,station_flag,line,target,pass,station,object,start\n"));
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
    // Two detections 10^7 pulses apart: two passes, each searched, not an overflow.
    let (mut tg, mut rg) = (
        (0..2000).map(|i| i as f64 * 0.02).collect::<Vec<_>>(),
        uniform(2000, 0.0, 30.0),
    );
    tg.push(2e5);
    rg.push(10.0);
    let ex = run(tg, rg).unwrap();
    assert!(ex.tracks.is_empty());
    assert!(
        ex.notes[0].contains("searched as 2 passes"),
        "{:?}",
        ex.notes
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
