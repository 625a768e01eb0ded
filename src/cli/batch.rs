//! `vbspc batch`: every pass of every file (CRD or photon CSV) into a folder, streamed and resumable.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::jobs::batch::{batch, summary_table, BatchOptions};
use vbspc::jobs::study::Shard;

use crate::cli::args::{NpArgs, RunArgs};

#[derive(Args)]
pub struct BatchArgs {
    /// CRD full-rate files or photon CSVs, and folders (searched recursively for .frd, .fr2,
    /// .crd and .v2c files, any case).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The output folder: NAME.PASS.labels.csv, .traj.json, .residuals.png (the residuals
    /// about the pass trend, the normal points marked), .summary.json (with the pass
    /// statistics), and summary.csv (every pass in the folder); settings.json records what
    /// made them.
    #[arg(long, short = 'o', visible_alias = "output")]
    out: PathBuf,
    /// Count malformed CRD records as warnings instead of failing.
    #[arg(long)]
    lenient: bool,
    /// Redo every pass of a folder made with other settings (by default an error).
    #[arg(long)]
    force: bool,
    /// A folder for a copy of each CRD file with its filter flags set from the labels.
    #[arg(long)]
    crd_out: Option<PathBuf>,
    /// Write each pass's normal points: NAME.PASS.npt (CRD) for a CRD pass, NAME.PASS.np.csv
    /// for a photon table.
    #[arg(long)]
    np_out: bool,
    #[command(flatten)]
    np: NpArgs,
    /// Run only the i-th of N deterministic shares of the passes (by file and pass, stable as
    /// files are added), e.g. one Slurm array task each; `vbspc merge` joins their folders.
    #[arg(long, default_value = "0/1")]
    shard: String,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: BatchArgs) -> Result<()> {
    let BatchArgs {
        inputs,
        out,
        lenient,
        force,
        crd_out,
        np_out,
        np,
        shard,
        run,
    } = args;
    let cfg = run.config()?;
    let tools = run.tools(None)?;
    let method = tools.method();
    let opts = BatchOptions {
        lenient,
        force,
        crd_out,
        shard: Shard::parse(&shard).map_err(Error::usage)?,
        np: np.settings()?,
        np_out,
    };
    let r = batch(&inputs, &out, &cfg, &method, &opts)?;
    print!("{}", summary_table(&r.rows));
    crate::cli::say!(
        "{} pass(es), {} resumed from earlier runs, {}; summary in {}",
        r.rows.len(),
        r.resumed,
        method.describe(),
        out.join("summary.csv").display()
    );
    if r.warnings > 0 {
        eprintln!(
            "warning: {} malformed record(s) skipped (--lenient)",
            r.warnings
        );
    }
    Ok(())
}
