//! Photon simulator: the paper's single-photon lidar model, deterministic from a seed.
//!
//! Pulses at t_k = t_start + k/f over the duration. Per pulse each target is detected with
//! probability `ps` at R(t) + N(0, jitter) and noise photons are Poisson(lam), uniform in the range
//! gate. Ranges are R(t) = sum c_i (t - t0)^i. The same model as the independent acceptance
//! generator, so scenarios mean the same thing in both.

use std::path::Path;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, Poisson};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::photons::Photons;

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

/// Simulated photons with the label of each: 0 = noise, k = target k (1-based).
#[derive(Clone, Debug)]
pub struct Simulation {
    pub photons: Photons,
    pub truth: Vec<u32>,
    pub n_pulses: usize,
    pub lam: f64,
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
        Some(poly(c, t - self.reference_epoch() + self.time_bias) + self.range_bias)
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

/// R = sum c_k x^k, by Horner.
pub fn poly(coeffs: &[f64], x: f64) -> f64 {
    coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// Simulate a scenario (assumed validated; bad values give empty or odd output, not a panic).
pub fn simulate(sc: &Scenario) -> Simulation {
    let mut rng = Pcg64::seed_from_u64(sc.seed);
    let n_pulses = (sc.duration * sc.rep_rate).round().max(0.0) as usize;
    let t0 = sc.reference_epoch();
    let lam = sc.noise_rate();
    let sigma = if sc.jitter.is_finite() {
        sc.jitter.abs()
    } else {
        0.0
    };
    let jitter = Normal::new(0.0, sigma).expect("finite sigma");
    // Poisson::new rejects lam = 0; no noise then.
    let noise = if lam > 0.0 && lam.is_finite() {
        Poisson::new(lam).ok()
    } else {
        None
    };

    let expect = n_pulses as f64 * (lam.clamp(0.0, 1e3) + sc.ps * sc.targets.len() as f64);
    let cap = (expect * 1.05) as usize + 16;
    let mut photons = Photons {
        t: Vec::with_capacity(cap),
        range: Vec::with_capacity(cap),
    };
    let mut truth = Vec::with_capacity(cap);
    let mut ev: Vec<(f64, u32)> = Vec::new();

    for k in 0..n_pulses {
        let t = sc.t_start + k as f64 / sc.rep_rate;
        let x = t - t0;
        let (lo, hi) = sc.gate_window(t);
        ev.clear();
        for (i, c) in sc.targets.iter().enumerate() {
            if rng.gen::<f64>() < sc.ps {
                let r = poly(c, x) + jitter.sample(&mut rng);
                if lo <= r && r < hi {
                    ev.push((r, i as u32 + 1));
                }
            }
        }
        if let Some(p) = &noise {
            let n = p.sample(&mut rng) as usize;
            for _ in 0..n {
                ev.push((lo + rng.gen::<f64>() * sc.gate, 0));
            }
        }
        // Dead time and single stop act in arrival (range) order.
        if (sc.dead_time_m > 0.0 || sc.single_stop) && ev.len() > 1 {
            ev.sort_by(|a, b| a.0.total_cmp(&b.0));
            if sc.dead_time_m > 0.0 {
                let mut last = f64::NEG_INFINITY;
                ev.retain(|&(r, _)| {
                    let keep = r - last >= sc.dead_time_m;
                    if keep {
                        last = r;
                    }
                    keep
                });
            }
            if sc.single_stop {
                ev.truncate(1);
            }
        }
        // A detector list is unordered within a pulse; don't let consumers rely on range order.
        ev.shuffle(&mut rng);
        for &(r, lab) in &ev {
            photons.push(t, r);
            truth.push(lab);
        }
    }
    Simulation {
        photons,
        truth,
        n_pulses,
        lam,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn per_pulse(sim: &Simulation) -> HashMap<u64, Vec<usize>> {
        let mut m: HashMap<u64, Vec<usize>> = HashMap::new();
        for (i, t) in sim.photons.t.iter().enumerate() {
            m.entry(t.to_bits()).or_default().push(i);
        }
        m
    }

    #[test]
    fn counts_within_three_sigma() {
        for name in ["table1", "headline"] {
            let sc = Scenario::preset(name).unwrap();
            let sim = simulate(&sc);
            let n = sim.n_pulses as f64;
            assert_eq!(sim.n_pulses, (sc.duration * sc.rep_rate).round() as usize);
            let nt = sc.targets.len() as f64;
            let signal = sim.truth.iter().filter(|&&k| k > 0).count() as f64;
            let noise = sim.truth.iter().filter(|&&k| k == 0).count() as f64;
            let (es, ss) = (sc.ps * n * nt, (n * nt * sc.ps * (1.0 - sc.ps)).sqrt());
            let (en, sn) = (sim.lam * n, (sim.lam * n).sqrt());
            assert!(
                (signal - es).abs() <= 3.0 * ss,
                "{name}: signal {signal} vs {es} ± {ss}"
            );
            assert!(
                (noise - en).abs() <= 3.0 * sn,
                "{name}: noise {noise} vs {en} ± {sn}"
            );
            assert_eq!(sim.photons.len(), sim.truth.len());
        }
    }

    #[test]
    fn noise_rate_from_snr() {
        let sc = Scenario::default();
        assert!((sc.noise_rate() - 0.1 / 10f64.powf(-1.3)).abs() < 1e-12);
        assert_eq!(Scenario::preset("noise").unwrap().noise_rate(), 4.0);
        assert!(
            (Scenario::preset("two").unwrap().noise_rate() - 0.2 * 10f64.powf(1.5)).abs() < 1e-9
        );
    }

    #[test]
    fn deterministic_from_seed() {
        let sc = Scenario::preset("two").unwrap();
        let (a, b) = (simulate(&sc), simulate(&sc));
        assert_eq!(a.photons, b.photons);
        assert_eq!(a.truth, b.truth);
        let c = simulate(&Scenario {
            seed: sc.seed + 1,
            ..sc
        });
        assert_ne!(a.photons, c.photons);
    }

    #[test]
    fn signal_on_its_target_and_in_gate() {
        for name in Scenario::PRESETS {
            let sc = Scenario::preset(name).unwrap();
            // The night's first minute stands for the whole hour.
            let sc = Scenario {
                duration: sc.duration.min(60.0),
                ..sc
            };
            let sim = simulate(&sc);
            let t0 = sc.reference_epoch();
            for i in 0..sim.photons.len() {
                let (t, r) = (sim.photons.t[i], sim.photons.range[i]);
                let (lo, hi) = sc.gate_window(t);
                // <= hi: lo + u*gate can round up to hi far from zero.
                assert!(
                    lo <= r && r <= hi,
                    "{name}: photon {i} at {r} outside gate [{lo}, {hi})"
                );
                let k = sim.truth[i] as usize;
                if k > 0 {
                    let d = r - poly(&sc.targets[k - 1], t - t0);
                    assert!(
                        d.abs() <= 6.0 * sc.jitter,
                        "{name}: photon {i} {d} m off target {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn tracking_gate_follows_prediction() {
        for name in ["leo", "geo", "lunar"] {
            let sc = Scenario::preset(name).unwrap();
            assert_eq!(sc.gate_mode, GateMode::Tracking);
            let sim = simulate(&sc);
            assert!(sim.truth.iter().any(|&k| k > 0), "{name}: no signal");
            for (&t, &r) in sim.photons.t.iter().zip(&sim.photons.range) {
                let p = sc.prediction(t).unwrap();
                assert!(
                    (r - p).abs() <= sc.gate / 2.0 + 1e-6,
                    "{name}: {r} vs prediction {p}"
                );
            }
        }
        // No targets: the gate centres on pred_poly.
        let sc = Scenario {
            gate_mode: GateMode::Tracking,
            pred_poly: vec![5000.0, 10.0],
            ..Scenario::preset("noise").unwrap()
        };
        sc.validate().unwrap();
        let sim = simulate(&sc);
        assert!(!sim.photons.is_empty());
        for (&t, &r) in sim.photons.t.iter().zip(&sim.photons.range) {
            assert!((r - sc.prediction(t).unwrap()).abs() <= sc.gate / 2.0 + 1e-6);
        }
    }

    #[test]
    fn single_stop_and_dead_time() {
        let base = Scenario::preset("m30db").unwrap();
        let sim = simulate(&Scenario {
            single_stop: true,
            ..base.clone()
        });
        assert!(!sim.photons.is_empty());
        assert!(per_pulse(&sim).values().all(|v| v.len() == 1));

        let dead = 0.5;
        let sim = simulate(&Scenario {
            dead_time_m: dead,
            ..base
        });
        for idx in per_pulse(&sim).values() {
            let mut r: Vec<f64> = idx.iter().map(|&i| sim.photons.range[i]).collect();
            r.sort_by(f64::total_cmp);
            assert!(r.windows(2).all(|w| w[1] - w[0] >= dead));
        }
    }

    #[test]
    fn zero_noise_and_zero_ps() {
        let sc = Scenario {
            lam: Some(0.0),
            ps: 0.0,
            ..Scenario::default()
        };
        let sim = simulate(&sc);
        assert!(sim.photons.is_empty());
        assert_eq!(sim.n_pulses, 1000);
    }

    #[test]
    fn toml_round_trip() {
        for name in Scenario::PRESETS {
            let sc = Scenario::preset(name).unwrap();
            sc.validate().unwrap();
            let text = toml::to_string(&sc).unwrap();
            let back = Scenario::from_toml(Path::new("rt.toml"), &text).unwrap();
            assert_eq!(back, sc, "{name}:\n{text}");
        }
        // Missing keys take the defaults.
        let sc = Scenario::from_toml(Path::new("a.toml"), "seed = 9\nrep_rate = 100\n").unwrap();
        assert_eq!(
            sc,
            Scenario {
                seed: 9,
                rep_rate: 100.0,
                ..Scenario::default()
            }
        );
    }

    #[test]
    fn example_file_parses() {
        let text = include_str!("../data/scenarios/example.toml");
        let sc = Scenario::from_toml(Path::new("example.toml"), text).unwrap();
        assert_eq!(sc.targets.len(), 2);
    }

    #[test]
    fn toml_errors_name_file_and_line() {
        let text = "seed = 5\nps = 0.2\nbogus = 1\n";
        let err = Scenario::from_toml(Path::new("x.toml"), text).unwrap_err();
        assert_eq!(err.line, Some(3), "{err}");
        let msg = err.to_string();
        assert!(msg.starts_with("x.toml:3"), "{msg}");
        assert!(msg.contains("bogus"), "{msg}");

        let err = Scenario::from_toml(Path::new("y.toml"), "seed = 1\ngate_mode = \"wobble\"\n")
            .unwrap_err();
        assert_eq!(err.line, Some(2), "{err}");

        let err = Scenario::from_toml(Path::new("z.toml"), "ps = 2.0\n").unwrap_err();
        assert!(
            err.to_string().starts_with("z.toml") && err.to_string().contains("ps"),
            "{err}"
        );
    }

    #[test]
    fn validate_rejects_bad_values() {
        let ok = Scenario::default();
        ok.validate().unwrap();
        let bad = [
            Scenario {
                rep_rate: 0.0,
                ..ok.clone()
            },
            Scenario {
                duration: -1.0,
                ..ok.clone()
            },
            Scenario {
                ps: 1.5,
                ..ok.clone()
            },
            Scenario {
                ps: -0.1,
                ..ok.clone()
            },
            Scenario {
                gate: 0.0,
                ..ok.clone()
            },
            Scenario {
                jitter: -0.01,
                ..ok.clone()
            },
            Scenario {
                jitter: f64::NAN,
                ..ok.clone()
            },
            Scenario {
                t_start: f64::INFINITY,
                ..ok.clone()
            },
            Scenario {
                lam: Some(-1.0),
                ..ok.clone()
            },
            Scenario {
                snr_db: Some(-1e4),
                ..ok.clone()
            },
            Scenario {
                dead_time_m: -1.0,
                ..ok.clone()
            },
            Scenario {
                targets: vec![vec![]],
                ..ok.clone()
            },
            Scenario {
                targets: vec![vec![1.0, f64::NAN]],
                ..ok.clone()
            },
            Scenario {
                gate_mode: GateMode::Tracking,
                targets: vec![],
                ..ok.clone()
            },
        ];
        for (i, sc) in bad.iter().enumerate() {
            assert!(sc.validate().is_err(), "case {i} accepted: {sc:?}");
        }
    }

    #[test]
    fn horner() {
        assert_eq!(poly(&[], 3.0), 0.0);
        assert_eq!(poly(&[1.0, 2.0, 3.0], 2.0), 1.0 + 4.0 + 12.0);
    }
}
