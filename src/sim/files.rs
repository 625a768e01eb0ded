//! A simulation written out: the photons with their `truth` column, the truth as JSON, and
//! several simulated passes one after another as one CRD file.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::io::crd;
use crate::io::output::write_atomically;
use crate::io::table;
use crate::sim::scenario::Scenario;
use crate::sim::{simulate, Simulation};

/// `truth.json`: the scenario with its true polynomials, and what the draw gave. Written with
/// its keys in alphabetical order at every level.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Truth {
    /// Noise photons per pulse.
    pub lam: f64,
    pub n_photons: usize,
    pub n_pulses: usize,
    pub n_signal: usize,
    pub scenario: Scenario,
    /// The epoch the scenario's polynomials are taken about (s).
    pub t0: f64,
}

impl Truth {
    pub fn of(sc: &Scenario, sim: &Simulation) -> Truth {
        Truth {
            lam: sim.lam,
            n_photons: sim.photons.len(),
            n_pulses: sim.n_pulses,
            n_signal: sim.truth.iter().filter(|&&k| k != 0).count(),
            scenario: sc.clone(),
            t0: sc.reference_epoch(),
        }
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        // Through a JSON value, whose maps keep their keys sorted.
        let v = serde_json::to_value(self).map_err(|e| Error::file(path, e.to_string()))?;
        write_atomically(path, |w| {
            serde_json::to_writer_pretty(w, &v).map_err(std::io::Error::other)
        })
    }

    pub fn read(path: &Path) -> Result<Truth> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| Error::at(path, e.line(), None, e.to_string()))
    }
}

/// The photons as CSV: `t`, `range`, and `truth` (0 = noise, k = target k).
pub fn write_simulation(sim: &Simulation, path: &Path) -> Result<()> {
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

/// `passes` simulated passes one after another in one CRD file (seeds on from the scenario's,
/// a minute apart), one pass in memory at a time; the filter flags are the truth. Returns the
/// photons written.
pub fn simulate_crd(sc: &Scenario, passes: u32, output: &Path) -> Result<usize> {
    let step = sc.duration + 60.0;
    if sc.t_start + step * passes as f64 > 86_400.0 {
        return Err(Error::new(format!(
            "{passes} passes of {} s do not fit in one day; use fewer or shorter passes",
            sc.duration
        )));
    }
    let mut photons = 0;
    write_atomically(output, |w| {
        crd::write_header(w)?;
        for k in 0..passes {
            let pass = Scenario {
                seed: sc.seed + k as u64,
                t_start: sc.t_start + step * k as f64,
                ..sc.clone()
            };
            let sim = simulate(&pass);
            let signal: Vec<bool> = sim.truth.iter().map(|&k| k != 0).collect();
            crd::write_pass(w, pass.t_start, &sim.photons.t, &sim.photons.range, &signal)?;
            photons += sim.photons.len();
        }
        crd::write_footer(w)
    })?;
    Ok(photons)
}
