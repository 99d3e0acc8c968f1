//! Property tests over random gearboxes (issue 15): transmissions of 2–5
//! simple or double-pinion sets with shared members, 3–7 clutches and
//! brakes and a gears table of single-DOF combinations, on a rig or in a
//! vehicle (`tests/common/gearbox.rs`), each compiled at run time into an
//! interpreted model. For every one:
//!
//! - the analytic Jacobian equals central finite differences at random
//!   states;
//! - a short run, held in a gear while another element drags, conserves
//!   energy to 1e-6 of the engine's work (the audit model's bookkeeping);
//! - every gear simulated from rest (a vehicle from 20 km/h) for 2 s turns
//!   at the kinematic ratio within 0.1 %;
//! - the statics balance: every member's torques sum to zero with the
//!   gear-set torques in the Willis proportions, the output torque is the
//!   ratio times the input torque (power in = power out at the kinematic
//!   speeds), and on a rig a simulation that builds up the gear's
//!   equilibrium by itself carries the static torques in every element.
//!
//! Simulated checks leave out "soft" gears (nearly dependent sets, see
//! `gearbox::MIN_FIRMNESS`), whose coupled compliance mode rings for
//! seconds.
//!
//! A failing case is shrunk by proptest to a minimal gearbox; the panic
//! message holds its `.gear` text and the seed. The seed is
//! `ORRERY_PROPTEST_SEED` (decimal or 0x-hex; default [`DEFAULT_SEED`]), the
//! number of cases per property `ORRERY_PROPTEST_CASES` (defaults: 200 for
//! the Jacobian, 100 for the others; about 10 s in the test profile on two
//! cores). The default seed's 500-case run passes too.
// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod common;

use common::gearbox::{self, Case, ENGINE_TORQUE, Gearbox, Load, MIN_FIRMNESS, SetKind};
use common::{Rng, random_point};
use orrery::compiler::analysis::{kinematics, statics};
use orrery::compiler::compile_str;
use orrery::runtime::Model;
use orrery::runtime::model::{InputKind, StateKind};
use orrery::sim::{Results, Scenario, energy_audit, simulate};
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

/// The seed every property draws its gearboxes from unless
/// `ORRERY_PROPTEST_SEED` says otherwise.
const DEFAULT_SEED: u64 = 0x0E55_0015_6EA2_B0C5;

fn seed() -> u64 {
    match std::env::var("ORRERY_PROPTEST_SEED") {
        Ok(s) => {
            let s = s.trim();
            let parsed = match s.strip_prefix("0x") {
                Some(hex) => u64::from_str_radix(hex, 16),
                None => s.parse(),
            };
            parsed.unwrap_or_else(|e| panic!("ORRERY_PROPTEST_SEED={s}: {e}"))
        }
        Err(_) => DEFAULT_SEED,
    }
}

fn cases(default: u32) -> u32 {
    match std::env::var("ORRERY_PROPTEST_CASES") {
        Ok(s) => s
            .trim()
            .parse()
            .unwrap_or_else(|e| panic!("ORRERY_PROPTEST_CASES={s}: {e}")),
        Err(_) => default,
    }
}

/// Runs `property` over `default_cases` random gearboxes (seeded, no
/// persistence file); on failure panics with the property's message, the
/// shrunk gearbox's `.gear` text and the seed to reproduce it.
/// What a property compared: per kind of comparison, how many and the
/// largest relative deviation (printed when the property passes, so a run
/// shows how far inside its tolerance it is).
#[derive(Default)]
struct Tally(BTreeMap<&'static str, (usize, f64)>);

impl Tally {
    fn record(&mut self, what: &'static str, deviation: f64) {
        let e = self.0.entry(what).or_insert((0, 0.0));
        e.0 += 1;
        e.1 = e.1.max(deviation);
    }
}

fn check(
    name: &str,
    default_cases: u32,
    property: impl Fn(&Gearbox, &mut Tally) -> Result<(), String>,
) {
    let seed = seed();
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases: cases(default_cases),
        failure_persistence: None,
        // Each shrink step re-runs simulations (tens of ms); a bounded search
        // (iterations, ms) still ends far smaller than the draw.
        max_shrink_iters: 1024,
        max_shrink_time: 120_000,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config.clone(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let (ran, gears, doubles, vehicles) = (Cell::new(0), Cell::new(0), Cell::new(0), Cell::new(0));
    let tally = RefCell::new(Tally::default());
    let started = std::time::Instant::now();
    let result = runner.run(&gearbox::strategy(), |case| {
        let gb = match &case {
            Case::Valid(gb) => gb,
            Case::Invalid(_, diagnostics) => {
                return Err(TestCaseError::fail(format!(
                    "the generator's gearbox does not compile:\n{diagnostics}"
                )));
            }
        };
        ran.set(ran.get() + 1);
        gears.set(gears.get() + gb.gears.len());
        doubles.set(
            doubles.get()
                + gb.sets
                    .iter()
                    .filter(|s| s.kind == SetKind::DoublePinion)
                    .count(),
        );
        vehicles.set(vehicles.get() + usize::from(matches!(gb.load, Load::Vehicle { .. })));
        property(gb, &mut tally.borrow_mut()).map_err(TestCaseError::fail)
    });
    match result {
        Ok(()) => {
            eprintln!(
                "{name}: {} gearboxes ({} gears, {} double-pinion sets, {} vehicles) passed in {:.1} s, seed {seed:#x}",
                ran.get(),
                gears.get(),
                doubles.get(),
                vehicles.get(),
                started.elapsed().as_secs_f64()
            );
            for (what, (count, worst)) in &tally.borrow().0 {
                eprintln!("  {what}: {count}, largest relative deviation {worst:.2e}");
            }
        }
        Err(TestError::Fail(reason, case)) => panic!(
            "{name} failed; seed {seed:#x} (ORRERY_PROPTEST_SEED={seed:#x}), {} cases configured.\n\
             {reason}\nminimal gearbox:\n{}",
            config.cases,
            case.text()
        ),
        Err(TestError::Abort(reason)) => {
            panic!("{name} aborted: {reason}; seed {seed:#x}")
        }
    }
}

/// `deviation ≤ bound`, false for NaN (so a NaN fails a check).
fn within(deviation: f64, bound: f64) -> bool {
    deviation <= bound
}

fn compiled(gb: &Gearbox) -> Result<orrery::compiler::Compiled, String> {
    let text = gb.render();
    compile_str(&text).map_err(|d| format!("does not compile:\n{}", d.render("random.gear", &text)))
}

/// A typical magnitude of each kind of state: finite-difference steps are
/// taken relative to it (as in tests/jacobian.rs, but for the friction
/// state). The rhs is affine in a LuGre state z (ż = ω_slip − σ0·|ω_slip|/μ·z,
/// μ_f = σ0·z + σ1·ż), so a larger step costs no truncation error and
/// saves round-off: at a random state with slip of hundreds of rad/s the
/// member accelerations reach 1e6–1e7 rad/s², and with tests/jacobian.rs's
/// step (1e-9) their round-off over 2h put the differences 1.24e-6 off a
/// correct analytic entry (seed 0x1; plain central differences at 1e-8
/// agreed to 4e-8).
fn typical_scale(kind: StateKind) -> f64 {
    match kind {
        StateKind::MemberSpeed => 100.0,
        StateKind::GearSetTwist => 1e-3,
        StateKind::FrictionState => 1e-4,
        StateKind::Pressure => 1e6,
        StateKind::ShaftTwist => 0.1,
        StateKind::WheelSpeed => 50.0,
        StateKind::VehicleSpeed => 20.0,
        StateKind::Energy => 1e4,
        StateKind::Temperature => 10.0,
    }
}

/// (a) The analytic Jacobian of the interpreted model against central
/// differences with one Richardson step (error O(h⁴), step 1e-4 of the
/// state's typical scale) at three random states, compared as
/// tests/jacobian.rs does: an entry with |J_ij| ≥ 1e-6·‖J_i‖∞ agrees to a
/// relative 1e-6, smaller ones to 1e-6·‖J_i‖∞ absolutely.
fn jacobian_matches_finite_differences(gb: &Gearbox, tally: &mut Tally) -> Result<(), String> {
    let model = compiled(gb)?.model();
    let d = model.description();
    let n = d.n();
    let kinds: Vec<StateKind> = d.states.iter().map(|s| s.kind).collect();
    let mut rng = Rng::new(gb.state_seed);
    let (mut compared, mut skipped) = (0usize, 0usize);
    for sample in 0..3 {
        // States from the shared generator; inputs held (du/dt = 0) with
        // pressures within the 20 bar maximum, like tests/ten_speed.rs.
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
        // Richardson estimates at the step h and at h/4.
        let mut fd = vec![0.0; n * n];
        let mut fd_fine = vec![0.0; n * n];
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
            let (d4, d8) = (central(h / 4.0), central(h / 8.0));
            for i in 0..n {
                fd[i * n + j] = (4.0 * d2[i] - d1[i]) / 3.0;
                fd_fine[i * n + j] = (4.0 * d8[i] - d4[i]) / 3.0;
            }
        }
        for i in 0..n {
            let row = &jac[i * n..(i + 1) * n];
            let floor = 1e-6 * row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in 0..n {
                let (a, e, e_fine) = (jac[i * n + j], fd[i * n + j], fd_fine[i * n + j]);
                let (si, sj) = (&d.states[i].name, &d.states[j].name);
                // The model has kinks by design (|ω_slip|, the clamp force's
                // max(·, 0), the tire's max(|v|, v_min); ARCHITECTURE.md) and
                // C¹ friction tables (pchip, second derivative jumps at the
                // knots). A step that straddles one leaves the differences
                // off by O(h), and then the two step sizes disagree with each
                // other: such an entry is counted, not judged (seen at a slip
                // 2.8e-3 rad/s from the curve's knot at 2 rad/s and at a
                // vehicle speed 5e-4 m/s below v_min). Where the differences
                // agree with each other, the analytic entry must agree with
                // them.
                let unresolved = |tol: f64| !within((e - e_fine).abs(), tol);
                if a.abs() >= floor && floor > 0.0 {
                    let mut rel = (a - e).abs() / a.abs();
                    if !within(rel, 1e-6) && within((a - e_fine).abs() / a.abs(), 1e-6) {
                        rel = (a - e_fine).abs() / a.abs();
                    }
                    if !within(rel, 1e-6) && unresolved(1e-6 * a.abs()) {
                        tally.record(
                            "Jacobian entries at a kink within the step (not judged)",
                            0.0,
                        );
                        skipped += 1;
                        continue;
                    }
                    if !within(rel, 1e-6) {
                        // Plain central differences at halving steps show
                        // whether the differences converge (to what).
                        let steps: Vec<String> = (0..6)
                            .map(|q| {
                                let h = 1e-3 * typical_scale(kinds[j]) / f64::from(1u32 << q);
                                let (mut xp, mut xm) = (x.clone(), x.clone());
                                xp[j] += h;
                                xm[j] -= h;
                                let (fp, fm) = (f(&xp), f(&xm));
                                format!("h {h:.1e}: {:e}", (fp[i] - fm[i]) / (2.0 * h))
                            })
                            .collect();
                        return Err(format!(
                            "state sample {sample} (state seed {:#x}): ∂f[{si}]/∂{sj} analytic {a:e}, finite differences {e:e} (relative {rel:.2e}); central differences {}\nstate {x:?}\ninputs {u:?}, t = {t}",
                            gb.state_seed,
                            steps.join(", ")
                        ));
                    }
                    compared += 1;
                    tally.record("Jacobian entries", rel);
                } else if !within((a - e).abs(), floor.max(1e-12))
                    && !within((a - e_fine).abs(), floor.max(1e-12))
                {
                    if unresolved(floor.max(1e-12)) {
                        tally.record(
                            "Jacobian entries at a kink within the step (not judged)",
                            0.0,
                        );
                        skipped += 1;
                        continue;
                    }
                    return Err(format!(
                        "state sample {sample}: small ∂f[{si}]/∂{sj} analytic {a:e}, finite differences {e:e}"
                    ));
                }
            }
        }
    }
    if compared < 3 * n || skipped * 10 > compared {
        return Err(format!(
            "only {compared} entries compared ({skipped} at kinks) for {n} states"
        ));
    }
    Ok(())
}

fn run(model: &impl Model, toml: &str) -> Result<Results, String> {
    let scenario = Scenario::from_toml("random gearbox scenario", toml)
        .map_err(|e| format!("scenario:\n{toml}\n{e}"))?;
    simulate(model, &scenario, &mut |_| {}).map_err(|e| format!("{e}\nscenario:\n{toml}"))
}

/// (b) Held in the first gear of the table at full throttle for 0.5 s, with
/// one element outside the gear (if there is one) dragging under a
/// pressure ramp to 2 bar, the audit model's energy balance closes: the
/// engine's work equals the change of kinetic and elastic energy plus every
/// dissipation to 1e-6 of the engine's work. A rig starts from rest, where
/// the engine's work is the largest energy flow of the run (it pays for all
/// the others); started at 1500 rpm, a gear that spins the output fast
/// turned over ten times the engine's work from stored kinetic energy into
/// the load, and the residual (4.7e-8 of that turnover, the integrator's
/// tolerance) was no longer small against the engine's work alone. A
/// vehicle runs in its lowest forward gear from 20 km/h and accelerates
/// (from rest its engine does some 10 J in 0.5 s).
///
/// The bookkeeping is exact; the residual is the integrator's error, and
/// it scales with the tolerance: a case whose drag brake stalls the box
/// (seed 0x1) left 8.5e-7 of the engine's work at the simulator's default
/// rtol = atol = 1e-6, 9.6e-8 at 1e-7 and 8.1e-9 at 1e-8. The run uses
/// 1e-7, so the bound of 1e-6 tests the conservation, not the default
/// tolerance.
fn run_conserves_energy(gb: &Gearbox, tally: &mut Tally) -> Result<(), String> {
    let model = compiled(gb)?.audited().model();
    // A vehicle runs in its lowest forward gear if it has one (from
    // 20 km/h, below); the table's first gear otherwise.
    let gear = match gb.load {
        Load::Vehicle { .. } => gb
            .gears
            .iter()
            .find(|g| g.ratio > 0.0)
            .unwrap_or(&gb.gears[0]),
        Load::Rig { .. } => &gb.gears[0],
    };
    let drag = (0..gb.elements.len())
        .find(|e| !gear.elements.contains(e))
        .map(|e| {
            format!(
                "[pressure]\n{} = [[0.0, 0.0], [0.4, 2.0]]\n",
                gb.element_name(e)
            )
        })
        .unwrap_or_default();
    let start = match gb.load {
        Load::Vehicle { .. } if gear.ratio > 0.0 => "vehicle_kmh = 20.0",
        _ => "input_rpm = 0.0",
    };
    let toml = format!(
        "name = \"energy\"\nduration = 0.5\nsample_interval = 0.005\nthrottle = [[0.0, 1.0]]\n\
         [solver]\nrtol = 1e-7\natol = 1e-7\n\
         [initial]\ngear = \"{}\"\n{start}\n{drag}",
        gear.name
    );
    let results = run(&model, &toml)?;
    let audit = energy_audit(&model, &results).ok_or("the audit model has no energy audit")?;
    let engine = audit.engine_work_j;
    // The engine must have done work for the bound to mean anything: a
    // rig from rest takes kilojoules in 0.5 s, a vehicle at 20 km/h about
    // as much; a vehicle with only reverse gears, from rest, a joule or
    // less (the bound is relative, so it still applies).
    if engine.is_nan() || engine <= 0.0 {
        return Err(format!(
            "gear {}: the engine did only {engine} J of work",
            gear.name
        ));
    }
    tally.record(
        "energy residual / engine work",
        audit.residual_j.abs() / engine,
    );
    if !within(audit.residual_j.abs(), 1e-6 * engine) {
        return Err(format!(
            "gear {}: energy residual {:e} J is {:.2e} of the engine work {engine:.1} J ({audit:?})\nscenario:\n{toml}",
            gear.name,
            audit.residual_j,
            audit.residual_j.abs() / engine
        ));
    }
    Ok(())
}

/// (c) Every gear of the table, its elements at 20 bar and full throttle
/// for 2 s: ω_inp/ω_out over the last 0.2 s is the kinematic ratio within
/// 0.1 %. A rig starts from rest, so the speeds start at 0 and the ratio
/// comes out of the dynamics alone, not from an initial state set to it. A
/// vehicle starts at 20 km/h (the simulator's initial speeds of the gear):
/// from rest its engine moves 1–3 t by a few rad/s in a short run, and at
/// such speeds the rates of the compliant gear sets and prop shafts, not
/// the gear, dominate ω_in/ω_out (a shrunk case was 0.1 % off at 1.2 rad/s
/// after 0.5 s). 2 s rather than less because gears with nearly dependent
/// sets have a slowly decaying soft mode (`gearbox::MIN_FIRMNESS`).
fn gears_reach_the_kinematic_ratio(gb: &Gearbox, tally: &mut Tally) -> Result<(), String> {
    let model = compiled(gb)?.model();
    let start = match gb.load {
        Load::Rig { .. } => "input_rpm = 0.0",
        Load::Vehicle { .. } => "vehicle_kmh = 20.0",
    };
    // Soft gears (see `gearbox::MIN_FIRMNESS`) are left out here.
    for gear in &gb.gears {
        if gear.firmness < MIN_FIRMNESS {
            tally.record("soft gears left out", 0.0);
            continue;
        }
        let toml = format!(
            "name = \"hold\"\nduration = 2.0\nsample_interval = 0.01\nthrottle = [[0.0, 1.0]]\n\
             [initial]\ngear = \"{}\"\n{start}\n",
            gear.name
        );
        let results = run(&model, &toml)?;
        let t = results.time();
        let w_in = &results.data[results.layout.input_speed];
        let w_out = &results.data[results.layout.output_speed];
        let mut samples = 0;
        for k in (0..t.len()).filter(|&k| t[k] >= 1.8) {
            let r = w_in[k] / w_out[k];
            if !within((r / gear.ratio - 1.0).abs(), 1e-3) {
                return Err(format!(
                    "gear {}: ω_in/ω_out = {r} at t = {} s ({} / {} rad/s), kinematic ratio {} (firmness {:.4})",
                    gear.name, t[k], w_in[k], w_out[k], gear.ratio, gear.firmness
                ));
            }
            samples += 1;
            tally.record("ratio samples", (r / gear.ratio - 1.0).abs());
        }
        if samples < 5 {
            return Err(format!("gear {}: only {samples} samples", gear.name));
        }
    }
    Ok(())
}

/// The Willis coefficients n of a set, written out here from the textbook
/// relations (README): simple ω_s + k·ω_r − (1 + k)·ω_c = 0, double-pinion
/// ω_s − k·ω_r − (1 − k)·ω_c = 0; [sun, carrier, ring]. A lossless set
/// does no work, Σ T·ω = 0 for every motion it allows, so its torques are
/// proportional to n.
fn willis(kind: SetKind, k: f64) -> [f64; 3] {
    match kind {
        SetKind::Simple => [1.0, -(1.0 + k), k],
        SetKind::DoublePinion => [1.0, -(1.0 - k), -k],
    }
}

/// (d) Statics of every gear per unit input torque, checked without the
/// compiler's own equations: the kinematic speeds satisfy each set's Willis
/// relation; each set's torques are proportional to its Willis
/// coefficients (so it does no work); every member's torques (input 1,
/// load −T_out, sets, elements +T on `to`, −T on `from`) sum to zero;
/// power in equals power out, T_out·ω_out = T_in·ω_in, so T_out is the
/// ratio. On a rig, the gear is then simulated near its equilibrium
/// ([`simulated_statics`]) and the simulated torques are compared with the
/// statics and with the rigid balances solved here.
fn statics_balance(gb: &Gearbox, tally: &mut Tally) -> Result<(), String> {
    let c = compiled(gb)?;
    let topo = &c.topology;
    let n = gb.inertias.len();
    for gear in &gb.gears {
        let name = &gear.name;
        let kin = kinematics(topo, &gear.elements);
        let speeds = kin
            .speeds
            .ok_or_else(|| format!("gear {name}: no kinematic speeds"))?;
        let st = statics(topo, &gear.elements)
            .ok_or_else(|| format!("gear {name}: no unique statics"))?;
        let tol = 1e-9;
        let scale = speeds.iter().fold(1.0f64, |m, w| m.max(w.abs()));
        for (s, set) in gb.sets.iter().enumerate() {
            let nw = willis(set.kind, set.k());
            let residual: f64 = (0..3).map(|p| nw[p] * speeds[set.ports[p]]).sum();
            if !within(residual.abs(), tol * scale * (2.0 + set.k())) {
                return Err(format!(
                    "gear {name}: G{} Willis residual {residual:e} at the kinematic speeds {speeds:?}",
                    s + 1
                ));
            }
            let t = st.gearset_torques[s];
            let lambda = t[0];
            let tscale = t.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for p in 0..3 {
                if !within((t[p] - lambda * nw[p]).abs(), tol * tscale) {
                    return Err(format!(
                        "gear {name}: G{} torques {t:?} not in the Willis proportions {nw:?}",
                        s + 1
                    ));
                }
            }
        }
        let mut balance = vec![0.0; n];
        balance[0] += 1.0;
        balance[1] -= st.output_torque;
        for (s, set) in gb.sets.iter().enumerate() {
            for p in 0..3 {
                balance[set.ports[p]] += st.gearset_torques[s][p];
            }
        }
        for &(e, t) in &st.shift_torques {
            let el = &gb.elements[e];
            balance[el.to] += t;
            if let Some(f) = el.from {
                balance[f] -= t;
            }
            let slip = el.from.map_or(0.0, |f| speeds[f]) - speeds[el.to];
            if !within(slip.abs(), tol * scale) {
                return Err(format!(
                    "gear {name}: engaged {} slips at {slip:e} in the kinematics",
                    gb.element_name(e)
                ));
            }
        }
        let bscale = st
            .gearset_torques
            .iter()
            .flatten()
            .chain(st.shift_torques.iter().map(|t| &t.1))
            .fold(1.0f64, |m, x| m.max(x.abs()));
        for (m, b) in balance.iter().enumerate() {
            if !within(b.abs(), tol * bscale) {
                return Err(format!(
                    "gear {name}: the torques on member {} do not balance: {b:e} ({st:?})",
                    gearbox::member_name(m)
                ));
            }
        }
        // Power: T_in·ω_in = T_out·ω_out, with T_in = 1 and ω_in = 1.
        let power_out = st.output_torque * speeds[1];
        if !within((power_out - 1.0).abs(), tol) {
            return Err(format!(
                "gear {name}: power out {power_out} per unit power in"
            ));
        }
        tally.record(
            "static output torque vs ratio",
            (st.output_torque / gear.ratio - 1.0).abs(),
        );
        if !within((st.output_torque / gear.ratio - 1.0).abs(), tol) {
            return Err(format!(
                "gear {name}: output torque {} per unit input torque, ratio {}",
                st.output_torque, gear.ratio
            ));
        }
        // Soft gears (`gearbox::MIN_FIRMNESS`) ring too long for a short
        // equilibrium run.
        if matches!(gb.load, Load::Rig { .. }) {
            if gear.firmness >= MIN_FIRMNESS {
                simulated_statics(gb, gear, &st, tally)?;
            } else {
                tally.record("soft gears without an equilibrium run", 0.0);
            }
        }
    }
    Ok(())
}

/// Input speed of the equilibrium runs, rad/s.
const EQUILIBRIUM_INPUT_SPEED: f64 = 50.0;
/// The window at the end of an equilibrium run whose means are compared, s.
const WINDOW: f64 = 0.2;

/// The torques of gear `gear` from the rigid member balances, solved here
/// with the Willis coefficients of [`willis`] (not the compiler's
/// statics): unknowns λ_s (set s exerts λ_s·n_s on its sun, carrier, ring),
/// the torque τ_e of every engaged element (+τ on `to`, −τ on `from`) and
/// the output's load torque T_out; one balance per member,
/// Σ λ_s·n_s,m + Σ ±τ_e − [m = out]·T_out = J_m·ω̇_m − [m = inp]·T_in.
/// With one degree of freedom and a turning output the system is square
/// and regular. Returns (λ, τ in gear order, T_out).
fn rigid_balance(
    gb: &Gearbox,
    gear: &gearbox::Gear,
    t_in: f64,
    accelerations: &[f64],
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let n = gb.inertias.len();
    let (g, k) = (gb.sets.len(), gear.elements.len());
    if g + k + 1 != n {
        return None;
    }
    let mut a = nalgebra::DMatrix::zeros(n, n);
    for (s, set) in gb.sets.iter().enumerate() {
        for (p, c) in willis(set.kind, set.k()).into_iter().enumerate() {
            a[(set.ports[p], s)] += c;
        }
    }
    for (j, &e) in gear.elements.iter().enumerate() {
        let el = &gb.elements[e];
        a[(el.to, g + j)] += 1.0;
        if let Some(f) = el.from {
            a[(f, g + j)] -= 1.0;
        }
    }
    a[(1, n - 1)] = -1.0;
    let b = nalgebra::DVector::from_fn(n, |m, _| {
        gb.inertias[m] * accelerations[m] - if m == 0 { t_in } else { 0.0 }
    });
    let x = a.lu().solve(&b)?;
    Some((
        x.as_slice()[..g].to_vec(),
        x.as_slice()[g..g + k].to_vec(),
        x[n - 1],
    ))
}

/// Gear `gear` held at full throttle on a rig whose viscous load d balances
/// the engine at ω_in = 50 rad/s (d·ω_out = ratio·T_e with
/// ω_out = ω_in/ratio: d = ratio²·T_e/ω_in), started at those speeds and
/// run for 2 s. Then the means over the last 0.2 s of every simulated
/// gear-set and engaged-element torque and of the load torque are (i) the
/// compiler's statics × T_e within 0.2 % of the largest (the run is back near equilibrium only up to a slow
/// remainder of its start, decaying with the load's time constant
/// J_in,eff·ω_in/T_e) and (ii) the rigid balances of [`rigid_balance`] with
/// the simulated mean accelerations (d'Alembert: the remainder included)
/// within 1e-5 of the largest.
///
/// Started in the gear, the simulator would pre-load every compliance from
/// the very statics under test. So the run starts with one element of the
/// gear left out of `initial.engaged` (two degrees of freedom, fixed by the
/// input and output speeds: no pre-load, every twist and bristle state 0)
/// and that element's pressure commanded at 20 bar from t = 0, its booster
/// starting there too: the dynamics must build the static torques up by
/// themselves. Elements whose omission leaves the two speeds unable to fix
/// the others (idle ones) are skipped; if none fits, the gear is counted as
/// not checked here.
fn simulated_statics(
    gb: &Gearbox,
    gear: &gearbox::Gear,
    st: &orrery::compiler::analysis::Statics,
    tally: &mut Tally,
) -> Result<(), String> {
    let d = gear.ratio * gear.ratio * ENGINE_TORQUE / EQUILIBRIUM_INPUT_SPEED;
    let rig = gb.with_rig_load(d);
    let model = compiled(&rig)?.model();
    let rpm = EQUILIBRIUM_INPUT_SPEED * 60.0 / (2.0 * std::f64::consts::PI);
    let mut attempt = None;
    for &left_out in &gear.elements {
        let engaged: Vec<String> = gear
            .elements
            .iter()
            .filter(|&&e| e != left_out)
            .map(|&e| format!("\"{}\"", gb.element_name(e)))
            .collect();
        let toml = format!(
            "name = \"equilibrium\"\nduration = 2.0\nsample_interval = 0.001\nthrottle = [[0.0, 1.0]]\n\
             [initial]\nengaged = [{}]\ninput_rpm = {rpm}\noutput_rpm = {}\n\
             [pressure]\n{} = [[0.0, 20.0]]\n",
            engaged.join(", "),
            rpm / gear.ratio,
            gb.element_name(left_out)
        );
        // A scenario error means the two speeds do not fix this subset:
        // try the next element.
        let scenario = Scenario::from_toml("equilibrium", &toml).map_err(|e| format!("{e}"))?;
        match simulate(&model, &scenario, &mut |_| {}) {
            Ok(results) => {
                attempt = Some((results, toml));
                break;
            }
            Err(orrery::sim::SimError::Scenario { .. }) => continue,
            Err(e) => return Err(format!("{e}\nscenario:\n{toml}")),
        }
    }
    let Some((results, toml)) = attempt else {
        tally.record("gears without an equilibrium run", 0.0);
        return Ok(());
    };
    // Means over the last 0.2 s (trapezoids over 1 ms samples): the
    // balances are linear in torques and accelerations, so they hold for
    // the means as for every instant, while a compliance mode still ringing
    // at tens of Hz (a gear just above `gearbox::MIN_FIRMNESS`: ±0.5 % of
    // the torques at t = 2 s, seed 0x3) averages out of the comparison
    // with the statics. Mean accelerations are Δω over the window.
    let layout = &results.layout;
    let t = results.time();
    let k1 = results.len() - 1;
    let k0 = (0..=k1).find(|&k| t[k] >= t[k1] - WINDOW).unwrap_or(0);
    let span = t[k1] - t[k0];
    let value = |c: usize| {
        let x = &results.data[c];
        (k0..k1)
            .map(|k| 0.5 * (x[k] + x[k + 1]) * (t[k + 1] - t[k]))
            .sum::<f64>()
            / span
    };
    let accelerations: Vec<f64> = layout
        .member_speeds
        .iter()
        .map(|&(_, c)| (results.data[c][k1] - results.data[c][k0]) / span)
        .collect();
    let (lambda, tau, t_out) = rigid_balance(gb, gear, ENGINE_TORQUE, &accelerations)
        .ok_or_else(|| format!("gear {}: the rigid balances are singular", gear.name))?;
    // (what, simulated, compiler statics × T_e, rigid balance)
    let mut compared = Vec::new();
    for (s, cols) in layout.gear_sets.iter().enumerate() {
        let nw = willis(gb.sets[s].kind, gb.sets[s].k());
        for p in 0..3 {
            compared.push((
                format!("{} port {p}", cols.name),
                value(cols.torques[p]),
                st.gearset_torques[s][p] * ENGINE_TORQUE,
                lambda[s] * nw[p],
            ));
        }
    }
    for (j, &(e, per_unit)) in st.shift_torques.iter().enumerate() {
        let cols = &layout.elements[e];
        compared.push((
            cols.name.clone(),
            value(cols.torque),
            per_unit * ENGINE_TORQUE,
            tau[j],
        ));
    }
    compared.push((
        "load".to_string(),
        d * value(layout.output_speed),
        st.output_torque * ENGINE_TORQUE,
        t_out,
    ));
    let largest = compared.iter().fold(0.0f64, |m, x| m.max(x.2.abs()));
    for (what, simulated, fixed, balanced) in &compared {
        let (off_static, off_balance) = (
            (simulated - fixed).abs() / largest,
            (simulated - balanced).abs() / largest,
        );
        tally.record("equilibrium run vs statics (of the largest)", off_static);
        tally.record(
            "equilibrium run vs rigid balances (of the largest)",
            off_balance,
        );
        if !(within(off_static, 2e-3) && within(off_balance, 1e-5)) {
            return Err(format!(
                "gear {} over [{}, {}] s near equilibrium (rig load {d}): {what} mean torque {simulated} N·m simulated, {fixed} N·m static × T_e, {balanced} N·m from the rigid balances with the simulated accelerations {accelerations:?}\nscenario:\n{toml}\nrig:\n{}",
                gear.name,
                t[k0],
                t[k1],
                rig.render()
            ));
        }
    }
    Ok(())
}

#[test]
fn random_gearboxes_jacobian_matches_finite_differences() {
    check("jacobian", 200, jacobian_matches_finite_differences);
}

#[test]
fn random_gearboxes_conserve_energy() {
    check("energy", 100, run_conserves_energy);
}

#[test]
fn random_gearboxes_reach_the_kinematic_ratio_in_every_gear() {
    check("ratios", 100, gears_reach_the_kinematic_ratio);
}

#[test]
fn random_gearboxes_statics_balance() {
    check("statics", 100, statics_balance);
}
