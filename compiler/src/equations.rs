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
use crate::symbolic::{Expr, ExprGraph, Symbol, Table};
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

/// A member's speed state and inertia parameter.
#[derive(Clone, Copy, Debug)]
pub struct MemberHandles {
    /// State index of ω.
    pub speed: usize,
    /// Parameter index of J.
    pub inertia: usize,
    /// For a fixed member, the local index of the housing's torque on it.
    pub fixed: Option<usize>,
}

/// A gear set's state, parameters and outputs.
#[derive(Clone, Copy, Debug)]
pub struct GearSetHandles {
    /// State index of the twist θ.
    pub twist: usize,
    /// Parameter indices of k, c and d.
    pub ratio: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Damping parameter.
    pub damping: usize,
    /// Local of Δω.
    pub discrepancy: usize,
    /// Locals of the sun, carrier and ring torques.
    pub torques: [usize; 3],
    /// Locals of the sun, carrier and ring powers.
    pub powers: [usize; 3],
    /// Local of the meshing loss power, for a set with losses.
    pub mesh_loss: Option<usize>,
    /// Parameters η0 and P_th, for a set with losses.
    pub losses: Option<(usize, usize)>,
}

/// A clutch's or brake's input, states, parameters and outputs.
#[derive(Clone, Copy, Debug)]
pub struct ShiftHandles {
    /// Local of the drag torque, for an element with drag.
    pub drag: Option<usize>,
    /// State of the temperature rise and local of the pack temperature, for
    /// an element with a thermal model.
    pub temperature: Option<(usize, usize)>,
    /// Parameters of the drag and its fade speed, where declared.
    pub drag_params: (Option<usize>, Option<usize>),
    /// Parameters C and h of the thermal model, where declared.
    pub thermal_params: Option<(usize, usize)>,
    /// Input index of the pressure command.
    pub command: usize,
    /// State index of the booster pressure.
    pub pressure: usize,
    /// State index of the bristle state z.
    pub bristle: usize,
    /// Local of the slip speed.
    pub slip: usize,
    /// Local of the clamp force.
    pub clamp_force: usize,
    /// Local of μ_f.
    pub friction_coefficient: usize,
    /// Local of the friction torque.
    pub torque: usize,
    /// Local of the dissipated power.
    pub power: usize,
    /// Piston-area parameter.
    pub piston: usize,
    /// Return-spring parameter.
    pub spring: usize,
    /// Friction-radius parameter.
    pub radius: usize,
    /// Friction-faces parameter.
    pub faces: usize,
    /// σ0 parameter.
    pub sigma0: usize,
}

/// A freewheel's state, outputs and capacity.
#[derive(Clone, Copy, Debug)]
pub struct FreewheelHandles {
    /// State index of the sprag wind-up z.
    pub windup: usize,
    /// Local of the slip in the locking direction.
    pub slip: usize,
    /// Local of the torque limit g.
    pub limit: usize,
    /// Local of the torque (in the locking frame).
    pub torque: usize,
    /// Local of the power it absorbs, T·ω_lock.
    pub power: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Capacity parameter.
    pub capacity: usize,
}

/// A torque converter's outputs.
#[derive(Clone, Copy, Debug)]
pub struct ConverterHandles {
    /// Local of the speed ratio SR.
    pub speed_ratio: usize,
    /// Local of the torque the pump absorbs.
    pub pump_torque: usize,
    /// Local of the torque the turbine delivers.
    pub turbine_torque: usize,
    /// Local of the stator's reaction (what the housing supplies).
    pub stator_torque: usize,
    /// Local of the power lost in the fluid.
    pub loss: usize,
}

/// The engine's input and output.
#[derive(Clone, Copy, Debug)]
pub struct EngineHandles {
    /// Input index of the throttle.
    pub throttle: usize,
    /// Local of the engine torque.
    pub torque: usize,
    /// Local of the engine power (filled in with the element powers).
    pub power: usize,
}

/// A viscous load's parameter and output.
#[derive(Clone, Copy, Debug)]
pub struct LoadHandles {
    /// Parameter index of d.
    pub viscous: usize,
    /// Local of the torque it takes.
    pub torque: usize,
    /// Local of the power it takes (filled in with the element powers).
    pub power: usize,
}

/// A shaft's state, parameters and torque.
#[derive(Clone, Copy, Debug)]
pub struct ShaftHandles {
    /// State index of the twist φ.
    pub twist: usize,
    /// Stiffness parameter.
    pub stiffness: usize,
    /// Final-drive ratio parameter.
    pub ratio: usize,
    /// Local of the shaft torque.
    pub torque: usize,
    /// Damping parameter.
    pub damping: usize,
    /// Local of the twist rate φ̇.
    pub twist_rate: usize,
}

/// A wheel's state and parameters.
#[derive(Clone, Copy, Debug)]
pub struct WheelHandles {
    /// State index of ω_w.
    pub speed: usize,
    /// Inertia parameter.
    pub inertia: usize,
    /// Rolling-radius parameter.
    pub radius: usize,
    /// Locals of the tire force and the rolling resistance (filled in once
    /// the normal loads are known).
    pub forces: (usize, usize),
}

/// The vehicle body's state and mass.
#[derive(Clone, Copy, Debug)]
pub struct VehicleHandles {
    /// State index of v.
    pub velocity: usize,
    /// Mass parameter.
    pub mass: usize,
    /// Local of the air drag force (filled in with it).
    pub air_drag: usize,
}

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

struct Builder {
    g: ExprGraph,
    states: Vec<StateVar>,
    params: Vec<ParamVar>,
    inputs: Vec<InputVar>,
    locals: Vec<Local>,
    derivatives: Vec<Option<Expr>>,
    /// Local index of every local's symbol expression.
    local_of: std::collections::HashMap<Expr, usize>,
    /// Torque locals that deliver power T·ω to a member (not shift elements).
    powered: Vec<(usize, MemberId)>,
    /// Speed state of each member.
    omega: Vec<Expr>,
    /// Inertia parameter of each member.
    inertia: Vec<Expr>,
    /// Signed torque terms (sign, local) acting on each member, collected in
    /// the paper's order.
    terms: Vec<Vec<(f64, usize)>>,
    /// Indices recorded for the model description.
    h: Handles,
}

impl Builder {
    fn state(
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

    fn param(&mut self, name: String, default: f64, unit: &'static str, doc: String) -> Expr {
        let i = self.params.len();
        self.params.push(ParamVar {
            name,
            default,
            unit,
            doc,
        });
        self.g.symbol(Symbol::Param(i))
    }

    fn input(&mut self, name: String, unit: &'static str, doc: String) -> usize {
        let i = self.inputs.len();
        self.inputs.push(InputVar { name, unit, doc });
        i
    }

    fn local(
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

    fn index_of(&self, local: Expr) -> usize {
        self.local_of[&local]
    }

    /// Index of the parameter a `Symbol::Param` expression stands for.
    fn param_index(&self, p: Expr) -> usize {
        match self.g.as_symbol(p) {
            Some(Symbol::Param(i)) => i,
            _ => unreachable!("param_index of a non-parameter expression"),
        }
    }

    fn c(&mut self, v: f64) -> Expr {
        self.g.constant(v)
    }
}

/// The short index the paper uses for a gear set's port torques: `EG2` → `2`
/// (so its torques are `T_a2`, `T_b2`, `T_c2`); other names are kept whole
/// (`T_a_front`).
pub fn gearset_suffix(name: &str) -> String {
    let digits: String = name
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    let prefix_len = name.len() - digits.len();
    if !digits.is_empty()
        && prefix_len > 0
        && name[..prefix_len].chars().all(|c| c.is_ascii_alphabetic())
    {
        digits.chars().rev().collect()
    } else {
        format!("_{name}")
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
    members(&mut b, topo);
    let (throttle_input, pressure_inputs) = inputs(&mut b, topo);
    engine(&mut b, topo, throttle_input);
    gear_sets(&mut b, topo);
    shift_elements(&mut b, topo, &pressure_inputs);
    freewheels(&mut b, topo);
    converters(&mut b, topo);
    loads(&mut b, topo);
    load_side(&mut b, topo);
    balances_and_powers(b, topo, throttle_input)
}

/// Member speeds (the first states, in system (2) order) and inertias.
///
/// A fixed member keeps its state and parameter so that every table indexed
/// by member (states, `Description::members`, the analyses) stays aligned, but
/// the equations read its speed as the constant 0: its state's derivative is 0
/// and nothing depends on it, so it is ground whatever its initial value, and
/// its inertia (a placeholder of 1 kg·m²) enters no equation.
fn members(b: &mut Builder, topo: &Topology) {
    for m in &topo.members {
        let fixed = m.role == MemberRole::Fixed;
        let (speed, w) = b.state(
            format!("omega_{}", m.name),
            format!("ω_{}", m.name),
            StateKind::MemberSpeed,
            "rad/s",
            if fixed {
                format!("angular speed of fixed member `{}` (always 0)", m.name)
            } else {
                format!("angular speed of member `{}`", m.name)
            },
        );
        b.omega.push(if fixed { b.g.constant(0.0) } else { w });
        let j = if fixed {
            b.param(
                format!("J_{}", m.name),
                1.0,
                "kg·m²",
                format!(
                    "inertia of fixed member `{}`: enters no equation (the member does not turn)",
                    m.name
                ),
            )
        } else {
            b.param(
                format!("J_{}", m.name),
                m.inertia,
                "kg·m²",
                format!("inertia of member `{}`", m.name),
            )
        };
        b.inertia.push(j);
        let inertia = b.param_index(j);
        b.h.members.push(MemberHandles {
            speed,
            inertia,
            fixed: None,
        });
    }

    b.terms = vec![Vec::new(); topo.members.len()];
}

/// The inputs: the throttle (if there is an engine), then one commanded
/// pressure per shift element. Returns their indices.
fn inputs(b: &mut Builder, topo: &Topology) -> (Option<usize>, Vec<usize>) {
    let throttle_input = topo.engine.as_ref().map(|_| {
        b.input(
            "throttle".into(),
            "1",
            "engine throttle, 0..1 of the full-load torque".into(),
        )
    });
    let pressure_inputs: Vec<usize> = topo
        .shift_elements
        .iter()
        .filter(|s| s.hydraulic().is_some())
        .map(|s| {
            b.input(
                format!("p_cmd_{}", s.name),
                "Pa",
                format!("commanded booster pressure of `{}`", s.name),
            )
        })
        .collect();

    (throttle_input, pressure_inputs)
}

/// The engine torque on the input member: throttle × full-load curve.
fn engine(b: &mut Builder, topo: &Topology, throttle_input: Option<usize>) {
    if let (Some(engine), Some(ui)) = (&topo.engine, throttle_input) {
        let xs: Vec<f64> = engine.curve.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = engine.curve.iter().map(|p| p.1).collect();
        let table = b.g.add_table(Table::new("T_full", xs, ys));
        let w = b.omega[engine.member];
        let full = b.g.table(table, w);
        let throttle = b.g.symbol(Symbol::Input(ui));
        let t = b.g.mul(throttle, full);
        let name = format!("T_{}", topo.members[engine.member].name);
        let local = b.local(
            name,
            t,
            "N·m",
            "engine torque: throttle × full-load curve".into(),
            Section::Engine,
        );
        let idx = b.index_of(local);
        b.h.engine = Some(EngineHandles {
            throttle: ui,
            torque: idx,
            power: usize::MAX,
        });
        b.terms[engine.member].push((1.0, idx));
        b.powered.push((idx, engine.member));
    }
}

/// Eq. (1) for every gear set: discrepancy, compliant torque, port torques.
fn gear_sets(b: &mut Builder, topo: &Topology) {
    for set in &topo.gearsets {
        let sfx = gearset_suffix(&set.name);
        let (theta_i, theta) = b.state(
            format!("theta_{}", set.name),
            format!("θ_{}", set.name),
            StateKind::GearSetTwist,
            "rad",
            format!("twist ∫Δω dt of the compliant element of `{}`", set.name),
        );
        let k = b.param(
            format!("k_{}", set.name),
            set.k,
            "1",
            format!("ring/sun tooth ratio of `{}`", set.name),
        );
        let c = b.param(
            format!("c_{}", set.name),
            set.stiffness,
            "N·m/rad",
            format!("stiffness of the compliant element of `{}`", set.name),
        );
        let d = b.param(
            format!("d_{}", set.name),
            set.damping,
            "N·m·s/rad",
            format!("damping of the compliant element of `{}`", set.name),
        );
        let one = b.c(1.0);
        let [wa, wb, wc] = set.ports.map(|m| b.omega[m]);
        // Symbolic discrepancy coefficients (see GearSetData::discrepancy_coefficients).
        let (n, comp) = match set.kind {
            crate::ast::GearSetKind::Simple => {
                let kp1 = b.g.add(k, one);
                let na = b.g.div(one, kp1);
                let nc = b.g.div(k, kp1);
                let nb = b.c(-1.0);
                ([na, nb, nc], 1usize)
            }
            crate::ast::GearSetKind::DoublePinion => {
                let na = b.g.div(one, k);
                let km1 = b.g.sub(k, one);
                let nb = b.g.div(km1, k);
                let nc = b.c(-1.0);
                ([na, nb, nc], 2usize)
            }
        };
        let ta = b.g.mul(n[0], wa);
        let tb = b.g.mul(n[1], wb);
        let tc = b.g.mul(n[2], wc);
        let dw = b.g.sum(&[ta, tb, tc]);
        let dw = b.local(
            format!("dw_{}", set.name),
            dw,
            "rad/s",
            format!("speed discrepancy Δω of `{}`, eq. (1)", set.name),
            Section::GearSets,
        );
        b.derivatives[theta_i] = Some(dw);
        let ct = b.g.mul(c, theta);
        let dd = b.g.mul(d, dw);
        let tcomp = b.g.add(ct, dd);
        let discrepancy = b.index_of(dw);
        let letters = ["a", "b", "c"];
        let comp_name = format!("T_{}{}", letters[comp], sfx);
        let tcomp = b.local(
            comp_name,
            tcomp,
            "N·m",
            format!("torque of the compliant element of `{}`", set.name),
            Section::GearSets,
        );
        // Torque coefficients: the discrepancy's, or with meshing losses the
        // lossy ones of GearSetData::torque_coefficients with a smooth factor
        // e = η0^tanh(P_rel/P_th) (P_rel: the power entering the set at its
        // sun in the carrier's frame, from the lossless sun torque
        // −n_a·T_comp; positive when the sun drives).
        let (coefficients, mesh) = match set.losses {
            None => (n, None),
            Some(losses) => {
                let eta = b.param(
                    format!("eta0_{}", set.name),
                    losses.efficiency,
                    "1",
                    format!(
                        "basic (stationary-carrier) meshing efficiency of `{}`",
                        set.name
                    ),
                );
                let band = b.param(
                    format!("P_th_{}", set.name),
                    losses.band,
                    "W",
                    format!(
                        "relative-power band of the meshing-loss switch of `{}`",
                        set.name
                    ),
                );
                let rel_speed = b.g.sub(wa, wb);
                let p = b.g.product(&[n[0], tcomp, rel_speed]);
                let p_rel = b.local(
                    format!("P_rel_{}", set.name),
                    p,
                    "W",
                    format!(
                        "power entering `{}` at its sun in the carrier's frame (lossless)",
                        set.name
                    ),
                    Section::GearSets,
                );
                let x = b.g.div(p_rel, band);
                let s = b.g.tanh(x);
                let ln_eta = b.g.ln(eta);
                let exponent = b.g.mul(s, ln_eta);
                let e = b.g.exp(exponent);
                let e = b.local(
                    format!("e_mesh_{}", set.name),
                    e,
                    "1",
                    format!(
                        "meshing factor of `{}`: η0 when its sun drives, 1/η0 when driven",
                        set.name
                    ),
                    Section::GearSets,
                );
                let ek = b.g.mul(e, k);
                let lossy = match set.kind {
                    crate::ast::GearSetKind::Simple => {
                        let den = b.g.add(one, ek);
                        let na = b.g.div(one, den);
                        let nc = b.g.div(ek, den);
                        [na, n[1], nc]
                    }
                    crate::ast::GearSetKind::DoublePinion => {
                        let na = b.g.div(one, ek);
                        let nb = b.g.sub(one, na);
                        [na, nb, n[2]]
                    }
                };
                let params = (b.param_index(eta), b.param_index(band));
                (lossy, Some(params))
            }
        };
        let mut torques = [0; 3];
        for port in 0..3 {
            let idx = if port == comp {
                b.index_of(tcomp)
            } else {
                let neg = b.g.neg(coefficients[port]);
                let t = b.g.mul(neg, tcomp);
                let what = ["sun", "carrier", "ring"][port];
                let l = b.local(
                    format!("T_{}{}", letters[port], sfx),
                    t,
                    "N·m",
                    format!("torque of `{}` on its {what} member", set.name),
                    Section::GearSets,
                );
                b.index_of(l)
            };
            torques[port] = idx;
            b.terms[set.ports[port]].push((1.0, idx));
            b.powered.push((idx, set.ports[port]));
        }
        // The loss: what the members put into the set, −ΣT·ω, less what its
        // spring stores and its damper takes, T_comp·Δω (the lossless set's
        // net power is exactly −T_comp·Δω).
        let mesh_loss = mesh.map(|_| {
            let omegas = [wa, wb, wc];
            let mut flows = Vec::with_capacity(4);
            for port in 0..3 {
                let t = b.g.symbol(Symbol::Local(torques[port]));
                flows.push(b.g.mul(t, omegas[port]));
            }
            flows.push(b.g.mul(tcomp, dw));
            let delivered = b.g.sum(&flows);
            let loss = b.g.neg(delivered);
            let l = b.local(
                format!("P_mesh_{}", set.name),
                loss,
                "W",
                format!("meshing loss power of `{}`", set.name),
                Section::GearSets,
            );
            b.index_of(l)
        });
        b.h.gear_sets.push(GearSetHandles {
            mesh_loss,
            losses: mesh,
            twist: theta_i,
            ratio: b.param_index(k),
            stiffness: b.param_index(c),
            damping: b.param_index(d),
            discrepancy,
            torques,
            // Filled in with the element powers.
            powers: [usize::MAX; 3],
        });
    }
}

/// Booster, pressure lag and LuGre link of every clutch and brake.
fn shift_elements(b: &mut Builder, topo: &Topology, pressure_inputs: &[usize]) {
    let friction_tables: Vec<_> = topo
        .frictions
        .iter()
        .map(|fr| {
            let xs: Vec<f64> = fr.curve.iter().map(|q| q.0).collect();
            let ys: Vec<f64> = fr.curve.iter().map(|q| q.1).collect();
            b.g.add_table(Table::new(format!("mu_{}", fr.name), xs, ys))
        })
        .collect();
    // The hydraulic elements come first in the topology, so `ei` is also
    // the index of their pressure input.
    for (ei, se) in topo.shift_elements.iter().enumerate() {
        let Some(hy) = se.hydraulic() else {
            continue;
        };
        let fr = &topo.frictions[hy.friction];
        let (z_i, z) = b.state(
            format!("z_{}", se.name),
            format!("z_{}", se.name),
            StateKind::FrictionState,
            "rad",
            format!("LuGre bristle state of `{}`", se.name),
        );
        let (p_i, p) = b.state(
            format!("p_{}", se.name),
            format!("p_{}", se.name),
            StateKind::Pressure,
            "Pa",
            format!("booster pressure of `{}`", se.name),
        );
        let sigma0 = b.param(
            format!("sigma0_{}", se.name),
            fr.sigma0,
            "1/rad",
            format!("LuGre stiffness of `{}`", se.name),
        );
        let sigma1 = b.param(
            format!("sigma1_{}", se.name),
            hy.sigma1,
            "s/rad",
            format!("LuGre damping of `{}`", se.name),
        );
        let area = b.param(
            format!("A_{}", se.name),
            hy.piston,
            "m²",
            format!("piston area of `{}`", se.name),
        );
        let spring = b.param(
            format!("F_spr_{}", se.name),
            hy.spring,
            "N",
            format!("return-spring force of `{}`", se.name),
        );
        let radius = b.param(
            format!("R_{}", se.name),
            hy.radius,
            "m",
            format!("effective friction radius of `{}`", se.name),
        );
        let plates = b.param(
            format!("n_{}", se.name),
            hy.plates,
            "1",
            format!("friction faces of `{}`", se.name),
        );
        let tau = b.param(
            format!("tau_{}", se.name),
            hy.valve_lag,
            "s",
            format!("valve lag of `{}`", se.name),
        );
        // Pressure lag: ṗ = (p_cmd − p)/τ.
        let pcmd = b.g.symbol(Symbol::Input(pressure_inputs[ei]));
        let dp = b.g.sub(pcmd, p);
        let dp = b.g.div(dp, tau);
        b.derivatives[p_i] = Some(dp);
        // Booster: F_N = max(p·A_p − F_spr, 0).
        let pa = b.g.mul(p, area);
        let fnet = b.g.sub(pa, spring);
        let zero = b.c(0.0);
        let fn_ = b.g.max(fnet, zero);
        let fn_ = b.local(
            format!("F_N_{}", se.name),
            fn_,
            "N",
            format!("clamp force of `{}`", se.name),
            Section::Friction,
        );
        // Slip ω_from − ω_to (housing = 0).
        let w_to = b.omega[se.to];
        let slip = match se.from {
            Some(from) => b.g.sub(b.omega[from], w_to),
            None => b.g.neg(w_to),
        };
        let slip = b.local(
            format!("slip_{}", se.name),
            slip,
            "rad/s",
            format!("slip speed of `{}`", se.name),
            Section::Friction,
        );
        let table = friction_tables[hy.friction];
        let aslip = b.g.abs(slip);
        let mufs = b.g.table(table, aslip);
        // ż = ω_slip − σ0·|ω_slip|/μ_fs·z
        let s0a = b.g.mul(sigma0, aslip);
        let ratio = b.g.div(s0a, mufs);
        let rz = b.g.mul(ratio, z);
        let dz = b.g.sub(slip, rz);
        let dz = b.local(
            format!("dz_{}", se.name),
            dz,
            "rad/s",
            format!("LuGre state rate of `{}`", se.name),
            Section::Friction,
        );
        let dz_i = b.index_of(dz);
        b.locals[dz_i].kind = OutputKind::Other;
        b.derivatives[z_i] = Some(dz);
        // μ_f = σ0·z + σ1·ż
        let s0z = b.g.mul(sigma0, z);
        let s1dz = b.g.mul(sigma1, dz);
        let mu = b.g.add(s0z, s1dz);
        let mu = b.local(
            format!("mu_{}", se.name),
            mu,
            "1",
            format!("friction coefficient of `{}`", se.name),
            Section::Friction,
        );
        let mu_i = b.index_of(mu);
        b.locals[mu_i].kind = OutputKind::FrictionCoefficient;
        // T_FC = F_N·μ_f·R_f·n_f
        let mut t = b.g.product(&[fn_, mu, radius, plates]);
        // The plate pack's temperature rise ΔT (state), optionally scaling
        // the friction torque by exp(α·ΔT).
        let thermal = hy.thermal.map(|th| {
            let (rise_i, rise) = b.state(
                format!("dT_{}", se.name),
                format!("ΔT_{}", se.name),
                StateKind::Temperature,
                "K",
                format!("plate-pack temperature rise of `{}` above the oil", se.name),
            );
            let capacity = b.param(
                format!("C_th_{}", se.name),
                th.capacity,
                "J/K",
                format!("heat capacity of the plate pack of `{}`", se.name),
            );
            let cooling = b.param(
                format!("h_th_{}", se.name),
                th.cooling,
                "W/K",
                format!("heat transfer from `{}` to the oil", se.name),
            );
            let oil = b.param(
                format!("T_oil_{}", se.name),
                th.oil,
                "°C",
                format!("oil temperature around `{}`", se.name),
            );
            if let Some(alpha) = th.mu_slope {
                let alpha = b.param(
                    format!("alpha_mu_{}", se.name),
                    alpha,
                    "1/K",
                    format!("relative change of μ of `{}` per kelvin", se.name),
                );
                let x = b.g.mul(alpha, rise);
                let scale = b.g.exp(x);
                t = b.g.mul(t, scale);
            }
            (rise_i, rise, capacity, cooling, oil)
        });
        // Oil-film drag while slipping: d·ω / (1 + (ω/ω_f)²).
        let mut drag_params = (None, None);
        let drag = hy.drag.map(|drag| {
            let d = b.param(
                format!("d_drag_{}", se.name),
                drag.viscous,
                "N·m·s/rad",
                format!("viscous drag of `{}` while it slips", se.name),
            );
            drag_params.0 = Some(b.param_index(d));
            let mut td = b.g.mul(d, slip);
            if let Some(fade) = drag.fade {
                let wf = b.param(
                    format!("w_fade_{}", se.name),
                    fade,
                    "rad/s",
                    format!("slip speed above which the drag of `{}` falls", se.name),
                );
                drag_params.1 = Some(b.param_index(wf));
                let x = b.g.div(slip, wf);
                let x2 = b.g.powi(x, 2);
                let one = b.c(1.0);
                let den = b.g.add(one, x2);
                td = b.g.div(td, den);
            }
            let td = b.local(
                format!("T_drag_{}", se.name),
                td,
                "N·m",
                format!("oil-film drag torque of `{}`", se.name),
                Section::Friction,
            );
            t = b.g.add(t, td);
            b.index_of(td)
        });
        let t = b.local(
            format!("T_{}", se.name),
            t,
            "N·m",
            format!("friction torque of `{}`", se.name),
            Section::Friction,
        );
        let ti = b.index_of(t);
        // C·dΔT/dt = T·ω_slip − h·ΔT: all the element dissipates heats the
        // pack, the oil takes h·ΔT.
        let thermal_params = thermal
            .map(|(_, _, capacity, cooling, _)| (b.param_index(capacity), b.param_index(cooling)));
        let temperature = thermal.map(|(rise_i, rise, capacity, cooling, oil)| {
            let heat = b.g.mul(t, slip);
            let loss = b.g.mul(cooling, rise);
            let net = b.g.sub(heat, loss);
            b.derivatives[rise_i] = Some(b.g.div(net, capacity));
            let temp = b.g.add(oil, rise);
            let temp = b.local(
                format!("T_pack_{}", se.name),
                temp,
                "°C",
                format!("plate-pack temperature of `{}`", se.name),
                Section::Friction,
            );
            (rise_i, b.index_of(temp))
        });
        b.h.shift_elements.push(ShiftHandles {
            drag,
            temperature,
            drag_params,
            thermal_params,
            command: pressure_inputs[ei],
            pressure: p_i,
            bristle: z_i,
            slip: b.index_of(slip),
            clamp_force: b.index_of(fn_),
            friction_coefficient: mu_i,
            torque: ti,
            // Filled in with the element powers.
            power: usize::MAX,
            piston: b.param_index(area),
            spring: b.param_index(spring),
            radius: b.param_index(radius),
            faces: b.param_index(plates),
            sigma0: b.param_index(sigma0),
        });
        b.terms[se.to].push((1.0, ti));
        if let Some(from) = se.from {
            b.terms[from].push((-1.0, ti));
        }
    }
}

/// One-way clutches ([`crate::topology::Freewheel`]): a LuGre-type link in
/// torque units whose saturation level is the capacity while the sprags are
/// loaded in the locking direction and the overrun drag while they are not.
///
/// ω_lock = s·(ω_from − ω_to) (s = ±1, the locking direction),
/// g = T_drag + (T_cap − T_drag)·½·(1 + tanh(c·z/T_b)),
/// ż = ω_lock − c·|ω_lock|·z/g, T = c·z + d·ż, +s·T on `to`, −s·T on `from`.
///
/// Locked (ω_lock ≈ 0, −T_drag < T < T_cap) it is the spring–damper c, d;
/// slipping in the locking direction it carries T_cap (the sprags' limit);
/// overrunning (ω_lock < 0) z settles at −g/c and it carries −T_drag. There
/// is no switch in the structure: the same ODE in every state, smooth for
/// the Jacobian except where ω_lock = 0 (|·|, as in the clutches' LuGre
/// model, where the term it multiplies vanishes).
fn freewheels(b: &mut Builder, topo: &Topology) {
    for se in &topo.shift_elements {
        let Some(fw) = se.freewheel() else {
            continue;
        };
        let (z_i, z) = b.state(
            format!("z_{}", se.name),
            format!("z_{}", se.name),
            StateKind::FrictionState,
            "rad",
            format!("sprag wind-up of freewheel `{}`", se.name),
        );
        let c = b.param(
            format!("c_{}", se.name),
            fw.stiffness,
            "N·m/rad",
            format!("sprag stiffness of freewheel `{}`", se.name),
        );
        let d = b.param(
            format!("d_{}", se.name),
            fw.damping,
            "N·m·s/rad",
            format!("sprag damping of freewheel `{}`", se.name),
        );
        let cap = b.param(
            format!("T_cap_{}", se.name),
            fw.capacity,
            "N·m",
            format!("capacity of freewheel `{}`", se.name),
        );
        let od = b.param(
            format!("T_od_{}", se.name),
            fw.drag,
            "N·m",
            format!("overrun drag of freewheel `{}`", se.name),
        );
        let band = b.param(
            format!("T_band_{}", se.name),
            fw.band,
            "N·m",
            format!(
                "torque band of the capacity switch of freewheel `{}`",
                se.name
            ),
        );
        let w_to = b.omega[se.to];
        let rel = match se.from {
            Some(from) => b.g.sub(b.omega[from], w_to),
            None => b.g.neg(w_to),
        };
        let slip = if fw.lock > 0.0 { rel } else { b.g.neg(rel) };
        let slip = b.local(
            format!("slip_{}", se.name),
            slip,
            "rad/s",
            format!("slip of freewheel `{}` in its locking direction", se.name),
            Section::Friction,
        );
        let spring = b.g.mul(c, z);
        let x = b.g.div(spring, band);
        let th = b.g.tanh(x);
        let one = b.c(1.0);
        let half = b.c(0.5);
        let on = b.g.add(one, th);
        let on = b.g.mul(half, on);
        let span = b.g.sub(cap, od);
        let extra = b.g.mul(span, on);
        let limit = b.g.add(od, extra);
        let limit = b.local(
            format!("T_lim_{}", se.name),
            limit,
            "N·m",
            format!(
                "torque limit of freewheel `{}`: capacity when loaded, drag when overrunning",
                se.name
            ),
            Section::Friction,
        );
        let aslip = b.g.abs(slip);
        let rate = b.g.mul(c, aslip);
        let rate = b.g.div(rate, limit);
        let rz = b.g.mul(rate, z);
        let dz = b.g.sub(slip, rz);
        let dz = b.local(
            format!("dz_{}", se.name),
            dz,
            "rad/s",
            format!("sprag wind-up rate of freewheel `{}`", se.name),
            Section::Friction,
        );
        let dz_i = b.index_of(dz);
        b.locals[dz_i].kind = OutputKind::Other;
        b.derivatives[z_i] = Some(dz);
        let damper = b.g.mul(d, dz);
        let t = b.g.add(spring, damper);
        let t = b.local(
            format!("T_{}", se.name),
            t,
            "N·m",
            format!(
                "torque of freewheel `{}` (positive: carried in its locking direction)",
                se.name
            ),
            Section::Friction,
        );
        let ti = b.index_of(t);
        b.h.freewheels.push(FreewheelHandles {
            windup: z_i,
            slip: b.index_of(slip),
            limit: b.index_of(limit),
            torque: ti,
            // Filled in with the element powers.
            power: usize::MAX,
            stiffness: b.param_index(c),
            capacity: b.param_index(cap),
        });
        b.terms[se.to].push((fw.lock, ti));
        if let Some(from) = se.from {
            b.terms[from].push((-fw.lock, ti));
        }
    }
}

/// Torque converters ([`crate::topology::Converter`]):
///
/// SR = ω_t·ω_p/(ω_p² + ε²), SR′ = ω_p·ω_t/(ω_t² + ε²) (the reversed ratio),
/// T_d = K*(min(SR, 1))·ω_p·|ω_p| (drive: the pump drives),
/// T_c = K*(min(SR′, 1))·ω_t·|ω_t| (coast: the turbine drives),
/// T_pump = T_d − T_c, T_turbine = TR(min(SR, 1))·T_d − T_c,
/// −T_pump on the pump, +T_turbine on the turbine, and the stator reaction
/// T_turbine − T_pump on the housing. K*(1) = 0, so T_c = 0 while SR < 1
/// and T_d = 0 while SR > 1: one expression for drive and coast, continuous
/// at SR = 1 and without a singularity at standstill.
fn converters(b: &mut Builder, topo: &Topology) {
    for se in &topo.shift_elements {
        let (Some(tc), Some(pump)) = (se.converter(), se.from) else {
            continue;
        };
        let table = |b: &mut Builder, key: &str, points: &[(f64, f64)]| {
            let xs: Vec<f64> = points.iter().map(|q| q.0).collect();
            let ys: Vec<f64> = points.iter().map(|q| q.1).collect();
            b.g.add_table(Table::new(format!("{key}_{}", se.name), xs, ys))
        };
        let factor = table(b, "K", &tc.torque_factor);
        let ratio = table(b, "TR", &tc.torque_ratio);
        let eps = b.param(
            format!("w_band_{}", se.name),
            tc.speed_band,
            "rad/s",
            format!(
                "speed below which the speed ratio of `{}` is regularised",
                se.name
            ),
        );
        let (wp, wt) = (b.omega[pump], b.omega[se.to]);
        let e2 = b.g.powi(eps, 2);
        let cross = b.g.mul(wt, wp);
        let wp2 = b.g.powi(wp, 2);
        let den = b.g.add(wp2, e2);
        let sr = b.g.div(cross, den);
        let sr = b.local(
            format!("SR_{}", se.name),
            sr,
            "1",
            format!("speed ratio turbine/pump of `{}`", se.name),
            Section::Friction,
        );
        let wt2 = b.g.powi(wt, 2);
        let den = b.g.add(wt2, e2);
        let sr_coast = b.g.div(cross, den);
        let one = b.c(1.0);
        let sd = b.g.min(sr, one);
        let sc = b.g.min(sr_coast, one);
        let kd = b.g.table(factor, sd);
        let kc = b.g.table(factor, sc);
        let awp = b.g.abs(wp);
        let awt = b.g.abs(wt);
        let td = b.g.product(&[kd, wp, awp]);
        let tcst = b.g.product(&[kc, wt, awt]);
        let tp = b.g.sub(td, tcst);
        let tp = b.local(
            format!("T_pump_{}", se.name),
            tp,
            "N·m",
            format!("torque the pump of `{}` absorbs", se.name),
            Section::Friction,
        );
        let tr = b.g.table(ratio, sd);
        let trd = b.g.mul(tr, td);
        let tt = b.g.sub(trd, tcst);
        let tt = b.local(
            format!("T_turbine_{}", se.name),
            tt,
            "N·m",
            format!("torque the turbine of `{}` delivers", se.name),
            Section::Friction,
        );
        let ts = b.g.sub(tt, tp);
        let ts = b.local(
            format!("T_stator_{}", se.name),
            ts,
            "N·m",
            format!("stator reaction of `{}` on the housing", se.name),
            Section::Friction,
        );
        let (pi, ti) = (b.index_of(tp), b.index_of(tt));
        b.h.converters.push(ConverterHandles {
            speed_ratio: b.index_of(sr),
            pump_torque: pi,
            turbine_torque: ti,
            stator_torque: b.index_of(ts),
            // Filled in with the element powers.
            loss: usize::MAX,
        });
        b.terms[pump].push((-1.0, pi));
        b.terms[se.to].push((1.0, ti));
    }
}

/// Viscous loads −d·ω, then the bearing drag −d·ω of the members that
/// declare it (a load the member owns; optional, so models without it are
/// untouched).
fn loads(b: &mut Builder, topo: &Topology) {
    for load in &topo.loads {
        let h = viscous(
            b,
            load.member,
            &load.name,
            load.viscous,
            format!("viscous coefficient of load `{}`", load.name),
            format!("torque taken by load `{}`", load.name),
        );
        b.h.loads.push(h);
    }
    for (mi, m) in topo.members.iter().enumerate() {
        let Some(drag) = m.bearing else { continue };
        let h = viscous(
            b,
            mi,
            &format!("bearing_{}", m.name),
            drag,
            format!("bearing drag of member `{}`", m.name),
            format!("torque taken by the bearings of member `{}`", m.name),
        );
        b.h.bearings.push(h);
    }
}

/// A viscous torque −d·ω on `member`: parameter `d_<name>`, local
/// `T_<name>`, its power filled in with the element powers.
fn viscous(
    b: &mut Builder,
    member: MemberId,
    name: &str,
    value: f64,
    param_doc: String,
    torque_doc: String,
) -> LoadHandles {
    let d = b.param(format!("d_{name}"), value, "N·m·s/rad", param_doc);
    let t = b.g.mul(d, b.omega[member]);
    let t = b.local(format!("T_{name}"), t, "N·m", torque_doc, Section::LoadSide);
    let li = b.index_of(t);
    b.terms[member].push((-1.0, li));
    b.powered.push((li, member));
    LoadHandles {
        viscous: b.param_index(d),
        torque: li,
        power: usize::MAX,
    }
}

/// Shafts with final drives, wheels with tires, and the vehicle body.
fn load_side(b: &mut Builder, topo: &Topology) {
    let mut wheel_drive: Vec<Vec<(Expr, Expr)>> = vec![Vec::new(); topo.wheels.len()]; // (u0, T_shaft)
    let mut wheel_omega = Vec::new();
    let mut wheel_states = Vec::new();
    for wheel in &topo.wheels {
        let (wi, w) = b.state(
            format!("omega_{}", wheel.name),
            format!("ω_{}", wheel.name),
            StateKind::WheelSpeed,
            "rad/s",
            format!("angular speed of wheel `{}`", wheel.name),
        );
        wheel_omega.push(w);
        wheel_states.push(wi);
    }
    for shaft in &topo.shafts {
        let (phi_i, phi) = b.state(
            format!("phi_{}", shaft.name),
            format!("φ_{}", shaft.name),
            StateKind::ShaftTwist,
            "rad",
            format!("twist of shaft `{}`", shaft.name),
        );
        let c = b.param(
            format!("c_{}", shaft.name),
            shaft.stiffness,
            "N·m/rad",
            format!("stiffness of shaft `{}`", shaft.name),
        );
        let d = b.param(
            format!("d_{}", shaft.name),
            shaft.damping,
            "N·m·s/rad",
            format!("damping of shaft `{}`", shaft.name),
        );
        let u0 = b.param(
            format!("u0_{}", shaft.name),
            shaft.ratio,
            "1",
            format!("final-drive ratio behind shaft `{}`", shaft.name),
        );
        let uw = b.g.mul(u0, wheel_omega[shaft.to]);
        let dphi = b.g.sub(b.omega[shaft.from], uw);
        let dphi = b.local(
            format!("dphi_{}", shaft.name),
            dphi,
            "rad/s",
            format!("twist rate of shaft `{}`", shaft.name),
            Section::LoadSide,
        );
        b.derivatives[phi_i] = Some(dphi);
        let cp = b.g.mul(c, phi);
        let dd = b.g.mul(d, dphi);
        let t = b.g.add(cp, dd);
        let t = b.local(
            format!("T_{}", shaft.name),
            t,
            "N·m",
            format!("torque in shaft `{}`", shaft.name),
            Section::LoadSide,
        );
        let li = b.index_of(t);
        b.h.shafts.push(ShaftHandles {
            twist: phi_i,
            stiffness: b.param_index(c),
            ratio: b.param_index(u0),
            torque: li,
            damping: b.param_index(d),
            twist_rate: b.index_of(dphi),
        });
        b.terms[shaft.from].push((-1.0, li));
        b.powered.push((li, shaft.from));
        wheel_drive[shaft.to].push((u0, t));
    }
    if let Some(veh) = &topo.vehicle {
        let (v_i, v) = b.state(
            format!("v_{}", veh.name),
            format!("v_{}", veh.name),
            StateKind::VehicleSpeed,
            "m/s",
            "vehicle velocity".into(),
        );
        let m = b.param(
            format!("m_{}", veh.name),
            veh.mass,
            "kg",
            "vehicle mass".into(),
        );
        b.h.vehicle = Some(VehicleHandles {
            velocity: v_i,
            mass: b.param_index(m),
            air_drag: usize::MAX,
        });
        let l = b.param(
            format!("L_{}", veh.name),
            veh.wheelbase,
            "m",
            "wheelbase".into(),
        );
        let a = b.param(
            format!("a_{}", veh.name),
            veh.cg_to_front,
            "m",
            "centre of gravity behind the front axle".into(),
        );
        let h = b.param(
            format!("h_{}", veh.name),
            veh.cg_height,
            "m",
            "height of the centre of gravity".into(),
        );
        let drag = b.param(
            format!("k_drag_{}", veh.name),
            veh.drag,
            "kg/m",
            "air drag factor ½·ρ·c_w·A".into(),
        );
        // Tire adhesion per axle (magic formula of the longitudinal slip).
        let mut mu_tire = Vec::new();
        let mut radius = Vec::new();
        let mut rolling = Vec::new();
        for (wi, wheel) in topo.wheels.iter().enumerate() {
            let r = b.param(
                format!("r_{}", wheel.name),
                wheel.radius,
                "m",
                format!("rolling radius of `{}`", wheel.name),
            );
            let f = b.param(
                format!("f_roll_{}", wheel.name),
                wheel.rolling,
                "1",
                format!("rolling-resistance coefficient of `{}`", wheel.name),
            );
            let [tb, tc, td, te, tv] = wheel.tire;
            let pb = b.param(
                format!("B_{}", wheel.name),
                tb,
                "1",
                format!("tire stiffness factor of `{}`", wheel.name),
            );
            let pc = b.param(
                format!("C_{}", wheel.name),
                tc,
                "1",
                format!("tire shape factor of `{}`", wheel.name),
            );
            let pd = b.param(
                format!("D_{}", wheel.name),
                td,
                "1",
                format!("tire peak adhesion of `{}`", wheel.name),
            );
            let pe = b.param(
                format!("E_{}", wheel.name),
                te,
                "1",
                format!("tire curvature factor of `{}`", wheel.name),
            );
            let pv = b.param(
                format!("v_min_{}", wheel.name),
                tv,
                "m/s",
                format!("slip regularisation speed of `{}`", wheel.name),
            );
            let wr = b.g.mul(wheel_omega[wi], r);
            let num = b.g.sub(wr, v);
            let av = b.g.abs(v);
            let den = b.g.max(av, pv);
            let s = b.g.div(num, den);
            let s = b.local(
                format!("s_{}", wheel.name),
                s,
                "1",
                format!("longitudinal tire slip of `{}`", wheel.name),
                Section::LoadSide,
            );
            let bs = b.g.mul(pb, s);
            let at = b.g.atan(bs);
            let inner = b.g.sub(bs, at);
            let ei = b.g.mul(pe, inner);
            let arg = b.g.sub(bs, ei);
            let at2 = b.g.atan(arg);
            let cat = b.g.mul(pc, at2);
            let sn = b.g.sin(cat);
            let mu = b.g.mul(pd, sn);
            let mu = b.local(
                format!("mu_tire_{}", wheel.name),
                mu,
                "1",
                format!("tire adhesion coefficient of `{}`", wheel.name),
                Section::LoadSide,
            );
            let mu_i = b.index_of(mu);
            b.locals[mu_i].kind = OutputKind::FrictionCoefficient;
            mu_tire.push(mu);
            radius.push(r);
            rolling.push((f, pv));
        }
        let (fi, ri) = (veh.front, veh.rear);
        let g0 = b.c(GRAVITY);
        // Drag F_w = k·v·|v|.
        let av = b.g.abs(v);
        let fw = b.g.product(&[drag, v, av]);
        let fw = b.local(
            format!("F_w_{}", veh.name),
            fw,
            "N",
            "air drag force".into(),
            Section::LoadSide,
        );
        let fw_i = b.index_of(fw);
        if let Some(vh) = b.h.vehicle.as_mut() {
            vh.air_drag = fw_i;
        }
        // Closed-form solution of the load-transfer loop:
        // v̇ = [g·(b·μ1 + a·μ2)/L − F_w/m] / (1 + h·(μ1 − μ2)/L), b = L − a.
        let bb = b.g.sub(l, a);
        let t1 = b.g.mul(bb, mu_tire[fi]);
        let t2 = b.g.mul(a, mu_tire[ri]);
        let s12 = b.g.add(t1, t2);
        let gs = b.g.mul(g0, s12);
        let gsl = b.g.div(gs, l);
        let fwm = b.g.div(fw, m);
        let num = b.g.sub(gsl, fwm);
        let dmu = b.g.sub(mu_tire[fi], mu_tire[ri]);
        let hd = b.g.mul(h, dmu);
        let hdl = b.g.div(hd, l);
        let one = b.c(1.0);
        let den = b.g.add(one, hdl);
        let acc = b.g.div(num, den);
        let acc = b.local(
            format!("a_x_{}", veh.name),
            acc,
            "m/s²",
            "vehicle acceleration".into(),
            Section::LoadSide,
        );
        b.derivatives[v_i] = Some(acc);
        // Normal loads R_z1 = m·(g·b − a_x·h)/L, R_z2 = m·(g·a + a_x·h)/L.
        let gb = b.g.mul(g0, bb);
        let ah = b.g.mul(acc, h);
        let n1 = b.g.sub(gb, ah);
        let ga = b.g.mul(g0, a);
        let n2 = b.g.add(ga, ah);
        let n1 = b.g.mul(m, n1);
        let n2 = b.g.mul(m, n2);
        let rz1 = b.g.div(n1, l);
        let rz2 = b.g.div(n2, l);
        let mut rz = vec![rz1; topo.wheels.len()];
        rz[fi] = b.local(
            format!("R_z_{}", topo.wheels[fi].name),
            rz1,
            "N",
            "normal load of the front axle".into(),
            Section::LoadSide,
        );
        rz[ri] = b.local(
            format!("R_z_{}", topo.wheels[ri].name),
            rz2,
            "N",
            "normal load of the rear axle".into(),
            Section::LoadSide,
        );
        // Wheels: J_w·ω̇_w = Σ u0·T_shaft − (R_z·μ_tire + R_z·f_roll·tanh(ω·r/v_min))·r.
        for (wi, wheel) in topo.wheels.iter().enumerate() {
            let jw = b.param(
                format!("J_{}", wheel.name),
                wheel.inertia,
                "kg·m²",
                format!("inertia of wheel `{}`", wheel.name),
            );
            b.h.wheels.push(WheelHandles {
                speed: wheel_states[wi],
                inertia: b.param_index(jw),
                radius: b.param_index(radius[wi]),
                forces: (usize::MAX, usize::MAX),
            });
            let fx = b.g.mul(rz[wi], mu_tire[wi]);
            let fx = b.local(
                format!("F_x_{}", wheel.name),
                fx,
                "N",
                format!("tire force of `{}`", wheel.name),
                Section::LoadSide,
            );
            let (f, pv) = rolling[wi];
            let wr = b.g.mul(wheel_omega[wi], radius[wi]);
            let q = b.g.div(wr, pv);
            let th = b.g.tanh(q);
            let froll = b.g.product(&[rz[wi], f, th]);
            let froll = b.local(
                format!("F_roll_{}", wheel.name),
                froll,
                "N",
                format!(
                    "rolling resistance of `{}` (regularised at standstill)",
                    wheel.name
                ),
                Section::LoadSide,
            );
            let forces = (b.index_of(fx), b.index_of(froll));
            if let Some(w) = b.h.wheels.last_mut() {
                w.forces = forces;
            }
            let mut drive = Vec::new();
            for &(u0, t) in &wheel_drive[wi] {
                drive.push(b.g.mul(u0, t));
            }
            let drive = b.g.sum(&drive);
            let fsum = b.g.add(fx, froll);
            let resist = b.g.mul(fsum, radius[wi]);
            let net = b.g.sub(drive, resist);
            let dw = b.g.div(net, jw);
            b.derivatives[wheel_states[wi]] = Some(dw);
        }
    }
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
