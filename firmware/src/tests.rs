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

/// The take-off through FC1's lock-up (≈ 1.25–1.3 s) in the firmware loop:
/// finite, plausible, and equal to the adaptive integrator's solution of the
/// same zero-order-hold commands.
#[test]
fn a_fixed_step_take_off_locks_first_gear_like_the_adaptive_integrator() {
    use orrery_runtime::ControlEvery;
    let t_end = 1.4;
    let r = launch(t_end).expect("the fixed-step launch runs");
    assert_eq!(r.steps, 1400 * u64::from(SUBSTEPS));
    assert!(r.x.iter().all(|v| v.is_finite()), "{:?}", r.x);
    let w_in = r.x[state::omega_in];
    let w_out = r.x[state::omega_c3b4];
    let v = r.x[state::v_vehicle];
    // Engine pulled down by the load but running, output and vehicle
    // moving forward.
    assert!(w_in > 50.0 && w_in < 700.0, "ω_in = {w_in}");
    assert!(w_out > 1.0, "ω_out = {w_out}");
    assert!(v > 0.5 && v < 15.0, "v = {v}");
    // FC1 holds b2: the gearbox turns at the 1st-gear ratio.
    let w_b2 = r.x[state::omega_b2];
    assert!(w_b2.abs() < 0.01 * w_in, "ω_b2 = {w_b2}");
    let ratio = w_in / w_out;
    assert!(ratio > 3.0 && ratio < 6.0, "ratio = {ratio}");
    eprintln!(
        "firmware launch {t_end} s ({} steps of {H:e} s): ω_in = {w_in:.3} rad/s, ω_out = \
         {w_out:.3} rad/s (ratio {ratio:.4}), v = {v:.4} m/s, max error estimate {:.3}",
        r.steps, r.max_error_estimate
    );

    // The same commands, changed every PERIOD by a control callback,
    // integrated adaptively at rtol = atol = 1e-8.
    let mut model = NineSpeed::new(take_off_commands(0.0));
    let mut x = take_off_state();
    let mut integ =
        Integrator::new(Options::new(Method::Rodas4).with_tol(1e-8, 1e-8)).expect("valid options");
    let mut ctl = ControlEvery::new(
        PERIOD,
        |t: f64, _x: &[f64; N], m: &mut NineSpeed<Commands>| {
            m.inputs = take_off_commands(t);
        },
    );
    integ
        .integrate(&mut model, 0.0, &mut x, t_end, &mut ctl)
        .expect("the adaptive launch runs");
    for i in [
        state::omega_in,
        state::omega_c3b4,
        state::omega_front,
        state::omega_rear,
        state::v_vehicle,
    ] {
        let (a, b) = (r.x[i], x[i]);
        assert!(
            (a - b).abs() <= 1e-4 * b.abs().max(1.0),
            "{}: fixed {a}, adaptive {b}",
            nine_speed::STATE_NAMES[i]
        );
    }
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

#[test]
fn a_step_needs_a_few_kilobytes_of_stack() {
    let mut integ = std::boxed::Box::new(
        Integrator::<N>::new(Options::fixed(Method::Rodas4, H).with_tol(TOL, TOL))
            .expect("valid options"),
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

/// The take-off commands as continuous signals (the ramp linear, with its
/// corners as breakpoints), for the adaptive reference.
struct Ramp;

impl InputSignals<M> for Ramp {
    fn eval(&self, t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        take_off_commands(t).eval(t, u, du_dt);
        let r = &FC1_RAMP;
        for k in 1..r.len() {
            if t >= r[k - 1].0 && t < r[k].0 {
                du_dt[input::p_cmd_FC1] = (r[k].1 - r[k - 1].1) / (r[k].0 - r[k - 1].0);
            }
        }
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        FC1_RAMP.iter().map(|c| c.0).find(|&c| c > t)
    }
}

/// The measurement behind [`H`]: fixed-step Rodas4 through the whole 3 s
/// take-off with several step sizes (the commands held over each step),
/// against the adaptive integrator. Slow (a few seconds in release), so
/// ignored: `cargo test -p orrery-firmware --release -- --ignored
/// --nocapture step_sizes`.
#[test]
#[ignore]
fn step_sizes_through_the_lock_up() {
    let t_end = 3.0;
    let mut reference = take_off_state();
    let mut integ =
        Integrator::new(Options::new(Method::Rodas4).with_tol(1e-9, 1e-9)).expect("valid options");
    integ
        .integrate(
            &mut NineSpeed::new(Ramp),
            0.0,
            &mut reference,
            t_end,
            &mut (),
        )
        .expect("the adaptive launch runs");
    let mut passed_h = false;
    for h in [1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 4e-5, 3e-5, 2.5e-5, 2e-5, 1e-5] {
        let mut integ = Integrator::<N>::new(Options::fixed(Method::Rodas4, h)).expect("options");
        let mut model = NineSpeed::new(take_off_commands(0.0));
        let mut x = take_off_state();
        let n = (t_end / h + 0.5) as u64;
        let mut outcome = Ok(());
        for k in 0..n {
            let t = k as f64 * h;
            model.inputs = take_off_commands(t);
            if let Err(e) = integ.step_fixed(&model, t, &mut x, h) {
                outcome = Err(e);
                break;
            }
        }
        let dev = |i: usize| (x[i] - reference[i]).abs() / reference[i].abs().max(1.0);
        let worst = [state::omega_in, state::omega_c3b4, state::v_vehicle]
            .map(dev)
            .into_iter()
            .fold(0.0, f64::max);
        let ok = outcome.is_ok() && worst < 1e-3;
        eprintln!(
            "h = {h:e}: {}",
            match outcome {
                Err(e) => std::format!("fails: {e}"),
                Ok(()) => std::format!(
                    "{} (largest relative deviation of ω_in, ω_out, v from the adaptive run: {worst:.1e})",
                    if ok {
                        "reproduces the adaptive run"
                    } else {
                        "diverges"
                    }
                ),
            }
        );
        if h == H {
            passed_h = ok;
        }
    }
    assert!(
        passed_h,
        "the firmware's step size H = {H:e} no longer passes"
    );
}
