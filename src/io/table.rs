//! The photon CSV contract: columns by name (`t`, `range`, any others carried through), and the
//! labelled copy written back in input order with a `target` column.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::output::{write_atomically, write_output};
use crate::photons::Photons;

/// Strict: every row has the header's number of fields.
fn csv_reader<R: Read>(data: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(data)
}

pub(crate) fn open(path: &Path) -> Result<std::fs::File> {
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

/// A photon table read row by row: the named columns found in the header, each row's line.
pub struct Rows<'a, R: Read> {
    path: &'a Path,
    rdr: csv::Reader<R>,
    headers: csv::StringRecord,
    cols: Vec<usize>,
}

impl<'a, R: Read> Rows<'a, R> {
    /// Reads the header; errors if it lacks one of `names`.
    pub fn new(path: &'a Path, data: R, names: &[&str]) -> Result<Self> {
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
        Ok(Rows {
            path,
            rdr,
            headers,
            cols,
        })
    }

    pub fn headers(&self) -> &csv::StringRecord {
        &self.headers
    }

    /// Reads the next row into `record`; its line, or None at the end.
    pub fn next(&mut self, record: &mut csv::StringRecord) -> Result<Option<usize>> {
        let more = self
            .rdr
            .read_record(record)
            .map_err(|e| csv_error(self.path, e))?;
        Ok(more.then(|| record.position().map_or(0, |p| p.line() as usize)))
    }

    /// The k-th named column's field of `record`, trimmed.
    pub fn field<'r>(&self, record: &'r csv::StringRecord, k: usize) -> &'r str {
        record.get(self.cols[k]).unwrap_or("").trim()
    }

    /// The k-th named column of `record` (at `line`) as a finite number.
    pub fn number(
        &self,
        record: &csv::StringRecord,
        line: usize,
        k: usize,
        name: &str,
    ) -> Result<f64> {
        let s = self.field(record, k);
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(Error::at(
                self.path,
                line,
                Some(name),
                format!("'{s}' is not a finite number"),
            )),
            Err(_) => Err(Error::at(
                self.path,
                line,
                Some(name),
                format!("'{s}' is not a number"),
            )),
        }
    }
}

/// Reads `t` and `range` of every row.
pub fn read_photons(path: &Path) -> Result<Photons> {
    parse_photons(path, open(path)?)
}

/// [`read_photons`] from any reader (`path` only for messages).
pub fn parse_photons(path: &Path, data: impl Read) -> Result<Photons> {
    let mut photons = Photons::default();
    let mut rows = Rows::new(path, data, &["t", "range"])?;
    let mut record = csv::StringRecord::new();
    while let Some(line) = rows.next(&mut record)? {
        photons.push(
            rows.number(&record, line, 0, "t")?,
            rows.number(&record, line, 1, "range")?,
        );
    }
    if photons.is_empty() {
        return Err(Error::file(
            path,
            "the file has a header but no photon rows",
        ));
    }
    Ok(photons)
}

/// Whether a table's header names `column`.
pub fn has_column(path: &Path, column: &str) -> Result<bool> {
    let rows = Rows::new(path, open(path)?, &[])?;
    Ok(rows.headers().iter().any(|h| h == column))
}

/// The fields `names` of data row `index` (0 the first after the header).
pub fn read_row(path: &Path, names: &[&str], index: usize) -> Result<Vec<String>> {
    let mut rows = Rows::new(path, open(path)?, names)?;
    let mut record = csv::StringRecord::new();
    let mut k = 0;
    while rows.next(&mut record)?.is_some() {
        if k == index {
            return Ok((0..names.len())
                .map(|j| rows.field(&record, j).to_string())
                .collect());
        }
        k += 1;
    }
    Err(Error::file(path, format!("has no row {}", index + 1)))
}

/// Reads a column of target numbers (`truth` of a simulation, `target` of a labelling).
pub fn read_targets(path: &Path, name: &str) -> Result<Vec<u32>> {
    let mut out = Vec::new();
    let mut rows = Rows::new(path, open(path)?, &[name])?;
    let mut record = csv::StringRecord::new();
    while let Some(line) = rows.next(&mut record)? {
        let f = rows.field(&record, 0);
        let k = f.parse::<u32>().map_err(|_| {
            Error::at(
                path,
                line,
                Some(name),
                format!("'{f}' is not a target number"),
            )
        })?;
        out.push(k);
    }
    Ok(out)
}

/// The labelled copy's rows: every input row and column as read, plus `target` (replacing an
/// input column of that name).
pub struct Labelled {
    replace: Option<usize>,
}

impl Labelled {
    /// The writer and the output header for an input header.
    pub fn new(headers: &csv::StringRecord) -> (Labelled, csv::StringRecord) {
        let replace = column(headers, "target");
        let mut out = headers.clone();
        if replace.is_none() {
            out.push_field("target");
        }
        (Labelled { replace }, out)
    }

    pub fn write<W: std::io::Write>(
        &self,
        wtr: &mut csv::Writer<W>,
        record: &csv::StringRecord,
        label: u32,
    ) -> csv::Result<()> {
        let label = label.to_string();
        match self.replace {
            Some(c) => wtr.write_record(record.iter().enumerate().map(|(i, f)| {
                if i == c {
                    label.as_str()
                } else {
                    f
                }
            })),
            None => wtr.write_record(record.iter().chain(std::iter::once(label.as_str()))),
        }
    }
}

/// Writes `output`: every input row and column as read, plus `target`, in input order. The
/// input is read a second time rather than kept, so its other columns cost no memory.
pub fn write_labels(input: &Path, output: &Path, labels: &[u32]) -> Result<()> {
    let mut rdr = csv_reader(open(input)?);
    let headers = rdr.headers().map_err(|e| csv_error(input, e))?.clone();
    let (labelled, headers) = Labelled::new(&headers);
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
            labelled.write(&mut wtr, &record, *label)?;
            k += 1;
        }
        wtr.flush()
    })
}

/// Writes a photon table from columns of numbers (the simulator's output); `-` is standard output.
pub fn write_columns(
    output: &Path,
    names: &[&str],
    columns: &[&dyn Fn(usize) -> String],
    rows: usize,
) -> Result<()> {
    let io = |e: std::io::Error| Error::io(output, e);
    write_output(output, |w| {
        let mut wtr = csv::Writer::from_writer(w);
        wtr.write_record(names).map_err(|e| io(e.into()))?;
        for i in 0..rows {
            wtr.write_record(columns.iter().map(|c| c(i)))
                .map_err(|e| io(e.into()))?;
        }
        wtr.flush().map_err(io)
    })
}
