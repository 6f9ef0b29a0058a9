//! The sweep's CSV files: `sweep.csv` (one row per run) and `sweep_summary.csv` (one row per
//! controller).

use std::path::Path;

use crate::error::Result;
use crate::io::csv::write_records;
use crate::plant::params::PARAM_NAMES;
use crate::sim::outcome::Outcome;
use crate::study::sweep::rows::SweepRow;
use crate::study::sweep::spec::SweepSpec;
use crate::study::sweep::summary::{RowFacts, SweepSummary};

/// The header of the sweep CSV for a spec.
#[must_use]
pub fn csv_header(spec: &SweepSpec) -> Vec<String> {
    let mut h = vec!["point".to_string()];
    h.extend(spec.axes.iter().map(|a| a.key.clone()));
    if let Some(mc) = &spec.monte_carlo {
        h.push("sample".into());
        h.extend(
            PARAM_NAMES
                .iter()
                .zip(mc.parameters.as_array())
                .filter(|(_, on)| *on)
                .map(|(n, _)| format!("factor_{n}")),
        );
        h.extend(spec.perturb_keys.iter().map(|k| format!("factor_{k}")));
    }
    for c in [
        "controller",
        "outcome",
        "holds",
        "t_end",
        "fall_t",
        "itse_x1",
        "itse_x3",
        "itse_x5",
        "itae_x1",
        "itae_x3",
        "itae_x5",
        "settling_time",
        "peak_torque",
        "effort",
        "chattering",
        "hf_share",
    ] {
        h.push(c.to_string());
    }
    h
}

/// The cells a row begins with, before its controller: the point, the grid values and, for a
/// Monte-Carlo sample, its index, the factors of the perturbed parameters and those of the
/// perturbed keys.
pub(crate) fn prefix_cells(
    spec: &SweepSpec,
    point: usize,
    values: &[f64],
    sample: Option<(usize, &[f64; 11])>,
    key_factors: &[f64],
) -> Vec<String> {
    let mut r = vec![point.to_string()];
    r.extend(values.iter().map(|v| v.to_string()));
    if let (Some(mc), Some((sample, f))) = (&spec.monte_carlo, sample) {
        r.push(sample.to_string());
        r.extend(
            f.iter()
                .zip(mc.parameters.as_array())
                .filter(|(_, on)| *on)
                .map(|(v, _)| v.to_string()),
        );
        r.extend(key_factors.iter().map(|v| v.to_string()));
    }
    r
}

/// One CSV record for a row (numbers in shortest round-trip form).
#[must_use]
pub fn csv_record(spec: &SweepSpec, row: &SweepRow) -> Vec<String> {
    let sample = row.sample.as_ref().map(|(i, f)| (*i, f));
    let mut r = prefix_cells(spec, row.point, &row.values, sample, &row.key_factors);
    let s = &row.summary;
    let settle = s
        .outputs
        .iter()
        .map(|e| e.settling_time)
        .try_fold(0.0f64, |m, t| t.map(|t| m.max(t)));
    r.push(row.controller.name().into());
    r.push(s.outcome.to_string());
    r.push(row.holds().to_string());
    // A diverged run ends at its divergence, one step after its last finite sample.
    let t_end = match s.outcome {
        Outcome::NonFinite { t, .. } => t,
        _ => s.t_last,
    };
    r.push(t_end.to_string());
    r.push(
        RowFacts::of(row)
            .fall_t
            .map_or(String::new(), |t| t.to_string()),
    );
    r.extend(s.outputs.iter().map(|e| e.itse.to_string()));
    r.extend(s.outputs.iter().map(|e| e.itae.to_string()));
    r.push(settle.map_or(String::new(), |t| t.to_string()));
    r.push(s.control.peak_torque.to_string());
    r.push(s.control.effort.to_string());
    r.push(s.control.chattering.to_string());
    r.push(s.control.hf_share.map_or(String::new(), |v| v.to_string()));
    r
}

/// Writes rows of a sweep to `path` as CSV (atomically).
///
/// # Errors
/// [`crate::Error::Io`] / [`crate::Error::Csv`].
pub fn write_csv(path: &Path, spec: &SweepSpec, rows: &[SweepRow]) -> Result<()> {
    write_records(
        path,
        &csv_header(spec),
        rows.iter().map(|r| csv_record(spec, r)),
    )
}

/// The header of `sweep_summary.csv`.
pub const SUMMARY_COLUMNS: [&str; 14] = [
    "controller",
    "runs",
    "held",
    "share_held",
    "ci_low",
    "ci_high",
    "confidence",
    "fell",
    "diverged",
    "worst_point",
    "worst_sample",
    "worst_itae_sum",
    "earliest_fall_point",
    "earliest_fall_t",
];

/// Writes the per-controller summaries to `path` as CSV ([`SUMMARY_COLUMNS`]); `samples` is
/// the Monte-Carlo sample count, which turns a point into its sample index (`worst_sample`).
///
/// # Errors
/// [`crate::Error::Io`] / [`crate::Error::Csv`].
pub fn write_summary_csv(
    path: &Path,
    summaries: &[SweepSummary],
    samples: Option<usize>,
) -> Result<()> {
    let header: Vec<String> = SUMMARY_COLUMNS.iter().map(|s| s.to_string()).collect();
    let opt = |v: Option<String>| v.unwrap_or_default();
    let records = summaries.iter().map(|s| {
        vec![
            s.controller.name().to_string(),
            s.runs.to_string(),
            s.held.to_string(),
            s.share_held.to_string(),
            s.interval.0.to_string(),
            s.interval.1.to_string(),
            s.confidence.to_string(),
            s.fell.to_string(),
            s.diverged.to_string(),
            opt(s.worst.map(|(p, _)| p.to_string())),
            opt(s
                .worst
                .and_then(|(p, _)| samples.map(|n| (p % n).to_string()))),
            opt(s.worst.map(|(_, v)| v.to_string())),
            opt(s.earliest_fall.map(|(p, _)| p.to_string())),
            opt(s.earliest_fall.map(|(_, t)| t.to_string())),
        ]
    });
    write_records(path, &header, records)
}
