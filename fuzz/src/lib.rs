//! Shared pieces of the fuzz targets: a model evaluated once at a state
//! (what every model target does after compiling), limits, and printing
//! decoded inputs.
//!
//! Under cargo-fuzz (`--cfg fuzzing`) proc-macro2 keeps no source map, so
//! spans carry no line or column here: diagnostics render as `file:0:1`
//! and the caret lines are not exercised; the stable test suite covers them.
#![forbid(unsafe_code)]

use orrery_runtime::Model;

/// Inputs longer than this are ignored: a model is a few kB of text, and a
/// long input only makes one execution slow without reaching new code.
pub const MAX_TEXT: usize = 16 * 1024;

/// Evaluates rhs, Jacobian, ∂f/∂t and the outputs of `m` once at the state
/// `x` (completed with zeros to the model's dimension) with inputs `u`.
/// The values may be anything (a declaration may hold huge numbers); the
/// evaluation must not panic, and the Jacobian must be written in full.
pub fn evaluate_once<M: Model>(m: &M, x_seed: &[f64], u_seed: &[f64]) {
    let d = m.description();
    let (n, k, outputs) = (d.n(), d.m(), d.outputs.len());
    let fill = |seed: &[f64], len: usize| -> Vec<f64> {
        (0..len)
            .map(|i| seed.get(i).copied().unwrap_or(0.0))
            .collect()
    };
    let x = fill(x_seed, n);
    let u = fill(u_seed, k);
    let du = vec![0.0; k];
    let mut dx = vec![0.0; n];
    let mut jac = vec![f64::NAN; n * n];
    let mut ft = vec![0.0; n];
    let mut out = vec![0.0; outputs];
    m.rhs(0.0, &x, &u, &du, &mut dx);
    m.jacobian(0.0, &x, &u, &du, &mut jac);
    m.dfdt(0.0, &x, &u, &du, &mut ft);
    m.outputs(0.0, &x, &u, &du, &mut out);
    // The Jacobian is documented as "every entry written", and the
    // description's pattern holds every structural non-zero: an entry
    // outside the pattern must be exactly 0 (not the NaN put in above).
    let mut structural = vec![false; n * n];
    for &(r, c) in d.jacobian_pattern {
        let (r, c) = (r as usize, c as usize);
        assert!(r < n && c < n, "pattern entry ({r}, {c}) outside {n}×{n}");
        structural[r * n + c] = true;
    }
    for (i, v) in jac.iter().enumerate() {
        if !structural[i] {
            assert!(
                *v == 0.0,
                "Jacobian entry ({}, {}) outside the pattern is {v}",
                i / n,
                i % n
            );
        }
    }
}

/// Whether `ORRERY_FUZZ_PRINT` is set: the structure-aware targets then
/// print what they decoded (for reading a crash or a corpus entry:
/// `ORRERY_FUZZ_PRINT=1 cargo +nightly fuzz run <target> <file>`).
pub fn print_inputs() -> bool {
    static PRINT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *PRINT.get_or_init(|| std::env::var_os("ORRERY_FUZZ_PRINT").is_some())
}
