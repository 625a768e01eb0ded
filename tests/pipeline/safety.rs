//! Safe on the only copy of a night's data: no output overwrites an input or another output,
//! a failed run leaves no output, bad values are named, real CRD files as peers name them are
//! read, and the conventions (`-`, `-q`, exit codes, closed pipes) are the usual ones.

use super::*;

/// Runs `vbspc ARGS` in `dir`: exit code (`None`: killed by a signal), stdout, stderr.
fn run_in(dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let o = bin().current_dir(dir).args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn crd_copy(dir: &Path, name: &str) -> PathBuf {
    let src =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/7080_STELLA_crd_071220_2128_0.frd");
    let p = dir.join(name);
    std::fs::copy(src, &p).unwrap();
    p
}

#[test]
fn no_output_overwrites_an_input_or_another_output() {
    let d = scratch("clash");
    let input = crd_copy(&d, "same.frd");
    let before = std::fs::read(&input).unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["-o", "same.frd"], "--output would overwrite the input"),
        (
            &["-o", "l.csv", "--trajectories", "l.csv"],
            "--trajectories and --output name the same file",
        ),
        (
            &["-o", "l.csv", "--crd-out", "./same.frd"],
            "--crd-out would overwrite the input",
        ),
        (
            &["-o", "-", "--trajectories", "-"],
            "name standard output (-) together",
        ),
    ];
    for (extra, message) in cases {
        let mut args = vec!["extract", "same.frd", "--backend", "cpu"];
        args.extend_from_slice(extra);
        let (code, _, err) = run_in(&d, &args);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains(message), "{extra:?}: {err}");
        assert_eq!(
            std::fs::read(&input).unwrap(),
            before,
            "{extra:?}: the input changed"
        );
        assert_eq!(names(&d), ["same.frd"], "{extra:?}: files left");
    }
    // A hard link to the input is the input.
    std::fs::hard_link(&input, d.join("link.csv")).unwrap();
    let (code, _, err) = run_in(
        &d,
        &["extract", "same.frd", "-o", "link.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn a_failed_run_leaves_no_output_behind() {
    let d = scratch("leftover");
    let full = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/7080_lageos1_crd_20071202_16_00.frd"),
    )
    .unwrap();
    // Cut mid-record and read leniently: the re-flagged copy follows the lenient read (the cut
    // record keeps its bytes). Its folder missing, the run fails after writing the labels and
    // trajectories, and takes them back.
    write(&d, "trunc.frd", &full[..9000]);
    let (code, _, err) = run_in(
        &d,
        &[
            "extract",
            "trunc.frd",
            "--lenient",
            "--crd-out",
            "gone/o.frd",
            "-o",
            "l.csv",
            "--trajectories",
            "t.json",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("gone") && err.contains("does not exist"),
        "{err}"
    );
    assert_eq!(names(&d), ["trunc.frd"], "outputs left: {err}");
    let (code, _, err) = run_in(
        &d,
        &[
            "-q",
            "extract",
            "trunc.frd",
            "--lenient",
            "--crd-out",
            "o.frd",
            "-o",
            "l.csv",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::read(d.join("o.frd")).unwrap().len(), 9000);
    for f in ["o.frd", "l.csv"] {
        std::fs::remove_file(d.join(f)).unwrap();
    }
    // Trajectories into a folder that does not exist: the labels written before go too.
    crd_copy(&d, "ok.frd");
    let (code, _, err) = run_in(
        &d,
        &[
            "extract",
            "ok.frd",
            "-o",
            "l.csv",
            "--trajectories",
            "nowhere/t.json",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("nowhere") && err.contains("does not exist"),
        "{err}"
    );
    assert_eq!(names(&d), ["ok.frd", "trunc.frd"]);
}

#[test]
fn bad_study_specs_and_memory_budgets_are_named_not_panics_or_hangs() {
    let d = scratch("bad-study");
    let cases = [
        ("sweep = []\n", "at least one [[sweep]]"),
        (
            "[[sweep]]\nparameter = \"max_degree\"\nvalues = [-1]\n",
            "max_degree must be 1 to 5, not -1",
        ),
        (
            "[[sweep]]\nparameter = \"max_degree\"\nvalues = [50]\n",
            "max_degree (--max-degree) must be 1 to 5",
        ),
        (
            "[[sweep]]\nparameter = \"window\"\nvalues = [-1.0]\n",
            "window (--window) must be",
        ),
    ];
    for (k, (sweep, message)) in cases.iter().enumerate() {
        let name = format!("s{k}.toml");
        write(
            &d,
            &name,
            &format!("seed = 1\nruns = 2\npreset = \"table1\"\n{sweep}"),
        );
        let (code, _, err) = run_in(&d, &["study", &name, "--out", "out"]);
        assert_eq!(code, Some(1), "{sweep}: {err}");
        assert!(err.contains(message), "{sweep}: {err}");
    }
    // More memory than any machine has is refused before anything is allocated.
    crd_copy(&d, "in.frd");
    let (code, _, err) = run_in(
        &d,
        &[
            "extract",
            "in.frd",
            "-o",
            "l.csv",
            "--method",
            "hough",
            "--hough-memory",
            "9000000",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("more than this machine has available"),
        "{err}"
    );
}

#[test]
fn crd_files_as_peers_and_data_centres_name_and_write_them_are_read() {
    let d = scratch("crd-peers");
    let stella = crd_copy(&d, "stella.frd");
    let text = std::fs::read_to_string(&stella).unwrap();
    // User-defined records 90-99 are passed over, as the specification asks.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(3, "91 a station's own record 1 2 3");
    write(&d, "user.frd", &(lines.join("\n") + "\n"));
    let (code, _, err) = run_in(
        &d,
        &["extract", "user.frd", "-o", "u.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(0), "{err}");
    // Told by content, whatever the name: `.v2C`, `.txt`.
    for name in ["stella.v2C", "stella.txt"] {
        std::fs::copy(&stella, d.join(name)).unwrap();
        let (code, _, err) = run_in(&d, &["extract", name, "-o", "x.csv", "--backend", "cpu"]);
        assert_eq!(code, Some(0), "{name}: {err}");
        let labels = std::fs::read_to_string(d.join("x.csv")).unwrap();
        assert!(
            labels.starts_with("t,range,station_flag,line,target,pass,station,object,start\n"),
            "{name}"
        );
        assert_eq!(labels.lines().count(), 237, "{name}");
    }
    // Not full-rate CRD: named as what they are.
    write(
        &d,
        "pred.frd",
        "H1 CPF  2  JAX 2018 01 05 12  1 lageos1\n10 0 0 0 0\n",
    );
    let (code, _, err) = run_in(
        &d,
        &["extract", "pred.frd", "-o", "p.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(1));
    assert!(err.contains("CPF prediction file"), "{err}");
    let npt =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/npt/7080_STELLA_crd_071220_2128_0.npt");
    let (code, _, err) = run_in(
        &d,
        &[
            "extract",
            npt.to_str().unwrap(),
            "-o",
            "n.csv",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(1));
    assert!(err.contains("normal points (record 11)"), "{err}");
}

#[test]
fn batch_resumes_only_its_own_settings_and_summarises_every_pass() {
    let d = scratch("batch-settings");
    let archive = d.join("archive/2007");
    std::fs::create_dir_all(&archive).unwrap();
    crd_copy(&archive, "STELLA.FRD");
    let beacon = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/beaconc_20070511.frd");
    std::fs::copy(&beacon, d.join("archive/beacon.frd")).unwrap();
    // A folder is searched recursively, extensions in any case.
    let (code, _, err) = run_in(&d, &["batch", "archive", "-o", "out", "--backend", "cpu"]);
    assert_eq!(code, Some(0), "{err}");
    let summary = std::fs::read_to_string(d.join("out/summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 1 + 4, "{summary}");
    // Other settings into the same folder: refused, nothing changed.
    for other in [&["--method", "hough"][..], &["--jitter", "0.5"][..]] {
        let mut args = vec!["batch", "archive", "-o", "out", "--backend", "cpu"];
        args.extend_from_slice(other);
        let (code, _, err) = run_in(&d, &args);
        assert_eq!(code, Some(2), "{other:?}: {err}");
        assert!(
            err.contains("other settings") && err.contains("--force"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(d.join("out/summary.csv")).unwrap(),
            summary
        );
    }
    // One file again, with the same settings: resumed, and the summary still has every pass.
    let (code, _, err) = run_in(
        &d,
        &[
            "batch",
            "archive/beacon.frd",
            "-o",
            "out",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("3 resumed"), "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("out/summary.csv")).unwrap(),
        summary
    );
}

#[test]
fn score_checks_the_rows_it_scores_and_scores_crd_labels_against_the_station() {
    let d = scratch("score-rows");
    let (code, _, err) = run_in(&d, &["simulate", "--preset", "table1", "-o", "ph.csv"]);
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = run_in(
        &d,
        &["extract", "ph.csv", "-o", "lab.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(0), "{err}");
    let labels = std::fs::read_to_string(d.join("lab.csv")).unwrap();
    let mut rows: Vec<&str> = labels.lines().collect();
    rows.swap(5, 900);
    write(&d, "shuffled.csv", &(rows.join("\n") + "\n"));
    let (code, out, err) = run_in(&d, &["score", "ph.csv", "shuffled.csv"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        err.contains("shuffled.csv:6: field 't'") && err.contains("another order"),
        "{err}"
    );
    crd_copy(&d, "stella.frd");
    let (code, _, err) = run_in(
        &d,
        &["extract", "stella.frd", "-o", "s.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(0), "{err}");
    let (code, out, err) = run_in(&d, &["score", "stella.frd", "s.csv"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("station's filter flags") && out.contains("F1 0.99"),
        "{out}"
    );
}

#[test]
fn the_conventions_a_user_can_guess() {
    let d = scratch("conventions");
    crd_copy(&d, "in.frd");
    // `-` is standard output for the trajectories too; no file named `-` appears.
    let (code, out, err) = run_in(
        &d,
        &[
            "extract",
            "in.frd",
            "-o",
            "l.csv",
            "--trajectories",
            "-",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.starts_with("{\n  \"targets\""), "{out}");
    assert!(!d.join("-").exists());
    // -q: no notices.
    let (code, _, err) = run_in(&d, &["-q", "extract", "in.frd", "-o", "l.csv"]);
    assert_eq!(code, Some(0));
    assert_eq!(err, "", "notices under -q");
    // Exit status: 2 for usage, 1 for data.
    let (code, _, _) = run_in(
        &d,
        &["extract", "in.frd", "-o", "l.csv", "--max-degree", "9"],
    );
    assert_eq!(code, Some(2));
    write(&d, "bad.csv", "t,range\n1,abc\n");
    let (code, _, err) = run_in(
        &d,
        &["extract", "bad.csv", "-o", "b.csv", "--backend", "cpu"],
    );
    assert_eq!(code, Some(1), "{err}");
    // A closed pipe ends the program quietly.
    let mut child = bin()
        .current_dir(&d)
        .args([
            "simulate",
            "--preset",
            "night",
            "--duration",
            "60",
            "-o",
            "-",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    use std::io::Read;
    child
        .stdout
        .as_mut()
        .unwrap()
        .read_exact(&mut first)
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("Broken pipe") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn a_sharded_batch_merges_to_the_unsharded_folder() {
    let d = scratch("batch-shards");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd");
    let data = data.to_str().unwrap();
    let (code, _, err) = run_in(
        &d,
        &["-q", "batch", data, "-o", "single", "--backend", "cpu"],
    );
    assert_eq!(code, Some(0), "{err}");
    let mut dirs = Vec::new();
    for i in 0..3 {
        let dir = format!("s{i}");
        let shard = format!("{i}/3");
        let (code, _, err) = run_in(
            &d,
            &[
                "-q",
                "batch",
                data,
                "-o",
                &dir,
                "--shard",
                &shard,
                "--backend",
                "cpu",
            ],
        );
        assert_eq!(code, Some(0), "{err}");
        dirs.push(dir);
    }
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["-o", "merged"]);
    let (code, _, err) = run_in(&d, &args);
    assert_eq!(code, Some(0), "{err}");
    // Every file but the wall times, byte for byte; each shard did part of the work.
    let timed = |n: &str| n == "times.csv" || n.ends_with(".seconds");
    let files: Vec<String> = names(&d.join("single"))
        .into_iter()
        .filter(|n| !timed(n))
        .collect();
    assert_eq!(
        files,
        names(&d.join("merged"))
            .into_iter()
            .filter(|n| !timed(n))
            .collect::<Vec<_>>()
    );
    for f in &files {
        let read = |dir: &str| std::fs::read(d.join(dir).join(f)).unwrap();
        assert_eq!(read("single"), read("merged"), "{f} differs");
    }
    for dir in &dirs {
        assert!(
            names(&d.join(dir)).len() < files.len(),
            "{dir} did every pass"
        );
    }
}

#[test]
fn crd_flags_are_rewritten_in_place_with_a_backup_or_into_a_folder_and_crd_reads_from_stdin() {
    let d = scratch("crd-rewrite");
    let input = crd_copy(&d, "s.frd");
    let original = std::fs::read(&input).unwrap();
    let in_place = [
        "-q",
        "extract",
        "s.frd",
        "-o",
        "l.csv",
        "--in-place",
        "--backend",
        "cpu",
    ];
    let (code, _, err) = run_in(&d, &in_place);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        std::fs::read(d.join("s.frd.bak")).unwrap(),
        original,
        "the backup is the original"
    );
    let rewritten = std::fs::read(&input).unwrap();
    assert_eq!(rewritten.len(), original.len());
    // A second run would overwrite the backup: refused, nothing touched.
    let (code, _, err) = run_in(&d, &in_place);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), rewritten);
    // CRD on standard input, told by content; `--format csv` forces the other reader.
    let stdin_run = |extra: &[&str]| {
        let mut child = bin()
            .current_dir(&d)
            .args(["-q", "extract", "-", "-o", "stdin.csv", "--backend", "cpu"])
            .args(extra)
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        child.stdin.take().unwrap().write_all(&original).unwrap();
        child.wait_with_output().unwrap()
    };
    let o = stdin_run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let labels = std::fs::read_to_string(d.join("stdin.csv")).unwrap();
    assert!(labels.starts_with("t,range,station_flag,line,target,pass,station,object,start\n"));
    assert!(!stdin_run(&["--format", "csv"]).status.success());
    // batch --crd-out: a re-flagged copy of each file in a folder of its own.
    let (code, _, err) = run_in(
        &d,
        &[
            "-q",
            "batch",
            "s.frd.bak",
            "-o",
            "b",
            "--crd-out",
            "flagged",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        std::fs::read(d.join("flagged/s.frd.bak")).unwrap(),
        rewritten
    );
}
