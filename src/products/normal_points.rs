//! Normal points and pass statistics, by the ILRS normal-point algorithm (Sinclair's
//! restatement of the Herstmonceux recommendation), about our own pass trend.
//!
//! Per target: the trend and its screening (`trend`); bins of the ILRS length starting at
//! multiples of it from 0h UTC; in each bin with at least the minimum of kept returns, the
//! epoch of the kept return nearest the bin's mean epoch, the range there as the trend plus
//! the bin's mean residual, and the residuals' statistics about their mean.

use crate::products::bins::{altitude_km, altitude_seen_km, bin_length};
use crate::products::trend::{pass_trend, Trend};

/// What the user chose: the bin length (`None`: by the target) and the fewest returns a
/// normal point takes (the ILRS minimum is 3 at night, 6 by day).
#[derive(Clone, Copy, Debug)]
pub struct NpSettings {
    pub bin: Option<f64>,
    pub min_returns: usize,
}

impl Default for NpSettings {
    fn default() -> Self {
        NpSettings {
            bin: None,
            min_returns: 3,
        }
    }
}

/// The spread of residuals about their mean (m): RMS, skewness, excess kurtosis, and the
/// distribution's peak minus its mean.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spread {
    pub rms: f64,
    pub skew: f64,
    pub kurtosis: f64,
    pub peak_minus_mean: f64,
}

impl Spread {
    /// The mean of `v` and its spread about it.
    pub fn of(v: &[f64]) -> (f64, Spread) {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        let m = |k: i32| v.iter().map(|x| (x - mean).powi(k)).sum::<f64>() / n;
        let (m2, m3, m4) = (m(2), m(3), m(4));
        let (skew, kurtosis) = if m2 > 0.0 {
            (m3 / m2.powf(1.5), m4 / (m2 * m2) - 3.0)
        } else {
            (0.0, 0.0)
        };
        let spread = Spread {
            rms: m2.sqrt(),
            skew,
            kurtosis,
            peak_minus_mean: peak(v, m2.sqrt()) - mean,
        };
        (mean, spread)
    }
}

/// The peak of a distribution: the middle of the fullest cell of a histogram whose cells are
/// the Freedman-Diaconis width (2 IQR / n^(1/3), at least a tenth of the RMS), the earliest
/// such cell on ties.
fn peak(v: &[f64], rms: f64) -> f64 {
    if v.len() < 2 || rms <= 0.0 {
        return v.first().copied().unwrap_or(0.0);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
    let width = (2.0 * (q(0.75) - q(0.25)) / (s.len() as f64).cbrt()).max(0.1 * rms);
    let cells = ((s[s.len() - 1] - s[0]) / width).floor() as usize + 1;
    let mut count = vec![0usize; cells];
    for x in &s {
        count[(((x - s[0]) / width) as usize).min(cells - 1)] += 1;
    }
    let top = (0..cells)
        .max_by_key(|&k| (count[k], usize::MAX - k))
        .unwrap_or(0);
    s[0] + (top as f64 + 0.5) * width
}

/// One normal point.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalPoint {
    /// Epoch (s of the pass's first day): the kept return nearest the bin's mean epoch.
    pub epoch: f64,
    /// One-way range at the epoch (m): the trend there plus the bin's mean residual.
    pub range: f64,
    /// The bin's length (s); it starts at a multiple of it.
    pub window: f64,
    /// Kept returns in the bin.
    pub returns: usize,
    pub spread: Spread,
    /// Returns per pulse fired over the bin (%).
    pub return_rate: f64,
}

/// A target's whole pass, as a station's pass statistics record it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PassStats {
    /// The residuals of the kept returns about the trend.
    pub spread: Spread,
    /// Returns kept by the screening, and per pulse fired over their span (%).
    pub kept: usize,
    pub return_rate: f64,
    pub normal_points: usize,
}

/// One target's products.
#[derive(Clone, Debug)]
pub struct TargetProducts {
    /// The target's label.
    pub target: u32,
    /// The fitted altitude (km) and the bin length used (s).
    pub altitude_km: Option<f64>,
    pub bin: f64,
    pub trend: Trend,
    pub points: Vec<NormalPoint>,
    pub stats: PassStats,
}

/// What a pass file tells of its target beyond the ranges: the laser's fire rate (Hz), the
/// ILRS id, the pointing elevations (epoch, degrees).
#[derive(Clone, Copy, Debug, Default)]
pub struct PassFacts<'a> {
    pub fire_rate: Option<f64>,
    pub ilrs_id: Option<&'a str>,
    pub elevations: &'a [(f64, f64)],
}

/// The products of every target labelled in a pass: `t`, `r` and `labels` per photon (any
/// order); without a fire rate, the typical spacing of the pass's epochs gives it. A target
/// of fewer than 3 returns has none.
pub fn form(
    (t, r, labels): (&[f64], &[f64], &[u32]),
    facts: PassFacts,
    settings: &NpSettings,
) -> Vec<TargetProducts> {
    let fire_rate = facts.fire_rate.unwrap_or_else(|| {
        let mut epochs = t.to_vec();
        epochs.sort_by(f64::total_cmp);
        epochs.dedup();
        1.0 / crate::extract::pass::pulse_period(&epochs)
    });
    let mut ids: Vec<u32> = labels.iter().copied().filter(|&l| l != 0).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.into_iter()
        .filter_map(|id| {
            let mut own: Vec<(f64, f64)> = (0..t.len())
                .filter(|&i| labels[i] == id)
                .map(|i| (t[i], r[i]))
                .collect();
            own.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (ts, rs): (Vec<f64>, Vec<f64>) = own.into_iter().unzip();
            target_products(id, (&ts, &rs), fire_rate, facts, settings)
        })
        .collect()
}

fn target_products(
    target: u32,
    (t, r): (&[f64], &[f64]),
    fire_rate: f64,
    facts: PassFacts,
    settings: &NpSettings,
) -> Option<TargetProducts> {
    if t.len() < 3 {
        return None;
    }
    let trend = pass_trend(t, r)?;
    let kept: Vec<usize> = (0..t.len()).filter(|&i| trend.kept[i]).collect();
    let altitude = altitude(&trend, (t, r), &kept, facts.elevations);
    let bin = settings
        .bin
        .unwrap_or_else(|| bin_length(facts.ilrs_id, altitude.unwrap_or(f64::INFINITY)));
    let residual = |i: usize| r[i] - trend.eval(t[i]);
    let mut points = Vec::new();
    let mut start = 0;
    while start < kept.len() {
        let cell = (t[kept[start]] / bin).floor();
        let end = start + kept[start..].partition_point(|&i| (t[i] / bin).floor() <= cell);
        let members = &kept[start..end];
        if members.len() >= settings.min_returns.max(1) {
            let mean_t = members.iter().map(|&i| t[i]).sum::<f64>() / members.len() as f64;
            let epoch = members
                .iter()
                .map(|&i| t[i])
                .min_by(|a, b| (a - mean_t).abs().total_cmp(&(b - mean_t).abs()))
                .unwrap_or(mean_t);
            let res: Vec<f64> = members.iter().map(|&i| residual(i)).collect();
            let (mean, spread) = Spread::of(&res);
            points.push(NormalPoint {
                epoch,
                range: trend.eval(epoch) + mean,
                window: bin,
                returns: members.len(),
                spread,
                return_rate: 100.0 * members.len() as f64 / (bin * fire_rate),
            });
        }
        start = end;
    }
    let res: Vec<f64> = kept.iter().map(|&i| residual(i)).collect();
    let span = t[kept[kept.len() - 1]] - t[kept[0]];
    let stats = PassStats {
        spread: Spread::of(&res).1,
        kept: kept.len(),
        return_rate: 100.0 * kept.len() as f64 / (span * fire_rate + 1.0),
        normal_points: points.len(),
    };
    Some(TargetProducts {
        target,
        altitude_km: altitude,
        bin,
        trend,
        points,
        stats,
    })
}

/// The target's altitude (km): the median of those its pointing elevations give over its
/// span, else the circular orbit fitted to its kept returns.
fn altitude(
    trend: &Trend,
    (t, r): (&[f64], &[f64]),
    kept: &[usize],
    elevations: &[(f64, f64)],
) -> Option<f64> {
    let (first, last) = (t[kept[0]], t[kept[kept.len() - 1]]);
    let mut seen: Vec<f64> = elevations
        .iter()
        .filter(|(te, _)| (first..=last).contains(te))
        .map(|&(te, e)| altitude_seen_km(trend.eval(te), e))
        .collect();
    if !seen.is_empty() {
        seen.sort_by(f64::total_cmp);
        return Some(seen[seen.len() / 2]);
    }
    altitude_km(
        &kept.iter().map(|&i| t[i]).collect::<Vec<_>>(),
        &kept.iter().map(|&i| r[i]).collect::<Vec<_>>(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_a_known_sample() {
        let (mean, s) = Spread::of(&[1.0, 2.0, 3.0, 4.0, 10.0]);
        assert_eq!(mean, 4.0);
        assert!((s.rms - 10f64.sqrt()).abs() < 1e-12);
        let d = [-3.0f64, -2.0, -1.0, 0.0, 6.0];
        let m3 = d.iter().map(|x| x.powi(3)).sum::<f64>() / 5.0;
        let m4 = d.iter().map(|x| x.powi(4)).sum::<f64>() / 5.0;
        assert!((s.skew - m3 / 10f64.powf(1.5)).abs() < 1e-12);
        assert!((s.kurtosis - (m4 / 100.0 - 3.0)).abs() < 1e-12);
    }

    #[test]
    fn bins_start_at_multiples_of_their_length_and_take_the_minimum() {
        // A straight track at 10 Hz from 100.95 s: the 15 s bins [90, 105), [105, 120), ...;
        // every tenth pulse returns, so the first bin holds 5 returns.
        let (mut t, mut r) = (Vec::new(), Vec::new());
        for k in 0..300 {
            let ti = 100.95 + 0.1 * k as f64;
            if k % 10 == 0 {
                t.push(ti);
                r.push(7.0e6 + 1000.0 * ti);
            }
        }
        let labels = vec![1; t.len()];
        let settings = NpSettings {
            bin: Some(15.0),
            min_returns: 6,
        };
        let facts = PassFacts {
            fire_rate: Some(10.0),
            ..PassFacts::default()
        };
        let p = &form((&t, &r, &labels), facts, &settings)[0];
        // The first bin holds 5 returns, under the minimum of 6.
        let cells: Vec<f64> = p.points.iter().map(|n| (n.epoch / 15.0).floor()).collect();
        assert_eq!(cells, vec![7.0, 8.0]);
        assert_eq!(p.points[0].returns, 15);
        for n in &p.points {
            assert!((n.range - (7.0e6 + 1000.0 * n.epoch)).abs() < 1e-6);
            assert!((n.return_rate - 100.0 * n.returns as f64 / 150.0).abs() < 1e-9);
        }
    }
}
