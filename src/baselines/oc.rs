//! The O-C (observed minus computed) baseline, in the style of Degnan's SLR2000 and Poisson
//! filters: residuals against a prediction, a residual histogram per time frame, the photons of
//! each frame's significant peak taken as signal and fitted (as published), or handed to the
//! same growth and fit as VBSPC (`Finish::Refined`, `extract::extract_seeded`).
//!
//! A prediction's time bias makes the signal's residual drift; short frames keep the drift
//! inside one peak, long frames hold more signal. The frame length is therefore not a knob: it
//! doubles from the first VBSPC window to the whole pass, and the length whose significant
//! peaks hold the most photons wins.

use std::path::Path;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::pass::Pass;
use crate::extract::search::{extract_seeded, Finish};
use crate::extract::track::Extraction;
use crate::io::output::Trajectories;
use crate::io::table;
use crate::photons::Photons;
use crate::stats::ln_poisson_tail;

/// The station's predicted range as a function of the epoch.
#[derive(Clone, Debug)]
pub enum Prediction {
    /// Samples `(t, range)`, strictly increasing in `t`, linearly interpolated (and extrapolated
    /// from the end samples).
    Table { t: Vec<f64>, r: Vec<f64> },
    /// Polynomial segments (a `TRAJ.json`'s first target); outside them, the nearest segment.
    Poly(Vec<crate::io::output::SegmentOut>),
}

impl Prediction {
    /// A `PRED.csv` (columns `t`, `range`, any order, rows in any order) or a `TRAJ.json`.
    pub fn read(path: &Path) -> Result<Prediction> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            let segments = Trajectories::read(path)?
                .targets
                .into_iter()
                .next()
                .map(|t| t.segments)
                .filter(|s| !s.is_empty())
                .ok_or_else(|| Error::file(path, "the trajectory file holds no segment"))?;
            return Ok(Prediction::Poly(segments));
        }
        let p = table::read_photons(path)?;
        Prediction::from_samples(p.t, p.range).map_err(|m| Error::file(path, m))
    }

    /// Samples in any order; two samples at one epoch are an error.
    pub fn from_samples(t: Vec<f64>, r: Vec<f64>) -> std::result::Result<Prediction, String> {
        let mut order: Vec<usize> = (0..t.len()).collect();
        order.sort_by(|&a, &b| t[a].total_cmp(&t[b]));
        let (t, r): (Vec<f64>, Vec<f64>) = order.iter().map(|&i| (t[i], r[i])).unzip();
        if t.len() < 2 {
            return Err("a prediction needs at least two samples".into());
        }
        if let Some(w) = t.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("two prediction samples at t = {}", w[0]));
        }
        Ok(Prediction::Table { t, r })
    }

    /// `f` sampled at 4097 epochs over `[t0, t1]`: a simulated station's prediction.
    pub fn sampled(t0: f64, t1: f64, f: impl Fn(f64) -> f64) -> Prediction {
        let t: Vec<f64> = (0..=4096)
            .map(|k| t0 + (t1 - t0).max(1e-9) * k as f64 / 4096.0)
            .collect();
        let r = t.iter().map(|&x| f(x)).collect();
        Prediction::Table { t, r }
    }

    pub fn eval(&self, x: f64) -> f64 {
        match self {
            Prediction::Table { t, r } => {
                let k = t.partition_point(|&v| v <= x).clamp(1, t.len() - 1);
                let f = (x - t[k - 1]) / (t[k] - t[k - 1]);
                r[k - 1] + f * (r[k] - r[k - 1])
            }
            Prediction::Poly(segs) => {
                let s = segs
                    .iter()
                    .min_by(|a, b| {
                        let d = |s: &&crate::io::output::SegmentOut| {
                            (s.t_start - x).max(x - s.t_end).max(0.0)
                        };
                        d(a).total_cmp(&d(b))
                    })
                    .expect("a prediction has a segment");
                crate::fit::horner(&s.coeffs, x - s.t0)
            }
        }
    }
}

/// O-C over one pass: at most one target, the predicted one.
pub fn extract_oc(
    photons: &Photons,
    prediction: &Prediction,
    cfg: &Config,
    finish: Finish,
) -> Result<Extraction> {
    extract_seeded(photons, cfg, finish, |pass, w| {
        Ok(seed(pass, prediction, w, cfg))
    })
}

/// The photons of the significant residual peaks at the best frame length, as one seed.
fn seed(pass: &Pass, prediction: &Prediction, w: f64, cfg: &Config) -> Vec<Vec<usize>> {
    let n = pass.len();
    let e: Vec<f64> = (0..n)
        .map(|i| pass.r[i] - prediction.eval(pass.t[i]))
        .collect();
    let mut sorted = e.clone();
    sorted.sort_by(f64::total_cmp);
    let q = |f: f64| sorted[((n - 1) as f64 * f) as usize];
    // The histogram spans the central 99 % of the residuals (the gate about the prediction).
    let (lo, hi) = (q(0.005), q(0.995));
    // Bins of two jitters; a peak is two adjacent bins, so a signal spread of +-2 jitter fits.
    let bin = 2.0 * cfg.jitter;
    let n_bins = (((hi - lo) / bin).ceil() as usize).max(2);
    let duration = pass.t[n - 1] - pass.t[0];
    let mut best: Vec<usize> = Vec::new();
    let mut frame = w;
    loop {
        let found = peaks(pass, &e, (lo, bin, n_bins), frame, cfg);
        if found.len() > best.len() {
            best = found;
        }
        if frame >= duration {
            break;
        }
        frame = (2.0 * frame).min(duration);
    }
    if best.is_empty() {
        Vec::new()
    } else {
        vec![best]
    }
}

/// The photons in each frame's residual peak where that peak is more than chance: a Poisson
/// tail against the frame's mean count per peak width, corrected for the peaks looked at.
fn peaks(
    pass: &Pass,
    e: &[f64],
    (lo, bin, n_bins): (f64, f64, usize),
    frame: f64,
    cfg: &Config,
) -> Vec<usize> {
    let n = pass.len();
    let n_frames = ((pass.t[n - 1] - pass.t[0]) / frame).floor() as usize + 1;
    let ln_trials = ((n_bins * n_frames) as f64).ln();
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let end = pass
            .t
            .partition_point(|&x| x < pass.t[start] + frame)
            .max(start + 1);
        let mut h = vec![0u32; n_bins];
        for &v in &e[start..end] {
            let k = ((v - lo) / bin).floor();
            if k >= 0.0 && (k as usize) < n_bins {
                h[k as usize] += 1;
            }
        }
        let (m, count) = (0..n_bins - 1)
            .map(|m| (m, h[m] + h[m + 1]))
            .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
            .expect("two bins");
        let mu = (end - start) as f64 * 2.0 / n_bins as f64;
        if ln_poisson_tail(count as u64, mu) < cfg.false_alarm.ln() - ln_trials {
            let (a, b) = (lo + m as f64 * bin, lo + (m + 2) as f64 * bin);
            out.extend((start..end).filter(|&i| e[i] >= a && e[i] < b));
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_interpolates_and_extrapolates_linearly() {
        let p = Prediction::from_samples(vec![2.0, 0.0, 1.0], vec![4.0, 0.0, 1.0]).unwrap();
        assert_eq!(p.eval(0.5), 0.5);
        assert_eq!(p.eval(1.5), 2.5);
        assert_eq!(p.eval(3.0), 7.0);
        assert_eq!(p.eval(-1.0), -1.0);
        assert!(Prediction::from_samples(vec![1.0, 1.0], vec![0.0, 1.0]).is_err());
    }
}
