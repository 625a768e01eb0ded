//! The accumulator's integer semantics and the backend trait its CPU and GPU twins implement
//! (`cpu`, `gpu`), so that their accumulators are identical.

use bytemuck::{Pod, Zeroable};

use crate::error::{Error, Result};
use crate::vote::spec::floor_div;

/// Accumulator parameters, shared verbatim with the shader as a uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct HoughParams {
    pub n_a: u32,
    pub n_b: u32,
    pub n_c: u32,
    pub n_photons: u32,
    pub a0: i32,
    pub da: i32,
    pub b0: i32,
    pub db: i32,
    pub c0: i32,
    pub cw: i32,
    pub _pad: [u32; 2],
}

impl HoughParams {
    pub fn cells(&self) -> usize {
        self.n_a as usize * self.n_b as usize * self.n_c as usize
    }

    /// The intercept bin photon `(u, y)` votes for in cell `(i, j)`, if inside the grid.
    #[inline]
    pub fn bin(&self, i: u32, j: u32, u: i32, y: i32) -> Option<usize> {
        let k = self.intercept(i, j, u, y);
        (0..self.n_c as i32).contains(&k).then_some(k as usize)
    }

    /// The intercept bin of photon `(u, y)` in cell `(i, j)`, inside the grid or not.
    #[inline]
    fn intercept(&self, i: u32, j: u32, u: i32, y: i32) -> i32 {
        let a = self.a0 + i as i32 * self.da;
        let b = self.b0 + j as i32 * self.db;
        let c = y - ((((a * u) >> 10) * u) >> 10) - ((b * u) >> 10);
        floor_div(c - self.c0, self.cw)
    }

    /// The slope cells `j` whose bin (`bin`) photon `(u, y)` lands inside in curvature cell
    /// `i`: the bin moves monotonically with `j` (`(B U) >> 10` grows with `B` for `U >= 0`,
    /// falls for `U < 0`, and no product leaves `i32`: `|A|, |B| <= 2^19`, `|U| <= 2^10`), so
    /// they are one run, found by bisection; the others would cost a division each for nothing.
    pub fn slopes(&self, i: u32, u: i32, y: i32) -> std::ops::Range<u32> {
        let k = |j: u32| self.intercept(i, j, u, y);
        let n_c = self.n_c as i32;
        // The first slope at which `past` holds, `past` false then true along the slopes.
        let first = |past: &dyn Fn(i32) -> bool| {
            let (mut lo, mut hi) = (0u32, self.n_b);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if past(k(mid)) {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            lo
        };
        if u >= 0 {
            first(&|k| k < n_c)..first(&|k| k < 0)
        } else {
            first(&|k| k >= 0)..first(&|k| k >= n_c)
        }
    }
}

/// Where the accumulator is filled and its strongest cell found.
pub trait HoughBackend: Sync {
    fn name(&self) -> String;
    /// The strongest cell of the accumulator of the photons `(u, y)`, whose cells are
    /// `(i * n_b + j) * n_c + k`, and its count: the largest count, the lowest cell on ties.
    fn peak(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<(usize, u32)>;
}

/// The strongest of `(cell, count)` candidates, as [`HoughBackend::peak`] defines it.
pub fn strongest(cells: impl Iterator<Item = (usize, u32)>) -> Option<(usize, u32)> {
    cells.max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
}

/// An accumulator of zeros, its allocation failing as an error (the grid's size follows the
/// user's `--hough-memory`), not as an abort.
pub fn zeroed(p: &HoughParams) -> Result<Vec<u32>> {
    let mut acc = Vec::new();
    acc.try_reserve_exact(p.cells()).map_err(|_| {
        Error::new(format!(
            "no memory for a Hough accumulator of {} MiB; lower --hough-memory",
            (p.cells() as u64 * 4) >> 20
        ))
    })?;
    acc.resize(p.cells(), 0);
    Ok(acc)
}
