//! `orrery simulate`: run a scenario on the built-in nine-speed vehicle and
//! write `results.csv`, `columns.json`, `summary.json` and the plots — all
//! or nothing (see [`output::Staging`]).

use super::to_json;
use crate::cli::CliError;
use crate::cli::args::SimulateArgs;
use crate::cli::model::{self, SIMULATED};
use crate::cli::output::{self, Staging};
use orrery::sim::scenario::BUILT_IN;
use orrery::sim::{Results, Scenario, simulate};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

const RESULTS: &str = "results.csv";
const COLUMNS: &str = "columns.json";
const SUMMARY: &str = "summary.json";

/// THE call site of the plot renderer, `orrery::plot::scenario_figures`
/// (src/plot.rs): renders the figures of a run into `dir` (here the staging
/// directory) and returns the files it wrote.
fn render_plots(results: &Results, dir: &Path) -> Result<Vec<PathBuf>, String> {
    orrery::plot::scenario_figures(results, dir)
}

/// The scenario named by `spec`: a TOML file (anything that looks like a
/// path), or a built-in scenario by name.
fn load_scenario(spec: &Path) -> Result<Scenario, CliError> {
    if model::looks_like_path(spec) {
        let text = model::read_text(spec)?;
        Scenario::from_toml(&spec.display().to_string(), &text)
            .map_err(|e| CliError::new(e.to_string()))
    } else {
        let name = spec.to_string_lossy();
        if !BUILT_IN.iter().any(|(n, _)| *n == name) {
            return Err(CliError::new(format!(
                "unknown scenario `{name}`: expected a path to a .toml file or a built-in scenario: {}",
                BUILT_IN
                    .iter()
                    .map(|(n, _)| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        Scenario::built_in(&name).map_err(|e| CliError::new(e.to_string()))
    }
}

/// `summary.json`.
#[derive(Serialize)]
struct Summary<'a> {
    scenario: &'a str,
    description: &'a str,
    model: &'a str,
    model_source: &'a str,
    duration_s: f64,
    samples: usize,
    columns: usize,
    events: &'a [orrery::sim::Event],
    stats: Stats,
    files: Vec<String>,
}

/// Integrator statistics plus the command's own wall time.
#[derive(Serialize)]
struct Stats {
    #[serde(flatten)]
    run: orrery::sim::RunStats,
    total_wall_time_s: f64,
}

/// A progress bar on a terminal, nothing otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(duration: f64) -> Progress {
        if !std::io::stderr().is_terminal() {
            return Progress { bar: None };
        }
        let bar = indicatif::ProgressBar::new((duration * 1000.0).max(1.0) as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] {msg} ({elapsed}, eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress { bar: Some(bar) }
    }

    fn update(&self, t: f64) {
        if let Some(bar) = &self.bar {
            if t.is_finite() && t >= 0.0 {
                bar.set_position((t * 1000.0) as u64);
                bar.set_message(format!("t = {t:.2} s"));
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs the command.
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let model = model::load(&args.model)?;
    if !model.is_simulated_model() {
        return Err(CliError::new(format!(
            "{}: only the built-in `{SIMULATED}` model can be simulated: simulation of other \
             models needs them compiled into the binary (a `.gear` file under models/, built \
             with its generated code); the analyses (equations, ratios, statics, powerflow) \
             work on any model",
            model.origin
        )));
    }
    let scenario = load_scenario(&args.scenario)?;
    let plots = !args.no_plots;
    // Fail on an unusable output directory before the (long) run.
    let mut staging = Staging::new(&args.out, &[RESULTS, COLUMNS, SUMMARY])?;

    let progress = Progress::new(scenario.duration);
    let result = simulate(&scenario, &mut |t| progress.update(t));
    progress.finish();
    let results = result.map_err(|e| CliError::new(format!("simulation failed: {e}")))?;

    staging.write(RESULTS, |w| {
        results
            .write_csv(&mut *w)
            .map_err(|e| std::io::Error::other(e.to_string()))
    })?;
    let columns = to_json(&results.columns)?;
    staging.write(COLUMNS, |w| w.write_all(columns.as_bytes()))?;
    let mut files = vec![
        RESULTS.to_string(),
        COLUMNS.to_string(),
        SUMMARY.to_string(),
    ];
    if plots {
        let paths = render_plots(&results, staging.scratch()).map_err(|e| {
            CliError::new(format!(
                "cannot render the plots ({e}); nothing was written (--no-plots skips them)"
            ))
        })?;
        for p in &paths {
            files.push(staging.adopt(p)?.display().to_string());
        }
    }
    let summary = Summary {
        scenario: &scenario.name,
        description: &scenario.description,
        model: SIMULATED,
        model_source: &model.origin,
        duration_s: scenario.duration,
        samples: results.len(),
        columns: results.columns.len(),
        events: &results.events,
        stats: Stats {
            run: results.stats,
            total_wall_time_s: started.elapsed().as_secs_f64(),
        },
        files,
    };
    let summary_text = to_json(&summary)?;
    staging.write(SUMMARY, |w| w.write_all(summary_text.as_bytes()))?;
    let written = staging.commit()?;

    let mut report = format!(
        "scenario `{}` on `{SIMULATED}`: {} samples of {} columns, {} events, {} steps ({} rejected) in {:.2} s\n",
        scenario.name,
        results.len(),
        results.columns.len(),
        results.events.len(),
        results.stats.steps,
        results.stats.rejected,
        results.stats.wall_time_s,
    );
    for e in &results.events {
        let what = if e.detail.is_empty() {
            format!("{} {}", e.kind, e.subject)
        } else {
            e.detail.clone()
        };
        report.push_str(&format!("  {:>8.3} s  {what}\n", e.t));
    }
    for p in &written {
        report.push_str(&format!("wrote {}\n", p.display()));
    }
    output::stdout(&report)
}
