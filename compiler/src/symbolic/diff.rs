//! Symbolic differentiation, memoized per `(expression, symbol)`.

use super::graph::symbol_bit;
use super::{Expr, ExprGraph, Func, Node, Symbol};

impl ExprGraph {
    /// ∂e/∂wrt, simplified.
    ///
    /// Every symbol is an independent variable: `∂s/∂s = 1` and `∂s/∂r = 0`
    /// for distinct symbols, [`Symbol::Local`] included. Inline local
    /// definitions with [`ExprGraph::substitute`] first to differentiate
    /// through them.
    ///
    /// Conventions at the kinks (the derivatives the runtime's functions have
    /// away from them, extended by the same one-sided choice the functions
    /// make): `∂|x| = sign(x)·∂x` (0 at 0); `∂sign = ∂step = 0`;
    /// `∂max(a, b) = step(a − b)·∂a + (1 − step(a − b))·∂b` and
    /// `∂min(a, b) = step(b − a)·∂a + (1 − step(b − a))·∂b` (the derivative of
    /// the branch the function takes); tables differentiate to their
    /// interpolant's derivative (zero outside the table).
    ///
    /// Results are memoized in the graph, so repeated and overlapping calls
    /// (a Jacobian: every right-hand side by every state) visit each node
    /// once per symbol.
    pub fn diff(&mut self, e: Expr, wrt: Symbol) -> Expr {
        let bit = symbol_bit(wrt);
        if !self.may_depend(e, bit) {
            return self.constant(0.0);
        }
        if let Some(&d) = self.diff_memo.get(&(e, wrt)) {
            return d;
        }
        let zero = self.constant(0.0);
        // Visit the nodes that may depend on `wrt` and are not memoized yet;
        // the others have derivative zero or a memo entry.
        let memo = &self.diff_memo;
        let order = self.reachable_by(
            &[e],
            |n, out| {
                out.extend(n.children().iter().filter(|&&c| self.may_depend(c, bit)));
            },
            |n| memo.contains_key(&(n, wrt)),
        );
        for n in order {
            if self.diff_memo.contains_key(&(n, wrt)) {
                continue;
            }
            let d = self.diff_node(n, wrt, zero);
            self.diff_memo.insert((n, wrt), d);
        }
        self.diff_memo[&(e, wrt)]
    }

    /// The derivative of one node, given those of its children: memoized, or
    /// zero for children independent of `wrt`.
    fn diff_node(&mut self, n: Expr, wrt: Symbol, zero: Expr) -> Expr {
        let node = self.node(n).clone();
        let d = |g: &Self, c: Expr| g.diff_memo.get(&(c, wrt)).copied().unwrap_or(zero);
        match node {
            Node::Const(_) => self.constant(0.0),
            Node::Symbol(s) => self.constant(if s == wrt { 1.0 } else { 0.0 }),
            Node::Add(ts) => {
                let ds: Vec<Expr> = ts.iter().map(|&t| d(self, t)).collect();
                self.sum(&ds)
            }
            Node::Mul(fs) => {
                // Product rule: Σᵢ (Πⱼ≠ᵢ fⱼ) · ∂fᵢ.
                let mut terms = Vec::new();
                for (i, &f) in fs.iter().enumerate() {
                    let df = d(self, f);
                    if self.is_zero(df) {
                        continue;
                    }
                    let mut others: Vec<Expr> = Vec::with_capacity(fs.len());
                    others.extend(
                        fs.iter()
                            .enumerate()
                            .filter(|&(j, _)| j != i)
                            .map(|(_, &g)| g),
                    );
                    others.push(df);
                    terms.push(self.product(&others));
                }
                self.sum(&terms)
            }
            Node::Powi(b, k) => {
                let db = d(self, b);
                if self.is_zero(db) {
                    return db;
                }
                let kc = self.constant(f64::from(k));
                let p = self.powi(b, k - 1);
                self.product(&[kc, p, db])
            }
            Node::Func(f, a) => {
                let da = d(self, a);
                if self.is_zero(da) {
                    return da;
                }
                let outer = match f {
                    Func::Sign | Func::Step => return self.constant(0.0),
                    Func::Abs => self.sign(a),
                    // 1/(2√a) = 0.5·(√a)⁻¹, reusing the node itself.
                    Func::Sqrt => {
                        let inv = self.powi(n, -1);
                        self.scale(0.5, inv)
                    }
                    Func::Exp => n,
                    Func::Ln => self.powi(a, -1),
                    Func::Tanh => {
                        let one = self.constant(1.0);
                        let sq = self.powi(n, 2);
                        self.sub(one, sq)
                    }
                    Func::Atan => {
                        let one = self.constant(1.0);
                        let sq = self.powi(a, 2);
                        let den = self.add(one, sq);
                        self.powi(den, -1)
                    }
                    Func::Sin => self.cos(a),
                    Func::Cos => {
                        let s = self.sin(a);
                        self.neg(s)
                    }
                };
                self.mul(outer, da)
            }
            Node::Min([a, b]) => {
                // min takes a where a < b, i.e. where step(b − a) = 1.
                let diff = self.sub(b, a);
                let s = self.step(diff);
                self.select(s, d(self, a), d(self, b))
            }
            Node::Max([a, b]) => {
                let diff = self.sub(a, b);
                let s = self.step(diff);
                self.select(s, d(self, a), d(self, b))
            }
            Node::Table(t, x) => {
                let dx = d(self, x);
                if self.is_zero(dx) {
                    return dx;
                }
                let d1 = self.table_d1(t, x);
                self.mul(d1, dx)
            }
            Node::TableD1(t, x) => {
                let dx = d(self, x);
                if self.is_zero(dx) {
                    return dx;
                }
                let d2 = self.table_d2(t, x);
                self.mul(d2, dx)
            }
            Node::TableD2(..) => self.constant(0.0),
        }
    }

    /// `s·x + (1 − s)·y` for a 0/1 selector s, skipping zero branches.
    fn select(&mut self, s: Expr, x: Expr, y: Expr) -> Expr {
        let tx = self.mul(s, x);
        if self.is_zero(y) {
            return tx;
        }
        let one = self.constant(1.0);
        let ns = self.sub(one, s);
        let ty = self.mul(ns, y);
        self.add(tx, ty)
    }
}
