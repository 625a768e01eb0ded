//! How a track is judged against chance and the stronger tracks (`docs/algorithm.md`, section
//! 8): whether it is significant, which of its ends chance explains, and the pruning of the
//! tracks found by both.

use crate::config::Config;
use crate::extract::grow::track_fit;
use crate::extract::pass::Pass;
use crate::extract::track::Track;
use crate::fit::{Piecewise, Segment};
use crate::stats::ln_poisson_tail;

/// Is the track more than noise lines up by chance? Counted in a fixed band of twice the
/// configured jitter about the fit (a band fitted to the chosen photons would shrink onto any
/// chance alignment), leaving out the photons that a `stronger` track's band holds, against
/// the number of distinct polynomials of the track's degree that the gate holds at that
/// resolution and the number of places in the pass a track of its length could stand (the
/// look-elsewhere effect).
pub(super) fn significant(pass: &Pass, fit: &Piecewise, stronger: &[&Track], cfg: &Config) -> bool {
    let (a, b) = fit.span();
    // A short track could have stood anywhere in the pass: as many trials again as spans of
    // its length fit in the pass.
    let (first, last) = (pass.t[0], pass.t[pass.len() - 1]);
    let placements = (pass.pulses_in(first, last) / pass.pulses_in(a, b)).max(1.0);
    surprise(pass, fit, stronger, cfg, false) > placements.ln() - cfg.false_alarm.ln()
}

/// How far beyond chance a fit's band holds its photons (those of no `stronger` track's
/// band): `-ln P` of so many noise photons, less the log of the distinct polynomials of its
/// degree, segment by segment, that the gate holds at the band's resolution. A segment that
/// continues the one before it (`continues`; the first where `placed`, by a neighbour outside
/// the fit) had its range and velocity there set by it: only its higher terms were free.
fn surprise(pass: &Pass, fit: &Piecewise, stronger: &[&Track], cfg: &Config, placed: bool) -> f64 {
    let n = in_band_beside(pass, fit, stronger, cfg);
    let mu = chance_in_band(pass, fit.span(), cfg);
    let degree = fit
        .segments
        .iter()
        .map(|s| s.fit.poly.degree())
        .max()
        .unwrap_or(0);
    let cell = 2.0 * band_half(cfg);
    let cells = ((pass.y_hi - pass.y_lo) / cell).max(2.0);
    // The search tried every velocity and acceleration, whatever degree its find was fitted
    // with: a flat chance alignment is no cheaper than a curved one.
    let terms = degree.max(2) as f64 + 1.0;
    let free: f64 = (fit.segments.iter().enumerate())
        .map(|(k, s)| match k {
            0 if placed => terms - 2.0,
            0 => terms,
            _ if continues(s, &fit.segments[k - 1], cfg) => terms - 2.0,
            _ => terms,
        })
        .sum();
    -ln_poisson_tail(n as u64, mu) - free * cells.ln()
}

/// Whether segment `s` continues its neighbour `by` at the band's resolution (a cell, the
/// band's width): where they meet, their ranges differ by at most a cell, and their velocities
/// by at most a cell over `s`'s length. The halves of a piecewise fit often do not: kinked, or
/// one on noise.
fn continues(s: &Segment, by: &Segment, cfg: &Config) -> bool {
    let cell = 2.0 * band_half(cfg);
    let (early, late) = if by.t_start < s.t_start {
        (by, s)
    } else {
        (s, by)
    };
    let at = 0.5 * (early.t_end + late.t_start);
    let len = s.t_end - s.t_start;
    let gap = |t: f64| s.fit.poly.eval(t) - by.fit.poly.eval(t);
    // Central differences over a twentieth of the segment: exact for a gap of degree two or
    // less; a cubic gap `c (t - at)^3` adds `c h^2`.
    let h = 0.05 * len.max(1e-3);
    let dv = (gap(at + h) - gap(at - h)) / (2.0 * h);
    gap(at).abs() <= cell && dv.abs() * len <= cell
}

/// How well a trajectory explains the data, comparable between two candidates: the photons
/// within the fixed significance band (two jitters) of its fit over its span, less those chance
/// puts there. A raw count favours the longer of two curves, whose band holds more noise: a
/// curve that follows the target for part of the pass and runs on over noise would beat the
/// target's own track beside it.
pub(super) fn explained(pass: &Pass, fit: &Piecewise, cfg: &Config) -> f64 {
    in_band_beside(pass, fit, &[], cfg) as f64 - chance_in_band(pass, fit.span(), cfg)
}

/// The noise photons expected in the significance band over `[a, b]`.
pub(super) fn chance_in_band(pass: &Pass, (a, b): (f64, f64), cfg: &Config) -> f64 {
    pass.rho * 2.0 * band_half(cfg) * pass.pulses_in(a, b)
}

/// Half the width of the significance band: two jitters, fixed, the same for every candidate
/// (`significant`: a band fitted to the chosen photons would shrink onto chance alignments).
pub(super) fn band_half(cfg: &Config) -> f64 {
    2.0 * cfg.jitter
}

/// The photons in a fit's significance band that no `other` track's band holds.
fn in_band_beside(pass: &Pass, fit: &Piecewise, others: &[&Track], cfg: &Config) -> usize {
    beside_in_band(pass, fit, others, cfg).count()
}

/// Those photons themselves, in time order.
fn beside_in_band<'a>(
    pass: &'a Pass,
    fit: &'a Piecewise,
    others: &'a [&Track],
    cfg: &'a Config,
) -> impl Iterator<Item = usize> + 'a {
    let on = |fit: &Piecewise, i: usize| {
        let (a, b) = fit.span();
        (a..=b).contains(&pass.t[i]) && (pass.r[i] - fit.eval(pass.t[i])).abs() <= band_half(cfg)
    };
    pass.within(fit.span())
        .filter(move |&i| on(fit, i) && !others.iter().any(|o| on(&o.fit, i)))
}

/// Tracks taken strongest first, each against the stronger ones kept:
/// - where most of its photons lie on a stronger's fit it is that target found twice (after
///   refinement both can follow it) and goes; crossing tracks share only the photons near
///   the crossing and stay;
/// - its end segments that chance explains beside the stronger tracks are cut, and then the
///   stretches at its ends whose band holds chance's rate (`judged`: a piecewise
///   fit can jump onto noise past a segment boundary, and one curve can run on over it);
/// - it goes where what is left is no longer significant without the photons of the stronger
///   tracks' bands (a chance alignment adopted before the target it crosses was found).
///
/// Says whether a track was cut.
pub(super) fn prune(pass: &Pass, found: &mut Vec<(Vec<usize>, Track)>, cfg: &Config) -> bool {
    // Each as it is judged (`judged`: without its chance ends and the noise at its ends): a
    // curve that runs on over noise past the target gains chance photons the target's own
    // track beside it does not.
    let strength: Vec<f64> = (found.iter())
        .map(|(_, t)| {
            let cut = judged(pass, &t.fit, &[], cfg);
            explained(pass, cut.as_ref().unwrap_or(&t.fit), cfg)
        })
        .collect();
    let mut order: Vec<usize> = (0..found.len()).collect();
    order.sort_by(|&a, &b| strength[b].total_cmp(&strength[a]).then(a.cmp(&b)));
    let mut keep: Vec<usize> = Vec::new();
    let mut cut = false;
    for &k in &order {
        let stronger: Vec<&Track> = keep.iter().map(|&j| &found[j].1).collect();
        let members = &found[k].0;
        let twice = stronger.iter().any(|other| {
            let on = members
                .iter()
                .filter(|&&i| (pass.r[i] - other.fit.eval(pass.t[i])).abs() <= band_half(cfg))
                .count();
            2 * on > members.len()
        });
        if twice {
            continue;
        }
        // Judged as a new track is.
        let ends = judged(pass, &found[k].1.fit, &stronger, cfg);
        if !significant(
            pass,
            ends.as_ref().unwrap_or(&found[k].1.fit),
            &stronger,
            cfg,
        ) {
            continue;
        }
        if let Some(fit) = ends {
            let (a, b) = fit.span();
            let (members, track) = &mut found[k];
            members.retain(|&i| (a..=b).contains(&pass.t[i]));
            track.fit = fit;
            cut = true;
        }
        keep.push(k);
    }
    keep.sort_unstable();
    let mut k = 0;
    found.retain(|_| {
        k += 1;
        keep.binary_search(&(k - 1)).is_ok()
    });
    cut
}

/// A piecewise fit without the end segments that chance explains, if it has any: each one's
/// band, beside the `stronger` tracks, holds no more photons than noise puts about some
/// polynomial of its degree in the gate with probability `false_alarm` (no trials for its
/// place in time: the rest of the track placed it; nor for its range and velocity, where it
/// continues its neighbour).
fn without_chance_ends(
    pass: &Pass,
    fit: &Piecewise,
    stronger: &[&Track],
    cfg: &Config,
) -> Option<Piecewise> {
    let mut segments = fit.segments.clone();
    let chance = |s: &Segment, by: &Segment| {
        let alone = Piecewise {
            segments: vec![s.clone()],
        };
        let placed = continues(s, by, cfg);
        surprise(pass, &alone, stronger, cfg, placed) <= -cfg.false_alarm.ln()
    };
    while segments.len() > 1 && chance(&segments[segments.len() - 1], &segments[segments.len() - 2])
    {
        segments.pop();
    }
    while segments.len() > 1 && chance(&segments[0], &segments[1]) {
        segments.remove(0);
    }
    (segments.len() < fit.segments.len()).then_some(Piecewise { segments })
}

/// A track's fit as it is judged, where that differs from the fit: without its chance ends
/// (`without_chance_ends`), then without the stretches at either end that `kept_span` finds
/// noise, where what is left stands on its own (`significant` beside the `stronger` tracks;
/// where it does not, the stretches' photons were part of what made the track, and it is
/// judged with them).
pub(super) fn judged(
    pass: &Pass,
    fit: &Piecewise,
    stronger: &[&Track],
    cfg: &Config,
) -> Option<Piecewise> {
    let ends = without_chance_ends(pass, fit, stronger, cfg);
    let base = ends.as_ref().unwrap_or(fit);
    let (a, b) = base.span();
    let (lo, hi) = kept_span(pass, base, stronger, cfg);
    if lo > a || hi < b {
        let kept = clipped(base.clone(), (lo, hi));
        if significant(pass, &kept, stronger, cfg) {
            return Some(kept);
        }
    }
    ends
}

/// The span of a fit without the stretch at either end that is noise: where a curve follows
/// the target and then runs on over noise (its one polynomial bent to the chance photons it
/// met), the band beyond the turn holds photons at about chance's rate, not at the rate of the
/// track before it. A stretch goes where both
/// - its count is `1 / false_alarm` times likelier under chance's rate alone than under
///   chance's plus the signal rate of the rest of the track (the rest's count over its pulses,
///   less chance's), the rest holding at least half the band's photons; and
/// - the rest's own curve, carried on over it, does not foretell its photons (`foretold`): a
///   true end after a gap (clouds in a station's pass) lies where the rest says.
///
/// A short true end cannot be told from noise by the first and stays; a long one holds the
/// track's rate and stays.
fn kept_span(pass: &Pass, fit: &Piecewise, stronger: &[&Track], cfg: &Config) -> (f64, f64) {
    let on: Vec<usize> = beside_in_band(pass, fit, stronger, cfg).collect();
    let t = |k: usize| pass.t[on[k]];
    let (mut lo, mut hi) = fit.span();
    let per_pulse = pass.rho * 2.0 * band_half(cfg);
    // ln(P(tail | chance) / P(tail | chance + signal)) for a tail of `n` photons over `pulses`,
    // the rest holding `m` over `rest`.
    let odds = |n: usize, pulses: f64, m: usize, rest: f64| {
        let signal = (m as f64 / rest - per_pulse).max(0.0);
        let (mu0, mu1) = (per_pulse * pulses, (per_pulse + signal) * pulses);
        mu1 - mu0 - n as f64 * (mu1 / mu0).ln()
    };
    let threshold = -cfg.false_alarm.ln();
    let keep = (cfg.max_degree + 2).max(on.len().div_ceil(2));
    // The late end: kept through photon `k - 1`, the tail after it.
    let late = (keep..on.len())
        .map(|k| {
            let tail = pass.pulses_in(t(k - 1), hi) - 1.0;
            (odds(on.len() - k, tail, k, pass.pulses_in(lo, t(k - 1))), k)
        })
        .max_by(|x, y| x.0.total_cmp(&y.0).then(y.1.cmp(&x.1)));
    let mut n = on.len();
    if let Some((o, k)) = late {
        if o > threshold && !foretold(pass, &on[..k], &on[k..], (t(k - 1), hi), cfg) {
            hi = t(k - 1);
            n = k;
        }
    }
    let early = (keep.min(n)..n)
        .map(|m| {
            let k = n - m;
            let tail = pass.pulses_in(lo, t(k)) - 1.0;
            (odds(k, tail, m, pass.pulses_in(t(k), hi)), k)
        })
        .max_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    if let Some((o, k)) = early {
        if o > threshold && !foretold(pass, &on[k..n], &on[..k], (lo, t(k)), cfg) {
            lo = t(k);
        }
    }
    (lo, hi)
}

/// Whether the track's fit through photons `rest` (time-ordered indices), carried on over the
/// `tail`'s photons (those of the whole fit's band over `span`), finds more of them than chance
/// puts in that band at the false-alarm probability: within the growth's candidate window of
/// the prediction (six jitters, widened by its own spread, `sqrt(1 + leverage)`).
fn foretold(pass: &Pass, rest: &[usize], tail: &[usize], (a, b): (f64, f64), cfg: &Config) -> bool {
    let Some(fit) = track_fit(pass, rest, pass.model(cfg.max_degree)) else {
        return false;
    };
    // The segment nearest the tail carries on over it.
    let poly = &fit.segment(0.5 * (a + b)).fit.poly;
    let n = (tail.iter())
        .filter(|&&i| {
            let widen = (1.0 + poly.leverage(pass.t[i])).sqrt();
            (pass.r[i] - poly.eval(pass.t[i])).abs() <= 6.0 * cfg.jitter * widen
        })
        .count();
    let mu = chance_in_band(pass, (a, b), cfg);
    ln_poisson_tail(n as u64, mu) < cfg.false_alarm.ln()
}

/// A piecewise fit on `[lo, hi]` only.
fn clipped(fit: Piecewise, (lo, hi): (f64, f64)) -> Piecewise {
    let segments = (fit.segments.into_iter())
        .filter(|s| s.t_end >= lo && s.t_start <= hi)
        .map(|mut s| {
            (s.t_start, s.t_end) = (s.t_start.max(lo), s.t_end.min(hi));
            s
        })
        .collect();
    Piecewise { segments }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::testing::{curve, track};
    use crate::photons::Photons;
    use crate::sim::scenario::Scenario;
    use crate::sim::simulate;
    use rand::{Rng, SeedableRng};

    /// The photons within two jitters of a fit.
    fn on(pass: &Pass, fit: &Piecewise, cfg: &Config) -> Vec<usize> {
        (0..pass.len())
            .filter(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= 2.0 * cfg.jitter)
            .collect()
    }

    #[test]
    fn an_end_segment_that_chance_explains_is_cut() {
        // The Table 1 scene's target over the pass's first half, then a segment a metre off
        // it, where only noise lies: the track is significant, its second segment is not.
        let sim = simulate(&Scenario::preset("table1").unwrap());
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
        let mid = 0.5 * (a + b);
        let (pass, sim) = (&pass, &sim);
        let signal = |lo: f64, hi: f64, off: f64| {
            (0..pass.len())
                .filter(move |&i| sim.truth[pass.idx[i] as usize] != 0)
                .filter(move |&i| (lo..hi).contains(&pass.t[i]))
                .map(move |i| (pass.t[i], pass.r[i] + off))
        };
        let mut fit = curve(signal(a, mid, 0.0), (a, mid));
        fit.segments
            .extend(curve(signal(mid, b + 1.0, 1.0), (mid, b)).segments);
        let jumped = track(fit);
        assert!(significant(pass, &jumped.fit, &[], &cfg));
        let mut found = vec![(on(pass, &jumped.fit, &cfg), jumped)];
        assert!(prune(pass, &mut found, &cfg));
        assert_eq!(found.len(), 1);
        let (members, kept) = &found[0];
        assert_eq!(kept.fit.segments.len(), 1);
        assert_eq!(kept.fit.span(), (a, mid));
        assert!(members.iter().all(|&i| pass.t[i] <= mid));
    }

    #[test]
    fn an_end_segment_that_continues_its_neighbour_pays_for_its_higher_terms_alone() {
        // The Table 1 target in two segments, the second half's signal photons thinned until
        // that half, judged alone, passes only with its range and velocity set by the first:
        // it continues the first, so it is kept. Tilted by a few cells over its length, or
        // shifted by two, it would not continue it.
        let sim = simulate(&Scenario::preset("table1").unwrap());
        let cfg = Config::default();
        let cell = 2.0 * band_half(&cfg);
        let t = &sim.photons.t;
        let (a, b) = (
            t.iter().copied().fold(f64::MAX, f64::min),
            t.iter().copied().fold(f64::MIN, f64::max),
        );
        let mid = 0.5 * (a + b);
        let thinned = |q: usize| {
            let (mut photons, mut truth, mut late) = (Photons::default(), Vec::new(), 0);
            for ((&t, &r), &k) in t.iter().zip(&sim.photons.range).zip(&sim.truth) {
                if k != 0 && t >= mid {
                    late += 1;
                    if late % q != 0 {
                        continue;
                    }
                }
                photons.push(t, r);
                truth.push(k);
            }
            (Pass::new(&photons).unwrap(), truth)
        };
        let split = |pass: &Pass, truth: &[u32], tilt: f64, shift: f64| {
            let signal = |lo: f64, hi: f64| -> Vec<(f64, f64)> {
                (0..pass.len())
                    .filter(|&i| truth[pass.idx[i] as usize] != 0 && (lo..hi).contains(&pass.t[i]))
                    .map(|i| (pass.t[i], pass.r[i]))
                    .collect()
            };
            let late = signal(mid, b + 1.0).into_iter();
            let late = late.map(|(t, r)| (t, r + shift + tilt * (t - mid)));
            let mut fit = curve(signal(a, mid).into_iter(), (a, mid));
            fit.segments.extend(curve(late, (mid, b)).segments);
            fit
        };
        let decided = (1..=60).find_map(|q| {
            let (pass, truth) = thinned(q);
            let fit = split(&pass, &truth, 0.0, 0.0);
            let end = Piecewise {
                segments: vec![fit.segments[1].clone()],
            };
            let passes = |placed| surprise(&pass, &end, &[], &cfg, placed) > -cfg.false_alarm.ln();
            (passes(true) && !passes(false)).then_some((pass, truth, fit))
        });
        let (pass, truth, fit) = decided.expect("a thinning that only a continuation passes");
        assert!(continues(&fit.segments[1], &fit.segments[0], &cfg));
        assert!(without_chance_ends(&pass, &fit, &[], &cfg).is_none());
        let tilt = 3.0 * cell / (b - mid);
        for (tilt, shift) in [(tilt, 0.0), (-tilt, 0.0), (0.0, 2.0 * cell)] {
            let moved = split(&pass, &truth, tilt, shift);
            assert!(!continues(&moved.segments[1], &moved.segments[0], &cfg));
        }
    }

    #[test]
    fn a_chance_track_across_a_target_is_tested_beside_it() {
        // A chance alignment of PLANTED photons along a line that crosses the Table 1 target:
        // with the target's photons near the crossing it is significant, without them it is
        // not, and pruning drops it beside the target.
        const PLANTED: usize = 14;
        const SLOPE: f64 = 0.02;
        let mut sim = simulate(&Scenario::preset("table1").unwrap());
        let cfg = Config::default();
        let signal = |sim: &crate::sim::Simulation| -> Vec<(f64, f64)> {
            (0..sim.photons.len())
                .filter(|&i| sim.truth[i] != 0)
                .map(|i| (sim.photons.t[i], sim.photons.range[i]))
                .collect()
        };
        let points = signal(&sim);
        let (a, b) = (points[0].0, points[points.len() - 1].0);
        let mid = 0.5 * (a + b);
        let target = curve(points.iter().copied(), (a, b));
        let across = curve(
            points
                .iter()
                .map(|&(t, _)| (t, target.eval(t) + SLOPE * (t - mid))),
            (a, b),
        );
        let far: Vec<f64> = points
            .iter()
            .map(|p| p.0)
            .filter(|t| (t - mid).abs() > 3.0)
            .collect();
        for k in 0..PLANTED {
            let t = far[k * far.len() / PLANTED];
            sim.photons.t.push(t);
            sim.photons.range.push(across.eval(t));
        }
        let pass = Pass::new(&sim.photons).unwrap();
        let start = target.eval(a);
        let (target, across) = (track(target), track(across));
        assert!(significant(&pass, &across.fit, &[], &cfg));
        assert!(!significant(&pass, &across.fit, &[&target], &cfg));
        let mut found = vec![
            (on(&pass, &across.fit, &cfg), across),
            (on(&pass, &target.fit, &cfg), target),
        ];
        let shared = found[0].0.iter().filter(|i| found[1].0.contains(i)).count();
        assert!(2 * shared < found[0].0.len(), "not a duplicate");
        prune(&pass, &mut found, &cfg);
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].1.fit.eval(a), start);
    }

    #[test]
    fn a_curve_that_runs_on_over_noise_explains_less_than_the_target_it_left() {
        // 100 s at 50 Hz, ten noise photons a pulse in a 5 m gate, a target over the first
        // 10 s alone (P_s 0.5). The target's track against a curve that follows it for 2 s
        // and then runs a metre off it to the end: the curve's band holds more photons, all
        // but a few of them chance's, and explains fewer.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let truth = |t: f64| 2.0 + 0.02 * t;
        let mut photons = Photons::default();
        for k in 0..5000 {
            let t = k as f64 / 50.0;
            for _ in 0..10 {
                photons.push(t, rng.gen_range(0.0..5.0));
            }
            if t <= 10.0 && rng.gen_bool(0.5) {
                photons.push(
                    t,
                    truth(t) + 0.01 * rng.sample::<f64, _>(rand_distr::StandardNormal),
                );
            }
        }
        let pass = Pass::new(&photons).unwrap();
        let cfg = Config::default();
        let line = |(a, b): (f64, f64), off: f64| {
            curve(
                (0..3).map(|k| a + k as f64).map(|t| (t, truth(t) + off)),
                (a, b),
            )
        };
        let target = track(line((0.0, 10.0), 0.0));
        let mut fit = line((0.0, 2.0), 0.0);
        fit.segments.extend(line((2.0, 99.98), -0.8).segments);
        let runs_on = track(fit);
        let count = |t: &Track| in_band_beside(&pass, &t.fit, &[], &cfg);
        assert!(count(&runs_on) > count(&target) + 100);
        let (ours, its) = (
            explained(&pass, &target.fit, &cfg),
            explained(&pass, &runs_on.fit, &cfg),
        );
        assert!(ours > its + 100.0, "{ours} against {its}");
    }

    /// 40 s at 50 Hz, `noise` photons a pulse in a 5 m gate, a target's photons (P_s 0.5, 1 cm)
    /// where it was `seen`, and its true curve over the whole pass.
    fn seen_where(noise: f64, seen: impl Fn(f64) -> bool) -> (Pass, Piecewise) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let truth = |t: f64| 2.0 + 0.05 * t - 0.001 * t * t;
        let mut photons = Photons::default();
        for k in 0..2000 {
            let t = k as f64 / 50.0;
            let n = noise.floor() as usize + usize::from(rng.gen_bool(noise.fract()));
            for _ in 0..n {
                photons.push(t, rng.gen_range(0.0..5.0));
            }
            if seen(t) && rng.gen_bool(0.5) {
                let jitter = 0.01 * rng.sample::<f64, _>(rand_distr::StandardNormal);
                photons.push(t, truth(t) + jitter);
            }
        }
        let fit = curve(
            (0..3).map(|k| 20.0 * k as f64).map(|t| (t, truth(t))),
            (0.0, 39.98),
        );
        (Pass::new(&photons).unwrap(), fit)
    }

    #[test]
    fn a_curve_that_runs_on_over_noise_is_cut_back_to_where_its_target_was_seen() {
        // Ten noise photons a pulse: over the half where the target is gone (the second, then
        // the first), the curve's band holds chance's photons alone; seen throughout, it is
        // kept whole.
        let cfg = Config::default();
        let (pass, fit) = seen_where(10.0, |t| t < 20.0);
        let (lo, hi) = kept_span(&pass, &fit, &[], &cfg);
        assert_eq!(lo, 0.0);
        // Within a second of it: the cut falls where the odds are best, with a few of the
        // target's last photons.
        assert!((19.0..20.0).contains(&hi), "{hi}");
        let (pass, fit) = seen_where(10.0, |t| t >= 20.0);
        let (lo, hi) = kept_span(&pass, &fit, &[], &cfg);
        assert!((20.0..21.0).contains(&lo), "{lo}");
        assert_eq!(hi, 39.98);
        let (pass, fit) = seen_where(10.0, |_| true);
        assert_eq!(kept_span(&pass, &fit, &[], &cfg), (0.0, 39.98));
    }

    #[test]
    fn a_true_end_after_a_gap_stays_where_the_track_foretells_it() {
        // A station's well-gated pass, a noise photon in 50 pulses: the target unseen from
        // 20 s to 38 s. The last 2 s hold far fewer photons than the target's rate over the
        // 18 s gap and more, but they lie where the first half's curve carries on to.
        let cfg = Config::default();
        let (pass, fit) = seen_where(0.02, |t| !(20.0..38.0).contains(&t));
        assert_eq!(kept_span(&pass, &fit, &[], &cfg), (0.0, 39.98));
        let on = || beside_in_band(&pass, &fit, &[], &cfg);
        let rest: Vec<usize> = on().filter(|&i| pass.t[i] < 20.0).collect();
        let tail: Vec<usize> = on().filter(|&i| pass.t[i] > 20.0).collect();
        assert!(foretold(&pass, &rest, &tail, (20.0, 39.98), &cfg));
    }
}
