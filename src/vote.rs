//! The `VoteKernel`: one integer semantics for the pair votes, with a CPU backend here and a GPU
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

use bytemuck::{Pod, Zeroable};

/// Largest histogram per side: both sides must fit the 32 KiB of workgroup memory on the GPU.
pub const MAX_BINS: u32 = 2048;
/// Largest curvature offset; the kernel's loops are bounded by it.
pub const MAX_CURV: u32 = 8;

/// Kernel parameters, shared verbatim with the shader as a uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct VoteParams {
    /// Velocity bins per side (even, `<= MAX_BINS`).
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
    pub _pad: [u32; 2],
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

impl VoteParams {
    /// Velocity bin and curvature offset encoded in a rank.
    pub fn decode(&self, rank: u32) -> (u32, i32) {
        let k = rank % self.n_bins;
        let o = (rank / self.n_bins) as i32;
        let c = if o % 2 == 1 { -(o + 1) / 2 } else { o / 2 };
        (k, c)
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
/// `min_dt <= dt <= half`, by binary search on the sorted times.
pub fn partner_ranges(tq: &[i32], anchor: &[u32], half: u32, min_dt: u32) -> Vec<[u32; 4]> {
    let (half, min_dt) = (half as i64, min_dt.max(1) as i64);
    let lower = |v: i64| tq.partition_point(|&x| (x as i64) < v) as u32;
    let upper = |v: i64| tq.partition_point(|&x| (x as i64) <= v) as u32;
    anchor
        .iter()
        .map(|&a| {
            let t = tq[a as usize] as i64;
            [
                lower(t - half),
                upper(t - min_dt),
                lower(t + min_dt),
                upper(t + half),
            ]
        })
        .collect()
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

/// The two histograms (before, after) of one anchor, `2 * n_bins` counts.
pub fn anchor_histograms(p: &VoteParams, input: &VoteInput, a: usize, hist: &mut [u32]) {
    let nb = p.n_bins as usize;
    hist[..2 * nb].fill(0);
    let i = input.anchor[a] as usize;
    let (ti, yi) = (input.tq[i], input.yq[i]);
    let r = input.part[a];
    for (side, lo, hi) in [(0, r[0], r[1]), (1, r[2], r[3])] {
        for j in lo as usize..hi as usize {
            if let Some(k) = vote_bin(p, input.yq[j] - yi, input.tq[j] - ti) {
                hist[side * nb + k] += 1;
            }
        }
    }
}

/// Best (score, rank) from an anchor's histograms.
pub fn anchor_peak(p: &VoteParams, hist: &[u32]) -> (u32, u32) {
    let nb = p.n_bins as i32;
    let at = |side: usize, m: i32| -> u32 {
        if (0..nb).contains(&m) {
            hist[side * nb as usize + m as usize]
        } else {
            0
        }
    };
    let tri = |side: usize, m: i32| at(side, m - 1) + 2 * at(side, m) + at(side, m + 1);
    let mut best = (0u32, 0u32);
    let cmax = p.max_curv as i32;
    for c in -cmax..=cmax {
        let o = VoteParams::order(c);
        for k in 0..nb {
            let s = tri(0, k - c) + tri(1, k + c);
            let rank = o * p.n_bins + k as u32;
            if s > best.0 || (s == best.0 && rank < best.1) {
                best = (s, rank);
            }
        }
    }
    best
}

/// Which machine computes the votes.
pub trait VoteBackend: Sync {
    fn name(&self) -> String;
    fn vote(&self, params: &VoteParams, input: &VoteInput) -> crate::error::Result<VoteOutput>;
    /// Device-side time of all votes so far (s), where the backend can measure it.
    fn device_seconds(&self) -> Option<f64> {
        None
    }
}

/// The reference backend: anchors in parallel on the CPU's threads.
pub struct CpuVote;

impl VoteBackend for CpuVote {
    fn name(&self) -> String {
        "cpu".to_string()
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> crate::error::Result<VoteOutput> {
        use rayon::prelude::*;
        let nb = params.n_bins as usize;
        let pairs: Vec<(u32, u32)> = (0..input.anchor.len())
            .into_par_iter()
            .map_init(
                || vec![0u32; 2 * nb],
                |hist, a| {
                    anchor_histograms(params, input, a, hist);
                    anchor_peak(params, hist)
                },
            )
            .collect();
        let (score, rank) = pairs.into_iter().unzip();
        Ok(VoteOutput { score, rank })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(n: u32) -> VoteParams {
        VoteParams {
            n_bins: 64,
            bin_width: 4,
            half: 1024,
            min_dt: 256,
            max_curv: 3,
            n_anchors: n,
            _pad: [0; 2],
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
    fn a_straight_line_peaks_at_its_velocity_with_no_curvature() {
        // 21 pulses 100 quanta apart, y rising 8 quanta per pulse: D = 8 * 1024 / 100 = 81.92.
        let tq: Vec<i32> = (0..21).map(|k| k * 100).collect();
        let yq: Vec<i32> = (0..21).map(|k| 1000 + 8 * k).collect();
        let input = VoteInput::with_all_anchors(tq, yq, 1024, 256);
        let p = params(21);
        let out = CpuVote.vote(&p, &input).unwrap();
        let (k, c) = p.decode(out.rank[10]);
        // Slope 0.08 quanta per time quantum -> D = 81.92 -> floor 81 -> bin 20 + 32.
        assert_eq!((k, c), (52, 0));
        // Anchor 10 has 8 partners (3 to 10 steps) on each side, all in one bin, weighted 2.
        assert_eq!(out.score[10], 32);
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
