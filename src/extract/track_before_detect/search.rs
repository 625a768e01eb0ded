//! One track-before-detect search: every turn's chains through the grid, the strongest chain's
//! seed and the best rigid curves.

use crate::config::Config;
use crate::error::Result;
use crate::extract::pass::Pass;
use crate::extract::track_before_detect::curves::{
    best_distinct, rigid_curves, smooth, Parabola, Rigid,
};
use crate::extract::track_before_detect::grid::{
    block_scores, totals, walk, Grid, BLOCKS, MAX_CELLS, MAX_TURN,
};
use crate::photons::Photons;

/// Whether a found track (its photons, time-order indices) has evidence in every block, so that
/// the chain, which follows the strongest target, would only follow it: its photons lie in
/// every block, or are so many that every block surely holds some (with `n / BLOCKS` a block on
/// average, the chance that any block holds none is `BLOCKS e^(-n / BLOCKS)`, below 1 % here).
pub(crate) fn dense(pass: &Pass, cfg: &Config, members: &[usize]) -> bool {
    let blocks = BLOCKS as f64;
    if members.len() as f64 >= blocks * (100.0 * blocks).ln() {
        return true;
    }
    let g = Grid::new(pass, cfg);
    let mut held = [false; BLOCKS];
    for &i in members {
        held[g.block_of(pass.t[i])] = true;
    }
    held.iter().all(|&h| h)
}

/// Chains smoothed into seeds: those of the two turns with the largest totals. On a faint
/// target the target's turn and its neighbour's score alike, and the one chain that scores
/// more may follow a turn beside the target's and leave it for the pass's last seconds.
const TRIES: usize = 2;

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

/// The grid's cells and the photons' votes into it.
fn cost(pass: &Pass, g: &Grid) -> (usize, f64) {
    let cells = BLOCKS.saturating_mul(g.n_s).saturating_mul(g.n_m);
    // Each photon votes once per slope.
    (cells, pass.len() as f64 * g.n_s as f64)
}

/// Whether the grid would be too large for the pass (`Search::TooLarge`): the photon triples
/// search it in the grid's place.
pub(crate) fn too_large(pass: &Pass, cfg: &Config) -> bool {
    let (cells, votes) = cost(pass, &Grid::new(pass, cfg));
    cells > MAX_CELLS || votes > cfg.max_pairs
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
    let (cells, votes) = cost(pass, &g);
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
