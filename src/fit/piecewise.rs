//! Piecewise fits: a segment halved while its residuals show structure the jitter alone cannot
//! explain, and the same trajectory in the range model as it is written out.

use super::{fit_bic, fit_poly, Fit, Model, Poly};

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
    split(t, r, w, (model, min_n.max(model.max + 2)), &mut segments);
    (!segments.is_empty()).then_some(Piecewise { segments })
}

fn split(t: &[f64], r: &[f64], w: Option<&[f64]>, spec: (Model, usize), out: &mut Vec<Segment>) {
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

/// The same trajectory in the range model only, as it is written out: each squared-model
/// segment replaced by range polynomials of degree `max_deg` that follow it to within a tenth of
/// a millimetre, halved until they do; each piece counts the fit's own photons `(t, r, w)` inside
/// it and their residuals.
pub fn in_range_model(p: &Piecewise, data: (&[f64], &[f64], &[f64]), max_deg: usize) -> Piecewise {
    let mut segments = Vec::new();
    for s in &p.segments {
        if s.fit.poly.squared {
            // Pieces are half-open, [a, b), but the last holds the segment's last photon.
            let end = s.t_end.next_up();
            follow(&s.fit.poly, (s.t_start, end), data, max_deg, &mut segments);
            if let Some(last) = segments.last_mut() {
                last.t_end = s.t_end;
            }
        } else {
            segments.push(s.clone());
        }
    }
    Piecewise { segments }
}

fn follow(
    model: &Poly,
    (a, b): (f64, f64),
    data: (&[f64], &[f64], &[f64]),
    max_deg: usize,
    out: &mut Vec<Segment>,
) {
    const SAMPLES: usize = 64;
    const TOLERANCE: f64 = 1e-4;
    let ts: Vec<f64> = (0..SAMPLES)
        .map(|k| a + (b - a) * k as f64 / (SAMPLES - 1) as f64)
        .collect();
    let rs: Vec<f64> = ts.iter().map(|&x| model.eval(x)).collect();
    let deg = if b - a > 1e-6 { max_deg } else { 0 };
    let Some(mut fit) = fit_poly(&ts, &rs, None, deg, false) else {
        return;
    };
    let worst = ts
        .iter()
        .zip(&rs)
        .map(|(&x, &y)| (fit.poly.eval(x) - y).abs())
        .fold(0.0, f64::max);
    if worst > TOLERANCE && b - a > 1e-3 {
        let mid = 0.5 * (a + b);
        follow(model, (a, mid), data, max_deg, out);
        follow(model, (mid, b), data, max_deg, out);
        return;
    }
    let (t, r, w) = data;
    let inside: Vec<usize> = (0..t.len()).filter(|&i| a <= t[i] && t[i] < b).collect();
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
    });
}
