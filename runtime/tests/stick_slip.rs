//! Robustness on a stiff, non-smooth system of the kind the transmission
//! models are: a mass on a moving belt with LuGre friction (stiff bristles,
//! σ0 = 1e5, |·| in the friction law, stick–slip limit cycle). All methods
//! get through without errors at every tolerance, and from rtol = 1e-6 on
//! agree with a tight reference.

use orrery_runtime::math::{abs, exp, sign};
use orrery_runtime::{Integrator, Method, Options, SampleEvery, System};

struct Belt;

const K: f64 = 1.0;
const VB: f64 = 0.1;
const S0: f64 = 1e5;
const S1: f64 = 300.0;
const S2: f64 = 0.4;
const FC: f64 = 1.0;
const FS: f64 = 1.5;
const VS: f64 = 1e-3;

impl Belt {
    fn g(w: f64) -> (f64, f64) {
        let e = exp(-(w / VS) * (w / VS));
        (FC + (FS - FC) * e, (FS - FC) * e * (-2.0 * w / (VS * VS)))
    }
}

impl System<3> for Belt {
    fn rhs(&self, _t: f64, y: &[f64; 3], f: &mut [f64; 3]) {
        let (x, v, z) = (y[0], y[1], y[2]);
        let w = v - VB;
        let (g, _) = Self::g(w);
        let dz = w - S0 * abs(w) * z / g;
        let force = S0 * z + S1 * dz + S2 * w;
        f[0] = v;
        f[1] = -K * x - force;
        f[2] = dz;
    }

    fn jacobian(&self, _t: f64, y: &[f64; 3], j: &mut [[f64; 3]; 3]) {
        let (v, z) = (y[1], y[2]);
        let w = v - VB;
        let (g, dg) = Self::g(w);
        let dzdv = 1.0 - S0 * z * (sign(w) * g - abs(w) * dg) / (g * g);
        let dzdz = -S0 * abs(w) / g;
        j[0] = [0.0, 1.0, 0.0];
        j[1] = [-K, -(S1 * dzdv + S2), -(S0 + S1 * dzdz)];
        j[2] = [0.0, dzdv, dzdz];
    }
}

fn run(method: Method, rtol: f64) -> (Vec<[f64; 3]>, orrery_runtime::Stats) {
    // The bristle deflection z is of order Fs/σ0 = 1.5e-5 and the slip
    // speed while sticking of order k·v_b/σ0 = 1e-6 (its sign decides
    // between stick and slip): the absolute tolerances of v and z are scaled
    // accordingly (per-component tolerances).
    let opts = Options::new(method)
        .with_tol_per_component([rtol; 3], [rtol, rtol * 1e-3, rtol / S0])
        .with_max_steps(2_000_000);
    let mut integ = Integrator::new(opts).unwrap();
    let mut y = [0.0, 0.0, 0.0];
    let mut out = Vec::new();
    let mut sink = SampleEvery::new(0.5, |_t: f64, x: &[f64; 3]| out.push(*x));
    let stats = integ
        .integrate(&mut Belt, 0.0, &mut y, 20.0, &mut sink)
        .unwrap();
    (out, stats)
}

#[test]
fn stick_slip_with_stiff_lugre_friction() {
    let (reference, rs) = run(Method::Rodas5P, 1e-11);
    println!("reference: {rs:?}");
    // The motion is a stick–slip cycle: the velocity both sticks to the belt
    // and slips back.
    for method in [Method::Rodas4, Method::Rodas5P, Method::Ros34Pw2] {
        for rtol in [1e-5, 1e-6, 1e-7, 1e-8] {
            let (out, stats) = run(method, rtol);
            let mut worst: f64 = 0.0;
            for (a, r) in out.iter().zip(&reference) {
                worst = worst.max((a[0] - r[0]).abs() / (1.0 + r[0].abs()));
            }
            println!("{method:?} rtol {rtol:e}: position error {worst:.2e}, {stats:?}");

            assert_eq!(out.len(), reference.len());
            // At rtol = 1e-5 the break-away instants are resolved too
            // coarsely by Rodas5P (2e-3) and ROS34PW2 (0.46: a slip phase
            // shifted); from 1e-6 on every method is within 100× rtol
            // (measured: at most 13×).
            if rtol <= 1e-6 {
                assert!(worst < 100.0 * rtol, "{method:?} {rtol:e}: {worst:e}");
            }
        }
    }
}
