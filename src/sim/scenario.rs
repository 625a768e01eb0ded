//! A scenario: the scene a simulation draws from, the built-in ones by name, its TOML form and its
//! validation.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::fit::horner;

/// How the range gate moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GateMode {
    /// `[gate_start, gate_start + gate]` at every pulse.
    #[default]
    Fixed,
    /// Centred on the prediction P(t) = R_1(t + time_bias) + range_bias, as a station tracks.
    Tracking,
}

/// One simulated pass. Missing TOML keys take the `table1` values.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub seed: u64,
    /// Laser repetition rate f (Hz).
    pub rep_rate: f64,
    /// Observation length T_d (s).
    pub duration: f64,
    /// Epoch of the first pulse (s).
    pub t_start: f64,
    /// Polynomial reference epoch; `None` = mid-pass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t0: Option<f64>,
    /// Per-pulse detection probability of each target.
    pub ps: f64,
    /// Signal-to-noise of the photon counts (dB); sets `lam` when `lam` is absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snr_db: Option<f64>,
    /// Mean noise photons per pulse; overrides `snr_db`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lam: Option<f64>,
    /// Gate width (m).
    pub gate: f64,
    /// Lower edge of a fixed gate (m).
    pub gate_start: f64,
    pub gate_mode: GateMode,
    /// Prediction time bias (s), tracking gate only.
    pub time_bias: f64,
    /// Prediction range bias (m), tracking gate only.
    pub range_bias: f64,
    /// One-sigma range jitter of a signal photon (m).
    pub jitter: f64,
    /// Each target's range polynomial, coefficients in powers of (t - t0).
    pub targets: Vec<Vec<f64>>,
    /// Prediction polynomial for a tracking gate with no targets.
    pub pred_poly: Vec<f64>,
    /// Keep only the first (smallest-range) photon of each pulse.
    pub single_stop: bool,
    /// Detector dead time as a range span (m); 0 = none.
    pub dead_time_m: f64,
}

impl Default for Scenario {
    /// The paper's Table 1 scene.
    fn default() -> Self {
        Scenario {
            seed: 1,
            rep_rate: 50.0,
            duration: 20.0,
            t_start: 0.0,
            t0: None,
            ps: 0.10,
            snr_db: Some(-13.0),
            lam: None,
            gate: 30.0,
            gate_start: 0.0,
            gate_mode: GateMode::Fixed,
            time_bias: 0.0,
            range_bias: 0.0,
            jitter: 0.005,
            targets: vec![vec![14.0, -0.3, 0.012]],
            pred_poly: Vec::new(),
            single_stop: false,
            dead_time_m: 0.0,
        }
    }
}

impl Scenario {
    pub const PRESETS: &'static [&'static str] = &[
        "table1", "headline", "m30db", "straight", "cubic", "two", "three", "leo", "geo", "lunar",
        "noise", "night",
    ];

    /// A named built-in scenario (see `PRESETS`).
    pub fn preset(name: &str) -> Option<Scenario> {
        Some(match name {
            "table1" => table1(),
            "headline" => headline(),
            "m30db" => m30db(),
            "straight" => straight(),
            "cubic" => cubic(),
            "two" => two(),
            "three" => three(),
            "leo" => leo(),
            "geo" => geo(),
            "lunar" => lunar(),
            "noise" => noise(),
            "night" => night(),
            _ => return None,
        })
    }

    /// Parse and validate a scenario file; errors name the file and, when known, the line.
    pub fn from_toml(path: &Path, text: &str) -> Result<Scenario> {
        let sc: Scenario = toml::from_str(text).map_err(|e| {
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(span) => Error::at(path, line_of(text, span.start), None, msg),
                None => Error::file(path, msg),
            }
        })?;
        sc.validate().map_err(|m| Error::file(path, m))?;
        Ok(sc)
    }

    /// Mean noise photons per pulse: `lam`, else from `snr_db` (signal counts over noise counts).
    pub fn noise_rate(&self) -> f64 {
        match (self.lam, self.snr_db) {
            (Some(lam), _) => lam,
            (None, Some(db)) => self.ps * self.targets.len().max(1) as f64 / 10f64.powf(db / 10.0),
            (None, None) => 0.0,
        }
    }

    /// The epoch polynomials are referred to.
    pub fn reference_epoch(&self) -> f64 {
        self.t0.unwrap_or(self.t_start + self.duration / 2.0)
    }

    /// The station's predicted range at pulse epoch `t`: target 1 (or `pred_poly`) with the biases.
    pub fn prediction(&self, t: f64) -> Option<f64> {
        let c = match self.targets.first() {
            Some(c) => c,
            None if !self.pred_poly.is_empty() => &self.pred_poly,
            None => return None,
        };
        Some(horner(c, t - self.reference_epoch() + self.time_bias) + self.range_bias)
    }

    /// The range gate `[lo, hi)` at pulse epoch `t`.
    pub fn gate_window(&self, t: f64) -> (f64, f64) {
        let lo = match self.gate_mode {
            GateMode::Fixed => self.gate_start,
            GateMode::Tracking => self.prediction(t).unwrap_or(0.0) - self.gate / 2.0,
        };
        (lo, lo + self.gate)
    }

    /// Check the values a simulation needs; the message names the field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} must be finite (got {v})"))
            }
        };
        finite("rep_rate", self.rep_rate)?;
        finite("duration", self.duration)?;
        finite("t_start", self.t_start)?;
        finite("ps", self.ps)?;
        finite("gate", self.gate)?;
        finite("gate_start", self.gate_start)?;
        finite("time_bias", self.time_bias)?;
        finite("range_bias", self.range_bias)?;
        finite("jitter", self.jitter)?;
        finite("dead_time_m", self.dead_time_m)?;
        for (name, v) in [("t0", self.t0), ("snr_db", self.snr_db), ("lam", self.lam)] {
            if let Some(v) = v {
                finite(name, v)?;
            }
        }
        if self.rep_rate <= 0.0 {
            return Err(format!("rep_rate must be > 0 (got {})", self.rep_rate));
        }
        if self.duration <= 0.0 {
            return Err(format!("duration must be > 0 (got {})", self.duration));
        }
        if !(0.0..=1.0).contains(&self.ps) {
            return Err(format!("ps must be in [0, 1] (got {})", self.ps));
        }
        if self.gate <= 0.0 {
            return Err(format!("gate must be > 0 (got {})", self.gate));
        }
        if self.jitter < 0.0 {
            return Err(format!("jitter must be >= 0 (got {})", self.jitter));
        }
        if self.dead_time_m < 0.0 {
            return Err(format!(
                "dead_time_m must be >= 0 (got {})",
                self.dead_time_m
            ));
        }
        if let Some(lam) = self.lam {
            if lam < 0.0 {
                return Err(format!("lam must be >= 0 (got {lam})"));
            }
        }
        // A very low snr_db makes lam huge; refuse rather than run (nearly) forever.
        let lam = self.noise_rate();
        if !lam.is_finite() || lam > 1e6 {
            return Err(format!(
                "noise rate lam = {lam} photons per pulse is out of range (snr_db too low?)"
            ));
        }
        for (k, c) in self.targets.iter().enumerate() {
            if c.is_empty() {
                return Err(format!("targets[{k}] has no coefficients"));
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(format!("targets[{k}] has a non-finite coefficient"));
            }
        }
        if self.pred_poly.iter().any(|v| !v.is_finite()) {
            return Err("pred_poly has a non-finite coefficient".to_string());
        }
        if self.gate_mode == GateMode::Tracking
            && self.targets.is_empty()
            && self.pred_poly.is_empty()
        {
            return Err(
                "gate_mode = \"tracking\" needs a target or pred_poly to centre on".to_string(),
            );
        }
        Ok(())
    }
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

// The built-in scenes: the paper's, and the classes the tool is tested on.

/// Table 1 of the paper: one quadratic target at -13 dB.
fn table1() -> Scenario {
    Scenario::default()
}

/// The paper's headline case: -20 dB at ps 0.05.
fn headline() -> Scenario {
    Scenario {
        seed: 2,
        duration: 30.0,
        ps: 0.05,
        snr_db: Some(-20.0),
        jitter: 0.01,
        targets: vec![vec![12.0, 0.2, -0.015]],
        ..Scenario::default()
    }
}

/// -30 dB: about 100 noise photons per pulse, the limit the paper reports.
fn m30db() -> Scenario {
    Scenario {
        seed: 3,
        duration: 30.0,
        snr_db: Some(-30.0),
        targets: vec![vec![16.0, -0.1, 0.01]],
        ..Scenario::default()
    }
}

/// A straight line: the velocity vote's easiest case.
fn straight() -> Scenario {
    Scenario {
        seed: 4,
        snr_db: Some(-15.0),
        targets: vec![vec![20.0, -0.45]],
        ..Scenario::default()
    }
}

/// A cubic over a long pass, so a low-order fit has to be segmented.
fn cubic() -> Scenario {
    Scenario {
        seed: 5,
        duration: 40.0,
        snr_db: Some(-15.0),
        jitter: 0.008,
        targets: vec![vec![14.0, -0.15, 0.012, -0.0004]],
        ..Scenario::default()
    }
}

/// Two separated targets in one gate.
fn two() -> Scenario {
    Scenario {
        seed: 6,
        duration: 30.0,
        snr_db: Some(-15.0),
        targets: vec![vec![8.0, 0.3, 0.004], vec![22.0, -0.2, -0.006]],
        ..Scenario::default()
    }
}

/// Three quadratics that cross pairwise (near t-t0 = 7.3, 14.5, -7.9 s) inside the gate.
fn three() -> Scenario {
    Scenario {
        seed: 7,
        duration: 30.0,
        snr_db: Some(-15.0),
        targets: vec![
            vec![10.0, 0.4, 0.002],
            vec![15.0, -0.3, 0.004],
            vec![20.0, 0.1, -0.025],
        ],
        ..Scenario::default()
    }
}

/// Low Earth orbit: 1 kHz, 1600 km, 2.9 km/s, tracking gate with a 1.5 ms time bias.
fn leo() -> Scenario {
    Scenario {
        seed: 8,
        rep_rate: 1000.0,
        duration: 10.0,
        t_start: 30000.0,
        ps: 0.02,
        snr_db: Some(-20.0),
        jitter: 0.01,
        gate_mode: GateMode::Tracking,
        time_bias: -0.0015,
        targets: vec![vec![1.6e6, 2900.0, 18.0]],
        ..Scenario::default()
    }
}

/// A whole night: one hour at 1 kHz and -20 dB (about 7 million photons) on a slow, distant
/// target in a tracking gate; the GPU benchmark's input (`benches/gpu.sh`).
fn night() -> Scenario {
    Scenario {
        seed: 11,
        rep_rate: 1000.0,
        duration: 3600.0,
        ps: 0.02,
        snr_db: Some(-20.0),
        jitter: 0.01,
        gate_mode: GateMode::Tracking,
        time_bias: 0.002,
        targets: vec![vec![3.6e7, 3.0, 2e-4]],
        ..Scenario::default()
    }
}

/// Geostationary: 38 000 km, slow, tracking gate with a 2 ms time bias.
fn geo() -> Scenario {
    Scenario {
        seed: 9,
        rep_rate: 100.0,
        duration: 60.0,
        ps: 0.05,
        snr_db: Some(-15.0),
        gate_mode: GateMode::Tracking,
        time_bias: 0.002,
        targets: vec![vec![3.8e7, 15.0, 0.002]],
        ..Scenario::default()
    }
}

/// Lunar distance (3.9e8 m), 10 Hz: tests range precision far from zero.
fn lunar() -> Scenario {
    Scenario {
        seed: 10,
        rep_rate: 10.0,
        duration: 120.0,
        snr_db: Some(-10.0),
        gate_mode: GateMode::Tracking,
        targets: vec![vec![3.9e8, 300.0, 0.01]],
        ..Scenario::default()
    }
}

/// Noise only (4 photons per pulse; `lam` overrides `snr_db`): anything found is a false
/// positive.
fn noise() -> Scenario {
    Scenario {
        seed: 11,
        ps: 0.0,
        lam: Some(4.0),
        targets: Vec::new(),
        ..Scenario::default()
    }
}
