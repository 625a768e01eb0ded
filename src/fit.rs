//! Weighted least-squares polynomials (nalgebra), degree by BIC, and piecewise fits that split a
//! segment while its residuals show structure the jitter alone cannot explain.
//!
//! Times are shifted to the segment's centre and scaled to [-1, 1], ranges shifted by their
//! weighted mean, so a cubic over minutes at lunar range keeps its millimetres in f64.

use nalgebra::{DMatrix, DVector};

/// A polynomial in scaled time `x = (t - t0) / scale`, range `r0 + sum c_i x^i`, with the
/// covariance of its coefficients per unit variance (for prediction bands).
#[derive(Clone, Debug, PartialEq)]
pub struct Poly {
    pub t0: f64,
    pub scale: f64,
    pub r0: f64,
    pub c: Vec<f64>,
    /// (X^T W X)^-1, row-major, `c.len()^2` entries.
    pub cov: Vec<f64>,
}

impl Poly {
    pub fn eval(&self, t: f64) -> f64 {
        let x = (t - self.t0) / self.scale;
        self.r0 + self.c.iter().rev().fold(0.0, |acc, &a| acc * x + a)
    }

    /// Variance of the fitted value at `t`, per unit noise variance.
    pub fn leverage(&self, t: f64) -> f64 {
        let x = (t - self.t0) / self.scale;
        let n = self.c.len();
        let phi: Vec<f64> = (0..n).map(|i| x.powi(i as i32)).collect();
        let mut v = 0.0;
        for i in 0..n {
            for j in 0..n {
                v += phi[i] * self.cov[i * n + j] * phi[j];
            }
        }
        v.max(0.0)
    }

    /// Coefficients of `R(t) = sum a_i (t - t0)^i` in SI units.
    pub fn si_coeffs(&self) -> Vec<f64> {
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
#[derive(Clone, Debug)]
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

/// Weighted least squares of degree `deg`; `None` when there are too few points or the
/// normal matrix is singular (all points at one epoch).
pub fn fit_poly(t: &[f64], r: &[f64], w: Option<&[f64]>, deg: usize) -> Option<Fit> {
    let n = t.len();
    let wt = |i: usize| w.map_or(1.0, |w| w[i]);
    let w_sum: f64 = (0..n).map(wt).sum();
    if n <= deg || w_sum <= deg as f64 {
        return None;
    }
    let (tmin, tmax) = t
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let t0 = 0.5 * (tmin + tmax);
    let scale = (0.5 * (tmax - tmin)).max(1e-9);
    let r0 = (0..n).map(|i| wt(i) * r[i]).sum::<f64>() / w_sum;
    let m = deg + 1;
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = DVector::<f64>::zeros(m);
    let mut phi = vec![0.0; m];
    for i in 0..n {
        let x = (t[i] - t0) / scale;
        let wi = wt(i);
        phi[0] = 1.0;
        for k in 1..m {
            phi[k] = phi[k - 1] * x;
        }
        for a in 0..m {
            atb[a] += wi * phi[a] * (r[i] - r0);
            for b in 0..m {
                ata[(a, b)] += wi * phi[a] * phi[b];
            }
        }
    }
    let inv = ata.try_inverse()?;
    let c = &inv * atb;
    if c.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let poly = Poly {
        t0,
        scale,
        r0,
        c: c.iter().copied().collect(),
        cov: inv.transpose().iter().copied().collect(),
    };
    let rss = (0..n)
        .map(|i| wt(i) * (r[i] - poly.eval(t[i])).powi(2))
        .sum();
    Some(Fit {
        poly,
        rss,
        w_sum,
        n,
    })
}

/// "Strong" evidence on Kass and Raftery's scale, for [`fit_bic`]'s `evidence`: smallest-BIC
/// alone takes a chance term now and then (on the acceptance mirror's -20 dB quadratic, a cubic
/// even from the true photons alone), and a spurious term costs the ends of a trajectory most.
/// Growth keeps 0 (the smallest BIC): its fits must follow a track into the unknown.
pub const STRONG_EVIDENCE: f64 = 6.0;

/// The lowest degree in `0..=max_deg` that no higher degree beats by `evidence` in BIC (0: the
/// smallest BIC).
pub fn fit_bic(
    t: &[f64],
    r: &[f64],
    w: Option<&[f64]>,
    max_deg: usize,
    evidence: f64,
) -> Option<Fit> {
    let mut best: Option<Fit> = None;
    for fit in (0..=max_deg).filter_map(|d| fit_poly(t, r, w, d)) {
        if best.as_ref().is_none_or(|b| fit.bic() < b.bic() - evidence) {
            best = Some(fit);
        }
    }
    best
}

/// One piece of a piecewise fit, valid on `[t_start, t_end]`.
#[derive(Clone, Debug)]
pub struct Segment {
    pub t_start: f64,
    pub t_end: f64,
    pub fit: Fit,
}

/// Consecutive segments in time order.
#[derive(Clone, Debug, Default)]
pub struct Piecewise {
    pub segments: Vec<Segment>,
}

impl Piecewise {
    /// The segment covering `t`, or the nearest one (extrapolation).
    pub fn segment(&self, t: f64) -> &Segment {
        let i = self.segments.partition_point(|s| s.t_end < t);
        let i = i.min(self.segments.len() - 1);
        if i > 0 && t < self.segments[i].t_start {
            let prev = &self.segments[i - 1];
            if t - prev.t_end < self.segments[i].t_start - t {
                return prev;
            }
        }
        &self.segments[i]
    }

    pub fn eval(&self, t: f64) -> f64 {
        self.segment(t).fit.poly.eval(t)
    }

    pub fn span(&self) -> (f64, f64) {
        (
            self.segments[0].t_start,
            self.segments[self.segments.len() - 1].t_end,
        )
    }
}

/// Noise variance from successive differences of time-sorted residuals: a smooth misfit
/// cancels in the differences, so comparing it with the fit's variance reveals the misfit.
fn difference_variance(res: &[f64]) -> f64 {
    if res.len() < 3 {
        return f64::INFINITY;
    }
    let s: f64 = res.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
    s / (2.0 * (res.len() - 1) as f64)
}

/// Piecewise polynomial fit of time-sorted points: each segment's degree by BIC up to `max_deg`;
/// a segment with at least `2 * min_n` points is halved while its residual variance exceeds the
/// successive-difference variance by more than chance allows.
pub fn fit_piecewise(
    t: &[f64],
    r: &[f64],
    w: Option<&[f64]>,
    (max_deg, min_n): (usize, usize),
    evidence: f64,
) -> Option<Piecewise> {
    let mut segments = Vec::new();
    split(
        t,
        r,
        w,
        (max_deg, min_n.max(max_deg + 2), evidence),
        &mut segments,
    );
    (!segments.is_empty()).then_some(Piecewise { segments })
}

fn split(
    t: &[f64],
    r: &[f64],
    w: Option<&[f64]>,
    spec: (usize, usize, f64),
    out: &mut Vec<Segment>,
) {
    let (max_deg, min_n, evidence) = spec;
    let Some(fit) = fit_bic(t, r, w, max_deg, evidence) else {
        return;
    };
    let n = t.len();
    if n >= 2 * min_n {
        let res: Vec<f64> = (0..n).map(|i| r[i] - fit.poly.eval(t[i])).collect();
        let dv = difference_variance(&res);
        let misfit = fit.variance() > dv * (1.0 + 4.0 / (n as f64).sqrt());
        // Cut at the middle epoch, never inside a pulse.
        let mid = 0.5 * (t[0] + t[n - 1]);
        let cut = t.partition_point(|&x| x < mid);
        if misfit && cut >= min_n && n - cut >= min_n {
            let ws = |a: usize, b: usize| w.map(|w| &w[a..b]);
            split(&t[..cut], &r[..cut], ws(0, cut), spec, out);
            split(&t[cut..], &r[cut..], ws(cut, n), spec, out);
            return;
        }
    }
    out.push(Segment {
        t_start: t[0],
        t_end: t[n - 1],
        fit,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_cubic_exactly_at_lunar_range() {
        let t: Vec<f64> = (0..200).map(|k| 1000.0 + k as f64 * 0.1).collect();
        let truth = |x: f64| {
            3.9e8 + 300.0 * (x - 1005.0) + 0.01 * (x - 1005.0).powi(2) - 1e-4 * (x - 1005.0).powi(3)
        };
        let r: Vec<f64> = t.iter().map(|&x| truth(x)).collect();
        let f = fit_poly(&t, &r, None, 3).unwrap();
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

    #[test]
    fn bic_prefers_the_true_degree() {
        let t: Vec<f64> = (0..400).map(|k| k as f64 * 0.05).collect();
        // Deterministic pseudo-noise of about 5 mm.
        let noise = |k: usize| 0.005 * ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        let r: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(k, &x)| 14.0 - 0.3 * x + 0.012 * x * x + noise(k))
            .collect();
        let f = fit_bic(&t, &r, None, 3, 0.0).unwrap();
        assert_eq!(f.poly.degree(), 2);
    }

    #[test]
    fn a_long_curve_is_split_into_adequate_segments() {
        let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.2).collect();
        let r: Vec<f64> = t.iter().map(|&x| 6e6 * (x / 300.0).cos()).collect();
        let p = fit_piecewise(&t, &r, None, (3, 20), 0.0).unwrap();
        assert!(p.segments.len() > 1);
        let worst = t
            .iter()
            .zip(&r)
            .map(|(&x, &y)| (p.eval(x) - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "worst residual {worst}");
    }

    #[test]
    fn too_few_points_give_no_fit() {
        assert!(fit_poly(&[1.0, 2.0], &[1.0, 2.0], None, 2).is_none());
        assert!(fit_poly(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0], None, 1).is_none());
    }
}
