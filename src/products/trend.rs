//! The pass trend: one smooth curve through a target's signal over the whole pass, and the
//! screening about it that the ILRS normal-point algorithm prescribes.
//!
//! A station takes its residuals about a pass fit (prediction plus a smooth correction) and
//! rejects those beyond a multiple of their RMS until none is left. Here the fit is one
//! polynomial of the squared range over the pass (`fit::fit_poly`'s squared model: the range
//! of an orbit is the length of a position that moves smoothly, so its square is a series in
//! time that converges over a whole pass, where the range's own Taylor series does not reach
//! past the closest approach), its degree the one that best predicts each return from the
//! others.

use crate::fit::{fit_poly, press, Fit, PASS_DEGREE};

/// Residuals beyond this many RMS are rejected, as the Herstmonceux recommendation does: a
/// Gaussian signal loses 0.27 % of its returns, a noise return near the band is gone.
pub const REJECT_SIGMA: f64 = 3.0;

/// Rejection rounds; each removes what the last fit shows up, and two or three suffice.
const ROUNDS: usize = 20;

/// The trend of one target's signal and which returns survive its screening.
#[derive(Clone, Debug)]
pub struct Trend {
    pub fit: Fit,
    /// Per input return: kept after the screening.
    pub kept: Vec<bool>,
    /// RMS of the kept residuals (m).
    pub rms: f64,
}

impl Trend {
    pub fn eval(&self, t: f64) -> f64 {
        self.fit.poly.eval(t)
    }
}

/// The trend through `(t, r)` (a target's signal, in time order), screened until no return
/// lies beyond `REJECT_SIGMA` RMS; `None` for fewer returns than a line needs.
pub fn pass_trend(t: &[f64], r: &[f64]) -> Option<Trend> {
    // The squared model only where the ranges are an orbit's (a table's relative ranges can
    // be near zero or negative, where it means nothing).
    let squared = r.iter().all(|&x| x >= crate::extract::pass::ORBITAL_RANGE);
    let mut kept = vec![true; t.len()];
    let mut round = 0;
    loop {
        round += 1;
        let (kt, kr): (Vec<f64>, Vec<f64>) = (0..t.len())
            .filter(|&i| kept[i])
            .map(|i| (t[i], r[i]))
            .unzip();
        let fit = by_prediction(&kt, &kr, squared)?;
        let rms = (fit.rss / fit.n as f64).sqrt();
        let next: Vec<bool> = (0..t.len())
            .map(|i| deleted(&fit, kept[i], t[i], r[i]).abs() <= REJECT_SIGMA * rms)
            .collect();
        if next == kept || round == ROUNDS || next.iter().filter(|&&k| k).count() <= 2 {
            return Some(Trend { fit, kept, rms });
        }
        kept = next;
    }
}

/// The residual of `(t, r)` about the fit made without it: a return in the fit (`fitted`)
/// pulled the curve towards itself by its leverage `h`, so its own residual is `1 - h` of
/// that. At a pass's ends, where a polynomial's leverage nears 1, a lone far return would
/// otherwise bend the trend through itself and pass.
fn deleted(fit: &Fit, fitted: bool, t: f64, r: f64) -> f64 {
    let e = r - fit.poly.eval(t);
    if fitted {
        e / (1.0 - fit.poly.leverage(t)).max(1e-6)
    } else {
        e
    }
}

/// The degree that predicts each return best from the others (the least sum of squared
/// deleted residuals, PRESS): a normal point is the trend's prediction at its epoch, and a
/// trend too stiff leaves a curvature error in every bin that no averaging removes, where
/// BIC's heavier price per term would accept one. The search stops two degrees past the
/// best, so a dense pass costs a few fits, not `PASS_DEGREE`.
fn by_prediction(t: &[f64], r: &[f64], squared: bool) -> Option<Fit> {
    let mut best: Option<(f64, Fit)> = None;
    let mut misses = 0;
    for d in 1..=PASS_DEGREE {
        let Some(fit) = fit_poly(t, r, None, d, squared) else {
            break;
        };
        let press = press(&fit, t, r, None);
        if best.as_ref().is_none_or(|(p, _)| press < *p) {
            best = Some((press, fit));
            misses = 0;
        } else {
            misses += 1;
            if misses == 2 {
                break;
            }
        }
    }
    best.map(|(_, f)| f)
        .or_else(|| fit_poly(t, r, None, 0, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A LEO pass: the range from a station to a circular orbit 800 km up, 10 minutes, with
    /// centimetre jitter and a few far returns.
    fn leo(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (re, a): (f64, f64) = (6.371e6, 6.371e6 + 8.0e5);
        let rate = (3.986e14 / (a * a * a)).sqrt();
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut t, mut r, mut truth) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let ti = -300.0 + 600.0 * i as f64 / n as f64;
            let c = 0.98 * (rate * ti).cos();
            let true_r = (re * re + a * a - 2.0 * re * a * c).sqrt();
            // Box-Muller on two uniforms: 1 cm jitter.
            let g = (-2.0 * uniform().max(1e-300).ln()).sqrt()
                * (std::f64::consts::TAU * uniform()).cos();
            let far = if i % 97 == 0 { 5.0 } else { 0.0 };
            t.push(ti);
            r.push(true_r + 0.01 * g + far);
            truth.push(true_r);
        }
        (t, r, truth)
    }

    #[test]
    fn one_trend_follows_a_whole_leo_pass_to_the_jitter_and_rejects_far_returns() {
        let (t, r, truth) = leo(3000);
        let trend = pass_trend(&t, &r).expect("a trend");
        assert!((trend.rms - 0.01).abs() < 0.001, "rms {}", trend.rms);
        // Every far return goes, and no more of the others than a Gaussian's 3-sigma tails.
        for i in (0..t.len()).step_by(97) {
            assert!(!trend.kept[i], "far return {i} kept");
        }
        let lost = (0..t.len())
            .filter(|&i| i % 97 != 0 && !trend.kept[i])
            .count();
        assert!(lost <= 20, "{lost} signal returns rejected");
        let worst = (0..t.len())
            .map(|i| (trend.eval(t[i]) - truth[i]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.003, "the trend strays {worst} m from the orbit");
    }
}
