//! The harness of the firmware's accuracy tests: a scenario (take-off,
//! 4→5 shift, full throttle) run on a 1 ms tick, either with the firmware's
//! fixed steps (the regularised model, commands held over each step) or
//! adaptively on the paper's exact model (`orrery::models`, rtol 1e-8, the
//! commands as continuous ramps), with the same lock detection and the same
//! small upshift controller, so the two runs can be compared tick by tick.

#![allow(dead_code)]

use orrery::compiler::topology::Topology;
use orrery::sim::inputs::ProfileInputs;
use orrery::sim::profile::Profile;
use orrery::sim::run::{LOCK_SLIP, gear_elements, topology_and_kinds};
use orrery::sim::{Scenario, simulate};
use orrery_firmware::{Commands, H, M, fixed_options, fixed_step, nine_speed_audit as fw};
use orrery_runtime::{InputSignals, Integrator, Method, Options};

/// States of the audit variant (the base model's and eight energies).
pub const NA: usize = fw::N;

/// Pressure above which a booster clamps (the return spring's kiss point,
/// 1 bar in `models/nine_speed.gear`).
const KISS: f64 = 1e5;

/// What a run records.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Tick times (s), after each step.
    pub t: Vec<f64>,
    /// The state at each tick.
    pub x: Vec<[f64; NA]>,
    /// (t, element) of every lock-up: |slip| falls below `LOCK_SLIP` with
    /// the booster clamping.
    pub locks: Vec<(f64, usize)>,
    /// (t, element) of every unlock (|slip| above 2·`LOCK_SLIP`).
    pub unlocks: Vec<(f64, usize)>,
    /// (t, gear) of every upshift's start.
    pub shifts: Vec<(f64, String)>,
    /// Steps the integrator took.
    pub steps: usize,
    /// Periods the fixed-step run split into substeps.
    pub split_periods: usize,
}

/// How to advance one tick.
pub enum Stepper {
    /// The firmware: one fixed step of `H` of the regularised model.
    Fixed,
    /// The reference: the exact model, adaptive, rtol = atol = 1e-8.
    Reference,
}

/// The scenario's input profiles (as `orrery::sim` builds them).
fn profiles(sc: &Scenario, topo: &Topology) -> ProfileInputs<M> {
    let mut p: [Profile; M] = std::array::from_fn(|_| Profile::constant(0.0));
    let bar = |pts: &[[f64; 2]]| pts.iter().map(|q| (q[0], q[1] * 1e5)).collect::<Vec<_>>();
    p[0] = Profile::new(sc.throttle.iter().map(|q| (q[0], q[1])).collect()).expect("throttle");
    for name in &sc.initial.engaged {
        let e = topo.shift_element(name).expect("element");
        p[1 + e] = Profile::constant(sc.initial.engaged_pressure_bar * 1e5);
    }
    for (name, pts) in &sc.pressure {
        let e = topo.shift_element(name).expect("element");
        p[1 + e] = Profile::new(bar(pts)).expect("pressure profile");
    }
    ProfileInputs { profiles: p }
}

/// The commands of the tick starting at t (zero-order hold).
fn held(inputs: &ProfileInputs<M>, t: f64) -> Commands {
    let mut u = [0.0; M];
    let mut du = [0.0; M];
    inputs.eval(t, &mut u, &mut du);
    Commands {
        throttle: u[0],
        p_cmd: [u[1], u[2], u[3], u[4], u[5], u[6]],
    }
}

/// The scenario's initial state, as the simulator sets it up (consistent
/// speeds, steady bristle states, static pre-loads): the first sample of
/// its run.
pub fn initial_state(sc: &Scenario) -> [f64; NA] {
    let mut short = sc.clone();
    short.duration = sc.sample_interval;
    let r = simulate(&short, &mut |_| {}).expect("the simulator sets up the scenario");
    let mut x = [0.0; NA];
    for (i, name) in fw::STATE_NAMES.iter().enumerate() {
        x[i] = r.column(name).unwrap_or_else(|| panic!("no column {name}"))[0];
    }
    x
}

/// Absolute-tolerance scale per state, as the simulator uses.
fn atol_scale(name: &str) -> f64 {
    match name.split('_').next().unwrap_or("") {
        "theta" => 1e-3,
        "z" => 1e-5,
        "p" => 1e5,
        "phi" => 1e-1,
        _ => 1.0,
    }
}

/// Runs `sc` (its duration, profiles and controller) on a 1 ms tick.
pub fn run(sc: &Scenario, stepper: Stepper, schedule: Option<&[(f64, String)]>) -> Trace {
    let (topo, _) = topology_and_kinds();
    assert_eq!(
        orrery::models::nine_speed_audit::STATE_NAMES,
        fw::STATE_NAMES,
        "the firmware's model has the paper model's state layout"
    );
    let mut inputs = profiles(sc, &topo);
    let mut x = initial_state(sc);
    let ne = topo.shift_elements.len();
    let mut locked = vec![false; ne];
    for name in &sc.initial.engaged {
        locked[topo.shift_element(name).expect("element")] = true;
    }
    let slip = |x: &[f64; NA], e: usize| {
        let se = &topo.shift_elements[e];
        se.from.map_or(0.0, |f| x[f]) - x[se.to]
    };
    let pressure = |e: usize| {
        let name = format!("p_{}", topo.shift_elements[e].name);
        fw::STATE_NAMES
            .iter()
            .position(|n| *n == name)
            .expect("pressure state")
    };
    let pressures: Vec<usize> = (0..ne).map(pressure).collect();

    let mut fixed_model = fw::NineSpeedAudit::new(Commands::default());
    let mut fixed = Integrator::<NA>::new(fixed_options(&fw::STATE_NAMES)).expect("options");
    let atol: [f64; NA] = std::array::from_fn(|i| 1e-8 * atol_scale(fw::STATE_NAMES[i]));
    let ref_opts = Options::new(Method::Rodas4)
        .with_tol_per_component([1e-8; NA], atol)
        .with_max_steps(10_000_000);
    let mut reference = Integrator::<NA>::new(ref_opts.with_h0(1e-6)).expect("options");
    let mut ref_model = orrery::models::nine_speed_audit::NineSpeedAudit::new(inputs.clone());

    let mut trace = Trace::default();
    let ticks = (sc.duration / H).round() as usize;
    let control_every = sc
        .controller
        .as_ref()
        .map(|c| (c.period / H).round() as usize);
    let mut gear = sc.initial.gear.clone();
    // (target gear, on-coming element, start time)
    let mut shift: Option<(String, usize, f64)> = None;
    let mut last_shift_end = f64::NEG_INFINITY;
    for k in 0..ticks {
        let t = k as f64 * H;
        match stepper {
            Stepper::Fixed => {
                // The commands of the period at its midpoint (a controller
                // would send the ramp's value for the coming period; holding
                // the value at its start lags the ramps by half a period).
                fixed_model.inputs = held(&inputs, t + 0.5 * H);
                let info = fixed_step(&mut fixed, &mut fixed_model, t, &mut x, H)
                    .unwrap_or_else(|e| panic!("{}: fixed step at t = {t}: {e}", sc.name));
                trace.steps += info.substeps as usize;
                if info.substeps > 1 {
                    trace.split_periods += 1;
                }
            }
            Stepper::Reference => {
                ref_model.inputs = inputs.clone();
                if let Some(h) = reference.next_step_size() {
                    reference.set_options(ref_opts.with_h0(h)).expect("options");
                }
                let s = reference
                    .integrate(&mut ref_model, t, &mut x, t + H, &mut ())
                    .unwrap_or_else(|e| panic!("{}: reference at t = {t}: {e}", sc.name));
                trace.steps += s.steps;
            }
        }
        let t1 = (k + 1) as f64 * H;
        trace.t.push(t1);
        trace.x.push(x);
        for e in 0..ne {
            let s = slip(&x, e).abs();
            let clamps = x[pressures[e]] > KISS;
            let now = if locked[e] {
                clamps && s < 2.0 * LOCK_SLIP
            } else {
                clamps && s < LOCK_SLIP
            };
            if now != locked[e] {
                if now {
                    trace.locks.push((t1, e));
                } else {
                    trace.unlocks.push((t1, e));
                }
            }
            locked[e] = now;
        }
        // The upshift controller of `orrery::sim` (same rules), every
        // control period.
        let (Some(c), Some(every)) = (&sc.controller, control_every) else {
            continue;
        };
        if (k + 1) % every != 0 {
            continue;
        }
        if let Some((to, on, start)) = shift.clone() {
            let ramp_end = c.on_coming.last().map_or(0.0, |p| p[0]);
            if locked[on] || t1 >= start + ramp_end {
                gear = Some(to);
                shift = None;
                last_shift_end = t1;
            }
            continue;
        }
        let Some(g) = gear.clone() else { continue };
        let rpm = x[0] * 30.0 / std::f64::consts::PI;
        let (Some(pos), Some(top)) = (
            c.order.iter().position(|o| *o == g),
            c.order.iter().position(|o| *o == c.top_gear),
        ) else {
            continue;
        };
        let now_els = gear_elements(&topo, &g).expect("gear");
        let due = match schedule {
            // Replaying another run's upshift instants.
            Some(s) => s.iter().any(|(ts, _)| (ts - t1).abs() < 0.5 * H),
            None => {
                pos < top
                    && rpm >= c.upshift_rpm.at(pos)
                    && t1 >= last_shift_end + c.settle
                    && now_els.iter().all(|&e| locked[e])
            }
        };
        if !due {
            continue;
        }
        let next = c.order[pos + 1].clone();
        let next_els = gear_elements(&topo, &next).expect("gear");
        let shifted = |pts: &[[f64; 2]]| -> Vec<(f64, f64)> {
            pts.iter().map(|p| (t1 + p[0], p[1] * 1e5)).collect()
        };
        let mut on_coming = 0;
        for &e in &now_els {
            if !next_els.contains(&e) {
                inputs.profiles[1 + e].rebase(t1, &shifted(&c.off_going));
            }
        }
        for &e in &next_els {
            if !now_els.contains(&e) {
                inputs.profiles[1 + e].rebase(t1, &shifted(&c.on_coming));
                on_coming = e;
            }
        }
        trace.shifts.push((t1, next.clone()));
        shift = Some((next, on_coming, t1));
    }
    trace
}

/// Kinetic energy of every inertia and elastic energy of every spring.
pub fn stored_energy(x: &[f64; NA]) -> f64 {
    use fw::state as s;
    let p = fw::Params::default();
    let kinetic = 0.5
        * (p.J_in * x[s::omega_in].powi(2)
            + p.J_b2 * x[s::omega_b2].powi(2)
            + p.J_b1c2 * x[s::omega_b1c2].powi(2)
            + p.J_a1 * x[s::omega_a1].powi(2)
            + p.J_c1a3 * x[s::omega_c1a3].powi(2)
            + p.J_b3c4 * x[s::omega_b3c4].powi(2)
            + p.J_a4 * x[s::omega_a4].powi(2)
            + p.J_c3b4 * x[s::omega_c3b4].powi(2)
            + p.J_front * x[s::omega_front].powi(2)
            + p.J_rear * x[s::omega_rear].powi(2)
            + p.m_vehicle * x[s::v_vehicle].powi(2));
    let elastic = 0.5
        * (p.c_EG1 * x[s::theta_EG1].powi(2)
            + p.c_EG2 * x[s::theta_EG2].powi(2)
            + p.c_EG3 * x[s::theta_EG3].powi(2)
            + p.c_EG4 * x[s::theta_EG4].powi(2)
            + p.c_shaft_1 * x[s::phi_shaft_1].powi(2)
            + p.c_shaft_2 * x[s::phi_shaft_2].powi(2));
    kinetic + elastic
}

/// (engine work, residual of the energy balance) at the end of a run:
/// W_engine − ΔE_stored − Σ dissipated.
pub fn energy_balance(tr: &Trace, x0: &[f64; NA]) -> (f64, f64) {
    use fw::state as s;
    let x = tr.x.last().expect("a tick");
    let engine = x[s::W_engine];
    let dissipated = x[s::W_clutches]
        + x[s::W_gear_dampers]
        + x[s::W_shaft_dampers]
        + x[s::W_tire_slip]
        + x[s::W_rolling]
        + x[s::W_drag]
        + x[s::W_loads];
    (
        engine,
        engine - (stored_energy(x) - stored_energy(x0)) - dissipated,
    )
}

/// The worst deviation of each member speed (the model's first eight
/// states) over the run, as a fraction of the reference's range.
pub fn worst_speed_deviation(
    fixed: &Trace,
    reference: &Trace,
    aligned: bool,
) -> (f64, &'static str) {
    assert_eq!(fixed.x.len(), reference.x.len());
    let mut worst = (0.0, "");
    for i in 0..8 {
        let (lo, hi) = reference
            .x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x[i]), b.max(x[i]))
            });
        let range = (hi - lo).max(1.0);
        let n = fixed.x.len();
        let dev = (0..n)
            .map(|k| {
                let d = |j: usize| (fixed.x[k][i] - reference.x[j][i]).abs();
                if aligned {
                    d(k).min(d(k.saturating_sub(1))).min(d((k + 1).min(n - 1)))
                } else {
                    d(k)
                }
            })
            .fold(0.0, f64::max)
            / range;
        if dev > worst.0 {
            worst = (dev, fw::STATE_NAMES[i]);
        }
    }
    worst
}

/// Pairs the lock-ups of the two runs (per element, in order) and returns
/// the largest |Δt|; panics if the runs lock different elements or a
/// different number of times.
pub fn worst_lock_offset(fixed: &Trace, reference: &Trace) -> f64 {
    let (topo, _) = topology_and_kinds();
    let names: Vec<&str> = topo
        .shift_elements
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let per = |tr: &Trace, e: usize| -> Vec<f64> {
        tr.locks.iter().filter(|l| l.1 == e).map(|l| l.0).collect()
    };
    let mut worst: f64 = 0.0;
    for (e, name) in names.iter().enumerate() {
        let (a, b) = (per(fixed, e), per(reference, e));
        assert_eq!(
            a.len(),
            b.len(),
            "{name} locks at {a:?} in the fixed-step run, at {b:?} in the reference"
        );
        for (ta, tb) in a.iter().zip(&b) {
            worst = worst.max((ta - tb).abs());
        }
    }
    worst
}
