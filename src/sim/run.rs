//! Running a scenario on any model.
//!
//! [`simulate`] takes anything that implements [`orrery_runtime::Model`] —
//! a model generated from `models/*.gear` by the build script, a
//! `transmission!` block in a user's crate, or the interpreted model the
//! command line builds from a `.gear` file at run time — and integrates it
//! with the runtime's slice-level Rosenbrock integrator
//! ([`DynIntegrator`]), the same arithmetic as the fixed-size one. The
//! model's inputs are the scenario's piecewise-linear profiles (their
//! corners are integrator breakpoints); a shift controller derived from
//! the gears table ([`super::plan`]) changes them at its control period;
//! samples come from dense output at the scenario's interval.
//!
//! What the run needs to know about the model — which state is which
//! member's speed, which input commands which element, which output is its
//! slip — comes from the model's [`Description`](orrery_runtime::model::Description),
//! never from names; the kinematics and statics of the initial state come
//! from `orrery_compiler::analysis` on the topology compiled from the
//! description's declaration text.

use super::layout::Info;
use super::plan::{self, GearTable, RPM, ShiftStep};
use super::profile::Profile;
use super::results::{
    Column, ConverterColumns, ElementColumns, Event, FreewheelColumns, GearSetColumns, Layout,
    Results, RunStats,
};
use super::scenario::{Scenario, UpshiftRpm};
use orrery_compiler::analysis::{constraint_rows, fixed_members, kinematics, statics};
use orrery_compiler::topology::Topology;
use orrery_runtime::LuPlan;
use orrery_runtime::model::{AuditChannel, InputId, ParamId, StateKind};
use orrery_runtime::sparse::OwnedLuPlan;
use orrery_runtime::{DynIntegrator, DynObserver, DynOptions, DynSystem, Method, Model};
use serde::Serialize;
use std::cell::Cell;
use std::collections::VecDeque;
use std::time::Instant;

/// A shift element counts as locked while its clamp force is positive and
/// |ω_slip| stays below this (0.5 rad/s ≈ 4.8 rpm); it unlocks above twice
/// this (hysteresis, so numerical micro-slip does not chatter).
pub const LOCK_SLIP: f64 = 0.5;

/// km/h per m/s.
const KMH: f64 = 3.6;

/// Pa per bar.
const BAR: f64 = 1e5;

/// Inputs a model may have (64 shift elements and the throttle): the
/// evaluation buffers live on the stack.
const MAX_INPUTS: usize = 65;

/// A simulation that could not run or finish.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario does not fit the model (unknown element, gear, …).
    #[error("scenario `{scenario}`: {message}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What does not fit, naming the key and the model's valid names.
        message: String,
    },
    /// The model cannot be simulated (its description and declaration
    /// disagree, it has no shift matrix where one is needed, …).
    #[error("model `{model}`: {message}")]
    Model {
        /// Model name.
        model: String,
        /// What is wrong.
        message: String,
    },
    /// A parameter of the model holds a value its equations cannot take
    /// (NaN, ±∞, a zero or negative inertia, stiffness or area, a negative
    /// damping, …; see [`orrery_runtime::model::Bound`]), e.g. one set with
    /// [`Model::set_param`] before the run. Checked before the run starts.
    #[error(
        "model `{model}`: parameter `{parameter}` = {value} cannot be simulated: it must be {requirement}"
    )]
    Parameter {
        /// Model name.
        model: String,
        /// The parameter's name.
        parameter: String,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// An input of the model became NaN or infinite during the run (a
    /// profile whose interpolation overflows): the run stops at the first
    /// time the integrator asked for it instead of producing a NaN
    /// trajectory.
    #[error(
        "scenario `{scenario}`: input `{input}` is not finite at t = {} s ({what} = {})",
        fmt_time(*t),
        fmt_value(*value)
    )]
    Input {
        /// Scenario name.
        scenario: String,
        /// When.
        t: f64,
        /// The input's name.
        input: String,
        /// `value` or `rate du/dt`: which of the two was not finite.
        what: &'static str,
        /// The value found.
        value: f64,
    },
    /// The integrator failed (step size underflow, non-finite state, …).
    #[error(
        "scenario `{scenario}`: integration failed{}{}",
        t.map_or(String::new(), |t| format!(" at t = {} s", fmt_time(t))),
        state.as_ref().map_or(String::new(), |s| format!(" (state `{s}`)"))
    )]
    Integration {
        /// Scenario name.
        scenario: String,
        /// When, if the error has a time.
        t: Option<f64>,
        /// The state concerned, if the error names one.
        state: Option<String>,
        /// The runtime's error.
        #[source]
        source: orrery_runtime::Error,
    },
}

/// A time for messages: four decimals, or three significant digits when
/// it is tiny.
fn fmt_time(t: f64) -> String {
    if t == 0.0 || t.abs() >= 1e-3 {
        format!("{t:.4}")
    } else {
        format!("{t:.3e}")
    }
}

/// A value for messages: plain, or in exponent form when huge or tiny
/// (`1e300`, not three hundred digits).
fn fmt_value(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The compiled topology of a model's declaration (for kinematics and
/// statics): parsed and checked, without deriving equations.
pub fn topology_of(source: &str, model: &str) -> Result<Topology, SimError> {
    orrery_compiler::parse::parse_str(source)
        .and_then(|ast| orrery_compiler::check::check(&ast))
        .map_err(|d| SimError::Model {
            model: model.to_string(),
            message: format!(
                "its declaration does not compile:\n{}",
                d.render(&format!("<{model}>"), source)
            ),
        })
}

/// The topology of a model, checked against its description.
pub fn model_topology<M: Model>(model: &M) -> Result<Topology, SimError> {
    let info = info_of(model)?;
    let topo = topology_of(&info.source, &info.name)?;
    info.check_against(&topo)
        .map_err(|message| SimError::Model {
            model: info.name.clone(),
            message,
        })?;
    Ok(topo)
}

fn info_of<M: Model>(model: &M) -> Result<Info, SimError> {
    let d = model.description();
    Info::new(&d).map_err(|message| SimError::Model {
        model: d.name.to_string(),
        message,
    })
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
        StateKind::Temperature => 1e-2,
    }
}

fn bar_points(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
    points.iter().map(|p| (p[0], p[1] * BAR)).collect()
}

/// A scenario resolved against one model: indices instead of names.
struct Resolved {
    /// The clutches and brakes applied at the start (they get their
    /// pressure; indices into the model's shift elements).
    engaged: Vec<usize>,
    /// Everything holding the starting gear: `engaged` and the gear's
    /// freewheels (what the initial speeds and pre-loads are solved with).
    rigid: Vec<usize>,
    gear: Option<usize>,
    profiles: Vec<Profile>,
    controller: Option<ControllerPlan>,
}

/// The controller of a scenario on one model.
#[derive(Clone, Debug)]
struct ControllerPlan {
    period: f64,
    settle: f64,
    order: Vec<usize>,
    top: usize,
    up_in: Vec<f64>,
    up_out: Vec<f64>,
    down_in: Vec<f64>,
    down_out: Vec<f64>,
    up_ramps: (Vec<[f64; 2]>, Vec<[f64; 2]>),
    down_ramps: (Vec<[f64; 2]>, Vec<[f64; 2]>),
    commands: Vec<(f64, usize)>,
}

struct Resolver<'a> {
    sc: &'a Scenario,
    info: &'a Info,
    table: &'a GearTable,
    /// The bound of every input, by the model's description.
    bounds: Vec<orrery_runtime::model::Bound>,
}

impl Resolver<'_> {
    fn err(&self, message: String) -> SimError {
        SimError::Scenario {
            scenario: self.sc.name.clone(),
            message,
        }
    }

    fn element(&self, key: &str, name: &str) -> Result<usize, SimError> {
        self.info
            .elements
            .iter()
            .position(|e| e.name == name)
            .ok_or_else(|| {
                if self.info.freewheels.iter().any(|f| f.name == name) {
                    return self.err(format!(
                        "key `{key}`: `{name}` is a freewheel of model `{}`: it has no pressure to command",
                        self.table.model
                    ));
                }
                self.err(format!(
                    "key `{key}`: unknown shift element `{name}`; model `{}` has {}",
                    self.table.model,
                    self.table.element_list()
                ))
            })
    }

    /// A clutch, brake or freewheel by name, as an index into the
    /// topology's shift elements (clutches and brakes first, so one of
    /// those has its [`Self::element`] index).
    fn rigid_element(&self, key: &str, name: &str, topo: &Topology) -> Result<usize, SimError> {
        topo.shift_element(name).ok_or_else(|| {
            self.err(format!(
                "key `{key}`: unknown shift element `{name}`; model `{}` has {}",
                self.table.model,
                self.table.element_list()
            ))
        })
    }

    fn gear(&self, key: &str, name: &str) -> Result<usize, SimError> {
        self.table.find(name).ok_or_else(|| {
            self.err(format!(
                "key `{key}`: unknown gear `{name}`; the gears table of `{}` has {}",
                self.table.model,
                self.table.list()
            ))
        })
    }

    fn resolve(&self, topo: &Topology) -> Result<Resolved, SimError> {
        let sc = self.sc;
        let info = self.info;
        let gear = match &sc.initial.gear {
            Some(g) => Some(self.gear("initial.gear", g)?),
            None => None,
        };
        let (engaged, rigid): (Vec<usize>, Vec<usize>) = match (&sc.initial.engaged, gear) {
            (Some(names), _) => {
                let rigid: Vec<usize> = names
                    .iter()
                    .map(|n| self.rigid_element("initial.engaged", n, topo))
                    .collect::<Result<_, _>>()?;
                let applied = (rigid.iter().copied())
                    .filter(|&e| e < info.elements.len())
                    .collect();
                (applied, rigid)
            }
            (None, Some(g)) => (self.table.elements[g].clone(), self.table.rigid[g].clone()),
            (None, None) => (Vec::new(), Vec::new()),
        };
        let mut profiles = vec![Profile::constant(0.0); info.inputs.len()];
        if !sc.throttle.is_empty() {
            let k = info.throttle().ok_or_else(|| {
                self.err(format!(
                    "key `throttle`: model `{}` has no engine (inputs: {})",
                    self.table.model,
                    plan::quoted_list(&self.input_names())
                ))
            })?;
            profiles[k] = Profile::new(sc.throttle.iter().map(|p| (p[0], p[1])).collect())
                .map_err(|e| self.err(format!("key `throttle`: {e}")))?;
        }
        for &e in &engaged {
            profiles[info.elements[e].command] =
                Profile::constant(sc.initial.engaged_pressure_bar * BAR);
        }
        for (name, points) in &sc.pressure {
            let key = format!("pressure.{name}");
            let e = self.element(&key, name)?;
            profiles[info.elements[e].command] = Profile::new(bar_points(points))
                .map_err(|m| self.err(format!("key `{key}`: {m}")))?;
        }
        for (name, points) in &sc.inputs {
            let key = format!("inputs.{name}");
            let k = info
                .inputs
                .iter()
                .position(|i| i.0 == *name)
                .ok_or_else(|| {
                    self.err(format!(
                        "key `{key}`: unknown input `{name}`; model `{}` has {}",
                        self.table.model,
                        plan::quoted_list(&self.input_names())
                    ))
                })?;
            let bound = self.bounds[k];
            if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !bound.admits(p[1])) {
                return Err(self.err(format!(
                    "key `{key}`: point {} has value {}, but input `{name}` must be {}",
                    i + 1,
                    fmt_value(p[1]),
                    bound.requirement()
                )));
            }
            profiles[k] = Profile::new(points.iter().map(|p| (p[0], p[1])).collect())
                .map_err(|m| self.err(format!("key `{key}`: {m}")))?;
        }
        for name in sc.metrics.friction_area_m2.keys() {
            self.element(&format!("metrics.friction_area_m2.{name}"), name)?;
        }
        let controller = match &sc.controller {
            Some(_) => Some(self.controller(topo, gear)?),
            None => None,
        };
        Ok(Resolved {
            engaged,
            rigid,
            gear,
            profiles,
            controller,
        })
    }

    fn input_names(&self) -> Vec<String> {
        self.info.inputs.iter().map(|i| i.0.clone()).collect()
    }

    fn controller(
        &self,
        topo: &Topology,
        start: Option<usize>,
    ) -> Result<ControllerPlan, SimError> {
        let Some(c) = &self.sc.controller else {
            unreachable!("called with a controller")
        };
        let table = self.table;
        if table.names.is_empty() {
            return Err(self.err(format!(
                "key `controller`: model `{}` has no gears table (`gears {{ … }}`) to shift in",
                self.table.model
            )));
        }
        let order: Vec<usize> = match &c.order {
            Some(names) => names
                .iter()
                .map(|n| self.gear("controller.order", n))
                .collect::<Result<_, _>>()?,
            None => table.forward(),
        };
        let top = match &c.top_gear {
            Some(name) => {
                let g = self.gear("controller.top_gear", name)?;
                order.iter().position(|&o| o == g).ok_or_else(|| {
                    self.err(format!(
                        "key `controller.top_gear`: gear `{name}` is not in the controller's order"
                    ))
                })?
            }
            None => order.len().saturating_sub(1),
        };
        let pairs = order.len().saturating_sub(1);
        let speeds = |key: &str, s: &Option<UpshiftRpm>, none: f64| -> Result<Vec<f64>, SimError> {
            match s {
                None => Ok(vec![none; pairs]),
                Some(UpshiftRpm::PerGear(v)) if v.len() != pairs => Err(self.err(format!(
                    "key `controller.{key}`: expected one speed per gear pair ({pairs} for {}), found {}",
                    plan::quoted_list(&order.iter().map(|&g| table.names[g].clone()).collect::<Vec<_>>()),
                    v.len()
                ))),
                Some(s) => Ok((0..pairs).map(|i| s.at(i) * RPM).collect()),
            }
        };
        let mut up_in = speeds("upshift_rpm", &c.upshift_rpm, f64::INFINITY)?;
        let up_out = speeds("upshift_output_rpm", &c.upshift_output_rpm, f64::INFINITY)?;
        let down_in = speeds("downshift_rpm", &c.downshift_rpm, f64::NEG_INFINITY)?;
        let down_out = speeds(
            "downshift_output_rpm",
            &c.downshift_output_rpm,
            f64::NEG_INFINITY,
        )?;
        if c.run_up && c.upshift_rpm.is_none() && c.upshift_output_rpm.is_none() {
            up_in = plan::default_upshift_speeds(topo, table, &order)
                .map_err(|m| self.err(format!("key `controller.run_up`: {m}")))?;
        }
        // Every step of the order must be a change the table can make, and
        // a downshift speed must lie below where the upshift lands, or the
        // controller would hunt between the two gears.
        for (i, pair) in order.windows(2).enumerate() {
            plan::plan_shift(table, pair[0], pair[1])
                .map_err(|m| self.err(format!("key `controller.order`: {m}")))?;
            if let (Some(r0), Some(r1)) = (table.ratios[pair[0]], table.ratios[pair[1]]) {
                let landing = up_in[i] * r1 / r0;
                if down_in[i] >= landing {
                    return Err(self.err(format!(
                        "key `controller.downshift_rpm`: {:.0} rpm for `{}` → `{}` is not below the input speed after the upshift ({:.0} rpm): the controller would hunt",
                        down_in[i] / RPM,
                        table.names[pair[1]],
                        table.names[pair[0]],
                        landing / RPM
                    )));
                }
            }
            if down_out[i] >= up_out[i] {
                return Err(self.err(format!(
                    "key `controller.downshift_output_rpm`: the downshift speed of `{}` → `{}` must lie below its upshift speed",
                    table.names[pair[1]],
                    table.names[pair[0]]
                )));
            }
        }
        let mut commands = Vec::new();
        let mut at = start;
        for cmd in &c.commands {
            let g = self.gear("controller.command", &cmd.gear)?;
            if let Some(from) = at {
                plan::plan_shift(table, from, g).map_err(|m| {
                    self.err(format!("key `controller.command` at {} s: {m}", cmd.t))
                })?;
            }
            at = Some(g);
            commands.push((cmd.t, g));
        }
        if c.commands.is_empty()
            && let Some(g) = start
            && !order.contains(&g)
        {
            return Err(self.err(format!(
                "key `initial.gear`: gear `{}` is not in the controller's order ({})",
                table.names[g],
                plan::quoted_list(
                    &order
                        .iter()
                        .map(|&g| table.names[g].clone())
                        .collect::<Vec<_>>()
                )
            )));
        }
        Ok(ControllerPlan {
            period: c.period,
            settle: c.settle,
            order,
            top,
            up_in,
            up_out,
            down_in,
            down_out,
            up_ramps: (c.off_going.clone(), c.on_coming.clone()),
            down_ramps: (c.down_off_going.clone(), c.down_on_coming.clone()),
            commands,
        })
    }
}

/// Member speeds satisfying the gear-set relations and the engaged
/// elements, with the given members' speeds fixed (least squares). Errors:
/// `Err(None)` when the speeds are not determined, `Err(Some(residual))`
/// when the fixed speeds contradict each other.
fn kinematic_speeds(
    topo: &Topology,
    engaged: &[usize],
    fixed: &[(usize, f64)],
) -> Result<Vec<f64>, Option<f64>> {
    let rigid = constraint_rows(topo, engaged);
    match solve_speeds(topo.members.len(), &rigid, fixed) {
        // A torque converter slips: when the given speeds contradict its
        // 1:1 coupling (the last rows), start it slipping.
        Err(Some(_)) if topo.converters().next().is_some() => {
            let coupled = rigid.len() - topo.converters().count();
            solve_speeds(topo.members.len(), &rigid[..coupled], fixed)
        }
        result => result,
    }
}

/// The member speeds that satisfy `rigid` (rows = 0) and `fixed`; `Err(None)`
/// when they are not determined, `Err(Some(residual))` when inconsistent.
fn solve_speeds(
    n: usize,
    rigid: &[Vec<f64>],
    fixed: &[(usize, f64)],
) -> Result<Vec<f64>, Option<f64>> {
    // The analyses' rigid rows (gear sets, the engaged elements, fixed
    // members, converters), so every element kind constrains the start as
    // it does the ratios; then the speeds the scenario gives.
    let mut rows: Vec<(Vec<f64>, f64)> = rigid.iter().map(|r| (r.clone(), 0.0)).collect();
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
        return Err(None);
    }
    let x = svd.solve(&b, 1e-12).map_err(|_| None)?;
    let residual = (&a * &x - &b).amax();
    if residual > 1e-6 * b.amax().max(1.0) {
        return Err(Some(residual));
    }
    Ok(x.iter().copied().collect())
}

/// The initial state of a scenario: kinematically consistent speeds;
/// pressures at their commands; bristle states on the friction curve of
/// their slip; and, when the engaged elements form a gear, twists and
/// bristle states pre-loaded to the static torques, so the run starts near
/// equilibrium.
fn initial_state<M: Model>(
    model: &M,
    info: &Info,
    topo: &Topology,
    sc: &Scenario,
    res: &Resolved,
) -> Result<Vec<f64>, SimError> {
    let err = |message: String| SimError::Scenario {
        scenario: sc.name.clone(),
        message,
    };
    let n = info.states.len();
    let m = info.inputs.len();
    let p = |id| model.param(id);
    let engaged = &res.rigid;
    let out = info.output_member;
    let mut fixed = Vec::new();
    if let Some(rpm) = sc.initial.input_rpm {
        fixed.push((info.input_member, rpm * RPM));
    }
    let mut output_given = false;
    if let Some(rpm) = sc.initial.output_rpm {
        fixed.push((out, rpm * RPM));
        output_given = true;
    }
    if let Some(kmh) = sc.initial.vehicle_kmh {
        let veh = info.vehicle.as_ref().ok_or_else(|| {
            err(format!(
                "key `initial.vehicle_kmh`: model `{}` has no vehicle; give `initial.output_rpm`",
                topo.name
            ))
        })?;
        for sh in &veh.shafts {
            let r = p(veh.wheels[sh.wheel].radius);
            fixed.push((sh.from, kmh / KMH / r * p(sh.ratio)));
        }
        output_given = true;
    }
    let names: Vec<String> = engaged
        .iter()
        .map(|&e| topo.shift_elements[e].name.clone())
        .collect();
    let engaged_list = if names.is_empty() {
        "no element engaged".to_string()
    } else {
        format!("{} engaged", names.join(" "))
    };
    let mut solved = kinematic_speeds(topo, engaged, &fixed);
    if matches!(solved, Err(None)) && !output_given {
        // The output (vehicle) is at rest unless the scenario says otherwise.
        fixed.push((out, 0.0));
        solved = kinematic_speeds(topo, engaged, &fixed);
    }
    let kin = kinematics(topo, engaged);
    let speeds = solved.map_err(|e| match e {
        None => err(format!(
            "key `initial`: the initial speeds are not determined with {engaged_list}: {} degree(s) of freedom left; engage more elements (`initial.engaged` or `initial.gear`) or give both `input_rpm` and `output_rpm`/`vehicle_kmh`",
            kin.dof.max(1)
        )),
        Some(_) => {
            let implied = kin
                .ratio
                .zip(sc.initial.input_rpm)
                .map(|(r, rpm)| format!(" (the ratio {r:.4} turns the output at {:.1} rpm for input_rpm = {rpm})", rpm / r))
                .unwrap_or_default();
            err(format!(
                "key `initial`: inconsistent initial speeds: `input_rpm` and `output_rpm`/`vehicle_kmh` do not fit {engaged_list}{implied}; give one of them"
            ))
        }
    })?;
    let mut x = vec![0.0; n];
    for (mi, w) in speeds.iter().enumerate() {
        x[info.speed(mi)] = *w;
    }
    // The solve leaves rounding on a held member; it is at rest exactly.
    for mi in fixed_members(topo) {
        x[info.speed(mi)] = 0.0;
    }
    if let Some(veh) = &info.vehicle {
        let mut v = None;
        for sh in &veh.shafts {
            let wheel = &veh.wheels[sh.wheel];
            let w = speeds[sh.from] / p(sh.ratio);
            x[wheel.speed] = w;
            v.get_or_insert(w * p(wheel.radius));
        }
        x[veh.velocity] = v.unwrap_or(0.0);
    }
    let mut u = vec![0.0; m];
    let mut du = vec![0.0; m];
    for (k, prof) in res.profiles.iter().enumerate() {
        (u[k], du[k]) = prof.eval(0.0);
    }
    for e in &info.elements {
        x[e.pressure] = u[e.command];
    }
    // Elements slipping at the start carry the steady bristle state of their
    // slip, z = sign(ω_slip)·μ_fs(|ω_slip|)/σ0 (ż = 0): the friction
    // coefficient starts on the curve instead of at σ1·ω_slip.
    for (i, e) in info.elements.iter().enumerate() {
        if engaged.contains(&i) || e.curve.is_empty() {
            continue;
        }
        let slip = e.from.map_or(0.0, |f| speeds[f]) - speeds[e.to];
        let xs: Vec<f64> = e.curve.iter().map(|q| q.0).collect();
        let ys: Vec<f64> = e.curve.iter().map(|q| q.1).collect();
        let mut ms = vec![0.0; xs.len()];
        orrery_runtime::math::pchip_slopes(&xs, &ys, &mut ms);
        let mu = orrery_runtime::math::pchip(&xs, &ys, &ms, slip.abs());
        x[e.bristle] = if slip == 0.0 {
            0.0
        } else {
            slip.signum() * mu / p(e.sigma0)
        };
    }
    // Static pre-load in a gear: per unit input torque × the engine torque now.
    let moving = speeds.iter().any(|&w| w != 0.0);
    if kin.dof == 1
        && moving
        && let (Some(st), Some((_, torque_out))) = (statics(topo, engaged), info.engine)
    {
        let mut outputs = vec![0.0; info.outputs.len()];
        model.outputs(0.0, &x, &u, &du, &mut outputs);
        let t_in = outputs[torque_out];
        for (s, set) in info.gear_sets.iter().enumerate() {
            x[set.twist] = st.gearset_torques[s][set.compliant] * t_in / p(set.stiffness);
        }
        for &(e, torque) in &st.shift_torques {
            let Some(el) = info.elements.get(e) else {
                // A freewheel: its sprags wound up to the torque, c·z = T (a
                // converter, after the freewheels, has no state to pre-load).
                if let Some(fw) = info.freewheels.get(e - info.elements.len()) {
                    x[fw.windup] = fw.lock * torque * t_in / p(fw.stiffness);
                }
                continue;
            };
            let f_n = (u[el.command] * p(el.piston) - p(el.spring)).max(0.0);
            if f_n > 0.0 {
                let mu = torque * t_in / (f_n * p(el.radius) * p(el.faces));
                x[el.bristle] = mu / p(el.sigma0);
            }
        }
        if let Some(veh) = &info.vehicle {
            let from_out = veh.shafts.iter().filter(|s| s.from == out).count();
            for sh in veh.shafts.iter().filter(|s| s.from == out) {
                let t_shaft = st.output_torque * t_in / from_out as f64;
                x[sh.twist] = t_shaft / p(sh.stiffness);
            }
        }
    }
    Ok(x)
}

/// Every parameter of `model` against its bound
/// ([`Description::param_bound`](orrery_runtime::model::Description::param_bound)).
fn check_params<M: Model>(model: &M) -> Result<(), SimError> {
    let d = model.description();
    for (i, p) in d.params.iter().enumerate() {
        let id = ParamId(i as u32);
        let (value, bound) = (model.param(id), d.param_bound(id));
        if !bound.admits(value) {
            return Err(SimError::Parameter {
                model: d.name.to_string(),
                parameter: p.name.as_ref().to_string(),
                value,
                requirement: bound.requirement(),
            });
        }
    }
    Ok(())
}

/// The first non-finite input the integrator asked for: when, which input,
/// and whether its value or its rate.
#[derive(Clone, Copy, Debug)]
struct InputFault {
    t: f64,
    input: usize,
    rate: bool,
    value: f64,
}

impl InputFault {
    fn error(self, sc: &Scenario, info: &Info) -> SimError {
        SimError::Input {
            scenario: sc.name.clone(),
            t: self.t,
            input: info
                .inputs
                .get(self.input)
                .map_or_else(|| format!("#{}", self.input), |i| i.0.clone()),
            what: if self.rate { "rate du/dt" } else { "value" },
            value: self.value,
        }
    }
}

fn input_fault(t: f64, input: usize, u: f64, du: f64) -> Option<InputFault> {
    if !u.is_finite() {
        Some(InputFault {
            t,
            input,
            rate: false,
            value: u,
        })
    } else if !du.is_finite() {
        Some(InputFault {
            t,
            input,
            rate: true,
            value: du,
        })
    } else {
        None
    }
}

/// The model with the scenario's input profiles: the system the integrator
/// sees.
pub struct Plant<'m, M> {
    model: &'m M,
    n: usize,
    /// One profile per model input, in input order (SI units).
    pub profiles: Vec<Profile>,
    /// The sparse LU plan of the model's Jacobian pattern: the generated
    /// one with its straight-line code, or for a model without one the
    /// planner's (the planner the compiler runs, so compiled and
    /// interpreted models factor alike).
    lu_plan: Plan,
    /// The first non-finite input, once one was seen. From then on every
    /// evaluation returns NaN, so the integrator stops (and the run reports
    /// this, not the NaN it caused).
    fault: Cell<Option<InputFault>>,
}

/// Where a [`Plant`]'s LU plan comes from.
enum Plan {
    /// The model's own (`Model::lu_plan`).
    Generated(LuPlan<'static>),
    /// Planned at run time from the description's pattern.
    Planned(OwnedLuPlan),
}

impl Plan {
    fn of<M: Model>(model: &M) -> Plan {
        match model.lu_plan() {
            Some(p) => Plan::Generated(p),
            None => {
                let d = model.description();
                Plan::Planned(OwnedLuPlan::build(d.n(), d.jacobian_pattern))
            }
        }
    }

    fn get(&self) -> LuPlan<'_> {
        match self {
            Plan::Generated(p) => *p,
            Plan::Planned(p) => p.as_plan(),
        }
    }
}

impl<M: Model> Plant<'_, M> {
    /// The inputs at t; `None` once an input has been non-finite.
    #[inline]
    fn inputs(
        &self,
        t: f64,
        u: &mut [f64; MAX_INPUTS],
        du: &mut [f64; MAX_INPUTS],
    ) -> Option<usize> {
        if self.fault.get().is_some() {
            return None;
        }
        for (k, p) in self.profiles.iter().enumerate() {
            (u[k], du[k]) = p.eval(t);
            if let Some(f) = input_fault(t, k, u[k], du[k]) {
                self.fault.set(Some(f));
                return None;
            }
        }
        Some(self.profiles.len())
    }
}

impl<M: Model> DynSystem for Plant<'_, M> {
    fn dim(&self) -> usize {
        self.n
    }

    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        let (mut u, mut du) = ([0.0; MAX_INPUTS], [0.0; MAX_INPUTS]);
        match self.inputs(t, &mut u, &mut du) {
            Some(m) => self.model.rhs(t, x, &u[..m], &du[..m], dx),
            None => dx.fill(f64::NAN),
        }
    }

    fn jacobian(&self, t: f64, x: &[f64], jac: &mut [f64]) {
        let (mut u, mut du) = ([0.0; MAX_INPUTS], [0.0; MAX_INPUTS]);
        match self.inputs(t, &mut u, &mut du) {
            Some(m) => self.model.jacobian(t, x, &u[..m], &du[..m], jac),
            None => jac.fill(f64::NAN),
        }
    }

    fn dfdt(&self, t: f64, x: &[f64], ft: &mut [f64]) {
        let (mut u, mut du) = ([0.0; MAX_INPUTS], [0.0; MAX_INPUTS]);
        match self.inputs(t, &mut u, &mut du) {
            Some(m) => self.model.dfdt(t, x, &u[..m], &du[..m], ft),
            None => ft.fill(f64::NAN),
        }
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.profiles
            .iter()
            .filter_map(|p| p.next_breakpoint(t))
            .min_by(f64::total_cmp)
    }

    fn lu_plan(&self) -> Option<LuPlan<'_>> {
        Some(self.lu_plan.get())
    }
}

/// Gear name as a number for the `gear` column: its numeric name, −1 for a
/// name starting with `R` (reverse), otherwise its place among the forward
/// gears (1 = lowest).
fn gear_numbers(table: &GearTable) -> Vec<f64> {
    let forward = table.forward();
    table
        .names
        .iter()
        .enumerate()
        .map(|(g, name)| {
            if let Ok(v) = name.parse::<f64>() {
                v
            } else if name.starts_with('R') {
                -1.0
            } else {
                forward
                    .iter()
                    .position(|&f| f == g)
                    .map_or(f64::NAN, |p| (p + 1) as f64)
            }
        })
        .collect()
}

/// A shift step in progress.
#[derive(Clone, Debug)]
struct Active {
    step: ShiftStep,
    start: f64,
    ramp_end: f64,
}

/// The observer: samples, lock detection, the shift controller.
struct Recorder<'a, M> {
    model: &'a M,
    info: &'a Info,
    table: &'a GearTable,
    plan: Option<&'a ControllerPlan>,
    /// The input profiles, kept in step with the controller's changes (for
    /// the outputs at samples).
    profiles: Vec<Profile>,
    sample_interval: f64,
    duration: f64,
    data: Vec<Vec<f64>>,
    /// The sample being recorded, one value per column.
    row: Vec<f64>,
    /// Gets every row as it is recorded.
    sink: &'a mut dyn SampleSink,
    events: Vec<Event>,
    locked: Vec<bool>,
    gear: Option<usize>,
    gear_numbers: Vec<f64>,
    shift: Option<Active>,
    queue: VecDeque<ShiftStep>,
    next_command: usize,
    last_shift_end: f64,
    reached_100: bool,
    progress: &'a mut dyn FnMut(f64),
    last_progress: f64,
    out: Vec<f64>,
    u: Vec<f64>,
    du: Vec<f64>,
    /// The state of the driven side's speed (vehicle velocity, or the
    /// output member's speed), whose derivative is the acceleration column.
    motion_state: usize,
    /// Scratch for the derivative at a sample: ẋ, ∂f/∂t and ∂f/∂x.
    dx: Vec<f64>,
    ft: Vec<f64>,
    jac: Vec<f64>,
}

impl<M: Model> Recorder<'_, M> {
    /// The acceleration ẋ_v of the driven side's speed state v and its jerk
    /// d(ẋ_v)/dt = Σ_j ∂f_v/∂x_j·ẋ_j + ∂f_v/∂t at (t, x), from the model's
    /// analytic Jacobian and its `dfdt` with the input rates (the inputs
    /// of the last [`Recorder::outputs`] call): exact derivatives of the
    /// model, not differences of samples, so they do not depend on the
    /// sample interval. At a corner of an input profile the right-hand
    /// rate is used.
    fn motion(&mut self, t: f64, x: &[f64]) -> (f64, f64) {
        let n = x.len();
        let v = self.motion_state;
        self.model.rhs(t, x, &self.u, &self.du, &mut self.dx);
        // One row where the model can (an interpreted model: a small tape),
        // else the whole Jacobian; the row's bits are the same either way.
        let row = &mut self.jac[..n];
        if !self.model.jacobian_row(t, x, &self.u, &self.du, v, row) {
            self.model.jacobian(t, x, &self.u, &self.du, &mut self.jac);
            self.jac.copy_within(v * n..(v + 1) * n, 0);
        }
        self.model.dfdt(t, x, &self.u, &self.du, &mut self.ft);
        let row = &self.jac[..n];
        let jerk = row.iter().zip(&self.dx).map(|(a, b)| a * b).sum::<f64>() + self.ft[v];
        (self.dx[v], jerk)
    }

    fn outputs(&mut self, t: f64, x: &[f64]) {
        for (k, p) in self.profiles.iter().enumerate() {
            (self.u[k], self.du[k]) = p.eval(t);
        }
        self.model.outputs(t, x, &self.u, &self.du, &mut self.out);
    }

    fn gear_locked(&self, g: usize) -> bool {
        self.table.elements[g].iter().all(|&e| self.locked[e])
    }

    fn element_names(&self, v: &[usize]) -> String {
        v.iter()
            .map(|&e| self.info.elements[e].name.as_str())
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn start_step(&mut self, t: f64, x: &[f64], step: ShiftStep, sys: &mut Plant<'_, M>) {
        let Some(plan) = self.plan else { return };
        let (off, on) = if step.upshift {
            &plan.up_ramps
        } else {
            &plan.down_ramps
        };
        let shifted = |pts: &[[f64; 2]]| -> Vec<(f64, f64)> {
            pts.iter().map(|p| (t + p[0], p[1] * BAR)).collect()
        };
        for &e in &step.off {
            sys.profiles[self.info.elements[e].command].rebase(t, &shifted(off));
        }
        for &e in &step.on {
            sys.profiles[self.info.elements[e].command].rebase(t, &shifted(on));
        }
        self.profiles.clone_from(&sys.profiles);
        let ramp_end = on
            .last()
            .map_or(0.0, |p| p[0])
            .max(off.last().map_or(0.0, |p| p[0]));
        let rpm = x[self.info.speed(self.info.input_member)] / RPM;
        let (from, to) = (&self.table.names[step.from], &self.table.names[step.to]);
        self.events.push(Event {
            t,
            kind: "shift_start".into(),
            subject: to.clone(),
            detail: {
                // A gear held by a freewheel is left (or reached) without
                // releasing (or applying) anything.
                let mut parts = Vec::new();
                if !step.off.is_empty() {
                    parts.push(format!("{} off", self.element_names(&step.off)));
                }
                if !step.on.is_empty() {
                    parts.push(format!("{} on", self.element_names(&step.on)));
                }
                format!("shift {from} → {to}: {} at {rpm:.0} rpm", parts.join(", "))
            },
        });
        self.shift = Some(Active {
            step,
            start: t,
            ramp_end,
        });
    }

    /// Where the controller wants to go now, if anywhere.
    fn target(&mut self, t: f64, x: &[f64], gear: usize) -> Option<usize> {
        let plan = self.plan?;
        if !plan.commands.is_empty() {
            let mut target = None;
            while let Some(&(tc, g)) = plan.commands.get(self.next_command) {
                if tc > t + 1e-12 {
                    break;
                }
                target = Some(g);
                self.next_command += 1;
            }
            return target.filter(|&g| g != gear);
        }
        let pos = plan.order.iter().position(|&g| g == gear)?;
        if t < self.last_shift_end + plan.settle || !self.gear_locked(gear) {
            return None;
        }
        let w_in = x[self.info.speed(self.info.input_member)];
        let w_out = x[self.info.speed(self.info.output_member)];
        if pos < plan.top && (w_in >= plan.up_in[pos] || w_out >= plan.up_out[pos]) {
            return Some(plan.order[pos + 1]);
        }
        if pos > 0 && (w_in < plan.down_in[pos - 1] || w_out < plan.down_out[pos - 1]) {
            return Some(plan.order[pos - 1]);
        }
        None
    }
}

impl<'m, M: Model> DynObserver<Plant<'m, M>> for Recorder<'_, M> {
    fn sample_time(&self, t0: f64, k: usize) -> Option<f64> {
        Some(t0 + k as f64 * self.sample_interval)
    }

    fn on_sample(&mut self, t: f64, x: &[f64]) {
        self.outputs(t, x);
        let (accel, jerk) = self.motion(t, x);
        let info = self.info;
        let row = &mut self.row;
        row.clear();
        row.push(t);
        row.extend_from_slice(x);
        row.extend_from_slice(&self.u);
        row.extend_from_slice(&self.out);
        row.push(accel);
        row.push(jerk);
        row.push(x[info.speed(info.input_member)] / RPM);
        row.push(x[info.speed(info.output_member)] / RPM);
        if let Some(veh) = &info.vehicle {
            row.push(x[veh.velocity] * KMH);
        }
        row.push(self.gear.map_or(f64::NAN, |g| self.gear_numbers[g]));
        debug_assert_eq!(row.len(), self.data.len(), "a value per column");
        for (col, &v) in self.data.iter_mut().zip(row.iter()) {
            col.push(v);
        }
        self.sink.sample(row);
        // Lock / unlock events.
        for (i, e) in info.elements.iter().enumerate() {
            let (slip, force) = (self.out[e.slip], self.out[e.clamp_force]);
            let locked_now = if self.locked[i] {
                force > 0.0 && slip.abs() < 2.0 * LOCK_SLIP
            } else {
                force > 0.0 && slip.abs() < LOCK_SLIP
            };
            if locked_now != self.locked[i] && t > 0.0 {
                let kind = if locked_now { "lock" } else { "unlock" };
                self.events.push(Event {
                    t,
                    kind: kind.into(),
                    subject: e.name.clone(),
                    detail: format!("{} {kind}s (|slip| = {:.3} rad/s)", e.name, slip.abs()),
                });
            }
            self.locked[i] = locked_now;
        }
        if let Some(veh) = &info.vehicle
            && !self.reached_100
            && x[veh.velocity] * KMH >= 100.0
        {
            self.reached_100 = true;
            self.events.push(Event {
                t,
                kind: "0-100 km/h".into(),
                subject: String::new(),
                detail: format!("100 km/h reached at t = {t:.2} s"),
            });
        }
        if t - self.last_progress >= 0.05 * self.duration.min(2.0) {
            self.last_progress = t;
            (self.progress)(t);
        }
    }

    fn control_period(&self) -> Option<f64> {
        self.plan.map(|c| c.period)
    }

    fn on_control(&mut self, t: f64, x: &[f64], sys: &mut Plant<'m, M>) {
        if self.plan.is_none() {
            return;
        }
        if let Some(active) = self.shift.clone() {
            // The step ends when its on-coming element has locked (or, for a
            // pure release, its off-going one has let go), or when its ramps
            // are over.
            self.outputs(t, x);
            let done = match active.step.on.first() {
                Some(&e) => {
                    let el = &self.info.elements[e];
                    self.out[el.clamp_force] > 0.0 && self.out[el.slip].abs() < LOCK_SLIP
                }
                None => active
                    .step
                    .off
                    .iter()
                    .all(|&e| self.out[self.info.elements[e].clamp_force] <= 0.0),
            };
            if done || t >= active.start + active.ramp_end {
                let (from, to) = (
                    self.table.names[active.step.from].clone(),
                    self.table.names[active.step.to].clone(),
                );
                self.events.push(Event {
                    t,
                    kind: "shift_end".into(),
                    subject: to.clone(),
                    detail: format!("shift {from} → {to} ends"),
                });
                self.events.push(Event {
                    t,
                    kind: "gear".into(),
                    subject: to.clone(),
                    detail: format!("in gear {to}"),
                });
                self.gear = Some(active.step.to);
                self.shift = None;
                self.last_shift_end = t;
            }
            return;
        }
        let Some(gear) = self.gear else { return };
        if let Some(step) = self.queue.front().cloned() {
            // The next step of a sequence, once the intermediate gear holds.
            if self.gear_locked(gear) {
                self.queue.pop_front();
                self.start_step(t, x, step, sys);
            }
            return;
        }
        let Some(target) = self.target(t, x, gear) else {
            return;
        };
        let Ok(steps) = plan::plan_shift(self.table, gear, target) else {
            return;
        };
        let mut steps: VecDeque<ShiftStep> = steps.into();
        if let Some(first) = steps.pop_front() {
            self.queue = steps;
            self.start_step(t, x, first, sys);
        }
    }
}

/// Columns of the results and their layout: t, states, inputs, outputs,
/// the driven side's acceleration and jerk (`a_vehicle`, `jerk_vehicle`
/// with a vehicle, `alpha_out`, `jerk_out` of the output member without),
/// then the derived display quantities `rpm_in`, `rpm_out`, `v_kmh` (with
/// a vehicle) and `gear`.
fn columns(info: &Info, table: &GearTable) -> (Vec<Column>, Layout) {
    let col = |name: &str, unit: &str| Column {
        name: name.to_string(),
        unit: unit.to_string(),
    };
    let mut cols = vec![col("t", "s")];
    cols.extend(info.states.iter().map(|s| col(&s.0, s.1)));
    cols.extend(info.inputs.iter().map(|s| col(&s.0, s.1)));
    cols.extend(info.outputs.iter().map(|s| col(&s.0, s.1)));
    let state = |i: usize| 1 + i;
    let input = |i: usize| 1 + info.states.len() + i;
    let output = |i: usize| 1 + info.states.len() + info.inputs.len() + i;
    let member = |m: usize| (info.members[m].0.clone(), state(info.members[m].1));
    // The acceleration of the driven side and its jerk, from the model's
    // derivative (see `Recorder::motion`).
    let acceleration = cols.len();
    if info.vehicle.is_some() {
        cols.push(col("a_vehicle", "m/s²"));
        cols.push(col("jerk_vehicle", "m/s³"));
    } else {
        cols.push(col("alpha_out", "rad/s²"));
        cols.push(col("jerk_out", "rad/s³"));
    }
    cols.push(col("rpm_in", "rpm"));
    cols.push(col("rpm_out", "rpm"));
    if info.vehicle.is_some() {
        cols.push(col("v_kmh", "km/h"));
    }
    cols.push(col("gear", "1"));
    let layout = Layout {
        input_speed: state(info.speed(info.input_member)),
        input_member: info.members[info.input_member].0.clone(),
        output_speed: state(info.speed(info.output_member)),
        output_member: info.members[info.output_member].0.clone(),
        member_speeds: info
            .members
            .iter()
            .map(|m| (m.0.clone(), state(m.1)))
            .collect(),
        vehicle_velocity: info.vehicle.as_ref().map(|v| state(v.velocity)),
        gear: cols.len() - 1,
        engine_torque: info.engine.map(|e| output(e.1)),
        acceleration: Some(acceleration),
        jerk: Some(acceleration + 1),
        elements: info
            .elements
            .iter()
            .map(|e| ElementColumns {
                name: e.name.clone(),
                brake: e.from.is_none(),
                from: e.from.map(member),
                to: member(e.to),
                command: input(e.command),
                pressure: state(e.pressure),
                clamp_force: output(e.clamp_force),
                slip: output(e.slip),
                friction_coefficient: output(e.mu),
                torque: output(e.torque),
                power: output(e.power),
                temperature: e.temperature.map(output),
            })
            .collect(),
        freewheels: info
            .freewheels
            .iter()
            .map(|f| FreewheelColumns {
                name: f.name.clone(),
                from: f.from.map(member),
                to: member(f.to),
                lock: f.lock,
                slip: output(f.slip),
                torque: output(f.torque),
            })
            .collect(),
        converters: info
            .converters
            .iter()
            .map(|c| ConverterColumns {
                name: c.name.clone(),
                pump: member(c.pump),
                turbine: member(c.turbine),
                pump_torque: output(c.pump_torque),
                turbine_torque: output(c.turbine_torque),
            })
            .collect(),
        gear_sets: info
            .gear_sets
            .iter()
            .map(|g| GearSetColumns {
                name: g.name.clone(),
                powers: g.powers.map(output),
                torques: g.torques.map(output),
                members: g.ports.map(member),
            })
            .collect(),
        gear_ratios: table
            .names
            .iter()
            .zip(&table.ratios)
            .filter_map(|(n, r)| r.map(|r| (n.clone(), r)))
            .collect(),
        gears: table
            .names
            .iter()
            .cloned()
            .zip(table.elements.iter().cloned())
            .collect(),
    };
    (cols, layout)
}

fn method(name: &str) -> Method {
    match name {
        "rodas5p" => Method::Rodas5P,
        "ros34pw2" => Method::Ros34Pw2,
        _ => Method::Rodas4,
    }
}

/// Runs `scenario` on `model`. `progress` is called with the simulated time
/// now and then (for a progress bar).
///
/// The scenario is checked against the model first: unknown elements,
/// gears or inputs, a gear change the table cannot make and inconsistent
/// initial speeds are [`SimError::Scenario`] errors naming the key and the
/// model's names; so is any number of the scenario out of range (it is
/// [validated](Scenario::validate) again here, as its fields are public).
/// A parameter of the model that its equations cannot take (set with
/// [`Model::set_param`]: NaN, a zero inertia, a negative damping) is a
/// [`SimError::Parameter`] before the run; an input that becomes
/// non-finite during the run stops it with [`SimError::Input`] (time and
/// input), a state or derivative that does with [`SimError::Integration`]
/// (time and state).
pub fn simulate<M: Model>(
    model: &M,
    scenario: &Scenario,
    progress: &mut dyn FnMut(f64),
) -> Result<Results, SimError> {
    simulate_streaming(model, scenario, progress, &mut ())
}

/// Receives the samples of a [`simulate_streaming`] run as they are
/// recorded, so that they can be written out while the integration goes on
/// (`orrery simulate` formats `results.csv` on a second thread) instead of
/// after it.
pub trait SampleSink {
    /// The columns of the run, once, before the first sample.
    fn columns(&mut self, columns: &[Column]);
    /// One sample: a value per column, the row the run appends to
    /// [`Results::data`].
    fn sample(&mut self, row: &[f64]);
}

/// No sink: [`simulate`].
impl SampleSink for () {
    fn columns(&mut self, _: &[Column]) {}
    fn sample(&mut self, _: &[f64]) {}
}

/// [`simulate`], handing every sample to `sink` as it is recorded as well.
/// The [`Results`] are the same; a run that fails has handed `sink` the
/// samples before the failure, so whatever the sink made of them is
/// incomplete and must be discarded.
pub fn simulate_streaming<M: Model>(
    model: &M,
    scenario: &Scenario,
    progress: &mut dyn FnMut(f64),
    sink: &mut dyn SampleSink,
) -> Result<Results, SimError> {
    scenario.validate().map_err(|message| SimError::Scenario {
        scenario: scenario.name.clone(),
        message,
    })?;
    check_params(model)?;
    let info = info_of(model)?;
    let topo = topology_of(&info.source, &info.name)?;
    info.check_against(&topo)
        .map_err(|message| SimError::Model {
            model: info.name.clone(),
            message,
        })?;
    let table = GearTable::new(&topo);
    if info.inputs.len() > MAX_INPUTS {
        return Err(SimError::Model {
            model: info.name.clone(),
            message: format!(
                "{} inputs; the simulator takes at most {MAX_INPUTS}",
                info.inputs.len()
            ),
        });
    }
    let d = model.description();
    let resolved = Resolver {
        sc: scenario,
        info: &info,
        table: &table,
        bounds: (0..d.inputs.len())
            .map(|k| d.input_bound(InputId(k as u32)))
            .collect(),
    }
    .resolve(&topo)?;
    // The inputs at the start (the initial state is built from them).
    for (k, p) in resolved.profiles.iter().enumerate() {
        let (u, du) = p.eval(0.0);
        if let Some(e) = input_fault(0.0, k, u, du) {
            return Err(e.error(scenario, &info));
        }
    }
    let mut x = initial_state(model, &info, &topo, scenario, &resolved)?;
    let n = info.states.len();
    let rtol = vec![scenario.solver.rtol; n];
    let atol: Vec<f64> = info
        .states
        .iter()
        .map(|s| scenario.solver.atol * atol_scale(s.2))
        .collect();
    let opts = DynOptions::new(method(&scenario.solver.method))
        .with_tol_per_component(rtol, atol)
        .with_h0(1e-6)
        .with_max_steps(50_000_000);
    let integration_error = |e: orrery_runtime::Error| SimError::Integration {
        scenario: scenario.name.clone(),
        t: e.time(),
        state: e
            .index()
            .and_then(|i| info.states.get(i))
            .map(|s| s.0.clone()),
        source: e,
    };
    let mut integrator = DynIntegrator::new(opts).map_err(integration_error)?;
    let (cols, layout) = columns(&info, &table);
    sink.columns(&cols);
    // Room for every sample (the last at or before the duration, and one
    // spare for rounding), so the columns do not grow by copying; capped,
    // for a scenario with an absurd sample count.
    let expected = (scenario.duration / scenario.sample_interval).floor() + 2.0;
    let capacity = if expected.is_finite() {
        (expected as usize).min((1 << 24) / cols.len().max(1))
    } else {
        0
    };
    let mut sys = Plant {
        model,
        n,
        profiles: resolved.profiles.clone(),
        lu_plan: Plan::of(model),
        fault: Cell::new(None),
    };
    let mut locked = vec![false; info.elements.len()];
    // Elements engaged at the start count as locked from t = 0.
    for &e in &resolved.engaged {
        locked[e] = true;
    }
    let mut rec = Recorder {
        model,
        info: &info,
        table: &table,
        plan: resolved.controller.as_ref(),
        profiles: resolved.profiles.clone(),
        sample_interval: scenario.sample_interval,
        duration: scenario.duration,
        data: (0..cols.len())
            .map(|_| Vec::with_capacity(capacity))
            .collect(),
        row: Vec::with_capacity(cols.len()),
        sink,
        events: Vec::new(),
        locked,
        gear: resolved.gear,
        gear_numbers: gear_numbers(&table),
        shift: None,
        queue: VecDeque::new(),
        next_command: 0,
        last_shift_end: f64::NEG_INFINITY,
        reached_100: false,
        progress,
        last_progress: 0.0,
        out: vec![0.0; info.outputs.len()],
        u: vec![0.0; info.inputs.len()],
        du: vec![0.0; info.inputs.len()],
        motion_state: info
            .vehicle
            .as_ref()
            .map_or(info.speed(info.output_member), |v| v.velocity),
        dx: vec![0.0; n],
        ft: vec![0.0; n],
        jac: vec![0.0; n * n],
    };
    let started = Instant::now();
    let run = integrator.integrate(&mut sys, 0.0, &mut x, scenario.duration, &mut rec);
    // A non-finite input is the cause of whatever the integrator then
    // reports (its NaN derivatives), so it is the error.
    if let Some(fault) = sys.fault.get() {
        return Err(fault.error(scenario, &info));
    }
    let stats = run.map_err(integration_error)?;
    let wall = started.elapsed().as_secs_f64();
    (rec.progress)(scenario.duration);
    let mut events = rec.events;
    events.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(Results {
        scenario: scenario.name.clone(),
        model: topo.name.clone(),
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
            sparse_fallbacks: stats.sparse_fallbacks,
            wall_time_s: wall,
        },
        layout,
    })
}

/// The energy balance of a run of an audit model (paper eq. (4)'s bookkeeping):
/// the engine work W_engine against the change of the stored energy (kinetic
/// energy of every member, wheel and the vehicle body from the
/// description's inertias and mass; elastic energy of every gear-set and
/// shaft spring from its stiffness) and the dissipation of every channel.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EnergyAudit {
    /// Work of the engine, J.
    pub engine_work_j: f64,
    /// Change of the kinetic energy, J.
    pub kinetic_change_j: f64,
    /// Change of the elastic energy, J.
    pub spring_change_j: f64,
    /// Work of every other audit channel (state name, J).
    pub dissipated_j: Vec<(String, f64)>,
    /// W_engine − ΔE_kin − ΔE_spring − Σ dissipation, J.
    pub residual_j: f64,
    /// |residual| over the energy turned over: the larger of |W_engine| and
    /// |ΔE_kin| + |ΔE_spring| + Σ|dissipation| (a coasting run has no
    /// engine work).
    pub relative_residual: f64,
}

/// The energy audit of `results` (a run of `model`), or `None` if the model
/// is not an audit variant (it has no engine-work quadrature).
pub fn energy_audit<M: Model>(model: &M, results: &Results) -> Option<EnergyAudit> {
    let info = Info::new(&model.description()).ok()?;
    let engine_state = info.audit.iter().find(|a| a.0 == AuditChannel::Engine)?.1;
    if results.is_empty() {
        return None;
    }
    let (k0, k1) = (0, results.len() - 1);
    let x = |i: usize, k: usize| results.data[1 + i][k];
    let p = |id| model.param(id);
    let kinetic = |k: usize| -> f64 {
        let mut e: f64 = info
            .members
            .iter()
            .map(|m| 0.5 * p(m.2) * x(m.1, k).powi(2))
            .sum();
        if let Some(v) = &info.vehicle {
            e += v
                .wheels
                .iter()
                .map(|w| 0.5 * p(w.inertia) * x(w.speed, k).powi(2))
                .sum::<f64>();
            e += 0.5 * p(v.mass) * x(v.velocity, k).powi(2);
        }
        e
    };
    let spring = |k: usize| -> f64 {
        let mut e: f64 = info
            .gear_sets
            .iter()
            .map(|g| 0.5 * p(g.stiffness) * x(g.twist, k).powi(2))
            .sum();
        if let Some(v) = &info.vehicle {
            e += v
                .shafts
                .iter()
                .map(|s| 0.5 * p(s.stiffness) * x(s.twist, k).powi(2))
                .sum::<f64>();
        }
        e
    };
    let delta = |i: usize| x(i, k1) - x(i, k0);
    let engine = delta(engine_state);
    let dissipated: Vec<(String, f64)> = info
        .audit
        .iter()
        .filter(|a| a.0 != AuditChannel::Engine)
        .map(|a| (info.states[a.1].0.clone(), delta(a.1)))
        .collect();
    let kinetic_change = kinetic(k1) - kinetic(k0);
    let spring_change = spring(k1) - spring(k0);
    let residual =
        engine - kinetic_change - spring_change - dissipated.iter().map(|d| d.1).sum::<f64>();
    let turned_over = engine.abs().max(
        kinetic_change.abs()
            + spring_change.abs()
            + dissipated.iter().map(|d| d.1.abs()).sum::<f64>(),
    );
    let relative_residual = if turned_over > 0.0 {
        residual.abs() / turned_over
    } else {
        residual.abs()
    };
    Some(EnergyAudit {
        engine_work_j: engine,
        kinetic_change_j: kinetic_change,
        spring_change_j: spring_change,
        dissipated_j: dissipated,
        residual_j: residual,
        relative_residual,
    })
}
