//! Shift-quality metrics of simulated shifts (`orrery::sim::metrics`): the
//! power-on 4 → 5 upshift of the nine-speed vehicle (plain pressure
//! profiles, no controller) and the Simpson rig's controller-driven run-up
//! (no vehicle), checked against quantities computed independently of the
//! metrics code: the energy audit's own clutch-dissipation quadrature, a
//! finite difference of the acceleration samples, the speeds at the
//! synchronisation time, a run sampled four times as coarsely; and
//! `orrery simulate` writing them into summary.json.

use assert_cmd::Command;
use orrery::models::nine_speed_audit::{self, NineSpeedAudit};
use orrery::models::simpson_audit::{self, SimpsonAudit};
use orrery::sim::metrics::{MetricOptions, ShiftMetrics, interpolate, metric_names, shift_metrics};
use orrery::sim::{Results, Scenario, SimError, simulate};
use std::fs;

fn shift_4_5(sample_interval: f64) -> Results {
    let model = NineSpeedAudit::new([0.0; nine_speed_audit::M]);
    let mut s = Scenario::built_in("shift-4-5").unwrap();
    s.sample_interval = sample_interval;
    simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn only_shift(r: &Results) -> ShiftMetrics {
    let m = shift_metrics(r, &MetricOptions::default());
    assert_eq!(m.len(), 1, "{m:#?}");
    m.into_iter().next().unwrap()
}

fn column<'a>(r: &'a Results, name: &str) -> &'a [f64] {
    r.column(name)
        .unwrap_or_else(|| panic!("no column `{name}`"))
}

#[test]
fn the_4_5_upshift_is_found_in_the_pressure_profiles_and_its_phases_add_up() {
    let r = shift_4_5(1e-3);
    let m = only_shift(&r);
    assert_eq!((m.from.as_str(), m.to.as_str()), ("4", "5"));
    assert_eq!(m.off_going, ["FC1"]);
    assert_eq!(m.on_coming, ["FC2"]);
    assert_eq!(m.motion, "vehicle");
    // The command is FC1's first corner (0.9 s); FC2's command rises at
    // 0.95 s, so its clamp force cannot be positive before then.
    assert!(
        (m.command_time_s - 0.9).abs() < 1e-9,
        "{}",
        m.command_time_s
    );
    let fill = m.fill_delay_s.unwrap();
    let torque = m.torque_phase_s.unwrap();
    let inertia = m.inertia_phase_s.unwrap();
    let shift = m.shift_time_s.unwrap();
    assert!((0.05..0.2).contains(&fill), "fill {fill}");
    assert!(torque > 0.0 && inertia > 0.0, "{torque} {inertia}");
    assert!(
        (fill + torque + inertia - shift).abs() < 1e-12,
        "{fill} + {torque} + {inertia} vs {shift}"
    );
    // FC2 locks (the simulator's lock event, |slip| < 0.5 rad/s) right
    // after synchronisation within 10 rpm ≈ 1.05 rad/s of the input speed.
    let lock = r
        .events_of("lock")
        .find(|e| e.subject == "FC2")
        .expect("FC2 locks")
        .t;
    let t_sync = m.command_time_s + shift;
    assert!(
        t_sync <= lock && lock - t_sync < 0.005,
        "sync {t_sync}, lock {lock}"
    );
    // At t_sync the input speed is 10 rpm above the 5th gear's speed.
    let ratio = r.layout.gear_ratios.iter().find(|g| g.0 == "5").unwrap().1;
    let t = r.time();
    let gap = interpolate(t, &r.data[r.layout.input_speed], t_sync)
        - ratio * interpolate(t, &r.data[r.layout.output_speed], t_sync);
    let ten_rpm = 10.0 * std::f64::consts::PI / 30.0;
    assert!((gap - ten_rpm).abs() < 0.02 * ten_rpm, "gap {gap} rad/s");
    // At the end of the torque phase FC1 carries no torque.
    let t_free = m.command_time_s + fill + torque;
    let tq = interpolate(t, column(&r, "T_FC1"), t_free);
    assert!(tq.abs() < 1.0, "T_FC1 = {tq} N·m at {t_free}");
    // The window holds the lock-up; the acceleration sags in the torque
    // phase and peaks at the lock-up, above where it settles in 5th.
    let [t0, t1] = m.window_s;
    assert!(
        t0 == m.command_time_s && t1 > lock + 0.05 && t1 < 1.5,
        "{t0} {t1}"
    );
    let a = column(&r, "a_vehicle");
    let (before, after) = (a[r.index_at(0.85)], a[r.index_at(t1)]);
    let (lo, hi) = (m.accel_min.unwrap(), m.accel_max.unwrap());
    assert!(
        lo < after && after < before && before < hi,
        "{lo} {after} {before} {hi}"
    );
    assert!(m.peak_jerk.unwrap() > m.rms_jerk.unwrap() && m.rms_jerk.unwrap() > 0.0);
    assert!(m.torque_dip.unwrap() > 0.0 && m.lockup_overshoot.unwrap() > 0.0);
    // No friction area given: no specific quantities; no thermal model.
    for e in &m.elements {
        assert_eq!(e.specific_energy_j_m2, None);
        assert_eq!(e.peak_temperature_k, None);
    }
    // fields() lists what metric_names() names for this model.
    let names: Vec<String> = r.layout.elements.iter().map(|e| e.name.clone()).collect();
    let fields: Vec<String> = m.fields().into_iter().map(|f| f.0).collect();
    assert_eq!(fields, metric_names(&names));
}

#[test]
fn the_clutch_energies_match_the_audit_quadrature_over_the_window() {
    let r = shift_4_5(1e-3);
    let m = only_shift(&r);
    let [t0, t1] = m.window_s;
    // The audit model integrates Σ T·ω_slip as a state (by the integrator,
    // not from the samples): its change over the window.
    let w = column(&r, "W_clutches");
    let t = r.time();
    let audit = interpolate(t, w, t1) - interpolate(t, w, t0);
    let energy = |name: &str| m.elements.iter().find(|e| e.name == name).unwrap().energy_j;
    let shifting = energy("FC1") + energy("FC2");
    assert!(audit > 1000.0, "{audit}");
    assert!(
        (shifting / audit - 1.0).abs() < 0.01,
        "FC1 + FC2 {shifting} J vs audit {audit} J"
    );
    // The elements that stay locked dissipate next to nothing.
    for name in ["FC3", "FC4", "FC5", "FC6"] {
        assert!(
            energy(name).abs() < 1e-3 * audit,
            "{name}: {}",
            energy(name)
        );
    }
}

#[test]
fn the_shift_time_does_not_depend_on_the_sample_interval() {
    let fine = only_shift(&shift_4_5(1e-3));
    let coarse = only_shift(&shift_4_5(4e-3));
    let (a, b) = (fine.shift_time_s.unwrap(), coarse.shift_time_s.unwrap());
    assert!((a - b).abs() < 4e-3, "{a} s at 1 ms, {b} s at 4 ms");
    // Interpolated between samples, it is much closer than one sample.
    assert!((a - b).abs() < 1e-3, "{a} s at 1 ms, {b} s at 4 ms");
    let (a, b) = (fine.fill_delay_s.unwrap(), coarse.fill_delay_s.unwrap());
    assert!((a - b).abs() < 4e-3, "fill {a} vs {b}");
}

#[test]
fn the_jerk_column_is_the_derivative_of_the_acceleration_column() {
    // Finely sampled (dense output: the same trajectory), so a centred
    // difference of the acceleration samples is accurate where the
    // acceleration is smooth: away from the profiles' corners (0.9, 0.95,
    // 1.0, 1.3 s) and the lock/unlock events.
    let h = 2e-4;
    let r = shift_4_5(h);
    let m = only_shift(&r);
    let [t0, t1] = m.window_s;
    let (t, a, j) = (
        r.time(),
        column(&r, "a_vehicle"),
        column(&r, "jerk_vehicle"),
    );
    let mut kinks = vec![0.9, 0.95, 1.0, 1.3];
    kinks.extend(
        r.events
            .iter()
            .filter(|e| e.kind == "lock" || e.kind == "unlock")
            .map(|e| e.t),
    );
    let mut compared = 0;
    let mut curved = 0;
    for k in 2..t.len() - 2 {
        if t[k] < t0 || t[k] > t1 || kinks.iter().any(|c| (t[k] - c).abs() < 2e-3) {
            continue;
        }
        let fd = (a[k + 1] - a[k - 1]) / (2.0 * h);
        // The centred difference's own error, h²/6·a''', with a''' from the
        // acceleration samples (not the jerk column): the driveline rings
        // after the lock-up, so it matters there.
        let own = (a[k + 2] - 2.0 * a[k + 1] + 2.0 * a[k - 1] - a[k - 2]) / (12.0 * h);
        let tol = 1e-2 * (1.0 + j[k].abs());
        if own.abs() > tol {
            curved += 1;
        }
        assert!(
            (fd - j[k]).abs() <= tol + 3.0 * own.abs(),
            "t = {}: jerk {} vs finite difference {fd} (its error ≈ {own})",
            t[k],
            j[k]
        );
        compared += 1;
    }
    assert!(compared > 1500, "{compared} samples compared");
    // The allowance for curvature is needed at a few samples only.
    assert!(curved * 20 < compared, "{curved} of {compared}");
    // The peak jerk is the largest |jerk| sample of the window (up to the
    // interpolated ends).
    let peak = (0..t.len())
        .filter(|&k| t[k] >= t0 && t[k] <= t1)
        .map(|k| j[k].abs())
        .fold(0.0, f64::max);
    assert!((m.peak_jerk.unwrap() - peak).abs() < 1e-9 * peak, "{peak}");
}

#[test]
fn a_controller_run_on_a_rig_reports_every_shift_with_the_output_members_motion() {
    let model = SimpsonAudit::new([0.0; simpson_audit::M]);
    let s = Scenario::built_in("simpson-1-2-3").unwrap();
    let r = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.column("alpha_out").is_some() && r.column("jerk_out").is_some());
    assert!(r.column("a_vehicle").is_none());
    let mut options = MetricOptions::default();
    options.friction_area_m2.insert("B1".into(), 0.02);
    let m = shift_metrics(&r, &options);
    let starts: Vec<f64> = r.events_of("shift_start").map(|e| e.t).collect();
    assert_eq!(m.len(), starts.len());
    let pairs: Vec<(&str, &str)> = m.iter().map(|m| (m.from.as_str(), m.to.as_str())).collect();
    assert_eq!(pairs, [("1", "2"), ("2", "3")]);
    for (m, t) in m.iter().zip(&starts) {
        assert_eq!(m.motion, "output");
        assert_eq!(m.command_time_s, *t);
        let (fill, torque, inertia, shift) = (
            m.fill_delay_s.unwrap(),
            m.torque_phase_s.unwrap(),
            m.inertia_phase_s.unwrap(),
            m.shift_time_s.unwrap(),
        );
        assert!((fill + torque + inertia - shift).abs() < 1e-12, "{m:#?}");
        assert!(shift > 0.0 && shift < 1.0, "{m:#?}");
    }
    // 1 → 2 releases B2 and applies B1 (C1 stays).
    assert_eq!(m[0].off_going, ["B2"]);
    assert_eq!(m[0].on_coming, ["B1"]);
    let b1 = m[0].elements.iter().find(|e| e.name == "B1").unwrap();
    assert!(b1.energy_j > 0.0);
    let specific = b1.specific_energy_j_m2.unwrap();
    assert!((specific - b1.energy_j / 0.02).abs() < 1e-9 * specific);
    assert!(b1.peak_specific_power_w_m2.unwrap() > 0.0);
    let b2 = m[0].elements.iter().find(|e| e.name == "B2").unwrap();
    assert_eq!(b2.specific_energy_j_m2, None);
}

#[test]
fn the_metrics_table_is_checked() {
    let base = include_str!("../scenarios/shift-4-5.toml");
    let parse = |extra: &str| Scenario::from_toml("s.toml", &format!("{base}\n[metrics]\n{extra}"));
    let s = parse("sync_threshold_rpm = 5\nfriction_area_m2 = { FC2 = 0.03 }").unwrap();
    assert_eq!(s.metrics.sync_threshold_rpm, 5.0);
    assert_eq!(s.metrics.friction_area_m2["FC2"], 0.03);
    for (extra, key) in [
        ("sync_threshold_rpm = 0", "metrics.sync_threshold_rpm"),
        (
            "friction_area_m2 = { FC2 = -1 }",
            "metrics.friction_area_m2.FC2",
        ),
        ("window = 1", "window"),
    ] {
        let e = parse(extra).expect_err(extra).to_string();
        assert!(e.contains("s.toml") && e.contains(key), "{extra}: {e}");
    }
    // An element the model does not have is an error of the run, naming
    // the key and the model's elements.
    let s = parse("friction_area_m2 = { FC9 = 0.03 }").unwrap();
    let model = NineSpeedAudit::new([0.0; nine_speed_audit::M]);
    let e = simulate(&model, &s, &mut |_| {}).expect_err("FC9 is unknown");
    assert!(matches!(e, SimError::Scenario { .. }), "{e}");
    let e = e.to_string();
    assert!(
        e.contains("metrics.friction_area_m2.FC9") && e.contains("FC1"),
        "{e}"
    );
}

#[test]
fn simulate_writes_the_shift_metrics_into_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("shift.toml");
    fs::write(
        &scenario,
        format!(
            "{}\n[metrics]\nfriction_area_m2 = {{ FC2 = 0.03 }}\n",
            include_str!("../scenarios/shift-4-5.toml")
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_orrery"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["simulate", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--no-plots")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("shift 4 → 5 at 0.900 s"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let shifts = summary["shifts"].as_array().expect("a list of shifts");
    assert_eq!(shifts.len(), 1);
    let s = &shifts[0];
    assert_eq!(
        (s["from"].as_str(), s["to"].as_str()),
        (Some("4"), Some("5"))
    );
    for key in [
        "command_time_s",
        "fill_delay_s",
        "torque_phase_s",
        "inertia_phase_s",
        "shift_time_s",
        "accel_min_m_s2",
        "accel_max_m_s2",
        "peak_jerk_m_s3",
        "rms_jerk_m_s3",
        "torque_dip_Nm",
        "lockup_overshoot_Nm",
    ] {
        assert!(s[key].is_number(), "{key}: {s}");
    }
    // The same numbers as the library computes for the built-in scenario.
    let lib = only_shift(&shift_4_5(1e-3));
    let shift = s["shift_time_s"].as_f64().unwrap();
    assert!((shift - lib.shift_time_s.unwrap()).abs() < 1e-12, "{shift}");
    let fc2 = s["elements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "FC2")
        .unwrap();
    let energy = fc2["energy_J"].as_f64().unwrap();
    let specific = fc2["specific_energy_J_m2"].as_f64().unwrap();
    assert!((specific - energy / 0.03).abs() < 1e-9 * specific, "{fc2}");
    assert!(fc2["peak_temperature_K"].is_null());
    let fc1 = &s["elements"][0];
    assert_eq!(fc1["name"], "FC1");
    assert!(fc1["specific_energy_J_m2"].is_null() && fc1["energy_J"].is_number());
    // The acceleration and jerk are columns of results.csv.
    let columns: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("columns.json")).unwrap()).unwrap();
    let units: Vec<(String, String)> = columns
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().into(),
                c["unit"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert!(
        units.contains(&("a_vehicle".into(), "m/s²".into())),
        "{units:?}"
    );
    assert!(
        units.contains(&("jerk_vehicle".into(), "m/s³".into())),
        "{units:?}"
    );
}
