//! `vbspc score`: score labels against a simulated truth (the `truth` column).

use std::path::{Path, PathBuf};

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::io::crd;
use vbspc::io::output::Trajectories;
use vbspc::io::table;
use vbspc::photons::Photons;
use vbspc::score::{classify, same_rows, with_trajectories, Score};
use vbspc::sim::Truth;

#[derive(Args)]
pub struct ScoreArgs {
    /// Photon CSV with a `truth` column (as `simulate` writes it), or the CRD file the labels
    /// came from: then scored against the station's filter flags.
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
    let label_col = table::read_targets(&labels, "target")?;
    let labelled = table::read_photons(&labels)?;
    if crd::is_crd_input(&photons) {
        return score_crd(&photons, &labels, &labelled, &label_col);
    }
    let ph = table::read_photons(&photons)?;
    same_rows(&ph, &labelled, &labels)?;
    let truth_col = table::read_targets(&photons, "truth")?;
    let mut s = classify(&truth_col, &label_col);
    if let (Some(tp), Some(jp)) = (truth, trajectories) {
        let sc = Truth::read(&tp)?.scenario;
        let traj = Trajectories::read(&jp)?;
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

/// Labels of a CRD file scored against the station's own filter flags, on the records it
/// flagged (2 signal, 1 noise; 0, unknown, left out).
fn score_crd(file: &Path, labels: &Path, labelled: &Photons, label_col: &[u32]) -> Result<()> {
    let (crd, _) = crd::read(file, false)?;
    let records = Photons {
        t: crd
            .passes
            .iter()
            .flat_map(|p| p.t.iter().copied())
            .collect(),
        range: crd
            .passes
            .iter()
            .flat_map(|p| p.range.iter().copied())
            .collect(),
    };
    same_rows(&records, labelled, labels)?;
    let flags: Vec<u8> = crd
        .passes
        .iter()
        .flat_map(|p| p.flag.iter().copied())
        .collect();
    let (truth, ours): (Vec<u32>, Vec<u32>) = flags
        .iter()
        .zip(label_col)
        .filter(|(&f, _)| f != 0)
        .map(|(&f, &l)| (u32::from(f == 2), l))
        .unzip();
    if truth.is_empty() {
        return Err(Error::file(
            file,
            "no record carries a station filter flag (all 0): nothing to score against",
        ));
    }
    println!(
        "against the station's filter flags, on the {} records it flagged:",
        truth.len()
    );
    print_score(&classify(&truth, &ours));
    Ok(())
}
