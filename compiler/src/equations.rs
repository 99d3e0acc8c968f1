//! Equation assembly: the resolved topology becomes the paper's ODE system as
//! a symbolic DAG.
//!
//! The structure is the same for every clutch state (the point of the paper):
//!
//! * each gear set is a three-element differential mechanism with a compliant
//!   element, eq. (1): Δω = n·ω, θ̇ = Δω, T_comp = c·θ + d·Δω, and the three
//!   port torques T_port = −n_port·T_comp;
//! * each clutch or brake is a LuGre friction link fed by a booster:
//!   ż = ω_slip − σ0·|ω_slip|/μ_fs(|ω_slip|)·z, μ_f = σ0·z + σ1·ż,
//!   F_N = max(p·A_p − F_spr, 0), T_FC = F_N·μ_f·R_f·n_f, with the pressure
//!   following its command through a first-order valve lag;
//! * each freewheel is a LuGre-type link in torque units whose saturation
//!   level is its capacity when loaded in the locking direction and its
//!   overrun drag when not (no command, no events);
//! * each torque converter is a table model over the speed ratio, pump
//!   torque K*·ω_p², turbine torque TR·T_pump, regularised at standstill and
//!   continuous into coast;
//! * each member obeys J·ω̇ = ΣT (system (2));
//! * the load side: compliant shafts with final drive, wheels with a
//!   magic-formula tire, and the vehicle body with longitudinal load transfer.
//!
//! Intermediate quantities are *locals*: named definitions in terms of
//! states, parameters, inputs and earlier locals. They make the listing read
//! like the paper, the generated right-hand side read like hand-written code,
//! and they are the model's named outputs (every torque, power, slip, friction
//! coefficient and clamp force, computed in situ).

use crate::ast::MemberRole;
pub use crate::elements::clutch::ShiftHandles;
pub use crate::elements::converter::ConverterHandles;
pub use crate::elements::engine::EngineHandles;
pub use crate::elements::freewheel::FreewheelHandles;
pub use crate::elements::gear_set::{GearSetHandles, gearset_suffix};
pub use crate::elements::load::LoadHandles;
pub use crate::elements::member::MemberHandles;
pub use crate::elements::shaft::ShaftHandles;
pub use crate::elements::vehicle::{GRAVITY, VehicleHandles};
pub use crate::elements::wheel::WheelHandles;
use crate::elements::{EQUATION_ORDER, Links};
use crate::symbolic::{Expr, ExprGraph, Symbol};
use crate::topology::{Actuation, MemberId, Topology};

/// What a state variable is: the runtime's own enum (one word per concept
/// from the compiler to every consumer of a model description).
pub use orrery_runtime::model::{AuditChannel, OutputKind, StateKind};

/// A state variable x_i.
#[derive(Clone, Debug)]
pub struct StateVar {
    /// Identifier in generated code and CSV columns (`omega_in`).
    pub name: String,
    /// Name in the listing (`ω_in`).
    pub display: String,
    /// What it is.
    pub kind: StateKind,
    /// SI unit.
    pub unit: &'static str,
    /// One-line description.
    pub doc: String,
}

/// A numeric parameter with its default (a field of the generated `Params`).
#[derive(Clone, Debug)]
pub struct ParamVar {
    /// Field name (`J_in`, `c_EG1`).
    pub name: String,
    /// Default value from the declaration.
    pub default: f64,
    /// SI unit.
    pub unit: &'static str,
    /// One-line description.
    pub doc: String,
}

/// An input signal u_k (throttle, commanded pressures).
#[derive(Clone, Debug)]
pub struct InputVar {
    /// Name (`throttle`, `p_cmd_FC1`).
    pub name: String,
    /// SI unit.
    pub unit: &'static str,
    /// One-line description.
    pub doc: String,
}

/// Which listing section a local belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Section {
    /// Gear-set kinematics and torques, eq. (1).
    GearSets,
    /// Boosters and LuGre friction links.
    Friction,
    /// Engine torque.
    Engine,
    /// Shafts, wheels, tires and vehicle.
    LoadSide,
    /// Element powers.
    Powers,
    /// Fixed members: the torque the housing exerts on each.
    Fixed,
    /// Energy-audit power channels.
    Audit,
}

/// A named intermediate quantity (also a named output).
#[derive(Clone, Debug)]
pub struct Local {
    /// Identifier in generated code and outputs (`T_a2`, `mu_FC1`).
    pub name: String,
    /// Definition, in terms of states, parameters, inputs and earlier locals.
    pub expr: Expr,
    /// SI unit.
    pub unit: &'static str,
    /// One-line description.
    pub doc: String,
    /// Listing section.
    pub section: Section,
    /// What kind of quantity it is, as a model output.
    pub kind: OutputKind,
}

/// One signed torque term of a member balance, for the listing of system (2).
#[derive(Clone, Debug)]
pub struct BalanceTerm {
    /// +1 or −1.
    pub sign: f64,
    /// Index of the torque local.
    pub local: usize,
}

/// The balance J·ω̇ = ΣT of one member.
#[derive(Clone, Debug)]
pub struct MemberBalance {
    /// The member.
    pub member: MemberId,
    /// The signed torque terms in the paper's order (engine, gear-set ports
    /// in set order, shift elements in declaration order, loads, shafts).
    pub terms: Vec<BalanceTerm>,
    /// For a fixed member, the local holding the housing's torque on it,
    /// −ΣT (its speed is the constant 0, so ω̇ = 0 replaces the balance).
    pub fixed: Option<usize>,
}

/// The derived ODE system of a model.
#[derive(Debug)]
pub struct Equations {
    /// The model's name.
    pub name: String,
    /// The expression DAG everything lives in.
    pub graph: ExprGraph,
    /// States x, in order.
    pub states: Vec<StateVar>,
    /// Parameters with defaults.
    pub params: Vec<ParamVar>,
    /// Inputs u. In expressions, `Symbol::Input(k)` for k < inputs.len() is
    /// u_k and `Symbol::Input(inputs.len() + k)` is du_k/dt.
    pub inputs: Vec<InputVar>,
    /// Named intermediate quantities in dependency order.
    pub locals: Vec<Local>,
    /// ẋ_i in terms of locals, states, parameters and inputs.
    pub derivatives: Vec<Expr>,
    /// Member balances (for the listing).
    pub balances: Vec<MemberBalance>,
    /// Index of the throttle input, if the model has an engine.
    pub throttle_input: Option<usize>,
    /// Where each element's states, inputs, parameters and outputs are.
    pub handles: Handles,
}

/// The output kind a local gets from its unit (torques, powers, speeds,
/// forces); the builder overrides it where the unit alone does not say
/// (a LuGre state rate is `rad/s` but no speed, a friction coefficient is
/// dimensionless like a tire slip).
fn default_output_kind(unit: &str) -> OutputKind {
    match unit {
        "N·m" => OutputKind::Torque,
        "W" => OutputKind::Power,
        "rad/s" => OutputKind::Speed,
        "N" => OutputKind::Force,
        _ => OutputKind::Other,
    }
}

/// Where each element's quantities are: indices of states (`x`), inputs
/// (`u`), parameters and locals, recorded while the equations are built (so
/// the model description never looks anything up by name).
#[derive(Clone, Debug, Default)]
pub struct Handles {
    /// Per member (topology order).
    pub members: Vec<MemberHandles>,
    /// Per gear set.
    pub gear_sets: Vec<GearSetHandles>,
    /// Per clutch and brake (the hydraulic shift elements).
    pub shift_elements: Vec<ShiftHandles>,
    /// Per freewheel, in topology order.
    pub freewheels: Vec<FreewheelHandles>,
    /// Per torque converter, in topology order.
    pub converters: Vec<ConverterHandles>,
    /// The engine's throttle input and torque local.
    pub engine: Option<EngineHandles>,
    /// Per viscous load.
    pub loads: Vec<LoadHandles>,
    /// Per member with bearing drag (a load the member owns).
    pub bearings: Vec<LoadHandles>,
    /// Per shaft.
    pub shafts: Vec<ShaftHandles>,
    /// Per wheel.
    pub wheels: Vec<WheelHandles>,
    /// The vehicle body.
    pub vehicle: Option<VehicleHandles>,
    /// The energy-audit quadratures (state indices), empty for a base model.
    pub audit: Vec<(AuditChannel, usize)>,
}

pub(crate) struct Builder {
    pub(crate) g: ExprGraph,
    pub(crate) states: Vec<StateVar>,
    pub(crate) params: Vec<ParamVar>,
    pub(crate) inputs: Vec<InputVar>,
    pub(crate) locals: Vec<Local>,
    pub(crate) derivatives: Vec<Option<Expr>>,
    /// Local index of every local's symbol expression.
    pub(crate) local_of: std::collections::HashMap<Expr, usize>,
    /// Torque locals that deliver power T·ω to a member (not shift elements).
    pub(crate) powered: Vec<(usize, MemberId)>,
    /// Speed state of each member.
    pub(crate) omega: Vec<Expr>,
    /// Inertia parameter of each member.
    pub(crate) inertia: Vec<Expr>,
    /// Signed torque terms (sign, local) acting on each member, collected in
    /// the paper's order.
    pub(crate) terms: Vec<Vec<(f64, usize)>>,
    /// Indices recorded for the model description.
    pub(crate) h: Handles,
}

impl Builder {
    pub(crate) fn state(
        &mut self,
        name: String,
        display: String,
        kind: StateKind,
        unit: &'static str,
        doc: String,
    ) -> (usize, Expr) {
        let i = self.states.len();
        self.states.push(StateVar {
            name,
            display,
            kind,
            unit,
            doc,
        });
        self.derivatives.push(None);
        (i, self.g.symbol(Symbol::State(i)))
    }

    pub(crate) fn param(
        &mut self,
        name: String,
        default: f64,
        unit: &'static str,
        doc: String,
    ) -> Expr {
        let i = self.params.len();
        self.params.push(ParamVar {
            name,
            default,
            unit,
            doc,
        });
        self.g.symbol(Symbol::Param(i))
    }

    pub(crate) fn input(&mut self, name: String, unit: &'static str, doc: String) -> usize {
        let i = self.inputs.len();
        self.inputs.push(InputVar { name, unit, doc });
        i
    }

    pub(crate) fn local(
        &mut self,
        name: String,
        expr: Expr,
        unit: &'static str,
        doc: String,
        section: Section,
    ) -> Expr {
        let i = self.locals.len();
        self.locals.push(Local {
            name,
            expr,
            unit,
            doc,
            section,
            kind: default_output_kind(unit),
        });
        let e = self.g.symbol(Symbol::Local(i));
        self.local_of.insert(e, i);
        e
    }

    pub(crate) fn index_of(&self, local: Expr) -> usize {
        self.local_of[&local]
    }

    /// Index of the parameter a `Symbol::Param` expression stands for.
    pub(crate) fn param_index(&self, p: Expr) -> usize {
        match self.g.as_symbol(p) {
            Some(Symbol::Param(i)) => i,
            _ => unreachable!("param_index of a non-parameter expression"),
        }
    }

    pub(crate) fn c(&mut self, v: f64) -> Expr {
        self.g.constant(v)
    }
}

/// Derives the ODE system of a checked model.
pub fn derive(topo: &Topology) -> Equations {
    let mut b = Builder {
        g: ExprGraph::new(),
        states: Vec::new(),
        params: Vec::new(),
        inputs: Vec::new(),
        locals: Vec::new(),
        derivatives: Vec::new(),
        local_of: std::collections::HashMap::new(),
        powered: Vec::new(),
        omega: Vec::new(),
        inertia: Vec::new(),
        terms: Vec::new(),
        h: Handles::default(),
    };
    let mut links = Links::default();
    for kind in EQUATION_ORDER {
        kind.inputs(&mut b, topo, &mut links);
    }
    for kind in EQUATION_ORDER {
        kind.equations(&mut b, topo, &mut links);
    }
    balances_and_powers(b, topo, links.throttle)
}

/// The member balances J·ω̇ = ΣT (system (2)), the element powers, and the
/// finished equations.
fn balances_and_powers(
    mut b: Builder,
    topo: &Topology,
    throttle_input: Option<usize>,
) -> Equations {
    let mut balances = Vec::new();
    let terms = std::mem::take(&mut b.terms);
    for (mi, member_terms) in terms.iter().enumerate() {
        let mut sum = Vec::new();
        for &(sign, li) in member_terms {
            let t = b.g.symbol(Symbol::Local(li));
            sum.push(if sign > 0.0 { t } else { b.g.neg(t) });
        }
        let total = b.g.sum(&sum);
        let member = &topo.members[mi];
        let fixed = if member.role == MemberRole::Fixed {
            // The housing supplies whatever torque keeps the member at rest.
            let reaction = b.g.neg(total);
            let local = b.local(
                format!("T_fixed_{}", member.name),
                reaction,
                "N·m",
                format!(
                    "torque the housing exerts on fixed member `{}`",
                    member.name
                ),
                Section::Fixed,
            );
            let li = b.index_of(local);
            b.h.members[mi].fixed = Some(li);
            b.derivatives[mi] = Some(b.g.constant(0.0));
            Some(li)
        } else {
            b.derivatives[mi] = Some(b.g.div(total, b.inertia[mi]));
            None
        };
        balances.push(MemberBalance {
            member: mi,
            terms: member_terms
                .iter()
                .map(|&(sign, local)| BalanceTerm { sign, local })
                .collect(),
            fixed,
        });
    }

    // --- element powers (power each element delivers to a member, T·ω; for
    // shift elements the dissipated power T·ω_slip).
    for (li, member) in b.powered.clone() {
        let name = b.locals[li].name.clone();
        let t = b.g.symbol(Symbol::Local(li));
        let p = b.g.mul(t, b.omega[member]);
        let doc = format!(
            "power of `{name}` delivered to member `{}`",
            topo.members[member].name
        );
        let pl = b.local(format!("P{}", &name[1..]), p, "W", doc, Section::Powers);
        let pi = b.index_of(pl);
        for set in &mut b.h.gear_sets {
            for port in 0..3 {
                if set.torques[port] == li {
                    set.powers[port] = pi;
                }
            }
        }
        for load in b.h.loads.iter_mut().chain(&mut b.h.bearings) {
            if load.torque == li {
                load.power = pi;
            }
        }
        if let Some(engine) = b.h.engine.as_mut().filter(|e| e.torque == li) {
            engine.power = pi;
        }
    }
    let (mut hydraulic, mut freewheel, mut converter) = (0, 0, 0);
    for se in &topo.shift_elements {
        // Each clutch, brake and freewheel absorbs T·ω_slip (a freewheel:
        // T·ω_lock, the same product in its locking frame); a converter
        // loses what its pump takes in and its turbine does not give out.
        let p = match se.actuation {
            Actuation::Hydraulic(_) => {
                let h = &b.h.shift_elements[hydraulic];
                let (t, s) = (h.torque, h.slip);
                let te = b.g.symbol(Symbol::Local(t));
                let sl = b.g.symbol(Symbol::Local(s));
                b.g.mul(te, sl)
            }
            Actuation::Freewheel(_) => {
                let h = &b.h.freewheels[freewheel];
                let (t, s) = (h.torque, h.slip);
                let te = b.g.symbol(Symbol::Local(t));
                let sl = b.g.symbol(Symbol::Local(s));
                b.g.mul(te, sl)
            }
            Actuation::Converter(_) => {
                let h = b.h.converters[converter];
                let tp = b.g.symbol(Symbol::Local(h.pump_torque));
                let tt = b.g.symbol(Symbol::Local(h.turbine_torque));
                let pin =
                    b.g.mul(tp, b.omega[se.from.expect("a converter has a pump")]);
                let pout = b.g.mul(tt, b.omega[se.to]);
                b.g.sub(pin, pout)
            }
        };
        let doc = match se.actuation {
            Actuation::Converter(_) => format!("power lost in the fluid of `{}`", se.name),
            _ => format!("power dissipated in `{}`", se.name),
        };
        let pl = b.local(format!("P_{}", se.name), p, "W", doc, Section::Powers);
        let pi = b.index_of(pl);
        match se.actuation {
            Actuation::Hydraulic(_) => {
                b.h.shift_elements[hydraulic].power = pi;
                hydraulic += 1;
            }
            Actuation::Freewheel(_) => {
                b.h.freewheels[freewheel].power = pi;
                freewheel += 1;
            }
            Actuation::Converter(_) => {
                b.h.converters[converter].loss = pi;
                converter += 1;
            }
        }
    }
    debug_assert!(
        b.h.gear_sets
            .iter()
            .all(|s| s.powers.iter().all(|&p| p != usize::MAX)),
        "every gear-set port has its power"
    );

    let derivatives = b
        .derivatives
        .iter()
        .map(|d| d.expect("every state gets a derivative"))
        .collect();
    Equations {
        name: topo.name.clone(),
        graph: b.g,
        states: b.states,
        params: b.params,
        inputs: b.inputs,
        locals: b.locals,
        derivatives,
        balances,
        throttle_input,
        handles: b.h,
    }
}

/// The equations with every local inlined, differentiated: what the
/// Jacobian, ∂f/∂t and the interpreter work on.
#[derive(Debug, Clone)]
pub struct Expanded {
    /// ẋ_i in terms of states, parameters, inputs and time only.
    pub rhs: Vec<Expr>,
    /// Each local, inlined.
    pub locals: Vec<Expr>,
    /// Structural non-zeros (i, j, ∂f_i/∂x_j), row-major order.
    pub jacobian: Vec<(usize, usize, Expr)>,
    /// ∂f_i/∂t = Σ_k ∂f_i/∂u_k · du_k/dt (the inputs carry all explicit time
    /// dependence).
    pub dfdt: Vec<Expr>,
}

impl Equations {
    /// Inlines the locals and differentiates: the analytic Jacobian and ∂f/∂t.
    pub fn expand(&mut self) -> Expanded {
        let mut inlined: Vec<Expr> = Vec::with_capacity(self.locals.len());
        for local in &self.locals {
            let e = self.graph.substitute(local.expr, &mut |s| match s {
                Symbol::Local(i) => Some(inlined[i]),
                _ => None,
            });
            inlined.push(e);
        }
        let rhs: Vec<Expr> = self
            .derivatives
            .iter()
            .map(|&d| {
                self.graph.substitute(d, &mut |s| match s {
                    Symbol::Local(i) => Some(inlined[i]),
                    _ => None,
                })
            })
            .collect();
        let n = self.states.len();
        let mut jacobian = Vec::new();
        for (i, &f) in rhs.iter().enumerate() {
            for j in 0..n {
                if !self.graph.depends_on(f, Symbol::State(j)) {
                    continue;
                }
                let d = self.graph.diff(f, Symbol::State(j));
                if !self.graph.is_zero(d) {
                    jacobian.push((i, j, d));
                }
            }
        }
        let m = self.inputs.len();
        let mut dfdt = Vec::with_capacity(n);
        for &f in &rhs {
            let mut terms = Vec::new();
            for k in 0..m {
                if !self.graph.depends_on(f, Symbol::Input(k)) {
                    continue;
                }
                let d = self.graph.diff(f, Symbol::Input(k));
                let rate = self.graph.symbol(Symbol::Input(m + k));
                terms.push(self.graph.mul(d, rate));
            }
            dfdt.push(self.graph.sum(&terms));
        }
        Expanded {
            rhs,
            locals: inlined,
            jacobian,
            dfdt,
        }
    }

    /// Default parameter values, in parameter order.
    pub fn default_params(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.default).collect()
    }

    /// Index of the state called `name`.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|s| s.name == name)
    }

    /// Index of the local (named output) called `name`.
    pub fn local_index(&self, name: &str) -> Option<usize> {
        self.locals.iter().position(|s| s.name == name)
    }
}

/// The energy channels of [`derive_audited`], in state order:
/// (channel, state name, description).
pub const AUDIT_CHANNELS: [(AuditChannel, &str, &str); 8] = [
    (AuditChannel::Engine, "W_engine", "engine work"),
    (
        AuditChannel::Clutches,
        "W_clutches",
        "work dissipated in the clutches and brakes (∫T_FC·ω_slip)",
    ),
    (
        AuditChannel::GearDampers,
        "W_gear_dampers",
        "work dissipated in the gear-set dampers (∫d·Δω²)",
    ),
    (
        AuditChannel::ShaftDampers,
        "W_shaft_dampers",
        "work dissipated in the shaft dampers (∫d·φ̇²)",
    ),
    (
        AuditChannel::TireSlip,
        "W_tire_slip",
        "work dissipated by tire slip (∫F_x·(ω·r − v))",
    ),
    (
        AuditChannel::Rolling,
        "W_rolling",
        "work taken by rolling resistance (∫F_roll·ω·r)",
    ),
    (
        AuditChannel::Drag,
        "W_drag",
        "work taken by air drag (∫F_w·v)",
    ),
    (
        AuditChannel::Loads,
        "W_loads",
        "work taken by viscous loads (∫T·ω)",
    ),
];

/// [`derive`] plus eight quadrature states that integrate the engine work and
/// every dissipation channel, so that an energy balance
///
/// W_engine = ΔE_kin + ΔE_spring + W_clutches + W_gear_dampers + W_shaft_dampers
///            + W_tire_slip + W_rolling + W_drag + W_loads
///
/// (+ W_mesh, a ninth quadrature, in a model whose gear sets have meshing
/// losses) can be checked to the integrator's tolerance rather than to a
/// quadrature of samples. The balance is an identity of the equations (each gear set's
/// ports deliver −T_comp·Δω, each clutch −T·ω_slip, each shaft −T·φ̇), so its
/// residual measures integration error alone. The quadratures feed back into
/// nothing; their Jacobian rows are exact.
pub fn derive_audited(topo: &Topology) -> Equations {
    let mut eq = derive(topo);
    let name = format!("{}Audit", eq.name);
    eq.name = name;
    let mut channels: Vec<Vec<Expr>> = vec![Vec::new(); AUDIT_CHANNELS.len()];
    let sym = |eq: &mut Equations, s: Symbol| eq.graph.symbol(s);
    let h = eq.handles.clone();
    // Every term is found through the handles recorded while the equations
    // were built, never by a rebuilt name.
    // Engine.
    if let Some(engine) = h.engine {
        channels[0].push(sym(&mut eq, Symbol::Local(engine.power)));
    }
    // Clutches, brakes and freewheels.
    for p in (h.shift_elements.iter().map(|h| h.power)).chain(h.freewheels.iter().map(|h| h.power))
    {
        channels[1].push(sym(&mut eq, Symbol::Local(p)));
    }
    // Gear-set dampers d·Δω².
    for set in &h.gear_sets {
        let d = sym(&mut eq, Symbol::Param(set.damping));
        let w = sym(&mut eq, Symbol::Local(set.discrepancy));
        let w2 = eq.graph.powi(w, 2);
        channels[2].push(eq.graph.mul(d, w2));
    }
    // Shaft dampers d·φ̇².
    for shaft in &h.shafts {
        let d = sym(&mut eq, Symbol::Param(shaft.damping));
        let w = sym(&mut eq, Symbol::Local(shaft.twist_rate));
        let w2 = eq.graph.powi(w, 2);
        channels[3].push(eq.graph.mul(d, w2));
    }
    // Tires, rolling resistance, drag.
    if let Some(veh) = h.vehicle {
        let v = sym(&mut eq, Symbol::State(veh.velocity));
        for wheel in &h.wheels {
            let w = sym(&mut eq, Symbol::State(wheel.speed));
            let r = sym(&mut eq, Symbol::Param(wheel.radius));
            let fx = sym(&mut eq, Symbol::Local(wheel.forces.0));
            let fr = sym(&mut eq, Symbol::Local(wheel.forces.1));
            let wr = eq.graph.mul(w, r);
            let sl = eq.graph.sub(wr, v);
            channels[4].push(eq.graph.mul(fx, sl));
            channels[5].push(eq.graph.mul(fr, wr));
        }
        let fw = sym(&mut eq, Symbol::Local(veh.air_drag));
        channels[6].push(eq.graph.mul(fw, v));
    }
    // Viscous loads and bearing drag.
    for load in h.loads.iter().chain(&h.bearings) {
        channels[7].push(sym(&mut eq, Symbol::Local(load.power)));
    }
    // Meshing losses: a ninth channel, only in models that have them (so the
    // lossless models keep their eight quadratures).
    let mesh: Vec<usize> = eq
        .handles
        .gear_sets
        .iter()
        .filter_map(|h| h.mesh_loss)
        .collect();
    let mut listed: Vec<(AuditChannel, &str, &str)> = AUDIT_CHANNELS.to_vec();
    if !mesh.is_empty() {
        listed.push((
            AuditChannel::MeshLosses,
            "W_mesh",
            "work lost in the gear meshes (∫P_mesh)",
        ));
        channels.push(
            mesh.into_iter()
                .map(|i| sym(&mut eq, Symbol::Local(i)))
                .collect(),
        );
    }
    // Torque converters: a channel of their own, only where there are any.
    let converters: Vec<usize> = eq.handles.converters.iter().map(|h| h.loss).collect();
    if !converters.is_empty() {
        listed.push((
            AuditChannel::Converter,
            "W_converter",
            "work lost in the torque converters' fluid (∫P_converter)",
        ));
        channels.push(
            converters
                .into_iter()
                .map(|i| sym(&mut eq, Symbol::Local(i)))
                .collect(),
        );
    }
    for (&(channel, state, doc), terms) in listed.iter().zip(channels) {
        let power = eq.graph.sum(&terms);
        let li = eq.locals.len();
        let pname = format!("P_audit{}", &state[1..]);
        eq.locals.push(Local {
            name: pname,
            expr: power,
            unit: "W",
            doc: format!("power of the energy-audit channel: {doc}"),
            section: Section::Audit,
            kind: OutputKind::Power,
        });
        let p = eq.graph.symbol(Symbol::Local(li));
        eq.handles.audit.push((channel, eq.states.len()));
        eq.states.push(StateVar {
            name: state.to_string(),
            display: state.to_string(),
            kind: StateKind::Energy,
            unit: "J",
            doc: doc.to_string(),
        });
        eq.derivatives.push(p);
    }
    eq
}
