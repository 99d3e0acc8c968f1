//! Running a sweep's pending runs on all cores into a [`Store`], committing
//! rows in batches as they finish, so a sweep killed part-way and started
//! again skips the rows already written and loses none.
//!
//! `jobs` worker threads (a rayon pool of that size; all cores by default)
//! take the pending runs in ascending order from a shared counter, so the
//! runs finished at any moment are roughly the lowest ones and each worker
//! stays busy however uneven the runs are. Each finished row goes through a
//! channel to the one writer (the calling thread), which commits a part
//! every [`Batching::rows`] rows or [`Batching::interval`] after the first
//! uncommitted row, whichever comes first, and at the end. Work lost to a
//! kill is at most one batch per writer: the rows not yet committed.
//!
//! A run that panics (a bug: [`Sweep::run`] turns every failure into a
//! `failed` row) stops the sweep: the rows finished before are committed,
//! and the error names the run.

use super::Sweep;
use super::row::{Row, Value};
use super::store::{Store, StoreError};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// When the writer commits a part.
#[derive(Clone, Copy, Debug)]
pub struct Batching {
    /// Commit once this many rows wait.
    pub rows: usize,
    /// Commit once the oldest waiting row has waited this long.
    pub interval: Duration,
}

impl Default for Batching {
    /// 16 rows or 2 s: few parts for fast runs, little lost work for slow ones.
    fn default() -> Batching {
        Batching {
            rows: 16,
            interval: Duration::from_secs(2),
        }
    }
}

/// What a [`drive`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Runs of the sweep.
    pub total: usize,
    /// Runs already in the store, not run again.
    pub skipped: usize,
    /// Runs run (and committed) now.
    pub ran: usize,
    /// Of those, runs whose row has status `failed`.
    pub failed: usize,
    /// Parts committed now.
    pub parts: usize,
    /// Wall time of the runs and commits.
    pub elapsed_s: f64,
}

impl Outcome {
    /// Runs per second of wall time (0 when nothing ran).
    pub fn rate(&self) -> f64 {
        if self.ran == 0 || self.elapsed_s <= 0.0 {
            0.0
        } else {
            self.ran as f64 / self.elapsed_s
        }
    }
}

/// Why a [`drive`] stopped early.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// A commit failed (disk full, directory removed, …).
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The worker pool could not be started.
    #[error("cannot start {jobs} worker threads: {message}")]
    Pool {
        /// Threads asked for.
        jobs: usize,
        /// The reason.
        message: String,
    },
    /// A run panicked (a bug): the rows before it are committed.
    #[error("internal error: run {run} panicked: {message}")]
    Panic {
        /// The run.
        run: usize,
        /// The panic's message.
        message: String,
    },
}

/// Runs every run of `sweep` not yet in `store` on `jobs` threads (all
/// cores if `None`) and commits their rows; `progress(done, total)` is
/// called on the calling thread as rows arrive (`done` counts skipped runs).
pub fn drive(
    sweep: &Sweep,
    store: &mut Store,
    jobs: Option<usize>,
    batching: Batching,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Outcome, DriveError> {
    drive_with(
        sweep.len(),
        |i| sweep.run(i),
        store,
        jobs,
        batching,
        progress,
    )
}

/// [`drive`] for any `run` (index → row) of `total` runs: the pool, the
/// batching and the commits, without a model (used by the tests).
pub fn drive_with<F>(
    total: usize,
    run: F,
    store: &mut Store,
    jobs: Option<usize>,
    batching: Batching,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Outcome, DriveError>
where
    F: Fn(usize) -> Row + Sync,
{
    let started = Instant::now();
    let pending: Vec<usize> = (0..total).filter(|i| !store.done().contains(i)).collect();
    let skipped = total - pending.len();
    let status = store.columns().iter().position(|c| c.name == "status");
    let mut outcome = Outcome {
        total,
        skipped,
        ran: 0,
        failed: 0,
        parts: 0,
        elapsed_s: 0.0,
    };
    progress(skipped, total);
    if pending.is_empty() {
        return Ok(outcome);
    }
    let threads = jobs.unwrap_or(0).min(pending.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("orrery-sweep-{k}"))
        .build()
        .map_err(|e| DriveError::Pool {
            jobs: threads,
            message: e.to_string(),
        })?;
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<Row, (usize, String)>>();
    let batching = Batching {
        rows: batching.rows.max(1),
        interval: batching.interval,
    };

    let mut result: Result<(), DriveError> = Ok(());
    std::thread::scope(|scope| {
        let (next, stop, pending, run) = (&next, &stop, &pending, &run);
        scope.spawn(move || {
            pool.broadcast(|_| {
                let tx = tx.clone();
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&i) = pending.get(k) else { break };
                    let row = catch_unwind(AssertUnwindSafe(|| run(i))).map_err(|p| {
                        stop.store(true, Ordering::Relaxed);
                        (i, panic_message(p.as_ref()))
                    });
                    if tx.send(row).is_err() {
                        break;
                    }
                }
            });
            // `tx` (the original) drops here: the writer sees the end.
        });

        let mut batch: Vec<Row> = Vec::with_capacity(batching.rows);
        let mut oldest: Option<Instant> = None;
        let mut received = 0;
        loop {
            let message = match oldest {
                None => rx.recv().map_err(|_| mpsc::RecvTimeoutError::Disconnected),
                Some(t) => rx.recv_timeout(batching.interval.saturating_sub(t.elapsed())),
            };
            let finished = match message {
                Ok(Ok(row)) => {
                    received += 1;
                    if matches!(status.and_then(|s| row.values.get(s)), Some(Value::Text(v)) if v == "failed")
                    {
                        outcome.failed += 1;
                    }
                    batch.push(row);
                    oldest.get_or_insert_with(Instant::now);
                    progress(skipped + received, total);
                    false
                }
                Ok(Err((run, message))) => {
                    result = Err(DriveError::Panic { run, message });
                    stop.store(true, Ordering::Relaxed);
                    false
                }
                Err(mpsc::RecvTimeoutError::Timeout) => false,
                Err(mpsc::RecvTimeoutError::Disconnected) => true,
            };
            let due = batch.len() >= batching.rows
                || oldest.is_some_and(|t| t.elapsed() >= batching.interval)
                || (finished && !batch.is_empty());
            if due && commit_allowed(&result) {
                match store.commit(&batch) {
                    Ok(()) => {
                        outcome.ran += batch.len();
                        outcome.parts += 1;
                        batch.clear();
                        oldest = None;
                    }
                    Err(e) => {
                        result = Err(e.into());
                        stop.store(true, Ordering::Relaxed);
                        // Stop receiving: the workers' sends fail and they end.
                        break;
                    }
                }
            }
            if finished {
                break;
            }
        }
        drop(rx);
    });
    outcome.elapsed_s = started.elapsed().as_secs_f64();
    result.map(|()| outcome)
}

/// Whether the writer should still commit: yes unless a commit failed (a
/// panicked run still lets the rows finished before it be committed).
fn commit_allowed(result: &Result<(), DriveError>) -> bool {
    matches!(result, Ok(()) | Err(DriveError::Panic { .. }))
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::row::{Column, Kind};
    use std::collections::BTreeSet;
    use std::sync::Mutex;

    fn columns() -> Vec<Column> {
        let c = |name: &str, kind| Column {
            name: name.into(),
            kind,
        };
        vec![
            c("run", Kind::Int),
            c("x", Kind::Float),
            c("status", Kind::Text),
            c("error", Kind::Text),
        ]
    }

    /// Run `i`: x = i², failed when i % 4 == 3.
    fn row(i: usize) -> Row {
        let failed = i % 4 == 3;
        Row {
            values: vec![
                Value::Int(i as i64),
                Value::Float((!failed).then(|| (i * i) as f64)),
                Value::Text(if failed { "failed" } else { "ok" }.into()),
                Value::Text(if failed {
                    format!("run {i} failed")
                } else {
                    String::new()
                }),
            ],
        }
    }

    fn slow(rows: usize) -> Batching {
        Batching {
            rows,
            interval: Duration::from_secs(600),
        }
    }

    #[test]
    fn every_run_is_committed_once_in_batches() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(dir.path(), "t", "f", &columns(), false).unwrap();
        let calls = Mutex::new(Vec::new());
        let mut seen = Vec::new();
        let outcome = drive_with(
            10,
            |i| {
                calls.lock().unwrap().push(i);
                row(i)
            },
            &mut store,
            Some(2),
            slow(3),
            &mut |done, total| seen.push((done, total)),
        )
        .unwrap();
        assert_eq!(outcome.total, 10);
        assert_eq!((outcome.ran, outcome.skipped, outcome.failed), (10, 0, 2));
        // 10 rows in batches of 3: 3 + 3 + 3 + 1.
        assert_eq!(outcome.parts, 4);
        let mut calls = calls.into_inner().unwrap();
        calls.sort();
        assert_eq!(calls, (0..10).collect::<Vec<_>>());
        assert_eq!(seen.first(), Some(&(0, 10)));
        assert_eq!(seen.last(), Some(&(10, 10)));
        assert_eq!(seen.len(), 11);
        let rows = crate::sweep::store::read_rows(dir.path()).unwrap();
        assert_eq!(rows, (0..10).map(row).collect::<Vec<_>>());
    }

    #[test]
    fn runs_already_stored_are_skipped() {
        let dir = tempfile::tempdir().unwrap();
        {
            let mut store = Store::open(dir.path(), "t", "f", &columns(), false).unwrap();
            store.commit(&[row(1), row(4), row(5)]).unwrap();
        }
        let mut store = Store::open(dir.path(), "t", "f", &columns(), false).unwrap();
        let calls = Mutex::new(BTreeSet::new());
        let outcome = drive_with(
            7,
            |i| {
                calls.lock().unwrap().insert(i);
                row(i)
            },
            &mut store,
            Some(3),
            slow(16),
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(
            calls.into_inner().unwrap(),
            BTreeSet::from([0, 2, 3, 6]),
            "only the runs not in the store"
        );
        assert_eq!((outcome.ran, outcome.skipped, outcome.failed), (4, 3, 1));
        let rows = crate::sweep::store::read_rows(dir.path()).unwrap();
        assert_eq!(rows, (0..7).map(row).collect::<Vec<_>>());

        // Nothing left: nothing runs.
        let outcome = drive_with(
            7,
            |_| unreachable!(),
            &mut store,
            None,
            slow(16),
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!((outcome.ran, outcome.skipped, outcome.parts), (0, 7, 0));
    }

    #[test]
    fn a_slow_sweep_commits_on_the_interval() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(dir.path(), "t", "f", &columns(), false).unwrap();
        let batching = Batching {
            rows: 1000,
            interval: Duration::from_millis(40),
        };
        // 6 runs of 30 ms on one thread: 180 ms, several 40 ms windows.
        let outcome = drive_with(
            6,
            |i| {
                std::thread::sleep(Duration::from_millis(30));
                row(i)
            },
            &mut store,
            Some(1),
            batching,
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(outcome.ran, 6);
        assert!(outcome.parts >= 2, "{} parts", outcome.parts);
        assert!(outcome.rate() > 0.0 && outcome.rate() < 6.0 / 0.18 * 1.01);
    }

    #[test]
    fn a_panicking_run_stops_the_sweep_and_keeps_the_rows_before_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(dir.path(), "t", "f", &columns(), false).unwrap();
        let err = drive_with(
            8,
            |i| {
                assert!(i != 3, "run three is broken");
                row(i)
            },
            &mut store,
            Some(1),
            slow(16),
            &mut |_, _| {},
        )
        .unwrap_err();
        match &err {
            DriveError::Panic { run, message } => {
                assert_eq!(*run, 3);
                assert!(message.contains("run three is broken"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // One thread takes the runs in order: 0, 1, 2 finished before 3.
        assert_eq!(store.done(), &BTreeSet::from([0, 1, 2]));
    }
}
