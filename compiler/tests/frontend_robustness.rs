//! The front end never panics on user input: random token soups and
//! mangled copies of a complete model produce diagnostics (or a model), and
//! every diagnostic has a message.

mod frontend_models;

use frontend_models::NINE_SPEED;
use orrery_compiler::check::check;
use orrery_compiler::parse::parse_str;
use proptest::prelude::*;

const FRAGMENTS: &[&str] = &[
    "model",
    "M",
    ";",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ":",
    ",",
    "=>",
    "/",
    "-",
    "+",
    "*",
    "=",
    "const",
    "C",
    "pub",
    "input",
    "output",
    "member",
    "inertia",
    "r#in",
    "in",
    "gearset",
    "simple",
    "double_pinion",
    "sun",
    "carrier",
    "ring",
    "teeth",
    "friction",
    "curve",
    "sigma0",
    "brake",
    "clutch",
    "on",
    "from",
    "to",
    "plates",
    "radius",
    "piston",
    "spring",
    "engine",
    "torque",
    "load",
    "viscous",
    "shaft",
    "stiffness",
    "damping",
    "ratio",
    "wheel",
    "tire",
    "vehicle",
    "front",
    "rear",
    "gears",
    "R",
    "1",
    "0",
    "2.5",
    "1e400",
    "0x10",
    "3u8",
    "a",
    "b",
    "c",
    "/// doc\n",
    "#[x]",
    "#",
    "!",
    "\"s\"",
    "'c'",
];

fn run(src: &str) {
    match parse_str(src) {
        Ok(model) => {
            if let Err(e) = check(&model) {
                assert!(e.errors.iter().all(|d| !d.message.is_empty()));
            }
        }
        Err(e) => {
            assert!(!e.errors.is_empty());
            assert!(e.errors.iter().all(|d| !d.message.is_empty()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn token_soup_never_panics(parts in prop::collection::vec(0..FRAGMENTS.len(), 0..60)) {
        let src: Vec<&str> = parts.iter().map(|&i| FRAGMENTS[i]).collect();
        run(&src.join(" "));
    }

    #[test]
    fn mangled_model_never_panics(start in 0..NINE_SPEED.len(), len in 0usize..40, insert in 0..FRAGMENTS.len()) {
        let mut start = start;
        while !NINE_SPEED.is_char_boundary(start) {
            start -= 1;
        }
        let mut end = (start + len).min(NINE_SPEED.len());
        while !NINE_SPEED.is_char_boundary(end) {
            end -= 1;
        }
        let src = format!("{}{}{}", &NINE_SPEED[..start], FRAGMENTS[insert], &NINE_SPEED[end..]);
        run(&src);
    }
}
