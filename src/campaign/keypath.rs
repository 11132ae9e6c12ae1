//! Dotted key paths into TOML documents: `materials.matrix.cohesion_pa`, `initial[0].left.density_kgm3`.
//!
//! A path is a `.`-separated list of bare keys, each optionally followed by `[N]` to pick
//! element N (0-based) of an array. Quoted keys are not supported: every key in the scenario
//! and summary schemas is a bare key.

use toml::{Table, Value};

/// One step of a key path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Step {
    Key(String),
    Index(usize),
}

/// Splits `path` into steps; the error says what is malformed.
fn parse(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if key.is_empty() || !key.chars().all(bare) {
            return Err(format!(
                "`{part}` is not a bare key (letters, digits, `_`, `-`, optionally `[N]`)"
            ));
        }
        steps.push(Step::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("`{part}`: unclosed `[`"))?;
            let n = rest[1..close]
                .parse::<usize>()
                .map_err(|_| format!("`{part}`: `{}` is not an array index", &rest[1..close]))?;
            steps.push(Step::Index(n));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("`{part}`: unexpected `{rest}` after `]`"));
            }
        }
    }
    Ok(steps)
}

/// Checks the syntax of a key path.
pub fn validate(path: &str) -> Result<(), String> {
    parse(path).map(|_| ())
}

fn describe(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date-time",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// Follows the steps from `root` mutably; `None` where a step does not exist (the messages
/// come from [`get`], which callers run first).
fn walk_mut<'a>(root: &'a mut Table, steps: &[Step]) -> Option<&'a mut Value> {
    let (Step::Key(first), rest) = steps.split_first()? else {
        return None;
    };
    let mut here = root.get_mut(first)?;
    for step in rest {
        here = match (step, here) {
            (Step::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Step::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(here)
}

/// The value at `path`, or why there is none.
pub fn get<'a>(root: &'a Table, path: &str) -> Result<&'a Value, String> {
    let steps = parse(path)?;
    let Some((Step::Key(first), rest)) = steps.split_first() else {
        return Err("empty key path".into());
    };
    let mut here = root
        .get(first)
        .ok_or_else(|| format!("no key `{first}` at the top level"))?;
    let mut done = first.clone();
    for step in rest {
        here = match (step, here) {
            (Step::Key(k), Value::Table(t)) => t
                .get(k)
                .ok_or_else(|| format!("`{done}` has no key `{k}`"))?,
            (Step::Index(i), Value::Array(a)) => a
                .get(*i)
                .ok_or_else(|| format!("`{done}` has {} elements, no [{i}]", a.len()))?,
            (Step::Key(k), v) => {
                return Err(format!(
                    "`{done}` is {}, not a table with key `{k}`",
                    describe(v)
                ));
            }
            (Step::Index(i), v) => {
                return Err(format!(
                    "`{done}` is {}, not an array for [{i}]",
                    describe(v)
                ));
            }
        };
        match step {
            Step::Key(k) => {
                done.push('.');
                done.push_str(k);
            }
            Step::Index(i) => done.push_str(&format!("[{i}]")),
        }
    }
    Ok(here)
}

/// The number at `path` (a float or an integer), or why there is none.
pub fn get_number(root: &Table, path: &str) -> Result<f64, String> {
    match get(root, path)? {
        Value::Float(x) => Ok(*x),
        Value::Integer(i) => Ok(*i as f64),
        v => Err(format!("holds {}, not a number", describe(v))),
    }
}

/// Replaces the number at `path` by the float `value`. The key must already exist and hold a
/// number, so that a typo in a campaign file is an error instead of a silently ignored key.
pub fn set_number(root: &mut Table, path: &str, value: f64) -> Result<(), String> {
    get_number(root, path)?;
    let steps = parse(path)?;
    let slot = walk_mut(root, &steps).ok_or_else(|| format!("`{path}` does not exist"))?;
    match slot {
        Value::Float(_) | Value::Integer(_) => {
            *slot = Value::Float(value);
            Ok(())
        }
        v => Err(format!("holds {}, not a number", describe(v))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> Table {
        toml::from_str("a = 1\n[m.gas]\nrho = 2.5\nname = \"x\"\n[[initial]]\nleft = { p = 1.0 }\n")
            .unwrap()
    }

    #[test]
    fn gets_and_sets_nested_and_indexed_keys() {
        let mut t = doc();
        assert_eq!(get_number(&t, "m.gas.rho"), Ok(2.5));
        assert_eq!(get_number(&t, "a"), Ok(1.0));
        set_number(&mut t, "initial[0].left.p", 7.25).unwrap();
        assert_eq!(get_number(&t, "initial[0].left.p"), Ok(7.25));
        set_number(&mut t, "a", 0.5).unwrap();
        assert_eq!(t.get("a"), Some(&Value::Float(0.5)));
    }

    #[test]
    fn missing_keys_and_bad_paths_are_named() {
        let mut t = doc();
        let e = set_number(&mut t, "m.gaz.rho", 1.0).unwrap_err();
        assert!(e.contains("`m` has no key `gaz`"), "{e}");
        let e = set_number(&mut t, "initial[3].left.p", 1.0).unwrap_err();
        assert!(e.contains("1 elements, no [3]"), "{e}");
        let e = set_number(&mut t, "m.gas.name", 1.0).unwrap_err();
        assert!(e.contains("a string"), "{e}");
        assert!(validate("m..rho").is_err());
        assert!(validate("initial[x].p").is_err());
        assert!(validate("initial[0]x").is_err());
        assert!(get(&t, "nothing").unwrap_err().contains("top level"));
    }
}
