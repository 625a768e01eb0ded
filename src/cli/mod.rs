//! The commands, one file each; `args` holds the options several share.

pub mod args;
pub mod batch;
pub mod bench;
pub mod compare;
pub mod demo;
pub mod devices;
pub mod extract;
pub mod merge;
pub mod plot;
pub mod score;
pub mod simulate;
pub mod study;

use std::sync::atomic::{AtomicBool, Ordering};

/// `-q`: whether notices are silenced.
static QUIET: AtomicBool = AtomicBool::new(false);

pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A notice on standard error, unless `-q`.
macro_rules! say {
    ($($arg:tt)*) => {
        if !$crate::cli::quiet() {
            eprintln!($($arg)*);
        }
    };
}
pub(crate) use say;

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    #[test]
    fn every_option_of_every_command_says_what_it_is() {
        let cli = crate::Cli::command();
        let mut missing = Vec::new();
        for cmd in cli.get_subcommands() {
            for arg in cmd.get_arguments() {
                let builtin = ["help", "version"].contains(&arg.get_id().as_str());
                if !builtin && arg.get_help().is_none() && arg.get_long_help().is_none() {
                    missing.push(format!("{} {}", cmd.get_name(), arg.get_id()));
                }
            }
        }
        assert!(missing.is_empty(), "options without help text: {missing:?}");
    }
}
