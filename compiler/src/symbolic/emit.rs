//! Rust code for expressions, with common-subexpression elimination.
//!
//! The generated code is `no_std`: functions go through the runtime's math
//! module (`math::sqrt(x)`, never `x.sqrt()`), tables through
//! `math::pchip(&XS, &YS, &MS, x)`. It performs exactly the operations the
//! interpreter ([`Tape`](super::Tape)) performs, in the same order:
//!
//! * sums left to right in stored order; a term `c·x` with c < 0 is written
//!   `acc - |c| * x`, which rounds identically to `acc + (c * x)`;
//! * products `c * f₁ * f₂ / (d₁ * d₂)`, with `-f₁ * f₂` for c = −1;
//! * `powi(x, 2)` as `x * x`, `powi(x, 3)` as `x * x * x` (both exact
//!   re-statements of the runtime's `powi`), `powi(x, −1)` as `1.0 / x`,
//!   other exponents through `math::powi`;
//! * a denominator of parameters as a multiplication by its reciprocal,
//!   `a * r_J_a4`. With a [`ReciprocalCache`] ([`emit_locals_cached`], what
//!   the code generator uses) the reciprocal is a field of a struct the
//!   caller computes once per parameter change (`a * rc.r_J_a4`); without
//!   one it is `let r_J_a4 = 1.0 / p.J_a4;` at the top of the block if the
//!   block uses it more than once (else `a * (1.0 / p.J_a4)`). Either way
//!   the value is the same `1.0 / …` (see [`plan`](super::plan));
//! * a node whose negation is evaluated too as a temporary, the negation as
//!   `-t3` (or `acc - t3` in a sum) instead of the product again.
//!
//! Those two decisions ([`plan`](super::plan)) depend on the node only, not
//! on the block, so every block — and [`emit_expr`] without CSE — gives a
//! node the same bits.

use super::plan::{self, Den};
use super::{Expr, ExprGraph, Node, Symbol, TableId};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use std::collections::{HashMap, HashSet};

/// How generated code refers to the things outside the expressions.
pub trait Naming {
    /// The place expression of a symbol: `x[3]`, `p.c_b_eg1`, `u[0]`, `t`,
    /// or a local's ident.
    fn symbol(&self, s: Symbol) -> TokenStream;
    /// Paths of the `(xs, ys, slopes)` constants of a table.
    fn table(&self, id: TableId) -> (TokenStream, TokenStream, TokenStream);
    /// Path of the math module, e.g. `::orrery_runtime::math`.
    fn math(&self) -> TokenStream;
}

/// One statement `target = value;`.
#[derive(Clone, Debug)]
pub struct Assignment {
    /// The place assigned: `dx[3]`, `jac[2][5]`, `out.t_fc1`.
    pub target: TokenStream,
    /// The value.
    pub value: Expr,
}

/// Statements `let r_… = 1.0 / …;` for every reciprocal of parameters the
/// block uses more than once, then `let tN = …;` for every non-trivial node
/// used more than once (numbered in emission order from `t0`, each before
/// its first use), followed by `target = value;` for each assignment, in
/// order.
///
/// Trivial nodes, written out at each use, are constants, symbols and
/// constant multiples of a symbol (`-x[0]`, `2.0 * x[0]`). The base of a
/// square or cube written as `b * b` / `b * b * b` counts as used that many
/// times, so a compound base gets a temporary. If a local ident has the form
/// `t<digits>`, temporaries are named `t_0`, `t_1`, … instead.
pub fn emit_block(g: &ExprGraph, assignments: &[Assignment], naming: &dyn Naming) -> TokenStream {
    emit_locals(g, &[], assignments, naming)
}

/// Like [`emit_block`], preceded by `let <ident> = <expr>;` for each named
/// local, in the given order. A local's expression may reference earlier
/// locals as [`Symbol::Local`] (which `naming` maps to their idents); CSE
/// runs over the locals and the assignments together, and a node that is a
/// local's whole definition is referred to by the local's ident afterwards.
pub fn emit_locals(
    g: &ExprGraph,
    locals: &[(Ident, Expr)],
    assignments: &[Assignment],
    naming: &dyn Naming,
) -> TokenStream {
    locals_block(g, locals, assignments, naming, None)
}

/// Like [`emit_locals`], with every reciprocal of parameters read from
/// `cache` (registered there on first use) instead of computed in the
/// block: the block performs no division by parameters at all, and the
/// caller computes the cache's fields once per parameter change
/// ([`ReciprocalCache::definitions`]).
pub fn emit_locals_cached(
    g: &ExprGraph,
    locals: &[(Ident, Expr)],
    assignments: &[Assignment],
    naming: &dyn Naming,
    cache: &mut ReciprocalCache,
) -> TokenStream {
    locals_block(g, locals, assignments, naming, Some(cache))
}

fn locals_block(
    g: &ExprGraph,
    locals: &[(Ident, Expr)],
    assignments: &[Assignment],
    naming: &dyn Naming,
    cache: Option<&mut ReciprocalCache>,
) -> TokenStream {
    let roots: Vec<Expr> = locals
        .iter()
        .map(|(_, e)| *e)
        .chain(assignments.iter().map(|a| a.value))
        .collect();
    // Names in scope that a temporary must not shadow: the locals, and the
    // symbols that are plain identifiers (a state `omega_in`).
    let mut taken: HashSet<String> = locals.iter().map(|(i, _)| i.to_string()).collect();
    for n in g.reachable(&roots) {
        if let Node::Symbol(s) = g.node(n) {
            taken.insert(naming.symbol(*s).to_string());
        }
    }
    let clashes = |p: &str| {
        taken.iter().any(|n| {
            n.strip_prefix(p)
                .is_some_and(|r| !r.is_empty() && r.bytes().all(|b| b.is_ascii_digit()))
        })
    };
    let mut prefix = String::from("t");
    while clashes(&prefix) {
        prefix.push('_');
    }
    let mut em = Emitter::new(g, naming, prefix);
    em.taken = taken;
    em.cache = cache;
    em.negations = plan::negations(g, &[], &roots);
    em.count_uses(&roots);
    // Reciprocals used more than once, at the top (they read parameters
    // only), in a fixed order; none with a cache, which holds them all.
    let mut shared: Vec<Den> = em
        .recip_uses
        .iter()
        .filter(|&(_, &n)| n >= 2 && em.cache.is_none())
        .map(|(d, _)| d.clone())
        .collect();
    shared.sort_unstable();
    for den in &shared {
        em.bind_reciprocal(den);
    }
    for (ident, e) in locals {
        let (value, _) = if em.names.contains_key(e) || em.cheap(*e) {
            em.emit(*e)
        } else {
            em.expand(*e)
        };
        em.stmts.extend(quote! { let #ident = #value; });
        if !em.cheap(*e) {
            em.names.entry(*e).or_insert_with(|| quote! { #ident });
        }
    }
    for a in assignments {
        let (value, _) = em.emit(a.value);
        let target = &a.target;
        em.stmts.extend(quote! { #target = #value; });
    }
    em.stmts
}

/// A single expression, without CSE (a shared subexpression is written out
/// at each use).
pub fn emit_expr(g: &ExprGraph, e: Expr, naming: &dyn Naming) -> TokenStream {
    Emitter::new(g, naming, String::from("t")).emit(e).0
}

/// Binding strength of an emitted Rust expression.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum,
    Product,
    Unary,
    Atom,
}

fn wrap((ts, p): (TokenStream, Prec), min: Prec) -> TokenStream {
    if p < min {
        quote! { (#ts) }
    } else {
        ts
    }
}

/// An `f64` literal that round-trips exactly (shortest digits, always with a
/// decimal point or exponent).
fn literal(v: f64) -> (TokenStream, Prec) {
    if v.is_nan() {
        (quote! { f64::NAN }, Prec::Atom)
    } else if v == f64::INFINITY {
        (quote! { f64::INFINITY }, Prec::Atom)
    } else if v == f64::NEG_INFINITY {
        (quote! { f64::NEG_INFINITY }, Prec::Atom)
    } else if v.is_sign_negative() {
        let t = literal(-v).0;
        (quote! { -#t }, Prec::Unary)
    } else {
        let text = format!("{v:?}");
        let lit: Literal = text.parse().unwrap_or_else(|_| Literal::f64_unsuffixed(v));
        (quote! { #lit }, Prec::Atom)
    }
}

fn int_literal(n: i64) -> TokenStream {
    let lit = Literal::u64_unsuffixed(n.unsigned_abs());
    if n < 0 {
        quote! { -#lit }
    } else {
        quote! { #lit }
    }
}

struct Emitter<'a> {
    g: &'a ExprGraph,
    naming: &'a dyn Naming,
    math: TokenStream,
    /// References per node in the emitted code (empty: no CSE).
    uses: HashMap<Expr, u32>,
    /// Nodes already bound to a name (temporaries and locals).
    names: HashMap<Expr, TokenStream>,
    /// Negations written as `-P`: N → P ([`plan::negations`]; empty: no CSE).
    negations: HashMap<Expr, Expr>,
    /// References per reciprocal of parameters in the emitted code.
    recip_uses: HashMap<Den, u32>,
    /// Reciprocals bound to a `let`.
    recip_names: HashMap<Den, TokenStream>,
    /// Identifiers a new `let` must not take.
    taken: HashSet<String>,
    /// Reciprocals named by number so far.
    unnamed_recips: usize,
    /// Where reciprocals of parameters are read from, if not computed here.
    cache: Option<&'a mut ReciprocalCache>,
    stmts: TokenStream,
    next: usize,
    prefix: String,
}

impl<'a> Emitter<'a> {
    fn new(g: &'a ExprGraph, naming: &'a dyn Naming, prefix: String) -> Self {
        Emitter {
            g,
            naming,
            math: naming.math(),
            uses: HashMap::new(),
            names: HashMap::new(),
            negations: HashMap::new(),
            recip_uses: HashMap::new(),
            recip_names: HashMap::new(),
            taken: HashSet::new(),
            unnamed_recips: 0,
            cache: None,
            stmts: TokenStream::new(),
            next: 0,
            prefix,
        }
    }

    /// Nodes never worth a temporary: constants, symbols, `c·symbol`.
    fn cheap(&self, e: Expr) -> bool {
        plan::cheap(self.g, e)
    }

    /// Count how often each node is written in the emitted code if every node
    /// is expanded once. A power written as repeated multiplication counts
    /// its base that many times, so a compound base becomes a temporary. A
    /// reference to a reciprocal of parameters (a product's denominator, or
    /// a node `1/J`) counts for the reciprocal; a negation refers to its
    /// positive counterpart only.
    fn count_uses(&mut self, roots: &[Expr]) {
        self.count_uses_with(roots, Vec::new());
    }

    /// [`Emitter::count_uses`] with reciprocals `dens` as further roots.
    fn count_uses_with(&mut self, roots: &[Expr], mut dens: Vec<Den>) {
        let g = self.g;
        let mut done: HashSet<Expr> = HashSet::new();
        let mut stack: Vec<Expr> = Vec::new();
        let weight = |k: u32| if k == 2 || k == 3 { k } else { 1 };
        let mut refs: Vec<(Expr, u32)> = Vec::new();
        for &r in roots {
            match plan::as_reciprocal(g, r) {
                Some(den) => dens.push(den),
                None => {
                    *self.uses.entry(r).or_default() += 1;
                    stack.push(r);
                }
            }
        }
        loop {
            // A reciprocal seen for the first time refers to its bases.
            for den in dens.drain(..) {
                let n = self.recip_uses.entry(den.clone()).or_default();
                *n += 1;
                // A cached reciprocal's bases are evaluated by the cache.
                if *n == 1 && self.cache.is_none() {
                    for &(b, k) in &den {
                        *self.uses.entry(b).or_default() += weight(k);
                        stack.push(b);
                    }
                }
            }
            let Some(e) = stack.pop() else { break };
            if !done.insert(e) {
                continue;
            }
            refs.clear();
            match g.node(e) {
                _ if self.negations.contains_key(&e) => refs.push((self.negations[&e], 1)),
                Node::Mul(fs) => {
                    let p = g.mul_parts(fs);
                    refs.extend(p.num.iter().map(|&f| (f, 1)));
                    if plan::reciprocal_den(g, &p) {
                        dens.push(p.den);
                    } else {
                        refs.extend(p.den.iter().map(|&(b, k)| (b, weight(k))));
                    }
                }
                Node::Powi(b, n) if *n > 0 => refs.push((*b, weight(n.unsigned_abs()))),
                node => refs.extend(node.children().iter().map(|&c| (c, 1))),
            }
            for &(c, w) in &refs {
                if let Some(den) = plan::as_reciprocal(g, c) {
                    dens.push(den);
                    continue;
                }
                *self.uses.entry(c).or_default() += w;
                if !done.contains(&c) {
                    stack.push(c);
                }
            }
        }
    }

    /// Whether `e` gets a temporary: used more than once, not cheap, not a
    /// negation (written `-t`) nor a reciprocal (named on its own).
    fn is_temp(&self, e: Expr) -> bool {
        self.uses.get(&e).is_some_and(|&n| n >= 2)
            && !self.cheap(e)
            && !self.negations.contains_key(&e)
            && plan::as_reciprocal(self.g, e).is_none()
    }

    /// `1 / den` as an operand: its name if bound, else written out.
    fn reciprocal(&mut self, den: &Den) -> (TokenStream, Prec) {
        if let Some(name) = self.recip_names.get(den) {
            return (name.clone(), Prec::Atom);
        }
        if let Some(cache) = self.cache.as_deref_mut() {
            return (cache.slot(self.g, self.naming, den), Prec::Atom);
        }
        let d = wrap(self.denominator(den), Prec::Unary);
        (quote! { 1.0 / #d }, Prec::Product)
    }

    /// `let r_… = 1.0 / den;`, named after its bases: parameters by their
    /// field (`r_J_a4`, `r_J_a1_J_b2`, `r_L_vehicle_pow2`), a compound base
    /// by its temporary (`r_J_in_t0`); numbered (`r_0`) if a base has no
    /// name.
    fn bind_reciprocal(&mut self, den: &Den) {
        // Emitting the value first binds the temporaries of its bases.
        let value = self.reciprocal(den).0;
        let parts = reciprocal_name(self.g, self.naming, den, |b| {
            self.names.get(&b).map(|n| n.to_string())
        });
        let mut name = match parts {
            Some(name) => name,
            None => {
                self.unnamed_recips += 1;
                format!("r_{}", self.unnamed_recips - 1)
            }
        };
        while self.taken.contains(&name) {
            name.push('_');
        }
        self.taken.insert(name.clone());
        let id = format_ident!("{name}");
        self.stmts.extend(quote! { let #id = #value; });
        self.recip_names.insert(den.clone(), quote! { #id });
    }

    /// `e` as an operand: its name if bound, a new temporary if it is used
    /// more than once, else written out.
    fn emit(&mut self, e: Expr) -> (TokenStream, Prec) {
        if let Some(name) = self.names.get(&e) {
            return (name.clone(), Prec::Atom);
        }
        if self.is_temp(e) {
            let value = self.expand(e).0;
            let id = format_ident!("{}{}", self.prefix, self.next);
            self.next += 1;
            self.stmts.extend(quote! { let #id = #value; });
            let name = quote! { #id };
            self.names.insert(e, name.clone());
            return (name, Prec::Atom);
        }
        self.expand(e)
    }

    /// `e` written out (its operands through [`Emitter::emit`]).
    fn expand(&mut self, e: Expr) -> (TokenStream, Prec) {
        let g = self.g;
        let math = self.math.clone();
        if let Some(&p) = self.negations.get(&e) {
            let p = wrap(self.emit(p), Prec::Unary);
            return (quote! { -#p }, Prec::Unary);
        }
        if let Some(den) = plan::as_reciprocal(g, e) {
            return self.reciprocal(&den);
        }
        match g.node(e) {
            Node::Const(v) => literal(*v),
            Node::Symbol(s) => (self.naming.symbol(*s), Prec::Atom),
            Node::Add(ts) => self.sum(ts),
            Node::Mul(fs) => self.product(fs, false),
            Node::Powi(b, n) => self.power(*b, i64::from(*n)),
            Node::Func(f, a) => {
                let a = self.emit(*a).0;
                let name = format_ident!("{}", f.name());
                (quote! { #math::#name(#a) }, Prec::Atom)
            }
            Node::Min([a, b]) => {
                let (a, b) = (self.emit(*a).0, self.emit(*b).0);
                (quote! { #math::min(#a, #b) }, Prec::Atom)
            }
            Node::Max([a, b]) => {
                let (a, b) = (self.emit(*a).0, self.emit(*b).0);
                (quote! { #math::max(#a, #b) }, Prec::Atom)
            }
            Node::Table(t, x) => self.table(*t, *x, "pchip"),
            Node::TableD1(t, x) => self.table(*t, *x, "pchip_d1"),
            Node::TableD2(t, x) => self.table(*t, *x, "pchip_d2"),
        }
    }

    fn table(&mut self, id: TableId, x: Expr, f: &str) -> (TokenStream, Prec) {
        let x = self.emit(x).0;
        let (xs, ys, ms) = self.naming.table(id);
        let math = &self.math;
        let f = format_ident!("{f}");
        (quote! { #math::#f(&#xs, &#ys, &#ms, #x) }, Prec::Atom)
    }

    fn sum(&mut self, ts: &[Expr]) -> (TokenStream, Prec) {
        let g = self.g;
        let mut acc = self.emit(ts[0]).0;
        for &t in &ts[1..] {
            let negative = g.coefficient(t) < 0.0;
            acc = match g.node(t) {
                Node::Const(c) if negative => {
                    let c = literal(-c).0;
                    quote! { #acc - #c }
                }
                _ if !self.names.contains_key(&t) && self.negations.contains_key(&t) => {
                    let p = wrap(self.emit(self.negations[&t]), Prec::Product);
                    quote! { #acc - #p }
                }
                Node::Mul(fs) if negative && !self.names.contains_key(&t) && !self.is_temp(t) => {
                    let m = wrap(self.product(fs, true), Prec::Product);
                    quote! { #acc - #m }
                }
                _ => {
                    let x = wrap(self.emit(t), Prec::Product);
                    quote! { #acc + #x }
                }
            };
        }
        (acc, Prec::Sum)
    }

    /// A product; with `abs_coef` the coefficient's sign is dropped (the
    /// caller writes a minus).
    fn product(&mut self, fs: &[Expr], abs_coef: bool) -> (TokenStream, Prec) {
        let p = self.g.mul_parts(fs);
        let coef = p
            .coef
            .map(|c| if abs_coef { c.abs() } else { c })
            .filter(|&c| c != 1.0);
        let by_reciprocal = plan::reciprocal_den(self.g, &p);
        if by_reciprocal && p.num.is_empty() {
            match coef {
                None => return self.reciprocal(&p.den),
                // −1/J: the sign flip the interpreter performs too.
                Some(-1.0) => {
                    let r = wrap(self.reciprocal(&p.den), Prec::Unary);
                    return (quote! { -#r }, Prec::Unary);
                }
                Some(_) => {}
            }
        }
        let neg = coef == Some(-1.0);
        let mut acc: Option<(TokenStream, Prec)> = match coef {
            Some(c) if !neg => Some(literal(c)),
            _ => None,
        };
        for &f in &p.num {
            let x = self.emit(f);
            acc = Some(match acc {
                None if neg => {
                    let x = wrap(x, Prec::Unary);
                    (quote! { -#x }, Prec::Unary)
                }
                None => x,
                Some(a) => {
                    let a = wrap(a, Prec::Product);
                    let x = wrap(x, Prec::Unary);
                    (quote! { #a * #x }, Prec::Product)
                }
            });
        }
        let acc = acc.unwrap_or_else(|| literal(coef.unwrap_or(1.0)));
        if p.den.is_empty() {
            return acc;
        }
        let num = wrap(acc, Prec::Product);
        if by_reciprocal {
            let r = wrap(self.reciprocal(&p.den), Prec::Unary);
            return (quote! { #num * #r }, Prec::Product);
        }
        let den = wrap(self.denominator(&p.den), Prec::Unary);
        (quote! { #num / #den }, Prec::Product)
    }

    /// `d₁^k₁ * d₂^k₂ …` (k = 1 written as the base alone).
    fn denominator(&mut self, bases: &[(Expr, u32)]) -> (TokenStream, Prec) {
        let mut den: Option<(TokenStream, Prec)> = None;
        for &(b, k) in bases {
            let x = self.power(b, i64::from(k));
            den = Some(match den {
                None => x,
                Some(d) => {
                    let d = wrap(d, Prec::Product);
                    let x = wrap(x, Prec::Unary);
                    (quote! { #d * #x }, Prec::Product)
                }
            });
        }
        den.expect("non-empty denominator")
    }

    /// `bⁿ` (n ≠ 0), written as the runtime's `powi` computes it.
    fn power(&mut self, b: Expr, n: i64) -> (TokenStream, Prec) {
        let (bt, bp) = self.emit(b);
        let math = &self.math;
        match n {
            1 => (bt, bp),
            -1 => {
                let bt = wrap((bt, bp), Prec::Unary);
                (quote! { 1.0 / #bt }, Prec::Product)
            }
            2 if bp == Prec::Atom => (quote! { #bt * #bt }, Prec::Product),
            3 if bp == Prec::Atom => (quote! { #bt * #bt * #bt }, Prec::Product),
            _ => {
                let n = int_literal(n);
                (quote! { #math::powi(#bt, #n) }, Prec::Atom)
            }
        }
    }
}

/// `r_` and the names of a denominator's bases: parameters by their field
/// (`r_J_a4`, `r_J_a1_J_b2`, `r_L_vehicle_pow2`), a compound base by the
/// name `compound` gives it (`r_J_in_t0`); `None` if it gives none.
fn reciprocal_name(
    g: &ExprGraph,
    naming: &dyn Naming,
    den: &Den,
    compound: impl Fn(Expr) -> Option<String>,
) -> Option<String> {
    let parts: Option<Vec<String>> = den
        .iter()
        .map(|&(b, k)| {
            let text = match g.as_symbol(b) {
                Some(s) => naming.symbol(s).to_string(),
                None => compound(b)?,
            };
            let last = text.rsplit('.').next().unwrap_or(&text);
            let mut part: String = last
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                .collect();
            part = part
                .split('_')
                .filter(|w| !w.is_empty())
                .collect::<Vec<_>>()
                .join("_");
            if k > 1 {
                part.push_str(&format!("_pow{k}"));
            }
            (!part.is_empty()).then_some(part)
        })
        .collect();
    parts.map(|p| format!("r_{}", p.join("_")))
}

/// The reciprocals of parameters that blocks emitted with
/// [`emit_locals_cached`] read, one field each: `1/(J₁·J₂)` as `rc.r_J1_J2`
/// (a field named after the parameters of the denominator, or numbered,
/// `r_3`, when a base is compound).
///
/// Why a cache: a reciprocal depends on parameters only, so it changes
/// only when they do (issue 11, item 2). Blocks that share the cache agree
/// on every field, and [`ReciprocalCache::definitions`] computes each as
/// the same `1.0 / …` the uncached emitter writes, so a field has the bits
/// of the reciprocal computed in place.
#[derive(Debug)]
pub struct ReciprocalCache {
    /// The struct the fields are read from (`rc`).
    place: TokenStream,
    /// Denominator and field, in order of first use.
    slots: Vec<(Den, Ident)>,
    index: HashMap<Den, usize>,
    taken: HashSet<String>,
    /// Fields named by number so far.
    unnamed: usize,
}

impl ReciprocalCache {
    /// An empty cache whose fields are read as `<place>.<field>`.
    pub fn new(place: TokenStream) -> Self {
        ReciprocalCache {
            place,
            slots: Vec::new(),
            index: HashMap::new(),
            taken: HashSet::new(),
            unnamed: 0,
        }
    }

    /// The fields with their values as text (`1/J_a4`, `1/(J_a1·J_b2)`,
    /// `1/(k + 1)`), in order of first use; symbols are named by `name`.
    pub fn fields(&self, g: &ExprGraph, name: &dyn Fn(Symbol) -> String) -> Vec<(Ident, String)> {
        self.slots
            .iter()
            .map(|(den, field)| {
                let atom = |b: Expr| g.as_symbol(b).is_some();
                let text: Vec<String> = den
                    .iter()
                    .map(|&(b, k)| {
                        let t = g.display(b, name);
                        match (atom(b), k) {
                            (_, 1) if den.len() == 1 => t,
                            (true, 1) => t,
                            (true, _) => format!("{t}^{k}"),
                            (false, 1) => format!("({t})"),
                            (false, _) => format!("({t})^{k}"),
                        }
                    })
                    .collect();
                let simple = den.len() == 1 && den[0].1 == 1 && atom(den[0].0);
                let text = text.join("·");
                let value = if simple {
                    format!("1/{text}")
                } else {
                    format!("1/({text})")
                };
                (field.clone(), value)
            })
            .collect()
    }

    /// `let <field> = 1.0 / …;` for every field, in order, after the
    /// temporaries their denominators share (CSE over all of them).
    pub fn definitions(&self, g: &ExprGraph, naming: &dyn Naming) -> TokenStream {
        let mut em = Emitter::new(g, naming, String::from("t"));
        em.taken = self.taken.clone();
        // Each denominator once, as the uncached emitter counts it.
        em.count_uses_with(&[], self.slots.iter().map(|(d, _)| d.clone()).collect());
        for (den, field) in &self.slots {
            let value = em.reciprocal(den).0;
            em.stmts.extend(quote! { let #field = #value; });
        }
        em.stmts
    }

    /// The place of `1 / den`, registering a field on first use.
    fn slot(&mut self, g: &ExprGraph, naming: &dyn Naming, den: &Den) -> TokenStream {
        let i = match self.index.get(den) {
            Some(&i) => i,
            None => {
                let named = reciprocal_name(g, naming, den, |_| None);
                let mut name = named.unwrap_or_else(|| {
                    self.unnamed += 1;
                    format!("r_{}", self.unnamed - 1)
                });
                while self.taken.contains(&name) {
                    name.push('_');
                }
                self.taken.insert(name.clone());
                self.slots.push((den.clone(), format_ident!("{name}")));
                self.index.insert(den.clone(), self.slots.len() - 1);
                self.slots.len() - 1
            }
        };
        let place = &self.place;
        let field = &self.slots[i].1;
        quote! { #place.#field }
    }
}
