//! A robot's log: one row per control tick, the readings taken and the command sent.
//!
//! The columns are `t` \[s\], `y1` \[m\], `y2` \[rad\], `y3` \[rad\] (the readings taken at t) and
//! `cmd_l`, `cmd_r` [N·m] (the command sent at t): the tick columns of a sampled `twip run`
//! trace, so such a trace is a log too. Other columns are ignored. A row is a tick when its t
//! lies within [`TICK_TOLERANCE`] of a period of the period grid that starts at the first
//! row; a row between ticks is accepted only when it repeats the latest tick's readings and
//! command, as a trace's rows between ticks do, and is dropped.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The columns a log must have, in the order [`Log`] keeps them.
pub const LOG_COLUMNS: [&str; 6] = ["t", "y1", "y2", "y3", "cmd_l", "cmd_r"];

/// How far from the period grid a tick's time may lie, as a fraction of the period.
pub const TICK_TOLERANCE: f64 = 0.05;

/// The ticks of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// The file it came from (`<columns>` for columns passed in memory).
    pub origin: PathBuf,
    /// The tick times \[s\].
    pub t: Vec<f64>,
    /// The readings (y1, y2, y3) at each tick.
    pub y: Vec<[f64; 3]>,
    /// The command (cmd_l, cmd_r) sent at each tick.
    pub cmd: Vec<[f64; 2]>,
}

/// The most rows a log may have: 2.2 hours at 250 Hz, read before anything else is built
/// (a fit's memory and time grow with the rows: a 10-minute log takes seconds).
pub const MAX_ROWS: usize = 2_000_000;

/// A command more than this many times the actuator's torque limit is no robot's: the log is
/// refused at its tick.
const COMMAND_SANITY: f64 = 100.0;

/// The error of a log, at `line` when one line is at fault.
fn log_error(origin: &Path, line: Option<usize>, why: impl Into<String>) -> Error {
    Error::Log {
        path: origin.to_path_buf(),
        line,
        why: why.into(),
    }
}

impl Log {
    /// Reads a log file whose ticks come every `period` seconds.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; [`Error::Log`] naming the line or the
    /// column for everything [`Log::from_rows`] refuses, and for a line that is not CSV.
    pub fn read(path: &Path, period: f64) -> Result<Log> {
        let file = crate::io::input::open(path)?;
        let mut reader = csv::ReaderBuilder::new().flexible(false).from_reader(file);
        let header = reader
            .headers()
            .map_err(|e| log_error(path, Some(1), format!("the header is not CSV: {e}")))?
            .clone();
        if header.is_empty() {
            return Err(log_error(path, None, "the log is empty"));
        }
        let mut at = [0usize; 6];
        for (slot, name) in at.iter_mut().zip(LOG_COLUMNS) {
            *slot = header
                .iter()
                .position(|h| crate::io::trace::is_column(h, name))
                .ok_or_else(|| {
                    log_error(
                        path,
                        Some(1),
                        format!(
                            "no column `{name}` (a log needs {}; the header has {})",
                            LOG_COLUMNS.join(", "),
                            header.iter().collect::<Vec<_>>().join(", ")
                        ),
                    )
                })?;
        }
        let mut rows = Vec::new();
        for (i, record) in reader.records().enumerate() {
            let line = i + 2;
            if i == MAX_ROWS {
                return Err(log_error(
                    path,
                    Some(line),
                    format!(
                        "the log has more than {MAX_ROWS} rows ({} on disk): a fit reads at \
                         most that many (2.2 hours at 250 Hz); fit a part of it, or split it \
                         into several logs",
                        crate::io::memory::human(u128::from(
                            std::fs::metadata(path).map_or(0, |m| m.len())
                        ))
                    ),
                ));
            }
            let record =
                record.map_err(|e| log_error(path, Some(line), format!("not a CSV row: {e}")))?;
            let mut row = [0.0; 6];
            for ((v, &col), name) in row.iter_mut().zip(&at).zip(LOG_COLUMNS) {
                let cell = record.get(col).unwrap_or("").trim();
                *v = cell.parse::<f64>().map_err(|_| {
                    log_error(
                        path,
                        Some(line),
                        format!("{name} = `{cell}` is not a number"),
                    )
                })?;
            }
            rows.push((line, row));
        }
        Log::from_rows(path, &rows, period)
    }

    /// A log from columns in memory (Python's mapping of arrays), named [`LOG_COLUMNS`].
    ///
    /// # Errors
    /// [`Error::Log`] for a missing column, columns of different lengths, and as
    /// [`Log::from_rows`] (the "line" is the row's index + 2, as if a header came first).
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

    /// The ticks of `rows` (each with its line number): every cell finite, t increasing, each
    /// tick one period after the last (see the module docs).
    ///
    /// # Errors
    /// [`Error::Log`] naming the line: a cell that is not finite, t that does not increase, a
    /// row off the period grid that is not a trace's repeat, a tick missing; or an empty log.
    pub fn from_rows(origin: &Path, rows: &[(usize, [f64; 6])], period: f64) -> Result<Log> {
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::input(
                "sampling.period",
                format!("{period:?} must be > 0"),
            ));
        }
        let Some(&(_, first)) = rows.first() else {
            return Err(log_error(origin, None, "the log has no rows"));
        };
        let t0 = first[0];
        let mut log = Log {
            origin: origin.to_path_buf(),
            t: Vec::with_capacity(rows.len()),
            y: Vec::with_capacity(rows.len()),
            cmd: Vec::with_capacity(rows.len()),
        };
        let mut last_t = f64::NEG_INFINITY;
        for &(line, row) in rows {
            if let Some(c) = row.iter().position(|v| !v.is_finite()) {
                return Err(log_error(
                    origin,
                    Some(line),
                    format!("{} = {:?} is not a finite number", LOG_COLUMNS[c], row[c]),
                ));
            }
            let t = row[0];
            if t <= last_t {
                return Err(log_error(
                    origin,
                    Some(line),
                    format!("t = {t:?} does not increase (the row before has t = {last_t:?})"),
                ));
            }
            last_t = t;
            let k = ((t - t0) / period).round();
            let off = (t - t0 - k * period).abs();
            let y = [row[1], row[2], row[3]];
            let cmd = [row[4], row[5]];
            if off > TICK_TOLERANCE * period {
                // Between ticks: a trace's repeat of the latest tick, or an error.
                if log.y.last() == Some(&y) && log.cmd.last() == Some(&cmd) {
                    continue;
                }
                return Err(log_error(
                    origin,
                    Some(line),
                    format!(
                        "t = {t:?} is off the period {period:?}: ticks come at {t0:?} + k·{period:?} \
                         (within {}% of a period)",
                        TICK_TOLERANCE * 100.0
                    ),
                ));
            }
            let expected = log.t.len() as f64;
            if k != expected {
                return Err(log_error(
                    origin,
                    Some(line),
                    format!(
                        "t = {t:?} skips {} tick(s): the tick after t = {:?} comes at about {:?}",
                        k - expected,
                        log.t.last().copied().unwrap_or(t0),
                        t0 + expected * period
                    ),
                ));
            }
            log.t.push(t);
            log.y.push(y);
            log.cmd.push(cmd);
        }
        Ok(log)
    }

    /// The number of ticks.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no ticks.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The error of this log (for the checks made after reading it).
    pub(crate) fn error(&self, why: impl Into<String>) -> Error {
        log_error(&self.origin, None, why)
    }

    /// Refuses a log without information: every reading and every command the same on all ticks
    /// (a robot that was never moved, a log of zeros), or a command beyond any robot's reach
    /// ([`COMMAND_SANITY`] × the torque limit).
    ///
    /// # Errors
    /// [`Error::Log`] naming the log (and the line of an absurd command).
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
        let constant = |f: &dyn Fn(usize) -> f64| (1..log.len()).all(|k| f(k) == f(0));
        let readings_still = (0..3).all(|i| constant(&|k| log.y[k][i]));
        let commands_still = (0..2).all(|i| constant(&|k| log.cmd[k][i]));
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
    fn ticks_on_the_grid_are_kept_and_gaps_or_drift_refused() {
        let p = Path::new("log.csv");
        let log = Log::from_rows(p, &rows(&[1.0, 1.004, 1.0081, 1.012]), 0.004).expect("ok");
        assert_eq!(log.len(), 4);
        let gap = Log::from_rows(p, &rows(&[0.0, 0.004, 0.012]), 0.004).unwrap_err();
        assert!(
            gap.to_string().contains("line 4: t = 0.012 skips 1 tick"),
            "{gap}"
        );
        let off = Log::from_rows(p, &rows(&[0.0, 0.004, 0.006]), 0.004).unwrap_err();
        assert!(off.to_string().contains("line 4:") && off.to_string().contains("off the period"));
        let back = Log::from_rows(p, &rows(&[0.0, 0.004, 0.004]), 0.004).unwrap_err();
        assert!(back.to_string().contains("does not increase"), "{back}");
        let mut nan = rows(&[0.0, 0.004]);
        nan[1].1[3] = f64::NAN;
        let e = Log::from_rows(p, &nan, 0.004).unwrap_err();
        assert!(e.to_string().contains("line 3: y3 = NaN"), "{e}");
        assert!(Log::from_rows(p, &[], 0.004).is_err());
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
        let changed = [r(0.0, 1.0), r(0.001, 1.5)];
        assert!(Log::from_rows(p, &changed, 0.004).is_err());
    }
}
