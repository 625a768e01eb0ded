//! The photons of a vote in chunks of consecutive indices, each sorted by range: where an
//! anchor's partners are many, only a range band of each chunk can vote inside the bins. The
//! CPU's fast path and the GPU kernel both vote through these bands, so they do the same work.

use crate::vote::spec::{VoteInput, VoteParams};

/// A vote's input with its photons also in chunks of `CHUNK` consecutive indices, each chunk's
/// photons sorted by range, with the chunk's time bounds. A partner votes inside the bins only
/// if `|dy| * half <= (n_bins / 2) * bin_width * |dt|` (`vote_bin`), so within a chunk only the
/// photons of a range band about the anchor can (`bands`). Where one side of an anchor has
/// `LONG` partners or more, the CPU's fast path and the GPU kernel alike visit the bands of the
/// chunks they lie in alone (most partners of a long window lie far outside them) and give the
/// same histograms. The chunks are left empty where no anchor has such a side: nothing reads
/// them then.
pub struct Chunked<'a> {
    pub input: &'a VoteInput,
    /// Range, time and index of each chunk's photons, ascending range within each chunk (the
    /// time copied beside the range, so that a band reads both in order).
    pub(crate) y: Vec<i32>,
    pub(crate) t: Vec<i32>,
    pub(crate) index: Vec<u32>,
    /// Earliest and latest time per chunk.
    pub(crate) t_lo: Vec<i32>,
    pub(crate) t_hi: Vec<i32>,
    /// The photons' range extent, largest less smallest (0 where the chunks are empty).
    pub(crate) y_extent: u64,
}

/// Photons per chunk: a band search costs about the log of a chunk, and visits the chunk's
/// photons in the band.
pub(crate) const CHUNK: usize = 32;

/// Partners on one side from which the chunks' bands pay: fewer are visited one by one.
pub(crate) const LONG: usize = 2 * CHUNK;

/// Whether a side's partner range `lo..hi` is voted by the chunks' bands.
pub(crate) fn long(lo: u32, hi: u32) -> bool {
    (hi - lo) as usize >= LONG
}

impl<'a> Chunked<'a> {
    pub fn new(input: &'a VoteInput) -> Chunked<'a> {
        use rayon::prelude::*;
        if !input
            .part
            .iter()
            .any(|r| long(r[0], r[1]) || long(r[2], r[3]))
        {
            return Chunked {
                input,
                y: Vec::new(),
                t: Vec::new(),
                index: Vec::new(),
                t_lo: Vec::new(),
                t_hi: Vec::new(),
                y_extent: 0,
            };
        }
        // Range above index in one key (the range's sign bit flipped, so that unsigned order
        // is signed order): each chunk sorts as plain integers.
        let mut key: Vec<u64> = (input.yq.iter().zip(0u32..))
            .map(|(&y, j)| ((y as u32 ^ 1 << 31) as u64) << 32 | j as u64)
            .collect();
        key.par_chunks_mut(CHUNK).for_each(|c| c.sort_unstable());
        let index: Vec<u32> = key.iter().map(|&k| k as u32).collect();
        let bounds = |f: fn(i32, i32) -> i32| -> Vec<i32> {
            input
                .tq
                .chunks(CHUNK)
                .map(|c| c.iter().copied().reduce(f).unwrap_or(0))
                .collect()
        };
        Chunked {
            input,
            y: key
                .iter()
                .map(|&k| ((k >> 32) as u32 ^ 1 << 31) as i32)
                .collect(),
            t: index.iter().map(|&j| input.tq[j as usize]).collect(),
            index,
            t_lo: bounds(i32::min),
            t_hi: bounds(i32::max),
            y_extent: (input.yq.iter().max().copied().unwrap_or(0) as i64
                - input.yq.iter().min().copied().unwrap_or(0) as i64) as u64,
        }
    }
}

/// The largest `|dy|` that lands in a bin at a time offset `d` in `0..=half`:
/// `floor((n_bins / 2) * bin_width * d / half)`, the half-width of a chunk's band whose photons
/// lie at most `d` from the anchor.
pub(crate) fn bands(p: &VoteParams) -> Vec<i32> {
    (0..=p.half as i64)
        .map(|d| (p.n_bins as i64 / 2 * p.bin_width as i64 * d / p.half as i64) as i32)
        .collect()
}

/// The bands' hardest input, for the tests of both backends: `(n_bins / 2) * bin_width = half`,
/// so a slope of -1 quantum per time quantum lands every partner exactly on the lower edge of
/// bin 0, and the partner furthest from the anchor in a chunk exactly on that chunk's band
/// edge, where a band one quantum too narrow would lose it. Three photons per time step (on
/// the track, and above and below it), so each anchor's ranges span whole chunks.
pub fn steepest_track() -> (VoteParams, VoteInput) {
    let p = VoteParams {
        n_bins: 64,
        bin_width: 32,
        half: 1024,
        min_dt: 256,
        max_curv: 2,
        n_anchors: 0,
        floor: 0,
        _pad: 0,
    };
    let tq: Vec<i32> = (0..3000).map(|i| i / 3 * 4).collect();
    let yq: Vec<i32> = (0..3000)
        .map(|i| 10_000 - i / 3 * 4 + [0, 300, -300][i as usize % 3])
        .collect();
    let input = VoteInput::with_all_anchors(tq, yq, p.half, p.min_dt);
    (p, input)
}
