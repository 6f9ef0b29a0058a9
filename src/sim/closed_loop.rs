//! The closed loop: plant + reduced-order observer + ISMC integral, integrated by fixed-step
//! RK4 as one system of 11 states (docs/reproduction.md §6).
//!
//! The loop state is X = (x, q̂, z): the plant state x (6), the observer state q̂ (3, Eq. 63)
//! and the ISMC integral z (2, Eq. 48). At every RK4 stage the controller is evaluated on the
//! stage's state, as a fixed-step Simulink solver does:
//!
//! y = C·x,  x̂ = (F + F1·L1)·y + F1·q̂,  u = ISMC(x̂, z),  T = u + d(t),
//! ẋ = f(x, T),  q̂' = Aq·q̂ + Bq·u_obs + Lq·y,  ż = −G·(A·x̂ + B·u_c)
//!
//! where u_obs is the applied torque T or the commanded u ([`ObserverInput`]). That is the
//! definition ([`ClosedLoop::deriv`]); the hot path ([`super::Run`], [`super::simulate`]) steps the same
//! system in the coordinates (x, s, q̂), which RK4 maps one to one, so a stage needs one
//! matrix product and no product before the switching law (`kernel.rs`). Time is
//! t_k = k·dt from the step index. The run stops when the pendulum falls (|x3| ≥ π/2) or the
//! state stops being finite; either is an [`super::Outcome`], never a trace of NaNs.

use nalgebra::Vector2;

use crate::control::design::Design;
use crate::control::ismc::{ControllerKind, Ismc};
use crate::control::observer::TwipObserver;
use crate::error::Result;
use crate::plant::disturbance::Disturbance;
use crate::plant::model::{Input, OUTPUTS, Output, State};
use crate::plant::variation::PlantSchedule;

use super::kernel::{self, Kernel, Lanes};
pub use super::loop_state::{LOOP_STATES, LoopState, ObserverInput};

/// Everything that defines the closed loop apart from the run's length and initial state.
///
/// Built by [`ClosedLoop::new`], which also builds the hot path's constant matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    plant: PlantSchedule,
    observer: TwipObserver,
    controller: Ismc,
    pub(super) disturbance: Disturbance,
    observer_input: ObserverInput,
    pub(super) kernel: Kernel,
}

/// The signals of the loop at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// The plant state x.
    pub x: State,
    /// The estimate x̂.
    pub xhat: State,
    /// The controller's torque u [N·m].
    pub u: Input,
    /// The disturbance d [N·m] (applied torque T = u + d).
    pub d: Input,
    /// The sliding variable s.
    pub s: Vector2<f64>,
}

/// Split a loop state into (x, q̂, z).
#[inline]
fn split(state: &LoopState) -> (State, Output, Vector2<f64>) {
    (
        state.fixed_rows::<6>(0).into_owned(),
        state.fixed_rows::<3>(6).into_owned(),
        state.fixed_rows::<2>(9).into_owned(),
    )
}

impl ClosedLoop {
    /// The closed loop of `plant`, `observer` and `controller` under `disturbance`.
    #[must_use]
    pub fn new(
        plant: PlantSchedule,
        observer: TwipObserver,
        controller: Ismc,
        disturbance: Disturbance,
        observer_input: ObserverInput,
    ) -> Self {
        ClosedLoop {
            plant,
            observer,
            controller,
            disturbance,
            observer_input,
            kernel: Kernel::new(&observer, &controller, observer_input),
        }
    }

    /// The closed loop of a design's observer and its law for `kind` ([`Design::controller`])
    /// on `plant`, with a disturbance and an observer input.
    ///
    /// # Errors
    /// As [`Design::controller`]: an `lqr` controller needs LQR weights in the design;
    /// [`crate::Error::InvalidInput`] for a law that exists only in discrete time
    /// ([`ControllerKind::is_discrete_only`]: it runs in the sampled loop).
    pub fn from_design(
        design: &Design,
        kind: ControllerKind,
        plant: PlantSchedule,
        disturbance: Disturbance,
        observer_input: ObserverInput,
    ) -> Result<Self> {
        if kind.is_discrete_only() {
            return Err(crate::error::Error::input(
                "controller",
                format!(
                    "`{}` is a discrete-time law: it runs in the sampled loop (sim::sampled)",
                    kind.name()
                ),
            ));
        }
        Ok(ClosedLoop::new(
            plant,
            design.observer,
            design.controller(kind)?,
            disturbance,
            observer_input,
        ))
    }

    /// The plant (possibly varying from the design parameters).
    #[must_use]
    pub fn plant(&self) -> &PlantSchedule {
        &self.plant
    }

    /// The observer, designed on the nominal linear model.
    #[must_use]
    pub fn observer(&self) -> &TwipObserver {
        &self.observer
    }

    /// The controller, designed on the nominal linear model.
    #[must_use]
    pub fn controller(&self) -> &Ismc {
        &self.controller
    }

    /// The disturbance torques added to the wheel torques.
    #[must_use]
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The torque the observer sees.
    #[must_use]
    pub fn observer_input(&self) -> ObserverInput {
        self.observer_input
    }

    /// The loop's initial state for plant state x0: q̂(0) = −L1·y(0), z(0) = −G·x̂(0).
    #[must_use]
    pub fn initial_state(&self, x0: &State) -> LoopState {
        let y0 = measure(x0);
        let q0 = self.observer.initial_state(&y0);
        let xhat0 = self.observer.estimate(&q0, &y0);
        let z0 = self.controller.initial_integral(&xhat0);
        let mut s = LoopState::zeros();
        s.fixed_rows_mut::<6>(0).copy_from(x0);
        s.fixed_rows_mut::<3>(6).copy_from(&q0);
        s.fixed_rows_mut::<2>(9).copy_from(&z0);
        s
    }

    /// The loop's derivative at (t, X) for the disturbance d = d(t), and (u, s) there: the
    /// equations above, term by term (the reference the hot path is tested against).
    fn deriv_with(&self, t: f64, state: &LoopState, d: &Input) -> (LoopState, Input, Vector2<f64>) {
        let (x, q, z) = split(state);
        let y = measure(&x);
        let control = self.controller.control(&self.observer.estimate(&q, &y), &z);
        let applied = control.u + d;
        let u_obs = match self.observer_input {
            ObserverInput::Applied => applied,
            ObserverInput::Commanded => control.u,
        };
        let mut deriv = LoopState::zeros();
        deriv
            .fixed_rows_mut::<6>(0)
            .copy_from(&self.plant.deriv(t, &x, &applied));
        deriv
            .fixed_rows_mut::<3>(6)
            .copy_from(&self.observer.deriv(&q, &u_obs, &y));
        deriv.fixed_rows_mut::<2>(9).copy_from(&control.z_dot);
        (deriv, control.u, control.s)
    }

    /// The loop's derivative at (t, X).
    #[inline]
    #[must_use]
    pub fn deriv(&self, t: f64, state: &LoopState) -> LoopState {
        self.deriv_with(t, state, &self.disturbance.at(t)).0
    }

    /// The loop's derivative at (t, X), and the signals at that instant.
    #[must_use]
    pub fn eval(&self, t: f64, state: &LoopState) -> (LoopState, Sample) {
        let d = self.disturbance.at(t);
        let (deriv, u, s) = self.deriv_with(t, state, &d);
        let (x, q, _) = split(state);
        let xhat = self.observer.estimate(&q, &measure(&x));
        (
            deriv,
            Sample {
                t,
                x,
                xhat,
                u,
                d,
                s,
            },
        )
    }

    /// One RK4 step from (t, X): the state at t + dt and the signals at t.
    ///
    /// The step is taken in the coordinates (x, s, q̂) of the hot path (`kernel`), which give
    /// the same result as [`crate::sim::rk4::rk4_step`] on [`ClosedLoop::deriv`] up to rounding;
    /// the disturbance is evaluated once per distinct stage time. Allocates nothing.
    #[must_use]
    pub fn advance(&self, t: f64, state: &LoopState, dt: f64) -> (LoopState, Sample) {
        let w = self.kernel.kernel_state(state);
        let d = self.disturbance.at(t);
        let (d_mid, d_end) = if self.disturbance.is_none() {
            (Input::zeros(), Input::zeros())
        } else {
            (
                self.disturbance.at(t + 0.5 * dt),
                self.disturbance.at(t + dt),
            )
        };
        let (next, u) = self.step(t, t + dt, &w, dt, [d, d_mid, d_end]);
        (self.kernel.loop_state(&next), self.sample(t, &w, u, d))
    }

    /// The signals at (t, W) for the controller's u there and disturbance d.
    #[inline(always)]
    pub(super) fn sample(&self, t: f64, w: &Lanes, u: Input, d: Input) -> Sample {
        Sample {
            t,
            x: kernel::plant_state(w),
            xhat: self.kernel.estimate(w),
            u,
            d,
            s: Vector2::from(kernel::sliding_variable(w)),
        }
    }

    /// One RK4 step of W from t to t_next = t + dt (as the caller computes it from the step
    /// index), with the disturbance `ds` at the stage times t, t + dt/2 and t_next given:
    /// W(t_next) and u(t).
    #[inline(always)]
    pub(super) fn step(
        &self,
        t: f64,
        t_next: f64,
        w: &Lanes,
        dt: f64,
        ds: [Input; 3],
    ) -> (Lanes, Input) {
        let times = [t, t + 0.5 * dt, t_next];
        match self.plant.settled_from(t) {
            // The usual case, decided once a step: the plant no longer changes.
            Some(plant) => self.rk4(plant, w, dt, times, ds),
            None => self.rk4(&self.plant, w, dt, times, ds),
        }
    }

    /// The RK4 step of W with the plant `plant`, at the stage times (t, t + dt/2, t + dt) and
    /// their disturbances.
    #[inline(always)]
    fn rk4<P: kernel::StagePlant>(
        &self,
        plant: &P,
        w: &Lanes,
        dt: f64,
        [t, t_mid, t_next]: [f64; 3],
        [d_now, d_mid, d_end]: [Input; 3],
    ) -> (Lanes, Input) {
        let h = 0.5 * dt;
        let k = &self.kernel;
        // k1 + 2·k2 + 2·k3 + k4, accumulated as the stages come.
        let (k1, u) = k.stage(plant, t, w, &d_now);
        let mut sum = k1;
        let k2 = k.stage(plant, t_mid, &axpy(w, h, &k1), &d_mid).0;
        sum = axpy(&sum, 2.0, &k2);
        let k3 = k.stage(plant, t_mid, &axpy(w, h, &k2), &d_mid).0;
        sum = axpy(&sum, 2.0, &k3);
        let k4 = k.stage(plant, t_next, &axpy(w, dt, &k3), &d_end).0;
        sum = axpy(&sum, 1.0, &k4);
        (axpy(w, dt / 6.0, &sum), u)
    }
}

/// w + a·k, lane by lane.
#[inline(always)]
fn axpy(w: &Lanes, a: f64, k: &Lanes) -> Lanes {
    // A plain loop over a copy: `array::from_fn` goes through `MaybeUninit` and copies the
    // lanes once more (some 240 instructions a step).
    let mut out = *w;
    for (o, ki) in out.iter_mut().zip(k) {
        *o += ki * a;
    }
    out
}

/// y = C·x = (x1, x3, x5).
#[inline]
#[must_use]
pub fn measure(x: &State) -> Output {
    Output::new(x[OUTPUTS[0]], x[OUTPUTS[1]], x[OUTPUTS[2]])
}
