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
