//! Every knob of the detector, its defaults and their validation: the one place a `Config` is
//! checked, whichever path (CLI, study, batch, bench) built it.

use crate::error::{Error, Result};
use crate::vote::spec::MAX_CURV;

/// The largest polynomial degree a segment may be given: a pass's curvature beyond it is
/// followed by splitting segments (`fit::fit_piecewise`), and a higher degree over a segment
/// of noisy photons fits their noise.
pub const MAX_DEGREE: usize = 5;

/// Every knob of the detector. The defaults are derived in `docs/algorithm.md`; none is tuned
/// to a scenario.
#[derive(Clone, Debug)]
pub struct Config {
    /// Detector single-shot precision (m): sets the vote tolerance and the growth band; each
    /// track's own spread is then estimated by the mixture fit.
    pub jitter: f64,
    /// Probability that a noise-only pass reports a target.
    pub false_alarm: f64,
    /// Chance probability at which an anchor's vote makes it a core point.
    pub core_alpha: f64,
    /// Fixed search window T (s); `None` = adaptive doubling from `min_pulses` pulse periods,
    /// then the track-before-detect search.
    pub window: Option<f64>,
    /// The first adaptive window, in pulse periods.
    pub min_pulses: f64,
    /// Curvature (acceleration) offsets searched, in velocity bins.
    pub max_curv: u32,
    /// Largest range-model degree of a growth's segment and of a polish try (an orbital pass's
    /// squared model and written curve may take more).
    pub max_degree: usize,
    /// Most targets reported per pass.
    pub max_targets: usize,
    /// Photon pairs one vote may cost; the window stops doubling before it would exceed this.
    pub max_pairs: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            jitter: 0.01,
            false_alarm: 1e-3,
            core_alpha: 0.01,
            window: None,
            min_pulses: 16.0,
            max_curv: 4,
            max_degree: 3,
            max_targets: 8,
            max_pairs: 5e8,
        }
    }
}

impl Config {
    /// Checks every value, naming the first bad one by its field (and the CLI's flag): a
    /// `Config` from any path (CLI, study spec, batch, bench) is checked here before any work.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, want: &str, v: &dyn std::fmt::Display| {
            Err(Error::new(format!(
                "{field} (--{}) must be {want}, not {v}",
                field.replace('_', "-")
            )))
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let probability = |v: f64| v > 0.0 && v < 1.0;
        if !positive(self.jitter) {
            return bad("jitter", "a positive number of metres", &self.jitter);
        }
        if !probability(self.false_alarm) {
            return bad("false_alarm", "between 0 and 1", &self.false_alarm);
        }
        if let Some(w) = self.window.filter(|&w| !positive(w)) {
            return bad("window", "a positive number of seconds", &w);
        }
        if !positive(self.max_pairs) {
            return bad("max_pairs", "a positive number", &self.max_pairs);
        }
        if !(1..=MAX_DEGREE).contains(&self.max_degree) {
            return bad(
                "max_degree",
                &format!("1 to {MAX_DEGREE}"),
                &self.max_degree,
            );
        }
        if !probability(self.core_alpha) {
            return bad("core_alpha", "between 0 and 1", &self.core_alpha);
        }
        // At least a pulse on each side of an anchor within the window's half.
        if !(self.min_pulses.is_finite() && self.min_pulses >= 2.0) {
            return bad("min_pulses", "a number of at least 2", &self.min_pulses);
        }
        if self.max_curv > MAX_CURV {
            return bad("max_curv", &format!("0 to {MAX_CURV}"), &self.max_curv);
        }
        if self.max_targets == 0 {
            return bad("max_targets", "at least 1", &self.max_targets);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_value_is_named_and_the_defaults_pass() {
        assert!(Config::default().validate().is_ok());
        let cases: [(Config, &str); 9] = [
            (
                Config {
                    jitter: -1.0,
                    ..Default::default()
                },
                "jitter",
            ),
            (
                Config {
                    false_alarm: 1.0,
                    ..Default::default()
                },
                "false_alarm",
            ),
            (
                Config {
                    window: Some(-1.0),
                    ..Default::default()
                },
                "window",
            ),
            (
                Config {
                    max_pairs: f64::NAN,
                    ..Default::default()
                },
                "max_pairs",
            ),
            (
                Config {
                    max_degree: 50,
                    ..Default::default()
                },
                "max_degree",
            ),
            (
                Config {
                    core_alpha: 0.0,
                    ..Default::default()
                },
                "core_alpha",
            ),
            (
                Config {
                    min_pulses: 1.0,
                    ..Default::default()
                },
                "min_pulses",
            ),
            (
                Config {
                    max_curv: MAX_CURV + 1,
                    ..Default::default()
                },
                "max_curv",
            ),
            (
                Config {
                    max_targets: 0,
                    ..Default::default()
                },
                "max_targets",
            ),
        ];
        for (cfg, field) in cases {
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.starts_with(field), "{field}: {e}");
        }
    }
}
