//! Reading results back by their headers: traces (`trace_<controller>.csv`) and index tables
//! (`indices.csv`), never by column position.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};

/// A trace file read back: its columns by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column name → values.
    pub columns: BTreeMap<String, Vec<f64>>,
    /// The run's outcome as written in `indices.csv` (`completed`, `fell at t = …`), if known.
    pub outcome: Option<String>,
}

impl Trace {
    /// Reads `trace_<controller>.csv`.
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Csv`] when the file cannot be read; [`Error::InvalidInput`]
    /// for a non-numeric cell or a file without a `t` column.
    pub fn read(path: &Path) -> Result<Self> {
        let csv_err = |source| Error::Csv {
            path: path.to_path_buf(),
            source,
        };
        let (mut r, names) = open(path)?;
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (line, rec) in r.records().enumerate() {
            let rec = rec.map_err(csv_err)?;
            for (i, cell) in rec.iter().enumerate().take(names.len()) {
                let v: f64 = cell.parse().map_err(|_| {
                    Error::input(
                        format!("{} line {}", path.display(), line + 2),
                        format!("`{cell}` in column {} is not a number", names[i]),
                    )
                })?;
                cols[i].push(v);
            }
        }
        if !names.iter().any(|n| n == "t") {
            return Err(Error::input(
                path.display().to_string(),
                "has no `t` column",
            ));
        }
        Ok(Trace {
            columns: names.into_iter().zip(cols).collect(),
            outcome: None,
        })
    }

    /// A column, or an error naming it.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the trace has no such column.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        self.columns
            .get(name)
            .or_else(|| {
                let (_, v) = self
                    .columns
                    .iter()
                    .find(|(h, _)| crate::io::trace::is_column(h, name))?;
                Some(v)
            })
            .map(Vec::as_slice)
            .ok_or_else(|| Error::input("trace", format!("has no column `{name}`")))
    }

    /// The unit a column's header gives it in brackets (`cmd_l[V]`: `V`), if any.
    #[must_use]
    pub fn unit_of(&self, name: &str) -> Option<&str> {
        self.columns.keys().find_map(|h| {
            let rest = h.strip_prefix(name)?;
            rest.strip_prefix('[')?.strip_suffix(']')
        })
    }

    /// The time of the fall, if the outcome says the run fell or diverged.
    #[must_use]
    pub fn fell_at(&self) -> Option<f64> {
        let o = self.outcome.as_deref()?;
        if o == "completed" {
            return None;
        }
        self.columns.get("t").and_then(|t| t.last().copied())
    }
}

/// The controller whose trace a file named `name` is (`trace_<controller>.csv`), if it is one.
#[must_use]
pub fn trace_controller(name: &str) -> Option<&str> {
    name.strip_prefix("trace_")?.strip_suffix(".csv")
}

/// The traces of a scenario folder, by controller name, with outcomes from `indices.csv`
/// (read by its `controller` and `outcome` columns).
///
/// # Errors
/// [`Error::Io`] when the folder cannot be read; as [`Trace::read`]; [`Error::InvalidInput`]
/// when `indices.csv` lacks one of those columns.
pub fn read_scenario(dir: &Path) -> Result<BTreeMap<String, Trace>> {
    let mut traces = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(ctrl) = trace_controller(&name) {
            traces.insert(ctrl.to_string(), Trace::read(&e.path())?);
        }
    }
    let indices = dir.join("indices.csv");
    if indices.exists() {
        for row in read_rows(&indices)? {
            let (Some(ctrl), Some(outcome)) = (row.get("controller"), row.get("outcome")) else {
                return Err(Error::input(
                    indices.display().to_string(),
                    "needs `controller` and `outcome` columns",
                ));
            };
            if let Some(t) = traces.get_mut(ctrl.as_str()) {
                t.outcome = Some(outcome.clone());
            }
        }
    }
    Ok(traces)
}

/// A CSV file opened for reading, and its column names.
fn open(path: &Path) -> Result<(csv::Reader<crate::io::input::InputFile>, Vec<String>)> {
    let csv_err = |source| Error::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::Reader::from_reader(crate::io::input::open(path)?);
    let names = r
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    Ok((r, names))
}

/// The rows of a CSV file, each a map from column name to cell.
///
/// # Errors
/// [`Error::Csv`] when the file cannot be read or parsed.
pub fn read_rows(path: &Path) -> Result<Vec<BTreeMap<String, String>>> {
    let csv_err = |source| Error::Csv {
        path: path.to_path_buf(),
        source,
    };
    let (mut r, names) = open(path)?;
    r.records()
        .map(|rec| {
            let rec = rec.map_err(csv_err)?;
            Ok(names
                .iter()
                .cloned()
                .zip(rec.iter().map(str::to_string))
                .collect())
        })
        .collect()
}
