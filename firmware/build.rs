//! Generates the paper's model for this `no_std` crate from `models/nine_speed.gear`.

use std::path::PathBuf;
use std::{env, fs, process};

fn main() {
    let source_path = "../models/nine_speed.gear";
    println!("cargo::rerun-if-changed={source_path}");
    let source = fs::read_to_string(source_path).unwrap_or_else(|e| {
        eprintln!("{source_path}: cannot read: {e}");
        process::exit(1)
    });
    let opts = orrery_compiler::CodegenOptions::default();
    let code = orrery_compiler::generate_file(&source, "models/nine_speed.gear", &opts, false)
        .unwrap_or_else(|e| {
            eprintln!("{e}");
            process::exit(1)
        });
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    if let Err(e) = fs::write(out.join("nine_speed.rs"), code) {
        eprintln!("cannot write the generated model: {e}");
        process::exit(1)
    }
}
