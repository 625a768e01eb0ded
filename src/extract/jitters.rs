//! The jitter a sparse pass is searched at. The configured jitter (`--jitter`) sets the bands
//! that the photon triples and the significance test count photons in; a pass of a few tens of
//! signal photons whose spread is several times that keeps too few of them in those bands to
//! be found, or is found in part. Where the triples search the pass (the grid would be too
//! large: a wide gate over minutes), it is searched at the configured jitter and at
//! [`WIDER`] times it, each at half the false-alarm probability, and the result the photons
//! make more likely is kept.

use crate::extract::pass::Pass;
use crate::extract::track::Extraction;

/// The wider jitter's multiple of the configured one: from the few millimetres of a kHz
/// station's laser to the 5 cm of a 10 Hz system's or a debris laser's, whose spread a
/// search at the first would not hold.
pub(crate) const WIDER: f64 = 5.0;

/// The log-likelihood ratio of the photons under the result's tracks and the pass's noise
/// against the noise alone: each track a Gaussian band about its fit over its span, its
/// spread and rate those of the photons it labels, the noise uniform at the pass's density.
pub(crate) fn likelihood(pass: &Pass, ex: &Extraction) -> f64 {
    // Per track: its span, spread and signal photons per pulse.
    let bands: Vec<((f64, f64), f64, f64)> = (ex.tracks.iter().enumerate())
        .map(|(k, track)| {
            let label = k as u32 + 1;
            let (mut n, mut sum) = (0usize, 0.0);
            for i in 0..pass.len() {
                if ex.labels[pass.idx[i] as usize] == label {
                    n += 1;
                    sum += (pass.r[i] - track.fit.eval(pass.t[i])).powi(2);
                }
            }
            let (a, b) = track.fit.span();
            let sigma = (sum / n.max(1) as f64).sqrt().max(1e-4);
            ((a, b), sigma, n as f64 / pass.pulses_in(a, b))
        })
        .collect();
    let noise = pass.rho;
    let gain: f64 = (0..pass.len())
        .map(|i| {
            let signal: f64 = (ex.tracks.iter().zip(&bands))
                .filter(|(_, ((a, b), _, _))| pass.t[i] >= *a && pass.t[i] <= *b)
                .map(|(track, (_, sigma, rate))| {
                    let z = (pass.r[i] - track.fit.eval(pass.t[i])) / sigma;
                    rate * (-0.5 * z * z).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt())
                })
                .sum();
            (1.0 + signal / noise).ln()
        })
        .sum();
    // Less each track's expected photons, its rate over its pulses.
    let expected: f64 = (bands.iter())
        .map(|((a, b), _, rate)| rate * pass.pulses_in(*a, *b))
        .sum();
    gain - expected
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::testing::{curve, track};
    use crate::photons::Photons;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_photons_make_the_whole_track_more_likely_than_a_part_of_it_or_none() {
        // 60 signal photons with 5 cm of spread on a line over 300 pulses, among noise over
        // a 100 m gate: labelling all of them is more likely than a third of them (a band too
        // narrow for their spread), which is more likely than no track.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut uniform = || rng.gen::<f64>() - 0.5;
        let line = |t: f64| 1e6 + 500.0 * t;
        let mut photons = Photons::default();
        let mut signal = Vec::new();
        for k in 0..300 {
            let t = 0.1 * k as f64;
            photons.push(t, line(t) + 100.0 * uniform());
            signal.push(false);
            if k % 5 == 0 {
                photons.push(t, line(t) + 0.05 * 12f64.sqrt() * uniform());
                signal.push(true);
            }
        }
        let pass = Pass::new(&photons).unwrap();
        let fit = curve(
            (0..300).map(|k| (0.1 * k as f64, line(0.1 * k as f64))),
            (0.0, 29.9),
        );
        let labelled = |keep: &dyn Fn(f64) -> bool| Extraction {
            labels: (0..photons.len())
                .map(|i| u32::from(signal[i] && keep(photons.range[i] - line(photons.t[i]))))
                .collect(),
            tracks: vec![track(fit.clone())],
            ..Default::default()
        };
        let whole = likelihood(&pass, &labelled(&|_| true));
        let part = likelihood(&pass, &labelled(&|e: f64| e.abs() < 0.02));
        assert!(whole > part + 10.0, "{whole} against {part}");
        assert!(part > 0.0, "{part}");
        assert_eq!(likelihood(&pass, &Extraction::default()), 0.0);
    }
}
