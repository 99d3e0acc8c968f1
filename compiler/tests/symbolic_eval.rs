//! The interpreter against direct Rust evaluation of the same formulas.

use orrery_compiler::symbolic::{Env, Expr, ExprGraph, Symbol, Table};
use orrery_runtime::math;
use proptest::prelude::*;

fn mu_table() -> Table {
    Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    )
}

/// Relative agreement to 1e-15 of the sum of the terms' magnitudes (the
/// scale of the rounding error a reordered sum may carry).
fn assert_close(what: &str, got: f64, terms: &[f64]) {
    let want: f64 = terms.iter().sum();
    let scale: f64 = terms.iter().map(|t| t.abs()).sum();
    assert!(
        (got - want).abs() <= 1e-15 * scale,
        "{what}: interpreter {got:e}, direct {want:e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn interpreter_matches_direct_rust(
        x in -3.0f64..3.0,
        y in -3.0f64..3.0,
        c in 0.1f64..1e4,
        d in 0.1f64..100.0,
        u in -1.0f64..1.0,
        t in 0.0f64..10.0,
        w in -600.0f64..600.0,
    ) {
        prop_assume!(x.abs() > 1e-3);
        let mut g = ExprGraph::new();
        let mu = g.add_table(mu_table());
        let (xe, ye) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
        let (ce, de) = (g.symbol(Symbol::Param(0)), g.symbol(Symbol::Param(1)));
        let ue = g.symbol(Symbol::Input(0));
        let te = g.symbol(Symbol::Time);
        let we = g.symbol(Symbol::State(2));
        let mut roots: Vec<Expr> = Vec::new();

        // f0 = c·x + d·y
        let cx = g.mul(ce, xe);
        let dy = g.mul(de, ye);
        roots.push(g.add(cx, dy));
        // f1 = sin(x)·cos(y) + exp(−x²)/(1 + y²)
        let sx = g.sin(xe);
        let cy = g.cos(ye);
        let a = g.mul(sx, cy);
        let x2 = g.powi(xe, 2);
        let nx2 = g.neg(x2);
        let ex = g.exp(nx2);
        let one = g.constant(1.0);
        let y2 = g.powi(ye, 2);
        let den = g.add(one, y2);
        let b = g.div(ex, den);
        roots.push(g.add(a, b));
        // f2 = sqrt(x² + y²)·tanh(x·y) − atan(x/(|y| + 1))
        let r2 = g.add(x2, y2);
        let r = g.sqrt(r2);
        let xy = g.mul(xe, ye);
        let th = g.tanh(xy);
        let a = g.mul(r, th);
        let ay = g.abs(ye);
        let ay1 = g.add(ay, one);
        let q = g.div(xe, ay1);
        let at = g.atan(q);
        roots.push(g.sub(a, at));
        // f3 = max(x, y) − min(x, 0.5) + |x − y|·sign(x) + step(y)
        let mx = g.max(xe, ye);
        let half = g.constant(0.5);
        let mn = g.min(xe, half);
        let dxy = g.sub(xe, ye);
        let adxy = g.abs(dxy);
        let sg = g.sign(xe);
        let p = g.mul(adxy, sg);
        let st = g.step(ye);
        let nmn = g.neg(mn);
        roots.push(g.sum(&[mx, nmn, p, st]));
        // f4 = ln(1 + x²)·y³ + x⁻² − 2.5·x⁵
        let lx = g.add(one, x2);
        let l = g.ln(lx);
        let y3 = g.powi(ye, 3);
        let a = g.mul(l, y3);
        let xm2 = g.powi(xe, -2);
        let x5 = g.powi(xe, 5);
        let b = g.scale(-2.5, x5);
        roots.push(g.sum(&[a, xm2, b]));
        // f5 = LuGre: ż = w − c·|w|/μ(|w|)·x
        let aw = g.abs(we);
        let m = g.table(mu, aw);
        let num = g.mul(ce, aw);
        let q = g.div(num, m);
        let qx = g.mul(q, xe);
        roots.push(g.sub(we, qx));
        // f6 = u·sin(t) + μ′(|w|)·μ″(|w|)
        let s = g.sin(te);
        let a = g.mul(ue, s);
        let m1 = g.table_d1(mu, aw);
        let m2 = g.table_d2(mu, aw);
        let b = g.mul(m1, m2);
        roots.push(g.add(a, b));

        let env = Env {
            states: &[x, y, w],
            params: &[c, d],
            inputs: &[u],
            time: t,
            locals: &[],
        };
        let v = g.eval(&roots, &env);
        let tab = g.table_data(mu).clone();
        let (xs, ys, ms) = (&tab.xs[..], &tab.ys[..], &tab.slopes[..]);

        assert_close("f0", v[0], &[c * x, d * y]);
        assert_close(
            "f1",
            v[1],
            &[math::sin(x) * math::cos(y), math::exp(-(x * x)) / (1.0 + y * y)],
        );
        assert_close(
            "f2",
            v[2],
            &[
                math::sqrt(x * x + y * y) * math::tanh(x * y),
                -math::atan(x / (math::abs(y) + 1.0)),
            ],
        );
        assert_close(
            "f3",
            v[3],
            &[
                math::max(x, y),
                -math::min(x, 0.5),
                math::abs(x - y) * math::sign(x),
                math::step(y),
            ],
        );
        assert_close(
            "f4",
            v[4],
            &[
                math::ln(1.0 + x * x) * (y * y * y),
                1.0 / (x * x),
                -2.5 * math::powi(x, 5),
            ],
        );
        assert_close(
            "f5",
            v[5],
            &[w, -(c * math::abs(w) / math::pchip(xs, ys, ms, math::abs(w)) * x)],
        );
        assert_close(
            "f6",
            v[6],
            &[
                u * math::sin(t),
                math::pchip_d1(xs, ys, ms, math::abs(w)) * math::pchip_d2(xs, ys, ms, math::abs(w)),
            ],
        );

        // A reused tape gives the same bits.
        let tape = g.tape(&roots);
        let mut scratch = Vec::new();
        let mut out = vec![0.0; roots.len()];
        tape.eval_into(&env, &mut scratch, &mut out);
        prop_assert_eq!(
            out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            v.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn locals_are_read_from_the_environment() {
    let mut g = ExprGraph::new();
    let l = g.symbol(Symbol::Local(1));
    let x = g.symbol(Symbol::State(0));
    let e = g.mul(l, x);
    let env = Env {
        states: &[3.0],
        params: &[],
        inputs: &[],
        time: 0.0,
        locals: &[0.0, 2.0],
    };
    assert_eq!(g.eval(&[e], &env), vec![6.0]);
}

#[test]
fn each_node_is_evaluated_once() {
    // e_{k+1} = e_k·e_k + x: as a tree 2⁶⁰ leaves, as a DAG ~4 nodes a level.
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let mut e = x;
    for _ in 0..60 {
        let s = g.sin(e);
        let p = g.mul(s, e);
        e = g.add(p, x);
    }
    let tape = g.tape(&[e]);
    // One instruction per computed node at most (symbols and constants are
    // registers, a product used once by a sum fuses into it): the DAG's
    // three nodes a level, never the tree.
    assert!(tape.len() <= g.reachable(&[e]).len());
    assert!(tape.len() <= 3 * 60, "{} instructions", tape.len());
    let env = Env {
        states: &[0.5],
        params: &[],
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    let mut direct = 0.5f64;
    for _ in 0..60 {
        direct = math::sin(direct) * direct + 0.5;
    }
    assert_eq!(g.eval(&[e], &env)[0].to_bits(), direct.to_bits());
}

#[test]
fn division_is_evaluated_as_division() {
    // x/3 and x/y round like `/`, not like a multiplication by a reciprocal.
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let y = g.symbol(Symbol::State(1));
    let q = g.div(x, y);
    let p = g.mul(x, y);
    let r = g.div(x, p);
    for (a, b) in [(1.0, 3.0), (0.1, 0.7), (2.0f64.sqrt(), 49.0)] {
        let env = Env {
            states: &[a, b],
            params: &[],
            inputs: &[],
            time: 0.0,
            locals: &[],
        };
        let v = g.eval(&[q, r], &env);
        assert_eq!(v[0].to_bits(), (a / b).to_bits());
        assert_eq!(v[1].to_bits(), (a / (a * b)).to_bits());
    }
}

#[test]
fn a_reciprocal_of_a_parameter_follows_the_parameter_register() {
    // The register file is prepared once and parameters are written into
    // it (as the interpreted model's `set_param` does): the reciprocal is
    // an instruction of every run, never a value cached beside them.
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let j = g.symbol(Symbol::Param(0));
    let roots = [g.div(x, j), g.div(y, j)];
    let tape = g.tape(&roots);
    // One division (the reciprocal) and two multiplications.
    assert_eq!(tape.len(), 3);
    let l = tape.layout();
    let mut r = tape.registers();
    r[l.state(0)] = 1.0;
    r[l.state(1)] = 5.0;
    for jv in [3.0, 7.0, 0.1] {
        r[l.param(0)] = jv;
        tape.run(&mut r);
        let got = [r[tape.root_register(0)], r[tape.root_register(1)]];
        assert_eq!(got[0].to_bits(), (1.0 * (1.0 / jv)).to_bits(), "J = {jv}");
        assert_eq!(got[1].to_bits(), (5.0 * (1.0 / jv)).to_bits(), "J = {jv}");
    }
}

/// The tape's prelude is what reads parameters only: run once, then only
/// the rest at each point, the results are those of the whole tape run at
/// each point, bit for bit; and the prelude holds the parameter-only work
/// (here `1/(c + 1)`, `c + 1`, `1/d`), not the state-dependent work.
#[test]
fn the_prelude_holds_the_parameter_only_work() {
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let c = g.symbol(Symbol::Param(0));
    let d = g.symbol(Symbol::Param(1));
    let one = g.constant(1.0);
    let c1 = g.add(c, one);
    let a = g.div(x, c1);
    let b = g.div(x, d);
    let e = g.mul(b, c);
    let roots = [a, e, g.add(a, e)];
    let tape = g.tape(&roots);
    // c + 1, 1/(c + 1), 1/d.
    assert_eq!(tape.prelude_len(), 3, "{tape:?}");
    assert!(tape.len() > tape.prelude_len());
    let l = tape.layout();
    let mut kept = tape.registers();
    kept[l.param(0)] = 2.5;
    kept[l.param(1)] = 0.3;
    tape.run_prelude(&mut kept);
    for k in 0..20 {
        let xv = -3.0 + 0.31 * k as f64;
        let mut whole = tape.registers();
        whole[l.param(0)] = 2.5;
        whole[l.param(1)] = 0.3;
        whole[l.state(0)] = xv;
        tape.run(&mut whole);
        kept[l.state(0)] = xv;
        tape.run_varying(&mut kept);
        for i in 0..roots.len() {
            let r = tape.root_register(i);
            assert_eq!(
                kept[r].to_bits(),
                whole[r].to_bits(),
                "root {i} at x = {xv}"
            );
        }
        assert_eq!(whole[tape.root_register(0)], xv * (1.0 / 3.5));
    }
}
