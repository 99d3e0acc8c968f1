//! The torque converter with lock-up clutch (issue 10, element 3), on a
//! pump and a turbine joined by the converter and a lock-up clutch, the
//! turbine with a brake (for the stall test) and a viscous load:
//!
//! - stall (turbine held, flat engine torque T_e): the pump settles where
//!   K*(0)·ω_p² = T_e, i.e. ω_p = K(0)·√T_e with K = 1/√K*, and the turbine
//!   delivers TR(0)·T_e;
//! - lock-up: once the lock-up clutch holds, the converter carries nothing
//!   (SR = 1) and the clutch carries the engine torque;
//! - coast: the turbine drives the pump through the same table without a
//!   singularity at SR = 1;
//! - in every run the hydraulic loss is ≥ 0 at every sample and the energy
//!   audit (with its converter channel) closes to 1e-6;
//! - the Jacobian against central differences, at standstill, near SR = 1
//!   and in coast; the checker's errors for bad tables.

mod common;

use common::{Rng, assert_jacobian_matches_central_differences, random_point};
use orrery::runtime::Model;
use orrery::sim::{Results, Scenario, energy_audit, simulate};

/// K*(0), N·m/(rad/s)², and TR(0).
const K0: f64 = 4.0e-3;
const TR0: f64 = 2.0;
/// The flat engine torque, N·m.
const TE: f64 = 200.0;

fn source(tables: &str) -> String {
    format!(
        "pub model Converter;\n\
         input member pump {{ inertia: 0.2 }}\n\
         output member turbine {{ inertia: 0.1 }}\n\
         torque_converter TC from pump to turbine {{ {tables} }}\n\
         friction wet {{ curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }}\n\
         /// The lock-up clutch, in parallel with the converter.\n\
         clutch LU from pump to turbine {{ friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 500 }}\n\
         /// Holds the turbine for the stall test.\n\
         brake B on turbine {{ friction: wet, plates: 6, radius: 0.1, piston: 0.02, spring: 1000 }}\n\
         engine on pump {{ torque: [0 => {TE}, 6000 => {TE}] }}\n\
         load drag on turbine {{ viscous: 1.0 }}\n"
    )
}

fn tables() -> String {
    format!(
        "torque_factor: [0 => {K0}, 0.6 => 3.6e-3, 0.9 => 2.0e-3, 1 => 0], \
         torque_ratio: [0 => {TR0}, 0.6 => 1.4, 0.9 => 1.0, 1 => 1.0]"
    )
}

fn audited() -> impl Model {
    orrery::compiler::compile_str(&source(&tables()))
        .unwrap_or_else(|e| panic!("{e}"))
        .audited()
        .model()
}

fn run(model: &impl Model, toml: &str) -> Results {
    let scenario = Scenario::from_toml("tc.toml", toml).unwrap_or_else(|e| panic!("{e}"));
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn column<'r>(r: &'r Results, name: &str) -> &'r [f64] {
    r.column(name)
        .unwrap_or_else(|| panic!("no column `{name}`"))
}

/// The loss is never negative and the audit closes.
fn assert_loss_and_audit(m: &impl Model, r: &Results, what: &str) {
    let loss = column(r, "P_TC");
    let scale = column(r, "P_pump")
        .iter()
        .fold(1.0f64, |a, p| a.max(p.abs()));
    for (k, &p) in loss.iter().enumerate() {
        assert!(
            p >= -1e-9 * scale,
            "{what}: loss {p} W at t = {}",
            r.time()[k]
        );
    }
    let audit = energy_audit(m, r).expect("an audit model");
    let converter = audit
        .dissipated_j
        .iter()
        .find(|d| d.0 == "W_converter")
        .unwrap_or_else(|| panic!("{what}: no converter channel in {audit:?}"));
    assert!(converter.1 >= 0.0, "{what}: {audit:?}");
    let turned =
        audit.kinetic_change_j.abs() + audit.dissipated_j.iter().map(|d| d.1.abs()).sum::<f64>();
    assert!(audit.residual_j.abs() <= 1e-6 * turned, "{what}: {audit:?}");
}

#[test]
fn stall_reaches_the_closed_form_speed_and_torque_ratio() {
    let m = audited();
    let toml = "name = \"stall\"\nduration = 3.0\nsample_interval = 0.01\n\
                throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-10\natol = 1e-10\n\
                [initial]\nengaged = [\"B\"]\ninput_rpm = 0.0\n\
                [pressure]\nB = [[0.0, 20.0]]\n";
    let r = run(&m, toml);
    let last = r.len() - 1;
    let w_p = column(&r, "omega_pump")[last];
    let expected = (1.0 / K0.sqrt()) * TE.sqrt();
    assert!(
        (w_p / expected - 1.0).abs() < 1e-6,
        "ω_p = {w_p}, K(0)·√T_e = {expected}"
    );
    let t_t = column(&r, "T_turbine_TC")[last];
    assert!((t_t / (TR0 * TE) - 1.0).abs() < 1e-6, "T_t = {t_t}");
    // The stator takes the difference, (TR − 1)·T_p.
    let t_s = column(&r, "T_stator_TC")[last];
    assert!((t_s / ((TR0 - 1.0) * TE) - 1.0).abs() < 1e-6, "T_s = {t_s}");
    assert!(column(&r, "omega_turbine")[last].abs() < 1e-6);
    assert_loss_and_audit(&m, &r, "stall");
}

#[test]
fn lock_up_moves_all_torque_to_the_clutch() {
    let m = audited();
    // The converter slipping at full throttle, then the lock-up clutch
    // filling from 1 s; the load settles the locked pair at T_e/d.
    let toml = "name = \"lock-up\"\nduration = 6.0\nsample_interval = 0.01\n\
                throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-9\natol = 1e-9\n\
                [initial]\nengaged = []\ninput_rpm = 1500.0\noutput_rpm = 800.0\n\
                [pressure]\nLU = [[0.0, 0.0], [1.0, 0.0], [1.3, 12.0]]\n";
    let r = run(&m, toml);
    let t = r.time();
    let (pump, lu) = (column(&r, "T_pump_TC"), column(&r, "T_LU"));
    let before = (0..t.len()).rfind(|&k| t[k] < 1.0).unwrap();
    assert!(
        pump[before] > 0.2 * TE,
        "the converter carried {} N·m",
        pump[before]
    );
    let last = r.len() - 1;
    assert!(
        pump[last].abs() < 1e-3 * TE,
        "converter still carries {}",
        pump[last]
    );
    assert!(
        (lu[last] / TE - 1.0).abs() < 1e-3,
        "lock-up clutch carries {}",
        lu[last]
    );
    let sr = column(&r, "SR_TC")[last];
    assert!((sr - 1.0).abs() < 1e-4, "SR = {sr}");
    assert_loss_and_audit(&m, &r, "lock-up");
}

#[test]
fn coasting_the_turbine_drives_the_pump_without_a_singularity() {
    let m = audited();
    // Throttle closed, turbine at twice the pump's speed: SR from 2 down
    // through 1 as the pump catches up.
    let toml = "name = \"coast\"\nduration = 2.0\nsample_interval = 0.005\n\
                throttle = [[0.0, 0.0]]\n[solver]\nrtol = 1e-9\natol = 1e-9\n\
                [initial]\nengaged = []\ninput_rpm = 1000.0\noutput_rpm = 2000.0\n";
    let r = run(&m, toml);
    let (pump, sr) = (column(&r, "T_pump_TC"), column(&r, "SR_TC"));
    assert!(sr[0] > 1.9, "SR starts at {}", sr[0]);
    assert!(pump[1] < 0.0, "in coast the pump is driven: {}", pump[1]);
    for k in 0..r.len() {
        assert!(
            pump[k].is_finite() && sr[k].is_finite(),
            "t = {}",
            r.time()[k]
        );
    }
    assert_loss_and_audit(&m, &r, "coast");
}

#[test]
fn the_jacobian_matches_central_differences() {
    let m = orrery::compiler::compile_str(&source(&tables()))
        .unwrap()
        .model();
    let d = m.description();
    let (p, t) = (d.member("pump").unwrap(), d.member("turbine").unwrap());
    let (sp, st) = (
        d.members[p.index()].speed.index(),
        d.members[t.index()].speed.index(),
    );
    let mut rng = Rng::new(3);
    for case in 0..60 {
        let (mut x, u, du) = random_point(&mut rng, &d);
        // Drive, near SR = 1 (both sides), coast, and slow pumps.
        let w = rng.uniform(50.0, 500.0);
        (x[sp], x[st]) = match case % 4 {
            0 => (w, w * rng.uniform(0.0, 0.95)),
            1 => (w, w * rng.uniform(0.97, 1.03)),
            2 => (w, w * rng.uniform(1.1, 3.0)),
            _ => (rng.uniform(0.1, 3.0), rng.uniform(-2.0, 5.0)),
        };
        assert_jacobian_matches_central_differences(&m, 0.0, &x, &u, &du, &format!("case {case}"));
    }
}

#[test]
fn bad_tables_are_errors_at_their_tokens() {
    let bad = source(
        "torque_factor: [0 => 4e-3, 0.7 => 3e-3, 0.6 => 2e-3, 1 => 0.001], \
         torque_ratio: [0 => 2.0, 0.8 => 1.5, 1 => 1.0]",
    );
    let errors = orrery::compiler::compile_str(&bad)
        .err()
        .expect("errors")
        .to_string();
    for expected in [
        "the speed ratios of torque_factor of torque converter `TC` must be strictly increasing (0.6 after 0.7)",
        "torque_factor of torque converter `TC` must be 0 at speed ratio 1 (equal speeds pass no torque), got 0.001",
        "torque_ratio of torque converter `TC` must be positive with torque ratio × speed ratio ≤ 1 (the efficiency), got 1.5 at 0.8",
    ] {
        assert!(
            errors.contains(expected),
            "missing `{expected}` in:\n{errors}"
        );
    }
    let short =
        source("torque_factor: [0.1 => 4e-3, 0.9 => 0], torque_ratio: [0 => 2.0, 1 => 1.0]");
    let errors = orrery::compiler::compile_str(&short)
        .err()
        .expect("errors")
        .to_string();
    assert!(
        errors.contains("torque_factor of torque converter `TC` must run from speed ratio 0 to 1 (got 0.1 to 0.9)"),
        "{errors}"
    );
    // A gear cannot name the converter: it is in every gear.
    let named = format!("{}gears {{ 1: TC }}\n", source(&tables()));
    let errors = orrery::compiler::compile_str(&named)
        .err()
        .expect("errors")
        .to_string();
    assert!(
        errors.contains("`TC` is a torque converter, not a shift element"),
        "{errors}"
    );
}

/// The rig's equation listing, reviewed: the regularised speed ratio, the
/// drive and coast branches in one expression, the turbine and stator
/// torques, −T_pump on the pump and +T_turbine on the turbine, the loss.
#[test]
fn listing_snapshot() {
    let c = orrery::compiler::compile_str(&source(&tables())).unwrap();
    insta::assert_snapshot!("converter_listing", c.listing());
}

orrery::transmission! {
    /// The converter rig with a freewheel on the turbine, generated at
    /// compile time.
    pub model GeneratedRig;

    input member pump { inertia: 0.2 }
    output member turbine { inertia: 0.1 }
    torque_converter TC from pump to turbine {
        torque_factor: [0 => 4.0e-3, 0.6 => 3.6e-3, 0.9 => 2.0e-3, 1 => 0],
        torque_ratio: [0 => 2.0, 0.6 => 1.4, 0.9 => 1.0, 1 => 1.0],
    }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    clutch LU from pump to turbine { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 500 }
    freewheel F on turbine { capacity: 500 }
    engine on pump { torque: [0 => 200, 6000 => 200] }
    load drag on turbine { viscous: 1.0 }
}

/// The generated code of a converter and a freewheel evaluates what the
/// interpreter does, and describes them alike.
#[test]
fn generated_and_interpreted_agree() {
    let generated = generated_rig::GeneratedRig::new([0.0; generated_rig::M]);
    let d = generated.description();
    let interpreted = orrery::compiler::compile_str(d.source).unwrap().model();
    let di = interpreted.description();
    let tc = (&d.converters[0], &di.converters[0]);
    assert_eq!(
        (tc.0.name, tc.0.pump, tc.0.loss),
        (tc.1.name.as_str(), tc.1.pump, tc.1.loss)
    );
    let fw = (&d.freewheels[0], &di.freewheels[0]);
    assert_eq!(
        (fw.0.name, fw.0.windup, fw.0.torque, fw.0.lock),
        (fw.1.name.as_str(), fw.1.windup, fw.1.torque, fw.1.lock)
    );
    let n = d.n();
    let mut rng = Rng::new(11);
    for _ in 0..50 {
        let (x, u, du) = random_point(&mut rng, &d);
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        generated.rhs(0.0, &x, &u, &du, &mut a);
        interpreted.rhs(0.0, &x, &u, &du, &mut b);
        for i in 0..n {
            assert!(
                (a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()),
                "f{i}: {} vs {}",
                a[i],
                b[i]
            );
        }
        let (mut ja, mut jb) = (vec![0.0; n * n], vec![0.0; n * n]);
        generated.jacobian(0.0, &x, &u, &du, &mut ja);
        interpreted.jacobian(0.0, &x, &u, &du, &mut jb);
        for i in 0..n * n {
            assert!(
                (ja[i] - jb[i]).abs() <= 1e-12 * (1.0 + ja[i].abs()),
                "J{i}: {} vs {}",
                ja[i],
                jb[i]
            );
        }
    }
}
