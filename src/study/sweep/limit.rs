//! Bisection for the value of a key at which a controller stops holding.

use rayon::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::study::scenario::Scenario;
use crate::study::sweep::overrides::with_overrides;
use crate::study::sweep::runner::holds;

/// The result of a bisection for the edge of holding.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// The controller.
    pub controller: ControllerKind,
    /// The key bisected.
    pub key: String,
    /// What was found.
    pub finding: LimitFinding,
    /// Runs spent.
    pub evaluations: usize,
}

/// Where a controller stops holding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitFinding {
    /// Holds at `holds`, fails at `fails`, |fails − holds| ≤ the tolerance.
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

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.controller.name();
        match self.finding {
            LimitFinding::Edge { holds, fails } => write!(
                f,
                "{name} holds to {} = {holds:.4} and fails from {fails:.4}",
                self.key
            ),
            LimitFinding::HoldsThroughout => {
                write!(f, "{name} holds over the whole range of {}", self.key)
            }
            LimitFinding::FailsAtStart => write!(
                f,
                "{name} fails already at the start of the range of {}",
                self.key
            ),
        }
    }
}

/// Bisects `key` over [from, to] for the value at which `kind` stops holding (completed with
/// every output settled), to `tolerance`. Each round evaluates as many interior points as the
/// machine has cores, so the bracket shrinks by (cores + 1) per round.
///
/// # Errors
/// As [`with_overrides`] and [`Scenario::run`]; [`Error::InvalidInput`] for a non-positive
/// tolerance.
pub fn find_limit(
    base: &Scenario,
    kind: ControllerKind,
    key: &str,
    from: f64,
    to: f64,
    tolerance: f64,
) -> Result<Limit> {
    find_limit_with(base, kind, key, (from, to), tolerance, 0)
}

/// [`find_limit`] with `probes` interior points per round (0: one per core). One probe a round
/// is plain bisection, the fewest runs in all; more probes take fewer rounds, the shortest wall
/// time on an otherwise idle machine.
///
/// # Errors
/// As [`find_limit`].
pub fn find_limit_with(
    base: &Scenario,
    kind: ControllerKind,
    key: &str,
    (from, to): (f64, f64),
    tolerance: f64,
    probes: usize,
) -> Result<Limit> {
    if !(tolerance.is_finite() && tolerance > 0.0 && from.is_finite() && to.is_finite()) {
        return Err(Error::input(
            "--find-limit",
            "needs a finite range and a positive tolerance",
        ));
    }
    let eval = |v: f64| -> Result<bool> {
        let s = with_overrides(base, &[(key.to_string(), v)])?;
        Ok(holds(&s.run(kind, &mut ())?))
    };
    let ends: Vec<bool> = [from, to]
        .par_iter()
        .map(|&v| eval(v))
        .collect::<Result<_>>()?;
    let mut evaluations = 2;
    let finding = match (ends[0], ends[1]) {
        (false, _) => LimitFinding::FailsAtStart,
        (true, true) => LimitFinding::HoldsThroughout,
        (true, false) => {
            let (mut good, mut bad) = (from, to);
            let k = if probes == 0 {
                rayon::current_num_threads().max(1)
            } else {
                probes
            };
            while (bad - good).abs() > tolerance {
                let probes: Vec<f64> = (1..=k)
                    .map(|i| good + (bad - good) * i as f64 / (k + 1) as f64)
                    .collect();
                let results: Vec<bool> =
                    probes.par_iter().map(|&v| eval(v)).collect::<Result<_>>()?;
                evaluations += probes.len();
                // Holding is taken to be monotone in the key: the bracket moves to the first
                // failing probe and the probe before it.
                let mut new_good = good;
                let mut new_bad = bad;
                for (v, r) in probes.iter().zip(results) {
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
    Ok(Limit {
        controller: kind,
        key: key.to_string(),
        finding,
        evaluations,
    })
}
