//! `vbspc compare`: O-C, Hough and VBSPC (CPU and GPU) on the same simulated passes, beside the
//! paper's Table 1; a CSV and a figure of the methods side by side.

use std::path::PathBuf;

use clap::Args;

use vbspc::backend::{self, Choice};
use vbspc::config::Config;
use vbspc::error::{Error, Result};
use vbspc::io::output::{write_atomically, RunOutputs};
use vbspc::jobs::compare::{compare, Setup};

use crate::cli::args::{mib, notice, scenario};

#[derive(Args)]
pub struct CompareArgs {
    /// The scene (the paper's Table 1 conditions by default).
    #[arg(long, default_value = "table1")]
    preset: String,
    /// A TOML scenario file instead of a preset.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Runs, with seeds from the scenario's seed on.
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// The first run's seed (default: the scene's own).
    #[arg(long)]
    seed: Option<u64>,
    /// The time bias (s) of the prediction O-C gets.
    #[arg(long, default_value_t = 0.1)]
    prediction_bias: f64,
    /// The Hough accumulator's memory budgets (MiB), a row each: finer grids cost more.
    #[arg(long, value_delimiter = ',', default_values_t = [8.0, 64.0])]
    hough_memory: Vec<f64>,
    /// Also run the baselines through VBSPC's growth, test, polish and labels (extra rows).
    #[arg(long)]
    refine: bool,
    /// A figure of the methods side by side: F1 with its spread, and time on a log scale,
    /// the paper's values marked (FIG.png or FIG.svg).
    #[arg(long)]
    figure: Option<PathBuf>,
    /// auto: GPU rows when an adapter exists; gpu: insist; cpu: CPU rows only.
    #[arg(long, value_enum, default_value = "auto")]
    backend: Choice,
    /// Prefer the GPU adapter whose name contains this (case-insensitive).
    #[arg(long)]
    adapter: Option<String>,
    /// Also write the table as CSV.
    #[arg(long, short = 'o', visible_aliases = ["out", "output"])]
    csv: Option<PathBuf>,
}

pub fn run(args: CompareArgs) -> Result<()> {
    let CompareArgs {
        preset,
        scenario: file,
        runs,
        seed,
        prediction_bias,
        hough_memory,
        refine,
        figure,
        backend,
        adapter,
        csv,
    } = args;
    let scene = file
        .as_ref()
        .map_or(format!("{preset} preset"), |f| f.display().to_string());
    let sc = scenario(&preset, file.as_deref(), seed, None)?;
    if runs == 0 {
        return Err(Error::usage("--runs must be at least 1"));
    }
    if !prediction_bias.is_finite() {
        return Err(Error::usage(
            "--prediction-bias must be a number of seconds",
        ));
    }
    let outputs = [("--csv", csv.as_deref()), ("--figure", figure.as_deref())];
    let written = RunOutputs::check(&[], &outputs)?;
    let memories = (hough_memory.iter())
        .map(|&m| mib(m, "hough-memory"))
        .collect::<Result<Vec<_>>>()?;
    let gpu = backend::gpu_for(backend, adapter.as_deref(), notice)?;
    let setup = Setup {
        runs,
        bias: prediction_bias,
        memories,
        gpu,
        refine,
    };
    let c = compare(&sc, &Config::default(), &setup)?;
    print!("{}", c.table());
    written.undo_on_error((|| {
        if let Some(p) = &csv {
            write_atomically(p, |w| w.write_all(c.csv().as_bytes()))?;
        }
        if let Some(p) = &figure {
            let title = format!("the methods on {runs} runs of the {scene}");
            vbspc::plot::write_as(p, &vbspc::plot::methods(&title, &c.results())?)?;
        }
        Ok(())
    })())
}
