//! Output files: written to a temporary file beside the target and renamed into place, so a
//! reader (or a crash) never sees half a file; and the trajectory JSON.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::extract::track::Track;
use crate::fit::Begins;

/// Runs `body` on a buffered temporary file in the target's folder, then renames it over
/// `path`. On any error the temporary file is removed and `path` is untouched.
pub fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    write_atomically_or(path, |w| body(w).map_err(|e| Error::io(path, e)))
}

/// [`write_atomically`] for a body that can fail with any error (an input's, say).
pub fn write_atomically_or<T>(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<T>,
) -> Result<T> {
    let io = |e| Error::io(path, e);
    // A device or a pipe (`/dev/null`, a FIFO) holds no old file to keep, and a rename over it
    // would replace the device itself with the file: write to it directly.
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io)?;
        return write_plain(file, path, body);
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| Error::file(path, "not a file name"))?;
    // Beside the target, so the rename stays on one file system; readable as a file created
    // plainly would be (tempfile's own default is the owner alone).
    if !dir.is_dir() {
        return Err(Error::file(
            path,
            format!(
                "the folder {} does not exist; create it first",
                dir.display()
            ),
        ));
    }
    let prefix = format!(".{}.", name.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    // Dropped on any error, the temporary file is removed.
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    let mut w = BufWriter::new(tmp.as_file_mut());
    let value = body(&mut w)?;
    w.flush().map_err(io)?;
    drop(w);
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(value)
}

/// The files one run writes, checked before any work and undone after a failure: no output may
/// be an input or another output of the same run (`-`, standard output, is neither), and a run
/// that fails removes every output it had already written, so nothing half-done survives it.
pub struct RunOutputs {
    /// Flag, path and what the path held before the run (`None`: nothing).
    written: Vec<(String, PathBuf, Option<Stamp>)>,
}

/// What identifies a file's content as it was: a rewrite (an atomic rename) changes it.
#[derive(Clone, Debug, PartialEq)]
struct Stamp {
    len: u64,
    modified: Option<std::time::SystemTime>,
    #[cfg(unix)]
    inode: (u64, u64),
}

fn stamp(path: &Path) -> Option<Stamp> {
    let m = std::fs::metadata(path).ok()?;
    Some(Stamp {
        len: m.len(),
        modified: m.modified().ok(),
        #[cfg(unix)]
        inode: {
            use std::os::unix::fs::MetadataExt;
            (m.dev(), m.ino())
        },
    })
}

/// Whether two paths name one file: the same device and inode where both exist (hard links and
/// symbolic links alike), else the same absolute path once the folders' links are resolved.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        use std::os::unix::fs::MetadataExt;
        return (x.dev(), x.ino()) == (y.dev(), y.ino());
    }
    let resolved = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Some(parent.canonicalize().ok()?.join(p.file_name()?))
    };
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

impl RunOutputs {
    /// Checks `outputs` (flag, path; `None` where not asked for) against `inputs` and each other.
    pub fn check(inputs: &[&Path], outputs: &[(&str, Option<&Path>)]) -> Result<RunOutputs> {
        let mut written: Vec<(String, PathBuf, Option<Stamp>)> = Vec::new();
        let to_stdout: Vec<&str> = (outputs.iter())
            .filter(|(_, p)| p.is_some_and(is_std))
            .map(|(flag, _)| *flag)
            .collect();
        if to_stdout.len() > 1 {
            return Err(Error::usage(format!(
                "{} name standard output (-) together; only one output can go there",
                to_stdout.join(" and ")
            )));
        }
        for &(flag, path) in outputs {
            let Some(path) = path.filter(|p| !is_std(p)) else {
                continue;
            };
            if let Some(input) = inputs.iter().find(|i| !is_std(i) && same_file(i, path)) {
                return Err(Error::file(
                    path,
                    format!(
                        "{flag} would overwrite the input {}; write it elsewhere",
                        input.display()
                    ),
                )
                .as_usage());
            }
            if let Some((other, ..)) = written.iter().find(|(_, p, _)| same_file(p, path)) {
                return Err(Error::file(
                    path,
                    format!("{flag} and {other} name the same file; give each its own"),
                )
                .as_usage());
            }
            written.push((flag.to_string(), path.to_path_buf(), stamp(path)));
        }
        Ok(RunOutputs { written })
    }

    /// `result`, after removing every output this run wrote where it is an error.
    pub fn undo_on_error<T>(&self, result: Result<T>) -> Result<T> {
        if result.is_err() {
            for (_, path, before) in &self.written {
                let now = stamp(path);
                let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
                if regular && now.is_some() && now != *before {
                    let _ = std::fs::remove_file(path);
                }
            }
        }
        result
    }
}

/// `-` is standard input or output.
pub fn is_std(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// [`write_atomically_or`], or straight to standard output for `-` (a pipe has no old file to keep).
pub fn write_output<T>(path: &Path, body: impl FnOnce(&mut dyn Write) -> Result<T>) -> Result<T> {
    if !is_std(path) {
        return write_atomically_or(path, body);
    }
    write_plain(std::io::stdout().lock(), path, body)
}

/// `body` on a buffered `w` that has no old file to keep, flushed.
fn write_plain<T>(
    w: impl Write,
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> Result<T>,
) -> Result<T> {
    let mut w = BufWriter::new(w);
    let value = body(&mut w)?;
    w.flush().map_err(|e| Error::io(path, e))?;
    Ok(value)
}

/// Whether an output is named as a CSV file (`.csv`, any case).
pub fn is_csv_name(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
}

/// `TRAJ.json`: R(t) = sum coeffs[i] (t - t0)^i on [t_start, t_end].
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Trajectories {
    pub targets: Vec<Target>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Target {
    pub id: u32,
    /// The CRD pass the target was found in (absent for a photon table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pass: Option<PassId>,
    pub segments: Vec<SegmentOut>,
}

/// Which pass of a CRD file: its 1-based index in the file, station, target name and H4 start
/// (UTC, `YYYY-MM-DD hh:mm:ss`); epochs `t` count seconds from that start's day.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PassId {
    pub index: usize,
    pub station: String,
    pub object: String,
    pub start: String,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SegmentOut {
    pub t_start: f64,
    pub t_end: f64,
    pub t0: f64,
    pub coeffs: Vec<f64>,
    pub photons: usize,
    pub rms_m: f64,
    /// Why the segment begins: its trajectory's first, where the data demand a new one
    /// (`misfit`), or where the written range polynomial could reach no farther (`reach`).
    #[serde(default)]
    pub begins: Begins,
}

impl Trajectories {
    /// Tracks numbered from `first_id`, in order.
    pub fn from_tracks(tracks: &[Track], first_id: u32) -> Trajectories {
        let targets = tracks
            .iter()
            .enumerate()
            .map(|(k, tr)| Target {
                id: first_id + k as u32,
                pass: None,
                segments: tr
                    .fit
                    .segments
                    .iter()
                    .map(|s| SegmentOut {
                        t_start: s.t_start,
                        t_end: s.t_end,
                        t0: s.fit.poly.t0,
                        coeffs: s.fit.poly.si_coeffs(),
                        photons: s.fit.n,
                        rms_m: (s.fit.rss / s.fit.n.max(1) as f64).sqrt(),
                        begins: s.begins,
                    })
                    .collect(),
            })
            .collect();
        Trajectories { targets }
    }

    pub fn read(path: &Path) -> Result<Trajectories> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| Error::at(path, e.line(), None, format!("not a TRAJ.json: {e}")))
    }

    /// Writes the file (`-`: standard output).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_output(path, |w| {
            serde_json::to_writer_pretty(&mut *w, self)
                .map_err(|e| Error::file(path, e.to_string()))?;
            writeln!(w).map_err(|e| Error::io(path, e))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_device_is_written_to_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let null = Path::new("/dev/null");
        write_atomically(null, |w| w.write_all(b"t,range,target\n")).unwrap();
        let kind = std::fs::metadata(null).unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/null is no longer a device");
    }
}
