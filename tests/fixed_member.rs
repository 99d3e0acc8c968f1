//! `fixed member`: a member held to the housing in every gear (issue 10,
//! element 1). On one simple set (k = z_ring/z_sun = 3) with each of its three
//! members fixed in turn, against the textbook:
//!
//! | fixed   | driven → output    | ratio ω_in/ω_out | housing torque per unit input |
//! |---------|--------------------|------------------|-------------------------------|
//! | ring    | sun → carrier      | 1 + k            | i − 1 = k                     |
//! | sun     | ring → carrier     | (1 + k)/k        | i − 1 = 1/k                   |
//! | carrier | sun → ring         | −k               | i − 1 = −(1 + k)              |
//!
//! (the housing torque closes the external balance T_in − T_out + T_h = 0
//! with T_out = i·T_in). Ratios and statics from the analyses, then the same
//! numbers from simulated steady states of the interpreted and the generated
//! model, the held speed exactly 0 throughout, the energy audit, the
//! Jacobian against finite differences, a fixed member against the brake it
//! replaces (the Lepelletier fixture's front sun), and the errors.

mod common;

use orrery::compiler::analysis::{kinematics, statics};
use orrery::runtime::Model;
use orrery::sim::{Results, Scenario, energy_audit, simulate};

const K: f64 = 3.0;

/// A rig: `input` behind clutch C1 (so a gear is "C1"), the set's `drive`
/// member, `out` loaded viscously, `held` fixed.
fn stage(drive: &str, out: &str, held: &str) -> String {
    format!(
        "pub model Stage;\n\
         input member inp {{ inertia: 0.05 }}\n\
         member {drive} {{ inertia: 0.01 }}\n\
         output member {out} {{ inertia: 0.05 }}\n\
         /// Bolted to the case.\n\
         fixed member {held};\n\
         gearset g: simple {{ sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }}\n\
         friction wet {{ curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }}\n\
         clutch C1 from inp to {drive} {{ friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }}\n\
         engine on inp {{ torque: [0 => 100, 6000 => 100] }}\n\
         load drag on {out} {{ viscous: 20 }}\n\
         gears {{ 1: C1 }}\n"
    )
}

/// (source, ratio, housing torque per unit input torque) of the three cases.
fn cases() -> [(&'static str, String, f64, f64); 3] {
    [
        ("ring", stage("sun", "carrier", "ring"), 1.0 + K, K),
        (
            "sun",
            stage("ring", "carrier", "sun"),
            (1.0 + K) / K,
            1.0 / K,
        ),
        ("carrier", stage("sun", "ring", "carrier"), -K, -(1.0 + K)),
    ]
}

fn run(model: &impl Model, toml: &str) -> Results {
    let scenario = Scenario::from_toml("hold.toml", toml).unwrap_or_else(|e| panic!("{e}"));
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

const HOLD: &str = "name = \"hold\"\nduration = 1.5\nsample_interval = 0.01\n\
                    throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-8\natol = 1e-8\n\
                    [initial]\ngear = \"1\"\ninput_rpm = 0.0\n";

#[test]
fn ratios_and_housing_torques_match_the_textbook() {
    for (held, source, ratio, housing) in cases() {
        let compiled = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
        let topo = &compiled.topology;
        let kin = kinematics(topo, &[0]);
        assert_eq!(kin.dof, 1, "{held} fixed");
        let r = kin.ratio.expect("a ratio");
        assert!(
            (r - ratio).abs() < 1e-12,
            "{held} fixed: ratio {r}, expected {ratio}"
        );
        let st = statics(topo, &[0]).expect("statics");
        let fixed = topo.members.iter().position(|m| m.name == held).unwrap();
        assert_eq!(st.fixed_torques.len(), 1);
        let (m, t) = st.fixed_torques[0];
        assert_eq!(m, fixed);
        assert!(
            (t - housing).abs() < 1e-12,
            "{held} fixed: housing torque {t}, expected {housing}"
        );
        assert!((st.output_torque - ratio).abs() < 1e-12);
        let speeds = kin.speeds.expect("speeds");
        assert_eq!(speeds[fixed].abs(), 0.0, "the held member is at rest");
    }
}

/// Steady state under 100 N·m: ω_in/ω_out is the ratio, the housing carries
/// (i − 1)·100 N·m, and the held member's speed is exactly 0 in every sample.
fn check_steady(held: &str, ratio: f64, housing: f64, model: &impl Model) -> Results {
    let results = run(model, HOLD);
    let col = |name: &str| {
        let i = results
            .columns
            .iter()
            .position(|c| c.name == name)
            .unwrap_or_else(|| panic!("no column `{name}`"));
        &results.data[i]
    };
    let last = results.len() - 1;
    let w_in = col("omega_inp")[last];
    let w_out = results.data[results.layout.output_speed][last];
    assert!(
        w_out.abs() > 1.0,
        "{held} fixed: the output turns ({w_out} rad/s)"
    );
    let r = w_in / w_out;
    assert!(
        (r / ratio - 1.0).abs() < 1e-4,
        "{held} fixed: ω_in/ω_out = {r}, expected {ratio}"
    );
    let t_h = col(&format!("T_fixed_{held}"))[last];
    assert!(
        (t_h / (100.0 * housing) - 1.0).abs() < 1e-4,
        "{held} fixed: housing torque {t_h} N·m, expected {}",
        100.0 * housing
    );
    let w_held = col(&format!("omega_{held}"));
    assert!(
        w_held.iter().all(|&w| w == 0.0),
        "{held} fixed: speed left 0"
    );
    results
}

#[test]
fn interpreted_steady_states_reach_ratio_and_housing_torque() {
    for (held, source, ratio, housing) in cases() {
        let compiled = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
        check_steady(held, ratio, housing, &compiled.model());
    }
}

#[test]
fn energy_audit_closes_with_a_fixed_member() {
    for (held, source, _, _) in cases() {
        let compiled = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
        let model = compiled.audited().model();
        let results = run(&model, HOLD);
        let audit = energy_audit(&model, &results).expect("an audit model");
        assert!(audit.engine_work_j > 1e3, "{held}: {audit:?}");
        assert!(
            audit.residual_j.abs() <= 1e-6 * audit.engine_work_j,
            "{held} fixed: residual {:e} J of {} J",
            audit.residual_j,
            audit.engine_work_j
        );
    }
}

#[test]
fn jacobian_matches_central_differences() {
    for (held, source, _, _) in cases() {
        let model = orrery::compiler::compile_str(&source).unwrap().model();
        let n = model.description().n();
        let fixed = model
            .description()
            .members
            .iter()
            .position(|m| m.role == orrery::runtime::model::MemberRole::Fixed)
            .expect("a fixed member");
        // A slipping, loaded point: speeds, twist, bristle state, pressure.
        let x: Vec<f64> = (0..n)
            .map(|i| match model.description().states[i].kind {
                orrery::runtime::model::StateKind::Pressure => 6e5,
                orrery::runtime::model::StateKind::FrictionState => 2e-5,
                orrery::runtime::model::StateKind::GearSetTwist => 3e-3,
                _ => 40.0 + 17.0 * i as f64,
            })
            .collect();
        let u = vec![0.7, 8e5];
        let du = vec![0.0; 2];
        let jac = common::assert_jacobian_matches_central_differences(
            &model,
            0.1,
            &x,
            &u,
            &du,
            &format!("{held} fixed"),
        );
        // The held member's speed is no function of anything, and nothing
        // depends on it.
        assert!((0..n).all(|j| jac[fixed * n + j] == 0.0));
        assert!((0..n).all(|i| jac[i * n + fixed] == 0.0));
    }
}

// The generated path: the ring-fixed case through `transmission!`.
orrery::transmission! {
    /// Sun driven through C1, ring bolted to the case, carrier out: i = 1 + k.
    pub model FixedRing;
    input member inp { inertia: 0.05 }
    member sun { inertia: 0.01 }
    output member carrier { inertia: 0.05 }
    fixed member ring;
    gearset g: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }
    friction wet { curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }
    clutch C1 from inp to sun { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
    engine on inp { torque: [0 => 100, 6000 => 100] }
    load drag on carrier { viscous: 20 }
    gears { 1: C1 }
}

#[test]
fn generated_model_agrees_with_the_interpreted_one() {
    let generated = fixed_ring::FixedRing::new([0.0; fixed_ring::M]);
    let (held, source, ratio, housing) = cases().into_iter().next().unwrap();
    let interpreted = orrery::compiler::compile_str(&source).unwrap().model();
    let (dg, di) = (generated.description(), interpreted.description());
    let members_g: Vec<_> = dg
        .members
        .iter()
        .map(|m| (m.name.to_string(), m.role, m.speed, m.inertia))
        .collect();
    let members_i: Vec<_> = di
        .members
        .iter()
        .map(|m| (m.name.to_string(), m.role, m.speed, m.inertia))
        .collect();
    assert_eq!(members_g, members_i);
    assert_eq!(dg.n(), di.n());
    let a = check_steady(held, ratio, housing, &generated);
    let b = run(&interpreted, HOLD);
    for (x, y) in a.data.iter().zip(&b.data) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 1e-9 * (1.0 + p.abs()), "{p} vs {q}");
        }
    }
}

/// The Lepelletier fixture holds its front sun with brake F, engaged in every
/// gear; a `fixed member` does the same without a shift element: the same
/// ratio in every gear, and the housing torque of the fixed sun is brake F's.
#[test]
fn fixed_member_equals_a_brake_applied_in_every_gear() {
    let braked = include_str!("fixtures/lepelletier.gear");
    let mut fixed = braked.replace("member fsun { inertia: 0.004 }", "fixed member fsun;");
    let brake = fixed
        .lines()
        .find(|l| l.starts_with("brake F on fsun"))
        .expect("the fixture's brake F")
        .to_string();
    fixed = fixed.replace(&brake, "").replace(": F ", ": ");
    assert_ne!(fixed, braked);
    let a = orrery::compiler::compile_str(braked).unwrap();
    let b = orrery::compiler::compile_str(&fixed).unwrap_or_else(|e| panic!("{e}"));
    let (ta, tb) = (&a.topology, &b.topology);
    assert_eq!(ta.gears.len(), tb.gears.len());
    let fsun = tb.members.iter().position(|m| m.name == "fsun").unwrap();
    for (ga, gb) in ta.gears.iter().zip(&tb.gears) {
        assert_eq!(ga.name, gb.name);
        let (ra, rb) = (
            kinematics(ta, &ga.elements).ratio,
            kinematics(tb, &gb.elements).ratio,
        );
        let (ra, rb) = (ra.unwrap(), rb.unwrap());
        assert!((ra - rb).abs() < 1e-12, "gear {}: {ra} vs {rb}", ga.name);
        let (sa, sb) = (
            statics(ta, &ga.elements).unwrap(),
            statics(tb, &gb.elements).unwrap(),
        );
        let brake_f = sa
            .shift_torques
            .iter()
            .find(|(e, _)| ta.shift_elements[*e].name == "F")
            .unwrap()
            .1;
        assert_eq!(sb.fixed_torques[0].0, fsun);
        assert!(
            (sb.fixed_torques[0].1 - brake_f).abs() < 1e-9,
            "gear {}: housing {} vs brake F {brake_f}",
            ga.name,
            sb.fixed_torques[0].1
        );
    }
    // One shift element fewer: its bristle state, pressure and command.
    let (da, db) = (a.model(), b.model());
    assert_eq!(da.description().n(), db.description().n() + 2);
    assert_eq!(
        da.description().inputs.len(),
        db.description().inputs.len() + 1
    );
}

#[test]
fn misuse_is_reported_all_at_once_with_spans() {
    let source = "pub model Bad;\n\
                  input member inp { inertia: 0.05 }\n\
                  output member out { inertia: 0.05 }\n\
                  fixed member a;\n\
                  fixed member b;\n\
                  member s { inertia: 0.01 }\n\
                  gearset g: simple { sun: s, carrier: out, ring: a, teeth: 30 / 90 }\n\
                  gearset h: simple { sun: inp, carrier: b, ring: s, teeth: 30 / 90 }\n\
                  friction wet { curve: [0 => 0.10], sigma0: 3000 }\n\
                  brake B1 on a { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }\n\
                  clutch C1 from a to b { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }\n\
                  load drag on b { viscous: 1 }\n\
                  gears { 1: B1 }\n";
    let Err(errors) = orrery::compiler::compile_str(source) else {
        panic!("the declaration compiled");
    };
    let errors = errors.to_string();
    for expected in [
        "brake `B1` acts on fixed member `a`, which the housing already holds",
        "clutch `C1` joins two fixed members: it can never slip",
        "load `drag` acts on fixed member `b`, which never turns",
    ] {
        assert!(
            errors.contains(expected),
            "missing `{expected}` in:\n{errors}"
        );
    }
}

#[test]
fn a_fixed_member_takes_no_inertia() {
    let source = "pub model Bad;\n\
                  input member inp { inertia: 0.05 }\n\
                  output member out { inertia: 0.05 }\n\
                  fixed member a { inertia: 0.1 }\n\
                  gearset g: simple { sun: inp, carrier: out, ring: a, teeth: 30 / 90 }\n\
                  gears { 1: }\n";
    let Err(errors) = orrery::compiler::compile_str(source) else {
        panic!("the declaration compiled");
    };
    let errors = errors.to_string();
    assert!(
        errors.contains("4:18: unknown key `inertia` in fixed member `a` (it takes no keys)"),
        "{errors}"
    );
}
