//! Track-before-detect: evidence summed along a whole track, for a target too faint for any
//! window's votes (at -30 dB an anchor's few signal partners do not lift its score above the
//! null's), or for the rest of a sparse track that the windows' growth followed for part of the
//! pass and then bent onto noise. `extract` adopts its seed when the window search found
//! nothing and otherwise lets it contest the track it overlaps (unless a found track is
//! `dense`); after a chain that brought a target of its own it searches again, the found
//! targets' photons `taken` out, for the next.
//!
//! The pass is cut into `BLOCKS` blocks of length `L`. In each block every photon votes, for
//! every slope `v_s = (s - half_s) dv`, the bin `m = floor((y - y_lo - v_s (t - tau)) / dy)` of
//! the line's offset at the block's centre `tau`: a straight-line Hough per block, `dy = 2 J`,
//! `dv = dy / L`, scored as the vote kernel scores, by triangle sums over three offset bins. A
//! track is a chain of cells, one per block, linked as a parabola links them: the offset moves
//! by the mean of the two slopes times `L`, and the slope turns by a fixed `turn` bins a block
//! (the parabola's constant acceleration), give or take one (a cubic's changing one), for each
//! `|turn| <= MAX_TURN`. Dynamic programming finds the chain with the largest summed score. A
//! curve refitted through its photons, reweighted by the signal-noise mixture, gives the seed:
//! the photons within two jitters of it. The growth then fits the seed and tests it for
//! significance as any other seed (section 8 of `docs/algorithm.md`), or, contesting, keeps it
//! only where it explains more photons: the chain's own score decides nothing.
//!
//! A chain may step a slope bin aside in every block, and noise chains use that freedom: the
//! best of them gains about a block's spread per block, and a target of some 140 photons at
//! -30 dB can score no higher. So the chains ending at each turn's best cells are also
//! replaced by the parabola through their cells and rescored rigidly (the cells it passes).
//! Where the chain's seed is refused, the best of these curves are carried onto the photons
//! themselves (`refine`: a cell's score sees a photon only to its offset bin, and a parabola
//! through cell centres can lie a jitter off the track) and counted in a band of one jitter;
//! the best is the search's second seed, if it beats the same search on the pass with its
//! pulses scrambled (`rigid_seed`). Where the windows found tracks, the best few refined
//! curves contest them (`contenders`), as the chain's seed does.
//!
//! Integer counts, integer sums and a fixed tie order (the lowest turn, then the lowest cell)
//! make the result independent of the thread count.

use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::error::Result;
use crate::extract::Config;
use crate::fit::{fit_bic, fit_poly, Fit, Piecewise};
use crate::pass::Pass;
use crate::photons::Photons;
use crate::stats::mixture;
use crate::vote::ROUND;

/// Blocks per pass, `L = D / 32`. Within a block a track is taken for straight: it stays
/// within one jitter of a line while `|a| < 8 J / L^2`. Measured on the acceptance generator's
/// -20 and -30 dB scenes: 16 blocks cannot follow the -20 dB target's acceleration (0.03 m/s^2
/// over 1.9 s blocks; two seeds of twenty found nothing), 64 leave noise enough chains to lose
/// the -30 dB target.
const BLOCKS: usize = 32;

/// The largest turn, in slope bins a block: `a L / dv = 4` at `|a| = 8 J / L^2`, the largest
/// acceleration a block's line still follows.
const MAX_TURN: i64 = 4;

/// Whether a track of `n` photons is one that every block surely holds some of: with
/// `n / BLOCKS` a block on average, the chance that any block holds none is
/// `BLOCKS e^(-n / BLOCKS)`, below 1 % here. Such a track had evidence all along; the chain,
/// which follows the strongest target, would follow it.
pub(crate) fn dense(n: usize) -> bool {
    let blocks = BLOCKS as f64;
    n as f64 >= blocks * (100.0 * blocks).ln()
}

/// Chains smoothed into seeds: those of the two turns with the largest totals. Measured on the
/// acceptance generator's -30 dB seeds 1-12: one chain, mean F1/oracle 0.942 (two seeds at
/// 0.74 and 0.81, their chains following a turn beside the target's and leaving it for the
/// pass.s last seconds); two, 0.974 (one below 0.95, at 0.94).
const TRIES: usize = 2;

/// Chains walked back per turn for the rigid curves, from end cells more than `SPREAD` cells
/// apart in slope or offset. On the acceptance generator's -30 dB seeds 14, 20 and 35, where
/// no chain's seed is found, 500 a turn put the target's parabola first (other counts were not
/// tried); the walks and fits cost less than the dynamic programming.
const ENDS: usize = 500;
const SPREAD: i64 = 2;

/// The null's best rigid scores that set its tail.
const NULL_TAIL: usize = 50;

/// Nulls whose bests judge a rigid curve the first null's tail cannot (`rigid_seed`).
const NULLS: usize = 16;

/// Rigid curves refined on the photons, the pass's and the null's alike.
const REFINED: usize = 2 * NULL_TAIL;

/// A refinement's reweighted rounds, by their kernel widths in jitters: wide first, so that a
/// curve the grid put a few jitters off the track over part of the pass is drawn onto it
/// there, then narrowing onto the counting band. The photons each round sees lie within
/// `REACH` kernel widths of the curve as the last round left it; `BAND` is the counting band,
/// in jitters.
const REFINE_WIDTHS: [f64; 9] = [8.0, 6.0, 4.0, 3.0, 2.0, 1.5, 1.0, 1.0, 1.0];
const REACH: f64 = 4.0;
const BAND: f64 = 1.0;

/// Reweighted fits of the chain's curve.
const SMOOTH_ROUNDS: usize = 8;

/// Grid cells one search may hold (each block's scores and, for the turn at hand, its totals:
/// 8 bytes a cell, 128 MiB at most).
pub(crate) const MAX_CELLS: usize = 1 << 24;

/// What one search gives.
pub(crate) enum Search {
    /// The photons (time-order indices) of the strongest chain's curve (empty if none), and
    /// the best rigid curves, for `rigid_seed` where the chain's seed is refused and for
    /// `contenders` where the windows found tracks.
    Seed(Vec<usize>, Option<Rigid>),
    /// The grid would hold this many cells, more than `MAX_CELLS` (a wide gate over a long
    /// pass), or its votes would cost more than `max_pairs`.
    TooLarge { cells: usize, votes: f64 },
}

/// The best distinct parabolas held rigid through the blocks (ranges as the votes see them,
/// `Pass::y`), best first, to be refined on the photons (`rigid_seed`, `contenders`).
pub(crate) struct Rigid {
    curves: Vec<Parabola>,
}

/// The grid: blocks, slopes and offsets.
struct Grid {
    t0: f64,
    y_lo: f64,
    /// The gate's width (m), at least `2 J`.
    extent: f64,
    block: f64,
    dy: f64,
    dv: f64,
    /// Slope index `s` means `v = (s - half_s) dv`.
    half_s: i64,
    n_s: usize,
    n_m: usize,
}

impl Grid {
    fn new(pass: &Pass, cfg: &Config) -> Grid {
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

    fn block_of(&self, t: f64) -> usize {
        (((t - self.t0) / self.block) as usize).min(BLOCKS - 1)
    }

    fn centre(&self, k: usize) -> f64 {
        self.t0 + (k as f64 + 0.5) * self.block
    }

    /// A photon's offset at its block's centre as a function of the slope index `s`:
    /// `a - s b`, in offset bins.
    fn line(&self, t: f64, y: f64) -> (f64, f64) {
        let dt = t - self.centre(self.block_of(t));
        let b = self.dv * dt / self.dy;
        ((y - self.y_lo) / self.dy + self.half_s as f64 * b, b)
    }

    /// The offset bin on slope `s` of a photon's line, if inside the grid.
    fn bin(&self, l: (f64, f64), s: usize) -> Option<usize> {
        Some(self.bin_or_past(l, s) as usize).filter(|&m| m < self.n_m)
    }

    /// The same bin, or `n_m` (a spare one past the grid) where outside, in float operations
    /// alone, so that a block's photons take their bins in one vectorised pass before they
    /// vote (`floor` is a library call on baseline x86-64, and a saturating cast is scalar).
    #[inline(always)]
    fn bin_or_past(&self, (a, b): (f64, f64), s: usize) -> u32 {
        let x = a - s as f64 * b;
        // The floor: the nearest integer, one less where that lies above.
        let near = (x + ROUND) - ROUND;
        let m = near - if near > x { 1.0 } else { 0.0 };
        let n_m = self.n_m as f64;
        let m = if m >= 0.0 && m < n_m { m } else { n_m };
        (m + ROUND).to_bits() as u32
    }
}

/// The search on a pass of photons by itself, as `extract` first runs it after its windows:
/// the strongest chain's seed, as input indices (empty where the chain found no curve), or
/// `None` where the grid would be too large. For a look at where a faint track would lie, and
/// for the search's bench.
pub fn seed_of(photons: &Photons, cfg: &Config) -> Result<Option<Vec<usize>>> {
    let pass = Pass::new(photons)?;
    Ok(match search(&pass, cfg, &vec![false; pass.len()]) {
        Search::Seed(seed, _) => Some(seed.iter().map(|&i| pass.idx[i] as usize).collect()),
        Search::TooLarge { .. } => None,
    })
}

/// The strongest chain through the pass's photons, leaving out those `taken` (the photons of
/// targets already found), as a seed, and the best rigid curve.
pub(crate) fn search(pass: &Pass, cfg: &Config, taken: &[bool]) -> Search {
    let g = Grid::new(pass, cfg);
    let cells = BLOCKS.saturating_mul(g.n_s).saturating_mul(g.n_m);
    // Each photon votes once per slope.
    let votes = pass.len() as f64 * g.n_s as f64;
    if cells > MAX_CELLS || votes > cfg.max_pairs {
        return Search::TooLarge { cells, votes };
    }
    let score = block_scores(&g, pass, &pass.y, taken);
    // A parabola's slope turns by the same amount every block, a cubic's by a slowly changing
    // one: a chain keeps one turn, give or take a bin a block, which leaves noise far fewer
    // chains to line up than any turn up to the largest would.
    let mut totals_of = Vec::new();
    let mut turns: Vec<Turn> = (-MAX_TURN..=MAX_TURN)
        .map(|turn| {
            totals(&g, &score, turn, &mut totals_of);
            let totals = &totals_of;
            let last = &totals[BLOCKS - 1];
            let cell = (0..last.len())
                .max_by(|&a, &b| last[a].cmp(&last[b]).then(b.cmp(&a)))
                .unwrap_or(0);
            Turn {
                turn,
                best: last[cell],
                chain: walk(&g, &score, totals, turn, cell),
                rigid: rigid_curves(&g, &score, totals, turn),
            }
        })
        .collect();
    let curves = best_distinct(turns.iter().flat_map(|t| t.rigid.iter().copied()).collect());
    let rigid = (!curves.is_empty()).then(|| Rigid {
        curves: curves.into_iter().map(|(_, p)| p).collect(),
    });
    turns.sort_by(|a, b| b.best.cmp(&a.best).then(a.turn.cmp(&b.turn)));
    // At -30 dB the target's turn and a neighbour's can score within a percent, and the one
    // that scores more may follow the target over part of the pass only: the curve through
    // each of the best `TRIES` chains is smoothed, and the one holding more photons wins.
    let seeds = turns.iter().take(TRIES).map(|t| {
        let on_chain: Vec<usize> = (0..pass.len())
            .filter(|&i| {
                !taken[i]
                    && t.chain[g.block_of(pass.t[i])]
                        .is_some_and(|(s, m)| g.bin(g.line(pass.t[i], pass.y[i]), s) == Some(m))
            })
            .collect();
        smooth(pass, cfg, on_chain, taken)
    });
    Search::Seed(
        seeds
            .reduce(|a, b| if b.len() > a.len() { b } else { a })
            .unwrap_or_default(),
        rigid,
    )
}

/// One turn's strongest chain and rigid curves.
struct Turn {
    turn: i64,
    best: u32,
    chain: Vec<Option<(usize, usize)>>,
    rigid: Vec<(u32, Parabola)>,
}

/// Per block, the triangle-summed votes of the photons' lines (ranges `y`, the pass's or a
/// scrambled copy), slope-major, the photons `taken` left out.
fn block_scores(g: &Grid, pass: &Pass, y: &[f64], taken: &[bool]) -> Vec<Vec<u32>> {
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
fn block_starts(g: &Grid, pass: &Pass) -> Vec<usize> {
    (0..=BLOCKS)
        .map(|k| pass.t.partition_point(|&t| k > g.block_of(t)))
        .collect()
}

/// Each block's photons in range order (ranges `y`, the photons `taken` left out), so that a
/// curve finds the photons near it without a look at the others.
struct InRange<'a> {
    y: &'a [f64],
    blocks: Vec<Vec<usize>>,
}

impl<'a> InRange<'a> {
    fn new(g: &Grid, pass: &Pass, y: &'a [f64], taken: &[bool]) -> InRange<'a> {
        let start = block_starts(g, pass);
        let blocks = (0..BLOCKS)
            .map(|k| {
                let mut b: Vec<usize> = (start[k]..start[k + 1]).filter(|&i| !taken[i]).collect();
                b.sort_by(|&i, &j| y[i].total_cmp(&y[j]).then(i.cmp(&j)));
                b
            })
            .collect();
        InRange { y, blocks }
    }

    /// The photons within `reach` of the parabola `p`, block by block in range order.
    fn near(&self, g: &Grid, p: &Parabola, reach: f64) -> Vec<usize> {
        let mut out = Vec::new();
        for (k, b) in self.blocks.iter().enumerate() {
            // A parabola's extremes over a block lie at its ends or its vertex (none where it
            // is a line: the division gives an infinity or NaN).
            let (x0, x1) = (k as f64, k as f64 + 1.0);
            let vertex = Parabola::MID - p.b / (2.0 * p.c);
            let inside = (vertex > x0 && vertex < x1).then_some(vertex);
            let (lo, hi) = [x0, x1]
                .into_iter()
                .chain(inside)
                .map(|x| g.y_lo + p.at(x) * g.dy)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                    (lo.min(y), hi.max(y))
                });
            let (lo, hi) = (lo - reach, hi + reach);
            let from = b.partition_point(|&i| self.y[i] < lo);
            let to = b.partition_point(|&i| self.y[i] <= hi);
            out.extend_from_slice(&b[from..to]);
        }
        out
    }
}

/// What the rigid search reaches on the pass with every pulse's photons shifted by a random
/// offset, wrapping inside the gate (tracks destroyed, rates kept, as the votes' null model):
/// the judge, at `cfg.false_alarm`, of the rigid curve's seed and of the chain's find
/// (`stands_above`). The nulls are drawn as a judgement needs them and kept for the next.
///
/// One null's best refined scores first, read as an exponential tail, `P(max > x) = k
/// e^(-(x - x_k) / beta)` with `x_k` its `k`-th best and `beta` the mean excess over it: a
/// count above the `x` where that is `cfg.false_alarm` passes. That tail is conservative (the
/// grid picks the curves to refine, so the `k`-th best refined lies below the `k`-th best
/// curve, and `beta` comes out two to three times the spread of the best itself), so a count
/// between the null's best and that `x` must beat `NULLS` nulls' bests, each one, and the
/// value a Gumbel distribution fitted to them by its moments exceeds with probability
/// `cfg.false_alarm / 2` (halved for the fit's own spread: on the 40 null bests of a -30 dB
/// scene, the quantiles of fits to 16 of them give 1.8 times the stated rate, on average,
/// under the fit to all 40).
pub(crate) struct Nulls<'a> {
    g: Grid,
    pass: &'a Pass,
    cfg: &'a Config,
    taken: &'a [bool],
    /// The first null's refined scores, best first, and the threshold of their tail.
    first: Option<(Vec<u32>, f64)>,
    /// The bests of the nulls drawn, the first's included.
    bests: Vec<f64>,
    /// The totals' rows, reused from null to null so that their pages are touched once (a
    /// fresh table a null was a quarter of its dynamic programming).
    totals: Vec<Vec<u32>>,
}

impl<'a> Nulls<'a> {
    pub(crate) fn new(pass: &'a Pass, cfg: &'a Config, taken: &'a [bool]) -> Self {
        Nulls {
            g: Grid::new(pass, cfg),
            pass,
            cfg,
            taken,
            first: None,
            bests: Vec::new(),
            totals: Vec::new(),
        }
    }

    /// The first null's refined scores, best first, and the threshold of their tail.
    fn first(&mut self) -> &(Vec<u32>, f64) {
        let (g, pass, cfg, taken) = (&self.g, self.pass, self.cfg, self.taken);
        let totals = &mut self.totals;
        self.first.get_or_insert_with(|| {
            let null = null_scores(g, pass, cfg, taken, 0, totals);
            let k = NULL_TAIL.min(null.len());
            let tail = if k < 2 {
                f64::INFINITY
            } else {
                let x_k = null[k - 1] as f64;
                let excess =
                    null[..k - 1].iter().map(|&c| c as f64 - x_k).sum::<f64>() / (k - 1) as f64;
                x_k + excess.max(1.0) * (k as f64 / cfg.false_alarm).ln()
            };
            (null, tail)
        })
    }

    /// Does a count of photons within `BAND` jitters of a curve beat the nulls?
    fn beaten_by(&mut self, x: f64) -> bool {
        let (null, tail) = self.first();
        let (first, tail) = (null.first().map_or(f64::INFINITY, |&b| f64::from(b)), *tail);
        if x <= first {
            return false;
        }
        if x > tail {
            return true;
        }
        let (g, pass, cfg, taken) = (&self.g, self.pass, self.cfg, self.taken);
        if self.bests.is_empty() {
            self.bests.push(first);
        }
        // Each null the count beats brings the next: on noise it beats one in two, so the
        // others are seldom drawn.
        if self.bests.iter().any(|&b| x <= b) {
            return false;
        }
        while self.bests.len() < NULLS {
            let rep = self.bests.len() as u64;
            let b = null_scores(g, pass, cfg, taken, rep, &mut self.totals)
                .first()
                .map_or(0.0, |&b| f64::from(b));
            self.bests.push(b);
            if x <= b {
                return false;
            }
        }
        x > gumbel_quantile(&self.bests, 0.5 * cfg.false_alarm)
    }

    /// Does a found track, counted as a rigid curve is (the photons not taken within `BAND`
    /// jitters of its fit), beat the nulls as the rigid curve's seed must (`beaten_by`)? The
    /// chain's find has passed the significance test, whose trials count the distinct
    /// polynomials a band can follow, not the freedom of a chain that may step aside in every
    /// block, nor that of the growth fitted to it: a find no better than noise's best
    /// parabolas owes its count to that freedom. Beating the first null's best alone is
    /// chance's even odds: on a noise-only pass of 150 s at 10 Hz a growth that passed the
    /// significance test (7.1 nats, 7.0 needed) counted 23 against that best's 21, and 23
    /// against the sixth's.
    pub(crate) fn stands_above(&mut self, fit: &Piecewise) -> bool {
        let n = self.count(fit);
        self.beaten_by(n as f64)
    }

    /// The photons not taken within `BAND` jitters of `fit`, over its span.
    fn count(&self, fit: &Piecewise) -> usize {
        let h = BAND * self.cfg.jitter;
        self.pass
            .within(fit.span())
            .filter(|&i| !self.taken[i] && (self.pass.r[i] - fit.eval(self.pass.t[i])).abs() <= h)
            .count()
    }
}

/// The rigid curve's seed, where its refined score (`refine`) beats the nulls. Empty where it
/// does not; then the growth and its significance test judge the seed as any other.
pub(crate) fn rigid_seed(
    pass: &Pass,
    cfg: &Config,
    rigid: &Rigid,
    nulls: &mut Nulls,
) -> Vec<usize> {
    let taken = nulls.taken;
    let refined = refined(&nulls.g, pass, (&pass.y, taken), cfg.jitter, &rigid.curves);
    let Some((best, curve)) = refined.first() else {
        return Vec::new();
    };
    if !nulls.beaten_by(f64::from(*best)) {
        return Vec::new();
    }
    along(pass, cfg, taken, curve)
}

/// The refined scores, best first, of the rigid search on the pass with every pulse's photons
/// shifted by a random offset (the `rep`-th draw), wrapping inside the gate. `totals_of` holds
/// the dynamic programming's rows.
fn null_scores(
    g: &Grid,
    pass: &Pass,
    cfg: &Config,
    taken: &[bool],
    rep: u64,
    totals_of: &mut Vec<Vec<u32>>,
) -> Vec<u32> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x7670_6263 + rep);
    let n_pulses = pass.pulse.last().map_or(0, |&p| p as usize + 1);
    let shift: Vec<f64> = (0..n_pulses).map(|_| rng.gen::<f64>() * g.extent).collect();
    let y: Vec<f64> = (0..pass.len())
        .map(|i| {
            pass.y_lo + (pass.y[i] - pass.y_lo + shift[pass.pulse[i] as usize]).rem_euclid(g.extent)
        })
        .collect();
    let score = block_scores(g, pass, &y, taken);
    let curves: Vec<(u32, Parabola)> = (-MAX_TURN..=MAX_TURN)
        .flat_map(|turn| {
            totals(g, &score, turn, totals_of);
            rigid_curves(g, &score, totals_of, turn)
        })
        .collect();
    let null_curves: Vec<Parabola> = best_distinct(curves).into_iter().map(|c| c.1).collect();
    refined(g, pass, (&y, taken), cfg.jitter, &null_curves)
        .into_iter()
        .map(|c| c.0)
        .collect()
}

/// The value a Gumbel distribution, fitted to `x` by its mean and variance, exceeds with
/// probability `alpha`.
fn gumbel_quantile(x: &[f64], alpha: f64) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let beta = var.sqrt() * 6f64.sqrt() / std::f64::consts::PI;
    let mode = mean - 0.577_215_664_9 * beta;
    mode - beta * (-(-alpha).ln_1p()).ln()
}

/// The seeds of the `k` best rigid curves, refined on the pass's photons, for the found tracks
/// to be contested by (a track grown from a local seed can bend onto noise for part of the
/// pass, where a curve held rigid over the whole pass follows its target). No null: a
/// contender only replaces a track that it explains more photons than.
pub(crate) fn contenders(pass: &Pass, cfg: &Config, rigid: &Rigid, k: usize) -> Vec<Vec<usize>> {
    let g = Grid::new(pass, cfg);
    let none = vec![false; pass.len()];
    refined(&g, pass, (&pass.y, &none), cfg.jitter, &rigid.curves)
        .iter()
        .take(k)
        .map(|(_, curve)| along(pass, cfg, &none, curve))
        .collect()
}

/// The photons within two jitters of a refined curve, smoothed into a seed.
fn along(pass: &Pass, cfg: &Config, taken: &[bool], curve: &Fit) -> Vec<usize> {
    let on: Vec<usize> = (0..pass.len())
        .filter(|&i| {
            !taken[i] && (pass.y[i] - curve.poly.eval(pass.t[i])).abs() <= 2.0 * cfg.jitter
        })
        .collect();
    smooth(pass, cfg, on, taken)
}

/// The rigid curves refined (`refine`, its kernel narrowing to width `h`) on the photons of
/// ranges `y` not `taken`, counted once each (where they pass the first, middle and last
/// blocks, to two offset bins: curves from different ends often settle on one), best first.
fn refined(
    g: &Grid,
    pass: &Pass,
    (y, taken): (&[f64], &[bool]),
    h: f64,
    curves: &[Parabola],
) -> Vec<(u32, Fit)> {
    let photons = InRange::new(g, pass, y, taken);
    let fits: Vec<(u32, Fit)> = curves
        .par_iter()
        .filter_map(|p| refine(g, pass, &photons, h, p))
        .collect();
    distinct(fits, |f| {
        [0, BLOCKS / 2, BLOCKS - 1]
            .map(|k| ((f.poly.eval(g.centre(k)) - g.y_lo) / g.dy / 2.0).floor() as i64)
    })
}

/// The best `REFINED` of the rigid curves, each counted once (see `refined`).
fn best_distinct(curves: Vec<(u32, Parabola)>) -> Vec<(u32, Parabola)> {
    let mut curves = distinct(curves, |p| {
        [0, BLOCKS / 2, BLOCKS - 1].map(|k| (p.at(k as f64 + 0.5) / 2.0).floor() as i64)
    });
    curves.truncate(REFINED);
    curves
}

/// Scored items best first (in their order among equal scores), the first of each key only.
fn distinct<T>(mut items: Vec<(u32, T)>, key: impl Fn(&T) -> [i64; 3]) -> Vec<(u32, T)> {
    items.sort_by_key(|c| std::cmp::Reverse(c.0));
    let mut seen = std::collections::HashSet::new();
    items.retain(|(_, x)| seen.insert(key(x)));
    items
}

/// A rigid curve carried onto its photons: the parabola `y(t)` that locally maximises the
/// photons' Gaussian kernel sum (reweighted least squares with the kernel's weights, the
/// kernel narrowing from round to round down to the jitter `h`), scored by the photons within
/// `BAND h` of it. The grid's score sees a photon through offset bins of `2 h` summed over
/// three, and a parabola through cell centres; this one sees it where it lies.
fn refine(g: &Grid, pass: &Pass, photons: &InRange, h: f64, p: &Parabola) -> Option<(u32, Fit)> {
    let y = photons.y;
    let mut curve = *p;
    let mut last = None;
    for width in REFINE_WIDTHS.map(|w| w * h) {
        let kernel = |e: f64| (-0.5 * (e / width).powi(2)).exp();
        let (t, yy): (Vec<f64>, Vec<f64>) = photons
            .near(g, &curve, REACH * width)
            .into_iter()
            .filter(|&i| (y[i] - curve.range(g, pass.t[i])).abs() <= REACH * width)
            .map(|i| (pass.t[i], y[i]))
            .unzip();
        let w: Vec<f64> = (0..t.len())
            .map(|k| kernel(yy[k] - curve.range(g, t[k])))
            .collect();
        let f = fit_poly(&t, &yy, Some(&w), 2, false)?;
        curve = Parabola::of(g, &f)?;
        last = Some((t, yy, f));
    }
    let (t, yy, fit) = last?;
    let count = (0..t.len())
        .filter(|&k| (yy[k] - fit.poly.eval(t[k])).abs() <= BAND * h)
        .count();
    Some((count as u32, fit))
}

/// The photons within two jitters of one curve through the chain's photons: the chain's cells
/// are lines, block by block, and the noise in them, uniform about each, would show the growth
/// a structure to follow. The curve is refitted from the photons near it, each weighted by its
/// posterior probability of being signal (as the polish does), so chain cells that strayed
/// from the track pull it less each round.
fn smooth(pass: &Pass, cfg: &Config, chain: Vec<usize>, taken: &[bool]) -> Vec<usize> {
    let pick = |fit: &Fit, band: f64| -> Vec<usize> {
        (0..pass.len())
            .filter(|&i| !taken[i] && (pass.r[i] - fit.poly.eval(pass.t[i])).abs() <= band)
            .collect()
    };
    let fit_of = |set: &[usize], w: Option<&[f64]>| {
        let (t, r): (Vec<f64>, Vec<f64>) = set.iter().map(|&i| (pass.t[i], pass.r[i])).unzip();
        fit_bic(&t, &r, w, pass.model(cfg.max_degree))
    };
    let Some(mut fit) = fit_of(&chain, None) else {
        return Vec::new();
    };
    let mut sigma = cfg.jitter;
    for _ in 0..SMOOTH_ROUNDS {
        let near = pick(&fit, 6.0 * sigma);
        let res: Vec<f64> = near
            .iter()
            .map(|&i| pass.r[i] - fit.poly.eval(pass.t[i]))
            .collect();
        let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
        let m = mixture(&res, None, pass.pulses_in(a, b), pass.rho, sigma, true);
        let Some(next) = fit_of(&near, Some(&m.w)) else {
            break;
        };
        // Never below a quarter jitter: a few close photons must not shrink the band to them.
        (fit, sigma) = (next, m.sigma.max(0.25 * cfg.jitter));
    }
    pick(&fit, 2.0 * cfg.jitter)
}

/// The predecessors of slope `s` when the slope turns by `turn` bins a block, give or take
/// one: `(p, shift)` with the offset moving by the two slopes' mean times L, in offset bins
/// (one or two shifts when that mean is a half).
fn sources(g: &Grid, turn: i64, s: usize) -> impl Iterator<Item = (usize, i64)> + '_ {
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
fn totals(g: &Grid, score: &[Vec<u32>], turn: i64, out: &mut Vec<Vec<u32>>) {
    let n_m = g.n_m;
    #[cfg(target_arch = "x86_64")]
    let avx2 = crate::vote::avx2();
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
fn row_totals_avx2(g: &Grid, turn: i64, s: usize, total: &[u32], own: &[u32], best: &mut [u32]) {
    row_totals(g, turn, s, total, own, best)
}

/// One slope row `s` of a block's totals, `best`, from the previous block's `total` and the
/// row's own scores.
#[inline(always)]
fn row_totals(g: &Grid, turn: i64, s: usize, total: &[u32], own: &[u32], best: &mut [u32]) {
    let n_m = g.n_m;
    let mut first = true;
    for (p, shift) in sources(g, turn, s) {
        // The valid `m` of a shift: `m - shift` lies in the grid too.
        let from = shift.clamp(0, n_m as i64) as usize;
        let to = (n_m as i64 + shift).clamp(0, n_m as i64) as usize;
        let row = &total[p * n_m + (from as i64 - shift) as usize..][..to - from];
        if first {
            // The first source is copied, not compared against a cleared row: clearing every
            // row of every block and turn was a tenth of the search.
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
fn walk(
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

/// The chains ending at the `ENDS` best cells of one turn's last block (each more than
/// `SPREAD` cells in slope or offset from a better one), each replaced by the parabola
/// through its cells and scored rigidly: the sum, over the blocks, of the score of the cell
/// the parabola passes (its offset and slope at the block's centre). A chain may step a slope
/// bin aside in every block to pick up noise; the parabola cannot.
fn rigid_curves(
    g: &Grid,
    score: &[Vec<u32>],
    totals: &[Vec<u32>],
    turn: i64,
) -> Vec<(u32, Parabola)> {
    let ends = chain_ends(g, &totals[BLOCKS - 1]);
    ends.par_iter()
        .filter_map(|&c| rigid(g, score, &walk(g, score, totals, turn, c)))
        .collect()
}

/// The `ENDS` best cells of the last block's totals `last`, each more than `SPREAD` cells in
/// slope or offset from a better one, among its `16 ENDS` best (`best_cells`): a cell within
/// `SPREAD` of an end taken, in both, is blocked.
fn chain_ends(g: &Grid, last: &[u32]) -> Vec<usize> {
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
fn best_cells(row: &[u32], k: usize) -> Vec<usize> {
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

/// The parabola through a chain's cells (their offsets at the blocks' centres, refitted twice
/// without the cells more than three offset bins from it) and its rigid score.
fn rigid(
    g: &Grid,
    score: &[Vec<u32>],
    chain: &[Option<(usize, usize)>],
) -> Option<(u32, Parabola)> {
    let mut points: Vec<(f64, f64)> = chain
        .iter()
        .enumerate()
        .filter_map(|(k, c)| c.map(|(_, m)| (k as f64 + 0.5, m as f64 + 0.5)))
        .collect();
    let mut fit = None;
    for _ in 0..3 {
        let p = Parabola::through(&points)?;
        points.retain(|&(x, m)| (m - p.at(x)).abs() <= 3.0);
        fit = Some(p);
    }
    let p = fit?;
    let total = (0..BLOCKS)
        .filter_map(|k| {
            let x = k as f64 + 0.5;
            // The offset moves by `slope` bins a block, and a slope bin moves it by one.
            let s = (p.slope(x) + g.half_s as f64).round();
            let m = p.at(x).floor();
            (s >= 0.0 && s < g.n_s as f64 && m >= 0.0 && m < g.n_m as f64)
                .then(|| score[k][s as usize * g.n_m + m as usize])
        })
        .sum();
    Some((total, p))
}

/// `m(x) = a + b (x - 16) + c (x - 16)^2`: an offset in bins at block coordinate `x` (a block's
/// centre is `k + 1/2`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Parabola {
    a: f64,
    b: f64,
    c: f64,
}

impl Parabola {
    const MID: f64 = BLOCKS as f64 / 2.0;

    /// Least squares through at least four points.
    fn through(points: &[(f64, f64)]) -> Option<Parabola> {
        if points.len() < 4 {
            return None;
        }
        let mut n = nalgebra::Matrix3::zeros();
        let mut v = nalgebra::Vector3::zeros();
        for &(x, m) in points {
            let phi = nalgebra::Vector3::new(1.0, x - Self::MID, (x - Self::MID).powi(2));
            n += phi * phi.transpose();
            v += phi * m;
        }
        let c = n.lu().solve(&v)?;
        Some(Parabola {
            a: c[0],
            b: c[1],
            c: c[2],
        })
    }

    /// A fitted quadratic in grid coordinates (exact: sampled at every block's centre).
    fn of(g: &Grid, f: &Fit) -> Option<Parabola> {
        let points: Vec<(f64, f64)> = (0..BLOCKS)
            .map(|k| (k as f64 + 0.5, (f.poly.eval(g.centre(k)) - g.y_lo) / g.dy))
            .collect();
        Parabola::through(&points)
    }

    fn at(&self, x: f64) -> f64 {
        let u = x - Self::MID;
        self.a + u * (self.b + u * self.c)
    }

    fn slope(&self, x: f64) -> f64 {
        self.b + 2.0 * self.c * (x - Self::MID)
    }

    /// The range (as `Pass::y`) it stands for at time `t`.
    fn range(&self, g: &Grid, t: f64) -> f64 {
        g.y_lo + self.at((t - g.t0) / g.block) * g.dy
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, Scenario, Simulation};

    /// The crate's -30 dB preset (100 noise photons a pulse, 5 mm jitter) at `seed`.
    fn faint(seed: u64) -> Simulation {
        simulate(&Scenario {
            seed,
            ..Scenario::preset("m30db").unwrap()
        })
    }

    fn seed(sim: &Simulation) -> Vec<usize> {
        seed_of(&sim.photons, &Config::default()).unwrap().unwrap()
    }

    #[test]
    fn the_chain_follows_a_30_db_target() {
        // Seed 3's best-scoring chain leaves the target over the pass's last 3 s (its seed held
        // 92 of 132 signal photons); the second turn's follows it to the end.
        for sim_seed in [3, 4] {
            let sim = faint(sim_seed);
            let seed = seed(&sim);
            let total = sim.truth.iter().filter(|&&s| s != 0).count();
            let held = seed.iter().filter(|&&i| sim.truth[i] != 0).count();
            // Measured: seed 3 116 of 132 signal photons in a seed of 311, seed 4 all 160 in
            // 376 (the band of 2 J holds 0.13 noise photons a pulse).
            assert!(
                held * 20 >= total * 17,
                "seed {sim_seed}: {held} of {total} signal photons"
            );
            assert!(
                held * 3 >= seed.len(),
                "seed {sim_seed}: {held} signal in a seed of {}",
                seed.len()
            );
        }
    }

    #[test]
    fn photons_taken_neither_vote_nor_join_the_seed() {
        // With the target's photons taken out the chain has only noise to follow: had they
        // still voted, its curve would lie on the target's again, with the same noise photons
        // beside it.
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let seed = |taken: &[bool]| match search(&pass, &cfg, taken) {
            Search::Seed(seed, _) => seed,
            Search::TooLarge { .. } => panic!("grid too large"),
        };
        let signal: Vec<bool> = pass
            .idx
            .iter()
            .map(|&i| sim.truth[i as usize] != 0)
            .collect();
        let first = seed(&vec![false; pass.len()]);
        let next = seed(&signal);
        let again = next.iter().filter(|i| first.contains(i)).count();
        assert!(!next.is_empty() && next.iter().all(|&i| !signal[i]));
        assert!(
            again * 10 < next.len(),
            "{again} of {} seen before",
            next.len()
        );
    }

    /// The search's rigid curve and the seed `rigid_seed` makes of it, as input indices.
    fn rigid(sim: &Simulation) -> Vec<usize> {
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let none = vec![false; pass.len()];
        let Search::Seed(_, Some(curve)) = search(&pass, &cfg, &none) else {
            panic!("no rigid curve");
        };
        rigid_seed(&pass, &cfg, &curve, &mut Nulls::new(&pass, &cfg, &none))
            .iter()
            .map(|&i| pass.idx[i] as usize)
            .collect()
    }

    /// The seed (input indices) holds at least `share` of the signal photons, and is at least
    /// a third signal.
    fn assert_follows(sim: &Simulation, seed: &[usize], share: f64) {
        let held = seed.iter().filter(|&&i| sim.truth[i] != 0).count();
        let total = sim.truth.iter().filter(|&&s| s != 0).count();
        assert!(
            held as f64 >= share * total as f64 && held * 3 >= seed.len(),
            "{held} of {total} signal photons in a seed of {}",
            seed.len()
        );
    }

    #[test]
    fn the_rigid_curve_beats_the_null_on_a_target_and_not_on_noise() {
        // Seed 4 of the -30 dB preset: 160 signal photons, all in the chain's seed too.
        let sim = faint(4);
        assert_follows(&sim, &rigid(&sim), 0.85);
        // The best of all parabolas through noise alone scores as the null's do.
        let noise = simulate(&Scenario::preset("noise").unwrap());
        assert_eq!(rigid(&noise), Vec::<usize>::new());
    }

    #[test]
    fn a_curve_the_first_null_cannot_judge_is_judged_by_more() {
        // Seed 10 of the -30 dB preset: its refined rigid curve beats the first null's best
        // but not that null's exponential tail (6.31 nats of the 6.91 needed, 2026-12-14),
        // and beats the Gumbel quantile of 16 nulls' bests.
        let sim = faint(10);
        assert_follows(&sim, &rigid(&sim), 0.8);
    }

    /// The least-squares parabola through `(t, r)`, one segment over `span`.
    fn parabola_over((a, b): (f64, f64), t: &[f64], r: &[f64]) -> Piecewise {
        Piecewise {
            segments: vec![crate::fit::Segment {
                t_start: a,
                t_end: b,
                fit: fit_poly(t, r, None, 2, false).unwrap(),
            }],
        }
    }

    #[test]
    fn a_track_must_beat_the_nulls() {
        // The -30 dB preset's target (seed 4) as the fit through its signal photons beats what
        // the rigid search reaches on scrambled pulses; the same fit a metre aside, over noise
        // alone, does not.
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let none = vec![false; pass.len()];
        let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
        let fit_of = |off: f64| {
            let (t, r): (Vec<f64>, Vec<f64>) = (0..pass.len())
                .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
                .map(|i| (pass.t[i], pass.r[i] + off))
                .unzip();
            parabola_over((a, b), &t, &r)
        };
        let mut nulls = Nulls::new(&pass, &cfg, &none);
        assert!(nulls.stands_above(&fit_of(0.0)));
        assert!(!nulls.stands_above(&fit_of(1.0)));
    }

    #[test]
    fn a_track_that_beats_the_first_null_alone_is_refused() {
        // Photons put on a parabola over a noise-only pass, one more each time, until it
        // counts more within J than the first null's best: as a chance alignment does on one
        // noise pass in two (one that reached the significance test did on a 150 s pass at
        // 10 Hz), so the nulls after the first must judge it.
        let sim = simulate(&Scenario::preset("noise").unwrap());
        let mut epochs = sim.photons.t.clone();
        epochs.sort_by(f64::total_cmp);
        epochs.dedup();
        let curve = |t: f64| 15.0 + 0.2 * (t - 10.0) - 0.01 * (t - 10.0).powi(2);
        let cfg = Config::default();
        for k in 4..epochs.len() {
            let mut photons = sim.photons.clone();
            let on: Vec<f64> = (0..k).map(|j| epochs[j * epochs.len() / k]).collect();
            for &t in &on {
                photons.push(t, curve(t));
            }
            let r: Vec<f64> = on.iter().map(|&t| curve(t)).collect();
            let fit = parabola_over((on[0], on[k - 1]), &on, &r);
            let pass = Pass::new(&photons).unwrap();
            let none = vec![false; pass.len()];
            let mut nulls = Nulls::new(&pass, &cfg, &none);
            let n = nulls.count(&fit);
            if n as f64 > f64::from(nulls.first().0[0]) {
                assert!(
                    !nulls.stands_above(&fit),
                    "{k} photons put on it, {n} within J"
                );
                return;
            }
        }
        panic!("no count beat the first null's best");
    }

    #[test]
    fn the_gumbel_quantile_is_that_of_the_distribution_fitted() {
        // Quantiles of a Gumbel (mode 90, scale 2) at evenly spaced probabilities: their
        // moments are the distribution's, and so is the fitted tail.
        let (mode, beta) = (90.0, 2.0);
        let x: Vec<f64> = (0..4000)
            .map(|i| mode - beta * (-((i as f64 + 0.5) / 4000.0).ln()).ln())
            .collect();
        let exact = mode - beta * (-(-1e-3f64).ln_1p()).ln();
        assert!((exact - 103.8).abs() < 0.1, "{exact}");
        let fitted = gumbel_quantile(&x, 1e-3);
        assert!(
            (fitted - exact).abs() < 0.05 * beta,
            "{fitted} against {exact}"
        );
    }

    #[test]
    fn a_rigid_curve_is_carried_onto_its_photons() {
        // The parabola through the -30 dB target's signal photons in grid coordinates, put one
        // jitter (half an offset bin) aside, or bent five jitters off at the pass's ends with
        // its middle on the track: its band of one jitter then holds about half the signal,
        // and the refined curve lies on the target again.
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let g = Grid::new(&pass, &cfg);
        let signal: Vec<usize> = (0..pass.len())
            .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
            .collect();
        let points: Vec<(f64, f64)> = signal
            .iter()
            .map(|&i| ((pass.t[i] - g.t0) / g.block, (pass.y[i] - g.y_lo) / g.dy))
            .collect();
        let truth = Parabola::through(&points).unwrap();
        let none = vec![false; pass.len()];
        let in_band = |f: &dyn Fn(f64) -> f64| {
            (0..pass.len())
                .filter(|&i| (pass.y[i] - f(pass.t[i])).abs() <= cfg.jitter)
                .count() as u32
        };
        let half = (BLOCKS / 2) as f64;
        let shifted = Parabola {
            a: truth.a + 0.5,
            ..truth
        };
        let bent = Parabola {
            c: truth.c + 2.5 / (half * half),
            ..truth
        };
        // Measured (offsets in `cfg.jitter`, 1 cm; the scene's is 5 mm, 160 signal photons):
        // shifted 276 against 174, within 0.09 of the signal's least-squares curve; bent 274
        // against 165, within 0.39 (that curve is not the kernel's best). Before the kernel
        // narrowed from round to round and the photons were gathered again each round, the
        // bent curve stayed 3.6 off at the first block.
        for (what, aside, near) in [("shifted", shifted, 0.2), ("bent", bent, 0.5)] {
            let [(count, fit)] = &refined(&g, &pass, (&pass.y, &none), cfg.jitter, &[aside])[..]
            else {
                panic!("{what}: no refined curve");
            };
            for k in 0..BLOCKS {
                let t = g.centre(k);
                let off = fit.poly.eval(t) - truth.range(&g, t);
                assert!(
                    off.abs() < near * cfg.jitter,
                    "{what}, block {k}: {off} m off"
                );
            }
            assert_eq!(*count, in_band(&|t| fit.poly.eval(t)));
            let before = in_band(&|t| aside.range(&g, t));
            assert!(
                *count >= before + signal.len() as u32 / 2,
                "{what}: {count} against {before}"
            );
        }
    }

    #[test]
    fn the_best_rigid_curves_follow_each_of_two_targets() {
        // Two targets at -20 dB (the `two` preset's, 20 noise photons a pulse): the two best
        // contenders' seeds each hold most of one target's signal photons, and little else.
        let sim = simulate(&Scenario {
            snr_db: Some(-20.0),
            ..Scenario::preset("two").unwrap()
        });
        let pass = Pass::new(&sim.photons).unwrap();
        let cfg = Config::default();
        let none = vec![false; pass.len()];
        let Search::Seed(_, Some(rigid)) = search(&pass, &cfg, &none) else {
            panic!("no rigid curve");
        };
        let seeds = contenders(&pass, &cfg, &rigid, 2);
        let mut followed: Vec<u32> = seeds
            .iter()
            .map(|seed| {
                let of = |k: u32| {
                    seed.iter()
                        .filter(|&&i| sim.truth[pass.idx[i] as usize] == k)
                        .count()
                };
                let (k, held) = (1..=2).map(|k| (k, of(k))).max_by_key(|x| x.1).unwrap();
                let total = sim.truth.iter().filter(|&&s| s == k).count();
                assert!(
                    held * 10 >= total * 8 && held * 2 >= seed.len(),
                    "target {k}: {held} of {total} in a seed of {}",
                    seed.len()
                );
                k
            })
            .collect();
        followed.sort_unstable();
        assert_eq!(followed, [1, 2]);
    }

    #[test]
    fn the_seed_does_not_depend_on_the_thread_count() {
        // Seed 10's rigid curve is judged by the nulls' Gumbel, seed 4's by the first tail.
        let (sim, gray) = (faint(4), faint(10));
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| (seed(&sim), rigid(&sim), rigid(&gray)))
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn a_photons_bin_is_the_floor_of_its_offset() {
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let g = Grid::new(&pass, &Config::default());
        let n_m = g.n_m as f64;
        // Integers, halves and their neighbours, the grid's edges, and the photons' own lines.
        let near = |x: f64| [x.next_down(), x, x.next_up()];
        let edges = [
            -1.0,
            -0.5,
            -0.0,
            0.0,
            0.5,
            1.0,
            2.5,
            3.5,
            n_m - 0.5,
            n_m,
            n_m + 0.5,
        ];
        let lines = edges.into_iter().flat_map(near).map(|a| (a, 0.0)).chain(
            (0..pass.len())
                .step_by(97)
                .map(|i| g.line(pass.t[i], pass.y[i])),
        );
        for l in lines {
            for s in [0, 1, g.half_s as usize, g.n_s - 1] {
                let m = (l.0 - s as f64 * l.1).floor();
                let want = (m >= 0.0 && m < n_m).then_some(m as usize);
                assert_eq!(g.bin(l, s), want, "line {l:?}, slope {s}");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_totals_equal_the_baseline_ones() {
        if !crate::vote::avx2() {
            return;
        }
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let g = Grid::new(&pass, &Config::default());
        let score = block_scores(&g, &pass, &pass.y, &vec![false; pass.len()]);
        let own = &score[1][..g.n_m];
        for turn in -MAX_TURN..=MAX_TURN {
            for s in [0, 1, g.half_s as usize, g.n_s - 2, g.n_s - 1] {
                let (mut want, mut got) = (vec![7; g.n_m], vec![9; g.n_m]);
                row_totals(&g, turn, s, &score[0], own, &mut want);
                // SAFETY: the processor reports AVX2 (checked above).
                unsafe { row_totals_avx2(&g, turn, s, &score[0], own, &mut got) };
                assert_eq!(want, got, "turn {turn}, slope {s}");
            }
        }
    }

    /// Rows of few distinct values, so that ties decide which cells are taken.
    fn tied_row(len: usize, seed: u64) -> Vec<u32> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..len).map(|_| rng.gen_range(0..6u32).pow(2)).collect()
    }

    /// Every cell in order of its value, best first, ties to the lower cell.
    fn ranked(row: &[u32]) -> Vec<usize> {
        let mut cells: Vec<usize> = (0..row.len()).collect();
        cells.sort_by(|&a, &b| row[b].cmp(&row[a]).then(a.cmp(&b)));
        cells
    }

    #[test]
    fn the_best_cells_are_the_first_of_every_cell_ranked() {
        for (len, seed) in [(1, 1), (7, 2), (1000, 3), (40_000, 4)] {
            let row = tied_row(len, seed);
            let all = ranked(&row);
            for k in [0, 1, 2, len / 3, len - 1, len, len + 5] {
                assert_eq!(
                    best_cells(&row, k),
                    all[..k.min(len)],
                    "{len} cells, k = {k}"
                );
            }
        }
    }

    #[test]
    fn the_chain_ends_are_those_of_the_pairwise_rule() {
        let sim = faint(4);
        let pass = Pass::new(&sim.photons).unwrap();
        let g = Grid::new(&pass, &Config::default());
        // Values below 10: ties and crowded ends, so that the rule blocks many cells.
        let row: Vec<u32> = tied_row(g.n_s * g.n_m, 5).iter().map(|x| x % 10).collect();
        let mut want: Vec<usize> = Vec::new();
        for &c in ranked(&row).iter().take(ENDS * 16) {
            let (s, m) = ((c / g.n_m) as i64, (c % g.n_m) as i64);
            let apart = |&e: &usize| {
                let (es, em) = ((e / g.n_m) as i64, (e % g.n_m) as i64);
                (es - s).abs() > SPREAD || (em - m).abs() > SPREAD
            };
            if want.len() < ENDS && want.iter().all(apart) {
                want.push(c);
            }
        }
        assert!(want.len() > 100);
        assert_eq!(chain_ends(&g, &row), want);
    }

    #[test]
    fn a_grid_too_large_is_refused() {
        let cfg = Config {
            jitter: 1e-4,
            ..Config::default()
        };
        assert_eq!(seed_of(&faint(4).photons, &cfg).unwrap(), None);
    }
}
