//! `vbspc score`: score labels against a simulated truth (the `truth` column).

use std::path::PathBuf;

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::io::output::Trajectories;
use vbspc::io::table;
use vbspc::score::{classify, with_trajectories, Score};
use vbspc::sim::Truth;

#[derive(Args)]
pub struct ScoreArgs {
    /// Photon CSV with a `truth` column (as `simulate` writes it).
    photons: PathBuf,
    /// LABELS.csv with a `target` column.
    labels: PathBuf,
    /// truth.json from `simulate`, for trajectory errors.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// TRAJ.json from `extract`.
    #[arg(long)]
    trajectories: Option<PathBuf>,
}

pub fn run(args: ScoreArgs) -> Result<()> {
    let ScoreArgs {
        photons,
        labels,
        truth,
        trajectories,
    } = args;
    let truth_col = table::read_targets(&photons, "truth")?;
    let label_col = table::read_targets(&labels, "target")?;
    if truth_col.len() != label_col.len() {
        return Err(Error::file(
            &labels,
            format!(
                "{} rows, but {} has {}",
                label_col.len(),
                photons.display(),
                truth_col.len()
            ),
        ));
    }
    let mut s = classify(&truth_col, &label_col);
    if let (Some(tp), Some(jp)) = (truth, trajectories) {
        let sc = Truth::read(&tp)?.scenario;
        let traj = Trajectories::read(&jp)?;
        let ph = table::read_photons(&photons)?;
        s = with_trajectories(
            s,
            &ph,
            &truth_col,
            &label_col,
            &traj,
            &sc.targets,
            sc.reference_epoch(),
        );
    }
    print_score(&s);
    Ok(())
}

/// The scores as `score` and `demo` print them.
pub fn print_score(s: &Score) {
    println!(
        "photons {}  signal {}  recall {:.3}  precision {:.3}  accuracy {:.4}  F1 {:.3}",
        s.photons, s.signal, s.recall, s.precision, s.accuracy, s.f1
    );
    if let (Some(a), Some(b)) = (s.fit_rms_m, s.oracle_fit_rms_m) {
        println!(
            "trajectory RMS error {:.2} mm (least squares on the true signal photons: {:.2} mm)",
            a * 1e3,
            b * 1e3
        );
    }
}
