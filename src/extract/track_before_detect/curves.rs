//! Curves through the grid and onto the photons: rigid parabolas through a chain's cells,
//! their refinement on the photons, and the chain's curve smoothed into a seed.

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track_before_detect::grid::{block_starts, chain_ends, walk, Grid, BLOCKS};
use crate::fit::{fit_bic, fit_poly, Fit};
use crate::stats::mixture;
use rayon::prelude::*;

/// The null's best rigid scores that set its tail.
pub(crate) const NULL_TAIL: usize = 50;

/// Rigid curves refined on the photons, the pass's and the null's alike.
pub(crate) const REFINED: usize = 2 * NULL_TAIL;

/// A refinement's reweighted rounds, by their kernel widths in jitters: wide first, so that a
/// curve the grid put a few jitters off the track over part of the pass is drawn onto it
/// there, then narrowing onto the counting band. The photons each round sees lie within
/// `REACH` kernel widths of the curve as the last round left it; `BAND` is the counting band,
/// in jitters.
const REFINE_WIDTHS: [f64; 9] = [8.0, 6.0, 4.0, 3.0, 2.0, 1.5, 1.0, 1.0, 1.0];

const REACH: f64 = 4.0;

pub(crate) const BAND: f64 = 1.0;

/// Reweighted fits of the chain's curve.
const SMOOTH_ROUNDS: usize = 8;

/// The best distinct parabolas held rigid through the blocks (ranges as the votes see them,
/// `Pass::y`), best first, to be refined on the photons (`rigid_seed`, `contenders`).
pub(crate) struct Rigid {
    pub(crate) curves: Vec<Parabola>,
}

/// Each block's photons in range order (ranges `y`, the photons `taken` left out), so that a
/// curve finds the photons near it without a look at the others.
pub(crate) struct InRange<'a> {
    y: &'a [f64],
    blocks: Vec<Vec<usize>>,
}

impl<'a> InRange<'a> {
    pub(crate) fn new(g: &Grid, pass: &Pass, y: &'a [f64], taken: &[bool]) -> InRange<'a> {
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
    pub(crate) fn near(&self, g: &Grid, p: &Parabola, reach: f64) -> Vec<usize> {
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
pub(crate) fn along(pass: &Pass, cfg: &Config, taken: &[bool], curve: &Fit) -> Vec<usize> {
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
pub(crate) fn refined(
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
pub(crate) fn best_distinct(curves: Vec<(u32, Parabola)>) -> Vec<(u32, Parabola)> {
    let mut curves = distinct(curves, |p| {
        [0, BLOCKS / 2, BLOCKS - 1].map(|k| (p.at(k as f64 + 0.5) / 2.0).floor() as i64)
    });
    curves.truncate(REFINED);
    curves
}

/// Scored items best first (in their order among equal scores), the first of each key only.
pub(crate) fn distinct<T>(mut items: Vec<(u32, T)>, key: impl Fn(&T) -> [i64; 3]) -> Vec<(u32, T)> {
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
pub(crate) fn refine(
    g: &Grid,
    pass: &Pass,
    photons: &InRange,
    h: f64,
    p: &Parabola,
) -> Option<(u32, Fit)> {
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
pub(crate) fn smooth(pass: &Pass, cfg: &Config, chain: Vec<usize>, taken: &[bool]) -> Vec<usize> {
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

/// The chains ending at the `ENDS` best cells of one turn's last block (each more than
/// `SPREAD` cells in slope or offset from a better one), each replaced by the parabola
/// through its cells and scored rigidly: the sum, over the blocks, of the score of the cell
/// the parabola passes (its offset and slope at the block's centre). A chain may step a slope
/// bin aside in every block to pick up noise; the parabola cannot.
pub(crate) fn rigid_curves(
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

/// The parabola through a chain's cells (their offsets at the blocks' centres, refitted twice
/// without the cells more than three offset bins from it) and its rigid score.
pub(crate) fn rigid(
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
    pub(crate) a: f64,
    pub(crate) b: f64,
    pub(crate) c: f64,
}

impl Parabola {
    const MID: f64 = BLOCKS as f64 / 2.0;

    /// Least squares through at least four points.
    pub(crate) fn through(points: &[(f64, f64)]) -> Option<Parabola> {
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
    pub(crate) fn of(g: &Grid, f: &Fit) -> Option<Parabola> {
        let points: Vec<(f64, f64)> = (0..BLOCKS)
            .map(|k| (k as f64 + 0.5, (f.poly.eval(g.centre(k)) - g.y_lo) / g.dy))
            .collect();
        Parabola::through(&points)
    }

    pub(crate) fn at(&self, x: f64) -> f64 {
        let u = x - Self::MID;
        self.a + u * (self.b + u * self.c)
    }

    pub(crate) fn slope(&self, x: f64) -> f64 {
        self.b + 2.0 * self.c * (x - Self::MID)
    }

    /// The range (as `Pass::y`) it stands for at time `t`.
    pub(crate) fn range(&self, g: &Grid, t: f64) -> f64 {
        g.y_lo + self.at((t - g.t0) / g.block) * g.dy
    }
}
