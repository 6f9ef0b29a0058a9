//! Bisection for the value of a key at which a controller stops holding.
//!
//! Each round evaluates a fixed number of interior points of the bracket (in parallel) and
//! keeps the first failing point and the point before it, so the bracket shrinks by
//! (probes + 1) a round. The probes are placed from the bracket alone, never from the number of
//! threads, so the answer is a function of the inputs. The search stops when the bracket is
//! within the tolerance, when it cannot shrink any more in floating point, or after
//! [`MAX_ROUNDS`] rounds, and says which ([`LimitStop`]). Keys whose values must be whole
//! numbers of dt (`sampling.period`, `sampling.delay`, `simulation.t_end`) are bisected on
//! that grid: the probes are rounded to it and the search ends at adjacent grid points.

use rayon::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::study::scenario::Scenario;
use crate::study::scenario::with_overrides;
use crate::study::sweep::rows::Criterion;

/// Interior points per round when the caller asks for the default (0).
pub const DEFAULT_PROBES: usize = 3;

/// The most rounds a search makes.
pub const MAX_ROUNDS: usize = 200;

/// The result of a bisection for the edge of holding.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// The controller.
    pub controller: ControllerKind,
    /// The key bisected.
    pub key: String,
    /// What "holds" meant.
    pub criterion: Criterion,
    /// What was found.
    pub finding: LimitFinding,
    /// Why the search stopped.
    pub stop: LimitStop,
    /// Rounds made after the two ends.
    pub rounds: usize,
    /// Runs spent (the bisection's and the checks').
    pub evaluations: usize,
    /// The points probed after the bisection to check that holding is monotone in the key
    /// ([`monotonicity_probes`]), with whether each held.
    pub checks: Vec<(f64, bool)>,
    /// Those of `checks` that contradict the finding: a point below the limit that fails, one
    /// above it that holds (or any failing point for [`LimitFinding::HoldsThroughout`], any
    /// holding one for [`LimitFinding::FailsAtStart`]). Empty when the pattern is one switch
    /// as far as the checks see.
    pub contradictions: Vec<(f64, bool)>,
}

impl Limit {
    /// Whether the checks found holding monotone in the key (one switch from holding to
    /// failing).
    #[must_use]
    pub fn is_monotone(&self) -> bool {
        self.contradictions.is_empty()
    }
}

/// Checks after each bisection, each side of the edge: points at 1, 2, 3, 5, 8, … steps of
/// the bracket from it (up to this many), and as many again drawn at random.
pub const CHECKS_PER_SIDE: usize = 6;

/// The points that check a finding over `[from, to]` for monotonicity: each side of the edge,
/// up to [`CHECKS_PER_SIDE`] at Fibonacci multiples of `step` from it (where a window of the
/// other outcome near the edge is most likely) and [`CHECKS_PER_SIDE`] drawn uniformly from a
/// generator seeded by the key and the range (so the same at every thread count); snapped by
/// `snap`, inside the range, not the bracket's own ends, each once, in increasing order.
#[must_use]
pub fn monotonicity_probes(
    key: &str,
    (from, to): (f64, f64),
    finding: LimitFinding,
    step: f64,
    snap: &dyn Fn(f64) -> f64,
) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Uniform};
    let (lo, hi) = (from.min(to), from.max(to));
    let dir = if to >= from { 1.0 } else { -1.0 };
    let seed = key
        .bytes()
        .chain(from.to_le_bytes())
        .chain(to.to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::new();
    // Each side: (its edge, its far end).
    let sides: Vec<(f64, f64)> = match finding {
        LimitFinding::Edge { holds, fails } => vec![(holds, from), (fails, to)],
        LimitFinding::HoldsThroughout | LimitFinding::FailsAtStart => vec![(from, to)],
    };
    for (edge, end) in sides {
        let away = if end >= edge { 1.0 } else { -1.0 };
        let (mut a, mut b) = (1.0, 2.0);
        for _ in 0..CHECKS_PER_SIDE {
            points.push(edge + away * a * step);
            (a, b) = (b, a + b);
        }
        if let Ok(u) = Uniform::new_inclusive(edge.min(end), edge.max(end)) {
            for _ in 0..CHECKS_PER_SIDE {
                points.push(u.sample(&mut rng));
            }
        }
    }
    let ends: Vec<f64> = match finding {
        LimitFinding::Edge { holds, fails } => vec![from, to, holds, fails],
        _ => vec![from, to],
    };
    let mut points: Vec<f64> = points
        .into_iter()
        .map(snap)
        .filter(|v| (lo..=hi).contains(v) && !ends.contains(v))
        .collect();
    points.sort_by(|a, b| (dir * a).total_cmp(&(dir * b)));
    points.dedup();
    points
}

/// Whether holding at `v` contradicts `finding` (found going from `from` towards `to`).
fn contradicts(finding: LimitFinding, from: f64, to: f64, v: f64, held: bool) -> bool {
    let dir = if to >= from { 1.0 } else { -1.0 };
    match finding {
        LimitFinding::Edge { holds, fails } => {
            (dir * v <= dir * holds && !held) || (dir * v >= dir * fails && held)
        }
        LimitFinding::HoldsThroughout => !held,
        LimitFinding::FailsAtStart => held,
    }
}

/// Where a controller stops holding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitFinding {
    /// Holds at `holds`, fails at `fails`.
    Edge {
        /// The last value found to hold.
        holds: f64,
        /// The first value found to fail.
        fails: f64,
    },
    /// Holds over the whole range.
    HoldsThroughout,
    /// Fails already at the start of the range.
    FailsAtStart,
}

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitStop {
    /// The bracket is within the tolerance (or the range's ends decided it).
    Converged,
    /// The bracket's ends are adjacent representable values: it cannot shrink further.
    FloatResolution,
    /// [`MAX_ROUNDS`] rounds were made without reaching the tolerance.
    RoundCap,
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.controller.name();
        let verb = match self.criterion {
            Criterion::Settles => "holds",
            Criterion::Upright => "stays upright",
        };
        match self.finding {
            LimitFinding::Edge { holds, fails } => write!(
                f,
                "{name} {verb} to {} = {holds:.4} and fails from {fails:.4}",
                self.key
            )?,
            LimitFinding::HoldsThroughout => {
                write!(f, "{name} {verb} over the whole range of {}", self.key)?;
            }
            LimitFinding::FailsAtStart => write!(
                f,
                "{name} fails already at the start of the range of {}",
                self.key
            )?,
        }
        match self.stop {
            LimitStop::Converged => {}
            LimitStop::FloatResolution => {
                write!(f, " (stopped: the bracket reached adjacent floats)")?;
            }
            LimitStop::RoundCap => write!(f, " (stopped after {MAX_ROUNDS} rounds)")?,
        }
        if !self.is_monotone() {
            let list = |held: bool| {
                self.contradictions
                    .iter()
                    .filter(|c| c.1 == held)
                    .map(|c| format!("{:.4}", c.0))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let (holds, fails) = (list(true), list(false));
            write!(
                f,
                "; NOT MONOTONE: the holds/fails pattern of {} is not a single switch (",
                self.key
            )?;
            if !fails.is_empty() {
                write!(f, "fails at {fails}")?;
            }
            if !holds.is_empty() {
                let sep = if fails.is_empty() { "" } else { "; " };
                write!(f, "{sep}holds at {holds}")?;
            }
            write!(
                f,
                " of {} checks), so this limit is not the edge",
                self.checks.len()
            )?;
        }
        Ok(())
    }
}

/// The grid a key's values must lie on: dt for the sampling period and delay (and the
/// horizon), none for the rest.
fn grid_of(base: &Scenario, key: &str) -> Option<f64> {
    matches!(
        key,
        "sampling.period" | "sampling.delay" | "simulation.t_end"
    )
    .then_some(base.sim.dt)
}

/// The spacing of f64 values around `x`: the distance to the next value away from zero.
fn spacing(x: f64) -> f64 {
    let a = x.abs();
    a.next_up() - a
}

/// What a limit search is asked: which controller, which key over which range, to what
/// tolerance, with how many probes a round, and what "holds" means.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitSpec {
    /// The controller whose edge is sought.
    pub controller: ControllerKind,
    /// The key bisected (a sweep key path: `variation.scale`, `plant.l`, …).
    pub key: String,
    /// The range (from, to): the search expects `from` to hold and `to` to fail.
    pub range: (f64, f64),
    /// The bracket's width at which the search stops.
    pub tolerance: f64,
    /// Interior points per round (0: [`DEFAULT_PROBES`]). One is plain bisection, the fewest
    /// runs in all; more take fewer rounds, the shorter wall time on several cores. The
    /// result depends on it, never on the number of threads.
    pub probes: usize,
    /// What "holds" means.
    pub criterion: Criterion,
}

impl LimitSpec {
    /// The search of `controller`'s edge in `key` over `range` to `tolerance`, with the
    /// default probes and "holds" as completed with every output settled.
    #[must_use]
    pub fn new(controller: ControllerKind, key: &str, range: (f64, f64), tolerance: f64) -> Self {
        LimitSpec {
            controller,
            key: key.to_string(),
            range,
            tolerance,
            probes: 0,
            criterion: Criterion::Settles,
        }
    }

    /// The same search with `probes` interior points a round.
    #[must_use]
    pub fn with_probes(self, probes: usize) -> Self {
        LimitSpec { probes, ..self }
    }

    /// The same search with "holds" meaning `criterion`.
    #[must_use]
    pub fn with_criterion(self, criterion: Criterion) -> Self {
        LimitSpec { criterion, ..self }
    }

    /// Checks what can be judged without the scenario: a finite range and a positive
    /// tolerance, each problem at once.
    ///
    /// # Errors
    /// [`Error::Spec`] naming each bad field (`range`, `tolerance`), never a CLI flag.
    pub fn validate(&self) -> Result<()> {
        let mut problems = Vec::new();
        let (from, to) = self.range;
        if !(from.is_finite() && to.is_finite()) {
            problems.push((
                "range".to_string(),
                format!("{from:?} to {to:?} must be finite"),
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            problems.push((
                "tolerance".to_string(),
                format!("{:?} must be a positive number", self.tolerance),
            ));
        }
        Error::spec_verdict("limit spec", problems)
    }
}

/// Bisects `spec.key` over `spec.range` for the value at which `spec.controller` stops
/// holding, to `spec.tolerance`.
///
/// # Errors
/// As [`LimitSpec::validate`]; [`Error::InvalidInput`] (`tolerance`) for a tolerance below the
/// spacing of floating-point values over the range (the bracket could never get that narrow);
/// otherwise as [`with_overrides`] and [`Scenario::run`].
pub fn find_limit(base: &Scenario, spec: &LimitSpec) -> Result<Limit> {
    spec.validate()?;
    let LimitSpec {
        controller: kind,
        ref key,
        range: (from, to),
        tolerance,
        probes,
        criterion,
    } = *spec;
    let key = key.as_str();
    // Keys that live on the dt grid are bisected on it: the probes are whole numbers of dt.
    let grid = grid_of(base, key);
    let snap = |v: f64| grid.map_or(v, |g| (v / g).round() * g);
    let (from, to) = (snap(from), snap(to));
    let tolerance = grid.map_or(tolerance, |g| tolerance.max(g * (1.0 + 1e-9)));
    let resolution = spacing(from).max(spacing(to));
    if grid.is_none() && tolerance < 2.0 * resolution {
        return Err(Error::input(
            "tolerance",
            format!(
                "{tolerance:?} is below what floating point can resolve between {from:?} and \
                 {to:?} (values there are {resolution:?} apart); use at least {:?}",
                2.0 * resolution
            ),
        ));
    }
    let eval = |v: f64| -> Result<bool> {
        let mut s = with_overrides(base, &[(key.to_string(), v)])
            .map_err(|e| e.with_flag(|_| Some("find_limit".into())))?;
        // A probe asks only whether the run holds.
        s.sim = s.sim.without_estimation_indices();
        Ok(criterion.holds(&s.run(kind, &mut ())?))
    };
    let ends: Vec<bool> = [from, to]
        .par_iter()
        .map(|&v| eval(v))
        .collect::<Result<_>>()?;
    let mut evaluations = 2;
    let mut rounds = 0;
    let mut stop = LimitStop::Converged;
    let finding = match (ends[0], ends[1]) {
        (false, _) => LimitFinding::FailsAtStart,
        (true, true) => LimitFinding::HoldsThroughout,
        (true, false) => {
            let (mut good, mut bad) = (from, to);
            let k = if probes == 0 { DEFAULT_PROBES } else { probes };
            while (bad - good).abs() > tolerance {
                if rounds == MAX_ROUNDS {
                    stop = LimitStop::RoundCap;
                    break;
                }
                // Interior points strictly between the ends; none left means adjacent floats.
                let mut points: Vec<f64> = (1..=k)
                    .map(|i| snap(good + (bad - good) * i as f64 / (k + 1) as f64))
                    .filter(|&v| (v - good) * (bad - v) > 0.0)
                    .collect();
                points.dedup();
                if points.is_empty() {
                    stop = LimitStop::FloatResolution;
                    break;
                }
                let results: Vec<bool> =
                    points.par_iter().map(|&v| eval(v)).collect::<Result<_>>()?;
                evaluations += points.len();
                rounds += 1;
                // Holding is taken to be monotone in the key: the bracket moves to the first
                // failing probe and the probe before it.
                let mut new_good = good;
                let mut new_bad = bad;
                for (v, r) in points.iter().zip(results) {
                    if r {
                        new_good = *v;
                    } else {
                        new_bad = *v;
                        break;
                    }
                }
                good = new_good;
                bad = new_bad;
            }
            LimitFinding::Edge {
                holds: good,
                fails: bad,
            }
        }
    };
    // Holding was taken to be monotone in the key: check it inside the range.
    let step = match finding {
        LimitFinding::Edge { holds, fails } => (fails - holds).abs().max(grid.unwrap_or(0.0)),
        _ => (to - from).abs() / (4 * CHECKS_PER_SIDE) as f64,
    };
    let probes = monotonicity_probes(key, (from, to), finding, step, &snap);
    let held: Vec<bool> = probes.par_iter().map(|&v| eval(v)).collect::<Result<_>>()?;
    let checks: Vec<(f64, bool)> = probes.into_iter().zip(held).collect();
    let contradictions = checks
        .iter()
        .copied()
        .filter(|&(v, h)| contradicts(finding, from, to, v, h))
        .collect();
    Ok(Limit {
        controller: kind,
        criterion,
        key: key.to_string(),
        finding,
        stop,
        rounds,
        evaluations: evaluations + checks.len(),
        checks,
        contradictions,
    })
}
