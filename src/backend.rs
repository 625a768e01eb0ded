//! Choosing where the votes run: `auto` takes a GPU adapter when there is one and falls back to
//! the CPU with a notice, at start-up or at the first GPU error; `gpu` insists, so its errors
//! stop the run. For a run's votes `auto` also passes over a software adapter that nobody named
//! (lavapipe, where Mesa's Vulkan driver is installed and no GPU is): on the same cores it is
//! far slower than the CPU backend, with the same votes.

use std::sync::atomic::{AtomicBool, Ordering};

use clap::ValueEnum;

use crate::baselines::hough::cpu::CpuHough;
use crate::baselines::hough::gpu::GpuHough;
use crate::baselines::hough::spec::HoughBackend;
use crate::error::Result;
use crate::gpu::Gpu;
use crate::vote::cpu::CpuVote;
use crate::vote::gpu::GpuVote;
use crate::vote::spec::{VoteBackend, VoteInput, VoteOutput, VoteParams};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Choice {
    Auto,
    Gpu,
    Cpu,
}

/// The vote backend for `choice`; `notice` tells the user of any fallback to the CPU.
pub fn select(
    choice: Choice,
    adapter: Option<&str>,
    notice: fn(&str),
) -> Result<Box<dyn VoteBackend>> {
    open(
        choice,
        adapter,
        notice,
        |gpu, auto| {
            let gpu = GpuVote::on(gpu)?;
            Ok(if auto {
                Box::new(Fallback::new(gpu, notice)) as Box<dyn VoteBackend>
            } else {
                Box::new(gpu)
            })
        },
        || Box::new(CpuVote),
    )
}

/// The Hough accumulator's backend for `choice`. A GPU error mid-run is an error here (the
/// baseline is for comparisons, which should not silently change device).
pub fn select_hough(
    choice: Choice,
    adapter: Option<&str>,
    notice: fn(&str),
) -> Result<Box<dyn HoughBackend>> {
    open(
        choice,
        adapter,
        notice,
        |gpu, _| Ok(Box::new(GpuHough::on(gpu)?) as Box<dyn HoughBackend>),
        || Box::new(CpuHough),
    )
}

/// The device for `choice`: none for `cpu`, required for `gpu`, and for `auto` the adapter if
/// there is one (else a notice, and the CPU), even a software one: `bench` and `compare`, which
/// time the backends against each other, take it as they find it.
pub fn gpu_for(choice: Choice, adapter: Option<&str>, notice: fn(&str)) -> Result<Option<Gpu>> {
    match choice {
        Choice::Cpu => Ok(None),
        Choice::Gpu => Gpu::new(adapter).map(Some),
        Choice::Auto => Ok(Gpu::new(adapter)
            .map_err(|e| notice(&format!("notice: {e}; running on the CPU backend")))
            .ok()),
    }
}

fn open<T>(
    choice: Choice,
    adapter: Option<&str>,
    notice: fn(&str),
    gpu: impl FnOnce(Gpu, bool) -> Result<T>,
    cpu: impl FnOnce() -> T,
) -> Result<T> {
    let auto = choice == Choice::Auto;
    match gpu_for(choice, adapter, notice)? {
        None => Ok(cpu()),
        Some(g) if auto && g.software_by_default() => {
            notice(&format!(
                "notice: the GPU adapter '{}' renders in software, slower than the CPU \
                 backend; running on the CPU backend (--backend gpu or --adapter NAME runs it)",
                g.adapter().name
            ));
            Ok(cpu())
        }
        Some(g) => match gpu(g, auto) {
            Err(e) if auto => {
                notice(&format!("notice: {e}; running on the CPU backend"));
                Ok(cpu())
            }
            r => r,
        },
    }
}

/// A backend that hands over to the CPU for good at its first error (device loss, out of
/// memory, a hung dispatch): the CPU twin gives the identical votes, so the answer is unchanged.
pub struct Fallback<P> {
    primary: P,
    failed: AtomicBool,
    notice: fn(&str),
}

impl<P: VoteBackend> Fallback<P> {
    pub fn new(primary: P, notice: fn(&str)) -> Self {
        Fallback {
            primary,
            failed: AtomicBool::new(false),
            notice,
        }
    }
}

impl<P: VoteBackend> Fallback<P> {
    /// `primary`'s answer until it first fails, then (and from then on) the CPU's.
    fn either<T>(
        &self,
        primary: impl FnOnce(&P) -> Result<T>,
        cpu: impl FnOnce() -> Result<T>,
    ) -> Result<T> {
        if !self.failed.load(Ordering::Relaxed) {
            match primary(&self.primary) {
                Ok(out) => return Ok(out),
                Err(e) => {
                    self.failed.store(true, Ordering::Relaxed);
                    (self.notice)(&format!(
                        "notice: {e}; running this and all later votes on the CPU backend"
                    ));
                }
            }
        }
        cpu()
    }
}

impl<P: VoteBackend> VoteBackend for Fallback<P> {
    fn name(&self) -> String {
        if self.failed.load(Ordering::Relaxed) {
            format!("cpu (after {} failed)", self.primary.name())
        } else {
            self.primary.name()
        }
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
        self.either(|p| p.vote(params, input), || CpuVote.vote(params, input))
    }

    /// The primary's own tail (the GPU's from a sample), not the trait's every score sorted.
    fn largest(&self, params: &VoteParams, input: &VoteInput, k: usize) -> Result<Vec<u32>> {
        self.either(
            |p| p.largest(params, input, k),
            || CpuVote.largest(params, input, k),
        )
    }

    fn device_seconds(&self) -> Option<f64> {
        self.primary.device_seconds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use std::sync::atomic::AtomicUsize;

    /// A device that fails on its second vote.
    struct Flaky(AtomicUsize);

    impl VoteBackend for Flaky {
        fn name(&self) -> String {
            "flaky".into()
        }
        fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
            if self.0.fetch_add(1, Ordering::Relaxed) == 1 {
                return Err(Error::new("the GPU device was lost (test)"));
            }
            CpuVote.vote(params, input)
        }
    }

    static NOTICES: AtomicUsize = AtomicUsize::new(0);

    #[test]
    fn a_failing_device_hands_over_to_the_cpu_once_with_the_same_votes() {
        let params = VoteParams {
            n_bins: 64,
            bin_width: 2,
            half: 1024,
            min_dt: 256,
            max_curv: 2,
            n_anchors: 0,
            floor: 0,
            _pad: 0,
        };
        let tq: Vec<i32> = (0..200).map(|i| i * 37).collect();
        let yq: Vec<i32> = (0..200).map(|i| (i * 7919) % 500 + i).collect();
        let anchor: Vec<u32> = (0..200).collect();
        let part = crate::vote::spec::partner_ranges(&tq, &anchor, params.half, params.min_dt);
        let input = VoteInput {
            tq,
            yq,
            anchor,
            part,
        };
        let want = CpuVote.vote(&params, &input).unwrap();
        let f = Fallback::new(Flaky(AtomicUsize::new(0)), |m| {
            assert!(m.contains("device was lost"), "{m}");
            NOTICES.fetch_add(1, Ordering::Relaxed);
        });
        // The tail as well: the device's first, the CPU's once the device has failed.
        let tail = CpuVote.largest(&params, &input, 7).unwrap();
        for _ in 0..2 {
            assert_eq!(f.largest(&params, &input, 7).unwrap(), tail);
        }
        for _ in 0..3 {
            assert_eq!(f.vote(&params, &input).unwrap(), want);
        }
        assert_eq!(NOTICES.load(Ordering::Relaxed), 1);
        assert_eq!(f.name(), "cpu (after flaky failed)");
    }
}
