//! The normal-point bin length: the ILRS table by the target's altitude, the altitude read
//! off the pass itself.
//!
//! A CRD file names its target but not its orbit. Where it records the pointing (record 30),
//! range `R` at elevation `e` puts the target `sqrt(RE^2 + R^2 + 2 RE R sin e) - RE` above a
//! spherical Earth. Without angles (a photon table) the altitude is fitted: a circular orbit
//! of radius `a` seen from a station on a sphere of radius `RE` has
//! `R^2 = RE^2 + a^2 - 2 RE a cos(beta) cos(n (t - tc))`, with `n = sqrt(GM / a^3)` and `beta`
//! the pass's least angle from the zenith track. For each trial `a` the two remaining terms
//! are linear; the `a` whose best fit leaves the least misfit is the altitude. It is exact for
//! a circular orbit over a still Earth; the Earth's turning changes the pass's apparent rate
//! by up to `omega_earth / n` (6 % in LEO, half in GNSS orbits), and with it the altitude.

/// The Earth's mean radius (m) and gravitational parameter (m^3/s^2).
const RE: f64 = 6.371e6;
const GM: f64 = 3.986_004_418e14;

/// The ILRS bin lengths (s) by nominal altitude (km): each row's upper bound and bin.
const ILRS_BINS: [(f64, f64); 7] = [
    (500.0, 5.0),
    (800.0, 15.0),
    (2_000.0, 30.0),
    (5_000.0, 60.0),
    (8_000.0, 120.0),
    (15_000.0, 180.0),
    (f64::INFINITY, 300.0),
];

/// Bins the ILRS assigns by name (ILRS id, bin in s): the table's own examples that orbit at
/// a class boundary (Stella and Starlette at 800-815 km, LARES), and Beacon-C, whose stations
/// keep the 15 s of the older satellite list although its 930-1300 km give 30.
const ASSIGNED: [(&str, f64); 4] = [
    ("9306102", 30.0),
    ("7501001", 30.0),
    ("1200601", 30.0),
    ("6503201", 15.0),
];

/// The bin for a target: its ILRS assignment where it has one, else by `altitude_km`.
pub fn bin_length(ilrs_id: Option<&str>, altitude_km: f64) -> f64 {
    if let Some(&(_, bin)) = ASSIGNED.iter().find(|(id, _)| Some(*id) == ilrs_id) {
        return bin;
    }
    ILRS_BINS
        .iter()
        .find(|(top, _)| altitude_km < *top)
        .map_or(300.0, |&(_, bin)| bin)
}

/// The altitude (km) of a target seen at `range` (m) and `elevation` (degrees).
pub fn altitude_seen_km(range: f64, elevation: f64) -> f64 {
    let s = elevation.to_radians().sin();
    ((RE * RE + range * range + 2.0 * RE * range * s).sqrt() - RE) / 1e3
}

/// The altitude (km) of the circular orbit that best explains ranges `r` (m) at `t` (s),
/// `None` for fewer than 3 returns.
pub fn altitude_km(t: &[f64], r: &[f64]) -> Option<f64> {
    if t.len() < 3 {
        return None;
    }
    // A few thousand returns spread over the pass fix three numbers as well as all of them.
    let step = t.len().div_ceil(4000);
    let pts: Vec<(f64, f64)> = (0..t.len()).step_by(step).map(|i| (t[i], r[i])).collect();
    let mid = 0.5 * (pts[0].0 + pts[pts.len() - 1].0);
    let misfit = |h_km: f64| -> f64 {
        let a = RE + h_km * 1e3;
        let n = (GM / (a * a * a)).sqrt();
        // y = R^2 - RE^2 - a^2 = c1 cos(n dt) + c2 sin(n dt), in one unit for every trial.
        let unit = 2.0 * RE * RE;
        let (mut s11, mut s12, mut s22, mut b1, mut b2, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for &(ti, ri) in &pts {
            let y = (ri * ri - RE * RE - a * a) / unit;
            let (s, c) = (n * (ti - mid)).sin_cos();
            s11 += c * c;
            s12 += c * s;
            s22 += s * s;
            b1 += c * y;
            b2 += s * y;
            yy += y * y;
        }
        let det = s11 * s22 - s12 * s12;
        if det.abs() < 1e-300 {
            return yy;
        }

        let c1 = (b1 * s22 - b2 * s12) / det;
        let c2 = (b2 * s11 - b1 * s12) / det;
        (yy - c1 * b1 - c2 * b2).max(0.0)
    };
    // The nearest range bounds the altitude: no higher than it (overhead), no lower than a
    // target on the horizon at that range. A coarse scan in log altitude between them, then
    // golden-section refinement about its best.
    let nearest = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let (lo, hi) = (
        (((RE * RE + nearest * nearest).sqrt() - RE) / 1e3)
            .max(1.0)
            .ln(),
        (nearest / 1e3).max(2.0).ln(),
    );
    let steps = 400;
    let at = |k: usize| (lo + (hi - lo) * k as f64 / steps as f64).exp();
    let best = (0..=steps)
        .min_by(|&a, &b| misfit(at(a)).total_cmp(&misfit(at(b))))
        .unwrap_or(0);
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(steps)));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if misfit(x1) < misfit(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    Some(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pass over a circular orbit `h_km` up from a station on a still Earth.
    fn pass(h_km: f64, beta: f64, minutes: f64) -> (Vec<f64>, Vec<f64>) {
        let a = RE + h_km * 1e3;
        let n = (GM / (a * a * a)).sqrt();
        let spin = 0.0;
        let (mut t, mut r) = (Vec::new(), Vec::new());
        let half = 30.0 * minutes;
        for k in 0..2000 {
            let ti = -half + 2.0 * half * k as f64 / 1999.0;
            // Satellite in the x-y plane; station at angle beta above it, turning about z.
            let sat = [a * (n * ti).cos(), a * (n * ti).sin(), 0.0];
            let lon = spin * ti;
            let st = [
                RE * beta.cos() * lon.cos(),
                RE * beta.cos() * lon.sin(),
                RE * beta.sin(),
            ];
            let d: f64 = (0..3).map(|i| (sat[i] - st[i]).powi(2)).sum();
            t.push(ti);
            r.push(d.sqrt());
        }
        (t, r)
    }

    #[test]
    fn the_altitude_of_a_pass_lands_in_its_ilrs_class() {
        for (h, beta, minutes, bin) in [
            (400.0, 0.05, 6.0, 5.0),
            (700.0, 0.10, 8.0, 15.0),
            (1_300.0, 0.15, 12.0, 30.0),
            (3_500.0, 0.2, 20.0, 60.0),
            (5_900.0, 0.3, 30.0, 120.0),
            (12_000.0, 0.3, 40.0, 180.0),
            (19_100.0, 0.2, 40.0, 300.0),
        ] {
            let (t, r) = pass(h, beta, minutes);
            let got = altitude_km(&t, &r).expect("an altitude");
            assert!((got - h).abs() < 0.1 * h, "{h} km read as {got}");
            assert_eq!(bin_length(None, got), bin, "{h} km");
        }
    }

    #[test]
    fn the_altitude_seen_at_an_elevation() {
        assert!((altitude_seen_km(800e3, 90.0) - 800.0).abs() < 1e-9);
        // LAGEOS at 20 degrees: range 8 534 km (a sphere's geometry).
        let h = altitude_seen_km(8_533.7e3, 20.0);
        assert!((h - 5_900.0).abs() < 2.0, "{h}");
    }

    #[test]
    fn an_assigned_bin_wins_over_the_altitude() {
        assert_eq!(bin_length(Some("6503201"), 1_100.0), 15.0);
        assert_eq!(bin_length(Some("7603901"), 5_900.0), 120.0);
    }
}
