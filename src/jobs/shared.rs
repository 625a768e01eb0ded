//! The votes of several runs in one backend call. Each run's thread hands in its window's input
//! and waits; once every run still going is waiting, the last to arrive joins the inputs of
//! equal parameters (floors aside), votes each such batch in one call (one upload and one
//! dispatch on a GPU) under the lowest of their floors and hands every run its own part, under
//! its own floor. The kernel is per anchor, so a run's votes do not depend on its company: its
//! labels equal those of the run alone.

use std::sync::{Condvar, Mutex, MutexGuard};

use crate::error::{Error, Result};
use crate::vote::spec::{VoteBackend, VoteInput, VoteOutput, VoteParams};

pub struct Shared<'a> {
    inner: &'a dyn VoteBackend,
    state: Mutex<State>,
    ready: Condvar,
}

struct State {
    /// Runs not yet finished.
    live: usize,
    next: u64,
    waiting: Vec<(u64, VoteParams, VoteInput)>,
    done: Vec<(u64, Result<VoteOutput>)>,
}

/// Held by a run while it goes: dropped (at its end, error or not), the others stop waiting for it.
pub struct Member<'s, 'a>(&'s Shared<'a>);

impl Drop for Member<'_, '_> {
    fn drop(&mut self) {
        let mut s = self.0.lock();
        s.live -= 1;
        self.0.flush(&mut s);
    }
}

impl<'a> Shared<'a> {
    /// For `runs` runs, each of which takes a [`Shared::member`] first.
    pub fn new(inner: &'a dyn VoteBackend, runs: usize) -> Self {
        Shared {
            inner,
            state: Mutex::new(State {
                live: runs,
                next: 0,
                waiting: Vec::new(),
                done: Vec::new(),
            }),
            ready: Condvar::new(),
        }
    }

    pub fn member(&self) -> Member<'_, 'a> {
        Member(self)
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A run that panicked cannot leave the state half-changed (every change is one push
        // or one take), so a poisoned lock is still sound.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Votes everything waiting once no live run is missing.
    fn flush(&self, s: &mut State) {
        if s.waiting.is_empty() || s.waiting.len() < s.live {
            return;
        }
        let mut waiting = std::mem::take(&mut s.waiting);
        // A run's floor only hides scores it does not want: runs differing in it alone vote
        // together under the lowest, and each hides the rest of its own after.
        let unfloored = |p: &VoteParams| VoteParams { floor: 0, ..*p };
        while !waiting.is_empty() {
            let key = unfloored(&waiting[0].1);
            let (batch, rest): (Vec<_>, Vec<_>) =
                waiting.into_iter().partition(|w| unfloored(&w.1) == key);
            waiting = rest;
            let params = VoteParams {
                floor: batch.iter().map(|w| w.1.floor).min().unwrap_or(0),
                ..key
            };
            let mut joined = VoteInput::default();
            let mut counts = Vec::new();
            for (_, _, input) in &batch {
                let offset = joined.tq.len() as u32;
                joined.tq.extend_from_slice(&input.tq);
                joined.yq.extend_from_slice(&input.yq);
                joined
                    .anchor
                    .extend(input.anchor.iter().map(|a| a + offset));
                joined
                    .part
                    .extend(input.part.iter().map(|p| p.map(|v| v + offset)));
                counts.push(input.anchor.len());
            }
            match self.inner.vote(&params, &joined) {
                Ok(mut out) => {
                    // Each run's anchors are a run of the joined ones: split from the back.
                    for ((id, own, _), n) in batch.iter().zip(&counts).rev() {
                        let at = out.score.len() - n;
                        let part = VoteOutput {
                            score: out.score.split_off(at),
                            rank: out.rank.split_off(at),
                        };
                        s.done.push((*id, Ok(part.floored(own.floor))));
                    }
                }
                Err(e) => {
                    for (id, _, _) in &batch {
                        s.done.push((*id, Err(Error::new(e.to_string()))));
                    }
                }
            }
        }
        self.ready.notify_all();
    }
}

impl VoteBackend for Shared<'_> {
    fn name(&self) -> String {
        format!("{} (runs share dispatches)", self.inner.name())
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
        let mut s = self.lock();
        let id = s.next;
        s.next += 1;
        s.waiting.push((id, *params, input.clone()));
        self.flush(&mut s);
        loop {
            if let Some(k) = s.done.iter().position(|d| d.0 == id) {
                return s.done.swap_remove(k).1;
            }
            s = self.ready.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// The inner backend's own tail (the GPU's from a sample, which floors most anchors), for
    /// this run alone: the trait's would vote every anchor, shared.
    fn largest(&self, params: &VoteParams, input: &VoteInput, k: usize) -> Result<Vec<u32>> {
        self.inner.largest(params, input, k)
    }

    fn device_seconds(&self) -> Option<f64> {
        self.inner.device_seconds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vote::cpu::CpuVote;

    #[test]
    fn runs_sharing_a_call_get_the_votes_of_their_own() {
        let inputs: Vec<VoteInput> = (0..5)
            .map(|k| {
                let tq: Vec<i32> = (0..40).map(|i| i * 97 + k).collect();
                // A track on every other photon, so that some scores pass the floors below.
                let yq: Vec<i32> = (0..40)
                    .map(|i| match i % 2 {
                        0 => 2000 + 5 * i + k,
                        _ => (i * 7919 + k * 31) % 4000,
                    })
                    .collect();
                VoteInput::with_all_anchors(tq, yq, 1024, 256)
            })
            .collect();
        let params = |k: usize| VoteParams {
            n_bins: if k == 3 { 32 } else { 64 },
            bin_width: 4,
            half: 1024,
            min_dt: 256,
            max_curv: 3,
            n_anchors: 0,
            // Runs 0, 1, 2 and 4 differ in their floors alone, and share a call.
            floor: [0, 9, 5, 0, 3][k],
            _pad: 0,
        };
        let alone: Vec<VoteOutput> = (0..5)
            .map(|k| CpuVote.vote(&params(k), &inputs[k]).unwrap())
            .collect();
        // The floors hide some scores and keep others.
        for k in [1, 2, 4] {
            let all = CpuVote
                .vote(
                    &VoteParams {
                        floor: 0,
                        ..params(k)
                    },
                    &inputs[k],
                )
                .unwrap();
            assert_ne!(alone[k], all);
            assert!(alone[k].score.iter().any(|&s| s > 0));
        }
        let shared = Shared::new(&CpuVote, 5);
        let together: Vec<VoteOutput> = std::thread::scope(|sc| {
            let handles: Vec<_> = (0..5)
                .map(|k| {
                    let (shared, input) = (&shared, &inputs[k]);
                    sc.spawn(move || {
                        let _member = shared.member();
                        // Two windows each: the second call waits for the others' second.
                        let first = shared.vote(&params(k), input).unwrap();
                        assert_eq!(shared.vote(&params(k), input).unwrap(), first);
                        first
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(together, alone);
    }
}
