//! The paper's nine-speed model in a firmware-like build: `#![no_std]`, no
//! `alloc`, no allocator. The generated model and the runtime are all it
//! links; the state lives in fixed-size arrays on the caller's stack.
#![no_std]
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/nine_speed.rs"));

pub use nine_speed::{M, N, NineSpeed};
use orrery_runtime::System;

/// Evaluates the model's right-hand side once with constant inputs: the
/// smallest thing firmware would call, and proof the generated code builds
/// without `std`.
pub fn derivative(x: &[f64; N], u: &[f64; M], dx: &mut [f64; N]) {
    NineSpeed::new(*u).rhs(0.0, x, dx);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_at_rest_stays_at_rest() {
        // All speeds, twists and pressures zero, no throttle, no pressure:
        // nothing moves.
        let x = [0.0; N];
        let u = [0.0; M];
        let mut dx = [1.0; N];
        derivative(&x, &u, &mut dx);
        assert!(dx.iter().all(|&d| d == 0.0), "{dx:?}");
    }
}
