//! Parser: DSL tokens → [`ast::Model`].
//!
//! The DSL is made of Rust tokens, so the same text works inside
//! `transmission! { … }` and in a `.gear` file. `//` comments are ordinary
//! comments; `///` doc comments become the `docs` of the item they precede.
//!
//! ```text
//! /// Doc comment of the model.
//! pub model NineSpeed;                       // header: first item, visibility optional
//!
//! const C_B = 5e5;                           // a named constant for the numbers below
//!
//! input  member r#in { inertia: 0.30 }       // roles: `input member`, `output member`, `member`
//! member b2          { inertia: 0.010 }
//! output member c3b4 { inertia: 0.035 }
//!
//! gearset EG1: simple        { sun: a1, carrier: b1c2, ring: c1a3, teeth: 46 / 86 }
//! gearset EG9: double_pinion { sun: x, carrier: y, ring: z, teeth: 30 / 90,
//!                              stiffness: C_B, damping: 120 }        // both optional
//!
//! friction paper_steel { curve: [0.0 => 0.100, 0.5 => 0.110, 2 => 0.120], sigma0: 5000 }
//!
//! brake  FC1 on b2           { friction: paper_steel, plates: 8, radius: 0.09,
//!                              piston: 0.016, spring: 1500 }
//! clutch FC3 from b2 to c1a3 { friction: paper_steel, plates: 6, radius: 0.1,
//!                              piston: 0.012, spring: 1200, valve_lag: 0.02 }
//!                              // optional: valve_lag, max_pressure, sigma1
//! freewheel F1 on b2 { capacity: 800, drag: 0.5 }  // one-way clutch; also `from X to Y`
//!                              // optional: locks (backward|forward), drag, stiffness, damping
//! torque_converter TC from pump to r#in {    // K* = T_pump/ω_pump² and T_turbine/T_pump over SR
//!     torque_factor: [0 => 4.0e-3, 0.8 => 3.0e-3, 1 => 0],
//!     torque_ratio: [0 => 2.1, 0.8 => 1.1, 1 => 1.0] }   // optional: speed_band (rad/s)
//!
//! engine on r#in { torque: [800 => 350, 1000 => 450, 6500 => 0] }   // rpm => N·m
//! load drag on c3b4 { viscous: 2.0 }
//! shaft shaft_1 from c3b4 to front { stiffness: 1e4, damping: 50, ratio: 3.07 }  // ratio optional
//! wheel front { inertia: 3.0, radius: 0.37, rolling: 0.012,
//!               tire: { b: 10, c: 1.9, d: 1.0, e: 0.97, v_min: 0.5 } }
//! vehicle body { mass: 3500, wheelbase: 3.3, cg_to_front: 1.6, cg_height: 0.65,
//!                drag: 0.5 * 1.2 * 0.35 * 2.8, front: front, rear: rear }
//!
//! gears { R: FC2 FC3 FC4, 1: FC1 FC2 FC4, 2: FC1 FC4 FC6, }
//! ```
//!
//! * Every item but the header and `const` ends in a `{ key: value, … }` body.
//!   Keys come in any order, separated by commas (trailing comma allowed).
//!   Unknown, duplicate and missing keys are errors.
//! * Numbers are constant expressions, folded here: integer and float
//!   literals (no suffixes), unary `-`, `+ - * /`, parentheses and the names
//!   of `const`s declared earlier in the file. The resulting [`ast::Number`]
//!   carries the span of the whole expression.
//! * `teeth: SUN / RING` takes two numbers (literals, constants or
//!   parenthesised expressions) separated by `/`; curves are
//!   `[x => y, …]` lists of number pairs.
//! * Gear names are identifiers or integer literals; a gear's shift elements
//!   are separated by spaces, gears by commas.
//! * Names that are Rust keywords need the raw prefix (`r#in`); the name of
//!   `r#in` is `in`.
//!
//! The parser never stops at the first mistake: every item is split off at
//! its closing `}` (or `;`) and parsed on its own, every key of a body is
//! parsed on its own, and all errors come back in source order.

use crate::ast::{self, Number};
use crate::diagnostic::{Diagnostic, Diagnostics};
use crate::elements;
use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use std::collections::HashMap;
use std::str::FromStr;
use syn::ext::IdentExt;
use syn::parse::{ParseStream, Parser};
use syn::{Attribute, Error, Ident, LitFloat, LitInt, Token, braced, bracketed, parenthesized};

pub(crate) mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(input);
    syn::custom_keyword!(output);
    syn::custom_keyword!(member);
    syn::custom_keyword!(fixed);
    syn::custom_keyword!(gearset);
    syn::custom_keyword!(friction);
    syn::custom_keyword!(brake);
    syn::custom_keyword!(clutch);
    syn::custom_keyword!(freewheel);
    syn::custom_keyword!(torque_converter);
    syn::custom_keyword!(engine);
    syn::custom_keyword!(load);
    syn::custom_keyword!(shaft);
    syn::custom_keyword!(wheel);
    syn::custom_keyword!(vehicle);
    syn::custom_keyword!(gears);
    syn::custom_keyword!(on);
    syn::custom_keyword!(from);
    syn::custom_keyword!(to);
}

/// The item keywords, for "expected one of" messages and suggestions: the
/// header, constants, every element kind's and the shift matrix's.
fn item_keywords() -> Vec<&'static str> {
    let mut words = vec!["model", "const"];
    words.extend(elements::ALL.iter().flat_map(|kind| kind.keywords()));
    words.push("gears");
    words
}

/// Parses a declaration from source text (a `.gear` file).
///
/// The text is lexed as Rust tokens (a lexing error, such as an unclosed
/// bracket, is a diagnostic too) and handed to [`parse_tokens`]; spans carry
/// the line and column in `src`.
pub fn parse_str(src: &str) -> Result<ast::Model, Diagnostics> {
    match TokenStream::from_str(src) {
        Ok(tokens) => parse_tokens(tokens),
        Err(e) => {
            let mut diags = Diagnostics::new();
            diags.push(
                e.span(),
                "cannot split the declaration into tokens (unbalanced delimiter or malformed literal)",
            );
            Err(diags)
        }
    }
}

/// Parses a declaration from tokens (the input of `transmission! { … }`).
///
/// Returns every syntax error found, in source order; names are not resolved
/// here (that is [`crate::check::check`]).
pub fn parse_tokens(tokens: TokenStream) -> Result<ast::Model, Diagnostics> {
    parse_tokens_named(tokens).1
}

/// [`parse_tokens`], with the model's name from its `model Name;` header
/// whenever the header parsed, even if other items did not: the
/// `transmission!` macro names its placeholder module after it
/// ([`crate::placeholder`]). `None` when no header parsed.
pub fn parse_tokens_named(tokens: TokenStream) -> (Option<Ident>, Result<ast::Model, Diagnostics>) {
    let first_span = tokens.clone().into_iter().next().map(|t| t.span());
    let mut p = ModelParser::default();
    for item in split_items(tokens) {
        p.item(item);
    }
    let name = p.header.as_ref().map(|(_, _, name)| name.clone());
    (name, p.finish(first_span.unwrap_or_else(Span::call_site)))
}

// ---------------------------------------------------------------------------
// Splitting the input into items

/// The tokens of one top-level item, up to and including its closing `{…}`
/// group or `;`.
struct RawItem {
    tokens: TokenStream,
    /// Span of the last token (where an unterminated item is cut off).
    last: Span,
    /// Whether the item ended in `{…}` or `;` (rather than at end of input).
    terminated: bool,
}

fn split_items(tokens: TokenStream) -> Vec<RawItem> {
    let mut items = Vec::new();
    let mut current: Vec<TokenTree> = Vec::new();
    for tt in tokens {
        let ends = match &tt {
            TokenTree::Punct(p) => p.as_char() == ';',
            TokenTree::Group(g) => g.delimiter() == Delimiter::Brace,
            _ => false,
        };
        let last = tt.span();
        current.push(tt);
        if ends {
            items.push(RawItem {
                tokens: current.drain(..).collect(),
                last,
                terminated: true,
            });
        }
    }
    if let Some(last) = current.last().map(TokenTree::span) {
        items.push(RawItem {
            tokens: current.into_iter().collect(),
            last,
            terminated: false,
        });
    }
    items
}

// ---------------------------------------------------------------------------
// Key/value bodies, shared by every item

/// What a key's value looks like.
#[derive(Clone, Copy)]
pub(crate) enum ValueKind {
    /// A constant expression.
    Number,
    /// A name (member, wheel, friction material).
    Name,
    /// `INT / INT`.
    Teeth,
    /// `[x => y, …]`.
    Curve,
    /// A nested `{ key: value, … }` body.
    Table(&'static [Key]),
}

/// One key an item's body accepts.
pub(crate) struct Key {
    pub(crate) name: &'static str,
    pub(crate) kind: ValueKind,
    pub(crate) required: bool,
}

pub(crate) const fn req(name: &'static str, kind: ValueKind) -> Key {
    Key {
        name,
        kind,
        required: true,
    }
}

pub(crate) const fn opt(name: &'static str, kind: ValueKind) -> Key {
    Key {
        name,
        kind,
        required: false,
    }
}

/// A parsed value.
pub(crate) enum Value {
    Number(Number),
    Name(Ident),
    Teeth(Number, Number),
    Curve(Vec<(Number, Number)>),
    Table(Fields),
}

/// The well-formed values of a body, by key. Keys whose value failed to parse
/// are absent (their error is already recorded), so an item is only built
/// when every required value is here.
#[derive(Default)]
pub(crate) struct Fields {
    pub(crate) values: Vec<(&'static str, Value)>,
}

impl Fields {
    pub(crate) fn get(&self, key: &str) -> Option<&Value> {
        self.values.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }

    pub(crate) fn number(&self, key: &str) -> Option<Number> {
        match self.get(key) {
            Some(Value::Number(n)) => Some(*n),
            _ => None,
        }
    }

    pub(crate) fn name(&self, key: &str) -> Option<Ident> {
        match self.get(key) {
            Some(Value::Name(i)) => Some(i.clone()),
            _ => None,
        }
    }

    pub(crate) fn teeth(&self, key: &str) -> Option<(Number, Number)> {
        match self.get(key) {
            Some(Value::Teeth(a, b)) => Some((*a, *b)),
            _ => None,
        }
    }

    pub(crate) fn curve(&self, key: &str) -> Option<Vec<(Number, Number)>> {
        match self.get(key) {
            Some(Value::Curve(c)) => Some(c.clone()),
            _ => None,
        }
    }

    pub(crate) fn table(&self, key: &str) -> Option<&Fields> {
        match self.get(key) {
            Some(Value::Table(t)) => Some(t),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------------------
// The model parser

#[derive(Default)]
pub(crate) struct ModelParser {
    pub(crate) diags: Vec<Diagnostic>,
    pub(crate) consts: HashMap<String, f64>,
    pub(crate) header: Option<(Vec<String>, syn::Visibility, Ident)>,
    /// Whether an item other than the header was seen (the header must come first).
    pub(crate) seen_item: bool,
    /// Whether a (possibly malformed) header was seen.
    pub(crate) header_attempted: bool,
    pub(crate) members: Vec<ast::Member>,
    pub(crate) gearsets: Vec<ast::GearSet>,
    pub(crate) frictions: Vec<ast::FrictionMaterial>,
    pub(crate) shift_elements: Vec<ast::ShiftElement>,
    pub(crate) freewheels: Vec<ast::Freewheel>,
    pub(crate) converters: Vec<ast::Converter>,
    pub(crate) engines: Vec<ast::Engine>,
    pub(crate) loads: Vec<ast::Load>,
    pub(crate) shafts: Vec<ast::Shaft>,
    pub(crate) wheels: Vec<ast::Wheel>,
    pub(crate) vehicles: Vec<ast::Vehicle>,
    pub(crate) gears: Vec<ast::ShiftMatrix>,
}

impl ModelParser {
    pub(crate) fn push(&mut self, span: Span, message: impl Into<String>) {
        self.diags.push(Diagnostic::new(span, message));
    }

    pub(crate) fn push_error(&mut self, error: Error) {
        for e in error {
            self.diags.push(Diagnostic::new(e.span(), e.to_string()));
        }
    }

    /// Parses one top-level item, recording its errors.
    fn item(&mut self, raw: RawItem) {
        let RawItem {
            mut tokens,
            last,
            terminated,
        } = raw;
        if !terminated {
            // An item cut off by the end of the input. Left alone, syn would
            // report "unexpected end of input" at the call site; a sentinel
            // token that no rule accepts moves the error to the item's last
            // token instead.
            let mut sentinel = proc_macro2::Punct::new('@', proc_macro2::Spacing::Alone);
            sentinel.set_span(last);
            tokens.extend([TokenTree::Punct(sentinel)]);
        }
        let result = (|input: ParseStream| self.parse_item(input)).parse2(tokens);
        if let Err(error) = result {
            self.push_error(error);
        }
    }

    /// Assembles the model, or returns every error in source order.
    pub(crate) fn finish(mut self, first_span: Span) -> Result<ast::Model, Diagnostics> {
        let header = self.header.take();
        if header.is_none() && !self.header_attempted {
            self.push(
                first_span,
                "missing model header: expected `model Name;` as the first item",
            );
        }
        let mut errors = std::mem::take(&mut self.diags);
        match header {
            Some((docs, vis, name)) if errors.is_empty() => Ok(ast::Model {
                docs,
                vis,
                name,
                members: self.members,
                gearsets: self.gearsets,
                frictions: self.frictions,
                shift_elements: self.shift_elements,
                freewheels: self.freewheels,
                converters: self.converters,
                engines: self.engines,
                loads: self.loads,
                shafts: self.shafts,
                wheels: self.wheels,
                vehicles: self.vehicles,
                gears: self.gears,
            }),
            _ => {
                sort_by_position(&mut errors);
                Err(Diagnostics { errors })
            }
        }
    }

    pub(crate) fn parse_item(&mut self, input: ParseStream) -> syn::Result<()> {
        if input.peek(Token![#]) && input.peek2(Token![!]) {
            for attr in input.call(Attribute::parse_inner)? {
                self.push(
                    attr.pound_token.span,
                    "inner attributes and `//!` comments are not supported; \
                     document the model with `///` on its `model` header",
                );
            }
        }
        let attrs = input.call(Attribute::parse_outer)?;
        let docs = self.docs(&attrs);
        let start = input.span();
        let vis: syn::Visibility = input.parse()?;
        let is_header = input.peek(kw::model);
        if !matches!(vis, syn::Visibility::Inherited) && !is_header {
            self.push(start, "visibility is only allowed on the `model` header");
        }
        if is_header {
            return self.header(input, docs, vis);
        }
        if input.peek(Token![const]) {
            self.seen_item = true;
            return self.constant(input);
        }
        self.seen_item = true;
        if let Some(kind) = elements::Kind::peek(input) {
            kind.parse(self, input, docs, start)
        } else if input.peek(kw::gears) {
            self.gears(input)
        } else {
            Err(unknown_item(input))
        }
    }

    /// Collects `///` doc comments; any other attribute is an error.
    pub(crate) fn docs(&mut self, attrs: &[Attribute]) -> Vec<String> {
        let mut docs = Vec::new();
        for attr in attrs {
            let doc = match &attr.meta {
                syn::Meta::NameValue(nv) if nv.path.is_ident("doc") => match &nv.value {
                    syn::Expr::Lit(syn::ExprLit {
                        lit: syn::Lit::Str(s),
                        ..
                    }) => Some(s.value()),
                    _ => None,
                },
                _ => None,
            };
            match doc {
                Some(text) => {
                    docs.push(text.strip_prefix(' ').map(str::to_owned).unwrap_or(text));
                }
                None => self.push(
                    attr.pound_token.span,
                    "unsupported attribute: only doc comments (`///`) are allowed here",
                ),
            }
        }
        docs
    }

    /// `model Name;`
    pub(crate) fn header(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        vis: syn::Visibility,
    ) -> syn::Result<()> {
        self.header_attempted = true;
        let keyword: kw::model = input.parse()?;
        let name = parse_name(input)?;
        input.parse::<Token![;]>()?;
        if self.header.is_some() {
            self.push(name.span(), "duplicate model header");
        } else {
            if self.seen_item {
                self.push(
                    keyword.span,
                    "the `model Name;` header must be the first item",
                );
            }
            self.header = Some((docs, vis, name));
        }
        Ok(())
    }

    /// `const NAME = expr;`
    pub(crate) fn constant(&mut self, input: ParseStream) -> syn::Result<()> {
        input.parse::<Token![const]>()?;
        let name = parse_name(input)?;
        input.parse::<Token![=]>()?;
        let value = self.expr(input)?;
        input.parse::<Token![;]>()?;
        let key = ast::ident_name(&name);
        match self.consts.entry(key) {
            std::collections::hash_map::Entry::Occupied(e) => {
                let message = format!("duplicate constant `{}`", e.key());
                self.push(name.span(), message);
            }
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(value.value);
            }
        }
        Ok(())
    }

    /// `gears { NAME: ELEMENT ELEMENT …, … }`
    pub(crate) fn gears(&mut self, input: ParseStream) -> syn::Result<()> {
        let keyword: kw::gears = input.parse()?;
        let content;
        braced!(content in input);
        let mut gears = Vec::new();
        while !content.is_empty() {
            match parse_gear(&content) {
                Ok(gear) => gears.push(gear),
                Err(e) => {
                    self.push_error(e);
                    skip_past_comma(&content);
                }
            }
        }
        self.gears.push(ast::ShiftMatrix {
            gears,
            span: keyword.span,
        });
        Ok(())
    }

    // -- bodies ------------------------------------------------------------

    /// Parses an item's `{ key: value, … }` body against `spec`. Returns the
    /// well-formed values and the span of the whole declaration (from `start`
    /// to the closing brace). Errors are recorded, not returned, except when
    /// there is no brace group at all.
    pub(crate) fn body(
        &mut self,
        input: ParseStream,
        spec: &'static [Key],
        owner: &str,
        owner_span: Span,
        start: Span,
    ) -> syn::Result<(Fields, Span)> {
        let content;
        let brace = braced!(content in input);
        let fields = self.fields(&content, spec, owner, owner_span);
        Ok((fields, join(start, brace.span.join())))
    }

    /// Parses `key: value, …` until `content` is exhausted.
    pub(crate) fn fields(
        &mut self,
        content: ParseStream,
        spec: &'static [Key],
        owner: &str,
        owner_span: Span,
    ) -> Fields {
        let mut fields = Fields::default();
        let mut seen: Vec<&'static str> = Vec::new();
        while !content.is_empty() {
            if let Err(e) = self.field(content, spec, owner, &mut seen, &mut fields) {
                self.push_error(e);
                skip_past_comma(content);
            }
        }
        for key in spec {
            if key.required && !seen.contains(&key.name) {
                self.push(owner_span, format!("{owner} is missing key `{}`", key.name));
            }
        }
        fields
    }

    pub(crate) fn field(
        &mut self,
        content: ParseStream,
        spec: &'static [Key],
        owner: &str,
        seen: &mut Vec<&'static str>,
        fields: &mut Fields,
    ) -> syn::Result<()> {
        if !content.peek(Ident::peek_any) {
            return Err(content.error("expected a key (`key: value`)"));
        }
        let key_ident = Ident::parse_any(content)?;
        let key_name = key_ident.to_string();
        let Some(key) = spec.iter().find(|k| k.name == key_name) else {
            let names: Vec<&str> = spec.iter().map(|k| k.name).collect();
            let mut message = if names.is_empty() {
                format!("unknown key `{key_name}` in {owner} (it takes no keys)")
            } else {
                format!(
                    "unknown key `{key_name}` in {owner} (expected {})",
                    list(&names)
                )
            };
            if let Some(s) = crate::check::did_you_mean(&key_name, names.iter().copied()) {
                message.push_str(&format!("; did you mean `{s}`?"));
            }
            return Err(Error::new(key_ident.span(), message));
        };
        let duplicate = seen.contains(&key.name);
        if duplicate {
            self.push(
                key_ident.span(),
                format!("duplicate key `{key_name}` in {owner}"),
            );
        } else {
            seen.push(key.name);
        }
        content.parse::<Token![:]>()?;
        let value = self.value(content, key.kind, &key_ident, owner)?;
        if !duplicate {
            fields.values.push((key.name, value));
        }
        if !content.is_empty() {
            content.parse::<Token![,]>()?;
        }
        Ok(())
    }

    pub(crate) fn value(
        &mut self,
        content: ParseStream,
        kind: ValueKind,
        key: &Ident,
        owner: &str,
    ) -> syn::Result<Value> {
        match kind {
            ValueKind::Number => Ok(Value::Number(self.expr(content)?)),
            ValueKind::Name => Ok(Value::Name(parse_name(content)?)),
            ValueKind::Teeth => {
                let sun = self.unary(content)?;
                if !content.peek(Token![/]) {
                    return Err(content.error(
                        "expected `/` between the sun and ring tooth counts (`teeth: 46 / 86`)",
                    ));
                }
                content.parse::<Token![/]>()?;
                let ring = self.unary(content)?;
                Ok(Value::Teeth(sun, ring))
            }
            ValueKind::Curve => {
                let inner;
                bracketed!(inner in content);
                let points = self.curve_points(&inner);
                skip_rest(&inner);
                Ok(Value::Curve(points?))
            }
            ValueKind::Table(spec) => {
                let inner;
                braced!(inner in content);
                let owner = format!("`{key}` of {owner}");
                Ok(Value::Table(self.fields(&inner, spec, &owner, key.span())))
            }
        }
    }

    /// `x => y, …` inside a curve's brackets.
    pub(crate) fn curve_points(&self, inner: ParseStream) -> syn::Result<Vec<(Number, Number)>> {
        let mut points = Vec::new();
        while !inner.is_empty() {
            let x = self.expr(inner)?;
            inner.parse::<Token![=>]>()?;
            let y = self.expr(inner)?;
            points.push((x, y));
            if !inner.is_empty() {
                inner.parse::<Token![,]>()?;
            }
        }
        Ok(points)
    }

    // -- constant expressions ------------------------------------------------

    /// `term (('+' | '-') term)*`
    pub(crate) fn expr(&self, input: ParseStream) -> syn::Result<Number> {
        let mut lhs = self.term(input)?;
        loop {
            let op = if input.peek(Token![+]) {
                input.parse::<Token![+]>()?;
                '+'
            } else if input.peek(Token![-]) && !input.peek(Token![->]) {
                input.parse::<Token![-]>()?;
                '-'
            } else {
                return Ok(lhs);
            };
            let rhs = self.term(input)?;
            lhs = fold(lhs, op, rhs)?;
        }
    }

    /// `unary (('*' | '/') unary)*`
    pub(crate) fn term(&self, input: ParseStream) -> syn::Result<Number> {
        let mut lhs = self.unary(input)?;
        loop {
            let op = if input.peek(Token![*]) {
                input.parse::<Token![*]>()?;
                '*'
            } else if input.peek(Token![/]) {
                input.parse::<Token![/]>()?;
                '/'
            } else {
                return Ok(lhs);
            };
            let rhs = self.unary(input)?;
            lhs = fold(lhs, op, rhs)?;
        }
    }

    /// `'-' unary | primary`
    pub(crate) fn unary(&self, input: ParseStream) -> syn::Result<Number> {
        if input.peek(Token![-]) {
            let minus: Token![-] = input.parse()?;
            let n = self.unary(input)?;
            Ok(Number {
                value: -n.value,
                span: join(minus.span, n.span),
            })
        } else {
            self.primary(input)
        }
    }

    /// A literal, a constant's name or a parenthesised expression.
    pub(crate) fn primary(&self, input: ParseStream) -> syn::Result<Number> {
        let (value, span) = if input.peek(syn::token::Paren) {
            let inner;
            let paren = parenthesized!(inner in input);
            let result = self.expr(&inner).and_then(|n| {
                if inner.is_empty() {
                    Ok(n)
                } else {
                    Err(inner.error("expected an operator (`+`, `-`, `*`, `/`) or `)`"))
                }
            });
            skip_rest(&inner);
            (result?.value, paren.span.join())
        } else if input.peek(LitInt) {
            let lit: LitInt = input.parse()?;
            no_suffix(lit.suffix(), lit.span())?;
            (lit.base10_parse::<f64>()?, lit.span())
        } else if input.peek(LitFloat) {
            let lit: LitFloat = input.parse()?;
            no_suffix(lit.suffix(), lit.span())?;
            (lit.base10_parse::<f64>()?, lit.span())
        } else if input.peek(Ident) {
            let ident: Ident = input.parse()?;
            let name = ast::ident_name(&ident);
            match self.consts.get(&name) {
                Some(v) => (*v, ident.span()),
                None => {
                    let mut message = format!("unknown constant `{name}`");
                    let known = self.consts.keys().map(String::as_str);
                    if let Some(s) = crate::check::did_you_mean(&name, known) {
                        message.push_str(&format!("; did you mean `{s}`?"));
                    }
                    return Err(Error::new(ident.span(), message));
                }
            }
        } else {
            return Err(input.error("expected a number"));
        };
        finite(Number { value, span })
    }
}

// ---------------------------------------------------------------------------
// Small helpers

/// A name: an identifier, with a hint when it is a Rust keyword.
pub(crate) fn parse_name(input: ParseStream) -> syn::Result<Ident> {
    if input.peek(Ident) {
        return input.parse();
    }
    let fork = input.fork();
    if let Ok(keyword) = Ident::parse_any(&fork) {
        return Err(Error::new(
            keyword.span(),
            format!("`{keyword}` is a Rust keyword; write it as `r#{keyword}`"),
        ));
    }
    Err(input.error("expected a name"))
}

/// One row of a shift matrix: `NAME: ELEMENT ELEMENT …` and its comma.
/// `from X to Y` (the ends of a clutch, freewheel, converter or shaft).
pub(crate) fn parse_from_to(input: ParseStream) -> syn::Result<(Ident, Ident)> {
    input.parse::<kw::from>()?;
    let from = parse_name(input)?;
    input.parse::<kw::to>()?;
    Ok((from, parse_name(input)?))
}

fn parse_gear(content: ParseStream) -> syn::Result<ast::Gear> {
    let (name, span) = if content.peek(LitInt) {
        let lit: LitInt = content.parse()?;
        (lit.to_string(), lit.span())
    } else if content.peek(Ident::peek_any) {
        let ident = Ident::parse_any(content)?;
        (ast::ident_name(&ident), ident.span())
    } else {
        return Err(content.error("expected a gear name (an identifier or an integer)"));
    };
    content.parse::<Token![:]>()?;
    let mut elements = Vec::new();
    while content.peek(Ident) {
        elements.push(content.parse::<Ident>()?);
    }
    if !content.is_empty() {
        if !content.peek(Token![,]) {
            return Err(content.error("expected a shift element or `,`"));
        }
        content.parse::<Token![,]>()?;
    }
    Ok(ast::Gear {
        name,
        span,
        elements,
    })
}

/// The error for a token that starts no known item.
pub(crate) fn unknown_item(input: ParseStream) -> Error {
    let expected = list(&item_keywords());
    let fork = input.fork();
    match fork.parse::<TokenTree>() {
        Ok(TokenTree::Ident(ident)) => {
            let word = ident.to_string();
            let mut message = format!("unknown item `{word}` (expected {expected})");
            if let Some(s) = crate::check::did_you_mean(&word, item_keywords()) {
                message.push_str(&format!("; did you mean `{s}`?"));
            }
            Error::new(ident.span(), message)
        }
        Ok(tt) => Error::new(tt.span(), format!("expected an item ({expected})")),
        Err(e) => e,
    }
}

/// `a`, `b` or `c` style list of backticked names.
pub(crate) fn list(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("one of {} or {last}", rest.join(", ")),
    }
}

pub(crate) fn no_suffix(suffix: &str, span: Span) -> syn::Result<()> {
    if suffix.is_empty() {
        Ok(())
    } else {
        Err(Error::new(
            span,
            format!("number suffix `{suffix}` is not allowed (all numbers are `f64`)"),
        ))
    }
}

pub(crate) fn finite(n: Number) -> syn::Result<Number> {
    if n.value.is_finite() {
        Ok(n)
    } else {
        Err(Error::new(n.span, "number is not finite"))
    }
}

/// Folds one binary operation of a constant expression.
pub(crate) fn fold(lhs: Number, op: char, rhs: Number) -> syn::Result<Number> {
    let span = join(lhs.span, rhs.span);
    let value = match op {
        '+' => lhs.value + rhs.value,
        '-' => lhs.value - rhs.value,
        '*' => lhs.value * rhs.value,
        _ => {
            if rhs.value == 0.0 {
                return Err(Error::new(rhs.span, "division by zero"));
            }
            lhs.value / rhs.value
        }
    };
    finite(Number { value, span })
}

/// The span from `a` to `b`, or `a` where spans cannot be joined (inside a
/// proc macro on stable Rust).
pub(crate) fn join(a: Span, b: Span) -> Span {
    a.join(b).unwrap_or(a)
}

/// Skips tokens up to and including the next `,` (error recovery).
pub(crate) fn skip_past_comma(input: ParseStream) {
    while !input.is_empty() {
        if input.peek(Token![,]) {
            let _ = input.parse::<Token![,]>();
            return;
        }
        let _ = input.parse::<TokenTree>();
    }
}

/// Consumes whatever is left of a delimited group, so that syn does not
/// report it again as an "unexpected token" once the error is recorded.
pub(crate) fn skip_rest(input: ParseStream) {
    while !input.is_empty() {
        if input.parse::<TokenTree>().is_err() {
            return;
        }
    }
}

/// Stable sort by start position (line, column).
pub(crate) fn sort_by_position(errors: &mut [Diagnostic]) {
    errors.sort_by_key(|d| {
        let start = d.span.start();
        (start.line, start.column)
    });
}
