//! The page's data: each run's trace reduced to what a screen can show, without changing
//! what it shows.
//!
//! - **States** (x1, x3, x5): the samples kept are those a straight line between kept samples
//!   cannot replace to within [`STATE_TOLERANCE`] ([`keyframes`]); the page interpolates
//!   linearly between them, so the pitch it draws at any time is the trace's (linearly
//!   interpolated) to that tolerance, plus the 5e-7 of printing six decimals.
//! - **Torques** (u_l, u_r): their minimum, maximum and mean over [`SLICES`] equal slices of
//!   the run ([`Slices`]): a chattering torque is drawn as the band it fills.
//! - **Ticks** of a sampled run (the rows where a reading y1..y3 or a command changes), with
//!   the readings and the commands: whole, up to [`MAX_TICKS`] (then the first ones, and the
//!   page says so).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::figure::{controller_label, controller_style};
use crate::io::read::Trace;
use crate::plant::params::Params;

/// How far a kept state may leave a dropped sample (m, rad).
pub const STATE_TOLERANCE: f64 = 1e-4;

/// The slices the torques are summarised over.
pub const SLICES: usize = 1500;

/// The ticks kept per run: 30,000 (two minutes at 250 Hz) of time, six readings and
/// commands, about 1.3 MB of the page.
pub const MAX_TICKS: usize = 30_000;

/// The longest stretch of samples a straight line may replace.
const MAX_SPAN: usize = 2000;

/// The states the animation needs.
const STATES: [&str; 3] = ["x1", "x3", "x5"];
/// The torques drawn as bars and bands.
const TORQUES: [&str; 2] = ["u_l", "u_r"];
/// A sampled trace's columns at each tick: its readings and its commands.
const TICKS: [&str; 5] = ["y1", "y2", "y3", "cmd_l", "cmd_r"];

/// A number as the page stores it: six decimals.
fn short(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn short_all(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    v.into_iter().map(short).collect()
}

/// The indices of the samples to keep so that, for every column `c`, the straight line
/// between consecutive kept samples passes within `tol[c]` of every sample between them
/// (a swinging door: each dropped sample narrows the slopes the line may take). The first and
/// the last sample are kept.
#[must_use]
pub fn keyframes(t: &[f64], cols: &[&[f64]], tol: &[f64]) -> Vec<usize> {
    let n = t.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let k = cols.len();
    let mut keep = vec![0];
    let (mut lo, mut hi) = (vec![0.0; k], vec![0.0; k]);
    let mut a = 0;
    while a < n - 1 {
        lo.fill(f64::NEG_INFINITY);
        hi.fill(f64::INFINITY);
        // The next sample always ends a segment; a later one does while every sample
        // between lies within the tolerance of the line to it.
        let mut end = a + 1;
        let mut j = a + 1;
        while j < n && j - a <= MAX_SPAN {
            let dt = t[j] - t[a];
            if dt <= 0.0 {
                // A repeated time: no line through both, the segment ends before it.
                break;
            }
            if (0..k).all(|c| {
                let s = (cols[c][j] - cols[c][a]) / dt;
                s >= lo[c] && s <= hi[c]
            }) {
                end = j;
            }
            let mut open = true;
            for c in 0..k {
                lo[c] = lo[c].max((cols[c][j] - tol[c] - cols[c][a]) / dt);
                hi[c] = hi[c].min((cols[c][j] + tol[c] - cols[c][a]) / dt);
                open &= lo[c] <= hi[c];
            }
            if !open {
                break;
            }
            j += 1;
        }
        keep.push(end);
        a = end;
    }
    keep
}

/// A column summarised over equal slices of the run: per slice its minimum, maximum and mean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Slices {
    /// The slices' minima.
    pub lo: Vec<f64>,
    /// The slices' maxima.
    pub hi: Vec<f64>,
    /// The slices' means.
    pub mean: Vec<f64>,
}

impl Slices {
    /// `v` at times `t` over `n` equal slices of [t0, t0 + n·width]; an empty slice repeats
    /// the one before it.
    #[must_use]
    pub fn new(t: &[f64], v: &[f64], t0: f64, width: f64, n: usize) -> Self {
        let mut lo = vec![f64::INFINITY; n];
        let mut hi = vec![f64::NEG_INFINITY; n];
        let mut sum = vec![0.0; n];
        let mut count = vec![0_usize; n];
        for (&ti, &vi) in t.iter().zip(v) {
            // Truncation is the slice's index; the clamp keeps the last sample in.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let i = (((ti - t0) / width).max(0.0) as usize).min(n - 1);
            lo[i] = lo[i].min(vi);
            hi[i] = hi[i].max(vi);
            sum[i] += vi;
            count[i] += 1;
        }
        let mut mean = vec![0.0; n];
        for i in 0..n {
            if count[i] == 0 {
                let (l, h, m) = if i > 0 {
                    (lo[i - 1], hi[i - 1], mean[i - 1])
                } else {
                    (0.0, 0.0, 0.0)
                };
                (lo[i], hi[i], mean[i]) = (l, h, m);
            } else {
                #[allow(clippy::cast_precision_loss)]
                let c = count[i] as f64;
                mean[i] = sum[i] / c;
            }
        }
        Slices {
            lo: short_all(lo),
            hi: short_all(hi),
            mean: short_all(mean),
        }
    }
}

/// How the page draws a controller: its legend name, colour and dashes (the figures' own,
/// [`controller_style`] and [`controller_label`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineStyle {
    /// The controller's name (`ismc`, …).
    pub controller: String,
    /// Its legend name.
    pub label: String,
    /// Its colour (`#rrggbb`, the figures' Okabe–Ito palette).
    pub color: String,
    /// Its dashes (drawn, gap) in px; empty for a solid line.
    pub dash: Vec<u32>,
}

impl LineStyle {
    /// The style of controller `name`.
    #[must_use]
    pub fn of(name: &str) -> Self {
        let (color, dash) = controller_style(name);
        LineStyle {
            controller: name.to_string(),
            label: controller_label(name).to_string(),
            color: format!("#{:02x}{:02x}{:02x}", color.0, color.1, color.2),
            dash: dash.map_or_else(Vec::new, |(on, off)| vec![on, off]),
        }
    }
}

/// One controller's run as the page draws it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunView {
    /// The controller and how it is drawn (flattened: `controller`, `label`, `color`, `dash`).
    #[serde(flatten)]
    pub style: LineStyle,
    /// The outcome as `indices.csv` gives it (`completed`, `fell at t = …`), or `unknown`.
    pub outcome: String,
    /// Where the run fell or diverged, if it did.
    pub fell_at: Option<f64>,
    /// The last time the trace holds a finite state.
    pub end: f64,
    /// The kept times of the states.
    pub t: Vec<f64>,
    /// x1, x3, x5 at those times, by name.
    pub states: BTreeMap<String, Vec<f64>>,
    /// The torques over the scenario's slices, by name (those the trace has).
    pub torques: BTreeMap<String, Slices>,
    /// The ticks' times, for a sampled run.
    pub ticks: Option<Vec<f64>>,
    /// The readings and commands at the ticks, by name.
    pub at_ticks: BTreeMap<String, Vec<f64>>,
    /// The commands' unit when it is not a torque (`V`, `rad/s`: the trace's `cmd_l[V]`);
    /// the page then draws them on panels of their own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_unit: Option<String>,
    /// What the page cannot draw, and why.
    pub notes: Vec<String>,
}

/// A scenario's runs as the page draws them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioView {
    /// The scenario's name (its folder's).
    pub name: String,
    /// The longest run's last time.
    pub t_end: f64,
    /// Where the torque slices start, and their width.
    pub slices: (f64, f64),
    /// The largest torque of any run (the bars' full scale).
    pub torque_max: f64,
    /// The wheel radius, the body's centre-of-mass distance from the axle and the track
    /// (Table 1's r, l, d) the drawing uses.
    pub robot: (f64, f64, f64),
    /// Whether `robot` is the scenario's own (else the paper's).
    pub robot_known: bool,
    /// The runs, in the controllers' order in the folder (none for a sweep's folder).
    pub runs: Vec<RunView>,
    /// The folder's sweep, if it has one.
    pub sweep: Option<SweepView>,
}

/// A sweep's share of runs that held, per controller, over its first key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepView {
    /// The first swept key (`None` for a Monte-Carlo sweep alone: one point).
    pub key: Option<String>,
    /// The intervals' confidence.
    pub confidence: f64,
    /// One panel per value of the other keys.
    pub panels: Vec<SweepPanel>,
}

/// The curves of one value of a sweep's other keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPanel {
    /// The other keys' values (`k = v, …`; empty for a sweep of one key).
    pub title: String,
    /// One curve per controller.
    pub curves: Vec<SweepCurve>,
}

/// One controller's share held over the first key, with its Clopper–Pearson interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepCurve {
    /// The controller and how it is drawn (flattened, as in [`RunView`]).
    #[serde(flatten)]
    pub style: LineStyle,
    /// The key's values, ascending.
    pub x: Vec<f64>,
    /// The runs at each value.
    pub runs: Vec<usize>,
    /// The runs that held.
    pub held: Vec<usize>,
    /// The interval's lower ends.
    pub lo: Vec<f64>,
    /// The interval's upper ends.
    pub hi: Vec<f64>,
}

impl ScenarioView {
    /// The view of `traces`, read from `dir` (named in errors).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the trace file for one without rows, or without x1, x3
    /// or x5; for a folder without traces.
    pub fn new(
        name: &str,
        dir: &Path,
        traces: &BTreeMap<String, Trace>,
        robot: Option<&Params>,
    ) -> Result<Self> {
        if traces.is_empty() {
            return Err(Error::input(
                dir.display().to_string(),
                "holds no trace_<controller>.csv",
            ));
        }
        let file = |c: &str| dir.join(format!("trace_{c}.csv")).display().to_string();
        // Each trace up to its first non-finite state (a divergence is drawn to there).
        let mut finite = BTreeMap::new();
        for (c, tr) in traces {
            let t = tr.column("t")?;
            for s in STATES {
                if !tr.columns.contains_key(s) {
                    return Err(Error::input(
                        file(c),
                        format!("has no column `{s}`, which the animation draws"),
                    ));
                }
            }
            let rows = (0..t.len())
                .take_while(|&i| {
                    t[i].is_finite() && STATES.iter().all(|s| tr.columns[*s][i].is_finite())
                })
                .count();
            if rows == 0 {
                return Err(Error::input(
                    file(c),
                    "has no row with a finite state to draw",
                ));
            }
            finite.insert(c.clone(), rows);
        }
        let t0 = traces
            .values()
            .map(|tr| tr.columns["t"][0])
            .fold(f64::INFINITY, f64::min);
        let t_end = traces
            .iter()
            .map(|(c, tr)| tr.columns["t"][finite[c] - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        #[allow(clippy::cast_precision_loss)]
        let width = ((t_end - t0) / SLICES as f64).max(1e-9);
        let mut torque_max: f64 = 0.0;
        let mut runs = Vec::new();
        for (c, tr) in traces {
            let rows = finite[c];
            let col = |n: &str| tr.column(n).ok().map(|v| &v[..rows.min(v.len())]);
            let t = &tr.columns["t"][..rows];
            let states: Vec<&[f64]> = STATES.iter().map(|s| col(s).unwrap_or(&[])).collect();
            let keep = keyframes(t, &states, &[STATE_TOLERANCE; 3]);
            let mut notes = Vec::new();
            let mut torques = BTreeMap::new();
            for u in TORQUES {
                match col(u) {
                    Some(v) => {
                        let m = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                        if m.is_finite() {
                            torque_max = torque_max.max(m);
                        }
                        torques.insert(u.to_string(), Slices::new(t, v, t0, width, SLICES));
                    }
                    None => notes.push(format!(
                        "{} has no column `{u}`: that torque is not drawn",
                        file(c)
                    )),
                }
            }
            let tick_cols: Vec<(&str, &[f64])> = TICKS
                .iter()
                .filter_map(|n| col(n).map(|v| (*n, v)))
                .collect();
            let (ticks, at_ticks) = if tick_cols.is_empty() {
                (None, BTreeMap::new())
            } else {
                let mut rows: Vec<usize> = (0..t.len())
                    .filter(|&i| i == 0 || tick_cols.iter().any(|(_, v)| v[i] != v[i - 1]))
                    .collect();
                if rows.len() > MAX_TICKS {
                    notes.push(format!(
                        "{}: the readings and commands are drawn for the first {} of {} ticks \
                         (to t = {} s), which keeps the page small",
                        file(c),
                        MAX_TICKS,
                        rows.len(),
                        t[rows[MAX_TICKS - 1]]
                    ));
                    rows.truncate(MAX_TICKS);
                }
                let at = tick_cols
                    .iter()
                    .map(|(n, v)| ((*n).to_string(), short_all(rows.iter().map(|&i| v[i]))))
                    .collect();
                (Some(short_all(rows.iter().map(|&i| t[i]))), at)
            };
            if rows < tr.columns["t"].len() {
                notes.push(format!(
                    "{}: the state is not finite after t = {}; drawn to there",
                    file(c),
                    t[rows - 1]
                ));
            }
            let fell_at = tr.fell_at().map(|_| t[rows - 1]);
            runs.push(RunView {
                style: LineStyle::of(c),
                outcome: tr.outcome.clone().unwrap_or_else(|| "unknown".to_string()),
                fell_at,
                end: t[rows - 1],
                t: short_all(keep.iter().map(|&i| t[i])),
                states: STATES
                    .iter()
                    .zip(&states)
                    .map(|(s, v)| ((*s).to_string(), short_all(keep.iter().map(|&i| v[i]))))
                    .collect(),
                torques,
                ticks,
                at_ticks,
                command_unit: tr.unit_of("cmd_l").map(str::to_string),
                notes,
            });
        }
        let p = robot.copied().unwrap_or_default();
        Ok(ScenarioView {
            name: name.to_string(),
            t_end,
            slices: (t0, width),
            torque_max: if torque_max > 0.0 { torque_max } else { 1.0 },
            robot: (p.r, p.l, p.d),
            robot_known: robot.is_some(),
            runs,
            sweep: None,
        })
    }

    /// A folder without runs (a sweep's), named `name`.
    #[must_use]
    pub fn empty(name: &str) -> Self {
        let p = Params::default();
        ScenarioView {
            name: name.to_string(),
            t_end: 1.0,
            slices: (0.0, 1.0),
            torque_max: 1.0,
            robot: (p.r, p.l, p.d),
            robot_known: false,
            runs: Vec::new(),
            sweep: None,
        }
    }
}

/// The page's data as JSON.
pub(super) fn page_json(title: &str, scenarios: &[ScenarioView]) -> String {
    #[derive(Serialize)]
    struct PageData<'a> {
        title: &'a str,
        generator: &'a str,
        scenarios: &'a [ScenarioView],
    }
    serde_json::to_string(&PageData {
        title,
        generator: concat!("twip ", env!("CARGO_PKG_VERSION")),
        scenarios,
    })
    // Plain data, finite numbers: serialising cannot fail.
    .unwrap_or_default()
}
