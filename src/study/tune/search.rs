//! The search: the particle swarm over the design box ([`search`]), the untuned design's
//! values and goals first, then the trade-off front and the result ([`Search::finish`]).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use argmin::core::{Executor, State};
use argmin::solver::particleswarm::ParticleSwarm;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::sim::indices::output::{PITCH, POSITION, YAW};
use crate::study::scenario::Scenario;
use crate::study::scenario::written::{comment_path, scenario_text};
use crate::study::stop::Stop;

use super::design::{Family, apply};
use super::evaluate::{
    Evaluation, INFEASIBLE, Judged, Problem, base_table, judge, loop_margins, scenario_of,
};
use super::front::{self, Front, Point};
use super::{Limits, Objective, TORQUE_GOAL_SHARE, TuneSpec, held_out_seed};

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
    /// The written design's values ([`super::design::Family::columns`]; empty when the untuned
    /// design was kept).
    pub values: Vec<f64>,
    /// The trade-off front of the designs the search met.
    pub front: Front,
    /// Why the search stopped: [`Stop::Converged`] when the best design did not change over
    /// the last quarter of at least four generations, [`Stop::Budget`] when it was still
    /// changing (or the budget allowed fewer generations), [`Stop::Infeasible`] when no design tried meets the hard
    /// goals: then `text` is empty (nothing to write) and `infeasible` says why.
    pub stop: Stop,
    /// Why no design is feasible, with the best one's numbers (for [`Stop::Infeasible`]).
    pub infeasible: Option<String>,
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
    /// Converged or budget, as the swarm's last generations say.
    stop: Stop,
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
                "controller",
                format!(
                    "`{}`: the tuner tunes state_feedback, lqr, ismc and ismc_antiwindup",
                    other.name()
                ),
            ));
        }
    }
    spec.validate()?;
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
    // The swarm has no convergence test of its own: a best that stood still over the last
    // quarter of at least four generations has converged; one still moving, or a budget of
    // fewer generations (the smallest, two rounds, has one after the first), ran out.
    let state = result.state();
    let (iter, last_best) = (state.get_iter(), state.get_last_best_iter());
    let stop = if iter >= 4 && iter - last_best >= iter / 4 {
        Stop::Converged
    } else {
        Stop::Budget
    };
    let best = state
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
        stop,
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
            stop,
            front,
        } = self;
        let infeasible = if eval.upright < eval.samples {
            Some(format!(
                "no design tried stays upright in all {} samples: the best holds {} of them \
             (mean pitch ITSE {:.4}); the hardware may not allow `{}` to balance — try a \
             larger budget, or more torque",
                eval.samples,
                eval.upright,
                eval.itse[PITCH],
                spec.controller.name()
            ))
        } else if eval.cost >= INFEASIBLE && spec.objective != Objective::Itse {
            // A bisecting objective whose every design, the untuned one too, fails at the
            // bisection's easy end (the least period, twice the torque limit) has measured
            // nothing.
            Some(format!(
                "no design tried stays upright in all {} samples anywhere on the {} objective's \
             search: the hardware may not allow `{}` to balance — try a larger budget, or \
             more torque",
                eval.samples,
                spec.objective.name(),
                spec.controller.name()
            ))
        } else if let (Objective::Itse, Some(goal)) = (spec.objective, eval.missed) {
            Some(format!(
                "no design tried meets every hard goal: the best (upright in all {} samples, \
                 mean pitch ITSE {:.5}, torque variation {:.0} N·m/s, power above 10 Hz {:.0} %) \
                 misses `{goal}` (goals: variation ≤ {:.0} N·m/s, above 10 Hz ≤ {:.0} %, disk \
                 margin ≥ {}, delay margin ≥ {} ms); relax it, or give a larger budget",
                eval.samples,
                eval.itse[PITCH],
                eval.variation,
                100.0 * eval.hf_share,
                limits.max_variation,
                100.0 * limits.max_hf,
                limits.min_disk,
                1e3 * limits.min_delay
            ))
        } else {
            None
        };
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
         # {}.\n\
         # budget: {} evaluations (particle swarm of {}, seed {}); {} made.\n\
         # tuned:   {} of {} upright, mean ITSE x1 {:.5}, x3 {:.5}, x5 {:.5}{}.\n\
         # untuned: {} of {} upright, mean ITSE x1 {:.5}, x3 {:.5}, x5 {:.5}{}.\n\
         {}\
         # held out: {} samples (× (1 ± {}), seed {}) the search never saw, nominal margins:\n\
         # {}\n\
         # {}\n\
         # The [design] below is the one design of this file: every controller listed runs it.\n\n",
            spec.controller.name(),
            comment_path(&base.origin),
            env!("CARGO_PKG_VERSION"),
            spec.objective.describe(),
            spec.samples,
            (spec.training_spread() * 1e9).round() / 1e9,
            spec.seed,
            super::precision_note(base),
            spec.budget,
            spec.particles,
            spec.seed,
            evaluations,
            eval.upright,
            eval.samples,
            eval.itse[POSITION],
            eval.itse[PITCH],
            eval.itse[YAW],
            eval.measure
                .map_or(String::new(), |m| format!(", measure {m:.6}")),
            untuned.upright,
            untuned.samples,
            untuned.itse[POSITION],
            untuned.itse[PITCH],
            untuned.itse[YAW],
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
        Ok(Tuned {
            text: match infeasible {
                Some(_) => String::new(),
                None => scenario_text(&header, &tuned, &base.origin)?,
            },
            unit,
            best: eval,
            untuned,
            evaluations,
            kept,
            held_tuned,
            held_untuned,
            values,
            front,
            stop: if infeasible.is_some() {
                Stop::Infeasible
            } else {
                stop
            },
            infeasible,
        })
    }
}

impl Tuned {
    /// The result as `twip tune --json` prints it: `stop`, the design found (its columns and
    /// values; the untuned one's when kept), how it and the untuned design did in the
    /// training and the held-out samples, and `infeasible`'s reason where there is one.
    #[must_use]
    pub fn to_json(&self, kind: ControllerKind) -> serde_json::Value {
        let training = |e: &Evaluation| {
            serde_json::json!({
                "upright": e.upright,
                "samples": e.samples,
                "itse": e.itse,
                "cost": e.cost,
                "measure": e.measure,
                "variation": e.variation,
                "hf_share": e.hf_share,
                "missed": e.missed,
            })
        };
        let held = |j: &Judged| {
            j.fields()
                .into_iter()
                .map(|(n, v)| (n.to_string(), serde_json::json!(v)))
                .collect::<serde_json::Map<_, _>>()
        };
        serde_json::json!({
            "stop": self.stop.name(),
            "infeasible": self.infeasible,
            "controller": kind.name(),
            "evaluations": self.evaluations,
            "kept": self.kept,
            "design": Family::columns(kind)
                .into_iter()
                .zip(self.values.iter().copied())
                .map(|(n, v)| (n.to_string(), serde_json::json!(v)))
                .collect::<serde_json::Map<_, _>>(),
            "unit": self.unit,
            "best": training(&self.best),
            "untuned": training(&self.untuned),
            "held_out": {"tuned": held(&self.held_tuned), "untuned": held(&self.held_untuned)},
            "written": !self.text.is_empty(),
        })
    }
}
