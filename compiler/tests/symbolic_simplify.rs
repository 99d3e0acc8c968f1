//! Hash-consing and construction-time simplification of the symbolic core.

use orrery_compiler::symbolic::{Expr, ExprGraph, Func, Node, Symbol, Table};

fn xyz(g: &mut ExprGraph) -> (Expr, Expr, Expr) {
    (
        g.symbol(Symbol::State(0)),
        g.symbol(Symbol::State(1)),
        g.symbol(Symbol::Param(0)),
    )
}

fn mu_table() -> Table {
    Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    )
}

// ---- hash-consing -------------------------------------------------------

#[test]
fn commuted_sum_and_product_are_the_same_node() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    assert_eq!(g.add(x, y), g.add(y, x));
    assert_eq!(g.mul(x, y), g.mul(y, x));
    let s = g.sin(x);
    assert_eq!(g.sum(&[s, y, x]), g.sum(&[x, s, y]));
}

#[test]
fn symbols_and_constants_are_shared() {
    let mut g = ExprGraph::new();
    assert_eq!(g.symbol(Symbol::Time), g.symbol(Symbol::Time));
    assert_eq!(g.constant(2.5), g.constant(2.5));
    assert_ne!(g.constant(0.0), g.constant(-0.0));
    assert_ne!(g.symbol(Symbol::State(0)), g.symbol(Symbol::Param(0)));
}

#[test]
fn building_the_same_expression_twice_adds_no_nodes() {
    let mut g = ExprGraph::new();
    let id = g.add_table(mu_table());
    let build = |g: &mut ExprGraph| {
        let (x, y, p) = xyz(g);
        let d = g.sub(x, y);
        let a = g.abs(d);
        let mu = g.table(id, a);
        let q = g.div(p, mu);
        let s = g.sqrt(a);
        let e = g.exp(s);
        let m = g.max(q, e);
        let w = g.powi(d, 3);
        let n = g.neg(w);
        g.sum(&[m, n, x])
    };
    let first = build(&mut g);
    let nodes = g.len();
    let second = build(&mut g);
    assert_eq!(first, second);
    assert_eq!(g.len(), nodes);
}

#[test]
fn nested_sums_and_products_flatten() {
    let mut g = ExprGraph::new();
    let (x, y, z) = xyz(&mut g);
    let xy = g.add(x, y);
    let left = g.add(xy, z);
    let yz = g.add(y, z);
    let right = g.add(x, yz);
    assert_eq!(left, right);
    assert!(matches!(g.node(left), Node::Add(ts) if ts.len() == 3));
    let xy = g.mul(x, y);
    let left = g.mul(xy, z);
    let yz = g.mul(y, z);
    let right = g.mul(x, yz);
    assert_eq!(left, right);
    assert!(matches!(g.node(left), Node::Mul(fs) if fs.len() == 3));
}

// ---- constant folding ---------------------------------------------------

#[test]
fn arithmetic_on_constants_folds() {
    let mut g = ExprGraph::new();
    let (a, b) = (g.constant(2.0), g.constant(3.0));
    let s = g.add(a, b);
    assert_eq!(g.as_const(s), Some(5.0));
    let p = g.mul(a, b);
    assert_eq!(g.as_const(p), Some(6.0));
    let d = g.div(a, b);
    assert_eq!(g.as_const(d), Some(2.0 / 3.0));
    let m = g.sub(a, b);
    assert_eq!(g.as_const(m), Some(-1.0));
    let n = g.neg(a);
    assert_eq!(g.as_const(n), Some(-2.0));
    let q = g.powi(b, -2);
    assert_eq!(g.as_const(q), Some(1.0 / 9.0));
}

#[test]
fn constants_in_a_sum_or_product_combine() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let (two, three) = (g.constant(2.0), g.constant(3.0));
    let s = g.sum(&[two, x, three]);
    let five = g.constant(5.0);
    assert_eq!(s, g.add(x, five));
    let p = g.product(&[two, x, three]);
    assert_eq!(p, g.scale(6.0, x));
}

#[test]
fn functions_of_constants_fold() {
    use orrery_runtime::math;
    let mut g = ExprGraph::new();
    let c = g.constant(0.7);
    for f in [
        Func::Abs,
        Func::Sign,
        Func::Step,
        Func::Sqrt,
        Func::Exp,
        Func::Ln,
        Func::Tanh,
        Func::Atan,
        Func::Sin,
        Func::Cos,
    ] {
        let e = g.func(f, c);
        assert_eq!(g.as_const(e), Some(f.apply(0.7)), "{f:?}");
    }
    let e = g.sqrt(c);
    assert_eq!(g.as_const(e), Some(math::sqrt(0.7)));
    let id = g.add_table(mu_table());
    let t = g.table_data(id).clone();
    let k = g.constant(3.0);
    let v = g.table(id, k);
    assert_eq!(
        g.as_const(v),
        Some(math::pchip(&t.xs, &t.ys, &t.slopes, 3.0))
    );
    let v = g.table_d1(id, k);
    assert_eq!(
        g.as_const(v),
        Some(math::pchip_d1(&t.xs, &t.ys, &t.slopes, 3.0))
    );
}

#[test]
fn sign_and_step_of_constants_fold() {
    let mut g = ExprGraph::new();
    for (v, sign, step) in [(-2.0, -1.0, 0.0), (0.0, 0.0, 0.0), (3.0, 1.0, 1.0)] {
        let c = g.constant(v);
        let s = g.sign(c);
        assert_eq!(g.as_const(s), Some(sign));
        let s = g.step(c);
        assert_eq!(g.as_const(s), Some(step));
    }
}

#[test]
fn min_and_max_of_constants_fold() {
    let mut g = ExprGraph::new();
    let (a, b) = (g.constant(-1.0), g.constant(4.0));
    let m = g.min(a, b);
    assert_eq!(g.as_const(m), Some(-1.0));
    let m = g.max(a, b);
    assert_eq!(g.as_const(m), Some(4.0));
    let (x, _, _) = xyz(&mut g);
    assert_eq!(g.max(x, x), x);
    assert_eq!(g.min(x, x), x);
    let m = g.max(x, b);
    assert!(matches!(g.node(m), Node::Max(_)));
}

#[test]
fn abs_of_constant_folds() {
    let mut g = ExprGraph::new();
    let c = g.constant(-2.5);
    let a = g.abs(c);
    assert_eq!(g.as_const(a), Some(2.5));
}

// ---- identities -----------------------------------------------------------

#[test]
fn adding_zero_is_identity() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let zero = g.constant(0.0);
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.add(zero, x), x);
    assert_eq!(g.sub(x, zero), x);
}

#[test]
fn multiplying_by_one_is_identity() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let one = g.constant(1.0);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(one, x), x);
}

#[test]
fn multiplying_by_zero_gives_zero() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let zero = g.constant(0.0);
    let s = g.sin(y);
    let p = g.product(&[x, zero, s]);
    assert!(g.is_zero(p));
}

#[test]
fn dividing_by_one_is_identity() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let one = g.constant(1.0);
    assert_eq!(g.div(x, one), x);
}

#[test]
fn zero_divided_by_anything_is_zero() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let zero = g.constant(0.0);
    let q = g.div(zero, x);
    assert!(g.is_zero(q));
}

#[test]
fn double_negation_cancels() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let n = g.neg(x);
    assert_eq!(g.neg(n), x);
    let s = g.add(x, y);
    let n = g.neg(s);
    assert_eq!(g.neg(n), s);
}

#[test]
fn x_minus_x_is_zero() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let d = g.sub(x, x);
    assert!(g.is_zero(d));
    // Also for compound terms and inside longer sums.
    let s = g.sin(y);
    let a = g.add(x, s);
    let b = g.add(s, x);
    let d = g.sub(a, b);
    assert!(g.is_zero(d));
    let t = g.sum(&[x, y, s]);
    let d = g.sub(t, s);
    assert_eq!(d, g.add(x, y));
}

#[test]
fn coefficients_of_equal_terms_collect() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let a = g.scale(2.0, x);
    let b = g.scale(3.0, x);
    assert_eq!(g.add(a, b), g.scale(5.0, x));
    // Products as terms: 2·x·y + x·y = 3·x·y.
    let xy = g.mul(x, y);
    let two_xy = g.scale(2.0, xy);
    assert_eq!(g.add(two_xy, xy), g.scale(3.0, xy));
    // x + x = 2·x.
    assert_eq!(g.add(x, x), g.scale(2.0, x));
}

#[test]
fn repeated_factors_become_powers() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let xx = g.mul(x, x);
    assert_eq!(xx, g.powi(x, 2));
    let x2y = g.product(&[x, y, x]);
    let p = g.powi(x, 2);
    assert_eq!(x2y, g.mul(p, y));
    let p3 = g.powi(x, 3);
    assert_eq!(g.mul(xx, x), p3);
    // Denominators combine too: 1/x · 1/x = x⁻².
    let q = g.powi(x, -1);
    assert_eq!(g.mul(q, q), g.powi(x, -2));
}

#[test]
fn x_over_x_is_not_cancelled() {
    // x/x is NaN at x = 0; keep it.
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let q = g.div(x, x);
    assert!(matches!(g.node(q), Node::Mul(_)));
}

#[test]
fn powi_zero_and_one() {
    let mut g = ExprGraph::new();
    let (x, _, _) = xyz(&mut g);
    let p = g.powi(x, 0);
    assert_eq!(g.as_const(p), Some(1.0));
    assert_eq!(g.powi(x, 1), x);
}

#[test]
fn nested_powers_merge_and_distribute() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let p = g.powi(x, 2);
    let pp = g.powi(p, 3);
    assert_eq!(pp, g.powi(x, 6));
    // (2·x·y)⁻¹ = 0.5 · x⁻¹ · y⁻¹.
    let m = g.product(&[x, y]);
    let m2 = g.scale(2.0, m);
    let inv = g.powi(m2, -1);
    let xi = g.powi(x, -1);
    let yi = g.powi(y, -1);
    let half = g.constant(0.5);
    assert_eq!(inv, g.product(&[half, xi, yi]));
    // (−x)² = x².
    let n = g.neg(x);
    let sq = g.powi(n, 2);
    assert_eq!(sq, g.powi(x, 2));
}

#[test]
fn abs_of_negation_is_abs() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    let n = g.neg(x);
    let a = g.abs(n);
    assert_eq!(a, g.abs(x));
    // |−3·x·y| = 3·|x·y|.
    let xy = g.mul(x, y);
    let m = g.scale(-3.0, xy);
    let a = g.abs(m);
    let axy = g.abs(xy);
    assert_eq!(a, g.scale(3.0, axy));
    // |x − y| = |y − x| is *not* claimed (different nodes, equal values),
    // but ||x|| = |x| and |x²| = x².
    let ax = g.abs(x);
    assert_eq!(g.abs(ax), ax);
    let sq = g.powi(x, 2);
    assert_eq!(g.abs(sq), sq);
}

#[test]
fn sums_start_with_a_positive_term() {
    let mut g = ExprGraph::new();
    let (x, y, _) = xyz(&mut g);
    // x created first, but in y − x the positive y leads.
    let d = g.sub(y, x);
    let Node::Add(ts) = g.node(d) else {
        panic!("not a sum")
    };
    assert_eq!(ts[0], y);
    // 1 − x: the constant leads rather than trailing after −x.
    let one = g.constant(1.0);
    let d = g.sub(one, x);
    let Node::Add(ts) = g.node(d) else {
        panic!("not a sum")
    };
    assert_eq!(ts[0], one);
}

#[test]
fn queries() {
    let mut g = ExprGraph::new();
    let (x, y, p) = xyz(&mut g);
    let e = g.mul(x, p);
    let e = g.sin(e);
    assert!(g.depends_on(e, Symbol::State(0)));
    assert!(g.depends_on(e, Symbol::Param(0)));
    assert!(!g.depends_on(e, Symbol::State(1)));
    let f = g.add(e, y);
    let syms: Vec<Symbol> = g.symbols(f).into_iter().collect();
    assert_eq!(
        syms,
        vec![Symbol::State(0), Symbol::State(1), Symbol::Param(0)]
    );
    assert!(!g.is_zero(x));
    assert_eq!(g.as_const(x), None);
}
