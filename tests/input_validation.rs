//! Commands and parameters out of range at run time (issue 15, item 5): a
//! NaN throttle, a negative pressure, a zero inertia or a negative damping
//! set through the API is a typed error naming the quantity (and the time,
//! where a run is going on) — never a panic and never a NaN trajectory.
//! Here the simulator (generated and interpreted models), the command line
//! and the FMU instance; the firmware's Rust and C interfaces are tested in
//! `firmware/src/tests.rs` and `firmware/src/ffi.rs`, the FMU's C layer in
//! `fmu/src/ffi.rs`.

use orrery::models::{NINE_SPEED_SOURCE, SIMPSON_SOURCE, nine_speed};
use orrery::runtime::Model;
use orrery::runtime::model::ParamId;
use orrery::sim::{Scenario, SimError, simulate};
use std::process::Command;

fn nine_speed() -> nine_speed::NineSpeed<[f64; nine_speed::M]> {
    nine_speed::NineSpeed::new([0.0; nine_speed::M])
}

/// The take-off, shortened.
fn take_off() -> Scenario {
    let mut s = Scenario::built_in("take-off").expect("a built-in scenario");
    s.duration = 0.6;
    s
}

fn scenario_error(e: SimError, needles: &[&str]) {
    let SimError::Scenario { .. } = &e else {
        panic!("not a scenario error: {e}")
    };
    let text = e.to_string();
    for n in needles {
        assert!(text.contains(n), "`{n}` not in: {text}");
    }
}

fn param_id<M: Model>(m: &M, name: &str) -> ParamId {
    m.description()
        .param(name)
        .unwrap_or_else(|| panic!("no parameter `{name}`"))
}

#[test]
fn a_scenario_changed_in_code_is_checked_like_a_file() {
    let model = nine_speed();
    let run = |s: &Scenario| simulate(&model, s, &mut |_| {}).expect_err("refused");
    let mut s = take_off();
    s.throttle[0][1] = f64::NAN;
    scenario_error(run(&s), &["take-off", "key `throttle`", "not finite"]);
    let mut s = take_off();
    s.throttle[0][1] = 1.5;
    scenario_error(run(&s), &["key `throttle`", "1.5"]);
    let mut s = take_off();
    s.pressure.get_mut("FC1").unwrap()[1][1] = -3.0;
    scenario_error(run(&s), &["key `pressure.FC1`", "-3"]);
    let mut s = take_off();
    s.initial.engaged_pressure_bar = f64::NAN;
    scenario_error(run(&s), &["key `initial.engaged_pressure_bar`", "NaN"]);
    let mut s = take_off();
    s.duration = f64::INFINITY;
    scenario_error(run(&s), &["key `duration`"]);
}

#[test]
fn an_input_profile_is_checked_against_the_inputs_kind() {
    let model = nine_speed();
    for (input, value, shown, words) in [
        ("throttle", 1e300, "1e300", "must be finite and in [0, 1]"),
        ("throttle", -0.5, "-0.5", "must be finite and in [0, 1]"),
        ("p_cmd_FC3", -1e5, "-100000", "must be finite and >= 0"),
    ] {
        let mut s = take_off();
        s.inputs
            .insert(input.into(), vec![[0.0, 0.0], [0.1, value]]);
        let e = simulate(&model, &s, &mut |_| {}).expect_err("refused");
        scenario_error(
            e,
            &[
                &format!("key `inputs.{input}`"),
                &format!("point 2 has value {shown},"),
                words,
            ],
        );
    }
}

/// A pressure profile whose last segment is 2.2e-16 s long and rises to
/// 1.7e308 Pa: every point is finite and ≥ 0, but its slope overflows, and
/// at t = 0.5 s (where the segment starts) the interpolated value is
/// 0 + ∞·0 = NaN.
fn overflowing(s: &mut Scenario) {
    s.inputs.insert(
        "p_cmd_FC3".into(),
        vec![[0.0, 0.0], [0.5, 0.0], [0.5 + f64::EPSILON, 1.7e308]],
    );
}

#[test]
fn an_input_that_becomes_nan_mid_run_stops_it_with_time_and_name() {
    let model = nine_speed();
    let mut s = take_off();
    overflowing(&mut s);
    let e = simulate(&model, &s, &mut |_| {}).expect_err("the run is stopped");
    let SimError::Input {
        t,
        input,
        what,
        value,
        ..
    } = &e
    else {
        panic!("not an input error: {e}")
    };
    assert_eq!(input, "p_cmd_FC3");
    assert!((0.5..=0.5 + 1e-12).contains(t), "t = {t}");
    assert_eq!(*what, "value");
    assert!(value.is_nan());
    let text = e.to_string();
    assert!(
        text.contains("input `p_cmd_FC3` is not finite at t = 0.5000 s"),
        "{text}"
    );
    // The same profile shifted past the end of the run is harmless: the
    // check is on what the integrator evaluates, not a blanket refusal.
    let mut s = take_off();
    overflowing(&mut s);
    s.duration = 0.4;
    let r = simulate(&model, &s, &mut |_| {}).expect("runs to 0.4 s");
    let omega = &r.data[r.layout.input_speed];
    assert!(omega.iter().all(|w| w.is_finite()), "a finite trajectory");
    let k = r
        .columns
        .iter()
        .position(|c| c.name == "p_cmd_FC3")
        .unwrap();
    assert!(r.data[k].iter().all(|&p| p == 0.0), "the input held at 0");
}

#[test]
fn parameters_set_at_run_time_are_checked_before_the_run() {
    for (name, value, words) in [
        ("J_in", 0.0, "must be finite and > 0"),
        ("J_in", -0.3, "must be finite and > 0"),
        ("c_EG1", 0.0, "must be finite and > 0"),
        ("A_FC1", -1e-3, "must be finite and > 0"),
        ("d_EG1", -1.0, "must be finite and >= 0"),
        // A parameter the description has no role for: still not NaN.
        ("tau_FC1", f64::NAN, "must be a finite number"),
    ] {
        let mut model = nine_speed();
        let id = param_id(&model, name);
        model.set_param(id, value);
        let e = simulate(&model, &take_off(), &mut |_| {}).expect_err("refused");
        let SimError::Parameter {
            parameter,
            value: v,
            ..
        } = &e
        else {
            panic!("{name} = {value}: not a parameter error: {e}")
        };
        assert_eq!(parameter, name);
        assert!(v == &value || value.is_nan() && v.is_nan());
        let text = e.to_string();
        assert!(
            text.contains(&format!("parameter `{name}`")) && text.contains(words),
            "{text}"
        );
    }
}

#[test]
fn an_interpreted_model_is_checked_the_same_way() {
    let compiled = orrery::compiler::compile_str(SIMPSON_SOURCE).expect("Simpson compiles");
    let mut model = compiled.model();
    let d = model.description();
    let inertia = d.members[d.input_member.index()].inertia;
    let name = d.params[inertia.index()].name.clone();
    model.set_param(inertia, 0.0);
    let s = Scenario::built_in("simpson-1-2-3").unwrap();
    let e = simulate(&model, &s, &mut |_| {}).expect_err("refused");
    assert!(
        matches!(&e, SimError::Parameter { parameter, .. } if *parameter == name),
        "{e}"
    );
}

#[test]
fn a_nan_the_integrator_meets_names_the_time_and_the_state() {
    // A zero valve lag (τ ṗ = p_cmd − p): the description marks no bound
    // for it, so the run starts, and ṗ of FC1's pressure is 0/0 at once.
    let mut model = nine_speed();
    let id = param_id(&model, "tau_FC1");
    model.set_param(id, 0.0);
    let d = model.description();
    let fc1 = d.shift_element("FC1").unwrap();
    let pressure = d.states[d.shift_elements[fc1.index()].pressure.index()].name;
    let e = simulate(&model, &take_off(), &mut |_| {}).expect_err("the run fails");
    let SimError::Integration {
        t, state, source, ..
    } = &e
    else {
        panic!("not an integration error: {e}")
    };
    assert_eq!(*t, Some(0.0), "{e}");
    assert_eq!(state.as_deref(), Some(pressure), "{e}");
    assert!(
        matches!(
            source,
            orrery::runtime::Error::NonFinite {
                quantity: orrery::runtime::Quantity::Derivative,
                ..
            }
        ),
        "{source:?}"
    );
    let text = e.to_string();
    assert!(
        text.contains("at t = 0.0000 s") && text.contains(&format!("(state `{pressure}`)")),
        "{text}"
    );
}

#[test]
fn the_command_line_reports_a_mid_run_nan_input_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("nan.toml");
    std::fs::write(
        &scenario,
        "name = \"nan\"\nduration = 0.6\nthrottle = [[0.0, 1.0]]\n\
         [initial]\nengaged = [\"FC2\", \"FC4\"]\nengine_rpm = 1000.0\nvehicle_kmh = 0.0\n\
         [inputs]\np_cmd_FC3 = [[0.0, 0.0], [0.5, 0.0], [0.5000000000000002, 1.7e308]]\n",
    )
    .unwrap();
    let out = dir.path().join("o");
    let run = Command::new(env!("CARGO_BIN_EXE_orrery"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("simulate")
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("input `p_cmd_FC3` is not finite at t = 0.5000 s"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !out.exists(),
        "nothing written: the output directory is gone"
    );
}

#[test]
fn the_fmu_refuses_out_of_range_values_by_name() {
    use orrery_fmu::structure::Var;
    use orrery_fmu::{Instance, Kind};
    let mut inst = Instance::new("v", Kind::CoSimulation, NINE_SPEED_SOURCE).unwrap();
    let l = inst.structure().layout;
    let vr = |name: &str| {
        (0..l.len() as u32)
            .find(|&vr| inst.var_name(l.var(vr).unwrap()) == name)
            .unwrap()
    };
    let (thr, p, j) = (vr("throttle"), vr("p_cmd_FC1"), vr("J_in"));
    for (vr, value, needles) in [
        (thr, f64::NAN, ["`throttle`", "not a finite"]),
        (p, -2e5, ["`p_cmd_FC1`", ">= 0"]),
        (j, 0.0, ["`J_in`", "> 0"]),
    ] {
        let e = inst.set_real(&[vr], &[value]).expect_err("refused");
        for n in needles {
            assert!(e.message.contains(n), "{}", e.message);
        }
        assert!(e.message.contains("t = 0"), "{}", e.message);
    }
    // Accepted values still go in.
    inst.set_real(&[thr, p], &[1.0, 2e5]).unwrap();
    let mut v = [0.0; 2];
    inst.get_real(&[thr, p], &mut v).unwrap();
    assert_eq!(v, [1.0, 2e5]);
    assert_eq!(inst.var_name(Var::Input(0)), "throttle");
}
