//! Normal points against the stations' own, for the same passes, and their files.

use super::*;
use vbspc::io::normal_points::{read_crd, NpRecord};

const C: f64 = 299_792_458.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// `vbspc extract INPUT -o DIR/LABELS --np-out NP`, which must succeed; NP's text.
fn normal_points_of(input: &Path, labels: &Path, np: &Path) -> String {
    let out = extract_cli(input, labels, &["--np-out", np.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(np).unwrap()
}

/// Each station normal point (of at least 3 returns) with ours of the same bin.
fn matched(station: &[NpRecord], ours: &[NpRecord]) -> Vec<(NpRecord, NpRecord)> {
    station
        .iter()
        .filter(|s| s.returns >= 3)
        .map(|s| {
            let cell = (s.sod / s.window).floor();
            let o = ours
                .iter()
                .filter(|o| (o.sod / s.window).floor() == cell)
                .min_by(|a, b| (a.sod - s.sod).abs().total_cmp(&(b.sod - s.sod).abs()))
                .unwrap_or_else(|| panic!("no normal point of ours in the bin of {}", s.sod));
            (s.clone(), o.clone())
        })
        .collect()
}

#[test]
fn normal_points_of_the_station_files_agree_with_the_stations() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = scratch("np-station");
    for name in [
        "7080_lageos1_crd_20071202_16_00",
        "7080_etalon2_crd_20080506_10_00",
        "7080_STELLA_crd_071220_2128_0",
        "beaconc_20070511",
    ] {
        let frd = root.join(format!("data/crd/{name}.frd"));
        let npt = dir.join(format!("{name}.npt"));
        let text = normal_points_of(&frd, &dir.join("labels.csv"), &npt);
        // The file reads back as CRD of the input's version (v1 layout: MLRS writes 0).
        let ours = read_crd(&npt, &text).unwrap();
        let station_path = root.join(format!("data/npt/{name}.npt"));
        let station_text =
            String::from_utf8_lossy(&std::fs::read(&station_path).unwrap()).into_owned();
        let station = read_crd(&station_path, &station_text).unwrap();
        let pairs = matched(&station, &ours);
        let same_epoch: Vec<&(NpRecord, NpRecord)> = pairs
            .iter()
            .filter(|(s, o)| (s.sod - o.sod).abs() < 1e-6)
            .collect();
        let mm = |(s, o): &&(NpRecord, NpRecord)| (o.tof - s.tof).abs() * C / 2.0 * 1e3;
        for p in same_epoch.iter().filter(|(s, _)| s.returns >= 20) {
            assert!(mm(p) <= 3.0, "{name} {}: {} mm", p.0.sod, mm(p));
        }
        // Both trends are estimates: on Stella's 151 returns the two agree to 1.2 mm.
        let med = median(same_epoch.iter().map(mm).collect());
        assert!(med <= 1.25, "{name}: median {med} mm");
        let count = median(
            pairs
                .iter()
                .map(|(s, o)| o.returns as f64 / s.returns as f64)
                .collect(),
        );
        let rms = median(pairs.iter().map(|(s, o)| o.rms_ps / s.rms_ps).collect());
        assert!(
            (0.95..=1.05).contains(&count),
            "{name}: count ratio {count}"
        );
        assert!((0.9..=1.1).contains(&rms), "{name}: rms ratio {rms}");
        // Ours has the v1 layout exactly (12 fields after the id), H4 says normal points, and
        // each pass closes with a record 50.
        for l in text.lines().filter(|l| l.starts_with("11 ")) {
            assert_eq!(l.split_ascii_whitespace().count(), 13, "{l}");
        }
        assert!(
            text.lines()
                .any(|l| l.to_lowercase().starts_with("h4  1")
                    || l.to_lowercase().starts_with("h4 1"))
        );
        assert_eq!(
            text.lines().filter(|l| l.starts_with("50 ")).count(),
            text.lines().filter(|l| l.starts_with("H8")).count()
        );
    }
}

#[test]
fn a_v2_file_gives_v2_normal_points_and_a_table_gives_a_csv() {
    let dir = scratch("np-v2");
    let crd = dir.join("sim.frd");
    for file in [&crd, &dir.join("sim.csv")] {
        let out = bin()
            .args(["simulate", "--preset", "leo", "--seed", "3", "-o"])
            .arg(file)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let npt = dir.join("sim.npt");
    let text = normal_points_of(&crd, &dir.join("l.csv"), &npt);
    assert!(text.starts_with("H1 CRD  2"), "{text}");
    let points = read_crd(&npt, &text).unwrap();
    assert!(!points.is_empty());
    // The same photons as a table: the same points, the range in metres.
    let csv = normal_points_of(
        &dir.join("sim.csv"),
        &dir.join("l2.csv"),
        &dir.join("np.csv"),
    );
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], vbspc::io::normal_points::CSV_HEADER);
    assert_eq!(rows.len() - 1, points.len());
    // A table has no headers to give a CRD normal-point file: a usage error, nothing written.
    let bad = dir.join("np.npt");
    let out = extract_cli(
        &dir.join("sim.csv"),
        &dir.join("l3.csv"),
        &["--np-out", bad.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".csv"));
    assert!(!bad.exists() && !dir.join("l3.csv").exists());
}

#[test]
fn every_output_of_a_crd_file_names_its_pass() {
    let dir = scratch("pass-id");
    let frd = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/jason2_20180105.frd");
    let (labels, traj) = (dir.join("l.csv"), dir.join("t.json"));
    let out = extract_cli(&frd, &labels, &["--trajectories", traj.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = vbspc::io::output::Trajectories::read(&traj).unwrap();
    // Targets 8 and 9 cover the same seconds of day on different days: their passes say so.
    let start = |id: u32| {
        let target = t.targets.iter().find(|x| x.id == id).unwrap();
        target.pass.clone().unwrap()
    };
    let (a, b) = (start(8), start(9));
    assert_eq!((a.index, b.index), (8, 9));
    assert_ne!(a.start[..10], b.start[..10], "{a:?} {b:?}");
    // Each labelled row carries its pass: index, station, object and start.
    let text = std::fs::read_to_string(&labels).unwrap();
    let mut rows = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>());
    let first = rows.next().unwrap();
    assert_eq!(&first[5..], &["1", "SISL", "jason2", "2017-12-13 03:04:45"]);
    assert_eq!(rows.last().unwrap()[5], "18");
}

#[test]
fn a_pass_of_a_crd_file_is_plotted_as_its_residuals() {
    let dir = scratch("residuals");
    let frd = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/beaconc_20070511.frd");
    let labels = dir.join("l.csv");
    let out = extract_cli(&frd, &labels, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fig = dir.join("r.svg");
    let plot = |extra: &[&str]| {
        bin()
            .arg("plot")
            .arg(&labels)
            .args(["--residuals", "-o"])
            .arg(&fig)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = plot(&["--pass", "3"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&fig).unwrap();
    for text in [
        "pass 3, MDOL Beacon-C 2007-05-11 23:39:46",
        "normal points",
        "range minus the pass trend (m)",
    ] {
        assert!(svg.contains(text), "the figure lacks '{text}'");
    }
    let out = plot(&["--pass", "4"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("passes 1 to 3"));
}
