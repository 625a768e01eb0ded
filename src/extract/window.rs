//! One search window T: the pass quantised for the votes, and its votes under the null model's
//! threshold.

use rand::{Rng, SeedableRng};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::pass::Pass;
use crate::vote::spec::{
    partner_ranges, VoteBackend, VoteInput, VoteOutput, VoteParams, MAX_BINS, MAX_CURV,
};

/// The votes of one window length: the quantised input, the parameters and the per-anchor output.
pub(crate) struct Votes {
    pub(crate) params: VoteParams,
    pub(crate) q_r: f64,
    pub(crate) out: VoteOutput,
    /// Photon pairs the backend voted, null copies included.
    pub(crate) pairs: u64,
}

/// One window's quantised input, built once for both the pair budget and the vote.
pub(crate) struct Window {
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
    pub(crate) fn new(pass: &Pass, w: f64, cfg: &Config) -> Result<Window> {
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
    pub(crate) fn pairs(&self) -> u64 {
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
pub(crate) fn vote(
    pass: &Pass,
    win: Window,
    cfg: &Config,
    backend: &dyn VoteBackend,
) -> Result<(Votes, u32)> {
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
    let allowed = (cfg.core_alpha * copies.anchor.len() as f64).floor() as usize;
    // Fewer samples than 1/alpha cannot resolve the tail: demand more than the null ever gave.
    let tail = backend.largest(&params, &copies, allowed.max(1))?;
    let threshold = (tail.last().copied().unwrap_or(0) + 1).max(1);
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
