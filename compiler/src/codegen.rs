//! Rust code generation: the equations become a monomorphic, `no_std`,
//! allocation-free model implementing `orrery_runtime::System`.
//!
//! The generated module holds the state layout (named indices), a `Params`
//! struct with the declaration's defaults (topology is compile-time, numbers
//! are not), the Jacobian's sparsity pattern as a `const`, the equation
//! listing, the named outputs, and the model struct generic over its input
//! signals.

use crate::equations::{Equations, Expanded};
use crate::symbolic::{Assignment, ExprGraph, Naming, Symbol, TableId, emit_block, emit_locals};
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
pub fn generate(
    eq: &Equations,
    ex: &Expanded,
    docs: &[String],
    listing: &str,
    opts: &CodegenOptions,
) -> TokenStream {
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
    let prologue = quote! {
        let params = &self.params;
        let mut u = [0.0; #m];
        let mut du = [0.0; #m];
        self.inputs.eval(t, &mut u, &mut du);
        let [#(#input_idents),*] = u;
        let [#(#rate_idents),*] = du;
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
    let rhs_body = emit_locals(g, &rhs_locals, &rhs_assign, &naming);

    // Outputs: every local.
    let all_locals: Vec<(Ident, crate::symbolic::Expr)> =
        eq.locals.iter().map(|l| (ident(&l.name), l.expr)).collect();
    let out_body = emit_locals(g, &all_locals, &[], &naming);

    // Jacobian: structural non-zeros of the expanded system.
    let jac_assign: Vec<Assignment> = ex
        .jacobian
        .iter()
        .map(|&(i, j, e)| {
            let (i, j) = (lit(i), lit(j));
            Assignment {
                target: quote!(jac[#i][#j]),
                value: e,
            }
        })
        .collect();
    let jac_body = emit_block(g, &jac_assign, &naming);
    let nnz = lit(ex.jacobian.len());
    let pattern = ex.jacobian.iter().map(|&(i, j, _)| {
        let (i, j) = (lit(i), lit(j));
        quote!((#i, #j))
    });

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
    let ft_body = emit_block(g, &ft_assign, &naming);

    let listing_doc = " The equation listing: system (2) and the element equations, as derived.";

    quote! {
        #model_docs
        #[allow(non_snake_case, non_upper_case_globals, unused_variables, clippy::all)]
        #vis mod #module {
            use #rt::{InputSignals, System};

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
                /// Parameter values.
                pub params: Params,
                /// Input signals u(t).
                pub inputs: U,
            }

            impl<U> #model<U> {
                /// The model with the declaration's parameters.
                pub fn new(inputs: U) -> Self {
                    #model { params: Params::default(), inputs }
                }
            }

            impl<U: InputSignals<M>> #model<U> {
                /// Every named output at (t, x).
                pub fn outputs(&self, t: f64, x: &[f64; N]) -> Outputs {
                    #prologue
                    #out_body
                    Outputs { #(#output_inits),* }
                }
            }

            impl<U: InputSignals<M>> System<N> for #model<U> {
                fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
                    #prologue
                    #rhs_body
                }

                fn jacobian(&self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) {
                    #prologue
                    *jac = [[0.0; N]; N];
                    #jac_body
                }

                fn dfdt(&self, t: f64, x: &[f64; N], ft: &mut [f64; N]) {
                    #prologue
                    *ft = [0.0; N];
                    #ft_body
                }

                fn next_breakpoint(&self, t: f64) -> Option<f64> {
                    self.inputs.next_breakpoint(t)
                }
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
