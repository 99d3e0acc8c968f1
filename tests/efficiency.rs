//! Meshing losses and the static efficiency (issue 10, elements 4 and 7).
//!
//! On one simple set (k = z_ring/z_sun = 3, basic efficiency η0 = 0.97) the
//! textbook efficiencies (e.g. Müller, *Epicyclic Drive Trains*, for a
//! simple planetary set with one member held):
//!
//! | held    | drive → output   | η                   |
//! |---------|------------------|---------------------|
//! | ring    | sun → carrier    | (1 + k·η0)/(1 + k)  |
//! | sun     | ring → carrier   | (k + η0)/(1 + k)    |
//! | carrier | sun → ring       | η0                  |
//!
//! from `orrery efficiency` (the analysis and the CLI's JSON) to 1e-12, and
//! from simulated steady states (output over input power) to 1e-4; then the
//! Simpson three-speed with lossy sets: static and simulated efficiency agree
//! in every gear and the losses add up to 1 − η; the energy audit closes with
//! the mesh channel; the Jacobian against central differences inside the
//! switching band.

mod common;

use assert_cmd::Command;
use orrery::compiler::analysis::efficiency;
use orrery::runtime::Model;
use orrery::sim::{Results, Scenario, energy_audit, simulate};

const K: f64 = 3.0;
const ETA0: f64 = 0.97;

/// A rig with the set's `drive` member behind clutch C1, `out` loaded and
/// `held` fixed to the housing.
fn stage(drive: &str, out: &str, held: &str, extra: &str) -> String {
    format!(
        "pub model Stage;\n\
         input member inp {{ inertia: 0.05 }}\n\
         member {drive} {{ inertia: 0.01 }}\n\
         output member {out} {{ inertia: 0.05 }}\n\
         fixed member {held};\n\
         gearset g: simple {{ sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90, efficiency: {ETA0}{extra} }}\n\
         friction wet {{ curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }}\n\
         clutch C1 from inp to {drive} {{ friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }}\n\
         engine on inp {{ torque: [0 => 100, 6000 => 100] }}\n\
         load drag on {out} {{ viscous: 20 }}\n\
         gears {{ 1: C1 }}\n"
    )
}

fn cases() -> [(&'static str, String, f64); 3] {
    [
        (
            "ring",
            stage("sun", "carrier", "ring", ""),
            (1.0 + K * ETA0) / (1.0 + K),
        ),
        (
            "sun",
            stage("ring", "carrier", "sun", ""),
            (K + ETA0) / (1.0 + K),
        ),
        ("carrier", stage("sun", "ring", "carrier", ""), ETA0),
    ]
}

fn run(model: &impl Model, toml: &str) -> Results {
    let scenario = Scenario::from_toml("steady.toml", toml).unwrap_or_else(|e| panic!("{e}"));
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn steady(gear: &str, duration: f64) -> String {
    format!(
        "name = \"steady\"\nduration = {duration}\nsample_interval = 0.01\n\
         throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-8\natol = 1e-8\n\
         [initial]\ngear = \"{gear}\"\ninput_rpm = 0.0\n"
    )
}

fn column<'r>(results: &'r Results, name: &str) -> &'r [f64] {
    let i = results
        .columns
        .iter()
        .position(|c| c.name == name)
        .unwrap_or_else(|| panic!("no column `{name}`"));
    &results.data[i]
}

/// Output over input power at the last sample: the viscous load's power over
/// the engine's.
fn simulated_efficiency(results: &Results, engine: &str, load: &str) -> f64 {
    let last = results.len() - 1;
    column(results, &format!("P_{load}"))[last] / column(results, &format!("P_{engine}"))[last]
}

#[test]
fn single_sets_match_the_closed_forms() {
    for (held, source, expected) in cases() {
        let compiled = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
        let e = efficiency(&compiled.topology, &[0]).expect("an efficiency");
        assert!(
            (e.efficiency - expected).abs() < 1e-12,
            "{held} fixed: η = {}, expected {expected}",
            e.efficiency
        );
        assert!(
            (e.losses[0] - (1.0 - expected)).abs() < 1e-12,
            "{held}: loss {:?}",
            e.losses
        );
    }
}

#[test]
fn the_cli_prints_the_closed_forms() {
    let dir = std::env::temp_dir().join(format!("orrery-efficiency-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (held, source, expected) in cases() {
        let path = dir.join(format!("{held}.gear"));
        std::fs::write(&path, &source).unwrap();
        let out = Command::cargo_bin("orrery")
            .unwrap()
            .args(["efficiency", "--json", "--gear", "1"])
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let eta = v["gears"][0]["efficiency"].as_f64().unwrap();
        assert!(
            (eta - expected).abs() < 1e-12,
            "{held} fixed: CLI η = {eta}, expected {expected}"
        );
        assert_eq!(v["gears"][0]["sets"]["g"]["eta0"].as_f64(), Some(ETA0));
    }
    let bad = Command::cargo_bin("orrery")
        .unwrap()
        .args(["efficiency", "--gear", "9"])
        .arg(dir.join("ring.gear"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown gear `9`"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulated_steady_states_reach_the_closed_forms() {
    for (held, source, expected) in cases() {
        let model = orrery::compiler::compile_str(&source).unwrap().model();
        let results = run(&model, &steady("1", 1.5));
        let eta = simulated_efficiency(&results, "inp", "drag");
        assert!(
            (eta - expected).abs() < 1e-4,
            "{held} fixed: simulated η = {eta}, expected {expected}"
        );
        // The ring drives when the sun is held: the factor is 1/η0 there.
        let factor = if held == "sun" { 1.0 / ETA0 } else { ETA0 };
        let last = results.len() - 1;
        let e_mesh = column(&results, "e_mesh_g")[last];
        assert!(
            (e_mesh - factor).abs() < 1e-9,
            "{held} fixed: e = {e_mesh}, expected {factor}"
        );
    }
}

/// The Simpson box with η0 = 0.96 on both sets and a firmer load: in every
/// gear the simulated steady state's efficiency is the static one, and the
/// static losses close the power balance.
#[test]
fn simpson_static_and_simulated_efficiencies_agree_in_every_gear() {
    let source = orrery::models::SIMPSON_SOURCE
        .replace("teeth: 30 / 70 }", "teeth: 30 / 70, efficiency: 0.96 }")
        .replace("viscous: 0.5", "viscous: 5");
    assert_eq!(source.matches("efficiency: 0.96").count(), 2);
    let compiled = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
    let topo = &compiled.topology;
    let model = compiled.model();
    let mut seen_lossy = 0;
    for gear in &topo.gears {
        let e = efficiency(topo, &gear.elements).expect("an efficiency");
        let lost: f64 = e.losses.iter().sum();
        assert!(
            (lost - (1.0 - e.efficiency)).abs() < 1e-12,
            "gear {}: {e:?}",
            gear.name
        );
        assert!(
            e.losses.iter().all(|&l| l >= -1e-15),
            "gear {}: {:?}",
            gear.name,
            e.losses
        );
        if e.efficiency < 1.0 - 1e-9 {
            seen_lossy += 1;
        }
        let results = run(&model, &steady(&gear.name, 4.0));
        let engine = topo.members[topo.input].name.clone();
        let eta = simulated_efficiency(&results, &engine, "drag");
        assert!(
            (eta - e.efficiency).abs() < 1e-4,
            "gear {}: simulated η = {eta}, static {}",
            gear.name,
            e.efficiency
        );
    }
    assert_eq!(seen_lossy, 2, "1st and 2nd lose power, 3rd is direct");
}

#[test]
fn energy_audit_closes_with_mesh_losses() {
    for (held, source, _) in cases() {
        let model = orrery::compiler::compile_str(&source)
            .unwrap()
            .audited()
            .model();
        let results = run(&model, &steady("1", 1.5));
        let audit = energy_audit(&model, &results).expect("an audit model");
        let mesh = audit
            .dissipated_j
            .iter()
            .find(|(n, _)| n == "W_mesh")
            .map(|d| d.1)
            .expect("the mesh channel");
        assert!(mesh > 0.005 * audit.engine_work_j, "{held}: {audit:?}");
        assert!(
            audit.residual_j.abs() <= 1e-6 * audit.engine_work_j,
            "{held}: residual {:e} J of {} J",
            audit.residual_j,
            audit.engine_work_j
        );
    }
}

#[test]
fn lossless_models_keep_eight_audit_channels() {
    let compiled = orrery::compiler::compile_str(orrery::models::SIMPSON_SOURCE).unwrap();
    let d = compiled.audited().model();
    assert_eq!(d.description().audit.len(), 8);
}

/// Inside the switching band (a wide band of 5 kW, so relative powers of
/// hundreds to thousands of watts sit on the tanh's slope) every Jacobian entry matches
/// central differences.
#[test]
fn jacobian_matches_central_differences_in_the_band() {
    for held in ["ring", "sun", "carrier"] {
        let source = match held {
            "ring" => stage("sun", "carrier", "ring", ", loss_band: 5000"),
            "sun" => stage("ring", "carrier", "sun", ", loss_band: 5000"),
            _ => stage("sun", "ring", "carrier", ", loss_band: 5000"),
        };
        let model = orrery::compiler::compile_str(&source).unwrap().model();
        let d = model.description();
        let n = d.n();
        let x: Vec<f64> = (0..n)
            .map(|i| match d.states[i].kind {
                orrery::runtime::model::StateKind::Pressure => 6e5,
                orrery::runtime::model::StateKind::FrictionState => 2e-5,
                orrery::runtime::model::StateKind::GearSetTwist => 1e-5,
                _ => 3.0 + 1.7 * i as f64,
            })
            .collect();
        let u = vec![0.7, 8e5];
        let du = vec![0.0; 2];
        let mut out = vec![0.0; d.outputs.len()];
        model.outputs(0.1, &x, &u, &du, &mut out);
        let p_rel = d
            .outputs
            .iter()
            .position(|o| o.name == "P_rel_g")
            .map(|i| out[i])
            .unwrap();
        assert!(
            p_rel.abs() < 5000.0 && p_rel.abs() > 100.0,
            "{held}: P_rel = {p_rel} W, not in the band"
        );
        common::assert_jacobian_matches_central_differences(&model, 0.1, &x, &u, &du, held);
    }
}

#[test]
fn bad_efficiencies_are_spanned_errors() {
    let source = stage("sun", "carrier", "ring", "")
        .replace("efficiency: 0.97", "efficiency: 1.2, loss_band: -1");
    let Err(errors) = orrery::compiler::compile_str(&source) else {
        panic!("compiled");
    };
    let text = errors.to_string();
    assert!(
        text.contains("efficiency of gear set `g` must be in (0, 1] (got 1.2)"),
        "{text}"
    );
    assert!(
        text.contains("loss_band of gear set `g` must be positive (got -1)"),
        "{text}"
    );
    let source = stage("sun", "carrier", "ring", "").replace("efficiency: 0.97", "loss_band: 5");
    let Err(errors) = orrery::compiler::compile_str(&source) else {
        panic!("compiled");
    };
    assert!(
        errors
            .to_string()
            .contains("gear set `g` has a loss_band but no efficiency")
    );
}

// The generated path: the ring-fixed case through `transmission!`.
orrery::transmission! {
    /// Sun driven through C1, ring bolted to the case, lossy set: η = (1 + k·η0)/(1 + k).
    pub model LossyStage;
    input member inp { inertia: 0.05 }
    member sun { inertia: 0.01 }
    output member carrier { inertia: 0.05 }
    fixed member ring;
    gearset g: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90, efficiency: 0.97 }
    friction wet { curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }
    clutch C1 from inp to sun { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
    engine on inp { torque: [0 => 100, 6000 => 100] }
    load drag on carrier { viscous: 20 }
    gears { 1: C1 }
}

#[test]
fn generated_lossy_model_reaches_the_closed_form_like_the_interpreted_one() {
    let generated = lossy_stage::LossyStage::new([0.0; lossy_stage::M]);
    let a = run(&generated, &steady("1", 1.5));
    let (_, source, expected) = cases().into_iter().next().unwrap();
    let b = run(
        &orrery::compiler::compile_str(&source).unwrap().model(),
        &steady("1", 1.5),
    );
    let eta = simulated_efficiency(&a, "inp", "drag");
    assert!(
        (eta - expected).abs() < 1e-4,
        "generated: η = {eta}, expected {expected}"
    );
    assert_eq!(a.columns.len(), b.columns.len());
    for (x, y) in a.data.iter().zip(&b.data) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 1e-9 * (1.0 + p.abs()), "{p} vs {q}");
        }
    }
}

/// η0 and the band set at run time are checked before the run like every
/// parameter with a role: η0 in (0, 1] (0 divides by zero, above 1 the set
/// would make power), the band > 0.
#[test]
fn efficiencies_set_at_run_time_are_checked() {
    let (_, source, _) = cases().into_iter().next().unwrap();
    for (name, value, words) in [
        ("eta0_g", 1.2, "finite and in (0, 1]"),
        ("eta0_g", 0.0, "finite and in (0, 1]"),
        ("P_th_g", 0.0, "finite and > 0"),
    ] {
        let mut model = orrery::compiler::compile_str(&source).unwrap().model();
        let d = model.description();
        let id = d.params.iter().position(|p| p.name == name).expect(name);
        let id = orrery::runtime::model::ParamId(id as u32);
        drop(d);
        model.set_param(id, value);
        let scenario = Scenario::from_toml("steady.toml", &steady("1", 0.1)).unwrap();
        let e = simulate(&model, &scenario, &mut |_| {}).expect_err("refused");
        let text = e.to_string();
        assert!(
            text.contains(&format!("parameter `{name}`")) && text.contains(words),
            "{text}"
        );
    }
}
