//! Any gearbox, end to end from the command line (issue 9): the Simpson rig
//! shifts 1 → 2 → 3 by its shipped scenario, a Lepelletier six-speed that
//! exists only as a test fixture (a double-pinion set, six shift elements,
//! run by the interpreter) runs up through every forward gear by the
//! generated run-up scenario, and scenarios that do not fit a model are
//! refused naming the key and the model's names. Expected ratios come from
//! `orrery ratios` (the kinematic analysis), not from the simulator.

use assert_cmd::Command;
use std::fs;
use std::path::Path;

const FIXTURE: &str = "tests/fixtures/lepelletier.gear";

/// Runs `orrery args…` in the package directory: (exit code, stdout, stderr).
fn orrery(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_orrery"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the orrery binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn succeeds(args: &[&str]) -> String {
    let (code, stdout, stderr) = orrery(args);
    assert_eq!(code, 0, "orrery {args:?}: stderr {stderr}");
    stdout
}

fn fails(args: &[&str], needles: &[&str]) -> String {
    let (code, stdout, stderr) = orrery(args);
    assert_eq!(code, 1, "orrery {args:?}: stdout {stdout}\nstderr {stderr}");
    for n in needles {
        assert!(
            stderr.contains(n),
            "orrery {args:?}: `{n}` not in stderr:\n{stderr}"
        );
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

/// `orrery ratios MODEL --json` as (gear, ratio).
fn ratios(model: &str) -> Vec<(String, f64)> {
    let out = succeeds(&["ratios", model, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    v["gears"]
        .as_array()
        .expect("gears")
        .iter()
        .filter_map(|g| Some((g["name"].as_str()?.to_string(), g["ratio"].as_f64()?)))
        .collect()
}

/// A finished run read back from its files.
struct Run {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
    summary: serde_json::Value,
}

impl Run {
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.header))
    }

    /// (t, kind, subject) of every event.
    fn events(&self) -> Vec<(f64, String, String)> {
        self.summary["events"]
            .as_array()
            .expect("events")
            .iter()
            .map(|e| {
                (
                    e["t"].as_f64().unwrap(),
                    e["kind"].as_str().unwrap().to_string(),
                    e["subject"].as_str().unwrap().to_string(),
                )
            })
            .collect()
    }

    /// The gears in the order they were reached.
    fn gears(&self) -> Vec<String> {
        self.events()
            .into_iter()
            .filter(|e| e.1 == "gear")
            .map(|e| e.2)
            .collect()
    }

    /// Steady phases: (gear, t from, t to) — from 0.15 s after the gear was
    /// reached (the start for the initial gear) to the next shift's start
    /// (or the end of the run).
    fn steady_phases(&self, first: &str) -> Vec<(String, f64, f64)> {
        let end = self.rows.last().map_or(0.0, |r| r[0]);
        let events = self.events();
        let mut phases = Vec::new();
        let mut current = (first.to_string(), 0.15);
        for (t, kind, subject) in &events {
            match kind.as_str() {
                "shift_start" => phases.push((current.0.clone(), current.1, *t)),
                "gear" => current = (subject.clone(), *t + 0.15),
                _ => {}
            }
        }
        phases.push((current.0, current.1, end));
        phases
    }

    /// ω_in/ω_out of every sample in [t0, t1].
    fn speed_ratios(&self, t0: f64, t1: f64) -> Vec<f64> {
        let (ci, co) = (self.col("rpm_in"), self.col("rpm_out"));
        self.rows
            .iter()
            .filter(|r| r[0] >= t0 && r[0] <= t1)
            .map(|r| r[ci] / r[co])
            .collect()
    }
}

fn simulate(model: &str, scenario: &str, out: &Path) -> Run {
    let out_s = out.to_str().expect("UTF-8 temp path");
    let stdout = succeeds(&[
        "simulate",
        model,
        "--scenario",
        scenario,
        "--out",
        out_s,
        "--no-plots",
    ]);
    assert!(stdout.contains("wrote"), "{stdout}");
    let mut reader = csv::Reader::from_path(out.join("results.csv")).expect("results.csv");
    let header = reader
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = reader
        .records()
        .map(|r| {
            r.expect("row")
                .iter()
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    let summary = serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap())
        .expect("summary.json");
    Run {
        header,
        rows,
        summary,
    }
}

/// Every sample of every steady phase within 0.5 % of the kinematic ratio.
fn check_steady_ratios(run: &Run, first: &str, expected: &[(String, f64)], gears: &[&str]) {
    let phases = run.steady_phases(first);
    for gear in gears {
        let ratio = expected
            .iter()
            .find(|g| g.0 == *gear)
            .unwrap_or_else(|| panic!("`orrery ratios` has no gear {gear}"))
            .1;
        let (_, t0, t1) = phases
            .iter()
            .find(|p| p.0 == *gear)
            .unwrap_or_else(|| panic!("no steady phase in gear {gear}: {phases:?}"));
        let samples = run.speed_ratios(*t0, *t1);
        assert!(
            samples.len() >= 20,
            "gear {gear}: only {} samples in [{t0}, {t1}]",
            samples.len()
        );
        let worst = samples
            .iter()
            .map(|r| (r / ratio - 1.0).abs())
            .fold(0.0f64, f64::max);
        eprintln!(
            "gear {gear}: {} samples in [{t0:.2}, {t1:.2}] s, worst deviation {:.4} % from {ratio:.4}",
            samples.len(),
            100.0 * worst
        );
        assert!(
            worst <= 0.005,
            "gear {gear}: ω_in/ω_out deviates {:.3} % from the kinematic {ratio:.4} in [{t0}, {t1}] s",
            100.0 * worst
        );
    }
}

#[test]
fn simpson_shifts_1_2_3_at_the_ratios_of_orrery_ratios() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulate(
        "models/simpson.gear",
        "scenarios/simpson-1-2-3.toml",
        &dir.path().join("out"),
    );
    assert_eq!(run.gears(), ["2", "3"]);
    let expected = ratios("models/simpson.gear");
    check_steady_ratios(&run, "1", &expected, &["1", "2", "3"]);
    // The shifts are the table's single swaps: B2 → B1, then B1 → C2.
    let locks: Vec<String> = run
        .events()
        .into_iter()
        .filter(|e| e.1 == "lock")
        .map(|e| e.2)
        .collect();
    assert!(
        locks.starts_with(&["B1".to_string()]) && locks.contains(&"C2".to_string()),
        "{locks:?}"
    );
}

#[test]
fn a_fixture_model_runs_up_through_every_forward_gear_by_the_interpreter() {
    assert!(
        !Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models/lepelletier.gear")
            .exists(),
        "the fixture must not be a built-in model"
    );
    let expected = ratios(FIXTURE);
    let forward: Vec<&(String, f64)> = expected.iter().filter(|g| g.1 > 0.0).collect();
    assert_eq!(forward.len(), 6, "{expected:?}");
    let dir = tempfile::tempdir().unwrap();
    let run = simulate(FIXTURE, "run-up", &dir.path().join("out"));
    assert_eq!(run.summary["evaluation"], "interpreted");
    assert_eq!(run.summary["model"], "Lepelletier");
    assert_eq!(run.gears(), ["2", "3", "4", "5", "6"]);
    check_steady_ratios(&run, "1", &expected, &["1", "2", "3", "4", "5", "6"]);
    let audit = &run.summary["energy_audit"];
    let engine = audit["engine_work_j"].as_f64().expect("engine work");
    let residual = audit["residual_j"].as_f64().expect("residual");
    eprintln!("energy: engine {engine:.1} J, residual {residual:.3e} J");
    assert!(engine > 1e4, "engine work {engine} J");
    assert!(
        residual.abs() <= 1e-6 * engine,
        "energy residual {residual} J is {:.2e} of the engine work {engine} J",
        residual.abs() / engine
    );
}

/// A box whose two gears swap two elements at once.
const TWO_SWAPS: &str = "pub model TwoSwaps;
input member inp { inertia: 0.05 }
member sun { inertia: 0.01 }
output member out { inertia: 0.1 }
member ring { inertia: 0.02 }
gearset G: simple { sun: sun, carrier: out, ring: ring, teeth: 30 / 70 }
friction wet { curve: [0 => 0.10, 2 => 0.12], sigma0: 3000 }
clutch C1 from inp to sun { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
clutch C2 from inp to ring { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
brake B1 on ring { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
brake B2 on sun { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
engine on inp { torque: [0 => 200, 6000 => 200] }
load drag on out { viscous: 0.5 }
gears { 1: C1 B1, 2: C2 B2 }
";

#[test]
fn scenarios_that_do_not_fit_the_model_name_the_key_and_the_valid_names() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("two.gear");
    fs::write(&model, TWO_SWAPS).unwrap();
    let model = model.to_str().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let scenario = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, format!("name = \"bad\"\nduration = 1\n{text}")).unwrap();
        p.to_str().unwrap().to_string()
    };
    let run = |model: &str, s: &str, needles: &[&str]| {
        fails(
            &[
                "simulate",
                model,
                "--scenario",
                s,
                "--out",
                out,
                "--no-plots",
            ],
            needles,
        );
        assert!(!Path::new(out).exists(), "nothing written");
    };
    let s = scenario(
        "order.toml",
        "[initial]\ngear = \"1\"\n[controller]\norder = [\"1\", \"2\"]\nupshift_rpm = 3000\n",
    );
    run(
        model,
        &s,
        &[
            "key `controller.order`",
            "gear `1` (C1 B1)",
            "gear `2` (C2 B2)",
            "swaps C1 B1 for C2 B2",
        ],
    );
    let s = scenario("gear.toml", "[initial]\ngear = \"4\"\n");
    run(
        "models/simpson.gear",
        &s,
        &["key `initial.gear`", "unknown gear `4`", "`1`, `2`, `3`"],
    );
    let s = scenario(
        "speeds.toml",
        "[initial]\ngear = \"1\"\ninput_rpm = 1000\noutput_rpm = 1000\n",
    );
    run(
        "models/simpson.gear",
        &s,
        &["key `initial`", "inconsistent initial speeds", "2.4286"],
    );
    let s = scenario(
        "vehicle.toml",
        "[initial]\ngear = \"1\"\nvehicle_kmh = 10\n",
    );
    run(
        "simpson",
        &s,
        &[
            "key `initial.vehicle_kmh`",
            "has no vehicle",
            "`initial.output_rpm`",
        ],
    );
    let s = scenario(
        "input.toml",
        "[initial]\ngear = \"1\"\n[inputs]\np_cmd_X = [[0.0, 1.0]]\n",
    );
    run(
        "simpson",
        &s,
        &[
            "key `inputs.p_cmd_X`",
            "unknown input `p_cmd_X`",
            "`throttle`",
        ],
    );
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = succeeds(args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("orrery {args:?}: not JSON ({e}):\n{out}"))
}

/// The simulated steady state of the fixture's 3rd gear (interpreted) has
/// the flow structure of its lossless statics, and every branch's share
/// within 5 % of the input power of the static one (the rig still
/// accelerates its flywheel, which takes a few per cent).
#[test]
fn steady_state_power_flow_of_a_fixture_model() {
    let simulated = json(&[
        "powerflow",
        FIXTURE,
        "--gear",
        "3",
        "--source",
        "steady-state",
        "--json",
    ]);
    let ideal = json(&[
        "powerflow",
        FIXTURE,
        "--gear",
        "3",
        "--source",
        "statics",
        "--json",
    ]);
    assert_eq!(simulated["source"], "steady-state");
    assert!(simulated["input_power_w"].as_f64().unwrap() > 1e4);
    for key in ["splits", "merges", "loops"] {
        assert_eq!(simulated[key], ideal[key], "{key}");
    }
    let branches = |v: &serde_json::Value| -> Vec<(String, String, f64)> {
        v["branches"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| {
                (
                    b["element"].as_str().unwrap().to_string(),
                    b["port"].as_str().unwrap().to_string(),
                    b["fraction"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let sim = branches(&simulated);
    for (element, port, fraction) in branches(&ideal) {
        let got = sim
            .iter()
            .find(|b| b.0 == element && b.1 == port)
            .unwrap_or_else(|| panic!("no simulated branch {element} {port}"))
            .2;
        assert!(
            (got - fraction).abs() <= 0.05,
            "{element} {port}: simulated {got:.3}, statics {fraction:.3}"
        );
    }
}

/// An integration that fails keeps the runtime's error as its cause: the
/// message names the time and the state, the cause line says why.
#[test]
fn an_integration_failure_names_time_state_and_cause() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("boom.toml");
    fs::write(
        &s,
        "name = \"boom\"\nduration = 1\n[initial]\ngear = \"1\"\ninput_rpm = 1000\n[inputs]\np_cmd_C2 = [[0.0, 1e300]]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let stderr = fails(
        &[
            "simulate",
            "simpson",
            "--scenario",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
        ],
        &[
            "error: simulation failed: scenario `boom`: integration failed at t = ",
            "(state `",
            "\n  caused by: ",
        ],
    );
    assert_eq!(stderr.matches("error:").count(), 1, "{stderr}");
    assert!(!out.exists());
}
