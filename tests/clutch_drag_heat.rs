//! Open-clutch drag and the plate-pack temperature (issue 10, elements 5 and
//! 6), against closed forms on two inertias joined only by an open clutch
//! (no pressure, no throttle, no load):
//!
//! - the slip s = ω_in − ω_out obeys ṡ = −d·J*·s with J* = 1/J_in + 1/J_out,
//!   so s(t) = s0·exp(−d·J*·t); with a fade speed ω_f the drag is
//!   d·s/(1 + (s/ω_f)²) and ln(s/s0) + (s² − s0²)/(2ω_f²) = −d·J*·t;
//! - with no cooling the pack holds all the heat: C·ΔT = ½·J_red·(s0² − s²),
//!   J_red = 1/J*; once the slip has died away ΔT falls as exp(−h·t/C).
//!
//! Then the energy audit with drag and heat, the Jacobian against central
//! differences with every option on, and the errors.

mod common;

use orrery::runtime::Model;
use orrery::sim::{Results, Scenario, energy_audit, simulate};

const J_IN: f64 = 0.05;
const J_OUT: f64 = 0.2;
const D: f64 = 0.02;
const S0: f64 = 300.0;

fn model(options: &str) -> String {
    format!(
        "pub model Pair;\n\
         input member inp {{ inertia: {J_IN} }}\n\
         output member out {{ inertia: {J_OUT} }}\n\
         friction wet {{ curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }}\n\
         clutch C from inp to out {{ friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000{options} }}\n\
         engine on inp {{ torque: [0 => 100, 6000 => 100] }}\n\
         gears {{ 1: C }}\n"
    )
}

/// Open clutch, no throttle: the input at S0, the output at rest.
fn coast(duration: f64) -> String {
    let rpm = S0 * 30.0 / std::f64::consts::PI;
    format!(
        "name = \"coast\"\nduration = {duration}\nsample_interval = 0.01\n\
         throttle = [[0.0, 0.0]]\n[solver]\nrtol = 1e-10\natol = 1e-10\n\
         [initial]\nengaged = []\ninput_rpm = {rpm}\noutput_rpm = 0.0\n"
    )
}

fn run(model: &impl Model, toml: &str) -> Results {
    let scenario = Scenario::from_toml("coast.toml", toml).unwrap_or_else(|e| panic!("{e}"));
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn column<'r>(results: &'r Results, name: &str) -> &'r [f64] {
    let i = results
        .columns
        .iter()
        .position(|c| c.name == name)
        .unwrap_or_else(|| panic!("no column `{name}`"));
    &results.data[i]
}

const J_STAR: f64 = 1.0 / J_IN + 1.0 / J_OUT;

#[test]
fn viscous_drag_decays_the_slip_exponentially() {
    let m = orrery::compiler::compile_str(&model(&format!(", drag: {D}")))
        .unwrap_or_else(|e| panic!("{e}"))
        .model();
    let r = run(&m, &coast(2.0));
    let (t, s) = (r.time(), column(&r, "slip_C"));
    let mut worst = 0.0f64;
    for k in 0..t.len() {
        let exact = S0 * (-D * J_STAR * t[k]).exp();
        worst = worst.max((s[k] / exact - 1.0).abs());
    }
    assert!(worst < 1e-6, "largest relative deviation {worst:e}");
    // The friction itself carries nothing: the clamp force is zero.
    assert!(column(&r, "F_N_C").iter().all(|&f| f == 0.0));
}

#[test]
fn fading_drag_follows_its_implicit_closed_form() {
    let wf = 100.0;
    let m = orrery::compiler::compile_str(&model(&format!(", drag: {D}, drag_fade: {wf}")))
        .unwrap()
        .model();
    let r = run(&m, &coast(2.0));
    let (t, s) = (r.time(), column(&r, "slip_C"));
    let mut worst = 0.0f64;
    for k in 0..t.len() {
        let residual =
            (s[k] / S0).ln() + (s[k] * s[k] - S0 * S0) / (2.0 * wf * wf) + D * J_STAR * t[k];
        worst = worst.max(residual.abs());
    }
    assert!(worst < 1e-6, "largest residual {worst:e}");
    // Above the fade speed the drag is below the plain viscous value.
    let td = column(&r, "T_drag_C");
    assert!(
        (td[0] - D * S0 / (1.0 + (S0 / wf).powi(2))).abs() < 1e-9,
        "{}",
        td[0]
    );
}

#[test]
fn the_pack_stores_the_heat_then_gives_it_to_the_oil() {
    let c = 400.0;
    // No cooling: C·ΔT is the kinetic energy the slip has lost.
    let m = orrery::compiler::compile_str(&model(&format!(", drag: {D}, heat_capacity: {c}")))
        .unwrap()
        .model();
    let r = run(&m, &coast(2.0));
    let (s, rise) = (column(&r, "slip_C"), column(&r, "dT_C"));
    let j_red = 1.0 / J_STAR;
    for k in 0..r.len() {
        let heat = 0.5 * j_red * (S0 * S0 - s[k] * s[k]);
        assert!(
            (c * rise[k] - heat).abs() <= 1e-6 * (0.5 * j_red * S0 * S0),
            "sample {k}: C·ΔT = {} J, lost {heat} J",
            c * rise[k]
        );
    }
    let pack = column(&r, "T_pack_C");
    assert!(
        (pack[0] - 80.0).abs() < 1e-12,
        "starts at the default oil temperature"
    );
    // Cooling: a strong drag stops the slip within a second, then ΔT decays
    // with the time constant C/h.
    let h = 20.0;
    let m = orrery::compiler::compile_str(&model(&format!(
        ", drag: 2.0, heat_capacity: {c}, cooling: {h}, oil_temperature: 60"
    )))
    .unwrap()
    .model();
    let r = run(&m, &coast(30.0));
    let (t, rise, s) = (r.time(), column(&r, "dT_C"), column(&r, "slip_C"));
    let k1 = t.iter().position(|&x| x >= 10.0).unwrap();
    let k2 = t.iter().position(|&x| x >= 30.0 - 1e-9).unwrap();
    assert!(s[k1].abs() < 1e-9 * S0, "slip left at 10 s: {}", s[k1]);
    let expected = (-h / c * (t[k2] - t[k1])).exp();
    let ratio = rise[k2] / rise[k1];
    assert!(
        (ratio / expected - 1.0).abs() < 1e-6,
        "ΔT ratio {ratio}, expected {expected}"
    );
    assert!((column(&r, "T_pack_C")[k1] - 60.0 - rise[k1]).abs() < 1e-12);
}

#[test]
fn energy_audit_closes_with_drag_and_heat() {
    let source = model(
        ", drag: 0.05, drag_fade: 150, heat_capacity: 300, cooling: 5, mu_temperature: -0.002",
    );
    let m = orrery::compiler::compile_str(&source)
        .unwrap()
        .audited()
        .model();
    // Full throttle with the clutch filling at 0.2 s: drag, then friction.
    let toml = "name = \"engage\"\nduration = 1.0\nsample_interval = 0.005\n\
                throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-8\natol = 1e-8\n\
                [initial]\nengaged = []\ninput_rpm = 2000.0\noutput_rpm = 0.0\n\
                [pressure]\nC = [[0.0, 0.0], [0.2, 0.0], [0.3, 8.0]]\n";
    let r = run(&m, toml);
    let audit = energy_audit(&m, &r).expect("an audit model");
    assert!(audit.engine_work_j > 100.0, "{audit:?}");
    let turned =
        audit.kinetic_change_j.abs() + audit.dissipated_j.iter().map(|d| d.1.abs()).sum::<f64>();
    assert!(audit.residual_j.abs() <= 1e-6 * turned, "{audit:?}");
    let rise = column(&r, "dT_C");
    assert!(
        rise[r.len() - 1] > 0.1,
        "the engagement heated the pack: ΔT = {}",
        rise[r.len() - 1]
    );
}

#[test]
fn jacobian_matches_central_differences_with_every_option() {
    let source = model(
        ", drag: 0.05, drag_fade: 150, heat_capacity: 300, cooling: 5, mu_temperature: -0.002",
    );
    let m = orrery::compiler::compile_str(&source).unwrap().model();
    let d = m.description();
    let n = d.n();
    use orrery::runtime::model::StateKind;
    for slip_sign in [1.0, -1.0] {
        let x: Vec<f64> = (0..n)
            .map(|i| match d.states[i].kind {
                StateKind::MemberSpeed if i == 0 => 200.0,
                StateKind::MemberSpeed => 200.0 - slip_sign * 120.0,
                StateKind::Pressure => 6e5,
                StateKind::FrictionState => 2e-5,
                StateKind::Temperature => 35.0,
                _ => 0.0,
            })
            .collect();
        let u = vec![0.7, 8e5];
        let du = vec![0.0; 2];
        let _ = common::assert_jacobian_matches_central_differences(
            &m,
            0.1,
            &x,
            &u,
            &du,
            &format!("slip sign {slip_sign}"),
        );
    }
}

#[test]
fn options_without_their_model_are_errors() {
    let source =
        model(", drag: -1, drag_fade: 0, cooling: 3, oil_temperature: 70, heat_capacity: 0");
    let Err(errors) = orrery::compiler::compile_str(&source) else {
        panic!("compiled");
    };
    let text = errors.to_string();
    for expected in [
        "drag of clutch `C` must not be negative (got -1)",
        "drag_fade of clutch `C` must be positive (got 0)",
        "heat_capacity of clutch `C` must be positive (got 0)",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in:\n{text}");
    }
    let source = model(", drag_fade: 10, cooling: 3");
    let Err(errors) = orrery::compiler::compile_str(&source) else {
        panic!("compiled");
    };
    let text = errors.to_string();
    for expected in [
        "clutch `C` has a drag_fade but no drag",
        "clutch `C` has a cooling but no heat_capacity (the thermal model's)",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in:\n{text}");
    }
}

/// The shift metrics' peak temperature (null before there was a thermal
/// model) is the pack temperature's maximum over the shift's window, in K.
#[test]
fn shift_metrics_report_the_peak_pack_temperature() {
    use orrery::sim::metrics::{MetricOptions, shift_metrics};
    let source = orrery::models::SIMPSON_SOURCE
        .replace("spring: 1000 }", "spring: 1000, heat_capacity: 500 }");
    assert_eq!(source.matches("heat_capacity").count(), 4);
    let m = orrery::compiler::compile_str(&source).unwrap().model();
    let scenario = Scenario::built_in("simpson-1-2-3").unwrap();
    let r = simulate(&m, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let shifts = shift_metrics(&r, &MetricOptions::default());
    assert_eq!(shifts.len(), 2, "{shifts:#?}");
    let t = r.time();
    let mut heated = 0;
    for s in &shifts {
        for e in &s.elements {
            let pack = column(&r, &format!("T_pack_{}", e.name));
            let [t0, t1] = s.window_s;
            let sampled = (0..t.len())
                .filter(|&k| t[k] >= t0 && t[k] <= t1)
                .map(|k| pack[k])
                .fold(f64::NEG_INFINITY, f64::max);
            let peak = e.peak_temperature_k.expect("a thermal model") - 273.15;
            // The window's ends are interpolated, so the peak is at least
            // the sampled maximum and within a sample's change of it.
            assert!(
                peak >= sampled - 1e-9 && peak - sampled < 0.5,
                "{}: {peak} vs {sampled}",
                e.name
            );
            assert!(peak >= 80.0 - 1e-9);
            if peak > 81.0 {
                heated += 1;
            }
        }
    }
    assert!(
        heated >= 2,
        "the on-coming elements heat up in their shifts"
    );
}

/// Drag, fade speed, heat capacity and cooling set at run time are checked
/// before the run.
#[test]
fn drag_and_heat_parameters_set_at_run_time_are_checked() {
    let source = model(", drag: 0.05, drag_fade: 150, heat_capacity: 300, cooling: 5");
    for (name, value, words) in [
        ("d_drag_C", -1.0, "finite and >= 0"),
        ("w_fade_C", 0.0, "finite and > 0"),
        ("C_th_C", 0.0, "finite and > 0"),
        ("h_th_C", -2.0, "finite and >= 0"),
    ] {
        let mut m = orrery::compiler::compile_str(&source).unwrap().model();
        let id = m
            .description()
            .params
            .iter()
            .position(|p| p.name == name)
            .expect(name);
        m.set_param(orrery::runtime::model::ParamId(id as u32), value);
        let scenario = Scenario::from_toml("coast.toml", &coast(0.1)).unwrap();
        let e = simulate(&m, &scenario, &mut |_| {}).expect_err("refused");
        let text = e.to_string();
        assert!(
            text.contains(&format!("parameter `{name}`")) && text.contains(words),
            "{text}"
        );
    }
}
