//! Drawing a [`Figure`]: panels in a grid with axis labels, a legend where
//! a panel has several curves, curves reduced to what the pixels show.

use super::FONT;
use super::figures::{Figure, Panel, gear_name};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fs;
use std::path::Path;

/// Most points drawn for one curve.
pub const MAX_POINTS: usize = 4000;

/// Curve colours: distinguishable, also in grey print; a panel with more
/// curves than colours reuses them in order.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 84, 166),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(60, 60, 60),
    RGBColor(255, 127, 14),
    RGBColor(23, 170, 190),
    RGBColor(140, 86, 75),
];

/// Renders `figure` as PNG into `tmp` (which must end in `.png`: the bitmap
/// encoder picks the format by extension).
pub(super) fn render_png(figure: &Figure, tmp: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(tmp, figure.size).into_drawing_area();
    draw(figure, &root)?;
    root.present().map_err(|e| e.to_string())
}

/// Renders `figure` as SVG into `tmp`.
pub(super) fn render_svg(figure: &Figure, tmp: &Path) -> Result<(), String> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure.size).into_drawing_area();
        draw(figure, &root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    fs::write(tmp, &text).map_err(|e| e.to_string())
}

fn draw<DB: DrawingBackend>(figure: &Figure, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .margin(8, 0, 0, 0)
        .titled(&figure.title, (FONT, 30).into_font().style(FontStyle::Bold))
        .map_err(err)?;
    let areas = body.split_evenly((figure.rows, figure.cols));
    let (t0, t1) = padded_range(figure.t.iter().copied(), 0.0);
    for (panel, area) in figure.panels.iter().zip(&areas) {
        draw_panel(panel, area, (t0, t1))?;
    }
    Ok(())
}

const X_LABEL_AREA: u32 = 52;
const Y_LABEL_AREA: u32 = 92;
const MARGIN: u32 = 14;

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
    (t0, t1): (f64, f64),
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, h) = area.dim_in_pixel();
    let plot_w = w.saturating_sub(Y_LABEL_AREA + 2 * MARGIN).max(1);
    let plot_h = h.saturating_sub(X_LABEL_AREA + 2 * MARGIN + 30).max(1);
    let max_points = MAX_POINTS.min(2 * plot_w as usize).max(2);
    let curves: Vec<(String, Vec<(f64, f64)>)> = panel
        .curves
        .iter()
        .map(|c| (c.label.clone(), reduce(&c.points, max_points)))
        .collect();
    let (y0, y1) = if panel.integer_y {
        let (lo, hi) = finite_range(curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)))
            .unwrap_or((0.0, 1.0));
        (lo.floor() - 0.5, hi.ceil() + 0.5)
    } else {
        padded_range(curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)), 0.06)
    };

    // Legend box as a fraction of the plot area (16 px text ≈ 9.5 px a
    // character, 22 px a line); with no free corner the y range grows at
    // the top so the legend sits above the curves.
    // Faint curves (a commanded pressure behind the actual one) are drawn
    // but have no legend entry.
    let entries: Vec<&str> = panel
        .curves
        .iter()
        .filter(|c| !c.faint)
        .map(|c| c.label.as_str())
        .collect();
    let legend = (entries.len() > 1).then(|| {
        let longest = entries.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        let box_w = ((longest as f64 * 9.5 + 56.0) / plot_w as f64).min(1.0);
        let box_h = ((entries.len() as f64 * 22.0 + 18.0) / plot_h as f64).min(0.6);
        let (position, grow) = legend_position(&curves, (t0, t1), (y0, y1), (box_w, box_h));
        (position, grow.then_some(box_h + 0.05))
    });
    let (y0, y1) = match legend {
        Some((_, Some(room))) => {
            let top = finite_range(curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)))
                .map_or(y1, |(_, hi)| hi);
            // The highest point at 1 − room of the new range.
            (y0, y0 + (top - y0) / (1.0 - room))
        }
        _ => (y0, y1),
    };

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.caption, (FONT, 22))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;

    let x_fmt = tick_formatter(t1 - t0, 10);
    let y_labels = if panel.integer_y {
        ((y1 - y0).round() as usize + 1).min(12)
    } else {
        8
    };
    let y_fmt: Box<dyn Fn(&f64) -> String> = if panel.integer_y {
        Box::new(|v: &f64| {
            if (v - v.round()).abs() < 1e-6 {
                gear_name(v.round())
            } else {
                String::new()
            }
        })
    } else {
        tick_formatter(y1 - y0, y_labels)
    };
    chart
        .configure_mesh()
        .x_desc("Time t [s]")
        .y_desc(&panel.y_label)
        .x_labels(10)
        .y_labels(y_labels)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .max_light_lines(4)
        .draw()
        .map_err(err)?;

    if y0 < 0.0 && y1 > 0.0 && !panel.integer_y {
        chart
            .draw_series(LineSeries::new(
                [(t0, 0.0), (t1, 0.0)],
                RGBColor(120, 120, 120).stroke_width(1),
            ))
            .map_err(err)?;
    }

    for (i, ((label, points), curve)) in curves.iter().zip(&panel.curves).enumerate() {
        let color = PALETTE[curve.color.unwrap_or(i) % PALETTE.len()];
        let style = if curve.faint {
            color.mix(0.4).stroke_width(2)
        } else {
            color.stroke_width(2)
        };
        let mut segments = finite_segments(points);
        if segments.is_empty() {
            segments.push(Vec::new());
        }
        for (k, segment) in segments.into_iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(segment, style))
                .map_err(err)?;
            if k == 0 && !curve.faint {
                series.label(label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
            }
        }
    }

    if let Some((position, _)) = legend {
        chart
            .configure_series_labels()
            .position(position)
            .margin(8)
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(150, 150, 150))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Tick labels with as many decimals as a tick step over `span` in about
/// `count` labels needs.
fn tick_formatter(span: f64, count: usize) -> Box<dyn Fn(&f64) -> String> {
    let step = span.abs() / count.max(1) as f64;
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        0
    };
    Box::new(move |v: &f64| {
        let s = format!("{v:.decimals$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_string()
        } else {
            s
        }
    })
}

/// Where the legend goes: the corner whose box (`box_w` × `box_h`, as
/// fractions of the plot area) the fewest curve segments cross, and whether
/// the y range must grow at the top to make room for it (no corner free).
fn legend_position(
    curves: &[(String, Vec<(f64, f64)>)],
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
    (box_w, box_h): (f64, f64),
) -> (SeriesLabelPosition, bool) {
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    // Points in plot fractions (0..1 both ways).
    let unit = |&(t, y): &(f64, f64)| ((t - t0) / (t1 - t0), (y - y0) / (y1 - y0));
    let (w, h) = (box_w + 0.02, box_h + 0.03);
    let crossed = |right: bool, upper: bool| -> usize {
        let (u0, u1) = if right { (1.0 - w, 1.0) } else { (0.0, w) };
        let (v0, v1) = if upper { (1.0 - h, 1.0) } else { (0.0, h) };
        curves
            .iter()
            .map(|(_, p)| {
                p.windows(2)
                    .filter(|s| segment_meets_box(unit(&s[0]), unit(&s[1]), (u0, u1), (v0, v1)))
                    .count()
                    + usize::from(
                        p.len() == 1
                            && segment_meets_box(unit(&p[0]), unit(&p[0]), (u0, u1), (v0, v1)),
                    )
            })
            .sum()
    };
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (position, right, upper) in corners {
        let n = crossed(right, upper);
        if n < best.1 {
            best = (position, n);
        }
    }
    if best.1 == 0 {
        (best.0, false)
    } else {
        (SeriesLabelPosition::UpperRight, true)
    }
}

/// Whether the segment from `a` to `b` meets the box (Liang–Barsky
/// clipping); non-finite points meet nothing.
fn segment_meets_box(
    a: (f64, f64),
    b: (f64, f64),
    (u0, u1): (f64, f64),
    (v0, v1): (f64, f64),
) -> bool {
    if ![a.0, a.1, b.0, b.1].iter().all(|x| x.is_finite()) {
        return false;
    }
    let (du, dv) = (b.0 - a.0, b.1 - a.1);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-du, a.0 - u0),
        (du, u1 - a.0),
        (-dv, a.1 - v0),
        (dv, v1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                lo = lo.max(r);
            } else {
                hi = hi.min(r);
            }
            if lo > hi {
                return false;
            }
        }
    }
    true
}

/// Min and max of the finite values.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The range of the finite values widened by `pad` of its span on each
/// side; a constant or empty series gets a range around its value.
fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    match finite_range(values) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) => {
            let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            (lo - half, hi + half)
        }
        Some((lo, hi)) => {
            let d = (hi - lo) * pad;
            (lo - d, hi + d)
        }
    }
}

/// Runs of consecutive finite points (a non-finite value breaks the line).
fn finite_segments(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut segments = Vec::new();
    let mut current = Vec::new();
    for &(t, y) in points {
        if t.is_finite() && y.is_finite() {
            current.push((t, y));
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// At most `max_points` points: the first and last, and in between the
/// minimum and maximum of each bucket, in time order. Non-finite samples are
/// kept (they break the line where they are).
fn reduce(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let n = points.len();
    if n <= max_points || max_points < 4 {
        return points.to_vec();
    }
    let buckets = (max_points - 2) / 2;
    let inner = &points[1..n - 1];
    let mut out = Vec::with_capacity(max_points);
    out.push(points[0]);
    for b in 0..buckets {
        let lo = b * inner.len() / buckets;
        let hi = ((b + 1) * inner.len() / buckets)
            .max(lo + 1)
            .min(inner.len());
        let bucket = &inner[lo..hi];
        if let Some(gap) = bucket.iter().find(|p| !p.1.is_finite()) {
            out.push(*gap);
            continue;
        }
        let (mut i_min, mut i_max) = (0, 0);
        for (i, p) in bucket.iter().enumerate() {
            if p.1 < bucket[i_min].1 {
                i_min = i;
            }
            if p.1 > bucket[i_max].1 {
                i_max = i;
            }
        }
        let (first, second) = if i_min <= i_max {
            (i_min, i_max)
        } else {
            (i_max, i_min)
        };
        out.push(bucket[first]);
        if second != first {
            out.push(bucket[second]);
        }
    }
    out.push(points[n - 1]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduce_keeps_extremes_and_ends() {
        let points: Vec<(f64, f64)> = (0..100_000)
            .map(|k| (k as f64, if k == 54_321 { 9.0 } else { (k % 7) as f64 }))
            .collect();
        let r = reduce(&points, 1000);
        assert!(r.len() <= 1000);
        assert_eq!(r.first(), points.first());
        assert_eq!(r.last(), points.last());
        assert!(r.contains(&(54_321.0, 9.0)));
        assert!(r.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn ranges_of_constant_and_empty_series() {
        assert_eq!(padded_range([0.0, 0.0].into_iter(), 0.05), (-1.0, 1.0));
        assert_eq!(padded_range(std::iter::empty(), 0.05), (0.0, 1.0));
        let (lo, hi) = padded_range([5.0, f64::NAN].into_iter(), 0.05);
        assert!(lo < 5.0 && hi > 5.0);
    }

    #[test]
    fn segments_break_at_non_finite_values() {
        let s = finite_segments(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[1].len(), 2);
    }

    #[test]
    fn tick_labels_have_the_decimals_of_the_step() {
        assert_eq!(tick_formatter(3.0, 10)(&1.5), "1.5");
        assert_eq!(tick_formatter(6000.0, 8)(&2000.0), "2000");
        assert_eq!(tick_formatter(0.2, 8)(&-0.0), "0.00");
    }
}
