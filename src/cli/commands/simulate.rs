//! `orrery simulate`: run a scenario on any model — a built-in model as
//! generated code, any `.gear` file through the interpreter — and write
//! `results.csv`, `columns.json`, `summary.json` (with the shift-quality
//! metrics of every shift) and the plots — all or nothing (see
//! [`output::Staging`]).

use super::to_json;
use crate::cli::CliError;
use crate::cli::args::SimulateArgs;
use crate::cli::model::{self, WithModel};
use crate::cli::output::{self, EarlySync, Staging};
use orrery::compiler::topology::Topology;
use orrery::sim::metrics::{ShiftMetrics, shift_metrics};
use orrery::sim::scenario::{BUILT_IN, RUN_UP};
use orrery::sim::{
    Column, CsvRows, EnergyAudit, Results, SampleSink, Scenario, SimError, energy_audit,
    simulate_streaming,
};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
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

/// The scenario the default model runs without `--scenario`.
const DEFAULT_SCENARIO: &str = "full-throttle";

/// The scenario named by `spec`: a TOML file (anything that looks like a
/// path), `run-up` (generated for the model), or a built-in scenario by name.
fn load_scenario(spec: &Path, topo: &Topology) -> Result<Scenario, CliError> {
    if model::looks_like_path(spec) {
        let text = model::read_text(spec)?;
        Scenario::from_toml(&spec.display().to_string(), &text)
            .map_err(|e| CliError::new(e.to_string()))
    } else {
        let name = spec.to_string_lossy();
        if name == RUN_UP {
            return Scenario::run_up(topo).map_err(|e| CliError::new(e.to_string()));
        }
        if !BUILT_IN.iter().any(|(n, _)| *n == name) {
            return Err(CliError::new(format!(
                "unknown scenario `{name}`: expected a path to a .toml file, `{RUN_UP}` or a built-in scenario: {}",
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

/// The simulation and its energy audit, on whichever model implementation.
struct Run<'a> {
    scenario: &'a Scenario,
    progress: &'a Progress,
    /// Gets the samples as they are recorded (for `results.csv`).
    rows: &'a mut RowSender,
}

impl WithModel for Run<'_> {
    type Output = Result<(Results, Option<EnergyAudit>), SimError>;

    fn run<M: orrery::runtime::Model + Clone + Send>(self, m: &M) -> Self::Output {
        let results = simulate_streaming(
            m,
            self.scenario,
            &mut |t| self.progress.update(t),
            self.rows,
        )?;
        let audit = energy_audit(m, &results);
        Ok((results, audit))
    }
}

/// What the run sends the thread that writes `results.csv`.
enum Rows {
    /// The columns (the header), first.
    Columns(Vec<Column>),
    /// Samples, row after row.
    Batch(Vec<f64>),
    /// The run is complete: finish and sync the file. Without it (the run
    /// failed and the sender is dropped) the file is left unfinished, and
    /// the staging directory it is in is removed.
    Done,
}

/// Samples per message to the writer thread.
const BATCH_ROWS: usize = 64;

/// The run's end of the channel to the `results.csv` writer: the samples,
/// in batches. A send to a writer that has stopped (an I/O error, which it
/// returns when joined) is dropped.
struct RowSender {
    tx: mpsc::Sender<Rows>,
    /// Emptied batches, back from the writer: reused instead of allocating
    /// (and page-faulting in) a new one per batch.
    spare: mpsc::Receiver<Vec<f64>>,
    batch: Vec<f64>,
    width: usize,
}

impl RowSender {
    fn send(&mut self, msg: Rows) {
        let _ = self.tx.send(msg);
    }

    fn flush(&mut self) {
        if !self.batch.is_empty() {
            let next = self
                .spare
                .try_recv()
                .unwrap_or_else(|_| Vec::with_capacity(BATCH_ROWS * self.width));
            let full = std::mem::replace(&mut self.batch, next);
            self.send(Rows::Batch(full));
        }
    }

    /// Sends what is left and the end of the run.
    fn done(mut self) {
        self.flush();
        self.send(Rows::Done);
    }
}

impl SampleSink for RowSender {
    fn columns(&mut self, columns: &[Column]) {
        self.width = columns.len();
        self.batch = Vec::with_capacity(BATCH_ROWS * self.width);
        self.send(Rows::Columns(columns.to_vec()));
    }

    fn sample(&mut self, row: &[f64]) {
        self.batch.extend_from_slice(row);
        if self.batch.len() >= BATCH_ROWS * self.width {
            self.flush();
        }
    }
}

/// The writer thread of `results.csv`: formats the rows as they come
/// ([`CsvRows`], the bytes of [`Results::write_csv`]) into `file`, handing
/// the data to the disk as it grows ([`EarlySync`]), and syncs it once the
/// run is [done](Rows::Done). An error if the run ended without it.
/// Emptied batches go back through `spare`.
fn write_results(
    file: std::fs::File,
    rows: mpsc::Receiver<Rows>,
    spare: mpsc::Sender<Vec<f64>>,
) -> std::io::Result<()> {
    let mut csv = None;
    let mut width = 0;
    for msg in rows {
        match msg {
            Rows::Columns(columns) => {
                width = columns.len();
                csv = Some(CsvRows::new(EarlySync::new(file.try_clone()?)?, &columns)?);
            }
            Rows::Batch(mut batch) => {
                let w = csv
                    .as_mut()
                    .ok_or_else(|| std::io::Error::other("samples before the columns"))?;
                for row in batch.chunks_exact(width) {
                    w.row(row)?;
                }
                batch.clear();
                // The run may have finished sending: then nobody wants it.
                let _ = spare.send(batch);
            }
            Rows::Done => {
                let w = csv
                    .take()
                    .ok_or_else(|| std::io::Error::other("no columns"))?;
                return w.finish()?.finish();
            }
        }
    }
    Err(std::io::Error::other(
        "the run ended before its last sample",
    ))
}

/// `summary.json`.
#[derive(Serialize)]
struct Summary<'a> {
    scenario: &'a str,
    description: &'a str,
    model: &'a str,
    model_source: &'a str,
    /// `compiled` (generated code) or `interpreted`.
    evaluation: &'a str,
    duration_s: f64,
    samples: usize,
    columns: usize,
    events: &'a [orrery::sim::Event],
    stats: Stats,
    files: Vec<String>,
    /// The energy balance, for an audit model.
    energy_audit: Option<EnergyAudit>,
    /// The shift-quality metrics of every shift (`orrery::sim::metrics`).
    shifts: &'a [ShiftMetrics],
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
        if let Some(bar) = &self.bar
            && t.is_finite()
            && t >= 0.0
        {
            bar.set_position((t * 1000.0) as u64);
            bar.set_message(format!("t = {t:.2} s"));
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
    let model = model::load(&args.model())?;
    let spec = args.scenario.clone().unwrap_or_else(|| {
        PathBuf::from(if model.is_default() {
            DEFAULT_SCENARIO
        } else {
            RUN_UP
        })
    });
    let scenario = load_scenario(&spec, &model.compiled.topology)?;
    let plots = !args.no_plots;
    // Fail on an unusable output directory before the (long) run.
    let mut staging = Staging::new(&args.out, &[RESULTS, COLUMNS, SUMMARY])?;

    // results.csv is written on a second thread while the run goes on.
    let (results_file, results_staged) = staging.create(RESULTS)?;
    let (tx, rx) = mpsc::channel();
    let (spare_tx, spare) = mpsc::channel();
    let mut rows = RowSender {
        tx,
        spare,
        batch: Vec::new(),
        width: 0,
    };
    let (results, audit, shifts, written) = std::thread::scope(|s| {
        let writer = s.spawn(move || write_results(results_file, rx, spare_tx));
        let progress = Progress::new(scenario.duration);
        let result = model::with_sim_model(
            &model,
            Run {
                scenario: &scenario,
                progress: &progress,
                rows: &mut rows,
            },
        );
        progress.finish();
        // On failure `rows` is dropped with the scope's closure, which ends
        // the writer without finishing the file.
        let (results, audit) = result.map_err(|e| CliError::caused("simulation failed", e))?;
        rows.done();
        let name = model.name();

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
        let shifts = shift_metrics(&results, &scenario.metrics);
        let summary = Summary {
            scenario: &scenario.name,
            description: &scenario.description,
            model: &name,
            model_source: &model.origin,
            evaluation: model::engine_of(&model),
            duration_s: scenario.duration,
            samples: results.len(),
            columns: results.columns.len(),
            events: &results.events,
            stats: Stats {
                run: results.stats,
                total_wall_time_s: started.elapsed().as_secs_f64(),
            },
            files,
            energy_audit: audit.clone(),
            shifts: &shifts,
        };
        let summary_text = to_json(&summary)?;
        staging.write(SUMMARY, |w| w.write_all(summary_text.as_bytes()))?;
        // The summary (and its sync) was written while the writer finished
        // results.csv; `total_wall_time_s` is therefore the time up to
        // here, without the wait for its last sync.
        let results_path = staging.final_path(RESULTS);
        match writer.join() {
            Ok(Ok(())) => staging.finished(results_staged),
            Ok(Err(e)) => {
                return Err(CliError::new(format!(
                    "cannot write `{}`: {e}",
                    results_path.display()
                )));
            }
            Err(panic) => std::panic::resume_unwind(panic),
        }
        let written = staging.commit()?;
        Ok::<_, CliError>((results, audit, shifts, written))
    })?;
    let name = model.name();

    let mut report = format!(
        "scenario `{}` on `{name}` ({}): {} samples of {} columns, {} events, {} steps ({} rejected) in {:.2} s\n",
        scenario.name,
        model::engine_of(&model),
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
    if let Some(a) = &audit {
        report.push_str(&format!(
            "energy: engine work {:.1} J, residual {:.3e} J ({:.1e} of it)\n",
            a.engine_work_j, a.residual_j, a.relative_residual
        ));
    }
    let ms = |v: Option<f64>| v.map_or_else(|| "–".to_string(), |v| format!("{:.0} ms", v * 1e3));
    for m in &shifts {
        report.push_str(&format!(
            "shift {} → {} at {:.3} s: fill {}, torque phase {}, inertia phase {}, shift time {}{}\n",
            m.from,
            m.to,
            m.command_time_s,
            ms(m.fill_delay_s),
            ms(m.torque_phase_s),
            ms(m.inertia_phase_s),
            ms(m.shift_time_s),
            m.peak_jerk.map_or_else(String::new, |j| format!(", peak jerk {j:.1}")),
        ));
    }
    for p in &written {
        report.push_str(&format!("wrote {}\n", p.display()));
    }
    output::stdout(&report)
}
