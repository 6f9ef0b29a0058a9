//! A candidate's evaluation: its Monte-Carlo samples through the sweep engine, its margins,
//! the cost the swarm minimises ([`Problem`]), and the held-out judgement ([`judge`]).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use argmin::core::CostFunction;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::sim::indices::output::{PITCH, POSITION, YAW};
use crate::study::margins::{ControllerMargins, margins};
use crate::study::scenario::Scenario;
use crate::study::sweep::{Spread, SweepSpec, run_sweep};

use super::design::{Family, apply};
use super::{Limits, MISSED_GOAL, Objective, POSITION_WEIGHT, TuneSpec};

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

/// The scenario of a candidate's TOML, read as if from `origin` (the base scenario's file).
pub(super) fn scenario_of(table: &toml::Table, origin: &std::path::Path) -> Result<Scenario> {
    let text = toml::to_string(table)
        .map_err(|e| Error::Numerical(format!("the tuned scenario as TOML: {e}")))?;
    Scenario::from_toml(&text, origin)
}

/// The tuning problem: the base scenario's TOML and what to evaluate.
#[derive(Clone, Copy)]
pub(super) struct Problem<'a> {
    pub(super) base: &'a Scenario,
    /// The box searched.
    pub(super) family: Family,
    /// Every design evaluated in the search: its values and how it did.
    pub(super) met: &'a Mutex<Vec<(Vec<f64>, Evaluation)>>,
    /// The hard goals, once the untuned design has given its values (`None` before).
    pub(super) limits: Option<Limits>,
    pub(super) table: &'a toml::Table,
    pub(super) spec: &'a TuneSpec,
    pub(super) count: &'a AtomicUsize,
    pub(super) progress: &'a (dyn Fn(usize) + Sync),
}

/// The least cost of a candidate that falls in a sample (plus 1000 × the share that fell).
pub(super) const INFEASIBLE: f64 = 100.0;

/// The cost of a candidate that is not a valid design.
pub(super) const INVALID: f64 = 1e4;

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
        let mix = e.itse[PITCH] + POSITION_WEIGHT * (e.itse[POSITION] + e.itse[YAW]);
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
            e.missed = Some("max_variation");
        } else if e.hf_share > g.max_hf {
            e.missed = Some("max_hf");
        }
        let margins = if torque > 0.0 {
            1.0
        } else {
            let measured = loop_margins(s, self.spec.controller)?;
            e.margins = Some(measured);
            match measured {
                None => {
                    e.missed = Some("min_disk");
                    2.0
                }
                Some((disk, delay)) => {
                    if disk < g.min_disk {
                        e.missed = Some("min_disk");
                    } else if delay < g.min_delay {
                        e.missed = Some("min_delay");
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
    pub(super) fn scenario(&self, table: &toml::Table) -> Result<Scenario> {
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
    pub(super) fn evaluate(&self, table: &toml::Table) -> Result<Evaluation> {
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
                // The least effort: the torque limit, or a DC motor's supply voltage.
                let key = s
                    .hardware
                    .map_or("torque_limit", |h| h.actuator.effort_key());
                let limit = s
                    .hardware
                    .and_then(|h| h.actuator.value_of(key))
                    .unwrap_or(10.0);
                let found = self.bisect((2.0 * limit, 0.0), 7, |l| {
                    let t = self.with(table, "actuator", key, l);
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
pub(super) fn samples_spec(
    kind: ControllerKind,
    samples: usize,
    spread: f64,
    seed: u64,
) -> SweepSpec {
    SweepSpec::monte_carlo(samples, Spread::Uniform(spread), seed).with_controllers(vec![kind])
}

/// The disk and delay margins of `kind`'s nominal loop in `s`, each the least over both
/// wheels (a delay margin is infinite when |L| never crosses 1); `None` when the loop has no
/// margins (unstable, or not a linear law).
pub(super) fn loop_margins(s: &Scenario, kind: ControllerKind) -> Result<Option<(f64, f64)>> {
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
pub(super) fn tally(rows: &[crate::study::sweep::SweepRow]) -> Evaluation {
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
            ("pitch_itse", self.itse[PITCH]),
            ("position_itse", self.itse[POSITION]),
            ("yaw_itse", self.itse[YAW]),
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
            self.itse[PITCH],
            self.itse[POSITION],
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
pub(super) fn base_table(base: &Scenario) -> Result<toml::Table> {
    base.source
        .parse::<toml::Table>()
        .map_err(|e| Error::Scenario {
            path: base.origin.clone(),
            message: format!("the scenario's TOML cannot be re-read: {e}"),
        })
}
