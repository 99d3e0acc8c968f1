//! What `transmission!` expands to when the declaration has errors: the
//! errors themselves, inside a placeholder module with the name the real
//! module would have had.
//!
//! # Why a placeholder
//!
//! A macro that expands to nothing but `compile_error!`s leaves the user's
//! code around it pointing at a module that does not exist: every
//! `use two_speed::TwoSpeed;` (or `super::two_speed::…` from a child module)
//! is one more "unresolved import" after the real mistakes, and a long
//! cascade hides the one line that needs fixing. With a module of the right
//! name present, those paths resolve as far as the module.
//!
//! # Why the stand-ins are unresolvable re-exports, not dummy types
//!
//! Stand-in items with a real type (`pub struct TwoSpeed<U>;`) would trade
//! the import errors for worse ones: every method the user calls on the model
//! (`new`, `rhs` through `System<N>`, `description` through `Model`), every
//! field (`params.J_inp`) and every constant used as an array length would
//! need a faithful fake, or rustc reports "no method named …" and
//! "the trait bound … is not satisfied" for code that is correct. Instead
//! the compile errors are emitted *inside* the placeholder module and the
//! stand-ins are re-exported from a module that does not exist
//! (`__orrery_not_generated`). rustc does not report names that fail to
//! resolve in a module whose own macro expansion failed (the `compile_error!`
//! could have been the item that defined them); such a name is given the
//! error type, which in turn silences every later check that uses it. So
//! anything the user writes against the module — the listed stand-ins, also
//! through a glob import, or any other path into it — adds no error, while
//! unrelated mistakes elsewhere are still reported. `tests/ui/unknown_member.rs`
//! pins this behaviour: a misspelt member and code using the module give
//! exactly one error.
//!
//! The stand-ins are there for glob imports (`use two_speed::*;`), which only
//! bring in names the module declares; an explicit path into the module
//! needs none. [`STAND_INS`] lists the generated module's public items other
//! than the model type, and a test checks the list against what
//! [`crate::codegen::generate`] emits.
//!
//! # When there is no placeholder
//!
//! Without a `model Name;` header that parsed there is no name to give the
//! module, and the errors are emitted alone (the user's uses of the module
//! then do cascade, which is unavoidable: the name is unknown). The same
//! holds for a name that is a Rust keyword once lower-cased to a module name
//! (`model Type;` → `type`): it cannot name a module (the checker reports
//! such a name).

use crate::ast::ident_name;
use crate::codegen::{CodegenOptions, module_name};
use crate::diagnostic::Diagnostics;
use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

/// The public items of the generated module other than the model type
/// (which is named after the model): the names a glob import of the module
/// brings in. Kept equal to [`crate::codegen::generate`]'s output by a test.
pub const STAND_INS: &[&str] = &[
    "N",
    "M",
    "OUTPUTS",
    "JACOBIAN_NNZ",
    "state",
    "input",
    "STATE_NAMES",
    "STATE_UNITS",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "OUTPUT_UNITS",
    "JACOBIAN_PATTERN",
    "LISTING",
    "LU_PLAN",
    "Params",
    "ParamsMut",
    "DESCRIPTION",
    "Outputs",
];

/// The expansion of a declaration with errors: one `compile_error!` per
/// diagnostic, inside a placeholder module named as the generated module
/// would be when the header gave the model's name (see the module docs),
/// else the errors alone.
pub fn expansion(
    model: Option<&Ident>,
    diagnostics: &Diagnostics,
    opts: &CodegenOptions,
) -> TokenStream {
    let errors = diagnostics.to_compile_errors();
    let Some((model, module)) = model.and_then(names) else {
        return errors;
    };
    let vis = &opts.vis;
    let stand_ins = STAND_INS.iter().map(|s| Ident::new(s, Span::call_site()));
    quote! {
        /// Placeholder for the model's module: its declaration has errors
        /// (reported here), so nothing was generated.
        #vis mod #module {
            #errors
            pub use self::__orrery_not_generated::{#model, #(#stand_ins),*};
        }
    }
}

/// The model type's and the module's identifiers, derived as
/// [`crate::codegen::generate`] derives them (the name without a raw prefix,
/// and [`module_name`] of it); `None` if either is not a valid identifier.
fn names(model: &Ident) -> Option<(Ident, Ident)> {
    let name = ident_name(model);
    let ident = |s: &str| {
        syn::parse_str::<Ident>(s)
            .ok()
            .map(|_| Ident::new(s, Span::call_site()))
    };
    Some((ident(&name)?, ident(&module_name(&name))?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    const MODEL: &str = "
        /// A one-stage test rig.
        pub model OneStage;
        input member sun { inertia: 0.02 }
        member ring { inertia: 0.05 }
        output member carrier { inertia: 0.1 }
        gearset P1: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90 }
        friction wet { curve: [0 => 0.10, 20 => 0.125], sigma0: 3000 }
        brake B on ring { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 1000 }
        load drag on carrier { viscous: 0.8 }
        gears { 1: B }
    ";

    fn module_items(tokens: TokenStream) -> (Ident, Vec<syn::Item>) {
        let file: syn::File = syn::parse2(tokens).expect("the expansion parses as a file");
        let module = file
            .items
            .into_iter()
            .find_map(|item| match item {
                syn::Item::Mod(m) => Some(m),
                _ => None,
            })
            .expect("a module");
        (module.ident, module.content.expect("an inline module").1)
    }

    fn is_pub(vis: &syn::Visibility) -> bool {
        matches!(vis, syn::Visibility::Public(_))
    }

    /// The stand-ins and the model type are exactly the generated module's
    /// public items, so a glob import of the placeholder brings in every
    /// name the real module would.
    #[test]
    fn stand_ins_are_the_generated_public_items() {
        let compiled = crate::compile_str(MODEL).expect("the model compiles");
        let (module, items) = module_items(compiled.generate(&CodegenOptions::default()));
        assert_eq!(module, "one_stage");
        let generated: BTreeSet<String> = items
            .iter()
            .filter_map(|item| match item {
                syn::Item::Const(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Static(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Struct(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Enum(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Fn(i) if is_pub(&i.vis) => Some(i.sig.ident.to_string()),
                syn::Item::Mod(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Type(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                syn::Item::Trait(i) if is_pub(&i.vis) => Some(i.ident.to_string()),
                _ => None,
            })
            .collect();
        let mut stand_ins: BTreeSet<String> = STAND_INS.iter().map(|s| s.to_string()).collect();
        stand_ins.insert("OneStage".to_owned());
        assert_eq!(generated, stand_ins);
    }

    /// With errors, the module has the same name and holds the errors and a
    /// re-export of the model type and every stand-in.
    #[test]
    fn the_placeholder_is_named_like_the_generated_module() {
        let source = MODEL.replace("ring: ring", "ring: rng");
        let tokens: TokenStream = source.parse().expect("tokens");
        let (name, parsed) = crate::parse::parse_tokens_named(tokens);
        let model = parsed.expect("it parses");
        let diagnostics = crate::check::check(&model).expect_err("the misspelt member is an error");
        let (module, items) = module_items(expansion(
            name.as_ref(),
            &diagnostics,
            &CodegenOptions::default(),
        ));
        assert_eq!(module, "one_stage");
        let errors: Vec<String> = items
            .iter()
            .filter_map(|item| match item {
                syn::Item::Macro(m) if m.mac.path.segments.last()?.ident == "compile_error" => {
                    Some(m.mac.tokens.to_string())
                }
                _ => None,
            })
            .collect();
        assert_eq!(
            errors,
            ["\"unknown member `rng`; did you mean `ring`?\""],
            "{items:?}"
        );
        let reexported: BTreeSet<String> = items
            .iter()
            .filter_map(|item| match item {
                syn::Item::Use(u) if is_pub(&u.vis) => Some(u),
                _ => None,
            })
            .flat_map(|u| {
                let syn::UseTree::Path(p) = &u.tree else {
                    panic!("a path re-export")
                };
                assert_eq!(p.ident, "self");
                let syn::UseTree::Path(q) = &*p.tree else {
                    panic!("self::__orrery_not_generated::…")
                };
                assert_eq!(q.ident, "__orrery_not_generated");
                let syn::UseTree::Group(g) = &*q.tree else {
                    panic!("a group")
                };
                g.items
                    .iter()
                    .map(|t| match t {
                        syn::UseTree::Name(n) => n.ident.to_string(),
                        other => panic!("{other:?}"),
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut expected: BTreeSet<String> = STAND_INS.iter().map(|s| s.to_string()).collect();
        expected.insert("OneStage".to_owned());
        assert_eq!(reexported, expected);
    }

    /// A header that did not parse gives no name, and the errors come alone.
    #[test]
    fn without_a_header_the_errors_come_alone() {
        let tokens: TokenStream = "pub model ; input member a { inertia: 1 }"
            .parse()
            .expect("tokens");
        let (name, parsed) = crate::parse::parse_tokens_named(tokens);
        assert!(name.is_none());
        let diagnostics = parsed.expect_err("a parse error");
        let out = expansion(name.as_ref(), &diagnostics, &CodegenOptions::default());
        assert_eq!(out.to_string(), diagnostics.to_compile_errors().to_string());
        assert!(!out.to_string().contains("mod"));
    }

    /// A header that parsed gives the name even when a later item did not.
    #[test]
    fn a_parse_error_after_the_header_keeps_the_name() {
        let source = MODEL.replace("inertia: 0.05", "inertia: 0.05, inertia: 0.06");
        let (name, parsed) = crate::parse::parse_tokens_named(source.parse().expect("tokens"));
        assert!(parsed.is_err());
        assert_eq!(name.expect("the name").to_string(), "OneStage");
    }

    /// A model name whose module name is a keyword gets no placeholder
    /// rather than a panic.
    #[test]
    fn a_keyword_module_name_gets_no_placeholder() {
        let model = Ident::new("Type", Span::call_site());
        let mut diagnostics = Diagnostics::new();
        diagnostics.push(Span::call_site(), "some error");
        let out = expansion(Some(&model), &diagnostics, &CodegenOptions::default());
        assert_eq!(out.to_string(), diagnostics.to_compile_errors().to_string());
    }
}
