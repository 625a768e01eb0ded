//! One pass in time order and what every method derives from it before it searches: the
//! pulses and their period, the range with the gate's motion removed, the noise density.

use crate::config::Config;
use crate::error::Result;
use crate::fit::{fit_piecewise, Model, Piecewise};
use crate::photons::Photons;

/// One pass in time order with everything derived from it; read-only once built. Every method
/// (VBSPC here, the baselines in `oc` and `hough`) starts from it.
#[derive(Clone)]
pub(crate) struct Pass {
    /// Input index of each time-ordered photon.
    pub idx: Vec<u32>,
    pub t: Vec<f64>,
    pub r: Vec<f64>,
    /// Range with the gate's motion removed: what the votes see.
    pub y: Vec<f64>,
    /// Pulse number (distinct epoch) of each photon.
    pub pulse: Vec<u32>,
    pub period: f64,
    /// Noise photons per pulse per metre of gate.
    pub rho: f64,
    pub y_lo: f64,
    pub y_hi: f64,
    /// The central 99 % of the gate's residual (m): the width noise is spread over.
    width: f64,
    /// Ranges of a space object from its station (all beyond `ORBITAL_RANGE`): the squared
    /// model (see `fit`) then describes its tracks.
    pub orbital: bool,
}

impl Pass {
    pub(crate) fn new(photons: &Photons) -> Result<Pass> {
        let n = photons.len();
        let mut idx: Vec<u32> = (0..n as u32).collect();
        idx.sort_by(|&a, &b| {
            let (a, b) = (a as usize, b as usize);
            photons.t[a]
                .total_cmp(&photons.t[b])
                .then(photons.range[a].total_cmp(&photons.range[b]))
        });
        let t: Vec<f64> = idx.iter().map(|&i| photons.t[i as usize]).collect();
        let r: Vec<f64> = idx.iter().map(|&i| photons.range[i as usize]).collect();
        let mut pulse = Vec::with_capacity(n);
        let mut epochs: Vec<f64> = Vec::new();
        for &x in &t {
            if epochs.last() != Some(&x) {
                epochs.push(x);
            }
            pulse.push(epochs.len() as u32 - 1);
        }
        let period = pulse_period(&epochs);
        // The gate's own residual measures the gate's width, whatever a part's own residual
        // along its track (`detrend_apart`) then narrows.
        let orbital = r.iter().all(|&x| x >= ORBITAL_RANGE);
        let gate = detrend(&t, &r);
        let width = central_width(&gate, orbital);
        let y = detrend_apart(&t, &r, gate);
        let (y_lo, y_hi) = bounds(&y);
        let mut pass = Pass {
            orbital,
            idx,
            t,
            r,
            y,
            pulse,
            period,
            rho: 0.0,
            y_lo,
            y_hi,
            width,
        };
        pass.rho = pass.noise_density(n);
        Ok(pass)
    }

    /// The pass searched along its own track (`along_track` over all of it), where that
    /// leaves its photons at least twice as close; the gate's width, and so the noise density,
    /// stays.
    pub(crate) fn along_track(&self) -> Option<Pass> {
        let y = along_track(&self.t, &self.y)?;
        let (y_lo, y_hi) = bounds(&y);
        let mut pass = Pass {
            idx: self.idx.clone(),
            t: self.t.clone(),
            r: self.r.clone(),
            y,
            pulse: self.pulse.clone(),
            y_lo,
            y_hi,
            ..*self
        };
        pass.rho = pass.noise_density(pass.len());
        Some(pass)
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// The photons (time order) with epochs in `[a, b]`.
    pub fn within(&self, (a, b): (f64, f64)) -> std::ops::Range<usize> {
        self.t.partition_point(|&x| x < a)..self.t.partition_point(|&x| x <= b)
    }

    pub fn duration(&self) -> f64 {
        self.t[self.len() - 1] - self.t[0]
    }

    /// The first search window: the fixed one, or `min_pulses` pulse periods; never longer
    /// than the pass (nor shorter than a period).
    pub fn first_window(&self, cfg: &Config) -> f64 {
        cfg.window
            .unwrap_or(cfg.min_pulses * self.period)
            .min(self.duration().max(self.period))
    }

    /// The polynomials a track's growth may fit, degrees up to `max` by the smallest BIC: the
    /// squared model too where the pass is orbital.
    pub fn model(&self, max: usize) -> Model {
        Model {
            squared: self.orbital,
            ..Model::upto(max)
        }
    }

    /// Pulses fired over `[a, b]`, counting those that saw no photon.
    pub fn pulses_in(&self, a: f64, b: f64) -> f64 {
        (b - a) / self.period + 1.0
    }

    /// Photons per pulse per metre over the central 99 % of the gate (a lone far photon must
    /// not dilute it), counting the `free` photons no found track claims, never below one in
    /// the pass (fewer cannot be measured). Before any track is found the signal photons are
    /// counted too: at low SNR they are a few per cent, which makes the first search's
    /// thresholds slightly conservative; in a station's well-gated data they are most photons,
    /// so the density is measured again once the tracks are known.
    pub(crate) fn noise_density(&self, free: usize) -> f64 {
        if self.len() < 2 {
            return 0.0;
        }
        let inside = (free as f64 * 0.99).max(1.0);
        inside / (self.pulses_in(self.t[0], self.t[self.len() - 1]) * self.width)
    }
}

/// The least and the greatest of a residual.
fn bounds(y: &[f64]) -> (f64, f64) {
    y.iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)))
}

/// The central 99 % of a residual (m), a lone far photon must not widen it; for a station's
/// ranges (`orbital`) never below `NARROWEST_GATE`.
fn central_width(y: &[f64], orbital: bool) -> f64 {
    let mut y = y.to_vec();
    y.sort_by(f64::total_cmp);
    let q = |f: f64| y[((y.len() - 1) as f64 * f) as usize];
    let floor = if orbital { NARROWEST_GATE } else { 1e-6 };
    (q(0.995) - q(0.005)).max(floor)
}

/// The narrowest range gate (m) noise is taken to spread over. A station's filtered records
/// are its signal alone, and the gate track through them leaves only the jitter: no noise is
/// there to measure, and counting the signal as noise over centimetres would make every track
/// chance. No station gates a single-photon detector this narrowly (67 ns, two-way).
const NARROWEST_GATE: f64 = 10.0;

/// The nearest a space object's range can be (m): no orbit lies below about 100 km. A smaller
/// range is measured from somewhere else (a gate's start, a simulation's origin), where the
/// squared model means nothing.
pub(crate) const ORBITAL_RANGE: f64 = 1e5;

/// The firing period: the typical spacing of consecutive epochs that are one period apart.
pub(crate) fn pulse_period(epochs: &[f64]) -> f64 {
    // Epochs are distinct and sorted, so every spacing is positive.
    let mut d: Vec<f64> = epochs.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 1.0;
    }
    d.sort_by(f64::total_cmp);
    let near: Vec<f64> = d.iter().copied().filter(|&x| x < 1.5 * d[0]).collect();
    near[near.len() / 2]
}

/// `detrend`, and for each part of the pass between gaps of an eighth of it or more (parts of
/// at least `PART` photons) its own, along its track (`along_track`), where that leaves its
/// photons, in time order, at least twice as close: a station's pass can pause for minutes
/// (a sparse stretch of records about closest approach, minutes of nothing, then clutter about
/// a drifting gate), and the gate track through all of it follows the sparse part's track only
/// roughly, leaving a residual that curves by more than a window's votes follow. Votes pair
/// photons within a window and tracks are fitted in range, so a part's own offset harms
/// neither. Only such parts: taken along its track everywhere, a pass the gate track already
/// serves would narrow too, and its seeds form differently (`docs/algorithm.md`, section 14).
fn detrend_apart(t: &[f64], r: &[f64], mut y: Vec<f64>) -> Vec<f64> {
    // A part's own gate track needs 8 blocks of 4 photons (`gate_track`).
    const PART: usize = 32;
    let n = t.len();
    let gap = (t[n - 1] - t[0]) / 8.0;
    let mut cuts = vec![0];
    for i in 1..n {
        let last = cuts[cuts.len() - 1];
        if t[i] - t[i - 1] >= gap && i - last >= PART && n - i >= PART {
            cuts.push(i);
        }
    }
    if cuts.len() == 1 {
        return y;
    }
    cuts.push(n);
    for c in cuts.windows(2) {
        let (a, b) = (c[0], c[1]);
        let own = detrend(&t[a..b], &r[a..b]);
        let own = along_track(&t[a..b], &own).unwrap_or(own);
        if closer(&own, &y[a..b]) {
            y[a..b].copy_from_slice(&own);
        }
    }
    y
}

/// Range with the range gate's motion removed, from the envelope of all photons; the range
/// itself for a fixed gate. Stations centre the gate on a prediction, so uniform noise moves
/// with it; the mid-range of each short block of photons tracks the gate's centre (its error
/// falls as 1/n, not 1/sqrt(n)). A block must be short against the track's motion, which is
/// unknown at first, so the detrend is repeated on its own residual until the residual stands
/// still: a fast pass (kilometres per second) needs two or three rounds, a fixed gate none.
///
/// Blocks end at 16 photons or 1/32 of the pass. Where most photons are too sparse for 16 in
/// that time (a station's well-gated data, or the records it kept as signal, tens over
/// minutes), many blocks are too short to be kept and the track goes unfollowed where they
/// are; blocks of 4 photons however long are tried too, and kept where they leave the
/// photons, in time order, at least twice as close to each other.
fn detrend(t: &[f64], r: &[f64]) -> Vec<f64> {
    const BLOCK: usize = 16;
    let n = t.len();
    let max_len = (t[n - 1] - t[0]) / 32.0;
    let timed = detrend_by(t, r, BLOCK, max_len);
    let runs = t
        .windows(BLOCK)
        .filter(|w| w[BLOCK - 1] - w[0] <= max_len)
        .count();
    if 2 * runs >= n {
        return timed;
    }
    let long = detrend_by(t, r, BLOCK / 4, f64::INFINITY);
    if closer(&long, &timed) {
        long
    } else {
        timed
    }
}

/// The residual of a part where its photons are mostly one track's: a block's mid-range lies
/// off a curving track by its curvature over the block, which is seconds long in sparse
/// data. The photons themselves then trace the track: a piecewise fit through the running
/// median of five photons (which a lone noise photon cannot move) is taken off where that
/// leaves the photons, in time order, at least twice as close.
fn along_track(t: &[f64], y: &[f64]) -> Option<Vec<f64>> {
    const RUN: usize = 5;
    if t.len() < 4 * RUN {
        return None;
    }
    let median: Vec<f64> = (0..y.len())
        .map(|i| {
            let a = i.saturating_sub(RUN / 2).min(y.len() - RUN);
            let mut v = y[a..a + RUN].to_vec();
            v.sort_by(f64::total_cmp);
            v[RUN / 2]
        })
        .collect();
    let g = fit_piecewise(t, &median, None, Model::upto(3), RUN)?;
    let along: Vec<f64> = y.iter().zip(t).map(|(&v, &x)| v - g.eval(x)).collect();
    closer(&along, y).then_some(along)
}

/// `detrend` with blocks of up to `block` photons within `max_len` seconds.
fn detrend_by(t: &[f64], r: &[f64], block: usize, max_len: f64) -> Vec<f64> {
    let mut y = r.to_vec();
    for _ in 0..4 {
        let Some(g) = gate_track(t, &y, block, max_len) else {
            break;
        };
        for (y, &t) in y.iter_mut().zip(t) {
            *y -= g.eval(t);
        }
    }
    y
}

/// Whether residual `a` leaves the photons, in time order, at least twice as close as `b`.
fn closer(a: &[f64], b: &[f64]) -> bool {
    2.0 * median_step(a) < median_step(b)
}

/// The median distance between photons next in time order: small where the residual is a
/// track, a third of the gate where it is noise.
fn median_step(y: &[f64]) -> f64 {
    let mut d: Vec<f64> = y.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(0.0)
}

/// One round of `detrend`: the gate's motion in `y`, or `None` when it moves less than half
/// the spread of the block centres (detrending it would only add that noise to the signal).
/// A block's centre is its mid-range. Where blocks crowd (interquartile range under a quarter
/// of the extent, where uniform noise gives a half, over at least half a full block), signal
/// dominates, as in the sparse, well-gated data of many stations: then the gate is offset from
/// the signal by the prediction's error, and the medians of the crowded blocks alone follow
/// the signal instead.
fn gate_track(t: &[f64], y: &[f64], block: usize, max_len: f64) -> Option<Piecewise> {
    let n = t.len();
    let (mut mid, mut crowd) = ((vec![], vec![], vec![]), (vec![], vec![], vec![]));
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && (j - i < block || t[j] == t[j - 1]) && t[j] - t[i] <= max_len {
            j += 1;
        }
        if j - i >= block / 4 {
            let mut v = y[i..j].to_vec();
            v.sort_by(f64::total_cmp);
            let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
            let (lo, hi) = (v[0], v[v.len() - 1]);
            let tm = 0.5 * (t[i] + t[j - 1]);
            let iqr = q(0.75) - q(0.25);
            mid.0.push(tm);
            mid.1.push(0.5 * (lo + hi));
            mid.2.push(hi - lo);
            if j - i >= block / 2 && iqr < 0.25 * (hi - lo) {
                crowd.0.push(tm);
                crowd.1.push(q(0.5));
                crowd.2.push(iqr);
            }
        }
        i = j;
    }
    // The motion must exceed the spread the block centres see: the gate's width for
    // mid-ranges, the signal's own spread for medians.
    let crowded = crowd.0.len() >= 8 && 2 * crowd.0.len() >= mid.0.len();
    let (bt, bm, mut spread) = if crowded { crowd } else { mid };
    if bt.len() < 8 {
        return None;
    }
    // Mid-ranges of the ranges themselves (the first round) show the gate, which a station
    // centres on an orbit's prediction: an orbit's range, which the squared model follows
    // over a whole pass in one polynomial (see `fit`), where range polynomials need pieces,
    // and pieces through noisy block centres wiggle by their noise. Crowded blocks follow the
    // signal itself, and later rounds the residual, piece by piece.
    let model = Model {
        squared: !crowded && bm.iter().all(|&x| x >= ORBITAL_RANGE),
        ..Model::upto(3)
    };
    let g = fit_piecewise(&bt, &bm, None, model, 5)?;
    let (lo, hi) = bt
        .iter()
        .map(|&x| g.eval(x))
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    spread.sort_by(f64::total_cmp);
    (hi - lo > 0.5 * spread[spread.len() / 2]).then_some(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_sparse_track_before_a_long_pause_is_detrended_on_its_own() {
        // As in a 2007 MLRS Beacon-C pass: a record a second about closest approach (1 600 km,
        // 7 km/s: 30 m/s^2 of curvature) for 40 s, two minutes of nothing, then clutter 1.4 km
        // wide about a receding gate.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let (mut t, mut r) = (Vec::new(), Vec::new());
        for k in 0..40 {
            let x = k as f64;
            t.push(x);
            r.push((1.6e6f64.powi(2) + (7e3 * (x - 15.0)).powi(2)).sqrt());
        }
        for k in 0..120 {
            let x = 160.0 + 0.7 * k as f64;
            t.push(x);
            r.push(1.84e6 + 3.4e3 * (x - 160.0) + rng.gen_range(-700.0..700.0));
        }
        let spread = |y: &[f64]| {
            let (lo, hi) = bounds(&y[..40]);
            hi - lo
        };
        assert!(
            spread(&detrend(&t, &r)) > 100.0,
            "{}",
            spread(&detrend(&t, &r))
        );
        let apart = detrend_apart(&t, &r, detrend(&t, &r));
        assert!(spread(&apart) < 5.0, "{}", spread(&apart));
    }
}
