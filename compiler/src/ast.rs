//! The syntax tree of a `.gear` declaration, as parsed (names unresolved).
//!
//! Every node keeps the spans of its tokens so that the checker can point at
//! them. Numbers are already evaluated (constant arithmetic is folded by the
//! parser) but keep the span of the expression they came from. See the DSL
//! reference in the crate docs for the surface syntax.

use proc_macro2::Span;
use syn::Ident;

/// A numeric value in the declaration, with the span it was written at.
#[derive(Clone, Copy, Debug)]
pub struct Number {
    /// The value, in SI units (the DSL is SI throughout, except where a key
    /// says otherwise, like `rpm` in an engine curve).
    pub value: f64,
    /// Where it was written.
    pub span: Span,
}

/// A whole model: one `model Name;` header and its items.
#[derive(Clone, Debug)]
pub struct Model {
    /// Doc comments on the header; carried onto the generated model struct.
    pub docs: Vec<String>,
    /// Visibility of the generated items (`pub model X;` → `pub`).
    pub vis: syn::Visibility,
    /// The model's name; the generated struct and module are named after it.
    pub name: Ident,
    /// Rotating members, in declaration order (this is their state order).
    pub members: Vec<Member>,
    /// Epicyclic gear sets.
    pub gearsets: Vec<GearSet>,
    /// Friction materials referenced by shift elements.
    pub frictions: Vec<FrictionMaterial>,
    /// Clutches and brakes.
    pub shift_elements: Vec<ShiftElement>,
    /// One-way clutches.
    pub freewheels: Vec<Freewheel>,
    /// Torque converters.
    pub converters: Vec<Converter>,
    /// Engines (input-torque sources); the checker allows at most one.
    pub engines: Vec<Engine>,
    /// Viscous loads on members (simple test rigs without a vehicle).
    pub loads: Vec<Load>,
    /// Compliant shafts from a member to a wheel (prop shaft + final drive).
    pub shafts: Vec<Shaft>,
    /// Wheels (one per axle) with tires.
    pub wheels: Vec<Wheel>,
    /// The vehicle body; the checker allows at most one.
    pub vehicles: Vec<Vehicle>,
    /// The shift matrix, if declared (the checker allows at most one).
    pub gears: Vec<ShiftMatrix>,
}

/// What a member is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemberRole {
    /// The transmission input (driven by the engine).
    Input,
    /// A transmission output (drives the load side).
    Output,
    /// Any other member.
    Internal,
    /// `fixed member name;`: held to the housing in every gear (a Lepelletier
    /// box's front sun). It is ground for the analyses; in the equations its
    /// speed is the constant 0 and the housing's torque on it is an output.
    Fixed,
}

/// `[input|output] member name { inertia: J }` or `fixed member name;`: a rigid rotating body made of
/// gear-set elements joined together; one balance J·ω̇ = ΣT (system (2)).
#[derive(Clone, Debug)]
pub struct Member {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The member's name (`r#in` is allowed and is called `in`).
    pub name: Ident,
    /// Input, output or internal.
    pub role: MemberRole,
    /// Moment of inertia, kg·m² (`None` for a fixed member, which has none).
    pub inertia: Option<Number>,
    /// Viscous bearing drag to the housing, N·m·s/rad (`bearing: d`).
    pub bearing: Option<Number>,
}

/// Which Willis relation a gear set obeys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GearSetKind {
    /// Sun, carrier with single pinions, ring: ω_a + k·ω_c = (k+1)·ω_b.
    Simple,
    /// Sun, carrier with meshing pinion pairs, ring: ω_a − k·ω_c = (1−k)·ω_b.
    DoublePinion,
}

/// `gearset EG1: simple { sun: a, carrier: b, ring: c, teeth: 46 / 86 }`.
#[derive(Clone, Debug)]
pub struct GearSet {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The set's name (`EG1`).
    pub name: Ident,
    /// Simple or double-pinion.
    pub kind: GearSetKind,
    /// Member carrying the sun gear (element a).
    pub sun: Ident,
    /// Member carrying the planet carrier (element b).
    pub carrier: Ident,
    /// Member carrying the ring gear (element c).
    pub ring: Ident,
    /// Sun tooth count z_a.
    pub teeth_sun: Number,
    /// Ring tooth count z_c; k = z_c / z_a.
    pub teeth_ring: Number,
    /// Torsional stiffness c_b of the compliant element, N·m/rad (eq. (1)).
    pub stiffness: Option<Number>,
    /// Damping d_b of the compliant element, N·m·s/rad (eq. (1)).
    pub damping: Option<Number>,
    /// Basic (stationary-carrier) meshing efficiency η0 in (0, 1]; absent is
    /// lossless.
    pub efficiency: Option<Number>,
    /// Relative power P_th, W, over which the loss switches direction.
    pub loss_band: Option<Number>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `friction name { curve: [slip => mu, ...], sigma0: s0 }`: a wet friction
/// pair's steady friction coefficient μ_fs over |ω_slip| (rad/s) and its LuGre
/// bristle stiffness σ0 (1/rad).
#[derive(Clone, Debug)]
pub struct FrictionMaterial {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The material's name.
    pub name: Ident,
    /// (|ω_slip| in rad/s, μ_fs) points, slip strictly increasing.
    pub curve: Vec<(Number, Number)>,
    /// LuGre stiffness σ0, 1/rad.
    pub sigma0: Number,
    /// Span of the whole declaration.
    pub span: Span,
}

/// Where a shift element acts.
#[derive(Clone, Debug)]
pub enum ShiftKind {
    /// `clutch NAME from X to Y`: ω_slip = ω_X − ω_Y, +T on Y, −T on X.
    Clutch {
        /// The member the slip is measured from.
        from: Ident,
        /// The member the torque acts on positively.
        to: Ident,
    },
    /// `brake NAME on Y`: a clutch from the housing (ω = 0) to Y.
    Brake {
        /// The braked member.
        on: Ident,
    },
}

/// A clutch or brake: LuGre friction link fed by a hydraulic booster.
#[derive(Clone, Debug)]
pub struct ShiftElement {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The element's name (`FC1`).
    pub name: Ident,
    /// Clutch between two members or brake to the housing.
    pub kind: ShiftKind,
    /// Friction material (a `friction` item).
    pub friction: Ident,
    /// Number of friction faces n_f.
    pub plates: Number,
    /// Effective friction radius R_f, m.
    pub radius: Number,
    /// Piston working area A_p, m².
    pub piston: Number,
    /// Return-spring force F_spr, N.
    pub spring: Number,
    /// First-order lag of the pressure behind its command, s (default 0.02).
    pub valve_lag: Option<Number>,
    /// Maximum control pressure, Pa (default 20 bar); sizes σ1.
    pub max_pressure: Option<Number>,
    /// LuGre damping σ1, s/rad; default: critically damped bristle mode.
    pub sigma1: Option<Number>,
    /// Viscous drag of the open element (oil film shear), N·m·s/rad.
    pub drag: Option<Number>,
    /// Slip speed above which the drag falls off, rad/s.
    pub drag_fade: Option<Number>,
    /// Heat capacity of the plate pack, J/K (turns the thermal model on).
    pub heat_capacity: Option<Number>,
    /// Heat transfer to the oil, W/K.
    pub cooling: Option<Number>,
    /// Oil temperature, °C.
    pub oil_temperature: Option<Number>,
    /// Relative change of μ per kelvin above the oil temperature, 1/K.
    pub mu_temperature: Option<Number>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `freewheel NAME on Y { capacity: T }` or `freewheel NAME from X to Y { … }`:
/// a one-way clutch (sprag). It locks against one direction of relative
/// rotation of Y (against X or the housing) and overruns in the other,
/// carrying only its drag torque; no pressure, no command.
#[derive(Clone, Debug)]
pub struct Freewheel {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The element's name (`F1`).
    pub name: Ident,
    /// Between two members (`from X to Y`) or to the housing (`on Y`).
    pub kind: ShiftKind,
    /// Which rotation of Y relative to X (or the housing) it blocks:
    /// `backward` (the default) or `forward`.
    pub locks: Option<Ident>,
    /// Torque it carries at most when locked, N·m.
    pub capacity: Number,
    /// Torque it carries while overrunning, N·m (default 0.5).
    pub drag: Option<Number>,
    /// Stiffness of the locked sprags, N·m/rad (default 1000·capacity).
    pub stiffness: Option<Number>,
    /// Damping of the locked sprags, N·m·s/rad (default: critical).
    pub damping: Option<Number>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `torque_converter NAME from PUMP to TURBINE { torque_factor, torque_ratio }`:
/// a hydrodynamic converter between the engine-side member (pump) and the
/// gearbox-side member (turbine), its stator reacting on the housing.
#[derive(Clone, Debug)]
pub struct Converter {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The element's name (`TC`).
    pub name: Ident,
    /// The pump's member.
    pub pump: Ident,
    /// The turbine's member.
    pub turbine: Ident,
    /// K* = T_pump/ω_pump² over the speed ratio SR = ω_turbine/ω_pump,
    /// N·m/(rad/s)², from SR = 0 to SR = 1 (where it is 0).
    pub torque_factor: Vec<(Number, Number)>,
    /// Torque ratio T_turbine/T_pump over SR, from SR = 0 to SR = 1.
    pub torque_ratio: Vec<(Number, Number)>,
    /// Speed ε, rad/s, below which the speed ratio is regularised
    /// (default 1).
    pub speed_band: Option<Number>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `engine on member { torque: [rpm => N·m, ...] }`: full-load torque curve,
/// scaled by the `throttle` input (0..1).
#[derive(Clone, Debug)]
pub struct Engine {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The member it drives (must be the input member).
    pub member: Ident,
    /// (speed in rpm, torque in N·m) points, speed strictly increasing.
    pub torque: Vec<(Number, Number)>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `load name on member { viscous: d }`: a torque −d·ω on the member.
#[derive(Clone, Debug)]
pub struct Load {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The load's name.
    pub name: Ident,
    /// The member it brakes.
    pub member: Ident,
    /// Viscous coefficient d, N·m·s/rad.
    pub viscous: Number,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `shaft name from member to wheel { stiffness, damping, ratio }`: a compliant
/// prop shaft followed by a final drive of ratio u0:
/// φ̇ = ω_member − u0·ω_wheel, T = c·φ + d·φ̇, −T on the member, +u0·T on the wheel.
#[derive(Clone, Debug)]
pub struct Shaft {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The shaft's name (`shaft_1`): its torque is `T_<name>`.
    pub name: Ident,
    /// The driving member.
    pub from: Ident,
    /// The driven wheel.
    pub to: Ident,
    /// Torsional stiffness c_s, N·m/rad.
    pub stiffness: Number,
    /// Damping d_s, N·m·s/rad.
    pub damping: Number,
    /// Final-drive ratio u0 (default 1).
    pub ratio: Option<Number>,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `wheel name { inertia, radius, rolling, tire: ... }`: the wheels of one
/// axle, J_w·ω̇_w = u0·T_shaft − (R_z·μ_tire + R_z·f_roll)·r.
#[derive(Clone, Debug)]
pub struct Wheel {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The wheel's (axle's) name.
    pub name: Ident,
    /// Inertia of the axle's wheels, kg·m².
    pub inertia: Number,
    /// Rolling radius r, m.
    pub radius: Number,
    /// Rolling-resistance coefficient f_roll.
    pub rolling: Number,
    /// Pacejka magic-formula coefficients B, C, D, E of μ_tire(slip).
    pub tire: TireCurve,
    /// Span of the whole declaration.
    pub span: Span,
}

/// Pacejka "magic formula" μ = D·sin(C·atan(B·s − E·(B·s − atan(B·s)))) of the
/// longitudinal slip s = (ω·r − v)/max(|v|, v_min) — regularised at standstill.
#[derive(Clone, Copy, Debug)]
pub struct TireCurve {
    /// Stiffness factor B.
    pub b: Number,
    /// Shape factor C.
    pub c: Number,
    /// Peak value D.
    pub d: Number,
    /// Curvature factor E.
    pub e: Number,
    /// Speed below which the slip denominator is held, m/s.
    pub v_min: Number,
}

/// `vehicle name { mass, wheelbase, cg_to_front, cg_height, drag, front, rear }`:
/// m·v̇ = Σ R_z,i·μ_tire,i − F_w, with normal loads from the moment balance
/// including longitudinal load transfer.
#[derive(Clone, Debug)]
pub struct Vehicle {
    /// Doc comments.
    pub docs: Vec<String>,
    /// The vehicle's name.
    pub name: Ident,
    /// Mass, kg.
    pub mass: Number,
    /// Wheelbase L, m.
    pub wheelbase: Number,
    /// Distance of the centre of gravity behind the front axle, m.
    pub cg_to_front: Number,
    /// Height of the centre of gravity, m.
    pub cg_height: Number,
    /// Air-drag factor ½·ρ·c_w·A, kg/m (F_w = drag·v²·sign v).
    pub drag: Number,
    /// Front-axle wheel.
    pub front: Ident,
    /// Rear-axle wheel.
    pub rear: Ident,
    /// Span of the whole declaration.
    pub span: Span,
}

/// `gears { R: FC2 FC3 FC4, 1: FC1 FC2 FC4, ... }`.
#[derive(Clone, Debug)]
pub struct ShiftMatrix {
    /// The gears in declaration order.
    pub gears: Vec<Gear>,
    /// Span of the `gears` keyword.
    pub span: Span,
}

/// One row of the shift matrix: a gear name and its engaged elements.
#[derive(Clone, Debug)]
pub struct Gear {
    /// `R`, `1`, `N`, ...
    pub name: String,
    /// Span of the name.
    pub span: Span,
    /// The engaged shift elements.
    pub elements: Vec<Ident>,
}

/// The name of an identifier without a raw prefix: `r#in` → `in`.
pub fn ident_name(ident: &Ident) -> String {
    let s = ident.to_string();
    s.strip_prefix("r#").map(str::to_owned).unwrap_or(s)
}
