//! The figures of `orrery::plot` on synthetic results of two models with
//! filled layouts — one shaped like the nine-speed gearbox (six elements,
//! four gear sets, a vehicle), one small (`C1 C2 B1`, gear sets `front` and
//! `rear`, a test-rig load, column names of another style): files exist,
//! are PNG and SVG with the axis labels, the panels are those the layout
//! calls for, and broken layouts are errors naming the file and the
//! quantity.
#![cfg(feature = "cli")]

use orrery::plot::{FigureOutline, figure_panels, scenario_figures};
use orrery::sim::{Column, ElementColumns, Event, GearSetColumns, Layout, Results, RunStats};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

type F = Box<dyn Fn(f64) -> f64>;

/// A signal of time, boxed.
fn sig(g: impl Fn(f64) -> f64 + 'static) -> F {
    Box::new(g)
}

fn rpm(n: f64) -> f64 {
    n * 2.0 * PI / 60.0
}

/// A linear step from 0 to 1 between a and b.
fn ramp(t: f64, a: f64, b: f64) -> f64 {
    ((t - a) / (b - a)).clamp(0.0, 1.0)
}

/// A shift element of a synthetic model: its sides and its signals (slip
/// and power follow from the sides' speeds and the torque).
struct ElementSpec {
    name: &'static str,
    /// `None`: a brake (the housing).
    from: Option<&'static str>,
    to: &'static str,
    command: F,
    pressure: F,
    mu: F,
    torque: F,
}

fn element(
    name: &'static str,
    from: Option<&'static str>,
    to: &'static str,
    command: impl Fn(f64) -> f64 + Clone + 'static,
) -> ElementSpec {
    let lagged = command.clone();
    ElementSpec {
        name,
        from,
        to,
        command: sig(command),
        pressure: sig(move |t| lagged((t - 0.03).max(0.0))),
        mu: sig(|t| 0.125 * (1.0 - 0.2 * (3.0 * t).sin())),
        torque: sig(|t| 300.0 * (2.0 * t).cos()),
    }
}

/// A synthetic model and run. Column names come from `name(kind, of)`, so
/// the two models spell them differently; the plots must not care.
struct Synth {
    scenario: &'static str,
    model: &'static str,
    duration: f64,
    samples: usize,
    name: fn(&str, &str) -> String,
    /// Member speeds, rad/s.
    members: Vec<(&'static str, F)>,
    input: &'static str,
    output: &'static str,
    elements: Vec<ElementSpec>,
    /// Gear sets: name, members on sun, carrier, ring, torques on them.
    sets: Vec<(&'static str, [&'static str; 3], [F; 3])>,
    vehicle: Option<F>,
    engine_torque: Option<F>,
    gear: F,
    gear_ratios: Vec<(&'static str, f64)>,
    events: Vec<Event>,
}

impl Synth {
    fn build(self) -> Results {
        let t: Vec<f64> = (0..self.samples)
            .map(|k| self.duration * k as f64 / (self.samples - 1) as f64)
            .collect();
        let mut columns = vec![Column {
            name: "t".into(),
            unit: "s".into(),
        }];
        let mut data = vec![t.clone()];
        let mut push = |name: String, unit: &str, values: Vec<f64>| {
            columns.push(Column {
                name,
                unit: unit.into(),
            });
            data.push(values);
            data.len() - 1
        };
        let sample = |f: &F| t.iter().map(|&t| f(t)).collect::<Vec<f64>>();
        let n = self.name;
        let mut speeds = Vec::new();
        let mut member_speeds = Vec::new();
        for (m, f) in &self.members {
            let w = sample(f);
            member_speeds.push((m.to_string(), push(n("speed", m), "rad/s", w.clone())));
            speeds.push((*m, w));
        }
        let speed_of = |m: &str| speeds.iter().find(|(n, _)| *n == m).unwrap().1.clone();
        let column_of = |m: &str| member_speeds.iter().find(|(n, _)| n == m).unwrap().1;
        let mut elements = Vec::new();
        for e in &self.elements {
            let from = e.from.map_or(vec![0.0; t.len()], speed_of);
            let slip: Vec<f64> = from
                .iter()
                .zip(speed_of(e.to))
                .map(|(a, b)| a - b)
                .collect();
            let torque = sample(&e.torque);
            let power = torque.iter().zip(&slip).map(|(t, s)| t * s).collect();
            elements.push(ElementColumns {
                name: e.name.into(),
                brake: e.from.is_none(),
                from: e.from.map(|m| (m.to_string(), column_of(m))),
                to: (e.to.to_string(), column_of(e.to)),
                command: push(n("command", e.name), "Pa", sample(&e.command)),
                pressure: push(n("pressure", e.name), "Pa", sample(&e.pressure)),
                slip: push(n("slip", e.name), "rad/s", slip),
                friction_coefficient: push(n("mu", e.name), "1", sample(&e.mu)),
                torque: push(n("torque", e.name), "N·m", torque),
                power: push(n("power", e.name), "W", power),
                // The figures do not read the clamp force (the shift
                // metrics do).
                clamp_force: 0,
                temperature: None,
            });
        }
        let mut gear_sets = Vec::new();
        for (set, ports, torques) in &self.sets {
            let mut cols = GearSetColumns {
                name: set.to_string(),
                ..Default::default()
            };
            for k in 0..3 {
                let torque = sample(&torques[k]);
                let power = torque
                    .iter()
                    .zip(speed_of(ports[k]))
                    .map(|(t, w)| t * w)
                    .collect();
                let port = format!("{set}.{k}");
                cols.torques[k] = push(n("set torque", &port), "N·m", torque);
                cols.powers[k] = push(n("set power", &port), "W", power);
                cols.members[k] = (ports[k].to_string(), column_of(ports[k]));
            }
            gear_sets.push(cols);
        }
        let vehicle_velocity = self
            .vehicle
            .as_ref()
            .map(|f| push("v_vehicle".into(), "m/s", sample(f)));
        let engine_torque = self
            .engine_torque
            .as_ref()
            .map(|f| push(n("engine", ""), "N·m", sample(f)));
        let gear = push("gear".into(), "1", sample(&self.gear));
        let layout = Layout {
            input_speed: column_of(self.input),
            input_member: self.input.into(),
            output_speed: column_of(self.output),
            output_member: self.output.into(),
            member_speeds,
            vehicle_velocity,
            gear,
            engine_torque,
            elements,
            freewheels: Vec::new(),
            converters: Vec::new(),
            gear_sets,
            gear_ratios: self
                .gear_ratios
                .iter()
                .map(|(g, u)| (g.to_string(), *u))
                .collect(),
            // What only the shift metrics read.
            acceleration: None,
            jerk: None,
            gears: Vec::new(),
        };
        Results {
            scenario: self.scenario.into(),
            model: self.model.into(),
            columns,
            data,
            events: self.events,
            stats: RunStats::default(),
            layout,
        }
    }
}

fn nine_speed_names(kind: &str, of: &str) -> String {
    match kind {
        "speed" => format!("omega_{of}"),
        "command" => format!("p_cmd_{of}"),
        "pressure" => format!("p_{of}"),
        "slip" => format!("slip_{of}"),
        "mu" => format!("mu_{of}"),
        "torque" => format!("T_{of}"),
        "power" => format!("P_{of}"),
        "engine" => "T_engine".into(),
        other => format!("{other} {of}"),
    }
}

fn rig_names(kind: &str, of: &str) -> String {
    format!("{of}/{kind}")
}

/// Speeds of the nine-speed-like model's members: input, output and each
/// inner member a different mix of the two (so no two members, and no two
/// differences of members, run at the same speed), b2 turning until FC1
/// holds it at 1.1 s.
fn nine_speed_members(w_in: F, w_out: F) -> Vec<(&'static str, F)> {
    let w_in: std::rc::Rc<dyn Fn(f64) -> f64> = w_in.into();
    let w_out: std::rc::Rc<dyn Fn(f64) -> f64> = w_out.into();
    let mix = |a: f64, b: f64| -> F {
        let (wi, wo) = (w_in.clone(), w_out.clone());
        sig(move |t| a * wi(t) + b * wo(t))
    };
    vec![
        ("in", mix(1.0, 0.0)),
        ("b2", sig(|t| rpm(1500.0 * (1.0 - ramp(t, 0.3, 1.1))))),
        ("b1c2", mix(0.37, 0.21)),
        ("a1", mix(-0.45, 1.3)),
        ("c1a3", mix(0.61, -0.17)),
        ("b3c4", mix(0.23, 0.74)),
        ("a4", mix(0.83, 0.41)),
        ("c3b4", mix(0.0, 1.0)),
    ]
}

fn nine_speed_elements(commands: [fn(f64) -> f64; 6]) -> Vec<ElementSpec> {
    let [c1, c2, c3, c4, c5, c6] = commands;
    let mut els = vec![
        element("FC1", None, "b2", c1),
        element("FC2", None, "a1", c2),
        element("FC3", Some("b2"), "c1a3", c3),
        element("FC4", None, "b3c4", c4),
        element("FC5", Some("in"), "b3c4", c5),
        element("FC6", Some("in"), "a4", c6),
    ];
    // FC1 as in the paper's Fig. 2: μ and torque negative (brake, 0 − ω).
    els[0].mu = sig(|t| {
        if t < 1.1 {
            -0.125
        } else {
            -0.125 * (-(t - 1.1) * 3.0).exp()
        }
    });
    els[0].torque = sig(|t| -2500.0 * ramp(t, 0.0, 1.1));
    els
}

fn nine_speed_sets() -> Vec<(&'static str, [&'static str; 3], [F; 3])> {
    let torques = |s: f64| -> [F; 3] {
        [
            sig(move |t| 100.0 * s * (1.0 - ramp(t, 1.0, 2.0))),
            sig(move |t| -250.0 * s + 100.0 * ramp(t, 1.0, 2.0)),
            sig(move |t| 150.0 * s + 30.0 * (t * 3.0).sin()),
        ]
    };
    vec![
        ("EG1", ["a1", "b1c2", "c1a3"], torques(1.0)),
        ("EG2", ["in", "b2", "b1c2"], torques(2.0)),
        ("EG3", ["c1a3", "b3c4", "c3b4"], torques(3.0)),
        ("EG4", ["a4", "c3b4", "b3c4"], torques(4.0)),
    ]
}

fn bar(p: f64) -> f64 {
    p * 1e5
}

fn nine_speed(scenario: &'static str, duration: f64, samples: usize, gear: F) -> Synth {
    Synth {
        scenario,
        model: "NineSpeed",
        duration,
        samples,
        name: nine_speed_names,
        members: nine_speed_members(
            sig(|t| rpm(1000.0 + 1500.0 * ramp(t, 0.0, 0.5) - 300.0 * ramp(t, 0.5, 1.1))),
            sig(|t| rpm(2200.0 * ramp(t, 0.0, 1.1) + 400.0 * ramp(t, 1.1, 3.0)) / 5.597),
        ),
        input: "in",
        output: "c3b4",
        elements: nine_speed_elements([
            |t| bar(1.5 + 13.5 * ramp(t, 0.0, 1.0) + 5.0 * ramp(t, 1.0, 1.5)),
            |_| 0.0,
            |_| bar(20.0),
            |_| 0.0,
            |_| 0.0,
            |_| bar(20.0),
        ]),
        sets: nine_speed_sets(),
        vehicle: Some(sig(|t| (50.0 + 4.0 * t) / 3.6)),
        engine_torque: Some(sig(|t| 600.0 + 50.0 * t)),
        gear,
        gear_ratios: vec![("1", 5.597), ("4", 1.532), ("5", 1.193), ("R", -4.8)],
        events: Vec::new(),
    }
}

fn take_off() -> Results {
    let mut s = nine_speed("take-off", 3.0, 400, sig(|_| 1.0));
    s.events.push(Event {
        t: 1.1,
        kind: "lock".into(),
        subject: "FC1".into(),
        detail: "FC1 locks".into(),
    });
    s.build()
}

fn shift() -> Results {
    let mut s = nine_speed(
        "shift-4-5",
        3.0,
        600,
        sig(|t| if t < 1.25 { 4.0 } else { 5.0 }),
    );
    s.members = nine_speed_members(
        sig(|t| rpm(3000.0 - 600.0 * ramp(t, 1.3, 1.8))),
        sig(|t| rpm(1985.0 + 10.0 * t)),
    );
    s.elements = nine_speed_elements([
        |t| bar(20.0 - 14.0 * ramp(t, 0.9, 1.0) - 6.0 * ramp(t, 1.0, 1.3)),
        |t| bar(2.0 * ramp(t, 0.95, 1.0) + 8.0 * ramp(t, 1.0, 1.3) + 10.0 * ramp(t, 1.3, 1.8)),
        |_| bar(20.0),
        |_| 0.0,
        |_| 0.0,
        |_| bar(20.0),
    ]);
    s.build()
}

fn full_throttle(with_gear_column: bool) -> Results {
    let gear: F = if with_gear_column {
        sig(|t: f64| (1.0 + (t / 6.0).floor()).min(9.0))
    } else {
        sig(|_| f64::NAN)
    };
    let mut s = nine_speed("full-throttle", 60.0, 6000, gear);
    s.members = nine_speed_members(
        sig(|t| rpm(1000.0 + 4500.0 * ((t % 6.0) / 6.0).sqrt())),
        sig(|t| 60.0 * (1.0 - (-t / 25.0).exp()) / 0.37 * 3.07),
    );
    s.vehicle = Some(sig(|t| 60.0 * (1.0 - (-t / 25.0).exp())));
    if !with_gear_column {
        s.events = (1..=9)
            .map(|g| Event {
                t: 6.0 * (g - 1) as f64,
                kind: "gear".into(),
                subject: g.to_string(),
                detail: format!("gear {g} engaged"),
            })
            .collect();
    }
    s.build()
}

/// The small model: input `shaft_in`, output `out`, clutches C1 (shaft_in →
/// drum) and C2 (shaft_in → sun), brake B1 on `sun`, gear sets `front` and
/// `rear`, a rig load (no vehicle), no engine; its 1st gear (C1 + B1) has
/// ratio 3 by construction, and C1 engages in the run.
fn rig(scenario: &'static str) -> Synth {
    let w_in = |t: f64| rpm(2000.0 + 500.0 * ramp(t, 0.0, 0.4));
    let w_out = move |t: f64| w_in(t) / 3.0 * ramp(t, 0.0, 0.8);
    Synth {
        scenario,
        model: "Rig",
        duration: 2.0,
        samples: 300,
        name: rig_names,
        members: vec![
            ("shaft_in", sig(w_in)),
            (
                "sun",
                sig(move |t| -0.8 * w_out(t) + 0.1 * w_in(t) * (1.0 - ramp(t, 0.0, 0.8))),
            ),
            (
                "drum",
                sig(move |t| 1.7 * w_out(t) + 0.2 * w_in(t) * ramp(t, 0.0, 0.8)),
            ),
            ("out", sig(w_out)),
        ],
        input: "shaft_in",
        output: "out",
        elements: vec![
            element("C1", Some("shaft_in"), "drum", |t| {
                bar(12.0 * ramp(t, 0.1, 0.8))
            }),
            element("C2", Some("shaft_in"), "sun", |_| 0.0),
            element("B1", None, "sun", |_| bar(15.0)),
        ],
        sets: vec![
            (
                "front",
                ["sun", "out", "drum"],
                [
                    sig(|t| 40.0 + t),
                    sig(|t| -120.0 - 3.0 * t),
                    sig(|t| 80.0 + 2.0 * t),
                ],
            ),
            (
                "rear",
                ["sun", "drum", "out"],
                [
                    sig(|t| 25.0 + t),
                    sig(|t| -60.0 - 2.0 * t),
                    sig(|t| 35.0 + t),
                ],
            ),
        ],
        vehicle: None,
        engine_torque: None,
        gear: sig(|_| 1.0),
        gear_ratios: vec![("1", 3.0), ("2", 1.6), ("3", 1.0)],
        events: vec![Event {
            t: 0.8,
            kind: "lock".into(),
            subject: "C1".into(),
            detail: "C1 locks".into(),
        }],
    }
}

/// The figure `stem` is among `paths` as PNG then SVG, both complete, the
/// SVG with every label; no temporary file is left in `dir`.
fn check_figure(paths: &[PathBuf], dir: &Path, stem: &str, labels: &[&str]) {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let at = paths.iter().position(|p| *p == png);
    assert!(
        at.is_some_and(|i| paths.get(i + 1) == Some(&svg)),
        "{paths:?} lacks {stem}.png, {stem}.svg"
    );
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
        for path in [&png, &svg] {
            std::fs::copy(path, Path::new(&keep).join(path.file_name().unwrap())).unwrap();
        }
    }
    // No temporary files left behind.
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left over: {name}");
    }
}

fn files(dir: &Path, stems: &[&str]) -> Vec<PathBuf> {
    stems
        .iter()
        .flat_map(|s| [dir.join(format!("{s}.png")), dir.join(format!("{s}.svg"))])
        .collect()
}

fn captions(figure: &FigureOutline) -> Vec<&str> {
    figure.panels.iter().map(|p| p.caption.as_str()).collect()
}

/// The panel whose caption ends with `caption` (after its letter).
fn panel<'a>(figure: &'a FigureOutline, caption: &str) -> &'a orrery::plot::PanelOutline {
    figure
        .panels
        .iter()
        .find(|p| p.caption.ends_with(caption))
        .unwrap_or_else(|| panic!("no panel `{caption}` in {:?}", captions(figure)))
}

#[test]
fn take_off_figure() {
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&take_off(), dir.path()).unwrap();
    assert_eq!(paths, files(dir.path(), &["take-off"]));
    check_figure(
        &paths,
        dir.path(),
        "take-off",
        &[
            "Take-off in 1st gear, FC1 engaging — NineSpeed",
            "Pressure p [bar]",
            "Friction coefficient μ [–], brake: 0 − ω",
            "Torque T [N·m], brake: 0 − ω",
            "Speed n [rpm]",
            "output × u1 (u1 = 5.597)",
            "FC1 rotating part (b2)",
            "FC1 housing side",
        ],
    );
}

#[test]
fn take_off_of_a_clutch_shows_both_sides_and_no_brake_sign() {
    let r = rig("take-off").build();
    let figures = figure_panels(&r).unwrap();
    assert_eq!(figures.len(), 1);
    let f = &figures[0];
    assert_eq!(f.title, "Take-off in 1st gear, C1 engaging — Rig");
    assert_eq!(
        captions(f),
        [
            "(a) C1 pressure",
            "(b) C1 friction coefficient",
            "(c) C1 friction torque",
            "(d) Speeds"
        ]
    );
    assert_eq!(f.panels[1].y_label, "Friction coefficient μ [–]");
    assert_eq!(
        f.panels[3].curves,
        [
            "input",
            "output × u1 (u1 = 3.000)",
            "C1 side shaft_in",
            "C1 side drum"
        ]
    );
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    check_figure(&paths, dir.path(), "take-off", &["C1 side drum"]);
}

#[test]
fn without_lock_events_the_take_off_element_is_the_one_whose_pressure_rises_most() {
    let mut s = rig("take-off");
    s.events.clear();
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(f.panels[0].caption, "(a) C1 pressure");
    // A lock event of an element that is not in the layout is passed over.
    let mut s = rig("take-off");
    s.events[0].subject = "X9".into();
    s.elements[2].command = sig(|t| bar(30.0 * ramp(t, 0.0, 1.0)));
    s.elements[2].pressure = sig(|t| bar(30.0 * ramp(t, 0.0, 1.0)));
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(f.panels[0].caption, "(a) B1 pressure");
    assert_eq!(
        f.panels[1].y_label,
        "Friction coefficient μ [–], brake: 0 − ω"
    );
    assert_eq!(f.panels[3].curves[2], "B1 rotating part (sun)");
}

#[test]
fn the_output_is_scaled_by_a_fitting_gear_or_by_the_measured_ratio() {
    // No gear in the gear column: the gear whose ratio is within 2 % of the
    // measured ω_in/ω_out at the end (3 by construction).
    let mut s = rig("take-off");
    s.gear = sig(|_| f64::NAN);
    s.gear_ratios = vec![("1", 3.05), ("2", 1.6)];
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(f.panels[3].curves[1], "output × u1 (u1 = 3.050)");
    assert!(f.title.starts_with("Take-off in 1st gear"), "{}", f.title);
    // No gear fits: the measured ratio.
    let mut s = rig("take-off");
    s.gear = sig(|_| f64::NAN);
    s.gear_ratios = vec![("1", 3.2), ("2", 1.6)];
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(
        f.panels[3].curves[1],
        "output × ω_in/ω_out at the end (3.000)"
    );
    assert_eq!(f.title, "Take-off, C1 engaging — Rig");
}

#[test]
fn shift_figure() {
    let r = shift();
    let f = &figure_panels(&r).unwrap()[0];
    assert_eq!(f.title, "Shift from 4th to 5th gear — NineSpeed");
    assert_eq!(
        captions(f),
        [
            "(a) Vehicle velocity",
            "(b) Input and output speeds",
            "(c) Input and output power",
            "(d) Clutch pressures",
            "(e) Powers at the elements of EG1",
            "(f) Powers at the elements of EG2",
            "(g) Powers at the elements of EG3",
            "(h) Powers at the elements of EG4",
        ]
    );
    assert_eq!(
        panel(f, "Clutch pressures").curves,
        ["FC1 (off-going)", "FC2 (on-coming)"]
    );
    assert_eq!(
        panel(f, "Input and output power").curves,
        ["input (engine)", "output (gear sets → c3b4)"]
    );
    assert_eq!(
        panel(f, "EG3").curves,
        ["sun (c1a3)", "carrier (b3c4)", "ring (c3b4)"]
    );
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    assert_eq!(paths, files(dir.path(), &["shift-4-5"]));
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
            "carrier (b3c4)",
            "FC2 (on-coming)",
        ],
    );
}

#[test]
fn a_shift_of_a_model_without_vehicle_or_engine() {
    let mut s = rig("shift-1-2");
    s.elements[0].command = sig(|t| bar(12.0 * (1.0 - ramp(t, 0.5, 1.0))));
    s.elements[1].command = sig(|t| bar(12.0 * ramp(t, 0.5, 1.0)));
    let r = s.build();
    let f = &figure_panels(&r).unwrap()[0];
    assert_eq!(f.stem, "shift-1-2");
    assert_eq!(f.title, "Shift from 1st to 2nd gear — Rig");
    assert_eq!(
        captions(f),
        [
            "(a) Input and output speeds",
            "(b) Input and output power",
            "(c) Clutch pressures",
            "(d) Powers at the elements of front",
            "(e) Powers at the elements of rear",
        ]
    );
    assert_eq!(
        f.panels[1].curves,
        ["output (gear sets → out)"],
        "no engine: no input power"
    );
    assert_eq!(f.panels[2].curves, ["C1 (off-going)", "C2 (on-coming)"]);
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    check_figure(&paths, dir.path(), "shift-1-2", &["carrier (out)"]);
}

#[test]
fn full_throttle_figure_from_a_gear_column_and_from_events() {
    for with_column in [true, false] {
        let dir = tempfile::tempdir().unwrap();
        let paths = scenario_figures(&full_throttle(with_column), dir.path()).unwrap();
        assert_eq!(paths, files(dir.path(), &["full-throttle"]));
        check_figure(
            &paths,
            dir.path(),
            "full-throttle",
            &["Speed n [rpm]", "Gear [–]", "Velocity v [km/h]"],
        );
    }
}

#[test]
fn full_throttle_without_a_vehicle_shows_the_output_speed() {
    let f = &figure_panels(&rig("full-throttle").build()).unwrap()[0];
    assert_eq!(
        captions(f),
        ["(a) Input speed", "(b) Gear", "(c) Output speed"]
    );
}

#[test]
fn other_scenarios_of_a_large_model_get_three_figures() {
    let dir = tempfile::tempdir().unwrap();
    let mut r = full_throttle(true);
    r.scenario = "my run/1".into();
    let figures = figure_panels(&r).unwrap();
    let stems: Vec<&str> = figures.iter().map(|f| f.stem.as_str()).collect();
    assert_eq!(
        stems,
        ["my_run_1", "my_run_1-elements", "my_run_1-gearsets"]
    );
    assert_eq!(
        captions(&figures[0]),
        [
            "(a) Input and output speeds",
            "(b) Gear",
            "(c) Vehicle velocity"
        ]
    );
    // Six elements: two groups (four, then two), four panels each.
    assert_eq!(
        captions(&figures[1]),
        [
            "(a) Pressures of FC1, FC2, FC3, FC4 (pale: commanded)",
            "(b) Slip of FC1, FC2, FC3, FC4",
            "(c) Friction coefficients of FC1, FC2, FC3, FC4",
            "(d) Friction torques of FC1, FC2, FC3, FC4",
            "(e) Pressures of FC5, FC6 (pale: commanded)",
            "(f) Slip of FC5, FC6",
            "(g) Friction coefficients of FC5, FC6",
            "(h) Friction torques of FC5, FC6",
        ]
    );
    assert_eq!(figures[1].panels[0].curves[..2], ["FC1 commanded", "FC1"]);
    assert_eq!(figures[1].panels[1].curves[0], "FC1 (brake)");
    // FC5 and FC6 are clutches: no brake convention on their axes.
    assert_eq!(figures[1].panels[5].y_label, "Slip speed [rpm]");
    assert_eq!(figures[2].panels.len(), 4);
    let paths = scenario_figures(&r, dir.path()).unwrap();
    assert_eq!(paths, files(dir.path(), &stems));
    check_figure(
        &paths,
        dir.path(),
        "my_run_1",
        &["Speed n [rpm]", "Velocity v [km/h]"],
    );
    check_figure(
        &paths,
        dir.path(),
        "my_run_1-elements",
        &["Slip speed [rpm], brake: 0 − ω", "FC4 (brake)"],
    );
    check_figure(
        &paths,
        dir.path(),
        "my_run_1-gearsets",
        &["Powers at the elements of EG2"],
    );
    // The commanded pressures are drawn pale and left out of the legend.
    let svg = std::fs::read_to_string(dir.path().join("my_run_1-elements.svg")).unwrap();
    assert!(!svg.contains("FC1 commanded"));
    assert!(svg.lines().any(|l| l.trim() == "FC1"), "FC1 in the legend");
}

#[test]
fn other_scenarios_of_a_small_model_without_vehicle_get_one_figure_without_velocity() {
    let r = rig("coast").build();
    let figures = figure_panels(&r).unwrap();
    assert_eq!(figures.len(), 1);
    let f = &figures[0];
    assert_eq!(f.stem, "coast");
    assert_eq!(
        captions(f),
        [
            "(a) Input and output speeds",
            "(b) Gear",
            "(c) Pressures of C1, C2, B1 (pale: commanded)",
            "(d) Slip of C1, C2, B1",
            "(e) Friction coefficients of C1, C2, B1",
            "(f) Friction torques of C1, C2, B1",
            "(g) Powers at the elements of front",
            "(h) Powers at the elements of rear",
        ]
    );
    assert_eq!(f.panels[0].curves, ["input (shaft_in)", "output (out)"]);
    assert_eq!(f.panels[3].curves, ["C1", "C2", "B1 (brake)"]);
    assert_eq!(
        f.panels[4].y_label,
        "Friction coefficient μ [–], brake: 0 − ω"
    );
    // The same model with a vehicle gets the velocity panel.
    let mut s = rig("coast");
    s.vehicle = Some(sig(|t| 10.0 * t));
    let with = figure_panels(&s.build()).unwrap();
    assert_eq!(with[0].panels[2].caption, "(c) Vehicle velocity");
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    assert_eq!(paths, files(dir.path(), &["coast"]));
    check_figure(
        &paths,
        dir.path(),
        "coast",
        &[
            "Gear [–]",
            "Friction coefficient μ [–], brake: 0 − ω",
            "ring (drum)",
        ],
    );
}

#[test]
fn a_run_without_gear_information_gets_no_gear_panel_unless_its_figure_is_about_gears() {
    let mut s = rig("coast");
    s.gear = sig(|_| f64::NAN);
    s.events.clear();
    let r = s.build();
    let f = &figure_panels(&r).unwrap()[0];
    assert_eq!(
        f.panels[1].caption,
        "(b) Pressures of C1, C2, B1 (pale: commanded)"
    );
    assert!(
        captions(f).iter().all(|c| !c.contains("Gear")),
        "{:?}",
        captions(f)
    );
    let mut r = r;
    r.scenario = "full-throttle".into();
    assert_layout_error(&r, "full-throttle.png", &["`gear`", "no `gear` events"]);
}

#[test]
fn columns_in_display_units_are_used_as_they_are() {
    let mut r = take_off();
    let i = r.layout.elements[0].pressure;
    r.columns[i].unit = "bar".into();
    r.data[i] = r.data[i].iter().map(|p| p * 1e-5).collect();
    let dir = tempfile::tempdir().unwrap();
    let paths = scenario_figures(&r, dir.path()).unwrap();
    assert_eq!(paths.len(), 2);
}

/// A broken layout is an error naming the figure file and the quantity,
/// and no file is written.
fn assert_layout_error(r: &Results, file: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let err = scenario_figures(r, dir.path()).unwrap_err();
    assert!(
        err.contains(&dir.path().join(file).display().to_string()),
        "{err}"
    );
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{err}");
    let err = figure_panels(r).unwrap_err();
    assert!(err.starts_with(&format!("{file}: ")), "{err}");
}

#[test]
fn a_layout_index_out_of_range_is_an_error_naming_the_file_and_the_quantity() {
    let mut r = take_off();
    r.layout.elements[0].friction_coefficient = 999;
    assert_layout_error(
        &r,
        "take-off.png",
        &["friction coefficient of shift element FC1", "column 999"],
    );

    let mut r = shift();
    r.layout.gear_sets[2].powers[2] = 5000;
    assert_layout_error(
        &r,
        "shift-4-5.png",
        &["ring power of gear set EG3", "column 5000"],
    );

    let mut r = full_throttle(true);
    r.layout.vehicle_velocity = Some(r.columns.len());
    assert_layout_error(&r, "full-throttle.png", &["vehicle velocity"]);

    let mut r = rig("coast").build();
    r.layout.gear_sets[0].members[0].1 = 77;
    assert_layout_error(
        &r,
        "coast.png",
        &["speed of the sun of gear set front (sun)", "column 77"],
    );

    let mut r = rig("coast").build();
    r.layout.elements[1].to.1 = 78;
    assert_layout_error(
        &r,
        "coast.png",
        &[
            "speed of the to side of shift element C2 (sun)",
            "column 78",
        ],
    );

    // A member at the time column: the layout was not filled in.
    let mut r = rig("take-off").build();
    r.layout.elements[0].from = Some(("shaft_in".into(), 0));
    assert_layout_error(
        &r,
        "take-off.png",
        &[
            "speed of the from side of shift element C1 (shaft_in)",
            "column 0",
        ],
    );

    // A split generic figure names the file the quantity belongs to.
    let mut r = full_throttle(true);
    r.scenario = "run".into();
    r.layout.elements[5].slip = 1234;
    assert_layout_error(&r, "run-elements.png", &["slip of shift element FC6"]);
}

#[test]
fn a_layout_pointing_at_a_column_of_another_kind_is_an_error() {
    let mut r = take_off();
    r.layout.elements[0].pressure = r.layout.input_speed;
    assert_layout_error(
        &r,
        "take-off.png",
        &[
            "pressure of shift element FC1",
            "`omega_in`",
            "expected a pressure",
        ],
    );
}

#[test]
fn a_layout_pointing_a_member_at_a_column_of_another_kind_is_an_error() {
    // The braked member of the take-off's element at its pressure column.
    let mut r = take_off();
    r.layout.elements[0].to.1 = r.layout.elements[0].pressure;
    assert_layout_error(
        &r,
        "take-off.png",
        &[
            "speed of the to side of shift element FC1 (b2)",
            "`p_FC1` in `Pa`",
            "expected a speed",
        ],
    );
    // A gear set's carrier member at a torque column (N·m).
    let mut r = shift();
    r.layout.gear_sets[2].members[1].1 = r.layout.gear_sets[2].torques[1];
    assert_layout_error(
        &r,
        "shift-4-5.png",
        &[
            "speed of the carrier of gear set EG3 (b3c4)",
            "`set torque EG3.1` in `N·m`",
            "expected a speed",
        ],
    );
    // In a split generic figure, the file the elements are drawn in.
    let mut r = full_throttle(true);
    r.scenario = "run".into();
    r.layout.elements[4].from = Some(("in".into(), r.layout.elements[4].power));
    assert_layout_error(
        &r,
        "run-elements.png",
        &[
            "speed of the from side of shift element FC5 (in)",
            "`P_FC5` in `W`",
            "expected a speed",
        ],
    );
}

#[test]
fn a_brake_with_a_from_member_or_a_clutch_without_one_is_an_error() {
    let mut r = take_off();
    r.layout.elements[0].from = Some(("in".into(), r.layout.input_speed));
    assert_layout_error(
        &r,
        "take-off.png",
        &[
            "from side of shift element FC1",
            "marks FC1 a brake but names member in there",
        ],
    );
    let mut r = rig("coast").build();
    r.layout.elements[0].from = None;
    assert_layout_error(
        &r,
        "coast.png",
        &["from side of shift element C1", "does not mark C1 a brake"],
    );
}

/// Members that turn at the same speed all run long (a clutch locked from
/// the start, a gear set in direct drive) are told apart by the layout.
#[test]
fn members_at_equal_speeds_are_named_from_the_layout() {
    let mut s = rig("take-off");
    let w_in = |t: f64| rpm(2000.0 + 500.0 * ramp(t, 0.0, 0.4));
    // C1 locked throughout: its two sides at the same speed.
    s.members[2].1 = sig(w_in);
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(
        f.panels[3].curves[2..],
        ["C1 side shaft_in", "C1 side drum"]
    );

    // The front set's carrier (out) and ring (drum) at the same speed.
    let mut s = rig("shift-1-2");
    let w_out = move |t: f64| w_in(t) / 3.0 * ramp(t, 0.0, 0.8);
    s.members[2].1 = sig(w_out);
    let f = &figure_panels(&s.build()).unwrap()[0];
    assert_eq!(
        panel(f, "front").curves,
        ["sun (sun)", "carrier (out)", "ring (drum)"]
    );
    assert_eq!(
        panel(f, "rear").curves,
        ["sun (sun)", "carrier (drum)", "ring (out)"]
    );
    assert_eq!(
        panel(f, "Input and output power").curves,
        ["output (gear sets → out)"]
    );
}

#[test]
fn an_empty_layout_is_an_error() {
    let mut r = take_off();
    r.layout = Layout::default();
    assert_layout_error(&r, "take-off.png", &["column 0"]);
    let mut r = rig("coast").build();
    r.layout = Layout::default();
    assert_layout_error(&r, "coast.png", &["input speed", "column 0"]);
}

#[test]
fn a_layout_missing_what_a_figure_needs_is_an_error() {
    let mut r = take_off();
    r.layout.elements.clear();
    assert_layout_error(
        &r,
        "take-off.png",
        &["engaging shift element", "no shift elements"],
    );

    let mut r = rig("take-off").build();
    r.events.clear();
    for el in &r.layout.elements {
        let p = el.pressure;
        r.data[p] = r.data[p].iter().rev().copied().collect();
    }
    assert_layout_error(&r, "take-off.png", &["no element's pressure rises"]);

    let mut r = shift();
    r.layout.gear_sets.clear();
    assert_layout_error(&r, "shift-4-5.png", &["no gear sets"]);
}

#[test]
fn full_throttle_without_any_gear_information_is_an_error() {
    let mut r = full_throttle(false);
    r.events.clear();
    assert_layout_error(&r, "full-throttle.png", &["`gear`"]);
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
    let err = scenario_figures(&r, dir.path()).unwrap_err();
    assert!(err.contains("no samples"), "{err}");
    assert!(err.contains("take-off.png"), "{err}");
}
