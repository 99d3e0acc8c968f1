//! Every shipped model through `orrery_runtime::Model`: the generated model
//! and the interpreted one (`Compiled::model`) describe themselves
//! identically and evaluate the same functions; the description's handles
//! point at the quantities their names say; parameters set through the
//! trait act on the equations; the Jacobian pattern is the generated
//! Jacobian's non-zeros.

mod common;

use common::{Rng, random_point};
use orrery::compiler::compile_str;
use orrery::models::{nine_speed, nine_speed_audit, simpson, simpson_audit};
use orrery::runtime::Model;
use orrery::runtime::model::{
    AuditChannel, Description, InputKind, MemberRole, OutputKind, ParamId, StateKind,
};
use std::collections::HashSet;

/// Asserts that two descriptions are equal field for field (text compared
/// as `str`, numbers bit for bit), naming the first field that differs.
fn assert_same_description<A: AsRef<str>, B: AsRef<str>>(a: &Description<A>, b: &Description<B>) {
    let t = |s: &A| s.as_ref().to_string();
    let u = |s: &B| s.as_ref().to_string();
    assert_eq!(a.name, b.name, "name");
    assert_eq!(a.source, b.source, "source");
    let states = |d: &Description<A>| -> Vec<_> {
        d.states
            .iter()
            .map(|v| {
                (
                    v.name.as_ref().to_string(),
                    v.unit,
                    v.kind,
                    v.doc.as_ref().to_string(),
                )
            })
            .collect()
    };
    let states_b: Vec<_> = b
        .states
        .iter()
        .map(|v| (u(&v.name), v.unit, v.kind, u(&v.doc)))
        .collect();
    assert_eq!(states(a), states_b, "states of {}", a.name);
    let inputs_a: Vec<_> = a
        .inputs
        .iter()
        .map(|v| (t(&v.name), v.unit, v.kind, t(&v.doc)))
        .collect();
    let inputs_b: Vec<_> = b
        .inputs
        .iter()
        .map(|v| (u(&v.name), v.unit, v.kind, u(&v.doc)))
        .collect();
    assert_eq!(inputs_a, inputs_b, "inputs");
    let outputs_a: Vec<_> = a
        .outputs
        .iter()
        .map(|v| (t(&v.name), v.unit, v.kind, t(&v.doc)))
        .collect();
    let outputs_b: Vec<_> = b
        .outputs
        .iter()
        .map(|v| (u(&v.name), v.unit, v.kind, u(&v.doc)))
        .collect();
    assert_eq!(outputs_a, outputs_b, "outputs");
    let params_a: Vec<_> = a
        .params
        .iter()
        .map(|p| (t(&p.name), p.unit, p.default.to_bits(), t(&p.doc)))
        .collect();
    let params_b: Vec<_> = b
        .params
        .iter()
        .map(|p| (u(&p.name), p.unit, p.default.to_bits(), u(&p.doc)))
        .collect();
    assert_eq!(params_a, params_b, "params");
    let members_a: Vec<_> = a
        .members
        .iter()
        .map(|m| (t(&m.name), m.role, m.speed, m.inertia))
        .collect();
    let members_b: Vec<_> = b
        .members
        .iter()
        .map(|m| (u(&m.name), m.role, m.speed, m.inertia))
        .collect();
    assert_eq!(members_a, members_b, "members");
    let sets_a: Vec<_> = a
        .gear_sets
        .iter()
        .map(|g| {
            (
                t(&g.name),
                g.kind,
                g.ports,
                g.compliant_port,
                g.twist,
                (g.ratio, g.stiffness, g.damping),
                g.discrepancy,
                g.torques,
                g.powers,
            )
        })
        .collect();
    let sets_b: Vec<_> = b
        .gear_sets
        .iter()
        .map(|g| {
            (
                u(&g.name),
                g.kind,
                g.ports,
                g.compliant_port,
                g.twist,
                (g.ratio, g.stiffness, g.damping),
                g.discrepancy,
                g.torques,
                g.powers,
            )
        })
        .collect();
    assert_eq!(sets_a, sets_b, "gear sets");
    assert_eq!(
        a.shift_elements.len(),
        b.shift_elements.len(),
        "shift elements"
    );
    for (x, y) in a.shift_elements.iter().zip(b.shift_elements) {
        let curve = |c: &[(f64, f64)]| -> Vec<_> {
            c.iter().map(|p| (p.0.to_bits(), p.1.to_bits())).collect()
        };
        assert_eq!(
            (
                t(&x.name),
                x.from,
                x.to,
                x.command,
                (x.pressure, x.bristle),
                (
                    x.slip,
                    x.clamp_force,
                    x.friction_coefficient,
                    x.torque,
                    x.power
                ),
                (x.piston, x.spring, x.radius, x.faces, x.sigma0),
                curve(a.knots(x.friction_curve)),
            ),
            (
                u(&y.name),
                y.from,
                y.to,
                y.command,
                (y.pressure, y.bristle),
                (
                    y.slip,
                    y.clamp_force,
                    y.friction_coefficient,
                    y.torque,
                    y.power
                ),
                (y.piston, y.spring, y.radius, y.faces, y.sigma0),
                curve(b.knots(y.friction_curve)),
            ),
            "shift element {}",
            t(&x.name)
        );
    }
    let gears_a: Vec<_> = a.gears.iter().map(|g| (t(&g.name), g.elements)).collect();
    let gears_b: Vec<_> = b.gears.iter().map(|g| (u(&g.name), g.elements)).collect();
    assert_eq!(gears_a, gears_b, "gears");
    assert_eq!(a.input_member, b.input_member, "input member");
    assert_eq!(a.output_members, b.output_members, "output members");
    assert_eq!(a.engine, b.engine, "engine");
    let loads_a: Vec<_> = a
        .rig_loads
        .iter()
        .map(|l| (t(&l.name), l.member, l.viscous, l.torque))
        .collect();
    let loads_b: Vec<_> = b
        .rig_loads
        .iter()
        .map(|l| (u(&l.name), l.member, l.viscous, l.torque))
        .collect();
    assert_eq!(loads_a, loads_b, "rig loads");
    assert_eq!(a.vehicle.is_some(), b.vehicle.is_some(), "vehicle");
    if let (Some(va), Some(vb)) = (&a.vehicle, &b.vehicle) {
        assert_eq!(
            (t(&va.name), va.velocity, va.mass),
            (u(&vb.name), vb.velocity, vb.mass),
            "vehicle"
        );
        let shafts_a: Vec<_> = va
            .shafts
            .iter()
            .map(|s| {
                (
                    t(&s.name),
                    s.from,
                    s.wheel,
                    s.twist,
                    s.stiffness,
                    s.ratio,
                    s.torque,
                )
            })
            .collect();
        let shafts_b: Vec<_> = vb
            .shafts
            .iter()
            .map(|s| {
                (
                    u(&s.name),
                    s.from,
                    s.wheel,
                    s.twist,
                    s.stiffness,
                    s.ratio,
                    s.torque,
                )
            })
            .collect();
        assert_eq!(shafts_a, shafts_b, "shafts");
        let wheels_a: Vec<_> = va
            .wheels
            .iter()
            .map(|w| (t(&w.name), w.speed, w.inertia, w.radius))
            .collect();
        let wheels_b: Vec<_> = vb
            .wheels
            .iter()
            .map(|w| (u(&w.name), w.speed, w.inertia, w.radius))
            .collect();
        assert_eq!(wheels_a, wheels_b, "wheels");
    }
    assert_eq!(a.audit, b.audit, "audit");
    assert_eq!(a.jacobian_pattern, b.jacobian_pattern, "jacobian pattern");
}

/// |a − b| ≤ 1e-12·max(|b|, 1e-9): relative, with an absolute floor far
/// below any quantity's resolution (rates near zero where terms cancel).
fn assert_close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
        assert!(
            x.is_finite() && y.is_finite(),
            "{what}[{i}]: non-finite {x:e} / {y:e}"
        );
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1e-9),
            "{what}[{i}]: generated {x:e}, interpreted {y:e}"
        );
    }
}

/// Evaluates both models at 120 random points.
fn assert_same_functions(generated: &impl Model, interpreted: &impl Model) {
    let d = generated.description();
    let (n, k) = (d.n(), d.outputs.len());
    let mut rng = Rng::new(0x005E_ED0F_7E57);
    for _ in 0..120 {
        let (x, u, du) = random_point(&mut rng, &d);
        let t = rng.uniform(0.0, 10.0);
        let (mut a, mut b) = (vec![f64::NAN; n], vec![f64::NAN; n]);
        generated.rhs(t, &x, &u, &du, &mut a);
        interpreted.rhs(t, &x, &u, &du, &mut b);
        assert_close("rhs", &a, &b);
        let (mut a, mut b) = (vec![f64::NAN; n * n], vec![f64::NAN; n * n]);
        generated.jacobian(t, &x, &u, &du, &mut a);
        interpreted.jacobian(t, &x, &u, &du, &mut b);
        assert_close("jacobian", &a, &b);
        let (mut a, mut b) = (vec![f64::NAN; n], vec![f64::NAN; n]);
        generated.dfdt(t, &x, &u, &du, &mut a);
        interpreted.dfdt(t, &x, &u, &du, &mut b);
        assert_close("dfdt", &a, &b);
        assert!(a.iter().any(|&v| v != 0.0), "dfdt is not identically zero");
        let (mut a, mut b) = (vec![f64::NAN; k], vec![f64::NAN; k]);
        generated.outputs(t, &x, &u, &du, &mut a);
        interpreted.outputs(t, &x, &u, &du, &mut b);
        assert_close("outputs", &a, &b);
    }
}

fn check_model(generated: &impl Model, source: &str, audit: bool) {
    let compiled = compile_str(source).expect("the shipped model compiles");
    let compiled = if audit { compiled.audited() } else { compiled };
    let interpreted = compiled.model();
    assert_same_description(&generated.description(), &interpreted.description());
    assert_same_functions(generated, &interpreted);
}

#[test]
fn nine_speed_generated_and_interpreted_agree() {
    let m = nine_speed::NineSpeed::new([0.0; nine_speed::M]);
    check_model(&m, orrery::models::NINE_SPEED_SOURCE, false);
}

#[test]
fn nine_speed_audit_generated_and_interpreted_agree() {
    let m = nine_speed_audit::NineSpeedAudit::new([0.0; nine_speed_audit::M]);
    check_model(&m, orrery::models::NINE_SPEED_SOURCE, true);
}

#[test]
fn simpson_generated_and_interpreted_agree() {
    let m = simpson::Simpson::new([0.0; simpson::M]);
    check_model(&m, orrery::models::SIMPSON_SOURCE, false);
}

#[test]
fn simpson_audit_generated_and_interpreted_agree() {
    let m = simpson_audit::SimpsonAudit::new([0.0; simpson_audit::M]);
    check_model(&m, orrery::models::SIMPSON_SOURCE, true);
}

/// The description agrees with the generated constants and its handles
/// name what the declaration's naming convention says they are.
#[test]
fn description_handles_point_at_their_quantities() {
    let d = nine_speed_audit::DESCRIPTION;
    let names: Vec<&str> = d.states.iter().map(|v| v.name).collect();
    assert_eq!(names, nine_speed_audit::STATE_NAMES);
    let names: Vec<&str> = d.outputs.iter().map(|v| v.name).collect();
    assert_eq!(names, nine_speed_audit::OUTPUT_NAMES);
    let pattern: Vec<(usize, usize)> = d
        .jacobian_pattern
        .iter()
        .map(|&(i, j)| (i as usize, j as usize))
        .collect();
    assert_eq!(pattern, nine_speed_audit::JACOBIAN_PATTERN);
    assert_eq!(d.source, orrery::models::NINE_SPEED_SOURCE);
    assert_eq!(d.name, "NineSpeedAudit");

    let state = |s: orrery::runtime::model::StateId| d.states[s.index()].name;
    let output = |o: orrery::runtime::model::OutputId| d.outputs[o.index()].name;
    let param = |p: ParamId| d.params[p.index()].name;
    assert_eq!(d.members.len(), 8);
    for m in d.members {
        assert_eq!(state(m.speed), format!("omega_{}", m.name));
        assert_eq!(param(m.inertia), format!("J_{}", m.name));
    }
    assert_eq!(d.members[d.input_member.index()].name, "in");
    assert_eq!(d.members[d.input_member.index()].role, MemberRole::Input);
    assert_eq!(d.gear_sets.len(), 4);
    for g in d.gear_sets {
        assert_eq!(state(g.twist), format!("theta_{}", g.name));
        assert_eq!(param(g.ratio), format!("k_{}", g.name));
        assert_eq!(param(g.stiffness), format!("c_{}", g.name));
        assert_eq!(param(g.damping), format!("d_{}", g.name));
        assert_eq!(output(g.discrepancy), format!("dw_{}", g.name));
        let sfx = &g.name[2..];
        for (port, letter) in ["a", "b", "c"].iter().enumerate() {
            assert_eq!(output(g.torques[port]), format!("T_{letter}{sfx}"));
            assert_eq!(output(g.powers[port]), format!("P_{letter}{sfx}"));
            assert_eq!(d.outputs[g.powers[port].index()].kind, OutputKind::Power);
        }
    }
    assert_eq!(d.shift_elements.len(), 6);
    for (i, e) in d.shift_elements.iter().enumerate() {
        let n = e.name;
        assert_eq!(d.inputs[e.command.index()].name, format!("p_cmd_{n}"));
        assert_eq!(
            d.inputs[e.command.index()].kind,
            InputKind::PressureCommand(orrery::runtime::model::ElementId(i as u32))
        );
        assert_eq!(state(e.pressure), format!("p_{n}"));
        assert_eq!(state(e.bristle), format!("z_{n}"));
        assert_eq!(output(e.slip), format!("slip_{n}"));
        assert_eq!(output(e.clamp_force), format!("F_N_{n}"));
        assert_eq!(output(e.friction_coefficient), format!("mu_{n}"));
        assert_eq!(output(e.torque), format!("T_{n}"));
        assert_eq!(output(e.power), format!("P_{n}"));
        assert_eq!(param(e.piston), format!("A_{n}"));
        assert_eq!(param(e.spring), format!("F_spr_{n}"));
        assert_eq!(param(e.radius), format!("R_{n}"));
        assert_eq!(param(e.faces), format!("n_{n}"));
        assert_eq!(param(e.sigma0), format!("sigma0_{n}"));
        let kinds = [
            (e.slip, OutputKind::Speed),
            (e.clamp_force, OutputKind::Force),
            (e.friction_coefficient, OutputKind::FrictionCoefficient),
            (e.torque, OutputKind::Torque),
            (e.power, OutputKind::Power),
        ];
        for (o, k) in kinds {
            assert_eq!(d.outputs[o.index()].kind, k, "{}", output(o));
        }
        assert!(d.knots(e.friction_curve).len() >= 2);
    }
    // The LuGre state rate is in rad/s but no speed.
    let dz = d.output("dz_FC1").expect("dz_FC1 is an output");
    assert_eq!(d.outputs[dz.index()].kind, OutputKind::Other);
    // The paper's shift matrix: nine forward gears and reverse, three
    // elements engaged in each.
    assert_eq!(d.gears.len(), 10);
    assert!(d.gears.iter().all(|g| g.elements.len() == 3));
    let engine = d.engine.expect("the nine-speed model has an engine");
    assert_eq!(engine.member, d.input_member);
    assert_eq!(d.inputs[engine.throttle.index()].kind, InputKind::Throttle);
    assert_eq!(output(engine.torque), "T_in");
    let v = d.vehicle.expect("the nine-speed model has a vehicle");
    assert_eq!(state(v.velocity), format!("v_{}", v.name));
    assert_eq!(param(v.mass), format!("m_{}", v.name));
    assert_eq!(v.shafts.len(), 2);
    for s in v.shafts {
        assert_eq!(state(s.twist), format!("phi_{}", s.name));
        assert_eq!(param(s.stiffness), format!("c_{}", s.name));
        assert_eq!(param(s.ratio), format!("u0_{}", s.name));
        assert_eq!(output(s.torque), format!("T_{}", s.name));
        assert!((s.wheel as usize) < v.wheels.len());
    }
    for w in v.wheels {
        assert_eq!(state(w.speed), format!("omega_{}", w.name));
        assert_eq!(param(w.inertia), format!("J_{}", w.name));
        assert_eq!(param(w.radius), format!("r_{}", w.name));
    }
    assert!(d.rig_loads.is_empty());
    // The audit quadratures: the W_* states, every channel once.
    assert_eq!(d.audit.len(), 8);
    for a in d.audit {
        assert_eq!(d.states[a.state.index()].kind, StateKind::Energy);
        assert!(state(a.state).starts_with("W_"));
    }
    assert_eq!(
        d.audit_state(AuditChannel::Clutches).map(state),
        Some("W_clutches")
    );
    assert!(nine_speed::DESCRIPTION.audit.is_empty());
    // The rig model: a load instead of a vehicle.
    let s = simpson::DESCRIPTION;
    assert!(s.vehicle.is_none());
    assert_eq!(s.rig_loads.len(), 1);
    let load = s.rig_loads[0];
    assert_eq!(s.params[load.viscous.index()].name, "d_drag");
    assert_eq!(s.outputs[load.torque.index()].name, "T_drag");
    assert_eq!(s.members[load.member.index()].name, "out");
    assert_eq!(s.output_members.len(), 1);
    assert_eq!(
        s.members[s.output_members[0].index()].role,
        MemberRole::Output
    );
}

/// Doubling a member's inertia through the trait halves its acceleration
/// (J·ω̇ = ΣT) and leaves every other rate alone; the value reads back;
/// ids out of range read NaN and set nothing. Both models.
#[test]
fn parameters_set_through_the_trait_act_on_the_equations() {
    fn check(model: &mut impl Model) {
        let (n, j, speed, default, n_params, (x, u, du)) = {
            let d = model.description();
            let member = &d.members[1];
            let j = member.inertia;
            let mut rng = Rng::new(11);
            (
                d.n(),
                j,
                member.speed.index(),
                d.params[j.index()].default,
                d.params.len(),
                random_point(&mut rng, &d),
            )
        };
        let mut before = vec![0.0; n];
        model.rhs(0.0, &x, &u, &du, &mut before);
        assert_eq!(model.param(j), default);
        model.set_param(j, 2.0 * default);
        assert_eq!(model.param(j), 2.0 * default);
        let mut after = vec![0.0; n];
        model.rhs(0.0, &x, &u, &du, &mut after);
        assert!(before[speed].abs() > 1.0, "a non-trivial acceleration");
        assert!(
            (after[speed] - before[speed] / 2.0).abs() <= 1e-12 * before[speed].abs(),
            "ω̇ {} → {}",
            before[speed],
            after[speed]
        );
        for i in (0..n).filter(|&i| i != speed) {
            assert_eq!(after[i], before[i], "rate {i} changed");
        }
        let out = ParamId(n_params as u32);
        assert!(model.param(out).is_nan());
        model.set_param(out, 1.0);
        let mut again = vec![0.0; n];
        model.rhs(0.0, &x, &u, &du, &mut again);
        assert_eq!(again, after);
    }
    check(&mut nine_speed::NineSpeed::new([0.0; nine_speed::M]));
    let compiled = compile_str(orrery::models::NINE_SPEED_SOURCE).expect("compiles");
    check(&mut compiled.model());
}

/// The pattern holds every non-zero of the generated Jacobian at random
/// states, and every entry of the pattern is non-zero at some of them.
#[test]
fn jacobian_pattern_is_the_generated_jacobians_non_zeros() {
    fn check(model: &impl Model) {
        let d = model.description();
        let n = d.n();
        let pattern: HashSet<(usize, usize)> = d
            .jacobian_pattern
            .iter()
            .map(|&(i, j)| (i as usize, j as usize))
            .collect();
        assert_eq!(pattern.len(), d.jacobian_pattern.len(), "no duplicates");
        let mut seen = HashSet::new();
        let mut rng = Rng::new(23);
        let mut jac = vec![f64::NAN; n * n];
        for _ in 0..100 {
            let (x, u, du) = random_point(&mut rng, &d);
            model.jacobian(0.0, &x, &u, &du, &mut jac);
            for (k, &v) in jac.iter().enumerate() {
                let ij = (k / n, k % n);
                if v != 0.0 {
                    assert!(pattern.contains(&ij), "J{ij:?} = {v:e} outside the pattern");
                    seen.insert(ij);
                }
            }
        }
        let never: Vec<_> = pattern.difference(&seen).collect();
        assert!(
            never.is_empty(),
            "pattern entries never non-zero: {never:?}"
        );
    }
    check(&nine_speed_audit::NineSpeedAudit::new(
        [0.0; nine_speed_audit::M],
    ));
    check(&simpson_audit::SimpsonAudit::new([0.0; simpson_audit::M]));
}

/// A slice of the wrong length is a programming error and panics, for the
/// generated and the interpreted model alike.
#[test]
fn wrong_slice_lengths_panic() {
    let compiled = compile_str(orrery::models::SIMPSON_SOURCE).expect("compiles");
    let interpreted = compiled.model();
    let generated = simpson::Simpson::new([0.0; simpson::M]);
    let (n, m) = (simpson::N, simpson::M);
    let z = |k: usize| vec![0.0; k];
    let calls: Vec<Box<dyn Fn()>> = vec![
        Box::new(|| generated.rhs(0.0, &z(n + 1), &z(m), &z(m), &mut z(n))),
        Box::new(|| interpreted.rhs(0.0, &z(n), &z(m - 1), &z(m), &mut z(n))),
        Box::new(|| generated.jacobian(0.0, &z(n), &z(m), &z(m), &mut z(n))),
        Box::new(|| interpreted.jacobian(0.0, &z(n), &z(m), &z(m), &mut z(n))),
        // The inherent `outputs(t, x)` (from the input signals) shadows the
        // trait method on the concrete type.
        Box::new(|| Model::outputs(&generated, 0.0, &z(n), &z(m), &z(m), &mut z(1))),
        Box::new(|| interpreted.outputs(0.0, &z(n), &z(m), &z(m), &mut z(1))),
    ];
    for call in calls {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(call));
        assert!(r.is_err(), "a wrong length must panic");
    }
}

/// The interpreted model owns its data: `Clone + Send + 'static`, so a
/// sweep can hand a copy to each thread; a clone evaluates like the
/// original and its parameters are its own.
#[test]
fn the_interpreted_model_is_an_owned_value() {
    fn owned<T: Clone + Send + 'static>(t: &T) -> T {
        t.clone()
    }
    let compiled = compile_str(orrery::models::SIMPSON_SOURCE).expect("compiles");
    let original = compiled.model();
    drop(compiled);
    let mut copy = std::thread::spawn({
        let m = owned(&original);
        move || m
    })
    .join()
    .expect("the thread returns the model");
    let d = original.description();
    let mut rng = Rng::new(5);
    let (x, u, du) = random_point(&mut rng, &d);
    let (mut a, mut b) = (vec![0.0; d.n()], vec![0.0; d.n()]);
    original.rhs(0.0, &x, &u, &du, &mut a);
    copy.rhs(0.0, &x, &u, &du, &mut b);
    assert_eq!(a, b);
    let j = d.members[0].inertia;
    copy.set_param(j, 1.0);
    assert_eq!(original.param(j), d.params[j.index()].default);
    assert_eq!(copy.param(j), 1.0);
}

/// `jacobian_row` of the interpreted model (its one-row tapes) is the
/// whole Jacobian's row bit for bit, for every row, at random points and
/// after a parameter change (which must reach the row tapes too); the
/// generated models decline (`false`), so callers take the row from the
/// whole Jacobian there.
#[test]
fn interpreted_jacobian_rows_are_the_jacobians_rows_bit_for_bit() {
    fn check(model: &mut impl Model, points: usize) {
        let d = model.description();
        let n = d.n();
        let j = d.members[1].inertia;
        let mut rng = Rng::new(0x0000_0EE0_0123);
        let pts: Vec<_> = (0..points).map(|_| random_point(&mut rng, &d)).collect();
        drop(d);
        for round in 0..2 {
            if round == 1 {
                let p = model.param(j);
                model.set_param(j, 1.7 * p);
            }
            for (x, u, du) in &pts {
                let mut jac = vec![f64::NAN; n * n];
                model.jacobian(0.4, x, u, du, &mut jac);
                for i in 0..n {
                    let mut row = vec![f64::NAN; n];
                    assert!(model.jacobian_row(0.4, x, u, du, i, &mut row));
                    let want: Vec<u64> = jac[i * n..(i + 1) * n]
                        .iter()
                        .map(|v| v.to_bits())
                        .collect();
                    let got: Vec<u64> = row.iter().map(|v| v.to_bits()).collect();
                    assert_eq!(got, want, "row {i} (round {round})");
                }
            }
        }
        let mut row = vec![0.0; n];
        assert!(!model.jacobian_row(0.0, &pts[0].0, &pts[0].1, &pts[0].2, n, &mut row));
    }
    for (source, audit) in [
        (orrery::models::NINE_SPEED_SOURCE, false),
        (orrery::models::NINE_SPEED_SOURCE, true),
        (orrery::models::SIMPSON_SOURCE, false),
    ] {
        let compiled = compile_str(source).expect("compiles");
        let compiled = if audit { compiled.audited() } else { compiled };
        check(&mut compiled.model(), 20);
    }
    let g = nine_speed::NineSpeed::new([0.0; nine_speed::M]);
    let d = g.description();
    let (x, u, du) = random_point(&mut Rng::new(3), &d);
    let mut row = vec![0.0; d.n()];
    assert!(!g.jacobian_row(0.0, &x, &u, &du, 0, &mut row));
}

/// Every parameter moved at random (×0.8…1.25), through each way the
/// generated model offers — `Model::set_param`, the `params_mut()` guard,
/// `set_params`, `with_params`, and a guard leaked with `mem::forget` —
/// reaches every function: each agrees with the interpreted model at the
/// same values, which computes its reciprocals at every call. The
/// generated model holds its reciprocals of parameters across calls
/// (issue 11), so a path that left them stale would fail here.
macro_rules! parameter_paths {
    ($test:ident, $module:ident, $model:ident, $source:expr) => {
        #[test]
        fn $test() {
            use $module::{M, Params, $model};
            let compiled = compile_str($source).expect("the shipped model compiles");
            let mut interpreted = compiled.model();
            let mut rng = Rng::new(0x9A7A_3E7E);
            let d = interpreted.description();
            let values: Vec<(ParamId, f64)> = (0..d.params.len())
                .map(|i| {
                    (
                        ParamId(i as u32),
                        d.params[i].default * rng.uniform(0.8, 1.25),
                    )
                })
                .collect();
            for &(p, v) in &values {
                interpreted.set_param(p, v);
            }
            let mut params = Params::default();
            for &(p, v) in &values {
                params.set(p, v);
            }
            let mut by_trait = $model::new([0.0; M]);
            for &(p, v) in &values {
                by_trait.set_param(p, v);
            }
            let mut by_guard = $model::new([0.0; M]);
            {
                let mut guard = by_guard.params_mut();
                for &(p, v) in &values {
                    guard.set(p, v);
                }
            }
            let mut by_set = $model::new([0.0; M]);
            by_set.set_params(params);
            let by_constructor = $model::with_params(params, [0.0; M]);
            let mut leaked = $model::new([0.0; M]);
            let mut guard = leaked.params_mut();
            *guard = params;
            std::mem::forget(guard);
            let untouched = $model::new([0.0; M]);
            assert_ne!(untouched.params(), &params, "the parameters moved");
            for (path, m) in [
                ("set_param", &by_trait),
                ("params_mut", &by_guard),
                ("set_params", &by_set),
                ("with_params", &by_constructor),
                ("a leaked guard", &leaked),
            ] {
                assert_eq!(m.params(), &params, "{path}");
                assert_same_functions(m, &interpreted);
            }
        }
    };
}

parameter_paths!(
    nine_speed_parameters_reach_every_function,
    nine_speed,
    NineSpeed,
    orrery::models::NINE_SPEED_SOURCE
);
parameter_paths!(
    simpson_parameters_reach_every_function,
    simpson,
    Simpson,
    orrery::models::SIMPSON_SOURCE
);
