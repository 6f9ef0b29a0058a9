//! What a sweep runs: grid axes, Monte-Carlo sampling, the shard, the controllers; each
//! parsed from the command line's words.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal, Uniform};

use crate::control::controller::ControllerFactory;
use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::params::ParamMask;
use crate::study::sweep::runner::MAX_RUNS;

/// One swept key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted key path, e.g. `variation.scale`.
    pub key: String,
    /// The values, in order.
    pub values: Vec<f64>,
}

/// The most values one axis may have (and the most runs of a whole grid): the cap on a
/// sweep's runs, [`MAX_RUNS`].
#[allow(clippy::cast_possible_truncation)] // 10⁸ fits
pub const MAX_AXIS_VALUES: u64 = MAX_RUNS as u64;

/// An axis as written, before its values are built: a range knows its count without them.
#[derive(Debug, Clone, PartialEq)]
enum AxisWords {
    /// START:STOP:N.
    Range(f64, f64, u64),
    /// V1,V2,….
    List(Vec<f64>),
}

impl AxisWords {
    fn count(&self) -> u64 {
        match self {
            AxisWords::Range(_, _, n) => *n,
            AxisWords::List(v) => v.len() as u64,
        }
    }
}

/// `KEY=START:STOP:N` or `KEY=V1,V2,…` split into the key and its words; N is checked to be a
/// positive integer within [`MAX_AXIS_VALUES`], and nothing is built yet.
fn axis_words(spec: &str) -> Result<(String, AxisWords)> {
    let bad = |why: &str| Error::input(format!("--set {spec}"), why.to_string());
    let (key, rest) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected KEY=START:STOP:N or KEY=V1,V2,…"))?;
    let key = key.trim().to_string();
    if key.is_empty() {
        return Err(bad("the key is empty"));
    }
    let num = |s: &str| -> Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| bad(&format!("`{s}` is not a number")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(&format!("`{s}` is not finite")))
        }
    };
    let words = if rest.contains(':') {
        let parts: Vec<&str> = rest.split(':').collect();
        let [a, b, n] = parts[..] else {
            return Err(bad("a range is START:STOP:N"));
        };
        let (a, b) = (num(a)?, num(b)?);
        let n = n
            .trim()
            .parse::<u64>()
            .ok()
            .filter(|&n| (1..=MAX_AXIS_VALUES).contains(&n))
            .ok_or_else(|| {
                bad(&format!(
                    "N = `{}`: N must be a positive integer at most {MAX_AXIS_VALUES}",
                    n.trim()
                ))
            })?;
        AxisWords::Range(a, b, n)
    } else {
        AxisWords::List(rest.split(',').map(num).collect::<Result<Vec<_>>>()?)
    };
    Ok((key, words))
}

impl Axis {
    /// Parses `KEY=START:STOP:N` (N values from START to STOP, both included) or
    /// `KEY=V1,V2,…`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the malformed part; N must be a positive integer at most
    /// [`MAX_AXIS_VALUES`], checked before any value is built.
    pub fn parse(spec: &str) -> Result<Self> {
        let (key, words) = axis_words(spec)?;
        Ok(Axis::build(key, words))
    }

    fn build(key: String, words: AxisWords) -> Self {
        let values = match words {
            AxisWords::Range(a, _, 1) => vec![a],
            AxisWords::Range(a, b, n) => (0..n)
                .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                .collect(),
            AxisWords::List(v) => v,
        };
        Axis { key, values }
    }

    /// Parses every `--set` of a grid. Each axis's count, the count of the whole grid (times
    /// `samples` Monte-Carlo samples) and the runs (times `controllers`) are checked before
    /// any list of values is built, and a key given twice is refused.
    ///
    /// # Errors
    /// As [`Axis::parse`]; [`Error::InvalidInput`] (`--set`) for a key given twice or a grid
    /// over [`MAX_AXIS_VALUES`] points or runs, with its count and the cap.
    pub fn parse_all(specs: &[String], samples: usize, controllers: usize) -> Result<Vec<Axis>> {
        let words: Vec<(String, AxisWords)> =
            specs.iter().map(|s| axis_words(s)).collect::<Result<_>>()?;
        let keys: Vec<&str> = words.iter().map(|(k, _)| k.as_str()).collect();
        if let Some(key) = first_duplicate(&keys) {
            return Err(Error::input(
                format!("--set {key}"),
                format!(
                    "the key `{key}` is given twice; a key is one axis (give its values in one \
                     --set {key}=V1,V2,…)"
                ),
            ));
        }
        let counts: Vec<u64> = words.iter().map(|(_, w)| w.count()).collect();
        let runs = counts
            .iter()
            .chain([&(samples.max(1) as u64), &(controllers.max(1) as u64)])
            .try_fold(1u128, |n, &c| n.checked_mul(u128::from(c)));
        if runs.is_none_or(|r| r > u128::from(MAX_AXIS_VALUES)) {
            let product: Vec<String> = counts.iter().map(u64::to_string).collect();
            // Name what makes the sweep large: the samples when there is no grid.
            let (flag, grid) = if product.is_empty() {
                ("--monte-carlo (monte_carlo)", "1 point".to_string())
            } else {
                ("--set", format!("{} values", product.join(" × ")))
            };
            return Err(Error::input(
                flag,
                format!(
                    "the grid is {} × {} sample(s) × {} controller(s) = {} runs, more than the \
                     cap of {MAX_AXIS_VALUES} runs one sweep may make",
                    grid,
                    samples.max(1),
                    controllers.max(1),
                    runs.map_or("more than 2^128".into(), |r| r.to_string()),
                ),
            ));
        }
        Ok(words
            .into_iter()
            .map(|(key, w)| Axis::build(key, w))
            .collect())
    }
}

/// The distribution of a Monte-Carlo factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spread {
    /// factor = 1 + w·U(−1, 1), 0 < w < 1.
    Uniform(f64),
    /// factor = 1 + σ·N(0, 1), 0 < σ ≤ 0.3, redrawn while the factor is below 0.05.
    Normal(f64),
}

impl Spread {
    /// Parses `uniform:W` or `normal:SIGMA`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for another form or a width out of range.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| Error::input(format!("--spread {spec}"), why.to_string());
        let (kind, w) = spec
            .split_once(':')
            .ok_or_else(|| bad("expected uniform:W or normal:SIGMA"))?;
        let w: f64 = w
            .trim()
            .parse()
            .map_err(|_| bad("the width is not a number"))?;
        match kind.trim() {
            "uniform" if w > 0.0 && w < 1.0 => Ok(Spread::Uniform(w)),
            "normal" if w > 0.0 && w <= 0.3 => Ok(Spread::Normal(w)),
            "uniform" => Err(bad("W must lie in (0, 1)")),
            "normal" => Err(bad("SIGMA must lie in (0, 0.3]")),
            _ => Err(bad("the distribution is uniform or normal")),
        }
    }
}

/// Monte-Carlo sampling of the plant parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarlo {
    /// The number of samples.
    pub samples: usize,
    /// The factor distribution.
    pub spread: Spread,
    /// The base seed.
    pub seed: u64,
    /// Which parameters are perturbed; default all but g.
    pub parameters: ParamMask,
}

/// A mix of the seed and the sample index (SplitMix64), so each sample has its own stream.
fn sample_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl MonteCarlo {
    /// The factors of sample `index` for `n` scenario keys (`--perturb` with key paths),
    /// from a stream of their own (so the parameters' factors do not depend on them).
    ///
    /// # Errors
    /// As [`MonteCarlo::factors`].
    pub fn key_factors(&self, index: usize, n: usize) -> Result<Vec<f64>> {
        if n == 0 {
            return Ok(Vec::new());
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sample_seed(
            self.seed ^ 0x6b65_7973_5f73_616c, // "keys_sal": another stream of the same seed
            index,
        ));
        let mut f = vec![1.0; n];
        match self.spread {
            Spread::Uniform(w) => {
                let d = Uniform::new_inclusive(-1.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("uniform distribution: {e}")))?;
                for fi in &mut f {
                    *fi = 1.0 + w * d.sample(&mut rng);
                }
            }
            Spread::Normal(s) => {
                let d = Normal::new(0.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("normal distribution: {e}")))?;
                for fi in &mut f {
                    *fi = loop {
                        let v = 1.0 + s * d.sample(&mut rng);
                        if v >= 0.05 {
                            break v;
                        }
                    };
                }
            }
        }
        Ok(f)
    }

    /// The factors of sample `index` (1 for parameters not perturbed).
    ///
    /// # Errors
    /// [`Error::Numerical`] if the distribution cannot be built (not for parsed spreads).
    pub fn factors(&self, index: usize) -> Result<[f64; 11]> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sample_seed(self.seed, index));
        let mut f = [1.0; 11];
        match self.spread {
            Spread::Uniform(w) => {
                let d = Uniform::new_inclusive(-1.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("uniform distribution: {e}")))?;
                for (fi, on) in f.iter_mut().zip(self.parameters.as_array()) {
                    if on {
                        *fi = 1.0 + w * d.sample(&mut rng);
                    }
                }
            }
            Spread::Normal(s) => {
                let d = Normal::new(0.0, 1.0)
                    .map_err(|e| Error::Numerical(format!("normal distribution: {e}")))?;
                for (fi, on) in f.iter_mut().zip(self.parameters.as_array()) {
                    if on {
                        *fi = loop {
                            let v = 1.0 + s * d.sample(&mut rng);
                            if v >= 0.05 {
                                break v;
                            }
                        };
                    }
                }
            }
        }
        Ok(f)
    }
}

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
        let bad = |why: String| Error::input("--shard auto", why);
        let num = |name: &str| -> Result<Option<usize>> {
            match get(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    Error::input(
                        "--shard auto",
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
                         ({} tasks); --shard auto needs an array MIN-MAX:STEP (not a list \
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
                         --shard-count N or TWIP_SHARD_COUNT"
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
                 or give --shard K/N"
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
        let bad = || Error::input(format!("--shard {spec}"), "expected K/N with 0 <= K < N");
        let (k, n) = spec.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The grid axes (their Cartesian product); empty for one grid point.
    pub axes: Vec<Axis>,
    /// Monte-Carlo samples at each grid point.
    pub monte_carlo: Option<MonteCarlo>,
    /// The part of the sweep to run.
    pub shard: Shard,
    /// The controllers to run; `None` for the scenario's own list.
    pub controllers: Option<Vec<ControllerKind>>,
    /// Scenario keys (paths) that each Monte-Carlo sample multiplies by a factor of its own
    /// (`--perturb` with key paths, e.g. `sensor.noise[1]`); empty for none.
    pub perturb_keys: Vec<String>,
    /// Laws of your own, run beside the built-in ones at every point (from Rust code).
    pub custom: Vec<CustomLaw>,
}

/// A sweep in the words of `twip sweep`'s flags (and of Python's `twip.sweep`): what
/// [`SweepSpec::from_flags`] turns into a spec.
#[derive(Debug, Clone, Default)]
pub struct SweepFlags {
    /// `--set KEY=VALUES`, each an axis.
    pub axes: Vec<String>,
    /// `--monte-carlo N`: samples at each grid point.
    pub samples: Option<usize>,
    /// `--spread`: `uniform:W` or `normal:SIGMA` (`uniform:0.1` when `None`).
    pub spread: Option<String>,
    /// `--seed`: the base seed of the samples.
    pub seed: u64,
    /// `--perturb`: Table 1 names and key paths (`None`: every parameter but g).
    pub perturb: Option<Vec<String>>,
    /// `--controllers` (`None`: the scenario's).
    pub controllers: Option<Vec<ControllerKind>>,
    /// The part of the sweep to run.
    pub shard: Shard,
}

impl Default for Shard {
    fn default() -> Self {
        Shard::all()
    }
}

impl SweepSpec {
    /// The spec the flags describe, for a scenario running `scenario_controllers` by default.
    /// Names in `perturb` select Table 1 parameters; entries with a `.` or `[` are scenario
    /// key paths, perturbed as keys.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the flag: a bad axis, spread or parameter name, or
    /// `perturb` without Monte-Carlo samples.
    pub fn from_flags(flags: &SweepFlags, scenario_controllers: usize) -> Result<SweepSpec> {
        let (keys, names): (Vec<String>, Vec<String>) = flags
            .perturb
            .clone()
            .unwrap_or_default()
            .into_iter()
            .partition(|n| n.contains('.') || n.contains('['));
        let parameters = match (&flags.perturb, names.is_empty()) {
            (None, _) => ParamMask::all_but_g(),
            (Some(_), true) => ParamMask::NONE,
            (Some(_), false) => ParamMask::from_names(&names).map_err(|e| match e {
                Error::InvalidInput { why, .. } => Error::input("--perturb", why),
                other => other,
            })?,
        };
        if flags.perturb.is_some() && flags.samples.is_none() {
            return Err(Error::input(
                "--perturb",
                "perturbs Monte-Carlo samples, and there are none: add --monte-carlo N or \
                 --certify EPS,DELTA",
            ));
        }
        let n_controllers = flags
            .controllers
            .as_ref()
            .map_or(scenario_controllers, Vec::len);
        let spread = Spread::parse(flags.spread.as_deref().unwrap_or("uniform:0.1"))?;
        Ok(SweepSpec {
            axes: Axis::parse_all(&flags.axes, flags.samples.unwrap_or(1), n_controllers)?,
            monte_carlo: flags.samples.map(|samples| MonteCarlo {
                samples,
                spread,
                seed: flags.seed,
                parameters,
            }),
            shard: flags.shard,
            controllers: flags.controllers.clone(),
            perturb_keys: keys,
            custom: Vec::new(),
        })
    }
}

/// Keys whose values must be whole numbers of dt or integers: a Monte-Carlo factor would move
/// them off that grid, so they cannot be perturbed (sweep them with `--set`).
pub const UNPERTURBABLE_KEYS: [&str; 5] = [
    "sampling.period",
    "sampling.delay",
    "simulation.t_end",
    "simulation.max_steps",
    "sensor.seed",
];

/// The first entry of `items` that comes twice, if any.
fn first_duplicate<T: PartialEq>(items: &[T]) -> Option<&T> {
    items
        .iter()
        .enumerate()
        .find(|(i, x)| items[..*i].contains(x))
        .map(|(_, x)| x)
}

impl SweepSpec {
    /// Checks what would be counted twice or ignored: a controller listed twice (every point
    /// would run it twice and the intervals count twice the runs), an axis key given twice
    /// (the later values would silently win), a perturbed key given twice or one that cannot
    /// be perturbed ([`UNPERTURBABLE_KEYS`]), and perturbed keys without Monte-Carlo sampling.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the flag and the duplicate.
    pub fn check(&self) -> Result<()> {
        if let Some(k) = self.controllers.as_deref().and_then(first_duplicate) {
            return Err(Error::input(
                "--controllers",
                format!(
                    "`{}` is listed twice: every point would run it twice and count twice \
                     the runs",
                    k.name()
                ),
            ));
        }
        let custom: Vec<&str> = self.custom.iter().map(|c| c.name).collect();
        if let Some(n) = first_duplicate(&custom) {
            return Err(Error::input("custom law", format!("`{n}` is given twice")));
        }
        let keys: Vec<&str> = self.axes.iter().map(|a| a.key.as_str()).collect();
        if let Some(k) = first_duplicate(&keys) {
            return Err(Error::input(
                format!("--set {k}"),
                format!("the key `{k}` is given twice; a key is one axis"),
            ));
        }
        if let Some(k) = first_duplicate(&self.perturb_keys) {
            return Err(Error::input(
                format!("--perturb {k}"),
                format!("the key `{k}` is given twice"),
            ));
        }
        if let Some(k) = self
            .perturb_keys
            .iter()
            .find(|k| UNPERTURBABLE_KEYS.contains(&k.as_str()))
        {
            return Err(Error::input(
                format!("--perturb {k}"),
                format!(
                    "`{k}` cannot be perturbed: its values must be whole numbers (of dt, or \
                     integers), and a factor would move them off that grid; sweep it with \
                     --set {k}=V1,V2,… instead"
                ),
            ));
        }
        if !self.perturb_keys.is_empty() && self.monte_carlo.is_none() {
            return Err(Error::input(
                "--perturb",
                "key paths are perturbed by Monte-Carlo samples: add --monte-carlo N",
            ));
        }
        Ok(())
    }
}

/// A user's controller in a sweep: its name (for the rows) and how to make a fresh one for
/// each run.
#[derive(Clone)]
pub struct CustomLaw {
    /// The name in the rows and summaries.
    pub name: &'static str,
    /// Makes the controller of one run.
    pub make: std::sync::Arc<ControllerFactory>,
}

impl std::fmt::Debug for CustomLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CustomLaw")
            .field("name", &self.name)
            .finish()
    }
}
