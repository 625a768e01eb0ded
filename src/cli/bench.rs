//! `vbspc bench`: times every method and backend on the same inputs (ratios from one run), and VBSPC's

use std::path::PathBuf;

use clap::Args;

use vbspc::backend::{self, Choice};
use vbspc::error::{Error, Result};
use vbspc::io::output::write_atomically;
use vbspc::jobs::bench;

use crate::cli::args::{mib, notice};

#[derive(Args)]
pub struct BenchArgs {
    /// Runs per measurement (the median is kept).
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Write bench_methods.csv, bench_scaling.csv and bench_scaling.svg/.png here.
    #[arg(long, short = 'o', visible_alias = "output")]
    out: Option<PathBuf>,
    /// Skip the scaling sweep (a few minutes on two cores; its largest input, 10^7
    /// photons, takes about 1.5 GB).
    #[arg(long)]
    no_scaling: bool,
    /// auto: GPU rows where an adapter exists (a software one too); gpu: insist; cpu: CPU rows only.
    #[arg(long, value_enum, default_value = "auto")]
    backend: Choice,
    /// Prefer the GPU adapter whose name contains this (case-insensitive).
    #[arg(long)]
    adapter: Option<String>,
    /// The Hough accumulator's memory budget (MiB); it sets the grid resolution.
    #[arg(long, default_value_t = 64.0)]
    hough_memory: f64,
}

pub fn run(args: BenchArgs) -> Result<()> {
    let BenchArgs {
        runs,
        out,
        no_scaling,
        backend,
        adapter,
        hough_memory,
    } = args;
    let gpu = backend::gpu_for(backend, adapter.as_deref(), notice)?;
    let memory = mib(hough_memory, "hough-memory")?;
    let rows = bench::methods(runs, gpu.as_ref(), memory)?;
    print!("{}", bench::methods_table(&rows));
    let points = if no_scaling {
        Vec::new()
    } else {
        let p = bench::scaling(runs)?;
        print!("{}", bench::scaling_csv(&p));
        p
    };
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let write = |name: &str, text: String| {
            write_atomically(&dir.join(name), |w| w.write_all(text.as_bytes()))
        };
        write("bench_methods.csv", bench::methods_csv(&rows))?;
        if !points.is_empty() {
            write("bench_scaling.csv", bench::scaling_csv(&points))?;
            vbspc::plot::write(&dir.join("bench_scaling"), &bench::scaling_figure(&points)?)?;
        }
    }
    Ok(())
}
