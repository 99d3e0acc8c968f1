//! The interpreter: a linear tape over the reachable sub-DAG, evaluated with
//! exactly the operations (and the [`orrery_runtime::math`] functions) the
//! generated code uses.

use super::{Expr, ExprGraph, Func, Node, Symbol, Table};
use orrery_runtime::math;
use std::collections::HashMap;

/// Values of the symbols, indexed like [`Symbol`]'s payloads.
#[derive(Clone, Copy, Debug)]
pub struct Env<'a> {
    /// States `x`.
    pub states: &'a [f64],
    /// Parameters.
    pub params: &'a [f64],
    /// Inputs `u`.
    pub inputs: &'a [f64],
    /// Time.
    pub time: f64,
    /// Values of the locals.
    pub locals: &'a [f64],
}

impl Env<'_> {
    /// The value of `s`.
    ///
    /// # Panics
    ///
    /// If the index is out of range for its slice.
    pub fn get(&self, s: Symbol) -> f64 {
        match s {
            Symbol::State(i) => self.states[i],
            Symbol::Param(i) => self.params[i],
            Symbol::Input(i) => self.inputs[i],
            Symbol::Time => self.time,
            Symbol::Local(i) => self.locals[i],
        }
    }
}

/// One tape instruction; operands are slots of earlier instructions.
#[derive(Clone, Debug)]
enum Op {
    Const(f64),
    Symbol(Symbol),
    Add(Vec<u32>),
    Mul {
        coef: Option<f64>,
        num: Vec<u32>,
        den: Vec<(u32, u32)>,
    },
    Powi(u32, i32),
    Func(Func, u32),
    Min(u32, u32),
    Max(u32, u32),
    /// Table (index into `Tape::tables`), derivative order, argument.
    Table(u32, u8, u32),
}

/// A compiled evaluation order for a set of roots: every reachable node once,
/// children before parents. Build it once with [`ExprGraph::tape`] and
/// evaluate it at many points.
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    roots: Vec<u32>,
    tables: Vec<Table>,
}

impl Tape {
    /// Number of instructions (distinct nodes evaluated).
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// Whether the tape evaluates nothing.
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// Number of roots (length of the output).
    pub fn outputs(&self) -> usize {
        self.roots.len()
    }

    /// Evaluate into `out` (one value per root), using `scratch` as slot
    /// storage (resized as needed; reuse it to avoid allocation).
    pub fn eval_into(&self, env: &Env<'_>, scratch: &mut Vec<f64>, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.roots.len(),
            "output length differs from root count"
        );
        scratch.clear();
        scratch.reserve(self.ops.len());
        for op in &self.ops {
            let v = {
                let s = &scratch[..];
                let at = |i: u32| s[i as usize];
                match op {
                    Op::Const(c) => *c,
                    Op::Symbol(sym) => env.get(*sym),
                    Op::Add(ts) => {
                        let mut acc = at(ts[0]);
                        for &t in &ts[1..] {
                            acc += at(t);
                        }
                        acc
                    }
                    Op::Mul { coef, num, den } => {
                        let mut acc = match (coef, num.first()) {
                            (Some(c), Some(&f)) => c * at(f),
                            (None, Some(&f)) => at(f),
                            (Some(c), None) => *c,
                            (None, None) => 1.0,
                        };
                        for &f in num.iter().skip(1) {
                            acc *= at(f);
                        }
                        if let Some((&(b0, k0), rest)) = den.split_first() {
                            let mut d = math::powi(at(b0), k0 as i32);
                            for &(b, k) in rest {
                                d *= math::powi(at(b), k as i32);
                            }
                            acc /= d;
                        }
                        acc
                    }
                    Op::Powi(b, n) => math::powi(at(*b), *n),
                    Op::Func(f, a) => f.apply(at(*a)),
                    Op::Min(a, b) => math::min(at(*a), at(*b)),
                    Op::Max(a, b) => math::max(at(*a), at(*b)),
                    Op::Table(t, order, x) => {
                        let t = &self.tables[*t as usize];
                        let x = at(*x);
                        match order {
                            0 => math::pchip(&t.xs, &t.ys, &t.slopes, x),
                            1 => math::pchip_d1(&t.xs, &t.ys, &t.slopes, x),
                            _ => math::pchip_d2(&t.xs, &t.ys, &t.slopes, x),
                        }
                    }
                }
            };
            scratch.push(v);
        }
        for (o, &r) in out.iter_mut().zip(&self.roots) {
            *o = scratch[r as usize];
        }
    }

    /// Evaluate, returning one value per root.
    pub fn eval(&self, env: &Env<'_>) -> Vec<f64> {
        let mut out = vec![0.0; self.roots.len()];
        self.eval_into(env, &mut Vec::new(), &mut out);
        out
    }
}

impl ExprGraph {
    /// Build the evaluation tape for `roots`.
    pub fn tape(&self, roots: &[Expr]) -> Tape {
        // A product's denominator is evaluated from the bases of its negative
        // powers, so those power nodes are not operands of their own.
        let order = self.reachable_by(
            roots,
            |n, out| match n {
                Node::Mul(fs) => {
                    out.extend(fs.iter().map(|&f| match self.node(f) {
                        Node::Powi(b, k) if *k < 0 => *b,
                        _ => f,
                    }));
                }
                _ => out.extend_from_slice(n.children()),
            },
            |_| false,
        );
        let slot: HashMap<Expr, u32> = order
            .iter()
            .enumerate()
            .map(|(i, &e)| (e, i as u32))
            .collect();
        let s = |e: &Expr| slot[e];
        let mut tables: Vec<Table> = Vec::new();
        let mut table_slot: HashMap<usize, u32> = HashMap::new();
        let mut table_op = |id: usize, order: u8, x: &Expr| {
            let i = *table_slot.entry(id).or_insert_with(|| {
                tables.push(self.tables()[id].clone());
                (tables.len() - 1) as u32
            });
            Op::Table(i, order, s(x))
        };
        let mut ops = Vec::with_capacity(order.len());
        for &e in &order {
            ops.push(match self.node(e) {
                Node::Const(c) => Op::Const(*c),
                Node::Symbol(sym) => Op::Symbol(*sym),
                Node::Add(ts) => Op::Add(ts.iter().map(s).collect()),
                Node::Mul(fs) => {
                    let p = self.mul_parts(fs);
                    Op::Mul {
                        coef: p.coef,
                        num: p.num.iter().map(s).collect(),
                        den: p.den.iter().map(|(b, k)| (s(b), *k)).collect(),
                    }
                }
                Node::Powi(b, n) => Op::Powi(s(b), *n),
                Node::Func(f, a) => Op::Func(*f, s(a)),
                Node::Min([a, b]) => Op::Min(s(a), s(b)),
                Node::Max([a, b]) => Op::Max(s(a), s(b)),
                Node::Table(t, x) => table_op(t.0, 0, x),
                Node::TableD1(t, x) => table_op(t.0, 1, x),
                Node::TableD2(t, x) => table_op(t.0, 2, x),
            });
        }
        Tape {
            ops,
            roots: roots.iter().map(s).collect(),
            tables,
        }
    }

    /// Evaluate `roots` at `env`. Each node of the reachable sub-DAG is
    /// evaluated once. Uses the same operations in the same order as the code
    /// [`emit_block`](super::emit_block) generates, so results agree bit for
    /// bit with the compiled model.
    pub fn eval(&self, roots: &[Expr], env: &Env<'_>) -> Vec<f64> {
        self.tape(roots).eval(env)
    }
}
