//! One-way clutches (issue 10, element 2) on the Simpson rig of
//! `tests/fixtures/simpson_freewheel.gear`: first gear is C1 + the freewheel
//! F1 on the rear carrier, `L` the same ratio with the low brake B2.
//!
//! - The rigid analyses: 1st and `L` have the ratio 17/7 of the Simpson
//!   train (k = 70/30 on both sets); the housing reaction on the rear carrier
//!   is ratio − 1 = 10/7 per unit input torque, which F1 carries in drive and
//!   so cannot carry in coast; in 2nd (sun held) the rear carrier turns at
//!   k/(k+1) of the output, 0.7 · 0.7 = 0.49 of the input, forward: F1
//!   overruns with a locking slip of −0.49, in 3rd of −1.
//! - The simulation: it drives in 1st at the 1st-gear ratio carrying torque,
//!   lets go by itself while B1 takes over in the 1→2 upshift (its torque
//!   falls to its overrun drag, 0.5 N·m) with the energy audit closing to
//!   1e-6; coasting in 1st it overruns and the output runs on (no engine
//!   braking), in `L` the engine friction brakes the output through B2.
//! - The Jacobian against central differences locked, overrunning and in
//!   the capacity switch's band; the checker's and the scenario's errors.

mod common;

use common::{Rng, random_point};
use orrery::report::{FreewheelNote, RatioTable, StaticsTable};
use orrery::runtime::Model;
use orrery::sim::{Results, Scenario, energy_audit, simulate};

const SOURCE: &str = include_str!("fixtures/simpson_freewheel.gear");
/// Input over output speed of 1st (and `L`): (1 + k)·… = 17/7 for k = 7/3.
const FIRST: f64 = 17.0 / 7.0;
/// Overrun drag of F1 in the fixture, N·m.
const DRAG: f64 = 0.5;

fn compiled() -> orrery::compiler::Compiled {
    orrery::compiler::compile_str(SOURCE).unwrap_or_else(|e| panic!("{e}"))
}

fn run(model: &impl Model, toml: &str) -> Results {
    let scenario = Scenario::from_toml("freewheel.toml", toml).unwrap_or_else(|e| panic!("{e}"));
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn column<'r>(results: &'r Results, name: &str) -> &'r [f64] {
    results
        .column(name)
        .unwrap_or_else(|| panic!("no column `{name}`"))
}

fn note<'n>(notes: &'n [FreewheelNote], gear: &str) -> &'n FreewheelNote {
    notes
        .iter()
        .find(|n| n.name == "F1")
        .unwrap_or_else(|| panic!("gear {gear}: no note for F1 in {notes:?}"))
}

#[test]
fn ratios_and_statics_say_where_it_carries_and_where_it_overruns() {
    let c = compiled();
    let ratios = RatioTable::of(&c.topology, false);
    let expected: [(&str, f64, &str, f64); 4] = [
        ("L", FIRST, "still", f64::NAN),
        ("1", FIRST, "carries", FIRST - 1.0),
        ("2", 10.0 / 7.0, "overruns", -0.49),
        ("3", 1.0, "overruns", -1.0),
    ];
    for (gear, ratio, mode, value) in expected {
        let row = ratios.gears.iter().find(|g| g.name == gear).unwrap();
        assert_eq!(row.dof, 1, "gear {gear}");
        assert!(
            (row.ratio.unwrap() - ratio).abs() < 1e-12,
            "gear {gear}: {row:?}"
        );
        let n = note(&row.freewheels, gear);
        assert_eq!(n.mode, mode, "gear {gear}: {n:?}");
        if value.is_nan() {
            assert_eq!(n.value, None, "gear {gear}");
        } else {
            assert!(
                (n.value.unwrap() - value).abs() < 1e-12,
                "gear {gear}: {n:?}"
            );
        }
    }
    // The statics give F1 in 1st exactly what B2 carries in `L`.
    let statics = StaticsTable::of(&c.topology);
    let torque = |gear: &str, element: &str| {
        let g = statics.gears.iter().find(|g| g.name == gear).unwrap();
        g.elements.0.iter().find(|(n, _)| n == element).unwrap().1
    };
    assert!((torque("1", "F1") - (FIRST - 1.0)).abs() < 1e-12);
    assert!((torque("L", "B2") - torque("1", "F1")).abs() < 1e-12);
    let first = statics.gears.iter().find(|g| g.name == "1").unwrap();
    assert_eq!(
        note(&first.freewheels, "1").text,
        "carries 1.429 (coast: overruns)"
    );
}

#[test]
fn a_freewheel_turned_into_its_locking_direction_is_reported() {
    // Locking forward instead, F1 would hold the rear carrier in 2nd and
    // 3rd and let it turn backward in 1st.
    let source = SOURCE.replace(
        "capacity: 2000, drag: 0.5",
        "capacity: 2000, locks: forward",
    );
    let c = orrery::compiler::compile_str(&source).unwrap_or_else(|e| panic!("{e}"));
    let ratios = RatioTable::of(&c.topology, false);
    let mode = |gear: &str| {
        let row = ratios.gears.iter().find(|g| g.name == gear).unwrap();
        (
            note(&row.freewheels, gear).mode,
            note(&row.freewheels, gear).value,
        )
    };
    assert_eq!(mode("1").0, "overruns in drive");
    assert!((mode("1").1.unwrap() + (FIRST - 1.0)).abs() < 1e-12);
    assert_eq!(mode("2").0, "would lock");
    assert!((mode("2").1.unwrap() - 0.49).abs() < 1e-12);
}

/// Full throttle from 1500 rpm in 1st, upshift to 2nd at 4500 rpm.
const UPSHIFT: &str = "name = \"fw-1-2\"\nduration = 1.2\nsample_interval = 0.001\n\
    throttle = [[0.0, 1.0]]\n[solver]\nrtol = 1e-8\natol = 1e-8\n\
    [initial]\ngear = \"1\"\ninput_rpm = 1500.0\n\
    [controller]\norder = [\"1\", \"2\"]\nupshift_rpm = [4500.0]\nsettle = 0.3\n";

#[test]
fn it_drives_in_first_and_lets_go_as_the_second_gear_brake_takes_over() {
    let m = compiled().audited().model();
    let r = run(&m, UPSHIFT);
    let t = r.time();
    let (w_in, w_out) = (column(&r, "omega_inp"), column(&r, "omega_out"));
    let (torque, slip) = (column(&r, "T_F1"), column(&r, "slip_F1"));
    let b1 = column(&r, "F_N_B1");
    let start = r
        .events
        .iter()
        .find(|e| e.kind == "shift_start")
        .expect("an upshift")
        .t;
    assert!(
        r.events
            .iter()
            .any(|e| e.detail.contains("shift 1 → 2: B1 on at")),
        "{:?}",
        r.events
    );
    // In 1st (after the start-up transient): the 1st-gear ratio, F1 locked
    // (its slip ≈ 0) and carrying torque in its locking direction.
    let mut carried = f64::INFINITY;
    for k in (0..t.len()).filter(|&k| t[k] > 0.05 && t[k] < start) {
        let ratio = w_in[k] / w_out[k];
        assert!(
            (ratio / FIRST - 1.0).abs() < 1e-3,
            "t = {}: ratio {ratio}",
            t[k]
        );
        assert!(slip[k].abs() < 1e-3, "t = {}: slip {}", t[k], slip[k]);
        carried = carried.min(torque[k]);
    }
    assert!(
        carried > 20.0 * DRAG,
        "F1 carried at least {carried} N·m in 1st"
    );
    // B1 takes the reaction over; once it holds, F1 overruns and carries
    // nothing but its drag — without any release command.
    let taken = (0..t.len())
        .find(|&k| t[k] > start && b1[k] > 0.0 && slip[k] < -1.0)
        .expect("F1 overruns during the shift");
    assert!(
        t[taken] < start + 0.5 && t.len() - taken > 500,
        "F1 let go at {}",
        t[taken]
    );
    for k in taken..t.len() {
        assert!(
            torque[k] <= 0.0 && torque[k] >= -DRAG * (1.0 + 1e-3),
            "t = {}: T_F1 = {}",
            t[k],
            torque[k]
        );
    }
    let last = t.len() - 1;
    assert!((w_in[last] / w_out[last] / (10.0 / 7.0) - 1.0).abs() < 1e-3);
    // The energy audit: the freewheel's work T·ω_lock is in W_clutches.
    let audit = energy_audit(&m, &r).expect("an audit model");
    let turned =
        audit.kinetic_change_j.abs() + audit.dissipated_j.iter().map(|d| d.1.abs()).sum::<f64>();
    assert!(audit.residual_j.abs() <= 1e-6 * turned, "{audit:?}");
    assert!(audit.engine_work_j > 1e4, "{audit:?}");
}

/// Throttle closed at 3000 rpm in `gear`, one second.
fn coast(gear: &str) -> String {
    format!(
        "name = \"coast-{gear}\"\nduration = 1.0\nsample_interval = 0.002\n\
         throttle = [[0.0, 0.0]]\n[solver]\nrtol = 1e-8\natol = 1e-8\n\
         [initial]\ngear = \"{gear}\"\ninput_rpm = 3000.0\n"
    )
}

#[test]
fn coasting_in_first_it_overruns_so_the_engine_does_not_brake() {
    // The load side as a vehicle sees it: much momentum, little drag (with
    // the rig's light output and strong load, the input's inertia would drive
    // the output even with the throttle closed, and F1 would rightly lock).
    let source = SOURCE
        .replace(
            "output member out { inertia: 0.1 }",
            "output member out { inertia: 2.0 }",
        )
        .replace(
            "load drag on out { viscous: 0.5 }",
            "load drag on out { viscous: 0.05 }",
        );
    let m = orrery::compiler::compile_str(&source)
        .unwrap_or_else(|e| panic!("{e}"))
        .model();
    let free = run(&m, &coast("1"));
    let held = run(&m, &coast("L"));
    let last = free.len() - 1;
    let t = free.time();
    let (torque, slip) = (column(&free, "T_F1"), column(&free, "slip_F1"));
    for k in (0..t.len()).filter(|&k| t[k] > 0.05) {
        assert!(
            torque[k] <= 0.0 && torque[k] >= -DRAG * (1.0 + 1e-3),
            "t = {}: T_F1 = {}",
            t[k],
            torque[k]
        );
    }
    assert!(slip[last] < -1.0, "F1 overruns: slip {}", slip[last]);
    // `L` keeps the ratio and slows the output with the engine's friction;
    // in 1st the input falls behind and the output runs on.
    let ratio = |r: &Results, k: usize| column(r, "omega_inp")[k] / column(r, "omega_out")[k];
    assert!((ratio(&held, last) / FIRST - 1.0).abs() < 1e-3);
    assert!(
        ratio(&free, last) < 0.95 * FIRST,
        "ratio {}",
        ratio(&free, last)
    );
    let out = |r: &Results| column(r, "omega_out")[last];
    assert!(
        out(&free) > 1.05 * out(&held),
        "{} vs {}",
        out(&free),
        out(&held)
    );
}

/// Every column of the analytic Jacobian against a five-point stencil; the
/// wind-up column with a step of 1 % of T_band/c (≈ 3e-10 rad), the scale on
/// which the capacity switch and the overrun rate c·|ω_lock|/g curve (the
/// shared helper's step, 1e-9 rad, is too coarse for them).
fn assert_jacobian_matches(
    m: &impl Model,
    x: &[f64],
    u: &[f64],
    du: &[f64],
    z: usize,
    zh: f64,
    what: &str,
) {
    let n = x.len();
    let mut jac = vec![0.0; n * n];
    m.jacobian(0.0, x, u, du, &mut jac);
    for j in 0..n {
        let h = if j == z {
            zh
        } else {
            1e-6 * x[j].abs().max(1e-3)
        };
        let f = |dx: f64| {
            let mut xs = x.to_vec();
            xs[j] += dx;
            let mut out = vec![0.0; n];
            m.rhs(0.0, &xs, u, du, &mut out);
            out
        };
        let (f2, f1, b1, b2) = (f(2.0 * h), f(h), f(-h), f(-2.0 * h));
        for i in 0..n {
            let fd = (-f2[i] + 8.0 * f1[i] - 8.0 * b1[i] + b2[i]) / (12.0 * h);
            let a = jac[i * n + j];
            // Relative 1e-6, plus the stencil's rounding error of f_i itself.
            let scale = f2[i].abs().max(b2[i].abs());
            let rounding = 100.0 * f64::EPSILON * scale / h;
            assert!(
                (fd - a).abs() <= 1e-6 * (1.0 + a.abs().max(fd.abs())) + rounding,
                "{what}: ∂f{i}/∂x{j}: analytic {a}, five-point {fd}"
            );
        }
    }
}

#[test]
fn the_jacobian_matches_finite_differences_locked_overrunning_and_in_the_band() {
    let m = compiled().model();
    let d = m.description();
    let fw = &d.freewheels[0];
    let (c, z) = (m.param(fw.stiffness), fw.windup.index());
    let band = m.param(d.param("T_band_F1").expect("the band parameter"));
    let mut rng = Rng::new(17);
    for case in 0..60 {
        let (mut x, u, du) = random_point(&mut rng, &d);
        // Locked at a fraction of the capacity, overrunning at −T_drag, and
        // inside the capacity switch's band (|c·z| within a few T_band).
        x[z] = match case % 3 {
            0 => rng.uniform(10.0, 1900.0) / c,
            1 => -DRAG / c * rng.uniform(0.9, 1.1),
            _ => rng.uniform(-3.0, 3.0) * band / c,
        };
        assert_jacobian_matches(&m, &x, &u, &du, z, 1e-2 * band / c, &format!("case {case}"));
    }
}

#[test]
fn bad_freewheels_are_errors_at_their_tokens() {
    let bad = SOURCE.replace(
        "freewheel F1 on carrier_r { capacity: 2000, drag: 0.5 }",
        "freewheel F1 on carrier_r { capacity: 2000, drag: 2500, locks: sideways }\n\
         freewheel F2 on carrier_r { capacity: -1 }\n\
         freewheel F3 from sun to sun { capacity: 10 }",
    );
    let errors = orrery::compiler::compile_str(&bad)
        .err()
        .expect("errors")
        .to_string();
    for expected in [
        "drag of freewheel `F1` must be below its capacity (2500 N·m ≥ 2000 N·m)",
        "locks of freewheel `F1` must be `backward` or `forward` (the rotation of `to` it blocks), found `sideways`",
        "capacity of freewheel `F2` must be positive (got -1)",
        "freewheel `F3` cannot act: both ends are member `sun`",
    ] {
        assert!(
            errors.contains(expected),
            "missing `{expected}` in:\n{errors}"
        );
    }
    // A scenario cannot command a freewheel's pressure.
    let m = compiled().model();
    let toml = format!("{}[pressure]\nF1 = [[0.0, 5.0]]\n", coast("1"));
    let scenario = Scenario::from_toml("f.toml", &toml).unwrap();
    let err = simulate(&m, &scenario, &mut |_| {})
        .expect_err("an error")
        .to_string();
    assert!(
        err.contains("key `pressure.F1`: `F1` is a freewheel of model `SimpsonFreewheel`: it has no pressure to command"),
        "{err}"
    );
}

/// The fixture's equation listing, reviewed: F1's wind-up state, its torque
/// limit switching between capacity and drag, its torque on the rear carrier
/// (+T_F1: it locks against backward rotation) and its power T·ω_lock.
#[test]
fn listing_snapshot() {
    insta::assert_snapshot!("simpson_freewheel_listing", compiled().listing());
}
