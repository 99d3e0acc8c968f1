//! Power flows from a simulated state (paper Fig. 4), for any model: the
//! power in every branch of the gearbox computed in situ from the element
//! torques and the member speeds of the results (read through their
//! [`Layout`](super::Layout)), then the splitting and merging nodes and
//! circulation loops found by `orrery_compiler::analysis::power_flow`.

use super::plan::{GearTable, RPM};
use super::results::Results;
use super::run::{SimError, model_topology, simulate};
use super::scenario::{Initial, Scenario, Solver};
use orrery_compiler::analysis::powerflow::PortId;
use orrery_compiler::analysis::{PortPower, PowerFlow, power_flow};
use orrery_compiler::elements::Kind;
use orrery_compiler::topology::{Element, Port, Topology};
use orrery_runtime::Model;
use std::collections::BTreeMap;

/// Power of every port at sample k (positive = from the member into the
/// element), with the source and sink ports closing the input and output
/// member balances, and fractions of the power entering the gearbox.
/// `None` if the results have no layout for `topo` (no member speeds or a
/// different number of gear sets or shift elements).
pub fn port_powers_at(topo: &Topology, results: &Results, k: usize) -> Option<Vec<PortPower>> {
    let layout = &results.layout;
    if layout.member_speeds.len() != topo.members.len()
        || layout.gear_sets.len() != topo.gearsets.len()
        || layout.elements.len() + layout.freewheels.len() + layout.converters.len()
            != topo.shift_elements.len()
    {
        return None;
    }
    let value = |c: usize| results.data.get(c).and_then(|col| col.get(k)).copied();
    let speed = |m: usize| value(layout.member_speeds[m].1);
    let mut ports = Vec::new();
    for (g, (set, cols)) in topo.gearsets.iter().zip(&layout.gear_sets).enumerate() {
        let element = Element {
            kind: Kind::GearSet,
            index: g,
        };
        for ((port, &member), &column) in Port::GEAR_SET
            .into_iter()
            .zip(&set.ports)
            .zip(&cols.torques)
        {
            let power = -value(column)? * speed(member)?;
            ports.push(PortPower::at(topo, element, port, power)?);
        }
    }
    // Clutches and brakes, then freewheels (the topology's order); a
    // freewheel's torque column is in its locking frame.
    let torques = (layout.elements.iter().map(|c| (c.torque, 1.0)))
        .chain(layout.freewheels.iter().map(|f| (f.torque, f.lock)));
    for (i, (se, (column, sign))) in topo.shift_elements.iter().zip(torques).enumerate() {
        let element = topo.shift_element_ref(i)?;
        let torque = sign * value(column)?;
        if let Some(from) = se.from {
            ports.push(PortPower::at(
                topo,
                element,
                Port::From,
                torque * speed(from)?,
            )?);
        }
        let to = -torque * speed(se.to)?;
        ports.push(PortPower::at(topo, element, Port::To, to)?);
    }
    // A converter: the pump absorbs T_pump, the turbine delivers T_turbine
    // (the stator's reaction goes to the housing, which does no work).
    let converters =
        (topo.shift_elements.iter().enumerate()).filter(|(_, se)| se.converter().is_some());
    for ((i, se), c) in converters.zip(&layout.converters) {
        let element = topo.shift_element_ref(i)?;
        let pump = value(c.pump_torque)? * speed(se.from?)?;
        ports.push(PortPower::at(topo, element, Port::Pump, pump)?);
        let turbine = -value(c.turbine_torque)? * speed(se.to)?;
        ports.push(PortPower::at(topo, element, Port::Turbine, turbine)?);
    }
    let net = |m: usize| -> f64 {
        ports
            .iter()
            .filter(|p| p.member == m)
            .map(|p| p.power)
            .sum()
    };
    let input_power = net(topo.input);
    let out = *topo.outputs.first()?;
    let load_power = -net(out);
    ports.insert(
        0,
        PortPower::boundary(PortId::Source, topo.input, -input_power),
    );
    ports.push(PortPower::boundary(PortId::Sink, out, load_power));
    for p in &mut ports {
        p.fraction = if input_power != 0.0 {
            p.power / input_power
        } else {
            0.0
        };
    }
    Some(ports)
}

/// The scenario that holds gear `gear` at full throttle for a second from
/// the middle of the engine's speed range (the mean of the first and last
/// speed of its full-load curve): long enough for every transient of the
/// compliant elements to decay.
pub fn steady_gear_scenario(topo: &Topology, gear: &str) -> Result<Scenario, SimError> {
    let name = format!("steady gear {gear}");
    let err = |message: String| SimError::Scenario {
        scenario: name.clone(),
        message,
    };
    let table = GearTable::new(topo);
    let g = table.find(gear).ok_or_else(|| {
        err(format!(
            "unknown gear `{gear}`; the gears table of `{}` has {}",
            topo.name,
            table.list()
        ))
    })?;
    if table.ratios[g].is_none() {
        return Err(err(format!("gear `{gear}` has no ratio")));
    }
    let curve = &topo
        .engine
        .as_ref()
        .ok_or_else(|| {
            err(format!(
                "model `{}` has no engine to hold the gear at full throttle",
                topo.name
            ))
        })?
        .curve;
    let (lo, hi) = (
        curve.first().map_or(0.0, |p| p.0),
        curve.last().map_or(0.0, |p| p.0),
    );
    let w_in = 0.5 * (lo + hi);
    Ok(Scenario {
        name: name.clone(),
        description: format!("full throttle held in gear {gear}"),
        duration: 1.0,
        sample_interval: 1e-3,
        solver: Solver::default(),
        initial: Initial {
            engaged: None,
            engaged_pressure_bar: 20.0,
            input_rpm: Some(w_in / RPM),
            output_rpm: None,
            vehicle_kmh: None,
            gear: Some(gear.to_string()),
        },
        throttle: vec![[0.0, 1.0]],
        pressure: BTreeMap::new(),
        inputs: BTreeMap::new(),
        controller: None,
        metrics: Default::default(),
    })
}

/// The power flow of gear `gear` of `model` from a simulated steady state
/// (the last sample of [`steady_gear_scenario`]); ports below 0.1 % of the
/// input power are left out of the graph.
pub fn steady_state_power_flow<M: Model>(model: &M, gear: &str) -> Result<PowerFlow, SimError> {
    let topo = model_topology(model)?;
    let scenario = steady_gear_scenario(&topo, gear)?;
    let results = simulate(model, &scenario, &mut |_| {})?;
    let last = results.len().saturating_sub(1);
    let ports = port_powers_at(&topo, &results, last).ok_or_else(|| SimError::Scenario {
        scenario: scenario.name.clone(),
        message: "the results lack element torques".into(),
    })?;
    Ok(power_flow(&topo, &ports, 1e-3))
}
