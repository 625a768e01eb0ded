//! The votes' semantics as a plain loop: one anchor's two histograms and its peak, exactly as
//! `spec` states them. The CPU fast path (`cpu`) and the GPU kernel (`gpu`) are held equal to it.

use crate::vote::spec::{vote_bin, VoteInput, VoteParams};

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
    p.floored(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vote::cpu::CpuVote;
    use crate::vote::spec::tests::params;
    use crate::vote::spec::VoteBackend;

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
}
