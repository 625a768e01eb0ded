//! A seed grown along its track: fit, reach, keep what the mixture says is signal, refit.

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track::Track;
use crate::fit::{fit_piecewise, Model, Piecewise, STRONG_EVIDENCE};
use crate::stats::{band, chauvenet, ln_poisson_tail, mixture};

/// Grows a seed along its track: fit, extend the span by the prediction, keep the photons where
/// the signal density beats the noise density (the mixture's posterior), refit; until nothing
/// changes. The spread stays at the seed's own while growing; once the track stands still it
/// is fitted freely, and the band follows from it.
///
/// Given the photons of the tracks found so far (`claimed`), a growth whose members become
/// mostly theirs stops: it has run onto a found track, which its adoption would refuse (on a
/// dense pass a chance seed beside the track would otherwise regrow all of it).
pub(crate) fn grow(
    pass: &Pass,
    seed: &[usize],
    w: f64,
    cfg: &Config,
    claimed: Option<&[bool]>,
) -> Option<(Vec<usize>, Track)> {
    // A short stretch of track cannot tell a cubic from noise: allow one more degree for each
    // fourfold growth of the span beyond the window, and, once the span is past four windows,
    // the higher ones on strong evidence where the photons are enough for a segment of the
    // highest (fewer, it fits exactly). Within four windows the track is what the votes saw,
    // and a seed of the whole pass (the track-before-detect search's, `w` the pass) is a
    // parabola's.
    let model_of = |members: &[usize]| {
        let span = pass.t[members[members.len() - 1]] - pass.t[members[0]];
        let free = (2 + (span / (4.0 * w)).max(1.0).log(4.0) as usize).min(cfg.max_degree);
        let max = if span > 4.0 * w && members.len() >= 2 * (cfg.max_degree + 2) {
            cfg.max_degree
        } else {
            free
        };
        Model {
            free,
            evidence: STRONG_EVIDENCE,
            ..pass.model(max)
        }
    };
    // A fit of the members as they stand, under the model it was made in: the trim's last fit
    // is the next step's where neither the members nor their model changed since.
    let (mut members, mut cached) = trimmed_fit(pass, seed, model_of(seed), cfg.jitter);
    let fit_of = |members: &[usize], cached: Option<(Model, Piecewise)>| {
        let model = model_of(members);
        match cached {
            Some((m, fit)) if m == model => Some(fit),
            _ => track_fit(pass, members, model),
        }
    };
    let first = fit_of(&members, cached.take());
    // The growth's spread starts at the seed's own, as the signal-noise mixture fits it to the
    // seed's residuals (the noise a seed holds does not widen it), never below the configured
    // jitter: a band of the configured jitter about a track of five times it holds a fraction
    // of its photons, and the growth starves.
    let mut sigma = first
        .as_ref()
        .map(|fit| {
            let res: Vec<f64> = members
                .iter()
                .map(|&i| pass.r[i] - fit.eval(pass.t[i]))
                .collect();
            let (a, b) = (pass.t[members[0]], pass.t[members[members.len() - 1]]);
            mixture(&res, None, pass.pulses_in(a, b), pass.rho, cfg.jitter, true).sigma
        })
        .map_or(cfg.jitter, |s| s.max(cfg.jitter));
    cached = first.map(|fit| (model_of(&members), fit));
    let mut rate: f64 = 1.0;
    let mut free_steps = 0;
    let (t_first, t_last) = (pass.t[0], pass.t[pass.len() - 1]);
    for _ in 0..100 {
        let (a, b) = (pass.t[members[0]], pass.t[members[members.len() - 1]]);
        let free = free_steps > 0;
        let fit = fit_of(&members, cached.take())?;
        // Reach past the ends far enough to bridge the gaps between signal photons (six mean
        // gaps: one gap in 400 is longer), but never further than half the span supports.
        // A longer reach bridges more gaps but lets extrapolations pick up noise tracks.
        let gap = pass.period / rate.max(1e-6);
        let reach = (2.0 * w).max((6.0 * gap).min(0.5 * (b - a)));
        let mut lo = pass.t.partition_point(|&x| x < a - reach);
        let mut hi = pass.t.partition_point(|&x| x <= b + reach);
        // Beyond it, as far as half the span, on to the farthest photon where the fit still
        // predicts as well as a photon measures (leverage <= 1: a dense track then grows
        // geometrically, not by a reach a step), or where the candidate band, from the end out
        // to it, holds less than one noise photon by chance (in a station's well-gated data
        // that bridges gaps of seconds).
        let lev = |t: f64| fit.segment(t).fit.poly.leverage(t);
        let band_chance = |t: f64, end: f64, lev: f64| {
            pass.rho * 12.0 * sigma * (1.0 + lev).sqrt() * pass.pulses_in(t.min(end), t.max(end))
        };
        let chance = |t: f64, end: f64| band_chance(t, end, lev(t));
        let onward = |t: f64, end: f64| {
            let l = lev(t);
            (t - end).abs() <= 0.5 * (b - a) && (l <= 1.0 || band_chance(t, end, l) < 1.0)
        };
        while lo > 0 && onward(pass.t[lo - 1], a) {
            lo -= 1;
        }
        while hi < pass.len() && onward(pass.t[hi], b) {
            hi += 1;
        }
        let (lo_t, hi_t) = (
            pass.t[lo].min(a - reach).max(t_first),
            pass.t[hi - 1].max(b + reach).min(t_last),
        );
        let (mut cand, mut res, mut scale) = (Vec::new(), Vec::new(), Vec::new());
        for i in lo..hi {
            let (t, poly) = (pass.t[i], &fit.segment(pass.t[i]).fit.poly);
            let raw = pass.r[i] - poly.eval(t);
            // Most photons are noise far off the track, beyond any leverage's reach (the
            // margin covers the rounding): only the others need their own.
            if raw.abs() > 6.0 * sigma * (1.0 + 1e-9) * (1.0 + poly.leverage_bound(t)).sqrt() {
                continue;
            }
            // Beyond the fitted span the prediction is less certain: judge the residual in
            // units of the prediction's own spread, so the track can grow into it.
            let widen = (1.0 + poly.leverage(t)).sqrt();
            let e = raw / widen;
            if e.abs() <= 6.0 * sigma {
                cand.push(i);
                res.push(e);
                scale.push(widen);
            }
        }
        let m = mixture(
            &res,
            Some(&scale),
            pass.pulses_in(lo_t, hi_t),
            pass.rho,
            sigma,
            free,
        );
        let mut next: Vec<usize> = cand
            .iter()
            .zip(&m.w)
            .filter(|(_, &wi)| wi >= 0.5)
            .map(|(&i, _)| i)
            .collect();
        // What only the extension reached must stand on its own: more photons beyond the
        // regular reach than the extension's chance photons would give at the false-alarm
        // probability (a lone photon across a long gap is as likely noise).
        let alone = |far: &[usize], end: f64| {
            // The chance grows outwards: the farthest photon (either end of `far`) bounds it.
            far.first().is_some_and(|&i| {
                let mu = chance(pass.t[i], end).max(chance(pass.t[far[far.len() - 1]], end));
                ln_poisson_tail(far.len() as u64, mu) >= cfg.false_alarm.ln()
            })
        };
        let k = next.partition_point(|&i| pass.t[i] < a - reach);
        if alone(&next[..k], a) {
            next.drain(..k);
        }
        let k = next.partition_point(|&i| pass.t[i] <= b + reach);
        if alone(&next[k..], b) {
            next.truncate(k);
        }
        let theirs = |c: &[bool]| next.iter().filter(|&&i| c[i]).count();
        if next.len() < cfg.max_degree + 2 || claimed.is_some_and(|c| 2 * theirs(c) >= next.len()) {
            return None;
        }
        // A prediction far past the fitted span is wide, and the mixture takes every photon in
        // it as likely signal, though only those on one curve can be: without the gross
        // outliers that a fit through all of them shows, the track's own photons stay.
        let (next, fit) = trimmed_fit(pass, &next, model_of(&next), sigma);
        cached = fit;
        let grew = pass.t[next[0]] < a || pass.t[next[next.len() - 1]] > b;
        let settled = next == members;
        members = next;
        sigma = m.sigma;
        rate = m.p;
        // Free the spread once growth first stalls; a set that then flips between two states
        // without growing is done.
        if !grew {
            free_steps += 1;
        }
        if free && (settled || free_steps > 8) && !grew {
            let fit = track_fit(pass, &members, pass.model(cfg.max_degree))?;
            let half_band = band(m.sigma, m.p, pass.rho)
                .unwrap_or(0.0)
                .min(6.0 * m.sigma);
            return Some((
                members.clone(),
                Track {
                    fit,
                    photons: members.len(),
                    sigma: m.sigma,
                    rate: m.p,
                    band: half_band,
                },
            ));
        }
    }
    None
}

/// A seed without its gross outliers: the photons whose residual to the fit lies beyond
/// Chauvenet's limit for the seed's count, in units of the residuals' robust spread (1.4826
/// times their median absolute value, which the outliers cannot inflate; never below the
/// growth's spread `sigma`), left out, and the fit made again on the rest; until the photons
/// within the limit stay the same (the seed's own photons that a first, bent fit put beyond it
/// come back as the fit straightens), at most `TRIM_ROUNDS` times. A seed's cores join by their
/// voted velocities, so a noise core whose velocity fits can join a track's seed metres off it,
/// and the first fit, unweighted, would bend away from every signal photon (a few cores metres
/// off can leave none of the track's photons in the growth's first band).
pub(crate) fn trimmed(pass: &Pass, seed: &[usize], model: Model, sigma: f64) -> Vec<usize> {
    trimmed_fit(pass, seed, model, sigma).0
}

/// [`trimmed`], with the fit of the photons it keeps under `model` where its last round made it.
fn trimmed_fit(
    pass: &Pass,
    seed: &[usize],
    model: Model,
    sigma: f64,
) -> (Vec<usize>, Option<(Model, Piecewise)>) {
    let mut kept = seed.to_vec();
    for _ in 0..TRIM_ROUNDS {
        let Some(fit) = track_fit(pass, &kept, model) else {
            break;
        };
        let res: Vec<f64> = seed
            .iter()
            .map(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs())
            .collect();
        // The median alone: the middle of the order, without ordering the rest.
        let mut sorted = res.clone();
        let middle = sorted.len() / 2;
        let median = *sorted.select_nth_unstable_by(middle, f64::total_cmp).1;
        let limit = chauvenet(seed.len()) * (1.4826 * median).max(sigma);
        let next: Vec<usize> = seed
            .iter()
            .zip(&res)
            .filter(|(_, &e)| e <= limit)
            .map(|(&i, _)| i)
            .collect();
        if next == kept || next.len() < model.max + 2 {
            return (kept, Some((model, fit)));
        }
        kept = next;
    }
    (kept, None)
}

/// Refits of a seed's trim, at most: each takes the photons within the limit of the last. Most
/// seeds settle within two; the cap only bounds a kept set that goes on changing.
const TRIM_ROUNDS: usize = 10;

/// The trajectory through a track's photons: piecewise, degree by BIC, in absolute range.
pub(crate) fn track_fit(pass: &Pass, members: &[usize], model: Model) -> Option<Piecewise> {
    let t: Vec<f64> = members.iter().map(|&i| pass.t[i]).collect();
    let r: Vec<f64> = members.iter().map(|&i| pass.r[i]).collect();
    fit_piecewise(&t, &r, None, model, 2 * (model.max + 2))
}

/// RMS residual of a fit over its own photons.
pub(crate) fn rms(pass: &Pass, members: &[usize], fit: &Piecewise) -> f64 {
    let ss: f64 = members
        .iter()
        .map(|&i| (pass.r[i] - fit.eval(pass.t[i])).powi(2))
        .sum();
    (ss / members.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photons::Photons;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_seed_loses_its_gross_outliers_and_nothing_else() {
        // Forty photons on a parabola (1 cm jitter, one every 0.25 s) and six noise photons 1 to
        // 4 m off it, all in one seed, as the votes can link them: the six go, the forty stay.
        // With the six, the first fit passes fewer than half of the forty within 6 cm, where the
        // growth looks for photons.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut photons = Photons::default();
        let track = |t: f64| 14.0 - 0.3 * t + 0.012 * t * t;
        let far = [4.1, -3.3, 1.1, 1.06, -1.0, 1.2];
        for k in 0..46 {
            let t = 0.25 * k as f64;
            let off = if k % 8 == 3 { far[k / 8] } else { 0.0 };
            photons.push(t, track(t) + off + rng.gen_range(-0.017..0.017));
        }
        let pass = Pass::new(&photons).unwrap();
        let seed: Vec<usize> = (0..pass.len()).collect();
        let kept = trimmed(&pass, &seed, pass.model(2), 0.01);
        let on_track: Vec<usize> = seed
            .iter()
            .copied()
            .filter(|&i| (pass.r[i] - track(pass.t[i])).abs() < 0.1)
            .collect();
        assert_eq!(on_track.len(), 40);
        let untrimmed = track_fit(&pass, &seed, pass.model(2)).unwrap();
        let near = |fit: &Piecewise| {
            on_track
                .iter()
                .filter(|&&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= 0.06)
                .count()
        };
        assert!(
            near(&untrimmed) < 20,
            "{} near the untrimmed fit",
            near(&untrimmed)
        );
        assert_eq!(kept, on_track);
        assert_eq!(near(&track_fit(&pass, &kept, pass.model(2)).unwrap()), 40);
        // The fit the trim hands on (the growth's next step takes it) is the kept photons' own.
        let (again, fit) = trimmed_fit(&pass, &seed, pass.model(2), 0.01);
        assert_eq!(again, kept);
        let (model, fit) = fit.unwrap();
        assert_eq!(model, pass.model(2));
        let own = track_fit(&pass, &kept, model).unwrap();
        assert_eq!(fit.segments.len(), own.segments.len());
        for &t in &pass.t {
            assert_eq!(fit.eval(t).to_bits(), own.eval(t).to_bits());
        }
    }
}
