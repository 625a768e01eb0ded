//! The search's grid (blocks x slopes x offsets), each block's straight-line Hough scores, and
//! the max-plus dynamic programme that chains cells from block to block.

use rayon::prelude::*;

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::vote::cpu::{avx2, ROUND};

/// Blocks per pass, `L = D / 32`. Within a block a track is taken for straight: it stays
/// within one jitter of a line while `|a| < 8 J / L^2`. Fewer, longer blocks follow less
/// acceleration (the bound falls as `1 / L^2`); more blocks give noise chains more free steps,
/// enough to outscore a faint target.
pub(crate) const BLOCKS: usize = 32;

/// The largest turn, in slope bins a block: `a L / dv = 4` at `|a| = 8 J / L^2`, the largest
/// acceleration a block's line still follows.
pub(crate) const MAX_TURN: i64 = 4;

/// Grid cells one search may hold (each block's scores and, for the turn at hand, its totals:
/// 8 bytes a cell, 128 MiB at most).
pub(crate) const MAX_CELLS: usize = 1 << 24;

/// Chains walked back per turn for the rigid curves, from end cells more than `SPREAD` cells
/// apart in slope or offset: enough for a faint target's parabola to be among them where no
/// chain's seed is found, while the walks and fits cost less than the dynamic programming.
pub(crate) const ENDS: usize = 500;

pub(crate) const SPREAD: i64 = 2;

/// The grid: blocks, slopes and offsets.
pub(crate) struct Grid {
    pub(crate) t0: f64,
    pub(crate) y_lo: f64,
    /// The gate's width (m), at least `2 J`.
    pub(crate) extent: f64,
    pub(crate) block: f64,
    pub(crate) dy: f64,
    pub(crate) dv: f64,
    /// Slope index `s` means `v = (s - half_s) dv`.
    pub(crate) half_s: i64,
    pub(crate) n_s: usize,
    pub(crate) n_m: usize,
}

impl Grid {
    pub(crate) fn new(pass: &Pass, cfg: &Config) -> Grid {
        let duration = pass.duration().max(pass.period);
        let extent = (pass.y_hi - pass.y_lo).max(2.0 * cfg.jitter);
        let block = duration / BLOCKS as f64;
        let dy = 2.0 * cfg.jitter;
        let dv = dy / block;
        // A track that stays in the gate for half the pass moves at most two extents a pass.
        let half_s = (2.0 * extent / duration / dv).ceil() as i64;
        Grid {
            t0: pass.t[0],
            y_lo: pass.y_lo,
            extent,
            block,
            dy,
            dv,
            half_s,
            n_s: 2 * half_s as usize + 1,
            n_m: (extent / dy).ceil() as usize + 1,
        }
    }

    pub(crate) fn block_of(&self, t: f64) -> usize {
        (((t - self.t0) / self.block) as usize).min(BLOCKS - 1)
    }

    pub(crate) fn centre(&self, k: usize) -> f64 {
        self.t0 + (k as f64 + 0.5) * self.block
    }

    /// A photon's offset at its block's centre as a function of the slope index `s`:
    /// `a - s b`, in offset bins.
    pub(crate) fn line(&self, t: f64, y: f64) -> (f64, f64) {
        let dt = t - self.centre(self.block_of(t));
        let b = self.dv * dt / self.dy;
        ((y - self.y_lo) / self.dy + self.half_s as f64 * b, b)
    }

    /// The offset bin on slope `s` of a photon's line, if inside the grid.
    pub(crate) fn bin(&self, l: (f64, f64), s: usize) -> Option<usize> {
        Some(self.bin_or_past(l, s) as usize).filter(|&m| m < self.n_m)
    }

    /// The same bin, or `n_m` (a spare one past the grid) where outside, in float operations
    /// alone, so that a block's photons take their bins in one vectorised pass before they
    /// vote (`floor` is a library call on baseline x86-64, and a saturating cast is scalar).
    #[inline(always)]
    pub(crate) fn bin_or_past(&self, (a, b): (f64, f64), s: usize) -> u32 {
        let x = a - s as f64 * b;
        // The floor: the nearest integer, one less where that lies above.
        let near = (x + ROUND) - ROUND;
        let m = near - if near > x { 1.0 } else { 0.0 };
        let n_m = self.n_m as f64;
        let m = if m >= 0.0 && m < n_m { m } else { n_m };
        (m + ROUND).to_bits() as u32
    }
}

/// Per block, the triangle-summed votes of the photons' lines (ranges `y`, the pass's or a
/// scrambled copy), slope-major, the photons `taken` left out.
pub(crate) fn block_scores(g: &Grid, pass: &Pass, y: &[f64], taken: &[bool]) -> Vec<Vec<u32>> {
    let start = block_starts(g, pass);
    (0..BLOCKS)
        .into_par_iter()
        .map(|k| {
            let lines: Vec<(f64, f64)> = (start[k]..start[k + 1])
                .filter(|&i| !taken[i])
                .map(|i| g.line(pass.t[i], y[i]))
                .collect();
            // Slope by slope, so that one row of the histogram stays in cache, and each row
            // summed while it does.
            let mut row = vec![0u32; g.n_m + 1];
            let mut bins = vec![0u32; lines.len()];
            let mut tri = vec![0u32; g.n_s * g.n_m];
            for (s, out) in tri.chunks_exact_mut(g.n_m).enumerate() {
                row.fill(0);
                for (m, &l) in bins.iter_mut().zip(&lines) {
                    *m = g.bin_or_past(l, s);
                }
                for &m in &bins {
                    row[m as usize] += 1;
                }
                let row = &row[..g.n_m];
                for (o, &x) in out.iter_mut().zip(row) {
                    *o = 2 * x;
                }
                for (o, &x) in out[1..].iter_mut().zip(row) {
                    *o += x;
                }
                for (o, &x) in out.iter_mut().zip(&row[1..]) {
                    *o += x;
                }
            }
            tri
        })
        .collect()
}

/// Where each block's photons begin, and the last block's end: photons are in time order, so
/// each block is a contiguous run.
pub(crate) fn block_starts(g: &Grid, pass: &Pass) -> Vec<usize> {
    (0..=BLOCKS)
        .map(|k| pass.t.partition_point(|&t| k > g.block_of(t)))
        .collect()
}

/// The predecessors of slope `s` when the slope turns by `turn` bins a block, give or take
/// one: `(p, shift)` with the offset moving by the two slopes' mean times L, in offset bins
/// (one or two shifts when that mean is a half).
pub(crate) fn sources(g: &Grid, turn: i64, s: usize) -> impl Iterator<Item = (usize, i64)> + '_ {
    let lo = (s as i64 - turn - 1).max(0);
    let hi = (s as i64 - turn + 1).min(g.n_s as i64 - 1);
    (lo..=hi).flat_map(move |p| {
        let twice = (s as i64 - g.half_s) + (p - g.half_s);
        let (down, up) = (twice.div_euclid(2), (twice + 1).div_euclid(2));
        [(p as usize, down), (p as usize, up)]
            .into_iter()
            .take(if down == up { 1 } else { 2 })
    })
}

/// Every block's totals, into `out` (one row of cells a block, reused from turn to turn so
/// that its pages are touched once): for each cell, the largest summed score of a chain of
/// cells `(s, m)`, one per block up to it, whose slope turns by `turn` bins a block, give or
/// take one (dynamic programming over the blocks, whole rows at a time).
pub(crate) fn totals(g: &Grid, score: &[Vec<u32>], turn: i64, out: &mut Vec<Vec<u32>>) {
    let n_m = g.n_m;
    #[cfg(target_arch = "x86_64")]
    let avx2 = avx2();
    out.resize_with(BLOCKS, Vec::new);
    out[0].clone_from(&score[0]);
    for k in 1..BLOCKS {
        let (done, rest) = out.split_at_mut(k);
        let (total, next) = (&done[k - 1], &mut rest[0]);
        next.resize(total.len(), 0);
        next.par_chunks_mut(n_m).enumerate().for_each(|(s, best)| {
            let own = &score[k][s * n_m..(s + 1) * n_m];
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: `avx2` is set only where the processor reports AVX2.
                return unsafe { row_totals_avx2(g, turn, s, total, own, best) };
            }
            row_totals(g, turn, s, total, own, best)
        });
    }
}

/// The same code compiled for AVX2: the maxima eight lanes wide, with the unsigned maximum
/// that baseline x86-64 (SSE2) lacks and emulates in five instructions.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) fn row_totals_avx2(
    g: &Grid,
    turn: i64,
    s: usize,
    total: &[u32],
    own: &[u32],
    best: &mut [u32],
) {
    row_totals(g, turn, s, total, own, best)
}

/// One slope row `s` of a block's totals, `best`, from the previous block's `total` and the
/// row's own scores.
#[inline(always)]
pub(crate) fn row_totals(
    g: &Grid,
    turn: i64,
    s: usize,
    total: &[u32],
    own: &[u32],
    best: &mut [u32],
) {
    let n_m = g.n_m;
    let mut first = true;
    for (p, shift) in sources(g, turn, s) {
        // The valid `m` of a shift: `m - shift` lies in the grid too.
        let from = shift.clamp(0, n_m as i64) as usize;
        let to = (n_m as i64 + shift).clamp(0, n_m as i64) as usize;
        let row = &total[p * n_m + (from as i64 - shift) as usize..][..to - from];
        if first {
            // The first source is copied, not compared against a cleared row: clearing every
            // row of every block and turn would cost a tenth of the search.
            best[..from].fill(0);
            best[from..to].copy_from_slice(row);
            best[to..].fill(0);
            first = false;
            continue;
        }
        for (b, &x) in best[from..to].iter_mut().zip(row) {
            *b = (*b).max(x);
        }
    }
    if first {
        best.fill(0);
    }
    for (b, &o) in best.iter_mut().zip(own) {
        *b += o;
    }
}

/// The chain that ends at `cell` of the last block, walked back: at each block the first
/// source (in `sources` order) whose total plus this cell's own score gives this cell's
/// total. `None` for the blocks before a chain that entered the grid later.
pub(crate) fn walk(
    g: &Grid,
    score: &[Vec<u32>],
    totals: &[Vec<u32>],
    turn: i64,
    mut cell: usize,
) -> Vec<Option<(usize, usize)>> {
    let n_m = g.n_m;
    let mut chain = vec![None; BLOCKS];
    let mut here = totals[BLOCKS - 1][cell];
    for k in (0..BLOCKS).rev() {
        let (s, m) = (cell / n_m, cell % n_m);
        chain[k] = Some((s, m));
        if k == 0 {
            break;
        }
        let want = here - score[k][cell];
        let prev = &totals[k - 1];
        let Some(c) = sources(g, turn, s).find_map(|(p, shift)| {
            let q = m as i64 - shift;
            (q >= 0 && q < n_m as i64 && prev[p * n_m + q as usize] == want)
                .then_some(p * n_m + q as usize)
        }) else {
            break;
        };
        (cell, here) = (c, want);
    }
    chain
}

/// The `ENDS` best cells of the last block's totals `last`, each more than `SPREAD` cells in
/// slope or offset from a better one, among its `16 ENDS` best (`best_cells`): a cell within
/// `SPREAD` of an end taken, in both, is blocked.
pub(crate) fn chain_ends(g: &Grid, last: &[u32]) -> Vec<usize> {
    let mut blocked = vec![false; last.len()];
    let mut ends = Vec::new();
    for c in best_cells(last, ENDS * 16) {
        if ends.len() == ENDS {
            break;
        }
        if blocked[c] {
            continue;
        }
        ends.push(c);
        let (s, m) = ((c / g.n_m) as i64, (c % g.n_m) as i64);
        for bs in (s - SPREAD).max(0)..=(s + SPREAD).min(g.n_s as i64 - 1) {
            for bm in (m - SPREAD).max(0)..=(m + SPREAD).min(g.n_m as i64 - 1) {
                blocked[bs as usize * g.n_m + bm as usize] = true;
            }
        }
    }
    ends
}

/// The `k` cells of `row` with the largest values, best first, ties to the lower cell: the
/// `k`-th largest value selected among the values themselves, then the cells above it and the
/// first of those at it (an order of the cells selected through their values cost as much as
/// the walks).
pub(crate) fn best_cells(row: &[u32], k: usize) -> Vec<usize> {
    let k = k.min(row.len());
    if k == 0 {
        return Vec::new();
    }
    let mut values = row.to_vec();
    let (_, &mut kth, _) = values.select_nth_unstable_by(k - 1, |a, b| b.cmp(a));
    let mut at = k - row.iter().filter(|&&x| x > kth).count();
    let mut cells = Vec::with_capacity(k);
    for (c, &x) in row.iter().enumerate() {
        if x > kth || (x == kth && at > 0) {
            at -= usize::from(x == kth);
            cells.push(c);
        }
    }
    cells.sort_unstable_by(|&a, &b| row[b].cmp(&row[a]).then(a.cmp(&b)));
    cells
}
