//! A gearbox declared inline with `transmission!` and simulated with a
//! scenario file: `cargo run --release --example inline_shift` (or pass
//! another scenario file as the argument).
//!
//! The generated model implements `orrery::runtime::Model`, so
//! `orrery::sim::simulate` runs it like any built-in model: the scenario
//! names its elements and gears, and the shift controller works out the
//! off-going and on-coming elements from its gears table.

use orrery::sim::{Scenario, energy_audit, simulate};

orrery::transmission! {
    /// Two speeds from one simple set: 1st with the ring braked
    /// (sun in, carrier out, i = 1 + k), 2nd locked up by clutch L.
    pub model TwoSpeed;
    input member sun { inertia: 0.02 }
    member ring { inertia: 0.05 }
    output member carrier { inertia: 0.5 }
    gearset P: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 60 }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
    clutch L from sun to carrier { friction: wet, plates: 6, radius: 0.1, piston: 0.01, spring: 1000 }
    engine on sun { torque: [0 => 150, 4000 => 150, 6000 => 0] }
    load drag on carrier { viscous: 0.5 }
    gears { 1: B, 2: L }
}

fn main() {
    let scenario = match std::env::args().nth(1) {
        Some(path) => std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read `{path}`: {e}"))
            .and_then(|text| Scenario::from_toml(&path, &text).map_err(|e| e.to_string())),
        None => Scenario::from_toml(
            "examples/inline_shift.toml",
            include_str!("inline_shift.toml"),
        )
        .map_err(|e| e.to_string()),
    };
    let scenario = scenario.unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let model = two_speed::TwoSpeed::new([0.0; two_speed::M]);
    let results = simulate(&model, &scenario, &mut |_| {}).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    for e in &results.events {
        println!("{:8.3} s  {:<12} {}", e.t, e.kind, e.detail);
    }
    let (w_in, w_out) = (results.layout.input_speed, results.layout.output_speed);
    let end = results.len() - 1;
    println!(
        "at the end: ω_in/ω_out = {:.4} (2nd is direct: 1)",
        results.data[w_in][end] / results.data[w_out][end]
    );
    // The energy audit needs the model's audit variant; a plain model has none.
    match energy_audit(&model, &results) {
        Some(a) => println!(
            "energy residual {:.2e} of the engine work",
            a.relative_residual
        ),
        None => println!("(no energy audit: `TwoSpeed` is not an audit variant)"),
    }
}
