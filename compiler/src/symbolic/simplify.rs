//! Smart constructors: every node is simplified into canonical form (see the
//! [module docs](super)) before it is interned.

use super::{Expr, ExprGraph, Func, Node, Symbol, TableId};
use orrery_runtime::math;
use std::collections::HashMap;

impl ExprGraph {
    /// The constant `v`.
    pub fn constant(&mut self, v: f64) -> Expr {
        self.intern(Node::Const(v))
    }

    /// The variable `s`.
    pub fn symbol(&mut self, s: Symbol) -> Expr {
        self.intern(Node::Symbol(s))
    }

    /// `a + b`.
    pub fn add(&mut self, a: Expr, b: Expr) -> Expr {
        self.sum(&[a, b])
    }

    /// `a − b`.
    pub fn sub(&mut self, a: Expr, b: Expr) -> Expr {
        let nb = self.neg(b);
        self.sum(&[a, nb])
    }

    /// `a · b`.
    pub fn mul(&mut self, a: Expr, b: Expr) -> Expr {
        self.product(&[a, b])
    }

    /// `a / b`, i.e. `a · b⁻¹` (evaluated as a division).
    pub fn div(&mut self, a: Expr, b: Expr) -> Expr {
        let inv = self.powi(b, -1);
        self.product(&[a, inv])
    }

    /// `−a`, i.e. `(−1) · a`.
    pub fn neg(&mut self, a: Expr) -> Expr {
        let m1 = self.constant(-1.0);
        self.product(&[m1, a])
    }

    /// `c · a` for a number c.
    pub fn scale(&mut self, c: f64, a: Expr) -> Expr {
        let c = self.constant(c);
        self.product(&[c, a])
    }

    /// Σ terms (0 for none). Flattens nested sums (distributing a constant
    /// coefficient over a sum term: `a − (b + c) → a − b − c`), folds
    /// constants and collects numeric coefficients of equal terms
    /// (`2·x + 3·x → 5·x`, `x − x → 0`).
    pub fn sum(&mut self, terms: &[Expr]) -> Expr {
        let mut constant = 0.0;
        // (base, coefficient) in first-seen order, and base → position.
        let mut acc: Vec<(Expr, f64)> = Vec::with_capacity(terms.len());
        let mut pos: HashMap<Expr, usize> = HashMap::new();
        let mut stack: Vec<Expr> = terms.iter().rev().copied().collect();
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Const(c) => constant += *c,
                Node::Add(ts) => stack.extend(ts.iter().rev().copied()),
                // c·(a + b) → c·a + c·b, so that sums of sums cancel.
                Node::Mul(fs)
                    if fs.len() == 2
                        && self.as_const(fs[0]).is_some()
                        && matches!(self.node(fs[1]), Node::Add(_)) =>
                {
                    let c = self.as_const(fs[0]).unwrap_or(1.0);
                    let Node::Add(ts) = self.node(fs[1]) else {
                        unreachable!()
                    };
                    let ts = ts.clone();
                    for &t in ts.iter().rev() {
                        let ct = self.scale(c, t);
                        stack.push(ct);
                    }
                }
                _ => {
                    let (c, base) = self.split_coefficient(t);
                    match pos.get(&base) {
                        Some(&i) => acc[i].1 += c,
                        None => {
                            pos.insert(base, acc.len());
                            acc.push((base, c));
                        }
                    }
                }
            }
        }
        acc.retain(|&(_, c)| c != 0.0);
        acc.sort_unstable_by_key(|&(b, _)| b);
        let mut out: Vec<Expr> = Vec::with_capacity(acc.len() + 1);
        for (base, c) in acc {
            let term = self.with_coefficient(c, base);
            out.push(term);
        }
        if constant != 0.0 {
            let k = self.constant(constant);
            out.push(k);
        }
        match out.len() {
            0 => self.constant(constant),
            1 => out[0],
            _ => {
                if self.coefficient(out[0]) <= 0.0 || self.coefficient(out[0]).is_nan() {
                    if let Some(i) = out.iter().position(|&t| self.coefficient(t) > 0.0) {
                        let t = out.remove(i);
                        out.insert(0, t);
                    }
                }
                self.intern(Node::Add(out.into_boxed_slice()))
            }
        }
    }

    /// A non-constant, non-sum term as `(coefficient, base)`.
    fn split_coefficient(&mut self, t: Expr) -> (f64, Expr) {
        let Node::Mul(fs) = self.node(t) else {
            return (1.0, t);
        };
        let Some(c) = self.as_const(fs[0]) else {
            return (1.0, t);
        };
        let rest: Box<[Expr]> = fs[1..].into();
        if rest.len() == 1 {
            (c, rest[0])
        } else {
            // Already canonical: sorted factors, no constant, at least two.
            (c, self.intern(Node::Mul(rest)))
        }
    }

    /// `c · base` for a base produced by `split_coefficient` (c ≠ 0).
    fn with_coefficient(&mut self, c: f64, base: Expr) -> Expr {
        if c == 1.0 {
            return base;
        }
        let k = self.constant(c);
        let fs: Box<[Expr]> = match self.node(base) {
            Node::Mul(fs) => std::iter::once(k).chain(fs.iter().copied()).collect(),
            _ => [k, base].into(),
        };
        self.intern(Node::Mul(fs))
    }

    /// Π factors (1 for none). Flattens nested products, folds constants
    /// (`x·0 → 0`, `x·1 → x`) and adds exponents of equal bases with the same
    /// sign (`x·x → x²`, `x⁻¹·x⁻² → x⁻³`; `x·x⁻¹` is kept).
    pub fn product(&mut self, factors: &[Expr]) -> Expr {
        let mut coef = 1.0;
        // (base, exponent), keyed by (base, exponent < 0).
        let mut acc: Vec<(Expr, i32)> = Vec::with_capacity(factors.len());
        let mut pos: HashMap<(Expr, bool), usize> = HashMap::new();
        let mut stack: Vec<Expr> = factors.iter().rev().copied().collect();
        while let Some(f) = stack.pop() {
            let (base, n) = match self.node(f) {
                Node::Const(c) => {
                    coef *= *c;
                    continue;
                }
                Node::Mul(fs) => {
                    stack.extend(fs.iter().rev().copied());
                    continue;
                }
                Node::Powi(b, n) => (*b, *n),
                _ => (f, 1),
            };
            match pos.get(&(base, n < 0)) {
                Some(&i) => acc[i].1 = acc[i].1.saturating_add(n),
                None => {
                    pos.insert((base, n < 0), acc.len());
                    acc.push((base, n));
                }
            }
        }
        if coef == 0.0 {
            return self.constant(0.0);
        }
        acc.sort_unstable_by_key(|&(b, n)| (self.factor_rank(b), b, n));
        let mut out: Vec<Expr> = Vec::with_capacity(acc.len() + 1);
        if coef != 1.0 {
            out.push(self.constant(coef));
        }
        for (base, n) in acc {
            out.push(if n == 1 {
                base
            } else {
                self.intern(Node::Powi(base, n))
            });
        }
        match out.len() {
            0 => self.constant(coef),
            1 => out[0],
            _ => self.intern(Node::Mul(out.into_boxed_slice())),
        }
    }

    /// Where a factor goes in a product: coefficients-like symbols first
    /// (parameters, inputs, time), then states and locals, then compound
    /// factors, so products read `c·θ` whatever order the symbols were
    /// created in.
    fn factor_rank(&self, b: Expr) -> u8 {
        match self.node(b) {
            Node::Symbol(Symbol::Param(_)) => 0,
            Node::Symbol(Symbol::Input(_)) => 1,
            Node::Symbol(Symbol::Time) => 2,
            Node::Symbol(Symbol::State(_)) => 3,
            Node::Symbol(Symbol::Local(_)) => 4,
            _ => 5,
        }
    }

    /// `aⁿ` for an integer n: `a⁰ = 1`, `a¹ = a`, constants folded, nested
    /// powers merged, distributed over products.
    pub fn powi(&mut self, a: Expr, n: i32) -> Expr {
        if n == 0 {
            return self.constant(1.0);
        }
        if n == 1 {
            return a;
        }
        match self.node(a) {
            Node::Const(c) => {
                let v = math::powi(*c, n);
                self.constant(v)
            }
            Node::Powi(b, m) => match m.checked_mul(n) {
                Some(mn) => {
                    let b = *b;
                    self.powi(b, mn)
                }
                None => self.intern(Node::Powi(a, n)),
            },
            Node::Mul(fs) => {
                let fs = fs.clone();
                let ps: Vec<Expr> = fs.iter().map(|&f| self.powi(f, n)).collect();
                self.product(&ps)
            }
            _ => self.intern(Node::Powi(a, n)),
        }
    }

    /// `f(a)`, with the simplifications of the named constructors.
    pub fn func(&mut self, f: Func, a: Expr) -> Expr {
        if let Some(c) = self.as_const(a) {
            return self.constant(f.apply(c));
        }
        if f == Func::Abs {
            match self.node(a) {
                // |c·x| = |c|·|x| (covers |−x| = |x|).
                Node::Mul(fs) => {
                    if let Some(c) = self.as_const(fs[0]) {
                        let (_, rest) = self.split_coefficient(a);
                        let ar = self.func(Func::Abs, rest);
                        return self.scale(math::abs(c), ar);
                    }
                }
                // Already non-negative (or NaN).
                Node::Func(Func::Abs | Func::Sqrt | Func::Exp, _) => return a,
                Node::Powi(_, n) if n % 2 == 0 => return a,
                _ => {}
            }
        }
        self.intern(Node::Func(f, a))
    }

    /// |a|.
    pub fn abs(&mut self, a: Expr) -> Expr {
        self.func(Func::Abs, a)
    }

    /// sign(a): −1, 0 or +1.
    pub fn sign(&mut self, a: Expr) -> Expr {
        self.func(Func::Sign, a)
    }

    /// Heaviside step: 1 if a > 0, else 0.
    pub fn step(&mut self, a: Expr) -> Expr {
        self.func(Func::Step, a)
    }

    /// √a.
    pub fn sqrt(&mut self, a: Expr) -> Expr {
        self.func(Func::Sqrt, a)
    }

    /// eᵃ.
    pub fn exp(&mut self, a: Expr) -> Expr {
        self.func(Func::Exp, a)
    }

    /// ln a.
    pub fn ln(&mut self, a: Expr) -> Expr {
        self.func(Func::Ln, a)
    }

    /// tanh a.
    pub fn tanh(&mut self, a: Expr) -> Expr {
        self.func(Func::Tanh, a)
    }

    /// atan a.
    pub fn atan(&mut self, a: Expr) -> Expr {
        self.func(Func::Atan, a)
    }

    /// sin a.
    pub fn sin(&mut self, a: Expr) -> Expr {
        self.func(Func::Sin, a)
    }

    /// cos a.
    pub fn cos(&mut self, a: Expr) -> Expr {
        self.func(Func::Cos, a)
    }

    /// min(a, b): a if a < b, else b. Constants folded, `min(a, a) = a`.
    pub fn min(&mut self, a: Expr, b: Expr) -> Expr {
        if a == b {
            return a;
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(math::min(x, y));
        }
        self.intern(Node::Min([a, b]))
    }

    /// max(a, b): a if a > b, else b. Constants folded, `max(a, a) = a`.
    pub fn max(&mut self, a: Expr, b: Expr) -> Expr {
        if a == b {
            return a;
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(math::max(x, y));
        }
        self.intern(Node::Max([a, b]))
    }

    /// The interpolated value of table `id` at `x`.
    pub fn table(&mut self, id: TableId, x: Expr) -> Expr {
        self.table_node(id, x, 0)
    }

    /// The first derivative of table `id`'s interpolant at `x`.
    pub fn table_d1(&mut self, id: TableId, x: Expr) -> Expr {
        self.table_node(id, x, 1)
    }

    /// The second derivative of table `id`'s interpolant at `x`.
    pub fn table_d2(&mut self, id: TableId, x: Expr) -> Expr {
        self.table_node(id, x, 2)
    }

    fn table_node(&mut self, id: TableId, x: Expr, order: u8) -> Expr {
        if let Some(c) = self.as_const(x) {
            let t = self.table_data(id);
            let v = match order {
                0 => math::pchip(&t.xs, &t.ys, &t.slopes, c),
                1 => math::pchip_d1(&t.xs, &t.ys, &t.slopes, c),
                _ => math::pchip_d2(&t.xs, &t.ys, &t.slopes, c),
            };
            return self.constant(v);
        }
        self.intern(match order {
            0 => Node::Table(id, x),
            1 => Node::TableD1(id, x),
            _ => Node::TableD2(id, x),
        })
    }
}
