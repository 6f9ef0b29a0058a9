//! Sweeps: many runs of one scenario over a grid of values and/or Monte-Carlo samples of the
//! plant parameters, in parallel on all cores, and the bisection for the value at which a
//! controller stops holding.
//!
//! A point overrides scenario keys by their dotted path (`variation.scale`, `design.delta`,
//! `plant.m_b`, …) in the scenario's TOML, so every value passes the same validation as a file.
//! A Monte-Carlo sample multiplies each chosen plant parameter (of the simulated plant only:
//! the design stays nominal) by 1 + spread·U(−1, 1) or 1 + spread·N(0, 1), with a generator
//! seeded from (seed, sample index): any sample can be rerun alone. A run *holds* when it
//! completes and every output settles (2 % band) within the horizon.
//!
//! - [`spec`]: what to sweep, parsed from the command line's words;
//! - keys overridden by path: [`with_overrides`] (from the scenario layer);
//! - [`runner`]: the parallel runs;
//! - [`summary`]: the per-controller summary;
//! - [`rows`]: what a shard's row must be for a merge to take it;
//! - [`limit`]: the bisection for the edge of holding;
//! - [`table`]: the CSV files;
//! - [`confidence`]: Clopper–Pearson intervals and the Chernoff–Hoeffding sample count;
//! - [`job`]: a whole `twip sweep` request, run and written with its manifest;
//! - [`mod@merge`]: shards put back together.

pub mod confidence;
pub mod draw;
pub mod job;
pub mod limit;
pub mod merge;
pub mod rows;
pub mod runner;
pub mod shard;
pub mod spec;
pub mod summary;
pub mod table;
pub mod verify;

pub use crate::study::scenario::overrides::with_overrides;
pub use confidence::{chernoff_samples, clopper_pearson};
pub use draw::{MonteCarlo, Spread};
pub use job::{Manifest, SweepJob, SweepReport, run_job};
pub use limit::{
    DEFAULT_PROBES, Limit, LimitFinding, LimitSpec, LimitStop, MAX_ROUNDS, find_limit,
};
pub use merge::{Verify, merge, merge_verified, spec_of};
pub use rows::{Criterion, SweepRow, holds};
pub use runner::{checked_point_count, point_count, run_points, run_sweep, run_sweep_each};
pub use shard::Shard;
pub use spec::{
    Axis, CustomLaw, MAX_AXIS_VALUES, MAX_RUNS, SweepFlags, SweepSpec, UNPERTURBABLE_KEYS,
};
pub use summary::{DEFAULT_CONFIDENCE, RowFacts, SummaryAcc, SweepSummary, summarize};
pub use table::{
    CellKind, SUMMARY_COLUMNS, SweepColumn, SweepHeader, csv_header, csv_record, write_csv,
    write_summary_csv,
};
