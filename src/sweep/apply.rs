//! Paths into a scenario's TOML value tree (`pressure.FC2[3][0]`): a
//! varied quantity changes the tree before it is deserialised into a
//! [`Scenario`](crate::sim::Scenario), so every number a scenario file can
//! hold can be varied, with no list of sweepable keys to keep up to date.

use std::fmt;
use toml::{Table, Value};

/// One step of a path: a table key or an array index.
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// `key` or `"quoted key"`.
    Key(String),
    /// `[i]`.
    Index(usize),
}

/// A parsed path, e.g. `pressure.FC2[3][0]`: keys separated by dots
/// (bare `A-Za-z0-9_-` or double-quoted), array indices in brackets.
#[derive(Clone, Debug, PartialEq)]
pub struct Path(pub Vec<Segment>);

fn is_bare(key: &str) -> bool {
    !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl fmt::Display for Path {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) => {
                    if i > 0 {
                        f.write_str(".")?;
                    }
                    if is_bare(k) {
                        f.write_str(k)?;
                    } else {
                        write!(f, "{k:?}")?;
                    }
                }
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

impl Path {
    /// Parses `text`; the error says what was expected where.
    pub fn parse(text: &str) -> Result<Path, String> {
        let chars: Vec<char> = text.chars().collect();
        let mut segments = Vec::new();
        let mut i = 0;
        let at = |i: usize| format!("at character {} of \"{text}\"", i + 1);
        while i < chars.len() {
            let expect_key = segments.is_empty() || chars[i] == '.';
            if chars[i] == '[' {
                if segments.is_empty() {
                    return Err(format!("{}: a path starts with a key", at(i)));
                }
                let close = chars[i..]
                    .iter()
                    .position(|&c| c == ']')
                    .map(|p| p + i)
                    .ok_or_else(|| format!("{}: `[` without `]`", at(i)))?;
                let digits: String = chars[i + 1..close].iter().collect();
                let n = digits.trim().parse::<usize>().map_err(|_| {
                    format!(
                        "{}: expected an array index (0, 1, …), found `{digits}`",
                        at(i)
                    )
                })?;
                segments.push(Segment::Index(n));
                i = close + 1;
            } else if expect_key {
                if chars[i] == '.' {
                    if segments.is_empty() {
                        return Err(format!("{}: a path starts with a key", at(i)));
                    }
                    i += 1;
                }
                if chars.get(i) == Some(&'"') {
                    let close = chars[i + 1..]
                        .iter()
                        .position(|&c| c == '"')
                        .map(|p| p + i + 1)
                        .ok_or_else(|| format!("{}: unterminated quoted key", at(i)))?;
                    segments.push(Segment::Key(chars[i + 1..close].iter().collect()));
                    i = close + 1;
                } else {
                    let start = i;
                    while i < chars.len()
                        && (chars[i].is_ascii_alphanumeric() || chars[i] == '_' || chars[i] == '-')
                    {
                        i += 1;
                    }
                    if start == i {
                        return Err(format!("{}: expected a key", at(start)));
                    }
                    segments.push(Segment::Key(chars[start..i].iter().collect()));
                }
            } else {
                return Err(format!(
                    "{}: expected `.key` or `[index]`, found `{}`",
                    at(i),
                    chars[i]
                ));
            }
        }
        if segments.is_empty() {
            return Err("expected a path such as `pressure.FC2[3][0]`, found an empty one".into());
        }
        Ok(Path(segments))
    }

    /// The number at this path of `tree`, or what is wrong (a missing key
    /// with the keys there are, an index out of range, a non-number).
    pub fn get(&self, tree: &Table) -> Result<f64, String> {
        let value = self.walk(tree)?;
        match value {
            Value::Float(v) => Ok(*v),
            Value::Integer(v) => Ok(*v as f64),
            other => Err(format!(
                "`{self}` is {}, expected a number",
                describe(other)
            )),
        }
    }

    /// Sets the number at this path of `tree` to `v` (the path was checked
    /// by [`Path::get`] on the same tree's shape).
    pub fn set(&self, tree: &mut Table, v: f64) -> Result<(), String> {
        let slot = self.walk_mut(tree)?;
        *slot = Value::Float(v);
        Ok(())
    }

    fn walk<'t>(&self, tree: &'t Table) -> Result<&'t Value, String> {
        let mut here: Option<&Value> = None;
        for (depth, seg) in self.0.iter().enumerate() {
            let so_far = Path(self.0[..depth].to_vec());
            here = Some(match (here, seg) {
                (None, Segment::Key(k)) => lookup(tree, k, &so_far)?,
                (Some(Value::Table(t)), Segment::Key(k)) => lookup(t, k, &so_far)?,
                (Some(Value::Array(a)), Segment::Index(n)) => index(a, *n, &so_far)?,
                (other, seg) => return Err(mismatch(&so_far, seg, other)),
            });
        }
        here.ok_or_else(|| "empty path".to_string())
    }

    fn walk_mut<'t>(&self, tree: &'t mut Table) -> Result<&'t mut Value, String> {
        let (first, rest) = match self.0.split_first() {
            Some((Segment::Key(k), rest)) => (k, rest),
            _ => return Err("a path starts with a key".into()),
        };
        let mut here = tree
            .get_mut(first)
            .ok_or_else(|| format!("no key `{first}`"))?;
        for seg in rest {
            here = match (here, seg) {
                (Value::Table(t), Segment::Key(k)) => {
                    t.get_mut(k).ok_or_else(|| format!("no key `{k}`"))?
                }
                (Value::Array(a), Segment::Index(n)) => {
                    a.get_mut(*n).ok_or_else(|| format!("no index {n}"))?
                }
                _ => return Err(format!("`{self}` does not fit the scenario")),
            };
        }
        Ok(here)
    }
}

fn lookup<'t>(t: &'t Table, key: &str, parent: &Path) -> Result<&'t Value, String> {
    t.get(key).ok_or_else(|| {
        let keys: Vec<String> = t.keys().map(|k| format!("`{k}`")).collect();
        let place = if parent.0.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{parent}`")
        };
        if keys.is_empty() {
            format!("no key `{key}` in {place} (it is empty)")
        } else {
            format!(
                "no key `{key}` in {place}; it has {} (a path must name a value the base scenario sets)",
                keys.join(", ")
            )
        }
    })
}

fn index<'t>(a: &'t [Value], n: usize, parent: &Path) -> Result<&'t Value, String> {
    a.get(n).ok_or_else(|| {
        format!(
            "index {n} is out of range of `{parent}`, which has {} entr{} (indices from 0)",
            a.len(),
            if a.len() == 1 { "y" } else { "ies" }
        )
    })
}

fn mismatch(parent: &Path, seg: &Segment, value: Option<&Value>) -> String {
    let what = value.map_or("the scenario", describe);
    match seg {
        Segment::Key(k) => format!("`{parent}` is {what}, not a table: no key `{k}`"),
        Segment::Index(n) => format!("`{parent}` is {what}, not an array: no index [{n}]"),
    }
}

fn describe(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> Table {
        toml::from_str(
            "duration = 3\n[pressure]\nFC2 = [[0.0, 0.0], [1.3, 10.0]]\n[\"odd key\"]\nx = 1.5\n",
        )
        .unwrap()
    }

    #[test]
    fn paths_parse_and_print_back() {
        for text in ["pressure.FC2[1][0]", "duration", "\"odd key\".x"] {
            assert_eq!(Path::parse(text).unwrap().to_string(), text);
        }
        assert_eq!(
            Path::parse("pressure.FC2[1][0]").unwrap().0,
            vec![
                Segment::Key("pressure".into()),
                Segment::Key("FC2".into()),
                Segment::Index(1),
                Segment::Index(0)
            ]
        );
        for bad in ["", "[0]", ".a", "a..b", "a[x]", "a[1", "a b", "a]"] {
            assert!(Path::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn get_and_set_address_the_tree() {
        let mut t = tree();
        let p = Path::parse("pressure.FC2[1][0]").unwrap();
        assert_eq!(p.get(&t).unwrap(), 1.3);
        p.set(&mut t, 1.7).unwrap();
        assert_eq!(p.get(&t).unwrap(), 1.7);
        assert_eq!(Path::parse("duration").unwrap().get(&t).unwrap(), 3.0);
        assert_eq!(Path::parse("\"odd key\".x").unwrap().get(&t).unwrap(), 1.5);
    }

    #[test]
    fn missing_paths_say_what_is_there() {
        let t = tree();
        let e = Path::parse("pressure.FC9[0][0]")
            .unwrap()
            .get(&t)
            .unwrap_err();
        assert!(e.contains("`FC9`") && e.contains("`FC2`"), "{e}");
        let e = Path::parse("pressure.FC2[5][0]")
            .unwrap()
            .get(&t)
            .unwrap_err();
        assert!(e.contains("index 5") && e.contains("2 entries"), "{e}");
        let e = Path::parse("pressure.FC2[0]").unwrap().get(&t).unwrap_err();
        assert!(e.contains("an array, expected a number"), "{e}");
        let e = Path::parse("duration.x").unwrap().get(&t).unwrap_err();
        assert!(e.contains("not a table"), "{e}");
    }
}
