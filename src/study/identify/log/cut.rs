//! A log's rows cut into segments: values checked, repeats dropped, the period grid found, a
//! wrapped heading unwrapped (the module docs of `log`).

use std::path::Path;

use super::{
    Channel, GAP_FACTOR, Layout, Log, MIN_MAX_GAP, Rows, Segment, TICK_TOLERANCE, log_error,
};
use crate::error::{Error, Result};
use crate::study::identify::reading::Quantity;

impl Log {
    /// The log of `rows`: every value finite, cut into segments, repeats dropped, a heading
    /// unwrapped (see the module docs).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a period or largest gap that is not > 0; [`Error::Log`]
    /// naming the line and the column of a value that is not finite; a log with no rows.
    pub(crate) fn from_parts(
        origin: &Path,
        rows: Rows,
        labels: Vec<String>,
        layout: Layout,
        period: f64,
        max_gap: Option<f64>,
    ) -> Result<Log> {
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::input(
                "sampling.period",
                format!("{period:?} must be > 0"),
            ));
        }
        if rows.len() == 0 {
            return Err(log_error(origin, None, "the log has no rows"));
        }
        let m = rows.quantities.len();
        for i in 0..rows.len() {
            let bad = |what: &str, v: f64| {
                log_error(
                    origin,
                    Some(rows.line[i]),
                    format!("{what} = {v:?} is not a finite number"),
                )
            };
            if !rows.t[i].is_finite() {
                return Err(bad("t", rows.t[i]));
            }
            if let Some(c) = rows.cmd[i].iter().position(|v| !v.is_finite()) {
                return Err(bad(["cmd_l", "cmd_r"][c], rows.cmd[i][c]));
            }
            if let Some(c) = rows.y(i).iter().position(|v| !v.is_finite()) {
                return Err(bad(&labels[c], rows.y(i)[c]));
            }
        }
        let max_gap = match max_gap {
            Some(g) if g.is_finite() && g > 0.0 => g,
            Some(g) => return Err(Error::input("max_gap", format!("{g:?} must be > 0"))),
            None => (GAP_FACTOR * median_gap(&rows.t)).max(MIN_MAX_GAP),
        };
        let mut log = Log {
            origin: origin.to_path_buf(),
            t: Vec::with_capacity(rows.len()),
            cmd: Vec::with_capacity(rows.len()),
            channels: rows
                .quantities
                .iter()
                .zip(&labels)
                .map(|(q, l)| Channel {
                    quantity: *q,
                    label: l.clone(),
                    values: Vec::with_capacity(rows.len()),
                })
                .collect(),
            segments: Vec::new(),
            ticks: None,
            layout,
            repeats: 0,
            unwrapped: 0,
            period,
            max_gap,
        };
        let mut ticks: Vec<u64> = Vec::with_capacity(rows.len());
        let mut on_grid = true;
        let mut seg_t0 = rows.t[0];
        for i in 0..rows.len() {
            let (t, cmd, y) = (rows.t[i], rows.cmd[i], rows.y(i));
            let k = ((t - seg_t0) / period).round();
            let grid = (t - seg_t0 - k * period).abs() <= TICK_TOLERANCE * period;
            let why = match log.t.last() {
                None => Some(None),
                Some(&last) => {
                    let repeat = log.cmd.last() == Some(&cmd)
                        && (0..m).all(|c| log.channels[c].values.last() == Some(&y[c]));
                    let gap = t - last;
                    if repeat && gap >= 0.0 && (!grid || ticks.last() == Some(&(k as u64))) {
                        // A trace's rows between ticks, or a row written twice.
                        log.repeats += 1;
                        continue;
                    }
                    if gap <= 0.0 {
                        Some(Some(format!(
                            "t = {t:?} does not increase (the row before has t = {last:?})"
                        )))
                    } else if gap > max_gap {
                        Some(Some(format!(
                            "t jumps by {gap:.6} s, more than the largest gap {max_gap:.6} s"
                        )))
                    } else {
                        None
                    }
                }
            };
            let row = log.t.len();
            let k = if let Some(why) = why {
                if let Some(s) = log.segments.last_mut() {
                    s.rows.end = row;
                }
                log.segments.push(Segment {
                    rows: row..row,
                    line: rows.line[i],
                    why,
                });
                seg_t0 = t;
                0.0
            } else {
                on_grid &= grid;
                k
            };
            ticks.push(k as u64);
            log.t.push(t);
            log.cmd.push(cmd);
            for (c, ch) in log.channels.iter_mut().enumerate() {
                ch.values.push(y[c]);
            }
        }
        let n = log.t.len();
        if let Some(s) = log.segments.last_mut() {
            s.rows.end = n;
        }
        if on_grid {
            log.ticks = Some(ticks);
        }
        log.unwrap_heading();
        Ok(log)
    }

    /// Unwraps a heading channel in each segment: a step of more than π between two rows is a
    /// wrap, taken out by a whole turn.
    fn unwrap_heading(&mut self) {
        let tau = std::f64::consts::TAU;
        for ch in &mut self.channels {
            if ch.quantity != Quantity::Heading {
                continue;
            }
            for s in &self.segments {
                let mut offset = 0.0;
                for k in s.rows.start + 1..s.rows.end {
                    let step = ch.values[k] + offset - ch.values[k - 1];
                    if step.abs() > std::f64::consts::PI {
                        let turns = (step / tau).round();
                        offset -= turns * tau;
                        self.unwrapped += turns.abs() as usize;
                    }
                    ch.values[k] += offset;
                }
            }
        }
    }

    /// The log cut in two at the fraction `tail` of its rows from the end: the rows before, to
    /// fit, and the rows after, held out to validate on (`--hold-out`). The cut segment's
    /// second part starts a segment of its own.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`hold_out`) for a fraction not strictly between 0 and 1.
    pub fn hold_out(&self, tail: f64) -> Result<(Log, Log)> {
        if !(tail > 0.0 && tail < 1.0) {
            return Err(Error::input(
                "hold_out",
                format!("{tail:?} must lie strictly between 0 and 1 (a fraction of the rows)"),
            ));
        }
        let cut = ((1.0 - tail) * self.len() as f64).round() as usize;
        let cut = cut.clamp(1, self.len().saturating_sub(1).max(1));
        let part = |rows: std::ops::Range<usize>, origin: std::path::PathBuf| {
            let shift = rows.start;
            let mut segments: Vec<Segment> = self
                .segments
                .iter()
                .filter(|s| s.rows.end > rows.start && s.rows.start < rows.end)
                .map(|s| Segment {
                    rows: s.rows.start.max(rows.start) - shift..s.rows.end.min(rows.end) - shift,
                    line: s.line,
                    why: s.why.clone(),
                })
                .collect();
            if let Some(first) = segments.first_mut().filter(|_| shift > 0) {
                first.why = Some(format!("the rows from {} on are held out", self.t[shift]));
            }
            let ticks = self.ticks.as_ref().map(|ticks| {
                let mut out = ticks[rows.clone()].to_vec();
                if let Some(s) = segments.first() {
                    let base = out[s.rows.start];
                    for v in &mut out[s.rows.clone()] {
                        *v -= base;
                    }
                }
                out
            });
            Log {
                origin,
                t: self.t[rows.clone()].to_vec(),
                cmd: self.cmd[rows.clone()].to_vec(),
                channels: self
                    .channels
                    .iter()
                    .map(|c| Channel {
                        values: c.values[rows.clone()].to_vec(),
                        ..c.clone()
                    })
                    .collect(),
                segments,
                ticks,
                layout: self.layout.clone(),
                repeats: if shift == 0 { self.repeats } else { 0 },
                unwrapped: if shift == 0 { self.unwrapped } else { 0 },
                period: self.period,
                max_gap: self.max_gap,
            }
        };
        let held = std::path::PathBuf::from(format!(
            "{} (its last {:.0} %)",
            self.origin.display(),
            100.0 * tail
        ));
        Ok((
            part(0..cut, self.origin.clone()),
            part(cut..self.len(), held),
        ))
    }
}

/// The median of the positive gaps between successive times (the period of a regular log).
pub(super) fn median_gap(t: &[f64]) -> f64 {
    let mut gaps: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|g| *g > 0.0)
        .collect();
    gaps.sort_by(f64::total_cmp);
    gaps.get(gaps.len() / 2).copied().unwrap_or(0.0)
}
