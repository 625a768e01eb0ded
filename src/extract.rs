//! VBSPC for one pass, end to end: time order and gate track (`pass`) -> windows -> votes ->
//! core points -> seeds -> grown and fitted tracks, judged against chance (`judge`) -> polished
//! fits and labels (`polish`). `docs/algorithm.md` states every step and default.

use std::time::Instant;

use rand::{Rng, SeedableRng};

mod judge;

use crate::error::{Error, Result};
use crate::fit::{fit_bic, fit_piecewise, Model, Piecewise, Segment, STRONG_EVIDENCE};
use crate::pass::Pass;
use crate::photons::Photons;
use crate::polish::{labels, polish};
use crate::stats::{band, chauvenet, ln_poisson_tail, mixture};
use crate::track_before_detect::{self, Nulls, Rigid, Search};
use crate::vote::{
    partner_ranges, VoteBackend, VoteInput, VoteOutput, VoteParams, MAX_BINS, MAX_CURV,
};
use judge::{chance_in_band, explained, judged, prune, significant};

/// Every knob of the detector. The defaults are derived in `docs/algorithm.md`; none is tuned
/// to a scenario.
#[derive(Clone, Debug)]
pub struct Config {
    /// Detector single-shot precision (m): sets the vote tolerance and the growth band; each
    /// track's own spread is then estimated by the mixture fit.
    pub jitter: f64,
    /// Probability that a noise-only pass reports a target.
    pub false_alarm: f64,
    /// Chance probability at which an anchor's vote makes it a core point.
    pub core_alpha: f64,
    /// Fixed search window T (s); `None` = adaptive doubling from `min_pulses` pulse periods,
    /// then the track-before-detect search.
    pub window: Option<f64>,
    /// The first adaptive window, in pulse periods.
    pub min_pulses: f64,
    /// Curvature (acceleration) offsets searched, in velocity bins.
    pub max_curv: u32,
    /// Largest polynomial degree of a trajectory segment.
    pub max_degree: usize,
    /// Most targets reported per pass.
    pub max_targets: usize,
    /// Photon pairs one vote may cost; the window stops doubling before it would exceed this.
    pub max_pairs: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            jitter: 0.01,
            false_alarm: 1e-3,
            core_alpha: 0.01,
            window: None,
            min_pulses: 16.0,
            max_curv: 4,
            max_degree: 3,
            max_targets: 8,
            max_pairs: 5e8,
        }
    }
}

/// A found target: its trajectory and what the mixture fit says of it.
#[derive(Clone, Debug)]
pub struct Track {
    pub fit: Piecewise,
    pub photons: usize,
    /// Fitted spread of the signal about the trajectory (m).
    pub sigma: f64,
    /// Signal photons per pulse.
    pub rate: f64,
    /// Half-width of the band labelled signal (m).
    pub band: f64,
}

/// What `extract` found in one pass.
#[derive(Clone, Debug, Default)]
pub struct Extraction {
    /// Per input photon, in input order: 0 = noise, k = the k-th track.
    pub labels: Vec<u32>,
    pub tracks: Vec<Track>,
    /// The search window T that found the tracks (s), if any did.
    pub window: Option<f64>,
    /// Stage name and seconds.
    pub timings: Vec<(&'static str, f64)>,
    /// What the user should know about how the search ended.
    pub notes: Vec<String>,
    /// Photon pairs voted over all windows tried (null copies included): the work done.
    pub pairs: u64,
}

/// The votes of one window length: the quantised input, the parameters and the per-anchor output.
struct Votes {
    params: VoteParams,
    q_r: f64,
    out: VoteOutput,
    /// Photon pairs the backend voted, null copies included.
    pairs: u64,
}

/// One window's quantised input, built once for both the pair budget and the vote.
struct Window {
    tq: Vec<i32>,
    yq: Vec<i32>,
    params: VoteParams,
    q_r: f64,
    /// Every photon's partner ranges (`partner_ranges`).
    part: Vec<[u32; 4]>,
}

impl Window {
    /// Integer time and range of every photon for a window `w` (s): 2048 time quanta per
    /// window, range quanta a quarter of the bin width (or coarser, so that products stay
    /// inside i32).
    fn new(pass: &Pass, w: f64, cfg: &Config) -> Result<Window> {
        let q_t = w / 2048.0;
        let span = (pass.t[pass.len() - 1] - pass.t[0]) / q_t;
        if span > i32::MAX as f64 / 2.0 {
            return Err(Error::new(format!(
                "a pass of {:.0} s is too long for a {w:.3} s search window; split the input into passes",
                pass.t[pass.len() - 1] - pass.t[0]
            )));
        }
        let bw_m = 2.0 * cfg.jitter;
        let extent = (pass.y_hi - pass.y_lo).max(bw_m);
        let q_r = (bw_m / 4.0).max(extent / (1u32 << 20) as f64);
        let bin_width = ((bw_m / q_r).round() as u32).max(1);
        // Velocities up to a quarter of the gate per window: a faster target crosses the gate
        // too quickly to be seen in more than one window.
        let d_max = extent / 8.0 / q_r;
        let n_bins = ((2.0 * (d_max / bin_width as f64).ceil()) as u32 + 2).clamp(16, MAX_BINS);
        let tq: Vec<i32> = pass
            .t
            .iter()
            .map(|&x| ((x - pass.t[0]) / q_t).round() as i32)
            .collect();
        let yq = pass
            .y
            .iter()
            .map(|&v| ((v - pass.y_lo) / q_r).round() as i32)
            .collect();
        let params = VoteParams {
            n_bins,
            bin_width,
            half: 1024,
            min_dt: 256,
            max_curv: cfg.max_curv.min(MAX_CURV),
            n_anchors: 0,
            floor: 0,
            _pad: 0,
        };
        let all: Vec<u32> = (0..tq.len() as u32).collect();
        let part = partner_ranges(&tq, &all, params.half, params.min_dt);
        Ok(Window {
            tq,
            yq,
            params,
            q_r,
            part,
        })
    }

    /// The photon pairs the pass's own votes (its null copies left out) cost, counted as the
    /// vote takes them.
    fn pairs(&self) -> u64 {
        self.part.iter().map(partners).sum()
    }
}

/// The partners of one anchor, from its `partner_ranges`: the pairs its vote costs.
fn partners(p: &[u32; 4]) -> u64 {
    (p[1] - p[0]) as u64 + (p[3] - p[2]) as u64
}

/// The votes of the pass, under the score that chance alone reaches with probability
/// `cfg.core_alpha`, measured first on scrambled copies of it (the null model): every pulse's
/// photons shifted by a random offset, wrapping inside the gate, destroys tracks and keeps the
/// rates and the gate's shape. The pass's votes are wanted only from that threshold on (the
/// kernel's floor), which spares the CPU most anchors' peak search.
fn vote(pass: &Pass, win: Window, cfg: &Config, backend: &dyn VoteBackend) -> Result<(Votes, u32)> {
    const SAMPLES: usize = 20_000;
    let Window {
        tq,
        yq,
        mut params,
        q_r,
        part,
    } = win;
    let n = tq.len();
    let stride = n.div_ceil(SAMPLES).max(1);
    let repeats = SAMPLES.div_ceil(n).min(16);
    let span = yq.iter().copied().max().unwrap_or(0) as i64 + 1;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x7670_6263);
    let n_pulses = pass.pulse[n - 1] as usize + 1;
    // The copies one after another, each anchor's partners inside its own copy.
    let mut copies = VoteInput {
        tq: tq.repeat(repeats),
        ..Default::default()
    };
    for c in 0..repeats {
        let shift: Vec<i64> = (0..n_pulses).map(|_| rng.gen_range(0..span)).collect();
        copies
            .yq
            .extend((0..n).map(|j| ((yq[j] as i64 + shift[pass.pulse[j] as usize]) % span) as i32));
        let offset = (c * n) as u32;
        for a in (0..n).step_by(stride) {
            copies.anchor.push(a as u32 + offset);
            copies.part.push(part[a].map(|v| v + offset));
        }
    }
    let mut null = backend.vote(&params, &copies)?.score;
    null.sort_unstable();
    let allowed = (cfg.core_alpha * null.len() as f64).floor() as usize;
    // Fewer samples than 1/alpha cannot resolve the tail: demand more than the null ever gave.
    let threshold = if allowed == 0 {
        null.last().copied().unwrap_or(0) + 1
    } else {
        null[null.len() - allowed] + 1
    }
    .max(1);
    params.floor = threshold;
    let input = VoteInput {
        tq,
        yq,
        anchor: (0..n as u32).collect(),
        part,
    };
    let pairs = [&input, &copies]
        .iter()
        .flat_map(|i| &i.part)
        .map(partners)
        .sum();
    let out = backend.vote(&params, &input)?;
    Ok((
        Votes {
            params,
            q_r,
            out,
            pairs,
        },
        threshold,
    ))
}

/// Core points (score at or above the null threshold) linked into seeds: two cores within half
/// a window join when the line through the first with their mean voted velocity passes the
/// second within the tolerance. Seeds come back strongest first.
fn seeds(pass: &Pass, votes: &Votes, threshold: u32, w: f64, cfg: &Config) -> Vec<Vec<usize>> {
    let p = &votes.params;
    let cores: Vec<usize> = (0..pass.len())
        .filter(|&i| votes.out.score[i] >= threshold)
        .collect();
    let slope = |i: usize| {
        let (k, _) = p.decode(votes.out.rank[i]);
        let d = ((k as i64 - (p.n_bins / 2) as i64) as f64 + 0.5) * p.bin_width as f64 * votes.q_r;
        d / (0.5 * w)
    };
    let slopes: Vec<f64> = cores.iter().map(|&i| slope(i)).collect();
    let tol = 3.0 * 2.0 * cfg.jitter;
    let mut parent: Vec<usize> = (0..cores.len()).collect();
    fn root(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    for a in 0..cores.len() {
        let (ia, ta) = (cores[a], pass.t[cores[a]]);
        for b in a + 1..cores.len() {
            let ib = cores[b];
            let dt = pass.t[ib] - ta;
            if dt > 0.5 * w {
                break;
            }
            let s = 0.5 * (slopes[a] + slopes[b]);
            if (pass.y[ib] - pass.y[ia] - s * dt).abs() <= tol {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for (a, &core) in cores.iter().enumerate() {
        let r = root(&mut parent, a);
        groups.entry(r).or_default().push(core);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().filter(|g| g.len() >= 3).collect();
    let weight = |g: &Vec<usize>| g.iter().map(|&i| votes.out.score[i] as u64).sum::<u64>();
    out.sort_by(|a, b| weight(b).cmp(&weight(a)).then(a[0].cmp(&b[0])));
    out
}

/// Grows a seed along its track: fit, extend the span by the prediction, keep the photons where
/// the signal density beats the noise density (the mixture's posterior), refit; until nothing
/// changes. The spread stays at the configured jitter while growing; once the track stands
/// still it is fitted freely, and the band follows from it.
fn grow(pass: &Pass, seed: &[usize], w: f64, cfg: &Config) -> Option<(Vec<usize>, Track)> {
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
    let mut members = trimmed(pass, seed, model_of(seed), cfg.jitter);
    let mut sigma = cfg.jitter;
    let mut rate: f64 = 1.0;
    let mut free_steps = 0;
    let (t_first, t_last) = (pass.t[0], pass.t[pass.len() - 1]);
    for _ in 0..100 {
        let (a, b) = (pass.t[members[0]], pass.t[members[members.len() - 1]]);
        let free = free_steps > 0;
        let fit = track_fit(pass, &members, model_of(&members))?;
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
        if next.len() < cfg.max_degree + 2 {
            return None;
        }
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
/// and the first fit, unweighted, would bend away from every signal photon (a cubic at -20 dB:
/// a seed of 69 photons, six of them 1 to 4 m off, grew into nothing).
fn trimmed(pass: &Pass, seed: &[usize], model: Model, sigma: f64) -> Vec<usize> {
    let mut kept = seed.to_vec();
    for _ in 0..TRIM_ROUNDS {
        let Some(fit) = track_fit(pass, &kept, model) else {
            break;
        };
        let res: Vec<f64> = seed
            .iter()
            .map(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs())
            .collect();
        let mut sorted = res.clone();
        sorted.sort_by(f64::total_cmp);
        let limit = chauvenet(seed.len()) * (1.4826 * sorted[sorted.len() / 2]).max(sigma);
        let next: Vec<usize> = seed
            .iter()
            .zip(&res)
            .filter(|(_, &e)| e <= limit)
            .map(|(&i, _)| i)
            .collect();
        if next == kept || next.len() < model.max + 2 {
            break;
        }
        kept = next;
    }
    kept
}

/// Refits of a seed's trim, at most: each takes the photons within the limit of the last. On
/// the acceptance generator's -20 dB cubic and two and three targets (measured while the
/// degree rule of `grow` was being settled), 184 of 209 seeds settled within two, a few took
/// all ten.
const TRIM_ROUNDS: usize = 10;

/// Rounds of refinement and pruning, at most: a track regrown after a cut can jump again.
const SETTLE_ROUNDS: usize = 3;

/// The trajectory through a track's photons: piecewise, degree by BIC, in absolute range.
fn track_fit(pass: &Pass, members: &[usize], model: Model) -> Option<Piecewise> {
    let t: Vec<f64> = members.iter().map(|&i| pass.t[i]).collect();
    let r: Vec<f64> = members.iter().map(|&i| pass.r[i]).collect();
    fit_piecewise(&t, &r, None, model, 2 * (model.max + 2))
}

/// RMS residual of a fit over its own photons.
fn rms(pass: &Pass, members: &[usize], fit: &Piecewise) -> f64 {
    let ss: f64 = members
        .iter()
        .map(|&i| (pass.r[i] - fit.eval(pass.t[i])).powi(2))
        .sum();
    (ss / members.len().max(1) as f64).sqrt()
}

/// One track is often found in fragments (a gap, a crossing): two tracks whose joint fit is
/// about as tight as each alone are one, grown again from their union. Where the union's fit is
/// not, it is tried again without the union's gross outliers (`trimmed`): a fragment's end can
/// bend onto a few noise photons beyond the target's, which its own fit follows and the other's
/// does not (the crate's cubic at -20 dB, seed 14: seven such photons, 4 to 27 cm off the
/// target, put the joint RMS at 2.2 cm against 7 mm alone). The trim may take no more photons
/// from a fragment than chance puts in its band: a fragment of another target, or a joint fit
/// that jumps from one target to another beside it, loses more.
fn merge_fragments(pass: &Pass, found: &mut Vec<(Vec<usize>, Track)>, w: f64, cfg: &Config) {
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
                if let Some(merged) = grow(pass, &union, w, cfg) {
                    found[a] = merged;
                    found.remove(b);
                    continue 'again;
                }
            }
        }
        return;
    }
}

/// Which photons (time order) the found tracks hold.
fn claimed(pass: &Pass, found: &[(Vec<usize>, Track)]) -> Vec<bool> {
    let mut claimed = vec![false; pass.len()];
    for &i in found.iter().flat_map(|(m, _)| m) {
        claimed[i] = true;
    }
    claimed
}

/// The tail every method shares: seeds (photon sets, time-order indices) grown into fitted
/// tracks, tested for significance (and, for the chain's seeds, against the rigid search's
/// `nulls`: `Nulls::stands_above`) and merged into `found`. Says whether a track was
/// added.
fn adopt(
    pass: &Pass,
    seeds: Vec<Vec<usize>>,
    w: f64,
    cfg: &Config,
    found: &mut Vec<(Vec<usize>, Track)>,
    mut nulls: Option<&mut Nulls>,
) -> bool {
    let mut claimed = claimed(pass, found);
    let mut added = false;
    for seed in seeds {
        if found.len() >= cfg.max_targets {
            break;
        }
        if seed.iter().filter(|&&i| claimed[i]).count() * 2 >= seed.len() {
            continue;
        }
        let Some((members, track)) = grow(pass, &seed, w, cfg) else {
            continue;
        };
        // Judged without the end segments chance explains and the noise at its ends
        // (`judged`): a piecewise fit that jumped onto noise past the target's end would
        // otherwise count their trials against it. They stay until the pruning, after
        // refinement: a segment that chance explains can still lie near the target and lead
        // its regrowth there.
        let cut = judged(pass, &track.fit, &[], cfg);
        let shared = members.iter().filter(|&&i| claimed[i]).count();
        if shared * 2 >= members.len()
            || !significant(pass, cut.as_ref().unwrap_or(&track.fit), &[], cfg)
        {
            continue;
        }
        if let Some(nulls) = nulls.as_deref_mut() {
            if !nulls.stands_above(&track.fit) {
                continue;
            }
        }
        for &i in &members {
            claimed[i] = true;
        }
        found.push((members, track));
        added = true;
    }
    merge_fragments(pass, found, w, cfg);
    added
}

/// A search's seeds in turn: the chain's, and where the growth refuses it (or there is none),
/// the best refined rigid curve's, judged by the same search on scrambled pulses
/// (`track_before_detect::Nulls`): the chain's find, counted as a rigid curve, and the rigid
/// curve must each beat the nulls at `false_alarm`.
fn adopt_search(
    pass: &Pass,
    seed: Vec<usize>,
    rigid: Option<Rigid>,
    taken: &[bool],
    w: f64,
    cfg: &Config,
    found: &mut Vec<(Vec<usize>, Track)>,
) -> bool {
    let mut nulls = Nulls::new(pass, cfg, taken);
    if !seed.is_empty() && adopt(pass, vec![seed], w, cfg, found, Some(&mut nulls)) {
        return true;
    }
    let Some(rigid) = rigid else {
        return false;
    };
    let seed = track_before_detect::rigid_seed(pass, cfg, &rigid, &mut nulls);
    !seed.is_empty() && adopt(pass, vec![seed], w, cfg, found, None)
}

/// A track grown from a local seed can drift where its photons thin out; grown again from every
/// photon near its whole fit, over the pass, it starts with its full extent in view, as a global
/// seed would. "Near" is twice and four times the growth's own candidate window (six spreads),
/// as the drift is unknown, and twice it about one curve through all the track's photons; the
/// regrown track that explains the most photons replaces the first where it explains more.
/// Says whether any track changed.
fn refine(pass: &Pass, found: &mut [(Vec<usize>, Track)], w: f64, cfg: &Config) -> bool {
    let mut changed = false;
    for entry in found.iter_mut() {
        let sigma = entry.1.sigma.max(cfg.jitter);
        // A piecewise fit can jump onto noise past a segment boundary; one curve through all
        // the track's photons follows their majority, the target.
        let whole = {
            let (t, r): (Vec<f64>, Vec<f64>) =
                entry.0.iter().map(|&i| (pass.t[i], pass.r[i])).unzip();
            fit_bic(&t, &r, None, pass.model(cfg.max_degree)).map(|fit| Piecewise {
                segments: vec![Segment {
                    t_start: t[0],
                    t_end: t[t.len() - 1],
                    fit,
                }],
            })
        };
        let regrown = |fit: &Piecewise, wide: f64| {
            let seed: Vec<usize> = (0..pass.len())
                .filter(|&i| (pass.r[i] - fit.eval(pass.t[i])).abs() <= wide)
                .collect();
            grow(pass, &seed, w, cfg).map(|r| (explained(pass, &r.1.fit, cfg), r))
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
                        if n > best.0 {
                            best = (n, Some(r));
                        }
                    }
                }
                best
            },
            || whole.as_ref().and_then(|fit| regrown(fit, 12.0 * sigma)),
        );
        if let Some((n, r)) = whole {
            if n > best {
                better = Some(r);
            }
        }
        if let Some(r) = better {
            (*entry, changed) = (r, true);
        }
    }
    changed
}

/// A seed of the search (the chain's, or a rigid curve's), grown, against the track that shares
/// the most photons with it: it replaces that track where it explains more photons (a track
/// grown from a local seed can follow the target for part of the pass and bend onto noise past
/// it). A seed that shares no photon with any track is another target's, or noise's: adopted
/// as the chain's seed is, on significance and checked against the `nulls`, where there are
/// any (a rigid curve's seed may only replace). True where it was.
fn contest(
    pass: &Pass,
    found: &mut Vec<(Vec<usize>, Track)>,
    seed: Vec<usize>,
    w: f64,
    cfg: &Config,
    nulls: Option<&mut Nulls>,
) -> bool {
    let shared = |members: &[usize]| {
        seed.iter()
            .filter(|i| members.binary_search(i).is_ok())
            .count()
    };
    let Some((n, k)) = found
        .iter()
        .enumerate()
        .map(|(k, (m, _))| (shared(m), k))
        .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)))
    else {
        return false;
    };
    if n == 0 {
        return nulls.is_some() && adopt(pass, vec![seed], w, cfg, found, nulls);
    }
    if let Some(regrown) = grow(pass, &seed, w, cfg) {
        if explained(pass, &regrown.1.fit, cfg) > explained(pass, &found[k].1.fit, cfg) {
            found[k] = regrown;
        }
    }
    false
}

/// Refinement until no track changes (a safety cap: each round only ever gains photons), then
/// what the stronger tracks or chance explain pruned, and the pieces left merged. A track cut
/// back to its good segments is refined again: grown from them, it can follow the target
/// where the cut segment had jumped onto noise.
fn settle(pass: &Pass, found: &mut Vec<(Vec<usize>, Track)>, w: f64, cfg: &Config) {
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

/// Every method's last step: the polished trajectories, then the labels from their photons
/// (timed as `polish+labels`).
fn conclude(
    pass: &Pass,
    mut found: Vec<(Vec<usize>, Track)>,
    n: usize,
    cfg: &Config,
    timings: &mut Vec<(&'static str, f64)>,
) -> (Vec<u32>, Vec<Track>) {
    let clock = Instant::now();
    polish(pass, &mut found, cfg);
    let labels = labels(pass, &found, n);
    timings.push(("polish+labels", clock.elapsed().as_secs_f64()));
    (labels, found.into_iter().map(|(_, t)| t).collect())
}

/// The pass, or `None` when it has too few photons for any track (everything is noise). A
/// non-finite value is an error whatever the size.
fn prepare(photons: &Photons, cfg: &Config) -> Result<Option<Pass>> {
    for i in 0..photons.len() {
        if !photons.t[i].is_finite() || !photons.range[i].is_finite() {
            return Err(Error::new(format!(
                "photon {} has a non-finite epoch or range",
                i + 1
            )));
        }
    }
    if photons.len() < 2 * (cfg.max_degree + 2) {
        return Ok(None);
    }
    Pass::new(photons).map(Some)
}

/// Another method's seeds (`oc`, `hough`) through the same growth, fit, test and labels as
/// VBSPC's, so that the methods differ only in how they find their candidates. `seeder` gets
/// the pass and the growth window (the first VBSPC window) and returns seeds strongest first.
pub(crate) fn extract_seeded(
    photons: &Photons,
    cfg: &Config,
    seeder: impl FnOnce(&Pass, f64) -> Result<Vec<Vec<usize>>>,
) -> Result<Extraction> {
    let clock = Instant::now();
    let Some(pass) = prepare(photons, cfg)? else {
        return Ok(Extraction {
            labels: vec![0; photons.len()],
            ..Default::default()
        });
    };
    let w = pass.first_window(cfg);
    let mut timings = vec![("prepare", clock.elapsed().as_secs_f64())];
    let clock = Instant::now();
    let seeds = seeder(&pass, w)?;
    timings.push(("seeds", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let mut found = Vec::new();
    adopt(&pass, seeds, w, cfg, &mut found, None);
    timings.push(("cluster+fit", clock.elapsed().as_secs_f64()));
    let (labels, tracks) = conclude(&pass, found, photons.len(), cfg, &mut timings);
    Ok(Extraction {
        labels,
        tracks,
        timings,
        ..Default::default()
    })
}

/// VBSPC over all photons of one pass. Where it finds nothing and the pass is mostly one
/// track's photons, it searches again along that track (`Pass::along_track`): a sparse track
/// can curve faster than a window's votes follow in the gate track's residual (MLRS
/// Beacon-C, 2007-05-11 19:47, its 37 records about closest approach as a pass of their own:
/// the residual curved by 300 m and none was found).
pub fn extract(photons: &Photons, cfg: &Config, backend: &dyn VoteBackend) -> Result<Extraction> {
    let clock = Instant::now();
    let Some(mut pass) = prepare(photons, cfg)? else {
        return Ok(Extraction {
            labels: vec![0; photons.len()],
            ..Default::default()
        });
    };
    let timings = vec![("prepare", clock.elapsed().as_secs_f64())];
    let first = search_pass(&mut pass, photons.len(), cfg, backend, timings)?;
    if !first.tracks.is_empty() {
        return Ok(first);
    }
    let clock = Instant::now();
    let Some(mut along) = pass.along_track() else {
        return Ok(first);
    };
    let timings = vec![("along the track", clock.elapsed().as_secs_f64())];
    let mut again = search_pass(&mut along, photons.len(), cfg, backend, timings)?;
    // Both searches' work counts, whichever is kept.
    let pairs = first.pairs + again.pairs;
    let timings = first
        .timings
        .iter()
        .chain(&again.timings)
        .copied()
        .collect();
    let mut out = if again.tracks.is_empty() {
        first
    } else {
        again.notes.insert(
            0,
            "nothing was found on the gate track's residual; searched again along the pass's own track"
                .into(),
        );
        again
    };
    (out.pairs, out.timings) = (pairs, timings);
    Ok(out)
}

/// One VBSPC search of a prepared pass of `n` input photons.
fn search_pass(
    pass: &mut Pass,
    n: usize,
    cfg: &Config,
    backend: &dyn VoteBackend,
    mut timings: Vec<(&'static str, f64)>,
) -> Result<Extraction> {
    let duration = pass.duration();
    let mut w = pass.first_window(cfg);
    let mut found: Vec<(Vec<usize>, Track)> = Vec::new();
    let mut window = None;
    let mut notes = Vec::new();
    let mut pairs = 0;
    let mut idle = 0;
    let mut win = Window::new(pass, w, cfg)?;
    loop {
        let clock = Instant::now();
        let on_device = backend.device_seconds();
        let (votes, threshold) = vote(pass, win, cfg, backend)?;
        timings.push(("vote", clock.elapsed().as_secs_f64()));
        pairs += votes.pairs;
        if let (Some(a), Some(b)) = (on_device, backend.device_seconds()) {
            timings.push(("vote on the GPU", b - a));
        }
        let clock = Instant::now();
        let before: usize = found.iter().map(|(m, _)| m.len()).sum();
        let added = adopt(
            pass,
            seeds(pass, &votes, threshold, w, cfg),
            w,
            cfg,
            &mut found,
            None,
        );
        timings.push(("cluster+fit", clock.elapsed().as_secs_f64()));
        if added {
            window = Some(w);
        }
        // Algorithm 1, step 3: double T while nothing (new) is found, up to the whole pass.
        // Once a target is found, two doublings in a row that neither add a track nor grow
        // one end the search: a track found in part at one T often needs a longer T for the
        // seeds of its other parts, which then merge with it.
        // Only a track that grew beyond its windows (spans 2 T) counts as found here: a chance
        // alignment inside one window must not end the search for a sparse target.
        let after: usize = found.iter().map(|(m, _)| m.len()).sum();
        idle = if added || after > before { 0 } else { idle + 1 };
        let grown = found.iter().any(|(_, tr)| {
            let (a, b) = tr.fit.span();
            b - a >= 2.0 * w
        });
        let stalled = grown && idle >= 2;
        if stalled || found.len() >= cfg.max_targets || cfg.window.is_some() || w >= duration {
            break;
        }
        let next = (2.0 * w).min(duration);
        win = Window::new(pass, next, cfg)?;
        let pairs = win.pairs() as f64;
        if pairs > cfg.max_pairs {
            notes.push(format!(
                "stopped doubling the search window at T = {w:.3} s: T = {next:.3} s would vote {pairs:.1e} photon pairs (budget {:.1e}, --max-pairs)",
                cfg.max_pairs
            ));
            break;
        }
        w = next;
    }
    // A target too faint for any window's votes can still stand out summed along its track,
    // and a track the windows found can have bent onto noise past part of it: the chain's seed
    // is adopted where nothing was found, and contests the track it overlaps where something
    // was (or is adopted beside them where it overlaps none). The chain follows the strongest
    // target, so after one that brought a target of its own the search runs again without
    // the found targets' photons, for the next. A found track dense enough that every
    // block surely holds its photons had evidence everywhere, and the chain would only follow
    // it. A fixed window (`--window`, a study of accuracy against T) asks for that window's
    // votes alone.
    let dense = found
        .iter()
        .any(|(m, _)| track_before_detect::dense(m.len()));
    // The search's rigid curves, where the windows found tracks for them to contest.
    let mut rigid = None;
    let mut chain = Vec::new();
    // Whether the last chain brought a target of its own: then the next strongest may be
    // another's, and the search goes on without the found targets' photons.
    let mut more = false;
    if cfg.window.is_none() && !dense {
        let clock = Instant::now();
        let none = vec![false; pass.len()];
        match track_before_detect::search(pass, cfg, &none) {
            Search::Seed(seed, curve) => (chain, rigid) = (seed, curve),
            // Where nothing was found the user should know a search was left out.
            Search::TooLarge { cells, votes } if found.is_empty() => notes.push(format!(
                "skipped the track-before-detect search: its grid would hold {cells:.1e} cells (at most {:.1e}) and cost {votes:.1e} votes (budget {:.1e}, --max-pairs); split the pass or narrow the gate",
                track_before_detect::MAX_CELLS as f64,
                cfg.max_pairs
            )),
            Search::TooLarge { .. } => {}
        }
        if found.is_empty() {
            // Adopted or refused, it has nothing left to contest.
            let seed = std::mem::take(&mut chain);
            if adopt_search(pass, seed, rigid.take(), &none, w, cfg, &mut found) {
                window = Some(w);
                more = true;
            }
        }
        timings.push(("track-before-detect", clock.elapsed().as_secs_f64()));
    }
    if let Some(w) = window {
        let clock = Instant::now();
        let free = claimed(pass, &found).iter().filter(|&&c| !c).count();
        pass.rho = pass.noise_density(free);
        if !chain.is_empty() {
            let none = vec![false; pass.len()];
            let mut nulls = Nulls::new(pass, cfg, &none);
            let seed = std::mem::take(&mut chain);
            more = contest(pass, &mut found, seed, w, cfg, Some(&mut nulls));
        }
        if let Some(rigid) = &rigid {
            for seed in track_before_detect::contenders(pass, cfg, rigid, cfg.max_targets) {
                contest(pass, &mut found, seed, w, cfg, None);
            }
        }
        settle(pass, &mut found, w, cfg);
        timings.push(("contest+settle", clock.elapsed().as_secs_f64()));
        // A round goes on only where it changed what the next search sees (the photons the
        // tracks claim): a track that the settling drops again would otherwise be found
        // again, round after round (the acceptance generator's -20 dB scene at ps = 0.02,
        // seed 6, searched for minutes under a trial degree rule). At most `max_targets`.
        for _ in 0..cfg.max_targets {
            if !more || found.len() >= cfg.max_targets {
                break;
            }
            let clock = Instant::now();
            let taken = claimed(pass, &found);
            more = match track_before_detect::search(pass, cfg, &taken) {
                Search::Seed(seed, rigid) => {
                    adopt_search(pass, seed, rigid, &taken, w, cfg, &mut found)
                }
                Search::TooLarge { .. } => false,
            };
            if more {
                settle(pass, &mut found, w, cfg);
                more = claimed(pass, &found) != taken;
            }
            timings.push(("track-before-detect", clock.elapsed().as_secs_f64()));
        }
    }
    let (labels, tracks) = conclude(pass, found, n, cfg, &mut timings);
    Ok(Extraction {
        labels,
        tracks,
        window,
        timings,
        notes,
        pairs,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fit::{fit_poly, Segment};
    use crate::sim::{simulate, Scenario};

    /// The fit through `(t, r)` pairs of degree 2, as one segment over `[a, b]`.
    pub(crate) fn curve(points: impl Iterator<Item = (f64, f64)>, (a, b): (f64, f64)) -> Piecewise {
        let (t, r): (Vec<f64>, Vec<f64>) = points.unzip();
        Piecewise {
            segments: vec![Segment {
                t_start: a,
                t_end: b,
                fit: fit_poly(&t, &r, None, 2, false).unwrap(),
            }],
        }
    }

    /// A track of that fit, its spread and rate those of a typical target.
    pub(crate) fn track(fit: Piecewise) -> Track {
        Track {
            fit,
            photons: 0,
            sigma: 0.005,
            rate: 0.1,
            band: 0.01,
        }
    }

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

    #[test]
    fn the_window_stops_doubling_where_its_exact_pair_count_passes_the_budget() {
        // Noise alone doubles the window until the budget stops it: a budget of exactly the
        // second window's pairs lets that window vote, one pair less stops before it.
        let sim = simulate(&Scenario::preset("noise").unwrap());
        let cfg = Config::default();
        let pass = prepare(&sim.photons, &cfg).unwrap().unwrap();
        let first = pass.first_window(&cfg);
        let second = Window::new(&pass, 2.0 * first, &cfg).unwrap().pairs() as f64;
        let stop = |max_pairs: f64| {
            let cfg = Config {
                max_pairs,
                ..cfg.clone()
            };
            let out = extract(&sim.photons, &cfg, &crate::vote::CpuVote).unwrap();
            out.notes
                .into_iter()
                .find(|n| n.starts_with("stopped doubling"))
        };
        let at = |w: f64| format!("stopped doubling the search window at T = {w:.3} s:");
        assert!(stop(second - 1.0).unwrap().starts_with(&at(first)));
        assert!(stop(second).unwrap().starts_with(&at(2.0 * first)));
    }

    #[test]
    fn a_seed_loses_its_gross_outliers_and_nothing_else() {
        // Forty photons on a parabola (1 cm jitter, one every 0.25 s) and six noise
        // photons 1 to 4 m off it, all in one seed, as the votes linked a -20 dB cubic's: the
        // six go, the forty stay. With the six, the first fit passes fewer than half of the
        // forty within 6 cm, where the growth looks for photons.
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
    }

    #[test]
    fn a_sparse_pass_about_closest_approach_is_found_along_its_track() {
        // MLRS Beacon-C's first 36 s of 2007-05-11 19:47, as a pass of its own: 37 records
        // about closest approach (1 600 km, 30 m/s^2 of curvature) on a tenth of the 10 Hz
        // pulses, one the station flagged as noise. The gate track's residual still curves by
        // 300 m and no window's votes follow it.
        let csv = include_str!("../data/beaconc_20070511_pass2_first_36s.csv");
        let mut photons = Photons::default();
        let mut flags = Vec::new();
        for line in csv.lines().skip(1) {
            let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            photons.push(f[0], f[1]);
            flags.push(f[2] as u32);
        }
        let found = extract(&photons, &Config::default(), &crate::vote::CpuVote).unwrap();
        assert_eq!(found.tracks.len(), 1, "{:?}", found.notes);
        let signal = |&f: &u32| if f == 2 { 1 } else { 0 };
        assert_eq!(found.labels, flags.iter().map(signal).collect::<Vec<u32>>());
    }

    #[test]
    fn a_sparse_pass_of_signal_alone_is_found_whole() {
        // Forty records of a LEO pass over two minutes at 10 Hz, all signal (a station that
        // kept only its returns), as YARL's Jason-2 pass of 2018-01-05 01:27: a block of 1/32
        // of the pass holds one or two, so fewer than 8 blocks are kept and the gate would be
        // the range itself, 600 km of it. Each record on one of the pulses, picked by a
        // fixed-seed draw.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(40);
        let mut pulses: Vec<u32> = (0..40).map(|_| rng.gen_range(0..1200)).collect();
        pulses.sort_unstable();
        pulses.dedup();
        let mut photons = Photons::default();
        for &k in &pulses {
            let t = 5250.0 + 0.1 * f64::from(k);
            let x = 7000.0 * (t - 5200.0);
            photons.push(
                t,
                (2.5e6f64.powi(2) + x * x).sqrt() + rng.gen_range(-0.01..0.01),
            );
        }
        let cfg = Config::default();
        let found = extract(&photons, &cfg, &crate::vote::CpuVote).unwrap();
        assert_eq!(found.tracks.len(), 1);
        assert!(found.labels.iter().all(|&l| l == 1), "{:?}", found.labels);
    }
}
