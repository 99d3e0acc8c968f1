//! The `orrery` command line, end to end: bad input gives one clear message
//! and exit status 1 (2 for usage errors) and leaves nothing half-written;
//! the analyses reproduce the reference numbers of the nine-speed gearbox
//! (docs/reference/nine-speed.md).

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

const NINE_SPEED: &str = "models/nine_speed.gear";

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

/// Runs and expects exit status 1 with every `needle` in stderr; returns stderr.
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

/// Runs and expects success; returns stdout.
fn succeeds(args: &[&str]) -> String {
    let (code, stdout, stderr) = orrery(args);
    assert_eq!(code, 0, "orrery {args:?}: stderr {stderr}");
    stdout
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = succeeds(args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("orrery {args:?}: not JSON ({e}):\n{out}"))
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// Names of the entries of a directory, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

fn scenario_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("s.toml");
    fs::write(&p, text).unwrap();
    p
}

const GOOD_SCENARIO_HEAD: &str = "name = \"mine\"\nduration = 0.5\n";

// --- usage --------------------------------------------------------------

#[test]
fn help_lists_every_subcommand() {
    let out = succeeds(&["--help"]);
    for cmd in [
        "equations",
        "ratios",
        "statics",
        "check",
        "simulate",
        "powerflow",
    ] {
        assert!(out.contains(cmd), "{cmd} missing from --help:\n{out}");
    }
    for cmd in [
        "equations",
        "ratios",
        "statics",
        "check",
        "simulate",
        "powerflow",
    ] {
        let out = succeeds(&[cmd, "--help"]);
        assert!(out.contains("Usage: orrery"), "{out}");
    }
    let out = succeeds(&["powerflow", "--help"]);
    assert!(out.contains("--gear") && out.contains("--svg") && out.contains("--dot"));
}

#[test]
fn usage_errors_exit_with_2() {
    let (code, _, stderr) = orrery(&["ratios"]);
    assert_eq!(code, 2, "{stderr}");
    let (code, _, stderr) = orrery(&["frobnicate"]);
    assert_eq!(code, 2, "{stderr}");
    let (code, _, stderr) = orrery(&["powerflow"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--gear"), "{stderr}");
    let (code, _, stderr) = orrery(&["powerflow", "--gear", "5", "--threshold", "-1"]);
    assert_eq!(code, 2, "{stderr}");
}

// --- bad input ----------------------------------------------------------

#[test]
fn missing_file() {
    fails(
        &["check", "no/such/model.gear"],
        &["cannot read `no/such/model.gear`", "No such file"],
    );
    fails(&["ratios", "missing.gear"], &["cannot read `missing.gear`"]);
}

#[test]
fn a_directory_given_as_file() {
    let dir = tempfile::tempdir().unwrap();
    fails(
        &["equations", path_str(dir.path())],
        &["cannot read", "is a directory"],
    );
    fails(&["check", "models"], &["`models`", "is a directory"]);
}

#[test]
fn a_file_that_is_not_utf8() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("binary.gear");
    fs::write(&p, b"pub model X;\nmember \xff\xfe { inertia: 1 }\n").unwrap();
    fails(
        &["check", path_str(&p)],
        &["binary.gear", "not UTF-8", "line 2, column 8"],
    );
}

const SEVERAL_MISTAKES: &str = "pub model Bad;

input member inp { inertia: 0.05 }
member sun { inertia: -0.01 }
output member out { inertia: 0.1 }
member ring { inertia: 0.02 }

gearset G1: simple { sun: sun, carrier: out, ring: rimg, teeth: 30 / 70 }

friction wet { curve: [0 => 0.10, 2 => 0.12], sigma0: 3000 }

clutch C1 from inp to sun { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
brake C1 on ring { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }

gears { 1: C1 B9 }
";

#[test]
fn every_mistake_is_reported_with_position_and_caret() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.gear");
    fs::write(&p, SEVERAL_MISTAKES).unwrap();
    let file = path_str(&p);
    for cmd in ["check", "equations", "ratios", "statics"] {
        let (code, stdout, stderr) = orrery(&[cmd, file]);
        assert_eq!(code, 1, "{cmd}: {stderr}");
        assert!(stdout.is_empty(), "{cmd}: {stdout}");
        for (pos, what) in [
            ("4:23", "inertia of member `sun` must be positive"),
            ("8:52", "unknown member `rimg`"),
            ("13:7", "duplicate name `C1`"),
            ("15:15", "unknown shift element `B9`"),
        ] {
            let line = format!("{file}:{pos}: error: {what}");
            assert!(stderr.contains(&line), "{cmd}: `{line}` not in:\n{stderr}");
        }
        // The source lines with carets under the spans.
        assert!(
            stderr.contains("4 | member sun { inertia: -0.01 }"),
            "{stderr}"
        );
        assert!(
            stderr.contains("  |                       ^^^^^\n"),
            "{stderr}"
        );
        assert!(stderr.contains("  |                                                    ^^^^\n"));
        assert!(stderr.contains("error: could not compile"), "{stderr}");
        assert!(stderr.contains("4 errors"), "{stderr}");
    }
}

#[test]
fn bad_toml_scenarios_name_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let run = |text: &str, needles: &[&str]| {
        let s = scenario_file(dir.path(), text);
        let mut all = vec!["s.toml"];
        all.extend_from_slice(needles);
        fails(
            &[
                "simulate",
                "--scenario",
                path_str(&s),
                "--out",
                path_str(&out),
            ],
            &all,
        );
        assert!(
            !out.exists(),
            "a rejected scenario must not create the output directory"
        );
    };
    // Syntax error.
    run(
        "name = \"x\"\nduration 0.5\n[initial]\nengaged = []\n",
        &["line 2, column"],
    );
    // Unknown key.
    run(
        &format!("{GOOD_SCENARIO_HEAD}speed = 3\n[initial]\nengaged = []\n"),
        &["line 3", "speed"],
    );
    // Wrong type.
    run(
        "name = \"x\"\nduration = \"long\"\n[initial]\nengaged = []\n",
        &["line 2"],
    );
    // Missing scenario file.
    fails(
        &["simulate", "--scenario", "no/such.toml"],
        &["cannot read `no/such.toml`"],
    );
}

#[test]
fn unknown_model() {
    fails(
        &["simulate", "--model", "ten-speed"],
        &["unknown model `ten-speed`", "`nine-speed`", "`simpson`"],
    );
    fails(
        &["powerflow", "--model", "ten-speed", "--gear", "1"],
        &["unknown model `ten-speed`", "`nine-speed`"],
    );
    fails(&["ratios", "ten-speed"], &["unknown model `ten-speed`"]);
}

/// Every model can be simulated now (issue 9); a scenario written for
/// another model is refused with the key and this model's names.
#[test]
fn a_scenario_for_another_model_names_the_models_elements() {
    fails(
        &[
            "simulate",
            "--model",
            "simpson",
            "--scenario",
            "take-off",
            "--no-plots",
        ],
        &[
            "simulation failed",
            "key `initial.engaged`",
            "unknown shift element `FC2`",
            "`C1`, `C2`, `B1`, `B2`",
        ],
    );
    fails(
        &["simulate", "models/simpson.gear", "--scenario", "shift-4-5"],
        &["unknown shift element `FC1`", "model `Simpson` has"],
    );
}

#[test]
fn unknown_scenario() {
    fails(
        &["simulate", "--scenario", "take-of"],
        &[
            "unknown scenario `take-of`",
            "`take-off`",
            "`shift-4-5`",
            "`full-throttle`",
        ],
    );
}

#[test]
fn unknown_gear() {
    fails(
        &["powerflow", "--gear", "10"],
        &["unknown gear `10`", "`R`", "`1`", "`9`"],
    );
    fails(
        &["powerflow", "--model", NINE_SPEED, "--gear", "five"],
        &["unknown gear `five`"],
    );
}

#[test]
fn an_output_directory_that_cannot_be_created() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plain-file");
    fs::write(&file, "not a directory").unwrap();
    let out = file.join("sub");
    let stderr = fails(
        &[
            "simulate",
            "--scenario",
            "take-off",
            "--out",
            path_str(&out),
        ],
        &["cannot create output directory", "sub"],
    );
    assert_eq!(
        stderr.matches("error:").count(),
        1,
        "one message:\n{stderr}"
    );
    assert_eq!(entries(dir.path()), ["plain-file"]);
    assert_eq!(
        orrery(&["simulate", "--out", ""]).0,
        2,
        "an empty path is a usage error"
    );
    // The output directory is itself a file.
    fails(
        &[
            "simulate",
            "--scenario",
            "take-off",
            "--out",
            path_str(&file),
        ],
        &["not a directory"],
    );
}

#[test]
fn an_output_that_is_a_directory_is_refused_before_running() {
    let dir = tempfile::tempdir().unwrap();
    fs::create_dir(dir.path().join("results.csv")).unwrap();
    fails(
        &[
            "simulate",
            "--scenario",
            "take-off",
            "--out",
            path_str(dir.path()),
        ],
        &["results.csv", "not a regular file"],
    );
    assert_eq!(entries(dir.path()), ["results.csv"]);
}

/// A scenario the simulator cannot run (it names a shift element the model
/// does not have): the command fails and leaves the output directory as it
/// was — no results.csv, no temporary files.
#[test]
fn nothing_half_written_on_failure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("keep.txt"), "mine").unwrap();
    let s = scenario_file(
        dir.path(),
        &format!("{GOOD_SCENARIO_HEAD}[initial]\nengaged = [\"FC9\"]\nengine_rpm = 1000\n"),
    );
    fails(
        &[
            "simulate",
            "--scenario",
            path_str(&s),
            "--out",
            path_str(&out),
        ],
        &["simulation failed"],
    );
    assert_eq!(entries(&out), ["keep.txt"]);
    // A directory the run created is removed again.
    let fresh = dir.path().join("fresh/nested");
    fails(
        &[
            "simulate",
            "--scenario",
            path_str(&s),
            "--out",
            path_str(&fresh),
        ],
        &["simulation failed"],
    );
    assert!(!dir.path().join("fresh").exists());
}

/// A run that fails half-way, after results.csv has been receiving its
/// samples on the writer thread (an input whose interpolation overflows to
/// NaN at t = 0.5 s, 50 samples in): the command fails naming the input and
/// leaves the output directory as it was.
#[test]
fn nothing_half_written_when_the_run_fails_mid_way() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("keep.txt"), "mine").unwrap();
    let s = scenario_file(
        dir.path(),
        "name = \"mid-way\"\nduration = 1.0\nsample_interval = 0.01\nthrottle = [[0.0, 1.0]]\n\
         [initial]\nengaged = [\"FC2\", \"FC4\"]\nengine_rpm = 1000.0\nvehicle_kmh = 0.0\n\
         [inputs]\np_cmd_FC3 = [[0.0, 0.0], [0.5, 0.0], [0.5000000000000002, 1.7e308]]\n",
    );
    fails(
        &[
            "simulate",
            "--scenario",
            path_str(&s),
            "--out",
            path_str(&out),
        ],
        &[
            "simulation failed",
            "input `p_cmd_FC3` is not finite at t = 0.5000 s",
        ],
    );
    assert_eq!(entries(&out), ["keep.txt"]);
}

/// A run writes every file, complete, and no temporary is left.
#[test]
fn simulate_writes_results_columns_summary_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (code, stdout, stderr) = orrery(&[
        "simulate",
        "--scenario",
        "take-off",
        "--out",
        path_str(&out),
    ]);
    assert_eq!(code, 0, "{stderr}");
    // No progress bar when stderr is not a terminal.
    assert!(stderr.is_empty(), "{stderr}");
    assert_eq!(
        entries(&out),
        [
            "columns.json",
            "results.csv",
            "summary.json",
            "take-off.png",
            "take-off.svg"
        ]
    );
    let columns: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("columns.json")).unwrap()).unwrap();
    let columns = columns.as_array().expect("an array of columns");
    assert_eq!(columns[0], serde_json::json!({"name": "t", "unit": "s"}));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "take-off");
    assert_eq!(summary["model"], "nine-speed");
    assert!(summary["stats"]["wall_time_s"].is_number());
    assert!(summary["stats"]["total_wall_time_s"].is_number());
    assert!(summary["stats"]["steps"].as_u64().unwrap() > 0);
    assert!(
        summary["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["kind"] == "lock")
    );
    assert_eq!(summary["files"].as_array().unwrap().len(), 5);
    let csv = fs::read_to_string(out.join("results.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(header.split(',').count(), columns.len());
    assert_eq!(
        csv.lines().count() as u64,
        summary["samples"].as_u64().unwrap() + 1
    );
    check_xml(&fs::read_to_string(out.join("take-off.svg")).unwrap()).unwrap();
    assert!(
        stdout.contains("wrote") && stdout.contains("FC1 locks"),
        "{stdout}"
    );

    // --no-plots; a second run into the same directory replaces the files.
    let (code, _, stderr) = orrery(&[
        "simulate",
        "--scenario",
        "take-off",
        "--out",
        path_str(&out),
        "--no-plots",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["files"].as_array().unwrap().len(), 3);
    assert!(entries(&out).iter().all(|n| !n.starts_with('.')));
}

#[test]
fn diagram_files_are_all_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plain-file");
    fs::write(&file, "x").unwrap();
    let dot = dir.path().join("flow.dot");
    let bad_svg = file.join("flow.svg");
    fails(
        &[
            "powerflow",
            "--gear",
            "5",
            "--dot",
            path_str(&dot),
            "--svg",
            path_str(&bad_svg),
        ],
        &["cannot write", "flow.svg"],
    );
    assert_eq!(entries(dir.path()), ["plain-file"]);
}

// --- results ------------------------------------------------------------

#[test]
fn check_prints_a_summary() {
    let out = succeeds(&["check", NINE_SPEED]);
    assert!(
        out.contains("ok: model NineSpeed: 29 states, 7 inputs, 89 parameters, 10 gears"),
        "{out}"
    );
    assert_eq!(out.lines().count(), 1);
    let out = succeeds(&["check", "simpson"]);
    assert!(out.contains("ok: model"), "{out}");
}

#[test]
fn equations_print_system_2() {
    let out = succeeds(&["equations", NINE_SPEED]);
    assert!(
        out.contains("J_in · ω̇_in = T_in + T_a2 − T_FC5 − T_FC6\n"),
        "{out}"
    );
    assert!(out.contains("J_c3b4 · ω̇_c3b4 = T_c3 + T_b4 − T_shaft_1 − T_shaft_2\n"));
    assert_eq!(out, succeeds(&["equations", "nine-speed"]));
}

#[test]
fn equations_as_latex() {
    let out = succeeds(&["equations", NINE_SPEED, "--latex"]);
    assert!(
        out.contains(
            "J_{in} \\cdot \\dot{\\omega}_{in} &= T_{in} + T_{a2} - T_{FC5} - T_{FC6} \\\\\n"
        ),
        "{out}"
    );
    assert!(out.contains("\\begin{align*}\n") && out.ends_with("\\end{align*}\n"));
    assert!(out.contains("\\intertext{Member balances (system (2))}"));
    assert!(
        out.contains("\\mu_{FC1} &= \\sigma_{0,FC1} \\cdot z_{FC1}"),
        "{out}"
    );
    assert!(out.contains("\\dot{\\theta}_{EG1} &= "), "{out}");
    // Nothing of the listing's unicode is left, and braces balance.
    for c in ['ω', 'θ', 'φ', '·', '−', '\u{307}', '²'] {
        assert!(!out.contains(c), "`{c}` left in LaTeX");
    }
    let body: String = out.lines().filter(|l| !l.starts_with('%')).collect();
    let mut depth = 0i32;
    let mut prev = ' ';
    for c in body.chars() {
        if prev != '\\' {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                _ => {}
            }
            assert!(depth >= 0, "unbalanced braces");
        }
        prev = if prev == '\\' { ' ' } else { c };
    }
    assert_eq!(depth, 0, "unbalanced braces");
}

const RATIOS: [(&str, f64); 10] = [
    ("R", -5.9512),
    ("1", 5.5970),
    ("2", 3.0222),
    ("3", 2.0699),
    ("4", 1.5110),
    ("5", 1.2050),
    ("6", 1.0000),
    ("7", 0.8546),
    ("8", 0.7473),
    ("9", 0.6593),
];

#[test]
fn ratios_as_json() {
    let v = json(&["ratios", NINE_SPEED, "--json"]);
    let gears = v["gears"].as_array().expect("gears array");
    assert_eq!(gears.len(), 10);
    for (g, (name, ratio)) in gears.iter().zip(RATIOS) {
        assert_eq!(g["name"], name);
        let r = g["ratio"].as_f64().expect("ratio is a number");
        assert_eq!(format!("{r:.4}"), format!("{ratio:.4}"), "gear {name}");
        assert_eq!(g["dof"], 1);
        assert_eq!(g["elements"].as_array().unwrap().len(), 3);
    }
    assert_eq!(
        gears[1]["elements"],
        serde_json::json!(["FC1", "FC2", "FC4"])
    );
    assert_eq!(gears[1]["idle"], serde_json::json!([]));
    assert_eq!(gears[2]["idle"], serde_json::json!(["FC1"]));
    assert_eq!(gears[6]["idle"], serde_json::json!(["FC3"]));
    // Exactly the documented keys.
    let keys: Vec<&String> = gears[0].as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 5, "{keys:?}");
}

#[test]
fn ratios_as_a_table() {
    let out = succeeds(&["ratios", NINE_SPEED]);
    for (name, ratio) in RATIOS {
        let row = out
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row for gear {name}:\n{out}"));
        assert!(row.contains(&format!("{ratio:.4}")), "{row}");
    }
    assert!(out.contains("FC1 carries no torque"), "{out}");
    assert!(out.contains("FC3 carries no torque"), "{out}");
    let all = succeeds(&["ratios", NINE_SPEED, "--all-combinations"]);
    assert!(
        all.contains("combinations leave one degree of freedom"),
        "{all}"
    );
    let all = json(&["ratios", NINE_SPEED, "--all-combinations", "--json"]);
    assert!(all["gears"].as_array().unwrap().len() >= 10);
}

/// The reference table of shift-element torques per unit input torque.
const STATICS: [(&str, &[(&str, f64)]); 10] = [
    ("R", &[("FC2", 1.012), ("FC3", 3.905), ("FC4", -7.963)]),
    ("1", &[("FC1", -3.905), ("FC2", 1.012), ("FC4", 7.489)]),
    ("2", &[("FC1", 0.0), ("FC4", 2.022), ("FC6", 1.000)]),
    ("3", &[("FC1", 1.444), ("FC2", -0.374), ("FC6", 1.370)]),
    ("4", &[("FC1", 0.511), ("FC3", 0.511), ("FC6", 1.000)]),
    ("5", &[("FC2", 0.205), ("FC3", 0.791), ("FC6", 0.797)]),
    ("6", &[("FC3", 0.0), ("FC5", 0.669), ("FC6", 0.331)]),
    ("7", &[("FC2", -0.145), ("FC3", -0.561), ("FC5", 1.144)]),
    ("8", &[("FC1", -0.253), ("FC3", -0.253), ("FC5", 1.000)]),
    ("9", &[("FC1", -0.460), ("FC2", 0.119), ("FC5", 0.882)]),
];

#[test]
fn statics_reproduce_the_reference_table() {
    let v = json(&["statics", NINE_SPEED, "--json"]);
    let gears = v["gears"].as_array().expect("gears array");
    assert_eq!(gears.len(), 10);
    for (g, (name, torques)) in gears.iter().zip(STATICS) {
        assert_eq!(g["name"], name);
        for &(element, t) in torques {
            let got = g["elements"][element]
                .as_f64()
                .unwrap_or_else(|| panic!("gear {name}: no {element} in {g}"));
            assert!(
                (got - t).abs() < 6e-4,
                "gear {name} {element}: {got} vs {t}"
            );
        }
        let ratio = g["ratio"].as_f64().unwrap();
        assert!((g["output"].as_f64().unwrap() - ratio).abs() < 1e-9);
        for set in ["EG1", "EG2", "EG3", "EG4"] {
            for port in ["sun", "carrier", "ring"] {
                assert!(g["gearsets"][set][port].is_number(), "{name} {set} {port}");
            }
        }
    }
    // 1st gear: the sun of EG2 (the input shaft) reacts the unit input torque.
    assert!((gears[1]["gearsets"]["EG2"]["sun"].as_f64().unwrap() + 1.0).abs() < 1e-9);
    let table = succeeds(&["statics", NINE_SPEED]);
    assert!(table.contains("-3.905") && table.contains("7.489") && table.contains("0.205"));
    assert!(table.contains("0 (idle)"), "{table}");
}

#[test]
fn fifth_gear_power_flow() {
    let v = json(&["powerflow", "--gear", "5", "--json", "--source", "statics"]);
    assert_eq!(v["gear"], "5");
    assert_eq!(v["source"], "statics");
    assert!((v["input_power_w"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    let fraction = |element: &str, port: &str| {
        v["branches"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["element"] == element && b["port"] == port)
            .and_then(|b| b["fraction"].as_f64())
            .unwrap_or_else(|| panic!("no branch {element} {port}"))
    };
    assert!((fraction("EG2", "sun") - 0.20).abs() < 0.02);
    assert!((fraction("EG4", "carrier") + 2.00).abs() < 0.02);
    assert!((fraction("EG4", "sun") - 0.80).abs() < 0.02);
    assert!((fraction("EG3", "ring") - 1.00).abs() < 0.02);
    assert!(fraction("EG1", "sun").abs() < 0.02);
    let sun = v["branches"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["element"] == "EG2" && b["port"] == "sun")
        .unwrap();
    assert_eq!(sun["member"], "in");
    assert_eq!(v["loops"].as_array().unwrap().len(), 2);
    let splits: Vec<&str> = v["splits"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s.as_str())
        .collect();
    for s in ["in", "c1a3", "c3b4"] {
        assert!(splits.contains(&s), "{s} not in splits {splits:?}");
    }
    let merges = v["merges"].to_string();
    for m in ["EG2 carrier", "EG3 carrier", "EG4 carrier"] {
        assert!(merges.contains(m), "{m} not in merges {merges}");
    }
    let text = succeeds(&["powerflow", "--gear", "5", "--source", "statics"]);
    assert!(text.contains("circulation loops: 2"), "{text}");
    // Without --source the built-in model's flow is simulated.
    let default = json(&["powerflow", "--gear", "5", "--json"]);
    assert_eq!(default["source"], "steady-state");
}

#[test]
fn fifth_gear_power_flow_from_the_simulated_steady_state() {
    let v = json(&[
        "powerflow",
        "--gear",
        "5",
        "--source",
        "steady-state",
        "--json",
    ]);
    assert_eq!(v["source"], "steady-state");
    assert!(
        v["input_power_w"].as_f64().unwrap() > 1e3,
        "in W: {}",
        v["input_power_w"]
    );
    let fraction = |element: &str, port: &str| {
        v["branches"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["element"] == element && b["port"] == port)
            .and_then(|b| b["fraction"].as_f64())
            .unwrap_or_else(|| panic!("no branch {element} {port}"))
    };
    assert!((fraction("EG2", "sun") - 0.20).abs() < 0.02);
    assert!((fraction("EG4", "carrier") + 2.00).abs() < 0.02);
    assert_eq!(v["loops"].as_array().unwrap().len(), 2);
    // Any model's steady state is simulated (issue 9), here the Simpson rig's.
    let simpson = json(&[
        "powerflow",
        "--model",
        "simpson",
        "--gear",
        "1",
        "--source",
        "steady-state",
        "--json",
    ]);
    assert_eq!(simpson["source"], "steady-state");
    assert!(
        simpson["input_power_w"].as_f64().unwrap() > 1e3,
        "in W: {}",
        simpson["input_power_w"]
    );
    let (code, _, stderr) = orrery(&["powerflow", "--gear", "5", "--source", "guess"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("statics") && stderr.contains("steady-state"),
        "{stderr}"
    );
}

#[test]
fn svg_and_dot_diagrams_are_well_formed() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("flow.svg");
    let dot = dir.path().join("flow.dot");
    let out = succeeds(&[
        "powerflow",
        "--gear",
        "5",
        "--svg",
        path_str(&svg),
        "--dot",
        path_str(&dot),
    ]);
    assert!(out.contains("wrote"), "{out}");
    assert_eq!(entries(dir.path()), ["flow.dot", "flow.svg"]);

    let svg_text = fs::read_to_string(&svg).unwrap();
    check_xml(&svg_text).unwrap_or_else(|e| panic!("SVG is not well-formed: {e}"));
    assert!(svg_text.contains("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg_text.contains("class=\"loop\""), "loop edges are marked");
    assert!(svg_text.contains("class=\"flow\""));
    assert!(svg_text.contains(">split</text>") && svg_text.contains(">merge @ carrier</text>"));
    for node in ["in", "c3b4", "EG4", "FC6", "engine", "load"] {
        assert!(
            svg_text.contains(&format!(">{node}</text>")),
            "{node} not drawn"
        );
    }
    assert!(svg_text.contains("carrier −2.00"), "fraction labels");

    let dot_text = fs::read_to_string(&dot).unwrap();
    assert!(dot_text.contains("digraph power_flow {"));
    assert!(dot_text.trim_end().ends_with('}'));
    assert_eq!(dot_text.matches('{').count(), dot_text.matches('}').count());
    assert_eq!(dot_text.matches('"').count() % 2, 0);
    assert!(dot_text.contains("\"member:in\" -> \"gearset:EG2\" [label=\"sun 0.20\""));
    assert!(dot_text.contains("\"gearset:EG4\" -> \"member:c3b4\" [label=\"carrier −2.00\""));
    assert!(
        dot_text.contains("color=\"#d62728\""),
        "loop edges highlighted"
    );
    assert!(dot_text.contains("shape=box") && dot_text.contains("shape=ellipse"));

    // Every gear of the shift matrix draws.
    for (gear, _) in RATIOS {
        let svg = dir.path().join(format!("g{gear}.svg"));
        succeeds(&["powerflow", "--gear", gear, "--svg", path_str(&svg)]);
        check_xml(&fs::read_to_string(&svg).unwrap())
            .unwrap_or_else(|e| panic!("gear {gear}: {e}"));
    }
}

/// A small XML well-formedness check: one root element, properly nested and
/// closed tags, quoted attributes without `<`, known entities only.
fn check_xml(text: &str) -> Result<(), String> {
    let mut rest = text.trim_start();
    if let Some(r) = rest.strip_prefix("<?xml") {
        rest = &r[r.find("?>").ok_or("unterminated XML declaration")? + 2..];
    }
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let check_text = |t: &str| -> Result<(), String> {
        let mut s = t;
        while let Some(i) = s.find('&') {
            let end = s[i..].find(';').ok_or("unterminated entity")?;
            let entity = &s[i + 1..i + end];
            if !["amp", "lt", "gt", "quot", "apos"].contains(&entity) && !entity.starts_with('#') {
                return Err(format!("unknown entity &{entity};"));
            }
            s = &s[i + end..];
        }
        if t.contains('>') && t.contains('<') {
            return Err("stray angle bracket".into());
        }
        Ok(())
    };
    while !rest.is_empty() {
        let lt = rest.find('<').unwrap_or(rest.len());
        let content = &rest[..lt];
        if stack.is_empty() && !content.trim().is_empty() {
            return Err(format!("text outside the root: {content:?}"));
        }
        check_text(content)?;
        rest = &rest[lt..];
        if rest.is_empty() {
            break;
        }
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").ok_or("unterminated comment")? + 3..];
            continue;
        }
        let gt = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .ok_or(format!("</{name}> without opening tag"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let (name, mut attrs) = tag.split_once(char::is_whitespace).unwrap_or((tag, ""));
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':')
        {
            return Err(format!("bad tag name {name:?}"));
        }
        loop {
            attrs = attrs.trim_start();
            if attrs.is_empty() {
                break;
            }
            let eq = attrs
                .find('=')
                .ok_or(format!("attribute without value in <{name}>"))?;
            let key = attrs[..eq].trim();
            if key.is_empty() || key.contains(char::is_whitespace) {
                return Err(format!("bad attribute {key:?} in <{name}>"));
            }
            let after = &attrs[eq + 1..];
            let quote = after.chars().next().ok_or("missing attribute value")?;
            if quote != '"' && quote != '\'' {
                return Err(format!("unquoted attribute {key} in <{name}>"));
            }
            let end = after[1..].find(quote).ok_or("unterminated attribute")? + 1;
            let value = &after[1..end];
            if value.contains('<') {
                return Err(format!("`<` in attribute {key}"));
            }
            check_text(value)?;
            attrs = &after[end + 1..];
        }
        if stack.is_empty() {
            roots += 1;
        }
        if !self_closing {
            stack.push(name.to_string());
        }
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

#[test]
fn the_xml_checker_rejects_broken_documents() {
    assert!(check_xml("<svg><g></g></svg>").is_ok());
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg a=b></svg>").is_err());
    assert!(check_xml("<svg>&nbsp;</svg>").is_err());
    assert!(check_xml("<svg/><svg/>").is_err());
}
