//! Symbolic core: a hash-consed expression DAG over `f64` with simplification
//! at construction, symbolic differentiation, an interpreter, an infix printer
//! and Rust code emission with common-subexpression elimination.
//!
//! # Model
//!
//! An [`ExprGraph`] owns every node; an [`Expr`] is a small copyable handle
//! into it. Nodes are built only through the graph's smart constructors
//! ([`ExprGraph::add`], [`ExprGraph::mul`], [`ExprGraph::sin`], …), which
//! simplify and then *intern* the result: structurally equal nodes get the
//! same [`Expr`], so equality of handles is structural equality of
//! (canonical) expressions, and building the same expression twice adds no
//! nodes. Children are always created before their parents, so a child's
//! handle is numerically smaller than its parent's; the traversals rely on
//! that (ascending handle order is a topological order).
//!
//! # Node set and canonical form
//!
//! See [`Node`]. There is no subtraction, negation or division node:
//!
//! * `a − b` is `Add[a, Mul[−1, b]]` and `−a` is `Mul[−1, a]`;
//! * `a / b` is `Mul[a, Powi(b, −1)]`: a product keeps factors with negative
//!   exponents, which the interpreter, the printer and the code generator all
//!   treat as a denominator (`a / b`) — evaluated as a division, except that
//!   a denominator of parameters only is evaluated as a multiplication by
//!   its reciprocal, computed once per evaluation (`plan.rs`).
//!
//! `Add` and `Mul` are n-ary and flat: no `Add` directly inside an `Add`,
//! no `Mul` inside a `Mul`, and a constant multiple of a sum inside a sum is
//! distributed (`a − (b + c)` becomes `a − b − c`).
//!
//! A sum holds at most one constant (last); every other term is
//! `coefficient · base` with distinct bases. Terms are ordered by their
//! base's handle, except that the first term with a positive coefficient is
//! moved to the front, so that sums read `a − b` rather than `−b + a`.
//!
//! A product holds at most one constant coefficient (first, never one) and
//! factors `base^n` with distinct `(base, sign of n)`, ordered parameters,
//! inputs, time, states, locals, then compound factors (by handle within
//! each group, so products read `c·θ`). Exponents of the same base and sign
//! are added (`x·x → x²`), but `x·x⁻¹` is *not* cancelled (that would change
//! the value at `x = 0`). `Powi` is distributed over products
//! (`(2·x·y)⁻¹ → 0.5·x⁻¹·y⁻¹`), so a power's base is never a product, a
//! constant or another power.
//!
//! # Evaluation order
//!
//! The interpreter ([`ExprGraph::eval`], [`Tape`]) and the generated code
//! evaluate every node with the same operations in the same order (sums left
//! to right in stored order; products as `((c·f₁)·f₂)… / (d₁·d₂…)`, or
//! `((c·f₁)·f₂)… · r` with `r = 1 / (d₁·d₂…)` for a denominator of
//! parameters; a node whose negation is evaluated too computed once and the
//! negation as its sign flip, which rounds identically; powers via
//! [`orrery_runtime::math::powi`] or the multiplications it performs), and
//! call the same [`orrery_runtime::math`] functions, so interpreted and
//! compiled models agree bit for bit.
//!
//! # Example
//!
//! ```
//! use orrery_compiler::symbolic::{Env, ExprGraph, Symbol};
//!
//! let mut g = ExprGraph::new();
//! let (c, theta) = (g.symbol(Symbol::Param(0)), g.symbol(Symbol::State(0)));
//! let (d, dw) = (g.symbol(Symbol::Param(1)), g.symbol(Symbol::State(1)));
//! let spring = g.mul(c, theta);
//! let damper = g.mul(d, dw);
//! let torque = g.add(spring, damper);
//! assert_eq!(torque, g.add(damper, spring)); // hash-consed, canonical order
//!
//! let names = |s: Symbol| match s {
//!     Symbol::Param(0) => "c".to_string(),
//!     Symbol::Param(_) => "d".to_string(),
//!     Symbol::State(0) => "θ".to_string(),
//!     _ => "Δω".to_string(),
//! };
//! assert_eq!(g.display(torque, &names), "c·θ + d·Δω");
//! assert_eq!(g.diff(torque, Symbol::State(0)), c);
//!
//! let env = Env { states: &[0.1, 2.0], params: &[1e4, 5.0], inputs: &[], time: 0.0, locals: &[] };
//! assert_eq!(g.eval(&[torque], &env), vec![1e4 * 0.1 + 5.0 * 2.0]);
//! ```
//!
//! # Locals
//!
//! [`Symbol::Local`] stands for a named intermediate quantity (a local `let`
//! in the generated code). Every symbol, locals included, is an independent
//! variable to [`ExprGraph::diff`]: differentiating an expression that still
//! contains `Local(i)` treats that local as a constant with respect to
//! everything but itself. To differentiate through a local, first inline its
//! definition with [`ExprGraph::substitute`].

mod diff;
mod display;
mod emit;
mod eval;
mod graph;
mod plan;
mod simplify;

pub use emit::{
    Assignment, Naming, ReciprocalCache, emit_block, emit_expr, emit_locals, emit_locals_cached,
};
pub use eval::{Env, Layout, Tape};
pub use graph::ExprGraph;

/// Handle to a node of an [`ExprGraph`]. Cheap to copy; only meaningful for
/// the graph that created it. Two handles from the same graph are equal iff
/// the (canonical) expressions are structurally equal.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Expr(u32);

impl Expr {
    /// Position of the node in its graph (creation order: children come
    /// before their parents).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A leaf variable of an expression.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Symbol {
    /// State `x[i]`.
    State(usize),
    /// Parameter `i`.
    Param(usize),
    /// Input `u[i]`.
    Input(usize),
    /// Time `t`.
    Time,
    /// Named intermediate quantity `i` (see the module docs on locals).
    Local(usize),
}

/// Index of a [`Table`] registered with [`ExprGraph::add_table`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct TableId(pub usize);

/// A measured curve y(x), interpolated by a monotone piecewise cubic (PCHIP,
/// [`orrery_runtime::math::pchip`]) and held constant outside `[xs[0], xs[n−1]]`.
#[derive(Clone, PartialEq, Debug)]
pub struct Table {
    /// Name used in listings (`mu_paper_steel`).
    pub name: String,
    /// Knots, strictly increasing.
    pub xs: Vec<f64>,
    /// Values at the knots.
    pub ys: Vec<f64>,
    /// Hermite slopes at the knots, from [`orrery_runtime::math::pchip_slopes`].
    pub slopes: Vec<f64>,
}

impl Table {
    /// A table through the points `(xs[i], ys[i])`, with its PCHIP slopes.
    ///
    /// # Panics
    ///
    /// If `xs` and `ys` differ in length, or `xs` is not strictly increasing
    /// (the checker reports both as diagnostics before tables get here).
    pub fn new(name: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>) -> Self {
        assert_eq!(xs.len(), ys.len(), "table xs and ys differ in length");
        assert!(
            xs.windows(2).all(|w| w[0] < w[1]),
            "table xs must be strictly increasing"
        );
        let mut slopes = vec![0.0; xs.len()];
        orrery_runtime::math::pchip_slopes(&xs, &ys, &mut slopes);
        Table {
            name: name.into(),
            xs,
            ys,
            slopes,
        }
    }
}

/// Unary functions (see [`Node::Func`]); all evaluate through
/// [`orrery_runtime::math`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    /// |x|.
    Abs,
    /// −1, 0 or +1.
    Sign,
    /// Heaviside step: 1 if x > 0, else 0.
    Step,
    /// √x.
    Sqrt,
    /// eˣ.
    Exp,
    /// Natural logarithm.
    Ln,
    /// Hyperbolic tangent.
    Tanh,
    /// Arc tangent.
    Atan,
    /// Sine.
    Sin,
    /// Cosine.
    Cos,
}

impl Func {
    /// Name of the function in listings and in `orrery_runtime::math`.
    pub fn name(self) -> &'static str {
        match self {
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Step => "step",
            Func::Sqrt => "sqrt",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Tanh => "tanh",
            Func::Atan => "atan",
            Func::Sin => "sin",
            Func::Cos => "cos",
        }
    }

    /// Evaluate with the runtime's implementation.
    pub fn apply(self, x: f64) -> f64 {
        use orrery_runtime::math as m;
        match self {
            Func::Abs => m::abs(x),
            Func::Sign => m::sign(x),
            Func::Step => m::step(x),
            Func::Sqrt => m::sqrt(x),
            Func::Exp => m::exp(x),
            Func::Ln => m::ln(x),
            Func::Tanh => m::tanh(x),
            Func::Atan => m::atan(x),
            Func::Sin => m::sin(x),
            Func::Cos => m::cos(x),
        }
    }
}

/// A node of the expression graph, in canonical form (see the module docs).
#[derive(Clone, Debug)]
pub enum Node {
    /// A number. Compared and hashed by bit pattern.
    Const(f64),
    /// A variable.
    Symbol(Symbol),
    /// Sum of ≥ 2 terms, evaluated left to right.
    Add(Box<[Expr]>),
    /// Product: an optional constant coefficient first, then factors; those
    /// that are `Powi(b, n)` with `n < 0` form the denominator.
    Mul(Box<[Expr]>),
    /// `base^n`, n ∉ {0, 1}; the base is never a constant, product or power.
    Powi(Expr, i32),
    /// A unary function.
    Func(Func, Expr),
    /// `min(a, b)` as `[a, b]`: a if a < b, else b.
    Min([Expr; 2]),
    /// `max(a, b)` as `[a, b]`: a if a > b, else b.
    Max([Expr; 2]),
    /// Table value at x.
    Table(TableId, Expr),
    /// First derivative of the table's interpolant at x.
    TableD1(TableId, Expr),
    /// Second derivative of the table's interpolant at x.
    TableD2(TableId, Expr),
}

impl Node {
    /// The node's operands, in order.
    pub fn children(&self) -> &[Expr] {
        match self {
            Node::Const(_) | Node::Symbol(_) => &[],
            Node::Add(ts) | Node::Mul(ts) => ts,
            Node::Min(ab) | Node::Max(ab) => ab,
            Node::Powi(a, _)
            | Node::Func(_, a)
            | Node::Table(_, a)
            | Node::TableD1(_, a)
            | Node::TableD2(_, a) => std::slice::from_ref(a),
        }
    }
}
