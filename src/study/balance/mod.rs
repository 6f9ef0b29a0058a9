//! The balancing task for learning agents: N robots of a [`Fleet`] with their episodes — an
//! action per robot (for the torque kind in [−1, 1]² scaled to the torque limit; for a DC
//! motor or a speed loop the command itself, in volts or rad/s within ±its limit), the observation (the state or the
//! sensors' reading), a bounded reward, terminated (a fall, or a state no longer finite) and
//! truncated (the episode's length), and Gymnasium's autoreset modes. The Python binding's
//! `Balance` (and so `twip/Balance-v0`) is this type with numpy around it; a Rust agent can
//! step it the same way.
//!
//! Each robot has its own episode generator (ChaCha8, [`BalanceTask::seed`]); an episode's
//! draws come in a fixed order whatever is randomised (19 uniforms in [−1, 1): six for x0,
//! eleven for the parameters' factors, one for the delay, one for the noise; then 64 bits for
//! the sensor stream), so robot i seeded s is the single env seeded s, step for step.

use std::f64::consts::FRAC_PI_2;

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::lti::pack::{Mask, Pack};
use crate::plant::model::Input;
use crate::study::fleet::{Fleet, Start};

mod episode;
mod reward;
pub use episode::{DRIVE_KEYS, Exact, Randomize};
pub use reward::{ACTION_WEIGHT, BOUND, WEIGHTS, bounded, bounded_lanes, reward, rewards};

/// The largest |x1|, |x3|, |x5| of a reset state: the paper's x0 (the rates start at zero).
pub const RESET_BOUND: [f64; 6] = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0];

/// The task's default robot as scenario text: the paper's plant (Table 1, the defaults),
/// 200 Hz, no delay, motors limited to ±10 N·m (`twip/Balance-v0` without `scenario=`).
pub const DEFAULT_ROBOT: &str = r#"name = "balance"
controllers = ["state_feedback"]

[simulation]
dt = 0.001
t_end = 10.0
x0 = [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]

[sampling]
period = 0.005
delay = 0.0

[actuator]
torque_limit = 10.0
"#;

/// The command an action of 1 (torque kind) or the action space's bound (the others) is when
/// the scenario's motors have no limit, in the command's unit.
pub const DEFAULT_LIMIT: f64 = 10.0;

/// What happens after an episode ends (Gymnasium's autoreset modes; `None` for the single
/// env, which its caller resets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// The caller resets.
    None,
    /// The step after the end starts the next episode (its action ignored).
    NextStep,
    /// The step that ends an episode starts the next, reporting the final observation.
    SameStep,
}

impl crate::names::ClosedSet for Autoreset {
    const WHAT: &'static str = "autoreset_mode";

    fn all() -> &'static [Self] {
        &Autoreset::ALL
    }

    fn name_of(self) -> &'static str {
        self.name()
    }
}

impl Autoreset {
    /// Every mode.
    pub const ALL: [Autoreset; 3] = [Autoreset::None, Autoreset::NextStep, Autoreset::SameStep];

    /// `none`, `next_step`, `same_step`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Autoreset::None => "none",
            Autoreset::NextStep => "next_step",
            Autoreset::SameStep => "same_step",
        }
    }

    /// The mode called `name` (or Gymnasium's `NextStep` and `SameStep`).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`autoreset_mode`) for another name, naming every mode.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "NextStep" => Ok(Autoreset::NextStep),
            "SameStep" => Ok(Autoreset::SameStep),
            _ => <Self as crate::names::ClosedSet>::parse(name),
        }
    }
}

/// What the agent observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observe {
    /// The state x1..x6.
    State,
    /// The sensors' reading y1..y3 (noise, bias and quantisation of the scenario).
    Sensors,
}

crate::names::closed_set!(Observe, "observe");

impl Observe {
    /// Every choice.
    pub const ALL: [Observe; 2] = [Observe::State, Observe::Sensors];

    /// `state` or `sensors`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Observe::State => "state",
            Observe::Sensors => "sensors",
        }
    }

    /// The observation's width.
    #[must_use]
    pub fn width(self) -> usize {
        match self {
            Observe::State => 6,
            Observe::Sensors => 3,
        }
    }
}

/// What a step writes: each robot's observation (row-major, [`BalanceTask::width`] wide),
/// reward, terminated and truncated, and for same-step autoresets the final observations of
/// the episodes that ended with their mask.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepBuffers {
    /// The observations after the step.
    pub obs: Vec<f64>,
    /// The rewards.
    pub rewards: Vec<f64>,
    /// A fall, or a state no longer finite.
    pub terminated: Vec<bool>,
    /// The episode's length reached.
    pub truncated: Vec<bool>,
    /// Same-step autoresets: the final observations and which robots have one.
    pub finals: Option<(Vec<f64>, Vec<bool>)>,
}

/// N robots' episodes (see the module docs).
pub struct BalanceTask {
    fleet: Fleet,
    rngs: Vec<ChaCha8Rng>,
    /// Steps of each robot's episode.
    steps: Vec<u64>,
    /// The robots whose episode ended at the last step (next-step autoreset).
    done: Vec<bool>,
    /// Whether each robot has been reset once: a step before that is refused.
    started: Vec<bool>,
    randomize: Randomize,
    observe: Observe,
    max_steps: u64,
    autoreset: Autoreset,
    /// The bound of an action (1 for the torque kind, the command's limit for the others)
    /// and the factor from an action to the command (the limit, or 1).
    bound: f64,
    scale: f64,
    /// The clipped actions of the step.
    actions: Vec<[f64; 2]>,
}

impl BalanceTask {
    /// The task over `fleet`'s robots, generator i seeded with i.
    #[must_use]
    pub fn new(
        fleet: Fleet,
        randomize: Randomize,
        observe: Observe,
        max_steps: Option<u64>,
        autoreset: Autoreset,
    ) -> Self {
        let n = fleet.len();
        let limit = fleet.command_limit().unwrap_or(DEFAULT_LIMIT);
        let torque = fleet.actuator_kind() == crate::plant::actuator::ActuatorKind::Torque;
        let (bound, scale) = if torque { (1.0, limit) } else { (limit, 1.0) };
        BalanceTask {
            bound,
            scale,
            fleet,
            rngs: (0..n as u64).map(ChaCha8Rng::seed_from_u64).collect(),
            steps: vec![0; n],
            done: vec![false; n],
            started: vec![false; n],
            randomize,
            observe,
            max_steps: max_steps.unwrap_or(u64::MAX),
            autoreset,
            actions: vec![[0.0; 2]; n],
        }
    }

    /// The robots.
    #[must_use]
    pub fn fleet(&self) -> &Fleet {
        &self.fleet
    }

    /// The observation's width (6 for the state, 3 for the sensors).
    #[must_use]
    pub fn width(&self) -> usize {
        self.observe.width()
    }

    /// The command's limit in its unit ([`BalanceTask::command_unit`]): the motors' limit,
    /// [`DEFAULT_LIMIT`] without one. For the torque kind an action of 1 commands it; for the
    /// others the action is the command, within ± this.
    #[must_use]
    pub fn command_limit(&self) -> f64 {
        self.bound * self.scale
    }

    /// The bound of the action space: each action entry is within ± this (1 for the torque
    /// kind, the command's limit for a DC motor or a speed loop).
    #[must_use]
    pub fn action_bound(&self) -> f64 {
        self.bound
    }

    /// The command's unit: `N·m`, `V` or `rad/s`.
    #[must_use]
    pub fn command_unit(&self) -> &'static str {
        self.fleet.actuator_kind().command_unit()
    }

    /// Seeds robot i's episode generator with `seeds[i]`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`seed`) unless there is one seed per robot.
    pub fn seed(&mut self, seeds: &[u64]) -> Result<()> {
        if seeds.len() != self.fleet.len() {
            return Err(Error::input(
                "seed",
                format!("{} seeds for {} envs", seeds.len(), self.fleet.len()),
            ));
        }
        self.rngs = seeds
            .iter()
            .map(|&s| ChaCha8Rng::seed_from_u64(s))
            .collect();
        Ok(())
    }

    /// The draws of robot i's next episode from its generator.
    fn draw(&mut self, i: usize) -> Start {
        let rng = &mut self.rngs[i];
        let mut u = [0.0; 19];
        for v in &mut u {
            *v = 2.0 * rng.random::<f64>() - 1.0;
        }
        let stream = rng.next_u64() >> 1;
        let r = &self.randomize;
        // The drive's keys draw after the rest, one uniform each that is randomised, so that
        // an env without them draws as it always did.
        let base = self.fleet.actuator();
        let mut actuator = None;
        for (k, w) in r.actuator.iter().enumerate().filter(|(_, w)| **w > 0.0) {
            let name = DRIVE_KEYS[k];
            let v =
                base.value_of(name).unwrap_or(0.0) * (1.0 + w * (2.0 * rng.random::<f64>() - 1.0));
            actuator = Some(actuator.unwrap_or(base).with(name, v));
        }
        Start {
            actuator,
            x0: std::array::from_fn(|j| RESET_BOUND[j] * u[j]),
            factors: std::array::from_fn(|j| 1.0 + r.spreads[j] * u[6 + j]),
            stream,
            delay: match r.delay {
                None => self.fleet.delay_steps,
                // Uniform over 0..=max steps.
                Some(max) => (((u[17] + 1.0) / 2.0 * (max + 1) as f64) as usize).min(max),
            },
            noise: {
                let s = r.noise.map_or(1.0, |w| 1.0 + w * u[18]);
                self.fleet.noise().map(|v| v * s)
            },
        }
    }

    /// Starts robot i's episode at `start`, writing its first observation to `obs`.
    fn restart(&mut self, i: usize, start: &Start, obs: &mut [f64]) -> Result<()> {
        let y = self.fleet.reset(i, start)?;
        self.steps[i] = 0;
        self.done[i] = false;
        self.started[i] = true;
        let v: &[f64] = match self.observe {
            Observe::Sensors => y.as_slice(),
            Observe::State => &start.x0,
        };
        for (o, v) in obs.iter_mut().zip(v) {
            *o = bounded(*v);
        }
        Ok(())
    }

    /// Starts robot i's next episode from its generator, with `exact` values on top; returns
    /// its start and writes its first observation to `obs`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a robot out of range or an exact delay the sampling refuses;
    /// the fleet's errors for a start it cannot take.
    pub fn start(&mut self, i: usize, exact: &[Exact], obs: &mut [f64]) -> Result<Start> {
        if i >= self.fleet.len() {
            return Err(Error::input(
                "i",
                format!("env {i}: there are {}", self.fleet.len()),
            ));
        }
        let mut start = self.draw(i);
        let nominal = self.fleet.params();
        for e in exact {
            match *e {
                Exact::Param(j, v) => start.factors[j] = v / nominal[j],
                Exact::Delay(d) => {
                    start.delay = self
                        .fleet
                        .delay_steps_of(d)
                        .map_err(|e| Error::input("params: delay", e.to_string()))?;
                }
                Exact::Noise(n) => start.noise = n,
                Exact::Actuator(k, v) => {
                    let base = start.actuator.unwrap_or(self.fleet.actuator());
                    start.actuator = Some(base.with(DRIVE_KEYS[k], v));
                }
            }
        }
        self.restart(i, &start, obs)?;
        Ok(start)
    }

    /// Takes robot i's action `action(i)`, clipped to ±[`BalanceTask::action_bound`], for the
    /// next step.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] before every robot has been reset once, or for an action that
    /// is not finite, naming the robot.
    pub fn take_actions(&mut self, action: impl Fn(usize) -> [f64; 2]) -> Result<()> {
        if let Some(i) = self.started.iter().position(|s| !s) {
            return Err(Error::input(
                "step before reset",
                format!("env {i} has not been reset; call reset() first"),
            ));
        }
        for (i, slot) in self.actions.iter_mut().enumerate() {
            let a = action(i);
            if !(a[0].is_finite() && a[1].is_finite()) {
                return Err(Error::input(
                    format!("actions[{i}]"),
                    format!("{a:?} is not finite"),
                ));
            }
            let bound = self.bound;
            *slot = a.map(|v| v.clamp(-bound, bound));
        }
        Ok(())
    }

    /// The step of every robot after [`BalanceTask::take_actions`], batch by batch: the
    /// period, then each robot's observation, reward, ends and autoreset, into `out`.
    ///
    /// # Errors
    /// The fleet's errors for an autoreset start it cannot take.
    pub fn step(&mut self, out: &mut StepBuffers) -> Result<()> {
        let w = self.width();
        let n = self.fleet.len();
        out.obs.clear();
        out.obs.resize(n * w, 0.0);
        out.rewards.clear();
        out.rewards.resize(n, 0.0);
        out.terminated.clear();
        out.terminated.resize(n, false);
        out.truncated.clear();
        out.truncated.resize(n, false);
        out.finals = None;
        for c in 0..self.fleet.batches() {
            let (actions, scale) = (&self.actions, self.scale);
            self.fleet.advance_batch(c, |i| {
                Input::new(actions[i][0] * scale, actions[i][1] * scale)
            });
            // The batch's rewards, falls and bounded states in lanes; then robot by robot.
            let members = self.fleet.members(c);
            let x = *self.fleet.states_of(c);
            let mut a = [Pack::default(); 2];
            let mut broken = Mask::splat(false);
            for i in members.clone() {
                let l = i - members.start;
                // The reward weighs the action as a share of its bound.
                let b = self.bound;
                (a[0][l], a[1][l]) = (self.actions[i][0] / b, self.actions[i][1] / b);
                broken.set(l, !self.fleet.finite(i));
            }
            // (A NaN pitch is a fall too.)
            let fell = broken | x[2].is_nan() | x[2].abs().ge(Pack::splat(FRAC_PI_2));
            let rewards = rewards(&x, &a, fell);
            let seen = x.map(bounded_lanes);
            for i in members.clone() {
                let l = i - members.start;
                let row = &mut out.obs[i * w..(i + 1) * w];
                if self.autoreset == Autoreset::NextStep && self.done[i] {
                    // The episode ended at the last step: this step starts the next one.
                    let start = self.draw(i);
                    self.restart(i, &start, row)?;
                    continue;
                }
                self.steps[i] += 1;
                let term = fell.get(l);
                let trunc = !term && self.steps[i] >= self.max_steps;
                match self.observe {
                    Observe::Sensors => {
                        let y = self.fleet.read(i);
                        for (o, v) in row.iter_mut().zip(y.iter()) {
                            *o = bounded(*v);
                        }
                    }
                    Observe::State => {
                        for (o, v) in row.iter_mut().zip(&seen) {
                            *o = v[l];
                        }
                    }
                }
                out.rewards[i] = rewards[l];
                (out.terminated[i], out.truncated[i]) = (term, trunc);
                match self.autoreset {
                    Autoreset::NextStep if term || trunc => {
                        // Reset at the next step; until then the robot is parked (its
                        // observation is already written).
                        self.done[i] = true;
                        self.fleet.park(i);
                    }
                    Autoreset::SameStep if term || trunc => {
                        let (final_obs, mask) = out
                            .finals
                            .get_or_insert_with(|| (vec![0.0; n * w], vec![false; n]));
                        final_obs[i * w..(i + 1) * w].copy_from_slice(row);
                        mask[i] = true;
                        let start = self.draw(i);
                        self.restart(i, &start, row)?;
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}
