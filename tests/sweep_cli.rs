//! `orrery sweep`, end to end: a sweep killed with SIGKILL part-way and
//! started again loses no row and runs nothing twice (its rows equal an
//! uninterrupted sweep's); a failed run is a row and the sweep goes on; a
//! store of another sweep is refused; bad arguments and files are clear
//! errors; the figures of the metrics are drawn.
//!
//! The sweeps are in tests/data/ (`sweep-*.toml`, on a 1.6 s 4 → 5 shift
//! that takes a few tens of milliseconds per run).
//!
//! The kill is timed by watching the store, not by sleeping: the child is
//! killed as soon as its first part appears. An attempt in which the child
//! had already finished does not count; the test retries a bounded number
//! of times and fails if no attempt caught the sweep part-way, so it never
//! passes without having resumed anything.

#![cfg(unix)]

use assert_cmd::Command as AssertCommand;
use orrery::sweep::store::read_rows;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ORRERY: &str = env!("CARGO_BIN_EXE_orrery");

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Runs `orrery sweep args…`: (exit code, stdout, stderr).
fn sweep(args: &[&str]) -> (i32, String, String) {
    let out = AssertCommand::new(ORRERY)
        .arg("sweep")
        .args(args)
        .output()
        .expect("the orrery binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(args: &[&str]) -> String {
    let (code, stdout, stderr) = sweep(args);
    assert_eq!(
        code, 0,
        "orrery sweep {args:?}\nstdout {stdout}\nstderr {stderr}"
    );
    stdout
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn parts(dir: &Path) -> Vec<PathBuf> {
    let mut parts: Vec<PathBuf> = fs::read_dir(dir.join("rows"))
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with("part-"))
                })
                .collect()
        })
        .unwrap_or_default();
    parts.sort();
    parts
}

/// How many times each run occurs over all parts, read with the parquet
/// crate directly (not through the store).
fn run_counts(dir: &Path) -> BTreeMap<i64, usize> {
    let mut counts = BTreeMap::new();
    for part in parts(dir) {
        let reader = SerializedFileReader::new(fs::File::open(&part).unwrap()).unwrap();
        for row in reader.get_row_iter(None).unwrap() {
            let row = row.unwrap();
            let (name, run) = row.get_column_iter().next().unwrap();
            assert_eq!(name, "run");
            let Field::Long(run) = run else {
                panic!("{}: run is {run:?}", part.display())
            };
            *counts.entry(*run).or_default() += 1;
        }
    }
    counts
}

/// The runs of `rows.csv`, read with the csv crate: (header, records).
fn csv_rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(dir.join("rows.csv")).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let records = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, records)
}

#[test]
fn a_killed_sweep_resumes_without_losing_or_repeating_a_run() {
    let sweep_file = data("sweep-grid.toml");
    let total = 120;
    let tmp = tempfile::tempdir().unwrap();

    // The reference: one uninterrupted sweep.
    let reference = tmp.path().join("reference");
    let report = ok(&[s(&sweep_file), "--out", s(&reference), "--no-plots"]);
    assert!(
        report.contains(&format!("{total} run now (0 failed), 0 skipped")),
        "{report}"
    );

    let mut caught = None;
    for attempt in 0..5 {
        let out = tmp.path().join(format!("killed-{attempt}"));
        // One worker: the sweep takes long enough to be caught part-way.
        let mut child = Command::new(ORRERY)
            .args([
                "sweep",
                s(&sweep_file),
                "--out",
                s(&out),
                "--jobs",
                "1",
                "--no-plots",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("the orrery binary starts");
        let deadline = Instant::now() + Duration::from_secs(120);
        while parts(&out).is_empty() && Instant::now() < deadline {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let done = run_counts(&out);
        if !done.is_empty() && done.len() < total && !out.join("rows.csv").exists() {
            eprintln!(
                "attempt {attempt}: killed after {} of {total} runs",
                done.len()
            );
            caught = Some((out, done.len()));
            break;
        }
    }
    let (out, before) =
        caught.expect("no attempt caught the sweep between its first part and its end");
    assert!(
        before >= 16,
        "a part holds a batch of 16 rows, found {before}"
    );

    let report = ok(&[s(&sweep_file), "--out", s(&out), "--no-plots"]);
    let expected = format!(
        "{} run now (0 failed), {before} skipped (already in the store)",
        total - before
    );
    assert!(report.contains(&expected), "{report}");

    // Every run exactly once over the parts, and the same rows as the
    // uninterrupted sweep, in the store and in rows.csv.
    let counts = run_counts(&out);
    assert_eq!(counts.len(), total);
    assert!(counts.keys().copied().eq(0..total as i64), "{counts:?}");
    assert!(counts.values().all(|&n| n == 1), "{counts:?}");
    assert_eq!(read_rows(&out).unwrap(), read_rows(&reference).unwrap());
    assert_eq!(
        fs::read_to_string(out.join("rows.csv")).unwrap(),
        fs::read_to_string(reference.join("rows.csv")).unwrap()
    );
    let (_, records) = csv_rows(&out);
    assert_eq!(records.len(), total);
    assert!(
        records.iter().all(|r| r[3] == "ok"),
        "every run of this sweep succeeds"
    );

    // Started again on the complete store: nothing runs, nothing changes.
    let report = ok(&[s(&sweep_file), "--out", s(&out), "--no-plots"]);
    assert!(
        report.contains("all runs already in the store, nothing to run"),
        "{report}"
    );
    assert_eq!(run_counts(&out), counts);
    // No temporaries are left in the store.
    for dir in [out.clone(), out.join("rows")] {
        for e in fs::read_dir(&dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.starts_with('.'), "{name} left in {}", dir.display());
        }
    }
}

#[test]
fn a_failed_run_is_a_row_and_the_sweep_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let report = ok(&[
        s(&data("sweep-failing.toml")),
        "--out",
        s(&out),
        "--jobs",
        "2",
    ]);
    assert!(report.contains("3 run now (1 failed)"), "{report}");
    assert!(report.contains("1 of 3 runs failed"), "{report}");
    assert!(
        report.contains("run 1:") && report.contains("2000"),
        "{report}"
    );

    let (header, records) = csv_rows(&out);
    assert_eq!(
        &header[..5],
        ["run", "fc2_peak_bar", "status", "error", "steps"]
    );
    let runs: Vec<&str> = records.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(runs, ["0", "1", "2"]);
    assert_eq!(records[0][1], "20.0");
    assert_eq!(records[1][1], "2000.0");
    assert_eq!((records[0][2].as_str(), records[0][3].as_str()), ("ok", ""));
    assert_eq!(records[1][2], "failed");
    assert!(
        records[1][3].contains("pressure.FC2") && records[1][3].contains("2000"),
        "{:?}",
        records[1]
    );
    assert_eq!(records[1][4], "0");
    // A failed run has no metric: every column after `steps` is empty.
    assert!(
        records[1][5..].iter().all(|v| v.is_empty()),
        "{:?}",
        records[1]
    );
    assert_eq!(records[2][2], "ok");
    assert!(
        records[0][4].parse::<u64>().unwrap() > 100,
        "a run takes steps"
    );
}

#[test]
fn figures_of_every_metric_with_values() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let report = ok(&[s(&data("sweep-failing.toml")), "--out", s(&out)]);
    let (header, records) = csv_rows(&out);
    let manifest: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let columns = manifest["columns"].as_array().unwrap();
    assert_eq!(columns.len(), header.len());
    // Metrics: Float columns after `steps`. A metric gets a figure when an
    // ok run has a value, else the report names it.
    let steps = header.iter().position(|h| h == "steps").unwrap();
    let mut drawn = 0;
    for (k, c) in columns.iter().enumerate().skip(steps + 1) {
        assert_eq!(c["kind"], "Float");
        let name = c["name"].as_str().unwrap();
        let has_value = records.iter().any(|r| r[2] == "ok" && !r[k].is_empty());
        let png = out.join(format!("fig-{name}.png"));
        let svg = out.join(format!("fig-{name}.svg"));
        if has_value {
            let bytes = fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
            assert_eq!(&bytes[1..4], b"PNG");
            assert!(fs::read_to_string(&svg).unwrap().contains("<svg"));
            assert!(report.contains(&png.display().to_string()), "{report}");
            drawn += 1;
        } else {
            assert!(!png.exists());
            let note = report
                .lines()
                .find(|l| l.contains("that no run has a value of (all null)"))
                .unwrap_or_else(|| panic!("no all-null note: {report}"));
            assert!(note.contains(&format!("`{name}`")), "{name}: {report}");
        }
    }
    let figures = fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("fig-")
        })
        .count();
    let tradeoff = out.join("fig-tradeoff-s1.png").exists();
    assert_eq!(figures, 2 * (drawn + usize::from(tradeoff)));
    if !tradeoff {
        assert!(report.contains("no trade-off figure"), "{report}");
    }
}

#[test]
fn a_store_of_another_sweep_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    ok(&[s(&data("sweep-tiny.toml")), "--out", s(&out), "--no-plots"]);
    let before = fs::read_to_string(out.join("rows.csv")).unwrap();

    let (code, stdout, stderr) = sweep(&[
        s(&data("sweep-failing.toml")),
        "--out",
        s(&out),
        "--no-plots",
    ]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    assert!(stderr.contains(s(&out)), "{stderr}");
    assert!(
        stderr.contains("another sweep") && stderr.contains("`sweep-tiny`"),
        "{stderr}"
    );
    assert!(
        stderr.contains("--fresh") && stderr.contains("--out"),
        "{stderr}"
    );
    assert_eq!(fs::read_to_string(out.join("rows.csv")).unwrap(), before);

    // The same sweep file with another scenario is another sweep, too.
    let edited = tmp.path().join("edited");
    fs::create_dir(&edited).unwrap();
    fs::copy(data("sweep-tiny.toml"), edited.join("sweep-tiny.toml")).unwrap();
    let scenario = fs::read_to_string(data("sweep-shift.toml")).unwrap();
    fs::write(
        edited.join("sweep-shift.toml"),
        scenario.replace("vehicle_kmh = 50.0", "vehicle_kmh = 55.0"),
    )
    .unwrap();
    let (code, _, stderr) = sweep(&[s(&edited.join("sweep-tiny.toml")), "--out", s(&out)]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("--fresh"), "{stderr}");

    // --fresh replaces the rows.
    let report = ok(&[
        s(&data("sweep-failing.toml")),
        "--out",
        s(&out),
        "--no-plots",
        "--fresh",
    ]);
    assert!(
        report.contains("3 run now (1 failed), 0 skipped"),
        "{report}"
    );
    assert_eq!(csv_rows(&out).1.len(), 3);
}

#[test]
fn bad_arguments_and_files_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");

    // Usage errors: clap's exit status 2.
    for args in [
        vec![s(&data("sweep-tiny.toml")), "--frobnicate"],
        vec![s(&data("sweep-tiny.toml")), "--jobs", "0"],
        vec![s(&data("sweep-tiny.toml")), "--jobs", "many"],
        vec![],
    ] {
        let (code, _, stderr) = sweep(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
    }

    // A missing sweep file.
    let missing = tmp.path().join("no-such-sweep.toml");
    let (code, _, stderr) = sweep(&[s(&missing), "--out", s(&out)]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains("no-such-sweep.toml"),
        "{stderr}"
    );

    // A bad sweep file: the sweep's own message (file and key).
    let bad = tmp.path().join("bad.toml");
    fs::write(
        &bad,
        "name = \"b\"\nmodel = \"nine-speed\"\nscenario = \"shift-4-5\"\n\
         [sampling]\nkind = \"grid\"\n[[vary]]\nname = \"a\"\nvalues = [1.0]\nscenario = \"pressure.FC9[0][0]\"\n",
    )
    .unwrap();
    let (code, _, stderr) = sweep(&[s(&bad), "--out", s(&out)]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("bad.toml") && stderr.contains("FC9"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Nothing was created for a sweep that cannot load.
    assert!(!out.exists());

    // An output directory that is not a store.
    fs::create_dir(&out).unwrap();
    fs::write(out.join("results.csv"), "t\n").unwrap();
    let (code, _, stderr) = sweep(&[s(&data("sweep-tiny.toml")), "--out", s(&out)]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("holds no sweep store"), "{stderr}");
    assert_eq!(fs::read_to_string(out.join("results.csv")).unwrap(), "t\n");

    // An output path that is a file.
    let file = tmp.path().join("file");
    fs::write(&file, "x").unwrap();
    let (code, _, stderr) = sweep(&[s(&data("sweep-tiny.toml")), "--out", s(&file)]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("not a directory"), "{stderr}");
}
