//! The compile-fail sources in `tests/ui/` (for trybuild, once the
//! `transmission!` macro exists) run through the front end directly: each
//! must produce exactly the intended errors, at the intended lines, and
//! nothing else.

mod frontend_models;

use frontend_models::{dof, pos};
use orrery_compiler::check::check;
use orrery_compiler::parse::parse_tokens;
use orrery_compiler::{Diagnostic, Diagnostics};
use std::path::PathBuf;

fn ui_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/ui")
}

fn read(file: &str) -> String {
    let path = ui_dir().join(file);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The tokens inside the file's `transmission! { … }`.
fn macro_tokens(src: &str) -> proc_macro2::TokenStream {
    let file = syn::parse_file(src).expect("the file is valid Rust");
    file.items
        .into_iter()
        .find_map(|item| match item {
            syn::Item::Macro(m) if m.mac.path.is_ident("transmission") => Some(m.mac.tokens),
            _ => None,
        })
        .expect("a `transmission! { … }` item")
}

/// Parse errors, or else check errors, of a ui source.
fn front_end(src: &str) -> Result<orrery_compiler::topology::Topology, Vec<Diagnostic>> {
    let model = parse_tokens(macro_tokens(src)).map_err(|Diagnostics { errors }| errors)?;
    check(&model).map_err(|Diagnostics { errors }| errors)
}

/// Line (1-based) of the first line of `src` containing `needle`.
fn line_of(src: &str, needle: &str) -> usize {
    src.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("no line contains `{needle}`"))
        + 1
}

/// (file, [(message, a snippet of the line the error is on)]).
const EXPECTED: &[(&str, &[(&str, &str)])] = &[
    ("unknown_member.rs", &[("unknown member `b7`", "ring: b7")]),
    (
        "unknown_member_and_gear_dof.rs",
        &[
            ("unknown member `sunn`; did you mean `sun`?", "to sunn"),
            (
                "gear `2` leaves 2 degrees of freedom (expected 1) with forward engaged",
                "gears {",
            ),
        ],
    ),
    (
        "duplicate_name.rs",
        &[(
            "duplicate name `r` (first declared as a member at line 9)",
            "inertia: 0.06",
        )],
    ),
    (
        "unused_member.rs",
        &[(
            "member `spare` is not connected to any element",
            "member spare",
        )],
    ),
    (
        "gearset_member_twice.rs",
        &[(
            "gear set `EG1` uses member `inp` twice (as sun and as ring)",
            "ring: inp",
        )],
    ),
    (
        "clutch_same_member.rs",
        &[(
            "clutch `C1` cannot act: both ends are member `r`",
            "clutch C1",
        )],
    ),
    (
        "nonpositive_inertia.rs",
        &[(
            "inertia of member `r` must be positive (got 0)",
            "inertia: 0.0",
        )],
    ),
    (
        "nonpositive_teeth.rs",
        &[(
            "sun teeth of gear set `EG1` must be a positive integer (got 0)",
            "teeth: 0",
        )],
    ),
    (
        "nonpositive_radius.rs",
        &[(
            "radius of brake `B1` must be positive (got -0.1)",
            "radius: -0.1",
        )],
    ),
    (
        "unknown_gear_element.rs",
        &[(
            "unknown shift element `B2`; did you mean `B1`?",
            "gears { 1: B2 }",
        )],
    ),
    (
        "unknown_key.rs",
        &[(
            "unknown key `stifness` in gear set `EG1` (expected one of `sun`, `carrier`, `ring`, \
             `teeth`, `stiffness`, `damping`, `efficiency` or `loss_band`); did you mean `stiffness`?",
            "stifness: 4e5",
        )],
    ),
    (
        "new_element_values.rs",
        &[
            (
                "efficiency of gear set `EG1` must be in (0, 1] (got 1.2)",
                "efficiency: 1.2",
            ),
            (
                "heat_capacity of brake `B1` must be positive (got -40)",
                "heat_capacity: -40",
            ),
            (
                "drag of freewheel `F1` must be below its capacity (400 N·m ≥ 300 N·m)",
                "drag: 400",
            ),
            (
                "locks of freewheel `F1` must be `backward` or `forward` (the rotation of `to` it blocks), found `sideways`",
                "locks: sideways",
            ),
            (
                "the speed ratios of torque_factor of torque converter `TC` must be strictly increasing (0.5 after 0.8)",
                "0.5 => 2e-3",
            ),
        ],
    ),
    (
        "missing_key.rs",
        &[("brake `B1` is missing key `piston`", "brake B1")],
    ),
    (
        "duplicate_key.rs",
        &[("duplicate key `inertia` in member `r`", "inertia: 0.06")],
    ),
    (
        "unknown_item.rs",
        &[(
            "unknown item `gear` (expected one of `model`, `const`, `input`, `output`, `member`, \
             `gearset`, `friction`, `brake`, `clutch`, `freewheel`, `torque_converter`, `engine`, \
             `load`, `shaft`, `wheel`, `vehicle` or `gears`); did you mean `gears`?",
            "gear { 2: B1 }",
        )],
    ),
    (
        "unknown_friction.rs",
        &[("unknown friction material `cork`", "friction: cork")],
    ),
    (
        "no_input_member.rs",
        &[("model `NoInputMember` has no `input member`", "pub model")],
    ),
    (
        "engine_not_on_input.rs",
        &[(
            "the engine must drive the input member `inp`, not `out`",
            "engine on out",
        )],
    ),
    (
        "spring_exceeds_clamp.rs",
        &[(
            "spring force exceeds the maximum clamp force of brake `B1` \
             (30000 N ≥ max_pressure · piston = 20000 N)",
            "spring: 30000",
        )],
    ),
    (
        "several_errors.rs",
        &[
            (
                "inertia of member `out` must be positive (got -0.2)",
                "inertia: -0.2",
            ),
            (
                "member `spare` is not connected to any element",
                "member spare",
            ),
            ("unknown member `rr`; did you mean `r`?", "ring: rr"),
            (
                "clutch `C1` cannot act: both ends are member `r`",
                "clutch C1",
            ),
            (
                "duplicate name `B1` (first declared as a shift element at line 18)",
                "brake B1 on inp",
            ),
            ("unknown shift element `B3`; did you mean `B1`?", "2: B3"),
        ],
    ),
];

#[test]
fn every_ui_source_gives_exactly_its_errors() {
    for (file, expected) in EXPECTED {
        let src = read(file);
        let errors = match front_end(&src) {
            Ok(_) => panic!("{file}: the front end accepted it"),
            Err(errors) => errors,
        };
        let got: Vec<(String, usize)> = errors
            .iter()
            .map(|d| (d.message.clone(), pos(d.span).0))
            .collect();
        let want: Vec<(String, usize)> = expected
            .iter()
            .map(|(message, line)| ((*message).to_owned(), line_of(&src, line)))
            .collect();
        assert_eq!(got, want, "{file}");
    }
}

#[test]
fn gear_dof_source_has_a_two_dof_gear() {
    let src = read("gear_dof.rs");
    let gear_line = line_of(&src, "gears {");
    match front_end(&src) {
        // Until the analysis reports degrees of freedom, the model resolves:
        // check the mistake with the tests' own DOF count.
        Ok(topo) => {
            let dofs: Vec<(&str, usize)> = (0..topo.gears.len())
                .map(|g| (topo.gears[g].name.as_str(), dof(&topo, g)))
                .collect();
            assert_eq!(dofs, [("1", 1), ("2", 2)]);
        }
        // Once it does, its only error is about gear `2`.
        Err(errors) => {
            assert_eq!(errors.len(), 1, "{errors:?}");
            assert_eq!(pos(errors[0].span).0, gear_line);
        }
    }
}

#[test]
fn every_ui_source_is_covered() {
    let mut files: Vec<String> = std::fs::read_dir(ui_dir())
        .expect("tests/ui exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".rs"))
        .collect();
    files.sort();
    let mut covered: Vec<String> = EXPECTED.iter().map(|(f, _)| (*f).to_owned()).collect();
    covered.push("gear_dof.rs".to_owned());
    covered.sort();
    assert_eq!(files, covered);
}

#[test]
fn ui_sources_without_their_mistake_are_valid() {
    // The shared minimal model of the single-mistake files, with every gear
    // at one degree of freedom.
    let src = read("unknown_member.rs").replace("ring: b7", "ring: r");
    let topo = front_end(&src).unwrap_or_else(|e| panic!("{e:?}"));
    for g in 0..topo.gears.len() {
        assert_eq!(dof(&topo, g), 1);
    }
}
