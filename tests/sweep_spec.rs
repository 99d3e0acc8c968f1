//! The sweep file and its runs (`orrery::sweep::Sweep`): the points of grids,
//! lists and Latin hypercubes, scenario paths and parameters really reaching
//! the run, every load error naming its file and key, failed runs as rows,
//! and rows independent of the number of threads.

use orrery::sim::Scenario;
use orrery::sweep::{Kind, Row, Sweep, SweepError, Value};
use std::path::Path;

const HEAD: &str = "name = \"t\"\nmodel = \"nine-speed\"\nscenario = \"shift-4-5\"\n";

fn load(text: &str) -> Result<Sweep, SweepError> {
    Sweep::from_toml("sweep.toml", text, Path::new("."))
}

fn sweep(text: &str) -> Sweep {
    load(text).unwrap_or_else(|e| panic!("{e}"))
}

fn error(text: &str) -> String {
    match load(text) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => {
            assert_eq!(e.file, "sweep.toml");
            let s = e.to_string();
            assert!(s.starts_with("sweep.toml: "), "{s}");
            s
        }
    }
}

fn text(row: &Row, i: usize) -> &str {
    match &row.values[i] {
        Value::Text(s) => s,
        other => panic!("column {i} is {other:?}, expected text"),
    }
}

fn int(row: &Row, i: usize) -> i64 {
    match &row.values[i] {
        Value::Int(v) => *v,
        other => panic!("column {i} is {other:?}, expected an int"),
    }
}

fn float(row: &Row, i: usize) -> Option<f64> {
    match &row.values[i] {
        Value::Float(v) => *v,
        other => panic!("column {i} is {other:?}, expected a float"),
    }
}

fn pressure_point(s: &Scenario, element: &str, point: usize) -> [f64; 2] {
    s.pressure[element][point]
}

/// ∫ |P| dt of the named elements' dissipated power (trapezoid), J.
fn clutch_energy(r: &orrery::sim::Results, names: &[&str]) -> f64 {
    let t = r.time();
    r.layout
        .elements
        .iter()
        .filter(|e| names.contains(&e.name.as_str()))
        .map(|e| {
            let p = &r.data[e.power];
            (1..t.len())
                .map(|k| 0.5 * (p[k].abs() + p[k - 1].abs()) * (t[k] - t[k - 1]))
                .sum::<f64>()
        })
        .sum()
}

fn last_event(r: &orrery::sim::Results, kind: &str, subject: &str) -> Option<f64> {
    r.events
        .iter()
        .filter(|e| e.kind == kind && e.subject == subject)
        .map(|e| e.t)
        .next_back()
}

#[test]
fn a_sweep_can_be_shared_between_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Sweep>();
}

#[test]
fn a_grid_is_every_combination_row_major() {
    let s = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"grid\"\n\
         [[vary]]\nname = \"a\"\nvalues = [0.2, 0.4]\nscenario = \"pressure.FC1[3][0]\"\noffset = 1.0\n\
         [[vary]]\nname = \"b\"\nfrom = 1.0\nto = 2.0\nsteps = 3\nscenario = \"initial.vehicle_kmh\"\nscale = 50.0\n"
    ));
    assert_eq!(s.name(), "t");
    assert_eq!(s.len(), 6);
    assert_eq!(s.grid_shape(), Some(vec![2, 3]));
    assert_eq!(s.varied(), vec!["a", "b"]);
    let expected = [
        [0.2, 1.0],
        [0.2, 1.5],
        [0.2, 2.0],
        [0.4, 1.0],
        [0.4, 1.5],
        [0.4, 2.0],
    ];
    for (i, e) in expected.iter().enumerate() {
        assert_eq!(s.point(i), Some(&e[..]), "run {i}");
    }
    assert_eq!(s.point(6), None);
    // The columns: run, the varied quantities, status, error, steps, then
    // the metrics of shift 1 under the names the metrics module gives.
    let names: Vec<&str> = s.columns().iter().map(|c| c.name.as_str()).collect();
    let elements: Vec<String> = (1..=6).map(|k| format!("FC{k}")).collect();
    let mut want = vec!["run", "a", "b", "status", "error", "steps"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    want.extend(
        orrery::sim::metrics::metric_names(&elements)
            .iter()
            .map(|n| format!("s1_{n}")),
    );
    assert_eq!(names, want);
    let kinds: Vec<Kind> = s.columns().iter().take(6).map(|c| c.kind).collect();
    assert_eq!(
        kinds,
        [
            Kind::Int,
            Kind::Float,
            Kind::Float,
            Kind::Text,
            Kind::Text,
            Kind::Int
        ]
    );
    assert!(s.columns()[6..].iter().all(|c| c.kind == Kind::Float));
}

#[test]
fn more_shifts_give_more_metric_columns() {
    let one = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n[[vary]]\nname = \"a\"\nvalues = [1.0]\nscenario = \"duration\"\n"
    ));
    let three = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n[metrics]\nshifts = 3\n[[vary]]\nname = \"a\"\nvalues = [1.0]\nscenario = \"duration\"\n"
    ));
    let elements: Vec<String> = (1..=6).map(|k| format!("FC{k}")).collect();
    let metrics = orrery::sim::metrics::metric_names(&elements);
    assert_eq!(one.columns().len(), 5 + metrics.len());
    let names: Vec<&str> = three.columns()[5..]
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let want: Vec<String> = (1..=3)
        .flat_map(|k| metrics.iter().map(move |m| format!("s{k}_{m}")))
        .collect();
    assert_eq!(names, want);
}

#[test]
fn a_list_runs_its_values_in_order() {
    let s = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n\
         [[vary]]\nname = \"a\"\nvalues = [0.1, 0.3, 0.2]\nscenario = \"pressure.FC1[3][0]\"\noffset = 1.0\n\
         [[vary]]\nname = \"b\"\nvalues = [40, 50, 60]\nscenario = \"initial.vehicle_kmh\"\n"
    ));
    assert_eq!(s.len(), 3);
    assert_eq!(s.grid_shape(), None);
    assert_eq!(s.point(0), Some(&[0.1, 40.0][..]));
    assert_eq!(s.point(1), Some(&[0.3, 50.0][..]));
    assert_eq!(s.point(2), Some(&[0.2, 60.0][..]));
}

fn lhs(samples: usize, seed: u64) -> Sweep {
    sweep(&format!(
        "{HEAD}[sampling]\nkind = \"latin-hypercube\"\nsamples = {samples}\nseed = {seed}\n\
         [[vary]]\nname = \"a\"\nmin = 0.05\nmax = 0.5\nscenario = \"pressure.FC1[3][0]\"\noffset = 1.0\n\
         [[vary]]\nname = \"b\"\nmin = 30\nmax = 70\nscenario = \"initial.vehicle_kmh\"\n"
    ))
}

#[test]
fn a_latin_hypercube_has_one_sample_per_stratum_and_is_reproducible() {
    let n = 37;
    let s = lhs(n, 7);
    assert_eq!(s.len(), n);
    assert_eq!(s.grid_shape(), None);
    for (j, (min, max)) in [(0.05, 0.5), (30.0, 70.0)].into_iter().enumerate() {
        let mut strata: Vec<usize> = (0..n)
            .map(|i| {
                let x = s.point(i).unwrap()[j];
                assert!((min..=max).contains(&x), "{x} outside [{min}, {max}]");
                ((x - min) / (max - min) * n as f64).floor() as usize
            })
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..n).collect::<Vec<_>>(), "quantity {j}");
    }
    let points = |s: &Sweep| {
        (0..s.len())
            .map(|i| s.point(i).unwrap().to_vec())
            .collect::<Vec<_>>()
    };
    assert_eq!(points(&s), points(&lhs(n, 7)), "same seed, same samples");
    let other = points(&lhs(n, 8));
    let differ = points(&s)
        .iter()
        .zip(&other)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ > n / 2,
        "another seed: {differ} of {n} samples differ"
    );
    // The strata are paired at random: the two quantities' strata are not
    // in the same order (the chance that they are is 1/37!).
    let order = |j: usize| {
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| s.point(a).unwrap()[j].total_cmp(&s.point(b).unwrap()[j]));
        idx
    };
    assert_ne!(order(0), order(1));
}

#[test]
fn the_shipped_sweep_loads_and_its_corners_shift() {
    let s = Sweep::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/shift-4-5-ramps.toml"
    )))
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(s.len() >= 100);
    assert_eq!(s.grid_shape(), Some(vec![10, 10]));
    assert_eq!(s.varied(), vec!["on_ramp_s", "off_release_s"]);
    // Every corner completes the shift: FC1 lets go, then FC2 locks.
    for i in [0, 9, 90, 99] {
        let r = s.results(i).unwrap_or_else(|e| panic!("run {i}: {e}"));
        let unlock = last_event(&r, "unlock", "FC1").expect("FC1 unlocks");
        let lock = last_event(&r, "lock", "FC2").expect("FC2 locks");
        assert!(
            1.0 < unlock && unlock < lock && lock < 1.6,
            "run {i}: {unlock} {lock}"
        );
    }
    // With the fastest on-coming ramp, a later release of FC1 makes the two
    // brakes fight longer: more energy dissipated in FC1 + FC2.
    let energy: Vec<f64> = [0, 3, 6, 9]
        .iter()
        .map(|&i| clutch_energy(&s.results(i).unwrap(), &["FC1", "FC2"]))
        .collect();
    assert!(energy.windows(2).all(|w| w[0] < w[1]), "{energy:?}");
}

#[test]
fn a_scenario_path_changes_the_run() {
    let s = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n\
         [[vary]]\nname = \"on_ramp_s\"\nvalues = [0.1, 0.5]\n\
         set = [{{ scenario = \"pressure.FC2[3][0]\", offset = 1.0 }}, {{ scenario = \"pressure.FC2[4][0]\", offset = 1.5, scale = 1.0 }}]\n"
    ));
    let base = Scenario::built_in("shift-4-5").unwrap();
    for (i, ramp) in [0.1, 0.5].into_iter().enumerate() {
        let sc = s.scenario(i).unwrap();
        assert_eq!(pressure_point(&sc, "FC2", 3), [1.0 + ramp, 10.0]);
        assert_eq!(pressure_point(&sc, "FC2", 4), [1.5 + ramp, 20.0]);
        // Nothing else changed.
        assert_eq!(sc.pressure["FC1"], base.pressure["FC1"]);
        assert_eq!(sc.pressure["FC2"][..3], base.pressure["FC2"][..3]);
        assert_eq!(sc.duration, base.duration);
    }
    // A slower on-coming ramp locks FC2 later.
    let fast = last_event(&s.results(0).unwrap(), "lock", "FC2").unwrap();
    let slow = last_event(&s.results(1).unwrap(), "lock", "FC2").unwrap();
    assert!(slow > fast + 0.05, "lock at {fast} s and {slow} s");
}

#[test]
fn a_parameter_changes_the_run() {
    // In 4th gear at full throttle before the shift (t < 0.9 s) the vehicle
    // gains speed at a = (F − f·m·g − D) / (m + J_reflected): doubling the
    // mass m doubles the rolling resistance and nearly doubles the inertia,
    // so the speed gain falls to well under 3/4 of it (about half), but the
    // vehicle still accelerates.
    let s = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n[[vary]]\nname = \"mass\"\nvalues = [3500, 7000]\nparam = \"m_vehicle\"\n"
    ));
    let gain = |i: usize| {
        let r = s.results(i).unwrap();
        let v = &r.data[r.layout.vehicle_velocity.expect("a vehicle")];
        v[r.index_at(0.8)] - v[r.index_at(0.1)]
    };
    let (light, heavy) = (gain(0), gain(1));
    assert!(light > 0.0, "{light}");
    assert!(
        heavy < 0.75 * light && heavy > 0.25 * light,
        "{light} {heavy}"
    );
    // The same through `set` with offset and scale: 3500 + 1000 · 3.5 = 7000.
    let t = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n[[vary]]\nname = \"k\"\nvalues = [3.5]\nset = [{{ param = \"m_vehicle\", offset = 3500, scale = 1000 }}]\n"
    ));
    let r = t.results(0).unwrap();
    let v = &r.data[r.layout.vehicle_velocity.unwrap()];
    assert_eq!(v[r.index_at(0.8)] - v[r.index_at(0.1)], heavy);
}

#[test]
fn every_load_error_names_the_file_and_the_key() {
    let list = "[sampling]\nkind = \"list\"\n";
    let vary = "[[vary]]\nname = \"a\"\nvalues = [0.2]\nscenario = \"pressure.FC1[3][0]\"\n";
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            format!("{HEAD}nmae = 1\n{list}{vary}"),
            vec!["line 4", "nmae"],
        ),
        (
            format!("{HEAD}{list}[[vary]]\nname = \"a\"\nvaluez = [1]\nscenario = \"duration\"\n"),
            vec!["line", "valuez"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"pressure.FC9[0][0]\"\n"
            ),
            vec!["`scenario`", "FC9", "`FC2`"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"pressure.FC2[9][0]\"\n"
            ),
            vec!["`scenario`", "index 9"],
        ),
        (
            format!("{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"name\"\n"),
            vec!["`scenario`", "expected a number"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"pressure..FC2\"\n"
            ),
            vec!["`scenario`", "expected a key"],
        ),
        (
            format!("{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nparam = \"J_nope\"\n"),
            vec!["`param`", "J_nope", "`J_in`"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1, -2]\nparam = \"m_vehicle\"\n"
            ),
            vec!["`param`", "m_vehicle", "-2", "> 0"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"grid\"\n[[vary]]\nname = \"a\"\nvalues = []\nscenario = \"duration\"\n"
            ),
            vec!["`values`", "empty"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"grid\"\n[[vary]]\nname = \"a\"\nfrom = 1\nto = 2\nsteps = 1\nscenario = \"duration\"\n"
            ),
            vec!["`steps`"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"grid\"\n[[vary]]\nname = \"a\"\nfrom = 1\nto = 2\nscenario = \"duration\"\n"
            ),
            vec!["`steps`", "missing"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"latin-hypercube\"\nsamples = 10\n[[vary]]\nname = \"a\"\nmin = 1\nmax = 2\nscenario = \"duration\"\n"
            ),
            vec!["`sampling.seed`"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"latin-hypercube\"\nseed = 1\n[[vary]]\nname = \"a\"\nmin = 1\nmax = 2\nscenario = \"duration\"\n"
            ),
            vec!["`sampling.samples`"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"latin-hypercube\"\nsamples = 4\nseed = 1\n[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"duration\"\n"
            ),
            vec!["`values`", "latin-hypercube"],
        ),
        (
            format!(
                "{HEAD}[sampling]\nkind = \"latin-hypercube\"\nsamples = 4\nseed = 1\n[[vary]]\nname = \"a\"\nmin = 3\nmax = 2\nscenario = \"duration\"\n"
            ),
            vec!["`min`", "`max`"],
        ),
        (
            format!(
                "{HEAD}{list}{vary}[[vary]]\nname = \"b\"\nvalues = [1, 2]\nscenario = \"duration\"\n"
            ),
            vec!["`values`", "expected 1 values"],
        ),
        (
            format!("{HEAD}[sampling]\nkind = \"random\"\n{vary}"),
            vec!["`sampling.kind`", "random"],
        ),
        (format!("{HEAD}{list}"), vec!["`vary`"]),
        (
            format!(
                "{HEAD}{list}{vary}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"duration\"\n"
            ),
            vec!["`name`", "already a column"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"status\"\nvalues = [1]\nscenario = \"duration\"\n"
            ),
            vec!["`name`", "status"],
        ),
        (
            format!("{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\n"),
            vec!["`[[vary]]` #1", "expected what it sets"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"duration\"\nparam = \"J_in\"\n"
            ),
            vec!["`scenario`", "`param`"],
        ),
        (
            format!(
                "{HEAD}{list}[[vary]]\nname = \"a\"\nvalues = [nan]\nscenario = \"duration\"\n"
            ),
            vec!["`values`", "finite"],
        ),
        (
            format!("name = \"t\"\nmodel = \"ten-speed\"\nscenario = \"shift-4-5\"\n{list}{vary}"),
            vec!["`model`", "ten-speed", "`nine-speed`"],
        ),
        (
            format!(
                "name = \"t\"\nmodel = \"nine-speed\"\nscenario = \"no-such-file.toml\"\n{list}{vary}"
            ),
            vec!["`scenario`", "no-such-file.toml"],
        ),
        (
            format!(
                "name = \"t\"\nmodel = \"nine-speed\"\nscenario = \"shift-9-10\"\n{list}{vary}"
            ),
            vec!["`scenario`", "`shift-4-5`"],
        ),
    ];
    for (text, needles) in cases {
        let e = error(&text);
        for n in needles {
            assert!(
                e.contains(n),
                "`{n}` missing from: {e}\n--- for ---\n{text}"
            );
        }
    }
}

#[test]
fn errors_in_the_files_a_sweep_names_name_those_files() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "name = \"x\"\nduration = 1\nspeed = 3\n[initial]\nengaged = []\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("bad.gear"), "pub model Broken;\nmember {\n").unwrap();
    let sweep_file = dir.path().join("s.toml");
    let vary = "[sampling]\nkind = \"list\"\n[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"duration\"\n";
    std::fs::write(
        &sweep_file,
        format!("name = \"t\"\nmodel = \"nine-speed\"\nscenario = \"bad.toml\"\n{vary}"),
    )
    .unwrap();
    let e = Sweep::from_file(&sweep_file).err().expect("a bad scenario");
    assert!(e.file.ends_with("bad.toml"), "{e}");
    assert!(
        e.message.contains("line 3") && e.message.contains("speed"),
        "{e}"
    );
    std::fs::write(
        &sweep_file,
        format!("name = \"t\"\nmodel = \"bad.gear\"\nscenario = \"shift-4-5\"\n{vary}"),
    )
    .unwrap();
    let e = Sweep::from_file(&sweep_file).err().expect("a bad model");
    assert!(e.file.ends_with("bad.gear"), "{e}");
    assert!(e.message.contains("could not compile"), "{e}");
    let e = Sweep::from_file(&dir.path().join("missing.toml"))
        .err()
        .expect("no file");
    assert!(
        e.file.ends_with("missing.toml") && e.message.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn a_model_and_scenario_from_files_resolve_next_to_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("model.gear"),
        orrery::models::SIMPSON_SOURCE,
    )
    .unwrap();
    let (_, scenario) = orrery::sim::scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == "simpson-1-2-3")
        .unwrap();
    std::fs::write(dir.path().join("scenario.toml"), scenario).unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(
        &file,
        "name = \"t\"\nmodel = \"model.gear\"\nscenario = \"scenario.toml\"\n[sampling]\nkind = \"list\"\n\
         [[vary]]\nname = \"a\"\nvalues = [0.5]\nscenario = \"duration\"\n",
    )
    .unwrap();
    let s = Sweep::from_file(&file).unwrap_or_else(|e| panic!("{e}"));
    let row = s.run(0);
    assert_eq!(text(&row, 2), "ok", "{row:?}");
    assert!(int(&row, 4) > 0);
}

#[test]
fn a_failing_run_is_a_failed_row_and_the_others_go_on() {
    // Run 1 commands 2000 bar, which the scenario refuses (0 to 1000 bar);
    // run 2 asks for a run that does not exist.
    let s = sweep(&format!(
        "{HEAD}[sampling]\nkind = \"list\"\n[[vary]]\nname = \"peak_bar\"\nvalues = [20, 2000]\nscenario = \"pressure.FC2[4][1]\"\n"
    ));
    let rows = s.run_many(&[0, 1, 2], Some(2));
    let n = s.columns().len();
    assert!(rows.iter().all(|r| r.values.len() == n));
    let status = s.columns().iter().position(|c| c.name == "status").unwrap();
    assert_eq!(rows[0].run(), Some(0));
    assert_eq!(text(&rows[0], status), "ok");
    assert_eq!(text(&rows[0], status + 1), "");
    assert!(int(&rows[0], status + 2) > 100);
    assert_eq!(float(&rows[0], 1), Some(20.0));

    assert_eq!(rows[1].run(), Some(1));
    assert_eq!(text(&rows[1], status), "failed");
    let e = text(&rows[1], status + 1);
    assert!(e.contains("pressure.FC2") && e.contains("2000"), "{e}");
    assert_eq!(int(&rows[1], status + 2), 0);
    assert_eq!(float(&rows[1], 1), Some(2000.0));
    assert!((status + 3..n).all(|i| float(&rows[1], i).is_none()));

    assert_eq!(rows[2].run(), Some(2));
    assert_eq!(text(&rows[2], status), "failed");
    assert!(text(&rows[2], status + 1).contains("no run 2"));
}

#[test]
fn rows_do_not_depend_on_the_number_of_threads() {
    let s = Sweep::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/shift-4-5-ramps.toml"
    )))
    .unwrap();
    let indices = [17, 0, 99, 42, 42, 5, 63, 88];
    let one = s.run_many(&indices, Some(1));
    let two = s.run_many(&indices, Some(2));
    let all = s.run_many(&indices, None);
    let runs: Vec<Option<usize>> = one.iter().map(Row::run).collect();
    assert_eq!(runs, indices.iter().map(|&i| Some(i)).collect::<Vec<_>>());
    // Bit for bit: compare the floats' bits, not their values.
    let bits = |rows: &[Row]| {
        format!(
            "{:?}",
            rows.iter()
                .map(|r| r
                    .values
                    .iter()
                    .map(|v| match v {
                        Value::Float(f) => format!("{:?}", f.map(f64::to_bits)),
                        other => format!("{other:?}"),
                    })
                    .collect::<Vec<_>>())
                .collect::<Vec<_>>()
        )
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(bits(&one), bits(&all));
    assert_eq!(one[3], s.run(42));
    assert!(one.iter().all(|r| text(r, 3) == "ok"), "{one:?}");
}

#[test]
fn the_fingerprint_follows_the_texts() {
    let body = "[sampling]\nkind = \"list\"\n[[vary]]\nname = \"a\"\nvalues = [1]\nscenario = \"duration\"\n";
    let a = sweep(&format!("{HEAD}{body}")).fingerprint();
    assert_eq!(a, sweep(&format!("{HEAD}{body}")).fingerprint());
    assert_ne!(
        a,
        sweep(&format!("{HEAD}{body}# a comment\n")).fingerprint()
    );
    let other_scenario = HEAD.replace("shift-4-5", "full-throttle");
    assert_ne!(a, sweep(&format!("{other_scenario}{body}")).fingerprint());
    assert!(a.starts_with("fnv1a64:") && a.len() == 8 + 16, "{a}");
}
