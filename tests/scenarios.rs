//! The paper's numerical experiment on the generated nine-speed model:
//! take-off (Fig. 2), the 4th → 5th power-on upshift (Fig. 3), the 5th-gear
//! power flows (Fig. 4) and a full-throttle run, asserted on simulated
//! results.

use orrery::compiler::analysis::kinematics;
use orrery::compiler::topology::Topology;
use orrery::models::nine_speed_audit::{self, NineSpeedAudit, Params};
use orrery::sim::powerflow::port_powers_at;
use orrery::sim::run::LOCK_SLIP;
use orrery::sim::{Results, Scenario, simulate};
use std::sync::OnceLock;

/// The generated energy-audit nine-speed model (its inputs come from the
/// scenario, so the type parameter is unused).
fn model() -> NineSpeedAudit<[f64; nine_speed_audit::M]> {
    NineSpeedAudit::new([0.0; nine_speed_audit::M])
}

fn topology() -> Topology {
    orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the built-in model compiles")
        .topology
}

fn gear_elements(topo: &Topology, gear: &str) -> Vec<usize> {
    topo.gears
        .iter()
        .find(|g| g.name == gear)
        .map(|g| g.elements.clone())
        .unwrap_or_else(|| panic!("no gear {gear}"))
}

fn run(name: &str) -> &'static Results {
    static TAKE_OFF: OnceLock<Results> = OnceLock::new();
    static SHIFT: OnceLock<Results> = OnceLock::new();
    static FULL: OnceLock<Results> = OnceLock::new();
    let cell = match name {
        "take-off" => &TAKE_OFF,
        "shift-4-5" => &SHIFT,
        _ => &FULL,
    };
    cell.get_or_init(|| {
        let scenario = Scenario::built_in(name).expect("built-in scenario");
        simulate(&model(), &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
    })
}

fn col<'a>(r: &'a Results, name: &str) -> &'a [f64] {
    r.column(name)
        .unwrap_or_else(|| panic!("no column `{name}`"))
}

fn kinematic_ratio(gear: &str) -> f64 {
    let topo = topology();
    let engaged = gear_elements(&topo, gear);
    kinematics(&topo, &engaged).ratio.unwrap()
}

#[test]
fn take_off_fc1_slips_at_the_friction_plateau_then_locks() {
    let r = run("take-off");
    let lock = r
        .events_of("lock")
        .find(|e| e.subject == "FC1")
        .expect("FC1 locks");
    assert!(
        (0.7..=1.5).contains(&lock.t),
        "FC1 locks at {} s, expected 0.7–1.5 s",
        lock.t
    );
    let (t, slip, mu) = (r.time(), col(r, "slip_FC1"), col(r, "mu_FC1"));
    let slipping: Vec<usize> = (0..r.len())
        .filter(|&k| t[k] < lock.t && slip[k].abs() >= LOCK_SLIP)
        .collect();
    let at_plateau = slipping.iter().filter(|&&k| mu[k].abs() >= 0.12).count();
    let share = at_plateau as f64 / slipping.len() as f64;
    eprintln!(
        "take-off: FC1 locks at {:.3} s, |μ| ≥ 0.12 for {:.1} % of the slip, μ at the end {:.4}",
        lock.t,
        100.0 * share,
        mu[r.len() - 1]
    );
    assert!(
        share >= 0.70,
        "|μ_FC1| ≥ 0.12 for {:.0} % of the slipping time",
        100.0 * share
    );
    // After locking, the pressure rises to 20 bar and the friction coefficient
    // drops well below the plateau.
    let p = col(r, "p_FC1");
    let end = r.len() - 1;
    assert!(
        (p[end] - 20e5).abs() < 0.01e5,
        "p_FC1 at the end: {} Pa",
        p[end]
    );
    assert!(mu[end].abs() < 0.06, "|μ_FC1| at the end: {}", mu[end]);
    assert!(
        r.events_of("unlock").next().is_none(),
        "an element unlocked: {:?}",
        r.events
    );
    // FC2 and FC4 hold throughout.
    for el in ["FC2", "FC4"] {
        let s = col(r, &format!("slip_{el}"));
        let worst = s.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(worst < LOCK_SLIP, "{el} slips up to {worst} rad/s");
    }
}

/// Mean ratios over a steady window [t0, t1]: from speeds ω_in/ω_out, and
/// from torques: the gear sets' torque on the output member over the torque
/// the input member hands to the gearbox (its engine torque minus its own
/// inertia's share), T_c3 + T_b4 over T_FC5 + T_FC6 − T_a2.
fn ratios(r: &Results, t0: f64, t1: f64) -> (f64, f64) {
    let (k0, k1) = (r.index_at(t0), r.index_at(t1));
    let (w_in, w_out) = (col(r, "omega_in"), col(r, "omega_c3b4"));
    let (tc3, tb4) = (col(r, "T_c3"), col(r, "T_b4"));
    let (ta2, t5, t6) = (col(r, "T_a2"), col(r, "T_FC5"), col(r, "T_FC6"));
    let n = (k1 - k0 + 1) as f64;
    let speed = (k0..=k1).map(|k| w_in[k] / w_out[k]).sum::<f64>() / n;
    let torque = (k0..=k1)
        .map(|k| (tc3[k] + tb4[k]) / (t5[k] + t6[k] - ta2[k]))
        .sum::<f64>()
        / n;
    (speed, torque)
}

#[test]
fn fourth_and_fifth_gear_ratios_from_speeds_and_torques() {
    let r = run("shift-4-5");
    for (gear, paper, window) in [("4", 1.511, (0.3, 0.85)), ("5", 1.205, (2.2, 2.95))] {
        let kin = kinematic_ratio(gear);
        let (speed, torque) = ratios(r, window.0, window.1);
        eprintln!("gear {gear}: speeds {speed:.5}, torques {torque:.5}, kinematic {kin:.5}");
        for (what, ratio) in [("speeds", speed), ("torques", torque)] {
            let vs_paper = (ratio / paper - 1.0).abs();
            let vs_kin = (ratio / kin - 1.0).abs();
            assert!(
                vs_paper < 0.01,
                "gear {gear} ratio from {what} {ratio:.5}: {:.3} % from the paper's {paper}",
                100.0 * vs_paper
            );
            assert!(
                vs_kin < 0.001,
                "gear {gear} ratio from {what} {ratio:.5}: {:.4} % from the kinematic {kin:.5}",
                100.0 * vs_kin
            );
        }
    }
}

#[test]
fn shift_4_5_overlaps_fc1_and_fc2_and_clutches_take_the_power_difference() {
    let r = run("shift-4-5");
    let (f1, f2, t) = (col(r, "F_N_FC1"), col(r, "F_N_FC2"), r.time());
    let overlap: Vec<f64> = (0..r.len())
        .filter(|&k| f1[k] > 0.0 && f2[k] > 0.0)
        .map(|k| t[k])
        .collect();
    assert!(
        overlap.len() > 20,
        "FC1 and FC2 both clamp for only {} samples",
        overlap.len()
    );
    let unlock = r
        .events_of("unlock")
        .find(|e| e.subject == "FC1")
        .expect("FC1 releases");
    let lock = r
        .events_of("lock")
        .find(|e| e.subject == "FC2")
        .expect("FC2 locks");
    assert!(
        unlock.t < lock.t && lock.t < 2.0,
        "FC1 releases at {}, FC2 locks at {}",
        unlock.t,
        lock.t
    );

    // After the shift: input and output power agree within 2 %.
    let (p_in, p1, p2) = (col(r, "P_in"), col(r, "P_shaft_1"), col(r, "P_shaft_2"));
    let end = r.len() - 1;
    let p_out = p1[end] + p2[end];
    assert!(
        (p_out / p_in[end] - 1.0).abs() < 0.02,
        "after the shift: P_in {} W, P_out {p_out} W",
        p_in[end]
    );

    // During it, clutch dissipation accounts for the difference: from 0.9 s
    // to 1.5 s, the engine work less the work into the prop shafts, the
    // kinetic energy gained by engine and gearbox and the work of the gear
    // dampers is the work dissipated in the clutches.
    let (k0, k1) = (r.index_at(0.9), r.index_at(1.5));
    let mut out_work = 0.0;
    for k in k0..k1 {
        let (a, b) = (p1[k] + p2[k], p1[k + 1] + p2[k + 1]);
        out_work += 0.5 * (a + b) * (t[k + 1] - t[k]);
    }
    let params = Params::default();
    let members = [
        ("in", params.J_in),
        ("b2", params.J_b2),
        ("b1c2", params.J_b1c2),
        ("a1", params.J_a1),
        ("c1a3", params.J_c1a3),
        ("b3c4", params.J_b3c4),
        ("a4", params.J_a4),
        ("c3b4", params.J_c3b4),
    ];
    let ke = |k: usize| -> f64 {
        members
            .iter()
            .map(|(m, j)| 0.5 * j * col(r, &format!("omega_{m}"))[k].powi(2))
            .sum()
    };
    let delta = |name: &str| col(r, name)[k1] - col(r, name)[k0];
    let clutches = delta("W_clutches");
    let accounted = delta("W_engine") - out_work - (ke(k1) - ke(k0)) - delta("W_gear_dampers");
    eprintln!("shift: clutch dissipation {clutches:.1} J, accounted {accounted:.1} J");
    assert!(
        clutches > 1000.0,
        "clutch dissipation during the shift: {clutches} J"
    );
    assert!(
        (accounted - clutches).abs() < 0.02 * clutches,
        "engine work not going to the output: {accounted} J, clutch dissipation {clutches} J"
    );
}

/// Kinetic energy of every inertia and elastic energy of every spring.
fn stored_energy(r: &Results, k: usize) -> f64 {
    let p = Params::default();
    let v = |n: &str| col(r, n)[k];
    let kinetic = 0.5
        * (p.J_in * v("omega_in").powi(2)
            + p.J_b2 * v("omega_b2").powi(2)
            + p.J_b1c2 * v("omega_b1c2").powi(2)
            + p.J_a1 * v("omega_a1").powi(2)
            + p.J_c1a3 * v("omega_c1a3").powi(2)
            + p.J_b3c4 * v("omega_b3c4").powi(2)
            + p.J_a4 * v("omega_a4").powi(2)
            + p.J_c3b4 * v("omega_c3b4").powi(2)
            + p.J_front * v("omega_front").powi(2)
            + p.J_rear * v("omega_rear").powi(2)
            + p.m_vehicle * v("v_vehicle").powi(2));
    let elastic = 0.5
        * (p.c_EG1 * v("theta_EG1").powi(2)
            + p.c_EG2 * v("theta_EG2").powi(2)
            + p.c_EG3 * v("theta_EG3").powi(2)
            + p.c_EG4 * v("theta_EG4").powi(2)
            + p.c_shaft_1 * v("phi_shaft_1").powi(2)
            + p.c_shaft_2 * v("phi_shaft_2").powi(2));
    kinetic + elastic
}

#[test]
fn energy_balance_closes_in_every_scenario() {
    for name in ["take-off", "shift-4-5", "full-throttle"] {
        let r = run(name);
        let end = r.len() - 1;
        let w = |n: &str| col(r, n)[end];
        let engine = w("W_engine");
        let dissipated = w("W_clutches")
            + w("W_gear_dampers")
            + w("W_shaft_dampers")
            + w("W_tire_slip")
            + w("W_rolling")
            + w("W_drag")
            + w("W_loads");
        let stored = stored_energy(r, end) - stored_energy(r, 0);
        let residual = engine - stored - dissipated;
        eprintln!(
            "{name}: engine {engine:.1} J, stored {stored:.1} J, dissipated {dissipated:.1} J, residual {:.2e}",
            residual / engine
        );
        assert!(engine > 1e5, "{name}: engine work {engine} J");
        assert!(
            residual.abs() <= 1e-4 * engine,
            "{name}: engine work {engine:.1} J, stored {stored:.1} J, dissipated {dissipated:.1} J, residual {residual:.3} J ({:.2e} of the engine work)",
            residual / engine
        );
    }
}

#[test]
fn full_throttle_reaches_all_nine_gears_in_order() {
    let r = run("full-throttle");
    let gears: Vec<&str> = r.events_of("gear").map(|e| e.subject.as_str()).collect();
    assert_eq!(gears, ["2", "3", "4", "5", "6", "7", "8", "9"]);
    for (c, col) in r.columns.iter().zip(&r.data) {
        assert!(
            col.iter().all(|v| v.is_finite() || c.name == "gear"),
            "non-finite values in `{}`",
            c.name
        );
    }
    let v_max = col(r, "v_kmh").iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(v_max > 200.0, "top speed {v_max} km/h");
    let starts = r.events_of("shift_start").count();
    let ends = r.events_of("shift_end").count();
    assert_eq!((starts, ends), (8, 8));
    assert!(r.events_of("0-100 km/h").next().is_some());
}

#[test]
fn fifth_gear_element_powers_match_the_paper_from_the_simulated_steady_state() {
    // docs/reference/nine-speed.md / paper Fig. 4: fractions of input power flowing from
    // the member into the gear-set element.
    let expected = [
        ("EG2", "sun", 0.20),
        ("EG4", "sun", 0.80),
        ("EG4", "carrier", -2.00),
        ("EG3", "ring", 1.00),
        ("EG3", "carrier", -1.20),
        ("EG4", "ring", 1.20),
        ("EG3", "sun", 0.20),
        ("EG1", "sun", 0.0),
    ];
    let r = run("shift-4-5");
    let topo = topology();
    let ports = port_powers_at(&topo, r, r.len() - 1).expect("element torques sampled");
    for (element, port, fraction) in expected {
        let got = ports
            .iter()
            .find(|p| p.element == element && p.port == port)
            .unwrap_or_else(|| panic!("no port {element} {port}"))
            .fraction;
        eprintln!("{port} {element}: {got:.4} (paper {fraction})");
        assert!(
            (got - fraction).abs() <= 0.02,
            "{port} {element}: {got:.3}, paper {fraction}"
        );
    }
}
