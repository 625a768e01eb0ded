//! Fragments of one target joined into one track.

use crate::config::Config;
use crate::extract::grow::{grow, rms, track_fit, trimmed};
use crate::extract::judge::chance_in_band;
use crate::extract::pass::Pass;
use crate::extract::track::Track;

/// One track is often found in fragments (a gap, a crossing): two tracks whose joint fit is
/// about as tight as each alone are one, grown again from their union. Where the union's fit is
/// not, it is tried again without the union's gross outliers (`trimmed`): a fragment's end can
/// bend onto a few noise photons beyond the target's, which its own fit follows and the other's
/// does not, and a few such photons decimetres off put the joint RMS at several times either
/// fragment's. The trim may take no more photons from a fragment than chance puts in its band:
/// a fragment of another target, or a joint fit that jumps from one target to another beside
/// it, loses more.
pub(crate) fn merge_fragments(
    pass: &Pass,
    found: &mut Vec<(Vec<usize>, Track)>,
    w: f64,
    cfg: &Config,
) {
    let model = pass.model(cfg.max_degree);
    'again: loop {
        for a in 0..found.len() {
            for b in a + 1..found.len() {
                let mut union: Vec<usize> = found[a].0.iter().chain(&found[b].0).copied().collect();
                union.sort_unstable();
                union.dedup();
                let alone = rms(pass, &found[a].0, &found[a].1.fit).max(rms(
                    pass,
                    &found[b].0,
                    &found[b].1.fit,
                ));
                let tight = |members: &[usize]| {
                    track_fit(pass, members, model)
                        .is_some_and(|joint| rms(pass, members, &joint) <= 1.5 * alone)
                };
                // What the trim takes from a fragment must be noise its band took in, no more
                // photons than chance puts there: more are a target's (the other fragment is
                // another target's, or the joint fit jumped from this one's to one beside it).
                let trimmed_tight = || {
                    let core = trimmed(pass, &union, model, cfg.jitter);
                    let few = |(members, track): &(Vec<usize>, Track)| {
                        let out = (members.iter())
                            .filter(|i| core.binary_search(i).is_err())
                            .count();
                        out as f64 <= chance_in_band(pass, track.fit.span(), cfg)
                    };
                    few(&found[a]) && few(&found[b]) && tight(&core)
                };
                if !tight(&union) && !trimmed_tight() {
                    continue;
                }
                if let Some(merged) = grow(pass, &union, w, cfg, None) {
                    found[a] = merged;
                    found.remove(b);
                    continue 'again;
                }
            }
        }
        return;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::testing::{curve, track};
    use crate::fit::Piecewise;
    use crate::photons::Photons;
    use rand::{Rng, SeedableRng};

    #[test]
    fn fragments_of_one_target_merge_past_noise_at_an_end_and_other_targets_stay_apart() {
        // 20 s at 50 Hz, two noise photons a pulse in a 10 m gate; a target seen on 30 % of the
        // pulses, its twin 1.5 m beside it on as many, a fainter one crossing it on 5 % over
        // 6-14 s. The first target found as two fragments, 0-8 s and 8-20 s, the second's fit
        // starting on four noise photons 30 cm off the target (a fit that bent onto them at its
        // end): they merge. The faint target, a fragment the trim of a joint fit takes as
        // outliers, stays apart; so do the target over 0-13 s and its twin over 7-20 s, whose
        // trimmed joint fit jumps from one to the other at 10 s.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let bright = |t: f64| 4.0 + 0.1 * t - 0.004 * t * t;
        let faint = |t: f64| bright(10.0) + 0.25 * (t - 10.0);
        let twin = |t: f64| bright(t) + 1.5;
        let mut photons = Photons::default();
        for k in 0..1000 {
            let t = k as f64 / 50.0;
            for _ in 0..2 {
                photons.push(t, rng.gen_range(0.0..10.0));
            }
            let jitter =
                |rng: &mut rand_pcg::Pcg64| 0.01 * rng.sample::<f64, _>(rand_distr::StandardNormal);
            for target in [&bright as &dyn Fn(f64) -> f64, &twin] {
                if rng.gen_bool(0.3) {
                    photons.push(t, target(t) + jitter(&mut rng));
                }
            }
            if (6.0..14.0).contains(&t) && rng.gen_bool(0.05) {
                photons.push(t, faint(t) + jitter(&mut rng));
            }
        }
        for k in 0..4 {
            let t = 8.0 + 0.1 * k as f64;
            photons.push(t, bright(t) + 0.3);
        }
        let pass = Pass::new(&photons).unwrap();
        let cfg = Config::default();
        let near = |f: &dyn Fn(f64) -> f64, (a, b): (f64, f64), off: f64| -> Vec<usize> {
            (0..pass.len())
                .filter(|&i| (a..b).contains(&pass.t[i]))
                .filter(|&i| (pass.r[i] - f(pass.t[i]) - off).abs() < 0.03)
                .collect()
        };
        let fragment = |members: &[Vec<usize>], spans: &[(f64, f64)]| {
            let mut fit = Piecewise::default();
            for (m, &span) in members.iter().zip(spans) {
                let points = m.iter().map(|&i| (pass.t[i], pass.r[i]));
                fit.segments.extend(curve(points, span).segments);
            }
            let mut all: Vec<usize> = members.concat();
            all.sort_unstable();
            (all, track(fit))
        };
        let early = near(&bright, (0.0, 8.0), 0.0);
        let bent = near(&bright, (8.0, 8.35), 0.3);
        let late = near(&bright, (8.35, 20.0), 0.0);
        assert_eq!(bent.len(), 4);
        let mut found = vec![
            fragment(&[early], &[(0.0, 7.98)]),
            fragment(&[bent, late], &[(8.0, 8.3), (8.36, 19.98)]),
        ];
        merge_fragments(&pass, &mut found, 0.64, &cfg);
        assert_eq!(found.len(), 1);
        let (a, b) = found[0].1.fit.span();
        assert!(a < 1.0 && b > 19.0, "{a}-{b}");
        let mut found = vec![
            fragment(&[near(&bright, (0.0, 20.0), 0.0)], &[(0.0, 19.98)]),
            fragment(&[near(&faint, (6.0, 14.0), 0.0)], &[(6.0, 14.0)]),
        ];
        merge_fragments(&pass, &mut found, 0.64, &cfg);
        assert_eq!(found.len(), 2);
        let mut found = vec![
            fragment(&[near(&bright, (0.0, 13.0), 0.0)], &[(0.0, 13.0)]),
            fragment(&[near(&twin, (7.0, 20.0), 0.0)], &[(7.0, 19.98)]),
        ];
        merge_fragments(&pass, &mut found, 0.64, &cfg);
        assert_eq!(found.len(), 2);
    }
}
