//! The trajectories written out and the labels: each found track refitted from the photons
//! near it, weighted by their posterior probability of being signal, then every photon labelled
//! by the track it fits best.

use rayon::prelude::*;

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track::Track;
use crate::fit::{fit_piecewise, in_range_model, Model, Piecewise, PASS_DEGREE, STRONG_EVIDENCE};
use crate::stats::{chauvenet, f1_cut, mixture};

/// The trajectory written out: each track refitted from the photons near it, weighted by their
/// posterior probability of being signal (the mixture of the track's spread and the noise
/// density, as in the growth), so the noise photons its band must admit pull the fit less, and
/// each term of its degree (and, in an orbital pass, the squared model) needing strong evidence,
/// then written back in range polynomials. A track's members become the photons of its last
/// refit up to the expected-F1 cut: the labels then belong to the written trajectory, whose
/// fit is better than the growth's where noise is dense (-30 dB).
///
/// The refit runs once for each largest degree, every one started from the growth's fit, and
/// the mixture's own likelihood picks among them (a higher degree on strong evidence): the
/// weighted least squares counts the noise photons near a fit as support for its terms, while
/// under the mixture they count as noise wherever the curve passes.
pub(crate) fn polish(pass: &Pass, found: &mut [(Vec<usize>, Track)], cfg: &Config) {
    for (members, track) in found.iter_mut() {
        // The tries are independent: one a thread, in degree order.
        let tries: Vec<Polished> = (cfg.max_degree.min(1)..=cfg.max_degree)
            .into_par_iter()
            .filter_map(|d| polish_at(pass, track, pass.model(d), 2 * (cfg.max_degree + 2)))
            .collect();
        match most_likely(pass, track.fit.span(), &tries) {
            Some(best) => {
                let (t, r, w) = &best.fitted;
                track.fit = in_range_model(&best.fit, (t, r, w));
                *members = best.members.clone();
            }
            // Too few photons near it to refit: the growth's fit, written in range.
            None => {
                let t: Vec<f64> = members.iter().map(|&i| pass.t[i]).collect();
                let r: Vec<f64> = members.iter().map(|&i| pass.r[i]).collect();
                let w = vec![1.0; t.len()];
                track.fit = in_range_model(&track.fit, (&t, &r, &w));
            }
        }
    }
}

/// One refit of a track's trajectory by [`polish`].
#[derive(Debug, PartialEq)]
struct Polished {
    fit: Piecewise,
    members: Vec<usize>,
    /// The photons of the last refit `(t, r, w)`.
    fitted: (Vec<f64>, Vec<f64>, Vec<f64>),
    /// The last refit's mixture: signal photons per pulse and spread.
    p: f64,
    sigma: f64,
}

/// Posterior-weighted refits of a track, at most: the EM converges slowly where noise is dense
/// and the growth's fit starts off the track at a pass's end (the fit can move a fraction of a
/// millimetre a round for tens of rounds, so a fixed few rounds would stop short of the track).
const POLISH_ROUNDS: usize = 100;

/// Posterior-weighted refits of `track` under `model` (its degrees on strong evidence),
/// segments of at least `min_n` photons, until no fitted range moves by a hundredth of the
/// spread; `None` where the first finds too few photons.
fn polish_at(pass: &Pass, track: &Track, model: Model, min_n: usize) -> Option<Polished> {
    polish_rounds::<true>(pass, track, model, min_n).0
}

/// [`polish_at`], with the rounds it ran; `SKIP_CYCLES` false runs every round of a cycle (the
/// tests' reference).
fn polish_rounds<const SKIP_CYCLES: bool>(
    pass: &Pass,
    track: &Track,
    model: Model,
    min_n: usize,
) -> (Option<Polished>, usize) {
    // Over the whole pass the squared model may take every term an orbit's range needs, each
    // on strong evidence: one polynomial then follows a pass that pieces of a few terms chop up.
    let model = Model {
        free: 0,
        evidence: STRONG_EVIDENCE,
        orbit: PASS_DEGREE.saturating_sub(model.max),
        ..model
    };
    let span = track.fit.span();
    let pulses = pass.pulses_in(span.0, span.1);
    // Every photon within six spreads over the span: a signal photon the labels missed still
    // counts, with its weight. They are looked for among those within twice that of the fit
    // they were last picked by, picked again once the fit has moved by six spreads.
    let band = 6.0 * track.sigma;
    let pick = |fit: &Piecewise| -> Vec<usize> {
        pass.within(span)
            .filter(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= 2.0 * band)
            .collect()
    };
    let (mut pool, mut picked_by) = (pick(&track.fit), track.fit.clone());
    let mut out: Option<Polished> = None;
    // A round is a function of its fit and the fit its pool was picked by: a pair met before
    // means the rounds cycle (photons at the band's edge going in and out by turns). Whole
    // cycles are then skipped, so the result is the one all the rounds would give.
    let mut seen: Vec<(Piecewise, Piecewise)> = Vec::new();
    let (mut round, mut end) = (0, POLISH_ROUNDS);
    while round < end {
        let fit = out.as_ref().map_or(&track.fit, |o| &o.fit);
        if pool
            .iter()
            .any(|&i| (fit.eval(pass.t[i]) - picked_by.eval(pass.t[i])).abs() > band)
        {
            (pool, picked_by) = (pick(fit), fit.clone());
        }
        if SKIP_CYCLES && end == POLISH_ROUNDS {
            let state = (fit.clone(), picked_by.clone());
            match seen.iter().position(|s| *s == state) {
                Some(first) => {
                    end = round + (POLISH_ROUNDS - round) % (round - first);
                    if round == end {
                        break;
                    }
                }
                None => seen.push(state),
            }
        }
        round += 1;
        let near: Vec<usize> = pool
            .iter()
            .copied()
            .filter(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= band)
            .collect();
        let t: Vec<f64> = near.iter().map(|&i| pass.t[i]).collect();
        let r: Vec<f64> = near.iter().map(|&i| pass.r[i]).collect();
        let res: Vec<f64> = (0..t.len()).map(|k| r[k] - fit.eval(t[k])).collect();
        let m = mixture(&res, None, pulses, pass.rho, track.sigma, true);
        let Some(next) = fit_piecewise(&t, &r, Some(&m.w), model, min_n) else {
            break;
        };
        let moved = (0..t.len())
            .map(|k| (next.eval(t[k]) - fit.eval(t[k])).abs())
            .fold(0.0, f64::max);
        let cut = f1_cut(&m.w);
        let members = near
            .iter()
            .zip(&m.w)
            .filter(|(_, &w)| w >= cut)
            .map(|(&i, _)| i)
            .collect();
        let converged = moved < 1e-2 * m.sigma;
        out = Some(Polished {
            fit: next,
            members,
            fitted: (t, r, m.w),
            p: m.p,
            sigma: m.sigma,
        });
        if converged {
            break;
        }
    }
    (out, round)
}

/// The refit with the smallest BIC of the mixture, a higher degree only on strong evidence.
/// Every refit is scored on the same photons, those over the track's `span` within six spreads
/// of any of them, each of its photons with density `p N(e; 0, sigma) + rho`.
fn most_likely<'a>(pass: &Pass, span: (f64, f64), tries: &'a [Polished]) -> Option<&'a Polished> {
    let shared: Vec<usize> = pass
        .within(span)
        .filter(|&i| {
            tries
                .iter()
                .any(|c| (pass.r[i] - c.fit.eval(pass.t[i])).abs() <= 6.0 * c.sigma)
        })
        .collect();
    let norm = (2.0 * std::f64::consts::PI).sqrt();
    let bic = |c: &Polished| {
        let ll: f64 = shared
            .iter()
            .map(|&i| {
                let e = (pass.r[i] - c.fit.eval(pass.t[i])) / c.sigma;
                (c.p * (-0.5 * e * e).exp() / (norm * c.sigma) + pass.rho).ln()
            })
            .sum();
        let k: usize = c.fit.segments.iter().map(|s| s.fit.poly.c.len()).sum();
        -2.0 * ll + k as f64 * (shared.len().max(1) as f64).ln()
    };
    let mut best: Option<(&Polished, f64)> = None;
    for c in tries {
        let score = bic(c);
        if best.is_none_or(|(_, s)| score < s - STRONG_EVIDENCE) {
            best = Some((c, score));
        }
    }
    best.map(|(c, _)| c)
}

/// Labels in input order: a track's photons within Chauvenet's limit for its count (beyond it
/// less than half a signal photon is expected; in station data the target's own clutter, which
/// the stations flag as noise, lies there); a photon of two tracks goes to the one it fits
/// best, in units of that track's spread.
pub(crate) fn labels(pass: &Pass, found: &[(Vec<usize>, Track)], n: usize) -> Vec<u32> {
    let mut labels = vec![0u32; n];
    let mut best = vec![f64::INFINITY; pass.len()];
    for (k, (members, track)) in found.iter().enumerate() {
        let zmax = chauvenet(members.len());
        for &i in members {
            let z = (pass.r[i] - track.fit.eval(pass.t[i])).abs() / track.sigma;
            if z < best[i] && z <= zmax {
                best[i] = z;
                labels[pass.idx[i] as usize] = k as u32 + 1;
            }
        }
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::testing::curve;
    use crate::sim::scenario::Scenario;
    use crate::sim::simulate;

    #[test]
    fn the_polish_refits_until_its_fit_settles() {
        // The -30 dB preset's target (5 mm jitter, 100 noise photons a pulse), the polish
        // started from the fit to its signal photons moved by a ramp, 1.5 cm at the pass's
        // start and none at its end: it must come back onto the target, within 2 mm of the
        // signal photons' own fit, where a fixed few rounds would stop short.
        let sim = simulate(&Scenario {
            seed: 4,
            ..Scenario::preset("m30db").unwrap()
        });
        let pass = Pass::new(&sim.photons).unwrap();
        let signal: Vec<usize> = (0..pass.len())
            .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
            .collect();
        let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
        let fit_of = |ramp: f64| {
            let points = signal
                .iter()
                .map(|&i| (pass.t[i], pass.r[i] + ramp * (b - pass.t[i]) / (b - a)));
            curve(points, (a, b))
        };
        let truth = fit_of(0.0);
        let track = Track {
            fit: fit_of(0.015),
            photons: signal.len(),
            sigma: 0.005,
            rate: 0.1,
            band: 0.01,
        };
        let polished = polish_at(&pass, &track, pass.model(2), 10).unwrap();
        let off = signal
            .iter()
            .map(|&i| (polished.fit.eval(pass.t[i]) - truth.eval(pass.t[i])).abs())
            .fold(0.0, f64::max);
        assert!(off < 0.002, "{off} m off the signal photons' own fit");
    }

    #[test]
    fn a_polish_whose_rounds_cycle_skips_whole_cycles_to_the_same_result() {
        // The Table 1 scene's target, refitted by a line: photons at its band's edge go in
        // and out by turns, and the rounds never settle.
        let sim = simulate(&Scenario::preset("table1").unwrap());
        let pass = Pass::new(&sim.photons).unwrap();
        let signal = (0..pass.len()).filter(|&i| sim.truth[pass.idx[i] as usize] != 0);
        let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
        let track =
            crate::extract::testing::track(curve(signal.map(|i| (pass.t[i], pass.r[i])), (a, b)));
        let (skipped, ran) = polish_rounds::<true>(&pass, &track, pass.model(1), 10);
        let (every, all) = polish_rounds::<false>(&pass, &track, pass.model(1), 10);
        assert_eq!(all, POLISH_ROUNDS, "the rounds settled: no cycle to skip");
        assert!(ran < POLISH_ROUNDS / 2, "{ran} rounds run");
        assert_eq!(skipped.unwrap(), every.unwrap());
    }
}
