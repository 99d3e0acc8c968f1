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

/// The channels a model has only when some element feeds them.
const OPTIONAL_CHANNELS: [(AuditChannel, &str, &str); 2] = [
    (
        AuditChannel::MeshLosses,
        "W_mesh",
        "work lost in the gear meshes (∫P_mesh)",
    ),
    (
        AuditChannel::Converter,
        "W_converter",
        "work lost in the torque converters' fluid (∫P_converter)",
    ),
];

/// [`derive()`](super::derive) plus eight quadrature states that integrate the engine work and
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
    // Every term comes from its kind (`Kind::audit_terms`), found through
    // the handles recorded while the equations were built.
    let mut terms: Vec<(AuditChannel, Expr)> = Vec::new();
    for kind in EQUATION_ORDER {
        terms.extend(kind.audit_terms(&mut eq));
    }
    // The eight base channels always; meshing losses and converters only
    // in models that have them (so the lossless models keep their eight
    // quadratures).
    let listed: Vec<(AuditChannel, &str, &str)> = (AUDIT_CHANNELS.iter())
        .chain(
            OPTIONAL_CHANNELS
                .iter()
                .filter(|c| terms.iter().any(|t| t.0 == c.0)),
        )
        .copied()
        .collect();
    let channels: Vec<Vec<Expr>> = (listed.iter())
        .map(|c| (terms.iter()).filter(|t| t.0 == c.0).map(|t| t.1).collect())
        .collect();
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
