//! Scenario files: arbitrary text through `Scenario::from_toml` (TOML
//! syntax, types, the scenario's own validation), and every scenario that
//! passes is checked against the two built-in models' topologies and run by
//! `orrery::sim::simulate` for at most 2 ms of simulated time (the
//! resolution of elements, gears, inputs, the shift plan and the initial
//! speeds all happen before the integration starts). Errors are fine;
//! panics are not.
#![no_main]

use libfuzzer_sys::fuzz_target;
use orrery::models::{nine_speed, simpson};
use orrery::sim::{Scenario, simulate};
use orrery_fuzz::MAX_TEXT;

/// Simulated time per run: enough for a few integration steps and control
/// periods, little enough for thousands of runs a second... or tens.
const MAX_DURATION: f64 = 2e-3;

/// Keeps one execution short without changing what is checked: the
/// duration (and the sampling and control rates with it) is capped. The
/// capped values still pass the scenario's validation (all positive).
fn cap(mut s: Scenario) -> Scenario {
    s.duration = s.duration.min(MAX_DURATION);
    s.sample_interval = s.sample_interval.max(s.duration / 50.0);
    if let Some(c) = &mut s.controller {
        c.period = c.period.max(s.duration / 20.0);
    }
    s
}

fuzz_target!(|data: &[u8]| {
    if data.len() > MAX_TEXT {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scenario::from_toml("fuzz.toml", text) {
        Ok(s) => {
            let s = cap(s);
            let simpson = simpson::Simpson::new([0.0; simpson::M]);
            let _ = simulate(&simpson, &s, &mut |_| {});
            let nine = nine_speed::NineSpeed::new([0.0; nine_speed::M]);
            let _ = simulate(&nine, &s, &mut |_| {});
        }
        Err(e) => {
            assert!(e.to_string().starts_with("fuzz.toml: "), "{e}");
        }
    }
});
