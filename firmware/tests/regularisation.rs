//! The measurements behind the firmware's formulation (see `H` and
//! `fixed_step` in the crate docs): plain fixed 1 ms Rosenbrock steps fail
//! at FC1's lock-up in the take-off with the paper's exact model and with
//! the regularised one alike (so the error-controlled substeps are needed at
//! lock-ups), and the regularisation changes the adaptive take-off by less
//! than the tolerance of the paper's runs (rtol 1e-6).

use orrery_firmware::{FC1_RAMP, H, METHOD, N, NineSpeed, input, state};
use orrery_firmware::{take_off_commands, take_off_state};
use orrery_runtime::{InputSignals, Integrator, Method, Options, System};

/// The take-off commands as continuous ramps.
struct Ramp;

impl InputSignals<7> for Ramp {
    fn eval(&self, t: f64, u: &mut [f64; 7], du: &mut [f64; 7]) {
        take_off_commands(t).eval(t, u, du);
        for k in 1..FC1_RAMP.len() {
            let ((t0, p0), (t1, p1)) = (FC1_RAMP[k - 1], FC1_RAMP[k]);
            if t >= t0 && t < t1 {
                du[input::p_cmd_FC1] = (p1 - p0) / (t1 - t0);
            }
        }
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        FC1_RAMP.iter().map(|c| c.0).find(|&c| c > t)
    }
}

/// Plain fixed steps of `H` (no substeps) through the 3 s take-off: the
/// time of the first failure, if any.
fn plain_steps<S: System<N>>(model: &mut S, set: impl Fn(&mut S, f64)) -> Option<f64> {
    let mut integ = Integrator::<N>::new(Options::fixed(METHOD, H)).expect("options");
    let mut x = take_off_state();
    for k in 0..3000 {
        let t = k as f64 * H;
        set(model, t);
        if integ.step_fixed(model, t, &mut x, H).is_err() {
            return Some(t);
        }
    }
    None
}

#[test]
fn plain_1_ms_steps_fail_at_the_lock_up_with_or_without_regularisation() {
    let mut exact = orrery::models::nine_speed::NineSpeed::new(take_off_commands(0.0));
    let failed = plain_steps(&mut exact, |m, t| m.inputs = take_off_commands(t));
    eprintln!("exact model, plain 1 ms steps: fails at {failed:?} s");
    assert!(
        failed.is_some_and(|t| (1.2..1.35).contains(&t)),
        "exact model: {failed:?}"
    );
    let mut reg = NineSpeed::new(take_off_commands(0.0));
    let failed = plain_steps(&mut reg, |m, t| m.inputs = take_off_commands(t));
    eprintln!("regularised model, plain 1 ms steps: fails at {failed:?} s");
    assert!(
        failed.is_some_and(|t| (1.2..1.35).contains(&t)),
        "regularised model: {failed:?}"
    );
}

#[test]
fn the_regularisation_changes_the_adaptive_take_off_by_less_than_its_tolerance() {
    let opts = Options::new(Method::Rodas4).with_tol(1e-8, 1e-8);
    let mut xe = take_off_state();
    Integrator::new(opts)
        .expect("options")
        .integrate(
            &mut orrery::models::nine_speed::NineSpeed::new(Ramp),
            0.0,
            &mut xe,
            3.0,
            &mut (),
        )
        .expect("the exact model runs");
    let mut xr = take_off_state();
    Integrator::new(opts)
        .expect("options")
        .integrate(&mut NineSpeed::new(Ramp), 0.0, &mut xr, 3.0, &mut ())
        .expect("the regularised model runs");
    let mut worst: f64 = 0.0;
    for i in [
        state::omega_in,
        state::omega_b1c2,
        state::omega_c1a3,
        state::omega_a4,
        state::omega_c3b4,
        state::omega_front,
        state::v_vehicle,
    ] {
        let rel = (xr[i] - xe[i]).abs() / xe[i].abs().max(1.0);
        eprintln!(
            "{}: exact {:.9}, regularised {:.9} ({rel:.1e})",
            orrery_firmware::nine_speed::STATE_NAMES[i],
            xe[i],
            xr[i]
        );
        worst = worst.max(rel);
    }
    assert!(
        worst < 1e-6,
        "the regularisation moves the take-off by {worst:.2e}"
    );
}
