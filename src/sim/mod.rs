//! Photon simulator: the paper's single-photon lidar model, deterministic from a seed.
//!
//! Pulses at t_k = t_start + k/f over the duration. Per pulse each target is detected with
//! probability `ps` at R(t) + N(0, jitter) and noise photons are Poisson(lam), uniform in the range
//! gate. Ranges are R(t) = sum c_i (t - t0)^i.

mod files;
pub mod scenario;

pub use files::{simulate_crd, write_simulation, Truth};
pub use scenario::{GateMode, Scenario};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, Poisson};
use rand_pcg::Pcg64;

use crate::fit::horner;
use crate::photons::Photons;

/// Simulated photons with the label of each: 0 = noise, k = target k (1-based).
#[derive(Clone, Debug)]
pub struct Simulation {
    pub photons: Photons,
    pub truth: Vec<u32>,
    pub n_pulses: usize,
    pub lam: f64,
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
                let r = horner(c, x) + jitter.sample(&mut rng);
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
    use std::collections::HashMap;
    use std::path::Path;

    use super::*;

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
                    let d = r - horner(&sc.targets[k - 1], t - t0);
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
        let text = include_str!("../../data/scenarios/example.toml");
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
}
