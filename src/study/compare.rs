//! The table `twip run` prints: every run's indices beside each other, one row per scenario,
//! controller and output. A run that diverged shows `diverged` instead of numbers.

use std::fmt::Write as _;

use crate::io::csv::index_rows;
use crate::study::batch::RunResult;

/// `v` to `width` with `prec` decimals, or `-` when there is no value.
fn cell(v: Option<f64>, width: usize, prec: usize) -> String {
    match v {
        Some(v) => format!("{v:>width$.prec$}"),
        None => format!("{:>width$}", "-"),
    }
}

/// The index table of a batch's results, as aligned text.
#[must_use]
pub fn index_table(results: &[RunResult]) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{:<14} {:<15} {:<6} {:>11} {:>11} {:>11} {:>11} {:>9} {:>9}  outcome",
        "scenario", "controller", "output", "ITSE", "ITAE", "ISE", "IAE", "t_s [s]", "|u|max"
    );
    for r in results {
        for row in index_rows(&r.scenario, r.controller, &r.summary) {
            let _ = writeln!(
                text,
                "{:<14} {:<15} {:<6} {} {} {} {} {} {}  {}",
                row.scenario,
                row.controller,
                row.output,
                cell(row.itse, 11, 5),
                cell(row.itae, 11, 5),
                cell(row.ise, 11, 5),
                cell(row.iae, 11, 5),
                cell(row.settling_time, 9, 3),
                cell(row.peak_torque, 9, 3),
                row.outcome
            );
        }
    }
    text
}
