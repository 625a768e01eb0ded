//! The paper's Recall, Accuracy and Precision, plus F1 (the figure that tells at low SNR, where
//! calling everything noise already scores accuracy 0.99) and the fitted trajectory's RMS error
//! against the truth.

use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};

use crate::fit::fit_poly;
use crate::fit::horner;
use crate::io::output::Trajectories;
use crate::photons::Photons;

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Score {
    pub photons: usize,
    pub signal: usize,
    pub tp: usize,
    pub fp: usize,
    pub fn_: usize,
    pub tn: usize,
    pub recall: f64,
    pub precision: f64,
    pub accuracy: f64,
    pub f1: f64,
    /// Worst RMS (m) over true targets of our trajectory minus the truth, at the signal epochs.
    pub fit_rms_m: Option<f64>,
    /// The same for a least-squares fit of the true degree on the true signal photons.
    pub oracle_fit_rms_m: Option<f64>,
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

/// Checks that the labelled rows are the photons' rows, in the same order: the same count, and
/// each row's `t` and `range` within a micro-unit (labels carry their input's columns), so that
/// labels of other photons, or of the same ones shuffled, are an error and not a score.
pub fn same_rows(photons: &Photons, labelled: &Photons, labels: &Path) -> Result<()> {
    if photons.len() != labelled.len() {
        return Err(Error::file(
            labels,
            format!(
                "{} rows, but the photons have {}; score labels against the photons they label",
                labelled.len(),
                photons.len()
            ),
        ));
    }
    let columns = [
        ("t", &photons.t, &labelled.t),
        ("range", &photons.range, &labelled.range),
    ];
    for i in 0..photons.len() {
        for (name, a, b) in columns {
            if (a[i] - b[i]).abs() > 1e-6 {
                return Err(Error::at(
                    labels,
                    i + 2,
                    Some(name),
                    format!(
                        "{} does not match the photons' {} in that row; the labels are of other photons, or in another order",
                        b[i], a[i]
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Signal/noise agreement of `labels` with `truth` (0 = noise, k = target k in both).
pub fn classify(truth: &[u32], labels: &[u32]) -> Score {
    let mut s = Score {
        photons: truth.len(),
        ..Default::default()
    };
    for (&t, &l) in truth.iter().zip(labels) {
        match (t != 0, l != 0) {
            (true, true) => s.tp += 1,
            (false, true) => s.fp += 1,
            (true, false) => s.fn_ += 1,
            (false, false) => s.tn += 1,
        }
    }
    s.signal = s.tp + s.fn_;
    s.recall = ratio(s.tp, s.tp + s.fn_);
    s.precision = ratio(s.tp, s.tp + s.fp);
    s.accuracy = ratio(s.tp + s.tn, s.photons);
    s.f1 = if s.tp + s.fp + s.fn_ == 0 {
        1.0
    } else {
        ratio(2 * s.tp, 2 * s.tp + s.fp + s.fn_)
    };
    s
}

/// The oracle's F1: photons labelled signal where they lie within a band of the nearest true
/// trajectory (`targets` the true polynomials about `t0`), at the band (0.5 to 6 jitters) that
/// scores best. No method that does not know the truth can do better on the same photons;
/// below 1 where noise falls inside the band or signal outside it.
pub fn oracle_f1(
    photons: &Photons,
    truth: &[u32],
    targets: &[Vec<f64>],
    t0: f64,
    jitter: f64,
) -> f64 {
    if targets.is_empty() {
        return f64::NAN;
    }
    let dist: Vec<f64> = (0..photons.len())
        .map(|i| {
            (targets.iter())
                .map(|c| (photons.range[i] - horner(c, photons.t[i] - t0)).abs())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    (5..=60)
        .map(|k10| {
            let band = jitter * k10 as f64 / 10.0;
            let labels: Vec<u32> = dist.iter().map(|&d| u32::from(d <= band)).collect();
            let signal: Vec<u32> = truth.iter().map(|&k| u32::from(k != 0)).collect();
            let s = classify(&signal, &labels);
            if s.f1.is_nan() {
                0.0
            } else {
                s.f1
            }
        })
        .fold(0.0, f64::max)
}

/// Adds trajectory errors: for each true target, our target sharing most of its photons.
pub fn with_trajectories(
    mut s: Score,
    photons: &Photons,
    truth: &[u32],
    labels: &[u32],
    traj: &Trajectories,
    targets: &[Vec<f64>],
    t0: f64,
) -> Score {
    let (mut ours, mut oracle) = (Vec::new(), Vec::new());
    for (k, c) in targets.iter().enumerate() {
        let idx: Vec<usize> = (0..truth.len())
            .filter(|&i| truth[i] == k as u32 + 1)
            .collect();
        let t: Vec<f64> = idx.iter().map(|&i| photons.t[i]).collect();
        let r: Vec<f64> = idx.iter().map(|&i| photons.range[i]).collect();
        let true_at = |x: f64| horner(c, x - t0);
        let rms = |e: Vec<f64>| {
            (!e.is_empty()).then(|| (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt())
        };
        if let Some(f) = fit_poly(&t, &r, None, c.len() - 1, false) {
            oracle.extend(rms(t
                .iter()
                .map(|&x| f.poly.eval(x) - true_at(x))
                .collect()));
        }
        let mut votes = std::collections::BTreeMap::<u32, usize>::new();
        for &i in &idx {
            if labels[i] != 0 {
                *votes.entry(labels[i]).or_default() += 1;
            }
        }
        let Some((&id, _)) = votes
            .iter()
            .max_by_key(|(&id, &n)| (n, std::cmp::Reverse(id)))
        else {
            ours.push(f64::INFINITY);
            continue;
        };
        let segs = traj
            .targets
            .iter()
            .find(|g| g.id == id)
            .map_or(&[][..], |g| &g.segments[..]);
        let errs: Vec<f64> = t
            .iter()
            .filter_map(|&x| {
                segs.iter()
                    .find(|s| s.t_start - 1e-9 <= x && x <= s.t_end + 1e-9)
                    .map(|s| horner(&s.coeffs, x - s.t0) - true_at(x))
            })
            .collect();
        ours.push(rms(errs).unwrap_or(f64::INFINITY));
    }
    let worst = |v: Vec<f64>| v.into_iter().reduce(f64::max);
    s.fit_rms_m = worst(ours);
    s.oracle_fit_rms_m = worst(oracle);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_oracle_takes_the_band_that_scores_best() {
        // A line r = t; signal within 0.01 of it, noise at 0.015 and far away.
        let photons = Photons {
            t: vec![0.0, 1.0, 2.0, 3.0, 4.0],
            range: vec![0.0, 1.01, 2.0, 3.015, 9.0],
        };
        let f1 = oracle_f1(&photons, &[1, 1, 1, 0, 0], &[vec![0.0, 1.0]], 0.0, 0.01);
        assert_eq!(f1, 1.0);
        let f1 = oracle_f1(&photons, &[1, 1, 1, 1, 0], &[vec![0.0, 1.0]], 0.0, 0.001);
        assert!((f1 - 2.0 * 2.0 / 6.0).abs() < 1e-12, "{f1}");
    }

    #[test]
    fn counts_and_ratios() {
        let s = classify(&[1, 1, 0, 0, 2], &[1, 0, 1, 0, 3]);
        assert_eq!((s.tp, s.fp, s.fn_, s.tn), (2, 1, 1, 1));
        assert!((s.f1 - 4.0 / 6.0).abs() < 1e-12);
        assert!((s.accuracy - 0.6).abs() < 1e-12);
        // Calling everything noise: accuracy stays high, F1 shows the failure.
        let s = classify(
            &[0; 99].iter().copied().chain([1]).collect::<Vec<_>>(),
            &[0; 100],
        );
        assert!(s.accuracy > 0.98 && s.f1 == 0.0);
    }
}
