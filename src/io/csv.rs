//! CSV tables written atomically: serde rows, run-time records, and the rows of
//! `indices.csv`.

use std::path::Path;

use serde::Serialize;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::AtomicFile;
use crate::io::digest::Sha256Writer;
use crate::plant::model::OUTPUT_NAMES;
use crate::sim::indices::{ControlIndices, ErrorIndices};
use crate::sim::{Outcome, RunSummary};

/// Opens `path` for CSV writing through an [`AtomicFile`], hands the writer to `fill`, then
/// flushes and renames it into place.
fn with_csv(
    path: &Path,
    fill: impl FnOnce(&mut csv::Writer<AtomicFile>) -> csv::Result<()>,
) -> Result<()> {
    let mut w = csv::Writer::from_writer(AtomicFile::create(path)?);
    fill(&mut w).map_err(|source| Error::Csv {
        path: path.to_path_buf(),
        source,
    })?;
    w.into_inner()
        .map_err(|e| Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })?
        .commit()
}

/// Writes serde rows as CSV (with a header from the field names) to `path` atomically.
///
/// # Errors
/// [`Error::Io`] or [`Error::Csv`].
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    with_csv(path, |w| rows.iter().try_for_each(|row| w.serialize(row)))
}

/// Writes a header and string records as CSV to `path` atomically (for tables whose columns
/// are known only at run time).
///
/// # Errors
/// [`Error::Io`] or [`Error::Csv`].
pub fn write_records<I, R>(path: &Path, header: &[String], records: I) -> Result<()>
where
    I: IntoIterator<Item = R>,
    R: IntoIterator,
    R::Item: AsRef<[u8]>,
{
    with_csv(path, |w| {
        w.write_record(header)?;
        records.into_iter().try_for_each(|r| w.write_record(r))
    })
}

/// A CSV file written record by record (rows stream to disk) and put in place by
/// [`RecordWriter::finish`]; dropped unfinished, it leaves nothing.
pub struct RecordWriter {
    path: std::path::PathBuf,
    writer: csv::Writer<Sha256Writer<AtomicFile>>,
}

impl RecordWriter {
    /// Creates the file's temporary and writes the header.
    ///
    /// # Errors
    /// [`Error::Create`] / [`Error::Csv`].
    pub fn create(path: &Path, header: &[String]) -> Result<Self> {
        let mut writer = csv::Writer::from_writer(Sha256Writer::new(AtomicFile::create(path)?));
        writer.write_record(header).map_err(|source| Error::Csv {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(RecordWriter {
            path: path.to_path_buf(),
            writer,
        })
    }

    /// Writes one record.
    ///
    /// # Errors
    /// [`Error::Csv`] (a full disk, for one).
    pub fn write<R>(&mut self, record: R) -> Result<()>
    where
        R: IntoIterator,
        R::Item: AsRef<[u8]>,
    {
        self.writer
            .write_record(record)
            .map_err(|source| Error::Csv {
                path: self.path.clone(),
                source,
            })
    }

    /// Flushes the file, renames it into place, and returns the hex SHA-256 of its bytes
    /// (digested as they were written, so the file is not read back).
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn finish(self) -> Result<String> {
        let path = self.path;
        let (file, sha256) = self
            .writer
            .into_inner()
            .map_err(|e| Error::Io {
                path: path.clone(),
                source: std::io::Error::other(e.to_string()),
            })?
            .finish();
        file.commit()?;
        Ok(sha256)
    }
}

/// One row of `indices.csv`: the indices of one output under one controller. A run that
/// diverged has no indices: its numeric cells are empty (its outcome says where it diverged).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IndexRow {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Output name (x1, x3, x5).
    pub output: String,
    /// `completed`, `fell at t = …`, or `diverged … at t = …`.
    pub outcome: String,
    /// ∫ t·e² dt.
    pub itse: Option<f64>,
    /// ∫ t·|e| dt.
    pub itae: Option<f64>,
    /// ∫ e² dt.
    pub ise: Option<f64>,
    /// ∫ |e| dt.
    pub iae: Option<f64>,
    /// Settling time \[s\]; empty when not settled.
    pub settling_time: Option<f64>,
    /// Peak |u| [N·m].
    pub peak_torque: Option<f64>,
    /// ∫ |u|² dt.
    pub effort: Option<f64>,
    /// Total variation of u / T [N·m/s].
    pub chattering: Option<f64>,
    /// The share of u's power above 10 Hz (`sim::indices::HF_CUTOFF_HZ`).
    pub hf_share: Option<f64>,
}

/// The three rows (x1, x3, x5) of one run.
#[must_use]
pub fn index_rows(scenario: &str, kind: ControllerKind, run: &RunSummary) -> Vec<IndexRow> {
    let ControlIndices {
        peak_torque,
        effort,
        chattering,
        hf_share,
    } = run.control;
    let shown = |v: f64| (!matches!(run.outcome, Outcome::NonFinite { .. })).then_some(v);
    run.outputs
        .iter()
        .zip(OUTPUT_NAMES)
        .map(|(e, name): (&ErrorIndices, &str)| IndexRow {
            scenario: scenario.to_string(),
            controller: kind.name().to_string(),
            output: name.to_string(),
            outcome: run.outcome.to_string(),
            itse: shown(e.itse),
            itae: shown(e.itae),
            ise: shown(e.ise),
            iae: shown(e.iae),
            settling_time: e.settling_time.and_then(shown),
            peak_torque: shown(peak_torque),
            effort: shown(effort),
            chattering: shown(chattering),
            hf_share: hf_share.and_then(shown),
        })
        .collect()
}
