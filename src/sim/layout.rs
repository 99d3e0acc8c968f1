//! What the simulator reads from a model's [`Description`], copied out once
//! into plain indices (so the run does not hold the description's borrow),
//! and the check that the description and the topology compiled from its
//! declaration agree.

use orrery_compiler::topology::Topology;
use orrery_runtime::model::{
    AuditChannel, Description, InputKind, MemberRole, OutputKind, ParamId, StateKind,
};

/// A shift element's indices.
#[derive(Clone, Debug)]
pub(crate) struct ElementInfo {
    pub name: String,
    pub from: Option<usize>,
    pub to: usize,
    pub command: usize,
    pub pressure: usize,
    pub bristle: usize,
    pub slip: usize,
    pub clamp_force: usize,
    pub mu: usize,
    pub torque: usize,
    pub power: usize,
    pub temperature: Option<usize>,
    pub piston: ParamId,
    pub spring: ParamId,
    pub radius: ParamId,
    pub faces: ParamId,
    pub sigma0: ParamId,
    pub curve: Vec<(f64, f64)>,
}

/// A freewheel's indices.
#[derive(Clone, Debug)]
pub(crate) struct FreewheelInfo {
    pub name: String,
    pub from: Option<usize>,
    pub to: usize,
    pub lock: f64,
    pub windup: usize,
    pub slip: usize,
    pub torque: usize,
    pub stiffness: ParamId,
}

/// A torque converter's indices.
#[derive(Clone, Debug)]
pub(crate) struct ConverterInfo {
    pub name: String,
    pub pump: usize,
    pub turbine: usize,
    pub pump_torque: usize,
    pub turbine_torque: usize,
}

/// A gear set's indices.
#[derive(Clone, Debug)]
pub(crate) struct GearSetInfo {
    pub name: String,
    pub ports: [usize; 3],
    pub compliant: usize,
    pub twist: usize,
    pub stiffness: ParamId,
    pub torques: [usize; 3],
    pub powers: [usize; 3],
}

/// A shaft's indices.
#[derive(Clone, Debug)]
pub(crate) struct ShaftInfo {
    pub from: usize,
    pub wheel: usize,
    pub twist: usize,
    pub stiffness: ParamId,
    pub ratio: ParamId,
}

/// A wheel's indices.
#[derive(Clone, Debug)]
pub(crate) struct WheelInfo {
    pub speed: usize,
    pub inertia: ParamId,
    pub radius: ParamId,
}

/// The vehicle's indices.
#[derive(Clone, Debug)]
pub(crate) struct VehicleInfo {
    pub velocity: usize,
    pub mass: ParamId,
    pub shafts: Vec<ShaftInfo>,
    pub wheels: Vec<WheelInfo>,
}

/// Everything the simulator needs of a model, by index.
#[derive(Clone, Debug)]
pub(crate) struct Info {
    pub name: String,
    pub source: String,
    pub states: Vec<(String, &'static str, StateKind)>,
    pub inputs: Vec<(String, &'static str, InputKind)>,
    pub outputs: Vec<(String, &'static str, OutputKind)>,
    /// (name, speed state, inertia, role)
    pub members: Vec<(String, usize, ParamId, MemberRole)>,
    pub input_member: usize,
    pub output_member: usize,
    /// The clutches and brakes (what has a command).
    pub elements: Vec<ElementInfo>,
    /// The freewheels; in the topology they follow the clutches and
    /// brakes, so topology shift element `elements.len() + i` is freewheel i.
    pub freewheels: Vec<FreewheelInfo>,
    /// The torque converters (last in the topology, after the freewheels).
    pub converters: Vec<ConverterInfo>,
    pub gear_sets: Vec<GearSetInfo>,
    /// (throttle input, engine torque output)
    pub engine: Option<(usize, usize)>,
    pub vehicle: Option<VehicleInfo>,
    pub audit: Vec<(AuditChannel, usize)>,
    /// (name, elements)
    pub gears: Vec<(String, Vec<usize>)>,
}

impl Info {
    /// Copies the description out.
    pub fn new<S: AsRef<str>>(d: &Description<'_, S>) -> Result<Info, String> {
        let s = |x: &S| x.as_ref().to_string();
        let output_member = d
            .output_members
            .first()
            .ok_or_else(|| format!("model `{}` has no output member", d.name))?
            .index();
        Ok(Info {
            name: d.name.to_string(),
            source: d.source.to_string(),
            states: d
                .states
                .iter()
                .map(|v| (s(&v.name), v.unit, v.kind))
                .collect(),
            inputs: d
                .inputs
                .iter()
                .map(|v| (s(&v.name), v.unit, v.kind))
                .collect(),
            outputs: d
                .outputs
                .iter()
                .map(|v| (s(&v.name), v.unit, v.kind))
                .collect(),
            members: d
                .members
                .iter()
                .map(|m| (s(&m.name), m.speed.index(), m.inertia, m.role))
                .collect(),
            input_member: d.input_member.index(),
            output_member,
            elements: d
                .shift_elements
                .iter()
                .map(|e| ElementInfo {
                    name: s(&e.name),
                    from: e.from.map(|m| m.index()),
                    to: e.to.index(),
                    command: e.command.index(),
                    pressure: e.pressure.index(),
                    bristle: e.bristle.index(),
                    slip: e.slip.index(),
                    clamp_force: e.clamp_force.index(),
                    mu: e.friction_coefficient.index(),
                    torque: e.torque.index(),
                    power: e.power.index(),
                    temperature: e.temperature.map(|o| o.index()),
                    piston: e.piston,
                    spring: e.spring,
                    radius: e.radius,
                    faces: e.faces,
                    sigma0: e.sigma0,
                    curve: d.knots(e.friction_curve).to_vec(),
                })
                .collect(),
            freewheels: d
                .freewheels
                .iter()
                .map(|f| FreewheelInfo {
                    name: s(&f.name),
                    from: f.from.map(|m| m.index()),
                    to: f.to.index(),
                    lock: f.lock,
                    windup: f.windup.index(),
                    slip: f.slip.index(),
                    torque: f.torque.index(),
                    stiffness: f.stiffness,
                })
                .collect(),
            converters: d
                .converters
                .iter()
                .map(|c| ConverterInfo {
                    name: s(&c.name),
                    pump: c.pump.index(),
                    turbine: c.turbine.index(),
                    pump_torque: c.pump_torque.index(),
                    turbine_torque: c.turbine_torque.index(),
                })
                .collect(),
            gear_sets: d
                .gear_sets
                .iter()
                .map(|g| GearSetInfo {
                    name: s(&g.name),
                    ports: g.ports.map(|m| m.index()),
                    compliant: g.compliant_port as usize,
                    twist: g.twist.index(),
                    stiffness: g.stiffness,
                    torques: g.torques.map(|o| o.index()),
                    powers: g.powers.map(|o| o.index()),
                })
                .collect(),
            engine: d
                .engine
                .as_ref()
                .map(|e| (e.throttle.index(), e.torque.index())),
            vehicle: d.vehicle.as_ref().map(|v| VehicleInfo {
                velocity: v.velocity.index(),
                mass: v.mass,
                shafts: v
                    .shafts
                    .iter()
                    .map(|sh| ShaftInfo {
                        from: sh.from.index(),
                        wheel: sh.wheel as usize,
                        twist: sh.twist.index(),
                        stiffness: sh.stiffness,
                        ratio: sh.ratio,
                    })
                    .collect(),
                wheels: v
                    .wheels
                    .iter()
                    .map(|w| WheelInfo {
                        speed: w.speed.index(),
                        inertia: w.inertia,
                        radius: w.radius,
                    })
                    .collect(),
            }),
            audit: d
                .audit
                .iter()
                .map(|a| (a.channel, a.state.index()))
                .collect(),
            gears: d
                .gears
                .iter()
                .map(|g| (s(&g.name), g.elements.iter().map(|e| e.index()).collect()))
                .collect(),
        })
    }

    /// The throttle input, if the model has one.
    pub fn throttle(&self) -> Option<usize> {
        self.engine
            .map(|e| e.0)
            .or_else(|| self.inputs.iter().position(|i| i.2 == InputKind::Throttle))
    }

    /// The state of member `m`'s speed.
    pub fn speed(&self, m: usize) -> usize {
        self.members[m].1
    }

    /// Whether the description and the topology compiled from its source
    /// describe the same gearbox: members, shift elements, gear sets and
    /// gears by name, in order, with the same connections.
    pub fn check_against(&self, topo: &Topology) -> Result<(), String> {
        let names = |v: Vec<&str>| v.join(", ");
        let dm: Vec<&str> = self.members.iter().map(|m| m.0.as_str()).collect();
        let tm: Vec<&str> = topo.members.iter().map(|m| m.name.as_str()).collect();
        if dm != tm {
            return Err(format!(
                "members {} in the description, {} in its declaration",
                names(dm),
                names(tm)
            ));
        }
        // Clutches and brakes first, then freewheels, then converters: the
        // topology's order.
        let de: Vec<(&str, Option<usize>, usize)> = (self.elements.iter())
            .map(|e| (e.name.as_str(), e.from, e.to))
            .chain(
                self.freewheels
                    .iter()
                    .map(|f| (f.name.as_str(), f.from, f.to)),
            )
            .chain((self.converters.iter()).map(|c| (c.name.as_str(), Some(c.pump), c.turbine)))
            .collect();
        let te: Vec<(&str, Option<usize>, usize)> = topo
            .shift_elements
            .iter()
            .map(|e| (e.name.as_str(), e.from, e.to))
            .collect();
        let hydraulic = |e: &usize| topo.shift_elements[*e].hydraulic().is_some();
        if de != te {
            return Err(format!(
                "shift elements {} in the description, {} in its declaration",
                names(de.iter().map(|e| e.0).collect()),
                names(te.iter().map(|e| e.0).collect())
            ));
        }
        let dg: Vec<&str> = self.gear_sets.iter().map(|g| g.name.as_str()).collect();
        let tg: Vec<&str> = topo.gearsets.iter().map(|g| g.name.as_str()).collect();
        if dg != tg {
            return Err(format!(
                "gear sets {} in the description, {} in its declaration",
                names(dg),
                names(tg)
            ));
        }
        let mut tgears: Vec<(String, Vec<usize>)> = topo
            .gears
            .iter()
            .map(|g| {
                let mut e: Vec<usize> = g.elements.iter().copied().filter(hydraulic).collect();
                e.sort_unstable();
                e.dedup();
                (g.name.clone(), e)
            })
            .collect();
        let mut dgears = self.gears.clone();
        for g in dgears.iter_mut().chain(tgears.iter_mut()) {
            g.1.sort_unstable();
        }
        if dgears != tgears {
            return Err("the gears tables of the description and its declaration differ".into());
        }
        if self.input_member != topo.input || topo.outputs.first() != Some(&self.output_member) {
            return Err(
                "input or output members differ between the description and its declaration".into(),
            );
        }
        Ok(())
    }
}
