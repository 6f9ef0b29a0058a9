//! The firmware law's tick in lanes (`twip_firmware::Controller::tick`, f64), for the lanes of a
//! sampled batch that tick at the same step: the same operations in the same order, each sum
//! left to right from its first term, so each lane's command, estimate, sliding variable and
//! next state are the scalar law's bits.
//!
//! It takes the laws the sweeps run most — the ISMC with or without anti-windup, the SMC and
//! state feedback (the "LQR" too), with boundary-layer or sign switching, in f64. A lane with
//! another law (super-twisting, tanh, f32) ticks its own scalar law (`Station`).

use twip_firmware::{Law, Switching};

use crate::control::sampled::{Precision, SampledController};
use crate::lti::pack::{Mask, Pack};

/// Σ_j m_j·v_j from the first term, as the firmware's `dot`.
#[inline(always)]
fn dot<const N: usize>(m: &[Pack; N], v: &[Pack; N]) -> Pack {
    let mut acc = m[0] * v[0];
    for j in 1..N {
        acc += m[j] * v[j];
    }
    acc
}

/// Each lane's constants, a pack per entry, and its states (q̂, z).
#[derive(Debug, Clone, Default)]
pub(super) struct LawLanes {
    fy: [[Pack; 3]; 6],
    f1: [[Pack; 3]; 6],
    k: [[Pack; 6]; 2],
    g: [[Pack; 6]; 2],
    gb_inv: [[Pack; 2]; 2],
    phi: [[Pack; 5]; 5],
    gamma: [[Pack; 7]; 5],
    mu: Pack,
    k_s: Pack,
    delta: Pack,
    limit: Pack,
    flush: Pack,
    smc: Mask,
    state_feedback: Mask,
    antiwindup: Mask,
    sign: Mask,
    /// The lanes whose law ticks here.
    pub(super) here: Mask,
    state: [Pack; 5],
}

/// What a tick in lanes gives: the command (clipped to the law's limit), x̂ and s.
pub(super) struct TickLanes {
    pub(super) u: [Pack; 2],
    pub(super) xhat: [Pack; 6],
    pub(super) s: [Pack; 2],
}

impl LawLanes {
    /// Takes `law`'s constants into lane `l` when its tick can run here; returns whether it
    /// does (`false`: the lane ticks its scalar law).
    pub(super) fn load(&mut self, l: usize, law: &SampledController, exact_estimate: bool) -> bool {
        let c = law.constants();
        // (A law with an experiment's excitation ticks its scalar law, which adds it.)
        let here = exact_estimate
            && law.excitation().is_none()
            && law.precision() == Precision::F64
            && matches!(
                c.law,
                Law::Ismc | Law::IsmcAntiwindup | Law::Smc | Law::StateFeedback
            )
            && matches!(c.switching, Switching::BoundaryLayer | Switching::Sign);
        self.here.set(l, here);
        if !here {
            return false;
        }
        fn put<const R: usize, const C: usize>(
            d: &mut [[Pack; C]; R],
            s: &[[f64; C]; R],
            l: usize,
        ) {
            for (dr, sr) in d.iter_mut().zip(s) {
                for (p, v) in dr.iter_mut().zip(sr) {
                    p[l] = *v;
                }
            }
        }
        put(&mut self.fy, &c.fy, l);
        put(&mut self.f1, &c.f1, l);
        put(&mut self.k, &c.k, l);
        put(&mut self.g, &c.g, l);
        put(&mut self.gb_inv, &c.gb_inv, l);
        put(&mut self.phi, &c.phi, l);
        put(&mut self.gamma, &c.gamma, l);
        self.mu[l] = c.mu;
        self.k_s[l] = c.k_s;
        self.delta[l] = c.delta;
        self.limit[l] = c.torque_limit;
        self.flush[l] = c.flush_below;
        self.smc.set(l, c.law == Law::Smc);
        self.state_feedback.set(l, c.law == Law::StateFeedback);
        self.antiwindup.set(l, c.law == Law::IsmcAntiwindup);
        self.sign.set(l, c.switching == Switching::Sign);
        true
    }

    /// Lane `l` stops ticking here.
    pub(super) fn park(&mut self, l: usize) {
        self.here.set(l, false);
    }

    /// Sets lane `l`'s states (q̂, z), as the law's `start` left them.
    pub(super) fn set_state(&mut self, l: usize, state: &[f64; 5]) {
        for (p, v) in self.state.iter_mut().zip(state) {
            p[l] = *v;
        }
    }

    /// The tick of every lane for reading `y` and what the observer is told of the
    /// disturbance `seen`; the states advance in the lanes of `ticking` only.
    #[inline(always)]
    pub(super) fn tick(&mut self, ticking: Mask, y: &[Pack; 3], seen: &[Pack; 2]) -> TickLanes {
        let q = [self.state[0], self.state[1], self.state[2]];
        let z = [self.state[3], self.state[4]];
        let mut xhat = [Pack::default(); 6];
        for (i, x) in xhat.iter_mut().enumerate() {
            *x = dot(&self.fy[i], y) + dot(&self.f1[i], &q);
        }
        let u_c = [-dot(&self.k[0], &xhat), -dot(&self.k[1], &xhat)];
        let gx = [dot(&self.g[0], &xhat), dot(&self.g[1], &xhat)];
        let s = [
            self.smc.select(gx[0], gx[0] + z[0]),
            self.smc.select(gx[1], gx[1] + z[1]),
        ];
        let zero = Pack::default();
        let mut v = [zero; 2];
        for (vi, si) in v.iter_mut().zip(s) {
            let layer = si / (si.abs() + self.delta);
            let sign = si.gt(zero).select(
                Pack::splat(1.0),
                si.lt(zero).select(Pack::splat(-1.0), zero),
            );
            let phi = self.sign.select(sign, layer);
            *vi = phi * self.mu + si * self.k_s;
        }
        let mut u_unclipped = [zero; 2];
        let mut u = [zero; 2];
        let mut u_int = [zero; 2];
        for r in 0..2 {
            let corrected = u_c[r] - dot(&self.gb_inv[r], &v);
            u_unclipped[r] = self.state_feedback.select(u_c[r], corrected);
            let low = -self.limit;
            let w = u_unclipped[r];
            u[r] = w
                .lt(low)
                .select(low, w.gt(self.limit).select(self.limit, w));
            u_int[r] = self
                .antiwindup
                .select(u_c[r] + (u[r] - u_unclipped[r]), u_c[r]);
        }
        let w = [
            y[0],
            y[1],
            y[2],
            u[0] + seen[0],
            u[1] + seen[1],
            u_int[0],
            u_int[1],
        ];
        let mut next = [zero; 5];
        for (i, n) in next.iter_mut().enumerate() {
            let sum = dot(&self.phi[i], &self.state) + dot(&self.gamma[i], &w);
            *n = sum.abs().lt(self.flush).select(zero, sum);
        }
        for (st, n) in self.state.iter_mut().zip(next) {
            *st = ticking.select(n, *st);
        }
        TickLanes { u, xhat, s }
    }
}
