//! Runs a built-in scenario on the generated nine-speed audit model and
//! prints its events and a few sampled values:
//! `cargo run --release --example scenario_summary -- take-off`.

use orrery::models::nine_speed_audit::{self, NineSpeedAudit};
use orrery::sim::{Scenario, simulate};

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "take-off".into());
    let scenario = match Scenario::built_in(&name) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let model = NineSpeedAudit::new([0.0; nine_speed_audit::M]);
    let results = match simulate(&model, &scenario, &mut |_| {}) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    println!("{:?}", results.stats);
    for e in &results.events {
        println!("{:8.4} s  {:<12} {}", e.t, e.kind, e.detail);
    }
    let cols = [
        "rpm_in", "rpm_out", "v_kmh", "p_FC1", "mu_FC1", "T_FC1", "slip_FC1", "T_in", "gear",
    ];
    println!("{:>8} {}", "t", cols.map(|c| format!("{c:>12}")).join(""));
    let t = results.time();
    let step = (results.len() / 30).max(1);
    for k in (0..results.len()).step_by(step) {
        let row: Vec<String> = cols
            .iter()
            .map(|c| format!("{:>12.4}", results.column(c).map_or(f64::NAN, |v| v[k])))
            .collect();
        println!("{:8.3} {}", t[k], row.join(""));
    }
}
