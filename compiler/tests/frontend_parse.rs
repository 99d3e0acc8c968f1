//! Parser tests: the whole grammar on complete models, constant folding and
//! spans, and every syntax error with its message and position.

mod frontend_models;

use frontend_models::{NINE_SPEED, SIMPSON, loc, pos};
use orrery_compiler::ast::{GearSetKind, MemberRole, ShiftKind, ident_name};
use orrery_compiler::parse::{parse_str, parse_tokens};
use orrery_compiler::{Diagnostic, Diagnostics};

fn parse_ok(src: &str) -> orrery_compiler::ast::Model {
    match parse_str(src) {
        Ok(model) => model,
        Err(e) => panic!("unexpected errors:\n{e}"),
    }
}

fn parse_err(src: &str) -> Vec<Diagnostic> {
    match parse_str(src) {
        Ok(_) => panic!("expected errors, the model parsed"),
        Err(Diagnostics { errors }) => errors,
    }
}

/// Asserts exactly one error, with `message`, at the `nth` occurrence of `at`.
#[track_caller]
fn single_error(src: &str, message: &str, at: &str, nth: usize) {
    let errors = parse_err(src);
    let rendered: Vec<String> = errors.iter().map(|d| d.message.clone()).collect();
    assert_eq!(errors.len(), 1, "errors: {rendered:#?}");
    assert_eq!(errors[0].message, message);
    assert_eq!(
        pos(errors[0].span),
        loc(src, at, nth),
        "position of `{message}`"
    );
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

// ---------------------------------------------------------------------------
// Complete models

#[test]
fn nine_speed_parses_completely() {
    let m = parse_ok(NINE_SPEED);
    assert_eq!(m.name.to_string(), "NineSpeed");
    assert!(matches!(m.vis, syn::Visibility::Public(_)));
    assert_eq!(m.docs, ["Nine-speed gearbox of the paper, system (2)."]);

    let names: Vec<String> = m.members.iter().map(|x| ident_name(&x.name)).collect();
    assert_eq!(
        names,
        ["in", "b2", "b1c2", "a1", "c1a3", "b3c4", "a4", "c3b4"]
    );
    assert_eq!(m.members[0].role, MemberRole::Input);
    assert_eq!(
        m.members[0].docs,
        ["Input shaft = sun a2, engine lumped in."]
    );
    assert_eq!(m.members[1].role, MemberRole::Internal);
    assert_eq!(m.members[7].role, MemberRole::Output);
    assert_eq!(m.members[7].inertia.unwrap().value, 0.035);

    assert_eq!(m.gearsets.len(), 4);
    let eg2 = &m.gearsets[1];
    assert_eq!(eg2.name.to_string(), "EG2");
    assert_eq!(eg2.kind, GearSetKind::Simple);
    assert_eq!(ident_name(&eg2.sun), "in");
    assert_eq!(eg2.carrier.to_string(), "b2");
    assert_eq!(eg2.ring.to_string(), "b1c2");
    assert_eq!((eg2.teeth_sun.value, eg2.teeth_ring.value), (42.0, 122.0));
    assert_eq!(
        eg2.stiffness.map(|n| n.value),
        Some(5e5),
        "from `const C_B`"
    );
    assert!(eg2.damping.is_none());
    assert_eq!(m.gearsets[3].damping.map(|n| n.value), Some(120.0));
    assert!(m.gearsets[0].stiffness.is_none());

    assert_eq!(m.frictions.len(), 1);
    let f = &m.frictions[0];
    assert_eq!(f.curve.len(), 7);
    assert_eq!((f.curve[2].0.value, f.curve[2].1.value), (2.0, 0.120));
    assert_eq!(f.sigma0.value, 5000.0);

    assert_eq!(m.shift_elements.len(), 6);
    let fc1 = &m.shift_elements[0];
    assert!(matches!(&fc1.kind, ShiftKind::Brake { on } if on == "b2"));
    assert_eq!(fc1.plates.value, 8.0);
    assert!(fc1.valve_lag.is_none() && fc1.max_pressure.is_none() && fc1.sigma1.is_none());
    let fc2 = &m.shift_elements[1];
    assert!(close(fc2.spring.value, 1000.0), "1.0 * BAR * 0.010");
    let fc3 = &m.shift_elements[2];
    assert!(matches!(&fc3.kind, ShiftKind::Clutch { from, to } if from == "b2" && to == "c1a3"));
    assert_eq!(fc3.valve_lag.map(|n| n.value), Some(0.03));
    assert_eq!(
        m.shift_elements[3].max_pressure.map(|n| n.value),
        Some(18e5)
    );
    assert_eq!(m.shift_elements[4].sigma1.map(|n| n.value), Some(0.5));
    let fc5 = &m.shift_elements[4];
    assert!(matches!(&fc5.kind, ShiftKind::Clutch { from, .. } if ident_name(from) == "in"));

    assert_eq!(m.engines.len(), 1);
    assert_eq!(ident_name(&m.engines[0].member), "in");
    assert_eq!(m.engines[0].torque.len(), 9);
    assert_eq!(m.engines[0].torque[8].0.value, 6500.0);

    assert_eq!(m.shafts.len(), 2);
    assert_eq!(m.shafts[1].name.to_string(), "shaft_2");
    assert_eq!(m.shafts[1].from.to_string(), "c3b4");
    assert_eq!(m.shafts[1].to.to_string(), "rear");
    assert_eq!(m.shafts[1].ratio.map(|n| n.value), Some(3.07));

    assert_eq!(m.wheels.len(), 2);
    let w = &m.wheels[0];
    assert_eq!(
        (w.inertia.value, w.radius.value, w.rolling.value),
        (3.0, 0.37, 0.012)
    );
    assert_eq!(
        [w.tire.b, w.tire.c, w.tire.d, w.tire.e, w.tire.v_min].map(|n| n.value),
        [10.0, 1.9, 1.0, 0.97, 0.5]
    );

    assert_eq!(m.vehicles.len(), 1);
    let v = &m.vehicles[0];
    assert_eq!(v.mass.value, 3500.0);
    assert!(close(v.drag.value, 0.5 * 1.2 * 0.35 * 2.8));
    assert_eq!(
        (v.front.to_string(), v.rear.to_string()),
        ("front".into(), "rear".into())
    );

    assert_eq!(m.gears.len(), 1);
    let gears = &m.gears[0].gears;
    let names: Vec<&str> = gears.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["R", "1", "2", "3", "4", "5", "6", "7", "8", "9"]);
    let fifth: Vec<String> = gears[5].elements.iter().map(|e| e.to_string()).collect();
    assert_eq!(fifth, ["FC2", "FC3", "FC6"]);
}

#[test]
fn simpson_parses_with_keys_in_any_order() {
    let m = parse_ok(SIMPSON);
    assert_eq!(m.name.to_string(), "Simpson");
    assert!(matches!(m.vis, syn::Visibility::Inherited));
    let pg2 = &m.gearsets[1];
    assert_eq!(pg2.sun.to_string(), "sun");
    assert_eq!(pg2.carrier.to_string(), "carrier2");
    assert_eq!(pg2.ring.to_string(), "carrier_ring");
    assert_eq!(m.shift_elements.len(), 4);
    assert_eq!(m.loads.len(), 1);
    assert_eq!(m.loads[0].viscous.value, 2.0);
    assert_eq!(m.gears[0].gears.len(), 4);
    assert_eq!(m.gears[0].gears[3].name, "R");
}

#[test]
fn double_pinion_sets_and_trailing_commas() {
    let src = "model M;\n\
               gearset EG9: double_pinion { sun: x, carrier: y, ring: z, teeth: 30 / 90, stiffness: 5e5, damping: 120, }\n\
               gears { R: A B, 1: C, }\n";
    let m = parse_ok(src);
    assert_eq!(m.gearsets[0].kind, GearSetKind::DoublePinion);
    assert_eq!(m.gears[0].gears.len(), 2);
    assert_eq!(m.gears[0].gears[1].elements.len(), 1);
}

#[test]
fn empty_gear_is_allowed_by_the_parser() {
    let m = parse_ok("model M; gears { N: , 1: A }");
    assert!(m.gears[0].gears[0].elements.is_empty());
}

#[test]
fn numbers_fold_with_constants_precedence_and_unary_minus() {
    let src = "model M;\n\
               const A = 2;\n\
               const B = A * 1.5e1 + 1;\n\
               member x { inertia: -(A + 1) * 3 / 4 - -1 }\n\
               member y { inertia: B - A / (1 + 1) }\n\
               member z { inertia: 0x10 }\n";
    let m = parse_ok(src);
    assert_eq!(m.members[0].inertia.unwrap().value, -1.25);
    assert_eq!(m.members[1].inertia.unwrap().value, 30.0);
    assert_eq!(m.members[2].inertia.unwrap().value, 16.0);
}

#[test]
fn number_spans_cover_the_whole_expression() {
    let src = "model M;\nmember x { inertia: 0.5 * (1 + 2) }\n";
    let m = parse_ok(src);
    let span = m.members[0].inertia.unwrap().span;
    assert_eq!(pos(span), (2, 21));
    let end = span.end();
    // 0-based exclusive end: just past the closing parenthesis.
    assert_eq!((end.line, end.column), (2, 33));
}

#[test]
fn gear_set_declaration_span_runs_from_keyword_to_brace() {
    let src =
        "model M;\n/// docs\ngearset G: simple {\n sun: a, carrier: b, ring: c, teeth: 1 / 2\n}\n";
    let m = parse_ok(src);
    let g = &m.gearsets[0];
    assert_eq!(pos(g.span), (3, 1));
    assert_eq!(g.span.end().line, 5);
    assert_eq!(g.docs, ["docs"]);
}

#[test]
fn teeth_accept_constants_and_parentheses() {
    let m = parse_ok(
        "model M; const Z = 40; gearset G: simple { sun: a, carrier: b, ring: c, teeth: Z / (2 * Z + 6) }",
    );
    let g = &m.gearsets[0];
    assert_eq!((g.teeth_sun.value, g.teeth_ring.value), (40.0, 86.0));
}

#[test]
fn raw_identifiers_resolve_to_plain_names() {
    let m =
        parse_ok("model M; input member r#in { inertia: 1 } engine on r#in { torque: [0 => 1] }");
    assert_eq!(ident_name(&m.members[0].name), "in");
    assert_eq!(ident_name(&m.engines[0].member), "in");
}

#[test]
fn parse_tokens_accepts_macro_input() {
    let tokens = quote::quote! {
        /// From tokens.
        pub model FromTokens;
        input member a { inertia: 1.0 }
        gears { 1: X Y }
    };
    let m = parse_tokens(tokens).expect("parses");
    assert_eq!(m.name.to_string(), "FromTokens");
    assert_eq!(m.docs, ["From tokens."]);
    assert_eq!(m.gears[0].gears[0].elements.len(), 2);
}

// ---------------------------------------------------------------------------
// Errors, one per kind

#[test]
fn unknown_key() {
    let src = "model M;\nmember b2 { inertai: 1 }\n";
    // The key error, and the missing `inertia` it leaves behind.
    let errors = parse_err(src);
    assert_eq!(errors.len(), 2);
    assert_eq!(errors[0].message, "member `b2` is missing key `inertia`");
    assert_eq!(pos(errors[0].span), loc(src, "b2", 1));
    assert_eq!(
        errors[1].message,
        "unknown key `inertai` in member `b2` (expected one of `inertia` or `bearing`); did you mean `inertia`?"
    );
    assert_eq!(pos(errors[1].span), (2, 13));
}

#[test]
fn unknown_key_lists_the_allowed_keys() {
    let src = "model M;\nload drag on x { viscous: 1, stiffness: 2 }\n";
    single_error(
        src,
        "unknown key `stiffness` in load `drag` (expected `viscous`)",
        "stiffness",
        1,
    );
    let src = "model M;\nshaft s from a to b { stiffness: 1, damping: 2, gain: 3 }\n";
    single_error(
        src,
        "unknown key `gain` in shaft `s` (expected one of `stiffness`, `damping` or `ratio`)",
        "gain",
        1,
    );
}

#[test]
fn duplicate_key() {
    let src = "model M;\nmember b2 { inertia: 1, inertia: 2 }\n";
    single_error(src, "duplicate key `inertia` in member `b2`", "inertia", 2);
}

#[test]
fn missing_key() {
    let src = "model M;\nbrake FC1 on b2 { friction: f, plates: 2, radius: 0.1, spring: 10 }\n";
    single_error(src, "brake `FC1` is missing key `piston`", "FC1", 1);
}

#[test]
fn missing_key_in_a_nested_table() {
    let src = "model M;\nwheel w { inertia: 1, radius: 0.3, rolling: 0, tire: { b: 1, c: 1, d: 1, v_min: 1 } }\n";
    single_error(src, "`tire` of wheel `w` is missing key `e`", "tire", 1);
}

#[test]
fn unknown_item_keyword() {
    let src = "model M;\ngear EG1: simple { sun: a, carrier: b, ring: c, teeth: 1 / 2 }\n";
    single_error(
        src,
        "unknown item `gear` (expected one of `model`, `const`, `input`, `output`, `member`, \
         `gearset`, `friction`, `brake`, `clutch`, `freewheel`, `torque_converter`, `engine`, \
         `load`, `shaft`, `wheel`, `vehicle` or `gears`); did you mean `gears`?",
        "gear",
        1,
    );
}

#[test]
fn unknown_constant() {
    let src = "model M;\nconst C_B = 5e5;\nmember x { inertia: C_b }\n";
    single_error(src, "unknown constant `C_b`; did you mean `C_B`?", "C_b", 1);
}

#[test]
fn constants_must_be_declared_before_use() {
    let src = "model M;\nmember x { inertia: J }\nconst J = 1;\n";
    single_error(src, "unknown constant `J`", "J }", 1);
}

#[test]
fn duplicate_constant() {
    let src = "model M;\nconst J = 1;\nconst J = 2;\n";
    single_error(src, "duplicate constant `J`", "J", 2);
}

#[test]
fn division_by_zero() {
    let src = "model M;\nmember x { inertia: 1 / (2 - 2) }\n";
    single_error(src, "division by zero", "(2 - 2)", 1);
}

#[test]
fn number_suffix() {
    let src = "model M;\nmember x { inertia: 2f32 }\n";
    single_error(
        src,
        "number suffix `f32` is not allowed (all numbers are `f64`)",
        "2f32",
        1,
    );
}

#[test]
fn not_a_number() {
    let src = "model M;\nmember x { inertia: \"heavy\" }\n";
    single_error(src, "expected a number", "\"heavy\"", 1);
}

#[test]
fn incomplete_expression_points_at_the_closing_brace() {
    let src = "model M;\nmember x { inertia: 1 + }\n";
    single_error(src, "unexpected end of input, expected a number", "}", 1);
}

#[test]
fn missing_comma() {
    let src = "model M;\nshaft s from a to w { stiffness: 1 damping: 2 }\n";
    // The rest of the body is skipped, so `damping` is reported missing too.
    let errors = parse_err(src);
    assert_eq!(errors.len(), 2);
    assert_eq!(errors[0].message, "shaft `s` is missing key `damping`");
    assert_eq!(errors[1].message, "expected `,`");
    assert_eq!(pos(errors[1].span), loc(src, "damping", 1));
}

#[test]
fn teeth_need_a_slash() {
    let src = "model M;\ngearset G: simple { sun: a, carrier: b, ring: c, teeth: 46, }\n";
    single_error(
        src,
        "expected `/` between the sun and ring tooth counts (`teeth: 46 / 86`)",
        ", }",
        1,
    );
}

#[test]
fn curve_points_need_an_arrow() {
    let src = "model M;\nfriction f { curve: [0 => 0.1, 1, 0.2], sigma0: 1 }\n";
    single_error(src, "expected `=>`", ", 0.2", 1);
}

#[test]
fn unknown_gear_set_kind() {
    let src = "model M;\ngearset G: ravigneaux { sun: a, carrier: b, ring: c, teeth: 1 / 2 }\n";
    single_error(
        src,
        "unknown gear-set kind `ravigneaux` (expected `simple` or `double_pinion`)",
        "ravigneaux",
        1,
    );
}

#[test]
fn keyword_names_need_the_raw_prefix() {
    let src = "model M;\ninput member in { inertia: 1 }\n";
    single_error(src, "`in` is a Rust keyword; write it as `r#in`", "in {", 1);
}

#[test]
fn missing_header() {
    let src = "member x { inertia: 1 }\n";
    single_error(
        src,
        "missing model header: expected `model Name;` as the first item",
        "member",
        1,
    );
}

#[test]
fn header_must_come_first() {
    let src = "member x { inertia: 1 }\nmodel M;\n";
    single_error(
        src,
        "the `model Name;` header must be the first item",
        "model",
        1,
    );
}

#[test]
fn duplicate_header() {
    let src = "model M;\nmodel N;\n";
    single_error(src, "duplicate model header", "N", 1);
}

#[test]
fn visibility_only_on_the_header() {
    let src = "model M;\npub member x { inertia: 1 }\n";
    single_error(
        src,
        "visibility is only allowed on the `model` header",
        "pub",
        1,
    );
}

#[test]
fn only_doc_attributes() {
    let src = "model M;\n#[inline]\nmember x { inertia: 1 }\n";
    single_error(
        src,
        "unsupported attribute: only doc comments (`///`) are allowed here",
        "#",
        1,
    );
}

#[test]
fn header_without_semicolon_at_end_of_input() {
    let src = "model M";
    single_error(src, "expected `;`", "M", 1);
    let src = "model M;\nmember x";
    single_error(src, "expected curly braces", "x", 1);
    let src = "model M;\nmember x { inertia: 1 } wheel";
    single_error(src, "expected a name", "wheel", 1);
}

#[test]
fn unbalanced_delimiter_is_a_lex_error() {
    let errors = parse_err("model M;\nmember x { inertia: 1 \n");
    assert_eq!(errors.len(), 1);
    assert!(
        errors[0]
            .message
            .starts_with("cannot split the declaration into tokens")
    );
}

#[test]
fn bad_gear_row() {
    let src = "model M;\ngears { 1: A B, 2: A 3, 3: C }\n";
    single_error(src, "expected a shift element or `,`", "3,", 1);
}

#[test]
fn several_syntax_errors_are_all_reported_in_source_order() {
    let src = "\
model M;
member a { inertia: 1, inertia: 2 }
gear G { }
member b { mass: 3 }
gearset G: simple { sun: a, carrier: b, ring: c, teeth: 30 }
friction f { curve: [0 => 0.1], sigma0: 1 / 0 }
const K = 1 +;
member c { inertia: K }
";
    let errors = parse_err(src);
    let got: Vec<(String, (usize, usize))> = errors
        .iter()
        .map(|d| (d.message.clone(), pos(d.span)))
        .collect();
    let expected =
        vec![
        ("duplicate key `inertia` in member `a`".to_owned(), loc(src, "inertia", 2)),
        (
            "unknown item `gear` (expected one of `model`, `const`, `input`, `output`, `member`, \
             `gearset`, `friction`, `brake`, `clutch`, `freewheel`, `torque_converter`, `engine`, \
             `load`, `shaft`, `wheel`, `vehicle` or `gears`); did you mean `gears`?"
                .to_owned(),
            loc(src, "gear G", 1),
        ),
        ("member `b` is missing key `inertia`".to_owned(), loc(src, "b {", 1)),
        (
            "unknown key `mass` in member `b` (expected one of `inertia` or `bearing`)".to_owned(),
            loc(src, "mass", 1),
        ),
        (
            "unexpected end of input, expected `/` between the sun and ring tooth counts \
             (`teeth: 46 / 86`)"
                .to_owned(),
            loc(src, "}\nfriction", 1),
        ),
        ("division by zero".to_owned(), loc(src, "0 }\nconst", 1)),
        ("expected a number".to_owned(), loc(src, ";\nmember c", 1)),
        ("unknown constant `K`".to_owned(), loc(src, "K }", 1)),
    ];
    assert_eq!(got, expected);
}

#[test]
fn inner_doc_comments_are_rejected() {
    let src = "//! File docs.\nmodel M;\n";
    single_error(
        src,
        "inner attributes and `//!` comments are not supported; document the model with `///` \
         on its `model` header",
        "//!",
        1,
    );
}

#[test]
fn expected_a_key() {
    let src = "model M;\nmember x { : 1, inertia: 1 }\n";
    single_error(src, "expected a key (`key: value`)", ": 1", 1);
}

#[test]
fn gear_names_keep_their_literal_text() {
    let m = parse_ok("model M; gears { 1st: A, 2: B, N: }");
    let names: Vec<&str> = m.gears[0].gears.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["1st", "2", "N"]);
}

#[test]
fn errors_in_one_item_do_not_hide_the_next() {
    let src = "model M;\nmember a { inertia: 1 / 0 }\nmember b { inertia: 1, foo: 2 }\nmember c { inertia: X }\n";
    let errors = parse_err(src);
    let lines: Vec<usize> = errors.iter().map(|d| pos(d.span).0).collect();
    assert_eq!(lines, [2, 3, 4]);
}
