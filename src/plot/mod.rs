//! Figures. plotters draws each as SVG; resvg rasterises that same SVG to PNG with a font
//! built into the binary (DejaVu Sans), so both formats show the same thing on any machine,
//! with or without system fonts.

use std::path::Path;
use std::sync::Arc;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::extract::track::Track;
use crate::io::output::write_atomically;
use crate::products::normal_points::TargetProducts;

pub mod study;

const FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");
const SIZE: (u32, u32) = (720, 460);

/// A line of means with a +-1 standard deviation band around it.
pub struct Band {
    pub name: String,
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
}

/// A figure's title and axis names.
pub struct Axes<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
}

/// Twelve colours told apart at a glance (the Tableau and Paul Tol qualitative palettes), so
/// that no two of up to twelve targets or series share one.
fn colour(k: usize) -> RGBColor {
    const C: [RGBColor; 12] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(0, 0, 128),
        RGBColor(170, 110, 0),
    ];
    C[k % C.len()]
}

/// The smallest and largest of `v`, widened where they are equal.
fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    }
}

/// Draws on an SVG string of the standard size.
fn svg(
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> std::result::Result<(), String>,
) -> Result<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| Error::new(e.to_string()))?;
        draw(&root).map_err(|e| Error::new(format!("drawing a figure: {e}")))?;
        root.present().map_err(|e| Error::new(e.to_string()))?;
    }
    Ok(s)
}

fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

type Chart<'a, X, Y> = ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, Y>>;

/// The figures' frame: title, margins and room for the axis labels.
fn frame<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut b = ChartBuilder::on(root);
    b.caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60);
    b
}

/// How a key entry shows its series.
#[derive(Clone, Copy)]
enum Sample {
    Line,
    Dashed,
    Dot,
    Triangle,
    Cross,
}

/// The key, in its own area beside the data: each entry's sample and name down the left,
/// long names wrapped at words.
fn key(
    area: &DrawingArea<SVGBackend, Shift>,
    entries: &[(RGBColor, Sample, &str)],
) -> std::result::Result<(), String> {
    let style = ("sans-serif", 12).into_font();
    let mut y = 20;
    for &(c, sample, name) in entries {
        match sample {
            Sample::Line => area.draw(&PathElement::new(vec![(6, y), (26, y)], c.stroke_width(2))),
            Sample::Dashed => area
                .draw(&PathElement::new(vec![(6, y), (12, y)], c.stroke_width(1)))
                .and_then(|_| {
                    area.draw(&PathElement::new(vec![(18, y), (26, y)], c.stroke_width(1)))
                }),
            Sample::Dot => area.draw(&Circle::new((16, y), 3, c.filled())),
            Sample::Triangle => area.draw(&TriangleMarker::new((16, y), 6, c.filled())),
            Sample::Cross => area.draw(&Cross::new((16, y), 5, c.stroke_width(2))),
        }
        .map_err(err)?;
        let mut line = String::new();
        for word in name.split(' ') {
            if !line.is_empty() && line.len() + word.len() > 30 {
                area.draw(&Text::new(line.clone(), (32, y - 6), style.clone()))
                    .map_err(err)?;
                y += 15;
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        area.draw(&Text::new(line, (32, y - 6), style.clone()))
            .map_err(err)?;
        y += 22;
    }
    Ok(())
}

type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;

/// Under the title across the figure, the plotting area and, at its right, the key's.
fn with_key<'b>(root: &Area<'b>, title: &str) -> std::result::Result<(Area<'b>, Area<'b>), String> {
    let root = root.titled(title, ("sans-serif", 17)).map_err(err)?;
    Ok(root.split_horizontally(SIZE.0 * 74 / 100))
}

/// A plotting area's frame without a title (`with_key` gives it), room for long tick labels.
fn framed<'a, 'b>(area: &'a Area<'b>) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin(12).x_label_area_size(40).y_label_area_size(80);
    b
}

/// Both axes' ticks written with the digits that tell them apart, and the axes' names.
fn mesh_f64(
    chart: &mut Chart<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
    x: &str,
    y: &str,
) -> std::result::Result<(), String> {
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_label_formatter(&|v| study::tick(*v))
        .y_label_formatter(&|v| study::tick(*v))
        .x_desc(x)
        .y_desc(y)
        .draw()
        .map_err(err)
}

/// Points on log-log axes with the line y = x * slope through them (`bench`'s cost plot: on the
/// line, the cost is the pairs and nothing else).
pub fn loglog(axes: &Axes, points: &[(f64, f64)], slope: f64) -> Result<String> {
    let decade = |(lo, hi): (f64, f64)| {
        let lo = 10f64.powf(lo.max(1e-12).log10().floor());
        let hi = 10f64.powf(hi.max(1e-12).log10().ceil());
        (lo, if hi > lo { hi } else { lo * 10.0 })
    };
    let (x0, x1) = decade(span(points.iter().map(|p| p.0)));
    let (y0, y1) = decade(span(points.iter().map(|p| p.1)));
    svg(|root| {
        let mut chart = frame(root, axes.title)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc(axes.x)
            .y_desc(axes.y)
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, x0 * slope), (x1, x1 * slope)],
                4,
                4,
                RGBColor(128, 128, 128).into(),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| Circle::new(p, 4, colour(0).filled())),
            )
            .map_err(err)?;
        Ok(())
    })
}

/// One method's result for [`methods`]: F1 and its spread over the runs, mean time (ms), and
/// the paper's F1 and time where it published them.
pub struct MethodResult {
    pub name: String,
    pub f1: f64,
    pub f1_sd: f64,
    pub ms: f64,
    pub paper: Option<(f64, f64)>,
}

/// Methods side by side, a row each: F1 with +-1 sd (left) and time on a log scale (right),
/// the paper's values as open diamonds.
pub fn methods(title: &str, rows: &[MethodResult]) -> Result<String> {
    let n = rows.len().max(1);
    let names: Vec<String> = rows.iter().map(|r| r.name.clone()).collect();
    // The first method at the top.
    let at = |k: usize| (n - 1 - k) as f64;
    let label = move |y: &f64| {
        let k = y.round();
        if (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
            names.get(n - 1 - k as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let times = rows
        .iter()
        .flat_map(|r| std::iter::once(r.ms).chain(r.paper.map(|p| p.1)));
    let (t_lo, t_hi) = span(times.map(|v| v.max(1e-3)));
    // Whole decades, with room past the slowest mark.
    let (t_lo, t_hi) = (
        10f64.powf(t_lo.log10().floor()),
        10f64.powf((1.5 * t_hi).log10().ceil().max(t_lo.log10().floor() + 1.0)),
    );
    let y_range = -0.5..(n as f64 - 0.5);
    svg(|root| {
        let root = root.titled(title, ("sans-serif", 18)).map_err(err)?;
        let (left, right) = root.split_horizontally(SIZE.0 * 3 / 5);
        let paper = RGBColor(214, 39, 40);
        let mut f1 = ChartBuilder::on(&left)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(190)
            .build_cartesian_2d(0.0..1.0, y_range.clone())
            .map_err(err)?;
        f1.configure_mesh()
            .light_line_style(WHITE)
            .y_labels(n)
            .y_label_formatter(&label)
            .x_desc("F1 (mean, +-1 sd over the runs)")
            .draw()
            .map_err(err)?;
        for (k, r) in rows.iter().enumerate() {
            let y = at(k);
            let (a, b) = ((r.f1 - r.f1_sd).max(0.0), (r.f1 + r.f1_sd).min(1.0));
            f1.draw_series(std::iter::once(PathElement::new(
                vec![(a, y), (b, y)],
                colour(0).stroke_width(2),
            )))
            .map_err(err)?;
            f1.draw_series(std::iter::once(Circle::new(
                (r.f1, y),
                5,
                colour(0).filled(),
            )))
            .map_err(err)?;
            if let Some((pf1, _)) = r.paper {
                f1.draw_series(std::iter::once(TriangleMarker::new((pf1, y), 6, paper)))
                    .map_err(err)?;
            }
        }
        let mut time = ChartBuilder::on(&right)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(10)
            .build_cartesian_2d((t_lo..t_hi).log_scale(), y_range)
            .map_err(err)?;
        time.configure_mesh()
            .light_line_style(WHITE)
            .y_labels(0)
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .x_desc("time per pass (ms, log scale)")
            .draw()
            .map_err(err)?;
        for (k, r) in rows.iter().enumerate() {
            let y = at(k);
            time.draw_series(std::iter::once(Circle::new(
                (r.ms.max(t_lo), y),
                5,
                colour(0).filled(),
            )))
            .map_err(err)?;
            if let Some((_, pms)) = r.paper {
                time.draw_series(std::iter::once(TriangleMarker::new((pms, y), 6, paper)))
                    .map_err(err)?;
            }
        }
        // The key, below the panels, off the data.
        root.draw(&Text::new(
            "filled circles: this run; red triangles: the paper's Table 1",
            (20, SIZE.1 as i32 - 36),
            ("sans-serif", 13),
        ))
        .map_err(err)?;
        Ok(())
    })
}

/// A target's fitted trajectory, sampled: one piece a segment.
pub struct Curve {
    pub target: u32,
    pub pieces: Vec<Vec<(f64, f64)>>,
}

/// Each track's fit (track `k` is target `k + 1`), 100 epochs a segment.
pub fn curves(tracks: &[Track]) -> Vec<Curve> {
    (tracks.iter().enumerate())
        .map(|(k, tr)| Curve {
            target: k as u32 + 1,
            pieces: (tr.fit.segments.iter())
                .map(|s| sample(s.t_start, s.t_end, |x| tr.fit.eval(x)))
                .collect(),
        })
        .collect()
}

fn sample(a: f64, b: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    (0..100)
        .map(|k| a + (b - a) * k as f64 / 99.0)
        .map(|x| (x, f(x)))
        .collect()
}

/// A curve's pieces cut where its target has no photon for longer than ten of its typical
/// spacings: a fit is drawn where it was fitted, not across a gap it bridges.
fn cut_at_gaps(curve: &Curve, epochs: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut spacing: Vec<f64> = epochs.windows(2).map(|w| w[1] - w[0]).collect();
    if spacing.is_empty() {
        return curve.pieces.clone();
    }
    spacing.sort_by(f64::total_cmp);
    let limit = 10.0 * spacing[spacing.len() / 2].max(1e-9);
    let holes: Vec<(f64, f64)> = (epochs.windows(2))
        .filter(|w| w[1] - w[0] > limit)
        .map(|w| (w[0], w[1]))
        .collect();
    let mut out = Vec::new();
    for piece in &curve.pieces {
        let mut run: Vec<(f64, f64)> = Vec::new();
        for &(x, y) in piece {
            if holes.iter().any(|&(a, b)| x > a && x < b) {
                if run.len() > 1 {
                    out.push(std::mem::take(&mut run));
                }
                run.clear();
            } else {
                run.push((x, y));
            }
        }
        if run.len() > 1 {
            out.push(run);
        }
    }
    out
}

/// One pass's photons coloured by label (noise grey, each target its colour) with the fitted
/// trajectories, ranges relative to the pass's smallest (the paper's Fig. 5 and 6).
pub fn photons(
    axes: &Axes,
    t: &[f64],
    range: &[f64],
    labels: &[u32],
    fits: &[Curve],
) -> Result<String> {
    let r0 = range.iter().copied().fold(f64::MAX, f64::min).floor();
    let r0 = if r0.is_finite() { r0 } else { 0.0 };
    let (t0, t1) = span(t.iter().copied());
    let (y0, y1) = span(range.iter().map(|r| r - r0));
    let y_name = if r0 == 0.0 {
        format!("{} (m)", axes.y)
    } else {
        format!("{} - {r0:.0} m", axes.y)
    };
    svg(|root| {
        let (plot, side) = with_key(root, axes.title)?;
        let mut chart = framed(&plot)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(err)?;
        mesh_f64(&mut chart, axes.x, &y_name)?;
        let grey = RGBColor(170, 170, 170);
        let noise: Vec<usize> = (0..t.len()).filter(|&i| labels[i] == 0).collect();
        chart
            .draw_series(
                thinned(noise).map(|i| Circle::new((t[i], range[i] - r0), 1, grey.filled())),
            )
            .map_err(err)?;
        let targets = labels.iter().copied().max().unwrap_or(0);
        let names: Vec<String> = (1..=targets).map(|k| format!("target {k}")).collect();
        let mut entries = vec![(grey, Sample::Dot, "noise")];
        for k in 1..=targets {
            let c = colour(k as usize - 1);
            let own: Vec<usize> = (0..t.len()).filter(|&i| labels[i] == k).collect();
            chart
                .draw_series(
                    thinned(own).map(|i| Circle::new((t[i], range[i] - r0), 2, c.filled())),
                )
                .map_err(err)?;
            entries.push((c, Sample::Dot, names[k as usize - 1].as_str()));
        }
        for f in fits {
            let mut epochs: Vec<f64> = (0..t.len())
                .filter(|&i| labels[i] == f.target)
                .map(|i| t[i])
                .collect();
            epochs.sort_by(f64::total_cmp);
            for piece in cut_at_gaps(f, &epochs) {
                chart
                    .draw_series(LineSeries::new(
                        piece.into_iter().map(|(t, r)| (t, r - r0)),
                        BLACK.stroke_width(1),
                    ))
                    .map_err(err)?;
            }
        }
        if !fits.is_empty() {
            entries.push((BLACK, Sample::Line, "fitted trajectory"));
        }
        key(&side, &entries)
    })
}

/// Points drawn of one kind at most: a dense pass's million returns would only overdraw.
const MOST_POINTS: usize = 20_000;

/// Every k-th of `idx`, so that at most `MOST_POINTS` remain.
fn thinned(idx: Vec<usize>) -> impl Iterator<Item = usize> {
    let step = idx.len().div_ceil(MOST_POINTS).max(1);
    idx.into_iter().step_by(step)
}

/// A pass as an SLR analyst looks at it: each return's range minus the pass trend against
/// time (noise about the main target's trend, spread across the gate; each target's signal
/// about its own, a band at zero), the normal points marked on it.
pub fn residuals(
    axes: &Axes,
    (t, range, labels): (&[f64], &[f64], &[u32]),
    products: &[TargetProducts],
) -> Result<String> {
    let main = products.iter().max_by_key(|p| p.stats.kept);
    let about = |i: usize| {
        let own = products.iter().find(|p| p.target == labels[i]).or(main);
        own.map_or(0.0, |p| range[i] - p.trend.eval(t[i]))
    };
    let res: Vec<f64> = (0..t.len()).map(about).collect();
    let (t0, t1) = span(t.iter().copied());
    let (y0, y1) = span(res.iter().copied());
    svg(|root| {
        let (plot, side) = with_key(root, axes.title)?;
        let mut chart = framed(&plot)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(err)?;
        mesh_f64(&mut chart, axes.x, axes.y)?;
        let grey = RGBColor(170, 170, 170);
        let noise: Vec<usize> = (0..t.len()).filter(|&i| labels[i] == 0).collect();
        chart
            .draw_series(thinned(noise).map(|i| Circle::new((t[i], res[i]), 1, grey.filled())))
            .map_err(err)?;
        let names: Vec<String> = products
            .iter()
            .map(|p| format!("target {}", p.target))
            .collect();
        let mut entries = vec![(grey, Sample::Dot, "noise")];
        for (k, p) in products.iter().enumerate() {
            let c = colour(k);
            let own: Vec<usize> = (0..t.len()).filter(|&i| labels[i] == p.target).collect();
            chart
                .draw_series(thinned(own).map(|i| Circle::new((t[i], res[i]), 2, c.filled())))
                .map_err(err)?;
            entries.push((c, Sample::Dot, names[k].as_str()));
        }
        let points = products.iter().flat_map(|p| {
            p.points
                .iter()
                .map(move |n| (n.epoch, n.range - p.trend.eval(n.epoch)))
        });
        chart
            .draw_series(points.map(|q| Cross::new(q, 6, BLACK.stroke_width(2))))
            .map_err(err)?;
        entries.push((BLACK, Sample::Cross, "normal points"));
        key(&side, &entries)
    })
}

/// The PNG of an SVG, at its own size.
pub fn png(svg: &str) -> Result<Vec<u8>> {
    use resvg::{tiny_skia, usvg};
    let mut fonts = usvg::fontdb::Database::new();
    fonts.load_font_data(FONT.to_vec());
    fonts.set_sans_serif_family("DejaVu Sans");
    let opt = usvg::Options {
        fontdb: Arc::new(fonts),
        ..usvg::Options::default()
    };
    let tree =
        usvg::Tree::from_str(svg, &opt).map_err(|e| Error::new(format!("a figure's SVG: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| Error::new("a figure of zero size"))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap
        .encode_png()
        .map_err(|e| Error::new(format!("encoding a PNG: {e}")))
}

/// Each target's segments of a `TRAJ.json`, 100 epochs a segment.
pub fn curves_of(traj: &crate::io::output::Trajectories) -> Vec<Curve> {
    (traj.targets.iter())
        .map(|target| Curve {
            target: target.id,
            pieces: (target.segments.iter())
                .map(|s| {
                    sample(s.t_start, s.t_end, |x| {
                        crate::fit::horner(&s.coeffs, x - s.t0)
                    })
                })
                .collect(),
        })
        .collect()
}

/// Writes `path` as SVG or PNG, by its extension, atomically.
pub fn write_as(path: &Path, svg: &str) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext.eq_ignore_ascii_case("svg") {
        write_atomically(path, |w| w.write_all(svg.as_bytes()))
    } else if ext.eq_ignore_ascii_case("png") {
        let png = png(svg)?;
        write_atomically(path, |w| w.write_all(&png))
    } else {
        Err(Error::file(path, "a figure is written as .svg or .png"))
    }
}

/// Writes `STEM.svg` and `STEM.png`, each atomically.
pub fn write(stem: &Path, svg: &str) -> Result<()> {
    write_as(&stem.with_extension("svg"), svg)?;
    write_as(&stem.with_extension("png"), svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width and height from a PNG's header, after checking its signature.
    fn png_size(png: &[u8]) -> (u32, u32) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let be = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
        (be(16), be(20))
    }

    #[test]
    fn each_figure_renders_to_svg_and_a_png_with_text() {
        let axes = Axes {
            title: "t",
            x: "x",
            y: "y",
        };
        let band = Band {
            name: "F1".into(),
            x: vec![0.1, 0.2, 0.3],
            mean: vec![0.5, 0.9, 0.95],
            sd: vec![0.1, 0.05, 0.02],
        };
        let fig = study::StudyFigure {
            title: "t".into(),
            x: "x (s)".into(),
            log_x: false,
            series: vec![band],
            ceilings: Vec::new(),
            marks: vec![(0.2, 0.8, "paper".into())],
            times: vec![("wall time".into(), vec![0.1, 0.3], vec![5.0, 50.0], 0)],
        };
        let figures = [
            study::study(&fig).unwrap(),
            loglog(&axes, &[(3e6, 96.0), (5e7, 1100.0)], 3e-5).unwrap(),
            photons(
                &axes,
                &[0.0, 0.02, 0.04],
                &[1e6 + 3.0, 1e6 + 14.0, 1e6 + 3.1],
                &[1, 0, 1],
                &[Curve {
                    target: 1,
                    pieces: vec![vec![(0.0, 1e6 + 3.0), (0.04, 1e6 + 3.1)]],
                }],
            )
            .unwrap(),
        ];
        for svg in &figures {
            assert!(svg.starts_with("<svg") && svg.contains("<text"), "{svg}");
            let png = png(svg).unwrap();
            assert_eq!(png_size(&png), SIZE);
            // Text drawn with the built-in font: the picture is far from blank.
            assert!(png.len() > 5_000, "{} bytes", png.len());
        }
        assert!(figures[2].contains("target 1") && figures[2].contains("y - 1000003 m"));
        assert!(figures[2].contains("fitted trajectory"));
        if let Ok(dir) = std::env::var("VBSPC_FIGURES") {
            for (k, svg) in figures.iter().enumerate() {
                write(&Path::new(&dir).join(format!("figure{k}")), svg).unwrap();
            }
        }
    }

    #[test]
    fn a_fit_is_not_drawn_across_its_targets_gap() {
        let curve = Curve {
            target: 1,
            pieces: vec![(0..=100).map(|k| (k as f64, 0.0)).collect()],
        };
        // Photons every second but for 40 s to 60 s.
        let epochs: Vec<f64> = (0..=100)
            .map(f64::from)
            .filter(|t| !(40.0 < *t && *t < 60.0))
            .collect();
        let pieces = cut_at_gaps(&curve, &epochs);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0].last().unwrap().0, 40.0);
        assert_eq!(pieces[1][0].0, 60.0);
    }
}
