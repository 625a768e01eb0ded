//! The `vbspc` command line: parses the arguments and hands each command to its file in `cli/`,
//! a thin layer over the library.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "vbspc",
    version,
    about = "Range trajectories of space debris from single-photon lidar data buried in noise"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print no notices (the CPU fallback, per-pass summaries, progress); errors and warnings
    /// still go to standard error.
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Label every photon of a CSV (t, range) or CRD full-rate file as noise or target k.
    Extract(cli::extract::ExtractArgs),
    /// Plot a labelled pass: photons coloured by target, with the fitted trajectories.
    Plot(cli::plot::PlotArgs),
    /// Simulate a pass: photons with a `truth` column, and the truth as JSON.
    Simulate(cli::simulate::SimulateArgs),
    /// Score labels against a simulated truth (the `truth` column) or a CRD file's station flags.
    Score(cli::score::ScoreArgs),
    /// Every pass of every file (CRD or photon CSV) into a folder, streamed and resumable.
    Batch(cli::batch::BatchArgs),
    /// Times every method and backend on the same inputs (ratios from one run), and VBSPC's
    /// cost against the pairs it votes over duration, window and noise rate.
    Bench(cli::bench::BenchArgs),
    /// A Monte Carlo sweep (SPEC.toml or a built-in: fig8a, fig8b) into a folder; resumable and
    /// shardable (--shard i/N, e.g. a Slurm job array), merged by `vbspc merge`.
    Study(cli::study::StudyArgs),
    /// Joins the folders of a sharded study or batch into exactly what one unsharded run writes.
    Merge(cli::merge::MergeArgs),
    /// List the GPU adapters wgpu can see.
    Devices,
    /// O-C, Hough and VBSPC (CPU and GPU) on the same simulated passes, beside the paper's Table 1.
    Compare(cli::compare::CompareArgs),
    /// Simulate the paper's Table 1 scene, extract and score it: the built-in example.
    Demo(cli::demo::DemoArgs),
}

/// Exit status: 0 success, 1 an error in the data or at run time, 2 a usage error (clap's own
/// included). A closed pipe (`vbspc ... | head`) ends the program quietly, as it does any
/// filter: SIGPIPE's default action, which Rust's runtime sets aside, is restored.
fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: called first, before any thread exists; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    vbspc::gpu::quiet_headless_vulkan();
    let cli = Cli::parse();
    cli::set_quiet(cli.quiet);
    vbspc::jobs::progress::hide(cli.quiet);
    let result = match cli.command {
        Command::Extract(a) => cli::extract::run(a),
        Command::Plot(a) => cli::plot::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Score(a) => cli::score::run(a),
        Command::Batch(a) => cli::batch::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Study(a) => cli::study::run(a),
        Command::Merge(a) => cli::merge::run(a),
        Command::Devices => cli::devices::run(),
        Command::Compare(a) => cli::compare::run(a),
        Command::Demo(a) => cli::demo::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.usage { 2 } else { 1 })
        }
    }
}
