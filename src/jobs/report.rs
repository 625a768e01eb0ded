//! What a file's job is given (where to write, how to read) and what it reports, pass by
//! pass: shared by whole-file extraction (`job`) and its time blocks (`blocks`).

use std::path::PathBuf;

use crate::extract::track::Extraction;
use crate::products::normal_points::{NpSettings, TargetProducts};

/// Where `extract` writes.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub labels: PathBuf,
    pub trajectories: Option<PathBuf>,
    pub crd_out: Option<PathBuf>,
    /// `--in-place`: `crd_out` is the CRD input itself, whose original is first kept here.
    pub backup: Option<PathBuf>,
    /// Normal points: CRD, or CSV where the name ends in `.csv`.
    pub normal_points: Option<PathBuf>,
    pub np: NpSettings,
}

/// What one pass (a CRD pass, or a block of a photon table) gave.
pub struct PassReport {
    pub name: String,
    pub photons: usize,
    /// Photons labelled signal.
    pub signal: usize,
    /// The extraction; its labels may be gone (written already).
    pub ex: Extraction,
    /// Each target's trend, normal points and pass statistics, where they were asked for.
    pub products: Vec<TargetProducts>,
}

/// What one input gave, pass by pass.
pub struct Report {
    pub passes: Vec<PassReport>,
    /// Malformed records skipped under `--lenient`.
    pub warnings: usize,
}

/// An input's format: `None` in a [`Reading`] tells it by content.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A photon table with `t` and `range` columns.
    Csv,
    /// An ILRS CRD full-rate file.
    Crd,
}

/// How an input is read.
#[derive(Clone, Copy, Debug)]
pub struct Reading {
    /// The input's format, or `None` to tell it by content (a first record `H1` is CRD).
    pub format: Option<Format>,
    /// CRD: count malformed records as warnings instead of failing.
    pub lenient: bool,
    /// Photon tables: photons per block (see `jobs::blocks`).
    pub block: usize,
}
