//! `vbspc batch`: every pass of every file (CRD or photon CSV) into a folder, streamed and resumable.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::Result;
use vbspc::jobs::batch::{batch, summary_table};

use crate::cli::args::RunArgs;

#[derive(Args)]
pub struct BatchArgs {
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The output folder: NAME.PASS.labels.csv, .traj.json, .summary.json, and summary.csv.
    #[arg(long)]
    out: PathBuf,
    /// Count malformed CRD records as warnings instead of failing.
    #[arg(long)]
    lenient: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: BatchArgs) -> Result<()> {
    let BatchArgs {
        inputs,
        out,
        lenient,
        run,
    } = args;
    let cfg = run.config()?;
    let tools = run.tools(None)?;
    let method = tools.method();
    let r = batch(&inputs, &out, &cfg, &method, lenient)?;
    print!("{}", summary_table(&r.rows));
    eprintln!(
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
