//! `vbspc simulate`: simulate a pass: photons with a `truth` column, and the truth as JSON.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::io::output::RunOutputs;
use vbspc::sim::{simulate, simulate_crd, write_simulation, Scenario, Truth};

use crate::cli::args::scenario;

#[derive(Args)]
pub struct SimulateArgs {
    /// A named scene (see --list), or the Table 1 scene.
    #[arg(long, default_value = "table1")]
    preset: String,
    /// A TOML scenario file instead of a preset.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the scenario's duration (s).
    #[arg(long)]
    duration: Option<f64>,
    /// Passes to simulate (seeds on from the scenario's, one after another in the day);
    /// more than one needs a CRD output (.frd), whose filter flags are then the truth.
    #[arg(long, default_value_t = 1)]
    passes: u32,
    /// PHOTONS.csv (t, range, truth), or a CRD file (.frd) whose filter flags are the truth;
    /// `-` writes standard output.
    #[arg(long, short, visible_alias = "out")]
    output: Option<PathBuf>,
    /// truth.json: the scenario with its true polynomials.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// List the presets and exit.
    #[arg(long)]
    list: bool,
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let SimulateArgs {
        preset,
        scenario: file,
        seed,
        duration,
        passes,
        output,
        truth,
        list,
    } = args;
    if list {
        println!("{}", Scenario::PRESETS.join("\n"));
        return Ok(());
    }
    let sc = scenario(&preset, file.as_deref(), seed, duration)?;
    let output = output.ok_or_else(|| Error::usage("simulate needs --output PHOTONS.csv"))?;
    let written = RunOutputs::check(
        &[],
        &[("--output", Some(&output)), ("--truth", truth.as_deref())],
    )?;
    if vbspc::io::crd::is_crd_path(&output) {
        let photons = simulate_crd(&sc, passes, &output)?;
        crate::cli::say!(
            "{passes} pass(es), {photons} photons written as CRD (flags: 2 = signal, 1 = noise)"
        );
        return Ok(());
    }
    if passes != 1 {
        return Err(Error::usage(
            "--passes needs a CRD output (--output NIGHT.frd)",
        ));
    }
    let sim = simulate(&sc);
    written.undo_on_error((|| {
        write_simulation(&sim, &output)?;
        match &truth {
            Some(p) => Truth::of(&sc, &sim).write(p),
            None => Ok(()),
        }
    })())?;
    let signal = sim.truth.iter().filter(|&&k| k != 0).count();
    crate::cli::say!(
        "{} pulses, {} photons ({signal} signal), noise {:.3} per pulse",
        sim.n_pulses,
        sim.photons.len(),
        sim.lam
    );
    Ok(())
}
