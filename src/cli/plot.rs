//! `vbspc plot`: plot a labelled pass: photons coloured by target, with the fitted
//! trajectories, or (`--residuals`) their residuals about the pass trend with the normal points.

use std::path::{Path, PathBuf};

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::io::output::RunOutputs;
use vbspc::io::table;
use vbspc::products::normal_points::{form, PassFacts};

use crate::cli::args::NpArgs;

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
    /// The figure's title (by default it says what is drawn, and for CRD labels which pass).
    #[arg(long)]
    title: Option<String>,
    /// Residuals: each return's range minus the pass trend against time, noise across the
    /// gate, the signal a band, the normal points marked.
    #[arg(long)]
    residuals: bool,
    /// For labels of a CRD file (a `pass` column): the pass to draw, 1 for the first.
    #[arg(long)]
    pass: Option<usize>,
    #[command(flatten)]
    np: NpArgs,
}

pub fn run(args: PlotArgs) -> Result<()> {
    let PlotArgs {
        labels,
        trajectories,
        output,
        title,
        residuals,
        pass,
        np,
    } = args;
    let inputs: Vec<&Path> = std::iter::once(labels.as_path())
        .chain(trajectories.as_deref())
        .collect();
    RunOutputs::check(&inputs, &[("--output", Some(&output))])?;
    let mut photons = table::read_photons(&labels)?;
    let mut targets = table::read_targets(&labels, "target")?;
    let passes = table::has_column(&labels, "pass")?
        .then(|| table::read_targets(&labels, "pass"))
        .transpose()?;
    let mut what = String::new();
    if let Some(passes) = &passes {
        let k = pass.unwrap_or(1);
        let keep: Vec<usize> = (0..passes.len())
            .filter(|&i| passes[i] as usize == k)
            .collect();
        if keep.is_empty() {
            let last = passes.iter().max().copied().unwrap_or(0);
            return Err(Error::usage(format!(
                "--pass {k}: {} holds passes 1 to {last}",
                labels.display()
            )));
        }
        let ids = table::read_row(&labels, &["station", "object", "start"], keep[0])?;
        what = format!("pass {k}, {}: ", ids.join(" "));
        photons = vbspc::photons::Photons {
            t: keep.iter().map(|&i| photons.t[i]).collect(),
            range: keep.iter().map(|&i| photons.range[i]).collect(),
        };
        targets = keep.iter().map(|&i| targets[i]).collect();
    } else if pass.is_some() {
        return Err(Error::usage(format!(
            "--pass: {} has no pass column (labels of a photon table are one pass)",
            labels.display()
        )));
    }
    let svg = if residuals {
        let products = form(
            (&photons.t, &photons.range, &targets),
            PassFacts::default(),
            &np.settings()?,
        );
        let title = title.unwrap_or(format!("{what}residuals"));
        let axes = vbspc::plot::Axes {
            title: &title,
            // CRD epochs count from the pass's first day; a table's are its own.
            x: if passes.is_some() {
                "t (s of the pass's first day)"
            } else {
                "t (s)"
            },
            y: "range minus the pass trend (m)",
        };
        vbspc::plot::residuals(&axes, (&photons.t, &photons.range, &targets), &products)?
    } else {
        let curves = match trajectories {
            Some(p) => vbspc::plot::curves_of(&vbspc::io::output::Trajectories::read(&p)?),
            None => Vec::new(),
        };
        let title = title.unwrap_or(format!(
            "{what}photons by label, with the fitted trajectories"
        ));
        let axes = vbspc::plot::Axes {
            title: &title,
            x: "t (s)",
            y: "range",
        };
        vbspc::plot::photons(&axes, &photons.t, &photons.range, &targets, &curves)?
    };
    vbspc::plot::write_as(&output, &svg)
}
