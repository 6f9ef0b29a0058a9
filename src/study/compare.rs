//! The table `twip run` prints: the controllers side by side, one row per scenario and
//! controller — ITSE and ITAE of x1, x3, x5, the reaching time of the sliding variable, the
//! slowest settling time, peak torque, effort, and the two chattering measures. A run that
//! diverged shows `-` instead of numbers.

use std::fmt::Write as _;

use crate::sim::indices::output::{PITCH, POSITION, YAW};
use crate::sim::outcome::Outcome;
use crate::study::batch::RunResult;

/// `v` to `width` with `prec` decimals, or `-` when there is no value.
fn cell(v: Option<f64>, width: usize, prec: usize) -> String {
    match v {
        Some(v) => format!("{v:>width$.prec$}"),
        None => format!("{:>width$}", "-"),
    }
}

/// The comparison table of a batch's results, as aligned text.
#[must_use]
pub fn index_table(results: &[RunResult]) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{:<12} {:<16} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>10} {:>9} {:>6}  outcome",
        "scenario",
        "controller",
        "ITSE x1",
        "ITSE x3",
        "ITSE x5",
        "ITAE x1",
        "ITAE x3",
        "ITAE x5",
        "reach[s]",
        "settle[s]",
        "|u|max",
        "effort",
        "TV[N·m/s]",
        "HF>10",
    );
    for r in results {
        let s = &r.summary;
        let shown = !matches!(s.outcome, Outcome::NonFinite { .. });
        let v = |x: f64| shown.then_some(x);
        let settle = s
            .outputs
            .iter()
            .map(|e| e.settling_time)
            .try_fold(0.0f64, |m, t| t.map(|t| m.max(t)))
            .filter(|_| shown);
        let reach = if r.controller.is_sliding() {
            s.reaching_time.filter(|_| shown)
        } else {
            None
        };
        let _ = writeln!(
            text,
            "{:<12} {:<16} {} {} {} {} {} {} {} {} {} {} {} {}  {}",
            r.scenario,
            r.controller.name(),
            cell(v(s.outputs[POSITION].itse), 9, 5),
            cell(v(s.outputs[PITCH].itse), 9, 5),
            cell(v(s.outputs[YAW].itse), 9, 5),
            cell(v(s.outputs[POSITION].itae), 9, 4),
            cell(v(s.outputs[PITCH].itae), 9, 4),
            cell(v(s.outputs[YAW].itae), 9, 4),
            cell(reach, 8, 3),
            cell(settle, 9, 3),
            cell(v(s.control.peak_torque), 8, 3),
            cell(v(s.control.effort), 10, 2),
            cell(v(s.control.chattering), 9, 1),
            cell(s.control.hf_share.filter(|_| shown), 6, 3),
            s.outcome
        );
    }
    text
}
