//! The equation listing as LaTeX: one `align*` block (amsmath) with the
//! listing's sections as `\intertext`, every line `lhs &= rhs`.
//!
//! The conversion is textual and faithful to the listing: `·` → `\cdot`,
//! `−` → `-`, Greek letters (`ω`, `θ`, `φ`, … and the spelled-out `mu`,
//! `sigma0`, `tau`) → `\omega`, `\theta`, `\varphi`, `\mu`, `\sigma_{0}`, …,
//! `ω̇_x` and `dx/dt` → `\dot{\omega}_{x}`, `\dot{x}`, names with underscores
//! → subscripts (`T_a2` → `T_{a2}`, `F_N_FC1` → `F_{N,FC1}`), superscript
//! powers → `^{n}`, exponent notation → `\cdot 10^{n}`, known functions →
//! `\max`, `\tanh`, `\arctan`, `\operatorname{abs}`, ….

/// Greek letters written out in names.
const GREEK_NAMES: [&str; 30] = [
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Sigma", "Phi", "Omega",
];

/// A Greek (or other mathematical) character as a LaTeX command.
fn symbol_char(c: char) -> Option<&'static str> {
    Some(match c {
        'α' => "\\alpha",
        'β' => "\\beta",
        'γ' => "\\gamma",
        'δ' => "\\delta",
        'ε' => "\\varepsilon",
        'ζ' => "\\zeta",
        'η' => "\\eta",
        'θ' => "\\theta",
        'κ' => "\\kappa",
        'λ' => "\\lambda",
        'μ' => "\\mu",
        'ν' => "\\nu",
        'ξ' => "\\xi",
        'π' => "\\pi",
        'ρ' => "\\rho",
        'σ' => "\\sigma",
        'τ' => "\\tau",
        'φ' => "\\varphi",
        'χ' => "\\chi",
        'ψ' => "\\psi",
        'ω' => "\\omega",
        'Γ' => "\\Gamma",
        'Δ' => "\\Delta",
        'Θ' => "\\Theta",
        'Λ' => "\\Lambda",
        'Σ' => "\\Sigma",
        'Φ' => "\\Phi",
        'Ψ' => "\\Psi",
        'Ω' => "\\Omega",
        '∞' => "\\infty",
        _ => return None,
    })
}

/// Combining dot above (ω̇ is `ω` + U+0307).
const DOT_ABOVE: char = '\u{307}';

fn superscript_digit(c: char) -> Option<char> {
    Some(match c {
        '⁰' => '0',
        '¹' => '1',
        '²' => '2',
        '³' => '3',
        '⁴' => '4',
        '⁵' => '5',
        '⁶' => '6',
        '⁷' => '7',
        '⁸' => '8',
        '⁹' => '9',
        '⁻' => '-',
        _ => return None,
    })
}

fn is_ident_start(c: char) -> bool {
    c.is_alphabetic() || c == '_'
}

fn is_ident_continue(c: char) -> bool {
    (c.is_alphanumeric() && superscript_digit(c).is_none()) || c == '_' || c == DOT_ABOVE
}

/// Text safe inside a LaTeX subscript or `\mathit{}`: ASCII alphanumerics
/// verbatim, Greek as commands, anything else escaped or dropped.
fn plain(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if let Some(cmd) = symbol_char(c) {
            out.push_str(cmd);
            out.push(' ');
        } else if c == DOT_ABOVE {
            // Handled by the caller for bases; ignored elsewhere.
        } else {
            out.push_str("\\text{?}");
        }
    }
    out.trim_end().to_string()
}

/// The base of a name (the part before the first `_`).
fn base(text: &str, subscripts: &mut Vec<String>) -> String {
    let dotted = text.ends_with(DOT_ABOVE);
    let core: String = text.chars().filter(|&c| c != DOT_ABOVE).collect();
    let mut chars = core.chars();
    let rendered = match (chars.next(), chars.next()) {
        (Some(c), None) => symbol_char(c).map_or_else(|| plain(&core), str::to_string),
        (None, _) => String::new(),
        _ => {
            // `sigma0` → \sigma with subscript 0; `mu` → \mu.
            let letters = core.trim_end_matches(|c: char| c.is_ascii_digit());
            let digits = &core[letters.len()..];
            if GREEK_NAMES.contains(&letters) {
                if !digits.is_empty() {
                    subscripts.insert(0, digits.to_string());
                }
                format!("\\{letters}")
            } else {
                format!("\\mathit{{{}}}", plain(&core))
            }
        }
    };
    if dotted {
        format!("\\dot{{{rendered}}}")
    } else {
        rendered
    }
}

/// A name: base with comma-separated subscripts.
fn name(text: &str) -> String {
    let mut parts = text.split('_').filter(|p| !p.is_empty());
    let head = parts.next().unwrap_or("");
    let mut subscripts: Vec<String> = parts.map(plain).collect();
    let b = base(head, &mut subscripts);
    if subscripts.is_empty() {
        b
    } else {
        format!("{b}_{{{}}}", subscripts.join(","))
    }
}

/// A function name applied to an argument list.
fn function(text: &str) -> Option<&'static str> {
    Some(match text {
        "max" => "\\max",
        "min" => "\\min",
        "sin" => "\\sin",
        "cos" => "\\cos",
        "tanh" => "\\tanh",
        "atan" => "\\arctan",
        "exp" => "\\exp",
        "ln" => "\\ln",
        "abs" => "\\operatorname{abs}",
        "sign" => "\\operatorname{sign}",
        "step" => "\\operatorname{step}",
        "sqrt" => "\\operatorname{sqrt}",
        _ => return None,
    })
}

/// A number of the listing (`0.5`, `5e5`, `1e-7`).
fn number(text: &str) -> String {
    match text.split_once('e') {
        Some((mantissa, exp)) => {
            let exp = exp.trim_start_matches('+');
            if mantissa == "1" {
                format!("10^{{{exp}}}")
            } else {
                format!("{mantissa} \\cdot 10^{{{exp}}}")
            }
        }
        None => text.to_string(),
    }
}

/// Converts one side of an equation.
pub fn expression(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if is_ident_start(c) {
            let start = i;
            while i < chars.len() && is_ident_continue(chars[i]) {
                i += 1;
            }
            let ident: String = chars[start..i].iter().collect();
            let rest: String = chars[i..].iter().take(4).collect();
            let after_dt = chars.get(i + 3).copied();
            if ident.len() > 1
                && ident.starts_with('d')
                && rest.starts_with("/dt")
                && !after_dt.is_some_and(is_ident_continue)
            {
                // dx/dt → \dot{x}
                let inner = name(&ident[1..]);
                out.push_str(&dot_of(&inner));
                i += 3;
            } else if chars.get(i) == Some(&'(') && function(&ident).is_some() {
                out.push_str(function(&ident).unwrap_or_default());
            } else {
                out.push_str(&name(&ident));
            }
            continue;
        }
        if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)) {
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_digit()
                    || chars[i] == '.'
                    || (chars[i] == 'e'
                        && chars
                            .get(i + 1)
                            .is_some_and(|&n| n.is_ascii_digit() || n == '-'))
                    || (chars[i] == '-' && i > start && chars[i - 1] == 'e'))
            {
                i += 1;
            }
            let n: String = chars[start..i].iter().collect();
            out.push_str(&number(&n));
            continue;
        }
        if superscript_digit(c).is_some() {
            let mut exp = String::new();
            while let Some(d) = chars.get(i).copied().and_then(superscript_digit) {
                exp.push(d);
                i += 1;
            }
            out.push_str(&format!("^{{{exp}}}"));
            continue;
        }
        match c {
            '·' => out.push_str(" \\cdot "),
            '−' | '-' => out.push('-'),
            '′' => out.push('\''),
            '″' => out.push_str("''"),
            ',' => out.push_str(",\\ "),
            '+' | '=' | '/' | '(' | ')' | '[' | ']' | '<' | '>' | '|' | '!' | ':' | ';' | '.' => {
                out.push(c)
            }
            ' ' => out.push(' '),
            '{' => out.push_str("\\{"),
            '}' => out.push_str("\\}"),
            '#' | '$' | '%' | '&' | '_' => {
                out.push('\\');
                out.push(c);
            }
            '^' => out.push_str("\\hat{}"),
            '~' => out.push_str("\\sim "),
            '\\' => out.push_str("\\backslash "),
            c => match symbol_char(c) {
                Some(cmd) => {
                    out.push_str(cmd);
                    out.push(' ');
                }
                None => out.push_str("\\text{?}"),
            },
        }
        i += 1;
    }
    // Collapse runs of spaces.
    let mut collapsed = String::with_capacity(out.len());
    for ch in out.chars() {
        if ch == ' ' && collapsed.ends_with(' ') {
            continue;
        }
        collapsed.push(ch);
    }
    collapsed.trim().to_string()
}

/// `\dot{…}` of a rendered name, keeping the subscript outside the dot.
fn dot_of(rendered: &str) -> String {
    match rendered.find("_{") {
        Some(at) => format!("\\dot{{{}}}{}", &rendered[..at], &rendered[at..]),
        None => format!("\\dot{{{rendered}}}"),
    }
}

/// Text for `\intertext{…}` and comments.
fn text(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        match c {
            '#' | '$' | '%' | '&' | '_' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '\\' => out.push_str("\\textbackslash{}"),
            '^' => out.push_str("\\^{}"),
            '~' => out.push_str("\\~{}"),
            c if c.is_ascii() => out.push(c),
            c => match symbol_char(c) {
                Some(cmd) => out.push_str(&format!("${cmd}$")),
                None => out.push('?'),
            },
        }
    }
    out
}

/// The whole listing as one `align*` block, preceded by comment lines.
pub fn listing_to_latex(listing: &str) -> String {
    let mut out = String::new();
    let mut rows: Vec<String> = Vec::new();
    for line in listing.lines() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(title) = line.strip_prefix("# ") {
            rows.push(format!("\\intertext{{{}}}", text(title)));
        } else if let Some((lhs, rhs)) = line.split_once(" = ") {
            rows.push(format!("{} &= {}", expression(lhs), expression(rhs)));
        } else if rows.is_empty() && out.is_empty() {
            // The header line (`model NineSpeed: 29 states, …`).
            out.push_str(&format!("% {}\n", line.replace('%', "\\%")));
        } else {
            rows.push(format!("&\\text{{{}}}", text(line)));
        }
    }
    out.push_str("% Generated by `orrery equations --latex`; needs \\usepackage{amsmath}.\n");
    out.push_str("\\begin{align*}\n");
    for (i, row) in rows.iter().enumerate() {
        out.push_str(row);
        // Every row but the last ends the line; `\intertext` follows a `\\`.
        let next_is_last = i + 1 == rows.len();
        if !next_is_last && !row.starts_with("\\intertext") {
            out.push_str(" \\\\");
        }
        out.push('\n');
    }
    out.push_str("\\end{align*}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn member_balance() {
        assert_eq!(
            expression("J_in · ω̇_in"),
            "J_{in} \\cdot \\dot{\\omega}_{in}"
        );
        assert_eq!(
            expression("T_in + T_a2 − T_FC5 − T_FC6"),
            "T_{in} + T_{a2} - T_{FC5} - T_{FC6}"
        );
    }

    #[test]
    fn names_numbers_and_functions() {
        assert_eq!(expression("mu_FC1"), "\\mu_{FC1}");
        assert_eq!(
            expression("sigma0_FC1·z_FC1"),
            "\\sigma_{0,FC1} \\cdot z_{FC1}"
        );
        assert_eq!(expression("F_N_FC1"), "F_{N,FC1}");
        assert_eq!(expression("dθ_EG1/dt"), "\\dot{\\theta}_{EG1}");
        assert_eq!(expression("dv_vehicle/dt"), "\\dot{v}_{vehicle}");
        assert_eq!(expression("max(x, 0)"), "\\max(x,\\ 0)");
        assert_eq!(expression("5e5·x²"), "5 \\cdot 10^{5} \\cdot x^{2}");
        assert_eq!(expression("1e-7"), "10^{-7}");
        assert_eq!(expression("dw_EG1"), "\\mathit{dw}_{EG1}");
    }
}
