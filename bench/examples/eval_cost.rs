//! The generated nine-speed rhs or Jacobian, or one Rodas4 or Rodas5P step
//! (`step_fixed`, h = 1e-4 s, as `micro/step_rodas4`), called 100 000 times
//! at the launch state (t = 0.5 s), for counting instructions under
//! callgrind (BENCHMARKS.md, "Operations per evaluation"; a count does not
//! move with the load of a shared machine, a time does):
//!
//! ```text
//! cargo build --release -p orrery-bench --example eval_cost
//! valgrind --tool=callgrind target/release/examples/eval_cost rhs
//! valgrind --tool=callgrind target/release/examples/eval_cost step
//! valgrind --tool=callgrind target/release/examples/eval_cost none
//! ```
//!
//! The argument is `rhs`, `jacobian`, `step` (Rodas4), `step_rodas5p` or `none` (the setup alone); the
//! instructions of one call are (total − none) / 100 000.

#[path = "../benches/support/mod.rs"]
mod support;

use orrery::models::nine_speed::N;
use orrery::runtime::{Integrator, Method, Options, System};
use std::hint::black_box;

/// Calls of the function measured.
const CALLS: usize = 100_000;

fn main() {
    let what = std::env::args().nth(1).unwrap_or_default();
    let opts = Options::new(Method::Rodas4).with_tol(1e-6, 1e-6);
    let mut integ = Integrator::new(opts).expect("valid options");
    let mut x = support::launch_initial_state();
    let mut sys = support::launch_model();
    integ
        .integrate(&mut sys, 0.0, &mut x, 0.5, &mut ())
        .expect("the launch integrates to 0.5 s");
    let t = 0.5;
    let mut sum = 0.0;
    let start = std::time::Instant::now();
    match what.as_str() {
        "rhs" => {
            let mut dx = [0.0; N];
            for _ in 0..CALLS {
                sys.rhs(black_box(t), black_box(&x), &mut dx);
                sum += black_box(&dx)[0];
            }
        }
        "jacobian" => {
            let mut j = [[0.0; N]; N];
            for _ in 0..CALLS {
                sys.jacobian(black_box(t), black_box(&x), &mut j);
                sum += black_box(&j)[0][0];
            }
        }
        "step" | "step_rodas5p" => {
            let method = if what == "step" {
                Method::Rodas4
            } else {
                Method::Rodas5P
            };
            let mut step =
                Integrator::new(Options::new(method).with_tol(1e-6, 1e-6)).expect("valid options");
            for _ in 0..CALLS {
                let mut xs = black_box(x);
                let err = step
                    .step_fixed(&sys, black_box(t), &mut xs, 1e-4)
                    .expect("a step from the launch state succeeds");
                sum += black_box(err) + xs[0];
            }
        }
        "none" => {}
        other => {
            eprintln!(
                "eval_cost: expected `rhs`, `jacobian`, `step`, `step_rodas5p` or `none`, got `{other}`"
            );
            std::process::exit(2);
        }
    }
    let per_call = start.elapsed().as_secs_f64() * 1e9 / CALLS as f64;
    println!("{what}: {CALLS} calls, {per_call:.1} ns a call, checksum {sum:e}");
}
