//! Runs that are killed leave nothing behind for good (issue 15, item 4):
//! `orrery simulate --out o` and `orrery fmu --out f` killed with SIGKILL in
//! the middle of writing leave no partial final file, and the next run into
//! the same directory removes the dead run's temporaries and writes
//! complete results; the temporaries of a run that is still going (its lock
//! held) are never touched. A killed `orrery sweep` is tested in
//! `tests/sweep_cli.rs`: its store commits whole Parquet parts atomically
//! and the next run resumes it.
//!
//! The kills are timed by watching the file system, not by sleeping: the
//! child is killed as soon as its temporary appears, and an attempt in which
//! the child finished first (or had already committed) does not count — the
//! test retries a bounded number of times and fails if no attempt caught
//! the child mid-write, so it never passes without having tested anything.

#![cfg(unix)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ORRERY: &str = env!("CARGO_BIN_EXE_orrery");

/// The final files `orrery simulate --scenario take-off` writes.
const FINALS: [&str; 5] = [
    "results.csv",
    "columns.json",
    "summary.json",
    "take-off.png",
    "take-off.svg",
];

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// The entries of `dir` that are orrery's temporaries or lock files.
fn leftovers(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|n| n.starts_with(".orrery-") || n.starts_with('.') && n.contains(".orrery-tmp-"))
        .collect()
}

fn spawn(args: &[&str], cwd: &Path) -> Child {
    Command::new(ORRERY)
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the orrery binary starts")
}

/// Runs orrery to completion and expects success.
fn run_ok(args: &[&str], cwd: &Path) -> String {
    let out = Command::new(ORRERY)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the orrery binary runs");
    assert!(
        out.status.success(),
        "orrery {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// How an attempt to kill a child mid-write went.
enum Kill {
    /// Killed while `watched` existed, and the child had not exited.
    MidWrite,
    /// The child exited (or committed) before the kill could land.
    TooLate,
}

/// Polls until `watched(pid)` exists, then SIGKILLs the child; gives up
/// (killing it anyway) after `limit`.
fn kill_when(child: &mut Child, watched: impl Fn(u32) -> PathBuf, limit: Duration) -> Kill {
    let path = watched(child.id());
    let start = Instant::now();
    loop {
        if path.exists() {
            // `Child::kill` is SIGKILL on Unix: no clean-up runs.
            let _ = child.kill();
            let status = child.wait().expect("wait for the killed child");
            return if status.code().is_none() {
                Kill::MidWrite
            } else {
                Kill::TooLate
            };
        }
        if let Ok(Some(_)) = child.try_wait() {
            return Kill::TooLate;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "`{}` did not appear within {limit:?}; the run is not writing where the test expects",
                path.display()
            );
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Checks that `out` holds complete results of a take-off run: every final
/// file, `results.csv` with the header and one row per sample of
/// `summary.json`, and no temporary or lock file.
fn complete_results(out: &Path) {
    assert_eq!(leftovers(out), Vec::<String>::new(), "nothing left behind");
    for f in FINALS {
        assert!(out.join(f).is_file(), "{f} written: {:?}", entries(out));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let samples = summary["samples"].as_u64().expect("summary.samples");
    let columns = summary["columns"].as_u64().expect("summary.columns") as usize;
    let csv = fs::read_to_string(out.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines.len() as u64,
        samples + 1,
        "header + one row per sample"
    );
    let last = lines.last().unwrap();
    assert_eq!(
        last.split(',').count(),
        columns,
        "the last row is whole: {last}"
    );
    let t_end: f64 = last.split(',').next().unwrap().parse().unwrap();
    let duration = summary["duration_s"].as_f64().unwrap();
    assert!(
        (t_end - duration).abs() < 1e-9,
        "the last sample is at the end of the run: {t_end} vs {duration}"
    );
}

#[test]
fn a_simulation_killed_while_writing_is_cleaned_up_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let args = ["simulate", "--scenario", "take-off", "--out", "o"];
    let mut caught = None;
    for attempt in 0..8 {
        let mut child = spawn(&args, dir.path());
        let staging = |pid: u32| out.join(format!(".orrery-staging-{pid}"));
        let pid = child.id();
        match kill_when(
            &mut child,
            |pid| staging(pid).join("results.csv"),
            Duration::from_secs(120),
        ) {
            Kill::MidWrite if staging(pid).is_dir() => {
                caught = Some((attempt, pid));
                break;
            }
            _ => {
                // Finished (or renamed everything) first: start over.
                let _ = fs::remove_dir_all(&out);
            }
        }
    }
    let (attempt, pid) = caught.expect("no attempt killed the run while it was writing");
    eprintln!("killed pid {pid} mid-write at attempt {}", attempt + 1);
    // What the killed run left: its staging directory (with the partial
    // results.csv it was writing), its lock file, and no final file at all.
    let left = entries(&out);
    assert!(
        left.contains(&format!(".orrery-staging-{pid}")),
        "the killed run's staging directory is there: {left:?}"
    );
    for f in FINALS {
        assert!(
            !out.join(f).exists(),
            "no final {f} from the killed run: {left:?}"
        );
    }
    // The next run removes it and writes complete results.
    run_ok(&args, dir.path());
    complete_results(&out);
    // And a third run over complete results leaves nothing either.
    run_ok(&args, dir.path());
    complete_results(&out);
}

/// A process id that no process has: above Linux's largest `pid_max`
/// (2²²), so the test's fake owners cannot collide with a real one.
const FAKE_PID: u32 = 4_194_304 + 17;

#[test]
fn a_live_runs_staging_is_never_removed_and_dead_ones_are() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    fs::create_dir(&out).unwrap();
    // A "running" owner: its lock file locked by this test process.
    let live = FAKE_PID;
    let live_lock = out.join(format!(".orrery-{live}.lock"));
    let lock = fs::File::create(&live_lock).unwrap();
    lock.lock().unwrap();
    let live_staging = out.join(format!(".orrery-staging-{live}"));
    fs::create_dir(&live_staging).unwrap();
    fs::write(live_staging.join("results.csv"), "t,omega_in\n0,1").unwrap();
    let live_tmp = out.join(format!(".results.csv.orrery-tmp-{live}"));
    fs::write(&live_tmp, "partial").unwrap();
    // A dead owner with a lock file nobody holds.
    let dead = FAKE_PID + 1;
    fs::write(out.join(format!(".orrery-{dead}.lock")), "").unwrap();
    fs::create_dir(out.join(format!(".orrery-staging-{dead}"))).unwrap();
    fs::write(
        out.join(format!(".orrery-staging-{dead}/results.csv")),
        "t,",
    )
    .unwrap();
    fs::write(out.join(format!(".summary.json.orrery-tmp-{dead}")), "{").unwrap();
    // A dead owner from before lock files (the leftover): no lock.
    let old = FAKE_PID + 2;
    fs::create_dir(out.join(format!(".orrery-staging-{old}"))).unwrap();
    fs::write(out.join(format!(".orrery-staging-{old}/results.csv")), "t,").unwrap();
    // Files of the user's that only look similar stay.
    fs::write(out.join(".orrery-staging-notes"), "mine").unwrap();
    fs::write(out.join("results.csv.orrery-tmp-5"), "mine").unwrap();

    let args = ["simulate", "--scenario", "take-off", "--out", "o"];
    run_ok(&args, dir.path());
    let mut expected = vec![
        ".orrery-staging-notes".to_string(),
        format!(".orrery-staging-{live}"),
        format!(".orrery-{live}.lock"),
        format!(".results.csv.orrery-tmp-{live}"),
    ];
    expected.sort();
    assert_eq!(
        leftovers(&out),
        expected,
        "only the live run's and the user's"
    );
    assert_eq!(
        fs::read_to_string(live_staging.join("results.csv")).unwrap(),
        "t,omega_in\n0,1",
        "the live run's staged file is untouched"
    );
    assert_eq!(fs::read_to_string(&live_tmp).unwrap(), "partial");
    assert!(out.join("results.csv.orrery-tmp-5").is_file());

    // Once the owner is gone (its lock released), the next run removes it.
    drop(lock);
    run_ok(&args, dir.path());
    assert_eq!(
        leftovers(&out),
        vec![".orrery-staging-notes".to_string()],
        "the released run's temporaries are gone"
    );
    assert!(out.join("results.csv.orrery-tmp-5").is_file());
    for f in FINALS {
        assert!(out.join(f).is_file());
    }
}

#[test]
fn a_concurrent_run_does_not_disturb_a_running_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    // The long run: full throttle (several seconds of simulation), which
    // makes its staging directory before it starts integrating.
    let mut long = spawn(
        &["simulate", "--scenario", "full-throttle", "--out", "o"],
        dir.path(),
    );
    let staging = out.join(format!(".orrery-staging-{}", long.id()));
    let start = Instant::now();
    while !staging.is_dir() {
        assert!(
            long.try_wait().unwrap().is_none(),
            "the long run ended before making its staging directory"
        );
        assert!(start.elapsed() < Duration::from_secs(120), "no staging");
        std::thread::sleep(Duration::from_millis(2));
    }
    // A short run into the same directory, while the long one integrates.
    run_ok(
        &[
            "simulate",
            "--scenario",
            "take-off",
            "--no-plots",
            "--out",
            "o",
        ],
        dir.path(),
    );
    assert!(
        long.try_wait().unwrap().is_none(),
        "the long run must still be going when the short one is done, or this tests nothing"
    );
    assert!(
        staging.is_dir(),
        "the short run left the long run's staging alone"
    );
    let status = long.wait().unwrap();
    assert!(status.success(), "the long run commits its results");
    assert_eq!(leftovers(&out), Vec::<String>::new());
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["scenario"], "full-throttle",
        "the long run's results"
    );
}

/// The generic FMU library cargo built as the CLI's dependency.
fn library() -> PathBuf {
    let bin = Path::new(ORRERY);
    let dir = bin.parent().expect("the binary has a directory");
    [
        dir.join("liborrery_fmu.so"),
        dir.join("deps/liborrery_fmu.so"),
    ]
    .into_iter()
    .find(|p| p.is_file())
    .expect("liborrery_fmu.so is built as the CLI's dependency (cargo build -p orrery-fmu)")
}

#[test]
fn an_fmu_export_killed_while_writing_is_cleaned_up_by_the_next_one() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library();
    let lib = lib.to_str().unwrap();
    let args = ["fmu", "simpson", "--out", "x.fmu", "--library", lib];
    let old = b"an older FMU";
    let mut caught = None;
    for attempt in 0..10 {
        fs::write(dir.path().join("x.fmu"), old).unwrap();
        let mut child = spawn(&args, dir.path());
        let pid = child.id();
        let tmp = |pid: u32| dir.path().join(format!(".x.fmu.orrery-tmp-{pid}"));
        match kill_when(&mut child, tmp, Duration::from_secs(300)) {
            Kill::MidWrite if tmp(pid).exists() => {
                caught = Some((attempt, pid));
                break;
            }
            _ => {}
        }
    }
    let (attempt, pid) = caught.expect("no attempt killed the export while it was writing");
    eprintln!("killed pid {pid} mid-write at attempt {}", attempt + 1);
    assert_eq!(
        fs::read(dir.path().join("x.fmu")).unwrap(),
        old,
        "the killed export did not touch the existing FMU"
    );
    assert!(
        leftovers(dir.path()).contains(&format!(".x.fmu.orrery-tmp-{pid}")),
        "the killed export's temporary is there: {:?}",
        entries(dir.path())
    );
    run_ok(&args, dir.path());
    assert_eq!(
        leftovers(dir.path()),
        Vec::<String>::new(),
        "the next export removed the dead one's temporary and lock"
    );
    let file = fs::File::open(dir.path().join("x.fmu")).unwrap();
    let mut zip = zip::ZipArchive::new(file).expect("a complete zip");
    assert!(zip.by_name("modelDescription.xml").is_ok());
    assert!(zip.by_name("binaries/linux64/Simpson.so").is_ok());
}
