//! Running a scenario on the paper's model.
//!
//! The run uses the energy-audit variant of the generated nine-speed model
//! (`NineSpeedAudit`: the same equations plus quadratures of the engine work
//! and every dissipation channel), integrated with the `no_std` Rosenbrock
//! runtime. Samples come from dense output at the scenario's interval; a
//! shift controller runs at its control period with access to the inputs.

use super::inputs::ProfileInputs;
use super::profile::Profile;
use super::results::{Column, Event, Results, RunStats};
use super::scenario::{Controller, Scenario};
use crate::models::nine_speed_audit::{
    self as model, M, N, NineSpeedAudit, OUTPUT_NAMES, OUTPUT_UNITS, STATE_NAMES, STATE_UNITS,
};
use orrery_compiler::equations::StateKind;
use orrery_compiler::topology::Topology;
use orrery_runtime::{Integrator, Method, Observer, Options};
use std::time::Instant;

/// The model the simulator runs.
pub type Model = NineSpeedAudit<ProfileInputs<M>>;

/// A shift element counts as locked while its clamp force is positive and
/// |ω_slip| stays below this (0.5 rad/s ≈ 4.8 rpm); it unlocks above twice
/// this (hysteresis, so numerical micro-slip does not chatter).
pub const LOCK_SLIP: f64 = 0.5;

/// km/h per m/s.
const KMH: f64 = 3.6;

/// A simulation that could not finish.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario does not fit the model (unknown element, gear, …).
    #[error("scenario `{scenario}`: {message}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What does not fit.
        message: String,
    },
    /// The integrator failed (step size underflow, non-finite state, …),
    /// with t and the state named.
    #[error("scenario `{scenario}`: integration failed: {message}")]
    Integration {
        /// Scenario name.
        scenario: String,
        /// The runtime's error, with the state's name.
        message: String,
    },
}

/// The compiled topology of the built-in model (for kinematics and statics)
/// and the kinds of the run model's states (the base model's, then the
/// energy-audit quadratures). Compiling takes milliseconds.
pub fn topology_and_kinds() -> (Topology, Vec<StateKind>) {
    let compiled = orrery_compiler::compile_str(crate::models::NINE_SPEED_SOURCE)
        .unwrap_or_else(|e| unreachable!("the built-in model compiled at build time: {e}"));
    let mut kinds: Vec<StateKind> = compiled.equations.states.iter().map(|s| s.kind).collect();
    kinds.resize(N, StateKind::Energy);
    (compiled.topology, kinds)
}

/// Absolute tolerance scale of each kind of state (the scenario's atol is
/// multiplied by it): a bristle state of 1e-5 rad and a pressure of 1e6 Pa
/// cannot share one absolute tolerance.
fn atol_scale(kind: StateKind) -> f64 {
    match kind {
        StateKind::MemberSpeed | StateKind::WheelSpeed | StateKind::VehicleSpeed => 1.0,
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-5,
        StateKind::Pressure => 1e5,
        StateKind::ShaftTwist => 1e-1,
        StateKind::Energy => 1.0,
    }
}

fn shift_index(topo: &Topology, scenario: &Scenario, name: &str) -> Result<usize, SimError> {
    topo.shift_element(name).ok_or_else(|| SimError::Scenario {
        scenario: scenario.name.clone(),
        message: format!(
            "unknown shift element `{name}`; the model has {}",
            topo.shift_elements
                .iter()
                .map(|s| s.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })
}

/// The gear called `name` and its engaged elements.
pub fn gear_elements(topo: &Topology, name: &str) -> Option<Vec<usize>> {
    topo.gears
        .iter()
        .find(|g| g.name == name)
        .map(|g| g.elements.clone())
}

fn bar_points(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
    points.iter().map(|p| (p[0], p[1] * 1e5)).collect()
}

/// The input profiles of a scenario (SI units).
fn build_inputs(topo: &Topology, sc: &Scenario) -> Result<ProfileInputs<M>, SimError> {
    let err = |message: String| SimError::Scenario {
        scenario: sc.name.clone(),
        message,
    };
    let mut profiles: [Profile; M] = std::array::from_fn(|_| Profile::constant(0.0));
    if !sc.throttle.is_empty() {
        profiles[model::input::throttle] =
            Profile::new(sc.throttle.iter().map(|p| (p[0], p[1])).collect())
                .map_err(|e| err(format!("key `throttle`: {e}")))?;
    }
    for name in &sc.initial.engaged {
        let e = shift_index(topo, sc, name)?;
        profiles[1 + e] = Profile::constant(sc.initial.engaged_pressure_bar * 1e5);
    }
    for (name, points) in &sc.pressure {
        let e = shift_index(topo, sc, name)?;
        profiles[1 + e] = Profile::new(bar_points(points))
            .map_err(|m| err(format!("key `pressure.{name}`: {m}")))?;
    }
    Ok(ProfileInputs { profiles })
}

/// Member speeds satisfying the gear-set relations and the engaged
/// elements, with the given members' speeds fixed (least squares; an
/// inconsistent or under-determined set is an error).
fn kinematic_speeds(
    topo: &Topology,
    engaged: &[usize],
    fixed: &[(usize, f64)],
) -> Result<Vec<f64>, String> {
    let n = topo.members.len();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for set in &topo.gearsets {
        let mut r = vec![0.0; n];
        for (port, c) in set.ports.iter().zip(set.discrepancy_coefficients()) {
            r[*port] += c;
        }
        rows.push((r, 0.0));
    }
    for &e in engaged {
        let se = &topo.shift_elements[e];
        let mut r = vec![0.0; n];
        r[se.to] += 1.0;
        if let Some(from) = se.from {
            r[from] -= 1.0;
        }
        rows.push((r, 0.0));
    }
    for &(m, w) in fixed {
        let mut r = vec![0.0; n];
        r[m] = 1.0;
        rows.push((r, w));
    }
    let a = nalgebra::DMatrix::from_fn(rows.len(), n, |i, j| rows[i].0[j]);
    let b = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let rank = svd
        .singular_values
        .iter()
        .filter(|&&s| s > 1e-9 * smax)
        .count();
    if rank < n {
        return Err(format!(
            "the initial speeds are not determined: {} degree(s) of freedom left; engage more elements or give both `engine_rpm` and `vehicle_kmh`",
            n - rank
        ));
    }
    let x = svd.solve(&b, 1e-12).map_err(|e| e.to_string())?;
    let residual = (&a * &x - &b).amax();
    if residual > 1e-6 * b.amax().max(1.0) {
        return Err("the initial speeds are over-determined: engine speed and vehicle speed do not fit the engaged elements".into());
    }
    Ok(x.iter().copied().collect())
}

/// The initial state of a scenario: kinematically consistent speeds; twists,
/// bristle states and shaft twists pre-loaded to the static torques when
/// the engaged elements form a gear, so the run starts near equilibrium.
fn initial_state(topo: &Topology, sc: &Scenario, sys: &Model) -> Result<[f64; N], SimError> {
    let err = |message: String| SimError::Scenario {
        scenario: sc.name.clone(),
        message,
    };
    let p = &sys.params;
    let engaged: Vec<usize> = sc
        .initial
        .engaged
        .iter()
        .map(|n| shift_index(topo, sc, n))
        .collect::<Result<_, _>>()?;
    let out = topo.outputs[0];
    let v = sc.initial.vehicle_kmh / KMH;
    let wheel_omega = v / p.r_front;
    let w_out = wheel_omega * p.u0_shaft_1;
    let mut fixed = Vec::new();
    let is_gear = orrery_compiler::analysis::kinematics(topo, &engaged).dof == 1;
    if let Some(rpm) = sc.initial.engine_rpm {
        if !is_gear || v == 0.0 {
            fixed.push((topo.input, rpm * std::f64::consts::PI / 30.0));
        }
    }
    if !is_gear || v != 0.0 || sc.initial.engine_rpm.is_none() {
        fixed.push((out, w_out));
    }
    let speeds = kinematic_speeds(topo, &engaged, &fixed).map_err(err)?;
    let mut x = [0.0; N];
    for (m, w) in speeds.iter().enumerate() {
        x[m] = *w;
    }
    x[model::state::omega_front] = wheel_omega;
    x[model::state::omega_rear] = wheel_omega;
    x[model::state::v_vehicle] = v;
    let mut u = [0.0; M];
    let mut du = [0.0; M];
    orrery_runtime::InputSignals::eval(&sys.inputs, 0.0, &mut u, &mut du);
    for (e, se) in topo.shift_elements.iter().enumerate() {
        let pi = STATE_NAMES
            .iter()
            .position(|s| *s == format!("p_{}", se.name));
        if let Some(pi) = pi {
            x[pi] = u[1 + e];
        }
    }
    // Elements slipping at the start carry the steady bristle state of their
    // slip, z = sign(ω_slip)·μ_fs(|ω_slip|)/σ0 (ż = 0): the friction
    // coefficient starts on the curve instead of at σ1·ω_slip.
    for (e, se) in topo.shift_elements.iter().enumerate() {
        if engaged.contains(&e) {
            continue;
        }
        let slip = se.from.map_or(0.0, |f| x[f]) - x[se.to];
        let fr = &topo.frictions[se.friction];
        let xs: Vec<f64> = fr.curve.iter().map(|q| q.0).collect();
        let ys: Vec<f64> = fr.curve.iter().map(|q| q.1).collect();
        let mut ms = vec![0.0; xs.len()];
        orrery_runtime::math::pchip_slopes(&xs, &ys, &mut ms);
        let mu = orrery_runtime::math::pchip(&xs, &ys, &ms, slip.abs());
        if let Some(zi) = STATE_NAMES
            .iter()
            .position(|n| *n == format!("z_{}", se.name))
        {
            x[zi] = if slip == 0.0 {
                0.0
            } else {
                slip.signum() * mu / fr.sigma0
            };
        }
    }
    // Static pre-load in a gear: per unit input torque × the engine torque now.
    if is_gear && v != 0.0 {
        if let Some(st) = orrery_compiler::analysis::statics(topo, &engaged) {
            let outputs = sys.outputs(0.0, &x);
            let t_in = outputs.T_in;
            for (s, set) in topo.gearsets.iter().enumerate() {
                let comp = set.compliant_port();
                let theta = STATE_NAMES
                    .iter()
                    .position(|n| *n == format!("theta_{}", set.name));
                if let Some(ti) = theta {
                    x[ti] = st.gearset_torques[s][comp] * t_in / set.stiffness;
                }
            }
            for &(e, torque) in &st.shift_torques {
                let se = &topo.shift_elements[e];
                let fr = &topo.frictions[se.friction];
                let f_n = (u[1 + e] * se.piston - se.spring).max(0.0);
                let zi = STATE_NAMES
                    .iter()
                    .position(|n| *n == format!("z_{}", se.name));
                if let (Some(zi), true) = (zi, f_n > 0.0) {
                    let mu = torque * t_in / (f_n * se.radius * se.plates);
                    x[zi] = mu / fr.sigma0;
                }
            }
            let t_shaft = st.output_torque * t_in / 2.0;
            x[model::state::phi_shaft_1] = t_shaft / p.c_shaft_1;
            x[model::state::phi_shaft_2] = t_shaft / p.c_shaft_2;
        }
    }
    Ok(x)
}

/// Columns of the results: t, states, inputs, outputs, derived display
/// quantities.
fn columns() -> Vec<Column> {
    let mut cols = vec![Column {
        name: "t".into(),
        unit: "s".into(),
    }];
    cols.extend(STATE_NAMES.iter().zip(STATE_UNITS).map(|(n, u)| Column {
        name: (*n).into(),
        unit: u.into(),
    }));
    cols.extend(model::INPUT_NAMES.iter().map(|n| Column {
        name: (*n).into(),
        unit: if *n == "throttle" {
            "1".into()
        } else {
            "Pa".into()
        },
    }));
    cols.extend(OUTPUT_NAMES.iter().zip(OUTPUT_UNITS).map(|(n, u)| Column {
        name: (*n).into(),
        unit: u.into(),
    }));
    for (n, u) in [
        ("rpm_in", "rpm"),
        ("rpm_out", "rpm"),
        ("v_kmh", "km/h"),
        ("gear", "1"),
    ] {
        cols.push(Column {
            name: n.into(),
            unit: u.into(),
        });
    }
    cols
}

/// A shift in progress.
#[derive(Clone, Debug)]
struct Shift {
    from: String,
    to: String,
    on_coming: usize,
    start: f64,
}

/// The observer: samples, lock detection, the shift controller.
struct Recorder<'a> {
    topo: &'a Topology,
    scenario: &'a Scenario,
    controller: Option<&'a Controller>,
    /// A copy of the system for computing outputs at samples (inputs kept in
    /// step with the controller's changes).
    mirror: Model,
    sample_interval: f64,
    data: Vec<Vec<f64>>,
    events: Vec<Event>,
    locked: Vec<bool>,
    gear: Option<String>,
    shift: Option<Shift>,
    last_shift_end: f64,
    reached_100: bool,
    progress: &'a mut dyn FnMut(f64),
    last_progress: f64,
    /// Output indices of (slip, clamp force) per shift element, looked up
    /// once rather than at every sample.
    slip_force: Vec<Option<(usize, usize)>>,
}

/// Gear name as a number for the `gear` column (R = −1, unknown = NaN).
fn gear_number(gear: &Option<String>) -> f64 {
    match gear.as_deref() {
        Some("R") => -1.0,
        Some(g) => g.parse().unwrap_or(f64::NAN),
        None => f64::NAN,
    }
}

impl Recorder<'_> {
    fn slip_and_force(&self, out: &[f64], e: usize) -> (f64, f64) {
        match self.slip_force[e] {
            Some((s, f)) => (out[s], out[f]),
            None => (f64::NAN, 0.0),
        }
    }
}

impl Observer<Model, N> for Recorder<'_> {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        Some(t0 + k as f64 * self.sample_interval)
    }

    fn on_sample(&mut self, t: f64, x: &[f64; N]) {
        let outputs = self.mirror.outputs(t, x).to_array();
        let mut u = [0.0; M];
        let mut du = [0.0; M];
        orrery_runtime::InputSignals::eval(&self.mirror.inputs, t, &mut u, &mut du);
        let mut row = Vec::with_capacity(self.data.len());
        row.push(t);
        row.extend_from_slice(x);
        row.extend_from_slice(&u);
        row.extend_from_slice(&outputs);
        let rpm = 30.0 / std::f64::consts::PI;
        row.push(x[model::state::omega_in] * rpm);
        row.push(x[model::state::omega_c3b4] * rpm);
        row.push(x[model::state::v_vehicle] * KMH);
        row.push(gear_number(&self.gear));
        for (col, v) in self.data.iter_mut().zip(row) {
            col.push(v);
        }
        // Lock / unlock events.
        for e in 0..self.topo.shift_elements.len() {
            let (slip, force) = self.slip_and_force(&outputs, e);
            let name = self.topo.shift_elements[e].name.clone();
            let locked_now = if self.locked[e] {
                force > 0.0 && slip.abs() < 2.0 * LOCK_SLIP
            } else {
                force > 0.0 && slip.abs() < LOCK_SLIP
            };
            if locked_now != self.locked[e] && t > 0.0 {
                let kind = if locked_now { "lock" } else { "unlock" };
                self.events.push(Event {
                    t,
                    kind: kind.into(),
                    subject: name.clone(),
                    detail: format!("{name} {kind}s (|slip| = {:.3} rad/s)", slip.abs()),
                });
            }
            self.locked[e] = locked_now;
        }
        let v = x[model::state::v_vehicle];
        if !self.reached_100 && v * KMH >= 100.0 {
            self.reached_100 = true;
            self.events.push(Event {
                t,
                kind: "0-100 km/h".into(),
                subject: String::new(),
                detail: format!("100 km/h reached at t = {t:.2} s"),
            });
        }
        if t - self.last_progress >= 0.05 * self.scenario.duration.min(2.0) {
            self.last_progress = t;
            (self.progress)(t);
        }
    }

    fn control_period(&self) -> Option<f64> {
        self.controller.map(|c| c.period)
    }

    fn on_control(&mut self, t: f64, x: &[f64; N], sys: &mut Model) {
        let Some(c) = self.controller else { return };
        let outputs = self.mirror.outputs(t, x).to_array();
        if let Some(shift) = self.shift.clone() {
            // The shift ends when the on-coming element has locked, or when
            // its ramp is over.
            let (slip, force) = self.slip_and_force(&outputs, shift.on_coming);
            let ramp_end = c.on_coming.last().map_or(0.0, |p| p[0]);
            if (force > 0.0 && slip.abs() < LOCK_SLIP) || t >= shift.start + ramp_end {
                self.events.push(Event {
                    t,
                    kind: "shift_end".into(),
                    subject: shift.to.clone(),
                    detail: format!("shift {} → {} ends", shift.from, shift.to),
                });
                self.events.push(Event {
                    t,
                    kind: "gear".into(),
                    subject: shift.to.clone(),
                    detail: format!("in gear {}", shift.to),
                });
                self.gear = Some(shift.to);
                self.shift = None;
                self.last_shift_end = t;
            }
            return;
        }
        let Some(gear) = self.gear.clone() else {
            return;
        };
        let rpm = x[model::state::omega_in] * 30.0 / std::f64::consts::PI;
        let pos = c.order.iter().position(|g| *g == gear);
        let top = c.order.iter().position(|g| *g == c.top_gear);
        let (Some(pos), Some(top)) = (pos, top) else {
            return;
        };
        // Wait until any launch element has locked: every element of the
        // current gear holds.
        let all_locked =
            gear_elements(self.topo, &gear).is_some_and(|els| els.iter().all(|&e| self.locked[e]));
        if pos >= top
            || rpm < c.upshift_rpm.at(pos)
            || t < self.last_shift_end + c.settle
            || !all_locked
        {
            return;
        }
        let next = c.order[pos + 1].clone();
        let (Some(now_els), Some(next_els)) = (
            gear_elements(self.topo, &gear),
            gear_elements(self.topo, &next),
        ) else {
            return;
        };
        let off: Vec<usize> = now_els
            .iter()
            .copied()
            .filter(|e| !next_els.contains(e))
            .collect();
        let on: Vec<usize> = next_els
            .iter()
            .copied()
            .filter(|e| !now_els.contains(e))
            .collect();
        let shifted = |pts: &[[f64; 2]]| -> Vec<(f64, f64)> {
            pts.iter().map(|p| (t + p[0], p[1] * 1e5)).collect()
        };
        for &e in &off {
            sys.inputs.profiles[1 + e].rebase(t, &shifted(&c.off_going));
        }
        for &e in &on {
            sys.inputs.profiles[1 + e].rebase(t, &shifted(&c.on_coming));
        }
        self.mirror.inputs = sys.inputs.clone();
        let name = |v: &[usize]| {
            v.iter()
                .map(|&e| self.topo.shift_elements[e].name.clone())
                .collect::<Vec<_>>()
                .join(" ")
        };
        self.events.push(Event {
            t,
            kind: "shift_start".into(),
            subject: next.clone(),
            detail: format!(
                "shift {gear} → {next}: {} off, {} on at {rpm:.0} rpm",
                name(&off),
                name(&on)
            ),
        });
        self.shift = Some(Shift {
            from: gear,
            to: next,
            on_coming: on.first().copied().unwrap_or(0),
            start: t,
        });
    }
}

/// Runs a scenario on the built-in nine-speed model. `progress` is called
/// with the simulated time now and then (for a progress bar).
pub fn simulate(scenario: &Scenario, progress: &mut dyn FnMut(f64)) -> Result<Results, SimError> {
    let (topo, kinds) = topology_and_kinds();
    let topo = &topo;
    let inputs = build_inputs(topo, scenario)?;
    let mut sys = NineSpeedAudit::new(inputs);
    let mut x = initial_state(topo, scenario, &sys)?;
    let method = match scenario.solver.method.as_str() {
        "rodas5p" => Method::Rodas5P,
        "ros34pw2" => Method::Ros34Pw2,
        _ => Method::Rodas4,
    };
    let rtol = [scenario.solver.rtol; N];
    let atol: [f64; N] = std::array::from_fn(|i| scenario.solver.atol * atol_scale(kinds[i]));
    let opts = Options::new(method)
        .with_tol_per_component(rtol, atol)
        .with_h0(1e-6)
        .with_max_steps(50_000_000);
    let integration_error = |e: orrery_runtime::Error| SimError::Integration {
        scenario: scenario.name.clone(),
        message: match e.index() {
            Some(i) if i < N => format!("{e} (state `{}`)", STATE_NAMES[i]),
            _ => e.to_string(),
        },
    };
    let mut integrator = Integrator::new(opts).map_err(integration_error)?;
    let cols = columns();
    let gear = scenario.initial.gear.clone();
    if let Some(g) = &gear {
        if gear_elements(topo, g).is_none() {
            return Err(SimError::Scenario {
                scenario: scenario.name.clone(),
                message: format!(
                    "unknown gear `{g}`; the shift matrix has {}",
                    topo.gears
                        .iter()
                        .map(|g| g.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
    }
    if let Some(c) = &scenario.controller {
        for g in &c.order {
            if gear_elements(topo, g).is_none() {
                return Err(SimError::Scenario {
                    scenario: scenario.name.clone(),
                    message: format!("key `controller.order`: unknown gear `{g}`"),
                });
            }
        }
    }
    let output = |name: String| OUTPUT_NAMES.iter().position(|n| *n == name);
    let slip_force = topo
        .shift_elements
        .iter()
        .map(|se| output(format!("slip_{}", se.name)).zip(output(format!("F_N_{}", se.name))))
        .collect();
    let mut rec = Recorder {
        slip_force,
        topo,
        scenario,
        controller: scenario.controller.as_ref(),
        mirror: sys.clone(),
        sample_interval: scenario.sample_interval,
        data: vec![Vec::new(); cols.len()],
        events: Vec::new(),
        locked: vec![false; topo.shift_elements.len()],
        gear,
        shift: None,
        last_shift_end: f64::NEG_INFINITY,
        reached_100: false,
        progress,
        last_progress: 0.0,
    };
    // Elements engaged at the start count as locked from t = 0.
    for name in &scenario.initial.engaged {
        if let Some(e) = topo.shift_element(name) {
            rec.locked[e] = true;
        }
    }
    let started = Instant::now();
    let stats = integrator
        .integrate(&mut sys, 0.0, &mut x, scenario.duration, &mut rec)
        .map_err(integration_error)?;
    let wall = started.elapsed().as_secs_f64();
    (rec.progress)(scenario.duration);
    let mut events = rec.events;
    events.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(Results {
        scenario: scenario.name.clone(),
        model: "NineSpeed".into(),
        columns: cols,
        data: rec.data,
        events,
        stats: RunStats {
            steps: stats.steps,
            accepted: stats.accepted,
            rejected: stats.rejected,
            f_evals: stats.f_evals,
            jac_evals: stats.jac_evals,
            lu_decomps: stats.lu_decomps,
            wall_time_s: wall,
        },
        layout: Default::default(),
    })
}
