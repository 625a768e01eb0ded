//! The `VoteKernel`: one integer semantics for the pair votes, with a CPU backend in `cpu.rs` and a GPU
//! backend in `gpu.rs` that must give bit-identical results.
//!
//! Every photon is an *anchor*. Its partners are the photons of other pulses whose time offset
//! `dt` lies in `min_dt..=half` (time quanta) before or after it. Each partner votes for the
//! velocity of the chord to the anchor, expressed as the range change over half a window,
//! `D = floor(dy * half / dt)` (range quanta), binned `bin = floor(D / bin_width) + n_bins / 2`, in
//! one histogram for the partners before and one for those after. The anchor's score is the best
//! `S_before(k - c) + S_after(k + c)` over velocity bins `k` and curvature (acceleration) offsets
//! `|c| <= max_curv`, where `S(m) = h[m-1] + 2 h[m] + h[m+1]` (a triangle, so a one-bin peak wins
//! at its own bin): a straight track peaks at `c = 0`, a curved
//! one at the `c` of its acceleration. Ties go to the smallest rank `order(c) * n_bins + k` with
//! `order(0) = 0, order(-1) = 1, order(1) = 2, ...`, so any evaluation order gives the same answer.
//! An anchor whose score falls below the `floor` reports `(0, 0)`: a caller that needs scores
//! only from its threshold on says so, and the CPU then skips the peak search of the anchors
//! whose two sides' largest triangles together fall short of it (most of them).

use bytemuck::{Pod, Zeroable};

/// Largest histogram per side: both sides must fit the 32 KiB of workgroup memory on the GPU.
pub const MAX_BINS: u32 = 2048;

/// Largest curvature offset; the kernel's loops are bounded by it.
pub const MAX_CURV: u32 = 8;

/// Kernel parameters, shared verbatim with the shader as a uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct VoteParams {
    /// Velocity bins per side (even, `2..=MAX_BINS`).
    pub n_bins: u32,
    /// Width of one velocity bin in range quanta (`>= 1`).
    pub bin_width: u32,
    /// Half the window, in time quanta: `D` is the range change over this time.
    pub half: u32,
    /// Partners closer in time than this (quanta) do not vote: their velocity is too uncertain.
    pub min_dt: u32,
    /// Curvature offsets searched, in bins (`<= MAX_CURV`).
    pub max_curv: u32,
    /// Number of anchors in one dispatch; the GPU backend sets it per chunk, the CPU reads
    /// `VoteInput::anchor` instead.
    pub n_anchors: u32,
    /// The lowest score wanted: an anchor scoring below it reports `(0, 0)` (0: every score).
    pub floor: u32,
    pub _pad: u32,
}

/// Photons of one pass in time order, quantised on the CPU from f64 so the GPU sees small integers.
/// `part` holds, per anchor, the partner ranges `[before_lo, before_hi, after_lo, after_hi)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VoteInput {
    /// Time offset from the pass start, in time quanta.
    pub tq: Vec<i32>,
    /// Range offset from the pass minimum, in range quanta.
    pub yq: Vec<i32>,
    /// Index of each anchor's photon in `tq`/`yq`.
    pub anchor: Vec<u32>,
    /// Partner index ranges per anchor, 4 per anchor.
    pub part: Vec<[u32; 4]>,
}

/// Per-anchor result: the best score and its rank (see the module doc).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct VoteOutput {
    pub score: Vec<u32>,
    pub rank: Vec<u32>,
}

impl VoteOutput {
    /// The same votes as under a higher floor: each anchor below it reports `(0, 0)`.
    pub fn floored(mut self, floor: u32) -> VoteOutput {
        for (s, r) in self.score.iter_mut().zip(&mut self.rank) {
            if *s < floor {
                (*s, *r) = (0, 0);
            }
        }
        self
    }
}

impl VoteParams {
    /// Velocity bin and curvature offset encoded in a rank.
    pub fn decode(&self, rank: u32) -> (u32, i32) {
        let k = rank % self.n_bins;
        (k, VoteParams::offset(rank / self.n_bins))
    }

    /// The curvature offset of rank order `o`: the inverse of [`VoteParams::order`].
    pub fn offset(o: u32) -> i32 {
        let o = o as i32;
        if o % 2 == 1 {
            -(o + 1) / 2
        } else {
            o / 2
        }
    }

    /// An anchor's `(score, rank)` as the kernel reports it: `(0, 0)` below the floor.
    pub fn floored(&self, best: (u32, u32)) -> (u32, u32) {
        if best.0 < self.floor {
            (0, 0)
        } else {
            best
        }
    }

    /// Rank order of a curvature offset: 0, -1, 1, -2, 2, ...
    pub fn order(c: i32) -> u32 {
        if c < 0 {
            (-2 * c - 1) as u32
        } else {
            (2 * c) as u32
        }
    }
}

impl VoteInput {
    /// Partner ranges for every photon as an anchor: those `min_dt..=half` quanta away in time.
    /// `tq` must be sorted ascending.
    pub fn with_all_anchors(tq: Vec<i32>, yq: Vec<i32>, half: u32, min_dt: u32) -> VoteInput {
        let anchor: Vec<u32> = (0..tq.len() as u32).collect();
        let part = partner_ranges(&tq, &anchor, half, min_dt);
        VoteInput {
            tq,
            yq,
            anchor,
            part,
        }
    }
}

/// For each anchor, the index ranges of photons with `-half <= dt <= -min_dt` and
/// `min_dt <= dt <= half`. Each bound is the first photon at or past a time, searched forward
/// from where the previous anchor's was (from the start where an anchor goes back in time), so
/// anchors in time order, as `extract` gives them, cost a step or two each instead of four
/// binary searches over the whole pass.
pub fn partner_ranges(tq: &[i32], anchor: &[u32], half: u32, min_dt: u32) -> Vec<[u32; 4]> {
    let (half, min_dt) = (half as i64, min_dt.max(1) as i64);
    // Times are integers, so "past t + d" is "at or past t + d + 1".
    let offsets = [-half, 1 - min_dt, min_dt, half + 1];
    let (mut at, mut last) = ([0usize; 4], i64::MIN);
    anchor
        .iter()
        .map(|&a| {
            let t = tq[a as usize] as i64;
            for (p, d) in at.iter_mut().zip(offsets) {
                let from = if t < last { 0 } else { *p };
                *p = first_at_or_past(tq, from, t + d);
            }
            last = t;
            at.map(|p| p as u32)
        })
        .collect()
}

/// The first index from `from` on whose time is at least `v`, where every time before `from` is
/// below it: steps that double, then a binary search inside the last one, so the cost grows
/// with the log of the distance moved.
fn first_at_or_past(tq: &[i32], from: usize, v: i64) -> usize {
    let below = |x: &i32| (*x as i64) < v;
    let (mut lo, mut step) = (from, 1);
    while lo + step <= tq.len() && below(&tq[lo + step - 1]) {
        lo += step;
        step *= 2;
    }
    lo + tq[lo..(lo + step).min(tq.len())].partition_point(below)
}

/// Floor division for a positive divisor (WGSL's `/` truncates; the shader mirrors this).
#[inline]
pub fn floor_div(a: i32, b: i32) -> i32 {
    a.div_euclid(b)
}

/// The histogram bin a partner votes for, or `None` when its velocity is out of range.
#[inline]
pub fn vote_bin(p: &VoteParams, dy: i32, dt: i32) -> Option<usize> {
    // dt != 0 by construction; the sign folds into the numerator so the divisor is positive.
    let num = dy * p.half as i32 * dt.signum();
    let d = floor_div(num, dt.abs());
    let k = floor_div(d, p.bin_width as i32) + (p.n_bins / 2) as i32;
    (0..p.n_bins as i32).contains(&k).then_some(k as usize)
}

/// Which machine computes the votes.
pub trait VoteBackend: Sync {
    fn name(&self) -> String;
    fn vote(&self, params: &VoteParams, input: &VoteInput) -> crate::error::Result<VoteOutput>;
    /// The `k` largest of the anchors' scores under `params`, largest first (all of them where
    /// there are fewer anchors): the null model's tail, which is all it keeps of its votes.
    fn largest(
        &self,
        params: &VoteParams,
        input: &VoteInput,
        k: usize,
    ) -> crate::error::Result<Vec<u32>> {
        let mut score = self.vote(params, input)?.score;
        score.sort_unstable_by(|a, b| b.cmp(a));
        score.truncate(k);
        Ok(score)
    }
    /// Device-side time of all votes so far (s), where the backend can measure it.
    fn device_seconds(&self) -> Option<f64> {
        None
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn params(n: u32) -> VoteParams {
        VoteParams {
            n_bins: 64,
            bin_width: 4,
            half: 1024,
            min_dt: 256,
            max_curv: 3,
            n_anchors: n,
            floor: 0,
            _pad: 0,
        }
    }

    #[test]
    fn rank_round_trips() {
        let p = params(0);
        for c in -3..=3 {
            for k in [0, 5, 63] {
                let r = VoteParams::order(c) * p.n_bins + k;
                assert_eq!(p.decode(r), (k, c));
            }
        }
    }

    #[test]
    fn partner_ranges_bound_exactly_the_photons_in_the_window_in_any_anchor_order() {
        let (half, min_dt) = (40, 9);
        // Repeated times are photons of one pulse.
        let mut tq: Vec<i32> = (0..300).map(|i| (i * i * 7 + i) % 997 / 2).collect();
        tq.sort_unstable();
        let n = tq.len() as u32;
        let orders: [Vec<u32>; 4] = [
            (0..n).collect(),
            (0..n).step_by(7).collect(),
            (0..n).rev().collect(),
            (0..n).map(|i| (i * 131) % n).collect(),
        ];
        for anchor in &orders {
            let part = partner_ranges(&tq, anchor, half, min_dt);
            for (&a, r) in anchor.iter().zip(&part) {
                let t = tq[a as usize];
                let count = |f: &dyn Fn(i32) -> bool| tq.iter().filter(|&&x| f(x)).count() as u32;
                let want = [
                    count(&|x| x < t - half as i32),
                    count(&|x| x <= t - min_dt as i32),
                    count(&|x| x < t + min_dt as i32),
                    count(&|x| x <= t + half as i32),
                ];
                assert_eq!(*r, want, "anchor {a} at {t}");
            }
        }
    }

    #[test]
    fn negative_offsets_floor_towards_minus_infinity() {
        assert_eq!(floor_div(-1, 4), -1);
        assert_eq!(floor_div(-4, 4), -1);
        assert_eq!(floor_div(-5, 4), -2);
        assert_eq!(floor_div(3, 4), 0);
        let p = params(0);
        assert_eq!(vote_bin(&p, -1, 1024), Some(31));
        assert_eq!(vote_bin(&p, 1, -1024), Some(31));
        assert_eq!(vote_bin(&p, 0, -300), Some(32));
        assert_eq!(vote_bin(&p, 10_000, 300), None);
    }
}
