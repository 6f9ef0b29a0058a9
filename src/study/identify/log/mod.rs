//! A robot's log: its rows' times, the command sent at each and the readings taken there.
//!
//! A log is read through a [`ColumnMap`] (`--columns`; the default is a `twip` trace's
//! `t, y1, y2, y3, cmd_l, cmd_r`), in whatever text it came: commas, semicolons or blanks, `#`
//! or `%` comments, CRLF, a header or none ([`Layout`] says which was found). Its rows may come
//! at every control tick, every N ticks, or at irregular times:
//! - a row is on the period grid when its t lies within [`TICK_TOLERANCE`] of a period of the
//!   grid that starts at its segment's first row; a log whose rows all are is stepped at the
//!   scenario's dt, the others at the steps that fit their rows' gaps;
//! - a row that repeats the latest row's readings and command at another time (a trace's
//!   rows between ticks) is dropped;
//! - time that goes backwards, repeats, or jumps by more than the largest gap
//!   ([`Log::max_gap`]) starts a new segment, each fitted from its own initial state.
//!
//! Between rows the command of the latest row is taken as held.

mod columns;
mod cut;
mod text;

use std::ops::Range;
use std::path::{Path, PathBuf};

pub use columns::{Column, ColumnMap, Entry};
pub use text::Separator;

use crate::error::{Error, Result};
use crate::study::identify::reading::Quantity;

/// The columns of a `twip` trace that the default mapping reads, in its order.
pub const LOG_COLUMNS: [&str; 6] = ["t", "y1", "y2", "y3", "cmd_l", "cmd_r"];

/// How far from the period grid a row's time may lie, as a fraction of the period.
pub const TICK_TOLERANCE: f64 = 0.05;

/// The most rows a log may have: 2.2 hours at 250 Hz, read before anything else is built
/// (a fit's memory and time grow with the rows: a 10-minute log takes seconds).
pub const MAX_ROWS: usize = 2_000_000;

/// The default largest gap between two rows of a segment: this many times the log's median
/// gap, and at least [`MIN_MAX_GAP`].
pub const GAP_FACTOR: f64 = 10.0;
/// The least default largest gap \[s\].
pub const MIN_MAX_GAP: f64 = 0.5;

/// A command more than this many times the actuator's limit is no robot's: the log is
/// refused at its row.
const COMMAND_SANITY: f64 = 100.0;

/// The text a log came in.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Layout {
    /// The fields' separator (`None` for columns from memory).
    pub separator: Option<Separator>,
    /// The comment characters met (`#`, `%`).
    pub comments: Vec<char>,
    /// Whether the first line that is not a comment names the columns.
    pub header: bool,
    /// Whether the lines end in CRLF.
    pub crlf: bool,
}

/// One reading's column.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// What it measures.
    pub quantity: Quantity,
    /// The column as the log names it (`y2`, or `column 11`).
    pub label: String,
    /// Its value at each row, in the model's unit.
    pub values: Vec<f64>,
}

/// A run of rows fitted from one initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Its rows.
    pub rows: Range<usize>,
    /// The line of its first row.
    pub line: usize,
    /// Why it starts there (`None` for the log's first).
    pub why: Option<String>,
}

/// The rows of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// The file it came from (`<columns>` for columns passed in memory).
    pub origin: PathBuf,
    /// The rows' times \[s\].
    pub t: Vec<f64>,
    /// The command (cmd_l, cmd_r) sent at each row, in the actuator's unit.
    pub cmd: Vec<[f64; 2]>,
    /// The readings, in the mapping's order.
    pub channels: Vec<Channel>,
    /// The segments, in order, covering every row.
    pub segments: Vec<Segment>,
    /// Each row's tick from its segment's first, when every row is on the period grid.
    pub ticks: Option<Vec<u64>>,
    /// The text it came in.
    pub layout: Layout,
    /// The rows dropped as repeats of the row before.
    pub repeats: usize,
    /// The turns added to unwrap a wrapped heading.
    pub unwrapped: usize,
    /// The period the rows were read against \[s\].
    pub period: f64,
    /// The largest gap within a segment \[s\].
    pub max_gap: f64,
}

/// The error of a log, at `line` when one line is at fault.
pub(crate) fn log_error(origin: &Path, line: Option<usize>, why: impl Into<String>) -> Error {
    Error::Log {
        path: origin.to_path_buf(),
        line,
        why: why.into(),
    }
}

/// The rows as read, before `Log::from_parts` cuts them into segments.
#[derive(Debug, Clone)]
pub(crate) struct Rows {
    quantities: Vec<Quantity>,
    line: Vec<usize>,
    t: Vec<f64>,
    cmd: Vec<[f64; 2]>,
    /// Row-major, `quantities.len()` per row.
    y: Vec<f64>,
}

impl Rows {
    fn new(quantities: Vec<Quantity>) -> Rows {
        Rows {
            quantities,
            line: Vec::new(),
            t: Vec::new(),
            cmd: Vec::new(),
            y: Vec::new(),
        }
    }

    fn push(&mut self, line: usize, t: f64, cmd: [f64; 2], y: &[f64]) {
        self.line.push(line);
        self.t.push(t);
        self.cmd.push(cmd);
        self.y.extend_from_slice(y);
    }

    fn len(&self) -> usize {
        self.t.len()
    }

    fn y(&self, i: usize) -> &[f64] {
        let m = self.quantities.len();
        &self.y[i * m..(i + 1) * m]
    }
}

/// How rows are read and cut: the log's mapping and its largest gap.
#[derive(Debug, Clone, Default)]
pub struct LogOptions {
    /// The mapping (the default: a trace's columns).
    pub columns: ColumnMap,
    /// The largest gap within a segment \[s\]; `None`: [`GAP_FACTOR`] × the median gap, at
    /// least [`MIN_MAX_GAP`].
    pub max_gap: Option<f64>,
}

impl Log {
    /// Reads a `twip` trace's columns from a log whose ticks come every `period` seconds.
    ///
    /// # Errors
    /// As [`Log::read_with`].
    pub fn read(path: &Path, period: f64) -> Result<Log> {
        Log::read_with(path, period, &LogOptions::default())
    }

    /// Reads the log at `path` through `options`' mapping, against the period `period`.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; [`Error::Log`] naming the line and the
    /// column (see `text::read_rows`), and for everything `Log::from_parts` refuses.
    pub fn read_with(path: &Path, period: f64, options: &LogOptions) -> Result<Log> {
        let (rows, layout) = text::read_rows(path, &options.columns)?;
        let labels = labels(&options.columns);
        Log::from_parts(path, rows, labels, layout, period, options.max_gap)
    }

    /// A log from a trace's columns in memory (Python's mapping of arrays), named
    /// [`LOG_COLUMNS`].
    ///
    /// # Errors
    /// [`Error::Log`] for a missing column, columns of different lengths, and as
    /// `Log::from_parts` (the "line" is the row's index + 2, as if a header came first).
    pub fn from_columns(columns: &[(&str, &[f64])], period: f64) -> Result<Log> {
        let origin = Path::new("<columns>");
        if let Some((_, c)) = columns.iter().find(|(_, c)| c.len() > MAX_ROWS) {
            return Err(log_error(
                origin,
                None,
                format!("{} rows, more than a fit reads ({MAX_ROWS})", c.len()),
            ));
        }
        let mut found: [&[f64]; 6] = [&[]; 6];
        for (slot, name) in found.iter_mut().zip(LOG_COLUMNS) {
            *slot = columns
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| *v)
                .ok_or_else(|| {
                    log_error(
                        origin,
                        None,
                        format!(
                            "no column `{name}` (a log needs {})",
                            LOG_COLUMNS.join(", ")
                        ),
                    )
                })?;
        }
        let n = found[0].len();
        if let Some(k) = found.iter().position(|c| c.len() != n) {
            return Err(log_error(
                origin,
                None,
                format!(
                    "column `{}` has {} rows, `t` has {n}",
                    LOG_COLUMNS[k],
                    found[k].len()
                ),
            ));
        }
        let rows: Vec<(usize, [f64; 6])> = (0..n)
            .map(|i| (i + 2, std::array::from_fn(|c| found[c][i])))
            .collect();
        Log::from_rows(origin, &rows, period)
    }

    /// The log of a trace's rows (t, y1, y2, y3, cmd_l, cmd_r), each with its line number.
    ///
    /// # Errors
    /// As `Log::from_parts`.
    pub fn from_rows(origin: &Path, rows: &[(usize, [f64; 6])], period: f64) -> Result<Log> {
        let map = ColumnMap::default();
        let mut built = Rows::new(map.readings());
        for (line, r) in rows {
            built.push(*line, r[0], [r[4], r[5]], &r[1..4]);
        }
        let layout = Layout::default();
        Log::from_parts(origin, built, labels(&map), layout, period, None)
    }

    /// The number of rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The readings it holds, in order.
    #[must_use]
    pub fn quantities(&self) -> Vec<Quantity> {
        self.channels.iter().map(|c| c.quantity).collect()
    }

    /// The typical time between rows \[s\]: the median gap in ticks times the period on the
    /// grid, the median gap in seconds off it.
    #[must_use]
    pub fn row_period(&self) -> f64 {
        match &self.ticks {
            Some(ticks) => {
                let mut gaps: Vec<u64> = self
                    .segments
                    .iter()
                    .flat_map(|s| (s.rows.start + 1..s.rows.end).map(|k| ticks[k] - ticks[k - 1]))
                    .collect();
                gaps.sort_unstable();
                let median = gaps.get(gaps.len() / 2).copied().unwrap_or(1).max(1);
                median as f64 * self.period
            }
            None => cut::median_gap(&self.t),
        }
    }

    /// The row `k` of segment `s` is at step `at[k]` of dt from the segment's first, and the
    /// interval to the next row takes `at[k + 1] − at[k]` steps of `h[k]`: dt on the period
    /// grid (`period_steps` to a tick), the row's gap over its whole steps of dt off it.
    #[must_use]
    pub fn timing(&self, dt: f64, period_steps: usize) -> Timing {
        let n = self.len();
        let mut at = vec![0usize; n];
        let mut h = vec![dt; n];
        for s in &self.segments {
            for k in s.rows.start + 1..s.rows.end {
                at[k] = match &self.ticks {
                    Some(ticks) => ticks[k] as usize * period_steps,
                    None => {
                        let gap = self.t[k] - self.t[k - 1];
                        let steps = ((gap / dt).round() as usize).max(1);
                        h[k - 1] = gap / steps as f64;
                        at[k - 1] + steps
                    }
                };
            }
        }
        Timing { at, h }
    }

    /// What the log's reading found, for the report: `whitespace-separated, % comments, no
    /// header, CRLF; 4000 rows every 3 ticks (0.012 s) in 2 segments`.
    #[must_use]
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(s) = self.layout.separator {
            parts.push(s.text().to_string());
            for c in &self.layout.comments {
                parts.push(format!("{c} comments"));
            }
            parts.push(
                if self.layout.header {
                    "a header"
                } else {
                    "no header"
                }
                .into(),
            );
            if self.layout.crlf {
                parts.push("CRLF".into());
            }
        }
        let rate = match &self.ticks {
            Some(_) => {
                let every = (self.row_period() / self.period).round() as u64;
                if every == 1 {
                    format!("a row every tick ({} s)", self.period)
                } else {
                    format!("a row every {every} ticks ({:.6} s)", self.row_period())
                }
            }
            None => format!(
                "rows at irregular times (median gap {:.6} s)",
                self.row_period()
            ),
        };
        let mut s = format!(
            "{}{} rows, {rate}, in {} segment(s)",
            if parts.is_empty() {
                String::new()
            } else {
                format!("{}; ", parts.join(", "))
            },
            self.len(),
            self.segments.len()
        );
        if self.repeats > 0 {
            s.push_str(&format!("; {} repeated rows dropped", self.repeats));
        }
        if self.unwrapped > 0 {
            s.push_str(&format!("; heading unwrapped ({} turns)", self.unwrapped));
        }
        s
    }

    /// The error of this log (for the checks made after reading it).
    pub(crate) fn error(&self, why: impl Into<String>) -> Error {
        log_error(&self.origin, None, why)
    }

    /// Refuses a log without information: every reading and every command the same on all
    /// rows (a robot that was never moved, a log of zeros), or a command beyond any robot's
    /// reach ([`COMMAND_SANITY`] × the actuator's limit).
    ///
    /// # Errors
    /// [`Error::Log`] naming the log (and the row of an absurd command).
    pub(crate) fn check_informative(&self, command_limit: Option<(f64, String)>) -> Result<()> {
        let log = self;
        if let Some((limit, what)) = command_limit {
            let cap = COMMAND_SANITY * limit;
            if let Some((k, c)) = log
                .cmd
                .iter()
                .enumerate()
                .find(|(_, c)| c.iter().any(|v| v.abs() > cap))
            {
                return Err(log.error(format!(
                    "tick {k} (t = {:?}): the command ({:?}, {:?}) is more than {COMMAND_SANITY} × \
                     the actuator's {what}: not a command this robot was sent",
                    log.t[k], c[0], c[1]
                )));
            }
        }
        let constant = |v: &[f64]| v.iter().all(|x| *x == v[0]);
        let readings_still = log.channels.iter().all(|c| constant(&c.values));
        let commands_still = (0..2).all(|i| log.cmd.iter().all(|c| c[i] == log.cmd[0][i]));
        if readings_still && commands_still {
            return Err(log.error(
                "has no excitation: every reading and every command is the same on every tick, so \
                 the log holds no information on any parameter; record the robot balancing, with \
                 an excitation ([excitation]) or a push",
            ));
        }
        Ok(())
    }
}

/// Where each row of a log lies on the steps of dt ([`Log::timing`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Each row's step from its segment's first row.
    pub at: Vec<usize>,
    /// The step length from each row to the next \[s\].
    pub h: Vec<f64>,
}

/// The readings' labels: the header's names (`y2`) or `column 11`.
fn labels(map: &ColumnMap) -> Vec<String> {
    map.entries
        .iter()
        .filter(|e| e.reading.is_some())
        .map(|e| match &e.column {
            Column::Name(n) => n.clone(),
            Column::Number(n) => format!("column {n}"),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(ts: &[f64]) -> Vec<(usize, [f64; 6])> {
        ts.iter()
            .enumerate()
            .map(|(i, &t)| (i + 2, [t, i as f64, 0.0, 0.0, 0.0, 0.0]))
            .collect()
    }

    #[test]
    fn rows_every_few_ticks_irregular_rows_and_time_going_back_are_read() {
        let p = Path::new("log.csv");
        let log = Log::from_rows(p, &rows(&[1.0, 1.004, 1.0081, 1.012]), 0.004).expect("ok");
        assert_eq!(
            (log.len(), log.ticks.as_deref()),
            (4, Some(&[0, 1, 2, 3][..]))
        );
        // Every 3 ticks, then a tick skipped: still on the grid.
        let every = Log::from_rows(p, &rows(&[0.0, 0.012, 0.024, 0.032]), 0.004).expect("ok");
        assert_eq!(every.ticks.as_deref(), Some(&[0, 3, 6, 8][..]));
        assert_eq!(every.timing(0.001, 4).at, vec![0, 12, 24, 32]);
        assert!(
            every.describe().contains("a row every 3 ticks"),
            "{}",
            every.describe()
        );
        // Off the grid: stepped at the gaps' own steps.
        let off = Log::from_rows(p, &rows(&[0.0, 0.004, 0.0065]), 0.004).expect("ok");
        assert!(off.ticks.is_none());
        let timing = off.timing(0.001, 4);
        assert_eq!(timing.at, vec![0, 4, 6]);
        assert!((timing.h[1] - 0.00125).abs() < 1e-15);
        // Back in time, and a jump past the largest gap: three segments.
        let back =
            Log::from_rows(p, &rows(&[0.0, 0.004, 0.002, 0.006, 9.0, 9.004]), 0.004).expect("ok");
        let starts: Vec<usize> = back.segments.iter().map(|s| s.rows.start).collect();
        assert_eq!(starts, vec![0, 2, 4]);
        assert!(
            back.segments[1]
                .why
                .as_deref()
                .is_some_and(|w| w.contains("does not increase"))
        );
        assert!(
            back.segments[2]
                .why
                .as_deref()
                .is_some_and(|w| w.contains("jumps"))
        );
        let mut nan = rows(&[0.0, 0.004]);
        nan[1].1[3] = f64::NAN;
        let e = Log::from_rows(p, &nan, 0.004).unwrap_err();
        assert!(e.to_string().contains("line 3: y3 = NaN"), "{e}");
        assert!(Log::from_rows(p, &[], 0.004).is_err());
    }

    #[test]
    fn a_held_out_tail_is_its_own_segment_from_tick_zero() {
        let p = Path::new("log.csv");
        let ts: Vec<f64> = (0..8).map(|i| 0.004 * i as f64).collect();
        let log = Log::from_rows(p, &rows(&ts), 0.004).expect("ok");
        let (head, tail) = log.hold_out(0.25).expect("a fraction");
        assert_eq!((head.len(), tail.len()), (6, 2));
        assert_eq!(tail.t, vec![0.024, 0.028]);
        assert_eq!(tail.ticks.as_deref(), Some(&[0, 1][..]));
        assert_eq!(tail.segments[0].rows, 0..2);
        assert!(tail.origin.to_string_lossy().ends_with("(its last 25 %)"));
        assert_eq!(head.channels[0].values, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!(log.hold_out(1.0).is_err() && log.hold_out(0.0).is_err());
    }

    #[test]
    fn a_traces_rows_between_ticks_collapse() {
        let p = Path::new("trace.csv");
        let r = |t: f64, y: f64| (0, [t, y, 0.0, 0.0, 1.0, 1.0]);
        let rows = [
            r(0.0, 1.0),
            r(0.001, 1.0),
            r(0.002, 1.0),
            r(0.004, 2.0),
            r(0.005, 2.0),
        ];
        let log = Log::from_rows(p, &rows, 0.004).expect("a trace");
        assert_eq!(log.t, vec![0.0, 0.004]);
        assert_eq!(log.repeats, 3);
    }

    #[test]
    fn a_wrapped_heading_is_unwrapped() {
        let p = Path::new("log.csv");
        let ys = [3.0, 3.1, -3.1, -3.0, 3.1];
        let rows: Vec<(usize, [f64; 6])> = ys
            .iter()
            .enumerate()
            .map(|(i, &y)| (i + 2, [0.004 * i as f64, 0.0, 0.0, y, i as f64, 0.0]))
            .collect();
        let log = Log::from_rows(p, &rows, 0.004).expect("ok");
        let tau = std::f64::consts::TAU;
        let want = [3.0, 3.1, tau - 3.1, tau - 3.0, 3.1];
        for (v, w) in log.channels[2].values.iter().zip(want) {
            assert!((v - w).abs() < 1e-12, "{v} vs {w}");
        }
        assert_eq!(log.unwrapped, 2);
    }
}
