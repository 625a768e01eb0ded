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
//! significance as any other seed (section 8.1 of `docs/algorithm.md`), or, contesting, keeps it
//! only where it explains more photons: the chain's own score decides nothing.
//!
//! A chain may step a slope bin aside in every block, and noise chains use that freedom: the
//! best of them gains about a block's spread per block, and a faint target of a hundred-odd
//! photons can score no higher. So the chains ending at each turn's best cells are also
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

pub(crate) mod curves;
pub(crate) mod grid;
pub(crate) mod nulls;
pub mod search;
#[cfg(test)]
mod tests;
pub(crate) mod triples;
