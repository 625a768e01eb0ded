//! Whole jobs over the library: one file (`job`), long tables in time blocks (`blocks`), nights
//! of files (`batch`), Monte Carlo studies (`study`, runs sharing GPU dispatches in `shared`),
//! benchmarks (`bench`) and the baselines beside the paper (`compare`).

pub mod batch;
pub mod bench;
pub mod blocks;
pub mod compare;
pub mod job;
pub mod progress;
pub mod report;
pub mod shared;
pub mod study;
