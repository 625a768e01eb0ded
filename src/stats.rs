//! Small statistics the detector needs: Poisson tails, the signal-plus-noise mixture (EM), and
//! the band where a track's signal density beats the noise density.

/// ln(k!) exactly for small k, by Stirling's series beyond (error < 1e-10).
pub fn ln_factorial(k: u64) -> f64 {
    if k < 20 {
        return (2..=k).map(|i| (i as f64).ln()).sum();
    }
    let x = k as f64 + 1.0;
    (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + 1.0 / (12.0 * x)
        - 1.0 / (360.0 * x.powi(3))
}

/// ln P(X >= n) for X ~ Poisson(mu).
pub fn ln_poisson_tail(n: u64, mu: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    if mu <= 0.0 {
        return f64::NEG_INFINITY;
    }
    // Sum the pmf from n upwards in log space; terms fall off geometrically once k > mu.
    let ln_pmf = |k: u64| k as f64 * mu.ln() - mu - ln_factorial(k);
    let first = ln_pmf(n);
    let mut sum = 0.0;
    let mut k = n;
    loop {
        let term = (ln_pmf(k) - first).exp();
        sum += term;
        k += 1;
        if (term < 1e-17 && k as f64 > mu) || k > n + 100_000 {
            break;
        }
    }
    (first + sum.ln()).min(0.0)
}

/// A Gaussian signal of `p` photons per pulse with spread `sigma`, over noise of `rho` photons
/// per pulse per metre, fitted to residuals by EM.
#[derive(Clone, Debug, PartialEq)]
pub struct Mixture {
    pub sigma: f64,
    pub p: f64,
    /// Posterior probability that each residual is signal.
    pub w: Vec<f64>,
}

/// EM for the mixture on `res` (all within the band the caller looked in), over `pulses` pulses.
/// With `free_sigma` false the spread stays `sigma0` and only the rate is fitted: a few photons
/// cannot pin a spread down, and a spread fitted too early lets noise widen the band.
/// `widen[i]`, when given, is the factor by which residual `i` was scaled down (a prediction
/// band wider than the spread): the noise density per scaled unit grows by the same factor.
pub fn mixture(
    res: &[f64],
    widen: Option<&[f64]>,
    pulses: f64,
    rho: f64,
    sigma0: f64,
    free_sigma: bool,
) -> Mixture {
    let n = res.len() as f64;
    let mut sigma = sigma0;
    let mut p = (n / pulses.max(1.0)).min(1.0);
    let mut w = vec![1.0; res.len()];
    let norm = (2.0 * std::f64::consts::PI).sqrt();
    for _ in 0..50 {
        let (mut sw, mut swr2) = (0.0, 0.0);
        for (i, (wi, &r)) in w.iter_mut().zip(res).enumerate() {
            let s = p * (-0.5 * (r / sigma).powi(2)).exp() / (norm * sigma);
            let noise = rho * widen.map_or(1.0, |f| f[i]);
            *wi = if s + noise > 0.0 {
                s / (s + noise)
            } else {
                0.0
            };
            sw += *wi;
            swr2 += *wi * r * r;
        }
        if sw < 1e-9 {
            p = 0.0;
            break;
        }
        let new_sigma = if free_sigma {
            (swr2 / sw).sqrt().max(sigma0 * 1e-3)
        } else {
            sigma0
        };
        let new_p = sw / pulses.max(1.0);
        let done = (new_sigma - sigma).abs() < 1e-6 * sigma && (new_p - p).abs() < 1e-6 * p;
        sigma = new_sigma;
        p = new_p;
        if done {
            break;
        }
    }
    Mixture { sigma, p, w }
}

/// Half-width of the band where the signal density `p N(0, sigma)` exceeds the noise density
/// `rho`; `None` when it never does.
pub fn band(sigma: f64, p: f64, rho: f64) -> Option<f64> {
    if rho <= 0.0 {
        return Some(f64::INFINITY);
    }
    let q = p / (sigma * (2.0 * std::f64::consts::PI).sqrt() * rho);
    (q > 1.0).then(|| sigma * (2.0 * q.ln()).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poisson_tail_matches_direct_sums() {
        // P(X >= 3 | mu = 1) = 1 - e^-1 (1 + 1 + 1/2)
        let exact = 1.0 - (-1.0f64).exp() * 2.5;
        assert!((ln_poisson_tail(3, 1.0).exp() - exact).abs() < 1e-12);
        assert_eq!(ln_poisson_tail(0, 5.0), 0.0);
        assert!(ln_poisson_tail(100, 10.0) < -100.0);
        assert!((ln_factorial(25) - (1..=25).map(|i| (i as f64).ln()).sum::<f64>()).abs() < 1e-9);
    }

    #[test]
    fn mixture_recovers_sigma_and_rate() {
        // 200 pulses, 0.5 signal photons per pulse at sigma 1 cm, plus noise rho = 2/m/pulse.
        let mut res = Vec::new();
        let mut x = 0.123_f64;
        let mut next = || {
            x = (x * 9301.0 + 0.49297).fract();
            x
        };
        for _ in 0..100 {
            // Box-Muller from the toy generator
            let (u, v) = (next().max(1e-12), next());
            res.push(0.01 * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos());
        }
        for _ in 0..(2.0 * 200.0 * 0.1) as usize {
            res.push(-0.05 + 0.1 * next());
        }
        let m = mixture(&res, None, 200.0, 2.0, 0.02, true);
        assert!((m.sigma - 0.01).abs() < 0.003, "sigma {}", m.sigma);
        assert!((m.p - 0.5).abs() < 0.1, "p {}", m.p);
    }

    #[test]
    fn band_is_where_signal_beats_noise() {
        let b = band(0.01, 0.1, 0.5).unwrap();
        let density = |r: f64| {
            0.1 * (-0.5 * (r / 0.01f64).powi(2)).exp()
                / (0.01 * (2.0 * std::f64::consts::PI).sqrt())
        };
        assert!((density(b) - 0.5).abs() < 1e-9);
        assert!(band(0.01, 0.001, 10.0).is_none());
    }
}
