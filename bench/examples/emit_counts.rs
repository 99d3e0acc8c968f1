//! What the generated nine-speed functions are made of, counted in the
//! generated source: divisions, temporaries (`let tN`), parameter
//! reciprocals (`let r_…`), negated or subtracted temporaries, and the interpreter's tape
//! lengths (BENCHMARKS.md, "Operations per evaluation"):
//! `cargo run -p orrery-bench --example emit_counts`.

/// The body of the first `fn <func>_at(` (the base model's, not the audit
/// variant's).
fn body<'a>(src: &'a str, func: &str) -> &'a str {
    let a = src
        .find(&format!("fn {func}_at("))
        .unwrap_or_else(|| panic!("no fn {func}_at"));
    let body = &src[a + 1..];
    let end = body.find("\n    fn ").unwrap_or(body.len());
    &body[..end]
}

/// Lines binding a name that starts with `prefix` and continues with `rest`.
fn lets(body: &str, prefix: &str, rest: fn(u8) -> bool) -> usize {
    body.lines()
        .filter_map(|l| l.trim().strip_prefix(prefix))
        .filter(|r| r.bytes().next().is_some_and(rest))
        .count()
}

fn main() {
    let opts = orrery::compiler::CodegenOptions {
        runtime: "crate::runtime".parse().expect("a valid path"),
        ..Default::default()
    };
    let src = orrery::compiler::generate_file(
        orrery::models::NINE_SPEED_SOURCE,
        "models/nine_speed.gear",
        &opts,
        true,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    if let Some(path) = std::env::args().nth(1) {
        std::fs::write(&path, &src).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    println!(
        "| function | divisions | temporaries `let tN` | reciprocals `let r_` | operands `-tN`, `- tN` |"
    );
    println!("|---|---|---|---|---|");
    for f in ["rhs", "jacobian", "dfdt", "outputs"] {
        let b = body(&src, f);
        // `-t3` (a negated temporary) and `… - t3` (one subtracted).
        let negated = ["-t", "- t"]
            .iter()
            .map(|pat| {
                b.match_indices(pat)
                    .filter(|(i, _)| {
                        b.as_bytes()
                            .get(i + pat.len())
                            .is_some_and(|c| c.is_ascii_digit() || *c == b'_')
                    })
                    .count()
            })
            .sum::<usize>();
        println!(
            "| {f} | {} | {} | {} | {} |",
            b.matches(" / ").count(),
            lets(b, "let t", |c| c.is_ascii_digit() || c == b'_'),
            lets(b, "let r_", |_| true),
            negated
        );
    }
    let declaration = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the built-in declaration compiles");
    let [rhs, jac, dfdt, out] = declaration.model().tape_lengths();
    println!(
        "\ninterpreter tape instructions: rhs {rhs}, jacobian {jac}, dfdt {dfdt}, outputs {out}"
    );
}
