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
//!
//! This file holds the system's types and [`derive()`], which asks every kind
//! ([`crate::elements`]) for its quantities; `builder.rs` is what they write
//! into, `balance.rs` closes the member balances, `expand.rs` inlines and
//! differentiates, `audit.rs` adds the energy quadratures. The physics of
//! each kind is in its own module under `elements/`.

use crate::ast::MemberRole;
pub use crate::elements::clutch::ClutchHandles;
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

mod audit;
mod balance;
mod builder;
mod expand;

pub use audit::{AUDIT_CHANNELS, derive_audited};
use balance::balances_and_powers;
pub(crate) use builder::Builder;
pub use expand::Expanded;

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
    /// Fixed members: the torque the housing exerts on each.
    Fixed,
    /// Element powers.
    Powers,
    /// Energy-audit power channels.
    Audit,
}

impl Section {
    /// Every section in listing order (the order of the variants).
    pub const ALL: [Section; 7] = [
        Section::GearSets,
        Section::Friction,
        Section::Engine,
        Section::LoadSide,
        Section::Fixed,
        Section::Powers,
        Section::Audit,
    ];

    /// The section's heading in the listing.
    pub fn title(self) -> &'static str {
        match self {
            Section::GearSets => "Gear sets (eq. (1))",
            Section::Friction => "Shift elements (booster and LuGre friction)",
            Section::Engine => "Engine",
            Section::LoadSide => "Load side (shafts, wheels, vehicle)",
            Section::Fixed => "Fixed members (torque of the housing)",
            Section::Powers => "Element powers",
            Section::Audit => "Energy audit",
        }
    }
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
    pub clutches: Vec<ClutchHandles>,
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
