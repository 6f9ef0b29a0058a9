//! Writing results: CSV traces streamed to disk, index tables, and text files, each written to
//! a temporary file beside its target and renamed into place, so a failed run never leaves a
//! partial file and never clobbers an earlier result.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::model::OUTPUT_NAMES;
use crate::sim::indices::{ControlIndices, ErrorIndices};
use crate::sim::{Recorder, RunSummary, Sample};

/// A file written under a temporary name and renamed to its target by [`AtomicFile::commit`].
/// Dropped without a commit, the temporary file is removed.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    file: Option<BufWriter<File>>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl AtomicFile {
    /// Creates the temporary file for `target` (its folder must exist).
    ///
    /// # Errors
    /// [`Error::Io`] when the temporary file cannot be created.
    pub fn create(target: &Path) -> Result<Self> {
        let name = target
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("output");
        let temp = target.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        let file = File::create(&temp).map_err(io_err(&temp))?;
        Ok(AtomicFile {
            target: target.to_path_buf(),
            temp,
            file: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// Flushes and renames the file into place.
    ///
    /// # Errors
    /// [`Error::Io`] when flushing or renaming fails.
    pub fn commit(mut self) -> Result<()> {
        if let Some(w) = self.file.take() {
            let file = w.into_inner().map_err(|e| Error::Io {
                path: self.temp.clone(),
                source: e.into_error(),
            })?;
            file.sync_data().map_err(io_err(&self.temp))?;
        }
        std::fs::rename(&self.temp, &self.target).map_err(io_err(&self.target))
    }

    /// The path the file will have once committed.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `text` to `path` atomically.
///
/// # Errors
/// [`Error::Io`].
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(text.as_bytes()).map_err(io_err(path))?;
    f.commit()
}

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

/// The number of columns of a trace row.
pub const TRACE_WIDTH: usize = 19;

/// The columns of a trace file.
pub const TRACE_COLUMNS: [&str; TRACE_WIDTH] = [
    "t", "x1", "x2", "x3", "x4", "x5", "x6", "xhat1", "xhat2", "xhat3", "xhat4", "xhat5", "xhat6",
    "u_l", "u_r", "d_l", "d_r", "s1", "s2",
];

/// One trace row: t, x1..x6, x̂1..x̂6, u_l, u_r, d_l, d_r, s1, s2.
#[must_use]
pub fn trace_row(s: &Sample) -> [f64; TRACE_WIDTH] {
    let mut row = [0.0; TRACE_WIDTH];
    row[0] = s.t;
    row[1..7].copy_from_slice(s.x.as_slice());
    row[7..13].copy_from_slice(s.xhat.as_slice());
    row[13..15].copy_from_slice(s.u.as_slice());
    row[15..17].copy_from_slice(s.d.as_slice());
    row[17..19].copy_from_slice(s.s.as_slice());
    row
}

/// A [`Recorder`] that streams every `every`-th sample to a CSV file, each float in the
/// shortest form that reads back to the same f64 (zmij, a shortest round-trip formatter).
/// Rows are formatted straight into a 1 MiB buffer that is written out whenever it fills, so
/// memory stays constant however long the run. Call [`TraceWriter::finish`] to put the file in
/// place.
pub struct TraceWriter {
    file: AtomicFile,
    path: PathBuf,
    every: usize,
    count: usize,
    line: Vec<u8>,
    floats: zmij::Buffer,
}

impl TraceWriter {
    /// A writer for `path` keeping every `every`-th sample (1 = all).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be created; [`Error::InvalidInput`] for `every` = 0.
    pub fn create(path: &Path, every: usize) -> Result<Self> {
        if every == 0 {
            return Err(Error::input("every", "must be at least 1"));
        }
        let mut file = AtomicFile::create(path)?;
        let mut header = TRACE_COLUMNS.join(",");
        header.push('\n');
        file.write_all(header.as_bytes()).map_err(io_err(path))?;
        Ok(TraceWriter {
            file,
            path: path.to_path_buf(),
            every,
            count: 0,
            line: Vec::with_capacity(TRACE_CHUNK + TRACE_WIDTH * 32),
            floats: zmij::Buffer::new(),
        })
    }

    /// Flushes the trace and renames it into place.
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn finish(mut self) -> Result<()> {
        self.file
            .write_all(&self.line)
            .map_err(io_err(&self.path))?;
        self.file.commit()
    }
}

/// The trace buffer is written out once it holds this many bytes.
const TRACE_CHUNK: usize = 1 << 20;

impl Recorder for TraceWriter {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        let keep = self.count.is_multiple_of(self.every);
        self.count += 1;
        if keep {
            for (i, v) in trace_row(sample).iter().enumerate() {
                if i > 0 {
                    self.line.push(b',');
                }
                // Samples are finite (the simulator stops before a non-finite state).
                self.line
                    .extend_from_slice(self.floats.format(*v).as_bytes());
            }
            self.line.push(b'\n');
            if self.line.len() >= TRACE_CHUNK {
                self.file
                    .write_all(&self.line)
                    .map_err(io_err(&self.path))?;
                self.line.clear();
            }
        }
        Ok(())
    }
}

/// One row of `indices.csv`: the indices of one output under one controller.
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
    pub itse: f64,
    /// ∫ t·|e| dt.
    pub itae: f64,
    /// ∫ e² dt.
    pub ise: f64,
    /// ∫ |e| dt.
    pub iae: f64,
    /// Settling time \[s\]; empty when not settled.
    pub settling_time: Option<f64>,
    /// Peak |u| [N·m].
    pub peak_torque: f64,
    /// ∫ |u|² dt.
    pub effort: f64,
    /// Total variation of u / T.
    pub chattering: f64,
}

/// The three rows (x1, x3, x5) of one run.
#[must_use]
pub fn index_rows(scenario: &str, kind: ControllerKind, run: &RunSummary) -> Vec<IndexRow> {
    let ControlIndices {
        peak_torque,
        effort,
        chattering,
    } = run.control;
    run.outputs
        .iter()
        .zip(OUTPUT_NAMES)
        .map(|(e, name): (&ErrorIndices, &str)| IndexRow {
            scenario: scenario.to_string(),
            controller: kind.name().to_string(),
            output: name.to_string(),
            outcome: run.outcome.to_string(),
            itse: e.itse,
            itae: e.itae,
            ise: e.ise,
            iae: e.iae,
            settling_time: e.settling_time,
            peak_torque,
            effort,
            chattering,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_file_leaves_nothing_when_dropped() {
        let dir = std::env::temp_dir().join(format!("twip-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let target = dir.join("a.txt");
        std::fs::write(&target, "old").expect("write");
        {
            let mut f = AtomicFile::create(&target).expect("create");
            f.write_all(b"new").expect("write");
        }
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "old");
        assert_eq!(std::fs::read_dir(&dir).expect("dir").count(), 1);
        write_text(&target, "new").expect("write");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "new");
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }
}
