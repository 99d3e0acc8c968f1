//! Figures of simulation results in the style of the paper's Figs. 2 and 3:
//! multi-panel plots over time, with axis labels and units, a title and a
//! legend where a panel has several curves, written as PNG and SVG.
//!
//! [`scenario_figures`] picks the figure by the scenario's name:
//!
//! | scenario | file stem | panels |
//! |---|---|---|
//! | `take-off` | `take-off` | (a) FC1 pressure, (b) FC1 friction coefficient, (c) FC1 friction torque, (d) input, output × u₁ and FC1 part speeds — paper Fig. 2 |
//! | `shift-4-5` | `shift-4-5` | (a) vehicle velocity, (b) input and output speeds, (c) input and output power, (d) FC1/FC2 pressures, (e)–(h) powers at the sun, carrier and ring of EG1…EG4 — paper Fig. 3 |
//! | `full-throttle` | `full-throttle` | (a) engine speed, (b) gear, (c) vehicle velocity |
//! | anything else | the scenario's name (made file-safe) | (a) input and output speeds, (b) vehicle velocity |
//!
//! Every figure is written as `<stem>.png` and `<stem>.svg`. Columns are
//! converted to display units by their [`Column::unit`]: SI (`Pa`, `rad/s`,
//! `m/s`, `W`) to `bar`, `rpm`, `km/h`, `kW`; a column already in the display
//! unit is used as it is.
//!
//! # Fonts
//!
//! PNG text is rasterised by plotters' pure-Rust `ab_glyph` backend with
//! DejaVu Sans embedded from the `dejavu` crate (the DejaVu fonts' free
//! licence, the crate MIT/Apache-2.0), registered as plotters'
//! `sans-serif` family the first time a figure is drawn. No system fonts,
//! fontconfig or FreeType are needed, so figures render the same on any
//! machine that builds with cargo alone. SVG files carry their text as
//! `<text font-family="sans-serif">` (laid out with the same font metrics);
//! the viewer supplies the face.
//!
//! Long series are reduced to at most [`MAX_POINTS`] points per curve (and
//! to two points per pixel column of the panel) by keeping the minimum and
//! the maximum of each bucket of samples, so peaks and stick-slip
//! oscillations survive while the SVGs stay small.

use crate::sim::{Column, Results};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::f64::consts::PI;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Most points drawn for one curve.
pub const MAX_POINTS: usize = 4000;

/// Kinematic ratio of the nine-speed gearbox's 1st gear, used if the model
/// cannot be analysed (it always can: this is only a fallback).
const U1_FALLBACK: f64 = 5.597;

const FONT: &str = "sans-serif";

/// Writes the figures of a run into `dir` (which must exist) as PNG and SVG
/// and returns the paths written, PNG before SVG for each figure.
///
/// Which figure is drawn depends on `results.scenario` (see the [module
/// docs](self)). Everything a figure needs is checked before any file is
/// written: a missing column is an error naming the column and the figure
/// file. Each file is written under a temporary name in `dir` and renamed
/// when complete, so no half-written figure is left behind.
pub fn scenario_figures(results: &Results, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let figure = match results.scenario.as_str() {
        "take-off" => take_off(results),
        "shift-4-5" => shift_4_5(results),
        "full-throttle" => full_throttle(results),
        other => generic(results, &file_stem(other)),
    }
    .map_err(|e| {
        let stem = figure_stem(&results.scenario);
        format!("{}: {e}", dir.join(format!("{stem}.png")).display())
    })?;
    fonts()?;
    let png = dir.join(format!("{}.png", figure.stem));
    let svg = dir.join(format!("{}.svg", figure.stem));
    write_png(&figure, &png)?;
    write_svg(&figure, &svg)?;
    Ok(vec![png, svg])
}

fn figure_stem(scenario: &str) -> String {
    match scenario {
        "take-off" | "shift-4-5" | "full-throttle" => scenario.to_string(),
        other => file_stem(other),
    }
}

/// A scenario name made safe as a file name.
fn file_stem(name: &str) -> String {
    let stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.is_empty() {
        "results".to_string()
    } else {
        stem
    }
}

/// Registers DejaVu Sans as plotters' `sans-serif` family (once).
fn fonts() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for (style, bytes) in [
                (FontStyle::Normal, dejavu::sans::regular()),
                (FontStyle::Bold, dejavu::sans::bold()),
            ] {
                plotters::style::register_font(FONT, style, bytes)
                    .map_err(|_| "the embedded DejaVu Sans font cannot be loaded".to_string())?;
            }
            Ok(())
        })
        .clone()
}

// ---------------------------------------------------------------------------
// What a figure shows.

/// A figure: panels in a grid, row by row.
struct Figure {
    stem: String,
    title: String,
    rows: usize,
    cols: usize,
    size: (u32, u32),
    t: Vec<f64>,
    panels: Vec<Panel>,
}

struct Panel {
    caption: String,
    y_label: String,
    curves: Vec<Curve>,
    /// Integer y ticks (the gear).
    integer_y: bool,
}

struct Curve {
    label: String,
    /// Points (t, y) as drawn (after unit conversion; reduced later).
    points: Vec<(f64, f64)>,
}

#[derive(Clone, Copy)]
enum Quantity {
    /// Pa → bar.
    Pressure,
    /// rad/s → rpm.
    Speed,
    /// m/s → km/h.
    Velocity,
    /// W → kW.
    Power,
    /// As stored (N·m, –).
    Plain,
}

impl Quantity {
    fn factor(self, unit: &str) -> f64 {
        let unit = unit.trim();
        match self {
            Quantity::Pressure if unit.eq_ignore_ascii_case("bar") => 1.0,
            Quantity::Pressure if unit.eq_ignore_ascii_case("kPa") => 1e-2,
            Quantity::Pressure => 1e-5,
            Quantity::Speed if unit.eq_ignore_ascii_case("rpm") => 1.0,
            Quantity::Speed => 60.0 / (2.0 * PI),
            Quantity::Velocity if unit.eq_ignore_ascii_case("km/h") => 1.0,
            Quantity::Velocity => 3.6,
            Quantity::Power if unit.eq_ignore_ascii_case("kW") => 1.0,
            Quantity::Power => 1e-3,
            Quantity::Plain => 1.0,
        }
    }
}

/// Column look-up with unit conversion and errors that name the column.
struct Source<'a> {
    results: &'a Results,
}

impl<'a> Source<'a> {
    fn new(results: &'a Results) -> Result<Self, String> {
        let n = results.len();
        if n == 0 {
            return Err(format!(
                "the results of scenario `{}` have no samples",
                results.scenario
            ));
        }
        if results.columns.len() != results.data.len() {
            return Err(format!(
                "the results have {} columns but {} data series",
                results.columns.len(),
                results.data.len()
            ));
        }
        Ok(Source { results })
    }

    fn time(&self) -> &'a [f64] {
        self.results.time()
    }

    fn column(&self, name: &str) -> Option<(&'a Column, &'a [f64])> {
        let i = self.results.columns.iter().position(|c| c.name == name)?;
        Some((&self.results.columns[i], self.results.data[i].as_slice()))
    }

    /// The samples of `name` in display units.
    fn get(&self, name: &str, q: Quantity) -> Result<Vec<f64>, String> {
        let (col, values) = self.column(name).ok_or_else(|| {
            format!(
                "the results of scenario `{}` have no column `{name}`",
                self.results.scenario
            )
        })?;
        if values.len() != self.time().len() {
            return Err(format!(
                "column `{name}` has {} samples, the time column {}",
                values.len(),
                self.time().len()
            ));
        }
        let k = q.factor(&col.unit);
        Ok(values.iter().map(|v| v * k).collect())
    }

    fn curve(&self, label: &str, name: &str, q: Quantity) -> Result<Curve, String> {
        let y = self.get(name, q)?;
        Ok(self.curve_of(label, y))
    }

    fn curve_of(&self, label: &str, y: Vec<f64>) -> Curve {
        Curve {
            label: label.to_string(),
            points: self.time().iter().copied().zip(y).collect(),
        }
    }
}

fn panel(caption: &str, y_label: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        caption: caption.to_string(),
        y_label: y_label.to_string(),
        curves,
        integer_y: false,
    }
}

/// The kinematic ratio of the nine-speed gearbox's 1st gear.
fn first_gear_ratio() -> f64 {
    static U1: OnceLock<f64> = OnceLock::new();
    *U1.get_or_init(|| {
        crate::compiler::compile_str(crate::models::NINE_SPEED_SOURCE)
            .ok()
            .and_then(|compiled| {
                crate::compiler::analysis::kinematics::ratio_table(&compiled.topology, false)
                    .into_iter()
                    .find(|g| g.name == "1")
                    .and_then(|g| g.ratio)
            })
            .filter(|u| u.is_finite() && *u != 0.0)
            .unwrap_or(U1_FALLBACK)
    })
}

/// Paper Fig. 2: take-off in 1st gear with FC1 engaging.
fn take_off(results: &Results) -> Result<Figure, String> {
    let src = Source::new(results)?;
    let u1 = first_gear_ratio();
    let output = src.get("omega_c3b4", Quantity::Speed)?;
    let b2 = src.curve("FC1 rotating part (b2)", "omega_b2", Quantity::Speed)?;
    let housing = src.curve_of("FC1 housing side", vec![0.0; src.time().len()]);
    Ok(Figure {
        stem: "take-off".into(),
        title: format!("Take-off in 1st gear, FC1 engaging — {}", results.model),
        rows: 2,
        cols: 2,
        size: (1600, 1100),
        t: src.time().to_vec(),
        panels: vec![
            panel(
                "(a) FC1 pressure",
                "Pressure p [bar]",
                vec![src.curve("FC1", "p_FC1", Quantity::Pressure)?],
            ),
            panel(
                "(b) FC1 friction coefficient",
                "Friction coefficient μ [–]",
                vec![src.curve("FC1", "mu_FC1", Quantity::Plain)?],
            ),
            panel(
                "(c) FC1 friction torque",
                "Torque T [N·m]",
                vec![src.curve("FC1", "T_FC1", Quantity::Plain)?],
            ),
            panel(
                "(d) Speeds",
                "Speed n [rpm]",
                vec![
                    src.curve("input", "omega_in", Quantity::Speed)?,
                    src.curve_of(
                        &format!("output × u1 (u1 = {u1:.3})"),
                        output.into_iter().map(|w| w * u1).collect(),
                    ),
                    b2,
                    housing,
                ],
            ),
        ],
    })
}

/// Paper Fig. 3: the 4th → 5th power-on upshift.
fn shift_4_5(results: &Results) -> Result<Figure, String> {
    let src = Source::new(results)?;
    let shaft_1 = src.get("P_shaft_1", Quantity::Power)?;
    let shaft_2 = src.get("P_shaft_2", Quantity::Power)?;
    let output: Vec<f64> = shaft_1.iter().zip(&shaft_2).map(|(a, b)| a + b).collect();
    let mut panels = vec![
        panel(
            "(a) Vehicle velocity",
            "Velocity v [km/h]",
            vec![src.curve("vehicle", "v_vehicle", Quantity::Velocity)?],
        ),
        panel(
            "(b) Input and output speeds",
            "Speed n [rpm]",
            vec![
                src.curve("input", "omega_in", Quantity::Speed)?,
                src.curve("output", "omega_c3b4", Quantity::Speed)?,
            ],
        ),
        panel(
            "(c) Input and output power",
            "Power P [kW]",
            vec![
                src.curve("input", "P_in", Quantity::Power)?,
                src.curve_of("output (shafts 1 + 2)", output),
            ],
        ),
        panel(
            "(d) Clutch pressures",
            "Pressure p [bar]",
            vec![
                src.curve("FC1", "p_FC1", Quantity::Pressure)?,
                src.curve("FC2", "p_FC2", Quantity::Pressure)?,
            ],
        ),
    ];
    for (i, letter) in ["e", "f", "g", "h"].iter().enumerate() {
        let set = i + 1;
        panels.push(panel(
            &format!("({letter}) Powers at the elements of EG{set}"),
            "Power P [kW]",
            vec![
                src.curve(
                    &format!("sun a{set}"),
                    &format!("P_a{set}"),
                    Quantity::Power,
                )?,
                src.curve(
                    &format!("carrier b{set}"),
                    &format!("P_b{set}"),
                    Quantity::Power,
                )?,
                src.curve(
                    &format!("ring c{set}"),
                    &format!("P_c{set}"),
                    Quantity::Power,
                )?,
            ],
        ));
    }
    Ok(Figure {
        stem: "shift-4-5".into(),
        title: format!("Shift from 4th to 5th gear — {}", results.model),
        rows: 4,
        cols: 2,
        size: (1600, 2000),
        t: src.time().to_vec(),
        panels,
    })
}

/// The gear as a number: `R` is −1, `N` 0, a numeric name itself.
fn gear_number(name: &str) -> Option<f64> {
    let name = name.trim();
    match name {
        "R" | "r" => Some(-1.0),
        "N" | "n" => Some(0.0),
        _ => name.parse::<f64>().ok().filter(|g| g.is_finite()),
    }
}

/// The gear over time as the corners of a step line.
fn gear_steps(src: &Source<'_>) -> Result<Vec<(f64, f64)>, String> {
    let t = src.time();
    let t_end = t[t.len() - 1];
    let mut changes: Vec<(f64, f64)> = Vec::new();
    if src.column("gear").is_some() {
        let gear = src.get("gear", Quantity::Plain)?;
        for (&ti, &g) in t.iter().zip(&gear) {
            if g.is_finite() && changes.last().is_none_or(|&(_, last)| last != g) {
                changes.push((ti, g));
            }
        }
    } else {
        for e in src.results.events_of("gear") {
            if let Some(g) = gear_number(&e.subject) {
                changes.push((e.t, g));
            }
        }
        if changes.is_empty() {
            return Err(format!(
                "the results of scenario `{}` have no column `gear` and no `gear` events",
                src.results.scenario
            ));
        }
    }
    let mut steps = Vec::with_capacity(2 * changes.len() + 1);
    for (k, &(ti, g)) in changes.iter().enumerate() {
        if k > 0 {
            steps.push((ti, changes[k - 1].1));
        }
        steps.push((ti, g));
    }
    if let Some(&(ti, g)) = steps.last()
        && ti < t_end
    {
        steps.push((t_end, g));
    }
    Ok(steps)
}

/// The full-throttle run through the gears.
fn full_throttle(results: &Results) -> Result<Figure, String> {
    let src = Source::new(results)?;
    let gear = gear_steps(&src)?;
    Ok(Figure {
        stem: "full-throttle".into(),
        title: format!("Full-throttle run — {}", results.model),
        rows: 3,
        cols: 1,
        size: (1400, 1400),
        t: src.time().to_vec(),
        panels: vec![
            panel(
                "(a) Engine speed",
                "Speed n [rpm]",
                vec![src.curve("engine", "omega_in", Quantity::Speed)?],
            ),
            Panel {
                integer_y: true,
                ..panel(
                    "(b) Gear",
                    "Gear [–]",
                    vec![Curve {
                        label: "gear".into(),
                        points: gear,
                    }],
                )
            },
            panel(
                "(c) Vehicle velocity",
                "Velocity v [km/h]",
                vec![src.curve("vehicle", "v_vehicle", Quantity::Velocity)?],
            ),
        ],
    })
}

/// Any other scenario: speeds and vehicle velocity.
fn generic(results: &Results, stem: &str) -> Result<Figure, String> {
    let src = Source::new(results)?;
    let mut speeds = vec![src.curve("input", "omega_in", Quantity::Speed)?];
    if src.column("omega_c3b4").is_some() {
        speeds.push(src.curve("output", "omega_c3b4", Quantity::Speed)?);
    }
    Ok(Figure {
        stem: stem.to_string(),
        title: format!("Scenario {} — {}", results.scenario, results.model),
        rows: 2,
        cols: 1,
        size: (1400, 1000),
        t: src.time().to_vec(),
        panels: vec![
            panel("(a) Input and output speeds", "Speed n [rpm]", speeds),
            panel(
                "(b) Vehicle velocity",
                "Velocity v [km/h]",
                vec![src.curve("vehicle", "v_vehicle", Quantity::Velocity)?],
            ),
        ],
    })
}

// ---------------------------------------------------------------------------
// Drawing.

/// Curve colours: distinguishable, also in grey print.
const PALETTE: [RGBColor; 5] = [
    RGBColor(0, 84, 166),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(60, 60, 60),
];

fn write_png(figure: &Figure, path: &Path) -> Result<(), String> {
    // The bitmap encoder picks the format by extension: keep `.png` last.
    let tmp = temp_path(path, "png");
    let result = (|| {
        let root = BitMapBackend::new(&tmp, figure.size).into_drawing_area();
        draw(figure, &root)?;
        root.present().map_err(|e| e.to_string())
    })();
    finish(result, &tmp, path)
}

fn write_svg(figure: &Figure, path: &Path) -> Result<(), String> {
    let tmp = temp_path(path, "svg");
    let mut text = String::new();
    let result = (|| {
        {
            let root = SVGBackend::with_string(&mut text, figure.size).into_drawing_area();
            draw(figure, &root)?;
            root.present().map_err(|e| e.to_string())?;
        }
        fs::write(&tmp, &text).map_err(|e| e.to_string())
    })();
    finish(result, &tmp, path)
}

fn temp_path(path: &Path, ext: &str) -> PathBuf {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp.{ext}", std::process::id()))
}

fn finish(result: Result<(), String>, tmp: &Path, path: &Path) -> Result<(), String> {
    let result = result.and_then(|()| fs::rename(tmp, path).map_err(|e| e.to_string()));
    if let Err(e) = result {
        let _ = fs::remove_file(tmp);
        return Err(format!("{}: cannot write the figure: {e}", path.display()));
    }
    Ok(())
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
    let legend = (curves.len() > 1).then(|| {
        let longest = curves
            .iter()
            .map(|(l, _)| l.chars().count())
            .max()
            .unwrap_or(0);
        let box_w = ((longest as f64 * 9.5 + 56.0) / plot_w as f64).min(1.0);
        let box_h = ((curves.len() as f64 * 22.0 + 18.0) / plot_h as f64).min(0.6);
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

    for (i, (label, points)) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let style = color.stroke_width(2);
        let mut segments = finite_segments(points);
        if segments.is_empty() {
            segments.push(Vec::new());
        }
        for (k, segment) in segments.into_iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(segment, style))
                .map_err(err)?;
            if k == 0 {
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

fn gear_name(g: f64) -> String {
    match g as i64 {
        -1 => "R".into(),
        0 => "N".into(),
        n => n.to_string(),
    }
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

    #[test]
    fn first_gear_ratio_is_the_papers() {
        assert!((first_gear_ratio() - 5.597).abs() < 0.01);
    }
}
