//! Scenario keys overridden by path in the scenario's TOML, so every overridden value passes
//! the same validation as a file.
//!
//! A path is dot-separated keys, each optionally followed by list indices:
//! `variation.scale`, `design.poles[2]`, `design.poles[2][0]` (the real part of a complex
//! pole), `simulation.x0[2]`, `disturbance.left[0].amplitude`. A missing table is created; a
//! list entry must exist in the file (the defaults are not lists to index into).

use std::path::Path;

use crate::error::{Error, Result};
use crate::study::scenario::{Scenario, ScenarioFile};

/// One step of a key path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step {
    /// A key of a table.
    Key(String),
    /// An entry of a list.
    Index(usize),
}

/// The steps of `path`, or why it is malformed.
fn parse_path(path: &str) -> std::result::Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "`{part}` is not a key (letters, digits and `_`, then optional [index])"
            ));
        }
        steps.push(Step::Key(name.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("`{part}`: an index is written [N]"))?;
            let index: usize = rest[1..close]
                .trim()
                .parse()
                .map_err(|_| format!("`{part}`: `{}` is not an index", &rest[1..close]))?;
            steps.push(Step::Index(index));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

/// The TOML value for `v`: an integer when `v` is a whole number that an f64 holds exactly (so
/// that integer keys such as `simulation.max_steps` can be set; float keys accept integers).
fn toml_number(v: f64) -> toml::Value {
    if v.fract() == 0.0 && v.abs() <= 9_007_199_254_740_992.0 {
        toml::Value::Integer(v as i64)
    } else {
        toml::Value::Float(v)
    }
}

/// Sets the number at `path` in `table`.
fn set(table: &mut toml::Table, path: &str, value: f64) -> std::result::Result<(), String> {
    let steps = parse_path(path)?;
    let mut node = toml::Value::Table(std::mem::take(table));
    let result = set_in(&mut node, &steps, value);
    if let toml::Value::Table(t) = node {
        *table = t;
    }
    result
}

fn set_in(node: &mut toml::Value, steps: &[Step], value: f64) -> std::result::Result<(), String> {
    let Some((step, rest)) = steps.split_first() else {
        return match node {
            toml::Value::Float(_) | toml::Value::Integer(_) => {
                *node = toml_number(value);
                Ok(())
            }
            other => Err(format!("is {} in the scenario, not a number", kind(other))),
        };
    };
    match step {
        Step::Key(key) => {
            let toml::Value::Table(t) = node else {
                return Err(format!("before `{key}` is {}, not a table", kind(node)));
            };
            if rest.is_empty() {
                return match t.get_mut(key) {
                    Some(v) => set_in(v, rest, value),
                    None => {
                        t.insert(key.clone(), toml_number(value));
                        Ok(())
                    }
                };
            }
            if !t.contains_key(key) {
                if matches!(rest.first(), Some(Step::Index(_))) {
                    return Err(format!(
                        "`{key}` is not written in the scenario file, so it has no entries to \
                         override; write the whole list out first"
                    ));
                }
                t.insert(key.clone(), toml::Value::Table(toml::Table::new()));
            }
            let next = t.get_mut(key).ok_or_else(|| format!("`{key}` vanished"))?;
            set_in(next, rest, value)
        }
        Step::Index(i) => {
            let toml::Value::Array(list) = node else {
                return Err(format!("[{i}] indexes {}, not a list", kind(node)));
            };
            let n = list.len();
            let entry = list
                .get_mut(*i)
                .ok_or_else(|| format!("index {i} is out of range (the list has {n} entries)"))?;
            set_in(entry, rest, value)
        }
    }
}

fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) | toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

/// The number at `path` in scenario text (the path grammar of the module docs).
///
/// # Errors
/// [`Error::ScenarioKey`] when the path is malformed or holds no number in the text (a key
/// left to its default has no value here: write it out).
pub fn number_at(text: &str, origin: &Path, path: &str) -> Result<f64> {
    let key_err = |why: String| Error::ScenarioKey {
        path: origin.to_path_buf(),
        key: path.to_string(),
        why,
    };
    let steps = parse_path(path).map_err(key_err)?;
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| Error::Scenario {
        path: origin.to_path_buf(),
        message: e.message().trim_end().to_string(),
    })?;
    let mut node = &toml::Value::Table(table);
    for step in &steps {
        node = match (step, node) {
            (Step::Key(k), toml::Value::Table(t)) => t.get(k).ok_or_else(|| {
                key_err(format!(
                    "`{k}` is not written in the scenario file; write it out to perturb it"
                ))
            })?,
            (Step::Index(i), toml::Value::Array(a)) => a.get(*i).ok_or_else(|| {
                key_err(format!(
                    "index {i} is out of range (the list has {} entries)",
                    a.len()
                ))
            })?,
            (_, other) => return Err(key_err(format!("runs into {}", kind(other)))),
        };
    }
    match node {
        toml::Value::Float(v) => Ok(*v),
        toml::Value::Integer(v) => Ok(*v as f64),
        other => Err(key_err(format!("is {}, not a number", kind(other)))),
    }
}

/// The error of a scenario rebuilt with `overrides` as an [`Error::Override`] naming the one
/// that caused it: the override whose key the error names (or, for a parse error of the
/// rewritten `edited` text, whose last key is on the offending line), else the first. The
/// parser's line, column and caret are dropped: they point into text the user never wrote.
fn blame_override(
    e: Error,
    edited: Option<&str>,
    origin: &Path,
    overrides: &[(String, f64)],
) -> Error {
    let (named, why) = match e {
        Error::ScenarioKey { key, why, .. } => (Some(key), why),
        Error::Scenario { message, .. } => {
            let first = message.lines().next().unwrap_or("").to_string();
            // "line L, column C (in [table]): message": the line's key names the override.
            let key = edited.and_then(|text| {
                let line: usize = first
                    .strip_prefix("line ")?
                    .split(',')
                    .next()?
                    .parse()
                    .ok()?;
                let key = text
                    .lines()
                    .nth(line.checked_sub(1)?)?
                    .split('=')
                    .next()?
                    .trim();
                overrides
                    .iter()
                    .find(|(k, _)| last_key(k) == key)
                    .map(|(k, _)| k.clone())
            });
            let why = match first.split_once("): ") {
                Some((_, m)) if first.starts_with("line ") => m.to_string(),
                _ => first,
            };
            (key, why)
        }
        other => return other,
    };
    // The override whose key the error names, or contains, or is contained in.
    let culprit = named
        .as_deref()
        .and_then(|n| {
            overrides.iter().find(|(k, _)| k == n).or_else(|| {
                overrides
                    .iter()
                    .find(|(k, _)| k.starts_with(n) || why.contains(k.as_str()))
            })
        })
        .or(overrides.first());
    let (key, value) = culprit.cloned().unwrap_or_default();
    let why = if overrides.len() > 1 {
        format!("{why} (with {})", describe(overrides))
    } else {
        why
    };
    Error::Override {
        flag: "override".into(),
        key,
        value,
        why,
        path: origin.to_path_buf(),
    }
}

/// The last key of a path: `max_steps` of `simulation.max_steps`, `amplitude` of
/// `disturbance.left[0].amplitude`.
fn last_key(path: &str) -> &str {
    let last = path.rsplit('.').next().unwrap_or(path);
    last.split('[').next().unwrap_or(last).trim()
}

/// "k1 = v1, k2 = v2".
fn describe(overrides: &[(String, f64)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `text` with the numbers at the given paths replaced, as TOML text.
///
/// # Errors
/// [`Error::ScenarioKey`] naming the path when it is malformed, addresses something that is
/// not a number, or indexes past a list's end; [`Error::Scenario`] when `text` is not TOML.
pub fn override_text(text: &str, origin: &Path, overrides: &[(String, f64)]) -> Result<String> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| Error::Scenario {
        path: origin.to_path_buf(),
        message: e.message().trim_end().to_string(),
    })?;
    for (key, value) in overrides {
        set(&mut table, key, *value).map_err(|why| Error::ScenarioKey {
            path: origin.to_path_buf(),
            key: key.clone(),
            why,
        })?;
    }
    toml::to_string(&table).map_err(|e| Error::Scenario {
        path: origin.to_path_buf(),
        message: format!("the overridden scenario cannot be written back as TOML: {e}"),
    })
}

impl Scenario {
    /// Parses and validates scenario text with numbers at key paths overridden (see the module
    /// docs for the path grammar). The scenario's `source` is the overridden text.
    ///
    /// # Errors
    /// [`Error::Override`] (flag `override`; callers name their flag with
    /// [`Error::with_flag`]) naming the override that was refused and why, without quoting the
    /// rewritten text, which the user never wrote; [`Error::Scenario`] when `text` is not TOML.
    pub fn from_toml_with(text: &str, origin: &Path, overrides: &[(String, f64)]) -> Result<Self> {
        if overrides.is_empty() {
            return Scenario::from_toml(text, origin);
        }
        let blame = |e: Error, edited: Option<&str>| blame_override(e, edited, origin, overrides);
        let edited = override_text(text, origin, overrides).map_err(|e| blame(e, None))?;
        let file = ScenarioFile::parse(&edited).map_err(|e| blame(e, Some(&edited)))?;
        let mut s = Scenario::from_file(&file, origin).map_err(|e| blame(e, None))?;
        s.source = edited;
        Ok(s)
    }

    /// Reads a scenario file and overrides numbers in it by key path before validating it.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; otherwise as
    /// [`Scenario::from_toml_with`].
    pub fn load_with(path: &Path, overrides: &[(String, f64)]) -> Result<Self> {
        let text = crate::io::input::read_text(path)?;
        Self::from_toml_with(&text, path, overrides)
    }
}

/// Rebuilds a scenario with numbers overridden by key path, starting from its own source text
/// (so the overrides of one call do not carry into the next).
///
/// # Errors
/// [`Error::Scenario`] when the scenario has no source text; otherwise as
/// [`Scenario::from_toml_with`].
pub fn with_overrides(base: &Scenario, overrides: &[(String, f64)]) -> Result<Scenario> {
    if base.source.trim().is_empty() {
        return Err(Error::Scenario {
            path: base.origin.clone(),
            message: "the scenario has no TOML source to override (build it with \
                      Scenario::from_toml or Scenario::load)"
                .into(),
        });
    }
    let mut s = Scenario::from_toml_with(&base.source, &base.origin, overrides)?;
    s.source = base.source.clone();
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_into_keys_and_indices() {
        assert_eq!(
            parse_path("disturbance.left[0].amplitude"),
            Ok(vec![
                Step::Key("disturbance".into()),
                Step::Key("left".into()),
                Step::Index(0),
                Step::Key("amplitude".into()),
            ])
        );
        assert_eq!(
            parse_path("design.poles[2][1]"),
            Ok(vec![
                Step::Key("design".into()),
                Step::Key("poles".into()),
                Step::Index(2),
                Step::Index(1),
            ])
        );
        for bad in ["", "a..b", "a[", "a[x]", "a[0", "a]0[", "a.b c"] {
            assert!(parse_path(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn numbers_are_set_in_tables_and_lists() {
        let mut t: toml::Table = "x0 = [1.0, 2.0]\n[[left]]\namplitude = 0.3\n"
            .parse()
            .expect("toml");
        set(&mut t, "x0[1]", 5.5).expect("set");
        set(&mut t, "left[0].amplitude", 0.7).expect("set");
        set(&mut t, "new.table.key", 2.0).expect("set");
        assert_eq!(t["x0"][1].as_float(), Some(5.5));
        assert_eq!(t["left"][0]["amplitude"].as_float(), Some(0.7));
        assert_eq!(t["new"]["table"]["key"].as_integer(), Some(2));
        let e = set(&mut t, "x0[2]", 1.0).expect_err("out of range");
        assert!(e.contains("2 entries"), "{e}");
        let e = set(&mut t, "left.amplitude", 1.0).expect_err("a list");
        assert!(e.contains("not a table"), "{e}");
        let e = set(&mut t, "x0", 1.0).expect_err("a list, not a number");
        assert!(e.contains("a list"), "{e}");
        let e = set(&mut t, "poles[0]", 1.0).expect_err("not written");
        assert!(e.contains("not written"), "{e}");
    }
}
