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
pub mod front;

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::particleswarm::ParticleSwarm;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::plant::params::ParamMask;
use crate::study::margins::{ControllerMargins, margins};
use crate::study::scenario::Scenario;
use crate::study::sweep::{MonteCarlo, Shard, Spread, SweepSpec, run_sweep};
use design::{Family, apply};
use front::{Front, Point};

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

impl Objective {
    /// Parses `itse`, `torque`, `period` or `disk`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for another name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "itse" => Ok(Objective::Itse),
            "torque" => Ok(Objective::Torque),
            "period" => Ok(Objective::Period),
            "disk" => Ok(Objective::Disk),
            _ => Err(Error::input(
                "--objective",
                format!("`{name}`: expected itse, torque, period or disk"),
            )),
        }
    }

    /// The name `--objective` takes.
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
                 at most 0.95 × the untuned design's (or --max-variation, --max-hf), a disk margin \
                 of at least 0.6 and a delay margin of at least 20 ms (--min-disk, --min-delay); \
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

/// How one candidate did in the samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Evaluation {
    /// The samples that stayed upright to the end.
    pub upright: usize,
    /// The samples.
    pub samples: usize,
    /// Mean ITSE of x1, x3, x5 over the samples.
    pub itse: [f64; 3],
    /// The objective's value (lower is better).
    pub cost: f64,
    /// The bisected torque limit \[N·m\], period \[s\] or the disk margin, for those objectives.
    pub measure: Option<f64>,
    /// Mean torque variation over the samples \[N·m/s\].
    pub variation: f64,
    /// Mean share of the torque's power above 10 Hz (over the samples that have one).
    pub hf_share: f64,
    /// The first hard goal the design misses (the default objective), if any.
    pub missed: Option<&'static str>,
    /// Mean torque variation and share above 10 Hz over the samples that stayed upright
    /// (the torque goals' defaults: a fall's torque is not a robot's).
    pub upright_torque: Option<(f64, f64)>,
    /// The nominal loop's disk and delay margins when the search measured them (`None`: not
    /// measured; `Some(None)`: the loop has none).
    pub margins: Option<Option<(f64, f64)>>,
}

impl Evaluation {
    /// The share of the samples that fell (0 without samples).
    #[must_use]
    pub fn fell_share(&self) -> f64 {
        (self.samples - self.upright) as f64 / self.samples.max(1) as f64
    }
}

/// A design judged on samples the search never saw, on what a robot feels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Judged {
    /// The samples.
    pub samples: usize,
    /// The samples that stayed upright to the end.
    pub upright: usize,
    /// Mean ITSE of x1, x3, x5 over the samples.
    pub itse: [f64; 3],
    /// Mean torque variation (total variation of u over the run's duration) [N·m/s].
    pub variation: f64,
    /// Mean share of the torque's power above 10 Hz, in [0, 1] (over the samples that have
    /// one).
    pub hf_share: f64,
    /// The nominal loop's disk margin, the least over both wheels (`None`: no margins, the
    /// loop unstable or not linear).
    pub disk: Option<f64>,
    /// The nominal loop's delay margin, the least over both wheels \[s\] (`None` as for
    /// `disk`; infinite when |L| never crosses 1).
    pub delay_margin: Option<f64>,
}

/// The tuner's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// The tuned scenario, as TOML (comment block first).
    pub text: String,
    /// The best design vector (unit box).
    pub unit: Vec<f64>,
    /// How it did.
    pub best: Evaluation,
    /// The untuned design, in the same samples.
    pub untuned: Evaluation,
    /// Candidates evaluated.
    pub evaluations: usize,
    /// No design the search met beat the untuned one: the result is the untuned design.
    pub kept: bool,
    /// The tuned design in the held-out samples.
    pub held_tuned: Judged,
    /// The untuned design in the same held-out samples.
    pub held_untuned: Judged,
    /// The written design's values ([`design::Family::columns`]; empty when the untuned
    /// design was kept).
    pub values: Vec<f64>,
    /// The trade-off front of the designs the search met.
    pub front: Front,
}

/// The scenario of a candidate's TOML, read as if from `origin` (the base scenario's file).
fn scenario_of(table: &toml::Table, origin: &std::path::Path) -> Result<Scenario> {
    let text = toml::to_string(table)
        .map_err(|e| Error::Numerical(format!("the tuned scenario as TOML: {e}")))?;
    Scenario::from_toml(&text, origin)
}

/// The tuning problem: the base scenario's TOML and what to evaluate.
#[derive(Clone, Copy)]
struct Problem<'a> {
    base: &'a Scenario,
    /// The box searched.
    family: Family,
    /// Every design evaluated in the search: its values and how it did.
    met: &'a Mutex<Vec<(Vec<f64>, Evaluation)>>,
    /// The hard goals, once the untuned design has given its values (`None` before).
    limits: Option<Limits>,
    table: &'a toml::Table,
    spec: &'a TuneSpec,
    count: &'a AtomicUsize,
    progress: &'a (dyn Fn(usize) + Sync),
}

/// The least cost of a candidate that falls in a sample (plus 1000 × the share that fell).
const INFEASIBLE: f64 = 100.0;

/// The cost of a candidate that is not a valid design.
const INVALID: f64 = 1e4;

impl Problem<'_> {
    /// The samples of a scenario: upright count and mean ITSE.
    fn samples(&self, s: &Scenario) -> Result<Evaluation> {
        let spec = self.spec;
        let rows = run_sweep(
            s,
            &samples_spec(
                spec.controller,
                spec.samples,
                spec.training_spread(),
                spec.seed,
            ),
            &|_, _| {},
        )?;
        Ok(tally(&rows))
    }

    /// The default objective's cost of a design upright in every sample: its ITSE mix when it
    /// meets every hard goal, else [`MISSED_GOAL`] plus how far it misses them (the margins
    /// are computed only for a design whose torque meets its goals; one that does not counts
    /// them as missed).
    fn goals_cost(&self, s: &Scenario, e: &mut Evaluation) -> Result<f64> {
        let mix = e.itse[1] + POSITION_WEIGHT * (e.itse[0] + e.itse[2]);
        let Some(g) = self.limits else {
            return Ok(mix);
        };
        let over = |v: f64, max: f64| (v / max - 1.0).max(0.0);
        let under = |v: f64, min: f64| {
            if min > 0.0 {
                (1.0 - v / min).max(0.0)
            } else {
                0.0
            }
        };
        let torque = over(e.variation, g.max_variation) + over(e.hf_share, g.max_hf);
        if e.variation > g.max_variation {
            e.missed = Some("--max-variation");
        } else if e.hf_share > g.max_hf {
            e.missed = Some("--max-hf");
        }
        let margins = if torque > 0.0 {
            1.0
        } else {
            let measured = loop_margins(s, self.spec.controller)?;
            e.margins = Some(measured);
            match measured {
                None => {
                    e.missed = Some("--min-disk");
                    2.0
                }
                Some((disk, delay)) => {
                    if disk < g.min_disk {
                        e.missed = Some("--min-disk");
                    } else if delay < g.min_delay {
                        e.missed = Some("--min-delay");
                    }
                    under(disk, g.min_disk) + under(delay, g.min_delay)
                }
            }
        };
        let miss = torque + margins;
        Ok(if miss > 0.0 {
            MISSED_GOAL + miss.min(80.0)
        } else {
            mix
        })
    }

    /// The scenario of a candidate's TOML.
    fn scenario(&self, table: &toml::Table) -> Result<Scenario> {
        scenario_of(table, &self.base.origin)
    }

    /// The scenario with one key set (the torque limit, or the period and its delay).
    fn with(&self, table: &toml::Table, section: &str, key: &str, v: f64) -> toml::Table {
        let mut t = table.clone();
        let entry = t
            .entry(section)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(s) = entry {
            s.insert(key.into(), toml::Value::Float(v));
        }
        t
    }

    /// Bisects `ok` between `good` (holds) and `bad` (fails) in `n` halvings; `None` when
    /// `good` does not hold.
    fn bisect(
        &self,
        (mut good, mut bad): (f64, f64),
        n: usize,
        ok: impl Fn(f64) -> Result<bool>,
    ) -> Result<Option<f64>> {
        if !ok(good)? {
            return Ok(None);
        }
        for _ in 0..n {
            let mid = 0.5 * (good + bad);
            if ok(mid)? {
                good = mid;
            } else {
                bad = mid;
            }
        }
        Ok(Some(good))
    }

    /// Evaluates a candidate's TOML.
    fn evaluate(&self, table: &toml::Table) -> Result<Evaluation> {
        let s = self.scenario(table)?;
        let mut e = self.samples(&s)?;
        let all = |e: &Evaluation| e.upright == e.samples;
        let infeasible =
            INFEASIBLE + 1e3 * (e.samples - e.upright) as f64 / e.samples.max(1) as f64;
        match self.spec.objective {
            Objective::Itse => {
                e.cost = if all(&e) {
                    self.goals_cost(&s, &mut e)?
                } else {
                    infeasible
                };
            }
            Objective::Torque => {
                let limit = s
                    .hardware
                    .and_then(|h| h.actuator.torque_limit)
                    .unwrap_or(10.0);
                let found = self.bisect((2.0 * limit, 0.0), 7, |l| {
                    let t = self.with(table, "actuator", "torque_limit", l);
                    let e = self.samples(&self.scenario(&t)?)?;
                    Ok(all(&e))
                })?;
                e.measure = found;
                e.cost = found.unwrap_or(infeasible);
            }
            Objective::Period => {
                let dt = s.sim.dt;
                let one_period = s
                    .hardware
                    .is_some_and(|h| h.sampling.delay == h.sampling.period);
                let steps = |p: f64| (p / dt).round().max(1.0) * dt;
                let found = self.bisect((s.sim.dt, 0.25), 8, |p| {
                    let p = steps(p);
                    let mut t = self.with(table, "sampling", "period", p);
                    if one_period {
                        t = self.with(&t, "sampling", "delay", p);
                    }
                    let Ok(sc) = self.scenario(&t) else {
                        return Ok(false);
                    };
                    Ok(all(&self.samples(&sc)?))
                })?;
                e.measure = found.map(steps);
                e.cost = found.map_or(infeasible, |p| -steps(p));
            }
            Objective::Disk => {
                let disk = loop_margins(&s, self.spec.controller)?.map_or(0.0, |m| m.0);
                e.measure = Some(disk);
                e.cost = if all(&e) { -disk } else { infeasible };
            }
        }
        if !e.cost.is_finite() {
            e.cost = INVALID;
        }
        Ok(e)
    }
}

/// The sweep of `kind` alone on `samples` Monte-Carlo samples (uniform 1 ± `spread` on every
/// parameter but g, `seed`).
fn samples_spec(kind: ControllerKind, samples: usize, spread: f64, seed: u64) -> SweepSpec {
    SweepSpec {
        axes: Vec::new(),
        monte_carlo: Some(MonteCarlo {
            samples,
            spread: Spread::Uniform(spread),
            seed,
            parameters: ParamMask::all_but_g(),
        }),
        shard: Shard::all(),
        controllers: Some(vec![kind]),
        perturb_keys: Vec::new(),
        custom: Vec::new(),
    }
}

/// The disk and delay margins of `kind`'s nominal loop in `s`, each the least over both
/// wheels (a delay margin is infinite when |L| never crosses 1); `None` when the loop has no
/// margins (unstable, or not a linear law).
fn loop_margins(s: &Scenario, kind: ControllerKind) -> Result<Option<(f64, f64)>> {
    // The controller's loop whether or not the scenario lists it.
    let mut alone = s.clone();
    alone.controllers = vec![kind];
    let found = margins(&alone)?
        .controllers
        .into_iter()
        .find(|(k, _)| *k == kind);
    Ok(match found {
        Some((_, ControllerMargins::Loops { wheels, .. })) => Some(wheels.iter().fold(
            (f64::INFINITY, f64::INFINITY),
            |(disk, delay), w| {
                (
                    disk.min(w.2.disk),
                    delay.min(w.2.delay.unwrap_or(f64::INFINITY)),
                )
            },
        )),
        _ => None,
    })
}

/// The samples' rows summed up: upright count, mean ITSE, mean torque variation and share
/// above 10 Hz (over the rows that have one), and the same torque numbers over the upright
/// rows; no cost or measure.
fn tally(rows: &[crate::study::sweep::SweepRow]) -> Evaluation {
    let n = rows.len().max(1) as f64;
    let mut e = Evaluation {
        samples: rows.len(),
        ..Evaluation::default()
    };
    let mut with_share = 0usize;
    let (mut up_var, mut up_hf, mut up_shares) = (0.0, 0.0, 0usize);
    for r in rows {
        if r.summary.outcome.completed() {
            e.upright += 1;
            up_var += r.summary.control.chattering;
            if let Some(h) = r.summary.control.hf_share {
                up_hf += h;
                up_shares += 1;
            }
        }
        for (m, o) in e.itse.iter_mut().zip(&r.summary.outputs) {
            *m += o.itse / n;
        }
        e.variation += r.summary.control.chattering / n;
        if let Some(h) = r.summary.control.hf_share {
            e.hf_share += h;
            with_share += 1;
        }
    }
    e.hf_share /= with_share.max(1) as f64;
    if e.upright > 0 {
        e.upright_torque = Some((up_var / e.upright as f64, up_hf / up_shares.max(1) as f64));
    }
    e
}

/// Runs `kind` in `s` on `samples` Monte-Carlo samples (uniform 1 ± `spread` on every
/// parameter but g, `seed`) and measures what a robot feels.
///
/// # Errors
/// As [`run_sweep`] and [`margins`].
pub fn judge(
    s: &Scenario,
    kind: ControllerKind,
    samples: usize,
    spread: f64,
    seed: u64,
) -> Result<Judged> {
    let rows = run_sweep(s, &samples_spec(kind, samples, spread, seed), &|_, _| {})?;
    let e = tally(&rows);
    let mut j = Judged {
        samples: e.samples,
        upright: e.upright,
        itse: e.itse,
        variation: e.variation,
        hf_share: e.hf_share,
        ..Judged::default()
    };
    let m = loop_margins(s, kind)?;
    j.disk = m.map(|m| m.0);
    j.delay_margin = m.map(|m| m.1);
    Ok(j)
}

impl Judged {
    /// Its measures by name (the Python binding's held-out table): upright, samples, pitch,
    /// position and yaw ITSE, torque variation, share above 10 Hz, disk and delay margin (NaN
    /// when the loop has none).
    #[must_use]
    pub fn fields(&self) -> [(&'static str, f64); 9] {
        [
            ("upright", self.upright as f64),
            ("samples", self.samples as f64),
            ("pitch_itse", self.itse[1]),
            ("position_itse", self.itse[0]),
            ("yaw_itse", self.itse[2]),
            ("torque_variation", self.variation),
            ("hf_share", self.hf_share),
            ("disk_margin", self.disk.unwrap_or(f64::NAN)),
            ("delay_margin", self.delay_margin.unwrap_or(f64::NAN)),
        ]
    }

    /// One line of the held-out table (the CLI's and the file's comment block).
    #[must_use]
    pub fn line(&self, name: &str) -> String {
        let margin = |m: Option<f64>, f: &dyn Fn(f64) -> String| m.map_or("—".to_string(), f);
        format!(
            "{name:<8} upright {:>3} of {:<3} pitch ITSE {:.5}  position ITSE {:.4}  \
             TV {:.0} N·m/s  HF>10 {:.0} %  disk {}  delay margin {}",
            self.upright,
            self.samples,
            self.itse[1],
            self.itse[0],
            self.variation,
            100.0 * self.hf_share,
            margin(self.disk, &|d| format!("{d:.3}")),
            margin(self.delay_margin, &|d| if d.is_finite() {
                format!("{:.1} ms", 1e3 * d)
            } else {
                "∞".into()
            }),
        )
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let values = self.family.values(u);
        let t = apply(self.table, self.spec.controller, &values);
        // A candidate whose design cannot be built (placement, observer) is a bad candidate,
        // not an error of the search.
        let cost = match self.evaluate(&t) {
            Ok(e) => {
                if let Ok(mut met) = self.met.lock() {
                    met.push((values, e));
                }
                e.cost
            }
            Err(_) => INVALID,
        };
        let n = self.count.fetch_add(1, Ordering::Relaxed) + 1;
        (self.progress)(n);
        Ok(cost)
    }
}

/// The base scenario's TOML, parsed (candidates replace its `[design]` and `[lqr]`).
fn base_table(base: &Scenario) -> Result<toml::Table> {
    base.source
        .parse::<toml::Table>()
        .map_err(|e| Error::Scenario {
            path: base.origin.clone(),
            message: format!("the scenario's TOML cannot be re-read: {e}"),
        })
}

/// The most Monte-Carlo samples per candidate the tuner takes (`--samples`).
pub const MAX_SAMPLES: usize = 100_000;
/// The largest swarm the tuner takes (`--particles`): its positions are allocated at once.
pub const MAX_PARTICLES: usize = 10_000;
/// The largest budget the tuner takes (`--budget`): about a month of search on two cores.
pub const MAX_BUDGET: usize = 10_000_000;

/// Tunes the design of `spec.controller` for the scenario's hardware (see the module docs),
/// calling `progress(evaluations)` as candidates finish: [`search`], then
/// [`Search::finish`].
///
/// # Errors
/// As [`search`] and [`Search::finish`].
pub fn tune(base: &Scenario, spec: &TuneSpec, progress: &(dyn Fn(usize) + Sync)) -> Result<Tuned> {
    search(base, spec, progress)?.finish()
}

/// A finished search, before its result is judged: the design found, the untuned one, and
/// the front of what it met (which [`Search::finish`] keeps, and which a caller can write
/// even when the result is refused).
#[derive(Debug, Clone)]
pub struct Search<'a> {
    base: &'a Scenario,
    spec: &'a TuneSpec,
    table: toml::Table,
    /// The scenario with the result's design.
    tuned: toml::Table,
    /// The search's best point (unit box).
    unit: Vec<f64>,
    /// The result's design values (empty when kept).
    values: Vec<f64>,
    eval: Evaluation,
    untuned: Evaluation,
    kept: bool,
    limits: Limits,
    evaluations: usize,
    /// The trade-off front of the designs the search met.
    pub front: Front,
}

/// Searches the design of `spec.controller` for the scenario's hardware (see the module
/// docs), calling `progress(evaluations)` as candidates finish.
///
/// # Errors
/// [`Error::InvalidInput`] for a controller or spec the tuner cannot take (super-twisting,
/// SMC, your own law; no samples; a spread out of (0, 1); a budget below the swarm; goals
/// that make no sense); [`Error::Numerical`] when the search fails.
pub fn search<'a>(
    base: &'a Scenario,
    spec: &'a TuneSpec,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Search<'a>> {
    match spec.controller {
        ControllerKind::StateFeedback
        | ControllerKind::Lqr
        | ControllerKind::Ismc
        | ControllerKind::IsmcAntiwindup => {}
        other => {
            return Err(Error::input(
                "--controller",
                format!(
                    "`{}`: the tuner tunes state_feedback, lqr, ismc and ismc_antiwindup",
                    other.name()
                ),
            ));
        }
    }
    if spec.samples == 0 {
        return Err(Error::input("--samples", "must be at least 1"));
    }
    let g = spec.goals;
    if let Some(v) = g.max_variation
        && !(v > 0.0 && v.is_finite())
    {
        return Err(Error::input(
            "--max-variation",
            format!("{v} must be a positive number of N·m/s"),
        ));
    }
    if let Some(h) = g.max_hf
        && !(h > 0.0 && h <= 1.0)
    {
        return Err(Error::input("--max-hf", format!("{h} must lie in (0, 1]")));
    }
    // A balanced disk margin lies in [0, 2): a goal of 2 or more no loop can meet.
    if !(g.min_disk >= 0.0 && g.min_disk < 2.0) {
        return Err(Error::input(
            "--min-disk",
            format!(
                "{} must lie in [0, 2) (no loop has a disk margin of 2)",
                g.min_disk
            ),
        ));
    }
    if !(g.min_delay >= 0.0 && g.min_delay.is_finite()) {
        return Err(Error::input(
            "--min-delay",
            format!("{} must be a non-negative number of seconds", g.min_delay),
        ));
    }
    if spec.objective != Objective::Itse && g != Goals::default() {
        return Err(Error::input(
            "--objective",
            format!(
                "the hard goals (--max-variation, --max-hf, --min-disk, --min-delay) are the \
                 default objective's (itse), not `{}`'s",
                spec.objective.name()
            ),
        ));
    }
    if spec.held_out == 0 {
        return Err(Error::input("--held-out", "must be at least 1"));
    }
    for (flag, value, cap) in [
        ("--samples", spec.samples, MAX_SAMPLES),
        ("--held-out", spec.held_out, MAX_SAMPLES),
        ("--particles", spec.particles, MAX_PARTICLES),
        ("--budget", spec.budget, MAX_BUDGET),
    ] {
        if value > cap {
            return Err(Error::input(
                flag,
                format!("{value} is more than the tuner takes ({cap})"),
            ));
        }
    }
    for (flag, w) in [
        ("--spread", spec.spread),
        ("--train-spread", spec.training_spread()),
    ] {
        if !(w > 0.0 && w < 1.0) {
            return Err(Error::input(flag, format!("{w} must lie in (0, 1)")));
        }
    }
    if spec.particles < 2 || spec.budget < 2 * spec.particles {
        return Err(Error::input(
            "--budget",
            format!(
                "{} evaluations is less than two rounds of the swarm of {}",
                spec.budget, spec.particles
            ),
        ));
    }
    let count = AtomicUsize::new(0);
    let met = Mutex::new(Vec::new());
    let table = base_table(base)?;
    let family = Family::new(base, spec.controller);
    let mut problem = Problem {
        base,
        family,
        met: &met,
        limits: None,
        table: &table,
        spec,
        count: &count,
        progress,
    };
    // The untuned design first: its torque's variation and power above 10 Hz are the goals'
    // defaults; then its cost under the goals.
    // Over the samples where it stays up; a design that falls in more than half of them gives
    // no torque goal (a fall's torque is not a robot's): then only --max-variation and
    // --max-hf bound the torque.
    let first = problem.evaluate(&table)?;
    let g = spec.goals;
    let own = first
        .upright_torque
        .filter(|_| 2 * first.upright >= first.samples)
        .map_or((f64::INFINITY, 1.0), |(v, h)| {
            (TORQUE_GOAL_SHARE * v, TORQUE_GOAL_SHARE * h)
        });
    problem.limits = Some(Limits {
        max_variation: g.max_variation.unwrap_or(own.0),
        max_hf: g.max_hf.unwrap_or(own.1),
        min_disk: g.min_disk,
        min_delay: g.min_delay,
    });
    // The goals change only the default objective's cost: the others keep the first pass.
    let untuned = if spec.objective == Objective::Itse {
        problem.evaluate(&table)?
    } else {
        first
    };
    let n = family.dimension();
    let swarm = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), spec.particles)
        .with_rng_generator(Xoshiro256PlusPlus::seed_from_u64(spec.seed));
    let iterations = (spec.budget / spec.particles).saturating_sub(1) as u64;
    let result = Executor::new(problem, swarm)
        .configure(|s| s.max_iters(iterations))
        .run()
        .map_err(|e| Error::Numerical(format!("the search failed: {e}")))?;
    let best = result
        .state()
        .get_best_param()
        .map(|p| p.position.clone())
        .ok_or_else(|| Error::Numerical("the search found no design".into()))?;
    let searched_values = family.values(&best);
    let searched = apply(&table, spec.controller, &searched_values);
    let found = problem.evaluate(&searched)?;
    // Never worse than the start: when no design the search met beats the untuned one on
    // the objective, the untuned design is the result.
    let kept = untuned.cost <= found.cost;
    let (tuned, eval) = if kept {
        let mut t = table.clone();
        t.insert(
            "controllers".into(),
            toml::Value::Array(vec![toml::Value::String(spec.controller.name().into())]),
        );
        (t, untuned)
    } else {
        (searched, found)
    };
    let limits = problem.limits.unwrap_or(Limits {
        max_variation: f64::INFINITY,
        max_hf: 1.0,
        min_disk: 0.0,
        min_delay: 0.0,
    });
    let evaluations = count.load(Ordering::Relaxed);
    let met = std::mem::take(
        &mut *met
            .lock()
            .map_err(|_| Error::Numerical("a candidate's evaluation panicked".into()))?,
    );
    let untuned_margins = loop_margins(base, spec.controller)?;
    let written = (!kept).then_some(searched_values.as_slice());
    let front = trade_off_front(
        &problem,
        met,
        written,
        Point {
            values: Vec::new(),
            eval: untuned,
            margins: untuned_margins,
            written: kept,
        },
    )?;
    Ok(Search {
        base,
        spec,
        table,
        tuned,
        unit: best,
        values: if kept { Vec::new() } else { searched_values },
        eval,
        untuned,
        kept,
        limits,
        evaluations,
        front,
    })
}

/// The front of the designs the search `met` (see [`front`]'s docs): the written design's
/// values `written` among its rows, marked.
fn trade_off_front(
    problem: &Problem<'_>,
    mut met: Vec<(Vec<f64>, Evaluation)>,
    written: Option<&[f64]>,
    untuned: Point,
) -> Result<Front> {
    use rayon::prelude::*;
    // The order the swarm's threads finished in is not the search's: sort, and keep one of
    // each design.
    met.sort_by(|a, b| front::by_values(&a.0, &b.0));
    met.dedup_by(|a, b| a.0 == b.0);
    let simulated: Vec<[f64; 3]> = met.iter().map(|(_, e)| front::simulated(e)).collect();
    let mut chosen = vec![false; met.len()];
    for i in front::non_dominated(&simulated) {
        chosen[i] = true;
    }
    for (c, (v, e)) in chosen.iter_mut().zip(&met) {
        *c |= e.margins.is_some() || written == Some(v.as_slice());
    }
    let kind = problem.spec.controller;
    let points: Vec<Point> = met
        .into_par_iter()
        .zip(chosen)
        .filter(|(_, c)| *c)
        .map(|((values, eval), _)| {
            let margins = match eval.margins {
                Some(m) => m,
                None => loop_margins(
                    &problem.scenario(&apply(problem.table, kind, &values))?,
                    kind,
                )?,
            };
            Ok(Point {
                written: written == Some(values.as_slice()),
                values,
                eval,
                margins,
            })
        })
        .collect::<Result<Vec<Point>>>()?;
    let on_front = Front::select(&points);
    let rows = points
        .into_iter()
        .enumerate()
        .filter(|(i, p)| p.written || on_front.contains(i))
        .map(|(_, p)| p)
        .collect();
    Ok(Front::new(kind, rows, untuned))
}

impl Search<'_> {
    /// Refuses a result that is not a design a robot can take, else runs the held-out check
    /// and writes the tuned scenario's text.
    ///
    /// # Errors
    /// [`Error::Numerical`] when no design tried stays upright in every sample (the message
    /// gives the best one found); [`Error::InvalidInput`] naming the goal's flag when no design
    /// tried meets every hard goal (with the best one's numbers); as [`judge`].
    pub fn finish(self) -> Result<Tuned> {
        let Search {
            base,
            spec,
            table,
            tuned,
            unit,
            values,
            eval,
            untuned,
            kept,
            limits,
            evaluations,
            front,
        } = self;
        if eval.upright < eval.samples {
            return Err(Error::Numerical(format!(
                "no design tried stays upright in all {} samples: the best holds {} of them \
             (mean pitch ITSE {:.4}); the hardware may not allow `{}` to balance — try a \
             larger budget, or more torque",
                eval.samples,
                eval.upright,
                eval.itse[1],
                spec.controller.name()
            )));
        }
        // A bisecting objective whose every design, the untuned one too, fails at the bisection's
        // easy end (the least period, twice the torque limit) has measured nothing.
        if eval.cost >= INFEASIBLE && spec.objective != Objective::Itse {
            return Err(Error::Numerical(format!(
                "no design tried stays upright in all {} samples anywhere on the {} objective's \
             search: the hardware may not allow `{}` to balance — try a larger budget, or \
             more torque",
                eval.samples,
                spec.objective.name(),
                spec.controller.name()
            )));
        }
        if spec.objective == Objective::Itse
            && let Some(goal) = eval.missed
        {
            return Err(Error::input(
                goal,
                format!(
                    "no design tried meets every hard goal: the best (upright in all {} samples, \
                 mean pitch ITSE {:.5}, torque variation {:.0} N·m/s, power above 10 Hz {:.0} %) \
                 misses {goal} (goals: variation ≤ {:.0} N·m/s, above 10 Hz ≤ {:.0} %, disk \
                 margin ≥ {}, delay margin ≥ {} ms); relax it, or give a larger budget",
                    eval.samples,
                    eval.itse[1],
                    eval.variation,
                    100.0 * eval.hf_share,
                    limits.max_variation,
                    100.0 * limits.max_hf,
                    limits.min_disk,
                    1e3 * limits.min_delay
                ),
            ));
        }
        // The held-out check: both designs on samples the search never saw.
        let held = |t: &toml::Table| {
            judge(
                &scenario_of(t, &base.origin)?,
                spec.controller,
                spec.held_out,
                spec.spread,
                held_out_seed(spec.seed),
            )
        };
        let held_tuned = held(&tuned)?;
        let held_untuned = held(&table)?;
        let header = format!(
            "# Tuned by `twip tune --controller {}` from {} (twip {}).\n\
         # objective: {} (trained on M = {} samples, parameters × (1 ± {}) uniform but g, seed {}).\n\
         # budget: {} evaluations (particle swarm of {}, seed {}); {} made.\n\
         # tuned:   {} of {} upright, mean ITSE x1 {:.5}, x3 {:.5}, x5 {:.5}{}.\n\
         # untuned: {} of {} upright, mean ITSE x1 {:.5}, x3 {:.5}, x5 {:.5}{}.\n\
         {}\
         # held out: {} samples (× (1 ± {}), seed {}) the search never saw, nominal margins:\n\
         # {}\n\
         # {}\n\
         # The [design] below is the one design of this file: every controller listed runs it.\n\n",
            spec.controller.name(),
            base.origin.display(),
            env!("CARGO_PKG_VERSION"),
            spec.objective.describe(),
            spec.samples,
            (spec.training_spread() * 1e9).round() / 1e9,
            spec.seed,
            spec.budget,
            spec.particles,
            spec.seed,
            evaluations,
            eval.upright,
            eval.samples,
            eval.itse[0],
            eval.itse[1],
            eval.itse[2],
            eval.measure
                .map_or(String::new(), |m| format!(", measure {m:.6}")),
            untuned.upright,
            untuned.samples,
            untuned.itse[0],
            untuned.itse[1],
            untuned.itse[2],
            untuned
                .measure
                .map_or(String::new(), |m| format!(", measure {m:.6}")),
            if spec.objective == Objective::Itse {
                format!(
                    "# hard goals: {}, disk margin ≥ {} and delay margin ≥ {} ms (each wheel).\n",
                    if limits.max_variation.is_finite() || limits.max_hf < 1.0 {
                        format!(
                            "torque variation ≤ {:.1} N·m/s and power above 10 Hz ≤ {:.1} % (the \
                         samples' means)",
                            limits.max_variation,
                            100.0 * limits.max_hf
                        )
                    } else {
                        format!(
                            "no torque goal (the untuned design stays up in {} of {} training \
                         samples: a fall's torque is no robot's)",
                            untuned.upright, untuned.samples
                        )
                    },
                    limits.min_disk,
                    1e3 * limits.min_delay
                )
            } else {
                String::new()
            } + if kept {
                "# kept: no design the search met beats the untuned one; this is the untuned design.\n"
            } else {
                ""
            },
            spec.held_out,
            spec.spread,
            held_out_seed(spec.seed),
            held_tuned.line("tuned"),
            held_untuned.line("untuned"),
        );
        let body = toml::to_string(&tuned)
            .map_err(|e| Error::Numerical(format!("the tuned scenario as TOML: {e}")))?;
        Ok(Tuned {
            text: header + &body,
            unit,
            best: eval,
            untuned,
            evaluations,
            kept,
            held_tuned,
            held_untuned,
            values,
            front,
        })
    }
}

/// A row of a front written as a scenario ([`from_front`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FromFront {
    /// The scenario, as TOML (comment block first).
    pub text: String,
    /// The row's design in the held-out samples.
    pub held: Judged,
    /// The untuned design in the same samples.
    pub held_untuned: Judged,
}

/// The base scenario with the design of row `k` of the front `path` (read as `row`), judged
/// on `spec`'s held-out samples beside the untuned design, as [`tune`] judges its result.
///
/// # Errors
/// [`Error::InvalidInput`] naming `--controller` when `spec.controller` is not the front's;
/// [`Error::Scenario`] when the row's design cannot be built for the base scenario; as
/// [`judge`].
pub fn from_front(
    base: &Scenario,
    row: &front::FrontRow,
    path: &std::path::Path,
    k: usize,
    spec: &TuneSpec,
) -> Result<FromFront> {
    if row.kind != spec.controller {
        return Err(Error::input(
            "--controller",
            format!(
                "`{}`, but the front {} is of `{}`",
                spec.controller.name(),
                path.display(),
                row.kind.name()
            ),
        ));
    }
    let table = base_table(base)?;
    let chosen = apply(&table, row.kind, &row.values);
    let text = toml::to_string(&chosen)
        .map_err(|e| Error::Numerical(format!("the scenario as TOML: {e}")))?;
    let scenario = Scenario::from_toml(&text, &base.origin)?;
    let held = |s: &Scenario| {
        judge(
            s,
            row.kind,
            spec.held_out,
            spec.spread,
            held_out_seed(spec.seed),
        )
    };
    let judged = held(&scenario)?;
    let held_untuned = held(base)?;
    let measures: Vec<String> = row
        .measures
        .iter()
        .filter(|(c, _)| c != "row" && c != "controller")
        .map(|(c, v)| format!("{c} {v}"))
        .collect();
    let header = format!(
        "# Row {k} of the front {} (`twip tune --from-front`, twip {}), for `{}` from {}.\n\
         # in the search's samples: {}.\n\
         # held out: {} samples (× (1 ± {}), seed {}), nominal margins:\n\
         # {}\n\
         # {}\n\
         # The [design] below is the one design of this file: every controller listed runs it.\n\n",
        path.display(),
        env!("CARGO_PKG_VERSION"),
        row.kind.name(),
        base.origin.display(),
        measures.join(", "),
        spec.held_out,
        spec.spread,
        held_out_seed(spec.seed),
        judged.line("row"),
        held_untuned.line("untuned"),
    );
    Ok(FromFront {
        text: header + &text,
        held: judged,
        held_untuned,
    })
}
