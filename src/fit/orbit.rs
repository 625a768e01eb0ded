//! A pass's range as a circular orbit sees it from a station on a sphere that does not turn:
//! the squared range is `A - B cos(w (t - t_ca))`, so
//! `u = (R^2 - r0^2) / (2 r0) = c0 + c1 (1 - cos w x) / w^2 + c2 sin(w x) / w` with `x` the
//! time from the points' centre, in four numbers (`w` the orbit's angular rate, the rest linear
//! once it is fixed). Where a polynomial of the degree a long pass needs extrapolates its
//! highest terms into metres within seconds, this carries a short arc's geometry across a
//! gap of minutes to centimetres; it proposes photons there (`extract::bridge`), it is not
//! written out.

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// The fastest orbit's angular rate (rad/s): a circular orbit 100 km up, the lowest any
/// object stays; the slowest rate is 0, the parabola a distant or slow target's range follows.
const FASTEST: f64 = 1.25e-3;

/// Angular rates tried on an even grid from 0 to [`FASTEST`], before the best is refined.
const GRID: usize = 48;

/// Golden-section steps from the grid's best: they narrow its interval to `2e-6` of a step.
const GOLDEN: usize = 28;

/// A fitted orbit range.
#[derive(Clone, Debug)]
pub struct Orbit {
    t0: f64,
    r0: f64,
    w: f64,
    c: [f64; 3],
    /// Covariance of `(c0, c1, c2, w)` at the residuals' spread.
    cov: Matrix4<f64>,
    /// The residuals' RMS (m), with the four parameters' degrees of freedom removed.
    pub sigma: f64,
}

/// `(1 - cos w x) / w^2` and `sin(w x) / w`, whose limits at `w = 0` are `x^2 / 2` and `x`.
fn basis(w: f64, x: f64) -> [f64; 3] {
    let wx = w * x;
    if wx.abs() < 1e-4 {
        // Their series to the first term the f64 sum still holds.
        [
            1.0,
            x * x / 2.0 * (1.0 - wx * wx / 12.0),
            x * (1.0 - wx * wx / 6.0),
        ]
    } else {
        let (sin, cos) = wx.sin_cos();
        [1.0, (1.0 - cos) / (w * w), sin / w]
    }
}

impl Orbit {
    /// The least-squares orbit range through `(t, r)` (ranges in metres, from the station), or
    /// `None` with fewer than six points.
    pub fn fit(t: &[f64], r: &[f64]) -> Option<Orbit> {
        let n = t.len();
        if n < 6 || r.len() != n {
            return None;
        }
        let t0 = t.iter().sum::<f64>() / n as f64;
        let r0 = r.iter().sum::<f64>() / n as f64;
        let points = Points::new(t, r, t0, r0);
        let rss = |w: f64| points.linear(w).map_or(f64::INFINITY, |(_, rss)| rss);
        // The grid's best, then a golden-section search between its neighbours: the residuals
        // are smooth in `w`, with one minimum near the true rate.
        let step = FASTEST / GRID as f64;
        let (best, _) = (0..=GRID)
            .map(|k| (k as f64 * step, rss(k as f64 * step)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let (mut lo, mut hi) = ((best - step).max(0.0), (best + step).min(FASTEST));
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut fa, mut fb) = (rss(a), rss(b));
        for _ in 0..GOLDEN {
            if fa < fb {
                (hi, b, fb) = (b, a, fa);
                a = hi - g * (hi - lo);
                fa = rss(a);
            } else {
                (lo, a, fa) = (a, b, fb);
                b = lo + g * (hi - lo);
                fb = rss(b);
            }
        }
        let w = (lo + hi) / 2.0;
        let (c, rss) = points.linear(w)?;
        let sigma = (rss / (n - 4) as f64).sqrt();
        let mut orbit = Orbit {
            t0,
            r0,
            w,
            c,
            cov: Matrix4::zeros(),
            sigma,
        };
        let mut normal = Matrix4::zeros();
        for &ti in t {
            let g = orbit.gradient(ti);
            normal += g * g.transpose();
        }
        orbit.cov = normal.try_inverse()? * (sigma * sigma);
        Some(orbit)
    }

    /// `u` at `t`.
    fn u(&self, w: f64, t: f64) -> f64 {
        let b = basis(w, t - self.t0);
        self.c[0] * b[0] + self.c[1] * b[1] + self.c[2] * b[2]
    }

    /// The range at `t` (m).
    pub fn eval(&self, t: f64) -> f64 {
        // sqrt(r0^2 + 2 r0 u) without the cancellation, as `Poly::eval` writes it.
        let u = self.u(self.w, t);
        self.r0 + 2.0 * u / (1.0 + (1.0 + 2.0 * u / self.r0).max(0.0).sqrt())
    }

    /// The range's derivatives in the four parameters at `t`, each through `dR/du = r0 / R`.
    fn gradient(&self, t: f64) -> Vector4<f64> {
        let b = basis(self.w, t - self.t0);
        let h = 1e-7 * FASTEST;
        let dw = (self.u(self.w + h, t) - self.u((self.w - h).max(0.0), t))
            / (self.w + h - (self.w - h).max(0.0));
        Vector4::new(b[0], b[1], b[2], dw) * (self.r0 / self.eval(t).max(1.0))
    }

    /// The standard error of the fitted range at `t` (m): small over the fitted points,
    /// growing as the orbit is carried beyond them.
    pub fn spread(&self, t: f64) -> f64 {
        let g = self.gradient(t);
        (g.transpose() * self.cov * g)[(0, 0)].max(0.0).sqrt()
    }
}

/// The points as the linear fit at each rate takes them: times from the centre, each
/// residual's scale to range, `dR/du = r0 / R`, and `u` at that scale.
struct Points {
    x: Vec<f64>,
    scale: Vec<f64>,
    y: Vec<f64>,
    /// The times' largest distance from the centre: the basis is scaled by it, so that the
    /// normal equations are of order one.
    reach: f64,
}

impl Points {
    fn new(t: &[f64], r: &[f64], t0: f64, r0: f64) -> Points {
        let x: Vec<f64> = t.iter().map(|&v| v - t0).collect();
        Points {
            reach: x.iter().fold(1.0, |m, &v| v.abs().max(m)),
            y: r.iter()
                .map(|&v| (v - r0) * (v + r0) / (2.0 * v.max(1.0)))
                .collect(),
            scale: r.iter().map(|&v| r0 / v.max(1.0)).collect(),
            x,
        }
    }

    /// At a fixed rate `w`, the least-squares `(c0, c1, c2)` of `u` and the residual sum of
    /// squares in range.
    fn linear(&self, w: f64) -> Option<([f64; 3], f64)> {
        let s = [1.0, 1.0 / (self.reach * self.reach), 1.0 / self.reach];
        let rows: Vec<Vector3<f64>> = (self.x.iter().zip(&self.scale))
            .map(|(&x, &scale)| {
                let b = basis(w, x);
                Vector3::new(b[0] * s[0], b[1] * s[1], b[2] * s[2]) * scale
            })
            .collect();
        let (mut normal, mut rhs) = (Matrix3::zeros(), Vector3::zeros());
        for (f, &y) in rows.iter().zip(&self.y) {
            normal += f * f.transpose();
            rhs += f * y;
        }
        let c = normal.cholesky()?.solve(&rhs);
        let rss = (rows.iter().zip(&self.y))
            .map(|(f, &y)| (y - f.dot(&c)).powi(2))
            .sum();
        Some(([c[0] * s[0], c[1] * s[1], c[2] * s[2]], rss))
    }
}

#[cfg(test)]
/// A circular orbit `alt` metres up, peaking at `elev` radians at `t_ca`, from a station on
/// a sphere: the range at `t`.
pub(crate) fn circular(alt: f64, elev: f64, t_ca: f64) -> impl Fn(f64) -> f64 {
    let (re, gm) = (6_378_137.0, 3.986_004_418e14);
    let a = re + alt;
    let w = (gm / (a * a * a)).sqrt();
    let beta = (re * elev.cos() / a).acos() - elev;
    move |t| {
        let th = w * (t - t_ca);
        let (x, y, z) = (
            a * th.sin(),
            a * th.cos() * beta.sin(),
            a * th.cos() * beta.cos() - re,
        );
        (x * x + y * y + z * z).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn an_arc_of_an_orbit_carries_its_range_across_a_gap_of_minutes() {
        // Every 2 s over two minutes of an 800 km pass about closest approach and of a GNSS
        // pass, with 2 cm of jitter (a seeded draw): up to two minutes on, the range it
        // carries is inside four of its own standard errors (a Monte Carlo of the low arc:
        // their RMS is the error's), where the best polynomial of the low arc is metres off.
        // Those errors two minutes on: under a metre on the low arc, about a metre on the
        // GNSS arc, whose slow rate the two minutes pin less (over 200 draws, at most 0.81 m
        // and 1.23 m).
        for (alt, low) in [(800e3, true), (20_000e3, false)] {
            carried(alt, low);
        }
    }

    fn carried(alt: f64, low: bool) {
        let range = circular(alt, 0.7, 30.0);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let mut jitter = || (rng.gen::<f64>() - 0.5) * 0.02 * 12f64.sqrt();
        let t: Vec<f64> = (0..60).map(|k| 2.0 * k as f64).collect();
        let r: Vec<f64> = t.iter().map(|&ti| range(ti) + jitter()).collect();
        let orbit = Orbit::fit(&t, &r).unwrap();
        assert!(orbit.sigma < 0.03, "{} m spread", orbit.sigma);
        for later in [150.0, 200.0, 240.0] {
            let off = (orbit.eval(later) - range(later)).abs();
            assert!(
                orbit.spread(later) < if low { 1.0 } else { 1.5 },
                "{} m at {later} s",
                orbit.spread(later)
            );
            assert!(
                off < 4.0 * orbit.spread(later),
                "{off} m against {}",
                orbit.spread(later)
            );
            assert!(orbit.spread(later) > orbit.spread(60.0));
        }
        if low {
            let poly = crate::fit::fit_poly(&t, &r, None, 6, true).unwrap();
            assert!((poly.poly.eval(240.0) - range(240.0)).abs() > 1.0);
        }
    }
}
