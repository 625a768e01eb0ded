//! `vbspc study`: a Monte Carlo sweep (SPEC.toml or a built-in: fig8a, fig8b) into a folder; resumable and

use std::path::PathBuf;

use clap::Args;

use vbspc::backend::{self, Choice};
use vbspc::error::{Error, Result};
use vbspc::jobs::study;

use crate::cli::args::notice;

#[derive(Args)]
pub struct StudyArgs {
    /// The spec file; or --builtin.
    spec: Option<PathBuf>,
    /// A built-in spec instead of a file: fig8a (accuracy against T) or fig8b (against P_s at
    /// -10, -20 and -30 dB).
    #[arg(long)]
    builtin: Option<String>,
    /// The study's folder: runs.csv, summary.csv, times.csv and the figures; a rerun resumes.
    #[arg(long, short = 'o', visible_alias = "output")]
    out: PathBuf,
    /// Run only the i-th of N deterministic slices of the runs.
    #[arg(long, default_value = "0/1")]
    shard: String,
    /// cpu: the runs of a point in parallel on the CPU; gpu: up to 16 runs of a point in
    /// each GPU dispatch; auto: the GPU where there is one (a software one only if named).
    /// The files are the same.
    #[arg(long, value_enum, default_value_t = Choice::Cpu)]
    backend: Choice,
    /// Prefer the GPU adapter whose name contains this (case-insensitive).
    #[arg(long)]
    adapter: Option<String>,
    /// Runs a point, instead of the spec's.
    #[arg(long)]
    runs: Option<usize>,
    /// Points of the first sweep, resampled over its span (log-spaced over a decade or more).
    #[arg(long)]
    points: Option<usize>,
}

pub fn run(args: StudyArgs) -> Result<()> {
    let StudyArgs {
        spec,
        builtin,
        out,
        shard,
        backend,
        adapter,
        runs,
        points,
    } = args;
    let (text, path) = match (&spec, &builtin) {
        (Some(p), None) => (
            std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?,
            p.clone(),
        ),
        (None, Some(name)) => (study::Spec::builtin(name)?.to_string(), PathBuf::from(name)),
        _ => {
            return Err(Error::usage(
                "study needs a SPEC.toml or --builtin NAME, not both",
            ))
        }
    };
    let text = if runs.is_some() || points.is_some() {
        study::Spec::resized(&text, runs, points).map_err(|m| Error::file(&path, m).as_usage())?
    } else {
        text
    };
    let s = study::Spec::parse(&path, &text)?;
    let shard = study::Shard::parse(&shard).map_err(Error::usage)?;
    let clock = std::time::Instant::now();
    let gpu = match backend {
        Choice::Cpu => None,
        choice => Some(backend::select(choice, adapter.as_deref(), notice)?),
    };
    let done = study::run(&s, &text, &out, shard, true, gpu.as_deref())?;
    crate::cli::say!(
        "{} point(s) x {} run(s), shard {}/{}: {done} point part(s) run in {:.1} s, the rest already complete; {}",
        s.points(),
        s.runs,
        shard.index,
        shard.count,
        clock.elapsed().as_secs_f64(),
        out.join("summary.csv").display()
    );
    Ok(())
}
