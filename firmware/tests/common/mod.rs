//! The harness of the firmware's accuracy tests: a scenario (take-off,
//! 4→5 shift, full throttle) run on a 1 ms tick, either with the firmware's
//! fixed steps (the regularised model, commands held over each step) or
//! adaptively on the paper's exact model (`orrery::models`, rtol 1e-8, the
//! commands as continuous ramps), with the same lock detection and the same
//! small upshift controller, so the two runs can be compared tick by tick.

#![allow(dead_code)]

use orrery::models::nine_speed_audit::{self as reference, NineSpeedAudit};
use orrery::sim::inputs::ProfileInputs;
use orrery::sim::plan::GearTable;
use orrery::sim::profile::Profile;
use orrery::sim::run::LOCK_SLIP;
use orrery::sim::{Scenario, model_topology, simulate};
use orrery_firmware::{Commands, H, M, fixed_options, fixed_step, nine_speed_audit as fw};
use orrery_runtime::model::{AuditChannel, Description, ElementId, ElementSet, StateKind};
use orrery_runtime::{InputSignals, Integrator, Method, Model, Options};

/// States of the audit variant (the base model's and eight energies).
pub const NA: usize = fw::N;

/// Pressure above which a booster clamps (the return spring's kiss point,
/// 1 bar in `models/nine_speed.gear`).
const KISS: f64 = 1e5;

/// The paper's exact audit model, which the simulator runs (its inputs come
/// from the scenario there, so the type parameter is unused); its
/// [`Description`] is where the harness reads the layout from.
fn reference_model() -> NineSpeedAudit<[f64; reference::M]> {
    NineSpeedAudit::new([0.0; reference::M])
}

/// The firmware's regularised audit model with zero commands.
fn firmware_model() -> fw::NineSpeedAudit<Commands> {
    fw::NineSpeedAudit::new(Commands::default())
}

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

/// The shift element called `name` (a scenario key of a built-in scenario).
fn element(d: &Description<'_, &'static str>, name: &str) -> ElementId {
    d.shift_element(name)
        .unwrap_or_else(|| panic!("the model has no shift element `{name}`"))
}

/// The engaged elements of gear `name`.
fn gear_elements(d: &Description<'_, &'static str>, name: &str) -> ElementSet {
    d.gear(name)
        .unwrap_or_else(|| panic!("the model has no gear `{name}`"))
        .elements
}

/// The elements engaged at the start: `initial.engaged`, else those of
/// `initial.gear` (as `orrery::sim` resolves them).
fn initially_engaged(sc: &Scenario, d: &Description<'_, &'static str>) -> ElementSet {
    match (&sc.initial.engaged, &sc.initial.gear) {
        (Some(names), _) => names
            .iter()
            .fold(ElementSet::EMPTY, |set, n| set.with(element(d, n))),
        (None, Some(g)) => gear_elements(d, g),
        (None, None) => ElementSet::EMPTY,
    }
}

/// The scenario's input profiles (as `orrery::sim` builds them).
fn profiles(sc: &Scenario, d: &Description<'_, &'static str>) -> ProfileInputs<M> {
    let mut p: [Profile; M] = std::array::from_fn(|_| Profile::constant(0.0));
    let bar = |pts: &[[f64; 2]]| pts.iter().map(|q| (q[0], q[1] * 1e5)).collect::<Vec<_>>();
    let throttle = d.engine.expect("the model has an engine").throttle;
    p[throttle.index()] =
        Profile::new(sc.throttle.iter().map(|q| (q[0], q[1])).collect()).expect("throttle");
    for e in initially_engaged(sc, d).iter() {
        p[d.shift_elements[e.index()].command.index()] =
            Profile::constant(sc.initial.engaged_pressure_bar * 1e5);
    }
    for (name, pts) in &sc.pressure {
        let e = element(d, name);
        p[d.shift_elements[e.index()].command.index()] =
            Profile::new(bar(pts)).expect("pressure profile");
    }
    assert!(
        sc.inputs.is_empty(),
        "{}: the harness has no `inputs`",
        sc.name
    );
    ProfileInputs { profiles: p }
}

/// The commands of the tick starting at t (zero-order hold).
fn held(d: &Description<'_, &'static str>, inputs: &ProfileInputs<M>, t: f64) -> Commands {
    let mut u = [0.0; M];
    let mut du = [0.0; M];
    inputs.eval(t, &mut u, &mut du);
    let throttle = d.engine.expect("the model has an engine").throttle;
    Commands {
        throttle: u[throttle.index()],
        p_cmd: std::array::from_fn(|e| u[d.shift_elements[e].command.index()]),
    }
}

/// The scenario's initial state, as the simulator sets it up (consistent
/// speeds, steady bristle states, static pre-loads): the first sample of
/// its run.
pub fn initial_state(sc: &Scenario) -> [f64; NA] {
    let mut short = sc.clone();
    short.duration = sc.sample_interval;
    let model = reference_model();
    let r = simulate(&model, &short, &mut |_| {}).expect("the simulator sets up the scenario");
    let d = model.description();
    let mut x = [0.0; NA];
    for (i, v) in d.states.iter().enumerate() {
        x[i] = r
            .column(v.name)
            .unwrap_or_else(|| panic!("no column {}", v.name))[0];
    }
    x
}

/// Absolute-tolerance scale per state, as the simulator uses.
fn atol_scale(kind: StateKind) -> f64 {
    match kind {
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-5,
        StateKind::Pressure => 1e5,
        StateKind::ShaftTwist => 1e-1,
        StateKind::MemberSpeed
        | StateKind::WheelSpeed
        | StateKind::VehicleSpeed
        | StateKind::Energy => 1.0,
        StateKind::Temperature => 1e-2,
    }
}

/// The controller of `sc` with the simulator's defaults filled in: the
/// gear order (the table's forward gears), the index of the top gear in it
/// (the last) and the upshift speeds in rpm (none: never upshift). The
/// harness has only the upshift rules; a scenario asking for more fails
/// here rather than running a different controller than `orrery::sim`.
fn upshift_plan(sc: &Scenario, model: &impl Model) -> Option<(Vec<String>, usize, Vec<f64>)> {
    let c = sc.controller.as_ref()?;
    assert!(
        !c.run_up
            && c.upshift_output_rpm.is_none()
            && c.downshift_rpm.is_none()
            && c.downshift_output_rpm.is_none()
            && c.commands.is_empty(),
        "{}: the harness's controller only upshifts at `upshift_rpm`",
        sc.name
    );
    let order = c.order.clone().unwrap_or_else(|| {
        let table = GearTable::new(&model_topology(model).expect("the model's topology"));
        table
            .forward()
            .iter()
            .map(|&g| table.names[g].clone())
            .collect()
    });
    let top = c
        .top_gear
        .as_ref()
        .map_or(order.len().saturating_sub(1), |t| {
            order
                .iter()
                .position(|o| o == t)
                .unwrap_or_else(|| panic!("{}: top gear `{t}` is not in the order", sc.name))
        });
    let pairs = order.len().saturating_sub(1);
    let rpm = (0..pairs)
        .map(|i| c.upshift_rpm.as_ref().map_or(f64::INFINITY, |u| u.at(i)))
        .collect();
    Some((order, top, rpm))
}

/// Runs `sc` (its duration, profiles and controller) on a 1 ms tick.
pub fn run(sc: &Scenario, stepper: Stepper, schedule: Option<&[(f64, String)]>) -> Trace {
    let layout = reference_model();
    let d = layout.description();
    let fw_layout = firmware_model();
    let fw_d = fw_layout.description();
    assert!(
        d.states
            .iter()
            .map(|v| v.name)
            .eq(fw_d.states.iter().map(|v| v.name))
            && d.inputs
                .iter()
                .map(|v| v.name)
                .eq(fw_d.inputs.iter().map(|v| v.name)),
        "the firmware's model has the paper model's state and input layout"
    );
    let mut inputs = profiles(sc, &d);
    let mut x = initial_state(sc);
    let ne = d.shift_elements.len();
    let mut locked = vec![false; ne];
    for e in initially_engaged(sc, &d).iter() {
        locked[e.index()] = true;
    }
    let speed = |m: orrery_runtime::model::MemberId| d.members[m.index()].speed.index();
    let slip = |x: &[f64; NA], e: usize| {
        let se = &d.shift_elements[e];
        se.from.map_or(0.0, |f| x[speed(f)]) - x[speed(se.to)]
    };
    let pressures: Vec<usize> = d
        .shift_elements
        .iter()
        .map(|se| se.pressure.index())
        .collect();
    let input_speed = speed(d.input_member);

    let mut fixed_model = firmware_model();
    let mut fixed = Integrator::<NA>::new(fixed_options(&fw::STATE_NAMES)).expect("options");
    let atol: [f64; NA] = std::array::from_fn(|i| 1e-8 * atol_scale(d.states[i].kind));
    let ref_opts = Options::new(Method::Rodas4)
        .with_tol_per_component([1e-8; NA], atol)
        .with_max_steps(10_000_000);
    let mut reference = Integrator::<NA>::new(ref_opts.with_h0(1e-6)).expect("options");
    let mut ref_model = NineSpeedAudit::new(inputs.clone());

    let mut trace = Trace::default();
    let ticks = (sc.duration / H).round() as usize;
    let plan = upshift_plan(sc, &layout);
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
                fixed_model.inputs = held(&d, &inputs, t + 0.5 * H);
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
        let (Some(c), Some(every), Some((order, top, upshift_rpm))) =
            (&sc.controller, control_every, &plan)
        else {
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
        let rpm = x[input_speed] * 30.0 / std::f64::consts::PI;
        let Some(pos) = order.iter().position(|o| *o == g) else {
            continue;
        };
        let now_els = gear_elements(&d, &g);
        let due = match schedule {
            // Replaying another run's upshift instants.
            Some(s) => s.iter().any(|(ts, _)| (ts - t1).abs() < 0.5 * H),
            None => {
                pos < *top
                    && rpm >= upshift_rpm[pos]
                    && t1 >= last_shift_end + c.settle
                    && now_els.iter().all(|e| locked[e.index()])
            }
        };
        if !due {
            continue;
        }
        let next = order[pos + 1].clone();
        let next_els = gear_elements(&d, &next);
        let shifted = |pts: &[[f64; 2]]| -> Vec<(f64, f64)> {
            pts.iter().map(|p| (t1 + p[0], p[1] * 1e5)).collect()
        };
        let mut on_coming = 0;
        for e in now_els.minus(next_els).iter() {
            inputs.profiles[d.shift_elements[e.index()].command.index()]
                .rebase(t1, &shifted(&c.off_going));
        }
        for e in next_els.minus(now_els).iter() {
            inputs.profiles[d.shift_elements[e.index()].command.index()]
                .rebase(t1, &shifted(&c.on_coming));
            on_coming = e.index();
        }
        trace.shifts.push((t1, next.clone()));
        shift = Some((next, on_coming, t1));
    }
    trace
}

/// Kinetic energy of every inertia (members, wheels, the vehicle body) and
/// elastic energy of every spring (gear-set compliances, shafts), from the
/// firmware model's description and parameters (the regularisation leaves
/// inertias and stiffnesses as they are).
pub fn stored_energy(x: &[f64; NA]) -> f64 {
    let model = firmware_model();
    let d = model.description();
    let half = |param, state: orrery_runtime::model::StateId| {
        0.5 * model.param(param) * x[state.index()].powi(2)
    };
    let mut e: f64 = d
        .members
        .iter()
        .map(|m| half(m.inertia, m.speed))
        .sum::<f64>()
        + d.gear_sets
            .iter()
            .map(|g| half(g.stiffness, g.twist))
            .sum::<f64>();
    if let Some(v) = d.vehicle {
        e += v
            .wheels
            .iter()
            .map(|w| half(w.inertia, w.speed))
            .sum::<f64>()
            + v.shafts
                .iter()
                .map(|s| half(s.stiffness, s.twist))
                .sum::<f64>()
            + half(v.mass, v.velocity);
    }
    e
}

/// (engine work, residual of the energy balance) at the end of a run:
/// W_engine − ΔE_stored − Σ dissipated.
pub fn energy_balance(tr: &Trace, x0: &[f64; NA]) -> (f64, f64) {
    let model = firmware_model();
    let d = model.description();
    let x = tr.x.last().expect("a tick");
    let w = |c: AuditChannel| {
        x[d.audit_state(c)
            .unwrap_or_else(|| panic!("no audit state for {c:?}"))
            .index()]
    };
    let engine = w(AuditChannel::Engine);
    let dissipated = [
        AuditChannel::Clutches,
        AuditChannel::GearDampers,
        AuditChannel::ShaftDampers,
        AuditChannel::TireSlip,
        AuditChannel::Rolling,
        AuditChannel::Drag,
        AuditChannel::Loads,
    ]
    .into_iter()
    .map(w)
    .sum::<f64>();
    (
        engine,
        engine - (stored_energy(x) - stored_energy(x0)) - dissipated,
    )
}

/// The worst deviation of each member speed over the run, as a fraction of
/// the reference's range.
pub fn worst_speed_deviation(
    fixed: &Trace,
    reference: &Trace,
    aligned: bool,
) -> (f64, &'static str) {
    assert_eq!(fixed.x.len(), reference.x.len());
    let d = fw::DESCRIPTION;
    let mut worst = (0.0, "");
    for member in d.members {
        let i = member.speed.index();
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
            worst = (dev, d.states[i].name);
        }
    }
    worst
}

/// Pairs the lock-ups of the two runs (per element, in order) and returns
/// the largest |Δt|; panics if the runs lock different elements or a
/// different number of times.
pub fn worst_lock_offset(fixed: &Trace, reference: &Trace) -> f64 {
    let model = reference_model();
    let d = model.description();
    let per = |tr: &Trace, e: usize| -> Vec<f64> {
        tr.locks.iter().filter(|l| l.1 == e).map(|l| l.0).collect()
    };
    let mut worst: f64 = 0.0;
    for (e, se) in d.shift_elements.iter().enumerate() {
        let name = se.name;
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
