//! The sweep's CSV files: `sweep.csv` (one row per run) and `sweep_summary.csv` (one row per
//! controller).

use std::path::Path;

use crate::error::Result;
use crate::io::csv::write_records;
use crate::plant::params::{PARAM_COUNT, PARAM_NAMES};
use crate::sim::indices::output::{PITCH, POSITION, YAW};
use crate::sim::outcome::Outcome;
use crate::study::sweep::rows::SweepRow;
use crate::study::sweep::spec::SweepSpec;
use crate::study::sweep::summary::{RowFacts, SweepSummary};

/// A column of `sweep.csv` after a row's prefix (its point, grid values, sample and factors):
/// the one list of them, which the writer ([`csv_record`]) and every reader (merge, verify,
/// `twip view`, Python's `twip.sweep`) go by. A new column is one entry here; the compiler
/// then asks for its cell in `SweepColumn::cell` and its kind in [`SweepColumn::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepColumn {
    /// The controller's name.
    Controller,
    /// The run's outcome (`completed`, `fell at t = … s`, `diverged (…)`).
    Outcome,
    /// Completed with every output settled.
    Holds,
    /// When the run ended \[s\] (a diverged run: at its divergence).
    TEnd,
    /// When it fell \[s\], empty when it did not.
    FallT,
    /// ITSE of x1, x3 and x5.
    ItseX1,
    /// ITSE of x3, the pitch.
    ItseX3,
    /// ITSE of x5, the yaw.
    ItseX5,
    /// ITAE of x1.
    ItaeX1,
    /// ITAE of x3.
    ItaeX3,
    /// ITAE of x5.
    ItaeX5,
    /// The latest output's settling time \[s\], empty when one never settles.
    SettlingTime,
    /// The peak wheel torque (or command).
    PeakTorque,
    /// The control effort.
    Effort,
    /// The chattering index.
    Chattering,
    /// The command's power share above 10 Hz, empty when it cannot be measured.
    HfShare,
}

/// What a column's cells hold, for a reader that types them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// Text (a name, an outcome).
    Text,
    /// `true` or `false`.
    Flag,
    /// A number, empty for none.
    Number,
}

impl SweepColumn {
    /// Every column, in the file's order.
    pub const ALL: [SweepColumn; 16] = [
        SweepColumn::Controller,
        SweepColumn::Outcome,
        SweepColumn::Holds,
        SweepColumn::TEnd,
        SweepColumn::FallT,
        SweepColumn::ItseX1,
        SweepColumn::ItseX3,
        SweepColumn::ItseX5,
        SweepColumn::ItaeX1,
        SweepColumn::ItaeX3,
        SweepColumn::ItaeX5,
        SweepColumn::SettlingTime,
        SweepColumn::PeakTorque,
        SweepColumn::Effort,
        SweepColumn::Chattering,
        SweepColumn::HfShare,
    ];

    /// Its name in the header.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SweepColumn::Controller => "controller",
            SweepColumn::Outcome => "outcome",
            SweepColumn::Holds => "holds",
            SweepColumn::TEnd => "t_end",
            SweepColumn::FallT => "fall_t",
            SweepColumn::ItseX1 => "itse_x1",
            SweepColumn::ItseX3 => "itse_x3",
            SweepColumn::ItseX5 => "itse_x5",
            SweepColumn::ItaeX1 => "itae_x1",
            SweepColumn::ItaeX3 => "itae_x3",
            SweepColumn::ItaeX5 => "itae_x5",
            SweepColumn::SettlingTime => "settling_time",
            SweepColumn::PeakTorque => "peak_torque",
            SweepColumn::Effort => "effort",
            SweepColumn::Chattering => "chattering",
            SweepColumn::HfShare => "hf_share",
        }
    }

    /// What its cells hold.
    #[must_use]
    pub fn kind(self) -> CellKind {
        match self {
            SweepColumn::Controller | SweepColumn::Outcome => CellKind::Text,
            SweepColumn::Holds => CellKind::Flag,
            _ => CellKind::Number,
        }
    }

    /// The column of a header name, if it is one of these.
    #[must_use]
    pub fn of_name(name: &str) -> Option<SweepColumn> {
        SweepColumn::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Its cell for `row` (numbers in shortest round-trip form, empty for none).
    fn cell(self, row: &SweepRow) -> String {
        let s = &row.summary;
        let number = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        match self {
            SweepColumn::Controller => row.controller.name().into(),
            SweepColumn::Outcome => s.outcome.to_string(),
            SweepColumn::Holds => row.holds().to_string(),
            // A diverged run ends at its divergence, one step after its last finite sample.
            SweepColumn::TEnd => match s.outcome {
                Outcome::NonFinite { t, .. } => t,
                _ => s.t_last,
            }
            .to_string(),
            SweepColumn::FallT => number(RowFacts::of(row).fall_t),
            SweepColumn::ItseX1 => s.outputs[POSITION].itse.to_string(),
            SweepColumn::ItseX3 => s.outputs[PITCH].itse.to_string(),
            SweepColumn::ItseX5 => s.outputs[YAW].itse.to_string(),
            SweepColumn::ItaeX1 => s.outputs[POSITION].itae.to_string(),
            SweepColumn::ItaeX3 => s.outputs[PITCH].itae.to_string(),
            SweepColumn::ItaeX5 => s.outputs[YAW].itae.to_string(),
            SweepColumn::SettlingTime => number(
                s.outputs
                    .iter()
                    .map(|e| e.settling_time)
                    .try_fold(0.0f64, |m, t| t.map(|t| m.max(t))),
            ),
            SweepColumn::PeakTorque => s.control.peak_torque.to_string(),
            SweepColumn::Effort => s.control.effort.to_string(),
            SweepColumn::Chattering => s.control.chattering.to_string(),
            SweepColumn::HfShare => number(s.control.hf_share),
        }
    }
}

/// Where each [`SweepColumn`] lies in a `sweep.csv` header: the one reading of its header.
#[derive(Debug, Clone)]
pub struct SweepHeader {
    /// The header's names.
    pub names: Vec<String>,
    at: [Option<usize>; SweepColumn::ALL.len()],
}

impl SweepHeader {
    /// The positions of `names`' sweep columns (a file of an older twip may lack some).
    #[must_use]
    pub fn of(names: Vec<String>) -> Self {
        let at = SweepColumn::ALL.map(|c| names.iter().position(|n| n == c.name()));
        SweepHeader { names, at }
    }

    /// The index of column `c`, if the header has it.
    #[must_use]
    pub fn get(&self, c: SweepColumn) -> Option<usize> {
        let i = SweepColumn::ALL.iter().position(|x| *x == c)?;
        self.at[i]
    }

    /// The index of column `c`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidInput`] naming `file` and the column it lacks.
    pub fn need(&self, c: SweepColumn, file: &Path) -> Result<usize> {
        self.get(c).ok_or_else(|| {
            crate::Error::input(
                file.display().to_string(),
                format!("has no `{}` column: not a sweep.csv", c.name()),
            )
        })
    }

    /// The index of a prefix column (`point`, `sample`), if the header has it.
    #[must_use]
    pub fn prefix(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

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
    h.extend(SweepColumn::ALL.iter().map(|c| c.name().to_string()));
    h
}

/// The cells a row begins with, before its controller: the point, the grid values and, for a
/// Monte-Carlo sample, its index, the factors of the perturbed parameters and those of the
/// perturbed keys.
pub(crate) fn prefix_cells(
    spec: &SweepSpec,
    point: usize,
    values: &[f64],
    sample: Option<(usize, &[f64; PARAM_COUNT])>,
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
    r.extend(SweepColumn::ALL.iter().map(|c| c.cell(row)));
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
