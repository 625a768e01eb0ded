//! Choosing where the votes run: `auto` takes a GPU adapter when there is one and falls back to
//! the CPU with a notice.

use clap::ValueEnum;

use crate::error::Result;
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
    _adapter: Option<&str>,
    notice: &mut dyn FnMut(&str),
) -> Result<Box<dyn VoteBackend>> {
    match choice {
        Choice::Cpu => Ok(Box::new(CpuVote)),
        Choice::Auto | Choice::Gpu => {
            notice("notice: the GPU backend is not built yet; using the CPU backend");
            Ok(Box::new(CpuVote))
        }
    }
}
