//! What several commands share: the run options (method, backend, detector knobs), the tools
//! a method needs, and the scene of a preset or a scenario file.

use std::path::{Path, PathBuf};

use clap::Args;

use vbspc::backend::{self, Choice};
use vbspc::baselines::hough::spec::HoughBackend;
use vbspc::baselines::oc::Prediction;
use vbspc::config::Config;
use vbspc::error::{Error, Result};
use vbspc::extract::search::Finish;
use vbspc::method::Method;
use vbspc::sim::scenario::Scenario;
use vbspc::vote::spec::VoteBackend;

#[derive(Args, Clone)]
pub struct RunArgs {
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
    /// For --method oc and hough: hand the baseline's candidates to VBSPC's growth,
    /// significance test, polish and labels, instead of taking their photons as the paper does.
    #[arg(long)]
    refine: bool,
    /// Detector single-shot precision (m): the vote tolerance. A sparse pass over a wide gate
    /// (searched by photon triples) is also searched at five times it, the more likely result
    /// kept.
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
    /// Largest range-model degree of a track's pieces while it grows (an orbit's written curve may take more)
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
    pub fn config(&self) -> Result<Config> {
        let cfg = Config {
            jitter: self.jitter,
            false_alarm: self.false_alarm,
            core_alpha: self.core_alpha,
            window: self.window,
            min_pulses: self.min_pulses,
            max_curv: self.max_curv,
            max_degree: self.max_degree,
            max_targets: self.max_targets,
            max_pairs: self.max_pairs,
        };
        cfg.validate().map_err(Error::as_usage)?;
        Ok(cfg)
    }

    /// The backends and inputs the chosen method needs; `own` is the prediction to use for
    /// O-C when no --prediction is given (a simulated scene's).
    pub fn tools(&self, own: Option<Prediction>) -> Result<Tools> {
        let (adapter, choice) = (self.adapter.as_deref(), self.backend);
        let mut tools = Tools {
            vote: None,
            hough: None,
            prediction: None,
            memory: mib(self.hough_memory, "hough-memory")?,
            finish: if self.refine {
                Finish::Refined
            } else {
                Finish::Published
            },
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
                    (None, None) => return Err(Error::usage(
                        "--method oc needs --prediction PRED.csv (columns t, range) or TRAJ.json",
                    )),
                })
            }
        }
        Ok(tools)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodName {
    Vbspc,
    Oc,
    Hough,
}

/// What one method needs, owned; `method()` lends it out.
pub struct Tools {
    vote: Option<Box<dyn VoteBackend>>,
    hough: Option<Box<dyn HoughBackend>>,
    prediction: Option<Prediction>,
    memory: u64,
    finish: Finish,
}

impl Tools {
    pub fn method(&self) -> Method<'_> {
        match (&self.vote, &self.hough, &self.prediction) {
            (Some(v), _, _) => Method::Vbspc(v.as_ref()),
            (_, Some(h), _) => Method::Hough {
                memory: self.memory,
                backend: h.as_ref(),
                finish: self.finish,
            },
            (_, _, Some(p)) => Method::Oc {
                prediction: p,
                finish: self.finish,
            },
            _ => unreachable!("RunArgs::tools sets one"),
        }
    }
}

/// A memory size in MiB as bytes, at most what the machine has available.
pub fn mib(v: f64, name: &str) -> Result<u64> {
    if !(v.is_finite() && v > 0.0 && v < 1e7) {
        return Err(Error::usage(format!(
            "--{name} must be a positive number of MiB, not {v}"
        )));
    }
    let bytes = (v * (1u64 << 20) as f64) as u64;
    match available_memory() {
        Some(free) if bytes > free => Err(Error::usage(format!(
            "--{name} {v} MiB is more than this machine has available ({} MiB)",
            free >> 20
        ))),
        _ => Ok(bytes),
    }
}

/// The memory the kernel says is available to a new allocation (Linux's `MemAvailable`), where
/// it says.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib << 10)
}

/// Where the library's notices (a CPU fallback) go: stderr.
pub fn notice(m: &str) {
    crate::cli::say!("{m}");
}

pub fn scenario(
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
            Error::usage(format!(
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

/// Normal-point options, shared by `extract` and `batch`.
#[derive(Args, Clone)]
pub struct NpArgs {
    /// Normal-point bin length (s) instead of the ILRS length for the target's altitude.
    #[arg(long)]
    np_bin: Option<f64>,
    /// Fewest returns a normal point takes (the ILRS minimum: 3 at night, 6 by day).
    #[arg(long, default_value_t = 3)]
    np_min: usize,
}

impl NpArgs {
    pub fn settings(&self) -> Result<vbspc::products::normal_points::NpSettings> {
        if let Some(b) = self.np_bin {
            if !(b.is_finite() && b > 0.0 && b <= 86_400.0) {
                return Err(Error::usage(format!(
                    "--np-bin {b}: a bin length is a positive number of seconds, at most a day"
                )));
            }
        }
        if self.np_min == 0 {
            return Err(Error::usage("--np-min must be at least 1"));
        }
        Ok(vbspc::products::normal_points::NpSettings {
            bin: self.np_bin,
            min_returns: self.np_min,
        })
    }
}
