//! The resolved model: names replaced by indices, defaults filled in, and the
//! member/element graph on `petgraph`.
//!
//! This is what every later stage reads — kinematics and statics
//! ([`crate::analysis`]), equation assembly ([`crate::equations`]) and code
//! generation. It is built by [`crate::check`] from a parsed [`crate::ast::Model`]
//! only when the declaration has no errors, so every index in here is valid.

use crate::ast::{GearSetKind, MemberRole};
use petgraph::graph::{NodeIndex, UnGraph};
use proc_macro2::Span;

/// Index into [`Topology::members`].
pub type MemberId = usize;

/// A rotating member: one speed state and one balance J·ω̇ = ΣT.
#[derive(Clone, Debug)]
pub struct MemberData {
    /// Name without raw prefix (`in`, `b2`, …).
    pub name: String,
    /// Input, output or internal.
    pub role: MemberRole,
    /// Inertia J, kg·m².
    pub inertia: f64,
    /// Viscous bearing drag d to the housing (−d·ω on the member),
    /// N·m·s/rad, if declared.
    pub bearing: Option<f64>,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

/// A gear set as a three-element differential mechanism with a compliant
/// element (eq. (1)).
#[derive(Clone, Debug)]
pub struct GearSetData {
    /// Name (`EG1`).
    pub name: String,
    /// Simple or double-pinion.
    pub kind: GearSetKind,
    /// The members carrying sun (a), carrier (b) and ring (c), in that order.
    pub ports: [MemberId; 3],
    /// Sun and ring tooth counts.
    pub teeth: (u32, u32),
    /// k = z_ring / z_sun.
    pub k: f64,
    /// Stiffness of the compliant element, N·m/rad.
    pub stiffness: f64,
    /// Damping of the compliant element, N·m·s/rad.
    pub damping: f64,
    /// Meshing losses, when the declaration gives an efficiency.
    pub losses: Option<MeshLosses>,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

/// The viscous drag of a wet clutch's oil film while it slips: the torque
/// d·ω_slip (acting like the friction torque, +T on `to`), or with a fade
/// speed ω_f, d·ω_slip / (1 + (ω_slip/ω_f)²), which peaks at ω_f and falls
/// off above it as the film breaks up. It is there in every state of the
/// element (an engaged element does not slip, so it then carries nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpenDrag {
    /// d, N·m·s/rad.
    pub viscous: f64,
    /// ω_f, rad/s.
    pub fade: Option<f64>,
}

/// A shift element's lumped plate-pack temperature: C·dΔT/dt = P − h·ΔT, with
/// P = T·ω_slip everything the element dissipates (friction and drag) and ΔT
/// the rise above the oil; optionally μ scaled by exp(α·ΔT).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thermal {
    /// C, J/K.
    pub capacity: f64,
    /// h, W/K.
    pub cooling: f64,
    /// T_oil, °C.
    pub oil: f64,
    /// α, 1/K (`None`: μ does not depend on temperature).
    pub mu_slope: Option<f64>,
}

/// Oil temperature of a thermal model without `oil_temperature`, °C.
pub const DEFAULT_OIL_TEMPERATURE: f64 = 80.0;

/// A gear set's meshing losses: the basic efficiency η0 of its sun–ring train
/// with the carrier held, applied in the direction of the power that flows
/// through the train in the carrier's frame (η0 when the sun drives, 1/η0 when
/// it is driven), switched smoothly over a relative-power band P_th so the
/// Jacobian stays continuous — the paper's remedy for a lossless model
/// (meshing losses by an efficiency parameter), without events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshLosses {
    /// Basic efficiency η0 ∈ (0, 1].
    pub efficiency: f64,
    /// Relative-power band P_th, W.
    pub band: f64,
}

/// Default relative-power band of the meshing-loss switch, W: small against
/// the kilowatts a loaded set passes, large enough that the switch is a
/// smooth function at the integrator's step sizes.
pub const DEFAULT_LOSS_BAND: f64 = 10.0;

impl GearSetData {
    /// Coefficients n of the speed discrepancy Δω = n · (ω_a, ω_b, ω_c),
    /// normalised so that the compliant element's coefficient is −1.
    ///
    /// Simple set (eq. (1), carrier compliant): Δω = (ω_a + k·ω_c)/(k+1) − ω_b.
    /// Double-pinion set (ring compliant): Δω = (ω_a + (k−1)·ω_b)/k − ω_c,
    /// from the Willis relation (ω_a − ω_b)/(ω_c − ω_b) = +k.
    ///
    /// The set's torques on its members are T_port = −n_port · T_comp, with
    /// T_comp = c·∫Δω dt + d·Δω; for the simple set this is the paper's
    /// T_a = −T_b/(k+1), T_c = −T_b·k/(k+1). The set's net power
    /// ΣT·ω = −T_comp·Δω is what its spring stores and its damper dissipates.
    pub fn discrepancy_coefficients(&self) -> [f64; 3] {
        let k = self.k;
        match self.kind {
            GearSetKind::Simple => [1.0 / (k + 1.0), -1.0, k / (k + 1.0)],
            GearSetKind::DoublePinion => [1.0 / k, (k - 1.0) / k, -1.0],
        }
    }

    /// Torque coefficients n′ with meshing factor `e` in the sun–ring train:
    /// the set's torques are T_port = −n′_port · T_comp, with T_ring/T_sun
    /// = e · (n_ring/n_sun) (e = 1 lossless, η0 when the sun drives in the
    /// carrier's frame, 1/η0 when it is driven) and T_a + T_b + T_c = 0 (the
    /// set is massless and not held). With e = 1 these are
    /// [`Self::discrepancy_coefficients`].
    ///
    /// Simple (carrier compliant): [1/(1 + e·k), −1, e·k/(1 + e·k)].
    /// Double-pinion (ring compliant): [1/(e·k), 1 − 1/(e·k), −1].
    pub fn torque_coefficients(&self, e: f64) -> [f64; 3] {
        if e == 1.0 {
            return self.discrepancy_coefficients();
        }
        let k = self.k;
        match self.kind {
            GearSetKind::Simple => [1.0 / (1.0 + e * k), -1.0, e * k / (1.0 + e * k)],
            GearSetKind::DoublePinion => [1.0 / (e * k), 1.0 - 1.0 / (e * k), -1.0],
        }
    }

    /// Which port (0 = sun, 1 = carrier, 2 = ring) carries the compliance.
    pub fn compliant_port(&self) -> usize {
        match self.kind {
            GearSetKind::Simple => 1,
            GearSetKind::DoublePinion => 2,
        }
    }
}

/// A friction material: steady friction curve and LuGre stiffness.
#[derive(Clone, Debug)]
pub struct FrictionData {
    /// Name.
    pub name: String,
    /// (|ω_slip| rad/s, μ_fs) points, strictly increasing slip.
    pub curve: Vec<(f64, f64)>,
    /// σ0, 1/rad.
    pub sigma0: f64,
}

/// A shift element: a link between two members (a clutch) or a member and
/// the housing (a brake), slip ω_slip = ω_from − ω_to, +T on `to`, −T on
/// `from`. For the analyses every shift element is the same thing — a rigid
/// link when the gear engages it, nothing when it does not; how it makes its
/// torque is its [`Actuation`].
#[derive(Clone, Debug)]
pub struct ShiftData {
    /// Name (`FC1`).
    pub name: String,
    /// Slip reference member; `None` is the housing (a brake).
    pub from: Option<MemberId>,
    /// The member the torque acts on positively.
    pub to: MemberId,
    /// What makes its torque: a pressure-fed friction pack or a one-way clutch.
    pub actuation: Actuation,
    /// Doc comments.
    pub docs: Vec<String>,
    /// Where it was declared.
    pub span: Span,
}

/// How a shift element makes its torque.
#[derive(Clone, Debug)]
pub enum Actuation {
    /// A wet friction pack clamped by a hydraulic booster (`clutch`, `brake`):
    /// it has a pressure command, and the shift controller decides when it
    /// carries torque.
    Hydraulic(Hydraulic),
    /// A one-way clutch (`freewheel`): no command, the direction of the
    /// torque it would carry decides.
    Freewheel(Freewheel),
    /// A torque converter (`torque_converter`) from its pump (`from`) to its
    /// turbine (`to`): a fluid coupling in the power path of every gear.
    Converter(Converter),
}

/// A hydrodynamic torque converter as a table model over the speed ratio
/// SR = ω_turbine/ω_pump: the pump absorbs T_p = K*(SR)·ω_p·|ω_p|, the
/// turbine delivers T_t = TR(SR)·T_p, the stator's reaction T_t − T_p goes
/// to the housing. K* = T_p/ω_p² (rather than the capacity factor
/// K = ω_p/√T_p) stays finite at SR = 1, where it is 0. In coast (SR > 1)
/// the turbine drives the pump as a fluid coupling with the same K* in
/// the reversed ratio, T = K*(1/SR)·ω_t·|ω_t| and torque ratio 1 (the stator
/// freewheels); both branches are 0 at SR = 1, so the torque is continuous
/// across it without a switch. SR is regularised at standstill,
/// SR = ω_t·ω_p/(ω_p² + ε²).
#[derive(Clone, Debug, PartialEq)]
pub struct Converter {
    /// (SR, K*) points, SR from 0 to 1, K*(1) = 0; N·m/(rad/s)².
    pub torque_factor: Vec<(f64, f64)>,
    /// (SR, TR) points, SR from 0 to 1.
    pub torque_ratio: Vec<(f64, f64)>,
    /// ε, rad/s.
    pub speed_band: f64,
}

/// Default speed below which a converter's speed ratio is regularised, rad/s.
pub const DEFAULT_CONVERTER_SPEED_BAND: f64 = 1.0;

/// A clutch or brake's friction pack and booster (LuGre link, paper
/// eqs. (3)–(5)).
#[derive(Clone, Debug)]
pub struct Hydraulic {
    /// Index into [`Topology::frictions`].
    pub friction: usize,
    /// Friction faces n_f.
    pub plates: f64,
    /// Effective radius R_f, m.
    pub radius: f64,
    /// Piston area A_p, m².
    pub piston: f64,
    /// Return-spring force F_spr, N.
    pub spring: f64,
    /// Pressure lag time constant τ, s.
    pub valve_lag: f64,
    /// Maximum control pressure, Pa.
    pub max_pressure: f64,
    /// LuGre damping σ1, s/rad.
    pub sigma1: f64,
    /// Viscous drag while slipping, if declared.
    pub drag: Option<OpenDrag>,
    /// Lumped plate-pack temperature, if declared.
    pub thermal: Option<Thermal>,
}

/// A one-way clutch as a LuGre-type link without a clamp force: bristle
/// (sprag wind-up) state z, torque T = c·z + d·ż,
/// ż = ω_lock − c·|ω_lock|·z / g(c·z), whose saturation level g is the
/// capacity while the sprags are loaded in the locking direction (c·z > 0)
/// and the overrun drag while they are unloaded — switched smoothly over a
/// torque band, so the element is one smooth ODE in every state: locked it
/// is a stiff spring, overrunning it carries its drag torque. ω_lock is the
/// slip in the locking frame, [`Freewheel::lock`]·(ω_from − ω_to): positive
/// where the element locks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Freewheel {
    /// +1: it blocks backward rotation of `to` relative to `from` (the slip
    /// ω_from − ω_to may not be positive); −1: it blocks forward rotation.
    pub lock: f64,
    /// Capacity T_cap, N·m.
    pub capacity: f64,
    /// Overrun drag T_drag, N·m (> 0).
    pub drag: f64,
    /// Sprag stiffness c, N·m/rad.
    pub stiffness: f64,
    /// Sprag damping d, N·m·s/rad.
    pub damping: f64,
    /// Torque band T_b of the capacity switch, N·m.
    pub band: f64,
}

/// Default overrun drag of a freewheel, N·m.
pub const DEFAULT_FREEWHEEL_DRAG: f64 = 0.5;
/// Default sprag stiffness of a freewheel per N·m of capacity, 1/rad: the
/// full capacity at 1 mrad of wind-up.
pub const DEFAULT_FREEWHEEL_STIFFNESS_PER_CAPACITY: f64 = 1000.0;

impl Freewheel {
    /// The torque band of the capacity switch: the overrunning element's
    /// torque is T_drag + (T_cap − T_drag)·½(1 + tanh(−T_drag/T_b)) ≈
    /// T_drag·(1 + (T_cap/T_drag)·e^(−2·T_drag/T_b)); T_b = T_drag/(½·ln(10⁴·T_cap/T_drag))
    /// keeps the excess below 10⁻⁴·T_drag.
    pub fn default_band(capacity: f64, drag: f64) -> f64 {
        drag / (0.5 * (1e4 * capacity / drag).ln())
    }
}

impl ShiftData {
    /// Whether this element is a brake (acts against the housing).
    pub fn is_brake(&self) -> bool {
        self.from.is_none()
    }

    /// The friction pack and booster of a clutch or brake; `None` for a
    /// freewheel.
    pub fn hydraulic(&self) -> Option<&Hydraulic> {
        match &self.actuation {
            Actuation::Hydraulic(h) => Some(h),
            _ => None,
        }
    }

    /// The one-way clutch data of a freewheel; `None` for the others.
    pub fn freewheel(&self) -> Option<&Freewheel> {
        match &self.actuation {
            Actuation::Freewheel(f) => Some(f),
            _ => None,
        }
    }

    /// The tables of a torque converter; `None` for the others.
    pub fn converter(&self) -> Option<&Converter> {
        match &self.actuation {
            Actuation::Converter(c) => Some(c),
            _ => None,
        }
    }
}

/// The engine: full-load torque over speed, scaled by throttle.
#[derive(Clone, Debug)]
pub struct EngineData {
    /// The driven (input) member.
    pub member: MemberId,
    /// (ω in rad/s, T in N·m), strictly increasing ω (converted from rpm).
    pub curve: Vec<(f64, f64)>,
    /// Doc comments.
    pub docs: Vec<String>,
}

/// A viscous load −d·ω on a member.
#[derive(Clone, Debug)]
pub struct LoadData {
    /// Name.
    pub name: String,
    /// The braked member.
    pub member: MemberId,
    /// d, N·m·s/rad.
    pub viscous: f64,
}

/// A compliant shaft with final drive from a member to a wheel.
#[derive(Clone, Debug)]
pub struct ShaftData {
    /// Name (`shaft_1`).
    pub name: String,
    /// Driving member.
    pub from: MemberId,
    /// Index into [`Topology::wheels`].
    pub to: usize,
    /// c_s, N·m/rad.
    pub stiffness: f64,
    /// d_s, N·m·s/rad.
    pub damping: f64,
    /// Final-drive ratio u0.
    pub ratio: f64,
}

/// The wheels of one axle.
#[derive(Clone, Debug)]
pub struct WheelData {
    /// Name.
    pub name: String,
    /// J_w, kg·m².
    pub inertia: f64,
    /// r, m.
    pub radius: f64,
    /// f_roll.
    pub rolling: f64,
    /// Magic-formula B, C, D, E and the slip regularisation speed v_min.
    pub tire: [f64; 5],
}

/// The vehicle body.
#[derive(Clone, Debug)]
pub struct VehicleData {
    /// Name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Wheelbase L, m.
    pub wheelbase: f64,
    /// CG behind the front axle a, m.
    pub cg_to_front: f64,
    /// CG height h, m.
    pub cg_height: f64,
    /// ½·ρ·c_w·A, kg/m.
    pub drag: f64,
    /// Front wheel index.
    pub front: usize,
    /// Rear wheel index.
    pub rear: usize,
}

/// A gear of the shift matrix.
#[derive(Clone, Debug)]
pub struct GearData {
    /// Gear name (`R`, `1`, …).
    pub name: String,
    /// Indices into [`Topology::shift_elements`].
    pub elements: Vec<usize>,
    /// Where it was declared.
    pub span: Span,
}

/// A node of the member/element graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Node {
    /// The housing (ground), ω = 0.
    Housing,
    /// A member.
    Member(MemberId),
    /// A gear set.
    GearSet(usize),
    /// A clutch or brake.
    Shift(usize),
}

/// An edge: which port of an element touches which member.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// Gear-set port 0 = sun, 1 = carrier, 2 = ring.
    Port(usize),
    /// Shift element's `from` side.
    From,
    /// Shift element's `to` side.
    To,
}

/// The whole resolved model.
#[derive(Clone, Debug)]
pub struct Topology {
    /// Model name.
    pub name: String,
    /// Doc comments of the model.
    pub docs: Vec<String>,
    /// Members in declaration order.
    pub members: Vec<MemberData>,
    /// The input member.
    pub input: MemberId,
    /// The output members.
    pub outputs: Vec<MemberId>,
    /// Gear sets.
    pub gearsets: Vec<GearSetData>,
    /// Friction materials.
    pub frictions: Vec<FrictionData>,
    /// Clutches and brakes, then freewheels, then torque converters (the
    /// hydraulic elements come first, so their indices are those of the
    /// pressure inputs; converters are in every gear and last, so a gear's
    /// elements index the others).
    pub shift_elements: Vec<ShiftData>,
    /// The engine, if any.
    pub engine: Option<EngineData>,
    /// Viscous loads.
    pub loads: Vec<LoadData>,
    /// Shafts.
    pub shafts: Vec<ShaftData>,
    /// Wheels.
    pub wheels: Vec<WheelData>,
    /// The vehicle, if any.
    pub vehicle: Option<VehicleData>,
    /// The shift matrix (empty if none was declared).
    pub gears: Vec<GearData>,
    /// Members, gear sets and shift elements as nodes; ports as edges.
    pub graph: UnGraph<Node, Edge>,
    /// The graph node of each member.
    pub member_nodes: Vec<NodeIndex>,
}

impl Topology {
    /// Index of the member called `name`.
    pub fn member(&self, name: &str) -> Option<MemberId> {
        self.members.iter().position(|m| m.name == name)
    }

    /// The torque converters (indices into [`Self::shift_elements`]): in the
    /// power path of every gear.
    pub fn converters(&self) -> impl Iterator<Item = usize> + '_ {
        (self.shift_elements.iter().enumerate())
            .filter(|(_, s)| s.converter().is_some())
            .map(|(i, _)| i)
    }

    /// Index of the shift element called `name`.
    pub fn shift_element(&self, name: &str) -> Option<usize> {
        self.shift_elements.iter().position(|s| s.name == name)
    }
}
