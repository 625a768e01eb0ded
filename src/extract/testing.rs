//! Test helpers shared by the extraction's unit tests.

use crate::extract::track::Track;
use crate::fit::{fit_poly, Piecewise};

/// The fit through `(t, r)` pairs of degree 2, as one segment over `[a, b]`.
pub(crate) fn curve(points: impl Iterator<Item = (f64, f64)>, (a, b): (f64, f64)) -> Piecewise {
    let (t, r): (Vec<f64>, Vec<f64>) = points.unzip();
    Piecewise::single(a, b, fit_poly(&t, &r, None, 2, false).unwrap())
}

/// A track of that fit, its spread and rate those of a typical target.
pub(crate) fn track(fit: Piecewise) -> Track {
    Track {
        fit,
        photons: 0,
        sigma: 0.005,
        rate: 0.1,
        band: 0.01,
    }
}
