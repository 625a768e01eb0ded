//! The found tracks refined until they stand still, pruned and merged.

use crate::config::Config;
use crate::extract::grow::grow;
use crate::extract::judge::{explained, prune};
use crate::extract::merge::merge_fragments;
use crate::extract::pass::Pass;
use crate::extract::track::Track;
use crate::fit::{fit_bic, Piecewise};

/// Rounds of refinement and pruning, at most: a track regrown after a cut can jump again.
const SETTLE_ROUNDS: usize = 3;

/// The share of a track's explained photons that a regrowth must add to replace it: less is the
/// flicker of the photons at the band's edge between two fits of the same track (on a dense
/// pass, tens of half a million), not a different track, and refining on it would regrow the
/// whole track again and again for nothing.
const GAIN: f64 = 1e-3;

/// A track grown from a local seed can drift where its photons thin out; grown again from every
/// photon near its whole fit, over the pass, it starts with its full extent in view, as a global
/// seed would. "Near" is twice and four times the growth's own candidate window (six spreads),
/// as the drift is unknown, and twice it about one curve through all the track's photons; the
/// regrown track that explains the most photons replaces the first where it explains more
/// (by `GAIN`).
/// Says whether any track changed.
pub(crate) fn refine(pass: &Pass, found: &mut [(Vec<usize>, Track)], w: f64, cfg: &Config) -> bool {
    let mut changed = false;
    for entry in found.iter_mut() {
        let sigma = entry.1.sigma.max(cfg.jitter);
        // A piecewise fit can jump onto noise past a segment boundary; one curve through all
        // the track's photons follows their majority, the target.
        let whole = {
            let (t, r): (Vec<f64>, Vec<f64>) =
                entry.0.iter().map(|&i| (pass.t[i], pass.r[i])).unzip();
            fit_bic(&t, &r, None, pass.model(cfg.max_degree))
                .map(|fit| Piecewise::single(t[0], t[t.len() - 1], fit))
        };
        let regrown = |fit: &Piecewise, wide: f64| {
            let seed: Vec<usize> = (0..pass.len())
                .filter(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= wide)
                .collect();
            grow(pass, &seed, w, cfg, None).map(|r| (explained(pass, &r.1.fit, cfg), r))
        };
        // The track's own fit as refinement leaves it (the wider band starts from the better
        // of the first regrowth), and beside them, as it depends on neither, the whole curve.
        let ((best, mut better), whole) = rayon::join(
            || {
                let mut best = (explained(pass, &entry.1.fit, cfg), None);
                for wide in [12.0 * sigma, 24.0 * sigma] {
                    let fit = best
                        .1
                        .as_ref()
                        .map_or(&entry.1.fit, |r: &(_, Track)| &r.1.fit);
                    if let Some((n, r)) = regrown(fit, wide) {
                        if n > best.0 * (1.0 + GAIN) {
                            best = (n, Some(r));
                        }
                    }
                }
                best
            },
            || whole.as_ref().and_then(|fit| regrown(fit, 12.0 * sigma)),
        );
        if let Some((n, r)) = whole {
            if n > best * (1.0 + GAIN) {
                better = Some(r);
            }
        }
        if let Some(r) = better {
            (*entry, changed) = (r, true);
        }
    }
    changed
}

/// Refinement until no track changes (a safety cap: each round only ever gains photons), then
/// what the stronger tracks or chance explain pruned, and the pieces left merged. A track cut
/// back to its good segments is refined again: grown from them, it can follow the target
/// where the cut segment had jumped onto noise.
pub(crate) fn settle(pass: &Pass, found: &mut Vec<(Vec<usize>, Track)>, w: f64, cfg: &Config) {
    for _ in 0..SETTLE_ROUNDS {
        for _ in 0..4 {
            if !refine(pass, found, w, cfg) {
                break;
            }
        }
        if !prune(pass, found, cfg) {
            return;
        }
        merge_fragments(pass, found, w, cfg);
    }
}
