//! What a file's job is given (where to write, how to read) and what it reports, pass by
//! pass: shared by whole-file extraction (`job`) and its time blocks (`blocks`).

use std::path::PathBuf;

use crate::extract::track::Extraction;

/// Where `extract` writes.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub labels: PathBuf,
    pub trajectories: Option<PathBuf>,
    pub crd_out: Option<PathBuf>,
}

/// What one pass (a CRD pass, or a block of a photon table) gave.
pub struct PassReport {
    pub name: String,
    pub photons: usize,
    /// Photons labelled signal.
    pub signal: usize,
    /// The extraction; its labels may be gone (written already).
    pub ex: Extraction,
}

/// What one input gave, pass by pass.
pub struct Report {
    pub passes: Vec<PassReport>,
    /// Malformed records skipped under `--lenient`.
    pub warnings: usize,
}

/// How an input is read.
#[derive(Clone, Copy, Debug)]
pub struct Reading {
    /// CRD: count malformed records as warnings instead of failing.
    pub lenient: bool,
    /// Photon tables: photons per block (see `jobs::blocks`).
    pub block: usize,
}
