//! The energy audit: [`derive_audited`] adds quadrature states that
//! integrate the engine work and every dissipation channel, so the energy
//! balance of a simulation closes to the integrator's tolerance.

use super::*;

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
