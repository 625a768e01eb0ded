//! A study's summary figure from its points' statistics (`plot::study` draws it).

use super::spec::{text_of, Spec};
use crate::plot;

/// Metrics of a run in runs.csv, after its photons: recall, precision, accuracy, F1, the
/// oracle's F1, the window that found the tracks, the pairs voted.
pub(super) const METRICS: usize = 7;

/// One point's means and spreads of the `METRICS`, and its mean wall time (ms).
pub(super) struct PointStats {
    pub point: usize,
    pub mean: [f64; METRICS],
    pub sd: [f64; METRICS],
    pub ms: f64,
}

/// The summary figure, as in the paper's Fig. 8, against the first swept parameter: recall,
/// precision and F1 (+-1 sd) for a single sweep, else F1 for each value of the others; the
/// oracle's F1 as their ceiling; the mean wall time below; a non-numeric point (`"adaptive"`
/// windows) as a mark at its mean chosen window; the paper's statements as marks. `None`
/// when no point of the first parameter is a number.
pub(super) fn figure(spec: &Spec, stats: &[PointStats]) -> Option<plot::study::StudyFigure> {
    let first = &spec.sweep[0].parameter;
    let x_of = |p: usize| {
        let v = spec.values(p)[0];
        v.as_float().or(v.as_integer().map(|i| i as f64))
    };
    let numeric: Vec<&PointStats> = stats.iter().filter(|s| x_of(s.point).is_some()).collect();
    if numeric.is_empty() {
        return None;
    }
    let group = |p: usize| -> String {
        (spec.sweep[1..].iter())
            .zip(&spec.values(p)[1..])
            .map(|(w, v)| format!("{} = {}", w.parameter, text_of(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut groups: Vec<String> = Vec::new();
    for s in &numeric {
        let g = group(s.point);
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let of = |g: &str| -> Vec<&PointStats> {
        numeric
            .iter()
            .copied()
            .filter(|s| group(s.point) == g)
            .collect()
    };
    let band = |name: String, points: &[&PointStats], k: usize| plot::Band {
        name,
        x: points
            .iter()
            .map(|s| x_of(s.point).unwrap_or(0.0))
            .collect(),
        mean: points.iter().map(|s| s.mean[k]).collect(),
        sd: points.iter().map(|s| s.sd[k]).collect(),
    };
    let mut series = Vec::new();
    let mut ceilings = Vec::new();
    let mut times = Vec::new();
    for g in &groups {
        let pts = of(g);
        let suffix = if g.is_empty() {
            String::new()
        } else {
            format!(", {g}")
        };
        if spec.sweep.len() == 1 {
            for (name, k) in [("recall", 0), ("precision", 1), ("F1", 3)] {
                series.push(band(name.into(), &pts, k));
            }
        } else {
            series.push(band(format!("F1{suffix}"), &pts, 3));
        }
        // The ceiling and the time in the colour of the group's F1.
        let colour = series.len() - 1;
        let mut c = band(format!("oracle F1{suffix}"), &pts, 4);
        c.sd = vec![0.0; c.x.len()];
        ceilings.push((c, colour));
        times.push((
            format!("wall time{suffix}"),
            pts.iter().map(|s| x_of(s.point).unwrap_or(0.0)).collect(),
            pts.iter().map(|s| s.ms).collect(),
            colour,
        ));
    }
    // A point whose first value is not a number: the adaptive search, drawn at its chosen T.
    let mut marks: Vec<(f64, f64, String)> = (stats.iter())
        .filter(|s| x_of(s.point).is_none() && s.mean[5].is_finite())
        .map(|s| {
            let g = group(s.point);
            let at = if g.is_empty() {
                String::new()
            } else {
                format!(", {g}")
            };
            let name = text_of(spec.values(s.point)[0]);
            (
                s.mean[5],
                s.mean[3],
                format!(
                    "{name} default: F1 at its chosen {first} ({:.2}){at}",
                    s.mean[5]
                ),
            )
        })
        .collect();
    marks.extend(spec.paper.iter().map(|m| (m.x, m.y, m.label.clone())));
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|b| b.x.iter().copied())
        .chain(marks.iter().map(|m| m.0))
        .collect();
    let (lo, hi) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let unit = match first.as_str() {
        "window" => " (s)",
        "snr_db" => " (dB)",
        "duration" => " (s)",
        "rep_rate" => " (Hz)",
        "jitter" | "gate" => " (m)",
        "ps" => " (signal photons a pulse)",
        _ => "",
    };
    Some(plot::study::StudyFigure {
        title: format!("mean +- 1 sd over {} runs a point", spec.runs),
        x: format!("{first}{unit}"),
        log_x: lo > 0.0 && hi / lo >= 10.0,
        series,
        ceilings,
        marks,
        times,
    })
}
