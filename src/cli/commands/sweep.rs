//! `orrery sweep`: run a calibration sweep on all cores into a resumable
//! store ([`orrery::sweep::store`]), with a progress bar on a terminal, a
//! report, and the figures ([`orrery::plot::sweep`]).
//!
//! The store is the output: rows reach it in atomic batches while the
//! sweep runs, so this command does not stage its output all-or-nothing as
//! `simulate` does; a killed sweep leaves complete parts, which the same
//! command resumes. `rows.csv` and the figures are written (each
//! atomically) once every run is in the store.

use crate::cli::CliError;
use crate::cli::args::SweepArgs;
use crate::cli::output;
use orrery::sweep::drive::{self, Batching, DriveError};
use orrery::sweep::store::{ROWS_CSV, ROWS_DIR, Store};
use orrery::sweep::{Row, Sweep, Value};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::time::Instant;

/// A progress bar with rate and ETA on a terminal, nothing otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(total: usize) -> Progress {
        if !std::io::stderr().is_terminal() {
            return Progress { bar: None };
        }
        let bar = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} sweeping [{bar:40}] {pos}/{len} runs ({per_sec}, {elapsed}, eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress { bar: Some(bar) }
    }

    fn update(&self, done: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
        }
    }

    /// A resumed sweep's skipped runs do not count towards the rate.
    fn reset_rate(&self, done: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
            bar.reset_eta();
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs the command.
pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let sweep = Sweep::from_file(&args.sweep).map_err(|e| CliError::new(e.to_string()))?;
    let mut store = Store::for_sweep(&args.out, &sweep, args.fresh)
        .map_err(|e| CliError::new(e.to_string()))?;
    let total = sweep.len();

    let progress = Progress::new(total);
    let mut first = true;
    let outcome = drive::drive(
        &sweep,
        &mut store,
        args.jobs.map(usize::from),
        Batching::default(),
        &mut |done, _| {
            if std::mem::take(&mut first) {
                progress.reset_rate(done);
            } else {
                progress.update(done);
            }
        },
    );
    progress.finish();
    let outcome = outcome.map_err(|e| match e {
        DriveError::Store(e) => CliError::new(format!(
            "{e}; the rows committed so far are kept: run the same command again to resume"
        )),
        other => CliError::new(format!(
            "{other}; the rows committed so far are kept in {}",
            args.out.display()
        )),
    })?;
    let rows = store.finish().map_err(|e| CliError::new(e.to_string()))?;

    let mut report = String::new();
    let _ = writeln!(
        report,
        "sweep `{}` ({} runs) into {}: {} run now ({} failed), {} skipped (already in the store), {} in {:.2} s ({:.2} runs/s on {} threads)",
        sweep.name(),
        total,
        args.out.display(),
        outcome.ran,
        outcome.failed,
        outcome.skipped,
        parts(outcome.parts),
        outcome.elapsed_s,
        outcome.rate(),
        args.jobs
            .map_or_else(rayon::current_num_threads, usize::from)
            .min(outcome.ran.max(1)),
    );
    let failed = failed_runs(&sweep, &rows);
    if !failed.is_empty() {
        let _ = writeln!(
            report,
            "{} of {} runs failed (status `failed`, the message in `error`), e.g. run {}: {}",
            failed.len(),
            rows.len(),
            failed[0].0,
            failed[0].1.lines().next().unwrap_or("")
        );
    }
    let mut files = vec![
        args.out.join(ROWS_CSV).display().to_string(),
        format!("{}/part-*.parquet", args.out.join(ROWS_DIR).display()),
    ];
    if args.no_plots {
        report.push_str("figures: not drawn (--no-plots)\n");
    } else {
        let shape = sweep.grid_shape();
        let figures = orrery::plot::sweep::sweep_figures(
            sweep.columns(),
            &rows,
            &sweep.varied(),
            shape.as_deref(),
            &args.out,
        )
        .map_err(|e| {
            CliError::new(format!(
                "cannot draw the figures ({e}); the rows are complete in {} (--no-plots skips the figures)",
                args.out.display()
            ))
        })?;
        for note in &figures.notes {
            let _ = writeln!(report, "figures: {note}");
        }
        files.extend(figures.files.iter().map(|p| p.display().to_string()));
    }
    let _ = writeln!(
        report,
        "total wall time {:.2} s",
        started.elapsed().as_secs_f64()
    );
    for f in &files {
        let _ = writeln!(report, "wrote {f}");
    }
    output::stdout(&report)
}

fn parts(n: usize) -> String {
    if n == 1 {
        "1 part".to_string()
    } else {
        format!("{n} parts")
    }
}

/// The failed runs of `rows` with their messages.
fn failed_runs(sweep: &Sweep, rows: &[Row]) -> Vec<(usize, String)> {
    let index = |name: &str| sweep.columns().iter().position(|c| c.name == name);
    let (Some(status), Some(error)) = (index("status"), index("error")) else {
        return Vec::new();
    };
    rows.iter()
        .filter(|r| matches!(r.values.get(status), Some(Value::Text(s)) if s == "failed"))
        .map(|r| {
            let message = match r.values.get(error) {
                Some(Value::Text(e)) => e.clone(),
                _ => String::new(),
            };
            (r.run().unwrap_or_default(), message)
        })
        .collect()
}
