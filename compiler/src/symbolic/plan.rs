//! Evaluation decisions the code generator ([`emit`](super::emit)) and the
//! interpreter ([`Tape`](super::Tape)) share, so that both perform the same
//! operations: which denominators become reciprocals, and which nodes are
//! the negation of another.
//!
//! Both decisions are properties of a node alone, never of the block it is
//! emitted in, so a node has the same value (the same bits) in every
//! function that evaluates it — rhs, Jacobian, outputs, or a fused function
//! of several — and in [`emit_expr`](super::emit_expr) without CSE.
//!
//! # Reciprocals of parameters
//!
//! A product whose denominator depends on parameters (and constants) only,
//! `a / (J₁·J₂)`, is evaluated as `a · r` with `r = 1 / (J₁·J₂)`; `r` is a
//! value of its own, shared by every product with that denominator (and by
//! the nodes `1/J` and `1/(J₁·J₂)` themselves). A block that uses `r` more
//! than once computes it once per call, at its top. That trades a division
//! (≈ 4–13 cycles, not pipelined on most cores) for a multiplication, at
//! the cost of one rounding: `a · (1/J)` may differ from `a / J` in the
//! last bit.
//!
//! Where `r` lives. In generated code
//! ([`emit_locals_cached`](super::emit_locals_cached)) every such `r` is a
//! field of the model's `Reciprocals`, computed when the parameters change
//! and read by every function, so no generated function divides by a
//! parameter. The model's parameters are private for that reason: a public
//! field assigned directly would leave the cache stale, silently (see
//! [`codegen`](crate::codegen)). Without a cache
//! ([`emit_locals`](super::emit_locals), and the interpreter, whose
//! register file `set_param` writes) `r` is computed at the top of each
//! call. The value is the same `1.0 / …` either way, so the bits are too.
//!
//! # Negations
//!
//! The canonical form has no negation node: `−e` is `(−1)·e`, and `−c·f₁·f₂`
//! is a product of its own beside `c·f₁·f₂`. When both a node `P` (positive
//! coefficient) and its negation `N` (the same factors, the coefficient
//! negated) are evaluated, `N` is computed as `−P`: round-to-nearest is
//! symmetric, so `((−c·f₁)·f₂)/d = −(((c·f₁)·f₂)/d)` bit for bit and the
//! negation costs a sign flip instead of the product. (NaNs aside, whose
//! sign bit neither side promises.)

use super::graph::MulParts;
use super::{Expr, ExprGraph, Node, Symbol};
use std::collections::{HashMap, HashSet};

/// The denominator of a reciprocal: bases with their positive exponents,
/// in the product's canonical order (so equal denominators compare equal).
pub(crate) type Den = Vec<(Expr, u32)>;

/// Whether a product's denominator is evaluated through its reciprocal:
/// it is non-empty and every base depends on parameters only.
pub(crate) fn reciprocal_den(g: &ExprGraph, p: &MulParts) -> bool {
    !p.den.is_empty() && p.den.iter().all(|&(b, _)| g.is_param_only(b))
}

/// If `e` *is* a reciprocal of parameters — `1/b` (a power −1 of a
/// parameter-only base) or a product of such inverse powers with neither
/// coefficient nor numerator — its denominator.
pub(crate) fn as_reciprocal(g: &ExprGraph, e: Expr) -> Option<Den> {
    match g.node(e) {
        Node::Powi(b, -1) if g.is_param_only(*b) => Some(vec![(*b, 1)]),
        Node::Mul(fs) => {
            let p = g.mul_parts(fs);
            (p.coef.is_none() && p.num.is_empty() && reciprocal_den(g, &p)).then_some(p.den)
        }
        _ => None,
    }
}

/// Nodes never worth a temporary (written out at each use): constants,
/// symbols, `c·symbol`.
pub(crate) fn cheap(g: &ExprGraph, e: Expr) -> bool {
    match g.node(e) {
        Node::Const(_) | Node::Symbol(_) => true,
        Node::Mul(fs) => {
            fs.len() == 2 && g.as_const(fs[0]).is_some() && g.as_symbol(fs[1]).is_some()
        }
        _ => false,
    }
}

/// The operands a node's evaluation reads: a product's denominator is
/// evaluated from the bases of its negative powers (the power nodes are
/// not operands); a local `i < locals.len()` reads its definition.
pub(crate) fn operands(g: &ExprGraph, locals: &[Expr], e: Expr, out: &mut Vec<Expr>) {
    match g.node(e) {
        Node::Mul(fs) => out.extend(fs.iter().map(|&f| match g.node(f) {
            Node::Powi(b, k) if *k < 0 => *b,
            _ => f,
        })),
        Node::Symbol(Symbol::Local(i)) if *i < locals.len() => out.push(locals[*i]),
        n => out.extend_from_slice(n.children()),
    }
}

/// Among the nodes evaluated for `roots` (following [`operands`]), every
/// negation `N` whose positive counterpart `P` is evaluated too, as
/// `N → P` (see the module docs). Cheap nodes are left out: they are
/// written out at each use anyway.
pub(crate) fn negations(g: &ExprGraph, locals: &[Expr], roots: &[Expr]) -> HashMap<Expr, Expr> {
    let mut seen: HashSet<Expr> = HashSet::new();
    let mut stack: Vec<Expr> = roots.to_vec();
    let mut kids = Vec::new();
    // (|coefficient| bits, factors) → (positive member, negative member).
    type Class = (Option<Expr>, Option<Expr>);
    let mut classes: HashMap<(u64, Vec<Expr>), Class> = HashMap::new();
    while let Some(e) = stack.pop() {
        if !seen.insert(e) {
            continue;
        }
        kids.clear();
        operands(g, locals, e, &mut kids);
        stack.extend(kids.iter().copied().filter(|k| !seen.contains(k)));
        if cheap(g, e) {
            continue;
        }
        let (c, rest): (f64, Vec<Expr>) = match g.node(e) {
            Node::Mul(fs) => match g.as_const(fs[0]) {
                Some(c) => (c, fs[1..].to_vec()),
                None => (1.0, fs.to_vec()),
            },
            _ => (1.0, vec![e]),
        };
        if c.is_nan() {
            continue;
        }
        let class = classes.entry((c.abs().to_bits(), rest)).or_default();
        if c < 0.0 {
            class.1 = Some(e);
        } else {
            class.0 = Some(e);
        }
    }
    classes
        .into_values()
        .filter_map(|c| match c {
            (Some(p), Some(n)) => Some((n, p)),
            _ => None,
        })
        .collect()
}
