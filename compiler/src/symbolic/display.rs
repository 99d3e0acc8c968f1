//! Infix text for equation listings: `c_EG1·θ_EG1 + d_EG1·Δω_EG1`, with
//! minimal parentheses, `·` for multiplication, `−` for minus, superscript
//! integer powers and `a/b` for denominators.

use super::{Expr, ExprGraph, Node, Symbol};

/// Binding strength of a printed expression.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Sum,
    Product,
    Power,
    Atom,
}

const MINUS: &str = "−";
const TIMES: &str = "·";

/// A number as written in listings: shortest round-trip digits, exponent
/// notation for very large or small magnitudes, no trailing `.0`.
pub(crate) fn format_number(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            "∞".into()
        } else {
            format!("{MINUS}∞")
        };
    }
    let a = v.abs();
    let body = if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{a:e}")
    } else {
        format!("{a}")
    };
    if v.is_sign_negative() && a != 0.0 {
        format!("{MINUS}{body}")
    } else {
        body
    }
}

fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

struct Printer<'a> {
    g: &'a ExprGraph,
    name: &'a dyn Fn(Symbol) -> String,
}

impl Printer<'_> {
    fn wrap(&self, e: Expr, min: Prec) -> String {
        let (s, p) = self.print(e);
        if p < min { format!("({s})") } else { s }
    }

    fn print(&self, e: Expr) -> (String, Prec) {
        let g = self.g;
        match g.node(e) {
            Node::Const(v) => {
                let s = format_number(*v);
                let p = if s.starts_with(MINUS) {
                    Prec::Product
                } else {
                    Prec::Atom
                };
                (s, p)
            }
            Node::Symbol(s) => ((self.name)(*s), Prec::Atom),
            Node::Add(ts) => {
                let mut out = self.print(ts[0]).0;
                for &t in &ts[1..] {
                    let c = g.coefficient(t);
                    if c < 0.0 {
                        out.push_str(&format!(" {MINUS} "));
                        out.push_str(&match g.node(t) {
                            Node::Const(v) => format_number(-v),
                            Node::Mul(fs) => self.product(fs, true).0,
                            _ => unreachable!("negative coefficient on a non-product"),
                        });
                    } else {
                        out.push_str(" + ");
                        out.push_str(&self.wrap(t, Prec::Product));
                    }
                }
                (out, Prec::Sum)
            }
            Node::Mul(fs) => self.product(fs, false),
            Node::Powi(b, n) => {
                if *n < 0 {
                    let den = self.power(*b, i64::from(*n).abs());
                    (format!("1/{den}"), Prec::Product)
                } else {
                    (self.power(*b, i64::from(*n)), Prec::Power)
                }
            }
            Node::Func(f, a) => (format!("{}({})", f.name(), self.print(*a).0), Prec::Atom),
            Node::Min([a, b]) => (
                format!("min({}, {})", self.print(*a).0, self.print(*b).0),
                Prec::Atom,
            ),
            Node::Max([a, b]) => (
                format!("max({}, {})", self.print(*a).0, self.print(*b).0),
                Prec::Atom,
            ),
            Node::Table(t, x) => self.table(t.0, "", *x),
            Node::TableD1(t, x) => self.table(t.0, "′", *x),
            Node::TableD2(t, x) => self.table(t.0, "″", *x),
        }
    }

    fn table(&self, id: usize, mark: &str, x: Expr) -> (String, Prec) {
        let name = &self.g.tables()[id].name;
        (format!("{name}{mark}({})", self.print(x).0), Prec::Atom)
    }

    fn power(&self, b: Expr, n: i64) -> String {
        let base = self.wrap(b, Prec::Atom);
        if n == 1 {
            base
        } else {
            format!("{base}{}", superscript(n))
        }
    }

    /// A product; with `abs_coef` the coefficient's sign is dropped (the
    /// caller has printed a minus).
    fn product(&self, fs: &[Expr], abs_coef: bool) -> (String, Prec) {
        let p = self.g.mul_parts(fs);
        let coef = p.coef.map(|c| if abs_coef { c.abs() } else { c });
        let mut out = String::new();
        let num: Vec<String> = p.num.iter().map(|&f| self.wrap(f, Prec::Power)).collect();
        match coef {
            Some(c) if num.is_empty() => out.push_str(&format_number(c)),
            Some(-1.0) => out.push_str(MINUS),
            Some(c) if c != 1.0 => {
                out.push_str(&format_number(c));
                out.push_str(TIMES);
            }
            _ if num.is_empty() => out.push('1'),
            _ => {}
        }
        out.push_str(&num.join(TIMES));
        if !p.den.is_empty() {
            let den: Vec<String> = p
                .den
                .iter()
                .map(|&(b, k)| self.power(b, i64::from(k)))
                .collect();
            out.push('/');
            // `power` already parenthesises a compound base.
            if den.len() == 1 {
                out.push_str(&den[0]);
            } else {
                out.push_str(&format!("({})", den.join(TIMES)));
            }
        }
        (out, Prec::Product)
    }
}

impl ExprGraph {
    /// Infix text for `e`, naming symbols with `name`: minimal parentheses,
    /// `·` and `−`, functions as `abs(x)`, `max(x, y)`, tables by their name
    /// (`mu_paper_steel(x)`, derivatives `mu_paper_steel′(x)`).
    pub fn display(&self, e: Expr, name: &dyn Fn(Symbol) -> String) -> String {
        Printer { g: self, name }.print(e).0
    }
}
