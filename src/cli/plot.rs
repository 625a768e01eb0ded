//! `vbspc plot`: plot a labelled pass: photons coloured by target, with the fitted trajectories.

use std::path::{Path, PathBuf};

use clap::Args;

use vbspc::error::Result;
use vbspc::io::output::RunOutputs;
use vbspc::io::table;

#[derive(Args)]
pub struct PlotArgs {
    /// LABELS.csv from `extract` (columns t, range, target).
    labels: PathBuf,
    /// TRAJ.json from `extract`: the fits drawn over the photons.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    /// FIG.svg or FIG.png.
    #[arg(long, short, visible_alias = "out")]
    output: PathBuf,
    /// The figure's title.
    #[arg(long, default_value = "photons by label, with the fitted trajectories")]
    title: String,
}

pub fn run(args: PlotArgs) -> Result<()> {
    let PlotArgs {
        labels,
        trajectories,
        output,
        title,
    } = args;
    let inputs: Vec<&Path> = std::iter::once(labels.as_path())
        .chain(trajectories.as_deref())
        .collect();
    RunOutputs::check(&inputs, &[("--output", Some(&output))])?;
    let photons = table::read_photons(&labels)?;
    let targets = table::read_targets(&labels, "target")?;
    let curves = match trajectories {
        Some(p) => vbspc::plot::curves_of(&vbspc::io::output::Trajectories::read(&p)?),
        None => Vec::new(),
    };
    let axes = vbspc::plot::Axes {
        title: &title,
        x: "t (s)",
        y: "range",
    };
    let svg = vbspc::plot::photons(&axes, &photons.t, &photons.range, &targets, &curves)?;
    vbspc::plot::write_as(&output, &svg)
}
