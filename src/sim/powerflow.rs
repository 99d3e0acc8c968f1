//! Power flows from a simulated state (paper Fig. 4): the power in every
//! branch of the gearbox computed in situ from the element torques and the
//! member speeds, then the splitting and merging nodes and circulation loops
//! found by `orrery_compiler::analysis::power_flow`.

use super::results::Results;
use super::run::{SimError, gear_elements, simulate, topology_and_kinds};
use super::scenario::{Initial, Scenario, Solver};
use orrery_compiler::analysis::powerflow::{ENGINE, LOAD};
use orrery_compiler::analysis::{PortPower, PowerFlow, power_flow};
use orrery_compiler::topology::Topology;
use std::collections::BTreeMap;

const PORTS: [&str; 3] = ["sun", "carrier", "ring"];
const LETTERS: [&str; 3] = ["a", "b", "c"];

/// Power of every port at sample k (positive = from the member into the
/// element), with the engine and load ports closing the input and output
/// member balances, and fractions of the power entering the gearbox.
pub fn port_powers_at(topo: &Topology, results: &Results, k: usize) -> Option<Vec<PortPower>> {
    let value = |name: &str| results.column(name).map(|c| c[k]);
    let speed = |m: usize| value(&format!("omega_{}", topo.members[m].name));
    let mut ports = Vec::new();
    for set in &topo.gearsets {
        let sfx = orrery_compiler::equations::gearset_suffix(&set.name);
        for p in 0..3 {
            let torque = value(&format!("T_{}{sfx}", LETTERS[p]))?;
            let member = set.ports[p];
            ports.push((set.name.clone(), PORTS[p], member, -torque * speed(member)?));
        }
    }
    for se in &topo.shift_elements {
        let torque = value(&format!("T_{}", se.name))?;
        if let Some(from) = se.from {
            ports.push((se.name.clone(), "from", from, torque * speed(from)?));
        }
        ports.push((se.name.clone(), "to", se.to, -torque * speed(se.to)?));
    }
    let net = |m: usize| -> f64 { ports.iter().filter(|p| p.2 == m).map(|p| p.3).sum() };
    let input_power = net(topo.input);
    let out = *topo.outputs.first()?;
    let load_power = -net(out);
    ports.insert(0, (ENGINE.to_string(), ENGINE, topo.input, -input_power));
    ports.push((LOAD.to_string(), LOAD, out, load_power));
    Some(
        ports
            .into_iter()
            .map(|(element, port, member, power)| PortPower {
                element,
                port: port.to_string(),
                member,
                power,
                fraction: if input_power != 0.0 {
                    power / input_power
                } else {
                    0.0
                },
            })
            .collect(),
    )
}

/// The scenario that holds gear `gear` at full throttle for a second from
/// an engine speed of 3000 rpm: long enough for every transient of the
/// compliant elements to decay.
pub fn steady_gear_scenario(topo: &Topology, gear: &str) -> Result<Scenario, SimError> {
    let engaged = gear_elements(topo, gear).ok_or_else(|| SimError::Scenario {
        scenario: format!("steady gear {gear}"),
        message: format!(
            "unknown gear `{gear}`; the shift matrix has {}",
            topo.gears
                .iter()
                .map(|g| g.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })?;
    let kin = orrery_compiler::analysis::kinematics(topo, &engaged);
    let ratio = kin.ratio.ok_or_else(|| SimError::Scenario {
        scenario: format!("steady gear {gear}"),
        message: format!("gear `{gear}` has no ratio"),
    })?;
    // Vehicle speed for 3000 rpm at the engine (final drive 3.07, r 0.37 m).
    let w_in = 3000.0 * std::f64::consts::PI / 30.0;
    let v = (w_in / ratio / 3.07 * 0.37).abs();
    let names: Vec<String> = engaged
        .iter()
        .map(|&e| topo.shift_elements[e].name.clone())
        .collect();
    Ok(Scenario {
        name: format!("steady gear {gear}"),
        description: format!("full throttle held in gear {gear}"),
        duration: 1.0,
        sample_interval: 1e-3,
        solver: Solver::default(),
        initial: Initial {
            engaged: names,
            engaged_pressure_bar: 20.0,
            engine_rpm: None,
            vehicle_kmh: v * 3.6,
            gear: None,
        },
        throttle: vec![[0.0, 1.0]],
        pressure: BTreeMap::new(),
        controller: None,
    })
}

/// The power flow of gear `gear` from a simulated steady state (the last
/// sample of [`steady_gear_scenario`]); ports below 0.1 % of the input power
/// are left out of the graph.
pub fn steady_state_power_flow(gear: &str) -> Result<PowerFlow, SimError> {
    let (topo, _) = topology_and_kinds();
    let scenario = steady_gear_scenario(&topo, gear)?;
    let results = simulate(&scenario, &mut |_| {})?;
    let last = results.len().saturating_sub(1);
    let ports = port_powers_at(&topo, &results, last).ok_or_else(|| SimError::Scenario {
        scenario: scenario.name.clone(),
        message: "the results lack element torques".into(),
    })?;
    Ok(power_flow(&topo, &ports, 1e-3))
}
