//! FMU export (`orrery fmu`) and the FMU instance (crate orrery-fmu)
//! against the generated models: the archive's contents, the
//! ModelStructure dependencies against the generated Jacobian pattern and
//! the inputs' finite differences, directional derivatives against the
//! generated Jacobian and ∂f/∂t, and the command's errors (nothing written).
//! The FMU through its C API and FMPy: fmu/tests/test_fmu.py (.ci/fmu.sh).

use assert_cmd::Command;
use orrery::models::{NINE_SPEED_SOURCE, SIMPSON_SOURCE, nine_speed, simpson};
use orrery_fmu::structure::Var;
use orrery_fmu::{Instance, Kind};
use orrery_runtime::Model;
use std::collections::BTreeSet;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The generic library cargo built as the CLI's dependency (the CLI needs
/// some ELF library with the FMI entry points; its contents are copied).
fn library() -> PathBuf {
    let bin = Path::new(env!("CARGO_BIN_EXE_orrery"));
    let dir = bin.parent().expect("the binary has a directory");
    for p in [
        dir.join("liborrery_fmu.so"),
        dir.join("deps/liborrery_fmu.so"),
    ] {
        if p.is_file() {
            return p;
        }
    }
    panic!(
        "liborrery_fmu.so is neither in {} nor in its deps/: cargo builds it as the CLI's \
         dependency (crate-type cdylib); run `cargo build -p orrery-fmu`",
        dir.display()
    );
}

fn orrery() -> Command {
    Command::cargo_bin("orrery").expect("the orrery binary is built")
}

fn export(model: &str, kind: &str, out: &Path) {
    orrery()
        .args(["fmu", model, "--kind", kind, "--out"])
        .arg(out)
        .arg("--library")
        .arg(library())
        .assert()
        .success();
}

fn unzip(path: &Path) -> Vec<(String, Vec<u8>)> {
    let file = std::fs::File::open(path).expect("the FMU exists");
    let mut zip = zip::ZipArchive::new(file).expect("the FMU is a zip");
    (0..zip.len())
        .map(|i| {
            let mut f = zip.by_index(i).expect("entry");
            let mut data = Vec::new();
            f.read_to_end(&mut data).expect("entry reads");
            (f.name().to_string(), data)
        })
        .collect()
}

fn entry<'a>(files: &'a [(String, Vec<u8>)], name: &str) -> &'a [u8] {
    &files
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("the FMU has no {name}"))
        .1
}

/// The `<Unknown index dependencies>` of one `ModelStructure` section.
fn unknowns(xml: &str, section: &str) -> Vec<(u32, Vec<u32>)> {
    let start = xml.find(&format!("<{section}>")).expect("section");
    let end = xml.find(&format!("</{section}>")).expect("section end");
    xml[start..end]
        .lines()
        .filter(|l| l.contains("<Unknown"))
        .map(|l| {
            let attr = |name: &str| {
                let key = format!("{name}=\"");
                let from = l.find(&key).expect("attribute") + key.len();
                let to = from + l[from..].find('"').expect("quote");
                l[from..to].to_string()
            };
            let deps = attr("dependencies")
                .split_whitespace()
                .map(|d| d.parse().expect("index"))
                .collect();
            (attr("index").parse().expect("index"), deps)
        })
        .collect()
}

#[test]
fn the_archive_holds_description_binary_declaration_and_documentation() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("box.fmu");
    export("nine-speed", "both", &out);
    let files = unzip(&out);
    let names: BTreeSet<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        BTreeSet::from([
            "modelDescription.xml",
            "binaries/linux64/NineSpeed.so",
            "resources/model.gear",
            "documentation/index.html",
            "documentation/listing.txt",
        ])
    );
    let lib = std::fs::read(library()).unwrap();
    assert!(entry(&files, "binaries/linux64/NineSpeed.so") == lib.as_slice());
    assert_eq!(
        entry(&files, "resources/model.gear"),
        NINE_SPEED_SOURCE.as_bytes()
    );
    let listing = orrery::compiler::compile_str(NINE_SPEED_SOURCE)
        .unwrap()
        .listing();
    assert_eq!(
        entry(&files, "documentation/listing.txt"),
        listing.as_bytes()
    );
    let html = String::from_utf8(entry(&files, "documentation/index.html").to_vec()).unwrap();
    assert!(html.contains("whole vehicle driveline driven by the throttle"));
    let xml = String::from_utf8(entry(&files, "modelDescription.xml").to_vec()).unwrap();
    assert!(xml.contains(&format!(
        r#"guid="{}""#,
        orrery_fmu::guid(NINE_SPEED_SOURCE)
    )));
    assert!(xml.contains(r#"<ModelExchange modelIdentifier="NineSpeed""#));
    assert!(xml.contains(r#"<CoSimulation modelIdentifier="NineSpeed""#));
    let d = &nine_speed::DESCRIPTION;
    let variables = xml.matches("<ScalarVariable ").count();
    assert_eq!(
        variables,
        2 * d.states.len() + d.inputs.len() + d.outputs.len() + d.params.len()
    );
    // Every state has a nominal; every derivative links to its state.
    for (i, s) in d.states.iter().enumerate() {
        let der = format!(r#"name="der({})""#, s.name);
        let line = xml.lines().find(|l| l.contains(&der)).expect("der(x)");
        assert!(
            line.contains(&format!(r#"derivative="{}""#, i + 1)),
            "{line}"
        );
    }
    assert_eq!(xml.matches(" nominal=\"").count(), d.states.len());
}

#[test]
fn derivative_dependencies_are_the_generated_jacobian_pattern_and_the_input_sensitivities() {
    let dir = tempfile::tempdir().unwrap();
    for (name, desc, source) in [
        ("nine-speed", &nine_speed::DESCRIPTION, NINE_SPEED_SOURCE),
        ("simpson", &simpson::DESCRIPTION, SIMPSON_SOURCE),
    ] {
        let out = dir.path().join(format!("{name}.fmu"));
        export(name, "me", &out);
        let files = unzip(&out);
        let xml = String::from_utf8(entry(&files, "modelDescription.xml").to_vec()).unwrap();
        let n = desc.states.len() as u32;
        let m = desc.inputs.len() as u32;
        let mut states = BTreeSet::new();
        let mut inputs = BTreeSet::new();
        let derivatives = unknowns(&xml, "Derivatives");
        assert_eq!(derivatives.len(), n as usize);
        for (row, (index, deps)) in derivatives.into_iter().enumerate() {
            assert_eq!(
                index,
                n + row as u32 + 1,
                "der(x_{row}) is variable n + i + 1"
            );
            for dep in deps {
                match dep - 1 {
                    j if j < n => states.insert((row as u32, j)),
                    k if (2 * n..2 * n + m).contains(&k) => inputs.insert((row as u32, k - 2 * n)),
                    other => panic!("{name}: der(x_{row}) depends on variable {other}"),
                };
            }
        }
        let pattern: BTreeSet<(u32, u32)> = desc.jacobian_pattern.iter().copied().collect();
        assert_eq!(
            states, pattern,
            "{name}: state dependencies = Jacobian pattern"
        );
        // ∂f/∂u by central differences of the generated rhs at points with
        // clamp force on (pressures above the kiss point): non-zero exactly
        // on the declared input dependencies.
        let model = orrery::compiler::compile_str(source).unwrap().model();
        let mut found = BTreeSet::new();
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..4 {
            let x: Vec<f64> = (0..n).map(|_| 200.0 * next() - 100.0).collect();
            let u: Vec<f64> = (0..m)
                .map(|k| if k == 0 { 0.5 } else { 3e5 + 1.5e6 * next() })
                .collect();
            let du = vec![0.0; m as usize];
            for k in 0..m as usize {
                let h = if k == 0 { 1e-6 } else { 1.0 };
                let (mut up, mut um) = (u.clone(), u.clone());
                up[k] += h;
                um[k] -= h;
                let mut fp = vec![0.0; n as usize];
                let mut fm = vec![0.0; n as usize];
                model.rhs(0.0, &x, &up, &du, &mut fp);
                model.rhs(0.0, &x, &um, &du, &mut fm);
                for i in 0..n as usize {
                    if fp[i] != fm[i] {
                        found.insert((i as u32, k as u32));
                    }
                }
            }
        }
        assert_eq!(inputs, found, "{name}: input dependencies = non-zero ∂f/∂u");
        assert!(!inputs.is_empty());
    }
}

/// xorshift in [0, 1).
fn uniform(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn directional_derivatives_are_the_generated_jacobian_and_input_sensitivities() {
    let generated = nine_speed::NineSpeed::new([0.0; nine_speed::M]);
    let n = nine_speed::N;
    let m = nine_speed::M;
    let mut inst = Instance::new("probe", Kind::ModelExchange, NINE_SPEED_SOURCE).unwrap();
    let l = inst.structure().layout;
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let ders: Vec<u32> = (0..n).map(|i| l.vr(Var::Derivative(i))).collect();
    let state_vrs: Vec<u32> = (0..n).map(|j| l.vr(Var::State(j))).collect();
    let input_vrs: Vec<u32> = (0..m).map(|k| l.vr(Var::Input(k))).collect();
    for _ in 0..5 {
        let x: Vec<f64> = (0..n).map(|_| 400.0 * uniform(&mut seed) - 200.0).collect();
        let u: Vec<f64> = (0..m)
            .map(|k| {
                if k == 0 {
                    uniform(&mut seed)
                } else {
                    2e6 * uniform(&mut seed)
                }
            })
            .collect();
        let v: Vec<f64> = (0..n).map(|_| uniform(&mut seed) - 0.5).collect();
        let w: Vec<f64> = (0..m).map(|_| uniform(&mut seed) - 0.5).collect();
        inst.reset();
        inst.set_real(&state_vrs, &x).unwrap();
        inst.set_real(&input_vrs, &u).unwrap();
        inst.enter_initialization_mode().unwrap();
        // J·v from the generated Jacobian.
        let mut jac = vec![0.0; n * n];
        generated.jacobian(0.0, &x, &u, &[0.0; 7], &mut jac);
        let jv: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| jac[i * n + j] * v[j]).sum())
            .collect();
        let mut got = vec![0.0; n];
        inst.directional_derivative(&ders, &state_vrs, &v, &mut got)
            .unwrap();
        for i in 0..n {
            let scale: f64 = (0..n).map(|j| (jac[i * n + j] * v[j]).abs()).sum();
            assert!(
                (got[i] - jv[i]).abs() <= 1e-12 * scale.max(1e-300),
                "row {i}: {} vs J·v = {}",
                got[i],
                jv[i]
            );
        }
        // ∂f/∂u·w is the generated ∂f/∂t with du/dt = w (ẋ depends on t
        // only through the inputs).
        let mut fu = vec![0.0; n];
        generated.dfdt(0.0, &x, &u, &w, &mut fu);
        inst.directional_derivative(&ders, &input_vrs, &w, &mut got)
            .unwrap();
        let mut scale = vec![0.0; n];
        for (k, &wk) in w.iter().enumerate() {
            let mut col = vec![0.0; n];
            inst.directional_derivative(&ders, &input_vrs[k..=k], &[1.0], &mut col)
                .unwrap();
            for i in 0..n {
                scale[i] += (col[i] * wk).abs();
            }
        }
        for i in 0..n {
            assert!(
                (got[i] - fu[i]).abs() <= 1e-12 * scale[i],
                "row {i}: {} vs ∂f/∂u·w = {}",
                got[i],
                fu[i]
            );
        }
    }
}

#[test]
fn co_simulation_steps_follow_the_generated_model() {
    // One CS step of 10 ms against the generated model integrated by the
    // runtime's DynIntegrator-compatible Integrator at a much tighter
    // tolerance: both from the same start, held inputs.
    use orrery_runtime::{Integrator, Options};
    let mut inst = Instance::new("cs", Kind::CoSimulation, NINE_SPEED_SOURCE).unwrap();
    let l = inst.structure().layout;
    let d = &nine_speed::DESCRIPTION;
    let mut x0 = [0.0; nine_speed::N];
    x0[d.state("omega_in").unwrap().index()] = 100.0;
    let mut u = [0.0; nine_speed::M];
    u[d.input("throttle").unwrap().index()] = 0.8;
    u[d.input("p_cmd_FC1").unwrap().index()] = 5e5;
    let states: Vec<u32> = (0..l.n).map(|j| l.vr(Var::State(j))).collect();
    let inputs: Vec<u32> = (0..l.m).map(|k| l.vr(Var::Input(k))).collect();
    inst.setup_experiment(Some(1e-9), 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.set_real(&states, &x0).unwrap();
    inst.set_real(&inputs, &u).unwrap();
    inst.exit_initialization_mode().unwrap();
    for k in 0..10 {
        inst.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let mut x = vec![0.0; l.n];
    inst.get_real(&states, &mut x).unwrap();
    let mut sys = nine_speed::NineSpeed::new(u);
    let atol: [f64; nine_speed::N] =
        std::array::from_fn(|i| 1e-12 * orrery_fmu::structure::nominal(d.states[i].kind));
    let opts = Options::new(orrery_runtime::Method::Rodas5P)
        .with_tol_per_component([1e-12; nine_speed::N], atol)
        .with_max_steps(10_000_000);
    let mut reference = x0;
    Integrator::new(opts)
        .unwrap()
        .integrate(&mut sys, 0.0, &mut reference, 1e-2, &mut ())
        .unwrap();
    let w = d.state("omega_in").unwrap().index();
    assert!(
        (reference[w] - 100.0).abs() > 1e-3,
        "the engine speed moved"
    );
    for i in 0..l.n {
        let nominal = orrery_fmu::structure::nominal(d.states[i].kind);
        assert!(
            (x[i] - reference[i]).abs() <= 1e-6 * nominal.max(reference[i].abs()),
            "state {}: {} vs {}",
            d.states[i].name,
            x[i],
            reference[i]
        );
    }
}

#[test]
fn export_errors_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.fmu");
    let lib = library();
    let fails = |args: &[&str], words: &str| {
        let a = orrery()
            .args(["fmu"])
            .args(args)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure()
            .code(1);
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains(words), "{err}");
        assert!(!out.exists(), "nothing is written on error");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "no temporary file is left: {left:?}");
    };
    let lib_s = lib.to_str().unwrap();
    fails(
        &["no-such-model", "--library", lib_s],
        "unknown model `no-such-model`",
    );
    fails(
        &["simpson", "--fmi", "3.0", "--library", lib_s],
        "only FMI 2.0",
    );
    fails(
        &["simpson", "--library", "/nonexistent/lib.so"],
        "cannot read the FMU library",
    );
    let aux = tempfile::tempdir().unwrap();
    let not_elf = aux.path().join("not-elf.so");
    std::fs::write(&not_elf, b"not a library").unwrap();
    fails(
        &["simpson", "--library", not_elf.to_str().unwrap()],
        "not a 64-bit ELF",
    );
    // A model file with an error: its diagnostics, nothing written.
    let bad = aux.path().join("bad.gear");
    std::fs::write(&bad, "pub model X;\nmember a { inertia: }\n").unwrap();
    fails(
        &[bad.to_str().unwrap(), "--library", lib_s],
        "could not compile",
    );
    // An existing FMU is replaced only by a complete one.
    std::fs::write(&out, b"old").unwrap();
    orrery()
        .args([
            "fmu",
            "simpson",
            "--fmi",
            "3.0",
            "--library",
            lib_s,
            "--out",
        ])
        .arg(&out)
        .assert()
        .failure();
    assert_eq!(std::fs::read(&out).unwrap(), b"old");
    export("simpson", "cs", &out);
    assert!(
        unzip(&out)
            .iter()
            .any(|(n, _)| n == "binaries/linux64/Simpson.so")
    );
}
