//! A fit's leverage: the variance of its fitted value at a time, per unit noise variance, from
//! the coefficients' covariance; the growth's bands, the judged residuals and PRESS take it.

use super::{Poly, PASS_DEGREE};

impl Poly {
    /// Variance of the fitted value at `t`, per unit noise variance.
    pub fn leverage(&self, t: f64) -> f64 {
        let mut v = [0.0];
        self.leverages_into::<1>(&[t], &mut v);
        v[0]
    }

    /// [`Poly::leverage`] at each of `ts`, the same arithmetic in the same order: a PRESS takes
    /// every point's, and one leverage's sum is a chain of dependent additions, so four
    /// points' sums run side by side.
    pub fn leverages(&self, ts: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; ts.len()];
        self.leverages_into::<4>(ts, &mut out);
        out
    }

    /// `LANES` points at a time.
    fn leverages_into<const LANES: usize>(&self, ts: &[f64], out: &mut [f64]) {
        let n = self.c.len();
        // Each lane's basis, one row of `n` after another, on the stack where it fits (every
        // degree a pass's trend takes, `PASS_DEGREE`): this runs for every photon near a
        // growing track, and for every return of a pass's trend.
        let mut stack = [[0.0; PASS_DEGREE + 1]; LANES];
        let mut heap = Vec::new();
        let phi: &mut [f64] = if n <= PASS_DEGREE + 1 {
            stack.as_flattened_mut()
        } else {
            heap.resize(LANES * n, 0.0);
            &mut heap
        };
        for (ts, out) in ts.chunks(LANES).zip(out.chunks_mut(LANES)) {
            let mut slope = [0.0; LANES];
            for (l, &t) in ts.iter().enumerate() {
                // dR/du = r0 / R carries the squared model's variance over to the range.
                slope[l] = 1.0 / self.stretch(self.u(t));
                powers((t - self.t0) / self.scale, &mut phi[l * n..][..n]);
            }
            // A lane past the last point keeps the basis before it; its sum is not written.
            let rows: [&[f64]; LANES] = std::array::from_fn(|l| &phi[l * n..][..n]);
            let mut v = [0.0; LANES];
            for i in 0..n {
                for j in 0..n {
                    let c = self.cov[i * n + j];
                    for l in 0..LANES {
                        v[l] += rows[l][i] * c * rows[l][j];
                    }
                }
            }
            for (l, o) in out.iter_mut().enumerate() {
                *o = v[l].max(0.0) * slope[l] * slope[l];
            }
        }
    }

    /// An upper bound on [`Poly::leverage`] at `t`, a few products: with `m = max(1, |x|)`
    /// every `|x^i| <= m^i`, so the quadratic form is at most `cov_abs * m^(2 (n - 1))`. A
    /// residual beyond what this bound could excuse need not have its leverage computed.
    pub fn leverage_bound(&self, t: f64) -> f64 {
        let slope = 1.0 / self.stretch(self.u(t));
        let m = ((t - self.t0) / self.scale).abs().max(1.0);
        let mut v = self.cov_abs;
        for _ in 1..self.c.len() {
            v *= m * m;
        }
        v * slope * slope
    }
}

/// `x^i` for `i` in `0..row.len()`, each exactly as `x.powi(i)` computes it (one product by
/// repeated squaring, the powers `x^(2^k)` taken in rising `k`), at one product a power.
fn powers(x: f64, row: &mut [f64]) {
    // `x^(2^k)`, up to the largest power of two below `row.len()`.
    let mut square = [0.0; usize::BITS as usize];
    let mut a = x;
    for (k, s) in square.iter_mut().enumerate() {
        if 1usize << k >= row.len().max(1) {
            break;
        }
        *s = a;
        a *= a;
    }
    for i in 0..row.len() {
        row[i] = if i == 0 {
            1.0
        } else {
            let k = usize::BITS - 1 - i.leading_zeros();
            let rest = i - (1 << k);
            // powi multiplies the lower bits' product by the top power last.
            if rest == 0 {
                square[k as usize]
            } else {
                row[rest] * square[k as usize]
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::fit_poly;

    #[test]
    fn powers_and_leverages_are_powi_and_leverage_bit_for_bit() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let v = 6.0 * next() - 3.0;
            let mut row = [0.0; 20];
            powers(v, &mut row);
            for (i, p) in row.iter().enumerate() {
                assert_eq!(p.to_bits(), v.powi(i as i32).to_bits(), "{v}^{i}");
            }
        }
        // Every degree a leverage is taken at, both models, points inside and past the fit.
        for degree in 0..=PASS_DEGREE + 2 {
            for squared in [false, true] {
                let t: Vec<f64> = (0..40).map(|k| 100.0 + 0.5 * k as f64).collect();
                let r: Vec<f64> = (t.iter())
                    .map(|&x| 7e6 + 300.0 * (x - 100.0) + 0.01 * next())
                    .collect();
                let Some(fit) = fit_poly(&t, &r, None, degree, squared) else {
                    continue;
                };
                let at: Vec<f64> = (0..23).map(|_| 80.0 + 60.0 * next()).collect();
                let batch = fit.poly.leverages(&at);
                for (&x, &b) in at.iter().zip(&batch) {
                    let one = fit.poly.leverage(x);
                    assert_eq!(b.to_bits(), one.to_bits());
                    assert_eq!(one.to_bits(), reference_leverage(&fit.poly, x).to_bits());
                }
            }
        }
    }

    /// The leverage as it was written before `powers`: `powi` and one sum.
    fn reference_leverage(p: &Poly, t: f64) -> f64 {
        let slope = 1.0 / p.stretch(p.u(t));
        let x = (t - p.t0) / p.scale;
        let n = p.c.len();
        let phi: Vec<f64> = (0..n).map(|i| x.powi(i as i32)).collect();
        let mut v = 0.0;
        for i in 0..n {
            for j in 0..n {
                v += phi[i] * p.cov[i * n + j] * phi[j];
            }
        }
        v.max(0.0) * slope * slope
    }
}
