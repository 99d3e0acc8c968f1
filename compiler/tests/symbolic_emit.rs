//! Code emission: the tokens parse as Rust statements, shared subexpressions
//! become `let tN`, no float methods are called, and — checked by running the
//! parsed statements through a small evaluator of the Rust subset the
//! emitter uses — the code computes exactly the interpreter's bits.

use orrery_compiler::symbolic::{
    Assignment, Env, Expr, ExprGraph, Naming, Symbol, Table, TableId, emit_block, emit_expr,
    emit_locals,
};
use proc_macro2::{Ident, Span, TokenStream, TokenTree};
use proptest::prelude::*;
use quote::{ToTokens, format_ident, quote};
use std::collections::HashMap;

fn mu_table() -> Table {
    Table::new(
        "mu_paper_steel",
        vec![0.0, 0.5, 2.0, 10.0, 50.0, 200.0, 500.0],
        vec![0.100, 0.110, 0.120, 0.125, 0.125, 0.123, 0.120],
    )
}

struct TestNaming {
    locals: Vec<Ident>,
}

impl Naming for TestNaming {
    fn symbol(&self, s: Symbol) -> TokenStream {
        let lit = |i: usize| proc_macro2::Literal::usize_unsuffixed(i);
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
            Symbol::Local(i) => self.locals[i].to_token_stream(),
        }
    }
    fn table(&self, id: TableId) -> (TokenStream, TokenStream, TokenStream) {
        let (xs, ys, ms) = (
            format_ident!("XS_{}", id.0),
            format_ident!("YS_{}", id.0),
            format_ident!("MS_{}", id.0),
        );
        (quote! { #xs }, quote! { #ys }, quote! { #ms })
    }
    fn math(&self) -> TokenStream {
        quote! { ::orrery_runtime::math }
    }
}

fn naming() -> TestNaming {
    TestNaming { locals: Vec::new() }
}

fn parse_block(ts: &TokenStream) -> syn::Block {
    syn::parse2::<syn::Block>(quote! { { #ts } })
        .unwrap_or_else(|e| panic!("emitted code does not parse: {e}\n{ts}"))
}

fn pretty(ts: &TokenStream) -> String {
    let file: syn::File = syn::parse2(quote! { fn f() { #ts } }).expect("parses");
    prettyplease::unparse(&file)
}

fn has_dot(ts: &TokenStream) -> bool {
    ts.clone().into_iter().any(|tt| match tt {
        TokenTree::Punct(p) => p.as_char() == '.',
        TokenTree::Group(g) => has_dot(&g.stream()),
        _ => false,
    })
}

// ---- an evaluator for the emitted Rust subset ------------------------------

struct Machine<'a> {
    x: &'a [f64],
    p: &'a [f64],
    u: &'a [f64],
    t: f64,
    tables: &'a [Table],
    vars: HashMap<String, f64>,
    out: Vec<(String, f64)>,
}

impl Machine<'_> {
    fn run(&mut self, block: &syn::Block) {
        for stmt in &block.stmts {
            match stmt {
                syn::Stmt::Local(l) => {
                    let syn::Pat::Ident(id) = &l.pat else {
                        panic!("let pattern")
                    };
                    let init = l.init.as_ref().expect("let without value");
                    let v = self.eval(&init.expr);
                    let name = id.ident.to_string();
                    assert!(!self.vars.contains_key(&name), "{name} bound twice");
                    self.vars.insert(name, v);
                }
                syn::Stmt::Expr(syn::Expr::Assign(a), Some(_)) => {
                    let v = self.eval(&a.right);
                    self.out.push((a.left.to_token_stream().to_string(), v));
                }
                other => panic!("unexpected statement {}", other.to_token_stream()),
            }
        }
    }

    fn index(&self, e: &syn::Expr) -> usize {
        match e {
            syn::Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Int(i),
                ..
            }) => i.base10_parse().expect("index"),
            _ => panic!("index {}", e.to_token_stream()),
        }
    }

    fn table<'b>(&'b self, e: &syn::Expr) -> &'b Table {
        let syn::Expr::Reference(r) = e else {
            panic!("table arrays are passed by reference")
        };
        let name = r.expr.to_token_stream().to_string();
        let id: usize = name[3..].parse().expect("table id");
        &self.tables[id]
    }

    fn eval(&self, e: &syn::Expr) -> f64 {
        use orrery_runtime::math;
        match e {
            syn::Expr::Lit(l) => match &l.lit {
                syn::Lit::Float(f) => f.base10_parse().expect("float"),
                syn::Lit::Int(i) => i.base10_parse::<i64>().expect("int") as f64,
                other => panic!("literal {}", other.to_token_stream()),
            },
            syn::Expr::Path(p) => {
                let s = p.to_token_stream().to_string().replace(' ', "");
                match s.as_str() {
                    "t" => self.t,
                    "f64::NAN" => f64::NAN,
                    "f64::INFINITY" => f64::INFINITY,
                    "f64::NEG_INFINITY" => f64::NEG_INFINITY,
                    name => *self
                        .vars
                        .get(name)
                        .unwrap_or_else(|| panic!("unbound {name}")),
                }
            }
            syn::Expr::Index(ix) => {
                let i = self.index(&ix.index);
                match ix.expr.to_token_stream().to_string().as_str() {
                    "x" => self.x[i],
                    "p" => self.p[i],
                    "u" => self.u[i],
                    other => panic!("array {other}"),
                }
            }
            syn::Expr::Paren(p) => self.eval(&p.expr),
            syn::Expr::Group(g) => self.eval(&g.expr),
            syn::Expr::Unary(u) => match u.op {
                syn::UnOp::Neg(_) => -self.eval(&u.expr),
                _ => panic!("unary {}", u.to_token_stream()),
            },
            syn::Expr::Binary(b) => {
                let (l, r) = (self.eval(&b.left), self.eval(&b.right));
                match b.op {
                    syn::BinOp::Add(_) => l + r,
                    syn::BinOp::Sub(_) => l - r,
                    syn::BinOp::Mul(_) => l * r,
                    syn::BinOp::Div(_) => l / r,
                    _ => panic!("operator {}", b.op.to_token_stream()),
                }
            }
            syn::Expr::Call(c) => {
                let path = c.func.to_token_stream().to_string().replace(' ', "");
                let f = path
                    .strip_prefix("::orrery_runtime::math::")
                    .unwrap_or_else(|| panic!("call outside the math module: {path}"));
                let args: Vec<&syn::Expr> = c.args.iter().collect();
                let a = |i: usize| self.eval(args[i]);
                match f {
                    "abs" => math::abs(a(0)),
                    "sign" => math::sign(a(0)),
                    "step" => math::step(a(0)),
                    "sqrt" => math::sqrt(a(0)),
                    "exp" => math::exp(a(0)),
                    "ln" => math::ln(a(0)),
                    "tanh" => math::tanh(a(0)),
                    "atan" => math::atan(a(0)),
                    "sin" => math::sin(a(0)),
                    "cos" => math::cos(a(0)),
                    "min" => math::min(a(0), a(1)),
                    "max" => math::max(a(0), a(1)),
                    "powi" => math::powi(a(0), a(1) as i32),
                    "pchip" | "pchip_d1" | "pchip_d2" => {
                        let t = self.table(args[0]);
                        assert_eq!(self.table(args[1]).ys, t.ys);
                        let x = a(3);
                        match f {
                            "pchip" => math::pchip(&t.xs, &t.ys, &t.slopes, x),
                            "pchip_d1" => math::pchip_d1(&t.xs, &t.ys, &t.slopes, x),
                            _ => math::pchip_d2(&t.xs, &t.ys, &t.slopes, x),
                        }
                    }
                    other => panic!("unknown function {other}"),
                }
            }
            syn::Expr::MethodCall(m) => panic!("method call {}", m.to_token_stream()),
            other => panic!("unsupported expression {}", other.to_token_stream()),
        }
    }
}

/// Run emitted statements; return the assigned values by target.
fn run(
    ts: &TokenStream,
    tables: &[Table],
    x: &[f64],
    p: &[f64],
    u: &[f64],
    t: f64,
) -> Vec<(String, f64)> {
    let block = parse_block(ts);
    let mut m = Machine {
        x,
        p,
        u,
        t,
        tables,
        vars: HashMap::new(),
        out: Vec::new(),
    };
    m.run(&block);
    m.out
}

fn target(i: usize) -> TokenStream {
    let i = proc_macro2::Literal::usize_unsuffixed(i);
    quote! { dx[#i] }
}

// ---- tests -------------------------------------------------------------------

#[test]
fn block_parses_shares_subexpressions_and_calls_no_methods() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let k = g.symbol(Symbol::Param(0));
    // r = sqrt(x² + y²) appears in both right-hand sides.
    let x2 = g.powi(x, 2);
    let y2 = g.powi(y, 2);
    let s = g.add(x2, y2);
    let r = g.sqrt(s);
    let kr = g.mul(k, r);
    let e0 = g.sub(x, kr);
    let e1 = g.mul(r, y);
    let e1 = g.exp(e1);
    let block = emit_block(
        &g,
        &[
            Assignment {
                target: target(0),
                value: e0,
            },
            Assignment {
                target: target(1),
                value: e1,
            },
        ],
        &naming(),
    );
    let b = parse_block(&block);
    let text = block.to_string();
    assert!(text.contains("let t0"), "{text}");
    assert!(!text.contains("let t1"), "only r is shared: {text}");
    assert!(!has_dot(&block), "no method calls: {text}");
    assert!(!text.contains(". sqrt"), "{text}");
    assert_eq!(b.stmts.len(), 3);
    let code = pretty(&block);
    assert!(
        code.contains("let t0 = ::orrery_runtime::math::sqrt(x[0] * x[0] + x[1] * x[1]);"),
        "{code}"
    );
    assert!(code.contains("dx[0] = x[0] - p[0] * t0;"), "{code}");
    assert!(
        code.contains("dx[1] = ::orrery_runtime::math::exp(x[1] * t0);"),
        "{code}"
    );
}

#[test]
fn temporaries_are_numbered_in_emission_order_before_first_use() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let a = g.add(x, y); // shared by b and c
    let sa = g.sin(a);
    let b = g.mul(sa, a); // shared by both assignments
    let c = g.cos(a);
    let cb = g.cos(b);
    let e0 = g.add(b, cb);
    let e1 = g.atan(b);
    let e1 = g.add(e1, c);
    let block = emit_block(
        &g,
        &[
            Assignment {
                target: target(0),
                value: e0,
            },
            Assignment {
                target: target(1),
                value: e1,
            },
        ],
        &naming(),
    );
    let code = pretty(&block);
    let lines: Vec<&str> = code.lines().map(str::trim).collect();
    let pos = |s: &str| {
        lines
            .iter()
            .position(|l| l.starts_with(s))
            .unwrap_or_else(|| panic!("{s} missing in\n{code}"))
    };
    assert!(pos("let t0 = x[0] + x[1];") < pos("let t1 ="), "{code}");
    assert!(pos("let t1 =") < pos("dx[0] ="), "{code}");
    assert!(pos("dx[0] =") < pos("dx[1] ="), "{code}");
    assert!(
        code.contains("let t1 = t0 * ::orrery_runtime::math::sin(t0);"),
        "{code}"
    );
    assert!(
        code.contains(
            "dx[1] = ::orrery_runtime::math::cos(t0) + ::orrery_runtime::math::atan(t1);"
        ),
        "{code}"
    );
}

#[test]
fn subtraction_negation_and_division_read_naturally() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let c = g.symbol(Symbol::Param(0));
    let n = naming();
    let show = |g: &ExprGraph, e: Expr| emit_expr(g, e, &n).to_string();

    let e = g.sub(x, y);
    assert_eq!(show(&g, e), "x [0] - x [1]");
    let e = g.neg(x);
    assert_eq!(show(&g, e), "- x [0]");
    let cy = g.mul(c, y);
    let e = g.sub(x, cy);
    assert_eq!(show(&g, e), "x [0] - p [0] * x [1]");
    let e = g.div(x, y);
    assert_eq!(show(&g, e), "x [0] / x [1]");
    let cx = g.mul(c, x);
    let e = g.div(y, cx);
    assert_eq!(show(&g, e), "x [1] / (p [0] * x [0])");
    let e = g.powi(y, -1);
    assert_eq!(show(&g, e), "1.0 / x [1]");
    let e = g.scale(-2.5, x);
    assert_eq!(show(&g, e), "- 2.5 * x [0]");
    let one = g.constant(1.0);
    let e = g.sub(one, x);
    assert_eq!(show(&g, e), "1.0 - x [0]");
    let two = g.constant(2.0);
    let e = g.sub(x, two);
    assert_eq!(show(&g, e), "x [0] - 2.0");
    let e = g.powi(x, 3);
    assert_eq!(show(&g, e), "x [0] * x [0] * x [0]");
    let e = g.powi(x, 7);
    assert_eq!(show(&g, e), ":: orrery_runtime :: math :: powi (x [0] , 7)");
    let e = g.powi(x, -4);
    assert_eq!(
        show(&g, e),
        ":: orrery_runtime :: math :: powi (x [0] , - 4)"
    );
    let s = g.add(x, y);
    let e = g.neg(s);
    let e = g.mul(e, c);
    assert_eq!(show(&g, e), "- p [0] * (x [0] + x [1])");
}

#[test]
fn compound_base_of_a_square_becomes_a_temporary() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let s = g.sub(x, y);
    let sq = g.powi(s, 2);
    let block = emit_block(
        &g,
        &[Assignment {
            target: target(0),
            value: sq,
        }],
        &naming(),
    );
    let code = pretty(&block);
    assert!(code.contains("let t0 = x[0] - x[1];"), "{code}");
    assert!(code.contains("dx[0] = t0 * t0;"), "{code}");
    // Without CSE the square goes through powi rather than duplicating.
    let e = emit_expr(&g, sq, &naming()).to_string();
    assert_eq!(e, ":: orrery_runtime :: math :: powi (x [0] - x [1] , 2)");
}

#[test]
fn emit_expr_does_not_introduce_temporaries() {
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let s = g.sin(x);
    let e = g.add(s, x);
    let e = g.mul(e, s);
    let ts = emit_expr(&g, e, &naming());
    assert!(!ts.to_string().contains("let"));
    syn::parse2::<syn::Expr>(ts).expect("an expression");
}

#[test]
fn tables_are_called_through_pchip() {
    let mut g = ExprGraph::new();
    let id = g.add_table(mu_table());
    let w = g.symbol(Symbol::State(0));
    let aw = g.abs(w);
    let m = g.table(id, aw);
    let d = g.diff(m, Symbol::State(0));
    let block = emit_block(
        &g,
        &[
            Assignment {
                target: target(0),
                value: m,
            },
            Assignment {
                target: target(1),
                value: d,
            },
        ],
        &naming(),
    );
    let code = pretty(&block);
    assert!(
        code.contains("let t0 = ::orrery_runtime::math::abs(x[0]);"),
        "{code}"
    );
    assert!(
        code.contains("dx[0] = ::orrery_runtime::math::pchip(&XS_0, &YS_0, &MS_0, t0);"),
        "{code}"
    );
    assert!(
        code.contains("::orrery_runtime::math::pchip_d1(&XS_0, &YS_0, &MS_0, t0)"),
        "{code}"
    );
}

#[test]
fn literals_round_trip_exactly() {
    let values = [
        0.1,
        1.0 / 3.0,
        -2.5,
        1e-20,
        6.02214076e23,
        -0.0,
        5e-324,
        f64::MAX,
        123456789.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let mut assignments = Vec::new();
    for (i, &v) in values.iter().enumerate() {
        let c = g.constant(v);
        assignments.push(Assignment {
            target: target(2 * i),
            value: c,
        });
        let e = g.add(x, c);
        assignments.push(Assignment {
            target: target(2 * i + 1),
            value: e,
        });
    }
    let nan = g.constant(f64::NAN);
    let block = emit_block(&g, &assignments, &naming());
    let out = run(&block, &[], &[0.75], &[], &[], 0.0);
    for (i, &v) in values.iter().enumerate() {
        assert_eq!(out[2 * i].1.to_bits(), v.to_bits(), "{v:e}");
        assert_eq!(out[2 * i + 1].1.to_bits(), (0.75 + v).to_bits(), "{v:e}");
    }
    let ts = emit_expr(&g, nan, &naming());
    assert_eq!(ts.to_string(), "f64 :: NAN");
}

#[test]
fn locals_are_emitted_first_and_reused() {
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let (l0, l1) = (g.symbol(Symbol::Local(0)), g.symbol(Symbol::Local(1)));
    // slip = x − y;  mu_s = 0.1·|slip| + tanh(slip)·|slip|
    let def0 = g.sub(x, y);
    let a = g.abs(l0);
    let ta = g.tanh(l0);
    let tb = g.mul(ta, a);
    let t1 = g.scale(0.1, a);
    let def1 = g.add(t1, tb);
    // dx[0] = mu_s·slip; dx[1] = |slip| + sin(x − y)  — the last contains
    // local 0's definition written out, which is referred to by its name.
    let e0 = g.mul(l1, l0);
    let sd = g.sin(def0);
    let e1 = g.add(a, sd);
    let names = vec![
        Ident::new("slip", Span::call_site()),
        Ident::new("mu_s", Span::call_site()),
    ];
    let n = TestNaming {
        locals: names.clone(),
    };
    let block = emit_locals(
        &g,
        &[(names[0].clone(), def0), (names[1].clone(), def1)],
        &[
            Assignment {
                target: target(0),
                value: e0,
            },
            Assignment {
                target: target(1),
                value: e1,
            },
        ],
        &n,
    );
    let code = pretty(&block);
    let lines: Vec<&str> = code.lines().map(str::trim).collect();
    assert_eq!(lines[1], "let slip = x[0] - x[1];", "{code}");
    assert!(
        code.contains("let t0 = ::orrery_runtime::math::abs(slip);"),
        "{code}"
    );
    assert!(code.contains("let mu_s = "), "{code}");
    assert!(code.contains("dx[0] = slip * mu_s;"), "{code}");
    assert!(
        code.contains("dx[1] = t0 + ::orrery_runtime::math::sin(slip);"),
        "{code}"
    );

    // The values match evaluating the locals in order, bit for bit.
    let (xv, yv) = (0.8, -0.35);
    let out = run(&block, &[], &[xv, yv], &[], &[], 0.0);
    let env0 = Env {
        states: &[xv, yv],
        params: &[],
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    let v0 = g.eval(&[def0], &env0)[0];
    let v1 = g.eval(
        &[def1],
        &Env {
            locals: &[v0],
            ..env0
        },
    )[0];
    let want = g.eval(
        &[e0, e1],
        &Env {
            locals: &[v0, v1],
            ..env0
        },
    );
    assert_eq!(out[0].1.to_bits(), want[0].to_bits());
    assert_eq!(out[1].1.to_bits(), want[1].to_bits());
}

#[test]
fn temporaries_avoid_local_names() {
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let s = g.sin(x);
    let e = g.mul(s, s);
    let e = g.add(e, s);
    let names = vec![Ident::new("t0", Span::call_site())];
    let c = g.constant(1.0);
    let block = emit_locals(
        &g,
        &[(names[0].clone(), c)],
        &[Assignment {
            target: target(0),
            value: e,
        }],
        &TestNaming { locals: names },
    );
    let text = pretty(&block);
    assert!(text.contains("let t_0 ="), "{text}");
}

/// Expressions over every operation, plus their Jacobian entries.
fn model(g: &mut ExprGraph) -> Vec<Expr> {
    let id = g.add_table(mu_table());
    let x: Vec<Expr> = (0..3).map(|i| g.symbol(Symbol::State(i))).collect();
    let p: Vec<Expr> = (0..2).map(|i| g.symbol(Symbol::Param(i))).collect();
    let u = g.symbol(Symbol::Input(0));
    let t = g.symbol(Symbol::Time);
    let one = g.constant(1.0);
    let mut rhs = Vec::new();
    // LuGre: ż = w − σ0·|w|/μ(|w|)·z
    let aw = g.abs(x[0]);
    let mu = g.table(id, aw);
    let num = g.mul(p[0], aw);
    let q = g.div(num, mu);
    let qz = g.mul(q, x[1]);
    rhs.push(g.sub(x[0], qz));
    // Friction torque with max/min/sign/step, powers and a quotient.
    let s = g.sign(x[0]);
    let st = g.step(x[2]);
    let mx = g.max(x[2], one);
    let c05 = g.constant(-0.5);
    let mn = g.min(x[1], c05);
    let sq = g.powi(x[2], 2);
    let cube = g.powi(x[0], -3);
    let s1 = g.sum(&[sq, one]);
    let frac = g.div(mx, s1);
    let prod = g.product(&[s, st, frac, p[1]]);
    let c3 = g.scale(-3.25, cube);
    rhs.push(g.sum(&[prod, mn, c3, u]));
    // Transcendentals.
    let xt = g.mul(x[2], t);
    let e = g.exp(xt);
    let l = g.add(sq, one);
    let l = g.ln(l);
    let th = g.tanh(x[1]);
    let at = g.atan(x[0]);
    let sn = g.sin(t);
    let cs = g.cos(x[2]);
    let r = g.sqrt(l);
    let a = g.product(&[e, th]);
    let b = g.product(&[at, sn, cs]);
    let nb = g.neg(b);
    let d1 = g.table_d1(id, aw);
    let d2 = g.table_d2(id, aw);
    let d12 = g.mul(d1, d2);
    rhs.push(g.sum(&[a, nb, r, d12]));
    // Denominators of parameters (reciprocals) and a node whose negation
    // is evaluated too (b, beside −b above).
    let q1 = g.div(x[1], p[1]);
    let p01 = g.mul(p[0], p[1]);
    let q2 = g.div(x[2], p01);
    let p0sq = g.powi(p[0], 2);
    let q3 = g.div(t, p0sq);
    rhs.push(g.sum(&[q1, q2, q3, b]));
    let mut roots = rhs.clone();
    for &f in &rhs {
        for i in 0..3 {
            let d = g.diff(f, Symbol::State(i));
            roots.push(d);
        }
    }
    roots
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn emitted_code_computes_the_interpreters_bits(
        x0 in -600.0f64..600.0,
        x1 in -2.0f64..2.0,
        x2 in -3.0f64..3.0,
        p0 in 1e3f64..1e4,
        p1 in 0.1f64..10.0,
        u in -1.0f64..1.0,
        t in 0.0f64..5.0,
    ) {
        prop_assume!(x0.abs() > 1e-6);
        let mut g = ExprGraph::new();
        let roots = model(&mut g);
        let assignments: Vec<Assignment> = roots
            .iter()
            .enumerate()
            .map(|(i, &value)| Assignment { target: target(i), value })
            .collect();
        let block = emit_block(&g, &assignments, &naming());
        prop_assert!(!has_dot(&block));
        let states = [x0, x1, x2];
        let params = [p0, p1];
        let out = run(&block, g.tables(), &states, &params, &[u], t);
        let env = Env { states: &states, params: &params, inputs: &[u], time: t, locals: &[] };
        let want = g.eval(&roots, &env);
        prop_assert_eq!(out.len(), want.len());
        for (i, ((name, got), w)) in out.iter().zip(&want).enumerate() {
            prop_assert_eq!(name, &target(i).to_string());
            prop_assert_eq!(got.to_bits(), w.to_bits(), "{}: emitted {} vs interpreted {}", name, got, w);
        }
        // Without CSE, expression by expression, the same bits.
        for (i, &r) in roots.iter().enumerate() {
            let e = emit_expr(&g, r, &naming());
            let one = run(&quote! { dx[0] = #e; }, g.tables(), &states, &params, &[u], t);
            prop_assert_eq!(one[0].1.to_bits(), want[i].to_bits());
        }
    }
}

#[test]
fn the_model_block_is_readable() {
    let mut g = ExprGraph::new();
    let roots = model(&mut g);
    let assignments: Vec<Assignment> = roots
        .iter()
        .enumerate()
        .map(|(i, &value)| Assignment {
            target: target(i),
            value,
        })
        .collect();
    let block = emit_block(&g, &assignments, &naming());
    let code = pretty(&block);
    // Printed for inspection with `--nocapture`.
    println!("{code}");
    assert!(code.contains("let t0"));
    assert!(!code.contains("+ -"), "{code}");
    assert!(!code.contains("* 1.0"), "{code}");
    assert!(!code.contains("(-1.0) *"), "{code}");
}

/// Text of `dx[i] = …` lines and `let` lines of a block, trimmed.
fn lines(ts: &TokenStream) -> Vec<String> {
    pretty(ts)
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty() && l != "fn f() {" && l != "}")
        .collect()
}

#[test]
fn denominators_of_parameters_become_reciprocals_computed_once_per_block() {
    let mut g = ExprGraph::new();
    let x: Vec<Expr> = (0..3).map(|i| g.symbol(Symbol::State(i))).collect();
    let (j, l) = (g.symbol(Symbol::Param(0)), g.symbol(Symbol::Param(1)));
    let jl = g.mul(j, l);
    let two = g.constant(2.0);
    let values = [
        g.div(x[0], j),
        g.div(x[1], j),
        g.div(x[0], jl),
        g.div(x[2], jl),
        g.div(two, j),
        g.div(x[2], l),    // the only division by l alone
        g.div(x[0], x[1]), // a state in the denominator: a division
    ];
    let assignments: Vec<Assignment> = values
        .iter()
        .enumerate()
        .map(|(i, &value)| Assignment {
            target: target(i),
            value,
        })
        .collect();
    let block = emit_block(&g, &assignments, &naming());
    let got = lines(&block);
    let want = [
        "let r_p_0 = 1.0 / p[0];",
        "let r_p_0_p_1 = 1.0 / (p[0] * p[1]);",
        "dx[0] = x[0] * r_p_0;",
        "dx[1] = x[1] * r_p_0;",
        "dx[2] = x[0] * r_p_0_p_1;",
        "dx[3] = x[2] * r_p_0_p_1;",
        "dx[4] = 2.0 * r_p_0;",
        "dx[5] = x[2] * (1.0 / p[1]);",
        "dx[6] = x[0] / x[1];",
    ];
    assert_eq!(got, want);

    // The values: multiplications by the reciprocals, written out by hand,
    // bit for bit — from the emitted code and from the interpreter.
    let (xs, ps) = ([0.3, -7.0, 1.0 / 3.0], [0.7, 49.0]);
    let r0 = 1.0 / ps[0];
    let r01 = 1.0 / (ps[0] * ps[1]);
    let expected = [
        xs[0] * r0,
        xs[1] * r0,
        xs[0] * r01,
        xs[2] * r01,
        2.0 * r0,
        xs[2] * (1.0 / ps[1]),
        xs[0] / xs[1],
    ];
    let out = run(&block, &[], &xs, &ps, &[], 0.0);
    let env = Env {
        states: &xs,
        params: &ps,
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    let interpreted = g.eval(&values, &env);
    for (i, &e) in expected.iter().enumerate() {
        assert_eq!(out[i].1.to_bits(), e.to_bits(), "dx[{i}]");
        assert_eq!(interpreted[i].to_bits(), e.to_bits(), "interpreted dx[{i}]");
    }
    // At least one of them differs from the plain division in the last bit
    // (the reason the snapshots changed), and by no more than that.
    let plain = [
        xs[0] / ps[0],
        xs[1] / ps[0],
        xs[0] / (ps[0] * ps[1]),
        xs[2] / (ps[0] * ps[1]),
        2.0 / ps[0],
        xs[2] / ps[1],
        xs[0] / xs[1],
    ];
    assert!(expected.iter().zip(&plain).any(|(a, b)| a != b));
    for (a, b) in expected.iter().zip(&plain) {
        assert!(
            (a - b).abs() <= 2.0 * f64::EPSILON * b.abs(),
            "{a:e} vs {b:e}"
        );
    }
}

#[test]
fn a_reciprocal_is_the_same_value_in_every_block_and_without_cse() {
    // x/J alone (one use: written `x * (1.0 / J)`), in a block where 1/J is
    // shared, and the node 1/J itself: all the same bits.
    let mut g = ExprGraph::new();
    let (x, y) = (g.symbol(Symbol::State(0)), g.symbol(Symbol::State(1)));
    let j = g.symbol(Symbol::Param(0));
    let q = g.div(x, j);
    let w = g.div(y, j);
    let inv = g.powi(j, -1);
    let minus_inv = g.neg(inv);
    let alone = emit_block(
        &g,
        &[Assignment {
            target: target(0),
            value: q,
        }],
        &naming(),
    );
    assert_eq!(lines(&alone), ["dx[0] = x[0] * (1.0 / p[0]);"]);
    let shared = emit_block(
        &g,
        &[q, w, inv, minus_inv]
            .iter()
            .enumerate()
            .map(|(i, &value)| Assignment {
                target: target(i),
                value,
            })
            .collect::<Vec<_>>(),
        &naming(),
    );
    assert_eq!(
        lines(&shared),
        [
            "let r_p_0 = 1.0 / p[0];",
            "dx[0] = x[0] * r_p_0;",
            "dx[1] = x[1] * r_p_0;",
            "dx[2] = r_p_0;",
            "dx[3] = -r_p_0;",
        ]
    );
    assert_eq!(
        emit_expr(&g, minus_inv, &naming()).to_string(),
        "- (1.0 / p [0])"
    );
    let (xs, ps) = ([0.1, 0.2], [3.0]);
    let a = run(&alone, &[], &xs, &ps, &[], 0.0);
    let b = run(&shared, &[], &xs, &ps, &[], 0.0);
    let bare = emit_expr(&g, q, &naming());
    let c = run(&quote! { dx[0] = #bare; }, &[], &xs, &ps, &[], 0.0);
    assert_eq!(a[0].1.to_bits(), b[0].1.to_bits());
    assert_eq!(a[0].1.to_bits(), c[0].1.to_bits());
    assert_eq!(b[2].1.to_bits(), (1.0f64 / 3.0).to_bits());
    assert_eq!(b[3].1.to_bits(), (-1.0f64 / 3.0).to_bits());
    let env = Env {
        states: &xs,
        params: &ps,
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    assert_eq!(
        g.eval(&[minus_inv], &env)[0].to_bits(),
        (-1.0f64 / 3.0).to_bits()
    );
}

#[test]
fn a_reciprocal_avoids_names_in_scope() {
    let mut g = ExprGraph::new();
    let x = g.symbol(Symbol::State(0));
    let j = g.symbol(Symbol::Param(0));
    let local = g.symbol(Symbol::Local(0));
    let q = g.div(x, j);
    let e = g.mul(local, j);
    let w = g.div(e, j);
    let names = vec![Ident::new("r_p_0", Span::call_site())];
    let c = g.constant(1.5);
    let block = emit_locals(
        &g,
        &[(names[0].clone(), c)],
        &[
            Assignment {
                target: target(0),
                value: q,
            },
            Assignment {
                target: target(1),
                value: w,
            },
        ],
        &TestNaming { locals: names },
    );
    assert_eq!(
        lines(&block),
        [
            "let r_p_0_ = 1.0 / p[0];",
            "let r_p_0 = 1.5;",
            "dx[0] = x[0] * r_p_0_;",
            "dx[1] = p[0] * r_p_0 * r_p_0_;",
        ]
    );
}

#[test]
fn a_negation_shares_the_temporary_of_its_node() {
    let mut g = ExprGraph::new();
    let x: Vec<Expr> = (0..4).map(|i| g.symbol(Symbol::State(i))).collect();
    let s = g.sin(x[0]);
    // e = x1·x2·sin(x0) and 2.5·e, each with its negation.
    let e = g.product(&[s, x[1], x[2]]);
    let ne = g.neg(e);
    let e25 = g.scale(2.5, e);
    let ne25 = g.scale(-2.5, e);
    let diff = g.sub(x[3], e); // x3 − e: the negation as a term of a sum
    let values = [e, ne, diff, ne25, e25];
    let assignments: Vec<Assignment> = values
        .iter()
        .enumerate()
        .map(|(i, &value)| Assignment {
            target: target(i),
            value,
        })
        .collect();
    let block = emit_block(&g, &assignments, &naming());
    assert_eq!(
        lines(&block),
        [
            "let t0 = ::orrery_runtime::math::sin(x[0]);",
            "let t1 = x[1] * x[2] * t0;",
            "dx[0] = t1;",
            "dx[1] = -t1;",
            "dx[2] = x[3] - t1;",
            "let t2 = 2.5 * x[1] * x[2] * t0;",
            "dx[3] = -t2;",
            "dx[4] = t2;",
        ]
    );
    // Without sharing each negation is a product of its own; with it, the
    // interpreter spends one instruction on each (a sign flip, or the
    // subtraction in the sum).
    let together = g.tape(&values).len();
    let positive = g.tape(&[e, e25]).len();
    assert_eq!(together, positive + 3);

    // The bits: the negations are exact, so the same as the products
    // computed directly (in Rust, independently), emitted and interpreted.
    let xs = [0.7, -1.3, 2.9, 0.1];
    // (Products in canonical order: states, then compound factors.)
    let sin = orrery_runtime::math::sin(xs[0]);
    let direct_e = xs[1] * xs[2] * sin;
    let expected = [
        direct_e,
        -xs[1] * xs[2] * sin,
        xs[3] - direct_e,
        -2.5 * xs[1] * xs[2] * sin,
        2.5 * xs[1] * xs[2] * sin,
    ];
    let out = run(&block, &[], &xs, &[], &[], 0.0);
    let env = Env {
        states: &xs,
        params: &[],
        inputs: &[],
        time: 0.0,
        locals: &[],
    };
    let interpreted = g.eval(&values, &env);
    for (i, &w) in expected.iter().enumerate() {
        assert_eq!(out[i].1.to_bits(), w.to_bits(), "dx[{i}]");
        assert_eq!(interpreted[i].to_bits(), w.to_bits(), "interpreted dx[{i}]");
    }
}
