//! Piecewise fits: a segment halved while its residuals show structure the jitter alone cannot
//! explain, and the same trajectory in the range model as it is written out.

use serde::{Deserialize, Serialize};

use super::{fit_bic, Fit, Model, Nested, Poly};

/// One piece of a piecewise fit, valid on `[t_start, t_end]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub t_start: f64,
    pub t_end: f64,
    pub fit: Fit,
    pub begins: Begins,
}

/// Why a segment begins where it does (TRAJ.json's `begins`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Begins {
    /// It is its trajectory's first.
    #[default]
    First,
    /// The data demand it: one fit over it and the segment before left structure in the
    /// residuals that the jitter cannot explain (a manoeuvre, a gap the model cannot bridge,
    /// a curve beyond its terms).
    Misfit,
    /// It carries on the segment before's fit, written out: no range polynomial of
    /// `WRITTEN_DEGREE` follows that fit farther to a tenth of a millimetre.
    Reach,
}

/// The highest degree of a written range polynomial. An orbit's range is analytic along the
/// pass but has branch points off it, about `R_min / v` from closest approach, which bound how
/// far one range polynomial reaches (unlike the squared range's); this many terms cover
/// minutes of a LEO pass about closest approach and whole passes higher up, and in
/// `(t - t0)^i` about a piece's middle their coefficients keep the range's digits.
pub const WRITTEN_DEGREE: usize = 20;

/// Consecutive segments in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Piecewise {
    pub segments: Vec<Segment>,
}

impl Piecewise {
    /// One segment over `[t_start, t_end]`.
    pub fn single(t_start: f64, t_end: f64, fit: Fit) -> Piecewise {
        Piecewise {
            segments: vec![Segment {
                t_start,
                t_end,
                fit,
                begins: Begins::First,
            }],
        }
    }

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

/// Piecewise polynomial fit of time-sorted points: each segment's polynomial as `model` allows;
/// a segment with at least `2 * min_n` points is halved while its residual variance exceeds the
/// successive-difference variance by more than chance allows.
pub fn fit_piecewise(
    t: &[f64],
    r: &[f64],
    w: Option<&[f64]>,
    model: Model,
    min_n: usize,
) -> Option<Piecewise> {
    let mut segments = Vec::new();
    let spec = (model, min_n.max(model.max + 2));
    split(t, r, w, spec, Begins::First, &mut segments);
    (!segments.is_empty()).then_some(Piecewise { segments })
}

fn split(
    t: &[f64],
    r: &[f64],
    w: Option<&[f64]>,
    spec: (Model, usize),
    begins: Begins,
    out: &mut Vec<Segment>,
) {
    let (model, min_n) = spec;
    let Some(fit) = fit_bic(t, r, w, model) else {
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
            split(&t[..cut], &r[..cut], ws(0, cut), spec, begins, out);
            split(&t[cut..], &r[cut..], ws(cut, n), spec, Begins::Misfit, out);
            return;
        }
    }
    out.push(Segment {
        t_start: t[0],
        t_end: t[n - 1],
        fit,
        begins,
    });
}

/// The same trajectory in the range model only, as it is written out: each squared-model
/// segment replaced by the range polynomial of the lowest degree (up to `WRITTEN_DEGREE`) that
/// follows it to within a tenth of a millimetre, halved until one does; each piece counts the
/// fit's own photons `(t, r, w)` inside it and their residuals.
pub fn in_range_model(p: &Piecewise, data: (&[f64], &[f64], &[f64])) -> Piecewise {
    let mut segments = Vec::new();
    let photons = InTime::new(data);
    for s in &p.segments {
        if s.fit.poly.squared {
            // Pieces are half-open, [a, b), but the last holds the segment's last photon.
            let end = s.t_end.next_up();
            follow(
                &s.fit.poly,
                (s.t_start, end),
                &photons,
                s.begins,
                &mut segments,
            );
            if let Some(last) = segments.last_mut() {
                last.t_end = s.t_end;
            }
        } else {
            segments.push(s.clone());
        }
    }
    Piecewise { segments }
}

/// A fit's photons `(t, r, w)` with their time order, so that a piece finds its own by
/// bisection, however many pieces there are.
struct InTime<'a> {
    t: &'a [f64],
    r: &'a [f64],
    w: &'a [f64],
    order: Vec<usize>,
    times: Vec<f64>,
}

impl<'a> InTime<'a> {
    fn new((t, r, w): (&'a [f64], &'a [f64], &'a [f64])) -> InTime<'a> {
        let mut order: Vec<usize> = (0..t.len()).collect();
        order.sort_by(|&i, &j| t[i].total_cmp(&t[j]));
        let times = order.iter().map(|&i| t[i]).collect();
        InTime {
            t,
            r,
            w,
            order,
            times,
        }
    }

    /// The photons in `[a, b)`.
    fn inside(&self, a: f64, b: f64) -> &[usize] {
        let lo = self.times.partition_point(|&x| x < a);
        let hi = self.times.partition_point(|&x| x < b);
        &self.order[lo..hi.max(lo)]
    }
}

fn follow(model: &Poly, (a, b): (f64, f64), data: &InTime, begins: Begins, out: &mut Vec<Segment>) {
    const TOLERANCE: f64 = 1e-4;
    // Chebyshev points, dense at the ends where a polynomial strays first, and the
    // midpoints between them to check it.
    let samples = 4 * (WRITTEN_DEGREE + 1);
    let ts: Vec<f64> = (0..samples)
        .map(|k| {
            let angle = std::f64::consts::PI * k as f64 / (samples - 1) as f64;
            0.5 * (a + b) - 0.5 * (b - a) * angle.cos()
        })
        .collect();
    let rs: Vec<f64> = ts.iter().map(|&x| model.eval(x)).collect();
    let between: Vec<f64> = ts.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let worst = |f: &Fit| {
        (ts.iter().zip(&rs))
            .map(|(&x, &y)| (f.poly.eval(x) - y).abs())
            .chain(
                between
                    .iter()
                    .map(|&x| (f.poly.eval(x) - model.eval(x)).abs()),
            )
            .fold(0.0, f64::max)
    };
    let top = if b - a > 1e-6 { WRITTEN_DEGREE } else { 0 };
    let Some(q) = Nested::new(&ts, &rs, None, top, false) else {
        return;
    };
    let lowest = (0..=top)
        .filter_map(|d| q.fit(d))
        .find(|f| worst(f) <= TOLERANCE);
    let mut fit = match lowest {
        Some(f) => f,
        None if b - a > 1e-3 => {
            let mid = 0.5 * (a + b);
            follow(model, (a, mid), data, begins, out);
            follow(model, (mid, b), data, Begins::Reach, out);
            return;
        }
        // Too short to halve: the highest degree that fits.
        None => match (0..=top).rev().find_map(|d| q.fit(d)) {
            Some(f) => f,
            None => return,
        },
    };
    let (t, r, w) = (data.t, data.r, data.w);
    let inside = data.inside(a, b);
    fit.n = inside.len();
    fit.w_sum = inside.iter().map(|&i| w[i]).sum();
    fit.rss = inside
        .iter()
        .map(|&i| w[i] * (r[i] - fit.poly.eval(t[i])).powi(2))
        .sum();
    out.push(Segment {
        t_start: a,
        t_end: b,
        fit,
        begins,
    });
}
