//! Small statistics the detector needs: Poisson tails, the signal-plus-noise mixture (EM), the
//! band where a track's signal density beats the noise density, and Chauvenet's limit.

use statrs::function::erf::erfc_inv;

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

/// Chauvenet's limit: the `|z|` beyond which `n` Gaussian draws are expected to leave less than
/// half of one (`n P(|Z| > z) = 1/2`). A photon farther out is not the track's signal: in well-
/// gated station data the photons there are the target's clutter, which the uniform noise model
/// does not describe (the stations flag them noise).
pub fn chauvenet(n: usize) -> f64 {
    std::f64::consts::SQRT_2 * erfc_inv(0.5 / n.max(1) as f64)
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

/// The posterior cut that maximises the expected F1 of labelling the photons with `w >= cut`
/// signal, taking each posterior as the chance that its photon is signal: for the k most
/// probable, E[TP] is their sum S_k and E[2 TP + FP + FN] is k + W (W = all posteriors), so the
/// cut is the k-th posterior of the k maximising 2 S_k / (k + W). It lies near half the F1
/// reached (as an F1-optimal threshold on calibrated probabilities does: Lipton, Elkan and
/// Narayanaswamy 2014), so it is near 1/2 where signal stands out and lower where it does not.
pub fn f1_cut(w: &[f64]) -> f64 {
    let mut sorted = w.to_vec();
    sorted.sort_unstable_by(|a, b| b.total_cmp(a));
    let total: f64 = sorted.iter().sum();
    let (mut best, mut cut, mut s) = (0.0, f64::INFINITY, 0.0);
    for (k, &x) in sorted.iter().enumerate() {
        s += x;
        let f1 = 2.0 * s / (k as f64 + 1.0 + total);
        if f1 > best {
            (best, cut) = (f1, x);
        }
    }
    cut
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
    use statrs::function::erf::erfc;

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
    fn the_f1_cut_admits_doubtful_photons_only_where_signal_is_faint() {
        let posteriors = |runs: &[(f64, usize)]| -> Vec<f64> {
            runs.iter()
                .flat_map(|&(w, k)| std::iter::repeat_n(w, k))
                .collect()
        };
        // Faint: ten at 0.9, ten at 0.4, a hundred at 0.1. Taking the 0.4s raises E[F1] from
        // 18/33 to 26/43; taking the 0.1s too lowers it to 46/143.
        assert_eq!(
            f1_cut(&posteriors(&[(0.9, 10), (0.4, 10), (0.1, 100)])),
            0.4
        );
        // Sharp: ten at 0.99; two at 0.45 would lower E[F1] (0.929 -> 0.927), so they stay out.
        assert_eq!(
            f1_cut(&posteriors(&[(0.99, 10), (0.45, 2), (0.01, 50)])),
            0.99
        );
        assert_eq!(f1_cut(&[]), f64::INFINITY);
    }

    #[test]
    fn chauvenet_leaves_half_a_draw_beyond_its_limit() {
        // The limit's defining equation and familiar points: 1.96 for n = 10 (P = 0.05), 3.48
        // for n = 1000.
        for n in [2, 10, 150, 1000, 100_000] {
            let z = chauvenet(n);
            let beyond = n as f64 * erfc(z / std::f64::consts::SQRT_2);
            assert!((beyond - 0.5).abs() < 1e-9, "n {n}: {beyond}");
        }
        assert!((chauvenet(10) - 1.96).abs() < 0.005);
        assert!((chauvenet(1000) - 3.48).abs() < 0.005);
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
