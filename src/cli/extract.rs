//! `vbspc extract`: label every photon of a CSV (t, range) or CRD full-rate file as noise or target k.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::jobs::job::extract_file;
use vbspc::jobs::report::{Outputs, PassReport, Reading};

use crate::cli::args::RunArgs;

#[derive(Args)]
pub struct ExtractArgs {
    /// Photon table (CSV; `-` reads standard input) or CRD full-rate file (.frd, .fr2, .crd).
    input: PathBuf,
    /// LABELS.csv: every input row and column plus `target` (0 = noise); `-` writes standard output.
    #[arg(long, short)]
    output: PathBuf,
    /// TRAJ.json: the fitted trajectories as polynomial segments.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    /// For CRD input: a copy of the file with filter flags set from the labels.
    #[arg(long)]
    crd_out: Option<PathBuf>,
    /// Count malformed CRD records as warnings instead of failing.
    #[arg(long)]
    lenient: bool,
    /// Photons per time block: a table of more than 1.5 blocks is streamed and extracted block
    /// by block (memory stays bounded; it must then be in time order); tracks keep their ids.
    #[arg(long, default_value_t = vbspc::jobs::blocks::BLOCK)]
    block_photons: usize,
    /// Print stage times.
    #[arg(long)]
    timings: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: ExtractArgs) -> Result<()> {
    let ExtractArgs {
        input,
        output,
        trajectories,
        crd_out,
        lenient,
        block_photons,
        timings,
        run,
    } = args;
    let cfg = run.config()?;
    let tools = run.tools(None)?;
    let method = tools.method();
    let out = Outputs {
        labels: output,
        trajectories,
        crd_out,
    };
    if block_photons == 0 {
        return Err(Error::new("--block-photons must be at least 1"));
    }
    let reading = Reading {
        lenient,
        block: block_photons,
    };
    let report = extract_file(&input, &out, &cfg, &method, reading)?;
    if report.warnings > 0 {
        eprintln!(
            "warning: {} malformed record(s) in {} skipped (--lenient)",
            report.warnings,
            input.display()
        );
    }
    for PassReport {
        name,
        photons: n,
        signal: found,
        ex,
    } in &report.passes
    {
        eprintln!(
            "{name}: {n} photons, {} target(s), {found} signal photons, {}",
            ex.tracks.len(),
            method.describe()
        );
        for note in &ex.notes {
            eprintln!("  note: {note}");
        }
        if timings {
            // One line per stage, summed over the windows the search tried.
            let mut stages: Vec<(&str, f64, usize)> = Vec::new();
            for &(stage, s) in &ex.timings {
                match stages.iter_mut().find(|x| x.0 == stage) {
                    Some(x) => (x.1, x.2) = (x.1 + s, x.2 + 1),
                    None => stages.push((stage, s, 1)),
                }
            }
            for (stage, s, n) in &stages {
                eprintln!("  {stage:<20} {:9.2} ms  ({n}x)", s * 1e3);
            }
            let vote_s: f64 = stages.iter().filter(|x| x.0 == "vote").map(|x| x.1).sum();
            eprintln!(
                "  {:<20} {:.3e}  ({:.1} Mpairs/s over the vote stage)",
                "pairs voted",
                ex.pairs as f64,
                ex.pairs as f64 / vote_s.max(1e-9) * 1e-6
            );
        }
    }
    Ok(())
}
