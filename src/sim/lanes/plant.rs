//! The plant alone in lanes: [`HeldPlant`] steps up to [`PACK`] TWIPs by one RK4 step each,
//! every lane with its own parameters, disturbance, state and torque, the torque held over the
//! step. This is what runs between a sampled controller's ticks (and between an agent's
//! actions, in a vectorised environment).

use multiversion::multiversion;

use crate::lti::numeric::FLUSH_BELOW;
use crate::lti::pack::{Mask, PACK, Pack, unrolled};
use crate::plant::disturbance::Disturbance;
use crate::plant::model::{DrivenTerms, Input, State, Terms, accelerations, driven_accelerations};
use crate::plant::trig::{TrigPacks, sincos_pack};
use crate::plant::variation::PlantSchedule;

/// [`HeldPlant::steps`], for each instruction set.
// (`--cfg twip_no_avx512` leaves the AVX-512 version out, to time the AVX2 one on a machine
// that has both.)
#[cfg_attr(
    not(twip_no_avx512),
    multiversion(targets("x86_64+avx512f+avx512dq+avx512vl+avx2+fma", "x86_64+avx2+fma"))
)]
#[cfg_attr(twip_no_avx512, multiversion(targets("x86_64+avx2+fma")))]
fn held_steps(plant: &mut HeldPlant, k: Pack, dt: Pack, torque: &[Pack; 2], n: usize) -> Mask {
    let mut finite = Mask::splat(true);
    let mut k = k;
    for _ in 0..n {
        finite = finite & plant.step(k * dt, dt, torque);
        k = k + 1.0;
    }
    finite
}

/// Up to [`PACK`] plants in SIMD lanes, each stepped as the scalar sampled loop steps its
/// plant (`sim::sampled`: RK4 over `PlantSchedule::deriv` with T = u + d(t) at each stage, u
/// held), with the same operations in the same order, so each lane's state is the scalar
/// one bit for bit.
///
/// Idle lanes rest at the origin with no torque and stay there. A lane whose parameters are
/// still ramping, or that is disturbed, is worked out lane by lane where that occurs.
#[derive(Debug, Clone)]
pub struct HeldPlant {
    /// Each lane's settled p1..p18 and the sign factor of b4.
    p: [Pack; 19],
    b4: Pack,
    /// The time until which each lane's parameters still move (−∞ when settled), and the
    /// schedule that says how.
    ramp: Pack,
    schedules: [Option<PlantSchedule>; PACK],
    /// The lanes with a disturbance, and each lane's disturbance.
    disturbed: Mask,
    disturbances: [Disturbance; PACK],
    /// The states x1..x6, a pack each.
    x: [Pack; 6],
    /// sin and cos's constants.
    trig: TrigPacks,
    /// The lanes whose plant is driven (a motor model that is not plain), each lane's terms,
    /// and whether any has a Coulomb friction.
    driven: Mask,
    terms: DrivenTerms<Pack>,
    optional: Terms,
    lane_optional: [Terms; PACK],
    /// The lanes whose command is not a torque (their motor torque depends on the state).
    commanded: Mask,
}

impl Default for HeldPlant {
    fn default() -> Self {
        HeldPlant::new()
    }
}

impl HeldPlant {
    /// Every lane idle at the origin.
    #[must_use]
    pub fn new() -> Self {
        let zero = Pack::default();
        HeldPlant {
            p: [Pack::splat(1.0); 19],
            b4: Pack::splat(-1.0),
            ramp: Pack::splat(f64::NEG_INFINITY),
            schedules: [None; PACK],
            disturbed: Mask::default(),
            disturbances: Default::default(),
            x: [zero; 6],
            trig: TrigPacks::new(),
            driven: Mask::default(),
            terms: neutral_terms(),
            optional: Terms::default(),
            lane_optional: [Terms::default(); PACK],
            commanded: Mask::default(),
        }
    }

    /// Puts `plant`, disturbed by `disturbance`, at state `x0` in lane `l` (`l < PACK`). The
    /// disturbance is copied (into the lane's previous allocation where it fits).
    pub fn load(&mut self, l: usize, plant: &PlantSchedule, disturbance: &Disturbance, x0: &State) {
        let settled = plant.final_plant();
        for (d, v) in self.p.iter_mut().zip(settled.derived().p) {
            d[l] = v;
        }
        self.b4[l] = settled.b4_sign().factor();
        self.set_terms(l, settled.driven_terms());
        self.ramp[l] = plant.variation().ramp.unwrap_or(f64::NEG_INFINITY);
        self.schedules[l] = Some(*plant);
        self.disturbed.set(l, !disturbance.is_none());
        self.disturbances[l].clone_from(disturbance);
        self.set_state(l, x0);
    }

    /// Lane `l`'s drive: `terms`, or none (the paper's wheels).
    fn set_terms(&mut self, l: usize, terms: Option<&DrivenTerms<f64>>) {
        self.driven.set(l, terms.is_some());
        self.commanded
            .set(l, terms.is_some_and(|t| !t.drive.torque));
        let mut t = terms.copied().unwrap_or_else(neutral_terms_scalar);
        for (pack, v) in self.terms.numbers_mut().into_iter().zip(t.numbers_mut()) {
            pack[l] = *v;
        }
        self.lane_optional[l] = terms.map_or(Terms::default(), |t| Terms::of(&t.drive));
        self.optional = self
            .lane_optional
            .iter()
            .fold(Terms::default(), |a, b| a.or(*b));
    }

    /// The motors' torques for the held input `held` at the lanes' states: the held torque
    /// where the command is a torque, the drive's clip(gain·c − back·ω) elsewhere (as
    /// `Drive::motor_torques`).
    #[must_use]
    #[inline(always)]
    pub fn motor_torques(&self, held: &[Pack; 2]) -> [Pack; 2] {
        if !self.commanded.any() {
            return *held;
        }
        let k = &self.terms;
        let x = &self.x;
        let w = crate::plant::drive::wheel_speeds(k.d, k.r, [x[1], x[3], x[5]]);
        // Written out: `[0, 1].map(…)` stayed a call in the AVX2 build (3 % of a DC-motor sweep).
        let torque =
            |i: usize| crate::plant::drive::motor_torque(k.gain, k.back, k.limit, held[i], w[i]);
        let m = [torque(0), torque(1)];
        [
            self.commanded.select(m[0], held[0]),
            self.commanded.select(m[1], held[1]),
        ]
    }

    /// Idles lane `l`: at the origin, settled, undisturbed.
    pub fn park(&mut self, l: usize) {
        self.set_terms(l, None);
        self.ramp[l] = f64::NEG_INFINITY;
        self.schedules[l] = None;
        self.disturbed.set(l, false);
        self.set_state(l, &State::zeros());
    }

    /// Sets lane `l`'s state.
    pub fn set_state(&mut self, l: usize, x: &State) {
        for (p, v) in self.x.iter_mut().zip(x.iter()) {
            p[l] = *v;
        }
    }

    /// The states, a pack per state x1..x6.
    #[must_use]
    pub fn x(&self) -> &[Pack; 6] {
        &self.x
    }

    /// Lane `l`'s state.
    #[must_use]
    pub fn state(&self, l: usize) -> State {
        State::from_fn(|i, _| self.x[i][l])
    }

    /// `n` RK4 steps of every lane with `torque` held, from step index `k` (t = k·dt, then
    /// (k + 1)·dt, …, each lane its own k and dt): an action held over a control period.
    /// Compiled for AVX-512, AVX2 + FMA and the baseline, the best the CPU has chosen when it
    /// runs (the numbers are the same). Returns the lanes whose state stayed finite.
    pub fn steps(&mut self, k: Pack, dt: Pack, torque: &[Pack; 2], n: usize) -> Mask {
        held_steps(self, k, dt, torque, n)
    }

    /// One RK4 step of every lane from its time t over its dt, the torque `torque` held and
    /// the disturbance added at the stages; states below [`FLUSH_BELOW`] are set to zero, as
    /// the scalar loop does. Returns the lanes whose new state is finite.
    #[inline(always)]
    pub fn step(&mut self, t: Pack, dt: Pack, torque: &[Pack; 2]) -> Mask {
        // Two copies of the step: the paper's wheels alone compile to the code they always
        // had, with nothing of the drive in their way.
        if self.driven.any() {
            self.step_of::<true>(t, dt, torque)
        } else {
            self.step_of::<false>(t, dt, torque)
        }
    }

    /// [`HeldPlant::step`], with (`DRIVEN`) or without any lane's drive.
    #[inline(always)]
    fn step_of<const DRIVEN: bool>(&mut self, t: Pack, dt: Pack, torque: &[Pack; 2]) -> Mask {
        let h = 0.5 * dt;
        let (t_mid, t_end) = (t + h, t + dt);
        let mut d = [[Pack::default(); 2]; 3];
        if self.disturbed.any() {
            self.disturbances_at([t, t_mid, t_end], &mut d);
        }
        // The state is read in place, not copied out first: the AVX2 version made the copy
        // (six packs, 384 bytes) a call to memcpy each step.
        let mut y = [Pack::default(); 6];
        let k1 = self.deriv::<DRIVEN>(t, &self.x, torque, &d[0]);
        unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = self.x[i] + k1[i] * h; });
        let k2 = self.deriv::<DRIVEN>(t_mid, &y, torque, &d[1]);
        unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = self.x[i] + k2[i] * h; });
        let k3 = self.deriv::<DRIVEN>(t_mid, &y, torque, &d[1]);
        unrolled!(i in [0, 1, 2, 3, 4, 5] { y[i] = self.x[i] + k3[i] * dt; });
        let k4 = self.deriv::<DRIVEN>(t_end, &y, torque, &d[2]);
        let sixth = dt / 6.0;
        let tiny = Pack::splat(FLUSH_BELOW);
        // The sum of the new states is finite when they all are, but for an overflow of the
        // sum, which the state by state check then clears.
        let mut total = Pack::default();
        unrolled!(i in [0, 1, 2, 3, 4, 5] {
            // `x + (k1 + (k2 + k3)·2 + k4)·(dt/6)`, as `rk4_step` adds them.
            let next = self.x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth;
            self.x[i] = next.abs().lt(tiny).select(Pack::default(), next);
            total += self.x[i];
        });
        if total.is_finite().all() {
            return Mask::splat(true);
        }
        let mut finite = Mask::splat(true);
        for v in &self.x {
            finite = finite & v.is_finite();
        }
        finite
    }

    /// d at the three stage times, in the disturbed lanes.
    #[cold]
    #[inline(never)]
    fn disturbances_at(&self, times: [Pack; 3], d: &mut [[Pack; 2]; 3]) {
        for l in 0..PACK {
            if self.disturbed.get(l) {
                for (di, ti) in d.iter_mut().zip(times) {
                    let v = self.disturbances[l].at(ti[l]);
                    (di[0][l], di[1][l]) = (v[0], v[1]);
                }
            }
        }
    }

    /// ẋ of every lane at its stage time t, state x, held input `held` and disturbance `d`
    /// (the accelerations of `Twip::deriv_held`, the same generic code), lanes still ramping
    /// redone by their schedule.
    #[inline(always)]
    fn deriv<const DRIVEN: bool>(
        &self,
        t: Pack,
        x: &[Pack; 6],
        held: &[Pack; 2],
        d: &[Pack; 2],
    ) -> [Pack; 6] {
        let sc = sincos_pack(x[2], &self.trig);
        let [mut dv, mut dw, mut dr] = [Pack::default(); 3];
        if !DRIVEN || !self.driven.all() {
            let u = [held[0] + d[0], held[1] + d[1]];
            [dv, dw, dr] = accelerations(&self.p, self.b4, sc, [x[1], x[3], x[5]], u);
        }
        if DRIVEN {
            let f = driven_accelerations(
                &self.terms,
                sc,
                [x[1], x[3], x[5]],
                *held,
                *d,
                self.optional,
            );
            dv = self.driven.select(f[0], dv);
            dw = self.driven.select(f[1], dw);
            dr = self.driven.select(f[2], dr);
        }
        let mut dx = [x[1], dv, x[3], dw, x[5], dr];
        if t.lt(self.ramp).any() {
            self.deriv_ramping(t, x, held, d, &mut dx);
        }
        dx
    }

    /// ẋ of the lanes whose plant is still changing at their t, by the plant's schedule.
    #[cold]
    #[inline(never)]
    fn deriv_ramping(
        &self,
        t: Pack,
        x: &[Pack; 6],
        held: &[Pack; 2],
        d: &[Pack; 2],
        dx: &mut [Pack; 6],
    ) {
        for l in 0..PACK {
            if let (true, Some(plant)) = (t[l] < self.ramp[l], &self.schedules[l]) {
                let xl = State::from_fn(|i, _| x[i][l]);
                let f = plant.deriv_held(
                    t[l],
                    &xl,
                    &Input::new(held[0][l], held[1][l]),
                    &Input::new(d[0][l], d[1][l]),
                );
                for (i, d) in dx.iter_mut().enumerate() {
                    d[l] = f[i];
                }
            }
        }
    }
}

/// The terms of a lane without a drive: finite numbers whose results are not used.
fn neutral_terms_scalar() -> DrivenTerms<f64> {
    DrivenTerms::new(
        &crate::plant::params::Params::default(),
        &crate::plant::drive::Drive::PLAIN,
    )
}

/// [`neutral_terms_scalar`] in every lane.
fn neutral_terms() -> DrivenTerms<Pack> {
    neutral_terms_scalar().splat()
}
