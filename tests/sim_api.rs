//! The simulator as a library: a `transmission!` model declared in the
//! user's own crate runs through `orrery::sim::simulate` like a built-in
//! one, and a failed integration keeps the runtime's typed error as the
//! source of `SimError::Integration`.

use orrery::sim::{Column, CsvRows, SampleSink, Scenario, SimError, simulate, simulate_streaming};

orrery::transmission! {
    /// 1st: ring braked, sun in, carrier out (i = 1 + k = 3); 2nd: locked up.
    pub model TwoSpeed;
    input member sun { inertia: 0.02 }
    member ring { inertia: 0.05 }
    output member carrier { inertia: 0.5 }
    gearset P: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 60 }
    friction wet { curve: [0 => 0.10, 2 => 0.12, 20 => 0.125], sigma0: 3000 }
    brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
    clutch L from sun to carrier { friction: wet, plates: 6, radius: 0.1, piston: 0.01, spring: 1000 }
    engine on sun { torque: [0 => 150, 4000 => 150, 6000 => 0] }
    load drag on carrier { viscous: 0.5 }
    gears { 1: B, 2: L }
}

/// Keeps what a streaming run hands its sink.
#[derive(Default)]
struct Collect {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
    /// Samples handed over before the columns (must stay 0).
    early: usize,
}

impl SampleSink for Collect {
    fn columns(&mut self, columns: &[Column]) {
        self.columns = columns.iter().map(|c| c.name.clone()).collect();
    }
    fn sample(&mut self, row: &[f64]) {
        if self.columns.is_empty() {
            self.early += 1;
        }
        self.rows.push(row.to_vec());
    }
}

/// `simulate_streaming` hands its sink the columns first and then every
/// sample, bit for bit the rows of the results, in order; written through
/// `CsvRows` as they come, they are the bytes of `Results::write_csv`; and
/// the results are those of `simulate`.
#[test]
fn a_streaming_run_hands_over_every_sample_as_recorded() {
    let model = two_speed::TwoSpeed::new([0.0; two_speed::M]);
    let s = scenario(include_str!("../examples/inline_shift.toml"));
    let mut sink = Collect::default();
    let r =
        simulate_streaming(&model, &s, &mut |_| {}, &mut sink).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sink.early, 0);
    let names: Vec<String> = r.columns.iter().map(|c| c.name.clone()).collect();
    assert_eq!(sink.columns, names);
    assert!(r.len() > 100, "{} samples", r.len());
    assert_eq!(sink.rows.len(), r.len());
    for (k, row) in sink.rows.iter().enumerate() {
        let bits: Vec<u64> = row.iter().map(|v| v.to_bits()).collect();
        let want: Vec<u64> = r.data.iter().map(|c| c[k].to_bits()).collect();
        assert_eq!(bits, want, "sample {k}");
    }
    let mut streamed = CsvRows::new(Vec::new(), &r.columns).unwrap();
    for row in &sink.rows {
        streamed.row(row).unwrap();
    }
    let streamed = streamed.finish().unwrap();
    let mut whole = Vec::new();
    r.write_csv(&mut whole).unwrap();
    assert_eq!(streamed, whole);
    let plain = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let mut again = Vec::new();
    plain.write_csv(&mut again).unwrap();
    assert_eq!(again, whole, "the same results with and without a sink");
    assert_eq!(plain.events, r.events);
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml("test.toml", text).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_macro_model_shifts_by_a_gear_command() {
    let model = two_speed::TwoSpeed::new([0.0; two_speed::M]);
    let s = scenario(include_str!("../examples/inline_shift.toml"));
    let r = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gears: Vec<&str> = r.events_of("gear").map(|e| e.subject.as_str()).collect();
    assert_eq!(gears, ["2"]);
    let start = r.events_of("shift_start").next().expect("a shift");
    assert!((start.t - 0.8).abs() < 0.011, "shift at {}", start.t);
    assert!(start.detail.contains("B off, L on"), "{}", start.detail);
    let ratio = |k: usize| r.data[r.layout.input_speed][k] / r.data[r.layout.output_speed][k];
    let before = ratio(r.index_at(0.7));
    let after = ratio(r.len() - 1);
    assert!((before / 3.0 - 1.0).abs() < 0.005, "1st: {before}");
    assert!((after - 1.0).abs() < 0.005, "2nd: {after}");
    assert_eq!(r.model, "TwoSpeed");
    assert_eq!(r.layout.input_member, "sun");
    assert_eq!(r.layout.elements.len(), 2);
    assert!(r.layout.elements[0].brake && !r.layout.elements[1].brake);
    let clutch = &r.layout.elements[1];
    assert_eq!(clutch.from.as_ref().map(|m| m.0.as_str()), Some("sun"));
    assert_eq!(clutch.to.0, "carrier");
    assert_eq!(clutch.to.1, r.layout.output_speed);
    assert_eq!(r.columns[clutch.from.as_ref().unwrap().1].name, "omega_sun");
    let members: Vec<&str> = r.layout.gear_sets[0]
        .members
        .iter()
        .map(|m| m.0.as_str())
        .collect();
    assert_eq!(members, ["sun", "carrier", "ring"]);
}

#[test]
fn integration_errors_keep_the_runtime_error_as_source() {
    let model = two_speed::TwoSpeed::new([0.0; two_speed::M]);
    let s = scenario(
        "name = \"boom\"\nduration = 1\n[initial]\ngear = \"1\"\ninput_rpm = 1000\n[inputs]\np_cmd_L = [[0.0, 1e300]]\n",
    );
    let e = simulate(&model, &s, &mut |_| {}).expect_err("the run blows up");
    let SimError::Integration { t, state, .. } = &e else {
        panic!("not an integration error: {e}")
    };
    assert!(t.is_some(), "{e}");
    let source = std::error::Error::source(&e).expect("a source");
    let runtime = source
        .downcast_ref::<orrery::runtime::Error>()
        .expect("the runtime's error");
    assert_eq!(runtime.time(), *t);
    // The state is named when the runtime's error has one.
    assert_eq!(runtime.index().is_some(), state.is_some(), "{e}");
    if let Some(name) = state {
        assert!(e.to_string().contains(&format!("(state `{name}`)")), "{e}");
    }
}

/// Mean ω_in/ω_out over the last 0.2 s.
fn end_ratio(r: &orrery::sim::Results) -> f64 {
    let k0 = r.index_at(r.time()[r.len() - 1] - 0.2);
    let (i, o) = (r.layout.input_speed, r.layout.output_speed);
    let n = (r.len() - k0) as f64;
    (k0..r.len())
        .map(|k| r.data[i][k] / r.data[o][k])
        .sum::<f64>()
        / n
}

fn kinematic_ratio(source: &str, gear: &str) -> f64 {
    let topo = orrery::compiler::compile_str(source).unwrap().topology;
    let g = topo.gears.iter().find(|g| g.name == gear).unwrap();
    orrery::compiler::analysis::kinematics(&topo, &g.elements)
        .ratio
        .unwrap()
}

/// Coasting (throttle closed) from 3rd, the speed schedule shifts down
/// 3 → 2 → 1 as the input speed falls, each a single swap of the table.
#[test]
fn coast_downshifts_follow_the_input_speed_schedule() {
    use orrery::models::simpson_audit::{self, SimpsonAudit};
    let model = SimpsonAudit::new([0.0; simpson_audit::M]);
    let s = scenario(
        "name = \"coast\"\nduration = 4\nthrottle = [[0.0, 0.0]]\n\
         [initial]\ngear = \"3\"\ninput_rpm = 3000\n\
         [controller]\norder = [\"1\", \"2\", \"3\"]\ndownshift_rpm = [1000, 1500]\nsettle = 0.2\n",
    );
    let r = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gears: Vec<&str> = r.events_of("gear").map(|e| e.subject.as_str()).collect();
    assert_eq!(gears, ["2", "1"], "{:?}", r.events);
    let starts: Vec<&str> = r
        .events_of("shift_start")
        .map(|e| e.detail.as_str())
        .collect();
    assert!(starts[0].contains("3 → 2: C2 off, B1 on"), "{starts:?}");
    assert!(starts[1].contains("2 → 1: B1 off, B2 on"), "{starts:?}");
    let expected = kinematic_ratio(orrery::models::SIMPSON_SOURCE, "1");
    let got = end_ratio(&r);
    assert!(
        (got / expected - 1.0).abs() < 0.005,
        "1st: {got} vs {expected}"
    );
}

/// A kick-down 6 → 1 of the Lepelletier fixture (interpreted) swaps two
/// elements, so the controller goes through an intermediate gear of the
/// table; it ends locked in 1st.
#[test]
fn a_kick_down_that_swaps_two_elements_goes_through_an_intermediate_gear() {
    let source = include_str!("fixtures/lepelletier.gear");
    let model = orrery::compiler::compile_str(source)
        .unwrap()
        .audited()
        .model();
    let s = scenario(
        "name = \"kick-down\"\nduration = 3\nthrottle = [[0.0, 1.0]]\n\
         [initial]\ngear = \"6\"\ninput_rpm = 2000\n\
         [controller]\n[[controller.command]]\nt = 0.3\ngear = \"1\"\n",
    );
    let r = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gears: Vec<&str> = r.events_of("gear").map(|e| e.subject.as_str()).collect();
    assert_eq!(gears.len(), 2, "{:?}", r.events);
    assert_eq!(gears[1], "1");
    assert_ne!(gears[0], "6");
    let expected = kinematic_ratio(source, "1");
    let got = end_ratio(&r);
    assert!(
        (got / expected - 1.0).abs() < 0.005,
        "1st: {got} vs {expected}"
    );
}

/// An upshift schedule by output speed: each shift starts within one
/// control period of the output passing its speed, or of the settling time
/// after the previous shift running out if the output passed it earlier.
#[test]
fn upshifts_by_output_speed() {
    use orrery::models::simpson_audit::{self, SimpsonAudit};
    let model = SimpsonAudit::new([0.0; simpson_audit::M]);
    let s = scenario(
        "name = \"by-output\"\nduration = 4\nthrottle = [[0.0, 1.0]]\n\
         [initial]\ngear = \"1\"\ninput_rpm = 1000\n\
         [controller]\nupshift_output_rpm = [1500, 2500]\nsettle = 0.3\n",
    );
    let r = simulate(&model, &s, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gears: Vec<&str> = r.events_of("gear").map(|e| e.subject.as_str()).collect();
    assert_eq!(gears, ["2", "3"]);
    let rpm_out = r.column("rpm_out").expect("rpm_out");
    let ends: Vec<f64> = r.events_of("shift_end").map(|e| e.t).collect();
    for (i, (start, threshold)) in r.events_of("shift_start").zip([1500.0, 2500.0]).enumerate() {
        let k = r.index_at(start.t);
        let before = r.index_at(start.t - 0.011);
        let crossed_just_now = rpm_out[before] < threshold;
        let settled_just_now = i > 0 && (start.t - (ends[i - 1] + 0.3)).abs() < 0.011;
        assert!(
            rpm_out[k] >= threshold && (crossed_just_now || settled_just_now),
            "shift at {} s: output {} rpm, {} rpm 10 ms before, threshold {threshold}",
            start.t,
            rpm_out[k],
            rpm_out[before]
        );
    }
}
