//! The interpreter: a flat tape of fixed-arity operations on a register
//! file, over the reachable sub-DAG, evaluated with exactly the operations
//! (and the [`orrery_runtime::math`] functions) the generated code uses.
//!
//! Registers are laid out as a [`Layout`] block of symbols (states, inputs,
//! time, parameters, free locals), then the constants, then one register per
//! computed node (hash-consing makes that full common-subexpression
//! elimination) and the intermediate results of n-ary sums and products.
//! The tape reads symbols and constants and writes only temporaries, so a
//! register file prepared once (constants, parameters) is reused across
//! evaluations with only the states and inputs copied in.
//!
//! The decisions shared with the code generator ([`plan`](super::plan)):
//! a denominator of parameters is a register computed once per run (at its
//! first use) and multiplied by, and a node whose negation is also
//! evaluated is computed once, the negation as a sign flip (or, read once
//! as a later term of a sum, as a subtraction).

use super::plan::{self, Den};
use super::{Expr, ExprGraph, Func, Node, Symbol, Table};
use orrery_runtime::math;
use std::collections::{HashMap, HashSet};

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

/// How many symbols of each kind the register file holds, in this order from
/// register 0: states, inputs, time (one register), parameters, free locals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Layout {
    /// Number of states.
    pub states: usize,
    /// Number of inputs (for a model: u then du/dt).
    pub inputs: usize,
    /// Number of parameters.
    pub params: usize,
    /// Number of locals read as symbols (not computed on the tape).
    pub locals: usize,
}

impl Layout {
    /// First register of the states (0).
    pub const fn state(&self, i: usize) -> usize {
        i
    }
    /// Register of input `k`.
    pub const fn input(&self, k: usize) -> usize {
        self.states + k
    }
    /// Register of the time.
    pub const fn time(&self) -> usize {
        self.states + self.inputs
    }
    /// Register of parameter `i`.
    pub const fn param(&self, i: usize) -> usize {
        self.states + self.inputs + 1 + i
    }
    /// Register of free local `i`.
    pub const fn local(&self, i: usize) -> usize {
        self.states + self.inputs + 1 + self.params + i
    }
    /// Number of symbol registers.
    pub const fn len(&self) -> usize {
        self.states + self.inputs + 1 + self.params + self.locals
    }
    /// Whether the layout has no symbol register but the time.
    pub const fn is_empty(&self) -> bool {
        self.len() == 1
    }

    fn register(&self, s: Symbol) -> usize {
        match s {
            Symbol::State(i) => self.state(i),
            Symbol::Input(k) => self.input(k),
            Symbol::Time => self.time(),
            Symbol::Param(i) => self.param(i),
            Symbol::Local(i) => self.local(i),
        }
    }
}

/// One tape instruction: destination register first, then operands.
#[derive(Clone, Copy, Debug)]
enum Op {
    Copy(u32, u32),
    Add(u32, u32, u32),
    /// d = a − b (a negation read once by a sum: the generated `acc - t`).
    Sub(u32, u32, u32),
    Mul(u32, u32, u32),
    Div(u32, u32, u32),
    /// d = a + b·c, rounded twice like the generated `a + b * c`.
    MulAdd(u32, u32, u32, u32),
    Sq(u32, u32),
    /// d = −a (a node evaluated as the negation of another, and −1/J).
    Neg(u32, u32),
    Powi(u32, u32, i32),
    Min(u32, u32, u32),
    Max(u32, u32, u32),
    Func(u32, u32, Func),
    /// Table (index into `Tape::tables`), derivative order 0–2.
    Table(u32, u32, u32, u8),
}

impl Op {
    /// The register written.
    fn dest(self) -> u32 {
        match self {
            Op::Copy(d, _)
            | Op::Add(d, ..)
            | Op::Sub(d, ..)
            | Op::Mul(d, ..)
            | Op::Div(d, ..)
            | Op::MulAdd(d, ..)
            | Op::Sq(d, _)
            | Op::Neg(d, _)
            | Op::Powi(d, ..)
            | Op::Min(d, ..)
            | Op::Max(d, ..)
            | Op::Func(d, ..)
            | Op::Table(d, ..) => d,
        }
    }

    /// Whether every register read satisfies `known`.
    fn reads_only(self, known: impl Fn(u32) -> bool) -> bool {
        match self {
            Op::Copy(_, a) | Op::Sq(_, a) | Op::Neg(_, a) | Op::Powi(_, a, _) => known(a),
            Op::Func(_, a, _) | Op::Table(_, a, ..) => known(a),
            Op::Add(_, a, b)
            | Op::Sub(_, a, b)
            | Op::Mul(_, a, b)
            | Op::Div(_, a, b)
            | Op::Min(_, a, b)
            | Op::Max(_, a, b) => known(a) && known(b),
            Op::MulAdd(_, a, b, c) => known(a) && known(b) && known(c),
        }
    }
}

/// A compiled evaluation order for a set of roots: every reachable node once,
/// operands before their users. Build it once with [`ExprGraph::tape`] (or
/// [`ExprGraph::tape_in`]) and evaluate it at many points.
///
/// The instructions come in two parts: the *prelude*, every instruction
/// that reads only parameters, constants and earlier prelude results (the
/// reciprocals of parameters, `k + 1`, …), and the rest. A caller that
/// keeps a register file across calls runs the prelude when the
/// parameters change ([`Tape::run_prelude`]) and the rest at each point
/// ([`Tape::run_varying`]); [`Tape::run`] does both. Every register is
/// written by one instruction, so the split changes no value.
#[derive(Clone, Debug)]
pub struct Tape {
    prelude: Vec<Op>,
    ops: Vec<Op>,
    roots: Vec<u32>,
    tables: Vec<Table>,
    layout: Layout,
    consts: Vec<(u32, f64)>,
    registers: usize,
}

impl Tape {
    /// Number of instructions.
    pub fn len(&self) -> usize {
        self.prelude.len() + self.ops.len()
    }

    /// Number of instructions in the prelude (parameters only).
    pub fn prelude_len(&self) -> usize {
        self.prelude.len()
    }

    /// Whether the tape evaluates nothing.
    pub fn is_empty(&self) -> bool {
        self.prelude.is_empty() && self.ops.is_empty()
    }

    /// Number of roots (length of the output).
    pub fn outputs(&self) -> usize {
        self.roots.len()
    }

    /// The symbol block of the register file.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The register that holds root `i` after [`Tape::run`].
    pub fn root_register(&self, i: usize) -> usize {
        self.roots[i] as usize
    }

    /// A register file for [`Tape::run`]: constants in place, every symbol
    /// register 0 (the caller writes them).
    pub fn registers(&self) -> Vec<f64> {
        let mut r = vec![0.0; self.registers];
        for &(i, v) in &self.consts {
            r[i as usize] = v;
        }
        r
    }

    /// Executes the tape on a register file from [`Tape::registers`] whose
    /// symbol registers ([`Tape::layout`]) hold the values; the roots are
    /// then at [`Tape::root_register`].
    ///
    /// # Panics
    ///
    /// If `r` is shorter than the tape's register file.
    pub fn run(&self, r: &mut [f64]) {
        self.run_prelude(r);
        self.run_varying(r);
    }

    /// Executes the prelude: the instructions that read parameters and
    /// constants only. Once per parameter change is enough.
    ///
    /// # Panics
    ///
    /// If `r` is shorter than the tape's register file.
    pub fn run_prelude(&self, r: &mut [f64]) {
        assert!(r.len() >= self.registers, "register file too short");
        self.exec(&self.prelude, r);
    }

    /// Executes every instruction but the prelude, on a register file whose
    /// prelude registers hold [`Tape::run_prelude`]'s results for the
    /// parameters it holds now.
    ///
    /// # Panics
    ///
    /// If `r` is shorter than the tape's register file.
    pub fn run_varying(&self, r: &mut [f64]) {
        assert!(r.len() >= self.registers, "register file too short");
        self.exec(&self.ops, r);
    }

    fn exec(&self, ops: &[Op], r: &mut [f64]) {
        for op in ops {
            match *op {
                Op::Copy(d, a) => r[d as usize] = r[a as usize],
                Op::Add(d, a, b) => r[d as usize] = r[a as usize] + r[b as usize],
                Op::Sub(d, a, b) => r[d as usize] = r[a as usize] - r[b as usize],
                Op::Mul(d, a, b) => r[d as usize] = r[a as usize] * r[b as usize],
                Op::Div(d, a, b) => r[d as usize] = r[a as usize] / r[b as usize],
                Op::MulAdd(d, a, b, c) => {
                    r[d as usize] = r[a as usize] + r[b as usize] * r[c as usize]
                }
                Op::Sq(d, a) => {
                    let x = r[a as usize];
                    r[d as usize] = x * x;
                }
                Op::Neg(d, a) => r[d as usize] = -r[a as usize],
                Op::Powi(d, a, n) => r[d as usize] = math::powi(r[a as usize], n),
                Op::Min(d, a, b) => r[d as usize] = math::min(r[a as usize], r[b as usize]),
                Op::Max(d, a, b) => r[d as usize] = math::max(r[a as usize], r[b as usize]),
                Op::Func(d, a, f) => r[d as usize] = f.apply(r[a as usize]),
                Op::Table(d, x, t, order) => {
                    let t = &self.tables[t as usize];
                    let x = r[x as usize];
                    r[d as usize] = match order {
                        0 => math::pchip(&t.xs, &t.ys, &t.slopes, x),
                        1 => math::pchip_d1(&t.xs, &t.ys, &t.slopes, x),
                        _ => math::pchip_d2(&t.xs, &t.ys, &t.slopes, x),
                    };
                }
            }
        }
    }

    /// Evaluate into `out` (one value per root), using `scratch` as the
    /// register file (resized as needed; reuse it to avoid allocation).
    ///
    /// # Panics
    ///
    /// If `out` differs in length from the roots, or `env` lacks a symbol
    /// the tape reads.
    pub fn eval_into(&self, env: &Env<'_>, scratch: &mut Vec<f64>, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.roots.len(),
            "output length differs from root count"
        );
        scratch.clear();
        scratch.resize(self.registers, 0.0);
        for &(i, v) in &self.consts {
            scratch[i as usize] = v;
        }
        let l = self.layout;
        scratch[..l.states].copy_from_slice(&env.states[..l.states]);
        scratch[l.input(0)..l.input(l.inputs)].copy_from_slice(&env.inputs[..l.inputs]);
        scratch[l.time()] = env.time;
        scratch[l.param(0)..l.param(l.params)].copy_from_slice(&env.params[..l.params]);
        scratch[l.local(0)..l.local(l.locals)].copy_from_slice(&env.locals[..l.locals]);
        self.run(scratch);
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
    /// Build the evaluation tape for `roots`, with a register layout just
    /// large enough for the symbols they contain.
    pub fn tape(&self, roots: &[Expr]) -> Tape {
        let mut layout = Layout::default();
        for n in self.reachable(roots) {
            if let Node::Symbol(s) = self.node(n) {
                match *s {
                    Symbol::State(i) => layout.states = layout.states.max(i + 1),
                    Symbol::Input(i) => layout.inputs = layout.inputs.max(i + 1),
                    Symbol::Param(i) => layout.params = layout.params.max(i + 1),
                    Symbol::Local(i) => layout.locals = layout.locals.max(i + 1),
                    Symbol::Time => {}
                }
            }
        }
        self.tape_in(layout, &[], roots)
    }

    /// Build the evaluation tape for `roots` in a given register layout.
    /// `Symbol::Local(i)` for `i < locals.len()` is computed on the tape
    /// from its definition `locals[i]` (which may use earlier locals), as
    /// the generated code computes its named locals; other locals are read
    /// from the layout's local registers.
    ///
    /// # Panics
    ///
    /// If a symbol of the roots lies outside `layout`.
    pub fn tape_in(&self, layout: Layout, locals: &[Expr], roots: &[Expr]) -> Tape {
        let mut b = Builder {
            g: self,
            layout,
            locals,
            reg: HashMap::new(),
            consts: HashMap::new(),
            const_list: Vec::new(),
            next: layout.len() as u32,
            ops: Vec::new(),
            tables: Vec::new(),
            table_slot: HashMap::new(),
            uses: HashMap::new(),
            fused: HashSet::new(),
            negations: plan::negations(self, locals, roots),
            recips: HashMap::new(),
        };
        let order = b.order(roots);
        for &e in &order {
            if let Node::Symbol(s) = self.node(e) {
                let inside = match *s {
                    Symbol::State(i) => i < layout.states,
                    Symbol::Input(i) => i < layout.inputs,
                    Symbol::Param(i) => i < layout.params,
                    Symbol::Local(i) => i < locals.len() || i < layout.locals,
                    Symbol::Time => true,
                };
                assert!(inside, "symbol {s:?} lies outside the register layout");
            }
        }
        b.find_fusions(&order);
        for &e in &order {
            b.node(e);
        }
        // The prelude: instructions reading parameters, constants and
        // earlier prelude results only (each register is written once).
        let mut fixed = vec![false; b.next as usize];
        for &(r, _) in &b.const_list {
            fixed[r as usize] = true;
        }
        for i in 0..layout.params {
            fixed[layout.param(i)] = true;
        }
        let (prelude, ops): (Vec<Op>, Vec<Op>) = b.ops.iter().partition(|op| {
            let f = op.reads_only(|r| fixed[r as usize]);
            if f {
                fixed[op.dest() as usize] = true;
            }
            f
        });
        Tape {
            roots: roots.iter().map(|r| b.r(*r)).collect(),
            prelude,
            ops,
            tables: b.tables,
            layout,
            consts: b.const_list,
            registers: b.next as usize,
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

/// Builds a tape: registers per node, instructions in dependency order.
struct Builder<'g> {
    g: &'g ExprGraph,
    layout: Layout,
    /// Definitions of the locals computed on the tape.
    locals: &'g [Expr],
    reg: HashMap<Expr, u32>,
    consts: HashMap<u64, u32>,
    const_list: Vec<(u32, f64)>,
    next: u32,
    ops: Vec<Op>,
    tables: Vec<Table>,
    table_slot: HashMap<usize, u32>,
    /// How often each node is read (by other nodes or as a root).
    uses: HashMap<Expr, u32>,
    /// Two-factor products read once, as a later term of a sum: evaluated
    /// inside the sum as `acc + a·b` (the generated `acc + a * b`, the same
    /// two roundings) instead of into a register of their own; and
    /// negations read once, as a later term of a sum: `acc − P`.
    fused: HashSet<Expr>,
    /// Negations evaluated as `−P`: N → P ([`plan::negations`]).
    negations: HashMap<Expr, Expr>,
    /// The register of each reciprocal of parameters computed so far.
    recips: HashMap<Den, u32>,
}

impl Builder<'_> {
    fn fresh(&mut self) -> u32 {
        let r = self.next;
        self.next += 1;
        r
    }

    fn constant(&mut self, v: f64) -> u32 {
        if let Some(&r) = self.consts.get(&v.to_bits()) {
            return r;
        }
        let r = self.fresh();
        self.consts.insert(v.to_bits(), r);
        self.const_list.push((r, v));
        r
    }

    /// The operands a node's instructions read: a negation reads its
    /// positive counterpart only.
    fn operands(&self, e: Expr, out: &mut Vec<Expr>) {
        match self.negations.get(&e) {
            Some(&p) => out.push(p),
            None => plan::operands(self.g, self.locals, e, out),
        }
    }

    /// Every node reachable from `roots`, operands first (iterative
    /// depth-first post-order, so a local's definition comes before its
    /// symbol whatever the handle order); counts the reads of each node.
    fn order(&mut self, roots: &[Expr]) -> Vec<Expr> {
        let mut state: HashMap<Expr, bool> = HashMap::new();
        let mut order = Vec::new();
        let mut stack: Vec<(Expr, bool)> = roots.iter().rev().map(|&r| (r, false)).collect();
        for &r in roots {
            *self.uses.entry(r).or_default() += 1;
        }
        let mut kids = Vec::new();
        while let Some((e, finished)) = stack.pop() {
            if finished {
                order.push(e);
                state.insert(e, true);
                continue;
            }
            if state.contains_key(&e) {
                continue;
            }
            state.insert(e, false);
            stack.push((e, true));
            kids.clear();
            self.operands(e, &mut kids);
            for &k in kids.iter().rev() {
                *self.uses.entry(k).or_default() += 1;
                if !state.contains_key(&k) {
                    stack.push((k, false));
                }
            }
        }
        order
    }

    fn find_fusions(&mut self, order: &[Expr]) {
        let g = self.g;
        for &e in order {
            if let Node::Add(ts) = g.node(e) {
                for &t in &ts[1..] {
                    if self.negations.contains_key(&t) {
                        if self.uses.get(&t) == Some(&1) {
                            self.fused.insert(t);
                        }
                        continue;
                    }
                    let plain_pair = match g.node(t) {
                        Node::Mul(fs) => {
                            fs.len() == 2
                                && fs
                                    .iter()
                                    .all(|&f| !matches!(g.node(f), Node::Powi(_, k) if *k < 0))
                        }
                        _ => false,
                    };
                    if plain_pair && self.uses.get(&t) == Some(&1) {
                        self.fused.insert(t);
                    }
                }
            }
        }
    }

    fn r(&self, e: Expr) -> u32 {
        self.reg[&e]
    }

    fn node(&mut self, e: Expr) {
        let g = self.g;
        match g.node(e) {
            Node::Const(v) => {
                let r = self.constant(*v);
                self.reg.insert(e, r);
                return;
            }
            Node::Symbol(Symbol::Local(i)) if *i < self.locals.len() => {
                let r = self.r(self.locals[*i]);
                self.reg.insert(e, r);
                return;
            }
            Node::Symbol(s) => {
                self.reg.insert(e, self.layout.register(*s) as u32);
                return;
            }
            _ if self.fused.contains(&e) => return,
            _ => {}
        }
        if let Some(den) = plan::as_reciprocal(g, e) {
            let r = self.recip(&den);
            self.reg.insert(e, r);
            return;
        }
        let d = self.fresh();
        self.reg.insert(e, d);
        if let Some(&p) = self.negations.get(&e) {
            self.ops.push(Op::Neg(d, self.r(p)));
            return;
        }
        match g.node(e) {
            Node::Const(_) | Node::Symbol(_) => unreachable!("handled above"),
            Node::Add(ts) => self.sum(d, ts),
            Node::Mul(fs) => self.product(d, fs),
            Node::Powi(b, n) => {
                let b = self.r(*b);
                let op = match n {
                    2 => Op::Sq(d, b),
                    -1 => Op::Div(d, self.constant(1.0), b),
                    _ => Op::Powi(d, b, *n),
                };
                self.ops.push(op);
            }
            Node::Func(f, a) => self.ops.push(Op::Func(d, self.r(*a), *f)),
            Node::Min([a, b]) => self.ops.push(Op::Min(d, self.r(*a), self.r(*b))),
            Node::Max([a, b]) => self.ops.push(Op::Max(d, self.r(*a), self.r(*b))),
            Node::Table(t, x) => self.table(d, t.0, 0, *x),
            Node::TableD1(t, x) => self.table(d, t.0, 1, *x),
            Node::TableD2(t, x) => self.table(d, t.0, 2, *x),
        }
    }

    fn sum(&mut self, d: u32, ts: &[Expr]) {
        let mut acc = self.r(ts[0]);
        for (i, &t) in ts.iter().enumerate().skip(1) {
            let dst = if i + 1 == ts.len() { d } else { self.fresh() };
            let op = if let Some(&p) = self.negations.get(&t).filter(|_| self.fused.contains(&t)) {
                Op::Sub(dst, acc, self.r(p))
            } else if self.fused.contains(&t) {
                let Node::Mul(fs) = self.g.node(t) else {
                    unreachable!("only products are fused")
                };
                Op::MulAdd(dst, acc, self.r(fs[0]), self.r(fs[1]))
            } else {
                Op::Add(dst, acc, self.r(t))
            };
            self.ops.push(op);
            acc = dst;
        }
    }

    /// `((c·f₁)·f₂)… / (d₁^k₁·d₂^k₂…)`, the last instruction writing `d`;
    /// a denominator of parameters as `((c·f₁)·f₂)… · r`.
    fn product(&mut self, d: u32, fs: &[Expr]) {
        let p = self.g.mul_parts(fs);
        let mut acc: Option<u32> = p.coef.map(|c| self.constant(c));
        let last_num = p.num.len();
        let has_den = !p.den.is_empty();
        if plan::reciprocal_den(self.g, &p) {
            if p.coef == Some(-1.0) && p.num.is_empty() {
                // −1/J, written `-r` by the code generator.
                let r = self.recip(&p.den);
                self.ops.push(Op::Neg(d, r));
                return;
            }
            for &f in &p.num {
                let x = self.r(f);
                acc = Some(match acc {
                    None => x,
                    Some(a) => {
                        let t = self.fresh();
                        self.ops.push(Op::Mul(t, a, x));
                        t
                    }
                });
            }
            let r = self.recip(&p.den);
            let a = acc.unwrap_or_else(|| self.constant(1.0));
            self.ops.push(Op::Mul(d, a, r));
            return;
        }
        for (i, &f) in p.num.iter().enumerate() {
            let x = self.r(f);
            let last = i + 1 == last_num && !has_den;
            acc = Some(match acc {
                None if last => {
                    self.ops.push(Op::Copy(d, x));
                    d
                }
                None => x,
                Some(a) => {
                    let t = if last { d } else { self.fresh() };
                    self.ops.push(Op::Mul(t, a, x));
                    t
                }
            });
        }
        if !has_den {
            if acc != Some(d) {
                // A bare coefficient (not canonical, but defined).
                let a = acc.unwrap_or_else(|| self.constant(1.0));
                self.ops.push(Op::Copy(d, a));
            }
            return;
        }
        let num = match acc {
            Some(a) => a,
            None => self.constant(1.0),
        };
        let den = self.denominator(&p.den);
        self.ops.push(Op::Div(d, num, den));
    }

    /// The register of `1 / den`, computed at the first call.
    fn recip(&mut self, den: &Den) -> u32 {
        if let Some(&r) = self.recips.get(den) {
            return r;
        }
        let x = self.denominator(den);
        let r = self.fresh();
        let one = self.constant(1.0);
        self.ops.push(Op::Div(r, one, x));
        self.recips.insert(den.clone(), r);
        r
    }

    /// `d₁^k₁·d₂^k₂…` into a register (a lone `d₁` is its own).
    fn denominator(&mut self, bases: &[(Expr, u32)]) -> u32 {
        let mut den: Option<u32> = None;
        for &(b, k) in bases {
            let x = self.r(b);
            let x = match k {
                1 => x,
                2 => {
                    let t = self.fresh();
                    self.ops.push(Op::Sq(t, x));
                    t
                }
                _ => {
                    let t = self.fresh();
                    self.ops.push(Op::Powi(t, x, k as i32));
                    t
                }
            };
            den = Some(match den {
                None => x,
                Some(prev) => {
                    let t = self.fresh();
                    self.ops.push(Op::Mul(t, prev, x));
                    t
                }
            });
        }
        den.expect("non-empty denominator")
    }

    fn table(&mut self, d: u32, id: usize, order: u8, x: Expr) {
        let g = self.g;
        let i = *self.table_slot.entry(id).or_insert_with(|| {
            self.tables.push(g.tables()[id].clone());
            (self.tables.len() - 1) as u32
        });
        self.ops.push(Op::Table(d, self.r(x), i, order));
    }
}
