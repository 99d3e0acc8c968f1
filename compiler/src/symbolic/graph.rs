//! Node storage, hash-consing, traversals and substitution.

use super::{Expr, Node, Symbol, Table, TableId};
use std::collections::{BTreeSet, HashMap, HashSet};
use std::hash::{Hash, Hasher};

impl PartialEq for Node {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Node::Const(a), Node::Const(b)) => a.to_bits() == b.to_bits(),
            (Node::Symbol(a), Node::Symbol(b)) => a == b,
            (Node::Add(a), Node::Add(b)) | (Node::Mul(a), Node::Mul(b)) => a == b,
            (Node::Powi(a, n), Node::Powi(b, m)) => a == b && n == m,
            (Node::Func(f, a), Node::Func(g, b)) => f == g && a == b,
            (Node::Min(a), Node::Min(b)) | (Node::Max(a), Node::Max(b)) => a == b,
            (Node::Table(s, a), Node::Table(t, b))
            | (Node::TableD1(s, a), Node::TableD1(t, b))
            | (Node::TableD2(s, a), Node::TableD2(t, b)) => s == t && a == b,
            _ => false,
        }
    }
}

impl Eq for Node {}

impl Hash for Node {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(self).hash(state);
        match self {
            Node::Const(v) => v.to_bits().hash(state),
            Node::Symbol(s) => s.hash(state),
            Node::Add(ts) | Node::Mul(ts) => ts.hash(state),
            Node::Powi(a, n) => {
                a.hash(state);
                n.hash(state);
            }
            Node::Func(f, a) => {
                f.hash(state);
                a.hash(state);
            }
            Node::Min(ab) | Node::Max(ab) => ab.hash(state),
            Node::Table(t, a) | Node::TableD1(t, a) | Node::TableD2(t, a) => {
                t.hash(state);
                a.hash(state);
            }
        }
    }
}

/// A hash-consed expression DAG (see the [module docs](super)).
#[derive(Clone, Debug, Default)]
pub struct ExprGraph {
    nodes: Vec<Node>,
    /// Per node, the union of [`symbol_bit`] over its symbols: a clear bit
    /// proves independence of every symbol mapped to it.
    masks: Vec<u64>,
    /// Per node, whether it depends on parameters and constants only (no
    /// state, input, time or local): a denominator made of such nodes is
    /// evaluated as a multiplication by its reciprocal (see
    /// [`emit`](super::emit)).
    param_only: Vec<bool>,
    index: HashMap<Node, Expr>,
    tables: Vec<Table>,
    pub(super) diff_memo: HashMap<(Expr, Symbol), Expr>,
}

/// A product split into coefficient, numerator and denominator, the way it is
/// evaluated: `((coef·num₀)·num₁)… / (den₀^k₀ · den₁^k₁ …)`.
pub(crate) struct MulParts {
    /// The constant coefficient, if any (never 1).
    pub coef: Option<f64>,
    /// Numerator factors (including powers with positive exponents).
    pub num: Vec<Expr>,
    /// Denominator bases with their (positive) exponents.
    pub den: Vec<(Expr, u32)>,
}

impl ExprGraph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes created so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether no node has been created yet.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind a handle.
    pub fn node(&self, e: Expr) -> &Node {
        &self.nodes[e.index()]
    }

    /// Return the existing handle for `node`, or add it. `node` must already be
    /// canonical; only the smart constructors call this.
    pub(super) fn intern(&mut self, node: Node) -> Expr {
        if let Some(&e) = self.index.get(&node) {
            return e;
        }
        debug_assert!(node.children().iter().all(|c| c.index() < self.nodes.len()));
        let e = Expr(u32::try_from(self.nodes.len()).expect("expression graph exceeds 2³² nodes"));
        let mask = match &node {
            Node::Symbol(s) => symbol_bit(*s),
            n => n
                .children()
                .iter()
                .fold(0, |m, c| m | self.masks[c.index()]),
        };
        let param_only = match &node {
            Node::Const(_) | Node::Symbol(Symbol::Param(_)) => true,
            Node::Symbol(_) => false,
            n => n.children().iter().all(|c| self.param_only[c.index()]),
        };
        self.masks.push(mask);
        self.param_only.push(param_only);
        self.nodes.push(node.clone());
        self.index.insert(node, e);
        e
    }

    /// Register a table for use with [`ExprGraph::table`].
    pub fn add_table(&mut self, t: Table) -> TableId {
        self.tables.push(t);
        TableId(self.tables.len() - 1)
    }

    /// The table registered under `id`.
    pub fn table_data(&self, id: TableId) -> &Table {
        &self.tables[id.0]
    }

    /// All registered tables, indexed by [`TableId`].
    pub fn tables(&self) -> &[Table] {
        &self.tables
    }

    /// The value of a constant node.
    pub fn as_const(&self, e: Expr) -> Option<f64> {
        match self.node(e) {
            Node::Const(v) => Some(*v),
            _ => None,
        }
    }

    /// Whether `e` is the constant 0 (either sign).
    pub fn is_zero(&self, e: Expr) -> bool {
        self.as_const(e) == Some(0.0)
    }

    /// Whether `e` depends on parameters and constants only.
    pub fn is_param_only(&self, e: Expr) -> bool {
        self.param_only[e.index()]
    }

    /// The symbol of a symbol node.
    pub fn as_symbol(&self, e: Expr) -> Option<Symbol> {
        match self.node(e) {
            Node::Symbol(s) => Some(*s),
            _ => None,
        }
    }

    /// Whether `s` occurs in `e`.
    pub fn depends_on(&self, e: Expr, s: Symbol) -> bool {
        let bit = symbol_bit(s);
        let mut seen = HashSet::new();
        let mut stack = vec![e];
        while let Some(n) = stack.pop() {
            if !self.may_depend(n, bit) || !seen.insert(n) {
                continue;
            }
            match self.node(n) {
                Node::Symbol(t) if *t == s => return true,
                node => stack.extend_from_slice(node.children()),
            }
        }
        false
    }

    /// False only if `e` certainly does not contain a symbol with this
    /// [`symbol_bit`].
    pub(super) fn may_depend(&self, e: Expr, bit: u64) -> bool {
        self.masks[e.index()] & bit != 0
    }

    /// Every symbol occurring in `e`.
    pub fn symbols(&self, e: Expr) -> BTreeSet<Symbol> {
        let mut out = BTreeSet::new();
        for n in self.reachable(&[e]) {
            if let Node::Symbol(s) = self.node(n) {
                out.insert(*s);
            }
        }
        out
    }

    /// The sub-DAG reachable from `roots`, in ascending (topological) order.
    pub fn reachable(&self, roots: &[Expr]) -> Vec<Expr> {
        self.reachable_by(
            roots,
            |n, out| out.extend_from_slice(n.children()),
            |_| false,
        )
    }

    /// Reachable nodes following `children`, not descending into nodes for
    /// which `stop` holds (they are included themselves); ascending order.
    pub(super) fn reachable_by(
        &self,
        roots: &[Expr],
        mut children: impl FnMut(&Node, &mut Vec<Expr>),
        mut stop: impl FnMut(Expr) -> bool,
    ) -> Vec<Expr> {
        let mut seen = HashSet::new();
        let mut stack: Vec<Expr> = roots.to_vec();
        let mut out = Vec::new();
        let mut kids = Vec::new();
        while let Some(n) = stack.pop() {
            if !seen.insert(n) {
                continue;
            }
            out.push(n);
            if stop(n) {
                continue;
            }
            kids.clear();
            children(self.node(n), &mut kids);
            stack.extend(kids.iter().copied().filter(|k| !seen.contains(k)));
        }
        out.sort_unstable();
        out
    }

    /// Replace symbols: every `Symbol(s)` with `f(s) = Some(r)` becomes `r`,
    /// and the expression is rebuilt (and re-simplified) above it. Each node
    /// of `e` is visited once; `f` is called once per distinct symbol. The
    /// replacements are not themselves substituted into: to inline locals
    /// that use earlier locals, inline the definitions in order first.
    pub fn substitute(&mut self, e: Expr, f: &mut dyn FnMut(Symbol) -> Option<Expr>) -> Expr {
        let order = self.reachable(&[e]);
        let mut map: HashMap<Expr, Expr> = HashMap::with_capacity(order.len());
        for n in order {
            let node = self.node(n).clone();
            let new = match node {
                Node::Symbol(s) => f(s).unwrap_or(n),
                Node::Const(_) => n,
                _ if node.children().iter().all(|c| map[c] == *c) => n,
                _ => self.rebuild(&node, &|c| map[&c]),
            };
            map.insert(n, new);
        }
        map[&e]
    }

    /// `node` with its children mapped through `m`, rebuilt with the smart
    /// constructors.
    pub(super) fn rebuild(&mut self, node: &Node, m: &dyn Fn(Expr) -> Expr) -> Expr {
        match node {
            Node::Const(v) => self.constant(*v),
            Node::Symbol(s) => self.symbol(*s),
            Node::Add(ts) => {
                let ts: Vec<Expr> = ts.iter().map(|&t| m(t)).collect();
                self.sum(&ts)
            }
            Node::Mul(fs) => {
                let fs: Vec<Expr> = fs.iter().map(|&f| m(f)).collect();
                self.product(&fs)
            }
            Node::Powi(a, n) => self.powi(m(*a), *n),
            Node::Func(f, a) => self.func(*f, m(*a)),
            Node::Min([a, b]) => self.min(m(*a), m(*b)),
            Node::Max([a, b]) => self.max(m(*a), m(*b)),
            Node::Table(t, a) => self.table(*t, m(*a)),
            Node::TableD1(t, a) => self.table_d1(*t, m(*a)),
            Node::TableD2(t, a) => self.table_d2(*t, m(*a)),
        }
    }

    /// Split the factors of a `Mul` node the way it is evaluated.
    pub(crate) fn mul_parts(&self, fs: &[Expr]) -> MulParts {
        let (coef, factors) = match fs.first().map(|&f| self.node(f)) {
            Some(Node::Const(c)) => (Some(*c), &fs[1..]),
            _ => (None, fs),
        };
        let mut num = Vec::with_capacity(factors.len());
        let mut den = Vec::new();
        for &f in factors {
            match self.node(f) {
                Node::Powi(b, n) if *n < 0 => den.push((*b, n.unsigned_abs())),
                _ => num.push(f),
            }
        }
        MulParts { coef, num, den }
    }

    /// The numeric coefficient of a term (1 unless it is a product with a
    /// constant coefficient, or a constant).
    pub(crate) fn coefficient(&self, e: Expr) -> f64 {
        match self.node(e) {
            Node::Const(c) => *c,
            Node::Mul(fs) => self.as_const(fs[0]).unwrap_or(1.0),
            _ => 1.0,
        }
    }
}

/// The bit of a symbol in the dependency masks: states (the usual variables
/// of differentiation) get bits 0–39 by index, everything else shares the
/// other 24 by hash.
pub(super) fn symbol_bit(s: Symbol) -> u64 {
    let spread = |kind: u64, i: usize| {
        let h = (kind.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i as u64))
            .wrapping_mul(0xBF58_476D_1CE4_E5B9);
        40 + (h >> 32) % 24
    };
    let bit = match s {
        Symbol::State(i) => (i % 40) as u64,
        Symbol::Param(i) => spread(1, i),
        Symbol::Input(i) => spread(2, i),
        Symbol::Time => spread(3, 0),
        Symbol::Local(i) => spread(4, i),
    };
    1 << bit
}
