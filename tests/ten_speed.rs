//! The ten-speed test fixture (`tests/fixtures/ten_speed.gear`, issue 11):
//! every gear leaves one degree of freedom, and its ratio — from the
//! compiler's kinematic analysis and from a simulation held in that gear —
//! is the product of the splitter, core and range ratios derived below by
//! hand from the Willis equation of each set; the interpreted model's
//! Jacobian equals finite differences of its rhs at random states.
// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Rng, random_point};
use orrery::compiler::analysis::kinematics;
use orrery::compiler::compile_str;
use orrery::runtime::Model;
use orrery::runtime::model::{InputKind, StateKind};
use orrery::sim::{Scenario, simulate};

const SOURCE: &str = include_str!("fixtures/ten_speed.gear");

/// Tooth ratios k = z_ring / z_sun of the fixture's sets.
const K_SP: f64 = 120.0 / 30.0;
const K1: f64 = 86.0 / 46.0;
const K2: f64 = 122.0 / 42.0;
const K3: f64 = 139.0 / 47.0;
const K4: f64 = 91.0 / 45.0;
const K_RG: f64 = 120.0 / 30.0;

/// Splitter SP (sun ss, carrier core_in, ring inp), ω_inp / ω_core_in.
/// Willis: ω_ss + k·ω_inp = (1 + k)·ω_core_in. SB holds ss: ratio
/// (1 + k)/k; SC joins inp and ss, so the set turns as one: 1.
fn splitter(reduction: bool) -> f64 {
    if reduction { (1.0 + K_SP) / K_SP } else { 1.0 }
}

/// Range RG (sun rs, carrier out, ring c3b4), ω_c3b4 / ω_out. Willis:
/// ω_rs + k·ω_c3b4 = (1 + k)·ω_out. RB holds rs: ratio (1 + k)/k; RC joins
/// rs and out: 1.
fn range(reduction: bool) -> f64 {
    if reduction { (1.0 + K_RG) / K_RG } else { 1.0 }
}

/// The core's ratio ω_m / ω_o (m = core_in, o = c3b4) for its three
/// engaged elements, from the Willis equations
///   EG1: ω_a1 + k1·ω_c1a3 = (1 + k1)·ω_b1c2
///   EG2: ω_m + k2·ω_b1c2 = (1 + k2)·ω_b2
///   EG3: ω_c1a3 + k3·ω_o = (1 + k3)·ω_b3c4
///   EG4: ω_a4 + k4·ω_b3c4 = (1 + k4)·ω_o
/// with the brakes FC1 (b2), FC2 (a1), FC4 (b3c4) and the clutches FC3
/// (b2 = c1a3), FC5 (m = b3c4), FC6 (m = a4).
///
/// Two of FC1, FC2, FC3 fix X = ω_c1a3 / ω_m through EG1 and EG2:
/// * FC1 FC2 (b2 = a1 = 0): EG2 ω_b1c2 = −ω_m/k2, EG1
///   ω_c1a3 = (1+k1)/k1·ω_b1c2, so X = −(1+k1)/(k1·k2);
/// * FC2 FC3 (a1 = 0, b2 = c1a3): EG1 ω_b1c2 = k1/(1+k1)·ω_c1a3, EG2
///   ω_m = ((1+k2) − k1·k2/(1+k1))·ω_c1a3, so X = (1+k1)/(1+k1+k2);
/// * FC1 FC3 (b2 = c1a3 = 0): X = 0.
///
/// The third element closes EG3 and EG4:
/// * FC4 (b3c4 = 0): EG3 X·ω_m + k3·ω_o = 0, ratio −k3/X;
/// * FC5 (b3c4 = m): EG3 X·ω_m + k3·ω_o = (1+k3)·ω_m, ratio k3/(1+k3−X);
/// * FC6 (a4 = m): EG3 gives ω_b3c4 = (X·ω_m + k3·ω_o)/(1+k3), EG4 then
///   ω_m·(1 + k4·X/(1+k3)) = ω_o·((1+k4) − k3·k4/(1+k3)), ratio
///   (1+k3+k4)/(1+k3+k4·X).
///
/// FC1 FC4 FC6 leaves EG1–EG3 out: EG4 with b3c4 = 0, a4 = m gives
/// ω_m = (1+k4)·ω_o. FC2 FC5 FC6 joins a4 and b3c4 to m: EG4 turns as one,
/// ratio 1.
fn core(elements: &str) -> f64 {
    let x_fc1_fc2 = -(1.0 + K1) / (K1 * K2);
    let x_fc2_fc3 = (1.0 + K1) / (1.0 + K1 + K2);
    let fc4 = |x: f64| -K3 / x;
    let fc5 = |x: f64| K3 / (1.0 + K3 - x);
    let fc6 = |x: f64| (1.0 + K3 + K4) / (1.0 + K3 + K4 * x);
    match elements {
        "FC2 FC3 FC4" => fc4(x_fc2_fc3),
        "FC1 FC4 FC6" => 1.0 + K4,
        "FC1 FC2 FC6" => fc6(x_fc1_fc2),
        "FC1 FC3 FC6" => fc6(0.0),
        "FC2 FC3 FC6" => fc6(x_fc2_fc3),
        "FC2 FC5 FC6" => 1.0,
        "FC2 FC3 FC5" => fc5(x_fc2_fc3),
        "FC1 FC3 FC5" => fc5(0.0),
        "FC1 FC2 FC5" => fc5(x_fc1_fc2),
        other => panic!("no hand derivation for the core elements {other}"),
    }
}

/// A gear of the fixture's table with its ratio derived by hand.
struct HandGear {
    name: &'static str,
    /// The core's elements.
    core: &'static str,
    /// SB (splitter reduction) engaged, else SC.
    sb: bool,
    /// RB (range reduction) engaged, else RC.
    rb: bool,
    /// ω_inp / ω_out = splitter · core · range.
    ratio: f64,
}

/// Every gear of the fixture's table, in table order.
fn hand_ratios() -> Vec<HandGear> {
    // (gear, core elements, SB engaged, RB engaged)
    let table = [
        ("R", "FC2 FC3 FC4", false, false),
        ("1", "FC1 FC4 FC6", true, true),
        ("2", "FC1 FC2 FC6", true, true),
        ("3", "FC1 FC3 FC6", true, true),
        ("4", "FC2 FC3 FC6", true, true),
        ("5", "FC2 FC3 FC6", false, true),
        ("6", "FC2 FC5 FC6", false, true),
        ("7", "FC2 FC5 FC6", false, false),
        ("8", "FC2 FC3 FC5", false, false),
        ("9", "FC1 FC3 FC5", false, false),
        ("10", "FC1 FC2 FC5", false, false),
    ];
    table
        .into_iter()
        .map(|(name, core_elements, sb, rb)| HandGear {
            name,
            core: core_elements,
            sb,
            rb,
            ratio: splitter(sb) * core(core_elements) * range(rb),
        })
        .collect()
}

#[test]
fn every_gear_has_one_degree_of_freedom_and_the_hand_derived_ratio() {
    let compiled =
        compile_str(SOURCE).unwrap_or_else(|d| panic!("{}", d.render("ten_speed.gear", SOURCE)));
    let topo = &compiled.topology;
    let names: Vec<&str> = topo
        .shift_elements
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    let hand = hand_ratios();
    assert_eq!(topo.gears.len(), hand.len());
    for (gear, h) in topo.gears.iter().zip(&hand) {
        let name = h.name;
        assert_eq!(gear.name, name);
        let mut engaged: Vec<&str> = gear.elements.iter().map(|&e| names[e]).collect();
        engaged.sort_unstable();
        let mut expected_elements: Vec<&str> = h.core.split(' ').collect();
        expected_elements.push(if h.sb { "SB" } else { "SC" });
        expected_elements.push(if h.rb { "RB" } else { "RC" });
        expected_elements.sort_unstable();
        assert_eq!(engaged, expected_elements, "gear {name}");
        let expected = h.ratio;
        let kin = kinematics(topo, &gear.elements);
        assert_eq!(kin.dof, 1, "gear {name}: {} degrees of freedom", kin.dof);
        let ratio = kin.ratio.unwrap_or_else(|| panic!("gear {name}: no ratio"));
        assert!(
            (ratio / expected - 1.0).abs() < 1e-12,
            "gear {name}: analysis {ratio}, by hand {expected}"
        );
    }
    // Sensible for a ten-speed: 1st near 4.7, 10th near 0.66, falling
    // through the forward gears; reverse negative.
    let forward: Vec<f64> = hand[1..].iter().map(|g| g.ratio).collect();
    assert!((4.5..5.0).contains(&forward[0]), "1st {}", forward[0]);
    assert!((0.6..0.7).contains(&forward[9]), "10th {}", forward[9]);
    for w in forward.windows(2) {
        assert!(w[1] < w[0], "{forward:?}");
    }
    assert!(hand[0].ratio < -4.0, "reverse {}", hand[0].ratio);
    // Neighbouring forward gears swap one element (what the shift
    // controller needs to run up through them).
    for w in topo.gears[1..].windows(2) {
        let (a, b) = (&w[0].elements, &w[1].elements);
        let off = a.iter().filter(|e| !b.contains(e)).count();
        let on = b.iter().filter(|e| !a.contains(e)).count();
        assert_eq!((off, on), (1, 1), "gears {} → {}", w[0].name, w[1].name);
    }
}

#[test]
fn the_generated_run_up_shifts_through_all_ten_gears() {
    let compiled = compile_str(SOURCE).expect("the fixture compiles");
    let scenario = Scenario::run_up(&compiled.topology).unwrap_or_else(|e| panic!("{e}"));
    let run = simulate(&compiled.model(), &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gears: Vec<&str> = run
        .events
        .iter()
        .filter(|e| e.kind == "gear")
        .map(|e| e.subject.as_str())
        .collect();
    assert_eq!(gears, ["2", "3", "4", "5", "6", "7", "8", "9", "10"]);
}

/// Holds `gear` (its elements at 20 bar from t = 0, the engine at 1500 rpm,
/// the speeds of that gear) at part throttle for 1.5 s through the
/// interpreted model; returns ω_inp / ω_out over the last 0.5 s.
fn simulated_ratios(model: &impl Model, gear: &str) -> Vec<f64> {
    let text = format!(
        "name = \"hold-{gear}\"\nduration = 1.5\nsample_interval = 0.01\nthrottle = [[0.0, 0.3]]\n\
         [initial]\ngear = \"{gear}\"\nengine_rpm = 1500.0\n"
    );
    let scenario = Scenario::from_toml("hold", &text).unwrap_or_else(|e| panic!("{e}"));
    let run =
        simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("gear {gear}: {e}"));
    let t = run.time();
    let w_in = run.column("omega_inp").expect("a column omega_inp");
    let w_out = run.column("omega_out").expect("a column omega_out");
    (0..t.len())
        .filter(|&k| t[k] >= 1.0)
        .map(|k| w_in[k] / w_out[k])
        .collect()
}

#[test]
fn a_simulation_held_in_each_gear_turns_at_the_hand_derived_ratio() {
    let model = compile_str(SOURCE).expect("the fixture compiles").model();
    for h in hand_ratios() {
        let (gear, expected) = (h.name, h.ratio);
        let ratios = simulated_ratios(&model, gear);
        assert!(ratios.len() >= 40, "gear {gear}: {} samples", ratios.len());
        for r in ratios {
            assert!(
                (r / expected - 1.0).abs() < 1e-5,
                "gear {gear}: simulated {r}, by hand {expected}"
            );
        }
    }
}

/// A typical magnitude of each kind of state: finite-difference steps are
/// taken relative to it.
fn typical_scale(kind: StateKind) -> f64 {
    match kind {
        StateKind::MemberSpeed => 100.0,
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-5,
        StateKind::Pressure => 1e6,
        StateKind::ShaftTwist => 0.1,
        StateKind::WheelSpeed => 50.0,
        StateKind::VehicleSpeed => 20.0,
        StateKind::Energy => 1e4,
        StateKind::Temperature => 10.0,
    }
}

/// The analytic Jacobian of the interpreted model against central
/// differences with one Richardson step (error O(h⁴), step 1e-4 of the
/// state's typical scale), compared as `tests/jacobian.rs` does: an entry
/// with |J_ij| ≥ 1e-6·‖J_i‖∞ agrees to a relative 1e-6, smaller ones to
/// 1e-6·‖J_i‖∞ absolutely.
#[test]
fn the_jacobian_matches_finite_differences_at_random_states() {
    let model = compile_str(SOURCE).expect("the fixture compiles").model();
    let d = model.description();
    let n = d.n();
    let kinds: Vec<StateKind> = d.states.iter().map(|s| s.kind).collect();
    let mut rng = Rng::new(0x7E05_BEED_0011);
    let mut compared = 0usize;
    for sample in 0..12 {
        // The states from the shared generator (its inputs are not used:
        // this test holds du/dt = 0 and pressures within 20 bar).
        let (x, _, _) = random_point(&mut rng, &d);
        let u: Vec<f64> = d
            .inputs
            .iter()
            .map(|i| match i.kind {
                InputKind::Throttle => rng.uniform(0.0, 1.0),
                InputKind::PressureCommand(_) => rng.uniform(0.0, 20e5),
            })
            .collect();
        let du = vec![0.0; u.len()];
        let t = rng.uniform(0.0, 5.0);
        let f = |x: &[f64]| {
            let mut dx = vec![0.0; n];
            model.rhs(t, x, &u, &du, &mut dx);
            dx
        };
        let mut jac = vec![f64::NAN; n * n];
        model.jacobian(t, &x, &u, &du, &mut jac);
        let mut fd = vec![0.0; n * n];
        for j in 0..n {
            let h = 1e-4 * typical_scale(kinds[j]);
            let central = |h: f64| {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[j] += h;
                xm[j] -= h;
                let (fp, fm) = (f(&xp), f(&xm));
                (0..n)
                    .map(|i| (fp[i] - fm[i]) / (2.0 * h))
                    .collect::<Vec<_>>()
            };
            let (d1, d2) = (central(h), central(h / 2.0));
            for i in 0..n {
                fd[i * n + j] = (4.0 * d2[i] - d1[i]) / 3.0;
            }
        }
        for i in 0..n {
            let row = &jac[i * n..(i + 1) * n];
            let floor = 1e-6 * row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in 0..n {
                let (a, e) = (jac[i * n + j], fd[i * n + j]);
                let (si, sj) = (&d.states[i].name, &d.states[j].name);
                if a.abs() >= floor && floor > 0.0 {
                    let rel = (a - e).abs() / a.abs();
                    assert!(
                        rel <= 1e-6,
                        "sample {sample}: ∂f[{si}]/∂{sj} analytic {a:e}, finite differences {e:e}"
                    );
                    compared += 1;
                } else {
                    assert!(
                        (a - e).abs() <= floor.max(1e-12),
                        "sample {sample}: small ∂f[{si}]/∂{sj} analytic {a:e}, finite differences {e:e}"
                    );
                }
            }
        }
    }
    assert!(compared > 12 * n, "only {compared} entries compared");
}
