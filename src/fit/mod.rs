//! Weighted least-squares polynomials (nalgebra), degree by BIC, and piecewise fits that split a
//! segment while its residuals show structure the jitter alone cannot explain.
//!
//! Times are shifted to the segment's centre and scaled to [-1, 1], ranges shifted by their
//! weighted mean, so a cubic over minutes at lunar range keeps its millimetres in f64.
//!
//! A range measured from a station is the length of a relative position that moves almost
//! polynomially, so its square is close to a polynomial where the range itself is not (a LEO pass
//! near closest approach). The squared model fits `u = (R^2 - r0^2) / (2 r0)` (metres, about
//! `R - r0`) and evaluates `R = sqrt(r0^2 + 2 r0 u)`; growth lets BIC pick it per segment.

use nalgebra::{DMatrix, DVector};

mod leverage;
pub mod orbit;
mod piecewise;

pub use piecewise::{fit_piecewise, in_range_model, Begins, Piecewise, Segment, WRITTEN_DEGREE};

/// `sum coeffs[i] x^i` by Horner's rule: a trajectory segment of TRAJ.json, or a scenario's
/// true polynomial, at `x = t - t0`.
pub fn horner(coeffs: &[f64], x: f64) -> f64 {
    coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// A polynomial `u = sum c_i x^i` in scaled time `x = (t - t0) / scale`, with the covariance of
/// its coefficients per unit variance (for prediction bands): range `r0 + u`, or in the squared
/// model (see the module doc) `sqrt(r0^2 + 2 r0 u)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Poly {
    pub t0: f64,
    pub scale: f64,
    pub r0: f64,
    pub c: Vec<f64>,
    /// (X^T W X)^-1, row-major, `c.len()^2` entries.
    pub cov: Vec<f64>,
    /// The sum of `cov`'s magnitudes, for [`Poly::leverage_bound`].
    pub cov_abs: f64,
    pub squared: bool,
}

impl Poly {
    fn u(&self, t: f64) -> f64 {
        let x = (t - self.t0) / self.scale;
        self.c.iter().rev().fold(0.0, |acc, &a| acc * x + a)
    }

    /// `sqrt(1 + 2 u / r0)` = R / r0 in the squared model (1 otherwise); never below a
    /// millionth, where an extrapolation would pass through the station.
    fn stretch(&self, u: f64) -> f64 {
        if self.squared {
            (1.0 + 2.0 * u / self.r0).max(1e-12).sqrt()
        } else {
            1.0
        }
    }

    pub fn eval(&self, t: f64) -> f64 {
        let u = self.u(t);
        // r0 + 2u / (1 + sqrt(1 + 2u / r0)) is sqrt(r0^2 + 2 r0 u) without the cancellation.
        self.r0 + 2.0 * u / (1.0 + self.stretch(u))
    }

    /// Coefficients of `R(t) = sum a_i (t - t0)^i` in SI units; the range model only (the
    /// written trajectories are fitted in it).
    pub fn si_coeffs(&self) -> Vec<f64> {
        debug_assert!(!self.squared);
        let mut a: Vec<f64> = self
            .c
            .iter()
            .enumerate()
            .map(|(i, &c)| c / self.scale.powi(i as i32))
            .collect();
        a[0] += self.r0;
        a
    }

    pub fn degree(&self) -> usize {
        self.c.len() - 1
    }
}

/// A fit and its weighted residual sum of squares over `n` points (sum of weights `w_sum`).
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub poly: Poly,
    pub rss: f64,
    pub w_sum: f64,
    pub n: usize,
}

impl Fit {
    /// Residual variance with the fitted parameters' degrees of freedom removed.
    pub fn variance(&self) -> f64 {
        let dof = self.w_sum - self.poly.c.len() as f64;
        if dof > 0.0 {
            self.rss / dof
        } else {
            f64::INFINITY
        }
    }

    fn bic(&self) -> f64 {
        let n = self.w_sum.max(1.0);
        n * (self.rss / n).max(1e-300).ln() + self.poly.c.len() as f64 * n.ln()
    }
}

/// Weighted least squares of degree `deg`, of the range or (`squared`) of the squared model;
/// `None` when there are too few points, the normal matrix is singular (all points at one
/// epoch) or, for the squared model, a range is not positive. `rss` is in range units for both
/// (in the squared model to within the residual over the range, `e / R`).
pub fn fit_poly(t: &[f64], r: &[f64], w: Option<&[f64]>, deg: usize, squared: bool) -> Option<Fit> {
    Nested::new(t, r, w, deg, squared)?.fit(deg)
}

/// The QR factorisation of one weighted design matrix `[1, x, .., x^deg | target]`, which
/// holds the least-squares fit of every degree up to `deg`: Householder QR treats the columns
/// in order, so the leading `d + 1` columns of `R` and entries of `Q^T b` are those of the
/// degree-`d` problem. One factorisation serves all of `fit_bic`'s degrees.
struct Nested {
    t0: f64,
    scale: f64,
    r0: f64,
    n: usize,
    w_sum: f64,
    squared: bool,
    deg: usize,
    /// `[R, Q^T b]`, at least `deg + 2` rows.
    tri: DMatrix<f64>,
}

impl Nested {
    fn new(t: &[f64], r: &[f64], w: Option<&[f64]>, deg: usize, squared: bool) -> Option<Nested> {
        let n = t.len();
        let wt = |i: usize| w.map_or(1.0, |w| w[i]);
        let w_sum: f64 = (0..n).map(wt).sum();
        if n <= deg || w_sum <= deg as f64 || (squared && r.iter().any(|&x| x <= 0.0)) {
            return None;
        }
        let (tmin, tmax) = t
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let t0 = 0.5 * (tmin + tmax);
        let scale = (0.5 * (tmax - tmin)).max(1e-9);
        let r0 = (0..n).map(|i| wt(i) * r[i]).sum::<f64>() / w_sum;
        // The squared model's u has the spread of the range times R / r0: weights (r0 / R)^2
        // keep every photon's say.
        let target = |i: usize| {
            if squared {
                (r[i] - r0) * (r[i] + r0) / (2.0 * r0)
            } else {
                r[i] - r0
            }
        };
        let weight = |i: usize| {
            if squared {
                wt(i) * (r0 / r[i]).powi(2)
            } else {
                wt(i)
            }
        };
        // Least squares by QR of the weighted design matrix with the targets as a last column,
        // in blocks of rows so that memory stays bounded whatever the count: each block's rows
        // are stacked under the triangle so far and factored again, leaving `[R, Q^T b]`. QR
        // works on the design matrix itself, not on its square, so it keeps the digits the
        // normal equations' condition number would cost.
        let m = deg + 1;
        let mut tri = DMatrix::<f64>::zeros(0, m + 1);
        let mut rows = 0;
        while rows < n {
            let take = (n - rows).min(QR_BLOCK);
            // Rows of zeros pad a short stack: they change no sum of squares, and the
            // factorisation then always sees at least as many rows as columns.
            let mut a = DMatrix::<f64>::zeros((tri.nrows() + take).max(m + 1), m + 1);
            a.view_mut((0, 0), (tri.nrows(), m + 1)).copy_from(&tri);
            for k in 0..take {
                let i = rows + k;
                let x = (t[i] - t0) / scale;
                let sw = weight(i).sqrt();
                let row = tri.nrows() + k;
                let mut phi = 1.0;
                for j in 0..m {
                    a[(row, j)] = sw * phi;
                    phi *= x;
                }
                a[(row, m)] = sw * target(i);
            }
            tri = a.qr().r();
            rows += take;
        }
        Some(Nested {
            t0,
            scale,
            r0,
            n,
            w_sum,
            squared,
            deg,
            tri,
        })
    }

    /// The fit of degree `d <= deg` to the points the factorisation was made of.
    fn fit(&self, d: usize) -> Option<Fit> {
        let n = self.n;
        if n <= d || self.w_sum <= d as f64 {
            return None;
        }
        let (m, tri) = (d + 1, &self.tri);
        if (0..m).any(|k| tri[(k, k)] == 0.0) {
            return None;
        }
        let tri_r = tri.view((0, 0), (m, m)).upper_triangle();
        let qtb: DVector<f64> = tri.view((0, self.deg + 1), (m, 1)).column(0).into_owned();
        let c = tri_r.solve_upper_triangular(&qtb)?;
        let r_inv = tri_r.solve_upper_triangular(&DMatrix::identity(m, m))?;
        // (A^T W A)^-1 = R^-1 R^-T.
        let inv = &r_inv * r_inv.transpose();
        if c.iter().chain(inv.iter()).any(|v| !v.is_finite()) {
            return None;
        }
        let poly = Poly {
            t0: self.t0,
            scale: self.scale,
            r0: self.r0,
            c: c.iter().copied().collect(),
            cov: inv.transpose().iter().copied().collect(),
            cov_abs: inv.iter().map(|v| v.abs()).sum(),
            squared: self.squared,
        };
        // The residual sum of squares is what the factorisation leaves below the fit's rows of
        // `Q^T b`: no pass over the points. In the squared model that is u's weighted residual,
        // which is the range's to within the residual over the range (e / R, 1e-8).
        let rss = (m..=self.deg + 1)
            .map(|k| tri[(k, self.deg + 1)].powi(2))
            .sum();
        Some(Fit {
            poly,
            rss,
            w_sum: self.w_sum,
            n,
        })
    }
}

/// Rows factored at once by `fit_poly`'s QR: a few hundred kilobytes of matrix, whatever the
/// photon count.
const QR_BLOCK: usize = 4096;

/// "Strong" evidence on Kass and Raftery's scale, for [`Model::evidence`]: smallest-BIC
/// alone takes a chance term now and then (a quadratic's own photons can favour a cubic by a
/// small margin), and a spurious term costs the ends of a trajectory most.
pub const STRONG_EVIDENCE: f64 = 6.0;

/// Degrees the squared model may take beyond the range model's largest in a track's pieces
/// (a whole pass's trajectory may take more: `extract::polish`). A pass's squared
/// range is a quadratic for a straight, uniform flight; the orbit's curvature and the
/// Earth's turning add small terms of higher order, which over minutes reach centimetres
/// (a 270 s MLRS Stella pass, its station's flags: squared quartic 1.6 cm RMS, quintic 1.26,
/// sextic 1.19).
const ORBIT_TERMS: usize = 2;

/// The squared model's highest degree over a whole pass: over a 20-minute LEO pass the
/// squared range's series needs about 10 terms to reach the millimetre (the orbit's angle swept
/// is 0.6 rad about the pass's middle); more would only follow the noise.
pub const PASS_DEGREE: usize = 14;

/// The shortest span (s) that earns those terms. The squared quartic's coefficient is about
/// `omega^2 v^2 / (6 R)` (orbital rate `omega`, speed `v`, range `R`): 4e-6 m/s^4 for a LEO
/// object at 1000 km, whose best squared cubic then errs by a centimetre over 24 s (51 s for
/// LAGEOS); over shorter spans the extra terms could only follow noise.
const ORBIT_SPAN: f64 = 20.0;

/// Which polynomials a fit may take: any degree up to `free` by the smallest BIC, one above
/// `free` (up to `max`) only where it beats the lower degrees' BIC by `evidence` and predicts
/// each point from the others better (`press`); of each degree
/// the range model, or (`squared`) the squared model where it fits much better. Over an
/// orbital span (`ORBIT_SPAN`) the squared model may go `orbit` degrees beyond `max`, each on
/// strong evidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    pub max: usize,
    pub free: usize,
    pub evidence: f64,
    pub squared: bool,
    pub orbit: usize,
}

impl Model {
    /// The range model, every degree up to `max` by the smallest BIC (`ORBIT_TERMS` beyond
    /// it where the squared model is allowed).
    pub fn upto(max: usize) -> Model {
        Model {
            max,
            free: max,
            evidence: 0.0,
            squared: false,
            orbit: ORBIT_TERMS,
        }
    }
}

/// The fit [`Model`] picks: the lowest degree that no allowed higher degree beats.
pub fn fit_bic(t: &[f64], r: &[f64], w: Option<&[f64]>, model: Model) -> Option<Fit> {
    let mut best: Option<Fit> = None;
    let span =
        t.iter().fold(f64::MIN, |a, &b| a.max(b)) - t.iter().fold(f64::MAX, |a, &b| a.min(b));
    let top = model.max
        + if model.squared && span >= ORBIT_SPAN {
            model.orbit
        } else {
            0
        };
    // One factorisation a model, at the highest degree the points allow.
    let n = t.len();
    let w_sum: f64 = w.map_or(n as f64, |w| w.iter().sum());
    let allowed = |d: usize| (0..=d).rev().find(|&k| n > k && w_sum > k as f64);
    let range_qr = allowed(model.max).and_then(|d| Nested::new(t, r, w, d, false));
    let squared_qr = (model.squared)
        .then(|| allowed(top).and_then(|d| Nested::new(t, r, w, d, true)))
        .flatten();
    for d in 0..=top {
        let range = (range_qr.as_ref())
            .filter(|q| d <= q.deg)
            .and_then(|q| q.fit(d));
        let squared = (squared_qr.as_ref())
            .filter(|q| d <= q.deg)
            .and_then(|q| q.fit(d));
        // The squared model stands in for the range model of its degree on strong evidence
        // only: where the range is a polynomial, chance alone must not swap their extrapolations.
        let fit = match (range, squared) {
            (Some(a), Some(b)) if b.bic() < a.bic() - STRONG_EVIDENCE => b,
            (a, b) => match a.or(b) {
                Some(f) => f,
                None => continue,
            },
        };
        let margin = if d > model.max {
            model.evidence.max(STRONG_EVIDENCE)
        } else if d > model.free {
            model.evidence
        } else {
            0.0
        };
        // A term taken on evidence must also predict: the fit's leave-one-out residuals
        // (PRESS) must shrink, or the term only bends the fit towards its own photons.
        let predicts = |b: &Fit| margin == 0.0 || press(&fit, t, r, w) < press(b, t, r, w);
        if best
            .as_ref()
            .is_none_or(|b| fit.bic() < b.bic() - margin && predicts(b))
        {
            best = Some(fit);
        }
    }
    best
}

/// The sum of squared deleted residuals (PRESS): each point's residual about the fit made
/// without it, `e / (1 - h)` with `h` its leverage.
pub fn press(fit: &Fit, t: &[f64], r: &[f64], w: Option<&[f64]>) -> f64 {
    let lev = fit.poly.leverages(t);
    (0..t.len())
        .map(|i| {
            let wi = w.map_or(1.0, |w| w[i]);
            let h = (wi * lev[i]).min(1.0 - 1e-9);
            wi * ((r[i] - fit.poly.eval(t[i])) / (1.0 - h)).powi(2)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horner_evaluates_coefficients_lowest_first() {
        assert_eq!(horner(&[], 3.0), 0.0);
        assert_eq!(horner(&[1.0, 2.0, 3.0], 2.0), 1.0 + 4.0 + 12.0);
    }

    #[test]
    fn press_is_the_sum_of_the_refits_without_each_point() {
        // The deleted residual e / (1 - h) is the residual about the fit made without the
        // point: PRESS against the 30 refits themselves, for a weighted cubic.
        let t: Vec<f64> = (0..30).map(|k| 100.0 + 0.5 * k as f64).collect();
        let r: Vec<f64> = (t.iter().enumerate())
            .map(|(k, &x)| {
                let x = x - 100.0;
                5.0 + 0.3 * x - 0.01 * x * x + 0.02 * ((k * 7919 % 13) as f64 - 6.0)
            })
            .collect();
        let w: Vec<f64> = (0..30).map(|k| 1.0 + (k % 3) as f64).collect();
        let fit = fit_poly(&t, &r, Some(&w), 3, false).unwrap();
        let refits: f64 = (0..30)
            .map(|i| {
                let keep = |v: &[f64]| -> Vec<f64> {
                    (v.iter().enumerate())
                        .filter(|&(k, _)| k != i)
                        .map(|(_, &x)| x)
                        .collect()
                };
                let without = fit_poly(&keep(&t), &keep(&r), Some(&keep(&w)), 3, false).unwrap();
                w[i] * (r[i] - without.poly.eval(t[i])).powi(2)
            })
            .sum();
        let p = press(&fit, &t, &r, Some(&w));
        assert!((p - refits).abs() <= 1e-9 * refits, "{p} against {refits}");
    }

    #[test]
    fn recovers_a_cubic_exactly_at_lunar_range() {
        let t: Vec<f64> = (0..200).map(|k| 1000.0 + k as f64 * 0.1).collect();
        let truth = |x: f64| {
            3.9e8 + 300.0 * (x - 1005.0) + 0.01 * (x - 1005.0).powi(2) - 1e-4 * (x - 1005.0).powi(3)
        };
        let r: Vec<f64> = t.iter().map(|&x| truth(x)).collect();
        let f = fit_poly(&t, &r, None, 3, false).unwrap();
        for &x in &t {
            assert!((f.poly.eval(x) - truth(x)).abs() < 1e-5);
        }
        let a = f.poly.si_coeffs();
        let at = |x: f64| {
            a.iter()
                .rev()
                .fold(0.0, |acc, &c| acc * (x - f.poly.t0) + c)
        };
        assert!((at(1003.0) - truth(1003.0)).abs() < 1e-4);
    }

    /// `n` epochs `dt` apart and `truth` plus deterministic pseudo-noise of up to `amplitude`.
    fn sampled(
        n: usize,
        dt: f64,
        amplitude: f64,
        truth: impl Fn(f64) -> f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let noise = |k: usize| amplitude * ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        let r = t
            .iter()
            .enumerate()
            .map(|(k, &x)| truth(x) + noise(k))
            .collect();
        (t, r)
    }

    #[test]
    fn bic_prefers_the_true_degree() {
        let (t, r) = sampled(400, 0.05, 0.005, |x| 14.0 - 0.3 * x + 0.012 * x * x);
        let f = fit_bic(&t, &r, None, Model::upto(3)).unwrap();
        assert_eq!(f.poly.degree(), 2);
    }

    #[test]
    fn a_long_curve_is_split_into_adequate_segments() {
        let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.2).collect();
        let r: Vec<f64> = t.iter().map(|&x| 6e6 * (x / 300.0).cos()).collect();
        let p = fit_piecewise(&t, &r, None, Model::upto(3), 20).unwrap();
        assert!(p.segments.len() > 1);
        let worst = t
            .iter()
            .zip(&r)
            .map(|(&x, &y)| (p.eval(x) - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "worst residual {worst}");
    }

    #[test]
    fn a_pass_overhead_is_a_quadratic_in_the_squared_model_and_written_in_range() {
        // Straight relative motion at 7 km/s past a closest approach of 800 km: R^2 is exactly
        // quadratic in t, R is not a low polynomial at all.
        let t: Vec<f64> = (0..120).map(|k| -30.0 + k as f64 * 0.5).collect();
        let truth = |x: f64| (8e5f64.powi(2) + (7e3 * x).powi(2)).sqrt();
        let r: Vec<f64> = t.iter().map(|&x| truth(x)).collect();
        let model = Model {
            squared: true,
            ..Model::upto(3)
        };
        let f = fit_bic(&t, &r, None, model).unwrap();
        assert!(f.poly.squared && f.poly.degree() == 2);
        // It extrapolates: 10 s past the data, within a millimetre.
        assert!((f.poly.eval(40.0) - truth(40.0)).abs() < 1e-3);
        let range = fit_bic(&t, &r, None, Model::upto(3)).unwrap();
        assert!((range.rss / t.len() as f64).sqrt() > 1.0);
        // Written out in range polynomials, it still follows the truth to 0.1 mm, in one piece
        // over the minute, and every photon is counted once.
        let pw = Piecewise::single(t[0], t[t.len() - 1], f);
        let w = vec![1.0; t.len()];
        let out = in_range_model(&pw, (&t, &r, &w));
        assert_eq!(out.segments.len(), 1);
        assert!(out.segments.iter().all(|s| !s.fit.poly.squared));
        assert_eq!(out.segments.iter().map(|s| s.fit.n).sum::<usize>(), t.len());
        assert_eq!(out.span(), (t[0], t[t.len() - 1]));
        for &x in &t {
            assert!((out.eval(x) - truth(x)).abs() < 1.5e-4, "at {x}");
        }
    }

    #[test]
    fn a_whole_leo_pass_is_written_in_few_range_pieces_that_follow_it() {
        // Straight motion at 7 km/s past 1000 km for 15 minutes: the range's branch points
        // lie 143 s off closest approach, so no one range polynomial reaches over the pass,
        // but a few of at most `WRITTEN_DEGREE` do, to 0.1 mm, each after the first saying so.
        let truth = |x: f64| (1e6f64.powi(2) + (7e3 * x).powi(2)).sqrt();
        let t: Vec<f64> = (0..9000).map(|k| -450.0 + k as f64 * 0.1).collect();
        let r: Vec<f64> = t.iter().map(|&x| truth(x)).collect();
        let model = Model {
            squared: true,
            ..Model::upto(3)
        };
        let f = fit_bic(&t, &r, None, model).unwrap();
        let w = vec![1.0; t.len()];
        let out = in_range_model(&Piecewise::single(t[0], t[t.len() - 1], f), (&t, &r, &w));
        assert!(
            (2..=4).contains(&out.segments.len()),
            "{} pieces",
            out.segments.len()
        );
        assert_eq!(out.segments[0].begins, Begins::First);
        assert!(out.segments[1..].iter().all(|s| s.begins == Begins::Reach));
        assert!(out
            .segments
            .iter()
            .all(|s| s.fit.poly.degree() <= WRITTEN_DEGREE));
        // The written coefficients themselves, as a reader of TRAJ.json evaluates them.
        for (&x, &y) in t.iter().zip(&r).step_by(7) {
            let s = out.segment(x);
            let e = horner(&s.fit.poly.si_coeffs(), x - s.fit.poly.t0) - y;
            assert!(e.abs() < 1.5e-4, "{e} m at {x} s");
        }
    }

    #[test]
    fn a_long_orbital_pass_earns_higher_squared_terms_and_bridges_its_gap() {
        // A circular orbit 1000 km up, its plane 10 degrees off the station, seen from 60 to
        // 200 s after closest approach (1.56e6 to 2.4e6 m) at 10 Hz, 5 mm of noise, nothing
        // seen from 110 to 150 s.
        let (rs, re, tilt) = (7.378e6f64, 6.378e6f64, 10f64.to_radians());
        let omega = (3.986e14 / rs.powi(3)).sqrt();
        let truth = |x: f64| {
            let (s, c) = (omega * x).sin_cos();
            let p = [rs * s, rs * c * tilt.sin(), rs * c * tilt.cos() - re];
            p.iter().map(|v| v * v).sum::<f64>().sqrt()
        };
        let (t, r) = sampled(1400, 0.1, 0.005, |x| truth(60.0 + x));
        let t: Vec<f64> = t.iter().map(|x| 60.0 + x).collect();
        let keep: Vec<usize> = (0..t.len())
            .filter(|&i| (t[i] - 130.0).abs() >= 20.0)
            .collect();
        let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let model = Model {
            squared: true,
            ..Model::upto(3)
        };
        let f = fit_bic(&pick(&t), &pick(&r), None, model).unwrap();
        assert!(
            f.poly.squared && f.poly.degree() > 3,
            "degree {}",
            f.poly.degree()
        );
        for x in [110.0, 120.0, 130.0, 140.0, 150.0] {
            let e = f.poly.eval(x) - truth(x);
            assert!(e.abs() < 0.01, "{e} m at {x} s");
        }
        // Over 15 s the squared cubic is within a millimetre: no more terms.
        let short: Vec<usize> = (0..150).collect();
        let pick = |v: &[f64]| short.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let f = fit_bic(&pick(&t), &pick(&r), None, model).unwrap();
        assert!(f.poly.degree() <= 3);
    }

    #[test]
    fn the_squared_model_needs_strong_evidence_to_replace_a_polynomial_range() {
        let (t, r) = sampled(300, 0.1, 0.01, |x| 1.6e6 + 2900.0 * x + 18.0 * x * x);
        let model = Model {
            squared: true,
            ..Model::upto(3)
        };
        assert!(!fit_bic(&t, &r, None, model).unwrap().poly.squared);
    }

    #[test]
    fn the_leverage_bound_holds_inside_and_far_beyond_the_span() {
        // A LEO-like pass: the squared model's slope and degrees up to five, weighted.
        let (t, r) = sampled(300, 0.1, 0.01, |x| 1.2e6 + 6e3 * x + 40.0 * x * x);
        let w: Vec<f64> = (0..t.len()).map(|k| 0.5 + (k % 7) as f64 / 7.0).collect();
        for deg in 0..=5 {
            for squared in [false, true] {
                let p = fit_poly(&t, &r, Some(&w), deg, squared).unwrap().poly;
                let mut inside: f64 = 0.0;
                for k in -600..=900 {
                    let x = k as f64 * 0.1;
                    let (lev, bound) = (p.leverage(x), p.leverage_bound(x));
                    assert!(
                        lev <= bound,
                        "degree {deg} squared {squared} at {x}: {lev} > {bound}"
                    );
                    if (0.0..=29.9).contains(&x) {
                        inside = inside.max(bound);
                    }
                }
                // Worth it: inside the span the band it passes is at most 1.3 times the exact
                // one up to the cubic (the range model's highest; 1.22 here), 5 beyond (4.5).
                let most = if deg <= 3 { 1.3 } else { 5.0 };
                assert!((1.0 + inside).sqrt() < most, "degree {deg}: {inside}");
            }
        }
    }

    #[test]
    fn too_few_points_give_no_fit() {
        assert!(fit_poly(&[1.0, 2.0], &[1.0, 2.0], None, 2, false).is_none());
        assert!(fit_poly(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0], None, 1, false).is_none());
    }
}
