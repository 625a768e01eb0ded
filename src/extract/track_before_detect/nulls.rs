//! The same search on the pass with its pulses scrambled: the bests that chance reaches, which a
//! find must beat at the false-alarm probability.

use rand::{Rng, SeedableRng};

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track_before_detect::curves::{
    along, best_distinct, refined, rigid_curves, Parabola, Rigid, BAND, NULL_TAIL,
};
use crate::extract::track_before_detect::grid::{block_scores, totals, Grid, MAX_TURN};
use crate::fit::Piecewise;

/// Nulls whose bests judge a rigid curve the first null's tail cannot (`rigid_seed`).
const NULLS: usize = 16;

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
/// `cfg.false_alarm / 2` (halved for the fit's own spread: the quantiles of Gumbel fits to 16
/// bests exceed at nearly twice the stated rate, against a fit to many more).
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
    /// fresh table a null would cost a quarter of its dynamic programming).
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
    pub(crate) fn first(&mut self) -> &(Vec<u32>, f64) {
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
    /// chance's even odds: on a noise-only pass a growth can pass the significance test and
    /// still count no more than the best of a few nulls.
    pub(crate) fn stands_above(&mut self, fit: &Piecewise) -> bool {
        let n = self.count(fit);
        self.beaten_by(n as f64)
    }

    /// The photons not taken within `BAND` jitters of `fit`, over its span.
    pub(crate) fn count(&self, fit: &Piecewise) -> usize {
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
pub(crate) fn null_scores(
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
pub(crate) fn gumbel_quantile(x: &[f64], alpha: f64) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let beta = var.sqrt() * 6f64.sqrt() / std::f64::consts::PI;
    let mode = mean - 0.577_215_664_9 * beta;
    mode - beta * (-(-alpha).ln_1p()).ln()
}
