//! The part of a sweep one process runs: every N-th point from K ([`Shard`]), given as `K/N`
//! or read from an array job's environment (Slurm, Kubernetes, AWS Batch).

use crate::error::{Error, Result};

/// Which points of the sweep this process runs: every `count`-th from `index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K of K/N, 0 ≤ K < N.
    pub index: usize,
    /// N of K/N.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    #[must_use]
    pub fn all() -> Self {
        Shard { index: 0, count: 1 }
    }

    /// The shard of an array job, from the batch system's environment (`get` reads a
    /// variable), normalised to 0-based K of N:
    ///
    /// - Slurm: `SLURM_ARRAY_TASK_ID`, less `SLURM_ARRAY_TASK_MIN` (default 0) and divided by
    ///   `SLURM_ARRAY_TASK_STEP` (default 1); N from `SLURM_ARRAY_TASK_COUNT`, or else from
    ///   `SLURM_ARRAY_TASK_MAX`.
    /// - Kubernetes Indexed Jobs: `JOB_COMPLETION_INDEX` (already 0-based); N from `count`
    ///   (`--shard-count`) or `TWIP_SHARD_COUNT` (the Job's `completions`).
    /// - AWS Batch array jobs: `AWS_BATCH_JOB_ARRAY_INDEX` and `AWS_BATCH_JOB_ARRAY_SIZE`.
    ///
    /// Returns the shard and the scheduler it was read from.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--shard auto`) when none of the three is set, a variable is
    /// not a number, N is missing, or K is not below N.
    pub fn from_env(
        get: &dyn Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<(Self, &'static str)> {
        let bad = |why: String| Error::input("shard auto", why);
        let num = |name: &str| -> Result<Option<usize>> {
            match get(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    Error::input(
                        "shard auto",
                        format!("{name} = {v:?} is not a whole number"),
                    )
                }),
            }
        };
        let (index, count, source) = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if step == 0 {
                return Err(bad(
                    "SLURM_ARRAY_TASK_STEP = 0: an array's step is at least 1".into(),
                ));
            }
            let max = num("SLURM_ARRAY_TASK_MAX")?;
            if let Some(max) = max.filter(|&max| max < min) {
                return Err(bad(format!(
                    "SLURM_ARRAY_TASK_MAX = {max} is below SLURM_ARRAY_TASK_MIN = {min}"
                )));
            }
            if let Some(max) = max.filter(|&max| id > max) {
                return Err(bad(format!(
                    "SLURM_ARRAY_TASK_ID = {id} is above SLURM_ARRAY_TASK_MAX = {max}"
                )));
            }
            let n = match (num("SLURM_ARRAY_TASK_COUNT")?, max) {
                (Some(n), Some(max)) if n != (max - min) / step + 1 => {
                    return Err(bad(format!(
                        "SLURM_ARRAY_TASK_COUNT = {n} disagrees with SLURM_ARRAY_TASK_MIN = \
                         {min}, SLURM_ARRAY_TASK_MAX = {max}, SLURM_ARRAY_TASK_STEP = {step} \
                         ({} tasks); shard auto needs an array MIN-MAX:STEP (not a list \
                         of indices)",
                        (max - min) / step + 1
                    )));
                }
                (Some(n), _) => n,
                (None, Some(max)) => (max - min) / step + 1,
                _ => {
                    return Err(bad(
                        "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor \
                         SLURM_ARRAY_TASK_MAX is"
                            .into(),
                    ));
                }
            };
            if id < min || (id - min) % step != 0 {
                return Err(bad(format!(
                    "SLURM_ARRAY_TASK_ID = {id} is not on the array MIN = {min}, STEP = {step}"
                )));
            }
            ((id - min) / step, n, "Slurm")
        } else if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = match count {
                Some(n) => n,
                None => num("TWIP_SHARD_COUNT")?.ok_or_else(|| {
                    bad(
                        "JOB_COMPLETION_INDEX is set: give the number of completions with \
                         `shard_count` or TWIP_SHARD_COUNT"
                            .into(),
                    )
                })?,
            };
            (i, n, "Kubernetes")
        } else if let Some(i) = num("AWS_BATCH_JOB_ARRAY_INDEX")? {
            let n = num("AWS_BATCH_JOB_ARRAY_SIZE")?.ok_or_else(|| {
                bad("AWS_BATCH_JOB_ARRAY_INDEX is set but AWS_BATCH_JOB_ARRAY_SIZE is not".into())
            })?;
            (i, n, "AWS Batch")
        } else {
            return Err(bad(
                "no array-job index in the environment: set SLURM_ARRAY_TASK_ID (Slurm), \
                 JOB_COMPLETION_INDEX (Kubernetes) or AWS_BATCH_JOB_ARRAY_INDEX (AWS Batch), \
                 or give the shard as K/N"
                    .into(),
            ));
        };
        if count == 0 || index >= count {
            return Err(bad(format!(
                "{source} gives shard {index} of {count}: it must be below the count"
            )));
        }
        Ok((Shard { index, count }, source))
    }

    /// Parses `K/N`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless 0 ≤ K < N.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = || Error::input(format!("shard {spec}"), "expected K/N with 0 <= K < N");
        let (k, n) = spec.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Default for Shard {
    fn default() -> Self {
        Shard::all()
    }
}
