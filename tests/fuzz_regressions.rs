//! Inputs found by the fuzz targets under `fuzz/` (see the README's
//! "Robustness" section), kept as ordinary tests: each once hung, ran out
//! of memory or panicked, and must now be refused with a clear error that
//! names the key (or run to the end).

use orrery::sim::Scenario;

/// The error of a scenario that must be refused.
fn refused(text: &str) -> String {
    match Scenario::from_toml("fuzz.toml", text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const HEAD: &str = "name = \"s\"\nduration = 0.002\n";
const INITIAL: &str = "[initial]\ngear = \"1\"\ninput_rpm = 1000.0\n";

/// `sample_interval = 1e-12` over 2 ms is 2e9 samples: the run sampled
/// until memory ran out (libFuzzer: timeout, then out of memory).
#[test]
fn a_tiny_sample_interval_is_refused() {
    let e = refused(&format!("{HEAD}sample_interval = 1e-12\n{INITIAL}"));
    assert!(e.starts_with("fuzz.toml: key `sample_interval`:"), "{e}");
    assert!(
        e.contains("2.000e9 samples") && e.contains("at most 1e6"),
        "{e}"
    );
    // A long run at the default 1 ms interval: 2000 s is 2e6 samples.
    let e = refused("name = \"s\"\nduration = 2000.0\n[initial]\ngear = \"1\"\n");
    assert!(
        e.contains("key `sample_interval`") && e.contains("`duration`"),
        "{e}"
    );
    // The limit itself is allowed.
    let ok = "name = \"s\"\nduration = 1000.0\n[initial]\ngear = \"1\"\n";
    Scenario::from_toml("ok.toml", ok).unwrap_or_else(|e| panic!("{e}"));
}

/// `controller.period = 1e-12`: every period ends an integration step, so
/// a 2 ms run never finished (libFuzzer: timeout).
#[test]
fn a_tiny_controller_period_is_refused() {
    let e = refused(&format!(
        "{HEAD}{INITIAL}[controller]\nperiod = 1e-12\norder = [\"1\", \"2\", \"3\"]\n"
    ));
    assert!(e.starts_with("fuzz.toml: key `controller.period`:"), "{e}");
    assert!(e.contains("control periods"), "{e}");
}

/// Tolerances far below double precision: the step size collapsed and a
/// 2 ms run never finished (libFuzzer: timeout), for `rtol` and for `atol`.
#[test]
fn tolerances_below_round_off_are_refused() {
    for (rtol, atol, key) in [
        ("1e-300", "1e-6", "solver.rtol"),
        ("1e-6", "1e-300", "solver.atol"),
        ("1e-15", "1e-6", "solver.rtol"),
    ] {
        let e = refused(&format!(
            "{HEAD}[solver]\nrtol = {rtol}\natol = {atol}\n{INITIAL}"
        ));
        assert!(e.starts_with(&format!("fuzz.toml: key `{key}`:")), "{e}");
        assert!(e.contains("expected a tolerance ≥ 1e-14"), "{e}");
    }
    // 1e-14 is accepted (and such a run finishes: checked by hand under the
    // fuzz target, 1.2 s for 2 ms of both built-in models under ASan).
    let ok = format!("{HEAD}[solver]\nrtol = 1e-14\natol = 1e-14\n{INITIAL}");
    Scenario::from_toml("ok.toml", &ok).unwrap_or_else(|e| panic!("{e}"));
}
