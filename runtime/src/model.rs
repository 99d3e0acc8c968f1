//! What a model is, for everything that runs one without knowing it in
//! advance: the simulator, plots, power flow, sweeps, FMU export.
//!
//! Every generated model (a `.gear` file compiled by a build script, a
//! `transmission!` block) implements [`Model`], and so does the interpreted
//! model that the command line builds from a `.gear` file at run time. A
//! consumer reads the layout — which state is which member's speed, which
//! input commands which shift element, which output is its slip — through the
//! typed handles of the [`Description`], never by rebuilding names as
//! strings, and evaluates the equations with explicit inputs through the
//! slice-level methods of [`Model`].
//!
//! `no_std` without `alloc`: generated code holds its description in a
//! `static` with `&'static str` text; an owner that builds models at run time
//! (the interpreter) uses `String` text in the same types, which is why they
//! are generic over the text type `S`.

macro_rules! handle {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);

        impl $name {
            /// The position in its list.
            #[inline]
            pub const fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}

handle!(
    /// A state x_i.
    StateId
);
handle!(
    /// An input u_k.
    InputId
);
handle!(
    /// A named output (every torque, power, slip, friction coefficient, …).
    OutputId
);
handle!(
    /// A parameter (a field of the generated `Params`).
    ParamId
);
handle!(
    /// A member (a rotating body: gear-set elements joined together).
    MemberId
);
handle!(
    /// A shift element (clutch or brake).
    ElementId
);

/// What a state variable is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StateKind {
    /// Angular speed of a member, rad/s.
    MemberSpeed,
    /// Twist ∫Δω dt of a gear set's compliant element, rad.
    GearSetTwist,
    /// LuGre bristle state z of a shift element, rad.
    FrictionState,
    /// Booster pressure of a shift element, Pa.
    Pressure,
    /// Twist of a compliant shaft, rad.
    ShaftTwist,
    /// Angular speed of a wheel, rad/s.
    WheelSpeed,
    /// Vehicle velocity, m/s.
    VehicleSpeed,
    /// An energy-audit quadrature ∫P dt, J.
    Energy,
    /// Temperature rise of a shift element's plate pack above the oil, K.
    Temperature,
}

/// What an input signal is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InputKind {
    /// Engine throttle, 0..1 of the full-load torque.
    Throttle,
    /// Commanded booster pressure of a shift element, Pa.
    PressureCommand(ElementId),
}

/// What a named output is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputKind {
    /// A torque, N·m.
    Torque,
    /// A power, W.
    Power,
    /// A speed or speed discrepancy (slip, Δω, twist rate), rad/s.
    Speed,
    /// A friction coefficient, 1.
    FrictionCoefficient,
    /// A force (clamp force, tire force, …), N.
    Force,
    /// Anything else (rates of internal states, dimensionless slips).
    Other,
}

/// A state, input or output: its name, unit, kind and a one-line description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variable<S, K> {
    /// Identifier (`omega_in`, `p_cmd_FC1`, `T_FC1`): CSV column, FMI name.
    pub name: S,
    /// SI unit.
    pub unit: &'static str,
    /// What it is.
    pub kind: K,
    /// One line for people.
    pub doc: S,
}

/// A parameter with the declaration's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parameter<S> {
    /// Field name (`J_in`, `k_EG1`, `A_FC1`).
    pub name: S,
    /// SI unit.
    pub unit: &'static str,
    /// Value in the declaration.
    pub default: f64,
    /// One line for people.
    pub doc: S,
}

/// How a member takes part in the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemberRole {
    /// The input member (engine side).
    Input,
    /// An output member (load side).
    Output,
    /// Any other member.
    Inner,
    /// Held to the housing in every gear (`fixed member`): its speed state is
    /// identically zero, its inertia parameter enters no equation, and the
    /// torque the housing exerts on it is an output.
    Fixed,
}

/// A member with its speed state and inertia parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member<S> {
    /// Name in the declaration.
    pub name: S,
    /// Input, output or inner.
    pub role: MemberRole,
    /// Its angular speed.
    pub speed: StateId,
    /// Its inertia.
    pub inertia: ParamId,
}

/// Simple (sun, planets, ring) or double-pinion gear set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GearSetKind {
    /// Sun – planet – ring; carrier speed (ω_a + k·ω_c)/(1 + k).
    Simple,
    /// Sun – planet – planet – ring.
    DoublePinion,
}

/// A gear set (three-element differential mechanism, eq. (1)). Ports are in
/// the order sun (a), carrier (b), ring (c).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GearSet<S> {
    /// Name in the declaration.
    pub name: S,
    /// Simple or double-pinion.
    pub kind: GearSetKind,
    /// Members on the sun, carrier and ring.
    pub ports: [MemberId; 3],
    /// Port (0, 1, 2) that carries the compliant element.
    pub compliant_port: u8,
    /// Twist of the compliant element.
    pub twist: StateId,
    /// Ring/sun tooth ratio k.
    pub ratio: ParamId,
    /// Stiffness of the compliant element.
    pub stiffness: ParamId,
    /// Damping of the compliant element.
    pub damping: ParamId,
    /// Speed discrepancy Δω.
    pub discrepancy: OutputId,
    /// Torques the set exerts on its sun, carrier and ring members.
    pub torques: [OutputId; 3],
    /// Powers delivered to the sun, carrier and ring members (T·ω).
    pub powers: [OutputId; 3],
    /// Basic meshing efficiency η0, for a set with losses.
    pub efficiency: Option<ParamId>,
    /// Relative-power band of its loss switch, for a set with losses.
    pub loss_band: Option<ParamId>,
}

/// A set of shift elements (at most 64 in a model), as in a gear's row of
/// the shift matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ElementSet(pub u64);

impl ElementSet {
    /// No element.
    pub const EMPTY: ElementSet = ElementSet(0);

    /// Whether `e` is in the set.
    pub const fn contains(self, e: ElementId) -> bool {
        e.0 < 64 && self.0 & (1 << e.0) != 0
    }

    /// The set with `e` added.
    pub const fn with(self, e: ElementId) -> ElementSet {
        ElementSet(self.0 | (1 << e.0))
    }

    /// Elements in `self` but not in `other`.
    pub const fn minus(self, other: ElementSet) -> ElementSet {
        ElementSet(self.0 & !other.0)
    }

    /// Number of elements.
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The elements, in index order.
    pub fn iter(self) -> impl Iterator<Item = ElementId> {
        (0..64u32)
            .filter(move |i| self.0 & (1 << i) != 0)
            .map(ElementId)
    }
}

/// A run of knots `(x, y)` in [`Description::knots`]: a table such as a
/// friction curve. An index range rather than a slice, so that an owner
/// can keep the elements and the knots in two plain vectors and lend both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Knots {
    /// Index of the first knot.
    pub start: u32,
    /// Number of knots.
    pub len: u32,
}

/// A friction clutch (between two members) or brake (member to housing):
/// booster, pressure lag and LuGre link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftElement<S> {
    /// Name in the declaration.
    pub name: S,
    /// Member on the `from` side; `None` for a brake (the housing).
    pub from: Option<MemberId>,
    /// Member on the `to` side (slip = ω_from − ω_to).
    pub to: MemberId,
    /// Its pressure-command input.
    pub command: InputId,
    /// Its booster pressure.
    pub pressure: StateId,
    /// Its LuGre bristle state.
    pub bristle: StateId,
    /// Slip speed ω_from − ω_to.
    pub slip: OutputId,
    /// Clamp force F_N.
    pub clamp_force: OutputId,
    /// Friction coefficient μ_f.
    pub friction_coefficient: OutputId,
    /// Friction torque (+ on `to`, − on `from`).
    pub torque: OutputId,
    /// Power dissipated, T·ω_slip.
    pub power: OutputId,
    /// Piston area A_p.
    pub piston: ParamId,
    /// Return-spring force F_spr.
    pub spring: ParamId,
    /// Effective friction radius.
    pub radius: ParamId,
    /// Number of friction faces.
    pub faces: ParamId,
    /// LuGre stiffness σ0.
    pub sigma0: ParamId,
    /// Static friction curve μ_fs over |ω_slip| (rad/s ⇒ 1), as declared:
    /// its knots in [`Description::knots`].
    pub friction_curve: Knots,
    /// Plate-pack temperature, °C, for an element with a thermal model.
    pub temperature: Option<OutputId>,
    /// Oil-film drag coefficient d, where declared.
    pub drag: Option<ParamId>,
    /// The drag's fade speed, where declared.
    pub drag_fade: Option<ParamId>,
    /// Heat capacity of the plate pack, for an element with a thermal model.
    pub heat_capacity: Option<ParamId>,
    /// Its heat transfer to the oil, for an element with a thermal model.
    pub cooling: Option<ParamId>,
}

impl<S> ShiftElement<S> {
    /// Whether the element is a brake (to the housing).
    pub fn is_brake(&self) -> bool {
        self.from.is_none()
    }
}

/// A one-way clutch (freewheel): a link like a clutch or brake, but with no
/// command — it locks against one direction of relative rotation and
/// overruns in the other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Freewheel<S> {
    /// Name in the declaration.
    pub name: S,
    /// Member on the `from` side; `None` for the housing.
    pub from: Option<MemberId>,
    /// Member on the `to` side.
    pub to: MemberId,
    /// +1 when it blocks backward rotation of `to` relative to `from`
    /// (locking slip ω_from − ω_to), −1 when it blocks forward rotation.
    pub lock: f64,
    /// Its sprag wind-up state.
    pub windup: StateId,
    /// Slip in the locking frame, lock·(ω_from − ω_to) (negative: overrunning).
    pub slip: OutputId,
    /// Torque in the locking frame (lock·T on `to`, −lock·T on `from`).
    pub torque: OutputId,
    /// Power it absorbs, torque · slip.
    pub power: OutputId,
    /// Sprag stiffness c (the locked torque is c·windup at rest).
    pub stiffness: ParamId,
    /// Capacity.
    pub capacity: ParamId,
}

/// A torque converter between its pump and turbine members, its stator
/// reacting on the housing; in the power path of every gear (no command).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Converter<S> {
    /// Name in the declaration.
    pub name: S,
    /// The pump's member (the engine side).
    pub pump: MemberId,
    /// The turbine's member (the gearbox side).
    pub turbine: MemberId,
    /// Speed ratio ω_turbine/ω_pump (regularised at standstill).
    pub speed_ratio: OutputId,
    /// Torque the pump absorbs (−T on the pump).
    pub pump_torque: OutputId,
    /// Torque the turbine delivers (+T on the turbine).
    pub turbine_torque: OutputId,
    /// The stator's reaction on the housing, turbine − pump torque.
    pub stator_torque: OutputId,
    /// Power lost in the fluid, ≥ 0.
    pub loss: OutputId,
}

/// A row of the shift matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gear<S> {
    /// Name (`R`, `1`, … `9`, or any identifier).
    pub name: S,
    /// The engaged elements.
    pub elements: ElementSet,
}

/// The engine on the input member.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Engine<'a> {
    /// Member it drives.
    pub member: MemberId,
    /// The throttle input.
    pub throttle: InputId,
    /// Its torque (throttle × full-load curve).
    pub torque: OutputId,
    /// Full-load curve as declared (rad/s ⇒ N·m).
    pub curve: &'a [(f64, f64)],
}

/// A viscous test-rig load T = d·ω on a member.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigLoad<S> {
    /// Name in the declaration.
    pub name: S,
    /// Member it brakes.
    pub member: MemberId,
    /// Viscous coefficient d.
    pub viscous: ParamId,
    /// The torque it takes.
    pub torque: OutputId,
}

/// A compliant shaft from an output member through a final drive to a wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shaft<S> {
    /// Name in the declaration.
    pub name: S,
    /// Member it leaves.
    pub from: MemberId,
    /// Index of its wheel in [`Vehicle::wheels`].
    pub wheel: u32,
    /// Its twist.
    pub twist: StateId,
    /// Torsional stiffness.
    pub stiffness: ParamId,
    /// Final-drive ratio (member speed / wheel speed).
    pub ratio: ParamId,
    /// Its torque on the member side.
    pub torque: OutputId,
}

/// A wheel with its tire.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wheel<S> {
    /// Name in the declaration.
    pub name: S,
    /// Its angular speed.
    pub speed: StateId,
    /// Its inertia.
    pub inertia: ParamId,
    /// Rolling radius.
    pub radius: ParamId,
}

/// The vehicle on the load side: shafts, wheels and body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle<'a, S> {
    /// Name in the declaration.
    pub name: S,
    /// Body velocity.
    pub velocity: StateId,
    /// Body mass.
    pub mass: ParamId,
    /// Shafts.
    pub shafts: &'a [Shaft<S>],
    /// Wheels.
    pub wheels: &'a [Wheel<S>],
}

/// Which energy flow an audit quadrature integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AuditChannel {
    /// Work of the engine on the input member.
    Engine,
    /// Dissipated in the clutches and brakes.
    Clutches,
    /// Dissipated in the gear-set dampers.
    GearDampers,
    /// Dissipated in the shaft dampers.
    ShaftDampers,
    /// Dissipated by tire slip.
    TireSlip,
    /// Taken by rolling resistance.
    Rolling,
    /// Taken by air drag.
    Drag,
    /// Taken by viscous rig loads.
    Loads,
    /// Lost in the gear meshes (only in models whose gear sets have an
    /// efficiency).
    MeshLosses,
    /// Lost in the fluid of the torque converters (only in models that
    /// have one).
    Converter,
}

/// An energy-audit quadrature state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Audit {
    /// The channel.
    pub channel: AuditChannel,
    /// Its ∫P dt state.
    pub state: StateId,
}

/// Everything a consumer needs to know about a model's layout.
#[derive(Clone, Copy, Debug)]
pub struct Description<'a, S> {
    /// The model's name (`NineSpeed`, `NineSpeedAudit`).
    pub name: &'a str,
    /// The declaration's source text (what analyses such as statics and
    /// power flow start from).
    pub source: &'a str,
    /// States, in state-vector order.
    pub states: &'a [Variable<S, StateKind>],
    /// Inputs, in input-vector order.
    pub inputs: &'a [Variable<S, InputKind>],
    /// Named outputs, in output order.
    pub outputs: &'a [Variable<S, OutputKind>],
    /// Parameters, in parameter order.
    pub params: &'a [Parameter<S>],
    /// Members, in declaration order (their speeds are the first states).
    pub members: &'a [Member<S>],
    /// Gear sets.
    pub gear_sets: &'a [GearSet<S>],
    /// Clutches and brakes.
    pub shift_elements: &'a [ShiftElement<S>],
    /// One-way clutches (they need no command, so the shift matrix's
    /// [`Gear::elements`] leaves them out).
    pub freewheels: &'a [Freewheel<S>],
    /// Torque converters.
    pub converters: &'a [Converter<S>],
    /// The knots of every table a [`Knots`] refers to (friction curves).
    pub knots: &'a [(f64, f64)],
    /// The shift matrix.
    pub gears: &'a [Gear<S>],
    /// The input member.
    pub input_member: MemberId,
    /// The output members.
    pub output_members: &'a [MemberId],
    /// The engine, if declared.
    pub engine: Option<Engine<'a>>,
    /// Viscous rig loads (a test-rig load side).
    pub rig_loads: &'a [RigLoad<S>],
    /// The vehicle, if the load side is one.
    pub vehicle: Option<Vehicle<'a, S>>,
    /// Energy-audit quadratures (empty unless this is an audit variant).
    pub audit: &'a [Audit],
    /// Structural non-zeros (row, column) of ∂f/∂x, row-major.
    pub jacobian_pattern: &'a [(u32, u32)],
}

impl<'a, S: AsRef<str>> Description<'a, S> {
    /// Number of states.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.inputs.len()
    }

    /// The knots of a table (empty if `k` lies outside [`Self::knots`]).
    pub fn knots(&self, k: Knots) -> &'a [(f64, f64)] {
        let start = k.start as usize;
        self.knots.get(start..start + k.len as usize).unwrap_or(&[])
    }

    /// The state called `name`.
    pub fn state(&self, name: &str) -> Option<StateId> {
        position(self.states.iter().map(|v| v.name.as_ref()), name).map(StateId)
    }

    /// The input called `name`.
    pub fn input(&self, name: &str) -> Option<InputId> {
        position(self.inputs.iter().map(|v| v.name.as_ref()), name).map(InputId)
    }

    /// The output called `name`.
    pub fn output(&self, name: &str) -> Option<OutputId> {
        position(self.outputs.iter().map(|v| v.name.as_ref()), name).map(OutputId)
    }

    /// The parameter called `name`.
    pub fn param(&self, name: &str) -> Option<ParamId> {
        position(self.params.iter().map(|v| v.name.as_ref()), name).map(ParamId)
    }

    /// The member called `name`.
    pub fn member(&self, name: &str) -> Option<MemberId> {
        position(self.members.iter().map(|v| v.name.as_ref()), name).map(MemberId)
    }

    /// The shift element called `name`.
    pub fn shift_element(&self, name: &str) -> Option<ElementId> {
        position(self.shift_elements.iter().map(|v| v.name.as_ref()), name).map(ElementId)
    }

    /// The gear called `name`.
    pub fn gear(&self, name: &str) -> Option<&'a Gear<S>> {
        self.gears.iter().find(|g| g.name.as_ref() == name)
    }

    /// The audit quadrature of `channel`, if this is an audit variant.
    pub fn audit_state(&self, channel: AuditChannel) -> Option<StateId> {
        self.audit
            .iter()
            .find(|a| a.channel == channel)
            .map(|a| a.state)
    }

    /// The states of `kind`, in state order.
    pub fn states_of(&self, kind: StateKind) -> impl Iterator<Item = StateId> + '_ {
        self.states
            .iter()
            .enumerate()
            .filter(move |(_, v)| v.kind == kind)
            .map(|(i, _)| StateId(i as u32))
    }
}

/// What the value of a parameter or input must satisfy for the equations to
/// mean what they say: the checks the compiler makes of declared values
/// (each kind's in `compiler/src/elements/<kind>.rs`), for whoever sets a
/// value at run time ([`Model::set_param`] does not check). Derived from a quantity's role in
/// the [`Description`] ([`Description::param_bound`],
/// [`Description::input_bound`]), so generated and interpreted models agree
/// without a table of their own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Bound {
    /// Any finite number (NaN and ±∞ are never accepted).
    Finite,
    /// Finite and ≥ 0: a damping, a spring force, a commanded pressure.
    NonNegative,
    /// Finite and > 0: an inertia, a stiffness, an area, a radius, a mass
    /// (zero or less divides by zero or reverses the physics).
    Positive,
    /// Finite and in [0, 1]: the throttle (a fraction of full load).
    UnitInterval,
    /// Finite and in (0, 1]: an efficiency (0 would divide by zero, above 1
    /// a gear set would make power).
    Efficiency,
}

impl Bound {
    /// Whether `v` satisfies the bound.
    pub fn admits(self, v: f64) -> bool {
        crate::math::is_finite(v)
            && match self {
                Bound::Finite => true,
                Bound::NonNegative => v >= 0.0,
                Bound::Positive => v > 0.0,
                Bound::UnitInterval => (0.0..=1.0).contains(&v),
                Bound::Efficiency => v > 0.0 && v <= 1.0,
            }
    }

    /// The bound in words, for messages: "finite and > 0".
    pub fn requirement(self) -> &'static str {
        match self {
            Bound::Finite => "a finite number",
            Bound::NonNegative => "finite and >= 0",
            Bound::Positive => "finite and > 0",
            Bound::UnitInterval => "finite and in [0, 1]",
            Bound::Efficiency => "finite and in (0, 1]",
        }
    }
}

impl<S> Description<'_, S> {
    /// The bound of parameter `p` by its role: member, wheel and vehicle
    /// inertias and masses, gear-set ratios and stiffnesses, shaft
    /// stiffnesses and ratios, wheel radii and the piston area, friction
    /// radius, face count and LuGre σ0 of a shift element are
    /// [`Bound::Positive`]; gear-set dampings, return-spring forces and
    /// rig-load coefficients [`Bound::NonNegative`]. A parameter the
    /// description has no role for (friction and tire coefficients, valve
    /// lags, regularisation widths, …) is only [`Bound::Finite`]: the
    /// description does not say more about it.
    pub fn param_bound(&self, p: ParamId) -> Bound {
        let positive = self.members.iter().any(|m| m.inertia == p)
            || self
                .gear_sets
                .iter()
                .any(|g| g.ratio == p || g.stiffness == p)
            || self
                .shift_elements
                .iter()
                .any(|e| e.piston == p || e.radius == p || e.faces == p || e.sigma0 == p)
            || self.vehicle.as_ref().is_some_and(|v| {
                v.mass == p
                    || v.shafts.iter().any(|s| s.stiffness == p || s.ratio == p)
                    || v.wheels.iter().any(|w| w.inertia == p || w.radius == p)
            });
        if self.gear_sets.iter().any(|g| g.efficiency == Some(p)) {
            return Bound::Efficiency;
        }
        let positive = positive
            || self.gear_sets.iter().any(|g| g.loss_band == Some(p))
            || self
                .shift_elements
                .iter()
                .any(|e| e.drag_fade == Some(p) || e.heat_capacity == Some(p));
        if positive {
            return Bound::Positive;
        }
        let non_negative = self.gear_sets.iter().any(|g| g.damping == p)
            || self
                .shift_elements
                .iter()
                .any(|e| e.spring == p || e.drag == Some(p) || e.cooling == Some(p))
            || self.rig_loads.iter().any(|l| l.viscous == p);
        if non_negative {
            Bound::NonNegative
        } else {
            Bound::Finite
        }
    }

    /// The bound of input `k` by its kind: the throttle is a fraction of
    /// full load ([`Bound::UnitInterval`]), a commanded booster pressure is
    /// not negative ([`Bound::NonNegative`]). Inputs outside the
    /// description are [`Bound::Finite`].
    pub fn input_bound(&self, k: InputId) -> Bound {
        match self.inputs.get(k.index()).map(|v| v.kind) {
            Some(InputKind::Throttle) => Bound::UnitInterval,
            Some(InputKind::PressureCommand(_)) => Bound::NonNegative,
            None => Bound::Finite,
        }
    }
}

fn position<'s>(mut names: impl Iterator<Item = &'s str>, name: &str) -> Option<u32> {
    names.position(|n| n == name).map(|i| i as u32)
}

/// A model that can be run without knowing it at compile time.
///
/// The evaluation methods take the inputs u and their rates du/dt
/// explicitly (the consumer owns the input signals) and slices of the
/// model's dimensions: `x`, `dx`, `ft` of length N, `u`, `du` of length M,
/// `jac` of length N·N (dense, row-major, every entry written), `out` of the
/// number of outputs. A slice of another length is a programming error and
/// panics.
pub trait Model {
    /// The text type of the description (`&'static str` for generated
    /// models, `String` for models built at run time).
    type Text: AsRef<str>;

    /// The model's layout.
    fn description(&self) -> Description<'_, Self::Text>;

    /// The current value of parameter `p`.
    fn param(&self, p: ParamId) -> f64;

    /// Sets parameter `p` (no check: the caller validates values).
    fn set_param(&mut self, p: ParamId, value: f64);

    /// ẋ = f(t, x, u).
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], dx: &mut [f64]);

    /// ∂f/∂x, dense row-major, every entry written.
    fn jacobian(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], jac: &mut [f64]);

    /// ∂f/∂x's structural non-zeros only, in the row-major order of the
    /// description's `jacobian_pattern` (`values` exactly that long), for
    /// an integrator factoring along a sparse plan
    /// (`crate::System::jacobian_values`). Returns whether it wrote them;
    /// the default does not (`false`), and the caller uses
    /// [`jacobian`](Self::jacobian).
    fn jacobian_values(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        values: &mut [f64],
    ) -> bool {
        let _ = (t, x, u, du, values);
        false
    }

    /// Row `i` of ∂f/∂x, dense (`row` exactly N long, every entry
    /// written), bit for bit that row of [`jacobian`](Self::jacobian).
    /// Returns whether it wrote it; the default does not (`false`), and the
    /// caller takes the row out of the whole Jacobian.
    ///
    /// Why: a consumer that needs one row at many points (the simulator's
    /// jerk column, d(ẋ_v)/dt = ∂f_v/∂x·ẋ + ∂f_v/∂t, at every sample) should
    /// not pay for all N rows where a model can evaluate one alone — an
    /// interpreted model's Jacobian tape costs several times the generated
    /// Jacobian, a one-row tape a small part of it.
    #[allow(clippy::too_many_arguments)]
    fn jacobian_row(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        i: usize,
        row: &mut [f64],
    ) -> bool {
        let _ = (t, x, u, du, i, row);
        false
    }

    /// ∂f/∂t = Σ_k ∂f/∂u_k · du_k/dt.
    fn dfdt(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], ft: &mut [f64]);

    /// [`rhs`](Self::rhs), [`jacobian_values`](Self::jacobian_values) and
    /// [`dfdt`](Self::dfdt) in one evaluation with their common
    /// subexpressions computed once (`crate::System::rhs_jacobian_dfdt`),
    /// bit for bit the separate results. Returns whether it wrote them; the
    /// default does not (`false`).
    #[allow(clippy::too_many_arguments)]
    fn rhs_jacobian_dfdt(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        du: &[f64],
        dx: &mut [f64],
        values: &mut [f64],
        ft: &mut [f64],
    ) -> bool {
        let _ = (t, x, u, du, dx, values, ft);
        false
    }

    /// Every named output at (t, x, u).
    fn outputs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], out: &mut [f64]);

    /// The compiler's sparse LU plan of the Jacobian pattern, with its
    /// straight-line code (`crate::sparse::Compiled`), if the model carries
    /// one: generated models return their `LU_PLAN`. A simulator plans a
    /// model without one itself from the description's pattern (the same
    /// planner, so the same tape, interpreted: bit-identical results).
    fn lu_plan(&self) -> Option<crate::LuPlan<'static>> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn description<'a>(knots: &'a [(f64, f64)]) -> Description<'a, &'static str> {
        Description {
            name: "M",
            source: "",
            states: &[],
            inputs: &[],
            outputs: &[],
            params: &[],
            members: &[],
            gear_sets: &[],
            shift_elements: &[],
            freewheels: &[],
            converters: &[],
            knots,
            gears: &[],
            input_member: MemberId(0),
            output_members: &[],
            engine: None,
            rig_loads: &[],
            vehicle: None,
            audit: &[],
            jacobian_pattern: &[],
        }
    }

    #[test]
    fn knots_are_the_named_run_or_nothing() {
        let knots = [(0.0, 0.1), (2.0, 0.12), (20.0, 0.125), (0.0, 1.0)];
        let d = description(&knots);
        assert_eq!(d.knots(Knots { start: 1, len: 2 }), &knots[1..3]);
        assert!(d.knots(Knots { start: 3, len: 2 }).is_empty());
        assert!(d.knots(Knots { start: 9, len: 0 }).is_empty());
    }

    #[test]
    fn element_sets_add_remove_and_iterate() {
        let a = ElementSet::EMPTY.with(ElementId(0)).with(ElementId(5));
        let b = ElementSet::EMPTY.with(ElementId(5));
        assert_eq!(a.len(), 2);
        assert!(a.contains(ElementId(5)) && !a.contains(ElementId(1)));
        assert!(!a.contains(ElementId(70)));
        let mut rest = a.minus(b).iter();
        assert_eq!(rest.next(), Some(ElementId(0)));
        assert_eq!(rest.next(), None);
        assert!(b.minus(a).is_empty());
    }

    #[test]
    fn bounds_admit_what_they_say() {
        let nan = f64::NAN;
        let inf = f64::INFINITY;
        for b in [
            Bound::Finite,
            Bound::NonNegative,
            Bound::Positive,
            Bound::UnitInterval,
        ] {
            assert!(!b.admits(nan) && !b.admits(inf) && !b.admits(-inf), "{b:?}");
        }
        assert!(Bound::Finite.admits(-1e300));
        assert!(Bound::NonNegative.admits(0.0) && !Bound::NonNegative.admits(-1e-300));
        assert!(!Bound::Positive.admits(0.0) && Bound::Positive.admits(1e-300));
        assert!(Bound::UnitInterval.admits(0.0) && Bound::UnitInterval.admits(1.0));
        assert!(!Bound::UnitInterval.admits(1.0 + 1e-12) && !Bound::UnitInterval.admits(-0.5));
    }

    #[test]
    fn bounds_follow_the_role_in_the_description() {
        let members = [Member {
            name: "a",
            role: MemberRole::Input,
            speed: StateId(0),
            inertia: ParamId(2),
        }];
        let loads = [RigLoad {
            name: "l",
            member: MemberId(0),
            viscous: ParamId(1),
            torque: OutputId(0),
        }];
        let inputs = [
            Variable {
                name: "p_cmd",
                unit: "Pa",
                kind: InputKind::PressureCommand(ElementId(0)),
                doc: "",
            },
            Variable {
                name: "throttle",
                unit: "1",
                kind: InputKind::Throttle,
                doc: "",
            },
        ];
        let mut d = description(&[]);
        d.members = &members;
        d.rig_loads = &loads;
        d.inputs = &inputs;
        assert_eq!(d.param_bound(ParamId(2)), Bound::Positive);
        assert_eq!(d.param_bound(ParamId(1)), Bound::NonNegative);
        assert_eq!(d.param_bound(ParamId(0)), Bound::Finite);
        assert_eq!(d.input_bound(InputId(0)), Bound::NonNegative);
        assert_eq!(d.input_bound(InputId(1)), Bound::UnitInterval);
        assert_eq!(d.input_bound(InputId(7)), Bound::Finite);
    }
}
