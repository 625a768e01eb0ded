//! A study's summary figure: scores against the swept parameter with their spread, the
//! oracle's ceiling, marked points (the adaptive default, the paper's statements), and the
//! wall time below; the key beside the panels, off the data.

use plotters::prelude::*;

use super::{colour, err, key, svg, Band, Sample, SIZE};
use crate::error::Result;

/// What the figure draws. Ceilings are dashed, in the colour (an index into the series')
/// of the series they bound; marks are `(x, y, label)`; times are `(name, x, ms, colour)`.
pub struct StudyFigure {
    pub title: String,
    pub x: String,
    /// Whether x spans a decade or more: drawn on a log axis.
    pub log_x: bool,
    pub series: Vec<Band>,
    pub ceilings: Vec<(Band, usize)>,
    pub marks: Vec<(f64, f64, String)>,
    pub times: Vec<(String, Vec<f64>, Vec<f64>, usize)>,
}

/// A value as a tick label: the fewest digits that tell ticks apart.
pub(super) fn tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_string()
    }
}

pub fn study(fig: &StudyFigure) -> Result<String> {
    // A log axis is drawn as log10(x) on a linear one, with the ticks written as x.
    let fx = |x: f64| if fig.log_x { x.max(1e-12).log10() } else { x };
    let label_x = |v: &f64| tick(if fig.log_x { 10f64.powf(*v) } else { *v });
    let xs = (fig.series.iter())
        .chain(fig.ceilings.iter().map(|c| &c.0))
        .flat_map(|b| b.x.iter().copied())
        .chain(fig.marks.iter().map(|m| m.0))
        .map(fx);
    let (x0, x1) = super::span(xs);
    let pad = 0.03 * (x1 - x0);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let ms = fig
        .times
        .iter()
        .flat_map(|t| t.2.iter().copied())
        .filter(|v| *v > 0.0);
    let (t0, t1) = super::span(ms.map(f64::log10));
    let (t0, t1) = (t0.floor(), t1.ceil().max(t0.floor() + 1.0));
    svg(|root| {
        let root = root.titled(&fig.title, ("sans-serif", 17)).map_err(err)?;
        let (plots, side) = root.split_horizontally(SIZE.0 * 66 / 100);
        let (top, bottom) = plots.split_vertically((SIZE.1 - 30) * 64 / 100);
        let mut scores = ChartBuilder::on(&top)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, 0.0..1.02)
            .map_err(err)?;
        // On a log axis, ticks at whole decades.
        let x_ticks = if fig.log_x {
            ((x1 - x0).ceil() as usize).max(2)
        } else {
            8
        };
        scores
            .configure_mesh()
            .light_line_style(WHITE)
            .x_labels(x_ticks)
            .x_label_formatter(&label_x)
            .y_desc("score")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for (k, s) in fig.series.iter().enumerate() {
            let c = colour(k);
            let at =
                |i: usize, sign: f64| (fx(s.x[i]), (s.mean[i] + sign * s.sd[i]).clamp(0.0, 1.0));
            let band: Vec<(f64, f64)> = (0..s.x.len())
                .map(|i| at(i, 1.0))
                .chain((0..s.x.len()).rev().map(|i| at(i, -1.0)))
                .collect();
            scores
                .draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))
                .map_err(err)?;
            scores
                .draw_series(LineSeries::new(
                    (0..s.x.len()).map(|i| at(i, 0.0)),
                    c.stroke_width(2),
                ))
                .map_err(err)?;
        }
        for (c, k) in &fig.ceilings {
            let pts: Vec<(f64, f64)> = (0..c.x.len()).map(|i| (fx(c.x[i]), c.mean[i])).collect();
            let style = colour(*k).stroke_width(1);
            scores
                .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                .map_err(err)?;
        }
        for (k, (x, y, _)) in fig.marks.iter().enumerate() {
            scores
                .draw_series(std::iter::once(TriangleMarker::new(
                    (fx(*x), *y),
                    7,
                    mark(k).filled(),
                )))
                .map_err(err)?;
        }
        let mut time = ChartBuilder::on(&bottom)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, t0..t1)
            .map_err(err)?;
        time.configure_mesh()
            .light_line_style(WHITE)
            .x_labels(x_ticks)
            .x_label_formatter(&label_x)
            .y_label_formatter(&|v| tick(10f64.powf(*v)))
            .y_labels(4)
            .x_desc(fig.x.as_str())
            .y_desc("ms a run")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for (_, x, ms, k) in &fig.times {
            let pts = x
                .iter()
                .zip(ms)
                .filter(|p| *p.1 > 0.0)
                .map(|(&x, &m)| (fx(x), m.log10()));
            time.draw_series(LineSeries::new(pts, colour(*k).stroke_width(2)))
                .map_err(err)?;
        }
        let mut entries: Vec<(RGBColor, Sample, &str)> = Vec::new();
        entries.extend(
            fig.series
                .iter()
                .enumerate()
                .map(|(k, s)| (colour(k), Sample::Line, s.name.as_str())),
        );
        entries.extend(
            fig.ceilings
                .iter()
                .map(|(c, k)| (colour(*k), Sample::Dashed, c.name.as_str())),
        );
        entries.extend(
            fig.marks
                .iter()
                .enumerate()
                .map(|(k, m)| (mark(k), Sample::Triangle, m.2.as_str())),
        );
        entries.extend(
            fig.times
                .iter()
                .map(|t| (colour(t.3), Sample::Line, t.0.as_str())),
        );
        key(&side, &entries)
    })
}

/// The marks' colours: apart from the series'.
fn mark(k: usize) -> RGBColor {
    [
        RGBColor(0, 0, 0),
        RGBColor(214, 39, 40),
        RGBColor(0, 0, 128),
    ][k % 3]
}
