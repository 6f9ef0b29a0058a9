//! What a sweep runs: grid axes, Monte-Carlo sampling, the shard, the controllers; each
//! parsed from the command line's words.

use crate::control::controller::ControllerFactory;
use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::params::ParamMask;
use crate::study::sweep::draw::{MonteCarlo, Spread};
use crate::study::sweep::shard::Shard;

/// The most runs one sweep may make (points × controllers, all shards): 10⁸, some 12 days of
/// computing for 50 s scenarios on one core. A larger request is refused before anything is
/// allocated.
pub const MAX_RUNS: u128 = 100_000_000;

/// The grid values of grid point `g` (the last axis varies fastest).
pub(crate) fn grid_values(spec: &SweepSpec, g: usize) -> Vec<f64> {
    let mut rem = g;
    let mut values = vec![0.0; spec.axes.len()];
    for (i, axis) in spec.axes.iter().enumerate().rev() {
        let n = axis.values.len();
        values[i] = axis.values[rem % n];
        rem /= n;
    }
    values
}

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
    let bad = |why: &str| Error::input(format!("set {spec}"), why.to_string());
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
    /// any list of values is built (a key given twice is [`SweepSpec::check`]'s to refuse).
    ///
    /// # Errors
    /// As [`Axis::parse`]; [`Error::InvalidInput`] (`--set`) for a grid
    /// over [`MAX_AXIS_VALUES`] points or runs, with its count and the cap.
    pub fn parse_all(specs: &[String], samples: usize, controllers: usize) -> Result<Vec<Axis>> {
        let words: Vec<(String, AxisWords)> =
            specs.iter().map(|s| axis_words(s)).collect::<Result<_>>()?;
        let counts: Vec<u64> = words.iter().map(|(_, w)| w.count()).collect();
        let runs = counts
            .iter()
            .chain([&(samples.max(1) as u64), &(controllers.max(1) as u64)])
            .try_fold(1u128, |n, &c| n.checked_mul(u128::from(c)));
        if runs.is_none_or(|r| r > u128::from(MAX_AXIS_VALUES)) {
            let product: Vec<String> = counts.iter().map(u64::to_string).collect();
            // Name what makes the sweep large: the samples when there is no grid.
            let (flag, grid) = if product.is_empty() {
                ("monte_carlo", "1 point".to_string())
            } else {
                ("set", format!("{} values", product.join(" × ")))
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
                Error::InvalidInput { why, .. } => Error::input("perturb", why),
                other => other,
            })?,
        };
        if flags.perturb.is_some() && flags.samples.is_none() {
            return Err(Error::input(
                "perturb",
                "perturbs Monte-Carlo samples, and there are none: add samples (`monte_carlo`) or \
                 a certificate (`certify`)",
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

impl Default for SweepSpec {
    /// One grid point, no Monte-Carlo samples, the whole sweep, the scenario's controllers.
    fn default() -> Self {
        SweepSpec {
            axes: Vec::new(),
            monte_carlo: None,
            shard: Shard::all(),
            controllers: None,
            perturb_keys: Vec::new(),
            custom: Vec::new(),
        }
    }
}

impl SweepSpec {
    /// A grid over `axes` (their Cartesian product), the scenario's controllers.
    #[must_use]
    pub fn grid(axes: Vec<Axis>) -> Self {
        SweepSpec {
            axes,
            ..SweepSpec::default()
        }
    }

    /// A Monte-Carlo set: `samples` draws of every Table 1 parameter but g from `spread`,
    /// from `seed`, at one grid point.
    #[must_use]
    pub fn monte_carlo(samples: usize, spread: Spread, seed: u64) -> Self {
        SweepSpec::default().with_monte_carlo(MonteCarlo {
            samples,
            spread,
            seed,
            parameters: ParamMask::all_but_g(),
        })
    }

    /// The spec with these grid axes.
    #[must_use]
    pub fn with_axes(self, axes: Vec<Axis>) -> Self {
        SweepSpec { axes, ..self }
    }

    /// The spec with these Monte-Carlo samples at each grid point.
    #[must_use]
    pub fn with_monte_carlo(self, monte_carlo: MonteCarlo) -> Self {
        SweepSpec {
            monte_carlo: Some(monte_carlo),
            ..self
        }
    }

    /// The spec running these controllers (not the scenario's list).
    #[must_use]
    pub fn with_controllers(self, controllers: Vec<ControllerKind>) -> Self {
        SweepSpec {
            controllers: Some(controllers),
            ..self
        }
    }

    /// The spec's part `shard` of the sweep.
    #[must_use]
    pub fn with_shard(self, shard: Shard) -> Self {
        SweepSpec { shard, ..self }
    }

    /// The spec with each Monte-Carlo sample also scaling these scenario keys.
    #[must_use]
    pub fn with_perturb_keys(self, perturb_keys: Vec<String>) -> Self {
        SweepSpec {
            perturb_keys,
            ..self
        }
    }

    /// The spec running these laws of your own beside the built-in ones.
    #[must_use]
    pub fn with_custom(self, custom: Vec<CustomLaw>) -> Self {
        SweepSpec { custom, ..self }
    }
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
                "controllers",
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
                format!("set {k}"),
                format!(
                    "the key `{k}` is given twice; a key is one axis (give its values in one \
                     a grid of it, `set` {k}=V1,V2,…)"
                ),
            ));
        }
        if let Some(k) = first_duplicate(&self.perturb_keys) {
            return Err(Error::input(
                format!("perturb {k}"),
                format!("the key `{k}` is given twice"),
            ));
        }
        if let Some(k) = self
            .perturb_keys
            .iter()
            .find(|k| UNPERTURBABLE_KEYS.contains(&k.as_str()))
        {
            return Err(Error::input(
                format!("perturb {k}"),
                format!(
                    "`{k}` cannot be perturbed: its values must be whole numbers (of dt, or \
                     integers), and a factor would move them off that grid; sweep it with \
                     a grid of it (`set` {k}=V1,V2,…) instead"
                ),
            ));
        }
        if !self.perturb_keys.is_empty() && self.monte_carlo.is_none() {
            return Err(Error::input(
                "perturb",
                "key paths are perturbed by Monte-Carlo samples: add samples (`monte_carlo`)",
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
