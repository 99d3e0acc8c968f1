//! A model of the nine-speed transmission's size: 35 states, a few hundred
//! nodes per right-hand side, the full Jacobian, emission and evaluation.

use orrery_compiler::symbolic::{
    Assignment, Env, Expr, ExprGraph, Naming, Symbol, Table, TableId, emit_block,
};
use proc_macro2::{Literal, TokenStream};
use quote::quote;
use std::time::Instant;

const N: usize = 35;

struct Plain;

impl Naming for Plain {
    fn symbol(&self, s: Symbol) -> TokenStream {
        let lit = Literal::usize_unsuffixed;
        match s {
            Symbol::State(i) => {
                let i = lit(i);
                quote! { x[#i] }
            }
            Symbol::Param(i) => {
                let i = lit(i);
                quote! { p[#i] }
            }
            Symbol::Input(i) => {
                let i = lit(i);
                quote! { u[#i] }
            }
            Symbol::Time => quote! { t },
            Symbol::Local(i) => {
                let id = quote::format_ident!("l{}", i);
                quote! { #id }
            }
        }
    }
    fn table(&self, _: TableId) -> (TokenStream, TokenStream, TokenStream) {
        (quote! { XS }, quote! { YS }, quote! { MS })
    }
    fn math(&self) -> TokenStream {
        quote! { ::orrery_runtime::math }
    }
}

/// Clutch-like right-hand sides: each state couples to a few others through
/// springs, dampers and LuGre friction with a μ table.
fn build(g: &mut ExprGraph) -> Vec<Expr> {
    let mu = g.add_table(Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    ));
    let x: Vec<Expr> = (0..N).map(|i| g.symbol(Symbol::State(i))).collect();
    let p: Vec<Expr> = (0..4 * N).map(|i| g.symbol(Symbol::Param(i))).collect();
    let u: Vec<Expr> = (0..4).map(|i| g.symbol(Symbol::Input(i))).collect();
    let mut rhs = Vec::new();
    for i in 0..N {
        let mut terms = Vec::new();
        for k in 1..=4 {
            let j = (i + 3 * k) % N;
            let slip = g.sub(x[i], x[j]);
            let a = g.abs(slip);
            let m = g.table(mu, a);
            let pr = g.sub(u[k - 1], p[4 * j]);
            let pr = g.max(pr, p[4 * i + 1]);
            let fz = g.mul(pr, m);
            let tanh = {
                let s = g.scale(50.0, slip);
                g.tanh(s)
            };
            let fric = g.product(&[fz, tanh, p[4 * i + 2]]);
            let spring = g.mul(p[4 * i + 3], slip);
            let lugre = {
                let q = g.div(a, m);
                let q = g.mul(q, x[(j + 1) % N]);
                let q = g.mul(q, p[(4 * j + 1) % (4 * N)]);
                g.sub(slip, q)
            };
            terms.push(g.sub(fric, spring));
            terms.push(lugre);
        }
        let s = g.sum(&terms);
        rhs.push(g.div(s, p[4 * i]));
    }
    rhs
}

#[test]
fn nine_speed_sized_model() {
    let start = Instant::now();
    let mut g = ExprGraph::new();
    let rhs = build(&mut g);
    let built = start.elapsed();
    let rhs_nodes = g.reachable(&rhs).len();

    let t = Instant::now();
    let mut jac = Vec::new();
    for (i, &f) in rhs.iter().enumerate() {
        for j in 0..N {
            let d = g.diff(f, Symbol::State(j));
            if !g.is_zero(d) {
                jac.push((i, j, d));
            }
        }
    }
    let diffed = t.elapsed();

    let mut assignments: Vec<Assignment> = rhs
        .iter()
        .enumerate()
        .map(|(i, &value)| {
            let i = Literal::usize_unsuffixed(i);
            Assignment {
                target: quote! { dx[#i] },
                value,
            }
        })
        .collect();
    for &(i, j, d) in &jac {
        let (i, j) = (Literal::usize_unsuffixed(i), Literal::usize_unsuffixed(j));
        assignments.push(Assignment {
            target: quote! { jac[#i][#j] },
            value: d,
        });
    }
    let t = Instant::now();
    let block = emit_block(&g, &assignments, &Plain);
    let emitted = t.elapsed();
    syn::parse2::<syn::Block>(quote! { { #block } }).expect("parses");

    let roots: Vec<Expr> = assignments.iter().map(|a| a.value).collect();
    let tape = g.tape(&roots);
    let states: Vec<f64> = (0..N).map(|i| (i as f64 * 0.37).sin() * 30.0).collect();
    let params: Vec<f64> = (0..4 * N).map(|i| 1.0 + (i % 7) as f64).collect();
    let env = Env {
        states: &states,
        params: &params,
        inputs: &[3.0, 4.0, 5.0, 6.0],
        time: 0.0,
        locals: &[],
    };
    let t = Instant::now();
    let mut scratch = Vec::new();
    let mut out = vec![0.0; roots.len()];
    for _ in 0..100 {
        tape.eval_into(&env, &mut scratch, &mut out);
    }
    let evaluated = t.elapsed() / 100;
    assert!(out.iter().all(|v| v.is_finite()));

    println!(
        "{N} states, {rhs_nodes} rhs nodes, {} Jacobian non-zeros, {} graph nodes, {} tape ops, {} tokens",
        jac.len(),
        g.len(),
        tape.len(),
        block.to_string().len()
    );
    println!(
        "build {built:?}, diff {diffed:?}, emit {emitted:?}, eval {evaluated:?}, total {:?}",
        start.elapsed()
    );
    assert_eq!(jac.len(), N * 9);
    assert!(start.elapsed().as_secs_f64() < 10.0);
}
