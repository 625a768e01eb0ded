//! The `vbspc` command line: a thin layer over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use vbspc::backend::{self, Choice};
use vbspc::batch::{batch, summary_table};
use vbspc::bench;
use vbspc::compare::{compare, Setup};
use vbspc::error::{Error, Result};
use vbspc::extract::Config;
use vbspc::hough::HoughBackend;
use vbspc::job::{extract_file, Outputs, PassReport, Reading};
use vbspc::method::Method;
use vbspc::oc::Prediction;
use vbspc::output::{write_atomically, Trajectories};
use vbspc::score::{classify, with_trajectories, Score};
use vbspc::sim::{simulate, Scenario, Simulation};
use vbspc::study;
use vbspc::table;
use vbspc::vote::{VoteBackend, MAX_CURV};

#[derive(Parser)]
#[command(
    name = "vbspc",
    version,
    about = "Range trajectories of space debris from single-photon lidar data buried in noise"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Label every photon of a CSV (t, range) or CRD full-rate file as noise or target k.
    Extract {
        /// Photon table (CSV; `-` reads standard input) or CRD full-rate file (.frd, .fr2, .crd).
        input: PathBuf,
        /// LABELS.csv: every input row and column plus `target` (0 = noise); `-` writes standard output.
        #[arg(long, short)]
        output: PathBuf,
        /// TRAJ.json: the fitted trajectories as polynomial segments.
        #[arg(long)]
        trajectories: Option<PathBuf>,
        /// For CRD input: a copy of the file with filter flags set from the labels.
        #[arg(long)]
        crd_out: Option<PathBuf>,
        /// Count malformed CRD records as warnings instead of failing.
        #[arg(long)]
        lenient: bool,
        /// Photons per time block: a table of more than 1.5 blocks is streamed and extracted block
        /// by block (memory stays bounded; it must then be in time order); tracks keep their ids.
        #[arg(long, default_value_t = vbspc::blocks::BLOCK)]
        block_photons: usize,
        /// Print stage times.
        #[arg(long)]
        timings: bool,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Plot a labelled pass: photons coloured by target, with the fitted trajectories.
    Plot {
        /// LABELS.csv from `extract` (columns t, range, target).
        labels: PathBuf,
        /// TRAJ.json from `extract`: the fits drawn over the photons.
        #[arg(long)]
        trajectories: Option<PathBuf>,
        /// FIG.svg or FIG.png.
        #[arg(long, short)]
        output: PathBuf,
        #[arg(long, default_value = "photons by label, with the fitted trajectories")]
        title: String,
    },
    /// Simulate a pass: photons with a `truth` column, and the truth as JSON.
    Simulate {
        /// A named scene (see --list), or the Table 1 scene.
        #[arg(long, default_value = "table1")]
        preset: String,
        /// A TOML scenario file instead of a preset.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the scenario's duration (s).
        #[arg(long)]
        duration: Option<f64>,
        /// Passes to simulate (seeds on from the scenario's, one after another in the day);
        /// more than one needs a CRD output (.frd), whose filter flags are then the truth.
        #[arg(long, default_value_t = 1)]
        passes: u32,
        #[arg(long, short)]
        output: Option<PathBuf>,
        /// truth.json: the scenario with its true polynomials.
        #[arg(long)]
        truth: Option<PathBuf>,
        /// List the presets and exit.
        #[arg(long)]
        list: bool,
    },
    /// Score labels against a simulated truth (the `truth` column).
    Score {
        /// Photon CSV with a `truth` column (as `simulate` writes it).
        photons: PathBuf,
        /// LABELS.csv with a `target` column.
        labels: PathBuf,
        /// truth.json from `simulate`, for trajectory errors.
        #[arg(long)]
        truth: Option<PathBuf>,
        /// TRAJ.json from `extract`.
        #[arg(long)]
        trajectories: Option<PathBuf>,
    },
    /// Every pass of every file (CRD or photon CSV) into a folder, streamed and resumable.
    Batch {
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The output folder: NAME.PASS.labels.csv, .traj.json, .summary.json, and summary.csv.
        #[arg(long)]
        out: PathBuf,
        /// Count malformed CRD records as warnings instead of failing.
        #[arg(long)]
        lenient: bool,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Times every method and backend on the same inputs (ratios from one run), and VBSPC's
    /// cost against the pairs it votes over duration, window and noise rate.
    Bench {
        /// Runs per measurement (the median is kept).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Write bench_methods.csv, bench_scaling.csv and bench_scaling.svg/.png here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the scaling sweep (a few minutes on two cores; its largest input, 10^7
        /// photons, takes about 1.5 GB).
        #[arg(long)]
        no_scaling: bool,
        #[arg(long, value_enum, default_value = "auto")]
        backend: Choice,
        #[arg(long)]
        adapter: Option<String>,
        #[arg(long, default_value_t = 64.0)]
        hough_memory: f64,
    },
    /// A Monte Carlo sweep (SPEC.toml or a built-in: fig8a, fig8b) into a folder; resumable and
    /// shardable (--shard i/N, e.g. a Slurm job array), merged by `vbspc merge`.
    Study {
        /// The spec file; or --builtin.
        spec: Option<PathBuf>,
        #[arg(long)]
        builtin: Option<String>,
        #[arg(long)]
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
    },
    /// Joins the folders of a sharded study into exactly what one unsharded run writes.
    Merge {
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// List the GPU adapters wgpu can see.
    Devices,
    /// O-C, Hough and VBSPC (CPU and GPU) on the same simulated passes, beside the paper's Table 1.
    Compare {
        /// The scene (the paper's Table 1 conditions by default).
        #[arg(long, default_value = "table1")]
        preset: String,
        /// A TOML scenario file instead of a preset.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Runs, with seeds from the scenario's seed on.
        #[arg(long, default_value_t = 10)]
        runs: usize,
        #[arg(long)]
        seed: Option<u64>,
        /// The time bias (s) of the prediction O-C gets.
        #[arg(long, default_value_t = 0.1)]
        prediction_bias: f64,
        /// The Hough accumulator's memory budget (MiB).
        #[arg(long, default_value_t = 64.0)]
        hough_memory: f64,
        /// auto: GPU rows when an adapter exists; gpu: insist; cpu: CPU rows only.
        #[arg(long, value_enum, default_value = "auto")]
        backend: Choice,
        #[arg(long)]
        adapter: Option<String>,
        /// Also write the table as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Simulate the paper's Table 1 scene, extract and score it: the built-in example.
    Demo {
        #[arg(long, default_value = "table1")]
        preset: String,
        #[command(flatten)]
        run: RunArgs,
    },
}

#[derive(Args, Clone)]
struct RunArgs {
    /// Where the votes run; auto: a GPU adapter where wgpu finds one, a software one (lavapipe)
    /// only if named, else the CPU.
    #[arg(long, value_enum, default_value = "auto")]
    backend: Choice,
    /// GPU adapter name (substring); also WGPU_ADAPTER_NAME.
    #[arg(long)]
    adapter: Option<String>,
    /// The method: VBSPC, or a baseline (O-C residuals, parametric Hough).
    #[arg(long, value_enum, default_value = "vbspc")]
    method: MethodName,
    /// For --method oc: the prediction, PRED.csv (columns t, range; interpolated) or TRAJ.json.
    #[arg(long)]
    prediction: Option<PathBuf>,
    /// For --method hough: the accumulator's memory budget (MiB); it sets the grid resolution.
    #[arg(long, default_value_t = 64.0)]
    hough_memory: f64,
    /// Detector single-shot precision (m): the vote tolerance.
    #[arg(long, default_value_t = Config::default().jitter)]
    jitter: f64,
    /// Probability that a noise-only pass reports a target.
    #[arg(long, default_value_t = Config::default().false_alarm)]
    false_alarm: f64,
    /// Fixed search window T (s) instead of adaptive doubling; its votes alone (no track-before-detect search).
    #[arg(long)]
    window: Option<f64>,
    /// Photon pairs one vote may cost before the window stops doubling.
    #[arg(long, default_value_t = Config::default().max_pairs)]
    max_pairs: f64,
    /// Largest polynomial degree per trajectory segment.
    #[arg(long, default_value_t = Config::default().max_degree)]
    max_degree: usize,
    /// Chance probability at which a photon's vote makes it a core point.
    #[arg(long, default_value_t = Config::default().core_alpha)]
    core_alpha: f64,
    /// The first adaptive search window, in pulse periods (at least 2).
    #[arg(long, default_value_t = Config::default().min_pulses)]
    min_pulses: f64,
    /// Curvature (acceleration) offsets searched, in velocity bins (0 to 8).
    #[arg(long, default_value_t = Config::default().max_curv)]
    max_curv: u32,
    /// Most targets reported per pass.
    #[arg(long, default_value_t = Config::default().max_targets)]
    max_targets: usize,
}

impl RunArgs {
    fn config(&self) -> Result<Config> {
        let positive = |v: f64, name: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(Error::new(format!(
                    "--{name} must be a positive number, not {v}"
                )))
            }
        };
        positive(self.jitter, "jitter")?;
        if !(self.false_alarm > 0.0 && self.false_alarm < 1.0) {
            return Err(Error::new("--false-alarm must lie between 0 and 1"));
        }
        if let Some(w) = self.window {
            positive(w, "window")?;
        }
        positive(self.max_pairs, "max-pairs")?;
        if !(1..=5).contains(&self.max_degree) {
            return Err(Error::new("--max-degree must be 1 to 5"));
        }
        if !(self.core_alpha > 0.0 && self.core_alpha < 1.0) {
            return Err(Error::new("--core-alpha must lie between 0 and 1"));
        }
        // At least a pulse on each side of an anchor within the window's half.
        if !(self.min_pulses.is_finite() && self.min_pulses >= 2.0) {
            return Err(Error::new(format!(
                "--min-pulses must be a number of at least 2, not {}",
                self.min_pulses
            )));
        }
        if self.max_curv > MAX_CURV {
            return Err(Error::new(format!("--max-curv must be 0 to {MAX_CURV}")));
        }
        if self.max_targets == 0 {
            return Err(Error::new("--max-targets must be at least 1"));
        }
        Ok(Config {
            jitter: self.jitter,
            false_alarm: self.false_alarm,
            core_alpha: self.core_alpha,
            window: self.window,
            min_pulses: self.min_pulses,
            max_curv: self.max_curv,
            max_degree: self.max_degree,
            max_targets: self.max_targets,
            max_pairs: self.max_pairs,
        })
    }

    /// The backends and inputs the chosen method needs; `own` is the prediction to use for
    /// O-C when no --prediction is given (a simulated scene's).
    fn tools(&self, own: Option<Prediction>) -> Result<Tools> {
        let (adapter, choice) = (self.adapter.as_deref(), self.backend);
        let mut tools = Tools {
            vote: None,
            hough: None,
            prediction: None,
            memory: mib(self.hough_memory, "hough-memory")?,
        };
        match self.method {
            MethodName::Vbspc => tools.vote = Some(backend::select(choice, adapter, notice)?),
            MethodName::Hough => {
                tools.hough = Some(backend::select_hough(choice, adapter, notice)?)
            }
            MethodName::Oc => {
                tools.prediction = Some(match (&self.prediction, own) {
                    (Some(p), _) => Prediction::read(p)?,
                    (None, Some(p)) => p,
                    (None, None) => return Err(Error::new(
                        "--method oc needs --prediction PRED.csv (columns t, range) or TRAJ.json",
                    )),
                })
            }
        }
        Ok(tools)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MethodName {
    Vbspc,
    Oc,
    Hough,
}

/// What one method needs, owned; `method()` lends it out.
struct Tools {
    vote: Option<Box<dyn VoteBackend>>,
    hough: Option<Box<dyn HoughBackend>>,
    prediction: Option<Prediction>,
    memory: u64,
}

impl Tools {
    fn method(&self) -> Method<'_> {
        match (&self.vote, &self.hough, &self.prediction) {
            (Some(v), _, _) => Method::Vbspc(v.as_ref()),
            (_, Some(h), _) => Method::Hough {
                memory: self.memory,
                backend: h.as_ref(),
            },
            (_, _, Some(p)) => Method::Oc(p),
            _ => unreachable!("RunArgs::tools sets one"),
        }
    }
}

/// A memory size in MiB as bytes.
fn mib(v: f64, name: &str) -> Result<u64> {
    if v.is_finite() && v > 0.0 && v < 1e7 {
        Ok((v * (1u64 << 20) as f64) as u64)
    } else {
        Err(Error::new(format!(
            "--{name} must be a positive number of MiB, not {v}"
        )))
    }
}

/// Where the library's notices (a CPU fallback) go: stderr.
fn notice(m: &str) {
    eprintln!("{m}");
}

fn main() -> ExitCode {
    vbspc::gpu::quiet_headless_vulkan();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn scenario(
    preset: &str,
    file: Option<&Path>,
    seed: Option<u64>,
    duration: Option<f64>,
) -> Result<Scenario> {
    let mut sc = match file {
        Some(p) => {
            Scenario::from_toml(p, &std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?)?
        }
        None => Scenario::preset(preset).ok_or_else(|| {
            Error::new(format!(
                "no preset '{preset}'; presets: {}",
                Scenario::PRESETS.join(", ")
            ))
        })?,
    };
    if let Some(s) = seed {
        sc.seed = s;
    }
    if let Some(d) = duration {
        sc.duration = d;
    }
    sc.validate().map_err(Error::new)?;
    Ok(sc)
}

/// Simulated passes one after another in one CRD file, one pass in memory at a time.
fn simulate_crd(sc: &Scenario, passes: u32, output: &Path) -> Result<()> {
    let step = sc.duration + 60.0;
    if sc.t_start + step * passes as f64 > 86_400.0 {
        return Err(Error::new(format!(
            "{passes} passes of {} s do not fit in one day; use fewer or shorter passes",
            sc.duration
        )));
    }
    let mut photons = 0;
    write_atomically(output, |w| {
        vbspc::crd::write_header(w)?;
        for k in 0..passes {
            let pass = Scenario {
                seed: sc.seed + k as u64,
                t_start: sc.t_start + step * k as f64,
                ..sc.clone()
            };
            let sim = simulate(&pass);
            let signal: Vec<bool> = sim.truth.iter().map(|&k| k != 0).collect();
            vbspc::crd::write_pass(w, pass.t_start, &sim.photons.t, &sim.photons.range, &signal)?;
            photons += sim.photons.len();
        }
        vbspc::crd::write_footer(w)
    })?;
    eprintln!("{passes} pass(es), {photons} photons written as CRD (flags: 2 = signal, 1 = noise)");
    Ok(())
}

fn write_simulation(sim: &Simulation, path: &Path) -> Result<()> {
    let p = &sim.photons;
    table::write_columns(
        path,
        &["t", "range", "truth"],
        &[
            &|i| format!("{:.9}", p.t[i]),
            &|i| format!("{:.6}", p.range[i]),
            &|i| sim.truth[i].to_string(),
        ],
        p.len(),
    )
}

fn write_truth(sc: &Scenario, sim: &Simulation, path: &Path) -> Result<()> {
    let v = serde_json::json!({
        "scenario": sc, "t0": sc.reference_epoch(), "lam": sim.lam, "n_pulses": sim.n_pulses,
        "n_photons": sim.photons.len(), "n_signal": sim.truth.iter().filter(|&&k| k != 0).count(),
    });
    write_atomically(path, |w| {
        serde_json::to_writer_pretty(w, &v).map_err(std::io::Error::other)
    })
}

fn print_score(s: &Score) {
    println!(
        "photons {}  signal {}  recall {:.3}  precision {:.3}  accuracy {:.4}  F1 {:.3}",
        s.photons, s.signal, s.recall, s.precision, s.accuracy, s.f1
    );
    if let (Some(a), Some(b)) = (s.fit_rms_m, s.oracle_fit_rms_m) {
        println!(
            "trajectory RMS error {:.2} mm (least squares on the true signal photons: {:.2} mm)",
            a * 1e3,
            b * 1e3
        );
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Extract {
            input,
            output,
            trajectories,
            crd_out,
            lenient,
            block_photons,
            timings,
            run,
        } => {
            let cfg = run.config()?;
            let tools = run.tools(None)?;
            let method = tools.method();
            let out = Outputs {
                labels: output,
                trajectories,
                crd_out,
            };
            if block_photons == 0 {
                return Err(Error::new("--block-photons must be at least 1"));
            }
            let reading = Reading {
                lenient,
                block: block_photons,
            };
            let report = extract_file(&input, &out, &cfg, &method, reading)?;
            if report.warnings > 0 {
                eprintln!(
                    "warning: {} malformed record(s) in {} skipped (--lenient)",
                    report.warnings,
                    input.display()
                );
            }
            for PassReport {
                name,
                photons: n,
                signal: found,
                ex,
            } in &report.passes
            {
                eprintln!(
                    "{name}: {n} photons, {} target(s), {found} signal photons, {}",
                    ex.tracks.len(),
                    method.describe()
                );
                for note in &ex.notes {
                    eprintln!("  note: {note}");
                }
                if timings {
                    // One line per stage, summed over the windows the search tried.
                    let mut stages: Vec<(&str, f64, usize)> = Vec::new();
                    for &(stage, s) in &ex.timings {
                        match stages.iter_mut().find(|x| x.0 == stage) {
                            Some(x) => (x.1, x.2) = (x.1 + s, x.2 + 1),
                            None => stages.push((stage, s, 1)),
                        }
                    }
                    for (stage, s, n) in &stages {
                        eprintln!("  {stage:<20} {:9.2} ms  ({n}x)", s * 1e3);
                    }
                    let vote_s: f64 = stages.iter().filter(|x| x.0 == "vote").map(|x| x.1).sum();
                    eprintln!(
                        "  {:<20} {:.3e}  ({:.1} Mpairs/s over the vote stage)",
                        "pairs voted",
                        ex.pairs as f64,
                        ex.pairs as f64 / vote_s.max(1e-9) * 1e-6
                    );
                }
            }
            Ok(())
        }
        Command::Plot {
            labels,
            trajectories,
            output,
            title,
        } => {
            let photons = table::read_photons(&labels)?;
            let targets = table::read_targets(&labels, "target")?;
            let curves = match trajectories {
                Some(p) => vbspc::plot::curves_of(&vbspc::output::Trajectories::read(&p)?),
                None => Vec::new(),
            };
            let axes = vbspc::plot::Axes {
                title: &title,
                x: "t (s)",
                y: "range",
            };
            let svg = vbspc::plot::photons(&axes, &photons.t, &photons.range, &targets, &curves)?;
            vbspc::plot::write_as(&output, &svg)
        }
        Command::Simulate {
            preset,
            scenario: file,
            seed,
            duration,
            passes,
            output,
            truth,
            list,
        } => {
            if list {
                println!("{}", Scenario::PRESETS.join("\n"));
                return Ok(());
            }
            let sc = scenario(&preset, file.as_deref(), seed, duration)?;
            let output = output.ok_or_else(|| Error::new("simulate needs --output PHOTONS.csv"))?;
            if vbspc::crd::is_crd_path(&output) {
                return simulate_crd(&sc, passes, &output);
            }
            if passes != 1 {
                return Err(Error::new(
                    "--passes needs a CRD output (--output NIGHT.frd)",
                ));
            }
            let sim = simulate(&sc);
            write_simulation(&sim, &output)?;
            if let Some(p) = truth {
                write_truth(&sc, &sim, &p)?;
            }
            let signal = sim.truth.iter().filter(|&&k| k != 0).count();
            eprintln!(
                "{} pulses, {} photons ({signal} signal), noise {:.3} per pulse",
                sim.n_pulses,
                sim.photons.len(),
                sim.lam
            );
            Ok(())
        }
        Command::Score {
            photons,
            labels,
            truth,
            trajectories,
        } => {
            let truth_col = table::read_targets(&photons, "truth")?;
            let label_col = table::read_targets(&labels, "target")?;
            if truth_col.len() != label_col.len() {
                return Err(Error::file(
                    &labels,
                    format!(
                        "{} rows, but {} has {}",
                        label_col.len(),
                        photons.display(),
                        truth_col.len()
                    ),
                ));
            }
            let mut s = classify(&truth_col, &label_col);
            if let (Some(tp), Some(jp)) = (truth, trajectories) {
                let v: serde_json::Value = read_json(&tp)?;
                let sc: Scenario = serde_json::from_value(v["scenario"].clone())
                    .map_err(|e| Error::file(&tp, e.to_string()))?;
                let traj: Trajectories = read_json(&jp)?;
                let ph = table::read_photons(&photons)?;
                s = with_trajectories(
                    s,
                    &ph,
                    &truth_col,
                    &label_col,
                    &traj,
                    &sc.targets,
                    sc.reference_epoch(),
                );
            }
            print_score(&s);
            Ok(())
        }
        Command::Devices => {
            let all = vbspc::gpu::adapters();
            if all.is_empty() {
                println!("no GPU adapter found (install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers; a GL adapter is used only where WGPU_BACKEND names gl); --backend auto uses the CPU");
            }
            for a in all {
                println!(
                    "{} ({:?}, {:?}, driver {} {})",
                    a.name, a.device_type, a.backend, a.driver, a.driver_info
                );
            }
            Ok(())
        }
        Command::Batch {
            inputs,
            out,
            lenient,
            run,
        } => {
            let cfg = run.config()?;
            let tools = run.tools(None)?;
            let method = tools.method();
            let r = batch(&inputs, &out, &cfg, &method, lenient)?;
            print!("{}", summary_table(&r.rows));
            eprintln!(
                "{} pass(es), {} resumed from earlier runs, {}; summary in {}",
                r.rows.len(),
                r.resumed,
                method.describe(),
                out.join("summary.csv").display()
            );
            if r.warnings > 0 {
                eprintln!(
                    "warning: {} malformed record(s) skipped (--lenient)",
                    r.warnings
                );
            }
            Ok(())
        }
        Command::Study {
            spec,
            builtin,
            out,
            shard,
            backend,
            adapter,
        } => {
            let (text, path) = match (&spec, &builtin) {
                (Some(p), None) => (
                    std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?,
                    p.clone(),
                ),
                (None, Some(name)) => {
                    (study::Spec::builtin(name)?.to_string(), PathBuf::from(name))
                }
                _ => {
                    return Err(Error::new(
                        "study needs a SPEC.toml or --builtin NAME, not both",
                    ))
                }
            };
            let s = study::Spec::parse(&path, &text)?;
            let shard = study::Shard::parse(&shard).map_err(Error::new)?;
            let clock = std::time::Instant::now();
            let gpu = match backend {
                Choice::Cpu => None,
                choice => Some(backend::select(choice, adapter.as_deref(), notice)?),
            };
            let done = study::run(&s, &text, &out, shard, true, gpu.as_deref())?;
            eprintln!(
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
        Command::Merge { dirs, out } => {
            let s = study::merge(&dirs, &out)?;
            eprintln!(
                "merged {} folder(s) of a {}-point study into {}",
                dirs.len(),
                s.points(),
                out.display()
            );
            Ok(())
        }
        Command::Bench {
            runs,
            out,
            no_scaling,
            backend,
            adapter,
            hough_memory,
        } => {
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
                    vbspc::plot::write(
                        &dir.join("bench_scaling"),
                        &bench::scaling_figure(&points)?,
                    )?;
                }
            }
            Ok(())
        }
        Command::Compare {
            preset,
            scenario: file,
            runs,
            seed,
            prediction_bias,
            hough_memory,
            backend,
            adapter,
            csv,
        } => {
            let sc = scenario(&preset, file.as_deref(), seed, None)?;
            if runs == 0 {
                return Err(Error::new("--runs must be at least 1"));
            }
            if !prediction_bias.is_finite() {
                return Err(Error::new("--prediction-bias must be a number of seconds"));
            }
            let gpu = backend::gpu_for(backend, adapter.as_deref(), notice)?;
            let setup = Setup {
                runs,
                bias: prediction_bias,
                memory: mib(hough_memory, "hough-memory")?,
                gpu,
            };
            let c = compare(&sc, &Config::default(), &setup)?;
            print!("{}", c.table());
            if let Some(p) = csv {
                write_atomically(&p, |w| w.write_all(c.csv().as_bytes()))?;
            }
            Ok(())
        }
        Command::Demo { preset, run } => {
            let cfg = run.config()?;
            let sc = scenario(&preset, None, None, None)?;
            let own = Prediction::sampled(sc.t_start, sc.t_start + sc.duration, |t| {
                sc.prediction(t).unwrap_or(0.0)
            });
            let tools = run.tools(Some(own))?;
            let method = tools.method();
            let sim = simulate(&sc);
            println!(
                "scene '{preset}': {} Hz for {} s, P_s {}, noise {:.2} photons per pulse: {} photons ({} signal)",
                sc.rep_rate,
                sc.duration,
                sc.ps,
                sim.lam,
                sim.photons.len(),
                sim.truth.iter().filter(|&&k| k != 0).count()
            );
            let clock = std::time::Instant::now();
            let ex = method.run(&sim.photons, &cfg)?;
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            println!(
                "{}: {} target(s) in {ms:.1} ms, search window T = {}",
                method.describe(),
                ex.tracks.len(),
                ex.window.map_or("-".into(), |w| format!("{w:.2} s"))
            );
            for note in &ex.notes {
                println!("note: {note}");
            }
            let traj = Trajectories::from_tracks(&ex.tracks, 1);
            let s = with_trajectories(
                classify(&sim.truth, &ex.labels),
                &sim.photons,
                &sim.truth,
                &ex.labels,
                &traj,
                &sc.targets,
                sc.reference_epoch(),
            );
            print_score(&s);
            Ok(())
        }
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::at(path, e.line(), None, e.to_string()))
}
