//! The `k` largest scores of a window's votes, as the null model's threshold needs them, with
//! most anchors' peak search spared: a score under the `k`-th largest found so far (by any
//! thread) cannot be among the `k` largest, so it serves as the anchors' floor
//! (`VoteParams::floor`).

use rayon::prelude::*;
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
