//! Trace files: every step of a run as a CSV row, streamed to disk in constant memory.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::atomic::{AtomicFile, io_err};
use crate::plant::model::{Input, Output};
use crate::sim::{Recorder, Sample, TickInfo};

/// The number of columns of a trace row.
pub const TRACE_WIDTH: usize = 19;

/// The columns of a trace file.
pub const TRACE_COLUMNS: [&str; TRACE_WIDTH] = [
    "t", "x1", "x2", "x3", "x4", "x5", "x6", "xhat1", "xhat2", "xhat3", "xhat4", "xhat5", "xhat6",
    "u_l", "u_r", "d_l", "d_r", "s1", "s2",
];

/// The columns a sampled run's trace adds: the reading at the latest tick and the command the
/// law sent there.
pub const TICK_COLUMNS: [&str; 5] = ["y1", "y2", "y3", "cmd_l", "cmd_r"];

/// A tick column's header: `cmd_l` and `cmd_r` with the command's unit when it is not a
/// torque (`cmd_l[V]`, `cmd_r[rad/s]`), the others as they are.
#[must_use]
pub fn command_column(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) if name.starts_with("cmd_") => format!("{name}[{u}]"),
        _ => name.to_string(),
    }
}

/// Whether header cell `header` is column `name`: the name itself, or the name with a unit
/// in brackets (`cmd_l[V]` is `cmd_l`).
#[must_use]
pub fn is_column(header: &str, name: &str) -> bool {
    let h = header.trim();
    h == name
        || h.strip_prefix(name)
            .is_some_and(|rest| rest.starts_with('[') && rest.ends_with(']'))
}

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
    /// Whether rows carry [`TICK_COLUMNS`].
    sampled: bool,
}

impl TraceWriter {
    /// A writer for `path` keeping every `every`-th sample (1 = all).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be created; [`Error::InvalidInput`] for `every` = 0.
    pub fn create(path: &Path, every: usize) -> Result<Self> {
        Self::with_columns(path, every, false, None)
    }

    /// A writer for a sampled run: the columns of [`TraceWriter::create`], then
    /// [`TICK_COLUMNS`] (`y1, y2, y3, cmd_l, cmd_r`), filled by [`Recorder::record_tick`].
    ///
    /// # Errors
    /// As [`TraceWriter::create`].
    pub fn create_sampled(path: &Path, every: usize) -> Result<Self> {
        Self::with_columns(path, every, true, None)
    }

    /// [`TraceWriter::create_sampled`] for a command in `unit` (`Some("V")`, `Some("rad/s")`
    /// for a DC motor or a speed loop): the command columns say it, `cmd_l[V]`
    /// ([`command_column`]); `None` keeps `cmd_l` (a torque, in N·m).
    ///
    /// # Errors
    /// As [`TraceWriter::create`].
    pub fn create_sampled_in(path: &Path, every: usize, unit: Option<&str>) -> Result<Self> {
        Self::with_columns(path, every, true, unit)
    }

    fn with_columns(path: &Path, every: usize, sampled: bool, unit: Option<&str>) -> Result<Self> {
        if every == 0 {
            return Err(Error::input("every", "must be at least 1"));
        }
        let mut file = AtomicFile::create(path)?;
        let mut header = TRACE_COLUMNS.join(",");
        if sampled {
            for name in TICK_COLUMNS {
                header.push(',');
                header.push_str(&command_column(name, unit));
            }
        }
        header.push('\n');
        file.write_all(header.as_bytes()).map_err(io_err(path))?;
        Ok(TraceWriter {
            file,
            path: path.to_path_buf(),
            every,
            count: 0,
            line: Vec::with_capacity(TRACE_CHUNK + TRACE_WIDTH * 32),
            floats: zmij::Buffer::new(),
            sampled,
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

impl TraceWriter {
    /// Appends one row, if it is an `every`-th one: the sample's columns and, when given, the
    /// tick's.
    #[inline(always)]
    fn push_row(&mut self, sample: &Sample, tick: Option<&TickInfo>) -> Result<()> {
        let keep = self.count.is_multiple_of(self.every);
        self.count += 1;
        if keep {
            self.write_row(sample, tick)
        } else {
            Ok(())
        }
    }

    /// [`TraceWriter::push_row`]'s writing, out of the simulation loop that calls it (inlined,
    /// its formatting took registers the loop's stages need).
    #[inline(never)]
    fn write_row(&mut self, sample: &Sample, tick: Option<&TickInfo>) -> Result<()> {
        let extra = tick.map(|k| [k.y[0], k.y[1], k.y[2], k.cmd[0], k.cmd[1]]);
        let row = trace_row(sample);
        let cells = row.iter().chain(extra.iter().flatten());
        for (i, v) in cells.enumerate() {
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
        Ok(())
    }
}

impl Recorder for TraceWriter {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        // A sampled trace's rows always have the tick columns: a sample without a tick (none
        // is recorded so) gets NaN there rather than a short row.
        let none = TickInfo {
            y: Output::repeat(f64::NAN),
            cmd: Input::repeat(f64::NAN),
        };
        let tick = self.sampled.then_some(&none);
        self.push_row(sample, tick)
    }

    fn record_tick(&mut self, sample: &Sample, tick: &TickInfo) -> Result<()> {
        let tick = self.sampled.then_some(tick);
        self.push_row(sample, tick)
    }
}

/// A [`Recorder`] that keeps every `every`-th sample in memory, in the columns of a trace
/// file ([`TRACE_COLUMNS`], then [`TICK_COLUMNS`] for a sampled run): a trace for a caller
/// that wants arrays, not a file (the Python binding's `Run.trace`).
#[derive(Debug, Clone, Default)]
pub struct TraceTable {
    every: usize,
    count: usize,
    /// Whether rows carry [`TICK_COLUMNS`] (set by the first sample that has them).
    sampled: bool,
    data: Vec<f64>,
}

impl TraceTable {
    /// A table keeping every `every`-th sample (1 = all; 0 keeps none), with room for `rows`
    /// rows of a sampled run reserved at once.
    #[must_use]
    pub fn new(every: usize, rows: usize) -> Self {
        TraceTable {
            every,
            count: 0,
            sampled: false,
            data: Vec::with_capacity(rows * (TRACE_WIDTH + TICK_COLUMNS.len())),
        }
    }

    fn keep(&mut self) -> bool {
        let keep = self.every > 0 && self.count.is_multiple_of(self.every);
        self.count += 1;
        keep
    }

    /// The columns of a row.
    fn width(&self) -> usize {
        TRACE_WIDTH + if self.sampled { TICK_COLUMNS.len() } else { 0 }
    }

    /// The rows kept.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.data.len() / self.width()
    }

    /// Each column's name and values, in the order of the trace file.
    #[must_use]
    pub fn columns(&self) -> Vec<(&'static str, Vec<f64>)> {
        let (width, n) = (self.width(), self.rows());
        TRACE_COLUMNS
            .iter()
            .chain(TICK_COLUMNS.iter())
            .take(width)
            .enumerate()
            .map(|(c, name)| (*name, (0..n).map(|r| self.data[r * width + c]).collect()))
            .collect()
    }
}

impl Recorder for TraceTable {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        if self.keep() {
            self.data.extend_from_slice(&trace_row(sample));
        }
        Ok(())
    }

    fn record_tick(&mut self, sample: &Sample, tick: &TickInfo) -> Result<()> {
        self.sampled = true;
        if self.keep() {
            self.data.extend_from_slice(&trace_row(sample));
            self.data.extend_from_slice(&[
                tick.y[0],
                tick.y[1],
                tick.y[2],
                tick.cmd[0],
                tick.cmd[1],
            ]);
        }
        Ok(())
    }
}
