//! Choosing where the votes run: `auto` takes a GPU adapter when there is one and falls back to
//! the CPU with a notice; `gpu` insists.

use clap::ValueEnum;

use crate::error::Result;
use crate::gpu::GpuVote;
use crate::vote::{CpuVote, VoteBackend};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Choice {
    Auto,
    Gpu,
    Cpu,
}

/// The backend for `choice`; `notice` receives any fallback message for the user.
pub fn select(
    choice: Choice,
    adapter: Option<&str>,
    notice: &mut dyn FnMut(&str),
) -> Result<Box<dyn VoteBackend>> {
    match choice {
        Choice::Cpu => Ok(Box::new(CpuVote)),
        Choice::Gpu => Ok(Box::new(GpuVote::new(adapter)?)),
        Choice::Auto => match GpuVote::new(adapter) {
            Ok(gpu) => Ok(Box::new(gpu)),
            Err(e) => {
                notice(&format!(
                    "notice: {e}; running the votes on the CPU backend"
                ));
                Ok(Box::new(CpuVote))
            }
        },
    }
}
