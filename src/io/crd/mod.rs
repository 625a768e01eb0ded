//! ILRS CRD full-rate reader (v1 and v2) and filter-flag rewriter.
//!
//! Only what signal finding needs is kept: per pass (H4 .. H8) the range records (type 10) as
//! epoch, one-way range, station filter flag and line. Records are split on ASCII whitespace, so
//! CRLF, padding and trailing blanks need no special care. Byte offsets of the flag tokens are
//! kept during the scan so that `rewrite_flags` can change exactly those bytes.

use std::path::Path;

use crate::error::{Error, Result};
use crate::products::normal_points::PassFacts;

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
    /// What a normal-point file of the pass repeats and copies (see [`Setup`]).
    pub setup: Setup,
}

impl Setup {
    /// What the pass's normal points need to know of its target.
    pub fn facts(&self) -> PassFacts<'_> {
        PassFacts {
            fire_rate: self.fire_rate,
            ilrs_id: self.ilrs_id.as_deref(),
            elevations: &self.elevations,
        }
    }
}

/// The records and fields of a pass that its normal points repeat: the headers in effect (H1,
/// H2, H3, then H4 and H5), its configuration (C0-C7, 60), meteorological (20, 21) and
/// calibration (40-42) records, as lines in file order; and the fields a record 11 copies.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Setup {
    /// The format version of the H1 in effect.
    pub version: u8,
    pub lines: Vec<String>,
    /// H3's ILRS satellite identifier.
    pub ilrs_id: Option<String>,
    /// C1's nominal fire rate (Hz).
    pub fire_rate: Option<f64>,
    /// Record 30's pointing: epoch (as the range records' `t`) and elevation (degrees).
    pub elevations: Vec<(f64, f64)>,
    /// The first range record's system configuration id, epoch event and detector channel.
    pub sysconfig: String,
    pub epoch_event: String,
    pub detector_channel: String,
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

/// Whether text (a file's first bytes) begins as CRD does: its first record is an `H1`.
pub fn starts_as_crd(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let first = text
        .trim_start_matches('\u{feff}')
        .split_ascii_whitespace()
        .next();
    first.is_some_and(|id| id.eq_ignore_ascii_case("h1"))
}

/// Whether an input is CRD: by its content where it can be read (its first record is an `H1`,
/// whatever the file is named: `.npt`, `.v2C`, `.txt`), else by its extension.
pub fn is_crd_input(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 4096];
    let Ok(n) = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)) else {
        return is_crd_path(path);
    };
    let text = String::from_utf8_lossy(&head[..n]);
    let first = text
        .trim_start_matches('\u{feff}')
        .split_ascii_whitespace()
        .next();
    match first {
        Some(id) => id.eq_ignore_ascii_case("h1"),
        None => is_crd_path(path),
    }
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
    rewrite_flags_as_read(path, text, flags, false)
}

/// [`rewrite_flags`] for flags of a read that was `lenient`: the records it skipped as malformed
/// keep their bytes, and `flags` go to the records it kept, in order.
pub fn rewrite_flags_as_read(
    path: &Path,
    text: &str,
    flags: &[u8],
    lenient: bool,
) -> Result<String> {
    // The same scan as the read: a malformed record it dropped has no flag here either.
    let mut spans = Vec::new();
    scan(path, text, lenient, Some(&mut spans))?;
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
    NormalPoint,
    /// Kept for the pass's normal points: H5, configuration, meteorological, calibration.
    Setup,
    /// Pointing angles: their elevation tells the target's altitude.
    Angles,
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
        (b'h', b'5') | (b'c', b'0'..=b'7') | (b'6', b'0') => Rec::Setup,
        (b'2', b'0' | b'1') | (b'4', b'0'..=b'2') => Rec::Setup,
        (b'h', b'6' | b'7') => Rec::Other,
        (b'1', b'0') => Rec::Range,
        (b'1', b'1') => Rec::NormalPoint,
        (b'3', b'0') => Rec::Angles,
        (b'1', b'2') | (b'5', b'0') => Rec::Other,
        // Comments, and the user-defined records 90-99, which the specification asks readers to
        // pass over.
        (b'0', b'0') | (b'9', b'0'..=b'9') => Rec::Comment,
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
    /// The H1, H2 and H3 lines in effect, and H3's satellite id.
    headers: [Option<String>; 3],
    ilrs_id: Option<String>,
    /// The pass being read, and those complete but not yet handed on.
    current: Option<CrdPass>,
    done: Vec<CrdPass>,
    /// Whether the current pass still takes range records (between H4 and H8/H9).
    open: bool,
    /// Previous raw seconds of day in the open pass (seeded with H4's start) and the midnight offset.
    prev_sod: Option<f64>,
    day_offset: f64,
    records: usize,
    /// Range records (10) and normal points (11) seen, to name a file of normal points alone.
    ranges: usize,
    normal_points: usize,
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
            setup: Setup {
                version: self.version.unwrap_or(0),
                lines: self.headers.iter().flatten().cloned().collect(),
                ilrs_id: self.ilrs_id.clone(),
                ..Setup::default()
            },
            ..CrdPass::default()
        };
        self.done.extend(self.current.replace(next));
        self.open = true;
        self.prev_sod = None;
        self.day_offset = 0.0;
    }

    /// Handles one non-blank line, `text`; `at` is its byte offset in the whole text.
    fn record(
        &mut self,
        (text, toks): (&str, &[(usize, &str)]),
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
                let format = name(1);
                if format.eq_ignore_ascii_case("cpf") {
                    return Err(self.err(
                        line,
                        "format",
                        "this is a CPF prediction file (H1 CPF), not CRD ranging data",
                    ));
                }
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
                self.headers[0] = Some(text.trim_end().to_string());
            }
            Rec::H2 => {
                self.station = name(1);
                self.headers[1] = Some(text.trim_end().to_string());
            }
            Rec::H3 => {
                self.target = name(1);
                self.ilrs_id = toks.get(2).map(|t| t.1.to_string());
                self.headers[2] = Some(text.trim_end().to_string());
            }
            Rec::H4 => {
                // Open the pass first so that, when lenient, its records still land in it.
                self.open_pass("?");
                self.keep(text);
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
                self.ranges += 1;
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
                if let Some(p) = self.current.as_mut().filter(|p| p.t.is_empty()) {
                    let field = |i: usize| toks.get(i).map_or("0", |t| t.1).to_string();
                    p.setup.sysconfig = field(3);
                    p.setup.epoch_event = field(4);
                    p.setup.detector_channel = field(6);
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
            Rec::NormalPoint => self.normal_points += 1,
            Rec::Setup => {
                if id.eq_ignore_ascii_case("c1") {
                    let rate = toks.get(5).and_then(|t| t.1.parse::<f64>().ok());
                    if let Some(p) = self.current.as_mut() {
                        p.setup.fire_rate = rate.filter(|r| r.is_finite() && *r > 0.0);
                    }
                }
                self.keep(text);
            }
            Rec::Angles => {
                let field = |i: usize| toks.get(i).and_then(|t| t.1.parse::<f64>().ok());
                let (sod, elevation) = (field(1), field(3));
                // Past midnight as the range records are counted, also before the next of them.
                let turn = |sod: f64| {
                    let ahead = self.prev_sod.is_some_and(|p| sod < p - 43_200.0);
                    self.day_offset + if ahead { 86_400.0 } else { 0.0 }
                };
                if let (Some(sod), Some(e)) = (sod, elevation) {
                    let t = sod + turn(sod);
                    if let Some(p) = self
                        .current
                        .as_mut()
                        .filter(|_| (-90.0..=90.0).contains(&e))
                    {
                        p.setup.elevations.push((t, e));
                    }
                }
            }
            Rec::Other | Rec::Comment => {}
        }
        Ok(())
    }

    /// A setup record of the open pass (see [`Setup`]).
    fn keep(&mut self, text: &str) {
        if let Some(p) = self.current.as_mut().filter(|_| self.open) {
            p.setup.lines.push(text.trim_end().to_string());
        }
    }
}

impl<'p> Scanner<'p> {
    fn new(path: &'p Path) -> Self {
        Scanner {
            path,
            version: None,
            station: "?".into(),
            target: "?".into(),
            headers: [None, None, None],
            ilrs_id: None,
            current: None,
            done: Vec::new(),
            open: false,
            prev_sod: None,
            day_offset: 0.0,
            records: 0,
            ranges: 0,
            normal_points: 0,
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
        match self.record((line, &toks), number, at, spans) {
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
        if self.ranges == 0 && self.normal_points > 0 {
            return Err(Error::file(
                self.path,
                "holds normal points (record 11) but no full-rate range records (10); extraction needs the full-rate file",
            ));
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
mod tests;
