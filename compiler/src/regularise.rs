//! An opt-in smoothing of the model's three kinks, for large fixed steps.
//!
//! The paper's equations have three non-smooth functions:
//!
//! * |ω_slip| in the LuGre bristle equation of every shift element,
//!   ż = ω_slip − σ0·|ω_slip|/μ_fs(|ω_slip|)·z;
//! * the booster's clamp force F_N = max(p·A_p − F_spr, 0);
//! * the tire slip's denominator max(|v|, v_min).
//!
//! An adaptive integrator resolves them by taking tiny steps at each kink.
//! A fixed-step Rosenbrock method cannot: it linearises once per step, and a
//! step that straddles the kink of |ω_slip| at a clutch's lock-up (where the
//! slip of a sticking element oscillates around zero on the time scale of
//! the bristle spring, tens of µs) uses the Jacobian of the wrong branch, so
//! the stiff bristle mode is amplified instead of damped. This pass replaces
//! each kink by a smooth function of a small width, *in the DAG before it
//! is differentiated*, so the Jacobian stays the exact derivative of the
//! equations that are integrated:
//!
//! * |s| → √(s² + ε_s²) (in the bristle rate and in μ_fs's argument): the
//!   friction characteristic of the sliding clutch changes by a relative
//!   ε_s²/(2 s²), and a sticking clutch creeps at a slip of at most about
//!   ε_s instead of exactly zero;
//! * max(x, 0) → (x + √(x² + ε_F²))/2 for the clamp force: off by ε_F/2 at
//!   the kiss point, by ε_F²/(4|x|) away from it;
//! * max(|v|, v_min) → (|v| + v_min + √((|v| − v_min)² + ε_v²))/2: off by
//!   ε_v/2 at |v| = v_min (the remaining kink of |v| at v = 0 is hidden under
//!   the maximum: its derivative jump is ≈ ε_v²/(4 v_min²)).
//!
//! The widths become model parameters (`eps_slip`, `eps_clamp`,
//! `eps_speed`), so the generated `Params` holds them and a user can change
//! them at run time; their defaults are [`Regularisation::default`]. The
//! equation structure (LuGre clutches, the invariant system (2)) is the
//! paper's; only the three functions are smoothed.
//!
//! **Opt-in.** [`crate::compile_str`] and [`crate::generate_file`] never call
//! this: the shipped `models/` and the paper's adaptive results are the
//! exact model. The firmware crate (`firmware/build.rs`) generates its
//! model through [`generate_file`] here.

use crate::codegen::{self, CodegenOptions};
use crate::equations::{Equations, ParamVar, Section};
use crate::symbolic::{Expr, ExprGraph, Func, Node, Symbol};
use crate::{Compiled, compile_str, equations};
use std::collections::HashMap;

/// The widths of the smoothing (0 leaves that kink exact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Regularisation {
    /// ε_s of |ω_slip| → √(ω_slip² + ε_s²), rad/s.
    pub slip: f64,
    /// ε_F of max(p·A_p − F_spr, 0), N.
    pub clamp: f64,
    /// ε_v of the tire slip's max(|v|, v_min), m/s.
    pub speed: f64,
}

impl Default for Regularisation {
    /// The firmware's widths (see `BENCHMARKS.md`, "Firmware"): small enough
    /// that the adaptive take-off, shift and full-throttle runs change by
    /// less than the firmware's accuracy targets, large enough that
    /// fixed 1 ms Rodas4 steps pass every lock-up.
    fn default() -> Self {
        Regularisation {
            slip: 1e-4,
            clamp: 10.0,
            speed: 0.05,
        }
    }
}

/// How many kinks [`regularise`] replaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Applied {
    /// |ω_slip| occurrences (two per shift element: the bristle rate and
    /// μ_fs's argument share one node).
    pub slip: usize,
    /// Clamp-force maxima (one per shift element).
    pub clamp: usize,
    /// Tire-slip denominators (one per wheel).
    pub speed: usize,
}

/// Replaces the kinks of `eq`'s locals by their smooth forms (see the module
/// docs) and adds the widths as parameters. Call before
/// [`Equations::expand`], so the Jacobian is derived from the smoothed
/// equations. Each width that is zero leaves its kink as it is.
pub fn regularise(eq: &mut Equations, r: &Regularisation) -> Applied {
    let mut applied = Applied::default();
    let width = |eq: &mut Equations, name: &str, value: f64, unit: &'static str, doc: &str| {
        if value == 0.0 {
            return None;
        }
        let i = eq.params.len();
        eq.params.push(ParamVar {
            name: name.to_string(),
            default: value,
            unit,
            doc: doc.to_string(),
        });
        Some(eq.graph.symbol(Symbol::Param(i)))
    };
    let eps_slip = width(
        eq,
        "eps_slip",
        r.slip,
        "rad/s",
        "regularisation width of |ω_slip| (√(ω_slip² + ε²))",
    );
    let eps_clamp = width(
        eq,
        "eps_clamp",
        r.clamp,
        "N",
        "regularisation width of the clamp force's max(·, 0)",
    );
    let eps_speed = width(
        eq,
        "eps_speed",
        r.speed,
        "m/s",
        "regularisation width of the tire slip's max(|v|, v_min)",
    );
    for li in 0..eq.locals.len() {
        let (expr, section) = (eq.locals[li].expr, eq.locals[li].section);
        let new = match section {
            Section::Friction => rewrite(&mut eq.graph, expr, &mut |g, node, kids| match node {
                Node::Func(Func::Abs, _) => eps_slip.map(|eps| {
                    applied.slip += 1;
                    smooth_abs(g, kids[0], eps)
                }),
                Node::Max(_) => {
                    let zero = |g: &ExprGraph, e: Expr| g.is_zero(e);
                    let x = match (zero(g, kids[0]), zero(g, kids[1])) {
                        (false, true) => kids[0],
                        (true, false) => kids[1],
                        _ => return None,
                    };
                    eps_clamp.map(|eps| {
                        applied.clamp += 1;
                        smooth_max(g, x, None, eps)
                    })
                }
                _ => None,
            }),
            Section::LoadSide => rewrite(&mut eq.graph, expr, &mut |g, node, kids| match node {
                // max(|v|, v_min) of a tire slip (drag's v·|v| is C¹ and stays).
                Node::Max(_) if matches!(g.node(kids[0]), Node::Func(Func::Abs, _)) => eps_speed
                    .map(|eps| {
                        applied.speed += 1;
                        smooth_max(g, kids[0], Some(kids[1]), eps)
                    }),
                _ => None,
            }),
            _ => expr,
        };
        eq.locals[li].expr = new;
    }
    applied
}

/// √(x² + ε²).
fn smooth_abs(g: &mut ExprGraph, x: Expr, eps: Expr) -> Expr {
    let x2 = g.powi(x, 2);
    let e2 = g.powi(eps, 2);
    let s = g.add(x2, e2);
    g.sqrt(s)
}

/// (a + b + √((a − b)² + ε²))/2, b = 0 if `None`.
fn smooth_max(g: &mut ExprGraph, a: Expr, b: Option<Expr>, eps: Expr) -> Expr {
    let (sum, diff) = match b {
        Some(b) => (g.add(a, b), g.sub(a, b)),
        None => (a, a),
    };
    let root = smooth_abs(g, diff, eps);
    let s = g.add(sum, root);
    g.scale(0.5, s)
}

/// A rewrite rule for [`rewrite`]: the graph, the original node, its
/// rewritten children; `Some(replacement)` or `None` to keep the node.
pub type Rule<'a> = dyn FnMut(&mut ExprGraph, &Node, &[Expr]) -> Option<Expr> + 'a;

/// Rebuilds `e` bottom-up: every node is first rebuilt with its rewritten
/// children (through the smart constructors, so the result is canonical),
/// then offered to `f` with the original node and the new children; `f`
/// returns `Some(replacement)` or `None` to keep the rebuilt node.
pub fn rewrite(g: &mut ExprGraph, e: Expr, f: &mut Rule<'_>) -> Expr {
    let order = g.reachable(&[e]);
    let mut map: HashMap<Expr, Expr> = HashMap::with_capacity(order.len());
    for n in order {
        let node = g.node(n).clone();
        let kids: Vec<Expr> = node.children().iter().map(|c| map[c]).collect();
        let new = match f(g, &node, &kids) {
            Some(r) => r,
            None if kids.iter().eq(node.children()) => n,
            None => rebuild(g, &node, &kids),
        };
        map.insert(n, new);
    }
    map[&e]
}

/// `node` with children `kids`, through the smart constructors.
fn rebuild(g: &mut ExprGraph, node: &Node, kids: &[Expr]) -> Expr {
    match node {
        Node::Const(_) | Node::Symbol(_) => unreachable!("leaves have no children to rewrite"),
        Node::Add(_) => g.sum(kids),
        Node::Mul(_) => g.product(kids),
        Node::Powi(_, n) => g.powi(kids[0], *n),
        Node::Func(f, _) => g.func(*f, kids[0]),
        Node::Min(_) => g.min(kids[0], kids[1]),
        Node::Max(_) => g.max(kids[0], kids[1]),
        Node::Table(t, _) => g.table(*t, kids[0]),
        Node::TableD1(t, _) => g.table_d1(*t, kids[0]),
        Node::TableD2(t, _) => g.table_d2(*t, kids[0]),
    }
}

/// A model compiled from `.gear` source and regularised, with its
/// energy-audit variant (also regularised) if `audit`.
pub fn compile_regularised(
    source: &str,
    r: &Regularisation,
    audit: bool,
) -> Result<(Compiled, Option<Compiled>), crate::Diagnostics> {
    let base = compile_str(source)?;
    let finish = |mut equations: Equations, base: &Compiled| {
        regularise(&mut equations, r);
        let expanded = equations.expand();
        let mut docs = base.docs.clone();
        docs.push(String::new());
        docs.push(format!(
            "Regularised for fixed steps (`orrery_compiler::regularise`): |ω_slip| → \
             √(ω_slip² + ε²) with ε = {} rad/s, the clamp force's max(·, 0) with ε = {} N \
             and the tire slip's max(|v|, v_min) with ε = {} m/s smoothed.",
            r.slip, r.clamp, r.speed
        ));
        Compiled {
            source: base.source.clone(),
            docs,
            topology: base.topology.clone(),
            equations,
            expanded,
        }
    };
    let audited = audit.then(|| finish(equations::derive_audited(&base.topology), &base));
    let model = finish(equations::derive(&base.topology), &base);
    Ok((model, audited))
}

/// [`crate::generate_file`] for the regularised model (and its audit
/// variant if `audit`).
pub fn generate_file(
    source: &str,
    file_name: &str,
    opts: &CodegenOptions,
    audit: bool,
    r: &Regularisation,
) -> Result<String, String> {
    let (model, audited) =
        compile_regularised(source, r, audit).map_err(|d| d.render(file_name, source))?;
    let mut tokens = model.generate(opts);
    if let Some(a) = audited {
        tokens.extend(a.generate(opts));
    }
    codegen::format_file(&tokens, file_name)
        .map_err(|e| format!("{file_name}: internal error: generated code does not parse: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use orrery_runtime::Model;

    const SOURCE: &str = include_str!("../../models/nine_speed.gear");

    #[test]
    fn every_kink_of_the_nine_speed_model_is_replaced() {
        let base = compile_str(SOURCE).expect("the model compiles");
        let mut eq = equations::derive(&base.topology);
        let applied = regularise(&mut eq, &Regularisation::default());
        // One |slip| and one clamp force per shift element, one tire slip
        // per wheel.
        assert_eq!(
            applied,
            Applied {
                slip: 6,
                clamp: 6,
                speed: 2
            }
        );
        // What remains: drag's v·|v| (C¹) only.
        let ex = eq.expand();
        let mut abs = 0;
        let mut maxes = 0;
        for n in eq.graph.reachable(&ex.rhs) {
            match eq.graph.node(n) {
                Node::Func(Func::Abs, _) => abs += 1,
                Node::Max(_) => maxes += 1,
                _ => {}
            }
        }
        assert_eq!(
            (abs, maxes),
            (1, 0),
            "one |v| (drag's, also under the tires' smooth max), no max"
        );
        for name in ["eps_slip", "eps_clamp", "eps_speed"] {
            assert!(eq.params.iter().any(|p| p.name == name), "{name}");
        }
    }

    #[test]
    fn a_zero_width_leaves_the_model_exact() {
        let base = compile_str(SOURCE).expect("the model compiles");
        let mut eq = equations::derive(&base.topology);
        let none = Regularisation {
            slip: 0.0,
            clamp: 0.0,
            speed: 0.0,
        };
        assert_eq!(regularise(&mut eq, &none), Applied::default());
        assert_eq!(eq.params.len(), base.equations.params.len());
    }

    /// The Jacobian is the derivative of the smoothed equations, also where
    /// the exact model has its kinks (every clutch at zero slip, a clamp
    /// force at the kiss point): central differences of the interpreted
    /// right-hand side agree with it.
    #[test]
    fn the_jacobian_is_exact_at_the_kinks() {
        let (model, _) =
            compile_regularised(SOURCE, &Regularisation::default(), false).expect("compiles");
        let it = crate::interpret::InterpretedModel::new(&model);
        let n = model.equations.states.len();
        let m = model.equations.inputs.len();
        let mut x = vec![0.0; n];
        let state = |name: &str| model.equations.state_index(name).expect(name);
        // The take-off state (kinematically consistent, so the stiff
        // gear-set torques are zero and the differences are not swamped by
        // round-off): FC2 and FC4 at zero slip, FC1's pressure at the kiss
        // point.
        x[state("omega_in")] = 100.0;
        x[state("omega_b2")] = 100.0 / (1.0 + 122.0 / 42.0);
        x[state("p_FC1")] = 1e5;
        x[state("p_FC2")] = 20e5;
        x[state("p_FC4")] = 20e5;
        x[state("z_FC2")] = 1e-5;
        x[state("v_vehicle")] = 0.5;
        let u = vec![0.5; m];
        let du = vec![0.0; m];
        let mut jac = vec![0.0; n * n];
        Model::jacobian(&it, 0.0, &x, &u, &du, &mut jac);
        let eval = |x: &[f64]| {
            let mut f = vec![0.0; n];
            Model::rhs(&it, 0.0, x, &u, &du, &mut f);
            f
        };
        for j in 0..n {
            // A difference step on the state's own scale.
            let typical = match model.equations.states[j].name.split('_').next() {
                Some("p") => 1e5,
                Some("z") => 1e-5,
                Some("theta") => 1e-3,
                _ => 1.0,
            };
            let d = 1e-7 * (x[j].abs() + typical);
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += d;
            xm[j] -= d;
            let (fp, fm) = (eval(&xp), eval(&xm));
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * d);
                let a = jac[i * n + j];
                let tol = 1e-5 * a.abs().max(fd.abs()) + 1e-6;
                assert!(
                    a.is_finite() && (a - fd).abs() <= tol.max(1e-4 * fd.abs()),
                    "∂f{i}/∂x{j}: analytic {a}, central difference {fd}"
                );
            }
        }
    }
}
