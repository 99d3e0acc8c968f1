//! Correctness of the firmware build: the take-off state, a fixed-step
//! launch, and the stack a step needs. (Unit tests link `std` for the
//! harness; the library itself does not.)

extern crate std;

use core::cell::Cell;
use std::eprintln;

use super::*;

#[test]
fn the_model_at_rest_stays_at_rest() {
    // All speeds, twists and pressures zero, no throttle, no pressure:
    // nothing moves.
    let x = [0.0; N];
    let u = [0.0; M];
    let mut dx = [1.0; N];
    derivative(&x, &u, &mut dx);
    assert!(dx.iter().all(|&d| d == 0.0), "{dx:?}");
}

#[test]
fn the_take_off_state_is_kinematically_consistent() {
    // The gear sets are not twisting: dθ/dt = Δω = 0 for EG1 … EG4.
    let x = take_off_state();
    let model = NineSpeed::new(take_off_commands(0.0));
    let mut dx = [0.0; N];
    model.rhs(0.0, &x, &mut dx);
    for i in [
        state::theta_EG1,
        state::theta_EG2,
        state::theta_EG3,
        state::theta_EG4,
    ] {
        assert!(
            dx[i].abs() < 1e-12,
            "{}: {}",
            nine_speed::STATE_NAMES[i],
            dx[i]
        );
    }
    // The brake pressures are at their commands.
    assert_eq!(dx[state::p_FC2], 0.0);
    assert_eq!(dx[state::p_FC4], 0.0);
}

#[test]
fn the_ramp_has_the_papers_corners() {
    assert_eq!(take_off_commands(0.0).p_cmd[0], 1.5e5);
    assert!((take_off_commands(0.5).p_cmd[0] - 8.25e5).abs() < 1e-6);
    assert!((take_off_commands(1.0).p_cmd[0] - 15e5).abs() < 1e-6);
    assert!((take_off_commands(1.25).p_cmd[0] - 17.5e5).abs() < 1e-6);
    assert_eq!(take_off_commands(2.0).p_cmd[0], 20e5);
}

/// Commands that record the lowest stack address they are evaluated at:
/// the generated rhs and jacobian call `eval` first thing, so this is the
/// depth of the deepest frames of a step (the jacobian's or rhs's own
/// frame, below the integrator's).
struct Probe {
    commands: Commands,
    lowest: Cell<usize>,
}

impl InputSignals<M> for Probe {
    #[inline(never)]
    fn eval(&self, t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        let marker = 0u8;
        let here = core::hint::black_box(&marker) as *const u8 as usize;
        if here < self.lowest.get() {
            self.lowest.set(here);
        }
        self.commands.eval(t, u, du_dt);
    }
}

/// One step from a fresh frame; returns the stack depth below this
/// function's frame that the step reached.
#[inline(never)]
fn probed_step(integ: &mut Integrator<N>, model: &NineSpeed<Probe>, x: &mut [f64; N]) -> usize {
    let marker = 0u8;
    let base = core::hint::black_box(&marker) as *const u8 as usize;
    model.inputs.lowest.set(usize::MAX);
    integ.step_fixed(model, 0.0, x, H).expect("one step");
    base - model.inputs.lowest.get()
}

/// The adaptive fallback of a period (what `fixed_step` runs when the 1 ms
/// step is flagged) from a fresh frame; returns the stack depth it reached.
#[inline(never)]
fn probed_fallback(
    integ: &mut Integrator<N>,
    model: &mut NineSpeed<Probe>,
    x: &mut [f64; N],
) -> usize {
    let marker = 0u8;
    let base = core::hint::black_box(&marker) as *const u8 as usize;
    model.inputs.lowest.set(usize::MAX);
    integ
        .integrate(model, 0.0, x, H, &mut ())
        .expect("the period");
    base - model.inputs.lowest.get()
}

#[test]
fn a_step_needs_a_few_kilobytes_of_stack() {
    let mut integ = std::boxed::Box::new(
        Integrator::<N>::new(Options::fixed(METHOD, H).with_tol(TOL, TOL)).expect("valid options"),
    );
    let model = NineSpeed::new(Probe {
        commands: take_off_commands(0.0),
        lowest: Cell::new(usize::MAX),
    });
    let mut x = take_off_state();
    let depth = probed_step(&mut integ, &model, &mut x);
    let integ_size = core::mem::size_of::<Integrator<N>>();
    let drive_size = core::mem::size_of::<Drive>();
    eprintln!(
        "stack below the caller's frame at the deepest probe of a step: {depth} bytes; \
         size_of::<Integrator<N>>() = {integ_size}, size_of::<Drive>() = {drive_size}"
    );
    assert!(depth > 0 && depth < 16 * 1024, "{depth}");
    let mut adaptive = std::boxed::Box::new(
        Integrator::<N>::new(Options::new(METHOD).with_tol(TOL, TOL).with_hmax(H))
            .expect("valid options"),
    );
    let mut model = model;
    let mut x = take_off_state();
    let fallback = probed_fallback(&mut adaptive, &mut model, &mut x);
    eprintln!("stack below the caller's frame in the adaptive fallback: {fallback} bytes");
    assert!(fallback > 0 && fallback < 16 * 1024, "{fallback}");

    // And a step really runs on a small stack: a thread with 64 KiB (the
    // Drive, about 20 KB, lives on it too).
    let handle = std::thread::Builder::new()
        .stack_size(64 * 1024)
        .spawn(|| {
            let mut drive = Drive::new(take_off_state()).expect("valid options");
            drive.set_commands(take_off_commands(0.0));
            drive.step().expect("one step");
            drive.state()[state::omega_in]
        })
        .expect("a thread");
    let w = handle.join().expect("the step fits in 64 KiB");
    assert!(w.is_finite());
}

/// The name of the parameter that is the inertia of the input member.
fn input_inertia() -> (usize, &'static str) {
    let d = &nine_speed::DESCRIPTION;
    let i = d.members[d.input_member.index()].inertia.index();
    (i, d.params[i].name)
}

#[test]
fn commands_outside_their_range_are_refused_by_name_before_the_step() {
    let mut drive = Drive::new(take_off_state()).expect("valid options");
    drive.set_commands(take_off_commands(0.0));
    drive.step().expect("a good period");
    let (x, t) = (*drive.state(), drive.time());
    let mut bad = take_off_commands(t);
    bad.throttle = f64::NAN;
    drive.set_commands(bad);
    match drive.step() {
        Err(DriveError::Command {
            input,
            t: at,
            value,
            ..
        }) => {
            assert_eq!(input, "throttle");
            assert_eq!(at, t);
            assert!(value.is_nan());
        }
        other => panic!("expected a refused throttle, got {other:?}"),
    }
    let mut bad = take_off_commands(t);
    bad.p_cmd[2] = -1e5;
    drive.set_commands(bad);
    let e = drive.step().expect_err("a negative pressure is refused");
    assert!(
        matches!(e, DriveError::Command { input: "p_cmd_FC3", value, .. } if value == -1e5),
        "{e:?}"
    );
    let text = std::format!("{e}");
    assert!(
        text.contains("p_cmd_FC3") && text.contains(">= 0"),
        "{text}"
    );
    // Nothing moved, and good commands go on from there.
    assert_eq!(*drive.state(), x);
    assert_eq!(drive.time(), t);
    drive.set_commands(take_off_commands(t));
    drive.step().expect("good commands again");
}

#[test]
fn a_parameter_outside_its_bound_is_refused_by_name_before_the_step() {
    let (i, name) = input_inertia();
    let mut drive = Drive::new(take_off_state()).expect("valid options");
    drive.set_commands(take_off_commands(0.0));
    let j = *param_mut(&mut drive.params_mut(), i).expect("index in range");
    for bad in [0.0, -j, f64::NAN] {
        *param_mut(&mut drive.params_mut(), i).unwrap() = bad;
        match drive.step() {
            Err(DriveError::Param { param, .. }) => assert_eq!(param, name),
            other => panic!("{name} = {bad}: expected a refused parameter, got {other:?}"),
        }
        assert_eq!(drive.time(), 0.0);
    }
    *param_mut(&mut drive.params_mut(), i).unwrap() = 2.0 * j;
    drive.step().expect("a positive inertia is fine");
}

#[test]
fn the_c_parameter_order_is_the_descriptions() {
    let d = &nine_speed::DESCRIPTION;
    assert_eq!(PARAMS_CNAMES.len(), d.params.len());
    let mut drive = Drive::new(take_off_state()).unwrap();
    for (i, p) in d.params.iter().enumerate() {
        assert_eq!(PARAMS_CNAMES[i].to_str().unwrap(), p.name);
        let v = *param_mut(&mut drive.params_mut(), i).unwrap();
        assert_eq!(
            v,
            drive.params().get(orrery_runtime::model::ParamId(i as u32))
        );
    }
    let (i, _) = input_inertia();
    assert_eq!(param_bound(i), orrery_runtime::model::Bound::Positive);
}
