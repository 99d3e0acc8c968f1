//! The paper's nine-speed model in a firmware-like build: `#![no_std]`, no
//! `alloc`, no allocator. The generated model and the runtime are all it
//! links; the state lives in fixed-size arrays owned by the caller.
//!
//! [`Drive`] is what a transmission controller's loop would hold: the
//! model, its state and a Rodas4 integrator stepped with a fixed step
//! ([`H`], one control period) by [`Drive::step`], the inputs held constant
//! over each period ([`Commands`], a zero-order hold). [`launch`] runs the
//! paper's take-off (1st gear: FC2 and FC4 applied, FC1 engaged by a
//! pressure ramp at full throttle) through such a loop. [`ffi`] is the
//! same loop behind `extern "C"` functions (header
//! `firmware/include/orrery_fw.h`).
//!
//! # Building it as a static library
//!
//! The crate is an `rlib`. A `no_std` static library needs a
//! `#[panic_handler]` and `panic = "abort"` (core's unwinding needs `std`);
//! neither may be in the `rlib` that the workspace's tests link next to
//! `std`. So the handler is behind the cargo feature `panic-handler`, and
//! the static library is built on demand:
//!
//! ```sh
//! CARGO_PROFILE_RELEASE_PANIC=abort cargo rustc -p orrery-firmware --release \
//!     --lib --crate-type staticlib --features panic-handler
//! ```
//!
//! `tests/firmware_symbols.rs` (in the workspace root) does exactly this in
//! its own target directory and checks that the archive's symbol table has
//! no allocator symbols.
#![no_std]
// Safe Rust everywhere except the C interface (`ffi`), which allows
// `unsafe` for its exported symbols and raw pointers only.
#![deny(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/nine_speed.rs"));
include!(concat!(env!("OUT_DIR"), "/names.rs"));

pub use nine_speed::{M, N, NineSpeed, input, state};
pub use orrery_runtime::Error;
pub use orrery_runtime::Method;
use orrery_runtime::model::{Bound, InputId, ParamId};
use orrery_runtime::{InputSignals, Integrator, Options, System};

/// The control period of the firmware loop (s): 1 kHz. Commands are
/// updated once per period.
pub const PERIOD: f64 = 1e-3;

/// The method of the firmware's fixed steps (see [`H`] for why a 1 ms
/// step works and `BENCHMARKS.md` for the choice).
pub const METHOD: Method = Method::Rodas4;

/// The fixed integration step (s): one control period, 1 ms.
///
/// Why 1 ms works now (measured; `BENCHMARKS.md`, "Firmware"): with the
/// exact |ω_slip| a Rosenbrock step that straddles a clutch's lock-up
/// linearises the wrong branch of the kink, and the stiff bristle mode of
/// the sticking clutch (a spring of ~10⁸ N·m/rad on inertias of
/// ~0.01 kg·m², period ~70 µs) is amplified: the exact model needed 20 µs
/// steps. The model here is generated through `orrery_compiler::regularise`
/// (see `build.rs`): |ω_slip| → √(ω_slip² + ε²) with ε = 1e-4 rad/s (the
/// parameter `eps_slip`), the clamp force's max(·, 0) and the tire slip's
/// max(|v|, v_min) smoothed, the Jacobian derived from the smoothed
/// equations. That makes the stick phases smooth for a 1 ms step; the few
/// lock-ups that are too fast for any single linearisation (a clutch that
/// grabs within a fraction of a millisecond) are caught by the step's error
/// estimate and redone adaptively by [`fixed_step`]
/// (`tests/regularisation.rs`, `tests/fixed_step.rs`).
pub const H: f64 = PERIOD;

/// Relative tolerance of the step's error test (see [`fixed_step`]): a
/// period whose 1 ms step's embedded error estimate exceeds it is redone
/// adaptively.
pub const TOL: f64 = 1e-3;

/// The most steps (accepted and rejected) the adaptive fallback of
/// [`fixed_step`] may take within one control period.
pub const MAX_SUBSTEPS: u32 = 64;

/// Absolute tolerance scale of a state by its name's prefix (speeds rad/s
/// and m/s, twists, bristle states, pressures, energies), as the simulator
/// scales its atol.
fn atol_scale(name: &str) -> f64 {
    let prefix = name.split('_').next().unwrap_or("");
    match prefix {
        "theta" => 1e-3,
        "z" => 1e-5,
        "p" => 1e5,
        "phi" => 1e-1,
        _ => 1.0,
    }
}

/// The options of the firmware's fixed steps for a model with these state
/// names: [`METHOD`], h = [`H`], rtol = [`TOL`], atol = [`TOL`] × the
/// state's scale.
pub fn fixed_options<const NS: usize>(names: &[&str; NS]) -> Options<NS> {
    let mut atol = [0.0; NS];
    for (a, n) in atol.iter_mut().zip(names) {
        *a = TOL * atol_scale(n);
    }
    Options::fixed(METHOD, H).with_tol_per_component([TOL; NS], atol)
}

/// What one control period took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Steps the period was integrated with: 1, or 1 + the adaptive
    /// fallback's steps (accepted and rejected).
    pub substeps: u32,
    /// The error estimate of the 1 ms step (> 1 if the period fell back).
    pub error: f64,
}

/// One control period of length `h` from (t, x): one Rosenbrock step with
/// the integrator's fixed-step options (see [`fixed_options`]), or, if that
/// step fails or its embedded error estimate exceeds 1, the period again
/// from the same state with the adaptive integrator (same method and
/// tolerances, first step h/8, at most h, at most [`MAX_SUBSTEPS`] steps).
/// On an error `x` is unchanged.
///
/// Why the fallback: the regularised model (see [`H`]) makes the 1 ms step
/// pass everywhere except at the few violent lock-ups, where a clutch
/// grabs within a fraction of a millisecond (the on-coming FC2 of the 4→5
/// shift: its slip falls by 6 rad/s per ms) and no single linearisation
/// spans the transition. The error estimate flags exactly those periods
/// (its median is ~1e-8 of the tolerance elsewhere): about 5 of 3000
/// periods in the take-off and in the shift, a few dozen of 100 000 in the
/// full-throttle run (`tests/fixed_step.rs`).
pub fn fixed_step<S: System<NS>, const NS: usize>(
    integ: &mut Integrator<NS>,
    sys: &mut S,
    t: f64,
    x: &mut [f64; NS],
    h: f64,
) -> Result<StepInfo, Error> {
    let start = *x;
    let error = match integ.step_fixed(sys, t, x, h) {
        Ok(e) if e <= 1.0 => {
            return Ok(StepInfo {
                substeps: 1,
                error: e,
            });
        }
        Ok(e) => e,
        Err(_) => f64::INFINITY,
    };
    *x = start;
    let fixed = *integ.options();
    let mut adaptive = fixed;
    adaptive.fixed_step = None;
    adaptive.h0 = Some(h / 8.0);
    adaptive.hmax = Some(h);
    adaptive.max_steps = MAX_SUBSTEPS as usize;
    integ.set_options(adaptive)?;
    let run = integ.integrate(sys, t, x, t + h, &mut ());
    integ.set_options(fixed)?;
    match run {
        Ok(stats) => Ok(StepInfo {
            substeps: 1 + stats.steps as u32,
            error,
        }),
        Err(e) => {
            *x = start;
            Err(e)
        }
    }
}

/// Engine speed at the start of the take-off: 1000 rpm in rad/s.
pub const OMEGA_IN_0: f64 = 104.72;

/// Full clamp pressure of an applied shift element (Pa).
pub const P_FULL: f64 = 20e5;

/// FC1's take-off pressure command as (t, p) corners: 1.5 bar at 0 s,
/// 15 bar at 1 s, 20 bar from 1.5 s on (paper Fig. 2).
pub const FC1_RAMP: [(f64, f64); 3] = [(0.0, 1.5e5), (1.0, 15e5), (1.5, 20e5)];

/// The inputs of one control period, held constant over it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Commands {
    /// Engine throttle, 0..1.
    pub throttle: f64,
    /// Commanded booster pressures of FC1 … FC6 (Pa).
    pub p_cmd: [f64; 6],
}

impl InputSignals<M> for Commands {
    fn eval(&self, _t: f64, u: &mut [f64; M], du_dt: &mut [f64; M]) {
        u[input::throttle] = self.throttle;
        u[input::p_cmd_FC1] = self.p_cmd[0];
        u[input::p_cmd_FC2] = self.p_cmd[1];
        u[input::p_cmd_FC3] = self.p_cmd[2];
        u[input::p_cmd_FC4] = self.p_cmd[3];
        u[input::p_cmd_FC5] = self.p_cmd[4];
        u[input::p_cmd_FC6] = self.p_cmd[5];
        *du_dt = [0.0; M];
    }
}

/// The take-off commands at time t: full throttle, FC2 and FC4 at full
/// pressure, FC1 on [`FC1_RAMP`] (linear between the corners).
pub fn take_off_commands(t: f64) -> Commands {
    let r = &FC1_RAMP;
    let mut p1 = r[r.len() - 1].1;
    if t <= r[0].0 {
        p1 = r[0].1;
    } else {
        for k in 1..r.len() {
            let ((t0, p0), (t1, p1k)) = (r[k - 1], r[k]);
            if t < t1 {
                p1 = p0 + (p1k - p0) * (t - t0) / (t1 - t0);
                break;
            }
        }
    }
    Commands {
        throttle: 1.0,
        p_cmd: [p1, P_FULL, 0.0, P_FULL, 0.0, 0.0],
    }
}

/// The take-off's initial state: engine at 1000 rpm, a1 and b3c4 held by
/// FC2 and FC4, the output c3b4 and the vehicle at rest; with these, the
/// Willis relations of EG1, EG3 and EG4 leave b1c2, c1a3 and a4 at rest, and
/// EG2 turns b2 at ω_in/(1 + k2), k2 = 122/42. Pressures p_FC2 = p_FC4 =
/// 20 bar, p_FC1 = 1.5 bar, everything else 0.
pub fn take_off_state() -> [f64; N] {
    let k2 = 122.0 / 42.0;
    let mut x = [0.0; N];
    x[state::omega_in] = OMEGA_IN_0;
    x[state::omega_b2] = OMEGA_IN_0 / (1.0 + k2);
    x[state::p_FC1] = FC1_RAMP[0].1;
    x[state::p_FC2] = P_FULL;
    x[state::p_FC4] = P_FULL;
    x
}

/// Why [`Drive::step`] refused or failed a period. The state and time are
/// those before the period in every case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DriveError {
    /// A command is NaN, infinite or outside its range (the throttle
    /// outside [0, 1], a pressure below 0): nothing was integrated.
    Command {
        /// The input's name (`throttle`, `p_cmd_FC1`, …).
        input: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
        /// The time of the refused period (s).
        t: f64,
    },
    /// A parameter set through [`Drive::params_mut`] is NaN, infinite or
    /// outside its bound (an inertia, stiffness or area not > 0, a damping
    /// below 0; [`Bound`]): nothing was integrated.
    Param {
        /// The parameter's name (`J_in`, `k_EG1`, …).
        param: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
        /// The time of the refused period (s).
        t: f64,
    },
    /// The integration failed (the runtime's error, with its time and
    /// state index).
    Step(Error),
}

impl From<Error> for DriveError {
    fn from(e: Error) -> Self {
        DriveError::Step(e)
    }
}

impl core::fmt::Display for DriveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            DriveError::Command {
                input,
                value,
                requirement,
                t,
            } => write!(
                f,
                "command `{input}` = {value} at t = {t} s: must be {requirement}"
            ),
            DriveError::Param {
                param,
                value,
                requirement,
                t,
            } => write!(
                f,
                "parameter `{param}` = {value} at t = {t} s: must be {requirement}"
            ),
            DriveError::Step(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for DriveError {}

/// The bound of the model's input `k` (the throttle in [0, 1], a pressure
/// ≥ 0), from its description.
pub fn input_bound(k: usize) -> Bound {
    nine_speed::DESCRIPTION.input_bound(InputId(k as u32))
}

/// The bound of the model's parameter `i` (in `PARAMS_CNAMES` order), from
/// its description's roles.
pub fn param_bound(i: usize) -> Bound {
    nine_speed::DESCRIPTION.param_bound(ParamId(i as u32))
}

impl Commands {
    /// The first command outside its bound: (input index, value).
    pub fn check(&self) -> Result<(), (usize, f64)> {
        let mut u = [0.0; M];
        let mut du = [0.0; M];
        self.eval(0.0, &mut u, &mut du);
        match (0..M).find(|&k| !input_bound(k).admits(u[k])) {
            Some(k) => Err((k, u[k])),
            None => Ok(()),
        }
    }
}

/// A controller's view of the driveline: the model with the commands of
/// the current period, its state and a fixed-step Rodas4 integrator. All
/// storage is inline (about 20 KB, most of it the integrator's two N×N
/// matrices); nothing allocates.
#[derive(Clone, Debug)]
pub struct Drive {
    model: NineSpeed<Commands>,
    integ: Integrator<N>,
    x: [f64; N],
    t: f64,
    steps: u64,
    /// Set by [`Drive::params_mut`]: the parameters are checked before
    /// the next step (once, not every period).
    params_changed: bool,
}

impl Drive {
    /// The model with the declaration's parameters at state `x0`, t = 0,
    /// with all commands zero.
    pub fn new(x0: [f64; N]) -> Result<Self, Error> {
        let opts = fixed_options(&nine_speed::STATE_NAMES);
        Ok(Drive {
            model: NineSpeed::new(Commands::default()),
            integ: Integrator::new(opts)?,
            x: x0,
            t: 0.0,
            steps: 0,
            params_changed: false,
        })
    }

    /// Sets the commands of the next period(s). They are checked by the
    /// next [`Drive::step`] (a NaN throttle or a negative pressure is a
    /// [`DriveError::Command`] there, not a NaN state).
    pub fn set_commands(&mut self, commands: Commands) {
        self.model.inputs = commands;
    }

    /// The commands and (if changed) the parameters against their bounds.
    fn check(&mut self) -> Result<(), DriveError> {
        if let Err((k, value)) = self.model.inputs.check() {
            return Err(DriveError::Command {
                input: nine_speed::INPUT_NAMES[k],
                value,
                requirement: input_bound(k).requirement(),
                t: self.t,
            });
        }
        if self.params_changed {
            let d = &nine_speed::DESCRIPTION;
            for (i, p) in d.params.iter().enumerate() {
                let value = self.model.params().get(ParamId(i as u32));
                let bound = param_bound(i);
                if !bound.admits(value) {
                    return Err(DriveError::Param {
                        param: p.name,
                        value,
                        requirement: bound.requirement(),
                        t: self.t,
                    });
                }
            }
            self.params_changed = false;
        }
        Ok(())
    }

    /// One control period: [`fixed_step`] over [`H`] with the current
    /// commands (one step, or substeps at a violent lock-up). Commands and
    /// changed parameters are checked first. On an error the state and
    /// time are unchanged.
    pub fn step(&mut self) -> Result<StepInfo, DriveError> {
        self.check()?;
        let info = fixed_step(&mut self.integ, &mut self.model, self.t, &mut self.x, H)?;
        self.steps += 1;
        self.t = self.steps as f64 * H;
        Ok(info)
    }

    /// Replaces the state (the time is kept).
    pub fn set_state(&mut self, x: [f64; N]) {
        self.x = x;
    }

    /// The parameters (the declaration's values and the regularisation
    /// widths), to change them before or between steps; the next
    /// [`Drive::step`] checks them ([`DriveError::Param`]).
    ///
    /// A guard: the model's reciprocals of parameters are recomputed when
    /// it is dropped (once per change, not every period).
    pub fn params_mut(&mut self) -> nine_speed::ParamsMut<'_> {
        self.params_changed = true;
        self.model.params_mut()
    }

    /// The parameters.
    pub fn params(&self) -> &nine_speed::Params {
        self.model.params()
    }

    /// Every named output at the current time and state.
    pub fn outputs(&self) -> nine_speed::Outputs {
        self.model.outputs(self.t, &self.x)
    }

    /// The state.
    pub fn state(&self) -> &[f64; N] {
        &self.x
    }

    /// The time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The model (its parameters and current commands).
    pub fn model(&self) -> &NineSpeed<Commands> {
        &self.model
    }
}

/// What a take-off run reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaunchResult {
    /// The state at the end.
    pub x: [f64; N],
    /// Steps taken.
    pub steps: u64,
    /// The largest error estimate of any step (≤ 1: every step would have
    /// passed the adaptive integrator's test at [`TOL`]).
    pub max_error_estimate: f64,
}

/// Runs the take-off for `duration` seconds (rounded to whole control
/// periods), setting the commands at the start of every period as a
/// controller would.
pub fn launch(duration: f64) -> Result<LaunchResult, DriveError> {
    let mut drive = Drive::new(take_off_state())?;
    let periods = (duration / PERIOD + 0.5) as u32;
    let mut max_err: f64 = 0.0;
    for _ in 0..periods {
        drive.set_commands(take_off_commands(drive.time()));
        max_err = max_err.max(drive.step()?.error);
    }
    Ok(LaunchResult {
        x: drive.x,
        steps: drive.steps,
        max_error_estimate: max_err,
    })
}

/// Evaluates the model's right-hand side once with constant inputs: the
/// smallest thing firmware would call.
pub fn derivative(x: &[f64; N], u: &[f64; M], dx: &mut [f64; N]) {
    NineSpeed::new(*u).rhs(0.0, x, dx);
}

/// The panic handler of the static library (feature `panic-handler`): a
/// firmware would reset or enter a safe state; this one spins.
#[cfg(feature = "panic-handler")]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

#[allow(unsafe_code)]
pub mod ffi;

#[cfg(test)]
mod tests;
