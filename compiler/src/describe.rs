//! The model description ([`orrery_runtime::model::Description`]) of a
//! compiled model, built once from the equations and the topology.
//!
//! Both kinds of model read it from here: code generation writes it out as
//! the generated `DESCRIPTION` static, the interpreter
//! ([`crate::interpret::InterpretedModel`]) hands it out borrowed. So the two
//! agree field for field by construction, and no consumer rebuilds a name.

use crate::Compiled;
use crate::ast;
use orrery_runtime::model::{
    Audit, Converter, Description, ElementId, ElementSet, Engine, Freewheel, Gear, GearSet,
    GearSetKind, InputId, InputKind, Knots, Member, MemberId, MemberRole, OutputId, OutputKind,
    ParamId, Parameter, RigLoad, Shaft, ShiftElement, StateId, StateKind, Variable, Vehicle, Wheel,
};

/// A [`Description`] that owns its text and lists (what
/// [`Description<'_, String>`] borrows from).
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedDescription {
    /// The model's name.
    pub name: String,
    /// The declaration's source text.
    pub source: String,
    /// States, in state-vector order.
    pub states: Vec<Variable<String, StateKind>>,
    /// Inputs, in input-vector order.
    pub inputs: Vec<Variable<String, InputKind>>,
    /// Named outputs, in output order.
    pub outputs: Vec<Variable<String, OutputKind>>,
    /// Parameters, in parameter order.
    pub params: Vec<Parameter<String>>,
    /// Members, in declaration order.
    pub members: Vec<Member<String>>,
    /// Gear sets.
    pub gear_sets: Vec<GearSet<String>>,
    /// Clutches and brakes.
    pub shift_elements: Vec<ShiftElement<String>>,
    /// One-way clutches.
    pub freewheels: Vec<Freewheel<String>>,
    /// Torque converters.
    pub converters: Vec<Converter<String>>,
    /// The knots of the elements' friction curves.
    pub knots: Vec<(f64, f64)>,
    /// The shift matrix.
    pub gears: Vec<Gear<String>>,
    /// The input member.
    pub input_member: MemberId,
    /// The output members.
    pub output_members: Vec<MemberId>,
    /// The engine.
    pub engine: Option<OwnedEngine>,
    /// Viscous rig loads.
    pub rig_loads: Vec<RigLoad<String>>,
    /// The vehicle: name, velocity, mass, shafts, wheels.
    pub vehicle: Option<OwnedVehicle>,
    /// Energy-audit quadratures.
    pub audit: Vec<Audit>,
    /// Structural non-zeros of ∂f/∂x, row-major.
    pub jacobian_pattern: Vec<(u32, u32)>,
}

/// The owned parts of an [`Engine`].
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedEngine {
    /// Member it drives.
    pub member: MemberId,
    /// The throttle input.
    pub throttle: InputId,
    /// Its torque output.
    pub torque: OutputId,
    /// Full-load curve (rad/s ⇒ N·m).
    pub curve: Vec<(f64, f64)>,
}

/// The owned parts of a [`Vehicle`].
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedVehicle {
    /// Name in the declaration.
    pub name: String,
    /// Body velocity.
    pub velocity: StateId,
    /// Body mass.
    pub mass: ParamId,
    /// Shafts.
    pub shafts: Vec<Shaft<String>>,
    /// Wheels.
    pub wheels: Vec<Wheel<String>>,
}

impl OwnedDescription {
    /// The description, borrowed.
    pub fn borrow(&self) -> Description<'_, String> {
        Description {
            name: &self.name,
            source: &self.source,
            states: &self.states,
            inputs: &self.inputs,
            outputs: &self.outputs,
            params: &self.params,
            members: &self.members,
            gear_sets: &self.gear_sets,
            shift_elements: &self.shift_elements,
            freewheels: &self.freewheels,
            converters: &self.converters,
            knots: &self.knots,
            gears: &self.gears,
            input_member: self.input_member,
            output_members: &self.output_members,
            engine: self.engine.as_ref().map(|e| Engine {
                member: e.member,
                throttle: e.throttle,
                torque: e.torque,
                curve: &e.curve,
            }),
            rig_loads: &self.rig_loads,
            vehicle: self.vehicle.as_ref().map(|v| Vehicle {
                name: v.name.clone(),
                velocity: v.velocity,
                mass: v.mass,
                shafts: &v.shafts,
                wheels: &v.wheels,
            }),
            audit: &self.audit,
            jacobian_pattern: &self.jacobian_pattern,
        }
    }
}

fn id(i: usize) -> u32 {
    u32::try_from(i).expect("model dimensions fit in u32")
}

/// The description of a compiled model.
pub fn describe(c: &Compiled) -> OwnedDescription {
    let eq = &c.equations;
    let topo = &c.topology;
    let h = &eq.handles;
    let st = |i: usize| StateId(id(i));
    let inp = |i: usize| InputId(id(i));
    let out = |i: usize| OutputId(id(i));
    let par = |i: usize| ParamId(id(i));
    let mem = |i: usize| MemberId(id(i));

    let states = eq
        .states
        .iter()
        .map(|s| Variable {
            name: s.name.clone(),
            unit: s.unit,
            kind: s.kind,
            doc: s.doc.clone(),
        })
        .collect();
    let mut input_kinds: Vec<Option<InputKind>> = vec![None; eq.inputs.len()];
    if let Some(e) = &h.engine {
        input_kinds[e.throttle] = Some(InputKind::Throttle);
    }
    for (ei, se) in h.clutches.iter().enumerate() {
        input_kinds[se.command] = Some(InputKind::PressureCommand(ElementId(id(ei))));
    }
    let inputs = eq
        .inputs
        .iter()
        .zip(input_kinds)
        .map(|(v, kind)| Variable {
            name: v.name.clone(),
            unit: v.unit,
            kind: kind.expect("every input is the throttle or a pressure command"),
            doc: v.doc.clone(),
        })
        .collect();
    let outputs = eq
        .locals
        .iter()
        .map(|l| Variable {
            name: l.name.clone(),
            unit: l.unit,
            kind: l.kind,
            doc: l.doc.clone(),
        })
        .collect();
    let params = eq
        .params
        .iter()
        .map(|p| Parameter {
            name: p.name.clone(),
            unit: p.unit,
            default: p.default,
            doc: p.doc.clone(),
        })
        .collect();
    let members = topo
        .members
        .iter()
        .zip(&h.members)
        .map(|(m, mh)| Member {
            name: m.name.clone(),
            role: match m.role {
                ast::MemberRole::Input => MemberRole::Input,
                ast::MemberRole::Output => MemberRole::Output,
                ast::MemberRole::Internal => MemberRole::Inner,
                ast::MemberRole::Fixed => MemberRole::Fixed,
            },
            speed: st(mh.speed),
            inertia: par(mh.inertia),
        })
        .collect();
    let gear_sets = topo
        .gearsets
        .iter()
        .zip(&h.gear_sets)
        .map(|(g, gh)| GearSet {
            name: g.name.clone(),
            kind: match g.kind {
                ast::GearSetKind::Simple => GearSetKind::Simple,
                ast::GearSetKind::DoublePinion => GearSetKind::DoublePinion,
            },
            ports: g.ports.map(mem),
            compliant_port: g.compliant_port() as u8,
            twist: st(gh.twist),
            ratio: par(gh.ratio),
            stiffness: par(gh.stiffness),
            damping: par(gh.damping),
            discrepancy: out(gh.discrepancy),
            torques: gh.torques.map(out),
            powers: gh.powers.map(out),
            efficiency: gh.losses.map(|(eta, _)| par(eta)),
            loss_band: gh.losses.map(|(_, band)| par(band)),
        })
        .collect();
    // One run of knots per friction material, shared by its elements.
    let mut knots = Vec::new();
    let material: Vec<Knots> = topo
        .frictions
        .iter()
        .map(|f| {
            let k = Knots {
                start: id(knots.len()),
                len: id(f.curve.len()),
            };
            knots.extend_from_slice(&f.curve);
            k
        })
        .collect();
    let shift_elements = topo
        .shift_elements
        .iter()
        .zip(&h.clutches)
        .filter_map(|(s, sh)| s.hydraulic().map(|hy| (s, hy, sh)))
        .map(|(s, hy, sh)| ShiftElement {
            name: s.name.clone(),
            from: s.from.map(mem),
            to: mem(s.to),
            command: inp(sh.command),
            pressure: st(sh.pressure),
            bristle: st(sh.bristle),
            slip: out(sh.slip),
            clamp_force: out(sh.clamp_force),
            friction_coefficient: out(sh.friction_coefficient),
            torque: out(sh.torque),
            power: out(sh.power),
            piston: par(sh.piston),
            spring: par(sh.spring),
            radius: par(sh.radius),
            faces: par(sh.faces),
            sigma0: par(sh.sigma0),
            friction_curve: material[hy.friction],
            temperature: sh.temperature.map(|(_, local)| out(local)),
            drag: sh.drag_params.0.map(par),
            drag_fade: sh.drag_params.1.map(par),
            heat_capacity: sh.thermal_params.map(|(c, _)| par(c)),
            cooling: sh.thermal_params.map(|(_, h)| par(h)),
        })
        .collect();
    let freewheels = topo
        .shift_elements
        .iter()
        .filter_map(|s| s.freewheel().map(|f| (s, f)))
        .zip(&h.freewheels)
        .map(|((s, f), fh)| Freewheel {
            name: s.name.clone(),
            from: s.from.map(mem),
            to: mem(s.to),
            lock: f.lock,
            windup: st(fh.windup),
            slip: out(fh.slip),
            torque: out(fh.torque),
            power: out(fh.power),
            stiffness: par(fh.stiffness),
            capacity: par(fh.capacity),
        })
        .collect();
    let converters = topo
        .shift_elements
        .iter()
        .filter(|s| s.converter().is_some())
        .zip(&h.converters)
        .map(|(s, ch)| Converter {
            name: s.name.clone(),
            pump: mem(s.from.expect("a converter has a pump")),
            turbine: mem(s.to),
            speed_ratio: out(ch.speed_ratio),
            pump_torque: out(ch.pump_torque),
            turbine_torque: out(ch.turbine_torque),
            stator_torque: out(ch.stator_torque),
            loss: out(ch.loss),
        })
        .collect();
    let gears = topo
        .gears
        .iter()
        .map(|g| Gear {
            name: g.name.clone(),
            // A freewheel needs no command: the gear's set is its
            // pressure-fed elements (which come first in the topology).
            elements: g
                .elements
                .iter()
                .filter(|&&e| topo.shift_elements[e].hydraulic().is_some())
                .fold(ElementSet::EMPTY, |set, &e| set.with(ElementId(id(e)))),
        })
        .collect();
    let engine = match (&topo.engine, &h.engine) {
        (Some(e), Some(eh)) => Some(OwnedEngine {
            member: mem(e.member),
            throttle: inp(eh.throttle),
            torque: out(eh.torque),
            curve: e.curve.clone(),
        }),
        _ => None,
    };
    let rig_loads = topo
        .loads
        .iter()
        .zip(&h.loads)
        .map(|(l, lh)| RigLoad {
            name: l.name.clone(),
            member: mem(l.member),
            viscous: par(lh.viscous),
            torque: out(lh.torque),
        })
        .collect();
    let vehicle = match (&topo.vehicle, &h.vehicle) {
        (Some(v), Some(vh)) => Some(OwnedVehicle {
            name: v.name.clone(),
            velocity: st(vh.velocity),
            mass: par(vh.mass),
            shafts: topo
                .shafts
                .iter()
                .zip(&h.shafts)
                .map(|(s, sh)| Shaft {
                    name: s.name.clone(),
                    from: mem(s.from),
                    wheel: id(s.to),
                    twist: st(sh.twist),
                    stiffness: par(sh.stiffness),
                    ratio: par(sh.ratio),
                    torque: out(sh.torque),
                })
                .collect(),
            wheels: topo
                .wheels
                .iter()
                .zip(&h.wheels)
                .map(|(w, wh)| Wheel {
                    name: w.name.clone(),
                    speed: st(wh.speed),
                    inertia: par(wh.inertia),
                    radius: par(wh.radius),
                })
                .collect(),
        }),
        _ => None,
    };
    let audit = h
        .audit
        .iter()
        .map(|&(channel, state)| Audit {
            channel,
            state: st(state),
        })
        .collect();
    let jacobian_pattern = c
        .expanded
        .jacobian
        .iter()
        .map(|&(i, j, _)| (id(i), id(j)))
        .collect();
    OwnedDescription {
        name: eq.name.clone(),
        source: c.source.clone(),
        states,
        inputs,
        outputs,
        params,
        members,
        gear_sets,
        shift_elements,
        knots,
        gears,
        input_member: mem(topo.input),
        output_members: topo.outputs.iter().map(|&m| mem(m)).collect(),
        engine,
        rig_loads,
        freewheels,
        converters,
        vehicle,
        audit,
        jacobian_pattern,
    }
}
