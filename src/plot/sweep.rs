//! Figures of a sweep's rows: how each metric depends on the varied
//! quantities, and the trade-off of a shift calibration.
//!
//! | file | when | what |
//! |---|---|---|
//! | `fig-<metric>` | a sweep over a full 2-D grid | heat map of the metric over the grid (first varied quantity on x, second on y), a colour bar; cells of failed runs or null values stay blank |
//! | `fig-<metric>` | any other sweep | one scatter panel of the metric against each varied quantity |
//! | `fig-tradeoff-s1` | the rows have the first shift's shift time, peak jerk and clutch energies | shift time (`s1_shift_time_s…`) against the energy of the on-coming element (`s1_energy_<EL>_J` of the element with the largest total energy over the runs), each run a dot coloured by its peak jerk (`s1_peak_jerk…`) |
//!
//! A metric is any `Float` column that is not a varied quantity. Failed
//! runs (status other than `ok`) are left out, as are null and non-finite
//! values; a metric with no value left gets no figure, and a note says so
//! (as does a trade-off figure that cannot be drawn). Columns are found by
//! name prefix, so the unit suffixes can change without breaking the
//! figures.
//!
//! Every figure is written as PNG and SVG into the store directory, under a
//! temporary name first and renamed when all are drawn (all or nothing);
//! `fig-*` files of an earlier call that this call does not write again are
//! removed, so the directory shows the figures of its rows only.

use super::{FONT, file_stem, fonts};
use crate::sweep::{Column, Kind, Row, Value};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fs;
use std::path::{Path, PathBuf};

/// The figures written, and what could not be drawn.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepFigures {
    /// Files written, PNG before SVG for each figure.
    pub files: Vec<PathBuf>,
    /// One line per metric or figure left out, with the reason.
    pub notes: Vec<String>,
}

/// The file-name prefix of every sweep figure.
pub const PREFIX: &str = "fig-";

/// One figure, ready to draw.
enum Figure {
    /// Panels of (x, y) dots.
    Scatter {
        stem: String,
        title: String,
        panels: Vec<ScatterPanel>,
    },
    /// A value per cell of a 2-D grid.
    Heat {
        stem: String,
        title: String,
        x_label: String,
        y_label: String,
        xs: Vec<f64>,
        ys: Vec<f64>,
        /// `cells[j * xs.len() + i]` at (xs[i], ys[j]).
        cells: Vec<Option<f64>>,
    },
    /// (x, y) dots coloured by a third value.
    Coloured {
        stem: String,
        title: String,
        x_label: String,
        y_label: String,
        c_label: String,
        points: Vec<(f64, f64, f64)>,
    },
}

struct ScatterPanel {
    x_label: String,
    y_label: String,
    points: Vec<(f64, f64)>,
}

impl Figure {
    fn stem(&self) -> &str {
        match self {
            Figure::Scatter { stem, .. }
            | Figure::Heat { stem, .. }
            | Figure::Coloured { stem, .. } => stem,
        }
    }

    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Scatter { panels, .. } => {
                let cols = panels.len().clamp(1, 3) as u32;
                let rows = panels.len().div_ceil(3).max(1) as u32;
                (620 * cols, 480 * rows + 50)
            }
            _ => (960, 720),
        }
    }
}

/// Writes the figures of `rows` (of `columns`; `varied` names the varied
/// quantities, `grid_shape` the sizes of a full grid) into `dir` (which
/// must exist) and returns the files and the notes on what was left out.
pub fn sweep_figures(
    columns: &[Column],
    rows: &[Row],
    varied: &[String],
    grid_shape: Option<&[usize]>,
    dir: &Path,
) -> Result<SweepFigures, String> {
    let (figures, notes) = build(columns, rows, varied, grid_shape);
    fonts()?;
    let mut rendered: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut result = Ok(());
    'render: for figure in &figures {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", figure.stem()));
            let tmp = dir.join(format!(".{}.tmp.{ext}", figure.stem()));
            let drawn = if ext == "png" {
                let root = BitMapBackend::new(&tmp, figure.size()).into_drawing_area();
                draw(figure, &root).and_then(|()| root.present().map_err(|e| e.to_string()))
            } else {
                let mut text = String::new();
                let drawn = {
                    let root =
                        SVGBackend::with_string(&mut text, figure.size()).into_drawing_area();
                    draw(figure, &root).and_then(|()| root.present().map_err(|e| e.to_string()))
                };
                drawn.and_then(|()| fs::write(&tmp, &text).map_err(|e| e.to_string()))
            };
            rendered.push((tmp, path.clone()));
            if let Err(e) = drawn {
                result = Err(format!("{}: cannot write the figure: {e}", path.display()));
                break 'render;
            }
        }
    }
    if result.is_ok() {
        for (tmp, path) in &rendered {
            if let Err(e) = fs::rename(tmp, path) {
                result = Err(format!("{}: cannot write the figure: {e}", path.display()));
                break;
            }
        }
    }
    if let Err(e) = result {
        for (tmp, _) in &rendered {
            let _ = fs::remove_file(tmp);
        }
        return Err(e);
    }
    let files: Vec<PathBuf> = rendered.into_iter().map(|(_, path)| path).collect();
    // Figures of earlier rows that these rows do not have.
    if let Ok(entries) = fs::read_dir(dir) {
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let ours =
                name.starts_with(PREFIX) && (name.ends_with(".png") || name.ends_with(".svg"));
            if ours
                && !files
                    .iter()
                    .any(|f| f.file_name() == Some(entry.file_name().as_os_str()))
            {
                let _ = fs::remove_file(entry.path());
            }
        }
    }
    Ok(SweepFigures { files, notes })
}

/// The file stems and notes [`sweep_figures`] would give, without drawing.
pub fn sweep_figure_stems(
    columns: &[Column],
    rows: &[Row],
    varied: &[String],
    grid_shape: Option<&[usize]>,
) -> (Vec<String>, Vec<String>) {
    let (figures, notes) = build(columns, rows, varied, grid_shape);
    (
        figures.iter().map(|f| f.stem().to_string()).collect(),
        notes,
    )
}

/// The finite value of column `k` of a row.
fn float(row: &Row, k: usize) -> Option<f64> {
    match row.values.get(k) {
        Some(Value::Float(Some(v))) if v.is_finite() => Some(*v),
        Some(Value::Int(i)) => Some(*i as f64),
        _ => None,
    }
}

fn build(
    columns: &[Column],
    rows: &[Row],
    varied: &[String],
    grid_shape: Option<&[usize]>,
) -> (Vec<Figure>, Vec<String>) {
    let mut notes = Vec::new();
    let index = |name: &str| columns.iter().position(|c| c.name == name);
    let ok: Vec<&Row> = match index("status") {
        Some(s) => rows
            .iter()
            .filter(|r| matches!(r.values.get(s), Some(Value::Text(t)) if t == "ok"))
            .collect(),
        None => rows.iter().collect(),
    };
    let varied_cols: Vec<(usize, &str)> = varied
        .iter()
        .filter_map(|v| index(v).map(|k| (k, v.as_str())))
        .collect();
    if ok.is_empty() {
        notes.push("no figures: no run succeeded".to_string());
        return (Vec::new(), notes);
    }
    let metrics: Vec<(usize, &str)> = columns
        .iter()
        .enumerate()
        .filter(|(_, c)| c.kind == Kind::Float && !varied.contains(&c.name))
        .map(|(k, c)| (k, c.name.as_str()))
        .collect();
    let heat = grid_shape.is_some_and(|s| s.len() == 2) && varied_cols.len() == 2;
    let mut figures = Vec::new();
    if varied_cols.is_empty() {
        notes.push("no metric figures: the sweep varies nothing".to_string());
    }
    // Metrics no run has a value of (e.g. specific energies without
    // friction areas): one note naming them all, not one line each.
    let mut all_null = Vec::new();
    for &(m, name) in &metrics {
        if varied_cols.is_empty() {
            break;
        }
        if ok.iter().all(|r| float(r, m).is_none()) {
            all_null.push(format!("`{name}`"));
            continue;
        }
        let stem = format!("{PREFIX}{}", file_stem(name));
        if heat {
            let (kx, x_label) = varied_cols[0];
            let (ky, y_label) = varied_cols[1];
            let xs = distinct(rows.iter().filter_map(|r| float(r, kx)));
            let ys = distinct(rows.iter().filter_map(|r| float(r, ky)));
            let mut cells = vec![None; xs.len() * ys.len()];
            for r in &ok {
                if let (Some(x), Some(y), Some(v)) = (float(r, kx), float(r, ky), float(r, m)) {
                    let i = xs.partition_point(|&a| a < x);
                    let j = ys.partition_point(|&a| a < y);
                    if i < xs.len() && j < ys.len() {
                        cells[j * xs.len() + i] = Some(v);
                    }
                }
            }
            figures.push(Figure::Heat {
                stem,
                title: name.to_string(),
                x_label: x_label.to_string(),
                y_label: y_label.to_string(),
                xs,
                ys,
                cells,
            });
        } else {
            let panels = varied_cols
                .iter()
                .map(|&(k, v)| ScatterPanel {
                    x_label: v.to_string(),
                    y_label: name.to_string(),
                    points: ok
                        .iter()
                        .filter_map(|r| Some((float(r, k)?, float(r, m)?)))
                        .collect(),
                })
                .collect();
            figures.push(Figure::Scatter {
                stem,
                title: name.to_string(),
                panels,
            });
        }
    }
    match tradeoff(columns, &ok) {
        Ok(f) => figures.push(f),
        Err(note) => notes.push(note),
    }
    if !all_null.is_empty() {
        notes.insert(
            0,
            format!(
                "no figure of {} metric{} that no run has a value of (all null): {}",
                all_null.len(),
                if all_null.len() == 1 { "" } else { "s" },
                all_null.join(", ")
            ),
        );
    }
    (figures, notes)
}

/// The shift-calibration trade-off of the first shift.
fn tradeoff(columns: &[Column], ok: &[&Row]) -> Result<Figure, String> {
    let by_prefix = |prefix: &str| {
        columns
            .iter()
            .position(|c| c.kind == Kind::Float && c.name.starts_with(prefix))
    };
    let skip = |why: &str| format!("no trade-off figure: {why}");
    let t = by_prefix("s1_shift_time_s").ok_or_else(|| skip("no `s1_shift_time_s…` column"))?;
    let jerk = by_prefix("s1_peak_jerk").ok_or_else(|| skip("no `s1_peak_jerk…` column"))?;
    // The element that takes most energy over the runs: the on-coming one.
    let energy = columns
        .iter()
        .enumerate()
        .filter(|(_, c)| {
            c.kind == Kind::Float && c.name.starts_with("s1_energy_") && c.name.ends_with("_J")
        })
        .map(|(k, _)| (k, ok.iter().filter_map(|r| float(r, k)).sum::<f64>()))
        .filter(|(_, total)| *total > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
        .ok_or_else(|| skip("no `s1_energy_<element>_J` column with a value"))?;
    let points: Vec<(f64, f64, f64)> = ok
        .iter()
        .filter_map(|r| Some((float(r, t)?, float(r, energy)?, float(r, jerk)?)))
        .collect();
    if points.is_empty() {
        return Err(skip(
            "no run has the shift time, the energy and the peak jerk of shift 1",
        ));
    }
    Ok(Figure::Coloured {
        stem: format!("{PREFIX}tradeoff-s1"),
        title: "Shift 1: shift time vs on-coming clutch energy, coloured by peak jerk".to_string(),
        x_label: columns[t].name.clone(),
        y_label: columns[energy].name.clone(),
        c_label: columns[jerk].name.clone(),
        points,
    })
}

/// The distinct values, sorted.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Matplotlib's viridis at eight evenly spaced points.
const VIRIDIS: [(u8, u8, u8); 8] = [
    (68, 1, 84),
    (70, 50, 127),
    (54, 92, 141),
    (39, 127, 143),
    (31, 162, 136),
    (74, 194, 110),
    (160, 219, 57),
    (254, 232, 37),
];

/// The colour of `v` in `[lo, hi]` (viridis, linear between the points).
fn colour(v: f64, lo: f64, hi: f64) -> RGBColor {
    let h = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let x = h * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The range of `values`, widened by `pad` of its span (a point: ±1 or ±10 %).
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi > lo {
        let d = (hi - lo) * pad;
        (lo - d, hi + d)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// A tick label: enough decimals for ticks over `span`, scientific
/// notation for very large or small numbers.
fn tick(v: f64, span: f64) -> String {
    let step = span.abs() / 8.0;
    let big = v.abs().max(span.abs());
    if big >= 1e5 || (big > 0.0 && big < 1e-3) {
        format!("{v:.2e}")
    } else {
        let decimals = if step > 0.0 && step.is_finite() {
            (-step.log10().floor()).clamp(0.0, 6.0) as usize
        } else {
            2
        };
        format!("{v:.decimals$}")
    }
}

const DOT: u32 = 4;

fn draw<DB: DrawingBackend>(figure: &Figure, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let title = match figure {
        Figure::Scatter { title, .. }
        | Figure::Heat { title, .. }
        | Figure::Coloured { title, .. } => title,
    };
    let body = root
        .margin(8, 0, 0, 0)
        .titled(title, (FONT, 26).into_font().style(FontStyle::Bold))
        .map_err(err)?;
    match figure {
        Figure::Scatter { panels, .. } => {
            let cols = panels.len().clamp(1, 3);
            let rows = panels.len().div_ceil(3).max(1);
            let areas = body.split_evenly((rows, cols));
            for (panel, area) in panels.iter().zip(&areas) {
                let (x0, x1) = range(panel.points.iter().map(|p| p.0), 0.05);
                let (y0, y1) = range(panel.points.iter().map(|p| p.1), 0.08);
                let mut chart = chart(area, (x0, x1), (y0, y1))?;
                mesh(
                    &mut chart,
                    &panel.x_label,
                    &panel.y_label,
                    (x1 - x0, y1 - y0),
                )?;
                chart
                    .draw_series(
                        panel
                            .points
                            .iter()
                            .map(|&p| Circle::new(p, DOT, RGBColor(0, 84, 166).filled())),
                    )
                    .map_err(err)?;
            }
        }
        Figure::Heat {
            x_label,
            y_label,
            xs,
            ys,
            cells,
            ..
        } => {
            let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 * 84 / 100);
            let (lo, hi) = range(cells.iter().flatten().copied(), 0.0);
            let xb = bounds(xs);
            let yb = bounds(ys);
            let (x0, x1) = (xb[0], xb[xs.len()]);
            let (y0, y1) = (yb[0], yb[ys.len()]);
            let mut chart = chart(&main, (x0, x1), (y0, y1))?;
            mesh(&mut chart, x_label, y_label, (x1 - x0, y1 - y0))?;
            chart
                .draw_series(cells.iter().enumerate().filter_map(|(k, c)| {
                    let (i, j) = (k % xs.len(), k / xs.len());
                    c.map(|v| {
                        Rectangle::new(
                            [(xb[i], yb[j]), (xb[i + 1], yb[j + 1])],
                            colour(v, lo, hi).filled(),
                        )
                    })
                }))
                .map_err(err)?;
            colour_bar(&bar, (lo, hi), "")?;
        }
        Figure::Coloured {
            x_label,
            y_label,
            c_label,
            points,
            ..
        } => {
            let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 * 80 / 100);
            let (lo, hi) = range(points.iter().map(|p| p.2), 0.0);
            let (x0, x1) = range(points.iter().map(|p| p.0), 0.05);
            let (y0, y1) = range(points.iter().map(|p| p.1), 0.08);
            let mut chart = chart(&main, (x0, x1), (y0, y1))?;
            mesh(&mut chart, x_label, y_label, (x1 - x0, y1 - y0))?;
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|&(x, y, c)| Circle::new((x, y), DOT + 2, colour(c, lo, hi).filled())),
                )
                .map_err(err)?;
            colour_bar(&bar, (lo, hi), c_label)?;
        }
    }
    Ok(())
}

/// Cell boundaries of grid values: midpoints, half a step beyond the ends.
fn bounds(values: &[f64]) -> Vec<f64> {
    match values {
        [] => vec![0.0, 1.0],
        [v] => {
            let d = if *v == 0.0 { 0.5 } else { v.abs() * 0.05 };
            vec![v - d, v + d]
        }
        _ => {
            let n = values.len();
            let mut b = Vec::with_capacity(n + 1);
            b.push(values[0] - (values[1] - values[0]) / 2.0);
            for w in values.windows(2) {
                b.push((w[0] + w[1]) / 2.0);
            }
            b.push(values[n - 1] + (values[n - 1] - values[n - 2]) / 2.0);
            b
        }
    }
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn chart<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    ChartBuilder::on(area)
        .margin(14)
        .x_label_area_size(56)
        .y_label_area_size(100)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())
}

fn mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x_label: &str,
    y_label: &str,
    (x_span, y_span): (f64, f64),
) -> Result<(), String> {
    let x_fmt = move |v: &f64| tick(*v, x_span);
    let y_fmt = move |v: &f64| tick(*v, y_span);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .max_light_lines(4)
        .draw()
        .map_err(|e| e.to_string())
}

/// A vertical colour bar from `lo` (bottom) to `hi` (top).
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
) -> Result<(), String> {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        range([lo].into_iter(), 0.0)
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(14)
        .margin_bottom(70)
        .margin_right(12)
        .y_label_area_size(if label.is_empty() { 90 } else { 110 })
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(|e| e.to_string())?;
    let span = hi - lo;
    let fmt = move |v: &f64| tick(*v, span);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_labels(8)
        .y_label_formatter(&fmt)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(|e| e.to_string())?;
    let steps = 100;
    chart
        .draw_series((0..steps).map(|k| {
            let a = lo + span * k as f64 / steps as f64;
            let b = lo + span * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], colour((a + b) / 2.0, lo, hi).filled())
        }))
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns(names: &[(&str, Kind)]) -> Vec<Column> {
        names
            .iter()
            .map(|(n, k)| Column {
                name: n.to_string(),
                kind: *k,
            })
            .collect()
    }

    fn cols() -> Vec<Column> {
        columns(&[
            ("run", Kind::Int),
            ("a", Kind::Float),
            ("b", Kind::Float),
            ("status", Kind::Text),
            ("error", Kind::Text),
            ("steps", Kind::Int),
            ("s1_shift_time_s", Kind::Float),
            ("s1_peak_jerk_m_s3", Kind::Float),
            ("s1_energy_X_J", Kind::Float),
            ("s1_energy_Y_J", Kind::Float),
            ("s1_peak_temperature_X_K", Kind::Float),
        ])
    }

    fn rows() -> Vec<Row> {
        let mut rows = Vec::new();
        for i in 0..3 {
            for j in 0..2 {
                let run = (i * 2 + j) as i64;
                let failed = run == 4;
                let f = |v: f64| Value::Float((!failed).then_some(v));
                rows.push(Row {
                    values: vec![
                        Value::Int(run),
                        Value::Float(Some(0.1 * (i + 1) as f64)),
                        Value::Float(Some(j as f64)),
                        Value::Text(if failed { "failed" } else { "ok" }.into()),
                        Value::Text(String::new()),
                        Value::Int(100),
                        f(0.5 + 0.1 * i as f64),
                        f(10.0 - j as f64),
                        f(100.0),
                        f(2000.0 + run as f64),
                        Value::Float(None),
                    ],
                });
            }
        }
        rows
    }

    #[test]
    fn a_full_grid_gets_heat_maps_and_all_null_metrics_are_noted() {
        let varied = ["a".to_string(), "b".to_string()];
        let (stems, notes) = sweep_figure_stems(&cols(), &rows(), &varied, Some(&[3, 2]));
        assert_eq!(
            stems,
            [
                "fig-s1_shift_time_s",
                "fig-s1_peak_jerk_m_s3",
                "fig-s1_energy_X_J",
                "fig-s1_energy_Y_J",
                "fig-tradeoff-s1"
            ]
        );
        assert_eq!(notes.len(), 1);
        assert!(notes[0].contains("s1_peak_temperature_X_K") && notes[0].contains("null"));
        let (figures, _) = build(&cols(), &rows(), &varied, Some(&[3, 2]));
        let Figure::Heat { xs, ys, cells, .. } = &figures[0] else {
            panic!("a heat map")
        };
        assert_eq!(xs, &[0.1, 0.2, 0.30000000000000004]);
        assert_eq!(ys, &[0.0, 1.0]);
        // Run 4 (a = 0.3, b = 0) failed: its cell is blank.
        assert_eq!(cells[2], None);
        assert_eq!(cells[0], Some(0.5));
        assert_eq!(cells[5], Some(0.7));
        // The trade-off uses Y, the element with the larger energy, and
        // leaves out the failed run.
        let Figure::Coloured {
            y_label, points, ..
        } = &figures[4]
        else {
            panic!("the trade-off")
        };
        assert_eq!(y_label, "s1_energy_Y_J");
        assert_eq!(points.len(), 5);
        assert!(points.contains(&(0.5, 2001.0, 9.0)));
    }

    #[test]
    fn other_sweeps_get_scatter_panels_per_varied_quantity() {
        let varied = ["a".to_string(), "b".to_string()];
        let (figures, _) = build(&cols(), &rows(), &varied, None);
        let Figure::Scatter { panels, .. } = &figures[0] else {
            panic!("a scatter plot")
        };
        assert_eq!(panels.len(), 2);
        assert_eq!(panels[0].x_label, "a");
        assert_eq!(panels[1].x_label, "b");
        assert_eq!(panels[0].points.len(), 5);
    }

    #[test]
    fn without_shift_metrics_the_tradeoff_is_noted() {
        let c = columns(&[("run", Kind::Int), ("a", Kind::Float), ("m", Kind::Float)]);
        let r = vec![Row {
            values: vec![
                Value::Int(0),
                Value::Float(Some(1.0)),
                Value::Float(Some(2.0)),
            ],
        }];
        let (stems, notes) = sweep_figure_stems(&c, &r, &["a".to_string()], Some(&[1]));
        assert_eq!(stems, ["fig-m"]);
        assert!(notes.iter().any(|n| n.contains("trade-off")), "{notes:?}");
    }

    #[test]
    fn figures_are_written_and_stale_ones_removed() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join("fig-old.png"), "x").unwrap();
        fs::write(dir.path().join("keep.png"), "x").unwrap();
        let varied = ["a".to_string(), "b".to_string()];
        let out = sweep_figures(&cols(), &rows(), &varied, Some(&[3, 2]), dir.path()).unwrap();
        assert_eq!(out.files.len(), 10);
        for f in &out.files {
            let bytes = fs::read(f).unwrap();
            assert!(
                bytes.len() > 1000,
                "{} is {} bytes",
                f.display(),
                bytes.len()
            );
        }
        assert!(!dir.path().join("fig-old.png").exists());
        assert!(dir.path().join("keep.png").exists());
        let leftovers: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn colours_and_bounds() {
        assert_eq!(colour(0.0, 0.0, 1.0), RGBColor(68, 1, 84));
        assert_eq!(colour(1.0, 0.0, 1.0), RGBColor(254, 232, 37));
        assert_eq!(colour(5.0, 0.0, 1.0), RGBColor(254, 232, 37));
        assert_eq!(bounds(&[1.0, 2.0, 4.0]), vec![0.5, 1.5, 3.0, 5.0]);
    }
}
