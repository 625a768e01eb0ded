//! Monte Carlo studies: shards merge to the unsharded bytes and resume.

use super::*;

/// `vbspc study SPEC --out OUT EXTRA...`, which must succeed; its stderr.
fn study_ok(spec: &Path, out: &Path, extra: &[&str]) -> String {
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
}

#[test]
fn a_sharded_study_merges_to_the_unsharded_bytes_and_resumes() {
    let d = scratch("study");
    let spec = write(
        &d,
        "spec.toml",
        "seed = 3\nruns = 3\n[scene]\nduration = 6.0\n[[sweep]]\nparameter = \"window\"\nvalues = [0.2, 0.8]\n[[sweep]]\nparameter = \"ps\"\nvalues = [0.1, 0.2]\n",
    );
    let study = |out: &Path, shard: &str| study_ok(&spec, out, &["--shard", shard]);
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
    // Every file but the wall times (times.csv, and the summary figure that draws them).
    for name in ["runs.csv", "summary.csv", "example.svg", "example.png"] {
        assert_eq!(
            read(&whole, name),
            read(&merged, name),
            "{name} differs after merge"
        );
    }
    // The figures: SVG with the series named, PNG that decodes at the figure's size.
    let svg = String::from_utf8(read(&whole, "summary.svg")).unwrap();
    for series in [
        "F1, ps = 0.1",
        "F1, ps = 0.2",
        "oracle F1, ps = 0.1",
        "wall time, ps = 0.2",
    ] {
        assert!(svg.contains(series), "the figure lacks {series}");
    }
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
    let runs = String::from_utf8(read(&whole, "runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 4 * 3);
    assert!(runs.starts_with(
        "point,window,ps,run,seed,photons,recall,precision,accuracy,f1,oracle_f1,window,pairs\n"
    ));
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

/// On a GPU the runs of a point share dispatches; the votes, so the files, are the same.
#[test]
#[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
fn a_study_on_the_gpu_writes_the_cpu_study_bytes() {
    gpu();
    let d = scratch("study-gpu");
    let spec = write(
        &d,
        "spec.toml",
        "seed = 3\nruns = 3\n[scene]\nduration = 6.0\n[[sweep]]\nparameter = \"window\"\nvalues = [0.2, 0.8]\n",
    );
    let run = |name: &str, backend: &str| {
        let out = d.join(name);
        study_ok(&spec, &out, &["--backend", backend]);
        out
    };
    let (cpu, on_gpu) = (run("cpu", "cpu"), run("gpu", "gpu"));
    for name in ["runs.csv", "summary.csv", "example.png"] {
        let read = |dir: &Path| std::fs::read(dir.join(name)).unwrap();
        assert_eq!(read(&cpu), read(&on_gpu), "{name} differs on the GPU");
    }
}

/// The accuracy-vs-T figure has what it claims: scores against T on a log axis with the
/// oracle's ceiling, the adaptive default at its chosen T, the paper's statement, and the work,
/// which rises with T; `--runs` and `--points` resize the spec.
#[test]
fn a_window_study_shows_the_adaptive_default_the_oracle_and_the_paper() {
    let d = scratch("study-fig8a");
    let out = d.join("out");
    let o = bin()
        .args([
            "study",
            "--builtin",
            "fig8a",
            "--runs",
            "2",
            "--points",
            "3",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let spec = std::fs::read_to_string(out.join("spec.toml")).unwrap();
    assert!(
        spec.contains("runs = 2") && spec.contains("values = [0.02, 0.32, 5.12, \"adaptive\"]"),
        "{spec}"
    );
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let rows: Vec<Vec<&str>> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[3][1], "adaptive");
    let pairs: Vec<f64> = rows[..3]
        .iter()
        .map(|r| r[r.len() - 1].parse().unwrap())
        .collect();
    assert!(
        pairs.windows(2).all(|w| w[0] < w[1]),
        "the work does not rise with T: {pairs:?}"
    );
    let svg = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    for text in [
        "window (s)",
        "oracle F1",
        "adaptive default",
        "paper: recall",
        "wall time",
        "ms a run",
    ] {
        assert!(svg.contains(text), "the figure lacks '{text}'");
    }
    let bad = bin()
        .args(["study", "--builtin", "fig8a", "--points", "1", "--out"])
        .arg(d.join("bad"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
