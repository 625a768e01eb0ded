//! `vbspc compare`: o-C, Hough and VBSPC (CPU and GPU) on the same simulated passes, beside the paper's Table 1.

use std::path::PathBuf;

use clap::Args;

use vbspc::backend::{self, Choice};
use vbspc::config::Config;
use vbspc::error::{Error, Result};
use vbspc::io::output::write_atomically;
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
    /// The Hough accumulator's memory budget (MiB).
    #[arg(long, default_value_t = 64.0)]
    hough_memory: f64,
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
        backend,
        adapter,
        csv,
    } = args;
    let sc = scenario(&preset, file.as_deref(), seed, None)?;
    if runs == 0 {
        return Err(Error::usage("--runs must be at least 1"));
    }
    if !prediction_bias.is_finite() {
        return Err(Error::usage(
            "--prediction-bias must be a number of seconds",
        ));
    }
    let gpu = backend::gpu_for(backend, adapter.as_deref(), notice)?;
    let setup = Setup {
        runs,
        bias: prediction_bias,
        memory: mib(hough_memory, "hough-memory")?,
        gpu,
    };
    let c = compare(&sc, &Config::default(), &setup)?;
    print!("{}", c.table());
    if let Some(p) = csv {
        write_atomically(&p, |w| w.write_all(c.csv().as_bytes()))?;
    }
    Ok(())
}
