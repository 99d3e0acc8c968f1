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
use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use std::collections::HashMap;
use std::str::FromStr;
use syn::ext::IdentExt;
use syn::parse::{ParseStream, Parser};
use syn::{Attribute, Error, Ident, LitFloat, LitInt, Token, braced, bracketed, parenthesized};

mod kw {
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

/// The item keywords, for "expected one of" messages and suggestions.
const ITEM_KEYWORDS: &[&str] = &[
    "model",
    "const",
    "input",
    "output",
    "member",
    "gearset",
    "friction",
    "brake",
    "clutch",
    "freewheel",
    "torque_converter",
    "engine",
    "load",
    "shaft",
    "wheel",
    "vehicle",
    "gears",
];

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
enum Kind {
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
struct Key {
    name: &'static str,
    kind: Kind,
    required: bool,
}

const fn req(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: true,
    }
}

const fn opt(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: false,
    }
}

const MEMBER_KEYS: &[Key] = &[req("inertia", Kind::Number), opt("bearing", Kind::Number)];
const FIXED_MEMBER_KEYS: &[Key] = &[];
const GEARSET_KEYS: &[Key] = &[
    req("sun", Kind::Name),
    req("carrier", Kind::Name),
    req("ring", Kind::Name),
    req("teeth", Kind::Teeth),
    opt("stiffness", Kind::Number),
    opt("damping", Kind::Number),
    opt("efficiency", Kind::Number),
    opt("loss_band", Kind::Number),
];
const FRICTION_KEYS: &[Key] = &[req("curve", Kind::Curve), req("sigma0", Kind::Number)];
const SHIFT_KEYS: &[Key] = &[
    req("friction", Kind::Name),
    req("plates", Kind::Number),
    req("radius", Kind::Number),
    req("piston", Kind::Number),
    req("spring", Kind::Number),
    opt("valve_lag", Kind::Number),
    opt("max_pressure", Kind::Number),
    opt("sigma1", Kind::Number),
    opt("drag", Kind::Number),
    opt("drag_fade", Kind::Number),
    opt("heat_capacity", Kind::Number),
    opt("cooling", Kind::Number),
    opt("oil_temperature", Kind::Number),
    opt("mu_temperature", Kind::Number),
];
const FREEWHEEL_KEYS: &[Key] = &[
    req("capacity", Kind::Number),
    opt("locks", Kind::Name),
    opt("drag", Kind::Number),
    opt("stiffness", Kind::Number),
    opt("damping", Kind::Number),
];
const CONVERTER_KEYS: &[Key] = &[
    req("torque_factor", Kind::Curve),
    req("torque_ratio", Kind::Curve),
    opt("speed_band", Kind::Number),
];
const ENGINE_KEYS: &[Key] = &[req("torque", Kind::Curve)];
const LOAD_KEYS: &[Key] = &[req("viscous", Kind::Number)];
const SHAFT_KEYS: &[Key] = &[
    req("stiffness", Kind::Number),
    req("damping", Kind::Number),
    opt("ratio", Kind::Number),
];
const TIRE_KEYS: &[Key] = &[
    req("b", Kind::Number),
    req("c", Kind::Number),
    req("d", Kind::Number),
    req("e", Kind::Number),
    req("v_min", Kind::Number),
];
const WHEEL_KEYS: &[Key] = &[
    req("inertia", Kind::Number),
    req("radius", Kind::Number),
    req("rolling", Kind::Number),
    req("tire", Kind::Table(TIRE_KEYS)),
];
const VEHICLE_KEYS: &[Key] = &[
    req("mass", Kind::Number),
    req("wheelbase", Kind::Number),
    req("cg_to_front", Kind::Number),
    req("cg_height", Kind::Number),
    req("drag", Kind::Number),
    req("front", Kind::Name),
    req("rear", Kind::Name),
];

/// A parsed value.
enum Value {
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
struct Fields {
    values: Vec<(&'static str, Value)>,
}

impl Fields {
    fn get(&self, key: &str) -> Option<&Value> {
        self.values.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }

    fn number(&self, key: &str) -> Option<Number> {
        match self.get(key) {
            Some(Value::Number(n)) => Some(*n),
            _ => None,
        }
    }

    fn name(&self, key: &str) -> Option<Ident> {
        match self.get(key) {
            Some(Value::Name(i)) => Some(i.clone()),
            _ => None,
        }
    }

    fn teeth(&self, key: &str) -> Option<(Number, Number)> {
        match self.get(key) {
            Some(Value::Teeth(a, b)) => Some((*a, *b)),
            _ => None,
        }
    }

    fn curve(&self, key: &str) -> Option<Vec<(Number, Number)>> {
        match self.get(key) {
            Some(Value::Curve(c)) => Some(c.clone()),
            _ => None,
        }
    }

    fn table(&self, key: &str) -> Option<&Fields> {
        match self.get(key) {
            Some(Value::Table(t)) => Some(t),
            _ => None,
        }
    }
}

// ---------------------------------------------------------------------------
// The model parser

#[derive(Default)]
struct ModelParser {
    diags: Vec<Diagnostic>,
    consts: HashMap<String, f64>,
    header: Option<(Vec<String>, syn::Visibility, Ident)>,
    /// Whether an item other than the header was seen (the header must come first).
    seen_item: bool,
    /// Whether a (possibly malformed) header was seen.
    header_attempted: bool,
    members: Vec<ast::Member>,
    gearsets: Vec<ast::GearSet>,
    frictions: Vec<ast::FrictionMaterial>,
    shift_elements: Vec<ast::ShiftElement>,
    freewheels: Vec<ast::Freewheel>,
    converters: Vec<ast::Converter>,
    engines: Vec<ast::Engine>,
    loads: Vec<ast::Load>,
    shafts: Vec<ast::Shaft>,
    wheels: Vec<ast::Wheel>,
    vehicles: Vec<ast::Vehicle>,
    gears: Vec<ast::ShiftMatrix>,
}

impl ModelParser {
    fn push(&mut self, span: Span, message: impl Into<String>) {
        self.diags.push(Diagnostic::new(span, message));
    }

    fn push_error(&mut self, error: Error) {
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
    fn finish(mut self, first_span: Span) -> Result<ast::Model, Diagnostics> {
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

    fn parse_item(&mut self, input: ParseStream) -> syn::Result<()> {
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
        if input.peek(kw::input)
            || input.peek(kw::output)
            || input.peek(kw::member)
            || (input.peek(kw::fixed) && input.peek2(kw::member))
        {
            self.member(input, docs, start)
        } else if input.peek(kw::gearset) {
            self.gearset(input, docs, start)
        } else if input.peek(kw::friction) {
            self.friction(input, docs, start)
        } else if input.peek(kw::brake) || input.peek(kw::clutch) {
            self.shift_element(input, docs, start)
        } else if input.peek(kw::freewheel) {
            self.freewheel(input, docs, start)
        } else if input.peek(kw::torque_converter) {
            self.converter(input, docs, start)
        } else if input.peek(kw::engine) {
            self.engine(input, docs, start)
        } else if input.peek(kw::load) {
            self.load(input, docs, start)
        } else if input.peek(kw::shaft) {
            self.shaft(input, docs, start)
        } else if input.peek(kw::wheel) {
            self.wheel(input, docs, start)
        } else if input.peek(kw::vehicle) {
            self.vehicle(input, docs, start)
        } else if input.peek(kw::gears) {
            self.gears(input)
        } else {
            Err(unknown_item(input))
        }
    }

    /// Collects `///` doc comments; any other attribute is an error.
    fn docs(&mut self, attrs: &[Attribute]) -> Vec<String> {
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
    fn header(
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
    fn constant(&mut self, input: ParseStream) -> syn::Result<()> {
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

    /// `[input|output] member NAME { inertia }` or `fixed member NAME;`
    fn member(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        let role = if input.peek(kw::input) {
            input.parse::<kw::input>()?;
            ast::MemberRole::Input
        } else if input.peek(kw::output) {
            input.parse::<kw::output>()?;
            ast::MemberRole::Output
        } else if input.peek(kw::fixed) {
            input.parse::<kw::fixed>()?;
            ast::MemberRole::Fixed
        } else {
            ast::MemberRole::Internal
        };
        input.parse::<kw::member>()?;
        let name = parse_name(input)?;
        if role == ast::MemberRole::Fixed {
            let owner = format!("fixed member `{}`", ast::ident_name(&name));
            // A held member has no keys; a body is read only to name what in
            // it is not allowed (`inertia` of a member that never turns).
            if input.peek(syn::token::Brace) {
                self.body(input, FIXED_MEMBER_KEYS, &owner, name.span(), start)?;
            } else {
                input.parse::<Token![;]>()?;
            }
            self.members.push(ast::Member {
                docs,
                name,
                role,
                inertia: None,
                bearing: None,
            });
            return Ok(());
        }
        let owner = format!("member `{}`", ast::ident_name(&name));
        let (f, _) = self.body(input, MEMBER_KEYS, &owner, name.span(), start)?;
        if let Some(inertia) = f.number("inertia") {
            self.members.push(ast::Member {
                docs,
                name,
                role,
                inertia: Some(inertia),
                bearing: f.number("bearing"),
            });
        }
        Ok(())
    }

    /// `gearset NAME: simple|double_pinion { sun, carrier, ring, teeth, [stiffness], [damping] }`
    fn gearset(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::gearset>()?;
        let name = parse_name(input)?;
        input.parse::<Token![:]>()?;
        let kind_ident = Ident::parse_any(input)?;
        let kind = match kind_ident.to_string().as_str() {
            "simple" => Some(ast::GearSetKind::Simple),
            "double_pinion" => Some(ast::GearSetKind::DoublePinion),
            other => {
                self.push(
                    kind_ident.span(),
                    format!(
                        "unknown gear-set kind `{other}` (expected `simple` or `double_pinion`)"
                    ),
                );
                None
            }
        };
        let owner = format!("gear set `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, GEARSET_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            let (teeth_sun, teeth_ring) = f.teeth("teeth")?;
            Some(ast::GearSet {
                docs,
                name,
                kind: kind?,
                sun: f.name("sun")?,
                carrier: f.name("carrier")?,
                ring: f.name("ring")?,
                teeth_sun,
                teeth_ring,
                stiffness: f.number("stiffness"),
                damping: f.number("damping"),
                efficiency: f.number("efficiency"),
                loss_band: f.number("loss_band"),
                span,
            })
        })();
        self.gearsets.extend(built);
        Ok(())
    }

    /// `friction NAME { curve, sigma0 }`
    fn friction(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::friction>()?;
        let name = parse_name(input)?;
        let owner = format!("friction `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, FRICTION_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::FrictionMaterial {
                docs,
                name,
                curve: f.curve("curve")?,
                sigma0: f.number("sigma0")?,
                span,
            })
        })();
        self.frictions.extend(built);
        Ok(())
    }

    /// `brake NAME on MEMBER { … }` or `clutch NAME from MEMBER to MEMBER { … }`
    fn shift_element(
        &mut self,
        input: ParseStream,
        docs: Vec<String>,
        start: Span,
    ) -> syn::Result<()> {
        let (name, kind, noun) = if input.peek(kw::brake) {
            input.parse::<kw::brake>()?;
            let name = parse_name(input)?;
            input.parse::<kw::on>()?;
            let on = parse_name(input)?;
            (name, ast::ShiftKind::Brake { on }, "brake")
        } else {
            input.parse::<kw::clutch>()?;
            let name = parse_name(input)?;
            let (from, to) = parse_from_to(input)?;
            (name, ast::ShiftKind::Clutch { from, to }, "clutch")
        };
        let owner = format!("{noun} `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, SHIFT_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::ShiftElement {
                docs,
                name,
                kind,
                friction: f.name("friction")?,
                plates: f.number("plates")?,
                radius: f.number("radius")?,
                piston: f.number("piston")?,
                spring: f.number("spring")?,
                valve_lag: f.number("valve_lag"),
                max_pressure: f.number("max_pressure"),
                sigma1: f.number("sigma1"),
                drag: f.number("drag"),
                drag_fade: f.number("drag_fade"),
                heat_capacity: f.number("heat_capacity"),
                cooling: f.number("cooling"),
                oil_temperature: f.number("oil_temperature"),
                mu_temperature: f.number("mu_temperature"),
                span,
            })
        })();
        self.shift_elements.extend(built);
        Ok(())
    }

    /// `freewheel NAME on MEMBER { … }` or `freewheel NAME from MEMBER to MEMBER { … }`
    fn freewheel(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::freewheel>()?;
        let name = parse_name(input)?;
        let kind = if input.peek(kw::on) {
            input.parse::<kw::on>()?;
            ast::ShiftKind::Brake {
                on: parse_name(input)?,
            }
        } else {
            let (from, to) = parse_from_to(input)?;
            ast::ShiftKind::Clutch { from, to }
        };
        let owner = format!("freewheel `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, FREEWHEEL_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Freewheel {
                docs,
                name,
                kind,
                locks: f.name("locks"),
                capacity: f.number("capacity")?,
                drag: f.number("drag"),
                stiffness: f.number("stiffness"),
                damping: f.number("damping"),
                span,
            })
        })();
        self.freewheels.extend(built);
        Ok(())
    }

    /// `torque_converter NAME from MEMBER to MEMBER { … }`
    fn converter(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::torque_converter>()?;
        let name = parse_name(input)?;
        let (pump, turbine) = parse_from_to(input)?;
        let owner = format!("torque converter `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, CONVERTER_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Converter {
                docs,
                name,
                pump,
                turbine,
                torque_factor: f.curve("torque_factor")?,
                torque_ratio: f.curve("torque_ratio")?,
                speed_band: f.number("speed_band"),
                span,
            })
        })();
        self.converters.extend(built);
        Ok(())
    }

    /// `engine on MEMBER { torque }`
    fn engine(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        let keyword: kw::engine = input.parse()?;
        input.parse::<kw::on>()?;
        let member = parse_name(input)?;
        let (f, span) = self.body(input, ENGINE_KEYS, "the engine", keyword.span, start)?;
        if let Some(torque) = f.curve("torque") {
            self.engines.push(ast::Engine {
                docs,
                member,
                torque,
                span,
            });
        }
        Ok(())
    }

    /// `load NAME on MEMBER { viscous }`
    fn load(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::load>()?;
        let name = parse_name(input)?;
        input.parse::<kw::on>()?;
        let member = parse_name(input)?;
        let owner = format!("load `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, LOAD_KEYS, &owner, name.span(), start)?;
        if let Some(viscous) = f.number("viscous") {
            self.loads.push(ast::Load {
                docs,
                name,
                member,
                viscous,
                span,
            });
        }
        Ok(())
    }

    /// `shaft NAME from MEMBER to WHEEL { stiffness, damping, [ratio] }`
    fn shaft(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::shaft>()?;
        let name = parse_name(input)?;
        let (from, to) = parse_from_to(input)?;
        let owner = format!("shaft `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, SHAFT_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Shaft {
                docs,
                name,
                from,
                to,
                stiffness: f.number("stiffness")?,
                damping: f.number("damping")?,
                ratio: f.number("ratio"),
                span,
            })
        })();
        self.shafts.extend(built);
        Ok(())
    }

    /// `wheel NAME { inertia, radius, rolling, tire: { b, c, d, e, v_min } }`
    fn wheel(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::wheel>()?;
        let name = parse_name(input)?;
        let owner = format!("wheel `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, WHEEL_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            let t = f.table("tire")?;
            let tire = ast::TireCurve {
                b: t.number("b")?,
                c: t.number("c")?,
                d: t.number("d")?,
                e: t.number("e")?,
                v_min: t.number("v_min")?,
            };
            Some(ast::Wheel {
                docs,
                name,
                inertia: f.number("inertia")?,
                radius: f.number("radius")?,
                rolling: f.number("rolling")?,
                tire,
                span,
            })
        })();
        self.wheels.extend(built);
        Ok(())
    }

    /// `vehicle NAME { mass, wheelbase, cg_to_front, cg_height, drag, front, rear }`
    fn vehicle(&mut self, input: ParseStream, docs: Vec<String>, start: Span) -> syn::Result<()> {
        input.parse::<kw::vehicle>()?;
        let name = parse_name(input)?;
        let owner = format!("vehicle `{}`", ast::ident_name(&name));
        let (f, span) = self.body(input, VEHICLE_KEYS, &owner, name.span(), start)?;
        let built = (|| {
            Some(ast::Vehicle {
                docs,
                name,
                mass: f.number("mass")?,
                wheelbase: f.number("wheelbase")?,
                cg_to_front: f.number("cg_to_front")?,
                cg_height: f.number("cg_height")?,
                drag: f.number("drag")?,
                front: f.name("front")?,
                rear: f.name("rear")?,
                span,
            })
        })();
        self.vehicles.extend(built);
        Ok(())
    }

    /// `gears { NAME: ELEMENT ELEMENT …, … }`
    fn gears(&mut self, input: ParseStream) -> syn::Result<()> {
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
    fn body(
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
    fn fields(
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

    fn field(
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

    fn value(
        &mut self,
        content: ParseStream,
        kind: Kind,
        key: &Ident,
        owner: &str,
    ) -> syn::Result<Value> {
        match kind {
            Kind::Number => Ok(Value::Number(self.expr(content)?)),
            Kind::Name => Ok(Value::Name(parse_name(content)?)),
            Kind::Teeth => {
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
            Kind::Curve => {
                let inner;
                bracketed!(inner in content);
                let points = self.curve_points(&inner);
                skip_rest(&inner);
                Ok(Value::Curve(points?))
            }
            Kind::Table(spec) => {
                let inner;
                braced!(inner in content);
                let owner = format!("`{key}` of {owner}");
                Ok(Value::Table(self.fields(&inner, spec, &owner, key.span())))
            }
        }
    }

    /// `x => y, …` inside a curve's brackets.
    fn curve_points(&self, inner: ParseStream) -> syn::Result<Vec<(Number, Number)>> {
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
    fn expr(&self, input: ParseStream) -> syn::Result<Number> {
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
    fn term(&self, input: ParseStream) -> syn::Result<Number> {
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
    fn unary(&self, input: ParseStream) -> syn::Result<Number> {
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
    fn primary(&self, input: ParseStream) -> syn::Result<Number> {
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
fn parse_name(input: ParseStream) -> syn::Result<Ident> {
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
fn parse_from_to(input: ParseStream) -> syn::Result<(Ident, Ident)> {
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
fn unknown_item(input: ParseStream) -> Error {
    let expected = list(ITEM_KEYWORDS);
    let fork = input.fork();
    match fork.parse::<TokenTree>() {
        Ok(TokenTree::Ident(ident)) => {
            let word = ident.to_string();
            let mut message = format!("unknown item `{word}` (expected {expected})");
            if let Some(s) = crate::check::did_you_mean(&word, ITEM_KEYWORDS.iter().copied()) {
                message.push_str(&format!("; did you mean `{s}`?"));
            }
            Error::new(ident.span(), message)
        }
        Ok(tt) => Error::new(tt.span(), format!("expected an item ({expected})")),
        Err(e) => e,
    }
}

/// `a`, `b` or `c` style list of backticked names.
fn list(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("one of {} or {last}", rest.join(", ")),
    }
}

fn no_suffix(suffix: &str, span: Span) -> syn::Result<()> {
    if suffix.is_empty() {
        Ok(())
    } else {
        Err(Error::new(
            span,
            format!("number suffix `{suffix}` is not allowed (all numbers are `f64`)"),
        ))
    }
}

fn finite(n: Number) -> syn::Result<Number> {
    if n.value.is_finite() {
        Ok(n)
    } else {
        Err(Error::new(n.span, "number is not finite"))
    }
}

/// Folds one binary operation of a constant expression.
fn fold(lhs: Number, op: char, rhs: Number) -> syn::Result<Number> {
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
fn join(a: Span, b: Span) -> Span {
    a.join(b).unwrap_or(a)
}

/// Skips tokens up to and including the next `,` (error recovery).
fn skip_past_comma(input: ParseStream) {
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
fn skip_rest(input: ParseStream) {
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
