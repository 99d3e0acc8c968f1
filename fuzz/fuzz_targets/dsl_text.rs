//! Arbitrary text through the whole front end: parse → check → equations →
//! interpreted model (register tapes) → rhs, Jacobian, ∂f/∂t and outputs
//! once at the zero state. Every mistake must be a diagnostic that renders
//! (`file:line:col` with a caret under the span), never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use orrery_fuzz::{MAX_TEXT, evaluate_once, print_inputs};

fuzz_target!(|data: &[u8]| {
    if data.len() > MAX_TEXT {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match orrery_compiler::compile_str(text) {
        Ok(compiled) => {
            let model = compiled.model();
            evaluate_once(&model, &[], &[]);
            // A start away from rest: every state 1 (speeds, windings,
            // pressures), throttle and pressures 1.
            evaluate_once(&model, &[1.0; 256], &[1.0; 256]);
        }
        Err(diags) => {
            assert!(!diags.is_empty(), "an error without a diagnostic");
            let rendered = diags.render("fuzz.gear", text);
            if print_inputs() {
                eprintln!("{rendered}");
            }
            assert!(rendered.contains("fuzz.gear:"), "{rendered}");
        }
    }
});
