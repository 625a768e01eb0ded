//! ILRS CRD full-rate reader (v1 and v2) and filter-flag rewriter.
//!
//! Only what signal finding needs is kept: per pass (H4 .. H8) the range records (type 10) as
//! epoch, one-way range, station filter flag and line. Records are split on ASCII whitespace, so
//! CRLF, padding and trailing blanks need no special care. Byte offsets of the flag tokens are
//! kept during the scan so that `rewrite_flags` can change exactly those bytes.

use std::path::Path;

use crate::error::{Error, Result};

/// Speed of light (m/s); one-way range = C * tof / 2 (no atmosphere/delay corrections).
pub const C: f64 = 299_792_458.0;

/// One pass (H4 .. H8) of a CRD full-rate file: its range records as a struct of arrays, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrdPass {
    /// H2 station name (first token after h2), "?" if none.
    pub station: String,
    /// H3 target name, "?" if none.
    pub target: String,
    /// H4 start as "YYYY-MM-DD hh:mm:ss", "?" for records outside an H4 .. H8 block.
    pub start: String,
    /// Epoch: seconds of day of the pass's start day, continuous across midnight.
    pub t: Vec<f64>,
    /// One-way range (m).
    pub range: Vec<f64>,
    /// Station filter flag as read (0 unknown, 1 noise, 2 signal).
    pub flag: Vec<u8>,
    /// 1-based line number of each range record.
    pub line: Vec<u32>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrdFile {
    /// Format version of the first H1 (0 also when there is no H1; the MLRS sample files say 0).
    pub version: u8,
    pub passes: Vec<CrdPass>,
}

/// Writes the header records of a simulated CRD v2 full-rate file.
pub fn write_header(w: &mut dyn std::io::Write) -> std::io::Result<()> {
    writeln!(w, "H1 CRD  2 2026 12 13 00")?;
    writeln!(w, "H2 SIMU 9999 99 99  4 na")?;
    writeln!(w, "H3 simulated 9999999 9999 99999 0 0 0")
}

/// Writes one pass (H4 .. H8) of range records starting at `start_sod` (s of the day): the
/// filter flag is 2 for `signal` records and 1 for the others, so a station-flag comparison of
/// a simulated file is a comparison with the truth.
pub fn write_pass(
    w: &mut dyn std::io::Write,
    start_sod: f64,
    t: &[f64],
    range: &[f64],
    signal: &[bool],
) -> std::io::Result<()> {
    let hms = |sod: f64| {
        let s = sod.clamp(0.0, 86_399.0) as u32;
        format!("{:2} {:2} {:2}", s / 3600, s / 60 % 60, s % 60)
    };
    let end = t.iter().copied().fold(start_sod, f64::max);
    writeln!(
        w,
        "H4  0 2026 12 13 {} 2026 12 13 {}  0 0 0 0 1 0 2 0",
        hms(start_sod),
        hms(end)
    )?;
    writeln!(w, "C0 0  532.000 std1 sim")?;
    for i in 0..t.len() {
        let tof = 2.0 * range[i] / C;
        let flag = if signal[i] { 2 } else { 1 };
        writeln!(w, "10 {:.12} {tof:.12} std1 2 {flag} 0 0 na na", t[i])?;
    }
    writeln!(w, "H8")
}

/// Ends a simulated file.
pub fn write_footer(w: &mut dyn std::io::Write) -> std::io::Result<()> {
    writeln!(w, "H9")
}

/// True when the path's extension is frd, fr2 or crd (any case).
pub fn is_crd_path(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        ["frd", "fr2", "crd"]
            .iter()
            .any(|x| e.eq_ignore_ascii_case(x))
    })
}

/// Reads a file; `lenient` turns a malformed record into a counted warning (returned count) instead of an error.
pub fn read(path: &Path, lenient: bool) -> Result<(CrdFile, usize)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    // Stray non-UTF-8 bytes (station comments) must not make the whole file unreadable.
    parse(path, &String::from_utf8_lossy(&bytes), lenient)
}

/// Parses text (path only for messages). A UTF-8 BOM and CRLF line ends are accepted.
pub fn parse(path: &Path, text: &str, lenient: bool) -> Result<(CrdFile, usize)> {
    scan(path, text, lenient, None)
}

/// The same text with the filter flag of the k-th range record (in file order, across all passes) set to flags[k];
/// every other byte unchanged (keep the field's width: the flag is one digit). Errors if flags.len() differs from
/// the number of range records.
pub fn rewrite_flags(path: &Path, text: &str, flags: &[u8]) -> Result<String> {
    // Strict: a lenient read drops malformed records, which would shift every later flag.
    let mut spans = Vec::new();
    scan(path, text, false, Some(&mut spans))?;
    if flags.len() != spans.len() {
        let msg = format!(
            "{} flags given for {} range records",
            flags.len(),
            spans.len()
        );
        return Err(Error::file(path, msg));
    }
    let mut out = String::with_capacity(text.len());
    let mut last = 0;
    for (span, &f) in spans.iter().zip(flags) {
        if f > 2 {
            let msg = format!("new filter flag {f} is not 0, 1 or 2");
            return Err(Error::at(path, span.line, Some("filter_flag"), msg));
        }
        let before = text
            .get(last..span.start)
            .ok_or_else(|| Error::file(path, "bad flag offset"))?;
        out.push_str(before);
        // A wider token ("02") keeps its width with leading zeros, so columns do not move.
        out.extend(std::iter::repeat_n('0', span.len.saturating_sub(1)));
        out.push(char::from(b'0' + f));
        last = span.start + span.len;
    }
    out.push_str(text.get(last..).unwrap_or(""));
    Ok(out)
}

/// Where a range record's flag token lies in the text (byte offset and length) and its line.
struct FlagSpan {
    start: usize,
    len: usize,
    line: usize,
}

#[derive(Clone, Copy, PartialEq)]
enum Rec {
    H1,
    H2,
    H3,
    H4,
    End, // H8 / H9
    Range,
    Other,
    Comment,
}

fn record_kind(id: &str) -> Option<Rec> {
    let [a, d] = *id.as_bytes() else { return None };
    Some(match (a.to_ascii_lowercase(), d) {
        (b'h', b'1') => Rec::H1,
        (b'h', b'2') => Rec::H2,
        (b'h', b'3') => Rec::H3,
        (b'h', b'4') => Rec::H4,
        (b'h', b'8' | b'9') => Rec::End,
        (b'h', b'5'..=b'7') | (b'c', b'0'..=b'7') => Rec::Other,
        (b'1', b'0') => Rec::Range,
        (b'1', b'1' | b'2') | (b'2', b'0' | b'1') | (b'3', b'0') | (b'4', b'0'..=b'2') => {
            Rec::Other
        }
        (b'5', b'0') | (b'6', b'0') => Rec::Other,
        (b'0', b'0') => Rec::Comment,
        _ => return None,
    })
}

/// Fills `out` with the tokens of `line` and their byte offsets in it.
fn split_tokens<'a>(line: &'a str, out: &mut Vec<(usize, &'a str)>) {
    out.clear();
    let mut start = None;
    for (i, b) in line.bytes().enumerate() {
        match (b.is_ascii_whitespace(), start) {
            (true, Some(s)) => {
                out.extend(line.get(s..i).map(|t| (s, t)));
                start = None;
            }
            (false, None) => start = Some(i),
            _ => {}
        }
    }
    if let Some(s) = start {
        out.extend(line.get(s..).map(|t| (s, t)));
    }
}

struct Scanner<'p> {
    path: &'p Path,
    version: Option<u8>,
    station: String,
    target: String,
    /// The pass being read, and those complete but not yet handed on.
    current: Option<CrdPass>,
    done: Vec<CrdPass>,
    /// Whether the current pass still takes range records (between H4 and H8/H9).
    open: bool,
    /// Previous raw seconds of day in the open pass (seeded with H4's start) and the midnight offset.
    prev_sod: Option<f64>,
    day_offset: f64,
    records: usize,
}

impl Scanner<'_> {
    fn err(&self, line: usize, field: &str, msg: impl Into<String>) -> Error {
        Error::at(self.path, line, Some(field), msg)
    }

    fn token<'a>(
        &self,
        toks: &[(usize, &'a str)],
        i: usize,
        line: usize,
        field: &str,
    ) -> Result<(usize, &'a str)> {
        toks.get(i).copied().ok_or_else(|| {
            let msg = format!(
                "missing (record has {} fields after its id)",
                toks.len().saturating_sub(1)
            );
            self.err(line, field, msg)
        })
    }

    fn number(&self, toks: &[(usize, &str)], i: usize, line: usize, field: &str) -> Result<f64> {
        let (_, tok) = self.token(toks, i, line, field)?;
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.err(line, field, format!("'{tok}' is not a finite number"))),
            Err(_) => Err(self.err(line, field, format!("'{tok}' is not a number"))),
        }
    }

    fn open_pass(&mut self, start: &str) {
        let next = CrdPass {
            station: self.station.clone(),
            target: self.target.clone(),
            start: start.to_string(),
            ..CrdPass::default()
        };
        self.done.extend(self.current.replace(next));
        self.open = true;
        self.prev_sod = None;
        self.day_offset = 0.0;
    }

    /// Handles one non-blank line; `at` is the line's byte offset in the whole text.
    fn record(
        &mut self,
        toks: &[(usize, &str)],
        line: usize,
        at: usize,
        spans: Option<&mut Vec<FlagSpan>>,
    ) -> Result<()> {
        let Some(&(_, id)) = toks.first() else {
            return Ok(());
        };
        let Some(kind) = record_kind(id) else {
            return Err(self.err(line, "record_id", format!("unknown record id '{id}'")));
        };
        if kind != Rec::Comment {
            self.records += 1;
        }
        let name = |i: usize| toks.get(i).map_or("?", |t| t.1).to_string();
        match kind {
            Rec::H1 => {
                let (_, tok) = self.token(toks, 2, line, "version")?;
                let v = tok.parse::<f64>().ok().filter(|v| (0.0..256.0).contains(v));
                let Some(v) = v else {
                    return Err(self.err(
                        line,
                        "version",
                        format!("'{tok}' is not a format version"),
                    ));
                };
                self.version.get_or_insert(v as u8);
            }
            Rec::H2 => self.station = name(1),
            Rec::H3 => self.target = name(1),
            Rec::H4 => {
                // Open the pass first so that, when lenient, its records still land in it.
                self.open_pass("?");
                let mut f = [0u32; 6];
                for (k, v) in f.iter_mut().enumerate() {
                    let (_, tok) = self.token(toks, k + 2, line, "start")?;
                    *v = tok.parse().map_err(|_| {
                        self.err(line, "start", format!("'{tok}' is not an integer"))
                    })?;
                }
                let [y, mo, d, h, mi, s] = f;
                if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60
                {
                    return Err(self.err(
                        line,
                        "start",
                        format!("bad start time {y} {mo} {d} {h} {mi} {s}"),
                    ));
                }
                if let Some(p) = self.current.as_mut() {
                    p.start = format!("{y:04}-{mo:02}-{d:02} {h:02}:{mi:02}:{s:02}");
                }
                self.prev_sod = Some(f64::from(h * 3600 + mi * 60 + s));
            }
            Rec::End => self.open = false,
            Rec::Range => {
                let sod = self.number(toks, 1, line, "seconds_of_day")?;
                if sod < 0.0 {
                    return Err(self.err(
                        line,
                        "seconds_of_day",
                        format!("{sod} is negative (missing?)"),
                    ));
                }
                let tof = self.number(toks, 2, line, "time_of_flight")?;
                if tof <= 0.0 {
                    return Err(self.err(line, "time_of_flight", format!("{tof} is not positive")));
                }
                let (off, tok) = self.token(toks, 5, line, "filter_flag")?;
                let flag = match tok.parse::<u8>() {
                    Ok(f) if f <= 2 => f,
                    _ => {
                        return Err(self.err(
                            line,
                            "filter_flag",
                            format!("'{tok}' is not 0, 1 or 2"),
                        ))
                    }
                };
                if !self.open {
                    self.open_pass("?");
                }
                // Midnight: a big step back in seconds of day is the next day, not a jump in time.
                if self.prev_sod.is_some_and(|p| sod < p - 43_200.0) {
                    self.day_offset += 86_400.0;
                }
                self.prev_sod = Some(sod);
                let t = sod + self.day_offset;
                if let Some(p) = self.current.as_mut() {
                    p.t.push(t);
                    p.range.push(C * tof / 2.0);
                    p.flag.push(flag);
                    p.line.push(u32::try_from(line).unwrap_or(u32::MAX));
                }
                if let Some(spans) = spans {
                    spans.push(FlagSpan {
                        start: at + off,
                        len: tok.len(),
                        line,
                    });
                }
            }
            Rec::Other | Rec::Comment => {}
        }
        Ok(())
    }
}

impl<'p> Scanner<'p> {
    fn new(path: &'p Path) -> Self {
        Scanner {
            path,
            version: None,
            station: "?".into(),
            target: "?".into(),
            current: None,
            done: Vec::new(),
            open: false,
            prev_sod: None,
            day_offset: 0.0,
            records: 0,
        }
    }

    /// One line; a malformed record is an error, or under `lenient` a count in `warnings`.
    fn feed(
        &mut self,
        line: &str,
        (number, at): (usize, usize),
        spans: Option<&mut Vec<FlagSpan>>,
        (lenient, warnings): (bool, &mut usize),
    ) -> Result<()> {
        let mut toks = Vec::new();
        split_tokens(line, &mut toks);
        match self.record(&toks, number, at, spans) {
            Err(_) if lenient => {
                *warnings += 1;
                Ok(())
            }
            r => r,
        }
    }

    fn finish(&mut self) -> Result<u8> {
        if self.records == 0 {
            return Err(Error::file(self.path, "no CRD records (not a CRD file?)"));
        }
        self.done.extend(self.current.take());
        Ok(self.version.unwrap_or(0))
    }
}

fn scan(
    path: &Path,
    text: &str,
    lenient: bool,
    mut spans: Option<&mut Vec<FlagSpan>>,
) -> Result<(CrdFile, usize)> {
    let (body, mut at) = match text.strip_prefix('\u{feff}') {
        Some(b) => (b, '\u{feff}'.len_utf8()),
        None => (text, 0),
    };
    if body.split_ascii_whitespace().next().is_none() {
        return Err(Error::file(path, "empty file"));
    }
    let mut sc = Scanner::new(path);
    let mut warnings = 0;
    for (i, line) in body.split('\n').enumerate() {
        sc.feed(
            line,
            (i + 1, at),
            spans.as_deref_mut(),
            (lenient, &mut warnings),
        )?;
        at += line.len() + 1;
    }
    let version = sc.finish()?;
    Ok((
        CrdFile {
            version,
            passes: sc.done,
        },
        warnings,
    ))
}

/// Streams a file pass by pass to `each` (memory: one pass), with the bytes read so far; returns
/// the malformed records skipped under `lenient`.
pub fn for_each_pass(
    path: &Path,
    lenient: bool,
    each: impl FnMut(CrdPass, u64) -> Result<()>,
) -> Result<usize> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    stream(path, std::io::BufReader::new(file), lenient, each)
}

/// [`for_each_pass`] over any reader (`path` only for messages): the same passes, warnings and
/// errors as [`parse`] of the whole text.
pub fn stream(
    path: &Path,
    mut reader: impl std::io::BufRead,
    lenient: bool,
    mut each: impl FnMut(CrdPass, u64) -> Result<()>,
) -> Result<usize> {
    let mut sc = Scanner::new(path);
    let (mut warnings, mut buf) = (0, Vec::new());
    let (mut number, mut read, mut blank) = (0, 0u64, true);
    loop {
        buf.clear();
        let n = reader
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        number += 1;
        read += n as u64;
        let mut line = String::from_utf8_lossy(&buf);
        if number == 1 {
            if let Some(rest) = line.strip_prefix('\u{feff}') {
                line = rest.to_string().into();
            }
        }
        // Blank as the record splitter sees it (ASCII whitespace), so both readers agree.
        blank &= line.split_ascii_whitespace().next().is_none();
        sc.feed(&line, (number, 0), None, (lenient, &mut warnings))?;
        for pass in sc.done.drain(..) {
            each(pass, read)?;
        }
    }
    if blank {
        return Err(Error::file(path, "empty file"));
    }
    sc.finish()?;
    for pass in sc.done.drain(..) {
        each(pass, read)?;
    }
    Ok(warnings)
}

#[cfg(test)]
mod tests {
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
}
