//! Infix listings of expressions.

use orrery_compiler::symbolic::{Expr, ExprGraph, Symbol, Table};

fn name(s: Symbol) -> String {
    match s {
        Symbol::State(0) => "θ_EG1".into(),
        Symbol::State(1) => "Δω_EG1".into(),
        Symbol::State(i) => format!("x{i}"),
        Symbol::Param(0) => "c_EG1".into(),
        Symbol::Param(1) => "d_EG1".into(),
        Symbol::Param(i) => format!("p{i}"),
        Symbol::Input(i) => format!("u{i}"),
        Symbol::Time => "t".into(),
        Symbol::Local(i) => format!("l{i}"),
    }
}

struct Fixture {
    g: ExprGraph,
    th: Expr,
    dw: Expr,
    c: Expr,
    d: Expr,
}

fn fixture() -> Fixture {
    let mut g = ExprGraph::new();
    // States before parameters: products still read c·θ.
    let th = g.symbol(Symbol::State(0));
    let dw = g.symbol(Symbol::State(1));
    let c = g.symbol(Symbol::Param(0));
    let d = g.symbol(Symbol::Param(1));
    Fixture { g, th, dw, c, d }
}

fn show(g: &ExprGraph, e: Expr) -> String {
    g.display(e, &name)
}

#[test]
fn gear_mesh_torque() {
    let Fixture {
        mut g,
        th,
        dw,
        c,
        d,
    } = fixture();
    let a = g.mul(c, th);
    let b = g.mul(d, dw);
    let t = g.add(a, b);
    assert_eq!(show(&g, t), "c_EG1·θ_EG1 + d_EG1·Δω_EG1");
}

#[test]
fn minus_signs_and_coefficients() {
    let Fixture {
        mut g, th, dw, c, ..
    } = fixture();
    let e = g.sub(th, dw);
    assert_eq!(show(&g, e), "θ_EG1 − Δω_EG1");
    let e = g.neg(th);
    assert_eq!(show(&g, e), "−θ_EG1");
    let e = g.scale(2.0, th);
    assert_eq!(show(&g, e), "2·θ_EG1");
    let e = g.scale(-0.5, th);
    assert_eq!(show(&g, e), "−0.5·θ_EG1");
    let cd = g.mul(c, dw);
    let e = g.sub(th, cd);
    assert_eq!(show(&g, e), "θ_EG1 − c_EG1·Δω_EG1");
    let one = g.constant(1.0);
    let e = g.sub(one, th);
    assert_eq!(show(&g, e), "1 − θ_EG1");
    let two = g.constant(2.0);
    let e = g.sub(th, two);
    assert_eq!(show(&g, e), "θ_EG1 − 2");
    let n = g.neg(th);
    let e = g.sub(n, dw);
    assert_eq!(show(&g, e), "−θ_EG1 − Δω_EG1");
    let k = g.constant(-1.5e-7);
    assert_eq!(show(&g, k), "−1.5e-7");
}

#[test]
fn parentheses_only_where_needed() {
    let Fixture {
        mut g, th, dw, c, ..
    } = fixture();
    let s = g.add(th, dw);
    let e = g.mul(c, s);
    assert_eq!(show(&g, e), "c_EG1·(θ_EG1 + Δω_EG1)");
    let e = g.powi(s, 2);
    assert_eq!(show(&g, e), "(θ_EG1 + Δω_EG1)²");
    let e = g.powi(th, 2);
    assert_eq!(show(&g, e), "θ_EG1²");
    let e = g.div(th, dw);
    assert_eq!(show(&g, e), "θ_EG1/Δω_EG1");
    let cd = g.mul(c, dw);
    let e = g.div(th, cd);
    assert_eq!(show(&g, e), "θ_EG1/(c_EG1·Δω_EG1)");
    let e = g.div(c, s);
    assert_eq!(show(&g, e), "c_EG1/(θ_EG1 + Δω_EG1)");
    let e = g.powi(dw, -1);
    assert_eq!(show(&g, e), "1/Δω_EG1");
    let e = g.powi(dw, -2);
    assert_eq!(show(&g, e), "1/Δω_EG1²");
    let e = g.powi(th, -2);
    let e = g.scale(3.0, e);
    assert_eq!(show(&g, e), "3/θ_EG1²");
    let ns = g.neg(s);
    let e = g.sub(th, ns);
    assert_eq!(show(&g, e), "2·θ_EG1 + Δω_EG1");
}

#[test]
fn functions_and_tables() {
    let Fixture { mut g, th, dw, .. } = fixture();
    let e = g.abs(th);
    assert_eq!(show(&g, e), "abs(θ_EG1)");
    let e = g.max(th, dw);
    assert_eq!(show(&g, e), "max(θ_EG1, Δω_EG1)");
    let m = g.constant(-1.0);
    let e = g.min(th, m);
    assert_eq!(show(&g, e), "min(θ_EG1, −1)");
    let s = g.sub(th, dw);
    let e = g.sqrt(s);
    assert_eq!(show(&g, e), "sqrt(θ_EG1 − Δω_EG1)");
    let id = g.add_table(Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    ));
    let a = g.abs(dw);
    let mu = g.table(id, a);
    assert_eq!(show(&g, mu), "mu_paper_steel(abs(Δω_EG1))");
    let d = g.diff(mu, Symbol::State(1));
    assert_eq!(show(&g, d), "sign(Δω_EG1)·mu_paper_steel′(abs(Δω_EG1))");
}

#[test]
fn lugre_law() {
    let mut g = ExprGraph::new();
    let id = g.add_table(Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    ));
    let w = g.symbol(Symbol::State(2));
    let z = g.symbol(Symbol::State(3));
    let s0 = g.symbol(Symbol::Param(2));
    let aw = g.abs(w);
    let mu = g.table(id, aw);
    let num = g.mul(s0, aw);
    let q = g.div(num, mu);
    let qz = g.mul(q, z);
    let zdot = g.sub(w, qz);
    assert_eq!(show(&g, zdot), "x2 − p2·x3·abs(x2)/mu_paper_steel(abs(x2))");
}
