//! The photon CSV contract: columns by name (`t`, `range`, any others carried through), and the
//! labelled copy written back in input order with a `target` column.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::output::write_atomically;
use crate::photons::Photons;

/// Strict: every row has the header's number of fields.
fn csv_reader<R: Read>(data: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(data)
}

fn open(path: &Path) -> Result<std::fs::File> {
    std::fs::File::open(path).map_err(|e| Error::io(path, e))
}

fn csv_error(path: &Path, e: csv::Error) -> Error {
    let line = e.position().map(|p| p.line() as usize);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            format!("this row has {len} fields, the header has {expected_len}")
        }
        _ => e.to_string(),
    };
    match line {
        Some(l) => Error::at(path, l, None, message),
        None => Error::file(path, message),
    }
}

/// Position of a named column, ignoring case, surrounding blanks and a UTF-8 BOM.
fn column(headers: &csv::StringRecord, name: &str) -> Option<usize> {
    headers.iter().position(|h| {
        h.trim_start_matches('\u{feff}')
            .trim()
            .eq_ignore_ascii_case(name)
    })
}

/// Calls `row(line, fields)` for every data row with the named columns' fields (trimmed), in
/// file order. Errors name the file, the line and the column.
fn for_each_row(
    path: &Path,
    data: impl Read,
    names: &[&str],
    mut row: impl FnMut(usize, &[&str]) -> Result<()>,
) -> Result<()> {
    let mut rdr = csv_reader(data);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    if headers.is_empty() || headers.iter().all(|h| h.trim().is_empty()) {
        return Err(Error::file(
            path,
            format!(
                "the file is empty: expected a header row with columns {}",
                names.join(", ")
            ),
        ));
    }
    let cols = names
        .iter()
        .map(|&name| {
            column(&headers, name).ok_or_else(|| {
                let all = headers.iter().collect::<Vec<_>>().join(", ");
                Error::at(
                    path,
                    1,
                    Some(name),
                    format!("no column named '{name}' in the header (columns: {all})"),
                )
            })
        })
        .collect::<Result<Vec<usize>>>()?;
    let mut record = csv::StringRecord::new();
    while rdr
        .read_record(&mut record)
        .map_err(|e| csv_error(path, e))?
    {
        let line = record.position().map_or(0, |p| p.line() as usize);
        let fields: Vec<&str> = cols
            .iter()
            .map(|&c| record.get(c).unwrap_or("").trim())
            .collect();
        row(line, &fields)?;
    }
    Ok(())
}

/// Reads `t` and `range` of every row.
pub fn read_photons(path: &Path) -> Result<Photons> {
    parse_photons(path, open(path)?)
}

/// [`read_photons`] from any reader (`path` only for messages).
pub fn parse_photons(path: &Path, data: impl Read) -> Result<Photons> {
    let mut photons = Photons::default();
    for_each_row(path, data, &["t", "range"], |line, f| {
        let number = |s: &str, name: &str| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(Error::at(
                path,
                line,
                Some(name),
                format!("'{s}' is not a finite number"),
            )),
            Err(_) => Err(Error::at(
                path,
                line,
                Some(name),
                format!("'{s}' is not a number"),
            )),
        };
        photons.push(number(f[0], "t")?, number(f[1], "range")?);
        Ok(())
    })?;
    if photons.is_empty() {
        return Err(Error::file(
            path,
            "the file has a header but no photon rows",
        ));
    }
    Ok(photons)
}

/// Reads a column of target numbers (`truth` of a simulation, `target` of a labelling).
pub fn read_targets(path: &Path, name: &str) -> Result<Vec<u32>> {
    let mut out = Vec::new();
    for_each_row(path, open(path)?, &[name], |line, f| {
        let k = f[0].parse::<u32>().map_err(|_| {
            Error::at(
                path,
                line,
                Some(name),
                format!("'{}' is not a target number", f[0]),
            )
        })?;
        out.push(k);
        Ok(())
    })?;
    Ok(out)
}

/// Writes `output`: every input row and column as read, plus `target`, in input order. The
/// input is read a second time rather than kept, so its other columns cost no memory.
pub fn write_labels(input: &Path, output: &Path, labels: &[u32]) -> Result<()> {
    let mut rdr = csv_reader(open(input)?);
    let mut headers = rdr.headers().map_err(|e| csv_error(input, e))?.clone();
    let replace = column(&headers, "target");
    if replace.is_none() {
        headers.push_field("target");
    }
    write_atomically(output, |w| {
        let mut wtr = csv::Writer::from_writer(w);
        wtr.write_record(&headers)?;
        let mut record = csv::StringRecord::new();
        let mut k = 0;
        while rdr
            .read_record(&mut record)
            .map_err(std::io::Error::other)?
        {
            let label = labels.get(k).ok_or_else(|| {
                std::io::Error::other("the input changed while it was being labelled")
            })?;
            let label = label.to_string();
            let row: Vec<&str> = match replace {
                Some(c) => record
                    .iter()
                    .enumerate()
                    .map(|(i, f)| if i == c { label.as_str() } else { f })
                    .collect(),
                None => record
                    .iter()
                    .chain(std::iter::once(label.as_str()))
                    .collect(),
            };
            wtr.write_record(&row)?;
            k += 1;
        }
        wtr.flush()
    })
}

/// Writes a photon table from columns of numbers (the simulator's output).
pub fn write_columns(
    output: &Path,
    names: &[&str],
    columns: &[&dyn Fn(usize) -> String],
    rows: usize,
) -> Result<()> {
    write_atomically(output, |w| {
        let mut wtr = csv::Writer::from_writer(w);
        wtr.write_record(names)?;
        for i in 0..rows {
            wtr.write_record(columns.iter().map(|c| c(i)))?;
        }
        wtr.flush()
    })
}
