//! Sparse, long, orbit-curved passes as a 5-20 Hz station records them: a circular orbit's
//! range from a station, a tracking gate centred on a biased prediction, returns of a few per
//! cent, gaps in the signal, and noise spread over a gate of kilometres. The generator is
//! written from the geometry here, apart from the simulator, and every scene is seeded.

use super::*;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, Poisson};

const GM: f64 = 3.986004418e14;
const EARTH: f64 = 6.378137e6;

/// One pass of the class.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    rate: f64,
    duration: f64,
    returns: f64,
    alt_km: f64,
    max_elev_deg: f64,
    /// Closest approach, seconds from the pass's middle.
    t_ca: f64,
    gate: f64,
    noise_per_s: f64,
    jitter: f64,
    time_bias: f64,
    range_bias: f64,
    /// A span without signal, seconds from the pass's middle.
    gap: (f64, f64),
}

impl Orbit {
    /// The range (m) from a station on a sphere to the circular orbit, `x` seconds from the
    /// pass's middle: the orbit's plane passes the station at the central angle that puts the
    /// highest elevation at `max_elev_deg`.
    fn range(&self, x: f64) -> f64 {
        let a = EARTH + 1e3 * self.alt_km;
        let w = (GM / a.powi(3)).sqrt();
        let e = self.max_elev_deg.to_radians();
        let beta = (EARTH * e.cos() / a).acos() - e;
        let th = w * (x - self.t_ca);
        let (px, py, pz) = (
            a * th.sin(),
            a * th.cos() * beta.sin(),
            a * th.cos() * beta.cos() - EARTH,
        );
        (px * px + py * py + pz * pz).sqrt()
    }

    /// Photons (in pulse order) and truth (1 signal, 0 noise).
    fn simulate(&self, seed: u64) -> (Photons, Vec<u32>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let noise = Poisson::new(self.noise_per_s / self.rate).unwrap();
        let jitter = Normal::new(0.0, self.jitter).unwrap();
        let (mut photons, mut truth) = (Photons::default(), Vec::new());
        let pulses = (self.duration * self.rate) as usize;
        for k in 0..pulses {
            let t = 40_000.0 + k as f64 / self.rate;
            let x = k as f64 / self.rate - self.duration / 2.0;
            let lo = self.range(x + self.time_bias) + self.range_bias - self.gate / 2.0;
            let dark = x >= self.gap.0 && x < self.gap.1;
            if !dark && rng.gen::<f64>() < self.returns {
                let r = self.range(x) + jitter.sample(&mut rng);
                if r >= lo && r < lo + self.gate {
                    photons.push(t, r);
                    truth.push(1);
                }
            }
            let n = noise.sample(&mut rng) as usize;
            for _ in 0..n {
                photons.push(t, lo + self.gate * rng.gen::<f64>());
            }
            truth.resize(truth.len() + n, 0);
        }
        (photons, truth)
    }

    /// A pass drawn from the class: 5, 10 or 20 Hz; returns 1-10 %; 2-10 minutes; 500 to
    /// 20 000 km; a gap of up to a third of the pass in most; gates of 0.5-3 km; noise of
    /// 0.1-5 a second; prediction errors of up to 20 ms and 50 m.
    fn drawn(seed: u64) -> Orbit {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let duration = rng.gen_range(120.0..600.0);
        let gap_len = if rng.gen::<f64>() < 0.6 {
            rng.gen_range(0.0..duration / 3.0)
        } else {
            0.0
        };
        let gap_from = rng.gen_range(-duration / 2.0..duration / 2.0 - gap_len);
        Orbit {
            rate: [5.0, 10.0, 20.0][rng.gen_range(0..3)],
            duration,
            returns: rng.gen_range(0.01..0.10),
            alt_km: [500.0, 800.0, 1100.0, 1500.0, 3000.0, 6000.0, 20_000.0][rng.gen_range(0..7)],
            max_elev_deg: rng.gen_range(20.0..85.0),
            t_ca: rng.gen_range(-duration / 3.0..duration / 3.0),
            gate: rng.gen_range(500.0..3000.0),
            noise_per_s: rng.gen_range(0.1..5.0),
            jitter: [0.01, 0.02, 0.05][rng.gen_range(0..3)],
            time_bias: rng.gen_range(-0.02..0.02),
            range_bias: rng.gen_range(-50.0..50.0),
            gap: (gap_from, gap_from + gap_len),
        }
    }
}

/// The public `sparse_leo_pass` scene's class: 10 Hz, 300 s, 1100 km, 4 % returns, a 50 s
/// gap, a 1 km gate, 0.45 noise photons a second.
const LEO: Orbit = Orbit {
    rate: 10.0,
    duration: 300.0,
    returns: 0.04,
    alt_km: 1100.0,
    max_elev_deg: 45.0,
    t_ca: -20.0,
    gate: 1000.0,
    noise_per_s: 0.45,
    jitter: 0.02,
    time_bias: 0.008,
    range_bias: -20.0,
    gap: (-60.0, -10.0),
};

/// Passes found with F1 >= 0.95 of three draws of 40 (`Orbit::drawn(1000 + k)`, `3000 + k`,
/// `4000 + k`): each of the growth's mechanisms for this class (the seed's own spread, each
/// step's trim, a degree that must predict: docs/algorithm.md 16.2) costs one of the first
/// draw's when left out, the triples' squared-range parabolas (10.10) one of the third's, and
/// the orbit that carries a track across a gap (9.6) one of the first's and one of the
/// second's, and the search at a wider jitter (16.3) two of the first's and one of the
/// second's.
const FOUND: [(u64, usize); 3] = [(1000, 38), (3000, 39), (4000, 40)];

fn f1_of_orbit(o: &Orbit, seed: u64) -> (f64, usize) {
    let (photons, truth) = o.simulate(seed);
    let ex = extract(&photons, &Config::default(), &CpuVote).unwrap();
    (classify(&truth, &ex.labels).f1, ex.tracks.len())
}

#[test]
fn a_sparse_leo_pass_is_found() {
    // About 100 signal photons among 150 noise photons over 300 s: few windows hold enough
    // signal to vote, so the pass is found where the gate track through the noise is one
    // smooth orbit's range and leaves the signal a smooth curve. On all 10 seeds the whole
    // pass is found, both sides of the gap (docs/algorithm.md, section 16).
    let whole: Vec<u64> = (1..=10)
        .filter(|&seed| f1_of_orbit(&LEO, seed).0 >= 0.95)
        .collect();
    assert!(whole.len() >= 9, "found whole on seeds {whole:?} only");
}

#[test]
fn most_mlrs_like_passes_of_sixty_returns_over_six_minutes_are_found() {
    // The class of a 10 Hz station's real passes: about 60 returns over 6 minutes (1.7 % of the
    // pulses), noise three times as dense in time (0.5 photons a second) over a 1.2 km gate;
    // orbits from 800 to 6 000 km, a 40 s gap in every other pass. Too few signal photons a
    // window for the votes: the photon triples find them (docs/algorithm.md 10.10). All 20
    // are found, 17 by the search at the configured jitter alone (16.3).
    let found = (0..20u64)
        .filter(|&seed| {
            let o = Orbit {
                rate: 10.0,
                duration: 360.0,
                returns: 0.017,
                alt_km: [800.0, 1100.0, 1500.0, 3000.0, 6000.0][(seed % 5) as usize],
                max_elev_deg: 30.0 + 2.5 * seed as f64,
                t_ca: -90.0 + 9.0 * seed as f64,
                gate: 1200.0,
                noise_per_s: 0.5,
                jitter: 0.015,
                time_bias: 0.01,
                range_bias: -30.0,
                gap: if seed % 2 == 0 {
                    (20.0, 60.0)
                } else {
                    (0.0, 0.0)
                },
            };
            f1_of_orbit(&o, seed).0 >= 0.95
        })
        .count();
    assert!(found >= 19, "{found} of 20 MLRS-like passes found");
}

#[test]
fn most_passes_of_the_sparse_class_are_found_and_noise_alone_is_silent() {
    // Three draws of 40 passes over the class; each bound is what the method reaches on those
    // seeds (docs/algorithm.md, section 16, names the ones it misses and why).
    for (base, bound) in FOUND {
        let found = (0..40)
            .filter(|&k| f1_of_orbit(&Orbit::drawn(base + k), k).0 >= 0.95)
            .count();
        assert!(
            found >= bound,
            "{found} of 40 sparse passes found from {base}"
        );
    }
    for k in 0..100 {
        let o = Orbit {
            returns: 0.0,
            ..Orbit::drawn(5000 + k)
        };
        let (_, n) = f1_of_orbit(&o, k);
        assert_eq!(n, 0, "noise-only pass {k}: {n} targets");
    }
}

#[test]
fn a_dense_lageos_pass_is_one_segment_that_follows_its_orbit() {
    // Ten minutes of a 1 kHz station on LAGEOS (5 900 km): 30 000 returns of 1 cm over one
    // smooth orbit's range. The squared model takes the terms the orbit needs over the whole
    // pass, and one range polynomial writes it out.
    let o = Orbit {
        rate: 1000.0,
        duration: 600.0,
        returns: 0.05,
        alt_km: 5900.0,
        max_elev_deg: 60.0,
        t_ca: 0.0,
        gate: 200.0,
        noise_per_s: 20.0,
        jitter: 0.01,
        time_bias: 0.002,
        range_bias: 5.0,
        gap: (0.0, 0.0),
    };
    let (photons, truth) = o.simulate(3);
    let ex = extract(&photons, &Config::default(), &CpuVote).unwrap();
    assert!(classify(&truth, &ex.labels).f1 > 0.99);
    assert_eq!(ex.tracks.len(), 1);
    let fit = &ex.tracks[0].fit;
    assert_eq!(fit.segments.len(), 1, "{} segments", fit.segments.len());
    // The least-squares fit of the true model on 30 000 returns errs by about
    // jitter * sqrt(terms / n), a tenth of a millimetre; the written trajectory within twice that.
    let signal: Vec<usize> = (0..truth.len()).filter(|&i| truth[i] == 1).collect();
    let rms = (signal.iter())
        .map(|&i| {
            let t = photons.t[i];
            (fit.eval(t) - o.range(t - 40_000.0 - o.duration / 2.0)).powi(2)
        })
        .sum::<f64>()
        / signal.len() as f64;
    assert!(rms.sqrt() < 2e-4, "{} m from the orbit", rms.sqrt());
}

#[test]
fn each_jason2_pass_is_one_smooth_trajectory_of_few_segments() {
    // 18 passes of a satellite 1 336 km up, 4 to 9 minutes each, from 6 stations: a station
    // fits each in one smooth curve; ours has at most 3 segments, each at the single-shot
    // level, each after the first saying why it begins.
    let dir = scratch("jason2-segments");
    let frd = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/jason2_20180105.frd");
    let traj = dir.join("t.json");
    let out = extract_cli(
        &frd,
        &dir.join("l.csv"),
        &["--trajectories", traj.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = vbspc::io::output::Trajectories::read(&traj).unwrap();
    assert_eq!(t.targets.len(), 18);
    for target in &t.targets {
        let s = &target.segments;
        assert!(s.len() <= 3, "target {}: {} segments", target.id, s.len());
        assert_eq!(s[0].begins, vbspc::fit::Begins::First);
        assert!(s[1..].iter().all(|x| x.begins != vbspc::fit::Begins::First));
        for x in s {
            assert!(x.rms_m < 0.02, "target {}: {} m RMS", target.id, x.rms_m);
        }
    }
}
