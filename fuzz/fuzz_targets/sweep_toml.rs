//! Sweep files: arbitrary text through `Sweep::from_toml` (TOML syntax and
//! types, the model and scenario it names, every `[[vary]]` target against
//! the base scenario and the model's parameters, the sampling, the bounds of
//! every run's parameter values). A sweep that loads builds the scenario of
//! its first and last run (the path edits of `apply`), and when those are
//! short it runs them: a run must come back as a row with one value per
//! column, and a panic inside the simulator (which a sweep turns into a
//! failed row so the sweep goes on) is a crash here. Errors are fine;
//! panics are not.
//!
//! Relative paths resolve in `tests/data/`, so the checked-in sweeps there
//! (and their `sweep-shift.toml`) are reachable, as are the built-in models
//! and scenarios by name.
#![no_main]

use libfuzzer_sys::fuzz_target;
use orrery::sweep::row::Row;
use orrery::sweep::spec::Sweep;
use orrery_fuzz::MAX_TEXT;
use std::path::Path;

/// A run is simulated only if its scenario is at most this long and
/// records at most [`MAX_SAMPLES`] samples: one execution stays well under
/// a second, and a varied `duration` of 1e9 s is still parsed and applied.
const MAX_DURATION: f64 = 2.0;
const MAX_SAMPLES: f64 = 5000.0;

fn check_row(sweep: &Sweep, index: usize, row: &Row) {
    assert_eq!(row.values.len(), sweep.columns().len(), "run {index}");
    assert_eq!(row.run(), Some(index));
    let text = format!("{:?}", row.values);
    assert!(
        !text.contains("the simulator panicked"),
        "run {index} panicked: {text}"
    );
}

fuzz_target!(|data: &[u8]| {
    if data.len() > MAX_TEXT {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let base = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data"));
    let sweep = match Sweep::from_toml("fuzz.toml", text, base) {
        Ok(s) => s,
        Err(e) => {
            // Every error names the file it is about (the sweep, or the
            // model or scenario it points at) and says something.
            assert!(!e.file.is_empty() && !e.message.trim().is_empty(), "{e}");
            return;
        }
    };
    assert!(!sweep.is_empty());
    assert_eq!(sweep.fingerprint(), sweep.fingerprint());
    let last = sweep.len() - 1;
    for index in [0, last] {
        let Ok(scenario) = sweep.scenario(index) else {
            continue;
        };
        let short = scenario.duration <= MAX_DURATION
            && scenario.duration / scenario.sample_interval <= MAX_SAMPLES
            && scenario
                .controller
                .as_ref()
                .is_none_or(|c| scenario.duration / c.period <= MAX_SAMPLES);
        if short {
            check_row(&sweep, index, &sweep.run(index));
        }
    }
    // A run index past the end is a failed row, not a panic.
    check_row(&sweep, sweep.len(), &sweep.run(sweep.len()));
});
