//! Symbolic derivatives against central finite differences, the conventions
//! at kinks, memoization, and inlining locals before differentiating.

use orrery_compiler::symbolic::{Env, Expr, ExprGraph, Symbol, Table, TableId};
use proptest::prelude::*;

const X: Symbol = Symbol::State(0);
const Y: Symbol = Symbol::State(1);

/// The friction curve of the nine-speed reference model: μ over slip speed.
fn mu_table() -> Table {
    Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    )
}

fn eval_at(g: &ExprGraph, e: Expr, states: &[f64], params: &[f64]) -> f64 {
    let env = Env {
        states,
        params,
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    g.eval(&[e], &env)[0]
}

/// Check ∂e/∂x and ∂e/∂y at (x, y) against central differences; also the
/// second derivatives ∂²e/∂x² and ∂²e/∂x∂y against differences of the
/// first.
fn check_derivatives(g: &mut ExprGraph, e: Expr, x: f64, y: f64) -> Result<(), String> {
    let dx = g.diff(e, X);
    let dy = g.diff(e, Y);
    let dxx = g.diff(dx, X);
    let dxy = g.diff(dx, Y);
    let f = |g: &ExprGraph, e: Expr, x: f64, y: f64| eval_at(g, e, &[x, y], &[]);
    let hx = 1e-6 * (1.0 + x.abs());
    let hy = 1e-6 * (1.0 + y.abs());
    let close = |what: &str, sym: f64, fd: f64, scale: f64| {
        let tol = 1e-5 * (1.0 + sym.abs() + scale);
        if (sym - fd).abs() <= tol {
            Ok(())
        } else {
            Err(format!(
                "{what} at ({x}, {y}): symbolic {sym}, finite difference {fd}"
            ))
        }
    };
    let v = f(g, e, x, y).abs();
    let fdx = (f(g, e, x + hx, y) - f(g, e, x - hx, y)) / (2.0 * hx);
    let fdy = (f(g, e, x, y + hy) - f(g, e, x, y - hy)) / (2.0 * hy);
    close("∂/∂x", f(g, dx, x, y), fdx, 1e-4 * v)?;
    close("∂/∂y", f(g, dy, x, y), fdy, 1e-4 * v)?;
    let w = f(g, dx, x, y).abs();
    let fdxx = (f(g, dx, x + hx, y) - f(g, dx, x - hx, y)) / (2.0 * hx);
    let fdxy = (f(g, dx, x, y + hy) - f(g, dx, x, y - hy)) / (2.0 * hy);
    close("∂²/∂x²", f(g, dxx, x, y), fdxx, 1e-4 * w)?;
    close("∂²/∂x∂y", f(g, dxy, x, y), fdxy, 1e-4 * w)
}

type Builder = fn(&mut ExprGraph, Expr, Expr, TableId) -> Expr;
/// Whether a point is far enough from kinks and singularities.
type Domain = fn(f64, f64) -> bool;

/// One expression per operation, composed with an inner function of both
/// variables so the chain rule is exercised, and a predicate for points far
/// enough from kinks and singularities.
fn cases() -> Vec<(&'static str, Builder, Domain)> {
    fn any(_: f64, _: f64) -> bool {
        true
    }
    fn inner(g: &mut ExprGraph, x: Expr, y: Expr) -> Expr {
        // u = x·y + 0.3·x
        let xy = g.mul(x, y);
        let t = g.scale(0.3, x);
        g.add(xy, t)
    }
    vec![
        ("add", |g, x, y, _| g.add(x, y), any),
        ("sub", |g, x, y, _| g.sub(x, y), any),
        ("mul", |g, x, y, _| g.mul(x, y), any),
        ("div", |g, x, y, _| g.div(x, y), |_, y| y.abs() > 0.2),
        (
            "neg",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.neg(u)
            },
            any,
        ),
        (
            "sum",
            |g, x, y, _| {
                let xy = g.mul(x, y);
                let two = g.constant(2.0);
                let s = g.sin(y);
                g.sum(&[x, y, xy, two, s])
            },
            any,
        ),
        (
            "product",
            |g, x, y, _| {
                let three = g.constant(3.0);
                let s = g.sin(y);
                g.product(&[x, y, x, three, s])
            },
            any,
        ),
        (
            "powi 2",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.powi(u, 2)
            },
            any,
        ),
        (
            "powi 3",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.powi(u, 3)
            },
            any,
        ),
        (
            "powi 5",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.powi(u, 5)
            },
            any,
        ),
        (
            "powi −1",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.powi(u, -1)
            },
            |x, y| (x * y + 0.3 * x).abs() > 0.2,
        ),
        (
            "powi −3",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.powi(u, -3)
            },
            |x, y| (x * y + 0.3 * x).abs() > 0.3,
        ),
        (
            "quotient of sums",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let one = g.constant(1.5);
                let d = g.sub(one, y);
                let q = g.div(u, d);
                let x2 = g.powi(x, 2);
                g.div(q, x2)
            },
            |x, y| (1.5 - y).abs() > 0.2 && x.abs() > 0.2,
        ),
        (
            "abs",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.abs(u)
            },
            |x, y| (x * y + 0.3 * x).abs() > 1e-3,
        ),
        (
            "sign",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let s = g.sign(u);
                g.mul(s, y)
            },
            |x, y| (x * y + 0.3 * x).abs() > 1e-3,
        ),
        (
            "step",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let s = g.step(u);
                let x2 = g.powi(x, 2);
                g.mul(s, x2)
            },
            |x, y| (x * y + 0.3 * x).abs() > 1e-3,
        ),
        (
            "min",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let y2 = g.powi(y, 2);
                g.min(u, y2)
            },
            |x, y| (x * y + 0.3 * x - y * y).abs() > 1e-3,
        ),
        (
            "max",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let s = g.sin(x);
                g.max(u, s)
            },
            |x, y| (x * y + 0.3 * x - x.sin()).abs() > 1e-3,
        ),
        (
            "sqrt",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let u2 = g.powi(u, 2);
                let c = g.constant(0.1);
                let a = g.add(u2, c);
                g.sqrt(a)
            },
            any,
        ),
        (
            "exp",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let v = g.scale(0.3, u);
                g.exp(v)
            },
            any,
        ),
        (
            "ln",
            |g, x, y, _| {
                let u = inner(g, x, y);
                let u2 = g.powi(u, 2);
                let c = g.constant(0.5);
                let a = g.add(u2, c);
                g.ln(a)
            },
            any,
        ),
        (
            "tanh",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.tanh(u)
            },
            any,
        ),
        (
            "atan",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.atan(u)
            },
            any,
        ),
        (
            "sin",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.sin(u)
            },
            any,
        ),
        (
            "cos",
            |g, x, y, _| {
                let u = inner(g, x, y);
                g.cos(u)
            },
            any,
        ),
        (
            "table",
            // μ(|50·x + 20·y|) — covers the whole table and beyond.
            |g, x, y, id| {
                let a = g.scale(50.0, x);
                let b = g.scale(20.0, y);
                let s = g.add(a, b);
                let s = g.abs(s);
                g.table(id, s)
            },
            |x, y| away_from_knots((50.0 * x + 20.0 * y).abs()),
        ),
    ]
}

/// Far from the table's knots, where the second derivative jumps.
fn away_from_knots(s: f64) -> bool {
    let knots = [0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0];
    knots.iter().all(|k| (s - k).abs() > 1e-3 * (1.0 + k))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn derivatives_match_finite_differences(x in -3.0f64..3.0, y in -3.0f64..3.0) {
        for (name, build, ok) in cases() {
            if !ok(x, y) {
                continue;
            }
            let mut g = ExprGraph::new();
            let id = g.add_table(mu_table());
            let (xe, ye) = (g.symbol(X), g.symbol(Y));
            let e = build(&mut g, xe, ye, id);
            if let Err(msg) = check_derivatives(&mut g, e, x, y) {
                prop_assert!(false, "case {}: {}", name, msg);
            }
        }
    }

    #[test]
    fn table_derivatives_match_finite_differences(s in -20.0f64..700.0) {
        prop_assume!(away_from_knots(s));
        let mut g = ExprGraph::new();
        let id = g.add_table(mu_table());
        let x = g.symbol(X);
        let e = g.table(id, x);
        check_derivatives(&mut g, e, s, 0.0).map_err(TestCaseError::fail)?;
        // The third derivative is zero by convention (d table_d2 = 0).
        let d1 = g.diff(e, X);
        let d2 = g.diff(d1, X);
        let d3 = g.diff(d2, X);
        prop_assert!(g.is_zero(d3));
    }

    /// LuGre bristle dynamics: ż = w − σ0·|w|/μ(|w|)·z.
    #[test]
    fn lugre_law(w in -600.0f64..600.0, z in -1e-3f64..1e-3, sigma0 in 1e3f64..1e4) {
        prop_assume!(w.abs() > 1e-2 && away_from_knots(w.abs()));
        let mut g = ExprGraph::new();
        let id = g.add_table(mu_table());
        let (we, ze, s0) = (g.symbol(X), g.symbol(Y), g.symbol(Symbol::Param(0)));
        let aw = g.abs(we);
        let mu = g.table(id, aw);
        let num = g.mul(s0, aw);
        let q = g.div(num, mu);
        let qz = g.mul(q, ze);
        let zdot = g.sub(we, qz);

        let p = [sigma0];
        let f = |g: &ExprGraph, e: Expr, w: f64, z: f64, s: f64| eval_at(g, e, &[w, z], &[s]);
        for (sym, h, name) in [(X, 1e-6 * (1.0 + w.abs()), "w"), (Y, 1e-9, "z"), (Symbol::Param(0), 1e-3, "σ0")] {
            let d = g.diff(zdot, sym);
            let at = |dw: f64, dz: f64, ds: f64| f(&g, zdot, w + dw, z + dz, sigma0 + ds);
            let fd = match sym {
                Symbol::State(0) => (at(h, 0.0, 0.0) - at(-h, 0.0, 0.0)) / (2.0 * h),
                Symbol::State(1) => (at(0.0, h, 0.0) - at(0.0, -h, 0.0)) / (2.0 * h),
                _ => (at(0.0, 0.0, h) - at(0.0, 0.0, -h)) / (2.0 * h),
            };
            let s = f(&g, d, w, z, p[0]);
            prop_assert!((s - fd).abs() <= 1e-5 * (1.0 + s.abs()), "∂ż/∂{name}: {s} vs {fd}");
        }
        // Exact closed forms: ∂ż/∂z = −σ0·|w|/μ(|w|).
        let dz = g.diff(zdot, Y);
        let expected = -sigma0 * w.abs() / {
            let t = g.table_data(id);
            orrery_runtime::math::pchip(&t.xs, &t.ys, &t.slopes, w.abs())
        };
        let got = f(&g, dz, w, z, sigma0);
        prop_assert!((got - expected).abs() <= 1e-14 * expected.abs());
    }
}

#[test]
fn rules_at_kinks_follow_the_documented_conventions() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(X), g.symbol(Y));
    // d|x| = sign(x)
    let a = g.abs(x);
    assert_eq!(g.diff(a, X), g.sign(x));
    // d sign = d step = 0
    let s = g.sign(x);
    assert!({
        let d = g.diff(s, X);
        g.is_zero(d)
    });
    let s = g.step(x);
    assert!({
        let d = g.diff(s, X);
        g.is_zero(d)
    });
    // d max(x, y) = step(x − y)·dx + (1 − step(x − y))·dy
    let m = g.max(x, y);
    let xy = g.sub(x, y);
    let st = g.step(xy);
    assert_eq!(g.diff(m, X), st);
    let one = g.constant(1.0);
    assert_eq!(g.diff(m, Y), g.sub(one, st));
    // d min(x, y) = step(y − x)·dx + (1 − step(y − x))·dy
    let m = g.min(x, y);
    let yx = g.sub(y, x);
    let st = g.step(yx);
    assert_eq!(g.diff(m, X), st);
    assert_eq!(g.diff(m, Y), g.sub(one, st));
    // Evaluated at a tie, max takes b's derivative, like the runtime's max.
    let m = g.max(x, y);
    let dmx = g.diff(m, X);
    assert_eq!(eval_at(&g, dmx, &[1.0, 1.0], &[]), 0.0);
    // |x| at 0 has derivative 0.
    let da = g.diff(a, X);
    assert_eq!(eval_at(&g, da, &[0.0, 0.0], &[]), 0.0);
}

#[test]
fn simple_derivatives_are_simplified() {
    let mut g = ExprGraph::new();
    let (theta, dw) = (g.symbol(X), g.symbol(Y));
    let (c, d) = (g.symbol(Symbol::Param(0)), g.symbol(Symbol::Param(1)));
    let ct = g.mul(c, theta);
    let dd = g.mul(d, dw);
    let torque = g.add(ct, dd);
    assert_eq!(g.diff(torque, X), c);
    assert_eq!(g.diff(torque, Y), d);
    let dt = g.diff(torque, Symbol::Time);
    assert!(g.is_zero(dt));
    // d(x²)/dx = 2·x
    let sq = g.powi(theta, 2);
    assert_eq!(g.diff(sq, X), g.scale(2.0, theta));
    // d(c·x/y)/dy = −c·x/y²
    let q = g.div(ct, dw);
    let y2 = g.powi(dw, -2);
    let expected = g.product(&[ct, y2]);
    assert_eq!(g.diff(q, Y), g.neg(expected));
}

#[test]
fn diff_is_memoized() {
    let mut g = ExprGraph::new();
    let x = g.symbol(X);
    // A deep shared chain: e_{k+1} = sin(e_k)·e_k + x. As a tree it has 2⁴⁰
    // leaves; as a DAG 40 levels.
    let mut e = x;
    for _ in 0..40 {
        let s = g.sin(e);
        let p = g.mul(s, e);
        e = g.add(p, x);
    }
    let d = g.diff(e, X);
    let n = g.len();
    assert_eq!(g.diff(e, X), d);
    assert_eq!(g.len(), n, "second call must not build anything");
    let v = eval_at(&g, d, &[0.3], &[]);
    assert!(v.is_finite());
}

#[test]
fn locals_are_independent_symbols_until_inlined() {
    let mut g = ExprGraph::new();
    let x = g.symbol(X);
    let l = g.symbol(Symbol::Local(0));
    let e = g.mul(l, x);
    assert_eq!(g.diff(e, X), l);
    assert_eq!(g.diff(e, Symbol::Local(0)), x);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Inline local definitions (each may use earlier locals), then
    /// differentiate; the result equals differentiating the expression
    /// written out directly, structurally and in value.
    #[test]
    fn substitute_then_diff_equals_diff_of_inlined(x in -2.0f64..2.0, y in -2.0f64..2.0) {
        let mut g = ExprGraph::new();
        let id = g.add_table(mu_table());
        let (xe, ye) = (g.symbol(X), g.symbol(Y));
        let (l0, l1) = (g.symbol(Symbol::Local(0)), g.symbol(Symbol::Local(1)));
        // Local definitions: l0 = x − y, l1 = |l0|·sin(l0 + y)
        let def0 = g.sub(xe, ye);
        let a = g.abs(l0);
        let s0 = g.add(l0, ye);
        let s = g.sin(s0);
        let def1 = g.mul(a, s);
        // e = l1 / (1 + l0²) + μ(|l0|)·x
        let one = g.constant(1.0);
        let sq = g.powi(l0, 2);
        let den = g.add(one, sq);
        let q = g.div(l1, den);
        let mu = g.table(id, a);
        let m = g.mul(mu, xe);
        let e = g.add(q, m);

        // Inline in order.
        let defs = [def0, def1];
        let mut inlined: Vec<Expr> = Vec::new();
        for &d in &defs {
            let done = inlined.clone();
            let di = g.substitute(d, &mut |s| match s {
                Symbol::Local(i) => done.get(i).copied(),
                _ => None,
            });
            inlined.push(di);
        }
        let ei = g.substitute(e, &mut |s| match s {
            Symbol::Local(i) => inlined.get(i).copied(),
            _ => None,
        });

        // The same expression written out directly.
        let d0 = g.sub(xe, ye);
        let a0 = g.abs(d0);
        let s0 = g.add(d0, ye);
        let s = g.sin(s0);
        let d1 = g.mul(a0, s);
        let sq = g.powi(d0, 2);
        let den = g.add(one, sq);
        let q = g.div(d1, den);
        let mu = g.table(id, a0);
        let m = g.mul(mu, xe);
        let direct = g.add(q, m);
        prop_assert_eq!(ei, direct);

        for sym in [X, Y] {
            let via = g.diff(ei, sym);
            let dir = g.diff(direct, sym);
            prop_assert_eq!(via, dir);
            prop_assert!(!g.depends_on(via, Symbol::Local(0)));
        }
        if (x - y).abs() > 1e-3 && away_from_knots((x - y).abs()) {
            check_derivatives(&mut g, ei, x, y).map_err(TestCaseError::fail)?;
        }
    }
}
