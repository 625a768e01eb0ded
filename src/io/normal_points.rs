//! Normal-point files: CRD (record 11 per normal point, record 50 per pass, each pass's
//! headers with H4's data type set to normal points) in the input's own version, or a CSV of
//! the same fields with the range in metres; and a reader of record 11 for checks.
//!
//! Field layouts follow the CRD specification (v1.01 and v2.01): record 11 is
//! `11 sod tof sysconfig epoch_event window n_raw bin_rms bin_skew bin_kurtosis
//! bin_peak_minus_mean return_rate detector_channel`, v2 adding the signal-to-noise ratio;
//! record 50 is `50 sysconfig rms skew kurtosis peak_minus_mean quality`. RMS and peak minus
//! mean are two-way picoseconds.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::crd::{CrdPass, C};
use crate::products::normal_points::TargetProducts;

/// Metres one way to picoseconds two way.
fn ps(m: f64) -> f64 {
    2.0 * m / C * 1e12
}

/// Seconds of day as CRD writes them: a pass that runs past midnight counts from 0 again
/// (the bins, multiples of their length from 0h, are the same either way).
fn sod(t: f64) -> f64 {
    t.rem_euclid(86_400.0)
}

/// H4 with its data type (the first field) set to 1, normal points, every other byte kept.
fn as_normal_point_header(h4: &str) -> String {
    let is_space = |b: &u8| b.is_ascii_whitespace();
    let bytes = h4.as_bytes();
    let id_start = bytes.iter().position(|b| !is_space(b)).unwrap_or(0);
    let id_end = id_start
        + bytes[id_start..]
            .iter()
            .position(is_space)
            .unwrap_or(bytes.len() - id_start);
    let value_start = id_end
        + bytes[id_end..]
            .iter()
            .position(|b| !is_space(b))
            .unwrap_or(bytes.len() - id_end);
    let value_end = value_start
        + bytes[value_start..]
            .iter()
            .position(is_space)
            .unwrap_or(bytes.len() - value_start);
    if value_start == value_end {
        return format!("{} 1", h4.trim_end());
    }
    format!("{}1{}", &h4[..value_start], &h4[value_end..])
}

/// Writes the normal points of every pass (each with its targets' products) as CRD of
/// `version` (below 2: the v1 layout).
pub fn write_crd(
    w: &mut dyn Write,
    path: &Path,
    version: u8,
    passes: &[(&CrdPass, &[TargetProducts])],
) -> Result<()> {
    let io = |e| Error::io(path, e);
    let mut last_header: Vec<&str> = Vec::new();
    for (pass, products) in passes {
        let lines = &pass.setup.lines;
        let h4 = lines.iter().position(|l| is_record(l, "h4"));
        let Some(h4) = h4 else {
            return Err(Error::file(
                path,
                format!(
                    "pass {} {} {} has no H4 header to give its normal points",
                    pass.station, pass.target, pass.start
                ),
            ));
        };
        // The file's headers once, and again only where a pass changes them.
        let header: Vec<&str> = lines[..h4].iter().map(String::as_str).collect();
        if header != last_header {
            for l in &header {
                writeln!(w, "{l}").map_err(io)?;
            }
            last_header = header;
        }
        writeln!(w, "{}", as_normal_point_header(&lines[h4])).map_err(io)?;
        for l in &lines[h4 + 1..] {
            writeln!(w, "{l}").map_err(io)?;
        }
        let s = &pass.setup;
        let sysconfig = if s.sysconfig.is_empty() {
            "std"
        } else {
            &s.sysconfig
        };
        let event = if s.epoch_event.is_empty() {
            "2"
        } else {
            &s.epoch_event
        };
        let channel = if s.detector_channel.is_empty() {
            "0"
        } else {
            &s.detector_channel
        };
        let mut points: Vec<_> = products.iter().flat_map(|p| &p.points).collect();
        points.sort_by(|a, b| a.epoch.total_cmp(&b.epoch));
        for p in points {
            let sp = &p.spread;
            write!(
                w,
                "11 {:18.12} {:18.12} {sysconfig} {event} {:6.1} {:6} {:6.1} {:7.3} {:7.3} {:6.1} {:6.2} {channel}",
                sod(p.epoch),
                2.0 * p.range / C,
                p.window,
                p.returns,
                ps(sp.rms),
                sp.skew,
                sp.kurtosis,
                ps(sp.peak_minus_mean),
                p.return_rate,
            )
            .map_err(io)?;
            if version >= 2 {
                // The signal-to-noise ratio is not estimated: -1, as the specification
                // writes an unknown.
                write!(w, " {:5.1}", -1.0).map_err(io)?;
            }
            writeln!(w).map_err(io)?;
        }
        for p in products.iter() {
            let sp = &p.stats.spread;
            writeln!(
                w,
                "50 {sysconfig} {:6.1} {:7.3} {:7.3} {:6.1} 0",
                ps(sp.rms),
                sp.skew,
                sp.kurtosis,
                ps(sp.peak_minus_mean)
            )
            .map_err(io)?;
        }
        writeln!(w, "H8").map_err(io)?;
    }
    writeln!(w, "H9").map_err(io)
}

fn is_record(line: &str, id: &str) -> bool {
    line.split_ascii_whitespace()
        .next()
        .is_some_and(|t| t.eq_ignore_ascii_case(id))
}

/// The CSV header of [`write_csv`].
pub const CSV_HEADER: &str =
    "target,epoch,range,window,returns,rms_ps,skew,kurtosis,peak_minus_mean_ps,return_rate";

/// Writes the normal points of photon-table targets: the fields of record 11, the range in
/// metres, one row each, in target and time order.
pub fn write_csv(w: &mut dyn Write, path: &Path, products: &[TargetProducts]) -> Result<()> {
    let io = |e| Error::io(path, e);
    writeln!(w, "{CSV_HEADER}").map_err(io)?;
    for tp in products {
        for p in &tp.points {
            let sp = &p.spread;
            writeln!(
                w,
                "{},{:.9},{:.6},{},{},{:.1},{:.3},{:.3},{:.1},{:.2}",
                tp.target,
                p.epoch,
                p.range,
                p.window,
                p.returns,
                ps(sp.rms),
                sp.skew,
                sp.kurtosis,
                ps(sp.peak_minus_mean),
                p.return_rate
            )
            .map_err(io)?;
        }
    }
    Ok(())
}

/// A record 11 as read back: seconds of day, time of flight, window, returns, bin RMS (ps).
#[derive(Clone, Debug, PartialEq)]
pub struct NpRecord {
    pub sod: f64,
    pub tof: f64,
    pub window: f64,
    pub returns: usize,
    pub rms_ps: f64,
}

/// The record 11s of a CRD normal-point text, each checked against the specification's
/// layout for the file's version (the H1's): 12 fields after the id in v1 (11 in files of
/// before v1, which had no detector channel), 13 in v2, every number a number. An error
/// names the line and field.
pub fn read_crd(path: &Path, text: &str) -> Result<Vec<NpRecord>> {
    let mut version = None;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let toks: Vec<&str> = line.split_ascii_whitespace().collect();
        let Some(id) = toks.first() else { continue };
        if id.eq_ignore_ascii_case("h1") {
            version = toks.get(2).and_then(|v| v.parse::<u8>().ok());
        }
        if *id != "11" {
            continue;
        }
        let v = version.unwrap_or(0);
        let want = match v {
            0 => 12..=13,
            1 => 13..=13,
            _ => 14..=14,
        };
        if !want.contains(&toks.len()) {
            let msg = format!("{} fields where CRD v{v} has {}", toks.len(), want.end());
            return Err(Error::at(path, k + 1, Some("record_11"), msg));
        }
        let num = |i: usize, field: &str| -> Result<f64> {
            toks[i].parse::<f64>().map_err(|_| {
                Error::at(
                    path,
                    k + 1,
                    Some(field),
                    format!("'{}' is not a number", toks[i]),
                )
            })
        };
        let fields = [
            (4, "epoch_event"),
            (8, "bin_skew"),
            (9, "bin_kurtosis"),
            (10, "bin_peak_minus_mean"),
            (11, "return_rate"),
            (12, "detector_channel"),
            (13, "signal_to_noise"),
        ];
        for (i, field) in fields.into_iter().filter(|(i, _)| *i < toks.len()) {
            num(i, field)?;
        }
        out.push(NpRecord {
            sod: num(1, "seconds_of_day")?,
            tof: num(2, "time_of_flight")?,
            window: num(5, "window_length")?,
            returns: num(6, "raw_ranges")? as usize,
            rms_ps: num(7, "bin_rms")?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h4_becomes_a_normal_point_header_with_every_other_byte_kept() {
        let h4 = "h4  0 2007 12  2 16  0  8 2007 12  2 16 17 10  0 0 0 0 1 0 2 0";
        let np = as_normal_point_header(h4);
        assert_eq!(
            np,
            "h4  1 2007 12  2 16  0  8 2007 12  2 16 17 10  0 0 0 0 1 0 2 0"
        );
        assert_eq!(as_normal_point_header("H4 0 2026"), "H4 1 2026");
    }

    #[test]
    fn a_record_11_of_the_wrong_width_is_named() {
        let text = "H1 CRD  2 2026 12 13 00\n11 1.0 0.1 std 2 30.0 3 80.0 0 0 0 1.0 0\n";
        // v2 adds the signal-to-noise ratio: 13 fields are one short.
        let err = read_crd(Path::new("x.npt"), text).unwrap_err().to_string();
        assert!(
            err.contains("x.npt:2") && err.contains("record_11"),
            "{err}"
        );
        let v1 = "H1 CRD  1 2026 12 13 00\n11 1.0 0.1 std 2 30.0 3 80.0 0 0 0 1.0 0\n";
        assert_eq!(read_crd(Path::new("x.npt"), v1).unwrap().len(), 1);
    }
}
