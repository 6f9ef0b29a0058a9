//! Scenario files that twip writes (`twip tune`, `twip tune --from-front`, `twip identify`):
//! a comment block, then the TOML of what was meant, checked by reading it back.
//!
//! Texts from outside (a CSV cell, a file name) go into the comment block through
//! [`comment_text`], which escapes every control character: a cell with a newline in it can
//! not start a line of live TOML keys. [`scenario_text`] then makes every line of the block a
//! comment, parses the whole file back and compares it with the table meant, and builds the
//! scenario from it, before anything is written.

use std::path::Path;

use crate::error::{Error, Result};

use super::Scenario;

/// `text` for a comment line: every control character (a newline, a carriage return, a tab,
/// an escape) written as its Rust escape (`\n`, `\u{1b}`), everything else as it is.
#[must_use]
pub fn comment_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_control() || c == '\u{2028}' || c == '\u{2029}' {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// A path for a comment line ([`comment_text`] of its display).
#[must_use]
pub fn comment_path(path: &Path) -> String {
    comment_text(&path.display().to_string())
}

/// The file of `header` (comment lines) and the TOML of `table`, after checking that it reads
/// back as exactly `table` and builds a scenario that validates (named after `origin`).
/// Every line of `header` is a comment: one that is not (a text that escaped
/// [`comment_text`]) is made one.
///
/// # Errors
/// [`Error::Numerical`] when the table cannot be written as TOML or does not read back as
/// itself (a defect of twip's, reported rather than written); as [`Scenario::from_toml`]
/// when the scenario is not valid.
pub fn scenario_text(header: &str, table: &toml::Table, origin: &Path) -> Result<String> {
    let mut text = String::with_capacity(header.len() + 1024);
    for line in header.lines() {
        let line = comment_text(line);
        if !line.is_empty() && !line.starts_with('#') {
            text.push_str("# ");
        }
        text.push_str(&line);
        text.push('\n');
    }
    let body = toml::to_string(table)
        .map_err(|e| Error::Numerical(format!("the scenario as TOML: {e}")))?;
    text.push_str(&body);
    let back: toml::Table = toml::from_str(&text).map_err(|e| {
        Error::Numerical(format!(
            "the scenario written does not read back as TOML: {e}"
        ))
    })?;
    if &back != table {
        return Err(Error::Numerical(
            "the scenario written does not read back as the one meant; nothing was written".into(),
        ));
    }
    Scenario::from_toml(&text, origin)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_newline_in_a_cell_cannot_become_a_key() {
        let cell = "0.1\n[plant]\nm_b = 90.0\r\u{1b}";
        let c = comment_text(cell);
        assert_eq!(c, "0.1\\n[plant]\\nm_b = 90.0\\r\\u{1b}");
        let table: toml::Table =
            toml::from_str(include_str!("../../../configs/regulation.toml")).expect("toml");
        // The raw cell, as a writer that forgot comment_text would leave it: its lines are
        // made comments, and the file reads back as the table meant.
        let header = format!("# escaped: {c}\n# raw: {cell}\n");
        let text = scenario_text(&header, &table, Path::new("x.toml")).expect("written");
        assert!(
            text.lines().any(|l| l == "# m_b = 90.0\\r\\u{1b}"),
            "{text}"
        );
        assert!(!text.lines().any(|l| l.starts_with("m_b = 90")), "{text}");
        let back = Scenario::from_toml(&text, Path::new("x.toml")).expect("valid");
        let meant = Scenario::from_toml(
            include_str!("../../../configs/regulation.toml"),
            Path::new("x.toml"),
        )
        .expect("valid");
        assert_eq!(back.plant.at(0.0).params(), meant.plant.at(0.0).params());
    }
}
