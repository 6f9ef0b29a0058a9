//! Running a closed loop: [`Run`] steps it from the caller's code, [`simulate`] runs it to
//! the end and accumulates the indices; [`SimConfig`] is the run's step, length and x(0).

use multiversion::multiversion;
use std::f64::consts::FRAC_PI_2;

use crate::error::{Error, Result};
use crate::lti::pack::{PACK, Pack};
use crate::plant::disturbance::Disturbance;
use crate::plant::model::{Input, State, X3};
use crate::plant::trig::TrigPacks;
use crate::sim::indices::{ControlIndices, ErrorIndices, IndexAccumulator, LaneIndices};

use super::closed_loop::{ClosedLoop, LoopState, Sample, measure};
use super::kernel::{self, Lanes};
use super::outcome::Outcome;

/// A run of a closed loop, stepped by the caller: the loop state at t_k = k·dt.
///
/// [`simulate`] is a loop over [`Run::step`]; use `Run` directly to drive the loop from your
/// own code (co-simulation, custom stopping rules). The state is kept in the hot path's
/// coordinates and converted only when asked for ([`Run::state`]).
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    cl: &'a ClosedLoop,
    w: Lanes,
    k: usize,
    dt: f64,
    /// d(t_k).
    d: Input,
    /// The disturbance ahead, evaluated eight stage times at a time ([`Disturbance::at_pack`]):
    /// d(t_j + dt/2) and d(t_(j+1)) for the steps j = `ahead_from`, …, `ahead_from` + 3,
    /// when `ahead_full`.
    ///
    /// [`Disturbance::at_pack`]: crate::plant::disturbance::Disturbance::at_pack
    ahead: [Input; PACK],
    ahead_from: usize,
    ahead_full: bool,
    trig: TrigPacks,
}

/// The steps whose stage times one evaluation of the disturbance ahead covers.
const AHEAD_STEPS: usize = PACK / 2;

/// The disturbance at the later stage times of steps k, …, k + 3, the times computed as the
/// step computes them (t_j + dt/2 with t_j = j·dt, and (j + 1)·dt), in lanes. Compiled for
/// AVX-512, AVX2 + FMA and the baseline like the loop that calls it (the same bits).
#[cfg_attr(
    not(twip_no_avx512),
    multiversion(targets("x86_64+avx512f+avx512dq+avx512vl+avx2+fma", "x86_64+avx2+fma"))
)]
#[cfg_attr(twip_no_avx512, multiversion(targets("x86_64+avx2+fma")))]
fn disturbance_ahead(d: &Disturbance, k: usize, dt: f64, trig: &TrigPacks) -> [Pack; 2] {
    let h = 0.5 * dt;
    let t = Pack::from_fn(|l| {
        let j = k + l / 2;
        if l % 2 == 0 {
            j as f64 * dt + h
        } else {
            (j + 1) as f64 * dt
        }
    });
    d.at_pack(t, trig)
}

impl<'a> Run<'a> {
    /// A run of `cl` from plant state `x0` at t = 0 with step `dt` \[s\].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-positive or non-finite dt, or a non-finite x0.
    pub fn new(cl: &'a ClosedLoop, dt: f64, x0: &State) -> Result<Self> {
        SimConfig::new(dt, dt, *x0)?;
        Ok(Run {
            cl,
            w: cl.kernel.kernel_state(&cl.initial_state(x0)),
            k: 0,
            dt,
            d: cl.disturbance.at(0.0),
            ahead: [Input::zeros(); PACK],
            ahead_from: 0,
            ahead_full: false,
            trig: TrigPacks::new(),
        })
    }

    /// d(t_k + dt/2) and d(t_(k+1)), the disturbance at this step's later stages.
    #[inline(always)]
    fn stage_disturbances(&mut self) -> (Input, Input) {
        if self.cl.disturbance.is_none() {
            return (Input::zeros(), Input::zeros());
        }
        let mut j = self.k.wrapping_sub(self.ahead_from);
        if !self.ahead_full || j >= AHEAD_STEPS {
            self.fill_ahead();
            j = 0;
        }
        (self.ahead[2 * j], self.ahead[2 * j + 1])
    }

    /// Evaluates the disturbance at the later stage times of steps k, …, k + 3
    /// ([`disturbance_ahead`]).
    #[inline(never)]
    fn fill_ahead(&mut self) {
        let k = self.k;
        let d = disturbance_ahead(&self.cl.disturbance, k, self.dt, &self.trig);
        for (l, a) in self.ahead.iter_mut().enumerate() {
            *a = Input::new(d[0][l], d[1][l]);
        }
        self.ahead_from = k;
        self.ahead_full = true;
    }

    /// The time t_k = k·dt of the current state \[s\].
    #[must_use]
    pub fn t(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The number of steps taken.
    #[must_use]
    pub fn steps_taken(&self) -> usize {
        self.k
    }

    /// The loop state (x, q̂, z) at [`Run::t`].
    #[must_use]
    pub fn state(&self) -> LoopState {
        self.cl.kernel.loop_state(&self.w)
    }

    /// The plant state x at [`Run::t`].
    #[must_use]
    pub fn plant_state(&self) -> State {
        kernel::plant_state(&self.w)
    }

    /// The name of the first loop state that is not finite (`x1`..`x6`, `s1`, `s2`,
    /// `q1`..`q3`), if any.
    #[must_use]
    pub fn first_non_finite(&self) -> Option<&'static str> {
        kernel::first_non_finite(&self.w)
    }

    /// Whether every loop state is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        kernel::is_finite(&self.w)
    }

    /// The signals at t_k, after which the run moves on to t_(k+1) by one RK4 step.
    /// Allocates nothing.
    #[inline(always)]
    pub fn step(&mut self) -> Sample {
        let t = self.t();
        // t_(k+1) from the index, not by accumulation; its d is the next step's first.
        let t_next = (self.k + 1) as f64 * self.dt;
        let (d_mid, d_next) = self.stage_disturbances();
        let (next, u) = self
            .cl
            .step(t, t_next, &self.w, self.dt, [self.d, d_mid, d_next]);
        let sample = self.cl.sample(t, &self.w, u, self.d);
        self.w = next;
        crate::lti::flush_tiny(&mut self.w);
        self.d = d_next;
        self.k += 1;
        sample
    }
}

/// The run's length, step and initial plant state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// The fixed step dt \[s\].
    pub dt: f64,
    /// The number of steps; the run covers [0, steps·dt].
    pub steps: usize,
    /// The plant's initial state x(0).
    pub x0: State,
    /// Whether the run tallies the indices of its estimation errors
    /// ([`RunSummary::estimation`]). On from the constructors; a sweep, whose rows do not
    /// report them, turns it off ([`SimConfig::without_estimation_indices`]). Nothing else in
    /// the summary depends on it.
    pub estimation_indices: bool,
}

/// The default cap on the number of steps of one run: 10⁸, about 28 hours simulated at
/// dt = 1 ms, some 15 s of computing and, with every step traced, some 38 GB of CSV.
pub const DEFAULT_MAX_STEPS: u64 = 100_000_000;

/// The size of one trace row, roughly (19 numbers in shortest form), for the cap's message.
pub const TRACE_ROW_BYTES: u64 = 380;

/// `bytes` as a short human figure (kB, MB, GB, TB).
/// A size in bytes in words (`1.500 GB`), for messages.
#[must_use]
pub fn human_bytes(bytes: f64) -> String {
    let units = [("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)];
    for (name, size) in units {
        if bytes >= size {
            return format!("{:.3} {name}", bytes / size);
        }
    }
    format!("{bytes:.0} B")
}

impl SimConfig {
    /// A run over [0, t_end] with step dt and at most [`DEFAULT_MAX_STEPS`] steps; t_end/dt
    /// must be a whole number (to 1e-9).
    ///
    /// # Errors
    /// As [`SimConfig::with_max_steps`].
    pub fn new(dt: f64, t_end: f64, x0: State) -> Result<Self> {
        Self::with_max_steps(dt, t_end, x0, DEFAULT_MAX_STEPS)
    }

    /// A run over [0, t_end] with step dt and at most `max_steps` steps.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming `dt`, `t_end` or `x0[i]`: a dt or t_end that is not a
    /// positive finite number; a dt longer than t_end; more steps than `max_steps` (the message
    /// gives the count and the size a full trace would have); a t_end that is not a whole
    /// number of steps; a non-finite x0.
    pub fn with_max_steps(dt: f64, t_end: f64, x0: State, max_steps: u64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::input("dt", format!("{dt:?} must be > 0")));
        }
        if !(t_end.is_finite() && t_end > 0.0) {
            return Err(Error::input("t_end", format!("{t_end:?} must be > 0")));
        }
        if dt > t_end {
            return Err(Error::input(
                "dt",
                format!("{dt:?} is longer than t_end = {t_end:?}: the run would not take one step"),
            ));
        }
        let n = t_end / dt;
        // A fractional count is that, whatever its size (not "more than the cap").
        if (n - n.round()).abs() > 1e-9 * n.max(1.0) {
            return Err(Error::input(
                "t_end",
                format!("{t_end:?} is not a whole number of steps of dt = {dt:?} ({n} steps)"),
            ));
        }
        if n > max_steps as f64 {
            return Err(Error::input(
                "t_end",
                format!(
                    "{t_end:?} at dt = {dt:?} is {n:.4e} steps, more than the cap of {max_steps} \
                     (a full trace would be about {}); raise simulation.max_steps (or the \
                     step cap the caller gives) to run it",
                    human_bytes(n * TRACE_ROW_BYTES as f64)
                ),
            ));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(
                format!("x0[{i}]"),
                format!("{:?} is not finite", x0[i]),
            ));
        }
        Ok(SimConfig {
            dt,
            steps: n.round() as usize,
            x0,
            estimation_indices: true,
        })
    }

    /// The same run without the indices of the estimation errors: its summary's
    /// `estimation` is `None`, every other field the same bits. About a tenth of a step in
    /// the lane engine (`sim::lanes`).
    #[must_use]
    pub fn without_estimation_indices(self) -> Self {
        SimConfig {
            estimation_indices: false,
            ..self
        }
    }

    /// The end time steps·dt \[s\].
    #[must_use]
    pub fn t_end(&self) -> f64 {
        self.steps as f64 * self.dt
    }
}

/// Receives the samples of a run, one per step (t_0, t_1, …).
pub trait Recorder {
    /// Takes one sample.
    ///
    /// # Errors
    /// Whatever the recorder's sink reports (e.g. an I/O error); the run stops with it.
    fn record(&mut self, sample: &Sample) -> Result<()>;

    /// Takes one sample of a sampled run, with what the controller read and sent at its latest
    /// tick. By default the tick is dropped and the sample recorded as [`Recorder::record`].
    ///
    /// # Errors
    /// As [`Recorder::record`].
    fn record_tick(&mut self, sample: &Sample, tick: &TickInfo) -> Result<()> {
        let _ = tick;
        self.record(sample)
    }
}

/// What a sampled controller read and sent at its latest tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInfo {
    /// The sensors' reading y = (x1, x3, x5) at the tick.
    pub y: crate::plant::model::Output,
    /// The command the law sent (after its torque limit, before the delay and the motors'
    /// torque–speed envelope) [N·m].
    pub cmd: Input,
}

/// Keeps nothing.
impl Recorder for () {
    fn record(&mut self, _: &Sample) -> Result<()> {
        Ok(())
    }
}

/// Keeps every sample in memory.
impl Recorder for Vec<Sample> {
    fn record(&mut self, sample: &Sample) -> Result<()> {
        self.push(*sample);
        Ok(())
    }
}

/// The result of a run: how it ended and its indices over the time it ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// How the run ended.
    pub outcome: Outcome,
    /// Indices of the output errors e = 0 − y for x1, x3, x5.
    pub outputs: [ErrorIndices; 3],
    /// Indices of the estimation errors x − x̂ for x2, x4, x6; `None` when the run was made
    /// without them ([`SimConfig::estimation_indices`]).
    pub estimation: Option<[ErrorIndices; 3]>,
    /// Indices of the commanded torque u.
    pub control: ControlIndices,
    /// The time of the last sample \[s\].
    pub t_last: f64,
    /// The reaching time: the first time the sliding variable has fallen to
    /// [`REACHING_FRACTION`] of its initial size, ‖s(t)‖∞ ≤ 0.1·‖s(0)‖∞ \[s\] (0 when
    /// s(0) = 0, as the ISMC's integral makes it); `None` when it never does.
    pub reaching_time: Option<f64>,
}

/// The fraction of ‖s(0)‖∞ that ends the reaching phase.
pub const REACHING_FRACTION: f64 = 0.1;

/// Finds the reaching time from the samples of s.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Reaching {
    band: Option<f64>,
    at: Option<f64>,
}

impl Reaching {
    /// Takes s at time t.
    #[inline(always)]
    pub(crate) fn push(&mut self, t: f64, s: &nalgebra::Vector2<f64>) {
        let band = *self.band.get_or_insert(REACHING_FRACTION * s.amax());
        if self.at.is_none() && s.amax() <= band {
            self.at = Some(t);
        }
    }

    /// The state of a search that has taken samples: its band and, if reached, the time.
    pub(crate) fn from_parts(band: Option<f64>, at: Option<f64>) -> Self {
        Reaching { band, at }
    }

    /// The reaching time, if s reached the band.
    pub(crate) fn finish(self) -> Option<f64> {
        self.at
    }
}

/// Runs the closed loop from `config.x0`, handing every sample to `recorder`.
///
/// Allocates nothing per step (the recorder aside).
///
/// # Errors
/// Only what the recorder returns; a fall or divergence is an [`Outcome`], not an error.
///
/// Compiled for AVX2 + FMA and the baseline, the former chosen when the CPU has it: the
/// stage's products over the eight rows of `kernel` are elementwise, so ymm registers take
/// them in fewer instructions, with the same bits (nothing is fused or reordered). No AVX-512
/// version: on a Zen 5 EPYC it ran a 500 s run in 71.3 ms against 66.6 for the AVX2 one
/// (minimums of 12 alternated processes, fat LTO; docs/performance.md).
#[multiversion(targets("x86_64+avx2+fma"))]
pub fn simulate<R: Recorder + ?Sized>(
    cl: &ClosedLoop,
    config: &SimConfig,
    recorder: &mut R,
) -> Result<RunSummary> {
    let mut run = Run::new(cl, config.dt, &config.x0)?;
    let mut tally = Tally::new(config);
    for k in 0..=config.steps {
        let sample = run.step();
        recorder.record(&sample)?;
        if let Some(fell) = tally.push(&sample) {
            return Ok(tally.finish(fell));
        }
        if k == config.steps {
            break;
        }
        if !run.is_finite() {
            return Ok(tally.finish(Outcome::NonFinite {
                t: run.t(),
                variable: run.first_non_finite().unwrap_or("state"),
            }));
        }
    }
    Ok(tally.finish(Outcome::Completed))
}

/// The indices of a run, sample by sample: output and estimation errors, the control, the
/// reaching time; and the fall check. Both loops (continuous and sampled) keep one.
///
/// The six error channels (the outputs' x1, x3, x5 and the estimate's x2, x4, x6) are the
/// lanes of one pack, accumulated together by [`LaneIndices`], which does each lane's
/// operations of the scalar [`IndexAccumulator`] in its order: the same bits as six scalar
/// channels, in a fraction of the instructions and with no branch per channel.
#[derive(Debug, Clone)]
pub(crate) struct Tally {
    /// Lanes 0..3 the errors of the outputs, 3..6 those of the estimate (zero when the run
    /// does not tally them).
    errors: LaneIndices<1>,
    /// The control indices.
    control: IndexAccumulator<0>,
    estimating: bool,
    reaching: Reaching,
    t_last: f64,
}

impl Tally {
    /// An empty tally for a run of `config`.
    pub(crate) fn new(config: &SimConfig) -> Self {
        Tally {
            errors: LaneIndices::default(),
            control: IndexAccumulator::new(),
            estimating: config.estimation_indices,
            reaching: Reaching::default(),
            t_last: 0.0,
        }
    }

    /// Takes one sample; `Some(Outcome::Fell)` when the pendulum has fallen there.
    #[inline(always)]
    pub(crate) fn push(&mut self, sample: &Sample) -> Option<Outcome> {
        let t = sample.t;
        self.reaching.push(t, &sample.s);
        let y = measure(&sample.x);
        let mut e = Pack::default();
        (e[0], e[1], e[2]) = (-y[0], -y[1], -y[2]);
        if self.estimating {
            let err = sample.x - sample.xhat;
            // Only the error indices of the estimate are reported.
            (e[3], e[4], e[5]) = (err[1], err[3], err[5]);
        }
        self.errors.push(Pack::splat(t), &[e], None);
        self.control.push(t, &[], &[sample.u[0], sample.u[1]]);
        self.t_last = t;
        (sample.x[X3].abs() >= FRAC_PI_2).then_some(Outcome::Fell {
            t,
            pitch: sample.x[X3],
        })
    }

    /// The run's summary with its outcome.
    pub(crate) fn finish(self, outcome: Outcome) -> RunSummary {
        let channel = |l: usize| self.errors.lane(l).finish().0[0];
        RunSummary {
            outcome,
            outputs: [channel(0), channel(1), channel(2)],
            estimation: self
                .estimating
                .then(|| [channel(3), channel(4), channel(5)]),
            control: self.control.finish().1,
            t_last: self.t_last,
            reaching_time: self.reaching.finish(),
        }
    }
}

/// The summary of a run tallied in a lane engine's lanes: its accumulators as the scalar
/// ones that took the same samples, its reaching search, its last sample time and outcome.
pub(crate) fn lane_summary(
    outputs: IndexAccumulator<3>,
    estimation: Option<IndexAccumulator<3>>,
    reaching: Reaching,
    t_last: f64,
    outcome: Outcome,
) -> RunSummary {
    let (outputs, control) = outputs.finish();
    RunSummary {
        outcome,
        outputs,
        estimation: estimation.map(|e| e.finish().0),
        control,
        t_last,
        reaching_time: reaching.finish(),
    }
}
