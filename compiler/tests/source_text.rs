//! A compiled model keeps its declaration's source text, and for macro
//! input that text (the tokens' `to_string()`) compiles to the same model:
//! what the `transmission!` model's description hands to analyses.

use orrery_compiler::{CodegenOptions, compile_str, compile_tokens};
use proc_macro2::TokenStream;

const MODELS: [(&str, &str); 2] = [
    (
        "nine_speed.gear",
        include_str!("../../models/nine_speed.gear"),
    ),
    ("simpson.gear", include_str!("../../models/simpson.gear")),
];

#[test]
fn compile_str_keeps_the_text() {
    for (file, src) in MODELS {
        let c = compile_str(src).unwrap_or_else(|_| panic!("{file} compiles"));
        assert_eq!(c.source, src, "{file}");
        assert_eq!(c.audited().source, src, "{file}, audit variant");
        assert_eq!(c.description().source, src, "{file}");
    }
}

#[test]
fn the_token_text_compiles_to_the_same_model() {
    let opts = CodegenOptions::default();
    for (file, src) in MODELS {
        let tokens: TokenStream = src.parse().expect("the model lexes");
        let from_tokens = compile_tokens(tokens.clone()).expect("the model compiles");
        assert_eq!(from_tokens.source, tokens.to_string(), "{file}");
        // Doc comments survive as `#[doc = …]` attributes.
        assert!(from_tokens.source.contains("doc"), "{file}");
        let from_text = compile_str(&from_tokens.source).expect("the token text compiles");
        assert_eq!(
            from_text.listing(),
            from_tokens.listing(),
            "{file}: equations"
        );
        assert_eq!(from_text.docs, from_tokens.docs, "{file}: docs");
        assert_eq!(
            from_text.description(),
            from_tokens.description(),
            "{file}: description"
        );
        assert_eq!(
            from_text.generate(&opts).to_string(),
            from_tokens.generate(&opts).to_string(),
            "{file}: generated code"
        );
        // And the same equations as the original text.
        let original = compile_str(src).expect("the model compiles");
        assert_eq!(original.listing(), from_text.listing(), "{file}");
    }
}
