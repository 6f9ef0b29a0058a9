//! `twip tune`: a design searched for the scenario's own hardware.
//!
//! The design vector, in a unit box mapped onto ranges (logarithmic for rates and gains):
//!
//! - the six closed-loop poles of A − B·K, conjugate pairs kept: two pairs for the balance
//!   (sum) channel and one for yaw, each pair σ·(−1 ± j·r) with σ in [0.5, 25] rad/s and
//!   r in [0.02, 1] (decoupled placement, docs/reproduction.md §2);
//! - the three observer poles −o1, −o1·(1 + d1), −o1·(1 + d1)·(1 + d2), o1 in [3, 60] rad/s,
//!   d in [0.05, 1] (distinct by construction);
//! - for `ismc` and `ismc_antiwindup`, μ in [0.1, 20], k in [0.1, 30], δ in [0.005, 1];
//! - for `lqr`, the diagonal of Q (six entries in [10⁻³, 10³]) and R = r·I (r in [10⁻², 10²])
//!   take the place of the poles.
//!
//! Each candidate is the scenario with its `[design]` (and `[lqr]`) replaced, run for the
//! controller in M Monte-Carlo samples of the scenario's own hardware (factors
//! 1 + w·U(−1, 1) on every Table 1 parameter but g, a fixed seed) through the sweep engine.
//! The search is argmin's particle swarm, its random numbers from a seeded generator and its
//! swarm evaluated in parallel (rayon) in a fixed order: the same seed gives the same design
//! at any thread count.

pub mod design;
mod evaluate;
pub mod front;
mod search;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::study::scenario::Scenario;
pub use evaluate::{Evaluation, Judged, judge};
pub use front::{FromFront, from_front};
pub use search::{MAX_BUDGET, MAX_PARTICLES, MAX_SAMPLES, Search, Tuned, search, tune};

/// What the tuner minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Objective {
    /// Upright in every sample; then the least mean ITSE of the pitch plus
    /// [`POSITION_WEIGHT`] × the mean ITSE of position and yaw.
    #[default]
    Itse,
    /// Upright in every sample with the least torque limit (bisected).
    Torque,
    /// Upright in every sample at the longest sample period (bisected on the dt grid; a
    /// delay equal to the period follows it).
    Period,
    /// Upright in every sample with the largest disk margin (the least over both wheels).
    Disk,
}

/// The weight of position and yaw beside the pitch in the default objective.
pub const POSITION_WEIGHT: f64 = 5e-3;

crate::names::closed_set!(Objective, "objective");

impl Objective {
    /// Every objective.
    pub const ALL: [Objective; 4] = [
        Objective::Itse,
        Objective::Torque,
        Objective::Period,
        Objective::Disk,
    ];

    /// The objective's name (`itse`, `torque`, `period`, `disk`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Objective::Itse => "itse",
            Objective::Torque => "torque",
            Objective::Period => "period",
            Objective::Disk => "disk",
        }
    }

    /// In words, for the output file and the help.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Objective::Itse => {
                "upright in every Monte-Carlo sample, the torque's variation and power above 10 Hz \
                 at most 0.95 × the untuned design's (or `max_variation`, `max_hf`), a disk margin \
                 of at least 0.6 and a delay margin of at least 20 ms (`min_disk`, `min_delay`); \
                 then the least mean ITSE(x3) + 0.005 × mean (ITSE(x1) + ITSE(x5))"
            }
            Objective::Torque => "upright in every Monte-Carlo sample with the least torque limit",
            Objective::Period => "upright in every Monte-Carlo sample at the longest sample period",
            Objective::Disk => "upright in every Monte-Carlo sample with the largest disk margin",
        }
    }
}

/// How to tune.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneSpec {
    /// The controller tuned.
    pub controller: ControllerKind,
    /// What is minimised.
    pub objective: Objective,
    /// Monte-Carlo samples per candidate (M).
    pub samples: usize,
    /// The spread w the design is judged on (the held-out check's factors, uniform 1 ± w).
    pub spread: f64,
    /// The spread the search trains on; `None`: [`TRAIN_WIDER`] × `spread`, wider than the
    /// judged one so that staying upright holds out of sample.
    pub train_spread: Option<f64>,
    /// The seed of the samples and of the swarm.
    pub seed: u64,
    /// Candidates evaluated at most (the swarm's size times its iterations, plus the first).
    pub budget: usize,
    /// The swarm's size.
    pub particles: usize,
    /// Samples of the held-out check after the search (`--held-out`, drawn with
    /// [`held_out_seed`]).
    pub held_out: usize,
    /// The hard goals of the default objective.
    pub goals: Goals,
}

/// The hard goals of the default objective ([`Objective::Itse`]): a design that misses one
/// costs more than any that meets them all.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goals {
    /// The most mean torque variation in the samples \[N·m/s\]; `None`: the untuned
    /// design's in the same samples.
    pub max_variation: Option<f64>,
    /// The most mean share of the torque's power above 10 Hz, in (0, 1]; `None`: the
    /// untuned design's.
    pub max_hf: Option<f64>,
    /// The least disk margin of the nominal (linearised) loop, each wheel.
    pub min_disk: f64,
    /// The least delay margin of the nominal loop, each wheel \[s\].
    pub min_delay: f64,
}

impl Default for Goals {
    fn default() -> Self {
        Goals {
            max_variation: None,
            max_hf: None,
            min_disk: 0.6,
            min_delay: 0.02,
        }
    }
}

/// The goals with the untuned design's values filled in.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Limits {
    max_variation: f64,
    max_hf: f64,
    min_disk: f64,
    min_delay: f64,
}

/// The torque goals' defaults as a share of the untuned design's own values in the training
/// samples: a little below them, so that "no higher than the untuned design" holds out of
/// sample too (at exactly its values the tuned anti-windup ISMC's nominal run had 47.4 % of
/// its power above 10 Hz against the untuned design's 47.0 %).
pub const TORQUE_GOAL_SHARE: f64 = 0.95;

/// The cost of a design that stays up in every sample but misses a hard goal: this plus
/// how far it misses (less than a fall's 100, more than any ITSE that meets them).
const MISSED_GOAL: f64 = 10.0;

/// The training spread's factor over the judged spread by default. At 1.5 (±15 % for the
/// judged ±10 %) the tuned anti-windup ISMC of `configs/hardware.toml` at 5 N·m stayed up in
/// all 20 training samples and fell in 1 of 50 held-out ones; trained at ±20 % it fell in
/// none of 250.
pub const TRAIN_WIDER: f64 = 2.0;

impl TuneSpec {
    /// The spread the search trains on.
    #[must_use]
    pub fn training_spread(&self) -> f64 {
        self.train_spread.unwrap_or(TRAIN_WIDER * self.spread)
    }

    /// Checks every field, the same for a search ([`tune`]) and a front's row
    /// ([`from_front`]): a controller the tuner tunes, sample counts of at least 1 and at
    /// most the tuner's caps, spreads in (0, 1), a budget of two rounds of a swarm of at
    /// least 2, and goals that make sense (and only with the default objective).
    ///
    /// # Errors
    /// [`Error::Spec`] with every problem at once, each naming its field.
    pub fn validate(&self) -> Result<()> {
        let mut problems: Vec<(String, String)> = Vec::new();
        let mut bad = |field: &str, why: String| problems.push((field.to_string(), why));
        match self.controller {
            ControllerKind::StateFeedback
            | ControllerKind::Lqr
            | ControllerKind::Ismc
            | ControllerKind::IsmcAntiwindup => {}
            other => bad(
                "controller",
                format!(
                    "`{}`: the tuner tunes state_feedback, lqr, ismc and ismc_antiwindup",
                    other.name()
                ),
            ),
        }
        for (field, value, cap) in [
            ("samples", self.samples, MAX_SAMPLES),
            ("held_out", self.held_out, MAX_SAMPLES),
            ("particles", self.particles, MAX_PARTICLES),
            ("budget", self.budget, MAX_BUDGET),
        ] {
            if value > cap {
                bad(
                    field,
                    format!("{value} is more than the tuner takes ({cap})"),
                );
            }
        }
        for (field, value) in [("samples", self.samples), ("held_out", self.held_out)] {
            if value == 0 {
                bad(field, "must be at least 1".into());
            }
        }
        if self.particles < 2 {
            bad(
                "particles",
                format!("{} must be at least 2 (a swarm)", self.particles),
            );
        } else if self.budget < 2 * self.particles {
            bad(
                "budget",
                format!(
                    "{} evaluations is less than two rounds of the swarm of {}",
                    self.budget, self.particles
                ),
            );
        }
        for (field, w) in [
            ("spread", Some(self.spread)),
            ("train_spread", self.train_spread),
        ] {
            if let Some(w) = w
                && !(w > 0.0 && w < 1.0)
            {
                bad(field, format!("{w} must lie in (0, 1)"));
            }
        }
        let g = self.goals;
        if let Some(v) = g.max_variation
            && !(v > 0.0 && v.is_finite())
        {
            bad(
                "max_variation",
                format!("{v} must be a positive number of N·m/s"),
            );
        }
        if let Some(h) = g.max_hf
            && !(h > 0.0 && h <= 1.0)
        {
            bad("max_hf", format!("{h} must lie in (0, 1]"));
        }
        // A balanced disk margin lies in [0, 2): a goal of 2 or more no loop can meet.
        if !(g.min_disk >= 0.0 && g.min_disk < 2.0) {
            bad(
                "min_disk",
                format!(
                    "{} must lie in [0, 2) (no loop has a disk margin of 2)",
                    g.min_disk
                ),
            );
        }
        if !(g.min_delay >= 0.0 && g.min_delay.is_finite()) {
            bad(
                "min_delay",
                format!("{} must be a non-negative number of seconds", g.min_delay),
            );
        }
        if self.objective != Objective::Itse && g != Goals::default() {
            bad(
                "objective",
                format!(
                    "the hard goals (max_variation, max_hf, min_disk, min_delay) are the \
                     default objective's (itse), not `{}`'s",
                    self.objective.name()
                ),
            );
        }
        Error::spec_verdict("tune spec", problems)
    }
}

/// How the law a tune judges computes, for its summaries: every sample of the search and of
/// the held-out check runs the scenario's own law, so with `[sampling] precision = "f32"` the
/// f32 law a microcontroller would run.
#[must_use]
pub fn precision_note(base: &Scenario) -> &'static str {
    match base.hardware.map(|h| h.sampling.precision) {
        Some(crate::control::sampled::Precision::F32) => {
            "every sample runs the f32 law ([sampling] precision = \"f32\")"
        }
        _ => "every sample runs the f64 law",
    }
}

/// The held-out check's samples by default.
pub const HELD_OUT_SAMPLES: usize = 50;

/// The seed of the held-out check's samples: the search's seed mixed with the bytes of
/// "hold_out", a stream of samples the search never draws.
#[must_use]
pub fn held_out_seed(seed: u64) -> u64 {
    seed ^ 0x686f_6c64_5f6f_7574
}

impl Default for TuneSpec {
    fn default() -> Self {
        TuneSpec {
            controller: ControllerKind::IsmcAntiwindup,
            objective: Objective::Itse,
            samples: 20,
            spread: 0.1,
            train_spread: None,
            seed: 1,
            budget: 2_500,
            particles: 25,
            held_out: HELD_OUT_SAMPLES,
            goals: Goals::default(),
        }
    }
}
