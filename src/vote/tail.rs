//! The `k` largest scores of a window's votes, as the null model's threshold needs them, with
//! most anchors' peak search spared: a score under the `k`-th largest found so far (by any
//! thread) cannot be among the `k` largest, so it serves as the anchors' floor
//! (`VoteParams::floor`). A backend that votes whole batches (the GPU) takes its floor from a
//! sample instead (`sampled`), with the same result.

use rayon::prelude::*;

use crate::error::Result;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicU32, Ordering};

/// The `k` largest of `anchors` anchors' scores, largest first (zeros where fewer than `k` reach
/// `floor`): `vote(state, floor, a)` is anchor `a`'s score, exact where it reaches `floor`, and
/// `state()` each thread's scratch for it.
pub(crate) fn largest<S: Send>(
    anchors: usize,
    floor: u32,
    k: usize,
    state: impl Fn() -> S + Sync,
    vote: impl Fn(&mut S, u32, usize) -> u32 + Sync,
) -> Vec<u32> {
    if k == 0 {
        return Vec::new();
    }
    let least = floor;
    let floor = AtomicU32::new(least);
    let tail = |mut heap: BinaryHeap<Reverse<u32>>, s: u32| {
        if heap.len() < k {
            heap.push(Reverse(s));
        } else if heap.peek().is_some_and(|m| s > m.0) {
            heap.pop();
            heap.push(Reverse(s));
        }
        if heap.len() == k {
            // Equal to the k-th is not above it: the floor is one more.
            floor.fetch_max(heap.peek().map_or(0, |m| m.0 + 1), Ordering::Relaxed);
        }
        heap
    };
    let heap = (0..anchors)
        .into_par_iter()
        .fold(
            || (state(), BinaryHeap::with_capacity(k + 1)),
            |(mut scratch, heap), a| {
                let now = floor.load(Ordering::Relaxed);
                let s = vote(&mut scratch, now, a);
                let heap = if s >= now { tail(heap, s) } else { heap };
                (scratch, heap)
            },
        )
        .map(|(_, heap)| heap)
        .reduce(BinaryHeap::new, |a, b| {
            b.into_iter().fold(a, |h, s| tail(h, s.0))
        });
    let mut score: Vec<u32> = heap.into_iter().map(|s| s.0).collect();
    score.sort_unstable_by(|a, b| b.cmp(a));
    // Fewer than `k` kept: the floor never rose, so the rest lay under `least`.
    score.resize(k.min(anchors), 0);
    score
}

/// Anchors to one in the sample whose tail sets the floor of the rest (`sampled`): the sample
/// costs `1 / STRIDE` of an unfloored vote.
pub(crate) const STRIDE: usize = 8;

/// The same `k` largest as `largest`, by whole batches of anchors at once, as a backend that
/// votes many anchors in one dispatch (the GPU) needs them: a sample of every `STRIDE`-th
/// anchor is voted at `floor`; its score at rank `E + 3 sqrt(E)`, where `E = k |sample| /
/// anchors` is the rank the whole's `k`-th largest takes in the sample on average (three
/// standard deviations of that count deeper), gives the floor the rest are voted at. Where fewer than `k` scores
/// reach it (a sample's tail above the whole's, which the margin makes rare), the rest are
/// voted again at `floor`. Scores at or above the floor used are exact, so the `k` largest are
/// the same whatever the sample. `vote(anchors, floor)` scores the listed anchors (`0` below
/// `floor`).
pub(crate) fn sampled(
    anchors: usize,
    floor: u32,
    k: usize,
    mut vote: impl FnMut(&[u32], u32) -> Result<Vec<u32>>,
) -> Result<Vec<u32>> {
    let k = k.min(anchors);
    if k == 0 {
        return Ok(Vec::new());
    }
    let (sample, rest): (Vec<u32>, Vec<u32>) =
        (0..anchors as u32).partition(|&a| (a as usize).is_multiple_of(STRIDE));
    let mut scores = vote(&sample, floor)?;
    let expected = k as f64 * sample.len() as f64 / anchors as f64;
    let rank = (expected + 3.0 * expected.sqrt()).ceil() as usize;
    let guess = if rank <= scores.len() {
        let mut sorted = scores.clone();
        let (_, &mut at, _) = sorted.select_nth_unstable_by(rank - 1, |a, b| b.cmp(a));
        at.max(floor)
    } else {
        floor
    };
    let mut others = vote(&rest, guess)?;
    if guess > floor
        && scores
            .iter()
            .chain(&others)
            .filter(|&&s| s >= guess)
            .count()
            < k
    {
        others = vote(&rest, floor)?;
    }
    scores.extend(others);
    scores.sort_unstable_by(|a, b| b.cmp(a));
    scores.truncate(k);
    Ok(scores)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_sampled_tail_equals_the_running_tail_and_every_score_sorted() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(41);
        for round in 0..60 {
            let n = rng.gen_range(1..3000);
            // Ties on a few small scores, as noise votes give; every third round the sample's
            // anchors score highest, so that its tail lies above the whole's and the rest are
            // voted again.
            let score: Vec<u32> = (0..n)
                .map(|a: usize| match round % 3 {
                    0 if a.is_multiple_of(STRIDE) => rng.gen_range(6..9),
                    0 => rng.gen_range(0..6),
                    _ => rng.gen_range(0..8),
                })
                .collect();
            let floor = [0, 2, 5][round % 3];
            let at = |a: usize, floor: u32| if score[a] >= floor { score[a] } else { 0 };
            for k in [0, 1, 2, n / 100, n / 10, n / 5, n, n + 3] {
                let mut want: Vec<u32> = (0..n).map(|a| at(a, floor)).collect();
                want.sort_unstable_by(|a, b| b.cmp(a));
                want.truncate(k);
                let running = largest(n, floor, k, || (), |_, f, a| at(a, f));
                let batches = sampled(n, floor, k, |which, f| {
                    Ok(which.iter().map(|&a| at(a as usize, f)).collect())
                })
                .unwrap();
                assert_eq!(running, want, "round {round}, n {n}, k {k}: running");
                assert_eq!(batches, want, "round {round}, n {n}, k {k}: sampled");
            }
        }
    }
}
