//! A log file as text: its separator, comments, header and line ends found, its columns read
//! through a [`ColumnMap`] into a [`Rows`] builder.

use std::io::BufRead;
use std::path::Path;

use super::columns::{Column, ColumnMap};
use super::{Layout, MAX_ROWS, Rows, log_error};
use crate::error::Result;
use crate::study::identify::reading::Unit;

/// How a line's fields are split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Separator {
    /// Commas.
    Comma,
    /// Semicolons.
    Semicolon,
    /// Runs of blanks or tabs.
    Whitespace,
}

impl Separator {
    /// The separator of a log's first line that is not a comment.
    fn of(line: &str) -> Separator {
        if line.contains(',') {
            Separator::Comma
        } else if line.contains(';') {
            Separator::Semicolon
        } else {
            Separator::Whitespace
        }
    }

    /// `line`'s fields, trimmed.
    fn split(self, line: &str) -> Vec<&str> {
        match self {
            Separator::Comma => line.split(',').map(str::trim).collect(),
            Separator::Semicolon => line.split(';').map(str::trim).collect(),
            Separator::Whitespace => line.split_whitespace().collect(),
        }
    }

    /// As the report says it.
    #[must_use]
    pub fn text(self) -> &'static str {
        match self {
            Separator::Comma => "comma-separated",
            Separator::Semicolon => "semicolon-separated",
            Separator::Whitespace => "whitespace-separated",
        }
    }
}

/// A column's place in the row and how its text becomes the model's number.
struct Field {
    what: String,
    /// The header's name of the column, if the log has a header.
    name: Option<String>,
    index: usize,
    factor: f64,
}

/// Reads the log at `path` through `map`: the format found (see the module docs), every
/// mapped cell a number in the model's unit, duties times the battery.
///
/// # Errors
/// [`crate::Error::Read`] for a file that cannot be read; [`crate::Error::Log`] naming the
/// line and the column: a column number past the row's end, a header without a mapped name,
/// a cell that is not a number, more than [`MAX_ROWS`] rows, no rows.
pub(super) fn read_rows(path: &Path, map: &ColumnMap) -> Result<(Rows, Layout)> {
    let file = crate::io::input::open(path)?;
    let mut reader = std::io::BufReader::new(file);
    let mut layout = Layout::default();
    let mut fields: Option<Vec<Field>> = None;
    let mut rows = Rows::new(map.readings());
    let mut text = String::new();
    let mut line_no = 0usize;
    loop {
        text.clear();
        let n = reader.read_line(&mut text).map_err(|e| {
            log_error(
                path,
                Some(line_no + 1),
                format!("cannot be read as text: {e}"),
            )
        })?;
        if n == 0 {
            break;
        }
        line_no += 1;
        let mut line = text.strip_suffix('\n').unwrap_or(&text);
        if let Some(l) = line.strip_suffix('\r') {
            layout.crlf = true;
            line = l;
        }
        if line_no == 1 {
            line = line.strip_prefix('\u{feff}').unwrap_or(line);
        }
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(c) = trimmed.chars().next().filter(|c| *c == '#' || *c == '%') {
            if !layout.comments.contains(&c) {
                layout.comments.push(c);
            }
            continue;
        }
        let sep = *layout
            .separator
            .get_or_insert_with(|| Separator::of(trimmed));
        let cells = sep.split(trimmed);
        // The first line that is not a comment places the columns: by its names when it is a
        // header (and then holds no row), by number when it is the first row.
        let fields = match &mut fields {
            Some(f) => &*f,
            slot @ None => {
                let numeric = cells.iter().all(|c| c.parse::<f64>().is_ok());
                layout.header = !numeric;
                let header = (!numeric).then_some(&cells);
                let found = slot.insert(resolve(path, line_no, map, header, cells.len())?);
                if !numeric {
                    continue;
                }
                &*found
            }
        };
        if rows.len() == MAX_ROWS {
            return Err(log_error(
                path,
                Some(line_no),
                format!(
                    "the log has more than {MAX_ROWS} rows ({} on disk): a fit reads at most \
                     that many (2.2 hours at 250 Hz); fit a part of it, or split it into \
                     several logs",
                    crate::io::memory::human(u128::from(
                        std::fs::metadata(path).map_or(0, |m| m.len())
                    ))
                ),
            ));
        }
        push_row(path, line_no, map, fields, &cells, &mut rows)?;
    }
    if fields.is_none() {
        return Err(log_error(path, None, "the log is empty"));
    }
    Ok((rows, layout))
}

/// Each mapped quantity's place in a row of `width` cells and its factor to the model's unit.
fn resolve(
    path: &Path,
    line: usize,
    map: &ColumnMap,
    header: Option<&Vec<&str>>,
    width: usize,
) -> Result<Vec<Field>> {
    let mut out = Vec::with_capacity(map.entries.len());
    for e in &map.entries {
        let index = match &e.column {
            Column::Number(n) => n - 1,
            Column::Name(name) => header
                .and_then(|h| h.iter().position(|c| crate::io::trace::is_column(c, name)))
                .ok_or_else(|| match header {
                    Some(h) => log_error(
                        path,
                        Some(line),
                        format!(
                            "no column `{name}` for {} (the header has {}){}",
                            e.what,
                            h.join(", "),
                            if map == &ColumnMap::default() {
                                "; a log that is not a twip trace needs a column map (`columns`)"
                            } else {
                                ""
                            }
                        ),
                    ),
                    None => log_error(
                        path,
                        Some(line),
                        format!(
                            "the log has no header, so {} = `{name}` cannot be found: give \
                             columns by number ({}=3)",
                            e.what, e.what
                        ),
                    ),
                })?,
        };
        if header.is_none() && index >= width {
            return Err(log_error(
                path,
                Some(line),
                format!(
                    "column {} ({}) is past the row's end: the row has {width} columns",
                    index + 1,
                    e.what
                ),
            ));
        }
        let factor = match e.unit {
            Unit::Scale(f) | Unit::Duty(f) => f,
            Unit::Linear => 1.0,
            Unit::Counts => std::f64::consts::TAU / map.counts_per_rev.unwrap_or(f64::NAN),
        };
        out.push(Field {
            what: e.what.clone(),
            name: header.and_then(|h| h.get(index)).map(|s| (*s).to_string()),
            index,
            factor,
        });
    }
    Ok(out)
}

/// One row's mapped cells, in the model's units, onto `rows`.
fn push_row(
    path: &Path,
    line: usize,
    map: &ColumnMap,
    fields: &[Field],
    cells: &[&str],
    rows: &mut Rows,
) -> Result<()> {
    let value = |f: &Field| -> Result<f64> {
        let cell = cells.get(f.index).ok_or_else(|| {
            log_error(
                path,
                Some(line),
                format!(
                    "column {} ({}) is past the row's end: the row has {} columns",
                    f.index + 1,
                    f.what,
                    cells.len()
                ),
            )
        })?;
        let v: f64 = cell.parse().map_err(|_| {
            let why = match &f.name {
                Some(name) => format!(
                    "{name} = `{cell}` is not a number (column {}, {})",
                    f.index + 1,
                    f.what
                ),
                None => format!(
                    "column {} ({}) = `{cell}` is not a number",
                    f.index + 1,
                    f.what
                ),
            };
            log_error(path, Some(line), why)
        })?;
        Ok(v * f.factor)
    };
    let mut t = 0.0;
    let mut cmd = [0.0; 2];
    let mut battery = 1.0;
    let mut readings = Vec::with_capacity(fields.len());
    for (f, e) in fields.iter().zip(&map.entries) {
        let v = value(f)?;
        match e.what.as_str() {
            "t" => t = v,
            "cmd_l" => cmd[0] = v,
            "cmd_r" => cmd[1] = v,
            "battery" => battery = v,
            _ => readings.push(v),
        }
    }
    // A duty's factor took it to −1..1; the battery makes it volts.
    for (i, name) in ["cmd_l", "cmd_r"].iter().enumerate() {
        if map
            .entry(name)
            .is_some_and(|e| matches!(e.unit, Unit::Duty(_)))
        {
            cmd[i] *= battery;
        }
    }
    rows.push(line, t, cmd, &readings);
    Ok(())
}
