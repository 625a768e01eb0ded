//! The CPU accumulator: photons in parallel chunks, their votes summed.

use rayon::prelude::*;

use crate::baselines::hough::spec::{strongest, zeroed, HoughBackend, HoughParams};
use crate::error::{Error, Result};

/// The reference: curvature slabs in parallel, each owned by one thread (no atomics needed).
pub struct CpuHough;

impl HoughBackend for CpuHough {
    fn name(&self) -> String {
        "cpu".into()
    }

    fn peak(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<(usize, u32)> {
        let acc = self.accumulate(p, u, y)?;
        strongest(acc.into_iter().enumerate()).ok_or_else(|| Error::new("an empty Hough grid"))
    }
}

impl CpuHough {
    /// The accumulator, `(i * n_b + j) * n_c + k`, of the photons `(u, y)`.
    pub fn accumulate(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<Vec<u32>> {
        let slab = p.n_b as usize * p.n_c as usize;
        let mut acc = zeroed(p)?;
        acc.par_chunks_mut(slab).enumerate().for_each(|(i, s)| {
            for (&u, &y) in u.iter().zip(y) {
                for j in p.slopes(i as u32, u, y) {
                    if let Some(k) = p.bin(i as u32, j, u, y) {
                        s[j as usize * p.n_c as usize + k] += 1;
                    }
                }
            }
        });
        Ok(acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_photon_on_a_parabola_votes_for_its_cell() {
        let p = HoughParams {
            n_a: 21,
            n_b: 21,
            n_c: 11,
            n_photons: 0,
            a0: -1000,
            da: 100,
            b0: -1000,
            db: 100,
            c0: 0,
            cw: 100,
            _pad: [0; 2],
        };
        // y = 550 + 300 u - 200 u^2 at u = 0.5 (U = 512): 650.
        assert_eq!(p.bin(8, 13, 512, 650), Some(5));
        assert_eq!(p.bin(8, 13, 512, 650 + 1200), None);
        let acc = CpuHough.accumulate(&p, &[512, -512], &[650, 350]).unwrap();
        let total: usize = acc.iter().map(|&v| v as usize).sum();
        assert_eq!(total, 2 * 21 * 21 - missing(&p));
        assert_eq!(acc[(8 * 21 + 13) * 11 + 5], 2);
    }

    #[test]
    fn the_slopes_bisected_are_every_slope_a_photon_votes_in_and_only_those() {
        let p = HoughParams {
            n_a: 9,
            n_b: 41,
            n_c: 13,
            n_photons: 0,
            a0: -4000,
            da: 1000,
            b0: -4000,
            db: 200,
            c0: 100,
            cw: 150,
            _pad: [0; 2],
        };
        let mut seed = 11u64;
        for _ in 0..2000 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let u = ((seed >> 33) % 2049) as i32 - 1024;
            let y = ((seed >> 13) % 4000) as i32 - 1000;
            for i in 0..p.n_a {
                let votes: Vec<u32> = (0..p.n_b)
                    .filter(|&j| p.bin(i, j, u, y).is_some())
                    .collect();
                let run: Vec<u32> = p.slopes(i, u, y).collect();
                assert_eq!(votes, run, "u {u} y {y} i {i}");
            }
        }
    }

    /// Votes that fall outside the intercept range, for the two test photons.
    fn missing(p: &HoughParams) -> usize {
        let mut m = 0;
        for (u, y) in [(512, 650), (-512, 350)] {
            for i in 0..p.n_a {
                for j in 0..p.n_b {
                    m += p.bin(i, j, u, y).is_none() as usize;
                }
            }
        }
        m
    }
}
