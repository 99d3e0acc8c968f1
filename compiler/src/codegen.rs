//! Rust code generation: the equations become a monomorphic, `no_std`,
//! allocation-free model implementing `orrery_runtime::System` (fixed-size
//! arrays, inputs from its `InputSignals`) and `orrery_runtime::Model`
//! (slices, explicit inputs, the model description).
//!
//! The generated module holds the state layout (named indices), a `Params`
//! struct with the declaration's defaults (topology is compile-time, numbers
//! are not), the Jacobian's sparsity pattern as a `const`, the equation
//! listing, the named outputs, the `DESCRIPTION` static, and the model
//! struct generic over its input signals. Each function (rhs, Jacobian,
//! ∂f/∂t, outputs) has one body, a private `fn` over
//! `(params, rc, t, x, u, du)`, that both trait implementations call.
//!
//! `rc` is the model's `Reciprocals`: every reciprocal of parameters the
//! bodies use (`1/J`, `1/(k + 1)`), computed from the parameters when they
//! change, not at every call (issue 11, item 2). That is why the model's
//! parameters are a private field behind `params()`, `set_params`,
//! `params_mut()` (a guard that recomputes on drop) and `Model::set_param`:
//! a public field assigned directly would leave `rc` stale. A leaked guard
//! cannot either: the model holds no `rc` while a guard is out, and a call
//! without one computes it for that call.

use crate::Compiled;
use crate::describe::OwnedDescription;
use crate::equations::Equations;
use crate::symbolic::{
    Assignment, ExprGraph, Naming, ReciprocalCache, Symbol, TableId, emit_locals_cached,
};
use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::BTreeSet;

/// How the generated code refers to the outside world.
#[derive(Clone, Debug)]
pub struct CodegenOptions {
    /// Path of the runtime crate as seen from the generated code
    /// (`::orrery_runtime`, or `::orrery::runtime` through the facade).
    pub runtime: TokenStream,
    /// Visibility of the generated module and struct.
    pub vis: TokenStream,
}

impl Default for CodegenOptions {
    fn default() -> Self {
        CodegenOptions {
            runtime: quote!(::orrery_runtime),
            vis: quote!(pub),
        }
    }
}

/// The snake-case module name for a model name: `NineSpeed` → `nine_speed`.
pub fn module_name(model: &str) -> String {
    let mut out = String::new();
    for (i, ch) in model.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(ch.to_ascii_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

struct ModelNaming<'a> {
    eq: &'a Equations,
    runtime: &'a TokenStream,
}

impl ModelNaming<'_> {
    fn table_idents(&self, id: TableId) -> (Ident, Ident, Ident) {
        let name = self.eq.graph.table_data(id).name.to_uppercase();
        (
            format_ident!("{}_X", name),
            format_ident!("{}_Y", name),
            format_ident!("{}_M", name),
        )
    }
}

impl Naming for ModelNaming<'_> {
    fn symbol(&self, s: Symbol) -> TokenStream {
        let m = self.eq.inputs.len();
        match s {
            Symbol::State(i) => ident(&self.eq.states[i].name).into_token_stream(),
            Symbol::Param(i) => {
                let f = ident(&self.eq.params[i].name);
                quote!(params.#f)
            }
            Symbol::Input(k) if k < m => ident(&self.eq.inputs[k].name).into_token_stream(),
            Symbol::Input(k) => {
                format_ident!("d_{}", self.eq.inputs[k - m].name).into_token_stream()
            }
            Symbol::Time => quote!(t),
            Symbol::Local(i) => ident(&self.eq.locals[i].name).into_token_stream(),
        }
    }

    fn table(&self, id: TableId) -> (TokenStream, TokenStream, TokenStream) {
        let (x, y, m) = self.table_idents(id);
        (quote!(#x), quote!(#y), quote!(#m))
    }

    fn math(&self) -> TokenStream {
        let rt = self.runtime;
        quote!(#rt::math)
    }
}

use quote::ToTokens;

fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// Locals that the given roots need (transitively), in definition order.
fn needed_locals(eq: &Equations, roots: &[crate::symbolic::Expr]) -> Vec<usize> {
    let mut needed = BTreeSet::new();
    let mut stack: Vec<usize> = Vec::new();
    for &r in roots {
        for s in eq.graph.symbols(r) {
            if let Symbol::Local(i) = s {
                stack.push(i);
            }
        }
    }
    while let Some(i) = stack.pop() {
        if needed.insert(i) {
            for s in eq.graph.symbols(eq.locals[i].expr) {
                if let Symbol::Local(j) = s {
                    stack.push(j);
                }
            }
        }
    }
    needed.into_iter().collect()
}

fn doc_attrs(lines: &[String]) -> TokenStream {
    lines
        .iter()
        .map(|l| {
            let l = format!(" {}", l.trim_start());
            quote!(#[doc = #l])
        })
        .collect()
}

/// Generates the model module.
pub fn generate(c: &Compiled, opts: &CodegenOptions) -> TokenStream {
    let (eq, ex, docs) = (&c.equations, &c.expanded, &c.docs);
    let listing = c.listing();
    let listing = listing.as_str();
    let rt = &opts.runtime;
    let vis = &opts.vis;
    let naming = ModelNaming { eq, runtime: rt };
    let g: &ExprGraph = &eq.graph;
    let model = ident(&eq.name);
    let module = ident(&module_name(&eq.name));
    let n = lit(eq.states.len());
    let m = lit(eq.inputs.len());
    let k_out = lit(eq.locals.len());
    let model_docs = doc_attrs(docs);

    // State layout.
    let state_consts = eq.states.iter().enumerate().map(|(i, s)| {
        let name = ident(&s.name);
        let doc = format!(" {} ({}).", s.doc, s.unit);
        let i = lit(i);
        quote!(#[doc = #doc] pub const #name: usize = #i;)
    });
    let state_names = eq.states.iter().map(|s| s.name.as_str());
    let state_units = eq.states.iter().map(|s| s.unit);
    let input_consts = eq.inputs.iter().enumerate().map(|(i, s)| {
        let name = ident(&s.name);
        let doc = format!(" {} ({}).", s.doc, s.unit);
        let i = lit(i);
        quote!(#[doc = #doc] pub const #name: usize = #i;)
    });
    let input_names = eq.inputs.iter().map(|s| s.name.as_str());
    let output_names = eq.locals.iter().map(|s| s.name.as_str());
    let output_units = eq.locals.iter().map(|s| s.unit);

    // Params.
    let param_fields = eq.params.iter().map(|p| {
        let name = ident(&p.name);
        let doc = format!(" {} ({}).", p.doc, p.unit);
        quote!(#[doc = #doc] pub #name: f64,)
    });
    let param_defaults = eq.params.iter().map(|p| {
        let name = ident(&p.name);
        let v = float(p.default);
        quote!(#name: #v,)
    });

    let param_get = eq.params.iter().enumerate().map(|(i, p)| {
        let name = ident(&p.name);
        let i = proc_macro2::Literal::u32_unsuffixed(i as u32);
        quote!(#i => self.#name,)
    });
    let param_set = eq.params.iter().enumerate().map(|(i, p)| {
        let name = ident(&p.name);
        let i = proc_macro2::Literal::u32_unsuffixed(i as u32);
        quote!(#i => self.#name = value,)
    });
    let description = description_tokens(&c.description());

    // Tables.
    let mut tables = TokenStream::new();
    for id in 0..g.tables().len() {
        let id = TableId(id);
        let t = g.table_data(id);
        let (xi, yi, mi) = naming.table_idents(id);
        let len = lit(t.xs.len());
        let xs = t.xs.iter().map(|&v| float(v));
        let ys = t.ys.iter().map(|&v| float(v));
        let ms = t.slopes.iter().map(|&v| float(v));
        let doc = format!(" Knots of table `{}`.", t.name);
        tables.extend(quote! {
            #[doc = #doc] const #xi: [f64; #len] = [#(#xs),*];
            #[doc = #doc] const #yi: [f64; #len] = [#(#ys),*];
            #[doc = #doc] const #mi: [f64; #len] = [#(#ms),*];
        });
    }

    // Outputs.
    let output_fields = eq.locals.iter().map(|l| {
        let name = ident(&l.name);
        let doc = format!(" {} ({}).", l.doc, l.unit);
        quote!(#[doc = #doc] pub #name: f64,)
    });
    let output_array = eq.locals.iter().map(|l| {
        let name = ident(&l.name);
        quote!(self.#name)
    });
    let output_inits = eq.locals.iter().map(|l| ident(&l.name));

    // Bindings shared by every function.
    let state_idents: Vec<Ident> = eq.states.iter().map(|s| ident(&s.name)).collect();
    let input_idents: Vec<Ident> = eq.inputs.iter().map(|s| ident(&s.name)).collect();
    let rate_idents: Vec<Ident> = eq
        .inputs
        .iter()
        .map(|s| format_ident!("d_{}", s.name))
        .collect();
    let bindings = quote! {
        let [#(#input_idents),*] = *u;
        let [#(#rate_idents),*] = *du;
        let [#(#state_idents),*] = *x;
    };

    // rhs: named locals, then the derivatives.
    let rhs_locals: Vec<(Ident, crate::symbolic::Expr)> = needed_locals(eq, &eq.derivatives)
        .into_iter()
        .map(|i| (ident(&eq.locals[i].name), eq.locals[i].expr))
        .collect();
    let rhs_assign: Vec<Assignment> = eq
        .derivatives
        .iter()
        .enumerate()
        .map(|(i, &e)| Assignment {
            target: {
                let i = lit(i);
                quote!(dx[#i])
            },
            value: e,
        })
        .collect();
    // Reciprocals of parameters, shared by every body (see the module docs).
    let mut cache = ReciprocalCache::new(quote!(rc));
    let rhs_body = emit_locals_cached(g, &rhs_locals, &rhs_assign, &naming, &mut cache);

    // Outputs: every local.
    let all_locals: Vec<(Ident, crate::symbolic::Expr)> =
        eq.locals.iter().map(|l| (ident(&l.name), l.expr)).collect();
    let out_body = emit_locals_cached(g, &all_locals, &[], &naming, &mut cache);

    // The sparse LU plan over the Jacobian pattern; its entries are the
    // pattern in row-major order, which is the order the expanded system
    // lists the Jacobian in (row by row, columns ascending).
    let plan = lu_plan_of(eq.states.len(), &ex.jacobian);
    assert!(
        plan.entries.len() == ex.jacobian.len()
            && plan
                .entries
                .iter()
                .zip(&ex.jacobian)
                .all(|(&(d, _), &(i, j, _))| d as usize == i * eq.states.len() + j),
        "the Jacobian pattern is not row-major without duplicates"
    );
    // Jacobian: its structural non-zeros, the k-th of the pattern into
    // `jac[k]` (the values the sparse LU reads; the dense form scatters them).
    let jac_assign: Vec<Assignment> = ex
        .jacobian
        .iter()
        .enumerate()
        .map(|(k, &(_, _, e))| {
            let k = lit(k);
            Assignment {
                target: quote!(jac[#k]),
                value: e,
            }
        })
        .collect();
    let jac_body = emit_locals_cached(g, &[], &jac_assign, &naming, &mut cache);
    let nnz = lit(ex.jacobian.len());
    let pattern = ex.jacobian.iter().map(|&(i, j, _)| {
        let (i, j) = (lit(i), lit(j));
        quote!((#i, #j))
    });
    let lu_plan = lu_plan_tokens(rt, &plan);

    // ∂f/∂t.
    let ft_assign: Vec<Assignment> = ex
        .dfdt
        .iter()
        .enumerate()
        .filter(|(_, e)| !g.is_zero(**e))
        .map(|(i, &e)| Assignment {
            target: {
                let i = lit(i);
                quote!(ft[#i])
            },
            value: e,
        })
        .collect();
    let ft_body = emit_locals_cached(g, &[], &ft_assign, &naming, &mut cache);

    // rhs, Jacobian values and ∂f/∂t together, CSE over all their roots
    // (a step needs all three at one point).
    let fused_assign: Vec<Assignment> = rhs_assign
        .iter()
        .chain(&jac_assign)
        .chain(&ft_assign)
        .cloned()
        .collect();
    let fused_body = emit_locals_cached(g, &rhs_locals, &fused_assign, &naming, &mut cache);

    // The cache's struct, now that every body has registered its fields.
    let name_of = |s: Symbol| match s {
        Symbol::Param(i) => eq.params[i].name.clone(),
        s => naming.symbol(s).to_string(),
    };
    let (rc_idents, rc_fields): (Vec<Ident>, Vec<TokenStream>) = cache
        .fields(g, &name_of)
        .into_iter()
        .map(|(field, value)| {
            let doc = format!(" {value}.");
            let tokens = quote!(#[doc = #doc] #field: f64,);
            (field, tokens)
        })
        .unzip();
    let rc_defs = cache.definitions(g, &naming);

    let listing_doc = " The equation listing: system (2) and the element equations, as derived.";

    quote! {
        #model_docs
        #[allow(non_snake_case, non_upper_case_globals, unused_variables, clippy::all)]
        #vis mod #module {
            use #rt::{InputSignals, System, model};

            /// Number of states.
            pub const N: usize = #n;
            /// Number of inputs.
            pub const M: usize = #m;
            /// Number of named outputs.
            pub const OUTPUTS: usize = #k_out;
            /// Number of structural non-zeros of the Jacobian.
            pub const JACOBIAN_NNZ: usize = #nnz;

            /// Index of each state in the state vector.
            pub mod state {
                #(#state_consts)*
            }
            /// Index of each input signal.
            pub mod input {
                #(#input_consts)*
            }
            /// State names, in state order.
            pub const STATE_NAMES: [&str; N] = [#(#state_names),*];
            /// State units (SI).
            pub const STATE_UNITS: [&str; N] = [#(#state_units),*];
            /// Input names, in input order.
            pub const INPUT_NAMES: [&str; M] = [#(#input_names),*];
            /// Output names, in output order.
            pub const OUTPUT_NAMES: [&str; OUTPUTS] = [#(#output_names),*];
            /// Output units (SI).
            pub const OUTPUT_UNITS: [&str; OUTPUTS] = [#(#output_units),*];
            /// Structural non-zeros (row, column) of ∂f/∂x, row-major.
            pub const JACOBIAN_PATTERN: [(usize, usize); JACOBIAN_NNZ] = [#(#pattern),*];
            #[doc = #listing_doc]
            pub const LISTING: &str = #listing;
            /// The sparse LU plan of 1/(hγ)·I − J over [`JACOBIAN_PATTERN`]
            /// (pivot order and elimination tape, chosen by the compiler).
            pub static LU_PLAN: #rt::LuPlan<'static> = #lu_plan;

            #tables

            /// Model parameters; `Default` gives the values of the declaration.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params {
                #(#param_fields)*
            }

            impl Default for Params {
                fn default() -> Self {
                    Params { #(#param_defaults)* }
                }
            }

            impl Params {
                /// The value of parameter `p` (its [`DESCRIPTION`] index);
                /// NaN for an id out of range, so a wrong id poisons the
                /// results instead of reading another parameter.
                pub fn get(&self, p: model::ParamId) -> f64 {
                    match p.0 {
                        #(#param_get)*
                        _ => f64::NAN,
                    }
                }

                /// Sets parameter `p` (its [`DESCRIPTION`] index); an id out
                /// of range changes nothing.
                pub fn set(&mut self, p: model::ParamId, value: f64) {
                    match p.0 {
                        #(#param_set)*
                        _ => {}
                    }
                }
            }

            /// Every reciprocal of parameters the model's functions use, one
            /// field each, computed by [`Reciprocals::of`] when the parameters
            /// change (the functions then divide by no parameter).
            #[derive(Clone, Copy, Debug, PartialEq)]
            struct Reciprocals {
                #(#rc_fields)*
            }

            impl Reciprocals {
                /// The reciprocals at `params`: each the same `1.0 / …` the
                /// functions would compute in place, so the same bits.
                fn of(params: &Params) -> Self {
                    #rc_defs
                    Reciprocals { #(#rc_idents),* }
                }
            }

            /// [`Params`] borrowed for change from the model (its
            /// `params_mut`); the model's reciprocals are recomputed when
            /// it is dropped.
            #[derive(Debug)]
            pub struct ParamsMut<'a> {
                params: &'a mut Params,
                rc: &'a mut Option<Reciprocals>,
            }

            impl ::core::ops::Deref for ParamsMut<'_> {
                type Target = Params;
                fn deref(&self) -> &Params {
                    self.params
                }
            }

            impl ::core::ops::DerefMut for ParamsMut<'_> {
                fn deref_mut(&mut self) -> &mut Params {
                    self.params
                }
            }

            impl Drop for ParamsMut<'_> {
                fn drop(&mut self) {
                    *self.rc = Some(Reciprocals::of(self.params));
                }
            }

            /// The model's layout: every state, input, output and parameter
            /// with its kind, and each member, gear set, shift element,
            /// load and audit quadrature by typed handle.
            pub static DESCRIPTION: model::Description<'static, &'static str> = #description;

            /// Every element torque, power, slip, friction coefficient and
            /// clamp force, computed in situ.
            #[derive(Clone, Copy, Debug, Default, PartialEq)]
            pub struct Outputs {
                #(#output_fields)*
            }

            impl Outputs {
                /// The outputs in [`OUTPUT_NAMES`] order.
                pub fn to_array(&self) -> [f64; OUTPUTS] {
                    [#(#output_array),*]
                }
            }

            #model_docs
            #[derive(Clone, Debug)]
            pub struct #model<U> {
                /// Parameter values: private, so that `rc` follows them.
                params: Params,
                /// `Reciprocals::of(&params)`; `None` while a [`ParamsMut`]
                /// is out (or was leaked).
                rc: Option<Reciprocals>,
                /// Input signals u(t).
                pub inputs: U,
            }

            impl<U> #model<U> {
                /// The model with the declaration's parameters.
                pub fn new(inputs: U) -> Self {
                    Self::with_params(Params::default(), inputs)
                }

                /// The model with parameters `params`.
                pub fn with_params(params: Params, inputs: U) -> Self {
                    #model { rc: Some(Reciprocals::of(&params)), params, inputs }
                }

                /// The parameter values.
                pub fn params(&self) -> &Params {
                    &self.params
                }

                /// Replaces every parameter value.
                pub fn set_params(&mut self, params: Params) {
                    self.rc = Some(Reciprocals::of(&params));
                    self.params = params;
                }

                /// The parameters to change in place
                /// (`model.params_mut().J_inp = 0.06;`); the model's
                /// reciprocals are recomputed when the guard is dropped.
                pub fn params_mut(&mut self) -> ParamsMut<'_> {
                    self.rc = None;
                    ParamsMut { params: &mut self.params, rc: &mut self.rc }
                }

                /// `f` of the parameters and their reciprocals: the cached
                /// ones, or (after a leaked [`ParamsMut`]) computed for this
                /// call, never stale ones.
                #[inline(always)]
                fn with_rc<R>(&self, f: impl FnOnce(&Params, &Reciprocals) -> R) -> R {
                    match &self.rc {
                        Some(rc) => f(&self.params, rc),
                        None => f(&self.params, &Reciprocals::of(&self.params)),
                    }
                }
            }

            impl<U: InputSignals<M>> #model<U> {
                /// Every named output at (t, x).
                pub fn outputs(&self, t: f64, x: &[f64; N]) -> Outputs {
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| outputs_at(p, rc, t, x, &u, &du))
                }

                /// u(t) and du/dt from the input signals.
                fn signals(&self, t: f64) -> ([f64; M], [f64; M]) {
                    let mut u = [0.0; M];
                    let mut du = [0.0; M];
                    self.inputs.eval(t, &mut u, &mut du);
                    (u, du)
                }
            }

            impl<U: InputSignals<M>> System<N> for #model<U> {
                fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| rhs_at(p, rc, t, x, &u, &du, dx));
                }

                fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| jacobian_at(p, rc, t, x, &u, &du, array_mut(jac.as_flattened_mut())));
                }

                fn jacobian_values(&self, t: f64, x: &[f64; N], values: &mut [f64]) -> bool {
                    let Some(values) = values.first_chunk_mut::<JACOBIAN_NNZ>() else {
                        return false;
                    };
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| jacobian_values_at(p, rc, t, x, &u, &du, values));
                    true
                }

                fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| dfdt_at(p, rc, t, x, &u, &du, ft));
                }

                fn rhs_jacobian_dfdt(
                    &self,
                    t: f64,
                    x: &[f64; N],
                    dx: &mut [f64; N],
                    values: &mut [f64],
                    ft: &mut [f64; N],
                ) -> bool {
                    let Some(values) = values.first_chunk_mut::<JACOBIAN_NNZ>() else {
                        return false;
                    };
                    let (u, du) = self.signals(t);
                    self.with_rc(|p, rc| rhs_jacobian_dfdt_at(p, rc, t, x, &u, &du, dx, values, ft));
                    true
                }

                fn next_breakpoint(&self, t: f64) -> Option<f64> {
                    self.inputs.next_breakpoint(t)
                }

                fn lu_plan(&self) -> Option<#rt::LuPlan<'_>> {
                    Some(LU_PLAN)
                }
            }

            /// The model through the description trait: slices of the
            /// model's dimensions (a slice of another length panics, a
            /// programming error) and explicit inputs; the input signals
            /// `U` are not used.
            impl<U> #rt::Model for #model<U> {
                type Text = &'static str;

                fn description(&self) -> model::Description<'_, &'static str> {
                    DESCRIPTION
                }

                fn param(&self, p: model::ParamId) -> f64 {
                    self.params.get(p)
                }

                fn set_param(&mut self, p: model::ParamId, value: f64) {
                    self.params_mut().set(p, value);
                }

                fn rhs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], dx: &mut [f64]) {
                    self.with_rc(|p, rc| rhs_at(p, rc, t, array(x), array(u), array(du), array_mut(dx)));
                }

                fn jacobian(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], jac: &mut [f64]) {
                    self.with_rc(|p, rc| jacobian_at(p, rc, t, array(x), array(u), array(du), array_mut(jac)));
                }

                fn jacobian_values(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], values: &mut [f64]) -> bool {
                    self.with_rc(|p, rc| jacobian_values_at(p, rc, t, array(x), array(u), array(du), array_mut(values)));
                    true
                }

                fn dfdt(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], ft: &mut [f64]) {
                    self.with_rc(|p, rc| dfdt_at(p, rc, t, array(x), array(u), array(du), array_mut(ft)));
                }

                fn rhs_jacobian_dfdt(
                    &self,
                    t: f64,
                    x: &[f64],
                    u: &[f64],
                    du: &[f64],
                    dx: &mut [f64],
                    values: &mut [f64],
                    ft: &mut [f64],
                ) -> bool {
                    self.with_rc(|p, rc| rhs_jacobian_dfdt_at(
                        p, rc, t, array(x), array(u), array(du),
                        array_mut(dx), array_mut(values), array_mut(ft),
                    ));
                    true
                }

                fn outputs(&self, t: f64, x: &[f64], u: &[f64], du: &[f64], out: &mut [f64]) {
                    *array_mut(out) = self.with_rc(|p, rc| outputs_at(p, rc, t, array(x), array(u), array(du))).to_array();
                }

                fn lu_plan(&self) -> Option<#rt::LuPlan<'static>> {
                    Some(LU_PLAN)
                }
            }

            /// A slice as an array of the length the model needs.
            ///
            /// # Panics
            ///
            /// If the length differs (a programming error of the caller).
            fn array<const K: usize>(s: &[f64]) -> &[f64; K] {
                match s.try_into() {
                    Ok(a) => a,
                    Err(_) => panic!("a slice of length {} where the model needs {}", s.len(), K),
                }
            }

            /// A mutable slice as an array of the length the model needs.
            ///
            /// # Panics
            ///
            /// If the length differs (a programming error of the caller).
            fn array_mut<const K: usize>(s: &mut [f64]) -> &mut [f64; K] {
                let len = s.len();
                match s.try_into() {
                    Ok(a) => a,
                    Err(_) => panic!("a slice of length {} where the model needs {}", len, K),
                }
            }

            /// ẋ = f(t, x, u): the right-hand side of both trait implementations.
            fn rhs_at(params: &Params, rc: &Reciprocals, t: f64, x: &[f64; N], u: &[f64; M], du: &[f64; M], dx: &mut [f64; N]) {
                #bindings
                #rhs_body
            }

            /// ∂f/∂x, row-major N·N: every entry is written (the values of
            /// [`jacobian_values_at`] at [`JACOBIAN_PATTERN`], zeros elsewhere).
            fn jacobian_at(params: &Params, rc: &Reciprocals, t: f64, x: &[f64; N], u: &[f64; M], du: &[f64; M], jac: &mut [f64; N * N]) {
                let mut values = [0.0; JACOBIAN_NNZ];
                jacobian_values_at(params, rc, t, x, u, du, &mut values);
                *jac = [0.0; N * N];
                for (&(i, j), &v) in JACOBIAN_PATTERN.iter().zip(&values) {
                    jac[i * N + j] = v;
                }
            }

            /// ∂f/∂x's structural non-zeros in [`JACOBIAN_PATTERN`] order
            /// (= `LU_PLAN`'s entries): what the sparse LU reads.
            fn jacobian_values_at(params: &Params, rc: &Reciprocals, t: f64, x: &[f64; N], u: &[f64; M], du: &[f64; M], jac: &mut [f64; JACOBIAN_NNZ]) {
                #bindings
                #jac_body
            }

            /// ∂f/∂t = Σ_k ∂f/∂u_k · du_k/dt.
            fn dfdt_at(params: &Params, rc: &Reciprocals, t: f64, x: &[f64; N], u: &[f64; M], du: &[f64; M], ft: &mut [f64; N]) {
                #bindings
                *ft = [0.0; N];
                #ft_body
            }

            /// [`rhs_at`], [`jacobian_values_at`] and [`dfdt_at`] in one body,
            /// each common subexpression computed once: bit for bit the three.
            fn rhs_jacobian_dfdt_at(
                params: &Params,
                rc: &Reciprocals,
                t: f64,
                x: &[f64; N],
                u: &[f64; M],
                du: &[f64; M],
                dx: &mut [f64; N],
                jac: &mut [f64; JACOBIAN_NNZ],
                ft: &mut [f64; N],
            ) {
                #bindings
                *ft = [0.0; N];
                #fused_body
            }

            /// Every named output at (t, x, u).
            fn outputs_at(params: &Params, rc: &Reciprocals, t: f64, x: &[f64; N], u: &[f64; M], du: &[f64; M]) -> Outputs {
                #bindings
                #out_body
                Outputs { #(#output_inits),* }
            }
        }
    }
}

/// An index literal without a type suffix (`3`, not `3usize`).
fn lit(i: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(i)
}

/// An f64 literal that round-trips exactly and always has a decimal point.
fn float(v: f64) -> TokenStream {
    let lit = proc_macro2::Literal::f64_unsuffixed(v.abs());
    if v.is_sign_negative() && v != 0.0 {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

/// Formats generated tokens with prettyplease, with the `@generated` header.
pub fn format_file(tokens: &TokenStream, source: &str) -> Result<String, syn::Error> {
    let file: syn::File = syn::parse2(tokens.clone())?;
    Ok(format!(
        "// @generated by orrery from {source}. Do not edit: change the declaration instead.\n\n{}",
        prettyplease::unparse(&file)
    ))
}

/// The `Description` value of [`OwnedDescription`] as a constant expression
/// (paths through the module's `use …::model`).
fn description_tokens(d: &OwnedDescription) -> TokenStream {
    use orrery_runtime::model::{InputKind, MemberRole, OutputKind, StateKind};
    fn s(text: &str) -> TokenStream {
        quote!(#text)
    }
    fn u(i: u32) -> TokenStream {
        let l = proc_macro2::Literal::u32_unsuffixed(i);
        quote!(#l)
    }
    let state_id = |x: model_id::StateId| {
        let i = u(x.0);
        quote!(model::StateId(#i))
    };
    let input_id = |x: model_id::InputId| {
        let i = u(x.0);
        quote!(model::InputId(#i))
    };
    let output_id = |x: model_id::OutputId| {
        let i = u(x.0);
        quote!(model::OutputId(#i))
    };
    let param_id = |x: model_id::ParamId| {
        let i = u(x.0);
        quote!(model::ParamId(#i))
    };
    let optional_param = |x: Option<model_id::ParamId>| match x {
        Some(x) => {
            let i = u(x.0);
            quote!(Some(model::ParamId(#i)))
        }
        None => quote!(None),
    };
    let member_id = |x: model_id::MemberId| {
        let i = u(x.0);
        quote!(model::MemberId(#i))
    };
    let optional_member = |x: Option<model_id::MemberId>| match x {
        Some(m) => {
            let m = member_id(m);
            quote!(Some(#m))
        }
        None => quote!(None),
    };
    let curve = |c: &[(f64, f64)]| {
        let pts = c.iter().map(|&(x, y)| {
            let (x, y) = (float(x), float(y));
            quote!((#x, #y))
        });
        quote!(&[#(#pts),*])
    };
    let name = s(&d.name);
    let source = s(&d.source);
    let knots = curve(&d.knots);
    let states = d.states.iter().map(|v| {
        let (n, unit, doc) = (s(&v.name), s(v.unit), s(&v.doc));
        let kind = format_ident!(
            "{}",
            match v.kind {
                StateKind::MemberSpeed => "MemberSpeed",
                StateKind::GearSetTwist => "GearSetTwist",
                StateKind::FrictionState => "FrictionState",
                StateKind::Pressure => "Pressure",
                StateKind::ShaftTwist => "ShaftTwist",
                StateKind::WheelSpeed => "WheelSpeed",
                StateKind::VehicleSpeed => "VehicleSpeed",
                StateKind::Energy => "Energy",
                StateKind::Temperature => "Temperature",
            }
        );
        quote!(model::Variable { name: #n, unit: #unit, kind: model::StateKind::#kind, doc: #doc })
    });
    let inputs = d.inputs.iter().map(|v| {
        let (n, unit, doc) = (s(&v.name), s(v.unit), s(&v.doc));
        let kind = match v.kind {
            InputKind::Throttle => quote!(model::InputKind::Throttle),
            InputKind::PressureCommand(e) => {
                let e = u(e.0);
                quote!(model::InputKind::PressureCommand(model::ElementId(#e)))
            }
        };
        quote!(model::Variable { name: #n, unit: #unit, kind: #kind, doc: #doc })
    });
    let outputs = d.outputs.iter().map(|v| {
        let (n, unit, doc) = (s(&v.name), s(v.unit), s(&v.doc));
        let kind = format_ident!(
            "{}",
            match v.kind {
                OutputKind::Torque => "Torque",
                OutputKind::Power => "Power",
                OutputKind::Speed => "Speed",
                OutputKind::FrictionCoefficient => "FrictionCoefficient",
                OutputKind::Force => "Force",
                OutputKind::Other => "Other",
            }
        );
        quote!(model::Variable { name: #n, unit: #unit, kind: model::OutputKind::#kind, doc: #doc })
    });
    let params = d.params.iter().map(|p| {
        let (n, unit, doc) = (s(&p.name), s(p.unit), s(&p.doc));
        let default = float(p.default);
        quote!(model::Parameter { name: #n, unit: #unit, default: #default, doc: #doc })
    });
    let members = d.members.iter().map(|m| {
        let n = s(&m.name);
        let role = format_ident!(
            "{}",
            match m.role {
                MemberRole::Input => "Input",
                MemberRole::Output => "Output",
                MemberRole::Inner => "Inner",
                MemberRole::Fixed => "Fixed",
            }
        );
        let (speed, inertia) = (state_id(m.speed), param_id(m.inertia));
        quote!(model::Member { name: #n, role: model::MemberRole::#role, speed: #speed, inertia: #inertia })
    });
    let gear_sets = d.gear_sets.iter().map(|g| {
        let n = s(&g.name);
        let kind = match g.kind {
            model_id::GearSetKind::Simple => quote!(model::GearSetKind::Simple),
            model_id::GearSetKind::DoublePinion => quote!(model::GearSetKind::DoublePinion),
        };
        let ports = g.ports.map(member_id);
        let cp = proc_macro2::Literal::u8_unsuffixed(g.compliant_port);
        let twist = state_id(g.twist);
        let (k, c, dd) = (
            param_id(g.ratio),
            param_id(g.stiffness),
            param_id(g.damping),
        );
        let dw = output_id(g.discrepancy);
        let torques = g.torques.map(output_id);
        let powers = g.powers.map(output_id);
        let (eta, band) = (optional_param(g.efficiency), optional_param(g.loss_band));
        quote!(model::GearSet {
            name: #n, kind: #kind, ports: [#(#ports),*], compliant_port: #cp, twist: #twist,
            ratio: #k, stiffness: #c, damping: #dd, discrepancy: #dw,
            torques: [#(#torques),*], powers: [#(#powers),*], efficiency: #eta, loss_band: #band,
        })
    });
    let shift_elements = d.shift_elements.iter().map(|e| {
        let n = s(&e.name);
        let from = optional_member(e.from);
        let to = member_id(e.to);
        let command = input_id(e.command);
        let (pressure, bristle) = (state_id(e.pressure), state_id(e.bristle));
        let (slip, clamp, mu, torque, power) = (
            output_id(e.slip),
            output_id(e.clamp_force),
            output_id(e.friction_coefficient),
            output_id(e.torque),
            output_id(e.power),
        );
        let (piston, spring, radius, faces, sigma0) = (
            param_id(e.piston),
            param_id(e.spring),
            param_id(e.radius),
            param_id(e.faces),
            param_id(e.sigma0),
        );
        let (start, len) = (u(e.friction_curve.start), u(e.friction_curve.len));
        let fc = quote!(model::Knots { start: #start, len: #len });
        let (drag, fade, capacity, cooling) = (
            optional_param(e.drag),
            optional_param(e.drag_fade),
            optional_param(e.heat_capacity),
            optional_param(e.cooling),
        );
        let temperature = match e.temperature {
            Some(o) => {
                let o = output_id(o);
                quote!(Some(#o))
            }
            None => quote!(None),
        };
        quote!(model::ShiftElement {
            name: #n, from: #from, to: #to, command: #command, pressure: #pressure,
            bristle: #bristle, slip: #slip, clamp_force: #clamp, friction_coefficient: #mu,
            torque: #torque, power: #power, piston: #piston, spring: #spring, radius: #radius,
            faces: #faces, sigma0: #sigma0, friction_curve: #fc, temperature: #temperature,
            drag: #drag, drag_fade: #fade, heat_capacity: #capacity, cooling: #cooling,
        })
    });
    let freewheels = d.freewheels.iter().map(|f| {
        let n = s(&f.name);
        let from = optional_member(f.from);
        let to = member_id(f.to);
        let lock = proc_macro2::Literal::f64_suffixed(f.lock);
        let windup = state_id(f.windup);
        let (slip, torque, power) = (output_id(f.slip), output_id(f.torque), output_id(f.power));
        let (c, cap) = (param_id(f.stiffness), param_id(f.capacity));
        quote!(model::Freewheel {
            name: #n, from: #from, to: #to, lock: #lock, windup: #windup, slip: #slip,
            torque: #torque, power: #power, stiffness: #c, capacity: #cap,
        })
    });
    let converters = d.converters.iter().map(|c| {
        let n = s(&c.name);
        let (pump, turbine) = (member_id(c.pump), member_id(c.turbine));
        let (sr, tp, tt, ts, loss) = (
            output_id(c.speed_ratio),
            output_id(c.pump_torque),
            output_id(c.turbine_torque),
            output_id(c.stator_torque),
            output_id(c.loss),
        );
        quote!(model::Converter {
            name: #n, pump: #pump, turbine: #turbine, speed_ratio: #sr, pump_torque: #tp,
            turbine_torque: #tt, stator_torque: #ts, loss: #loss,
        })
    });
    let gears = d.gears.iter().map(|g| {
        let n = s(&g.name);
        let bits = proc_macro2::Literal::u64_unsuffixed(g.elements.0);
        quote!(model::Gear { name: #n, elements: model::ElementSet(#bits) })
    });
    let input_member = member_id(d.input_member);
    let output_members = d.output_members.iter().map(|&m| member_id(m));
    let engine = match &d.engine {
        Some(e) => {
            let (m, th, tq, c) = (
                member_id(e.member),
                input_id(e.throttle),
                output_id(e.torque),
                curve(&e.curve),
            );
            quote!(Some(model::Engine { member: #m, throttle: #th, torque: #tq, curve: #c }))
        }
        None => quote!(None),
    };
    let rig_loads = d.rig_loads.iter().map(|l| {
        let n = s(&l.name);
        let (m, v, t) = (
            member_id(l.member),
            param_id(l.viscous),
            output_id(l.torque),
        );
        quote!(model::RigLoad { name: #n, member: #m, viscous: #v, torque: #t })
    });
    let vehicle = match &d.vehicle {
        Some(v) => {
            let n = s(&v.name);
            let (vel, mass) = (state_id(v.velocity), param_id(v.mass));
            let shafts = v.shafts.iter().map(|sh| {
                let n = s(&sh.name);
                let from = member_id(sh.from);
                let wheel = u(sh.wheel);
                let twist = state_id(sh.twist);
                let (c, r, t) = (
                    param_id(sh.stiffness),
                    param_id(sh.ratio),
                    output_id(sh.torque),
                );
                quote!(model::Shaft {
                    name: #n, from: #from, wheel: #wheel, twist: #twist,
                    stiffness: #c, ratio: #r, torque: #t,
                })
            });
            let wheels = v.wheels.iter().map(|w| {
                let n = s(&w.name);
                let (sp, j, r) = (state_id(w.speed), param_id(w.inertia), param_id(w.radius));
                quote!(model::Wheel { name: #n, speed: #sp, inertia: #j, radius: #r })
            });
            quote!(Some(model::Vehicle {
                name: #n, velocity: #vel, mass: #mass,
                shafts: &[#(#shafts),*], wheels: &[#(#wheels),*],
            }))
        }
        None => quote!(None),
    };
    let audit = d.audit.iter().map(|a| {
        let ch = ident(&format!("{:?}", a.channel));
        let st = state_id(a.state);
        quote!(model::Audit { channel: model::AuditChannel::#ch, state: #st })
    });
    let pattern = d.jacobian_pattern.iter().map(|&(i, j)| {
        let (i, j) = (u(i), u(j));
        quote!((#i, #j))
    });
    quote! {
        model::Description {
            name: #name,
            source: #source,
            states: &[#(#states),*],
            inputs: &[#(#inputs),*],
            outputs: &[#(#outputs),*],
            params: &[#(#params),*],
            members: &[#(#members),*],
            gear_sets: &[#(#gear_sets),*],
            shift_elements: &[#(#shift_elements),*],
            freewheels: &[#(#freewheels),*],
            converters: &[#(#converters),*],
            knots: #knots,
            gears: &[#(#gears),*],
            input_member: #input_member,
            output_members: &[#(#output_members),*],
            engine: #engine,
            rig_loads: &[#(#rig_loads),*],
            vehicle: #vehicle,
            audit: &[#(#audit),*],
            jacobian_pattern: &[#(#pattern),*],
        }
    }
}

/// The runtime's description types, as the compiler sees them.
use orrery_runtime::model as model_id;

/// The runtime's planner run on the Jacobian pattern at compile time (the
/// same planner builds the plan of an interpreted model at run time, so
/// both factor identically).
fn lu_plan_of<E>(n: usize, jacobian: &[(usize, usize, E)]) -> orrery_runtime::sparse::OwnedLuPlan {
    let pattern: Vec<(u32, u32)> = jacobian
        .iter()
        .map(|&(i, j, _)| (i as u32, j as u32))
        .collect();
    orrery_runtime::sparse::OwnedLuPlan::build(n, &pattern)
}

/// The generated `LU_PLAN` static: the plan written out as literals.
fn lu_plan_tokens(rt: &TokenStream, plan: &orrery_runtime::sparse::OwnedLuPlan) -> TokenStream {
    let pairs = |v: &[(u32, u32)]| {
        let items = v.iter().map(|&(a, b)| {
            let (a, b) = (lit(a as usize), lit(b as usize));
            quote!((#a, #b))
        });
        quote!(&[#(#items),*])
    };
    let list = |v: &[u32]| {
        let items = v.iter().map(|&a| lit(a as usize));
        quote!(&[#(#items),*])
    };
    let (entries, lower, upper) = (pairs(&plan.entries), pairs(&plan.lower), pairs(&plan.upper));
    let (diag, order, lower_start, upper_start, updates) = (
        list(&plan.diag),
        list(&plan.order),
        list(&plan.lower_start),
        list(&plan.upper_start),
        list(&plan.updates),
    );
    let (n, slots) = (lit(plan.n), lit(plan.slots));
    let compiled = lu_compiled_tokens(rt, plan);
    quote! {
        #rt::LuPlan {
            n: #n,
            slots: #slots,
            entries: #entries,
            diag: #diag,
            order: #order,
            lower_start: #lower_start,
            lower: #lower,
            upper_start: #upper_start,
            upper: #upper,
            updates: #updates,
            compiled: Some(&{ #compiled }),
        }
    }
}

/// The plan's tape as straight-line code (`sparse::Compiled` in the
/// runtime): the same operations in the same order as the runtime's
/// `factor_tape` and `solve_tape`, every index a literal, in two functions
/// local to the `LU_PLAN` initialiser. Written here from the plan the
/// planner built, so the tape and its code cannot disagree.
fn lu_compiled_tokens(rt: &TokenStream, plan: &orrery_runtime::sparse::OwnedLuPlan) -> TokenStream {
    let n = plan.n;
    let nnz = lit(plan.entries.len());
    let slots = lit(plan.slots);
    let u = |x: u32| lit(x as usize);

    // Gather: every slot's initial value, −J at the pattern (the k-th entry
    // is J's k-th value), +shift on the diagonal, 0 for fill-in (the tape
    // zeroes, negates, then adds).
    let mut init: Vec<Option<usize>> = vec![None; plan.slots];
    for (k, &(_, s)) in plan.entries.iter().enumerate() {
        init[s as usize] = Some(k);
    }
    let mut is_diag = vec![false; plan.slots];
    for &s in &plan.diag {
        is_diag[s as usize] = true;
    }
    let gather = init
        .iter()
        .zip(&is_diag)
        .enumerate()
        .map(|(s, (d, &diag))| {
            let s = lit(s);
            match (d, diag) {
                (Some(d), true) => {
                    let d = lit(*d);
                    quote!(v[#s] = shift - j[#d];)
                }
                (Some(d), false) => {
                    let d = lit(*d);
                    quote!(v[#s] = -j[#d];)
                }
                (None, true) => quote!(v[#s] = shift;),
                (None, false) => quote!(v[#s] = 0.0;),
            }
        });

    // Elimination, step by step.
    let mut steps = Vec::with_capacity(n);
    let mut up = 0usize;
    for step in 0..n {
        let k = plan.order[step] as usize;
        let lower =
            &plan.lower[plan.lower_start[step] as usize..plan.lower_start[step + 1] as usize];
        let upper =
            &plan.upper[plan.upper_start[step] as usize..plan.upper_start[step + 1] as usize];
        let dk = u(plan.diag[k]);
        let row = lit(k);
        let rows = lower.iter().map(|&(_, ls)| {
            let targets = &plan.updates[up..up + upper.len()];
            up += upper.len();
            let ls = u(ls);
            let updates = upper.iter().zip(targets).map(|(&(_, us), &t)| {
                let (us, t) = (u(us), u(t));
                quote!(v[#t] -= l * v[#us];)
            });
            quote! {
                let l = v[#ls] * inv;
                v[#ls] = l;
                #(#updates)*
            }
        });
        let rows: Vec<TokenStream> = rows.collect();
        steps.push(quote! {
            let p = v[#dk];
            if !(#rt::math::is_finite(p) && p != 0.0) {
                return Err(#rt::sparse::PivotRejected(#row));
            }
            let inv = 1.0 / p;
            v[#dk] = inv;
            #(#rows)*
        });
    }

    // Forward substitution with L (unit diagonal), then backward with U.
    let mut forward = Vec::new();
    let mut backward = Vec::new();
    for step in 0..n {
        let k = plan.order[step] as usize;
        let lower =
            &plan.lower[plan.lower_start[step] as usize..plan.lower_start[step + 1] as usize];
        let kk = lit(k);
        for &(i, s) in lower {
            let (i, s) = (u(i), u(s));
            forward.push(quote!(b[#i] -= v[#s] * b[#kk];));
        }
        let upper =
            &plan.upper[plan.upper_start[step] as usize..plan.upper_start[step + 1] as usize];
        let terms = upper.iter().map(|&(j, s)| {
            let (j, s) = (u(j), u(s));
            quote!(x -= v[#s] * b[#j];)
        });
        let dk = u(plan.diag[k]);
        backward.push(if upper.is_empty() {
            quote!(b[#kk] *= v[#dk];)
        } else {
            quote! {
                let mut x = b[#kk];
                #(#terms)*
                b[#kk] = x * v[#dk];
            }
        });
    }
    backward.reverse();
    let nlit = lit(n);

    // Backward error, row by row over the pattern (entries are row-major).
    let mut rows_be = Vec::with_capacity(n);
    let mut e = 0usize;
    for i in 0..n {
        let mut terms = Vec::new();
        while e < plan.entries.len() && (plan.entries[e].0 as usize) < (i + 1) * n {
            let d = plan.entries[e].0 as usize;
            let (dl, cl) = (lit(e), lit(d - i * n));
            terms.push(quote! {
                let p = j[#dl] * x[#cl];
                r -= p;
                s += #rt::math::abs(p);
            });
            e += 1;
        }
        let il = lit(i);
        rows_be.push(quote! {
            let d = shift * x[#il];
            let mut r = d - b[#il];
            let mut s = #rt::math::abs(d) + #rt::math::abs(b[#il]);
            #(#terms)*
            let w = #rt::math::abs(r) / #rt::math::max(s, #rt::sparse::UNDERFLOW_FLOOR);
            if w.is_nan() || w > worst {
                worst = w;
            }
        });
    }

    quote! {
        /// `LU_PLAN`'s factorization as straight-line code.
        fn factor(jac: &[f64], shift: f64, v: &mut [f64]) -> Result<(), #rt::sparse::PivotRejected> {
            let (Some(j), Some(v)) = (jac.first_chunk::<#nnz>(), v.first_chunk_mut::<#slots>()) else {
                return Err(#rt::sparse::PivotRejected(0));
            };
            #(#gather)*
            #(#steps)*
            Ok(())
        }
        /// `LU_PLAN`'s triangular solves as straight-line code.
        fn solve(v: &[f64], b: &mut [f64]) -> bool {
            let (Some(v), Some(b)) = (v.first_chunk::<#slots>(), b.first_chunk_mut::<#nlit>()) else {
                return false;
            };
            #(#forward)*
            #(#backward)*
            true
        }
        /// `LU_PLAN`'s backward error as straight-line code.
        #[allow(unused_mut)]
        fn backward_error(jac: &[f64], shift: f64, b: &[f64], x: &[f64]) -> Option<f64> {
            let (Some(j), Some(b), Some(x)) = (jac.first_chunk::<#nnz>(), b.first_chunk::<#nlit>(), x.first_chunk::<#nlit>()) else {
                return None;
            };
            let mut worst = 0.0;
            #(#rows_be)*
            Some(worst)
        }
        #rt::sparse::Compiled { factor, solve, backward_error }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proc_macro2::{Delimiter, TokenTree};
    use std::collections::HashSet;

    /// Whether every identifier in `tokens` (field names and path segments
    /// aside) is `params`, `rc` or a name in `param_only`: a value of the
    /// parameters alone. `false` for tokens without identifiers.
    fn reads_params_only(tokens: &[TokenTree], param_only: &HashSet<String>) -> bool {
        let mut any = false;
        let mut ok = true;
        let mut prev_joins = false;
        for (i, tt) in tokens.iter().enumerate() {
            match tt {
                TokenTree::Ident(id) => {
                    let next_joins = matches!(tokens.get(i + 1), Some(TokenTree::Punct(p)) if p.as_char() == ':');
                    if !prev_joins && !next_joins {
                        let name = id.to_string();
                        any = true;
                        ok &= name == "params" || name == "rc" || param_only.contains(&name);
                    }
                    prev_joins = false;
                }
                TokenTree::Punct(p) => prev_joins = p.as_char() == '.' || p.as_char() == ':',
                TokenTree::Group(g) => {
                    let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                    if inner.iter().any(|t| matches!(t, TokenTree::Ident(_))) {
                        any = true;
                        ok &= reads_params_only(&inner, param_only);
                    }
                    prev_joins = false;
                }
                TokenTree::Literal(_) => prev_joins = false,
            }
        }
        any && ok
    }

    /// The operand after a `/` at `tokens[i]`: a group, or a path or field
    /// access with an optional call.
    fn operand(tokens: &[TokenTree], i: usize) -> Vec<TokenTree> {
        let mut out = Vec::new();
        let mut j = i + 1;
        while let Some(tt) = tokens.get(j) {
            match tt {
                TokenTree::Group(g)
                    if out.is_empty() || g.delimiter() == Delimiter::Parenthesis =>
                {
                    out.push(tt.clone());
                    if g.delimiter() == Delimiter::Parenthesis {
                        break;
                    }
                }
                TokenTree::Ident(_) | TokenTree::Literal(_) => out.push(tt.clone()),
                TokenTree::Punct(p) if p.as_char() == '.' || p.as_char() == ':' => {
                    out.push(tt.clone())
                }
                _ => break,
            }
            j += 1;
        }
        out
    }

    /// Every division in `tokens` (recursively) whose divisor is a value of
    /// the parameters alone, as text.
    fn param_divisions(
        tokens: &[TokenTree],
        param_only: &HashSet<String>,
        found: &mut Vec<String>,
    ) {
        for (i, tt) in tokens.iter().enumerate() {
            match tt {
                TokenTree::Punct(p) if p.as_char() == '/' => {
                    let d = operand(tokens, i);
                    if reads_params_only(&d, param_only) {
                        found.push(d.into_iter().collect::<TokenStream>().to_string());
                    }
                }
                TokenTree::Group(g) => {
                    let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                    param_divisions(&inner, param_only, found);
                }
                _ => {}
            }
        }
    }

    /// Every `fn …_at` of the generated module with its body.
    fn functions(tokens: TokenStream, out: &mut Vec<(String, Vec<TokenTree>)>) {
        let tts: Vec<TokenTree> = tokens.into_iter().collect();
        for (i, tt) in tts.iter().enumerate() {
            match tt {
                TokenTree::Ident(id) if id == "fn" => {
                    let Some(TokenTree::Ident(name)) = tts.get(i + 1) else {
                        continue;
                    };
                    let name = name.to_string();
                    if !name.ends_with("_at") {
                        continue;
                    }
                    let body = tts[i..].iter().find_map(|t| match t {
                        TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => {
                            Some(g.stream())
                        }
                        _ => None,
                    });
                    out.push((name, body.expect("a body").into_iter().collect()));
                }
                TokenTree::Group(g) => functions(g.stream(), out),
                _ => {}
            }
        }
    }

    /// The divisions of `body` (a function body's statements) by values of
    /// the parameters alone, following its `let`s.
    fn divisions_by_parameters(body: &[TokenTree]) -> Vec<String> {
        let mut param_only = HashSet::new();
        for stmt in body.split(|t| matches!(t, TokenTree::Punct(p) if p.as_char() == ';')) {
            if let [
                TokenTree::Ident(l),
                TokenTree::Ident(v),
                TokenTree::Punct(eq),
                rest @ ..,
            ] = stmt
                && l == "let"
                && eq.as_char() == '='
                && reads_params_only(rest, &param_only)
            {
                param_only.insert(v.to_string());
            }
        }
        let mut found = Vec::new();
        param_divisions(body, &param_only, &mut found);
        found
    }

    /// Issue 11, item 2: no generated function divides by a value of the
    /// parameters alone (those are the model's `Reciprocals`, computed once
    /// per parameter change), in any shipped model. The control: the same
    /// check finds the divisions in the right-hand side emitted without the
    /// cache, so it can fail.
    #[test]
    fn generated_functions_divide_by_no_parameter() {
        for (name, src) in crate::test_models::ALL {
            let c = crate::compile_str(src).unwrap_or_else(|e| panic!("{name}: {e}"));
            let mut fns = Vec::new();
            functions(generate(&c, &CodegenOptions::default()), &mut fns);
            assert_eq!(fns.len(), 6, "{name}: the six functions were found");
            for (f, body) in &fns {
                let found = divisions_by_parameters(body);
                assert!(
                    found.is_empty(),
                    "{name}: {f} divides by parameters: {found:?}"
                );
            }
            let eq = &c.equations;
            let naming = ModelNaming {
                eq,
                runtime: &quote!(::orrery_runtime),
            };
            let rhs: Vec<Assignment> = eq
                .derivatives
                .iter()
                .map(|&value| Assignment {
                    target: quote!(dx[0]),
                    value,
                })
                .collect();
            let uncached = crate::symbolic::emit_block(&eq.graph, &rhs, &naming);
            let control = divisions_by_parameters(&uncached.into_iter().collect::<Vec<_>>());
            assert!(
                control.iter().any(|d| d.contains("params . J_")),
                "{name}: the check finds 1/J in the uncached rhs: {control:?}"
            );
        }
    }
}
