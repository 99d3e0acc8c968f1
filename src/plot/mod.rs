//! Figures of simulation results in the style of the paper's Figs. 2 and 3:
//! multi-panel plots over time, with axis labels and units, a title and a
//! legend where a panel has several curves, written as PNG and SVG — for
//! any gearbox.
//!
//! Every figure reads its columns through [`Results::layout`] (the
//! [`Layout`](crate::sim::Layout) the simulator builds from the model's
//! description), never by a column's name, so the same code plots every
//! model. The members too come from the layout, not from the samples: a
//! shift element's two sides ([`ElementColumns::from`], `None` for a
//! brake's housing, and [`ElementColumns::to`]) and the member on each
//! gear-set port ([`GearSetColumns::members`]), each with its speed
//! column. So two members that turn at the same speed (both sides of a
//! locked clutch, two ports of a gear set in direct drive) are still told
//! apart, and every gear-set curve names its member (`carrier (b3c4)`).
//!
//! [`ElementColumns::from`]: crate::sim::ElementColumns::from
//! [`ElementColumns::to`]: crate::sim::ElementColumns::to
//! [`GearSetColumns::members`]: crate::sim::GearSetColumns::members
//!
//! [`scenario_figures`] picks the figures by the scenario's name (the
//! letters of the panels are given in order, so a panel that does not
//! apply shifts the later letters):
//!
//! | scenario | files | panels |
//! |---|---|---|
//! | `take-off` | `take-off` | paper Fig. 2, for the element that engages (the first `lock` event's element, else the one whose pressure rises most): (a) its pressure, (b) its friction coefficient, (c) its friction torque, (d) input speed, output speed × the ratio of the gear the run ends in (`uG` from [`Layout::gear_ratios`](crate::sim::Layout::gear_ratios), else the gear within 2 % of the measured ω_in/ω_out at the end, else that measured ratio), and the speeds of the element's two members from the layout (a brake: its rotating `to` member and the housing side, 0) |
//! | `shift-A-B` (`shift-4-5`) | `shift-A-B` | paper Fig. 3: vehicle velocity (if the load is a vehicle); input and output speeds; input power (engine torque × ω_in, if there is an engine) and output power (what the gear-set ports the layout puts on the output member deliver to it); the pressures of the off-going and on-coming elements (whose commanded pressure falls or rises); the powers at the sun, carrier and ring of every gear set |
//! | `full-throttle` | `full-throttle` | (a) engine (input) speed, (b) gear, (c) vehicle velocity — the output speed if the load is not a vehicle |
//! | anything else | the scenario's name (made file-safe) | input and output speeds; gear (if the run has a gear: a `gear` column not all NaN, or `gear` events); vehicle velocity (only if the load is a vehicle); for each group of at most four shift elements: commanded (pale) and actual pressures, slip, friction coefficient, friction torque; for each gear set: the powers at its sun, carrier and ring, each named by its member. At most eight panels make one figure; a model with more gets three: `<stem>` (speeds, gear, velocity), `<stem>-elements`, `<stem>-gearsets` |
//!
//! Every figure is written as `<stem>.png` and `<stem>.svg`; [`figure_panels`]
//! says which figures and panels a run gets without drawing them.
//!
//! # Brakes
//!
//! A brake's slip is 0 − ω (its housing side stands still), so its slip,
//! friction coefficient and friction torque are negative while the braked
//! member turns forward. The figures keep that sign, as the paper's Fig. 2
//! does, and say so: a panel showing a brake has `, brake: 0 − ω` on its
//! y axis, and in a panel with several elements the brake's legend entry
//! reads `FC1 (brake)`.
//!
//! # Units and errors
//!
//! Columns are converted to display units by their
//! [`Column::unit`](crate::sim::Column::unit): SI (`Pa`, `rad/s`, `m/s`, `W`)
//! to `bar`, `rpm`, `km/h`, `kW`; a column already in the display unit is
//! used as it is. A layout that points at column 0 (the time), past the
//! last column, or at a column whose unit is not that of the quantity (a
//! speed column for a pressure, a torque column for a member's speed),
//! that gives a brake a `from` member or a clutch none, or that lacks what
//! a figure needs (no shift element for the take-off, no gear set for a
//! shift), is an error naming the figure file and the quantity — found
//! before any file is written. The member columns are checked for every
//! element and gear set a figure shows (the take-off: the engaging
//! element; a shift: the gear sets; the generic figures: all of them).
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
//! The figures of a sweep's rows (metrics against the varied quantities,
//! heat maps over a 2-D grid, the shift-calibration trade-off) are in
//! [`sweep`].
//!
//! Long series are reduced to at most [`MAX_POINTS`] points per curve (and
//! to two points per pixel column of the panel) by keeping the minimum and
//! the maximum of each bucket of samples, so peaks and stick-slip
//! oscillations survive while the SVGs stay small.

mod draw;
mod figures;
pub mod sweep;

pub use draw::MAX_POINTS;

use crate::sim::Results;
use figures::{Figure, Source};
use plotters::prelude::FontStyle;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT: &str = "sans-serif";

/// What a figure shows, without its samples: for checking which figures
/// and panels a run gets before (or instead of) drawing them.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOutline {
    /// File stem: the figure is written as `<stem>.png` and `<stem>.svg`.
    pub stem: String,
    /// Title above the panels.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<PanelOutline>,
}

/// One panel of a [`FigureOutline`].
#[derive(Clone, Debug, PartialEq)]
pub struct PanelOutline {
    /// Caption with its letter, `(a) Input and output speeds`.
    pub caption: String,
    /// Y-axis label with its unit.
    pub y_label: String,
    /// The curves' labels, in drawing order (faint curves, such as the
    /// commanded pressures, included).
    pub curves: Vec<String>,
}

/// Writes the figures of a run into `dir` (which must exist) as PNG and SVG
/// and returns the paths written, PNG before SVG for each figure, figures
/// in the order of [`figure_panels`].
///
/// Which figures are drawn depends on `results.scenario` (see the [module
/// docs](self)). Everything the figures need is checked before any file is
/// written: a broken layout is an error naming the figure file and the
/// quantity. Every file is first rendered under a temporary name in `dir`;
/// only when all are complete are they renamed, so a failed call leaves no
/// figure, half-written or not, behind.
pub fn scenario_figures(results: &Results, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let figures =
        build(results).map_err(|f| format!("{}: {}", dir.join(&f.file).display(), f.message))?;
    fonts()?;
    let mut rendered: Vec<(PathBuf, PathBuf)> = Vec::with_capacity(2 * figures.len());
    let mut result = Ok(());
    'render: for figure in &figures {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", figure.stem));
            let tmp = temp_path(&path, ext);
            let drawn = if ext == "png" {
                draw::render_png(figure, &tmp)
            } else {
                draw::render_svg(figure, &tmp)
            };
            rendered.push((tmp, path.clone()));
            if let Err(e) = drawn {
                result = Err(format!("{}: cannot write the figure: {e}", path.display()));
                break 'render;
            }
        }
    }
    if result.is_ok() {
        for (k, (tmp, path)) in rendered.iter().enumerate() {
            if let Err(e) = fs::rename(tmp, path) {
                result = Err(format!("{}: cannot write the figure: {e}", path.display()));
                // Already renamed figures of this call go too: all or none.
                for (_, done) in &rendered[..k] {
                    let _ = fs::remove_file(done);
                }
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
    Ok(rendered.into_iter().map(|(_, path)| path).collect())
}

/// The figures [`scenario_figures`] would draw for `results`, with their
/// panels' captions, axis labels and curve labels, computed from the
/// layout and the samples exactly as for drawing (so the same errors, with
/// the figure's file name, without a directory).
pub fn figure_panels(results: &Results) -> Result<Vec<FigureOutline>, String> {
    let figures = build(results).map_err(|f| format!("{}: {}", f.file, f.message))?;
    Ok(figures
        .iter()
        .map(|f| FigureOutline {
            stem: f.stem.clone(),
            title: f.title.clone(),
            panels: f
                .panels
                .iter()
                .map(|p| PanelOutline {
                    caption: p.caption.clone(),
                    y_label: p.y_label.clone(),
                    curves: p.curves.iter().map(|c| c.label.clone()).collect(),
                })
                .collect(),
        })
        .collect())
}

/// A figure that cannot be built: its file and what is wrong.
struct Failure {
    file: String,
    message: String,
}

fn at(file: &str) -> impl Fn(String) -> Failure + '_ {
    move |message| Failure {
        file: file.to_string(),
        message,
    }
}

/// The figures of a run (see the module docs for which).
fn build(results: &Results) -> Result<Vec<Figure>, Failure> {
    let scenario = results.scenario.as_str();
    let stem = figure_stem(scenario);
    let file = format!("{stem}.png");
    let src = Source::new(results).map_err(at(&file))?;
    let one = |f: Result<Figure, String>| f.map(|f| vec![f]).map_err(at(&file));
    match scenario {
        "take-off" => one(figures::take_off(&src, &stem)),
        "full-throttle" => one(figures::full_throttle(&src, &stem)),
        _ => match shift_gears(scenario) {
            Some(gears) => one(figures::shift(&src, &stem, Some(gears))),
            None => generic(&src, &stem),
        },
    }
}

/// The generic figures: one, or three when there are more panels than fit
/// (decided from the layout's counts, so each error names the file the
/// quantity would have been drawn in).
fn generic(src: &Source<'_>, stem: &str) -> Result<Vec<Figure>, Failure> {
    let layout = &src.results.layout;
    // The main panels always go to `<stem>.png`.
    let main = figures::main_panels(src).map_err(at(&format!("{stem}.png")))?;
    let elements = figures::PANELS_PER_ELEMENT_GROUP
        * layout.elements.len().div_ceil(figures::ELEMENTS_PER_PANEL);
    let sets = layout.gear_sets.len();
    let split = main.len() + elements + sets > figures::PANELS_PER_FIGURE;
    let file = |suffix: &str| {
        if split {
            format!("{stem}{suffix}.png")
        } else {
            format!("{stem}.png")
        }
    };
    let parts = figures::GenericParts {
        main,
        elements: figures::element_panels(src).map_err(at(&file("-elements")))?,
        gear_sets: figures::gear_set_panels(src).map_err(at(&file("-gearsets")))?,
    };
    Ok(figures::generic(src, stem, parts, split))
}

/// The gears of a `shift-A-B` scenario name (`shift-4-5` → `4`, `5`).
fn shift_gears(scenario: &str) -> Option<(&str, &str)> {
    let (from, to) = scenario.strip_prefix("shift-")?.split_once('-')?;
    let gear = |g: &str| !g.is_empty() && g.chars().all(|c| c.is_ascii_alphanumeric());
    (gear(from) && gear(to)).then_some((from, to))
}

fn figure_stem(scenario: &str) -> String {
    match scenario {
        "take-off" | "full-throttle" => scenario.to_string(),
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

fn temp_path(path: &Path, ext: &str) -> PathBuf {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp.{ext}", std::process::id()))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_scenarios_name_their_gears() {
        assert_eq!(shift_gears("shift-4-5"), Some(("4", "5")));
        assert_eq!(shift_gears("shift-2-R"), Some(("2", "R")));
        assert_eq!(shift_gears("shift-up"), None);
        assert_eq!(shift_gears("shift-4-"), None);
        assert_eq!(shift_gears("shift-4-5-6"), None);
        assert_eq!(shift_gears("take-off"), None);
    }

    #[test]
    fn stems_are_file_safe() {
        assert_eq!(file_stem("my run/1"), "my_run_1");
        assert_eq!(file_stem(""), "results");
    }
}
