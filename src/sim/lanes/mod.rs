//! Many runs at once: [`simulate_lanes`] steps up to [`LANE_WIDTH`] independent closed loops
//! together, one per SIMD lane (structure of arrays), for Monte-Carlo samples and sweep grids.
//!
//! Each lane holds its own loop: its own plant constants p1..p18, controller and observer
//! matrices, disturbance, step dt, length and x(0). A stage does, in every lane, the very
//! operations of the scalar hot path (`kernel.rs`, [`super::Run::step`]) in the same order,
//! and the indices are accumulated the same way ([`super::indices`]), so each lane's
//! [`RunSummary`] is the one [`super::simulate`] gives, bit for bit (a test checks it). sin and
//! cos of the pitch are the vector form of the same kernels ([`crate::plant::trig`]). One
//! difference that changes no result: where every lane's observer has the TWIP's zeros
//! (`OBSERVER_TERMS`: 11 of the 18 terms of q̂' are zero, and 4 of the 6 of each rate's x̂),
//! those terms are not added (adding 0·v = ±0 leaves a non-zero sum as it is; a non-finite v
//! takes the full rows). Another: where every run of the list has the same matrices, bit for
//! bit (a Monte-Carlo set: one design, many plants), the stage multiplies by them as numbers
//! rather than as packs of equal lanes (`Batch::shared`).
//! What does not vectorise is done lane by lane where it occurs: the disturbance torques, a
//! plant whose parameters are still ramping, a switching function the packs do not compute
//! (any but the boundary layer and sign, today `tanh`: [`Switching::apply`] in its lanes), a
//! pitch beyond 3π/4.
//!
//! A lane whose run ends (completed, fallen or no longer finite) takes the next run of the
//! list, so falls early in a Monte-Carlo set do not leave lanes idle. The lanes never mix,
//! so the results do not depend on which runs share a batch, the order, or the thread.
//!
//! The batch is compiled for AVX-512, AVX2 + FMA and the baseline instruction set, and the
//! best the CPU has is chosen when it runs (the `multiversion` crate); the instruction set
//! changes the speed, never the numbers (no operation is fused or reordered).

use std::f64::consts::FRAC_PI_2;
use std::ops::Mul;

use multiversion::multiversion;

use crate::control::ismc::Switching;
use crate::lti::numeric::FLUSH_BELOW;
use crate::lti::pack::{Mask, PACK, Pack, unrolled};
use crate::plant::model::{Input, State, accelerations};
use crate::plant::trig::{TrigPacks, sincos_pack};
use crate::sim::indices::LaneIndices;

use super::closed_loop::ClosedLoop;
use super::kernel::{Matrices, ROWS, S_LANE, UC_ROW};
use super::outcome::Outcome;
use super::run::{REACHING_FRACTION, Reaching, RunSummary, SimConfig, lane_summary};

mod law;
mod plant;
mod sampled;
mod setup;
mod zeros;

pub use plant::HeldPlant;
pub use sampled::{SampledRun, simulate_sampled_lanes};

use zeros::{
    all_finite, first_non_finite, has_twip_estimator_zeros, has_twip_observer_zeros, sum_is_finite,
    y_and_qhat,
};

/// The number of runs stepped together: 8 doubles fill one AVX-512 register.
pub const LANE_WIDTH: usize = PACK;
/// The loop states per lane (the scalar kernel's 12 lanes without the unused one).
const STATES: usize = 11;

/// A loop state (x, s, q̂) per lane, or its derivative.
pub(super) type Packs = [Pack; STATES];

/// Runs every `(loop, config)` as [`super::simulate`]`(loop, config, &mut ())` would, up to
/// [`LANE_WIDTH`] at a time, and returns the summaries in the order of `runs`.
///
/// Each summary equals the scalar one bit for bit. Allocates only the result.
#[must_use]
pub fn simulate_lanes(runs: &[(&ClosedLoop, &SimConfig)]) -> Vec<RunSummary> {
    let mut out: Vec<Option<RunSummary>> = vec![None; runs.len()];
    if let Some(mut batch) = Batch::new(runs) {
        drive(&mut batch, runs, &mut out);
    }
    out.into_iter()
        .map(|s| s.expect("every run is driven to its end"))
        .collect()
}

/// Steps the batch until every run has ended, loading runs into lanes as lanes free up.
// (`--cfg twip_no_avx512` leaves the AVX-512 version out, to time the AVX2 one on a machine
// that has both.)
#[cfg_attr(
    not(twip_no_avx512),
    multiversion(targets("x86_64+avx512f+avx512dq+avx512vl+avx2+fma", "x86_64+avx2+fma"))
)]
#[cfg_attr(twip_no_avx512, multiversion(targets("x86_64+avx2+fma")))]
fn drive<'a>(
    batch: &mut Batch<'a>,
    runs: &[(&'a ClosedLoop, &SimConfig)],
    out: &mut [Option<RunSummary>],
) {
    let mut next = 0;
    for l in 0..PACK {
        if next < runs.len() {
            batch.load(l, next, runs[next].0, runs[next].1);
            next += 1;
        }
    }
    // One stage, compiled once for the instruction set of this version of `drive` and called
    // four times a step: inlining it four times would make the loop too large for the
    // instruction cache.
    #[multiversion::inherit_target]
    #[inline(never)]
    fn stage(b: &Batch, t: Pack, w: &Packs, d: &[Pack; 2], k: &mut Packs) -> [Pack; 2] {
        b.stage(&b.m, t, w, d, k)
    }
    // The same with the matrices every lane shares.
    #[multiversion::inherit_target]
    #[inline(never)]
    fn stage_alike(b: &Batch, t: Pack, w: &Packs, d: &[Pack; 2], k: &mut Packs) -> [Pack; 2] {
        b.stage(&b.shared, t, w, d, k)
    }
    // The stages' derivative and argument, set up once: `stage` is a call, so arrays made in
    // each step would be zeroed each step (two calls to memset in the AVX2 version).
    let mut scratch = Scratch::default();
    while batch.slot.iter().any(Option::is_some) {
        // (A closure: a function with target features does not implement `Fn`.)
        #[allow(clippy::redundant_closure)]
        let ended = if batch.alike {
            batch.step(|b, t, w, d, k| stage_alike(b, t, w, d, k), &mut scratch)
        } else {
            batch.step(|b, t, w, d, k| stage(b, t, w, d, k), &mut scratch)
        };
        if !ended {
            continue;
        }
        for l in 0..PACK {
            let (Some(outcome), Some(run)) = (batch.ended[l], batch.slot[l]) else {
                continue;
            };
            out[run] = Some(batch.summary(l, batch.t_ended[l], outcome));
            if next < runs.len() {
                batch.load(l, next, runs[next].0, runs[next].1);
                next += 1;
            } else {
                batch.park(l);
            }
        }
    }
}

/// Where [`Batch::step`]'s stages put their derivative (`k`) and take their argument (`y`):
/// every stage writes all of `k`, and `y` is written in full before each stage reads it, so
/// what they held before does not matter.
#[derive(Default)]
struct Scratch {
    k: Packs,
    y: Packs,
}

/// The constants of each lane's loop and the state of each lane's run.
struct Batch<'a> {
    /// The run each lane holds (an index into the list), `None` for an idle lane.
    slot: [Option<usize>; PACK],
    /// The loops, for what is done lane by lane.
    loops: [Option<&'a ClosedLoop>; PACK],
    /// The kernel's matrices (`kernel::Kernel`), a pack per entry.
    m: Matrices<Pack>,
    /// Whether every run of the list has the same matrices, bit for bit (a Monte-Carlo set:
    /// one design, many plants), and those matrices: the stage then multiplies by one number
    /// per entry, which under AVX2 is one load where a pack is two (two registers there).
    alike: bool,
    shared: Matrices<f64>,
    /// The lanes whose observer has the TWIP's zeros, in its rows of N (q̂',
    /// [`OBSERVER_TERMS`]) and in its estimate of the rates ([`has_twip_estimator_zeros`]).
    twip_zeros: Mask,
    delta: Pack,
    sign: Mask,
    /// The lanes whose φ is not computed in packs, and each lane's φ for them.
    scalar_phi: Mask,
    switching: [Switching; PACK],
    sliding: Mask,
    applied: Mask,
    /// The settled plant's p1..p18 and the sign of b4.
    p: [Pack; 19],
    b4: Pack,
    /// The time until which the plant's parameters are still moving (−∞ when settled).
    ramp: Pack,
    disturbed: Mask,
    dt: Pack,
    /// The number of steps of each lane's run, and the index k of its current step, as
    /// doubles (exact below 2⁵³, so t_k = k·dt is the scalar engine's `k as f64 * dt`).
    steps: Pack,
    k: Pack,
    /// The lanes that hold a run.
    active: Mask,
    /// The loop state W of each lane at its t_k, and d(t_k).
    w: Packs,
    d: [Pack; 2],
    outputs: LaneIndices,
    estimation: LaneIndices,
    /// The lanes whose runs tally their estimation errors ([`SimConfig::estimation_indices`]).
    estimating: Mask,
    /// The reaching search (`Reaching`): its band and the time s entered it.
    band: Pack,
    reached: Mask,
    reached_at: Pack,
    /// How each lane's run ended at the last step, if it did, and its t_k then.
    ended: [Option<Outcome>; PACK],
    t_ended: [f64; PACK],
    /// sin and cos's constants.
    trig: TrigPacks,
}

impl<'a> Batch<'a> {
    /// One RK4 step of every lane, with the sample at t_k taken into the indices. Returns
    /// whether a run ended at this step (`ended` says which and how).
    #[inline(always)]
    fn step(
        &mut self,
        stage: impl Fn(&Batch, Pack, &Packs, &[Pack; 2], &mut Packs) -> [Pack; 2],
        scratch: &mut Scratch,
    ) -> bool {
        let t = self.k * self.dt;
        let t_next = (self.k + 1.0) * self.dt;
        let h = 0.5 * self.dt;
        let t_mid = t + h;
        let mut d_mid = [Pack::default(); 2];
        let mut d_end = [Pack::default(); 2];
        if self.disturbed.any() {
            self.disturbances(t_mid, t_next, &mut d_mid, &mut d_end);
        }
        // RK4 in the order of `ClosedLoop::rk4`: k1 + 2·k2 + 2·k3 + k4, accumulated.
        let w = self.w;
        let Scratch { k, y } = scratch;
        let mut sum = [Pack::default(); STATES];
        let u = stage(self, t, &w, &self.d, k);
        unrolled!(i in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10] {
            sum[i] = k[i];
            y[i] = w[i] + k[i] * h;
        });
        stage(self, t_mid, y, &d_mid, k);
        unrolled!(i in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10] {
            sum[i] += k[i] * 2.0;
            y[i] = w[i] + k[i] * h;
        });
        stage(self, t_mid, y, &d_mid, k);
        unrolled!(i in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10] {
            sum[i] += k[i] * 2.0;
            y[i] = w[i] + k[i] * self.dt;
        });
        stage(self, t_next, y, &d_end, k);
        let sixth = self.dt / 6.0;
        let tiny = Pack::splat(FLUSH_BELOW);
        // The sum of the next states is finite when they all are, but for an overflow of the
        // sum, which the state by state check then clears.
        let mut total = Pack::default();
        unrolled!(i in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10] {
            sum[i] += k[i] * 1.0;
            let next = w[i] + sum[i] * sixth;
            self.w[i] = next.abs().lt(tiny).select(Pack::default(), next);
            total += self.w[i];
        });
        let finite = if total.is_finite().all() {
            Mask::splat(true)
        } else {
            all_finite(&self.w)
        };
        // The sample at t_k, into the indices (`Tally::push`).
        self.tally(t, &w, &u);
        self.d = d_end;
        // How a run ends, in the order of `simulate`: fallen at t_k, completed at its last
        // step, or its next state not finite.
        let fell = w[2].abs().ge(Pack::splat(FRAC_PI_2));
        let done = self.k.ge(self.steps);
        let ending = (fell | done | !finite) & self.active;
        self.k = self.k + 1.0;
        if !ending.any() {
            return false;
        }
        for l in 0..PACK {
            self.ended[l] = if !ending.get(l) {
                None
            } else if fell.get(l) {
                Some(Outcome::Fell {
                    t: t[l],
                    pitch: w[2][l],
                })
            } else if done.get(l) {
                Some(Outcome::Completed)
            } else {
                Some(Outcome::NonFinite {
                    t: t_next[l],
                    variable: first_non_finite(&self.w, l),
                })
            };
            self.t_ended[l] = t[l];
        }
        true
    }

    /// d(t_mid) and d(t_next) of the disturbed lanes.
    #[cold]
    #[inline(never)]
    fn disturbances(&self, t_mid: Pack, t_next: Pack, mid: &mut [Pack; 2], end: &mut [Pack; 2]) {
        for l in 0..PACK {
            if let (true, Some(cl)) = (self.disturbed.get(l), self.loops[l]) {
                let (m, e) = (cl.disturbance.at(t_mid[l]), cl.disturbance.at(t_next[l]));
                (mid[0][l], mid[1][l]) = (m[0], m[1]);
                (end[0][l], end[1][l]) = (e[0], e[1]);
            }
        }
    }

    /// The derivative `k` of every lane's W at its stage time t under disturbance d, and
    /// the controller's u (`Kernel::stage`, operation for operation).
    ///
    /// `m` is the batch's matrices, a pack per entry, or the ones every lane shares (`shared`,
    /// where `alike`): a number times a pack is the pack times the number, bit for bit.
    #[inline(always)]
    fn stage<E>(
        &self,
        m: &Matrices<E>,
        t: Pack,
        w: &Packs,
        d: &[Pack; 2],
        k: &mut Packs,
    ) -> [Pack; 2]
    where
        E: Copy + Mul<Pack, Output = Pack>,
    {
        let input = y_and_qhat(w);
        // Rows 0..5 of N·(y, q̂) are ṡ and q̂', rows 6 and 7 are u_c; row 5 (the scalar
        // kernel's unused lane) is zero and skipped. The rows of u_c come first: the torque
        // and the plant wait for them, the rest waits for the plant (fewer values held across
        // it, fewer spills).
        let mut v = [Pack::default(); ROWS];
        unrolled!(r in [6, 7] {
            v[r] = m.n[0][r] * input[0];
            unrolled!(j in [1, 2, 3, 4, 5] {
                v[r] += m.n[j][r] * input[j];
            });
        });
        let s = [w[S_LANE], w[S_LANE + 1]];
        // (Loops, not `array::map` or `array::from_fn`, here and below: those are not always
        // inlined, and a call would leave the instruction set `drive` was compiled for.)
        let mut phi = [Pack::default(); 2];
        let any_sign = self.sign.any();
        for (p, x) in phi.iter_mut().zip(s) {
            *p = x / (x.abs() + self.delta);
            if any_sign {
                let zero = Pack::default();
                let sign = x
                    .gt(zero)
                    .select(Pack::splat(1.0), x.lt(zero).select(Pack::splat(-1.0), zero));
                *p = self.sign.select(sign, *p);
            }
        }
        if self.scalar_phi.any() {
            self.scalar_switching(&s, &mut phi);
        }
        let (g, kk) = (&m.gamma_mu, &m.gamma_k);
        let mut u = [Pack::default(); 2];
        for (i, ui) in u.iter_mut().enumerate() {
            let uc = v[UC_ROW + i];
            let sliding =
                uc - (g[i][0] * phi[0] + g[i][1] * phi[1]) - (kk[i][0] * s[0] + kk[i][1] * s[1]);
            *ui = self.sliding.select(sliding, uc);
        }
        let applied = [u[0] + d[0], u[1] + d[1]];
        let seen = [
            self.applied.select(applied[0], u[0]),
            self.applied.select(applied[1], u[1]),
        ];
        let dx = self.plant(t, w, &applied);
        unrolled!(i in [0, 1, 2, 3, 4, 5] { k[i] = dx[i]; });
        unrolled!(r in [0, 1] {
            v[r] = m.n[0][r] * input[0];
            unrolled!(j in [1, 2, 3, 4, 5] {
                v[r] += m.n[j][r] * input[j];
            });
        });
        // The observer's rows q̂' = Lq·y + Aq·q̂ (+ Bq·u below). Where every lane has the
        // TWIP's zeros there, only the other terms are added, in the same order: a term 0·v is
        // ±0 and adding it changes no non-zero sum (at most the sign of an exact zero, which
        // no index sees). A non-finite input would make 0·v NaN, so it takes the full rows.
        if self.twip_zeros.all() && sum_is_finite(&input) {
            let n = &m.n;
            v[2] = n[0][2] * input[0] + n[1][2] * input[1] + n[3][2] * input[3];
            v[3] = n[1][3] * input[1] + n[4][3] * input[4];
            v[4] = n[2][4] * input[2] + n[5][4] * input[5];
        } else {
            unrolled!(r in [2, 3, 4] {
                v[r] = m.n[0][r] * input[0];
                unrolled!(j in [1, 2, 3, 4, 5] {
                    v[r] += m.n[j][r] * input[j];
                });
            });
        }
        for (col, dy) in m.n_dy.iter().zip([w[1], w[3], w[5]]) {
            v[0] += col[0] * dy;
            v[1] += col[1] * dy;
        }
        // Rows 0..5 of N are ṡ and q̂' (row 5 is the scalar kernel's unused lane).
        for (i, ki) in k[S_LANE..].iter_mut().enumerate() {
            *ki = v[i] + m.n_u[0][i] * seen[0] + m.n_u[1][i] * seen[1];
        }
        u
    }

    /// φ by [`Switching::apply`] in the lanes whose switching the packs do not compute.
    #[cold]
    #[inline(never)]
    fn scalar_switching(&self, s: &[Pack; 2], phi: &mut [Pack; 2]) {
        for l in 0..PACK {
            if self.scalar_phi.get(l) {
                for (p, si) in phi.iter_mut().zip(s) {
                    p[l] = self.switching[l].apply(si[l], self.delta[l]);
                }
            }
        }
    }

    /// ẋ in every lane (the accelerations of `Twip::deriv`, the same generic code), lanes still
    /// ramping their parameters redone by their own plant.
    #[inline(always)]
    fn plant(&self, t: Pack, w: &Packs, u: &[Pack; 2]) -> [Pack; 6] {
        let [dv, dw, dr] = accelerations(
            &self.p,
            self.b4,
            sincos_pack(w[2], &self.trig),
            [w[1], w[3], w[5]],
            *u,
        );
        let mut dx = [w[1], dv, w[3], dw, w[5], dr];
        if t.lt(self.ramp).any() {
            self.plant_ramping(t, w, u, &mut dx);
        }
        dx
    }

    /// ẋ of the lanes whose plant is still changing at their t, by the plant's schedule.
    #[cold]
    #[inline(never)]
    fn plant_ramping(&self, t: Pack, w: &Packs, u: &[Pack; 2], dx: &mut [Pack; 6]) {
        for l in 0..PACK {
            if let (true, Some(cl)) = (t[l] < self.ramp[l], self.loops[l]) {
                let x = State::from_fn(|i, _| w[i][l]);
                let f = cl.plant().deriv(t[l], &x, &Input::new(u[0][l], u[1][l]));
                for (i, d) in dx.iter_mut().enumerate() {
                    d[l] = f[i];
                }
            }
        }
    }

    /// `Tally::push` of the sample at (t, W) with the controller's u, in every lane.
    #[inline(always)]
    fn tally(&mut self, t: Pack, w: &Packs, u: &[Pack; 2]) {
        let amax = w[S_LANE].abs().max(w[S_LANE + 1].abs());
        let first = !self.outputs.pushed();
        self.band = first.select(REACHING_FRACTION * amax, self.band);
        let now = !self.reached & amax.le(self.band);
        self.reached_at = now.select(t, self.reached_at);
        self.reached = self.reached | now;
        self.outputs.push(t, &[-w[0], -w[2], -w[4]], Some(u));
        // Every lane's estimation errors, or none: a lane whose run does not report them
        // ignores its sums (a sweep's batches have none that do).
        if self.estimating.any() {
            let xhat = self.rate_estimates(w);
            let err = [w[1] - xhat[0], w[3] - xhat[1], w[5] - xhat[2]];
            self.estimation.push(t, &err, None);
        }
    }

    /// Rows 1, 3, 5 of x̂ = Fy·y + F1·q̂ (the rates) in every lane, in the order of
    /// `Kernel::estimate`. Where every lane has the TWIP's zeros, a rate's row is its output's
    /// term plus its q̂'s: the other four are 0·v and add nothing (as in the stage).
    #[inline(always)]
    fn rate_estimates(&self, w: &Packs) -> [Pack; 3] {
        let e = &self.m.estimator;
        let input = y_and_qhat(w);
        let (y, q) = (&input[..3], &input[3..]);
        let mut xhat = [Pack::default(); 3];
        if self.twip_zeros.all() && sum_is_finite(&input) {
            unrolled!(j in [0, 1, 2] {
                xhat[j] = e[j][2 * j + 1] * y[j] + e[3 + j][2 * j + 1] * q[j];
            });
        } else {
            unrolled!(j in [0, 1, 2] {
                let i = 2 * j + 1;
                let from_y = e[0][i] * y[0] + e[1][i] * y[1] + e[2][i] * y[2];
                let from_q = e[3][i] * q[0] + e[4][i] * q[1] + e[5][i] * q[2];
                xhat[j] = from_y + from_q;
            });
        }
        xhat
    }

    /// The summary of lane `l`'s run, ending at t with `outcome`.
    fn summary(&self, l: usize, t: f64, outcome: Outcome) -> RunSummary {
        let reaching = Reaching::from_parts(
            Some(self.band[l]),
            self.reached.get(l).then_some(self.reached_at[l]),
        );
        let estimation = self.estimating.get(l).then(|| self.estimation.lane(l));
        lane_summary(self.outputs.lane(l), estimation, reaching, t, outcome)
    }
}
