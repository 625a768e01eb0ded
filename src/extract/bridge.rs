//! A track carried across a gap by its pass's orbit (`fit::orbit`). The growth extends a track
//! by its polynomial, which does not extrapolate past a gap of tens of seconds; where an
//! orbital pass's track ends before the pass does, the orbit through its photons predicts where
//! the target lies beyond, with a standard error that widens with the distance, and the free
//! photons in that tube are taken as the target's where chance cannot put so many there.

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track::{claimed, Track};
use crate::fit::orbit::Orbit;
use crate::fit::{fit_piecewise, Model, PASS_DEGREE, STRONG_EVIDENCE};
use crate::stats::ln_poisson_tail;

/// The tube's half-width in standard errors of the carried range (the residuals' spread and the
/// orbit's own error beyond its photons, together): a signal photon falls outside it once in
/// 16 000.
const TUBE: f64 = 4.0;

/// How far the tube reaches beyond the track on a side, as multiples of the track's span, and
/// then to the pass's end: the nearest reach holds the least noise, the farther ones the
/// photons a long gap leaves. Each is a trial of the test (the look-elsewhere factor).
const REACHES: [f64; 3] = [0.25, 1.0, f64::INFINITY];

/// Carries, refits and widens, at most: each round's new photons narrow the orbit's error.
const ROUNDS: usize = 4;

/// Trims of a track's photons to those its orbit follows, at most.
const TRIMS: usize = 8;

/// A Gaussian's spread over its median absolute deviation.
const MAD_SIGMA: f64 = 1.4826;

/// The photons of a track an orbit is fitted to, at most (an even subsample of a dense
/// track's: the orbit has four parameters).
const MOST: usize = 500;

/// Every track of an orbital pass carried as far as its orbit takes it on each side, its new
/// photons among its members and its fit through all of them; tracks in the order found, each
/// taking only photons no track holds.
pub(crate) fn bridge(pass: &Pass, found: &mut [(Vec<usize>, Track)], cfg: &Config) {
    if !pass.orbital {
        return;
    }
    let mut taken = claimed(pass, found);
    for (members, track) in found.iter_mut() {
        let sigma = track.sigma.max(cfg.jitter);
        let mut gained = false;
        for _ in 0..ROUNDS {
            let Some((orbit, kept)) = orbit_of(pass, members, sigma) else {
                break;
            };
            let new = carried(pass, &orbit, &kept, &taken, cfg);
            if new.is_empty() {
                break;
            }
            for &i in &new {
                taken[i] = true;
            }
            members.extend(new);
            members.sort_unstable();
            gained = true;
        }
        // Carried: the members are the photons the orbit through all of them follows (noise
        // that a piece of the track's fit ran over leaves), and the fit goes through them.
        if let Some((orbit, _)) = gained.then(|| orbit_of(pass, members, sigma)).flatten() {
            let limit = TUBE * sigma.max(orbit.sigma);
            members.retain(|&i| (pass.r[i] - orbit.eval(pass.t[i])).abs() <= limit);
            refit(pass, members, track, cfg);
        }
    }
}

/// The free photons beyond the span of those the orbit follows (`kept`) that its tube holds,
/// on each side the reach where chance is least likely to have put them, if chance's
/// probability is under the false-alarm rate shared by the reaches of both sides.
fn carried(pass: &Pass, orbit: &Orbit, kept: &[usize], taken: &[bool], cfg: &Config) -> Vec<usize> {
    // Beyond the photons the orbit follows: a track's fit can run on over noise.
    let (a, b) = kept.iter().fold((f64::MAX, f64::MIN), |(a, b), &i| {
        (a.min(pass.t[i]), b.max(pass.t[i]))
    });
    let (first, last) = (pass.t[0], pass.t[pass.len() - 1]);
    let half = |t: f64| TUBE * orbit.sigma.hypot(orbit.spread(t));
    let limit = (cfg.false_alarm / (2 * REACHES.len()) as f64).ln();
    let mut out = Vec::new();
    for side in [-1.0, 1.0] {
        let mut best: Option<(f64, Vec<usize>)> = None;
        for reach in REACHES {
            let (from, to) = if side < 0.0 {
                ((a - reach * (b - a)).max(first), a)
            } else {
                (b, (b + reach * (b - a)).min(last))
            };
            if to - from < pass.period {
                continue;
            }
            let inside: Vec<usize> = pass
                .within((from, to))
                .filter(|&i| !taken[i])
                .filter(|&i| (pass.r[i] - orbit.eval(pass.t[i])).abs() <= half(pass.t[i]))
                .collect();
            // The noise expected in the tube: its width integrated over the reach's pulses.
            let steps = 32;
            let dt = (to - from) / steps as f64;
            let width: f64 = (0..steps)
                .map(|k| 2.0 * half(from + (k as f64 + 0.5) * dt))
                .sum::<f64>()
                * dt;
            let chance = pass.rho * width / pass.period;
            let p = ln_poisson_tail(inside.len() as u64, chance);
            if p < limit && best.as_ref().is_none_or(|(q, _)| p < *q) {
                best = Some((p, inside));
            }
        }
        out.extend(best.map(|(_, inside)| inside).unwrap_or_default());
    }
    out
}

/// The orbit of a track's photons and those it follows, trimmed of those beyond the tube of
/// the rest (a track's members can include noise), if it follows them at their spread `sigma`.
fn orbit_of(pass: &Pass, members: &[usize], sigma: f64) -> Option<(Orbit, Vec<usize>)> {
    let stride = members.len().div_ceil(MOST).max(1);
    let mut kept: Vec<usize> = members.iter().step_by(stride).copied().collect();
    for _ in 0..TRIMS {
        let (t, r): (Vec<f64>, Vec<f64>) = kept.iter().map(|&i| (pass.t[i], pass.r[i])).unzip();
        let orbit = Orbit::fit(&t, &r)?;
        let res: Vec<f64> = (t.iter().zip(&r))
            .map(|(&t, &r)| (r - orbit.eval(t)).abs())
            .collect();
        // The tube about a fit the noise pulls off is as wide as the median residual's
        // spread, which narrows round by round to the track's own.
        let mut sorted = res.clone();
        let mid = sorted.len() / 2;
        let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
        let limit = TUBE * sigma.max(MAD_SIGMA * median);
        let mut near: Vec<usize> = (kept.iter().zip(&res))
            .filter(|(_, &e)| e <= limit)
            .map(|(&i, _)| i)
            .collect();
        if near.len() == kept.len() && orbit.sigma > 2.0 * sigma {
            // A few far photons pull the whole fit off, and the median with it: the worst
            // tenth goes, while most of the track's photons stay.
            let k = sorted.len() - 1 - sorted.len() / 10;
            let worst = *sorted.select_nth_unstable_by(k, f64::total_cmp).1;
            near.retain(|&i| (pass.r[i] - orbit.eval(pass.t[i])).abs() < worst);
            if 2 * near.len() < members.len().div_ceil(stride) {
                return None;
            }
        }
        if near.len() == kept.len() {
            // An orbit that needs a wider spread than the track's does not describe it.
            return (orbit.sigma <= 2.0 * sigma).then_some((orbit, kept));
        }
        kept = near;
    }
    None
}

/// The track's fit through all its members, as the polish starts from it: the squared model
/// with every term an orbit's range needs on strong evidence, so that one curve can span the
/// gap the orbit carried it across.
fn refit(pass: &Pass, members: &[usize], track: &mut Track, cfg: &Config) {
    let (t, r): (Vec<f64>, Vec<f64>) = members.iter().map(|&i| (pass.t[i], pass.r[i])).unzip();
    let model = Model {
        free: 0,
        evidence: STRONG_EVIDENCE,
        orbit: PASS_DEGREE.saturating_sub(cfg.max_degree),
        ..pass.model(cfg.max_degree)
    };
    if let Some(fit) = fit_piecewise(&t, &r, None, model, 2 * (cfg.max_degree + 2)) {
        let (a, b) = fit.span();
        track.rate = members.len() as f64 / pass.pulses_in(a, b);
        (track.fit, track.photons) = (fit, members.len());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::testing::{curve, track};
    use crate::fit::orbit::circular;
    use crate::photons::Photons;
    use rand::{Rng, SeedableRng};

    /// An 800 km pass at 5 Hz over 300 s: a noise photon every other pulse uniform over a
    /// 100 m gate, with 2 cm signal photons each second of the first 100 s and, with `later`,
    /// of the last 100 s. The pass and which of its photons (time order) are signal.
    fn gapped(later: bool) -> (Pass, Vec<bool>) {
        let range = circular(800e3, 0.7, 150.0);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let mut uniform = || rng.gen::<f64>() - 0.5;
        let mut photons = Photons::default();
        let mut signal = Vec::new();
        for k in 0..1500 {
            let t = 0.2 * k as f64;
            if k % 2 == 0 {
                photons.push(t, range(t) + 100.0 * uniform());
                signal.push(false);
            }
            if k % 5 == 0 && (t < 100.0 || later && t >= 200.0) {
                photons.push(t, range(t) + 0.02 * 12f64.sqrt() * uniform());
                signal.push(true);
            }
        }
        let pass = Pass::new(&photons).unwrap();
        let signal = pass.idx.iter().map(|&i| signal[i as usize]).collect();
        (pass, signal)
    }

    /// The members of a track of the first 100 s once bridged, in three counts: signal photons
    /// of the first 100 s, of the last, and noise photons.
    fn bridged(later: bool) -> [usize; 3] {
        let (pass, signal) = gapped(later);
        assert!(pass.orbital);
        let members: Vec<usize> = (0..pass.len())
            .filter(|&i| signal[i] && pass.t[i] < 100.0)
            .collect();
        let fit = curve(
            members.iter().map(|&i| (pass.t[i], pass.r[i])),
            (0.0, 100.0),
        );
        let track = Track {
            photons: members.len(),
            sigma: 0.02,
            ..track(fit)
        };
        let mut found = vec![(members, track)];
        bridge(&pass, &mut found, &Config::default());
        let (members, track) = found.pop().unwrap();
        assert_eq!(track.photons, members.len());
        let count = |f: &dyn Fn(usize) -> bool| members.iter().filter(|&&i| f(i)).count();
        [
            count(&|i| signal[i] && pass.t[i] < 100.0),
            count(&|i| signal[i] && pass.t[i] >= 200.0),
            count(&|i| !signal[i]),
        ]
    }

    #[test]
    fn a_track_is_carried_across_a_gap_to_the_signal_its_orbit_predicts() {
        // A track of the first 100 s takes the last 100 s's signal across the 100 s gap, where
        // its parabola is kilometres off, and hardly any noise; with no signal there, the
        // orbit's tube holds only chance's few photons and the track takes none of them.
        let [first, last, noise] = bridged(true);
        assert!(
            first >= 99 && last >= 99,
            "{first} and {last} of 100 signal photons"
        );
        assert!(noise <= 2, "{noise} noise photons taken");
        assert_eq!(bridged(false), [100, 0, 0]);
    }
}
