//! Scenario keys overridden by dotted path in the scenario's TOML, so every swept value
//! passes the same validation as a file.

use crate::error::{Error, Result};
use crate::study::scenario::{Scenario, ScenarioFile};

/// Rebuilds a scenario with keys overridden by dotted path.
///
/// # Errors
/// [`Error::Scenario`] naming the key when it does not exist, is not a number, or makes the
/// scenario invalid.
pub fn with_overrides(base: &Scenario, overrides: &[(String, f64)]) -> Result<Scenario> {
    let wrap = |message: String| Error::Scenario {
        path: base.origin.clone(),
        message,
    };
    if base.source.trim().is_empty() {
        return Err(wrap(
            "the scenario has no TOML source to override (build it with Scenario::from_toml or load)"
                .into(),
        ));
    }
    let mut table: toml::Table = base
        .source
        .parse()
        .map_err(|e: toml::de::Error| wrap(e.message().to_string()))?;
    for (key, value) in overrides {
        let parts: Vec<&str> = key.split('.').collect();
        let (last, tables) = parts
            .split_last()
            .ok_or_else(|| wrap(format!("empty key `{key}`")))?;
        let mut node = &mut table;
        for part in tables {
            let entry = node
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            node = entry
                .as_table_mut()
                .ok_or_else(|| wrap(format!("{key}: `{part}` is not a table")))?;
        }
        if let Some(old) = node.get(*last)
            && !(old.is_float() || old.is_integer())
        {
            return Err(wrap(format!("{key} is not a number in the scenario")));
        }
        node.insert(last.to_string(), toml::Value::Float(*value));
    }
    let file: ScenarioFile = table.try_into().map_err(|e: toml::de::Error| {
        wrap(format!("with {}: {}", describe(overrides), e.message()))
    })?;
    let mut s = Scenario::from_file(&file, &base.origin).map_err(|e| match e {
        Error::Scenario { path, message } => Error::Scenario {
            path,
            message: format!("with {}: {message}", describe(overrides)),
        },
        other => other,
    })?;
    s.source = base.source.clone();
    Ok(s)
}

fn describe(overrides: &[(String, f64)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}
