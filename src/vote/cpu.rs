//! The CPU backend: anchors in parallel, each voted by `FastAnchor`, which gives the reference's
//! votes (`reference`) with a fraction of its work: partners in chunks of one velocity range,
//! the floor applied before the peak search, and a sparse scan where few bins are filled.

use crate::vote::chunks::{bands, long, Chunked, CHUNK};
use crate::vote::reference::{anchor_histograms, anchor_peak};
use crate::vote::spec::{VoteBackend, VoteInput, VoteOutput, VoteParams};
use crate::vote::tail::largest;

/// The CPU backend: anchors in parallel on the CPU's threads, each through `FastAnchor`, which
/// gives exactly `anchor_histograms` + `anchor_peak` (a test holds them equal) in a fraction of
/// the time.
pub struct CpuVote;

impl VoteBackend for CpuVote {
    fn name(&self) -> String {
        "cpu".to_string()
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> crate::error::Result<VoteOutput> {
        use rayon::prelude::*;
        let chunked = Chunked::new(input);
        let pairs: Vec<(u32, u32)> = (0..input.anchor.len())
            .into_par_iter()
            .map_init(
                || FastAnchor::new(params),
                |fast, a| fast.vote(params, &chunked, a),
            )
            .collect();
        let (score, rank) = pairs.into_iter().unzip();
        Ok(VoteOutput { score, rank })
    }

    /// The same tail with most anchors' peak search spared (`tail`).
    fn largest(
        &self,
        params: &VoteParams,
        input: &VoteInput,
        k: usize,
    ) -> crate::error::Result<Vec<u32>> {
        let chunked = Chunked::new(input);
        Ok(largest(
            input.anchor.len(),
            params.floor,
            k,
            || FastAnchor::new(params),
            |fast, floor, a| fast.vote(&VoteParams { floor, ..*params }, &chunked, a).0,
        ))
    }
}

/// One anchor's votes without integer division, over the range bands of `Chunked` where its
/// partners are many, and with a cheap peak scan; same results as the reference functions.
///
/// Binning: `floor(floor(n / |dt|) / w) = floor(n / (|dt| w))` for integers. For a quotient
/// that lands in a bin (`|q| < n_bins <= 2^12`) the f64 product `n * (1 / (|dt| w))` and the
/// sum with `2^-20 - 1/2` lie within `2^-38` of the exact value, while a quotient that is not
/// an integer is at least `1 / (|dt| w) >= 2^-16` from the integers around it; so rounding
/// that sum to the nearest integer gives the exact floor (a quotient far outside the bins,
/// off by at most one, stays outside). Where `half * bin_width > 2^16` that gap is too small
/// and the integer path is used.
///
/// Peak: two ways, chosen before voting from the anchor's partner count (the most bins its
/// votes can touch). Sparse, where few bins can get votes: the histogram lists the bins it
/// touches, the triangle sums are built and reset next to those only, and the scan visits only
/// their neighbours (the rest score zero), so an anchor costs its partners, not its bins; after
/// an offset whose best holds the second side's largest triangle, only the first side's
/// neighbours are visited (a bin with votes on one side alone cannot win there).
/// Dense, where most may: the votes go in without that bookkeeping (whose branch on a bin's
/// first vote the processor cannot predict), one out of range into a spare bin, and the
/// triangles, the scan (a sum and a maximum the compiler vectorises, then, at the best offset
/// alone, the first bin reaching it) and the reset cover every bin. Either way the scan visits
/// curvature offsets in rank order and keeps the smallest rank among equal scores.
pub struct FastAnchor {
    /// Votes per side, `n_bins` and a spare bin for the dense path's votes out of range; zero
    /// between anchors.
    hist: Vec<u32>,
    /// `1 / (d * bin_width)` for `d` in `0..=half`, padded to a power of two so that a mask,
    /// not a bounds check, keeps the hot loop's index inside.
    inv: Vec<f64>,
    /// A chunk's band half-width at each time offset `d` in `0..=half` (`chunks::bands`).
    band: Vec<i32>,
    /// Triangle sums per side, padded by `max_curv + 1` bins at each end so that every offset
    /// reads inside; zero between anchors.
    tri: [Vec<u32>; 2],
    /// The bins each side's votes touched (each once), on the sparse path.
    touched: [Vec<i32>; 2],
    /// Each long side's candidates (`candidates`): ranges of `Chunked`'s arrays, the photons of
    /// a chunk's band, with whether the chunk lies wholly inside the side's partners.
    spans: [Vec<(u32, u32, bool)>; 2],
    /// Whether `candidates` counted this anchor's bands into `spans`.
    counted: bool,
    exact: bool,
    /// Whether the processor has AVX2 (x86-64 only), detected once.
    avx2: bool,
}

/// The chunks that a long side's partners `lo..hi` of an anchor at time `ti` lie in: each
/// one's first and end index in `Chunked`'s arrays, the half-width of its band (its partners
/// lie at most `half` away) and whether it lies wholly inside `lo..hi`.
fn chunk_bands<'c>(
    bands: &'c [i32],
    chunked: &'c Chunked,
    lo: u32,
    hi: u32,
    ti: i32,
    half: i32,
) -> impl Iterator<Item = (usize, usize, i32, bool)> + 'c {
    let (lo, hi) = (lo as usize, hi as usize);
    (lo / CHUNK * CHUNK..hi).step_by(CHUNK).map(move |c| {
        let (b, end) = (c / CHUNK, (c + CHUNK).min(chunked.y.len()));
        let dt = (chunked.t_lo[b] - ti)
            .abs()
            .max((chunked.t_hi[b] - ti).abs());
        (c, end, bands[dt.min(half) as usize], lo <= c && end <= hi)
    })
}

/// `2^-20 - 1/2`: turns rounding to nearest into the floor (module doc of `FastAnchor`).
const BIAS: f64 = 1.0 / (1u64 << 20) as f64 - 0.5;

/// `1.5 * 2^52`: a sum with it holds the nearest integer in its low mantissa bits, two's
/// complement, for any magnitude below `2^31` (no saturating cast on the hot path).
pub(crate) const ROUND: f64 = (3u64 << 51) as f64;

/// How far under the sparse path's reach the partners, spread evenly over the range, must fall
/// for an anchor's bands to be counted: nearer it the count mostly confirms the dense path, and
/// its searches cost more than they save (a ratio of timings, as `SPARSE_COST` is).
const EVEN_MARGIN: usize = 4;

/// Bins the dense path covers in the time the sparse path spends on one partner, without and
/// with AVX2 (whose dense scan takes eight bins at a time): a ratio of the two paths' timings,
/// not a statistical choice, and near it either path costs about the same.
const SPARSE_COST: [usize; 2] = [2, 4];

/// Whether the processor has AVX2 (x86-64 only).
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The peak scan on its own: dense over every bin, or sparse over the touched bins' neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scan {
    /// Whichever costs less for this anchor's partner count.
    Auto,
    Dense,
    Sparse,
}

impl FastAnchor {
    pub fn new(p: &VoteParams) -> FastAnchor {
        let pad = p.max_curv as usize + 1;
        let len = p.n_bins as usize + 2 * pad;
        FastAnchor {
            // The reference path (not `exact`) uses the first `2 * n_bins` as its own layout.
            hist: vec![0; 2 * (p.n_bins as usize + 1)],
            inv: (0..(p.half + 1).next_power_of_two())
                .map(|d| 1.0 / (d.clamp(1, p.half) as f64 * p.bin_width as f64))
                .collect(),
            band: bands(p),
            tri: [vec![0; len], vec![0; len]],
            touched: [Vec::new(), Vec::new()],
            spans: [Vec::new(), Vec::new()],
            counted: false,
            exact: p.half as u64 * p.bin_width as u64 <= 1 << 16,
            avx2: avx2(),
        }
    }

    pub fn vote(&mut self, p: &VoteParams, chunked: &Chunked, a: usize) -> (u32, u32) {
        self.vote_with(p, chunked, a, Scan::Auto)
    }

    pub fn vote_with(
        &mut self,
        p: &VoteParams,
        chunked: &Chunked,
        a: usize,
        scan: Scan,
    ) -> (u32, u32) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the processor reports AVX2.
            return unsafe { self.vote_avx2(p, chunked, a, scan) };
        }
        self.vote_on(p, chunked, a, scan)
    }

    /// The same code compiled for AVX2: the dense path's sums and maxima eight lanes wide, with
    /// the unsigned maximum that baseline x86-64 (SSE2) lacks.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn vote_avx2(&mut self, p: &VoteParams, chunked: &Chunked, a: usize, scan: Scan) -> (u32, u32) {
        self.vote_on(p, chunked, a, scan)
    }

    #[inline(always)]
    fn vote_on(&mut self, p: &VoteParams, chunked: &Chunked, a: usize, scan: Scan) -> (u32, u32) {
        if !self.exact {
            anchor_histograms(p, chunked.input, a, &mut self.hist);
            return anchor_peak(p, &self.hist);
        }
        // The partners that can land in a bin bound the bins the votes touch: in a long
        // window most partners lie outside their chunk's band.
        let candidates = self.candidates(p, chunked, a);
        let sparse = match scan {
            Scan::Dense => false,
            Scan::Sparse => true,
            Scan::Auto => SPARSE_COST[self.avx2 as usize] * candidates < p.n_bins as usize,
        };
        if sparse {
            self.histogram::<true>(p, chunked, a);
            let best = self.sparse_peak(p);
            self.reset(p);
            best
        } else {
            self.histogram::<false>(p, chunked, a);
            let best = self.dense_peak(p);
            self.hist.fill(0);
            self.tri.iter_mut().for_each(|t| t.fill(0));
            best
        }
    }

    /// Anchor `a`'s partners that can vote inside the bins, at most: a short side's all, a
    /// long side's those in its chunks' bands (`chunks::bands`), whose ranges it then keeps in
    /// `spans` for the vote. The bands are counted only where the partners, spread evenly over
    /// the photons' range, would leave few in them: elsewhere the dense path is taken on the
    /// partners' count, as its vote visits the bands anyway.
    #[inline(always)]
    fn candidates(&mut self, p: &VoteParams, chunked: &Chunked, a: usize) -> usize {
        let input = chunked.input;
        let i = input.anchor[a] as usize;
        let (ti, yi) = (input.tq[i], input.yq[i]);
        let r = input.part[a];
        let half = p.half as i32;
        let partners = (r[1] - r[0] + r[3] - r[2]) as usize;
        let widest = 2 * self.band[p.half as usize] as u64 + 1;
        let even = partners as u64 * widest / (chunked.y_extent + 1);
        let fewest = p.n_bins as usize / SPARSE_COST[self.avx2 as usize];
        self.counted = partners >= fewest && (even as usize) * EVEN_MARGIN < fewest;
        if !self.counted {
            return partners;
        }
        let mut n = 0;
        for (side, lo, hi) in [(0, r[0], r[1]), (1, r[2], r[3])] {
            let spans = &mut self.spans[side];
            spans.clear();
            if !long(lo, hi) {
                n += (hi - lo) as usize;
                continue;
            }
            for (c, end, band, whole) in chunk_bands(&self.band, chunked, lo, hi, ti, half) {
                let ys = &chunked.y[c..end];
                let from = ys.partition_point(|&y| y < yi - band);
                let to = from + ys[from..].partition_point(|&y| y <= yi + band);
                if from < to {
                    spans.push(((c + from) as u32, (c + to) as u32, whole));
                    n += to - from;
                }
            }
        }
        n
    }

    /// Votes anchor `a`'s partners into the (clear) histogram and builds their triangles: next
    /// to the bins touched, which it lists (`SPARSE`), or over every bin. A long side votes
    /// the bands `candidates` kept.
    #[inline(always)]
    fn histogram<const SPARSE: bool>(&mut self, p: &VoteParams, chunked: &Chunked, a: usize) {
        let input = chunked.input;
        let nb = p.n_bins as usize;
        let pad = p.max_curv as usize + 1;
        let i = input.anchor[a] as usize;
        let (ti, yi) = (input.tq[i], input.yq[i]);
        let r = input.part[a];
        let (half, centre) = (p.half as i32, (nb / 2) as i32);
        let inv = &self.inv[..];
        let mask = inv.len() - 1;
        // The side fixes the sign of dt (before: negative), so it folds into constants. Zipped
        // slices and the masked table leave the loop without bounds checks (docs/performance.md
        // has what that saved).
        for (side, sign, lo, hi) in [(0, -1, r[0], r[1]), (1, 1, r[2], r[3])] {
            let h = &mut self.hist[side * (nb + 1)..][..nb + 1];
            let touched = &mut self.touched[side];
            let scale = half * sign;
            let mut vote = |tj: i32, yj: i32| {
                let d = ((tj - ti) * sign) as usize;
                let n = (yj - yi) * scale;
                let k = ((n as f64 * inv[d & mask] + BIAS) + ROUND).to_bits() as i32 + centre;
                if SPARSE {
                    if (k as u32) < nb as u32 {
                        if h[k as usize] == 0 {
                            touched.push(k);
                        }
                        h[k as usize] += 1;
                    }
                } else {
                    // A negative bin is a large unsigned one: both ends go to the spare bin.
                    h[(k as u32).min(nb as u32) as usize] += 1;
                }
            };
            // A short range one by one; a long one by the bands of the chunks it touches
            // (those `candidates` kept, or each chunk's up to its band's end), where in a
            // chunk at an end of the range the photons outside it are passed over by index.
            if !long(lo, hi) {
                let short = lo as usize..hi as usize;
                for (&tj, &yj) in input.tq[short.clone()].iter().zip(&input.yq[short]) {
                    vote(tj, yj);
                }
            } else if self.counted {
                for &(from, to, whole) in &self.spans[side] {
                    let band = from as usize..to as usize;
                    let rest = chunked.y[band.clone()].iter().zip(&chunked.t[band.clone()]);
                    for ((&yj, &tj), &j) in rest.zip(&chunked.index[band]) {
                        if whole || (lo..hi).contains(&j) {
                            vote(tj, yj);
                        }
                    }
                }
            } else {
                for (c, end, band, whole) in chunk_bands(&self.band, chunked, lo, hi, ti, half) {
                    let ys = &chunked.y[c..end];
                    let from = ys.partition_point(|&y| y < yi - band);
                    let rest = ys[from..].iter().zip(&chunked.t[c + from..end]);
                    for ((&yj, &tj), &j) in rest.zip(&chunked.index[c + from..end]) {
                        if yj > yi + band {
                            break;
                        }
                        if whole || (lo..hi).contains(&j) {
                            vote(tj, yj);
                        }
                    }
                }
            }
            let t = &mut self.tri[side];
            if SPARSE {
                for &k in touched.iter() {
                    // h[k] adds to tri(k - 1), 2 tri(k) and tri(k + 1).
                    let (v, m) = (h[k as usize], pad + k as usize);
                    t[m - 1] += v;
                    t[m] += 2 * v;
                    t[m + 1] += v;
                }
            } else {
                // tri(m) = h[m - 1] + 2 h[m] + h[m + 1] for m in -1..=nb, h zero outside.
                let (h0, h1, h2) = (&h[..nb - 2], &h[1..nb - 1], &h[2..nb]);
                let inner = &mut t[pad + 1..pad + nb - 1];
                for m in 0..nb - 2 {
                    inner[m] = h0[m] + 2 * h1[m] + h2[m];
                }
                t[pad - 1] = h[0];
                t[pad] = 2 * h[0] + h[1];
                t[pad + nb - 1] = h[nb - 2] + 2 * h[nb - 1];
                t[pad + nb] = h[nb - 1];
            }
        }
    }

    /// Zeroes what the sparse path's votes touched.
    #[inline(always)]
    fn reset(&mut self, p: &VoteParams) {
        let nb = p.n_bins as usize;
        let pad = p.max_curv as usize + 1;
        for side in 0..2 {
            for &k in &self.touched[side] {
                let m = pad + k as usize;
                self.hist[side * (nb + 1) + k as usize] = 0;
                self.tri[side][m - 1..=m + 1].fill(0);
            }
            self.touched[side].clear();
        }
    }

    /// Every bin of every offset until one reaches the two sides' maxima together (no offset
    /// can beat that).
    #[inline(always)]
    fn dense_peak(&self, p: &VoteParams) -> (u32, u32) {
        let nb = p.n_bins as usize;
        let pad = p.max_curv as usize + 1;
        let [t0, t1] = &self.tri;
        // By value: the maximum over references keeps a pointer and compiles to a branchy
        // scalar loop; over values it is `vpmaxud`.
        let largest = |t: &[u32]| t.iter().fold(0, |m, &x| m.max(x));
        let bound = largest(t0) + largest(t1);
        if bound < p.floor {
            return (0, 0);
        }
        // The two sides' triangles as bin `k` reads them at offset order `o`.
        let shifted = |o: u32| {
            let c = VoteParams::offset(o);
            (
                &t0[(pad as i32 - c) as usize..][..nb],
                &t1[(pad as i32 + c) as usize..][..nb],
            )
        };
        // The best score and the first offset that reaches it; its bin is looked for once,
        // after the scan, not at every offset that improves on the ones before.
        let mut best = (0u32, None);
        for o in 0..=2 * p.max_curv {
            if best.0 == bound {
                break;
            }
            let (before, after) = shifted(o);
            let sum = |k: usize| before[k] + after[k];
            let top = (0..nb).map(sum).max().unwrap_or(0);
            if top > best.0 {
                best = (top, Some(o));
            }
        }
        match best {
            (top, Some(o)) if top >= p.floor => {
                let (before, after) = shifted(o);
                (
                    top,
                    o * p.n_bins + Self::first_equal(before, after, top) as u32,
                )
            }
            _ => (0, 0),
        }
    }

    /// The first `k` with `before[k] + after[k] == top` (0 if none): eight bins at a time, the
    /// chunk tested whole so that the test vectorises, then the bin inside it.
    #[inline(always)]
    fn first_equal(before: &[u32], after: &[u32], top: u32) -> usize {
        const LANES: usize = 8;
        let hit = |k: usize| before[k] + after[k] == top;
        // Plain loops: an iterator's `find` is not inlined into the AVX2 build.
        let mut start = 0;
        while start + LANES <= before.len()
            && !(start..start + LANES).fold(false, |any, k| any | hit(k))
        {
            start += LANES;
        }
        for k in start..before.len() {
            if hit(k) {
                return k;
            }
        }
        0
    }

    /// The same scan where only the bins next to a touched one can score; they are visited in
    /// any order, so equal scores keep the smaller rank explicitly.
    #[inline(always)]
    fn sparse_peak(&self, p: &VoteParams) -> (u32, u32) {
        let nb = p.n_bins as i32;
        let pad = p.max_curv as i32 + 1;
        let [t0, t1] = &self.tri;
        let top = |side: usize| {
            self.touched[side]
                .iter()
                .flat_map(|&k| k - 1..=k + 1)
                .map(|m| self.tri[side][(pad + m) as usize])
                .max()
                .unwrap_or(0)
        };
        let (top0, top1) = (top(0), top(1));
        if top0 + top1 < p.floor {
            return (0, 0);
        }
        // The side with fewer touched bins is scanned first.
        let sides = if self.touched[0].len() <= self.touched[1].len() {
            [0, 1]
        } else {
            [1, 0]
        };
        let mut best = (0u32, 0u32);
        for o in 0..=2 * p.max_curv {
            if best.0 == top0 + top1 {
                break;
            }
            // Bin k reads tri(0, k - c) and tri(1, k + c).
            let c = VoteParams::offset(o);
            let consider = |best: &mut (u32, u32), k: i32| {
                if (0..nb).contains(&k) {
                    let s = t0[(pad + k - c) as usize] + t1[(pad + k + c) as usize];
                    let rank = o * p.n_bins + k as u32;
                    if s > best.0 || (s == best.0 && rank < best.1) {
                        *best = (s, rank);
                    }
                }
            };
            for side in sides {
                // A bin with votes on the second side alone scores at most its largest
                // triangle: once `best` beats that, or equals it from an earlier offset (a
                // lower rank), only bins with votes on both sides can win, and the first
                // side's scan has just visited every one of them.
                let alone = if side == 0 { top0 } else { top1 };
                if side == sides[1]
                    && (best.0 > alone || (best.0 == alone && best.1 < o * p.n_bins))
                {
                    break;
                }
                let shift = if side == 0 { c } else { -c };
                for &k in &self.touched[side] {
                    for m in k - 1..k + 2 {
                        consider(&mut best, m + shift);
                    }
                }
            }
        }
        p.floored(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::vote::spec::MAX_CURV;

    #[test]
    fn the_fast_anchor_equals_the_reference() {
        let mut x = 12345u64;
        let mut next = |m: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) % m
        };
        for round in 0..40 {
            let n = 50 + next(400) as usize;
            // Every other round dense enough for partner ranges past `LONG` (`Chunked`).
            let span = if round % 2 == 0 { 8000 } else { 2000 };
            let mut tq: Vec<i32> = (0..n).map(|_| next(span) as i32).collect();
            tq.sort_unstable();
            // Exact multiples of the bin edges are the hard case for the float path; a narrow
            // spread puts many partners at the edges of the chunks' range bands.
            let spread = if round % 4 < 2 { 1 << 20 } else { 1 << 11 };
            let yq: Vec<i32> = tq
                .iter()
                .map(|&t| {
                    if next(3) == 0 {
                        5000 + t / 8
                    } else {
                        next(spread) as i32
                    }
                })
                .collect();
            let p = VoteParams {
                n_bins: 2 * (16 + next(600) as u32),
                bin_width: 1 + next(if round % 2 == 0 { 64 } else { 200 }) as u32,
                half: 1024,
                min_dt: 1 + next(300) as u32,
                max_curv: next(MAX_CURV as u64 + 1) as u32,
                n_anchors: 0,
                floor: 0,
                _pad: 0,
            };
            let input = VoteInput::with_all_anchors(tq, yq, p.half, p.min_dt);
            let chunked = Chunked::new(&input);
            let mut fast = FastAnchor::new(&p);
            let mut hist = vec![0; 2 * p.n_bins as usize];
            for a in 0..n {
                anchor_histograms(&p, &input, a, &mut hist);
                let score = anchor_peak(&p, &hist).0;
                // Floors at the score and just past it (where the fast path's bound can pass
                // an anchor its score then fails), and anywhere.
                for floor in [0, score, score + 1, next(16) as u32] {
                    let p = VoteParams { floor, ..p };
                    let want = anchor_peak(&p, &hist);
                    // Both builds where the processor has AVX2.
                    for avx2 in [fast.avx2, false] {
                        fast.avx2 = avx2;
                        for scan in [Scan::Auto, Scan::Dense, Scan::Sparse] {
                            assert_eq!(
                                fast.vote_with(&p, &chunked, a, scan),
                                want,
                                "round {round}, anchor {a}, {scan:?}, AVX2 {avx2}, {p:?}"
                            );
                        }
                    }
                    fast.avx2 = avx2();
                }
            }
        }
    }

    #[test]
    fn a_track_at_the_steepest_velocity_in_the_bins_keeps_every_vote_in_whole_chunks() {
        // As the photons lie, the bands are voted chunk by chunk; with one photon far off in
        // range, the partners spread evenly would leave few in the bands, so they are counted
        // first (`candidates`), and the count's edges must be the vote's.
        let (p, input) = crate::vote::chunks::steepest_track();
        let mut far = input.clone();
        far.tq.push(far.tq[far.tq.len() - 1] + 4);
        far.yq.push(1 << 20);
        let far = VoteInput::with_all_anchors(far.tq, far.yq, p.half, p.min_dt);
        for (input, counted) in [(input, false), (far, true)] {
            let chunked = Chunked::new(&input);
            let mut fast = FastAnchor::new(&p);
            let mut hist = vec![0; 2 * p.n_bins as usize];
            for a in (0..3000).step_by(7) {
                anchor_histograms(&p, &input, a, &mut hist);
                let want = anchor_peak(&p, &hist);
                for scan in [Scan::Dense, Scan::Sparse] {
                    assert_eq!(fast.vote_with(&p, &chunked, a, scan), want, "anchor {a}");
                    assert_eq!(fast.counted, counted, "anchor {a}");
                }
            }
        }
    }

    #[test]
    fn the_floored_tail_equals_the_largest_of_all_the_votes() {
        // The trait's own `largest`: every anchor voted, then sorted.
        struct Everything;
        impl VoteBackend for Everything {
            fn name(&self) -> String {
                "everything".into()
            }
            fn vote(&self, p: &VoteParams, input: &VoteInput) -> crate::error::Result<VoteOutput> {
                CpuVote.vote(p, input)
            }
        }
        let mut x = 777u64;
        let mut next = |m: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) % m
        };
        for round in 0..12 {
            // Noise with a few tracks, so that many anchors tie on the same scores.
            let n = 500 + next(4000) as usize;
            let mut tq: Vec<i32> = (0..n).map(|_| next(40_000) as i32).collect();
            tq.sort_unstable();
            let yq: Vec<i32> = tq
                .iter()
                .map(|&t| match next(4) {
                    0 => 3000 + t / 16,
                    1 => 9000 - t / 32,
                    _ => next(12_000) as i32,
                })
                .collect();
            let p = VoteParams {
                n_bins: 64 + 2 * next(200) as u32,
                bin_width: 4,
                half: 1024,
                min_dt: 256,
                max_curv: next(5) as u32,
                n_anchors: 0,
                floor: [0, 3][round % 2],
                _pad: 0,
            };
            let input = VoteInput::with_all_anchors(tq, yq, p.half, p.min_dt);
            for k in [0, 1, 2, n / 100, n / 7, n, n + 5] {
                let (got, want) = (
                    CpuVote.largest(&p, &input, k).unwrap(),
                    Everything.largest(&p, &input, k).unwrap(),
                );
                let first = got.iter().zip(&want).position(|(a, b)| a != b);
                assert!(
                    got == want,
                    "round {round}, k {k}, {p:?}: {} and {} scores, first differing at {first:?}",
                    got.len(),
                    want.len()
                );
            }
        }
    }
}
