//! The figures of `orrery::plot` on synthetic results: files exist, are
//! PNG and SVG with the axis labels, and missing columns are errors naming
//! the column.
#![cfg(feature = "cli")]

use orrery::plot::scenario_figures;
use orrery::sim::{Column, Event, Results, RunStats};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// A synthetic column: name, unit and its value over time.
type Spec<'a> = (&'a str, &'a str, &'a dyn Fn(f64) -> f64);

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Results with `t` in `[0, duration]` and one column per (name, unit, f(t)).
fn results(scenario: &str, duration: f64, samples: usize, columns: &[Spec<'_>]) -> Results {
    let t: Vec<f64> = (0..samples)
        .map(|k| duration * k as f64 / (samples - 1) as f64)
        .collect();
    let mut cols = vec![Column {
        name: "t".into(),
        unit: "s".into(),
    }];
    let mut data = vec![t.clone()];
    for (name, unit, f) in columns {
        cols.push(Column {
            name: (*name).into(),
            unit: (*unit).into(),
        });
        data.push(t.iter().map(|&t| f(t)).collect());
    }
    Results {
        scenario: scenario.into(),
        model: "NineSpeed".into(),
        columns: cols,
        data,
        events: Vec::new(),
        stats: RunStats::default(),
        layout: Default::default(),
    }
}

fn rpm(n: f64) -> f64 {
    n * 2.0 * PI / 60.0
}

/// A smooth step from 0 to 1 between a and b.
fn ramp(t: f64, a: f64, b: f64) -> f64 {
    ((t - a) / (b - a)).clamp(0.0, 1.0)
}

fn take_off() -> Results {
    results(
        "take-off",
        3.0,
        400,
        &[
            ("omega_in", "rad/s", &|t| {
                rpm(1000.0 + 1500.0 * ramp(t, 0.0, 0.5) - 300.0 * ramp(t, 0.5, 1.1))
            }),
            ("omega_c3b4", "rad/s", &|t| {
                rpm(2200.0 * ramp(t, 0.0, 1.1) + 400.0 * ramp(t, 1.1, 3.0)) / 5.597
            }),
            ("omega_b2", "rad/s", &|t| {
                rpm(-900.0 * (1.0 - ramp(t, 0.0, 1.1)))
            }),
            ("p_FC1", "Pa", &|t| {
                1e5 * (1.5 + 13.5 * ramp(t, 0.0, 1.0) + 5.0 * ramp(t, 1.0, 1.5))
            }),
            ("mu_FC1", "", &|t| {
                if t < 1.1 {
                    0.125
                } else {
                    0.125 * (-(t - 1.1) * 3.0).exp()
                }
            }),
            ("T_FC1", "N*m", &|t| {
                900.0 * ramp(t, 0.0, 0.3) - 300.0 * ramp(t, 0.6, 1.1)
            }),
        ],
    )
}

fn shift() -> Results {
    type Owned = (String, &'static str, Box<dyn Fn(f64) -> f64>);
    let mut cols: Vec<Owned> = vec![
        (
            "v_vehicle".into(),
            "m/s",
            Box::new(|t| (50.0 + 4.0 * t) / 3.6),
        ),
        (
            "omega_in".into(),
            "rad/s",
            Box::new(|t| rpm(3000.0 - 600.0 * ramp(t, 1.3, 1.8))),
        ),
        (
            "omega_c3b4".into(),
            "rad/s",
            Box::new(|t| rpm(1985.0 + 10.0 * t)),
        ),
        (
            "P_in".into(),
            "W",
            Box::new(|t| 150e3 + 40e3 * (ramp(t, 1.3, 1.5) - ramp(t, 1.5, 1.8))),
        ),
        (
            "P_shaft_1".into(),
            "W",
            Box::new(|t| 70e3 - 10e3 * ramp(t, 1.0, 1.3)),
        ),
        (
            "P_shaft_2".into(),
            "W",
            Box::new(|t| 70e3 - 10e3 * ramp(t, 1.0, 1.3)),
        ),
        (
            "p_FC1".into(),
            "Pa",
            Box::new(|t| 1e5 * (20.0 - 14.0 * ramp(t, 0.9, 1.0) - 6.0 * ramp(t, 1.0, 1.3))),
        ),
        (
            "p_FC2".into(),
            "Pa",
            Box::new(|t| {
                1e5 * (2.0 * ramp(t, 0.95, 1.0)
                    + 8.0 * ramp(t, 1.0, 1.3)
                    + 10.0 * ramp(t, 1.3, 1.8))
            }),
        ),
    ];
    for set in 1..=4 {
        let s = set as f64;
        cols.push((
            format!("P_a{set}"),
            "W",
            Box::new(move |t| 30e3 * s * (1.0 - ramp(t, 1.0, 2.0))),
        ));
        cols.push((
            format!("P_b{set}"),
            "W",
            Box::new(move |t| -50e3 * s + 20e3 * ramp(t, 1.0, 2.0)),
        ));
        cols.push((
            format!("P_c{set}"),
            "W",
            Box::new(move |t| 20e3 * s + 10e3 * (t * 3.0).sin()),
        ));
    }
    let refs: Vec<Spec<'_>> = cols
        .iter()
        .map(|(n, u, f)| (n.as_str(), *u, f.as_ref()))
        .collect();
    results("shift-4-5", 3.0, 600, &refs)
}

fn full_throttle(with_gear_column: bool) -> Results {
    let gear = |t: f64| (1.0 + (t / 6.0).floor()).min(9.0);
    let omega = move |t: f64| rpm(1000.0 + 4500.0 * ((t % 6.0) / 6.0).sqrt());
    let mut r = if with_gear_column {
        results(
            "full-throttle",
            60.0,
            6000,
            &[
                ("omega_in", "rad/s", &omega),
                ("v_vehicle", "m/s", &|t| 60.0 * (1.0 - (-t / 25.0).exp())),
                ("gear", "", &gear),
            ],
        )
    } else {
        results(
            "full-throttle",
            60.0,
            6000,
            &[
                ("omega_in", "rad/s", &omega),
                ("v_vehicle", "m/s", &|t| 60.0 * (1.0 - (-t / 25.0).exp())),
            ],
        )
    };
    if !with_gear_column {
        r.events = (1..=9)
            .map(|g| Event {
                t: 6.0 * (g - 1) as f64,
                kind: "gear".into(),
                subject: g.to_string(),
                detail: format!("gear {g} engaged"),
            })
            .collect();
    }
    r
}

fn check_figure(paths: &[PathBuf], dir: &Path, stem: &str, labels: &[&str]) {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    assert_eq!(paths, [png.clone(), svg.clone()]);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{}", png.display());
    assert!(
        bytes.len() > 20_000 && bytes.len() < 5_000_000,
        "{}: {} bytes",
        png.display(),
        bytes.len()
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"), "{}", svg.display());
    assert!(
        text.len() < 3_000_000,
        "{}: {} bytes",
        svg.display(),
        text.len()
    );
    for label in labels.iter().chain(&["Time t [s]"]) {
        assert!(text.contains(label), "{} lacks `{label}`", svg.display());
    }
    // `ORRERY_KEEP_PLOTS=dir` keeps a copy of the figures to look at.
    if let Some(keep) = std::env::var_os("ORRERY_KEEP_PLOTS") {
        std::fs::create_dir_all(&keep).unwrap();
        for path in paths {
            std::fs::copy(path, Path::new(&keep).join(path.file_name().unwrap())).unwrap();
        }
    }
    // No temporary files left behind.
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left over: {name}");
    }
}

#[test]
fn take_off_figure() {
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&take_off(), dir.path()).unwrap();
    check_figure(
        &paths,
        dir.path(),
        "take-off",
        &[
            "Pressure p [bar]",
            "Friction coefficient μ [–]",
            "Torque T [N·m]",
            "Speed n [rpm]",
            "output × u1 (u1 = 5.597)",
            "FC1 rotating part (b2)",
        ],
    );
}

#[test]
fn shift_figure() {
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&shift(), dir.path()).unwrap();
    check_figure(
        &paths,
        dir.path(),
        "shift-4-5",
        &[
            "Velocity v [km/h]",
            "Speed n [rpm]",
            "Power P [kW]",
            "Pressure p [bar]",
            "Powers at the elements of EG1",
            "Powers at the elements of EG4",
            "carrier b3",
        ],
    );
}

#[test]
fn full_throttle_figure_from_a_gear_column_and_from_events() {
    for with_column in [true, false] {
        let dir = tempfile::tempdir().unwrap();
        let paths = scenario_figures(&full_throttle(with_column), dir.path()).unwrap();
        check_figure(
            &paths,
            dir.path(),
            "full-throttle",
            &["Speed n [rpm]", "Gear [–]", "Velocity v [km/h]"],
        );
    }
}

#[test]
fn other_scenarios_get_a_speeds_and_velocity_figure() {
    let dir = tempfile::tempdir().unwrap();
    let mut r = full_throttle(true);
    r.scenario = "my run/1".into();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    check_figure(
        &paths,
        dir.path(),
        "my_run_1",
        &["Speed n [rpm]", "Velocity v [km/h]"],
    );
}

#[test]
fn columns_in_display_units_are_used_as_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let mut r = take_off();
    for c in &mut r.columns {
        if c.name == "p_FC1" {
            c.unit = "bar".into();
        }
    }
    let i = r.columns.iter().position(|c| c.name == "p_FC1").unwrap();
    r.data[i] = r.data[i].iter().map(|p| p * 1e-5).collect();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    assert_eq!(paths.len(), 2);
}

#[test]
fn a_missing_column_is_an_error_naming_it() {
    let cases: [(Results, &str); 4] = [
        (take_off(), "mu_FC1"),
        (shift(), "P_c3"),
        (full_throttle(true), "v_vehicle"),
        (full_throttle(true), "omega_in"),
    ];
    for (mut r, missing) in cases {
        let i = r.columns.iter().position(|c| c.name == missing).unwrap();
        r.columns.remove(i);
        r.data.remove(i);
        let dir = tempfile::tempdir().unwrap();
        let err = scenario_figures(&r, dir.path()).unwrap_err();
        assert!(err.contains(&format!("`{missing}`")), "{err}");
        assert!(err.contains(&format!("{}.png", r.scenario)), "{err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

#[test]
fn full_throttle_without_any_gear_information_is_an_error() {
    let mut r = full_throttle(false);
    r.events.clear();
    let dir = tempfile::tempdir().unwrap();
    let err = scenario_figures(&r, dir.path()).unwrap_err();
    assert!(err.contains("`gear`"), "{err}");
}

#[test]
fn an_unwritable_directory_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no such dir");
    let err = scenario_figures(&take_off(), &missing).unwrap_err();
    assert!(err.contains("take-off.png"), "{err}");
}

#[test]
fn empty_results_are_an_error() {
    let mut r = take_off();
    for col in &mut r.data {
        col.clear();
    }
    let dir = tempfile::tempdir().unwrap();
    assert!(scenario_figures(&r, dir.path()).is_err());
}
