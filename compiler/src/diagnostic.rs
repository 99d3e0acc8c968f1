//! Errors in a declaration, with the spans they point at.
//!
//! Every stage collects all the problems it finds rather than stopping at the
//! first (the cxx pattern), so a user fixing a `.gear` file sees everything at
//! once. The same [`Diagnostics`] become `compile_error!`s with spans inside
//! the `transmission!` macro, and `file:line:col` messages with a caret in the
//! build script and the CLI.

use proc_macro2::{Span, TokenStream};
use quote::quote_spanned;
use std::fmt;

/// One error: what is wrong, and where.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    /// Where the problem is.
    pub span: Span,
    /// What is wrong, as a sentence fragment without trailing period
    /// (`unknown member `b7``).
    pub message: String,
}

impl Diagnostic {
    /// A diagnostic at `span`.
    pub fn new(span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            span,
            message: message.into(),
        }
    }
}

impl From<syn::Error> for Diagnostics {
    fn from(error: syn::Error) -> Self {
        Diagnostics {
            errors: error
                .into_iter()
                .map(|e| Diagnostic::new(e.span(), e.to_string()))
                .collect(),
        }
    }
}

/// A non-empty collection of [`Diagnostic`]s in source order.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    /// The errors.
    pub errors: Vec<Diagnostic>,
}

impl Diagnostics {
    /// An empty collection (add to it with [`Diagnostics::push`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an error.
    pub fn push(&mut self, span: Span, message: impl Into<String>) {
        self.errors.push(Diagnostic::new(span, message));
    }

    /// Whether no error was recorded.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// `Ok(value)` when empty, else `Err(self)`.
    pub fn into_result<T>(self, value: T) -> Result<T, Diagnostics> {
        if self.errors.is_empty() {
            Ok(value)
        } else {
            Err(self)
        }
    }

    /// One `compile_error!` per diagnostic, each spanned at its location, for
    /// the proc-macro entry point.
    pub fn to_compile_errors(&self) -> TokenStream {
        self.errors
            .iter()
            .map(|d| {
                let msg = &d.message;
                quote_spanned!(d.span=> ::core::compile_error!(#msg);)
            })
            .collect()
    }

    /// Renders every diagnostic as `file:line:col: error: message`, the source
    /// line and a caret under the span (spans carry line/column because the
    /// workspace enables proc-macro2's `span-locations`).
    pub fn render(&self, file: &str, source: &str) -> String {
        let lines: Vec<&str> = source.lines().collect();
        let mut out = String::new();
        for d in &self.errors {
            let start = d.span.start();
            let end = d.span.end();
            let (line, col) = (start.line, start.column);
            out.push_str(&format!(
                "{file}:{line}:{}: error: {}\n",
                col + 1,
                d.message
            ));
            if line >= 1 && line <= lines.len() {
                let text = lines[line - 1];
                let width = if end.line == start.line && end.column > col {
                    end.column - col
                } else {
                    1
                };
                let gutter = format!("{line}");
                out.push_str(&format!("{} |\n", " ".repeat(gutter.len())));
                out.push_str(&format!("{gutter} | {text}\n"));
                let pad: String = text
                    .chars()
                    .take(col)
                    .map(|c| if c == '\t' { '\t' } else { ' ' })
                    .collect();
                out.push_str(&format!(
                    "{} | {pad}{}\n",
                    " ".repeat(gutter.len()),
                    "^".repeat(width)
                ));
            }
        }
        out
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            let start = d.span.start();
            write!(f, "{}:{}: {}", start.line, start.column + 1, d.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}
