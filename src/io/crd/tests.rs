use super::*;

fn p() -> &'static Path {
    Path::new("t.frd")
}

const V1: &str =
    "h1 CRD  1 2007 12  2 16\nh2 MDOL 7080 24 19 4\nh3 LAGEOS1 7603901 1155 8820 0 1\n\
h4  0 2007 12  2 16  0  8 2007 12  2 16 17 10  0 0 0 0 1 0 2 0\nc0 0 532.000 std ml1 ham mt1\n\
20 57607.000  804.63 280.56   66 0\n10 57608.443738296082 0.039894074964 std 2 2 0 0 0\n\
30 57608.443 130.0426 81.3779 0 1 1\n10 57610.944803194121 0.039895573081 std 2 1 0 0\nh8\nh9\n";

const V2: &str =
    "H1 CRD  2 2018  1  5  3\nH2 GODL 7105 1 1 3 ILRS\nH3 jason2 803201 1025 33105 0 1\n\
H4  0 2018  1  5  2 16 18 2018  1  5  2 30  0  0 0 0 0 1 0 2 0\n00 a comment\nC0 0 532.000 std\n\
10 8178.8005618 0.0148 std 2 0 0 0 na na\n10 8179.0 0.0149 std 2 2 0 0 10 na\nH8\n\
H4  0 2018  1  5  4  8 50 2018  1  5  4 20  0  0 0 0 0 1 0 2 0\nH8\nH9\n";

#[test]
fn v1_lower_case() {
    let (f, w) = parse(p(), V1, false).unwrap();
    assert_eq!((f.version, w, f.passes.len()), (1, 0, 1));
    let ps = &f.passes[0];
    assert_eq!(
        (ps.station.as_str(), ps.target.as_str()),
        ("MDOL", "LAGEOS1")
    );
    assert_eq!(ps.start, "2007-12-02 16:00:08");
    assert_eq!(ps.t, vec![57_608.443_738_296_08, 57_610.944_803_194_12]);
    assert!((ps.range[0] - C * 0.039894074964 / 2.0).abs() < 1e-9);
    assert_eq!((ps.flag.clone(), ps.line.clone()), (vec![2, 1], vec![7, 9]));
}

#[test]
fn v2_upper_case_and_empty_pass() {
    let (f, _) = parse(p(), V2, false).unwrap();
    assert_eq!((f.version, f.passes.len()), (2, 2));
    let a = &f.passes[0];
    assert_eq!(
        (a.station.as_str(), a.target.as_str(), a.start.as_str()),
        ("GODL", "jason2", "2018-01-05 02:16:18")
    );
    assert_eq!((a.flag.clone(), a.line.clone()), (vec![0, 2], vec![7, 8]));
    let b = &f.passes[1];
    assert_eq!(b.start, "2018-01-05 04:08:50");
    assert!(b.t.is_empty() && b.range.is_empty() && b.flag.is_empty() && b.line.is_empty());
}

#[test]
fn records_outside_h4_get_a_question_mark_pass() {
    let text = "h1 CRD 2 2020 1 1 0\n10 5.0 0.01 std 2 2 0 0 0\nh4 0 2020 1 1 0 0 10 2020 1 1 0 5 0 0 0 0 0 1 0 2 0\n\
10 11.0 0.01 std 2 1 0 0 0\nh8\n10 12.0 0.01 std 2 0 0 0 0\n";
    let (f, _) = parse(p(), text, false).unwrap();
    let starts: Vec<_> = f
        .passes
        .iter()
        .map(|q| (q.start.as_str(), q.t.len()))
        .collect();
    assert_eq!(starts, vec![("?", 1), ("2020-01-01 00:00:10", 1), ("?", 1)]);
    assert_eq!(f.passes[0].station, "?");
}

#[test]
fn midnight_wrap() {
    let text =
        "h4 0 2020 1 1 23 59 58 2020 1 2 0 5 0 0 0 0 0 1 0 2 0\n10 86399.5 0.01 std 2 2 0 0\n\
10 0.5 0.01 std 2 2 0 0\n10 1.5 0.01 std 2 2 0 0\nh8\n\
h4 0 2020 1 1 23 59 59 2020 1 2 0 5 0 0 0 0 0 1 0 2 0\n10 0.25 0.01 std 2 2 0 0\nh8\n";
    let (f, _) = parse(p(), text, false).unwrap();
    assert_eq!(f.passes[0].t, vec![86399.5, 86400.5, 86401.5]);
    // The wrap is also seen against H4's start, before any record.
    assert_eq!(f.passes[1].t, vec![86400.25]);
    // Truncated file (no h8/h9): the last pass ends at EOF.
    let (g, _) = parse(p(), &text[..text.len() - 3], false).unwrap();
    assert_eq!(g.passes.len(), 2);
}

#[test]
fn crlf_and_bom() {
    let text = format!("\u{feff}{}", V1.replace('\n', "\r\n"));
    let (f, _) = parse(p(), &text, false).unwrap();
    assert_eq!(f, parse(p(), V1, false).unwrap().0);
    let out = rewrite_flags(p(), &text, &[0, 0]).unwrap();
    assert!(out.starts_with('\u{feff}') && out.contains("0.039894074964 std 2 0 0 0 0\r\n"));
}

fn expect_err(text: &str, line: usize, field: &str) {
    let Err(e) = parse(p(), text, false) else {
        panic!("should fail")
    };
    assert_eq!(
        (e.line, e.field.as_deref()),
        (Some(line), Some(field)),
        "{e}"
    );
    let shown = e.to_string();
    assert!(
        shown.contains(&format!(":{line}")) && shown.contains(field),
        "{shown}"
    );
    // Lenient: the same record is a counted warning.
    let (_, w) = parse(p(), text, true).unwrap();
    assert_eq!(w, 1);
}

#[test]
fn range_record_errors() {
    let h = "h1 CRD 1 2020 1 1 0\nh4 0 2020 1 1 0 0 0 2020 1 1 1 0 0 0 0 0 0 1 0 2 0\n";
    let cases = [
        ("10\n", "seconds_of_day"),
        ("10 na 0.01 std 2 2\n", "seconds_of_day"),
        ("10 NaN 0.01 std 2 2\n", "seconds_of_day"),
        ("10 -1 0.01 std 2 2\n", "seconds_of_day"),
        ("10 5.0\n", "time_of_flight"),
        ("10 5.0 abc std 2 2\n", "time_of_flight"),
        ("10 5.0 inf std 2 2\n", "time_of_flight"),
        ("10 5.0 0 std 2 2\n", "time_of_flight"),
        ("10 5.0 -0.01 std 2 2\n", "time_of_flight"),
        ("10 5.0 0.01 std 2\n", "filter_flag"),
        ("10 5.0 0.01 std 2 x 0\n", "filter_flag"),
        ("10 5.0 0.01 std 2 7 0\n", "filter_flag"),
        ("zz 1 2 3\n", "record_id"),
        ("h4 0 2020 1 1 0 0\n", "start"),
    ];
    for (rec, field) in cases {
        expect_err(
            &format!("{h}10 1.0 0.01 std 2 2 0 0 0\n{rec}h8\n"),
            4,
            field,
        );
    }
}

#[test]
fn lenient_keeps_the_rest() {
    let text = format!("{}zz junk\n", V1.replace("h8\n", "h8\nxx\n"));
    let (f, w) = parse(p(), &text, true).unwrap();
    assert_eq!((w, f.passes[0].t.len()), (2, 2));
}

#[test]
fn empty_and_non_crd() {
    for text in ["", "  \n\r\n", "\u{feff}"] {
        assert!(parse(p(), text, true).is_err());
    }
    assert_eq!(
        parse(p(), "hello world\n", false).err().unwrap().line,
        Some(1)
    );
    let e = parse(p(), "hello world\nfoo\n", true).err().unwrap();
    assert!(e.line.is_none() && e.message.contains("no CRD records"));
}

#[test]
fn rewrite_round_trip() {
    for text in [
        V1.to_string(),
        V2.replace('\n', "\r\n"),
        V1.replace(" 2 2 0 0 0", " 2 02 0 0 0"),
    ] {
        let n: usize = parse(p(), &text, false)
            .unwrap()
            .0
            .passes
            .iter()
            .map(|q| q.flag.len())
            .sum();
        let flags: Vec<u8> = (0..n).map(|k| (k % 3) as u8).collect();
        let out = rewrite_flags(p(), &text, &flags).unwrap();
        let got: Vec<u8> = parse(p(), &out, false)
            .unwrap()
            .0
            .passes
            .iter()
            .flat_map(|q| q.flag.clone())
            .collect();
        assert_eq!(got, flags);
        assert_eq!(out.len(), text.len());
        let changed = out
            .bytes()
            .zip(text.bytes())
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed <= n);
        assert_eq!(
            rewrite_flags(p(), &out, &vec![2; n]).unwrap().len(),
            text.len()
        );
    }
    assert!(rewrite_flags(p(), V1, &[2]).is_err());
    assert!(rewrite_flags(p(), V1, &[2, 3]).is_err());
    assert!(rewrite_flags(p(), &V1.replace("h8", "zz"), &[2, 2]).is_err());
}

#[test]
fn never_panics_on_prefixes_and_junk() {
    let text = format!("\u{feff}{}", V2.replace('\n', "\r\n"));
    for end in (0..=text.len()).filter(|&e| text.is_char_boundary(e)) {
        for lenient in [false, true] {
            let _ = parse(p(), &text[..end], lenient);
        }
        let _ = rewrite_flags(p(), &text[..end], &[2]);
    }
    for junk in [
        "10 1e400 1e-400 std 2 2",
        "h4",
        "h1",
        "h1 CRD -5",
        "10 1 1 1 1 255",
        "\u{e9}\u{e9} 10 h4",
        "10 1 1 \u{e9} 2 2",
    ] {
        let _ = parse(p(), junk, true);
        let _ = parse(p(), junk, false);
    }
}

#[test]
fn streaming_gives_the_passes_of_a_whole_read() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd");
    for e in std::fs::read_dir(data).unwrap() {
        let path = e.unwrap().path();
        let (whole, _) = read(&path, false).unwrap();
        let mut streamed = Vec::new();
        for_each_pass(&path, false, |p, _| {
            streamed.push(p);
            Ok(())
        })
        .unwrap();
        assert_eq!(streamed, whole.passes, "{}", path.display());
    }
}

#[test]
fn paths() {
    assert!(
        is_crd_path(Path::new("a/b.FRD"))
            && is_crd_path(Path::new("x.fr2"))
            && is_crd_path(Path::new("x.crd"))
    );
    assert!(!is_crd_path(Path::new("x.csv")) && !is_crd_path(Path::new("frd")));
}

#[test]
fn real_lageos1_file() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/crd/7080_lageos1_crd_20071202_16_00.frd"
    ));
    let (f, w) = read(path, false).unwrap();
    assert_eq!((w, f.passes.len()), (0, 1));
    let ps = &f.passes[0];
    assert_eq!(
        (ps.station.as_str(), ps.start.as_str()),
        ("MDOL", "2007-12-02 16:00:08")
    );
    assert_eq!(ps.flag.len(), 728);
    assert_eq!(ps.flag.iter().filter(|&&x| x == 2).count(), 655);
    assert!(ps.t.windows(2).all(|w| w[1] >= w[0]));
    // LAGEOS sits at about 6000 km slant range.
    assert!(ps.range.iter().all(|&r| (5.0e6..8.0e6).contains(&r)));
}

/// Every record type of CRD v2.01 in one file: headers h1-h5, h8, h9; configuration c0-c7; data
/// 10, 11, 12, 20, 21, 30, 40, 41, 42, 50, 60; comments 00 and user-defined 91-93. Only the range
/// records are kept; every other type is read past.
#[test]
fn every_record_type_of_the_v2_01_specification_is_read() {
    let text = "\
00 every record type, written for this test
h1 CRD 2 2024 6 1 12
h2 TEST 7000 10 1 4 ILRS
h3 target 9999901 9999 99999 0 1 1
h4 0 2024 6 1 11 0 0 2024 6 1 11 10 0 0 0 0 0 0 0 2 0
h5 1 24 060111 prov 1
c0 0 532.000 std ml mcp mt clk sw met cal
c1 0 ml Nd-Yag 1064.00 10.00 100.00 50.0 na 1
c2 0 mcp spad 532.000 20.0 3.0 1.0 unknown na 0.00 na 0.0 none 5 10 1
c3 0 mt event event ET na 0.0
c4 0 clk 0.000 0.00 0.0 0.00 0.0 0 0 0
c5 0 sw tracker 1.0 reduce 1.0
c6 0 met gauge p1 1 gauge t1 1 gauge h1 1
c7 0 cal target na na 0 80 crdcal 1.0
91 a station's record 1 2 3
20 39600.000 1000.00 290.00 50 0
21 39600.000 2.0 90 none 20 na 3 10 290.0
40 39600.000 0 std 10 10 na 100.0 0.0 20.0 0.1 0.1 20.0 3 3 0 3 na
41 39600.000 0 std 10 10 na 100.0 0.0 20.0 0.1 0.1 20.0 3 3 0 1 na
42 39600.100 -0.000000000780 std cal 18.0 3 3 2 0 0 4 na na
30 39600.500 120.0 45.0 0 1 1 na na
12 39600.500 std 0.0 0.0 0.00 0.0 0.0
10 39600.500000 0.006671281903 std 2 2 0 0 na na
10 39601.500000 0.006671300000 std 2 1 0 0 na na
92 39601.500 0.0 0.0
11 39601.000000 0.006671290000 std 2 5 2 30.0 na na na 0.0 0 0.0
93 39601.500 std 0.0 1.0
50 std 30.0 na na na 0
60 na na na 0 0
h8
h9
";
    let (file, warnings) = parse(p(), text, false).unwrap();
    assert_eq!(warnings, 0);
    assert_eq!(file.version, 2);
    assert_eq!(file.passes.len(), 1);
    assert_eq!(file.passes[0].flag, vec![2, 1]);
    assert_eq!(file.passes[0].t, vec![39600.5, 39601.5]);
}
