//! The paper's nine-speed model in a firmware-like build: `#![no_std]`, no
//! `alloc`, no allocator. The generated model and the runtime are all it
//! links; the state lives in fixed-size arrays owned by the caller.
//!
//! [`Drive`] is what a transmission controller's loop would hold: the
//! model, its state and a Rodas4 integrator stepped with a fixed step
//! ([`H`], one control period) by [`Drive::step`], the inputs held constant
//! over each period ([`Commands`], a zero-order hold). [`launch`] runs the
//! paper's take-off (1st gear: FC2 and FC4 applied, FC1 engaged by a
//! pressure ramp at full throttle) through such a loop.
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
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/nine_speed.rs"));

pub use nine_speed::{M, N, NineSpeed, input, state};
pub use orrery_runtime::Error;
use orrery_runtime::{InputSignals, Integrator, Method, Options, System};

/// The control period of the firmware loop (s): 1 kHz. Commands are
/// updated once per period.
pub const PERIOD: f64 = 1e-3;

/// Integration steps per control period.
pub const SUBSTEPS: u32 = 50;

/// The fixed integration step (s): 20 µs, [`PERIOD`] / [`SUBSTEPS`].
///
/// Why so small: at FC1's lock-up (t ≈ 1.25 s of the take-off) the LuGre
/// bristle of a sticking clutch is a very stiff spring whose slip crosses
/// zero every few microseconds, and a Rosenbrock step that straddles the
/// kink of |slip| sees a Jacobian of the wrong branch. Fixed-step Rodas4
/// from the take-off state, the commands held over each step, blows up
/// (non-finite stage values at t ≈ 1.25–1.29 s) with h = 1 ms, 0.5 ms,
/// 0.2 ms, 0.1 ms and 50 µs, and reproduces the adaptive solution of the
/// whole 3 s launch to 1e-7 with 40, 30, 25, 20 and 10 µs (the ignored test
/// `step_sizes_through_the_lock_up`); fed the ramp continuously, 40 µs
/// failed too. 20 µs keeps a margin of 2 to 2.5. (Rodas5P and ROS34PW2
/// behave alike; the adaptive integrator takes steps down to a few µs at
/// each zero crossing and 2–3 ms elsewhere.) See `BENCHMARKS.md` for the
/// cost.
pub const H: f64 = PERIOD / SUBSTEPS as f64;

/// Error tolerances of the step's error estimate (only reported; the fixed
/// step has no error control).
pub const TOL: f64 = 1e-6;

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
}

impl Drive {
    /// The model with the declaration's parameters at state `x0`, t = 0,
    /// with all commands zero.
    pub fn new(x0: [f64; N]) -> Result<Self, Error> {
        let opts = Options::fixed(Method::Rodas4, H).with_tol(TOL, TOL);
        Ok(Drive {
            model: NineSpeed::new(Commands::default()),
            integ: Integrator::new(opts)?,
            x: x0,
            t: 0.0,
            steps: 0,
        })
    }

    /// Sets the commands of the next period(s).
    pub fn set_commands(&mut self, commands: Commands) {
        self.model.inputs = commands;
    }

    /// One Rodas4 step of [`H`]: returns the step's error estimate (≤ 1:
    /// the adaptive integrator would have accepted it at [`TOL`]). On an
    /// error the state is unchanged.
    pub fn step(&mut self) -> Result<f64, Error> {
        let err = self.integ.step_fixed(&self.model, self.t, &mut self.x, H)?;
        self.steps += 1;
        self.t = self.steps as f64 * H;
        Ok(err)
    }

    /// One control period: [`SUBSTEPS`] steps with the current commands;
    /// returns the largest error estimate among them.
    pub fn period(&mut self) -> Result<f64, Error> {
        let mut max_err: f64 = 0.0;
        for _ in 0..SUBSTEPS {
            max_err = max_err.max(self.step()?);
        }
        Ok(max_err)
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
pub fn launch(duration: f64) -> Result<LaunchResult, Error> {
    let mut drive = Drive::new(take_off_state())?;
    let periods = (duration / PERIOD + 0.5) as u32;
    let mut max_err: f64 = 0.0;
    for _ in 0..periods {
        drive.set_commands(take_off_commands(drive.time()));
        max_err = max_err.max(drive.period()?);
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

#[cfg(test)]
mod tests;
