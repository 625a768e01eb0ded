//! Where the grid would be too large (a gate of kilometres over minutes holds `1e10` cells at
//! the jitter's resolution), a search over the photons themselves: triples of photons propose
//! parabolas in the gate track's residual (and, where the ranges are an orbit's, in the squared
//! range), each scored by the photons within two jitters of it over its stretch of the pass. Its cost grows with the photons and the triples drawn, not with
//! the gate's width over the jitter.
//!
//! A stretch must be short enough that the residual is a parabola there to the jitter, and long
//! enough to hold a few signal photons; neither is known, so the stretches are the pass's halves,
//! quarters, eighths and sixteenths, each overlapping the next by half. In each, up to
//! `TRIPLES` triples are drawn, or each of a few photons' triples once (one photon from each
//! third, so the parabola is well determined); the stretch's best parabola of each family
//! holding more than its triple gives a seed, the photons in its band, and each family's seeds
//! are tried in the order of their counts' excess over chance. The growth and the significance
//! test (`docs/algorithm.md`, 8.1) then judge each seed as any other: the test counts the
//! distinct parabolas a band can follow at the gate's resolution, which is what the triples
//! search over (the second family doubles them, a factor of two the test leaves out).

use rand::{Rng, SeedableRng};

use crate::config::Config;
use crate::extract::judge::{band_half, chance_in_band};
use crate::extract::pass::Pass;
use crate::vote::cpu::avx2;

/// Triples drawn per stretch, at most: a stretch with signal as one photon in `k` finds a triple
/// of signal photons with probability `1 - (1 - k^-3)^TRIPLES`, two in three at `k = 27`.
const TRIPLES: usize = 20000;

/// Photons counted against a parabola, at most, in one search: on a pass of more than about
/// 200 photons fewer than `TRIPLES` are drawn a stretch.
const COUNTS: usize = 1 << 25;

/// The halvings of the pass the stretches take: the pass's half down to its sixteenth.
const LENGTHS: std::ops::RangeInclusive<i32> = 1..=4;

/// The fewest photons in each third of a stretch worth drawing from.
const PER_THIRD: usize = 2;

/// Seeds from the pass's photons not `taken`, strongest first: each stretch's best parabola's
/// photons.
pub(crate) fn triple_seeds(pass: &Pass, cfg: &Config, taken: &[bool]) -> Vec<Vec<usize>> {
    // The significance test's band (docs/algorithm.md 8.1), in which each seed is then judged.
    let band = band_half(cfg);
    let free: Vec<usize> = (0..pass.len()).filter(|&i| !taken[i]).collect();
    // Each family's values and bands side by side, so that a curve's count runs over
    // contiguous arrays, several photons an instruction.
    let ft: Vec<f64> = free.iter().map(|&i| pass.t[i]).collect();
    // Where the ranges are an orbit's, squared-range parabolas too (their seeds after all the
    // gate track's: they serve where no long stretch's parabola holds the track).
    let mut families = vec![Family::gate(pass, &free, band)];
    if pass.orbital {
        families.push(Family::squared(pass, &free, band));
    }
    let (t0, t1) = (pass.t[0], pass.t[pass.len() - 1]);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(TRIPLE_SEED);
    let mut seeds: Vec<(usize, f64, Vec<usize>)> = Vec::new();
    // Each stretch length's stretches hold every photon about twice.
    let counted = 2 * free.len() * LENGTHS.count();
    let triples = TRIPLES.min(COUNTS / counted.max(1)).max(1);
    for halving in LENGTHS {
        let len = (t1 - t0) / 2f64.powi(halving);
        let mut start = t0;
        while start < t1 {
            let span = (start, (start + len).min(t1));
            start += 0.5 * len;
            let lo = ft.partition_point(|&t| t < span.0);
            let hi = ft.partition_point(|&t| t <= span.1);
            let third = |k: f64| {
                let a = lo + ft[lo..hi].partition_point(|&t| t < span.0 + k * len / 3.0);
                let b = lo + ft[lo..hi].partition_point(|&t| t < span.0 + (k + 1.0) * len / 3.0);
                a..b
            };
            let thirds = [third(0.0), third(1.0), third(2.0)];
            if thirds.iter().any(|s| s.len() < PER_THIRD) {
                continue;
            }
            let t = &ft[lo..hi];
            let mut best: Vec<Option<(usize, Parabola)>> = vec![None; families.len()];
            // A stretch of few photons holds fewer distinct triples than the draws: each once.
            let [n0, n1, n2] = thirds.clone().map(|s| s.len());
            let every = n0 * n1 * n2 <= triples;
            for d in 0..if every { n0 * n1 * n2 } else { triples } {
                let p = if every {
                    [
                        thirds[0].start + d % n0,
                        thirds[1].start + d / n0 % n1,
                        thirds[2].start + d / (n0 * n1),
                    ]
                } else {
                    thirds.clone().map(|s| rng.gen_range(s))
                };
                for (k, f) in families.iter().enumerate() {
                    let Some(c) = Parabola::through(p.map(|i| (ft[i], f.v[i]))) else {
                        continue;
                    };
                    let n = band_count(t, &f.v[lo..hi], &f.band[lo..hi], c);
                    if best[k].is_none_or(|(b, _)| n > b) {
                        best[k] = Some((n, c));
                    }
                }
            }
            // A triple alone is what every draw gives; a curve holding more is a candidate.
            for (k, (f, best)) in families.iter().zip(best).enumerate() {
                let Some((n, c)) = best.filter(|&(n, _)| n > 3) else {
                    continue;
                };
                let chance = chance_in_band(pass, span, cfg);
                let members = (lo..hi)
                    .filter(|&i| (f.v[i] - c.at(ft[i])).abs() <= f.band[i])
                    .map(|i| free[i])
                    .collect();
                seeds.push((k, n as f64 - chance, members));
            }
        }
    }
    seeds.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
    seeds.into_iter().map(|(_, _, s)| s).collect()
}

/// A family of curves a triple proposes, as the values a parabola in time runs through and each
/// photon's band about it.
struct Family {
    v: Vec<f64>,
    band: Vec<f64>,
}

impl Family {
    /// Parabolas in the gate track's residual `y`: over a long stretch the gate, centred on
    /// the station's prediction, has taken out most of the orbit's motion.
    fn gate(pass: &Pass, free: &[usize], band: f64) -> Family {
        Family {
            v: free.iter().map(|&i| pass.y[i]).collect(),
            band: vec![band; free.len()],
        }
    }

    /// Parabolas in the squared range (`r^2 - r_0^2`, whose band is `2 r` times the range's):
    /// a circular orbit's squared range from a station is `A - B cos(w t)`, a parabola to
    /// its fourth-order term, within a centimetre over 20 s of a 3 000 km orbit and over
    /// seconds of a low one, whatever the gate track's error there (docs/algorithm.md 10.10).
    fn squared(pass: &Pass, free: &[usize], band: f64) -> Family {
        let r0 = pass.r[0];
        Family {
            v: free
                .iter()
                .map(|&i| (pass.r[i] - r0) * (pass.r[i] + r0))
                .collect(),
            band: free.iter().map(|&i| 2.0 * pass.r[i].abs() * band).collect(),
        }
    }
}

/// The photons of epochs `t` and values `v` within their `band` of `c`: the same test as the
/// seed's own, in the AVX2 build where the processor has it.
fn band_count(t: &[f64], v: &[f64], band: &[f64], c: Parabola) -> usize {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: `avx2` is set only where the processor reports AVX2.
        return unsafe { band_count_avx2(t, v, band, c) };
    }
    band_count_plain(t, v, band, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn band_count_avx2(t: &[f64], v: &[f64], band: &[f64], c: Parabola) -> usize {
    band_count_plain(t, v, band, c)
}

/// Counted as integers, without a branch, so that the loop vectorises.
#[inline(always)]
fn band_count_plain(t: &[f64], v: &[f64], band: &[f64], c: Parabola) -> usize {
    let n: u64 = (t.iter().zip(v).zip(band))
        .map(|((&t, &v), &b)| u64::from((v - c.at(t)).abs() <= b))
        .sum();
    n as usize
}

/// The stream of triples is fixed, so a pass always gives the same seeds.
const TRIPLE_SEED: u64 = 0x7472_6970;

/// A parabola `y = c[0] + c[1] x + c[2] x^2` in `x = t - t1`.
#[derive(Clone, Copy, Debug)]
struct Parabola {
    t1: f64,
    c: [f64; 3],
}

impl Parabola {
    /// Through three points `(t, y)` of distinct epochs, `t1` the middle one's (divided
    /// differences).
    fn through(p: [(f64, f64); 3]) -> Option<Parabola> {
        let (t, y) = (p.map(|p| p.0), p.map(|p| p.1));
        let (a, b) = (t[0] - t[1], t[2] - t[1]);
        if a == 0.0 || b == 0.0 || a == b {
            return None;
        }
        let (sa, sb) = ((y[0] - y[1]) / a, (y[2] - y[1]) / b);
        let c2 = (sb - sa) / (b - a);
        Some(Parabola {
            t1: t[1],
            c: [y[1], sa - c2 * a, c2],
        })
    }

    #[inline(always)]
    fn at(&self, t: f64) -> f64 {
        let x = t - self.t1;
        self.c[0] + x * (self.c[1] + x * self.c[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photons::Photons;

    #[test]
    fn the_band_count_is_the_seed_tests_count_in_either_build() {
        // Photons and parabolas drawn at random, some photons on the band's edge: the
        // vectorised count (AVX2 where present, and the plain build) is the photon-by-photon
        // test's.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let t: Vec<f64> = (0..1001).map(|k| 0.1 * k as f64).collect();
        for _ in 0..50 {
            let c = Parabola {
                t1: rng.gen_range(0.0..100.0),
                c: [rng.gen_range(-1.0..1.0), rng.gen_range(-0.1..0.1), 1e-3],
            };
            let band = rng.gen_range(0.01..0.5);
            let y: Vec<f64> = (t.iter())
                .map(|&t| match rng.gen_range(0..4) {
                    0 => c.at(t) + band,
                    1 => c.at(t) - band,
                    _ => c.at(t) + rng.gen_range(-2.0..2.0) * band,
                })
                .collect();
            let each = (t.iter().zip(&y))
                .filter(|&(&t, &y)| (y - c.at(t)).abs() <= band)
                .count();
            let bands = vec![band; t.len()];
            assert_eq!(band_count(&t, &y, &bands, c), each);
            assert_eq!(band_count_plain(&t, &y, &bands, c), each);
        }
    }

    #[test]
    fn an_orbits_squared_range_is_one_parabola_over_a_stretch_where_its_range_is_not() {
        // 20 s of a circular orbit 3 000 km up, 80 degrees at its highest, one photon every
        // half second: the squared-range parabola through the first, middle and last photons
        // holds all 41 in the significance test's band (2 cm), the range parabola through the
        // same three fewer than ten (it is metres off between them).
        let (gm, earth): (f64, f64) = (3.986004418e14, 6.378137e6);
        let a = earth + 3.0e6;
        let (w, e) = ((gm / a.powi(3)).sqrt(), 80f64.to_radians());
        let beta = (earth * e.cos() / a).acos() - e;
        let range = |t: f64| {
            let th = w * (t + 10.0);
            let (x, y, z) = (
                a * th.sin(),
                a * th.cos() * beta.sin(),
                a * th.cos() * beta.cos() - earth,
            );
            (x * x + y * y + z * z).sqrt()
        };
        let mut photons = Photons::default();
        for k in 0..41 {
            photons.push(0.5 * k as f64, range(0.5 * k as f64));
        }
        let pass = Pass::new(&photons).unwrap();
        assert!(pass.orbital);
        let band = band_half(&Config::default());
        let all: Vec<usize> = (0..pass.len()).collect();
        let count = |f: &Family| {
            let c = Parabola::through([0, 20, 40].map(|i| (pass.t[i], f.v[i]))).unwrap();
            band_count(&pass.t, &f.v, &f.band, c)
        };
        assert_eq!(count(&Family::squared(&pass, &all, band)), 41);
        let ranges = Family {
            v: pass.r.clone(),
            band: vec![band; pass.len()],
        };
        assert!(count(&ranges) < 10, "{}", count(&ranges));
    }

    #[test]
    fn a_sparse_track_under_a_wide_gate_seeds_the_search_and_noise_alone_only_chance() {
        // 200 s at 10 Hz, a 1 km gate with a noise photon on a third of the pulses, and a track
        // curving by 40 m seen on one pulse in twenty-five (80 photons, 1 cm jitter): the grid
        // would hold 1e10 cells. The strongest seed is the track's; without the track, no
        // parabola holds more than chance and its triple.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let track = |t: f64| 400.0 + 0.2 * t + 0.001 * t * t;
        let (mut with, mut without) = (Photons::default(), Photons::default());
        for k in 0..2000 {
            let t = 0.1 * k as f64;
            if rng.gen_bool(1.0 / 3.0) {
                let r = rng.gen_range(0.0..1000.0);
                with.push(t, r);
                without.push(t, r);
            }
            if k % 25 == 0 {
                let g: f64 = rng.sample(rand_distr::StandardNormal);
                with.push(t, track(t) + 0.01 * g);
            }
        }
        let cfg = Config::default();
        let pass = Pass::new(&with).unwrap();
        let none = vec![false; pass.len()];
        let seeds = triple_seeds(&pass, &cfg, &none);
        let on_track = |i: &usize| (pass.r[*i] - track(pass.t[*i])).abs() < 0.05;
        let best = &seeds[0];
        assert!(best.len() >= 8, "{} photons", best.len());
        assert!(best.iter().all(on_track), "{best:?}");
        let pass = Pass::new(&without).unwrap();
        let seeds = triple_seeds(&pass, &cfg, &vec![false; pass.len()]);
        assert!(
            seeds.iter().all(|s| s.len() <= 5),
            "{:?}",
            seeds.iter().map(Vec::len).max()
        );
    }
}
