//! The firmware law's tick in lanes (`twip_firmware::Controller::tick`, f64), for the lanes of a
//! sampled batch that tick at the same step: the same operations in the same order, each sum
//! left to right from its first term, so each lane's command, estimate, sliding variable and
//! next state are the scalar law's bits.
//!
//! It takes the laws the sweeps run most — the ISMC with or without anti-windup, the SMC and
//! state feedback (the "LQR" too), with boundary-layer or sign switching, in f64. A lane with
//! another law (super-twisting, tanh, f32) ticks its own scalar law (`Station`).

use twip_firmware::{Constants, Law, Switching};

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

/// Each lane's constants, a pack per entry (the firmware's own [`Constants`] of packs, so a
/// field added there arrives here), and its states (q̂, z).
#[derive(Debug, Clone)]
pub(super) struct LawLanes {
    /// Each value a pack; its `law` and `switching` are unused (the masks below say).
    c: Constants<Pack>,
    smc: Mask,
    state_feedback: Mask,
    antiwindup: Mask,
    sign: Mask,
    /// The lanes whose law ticks here.
    pub(super) here: Mask,
    state: [Pack; 5],
}

impl Default for LawLanes {
    fn default() -> Self {
        LawLanes {
            c: Constants::splat(Law::Ismc, Switching::BoundaryLayer, Pack::default()),
            smc: Mask::default(),
            state_feedback: Mask::default(),
            antiwindup: Mask::default(),
            sign: Mask::default(),
            here: Mask::default(),
            state: [Pack::default(); 5],
        }
    }
}

/// Whether a law's tick runs in packs here, and its masks (SMC, state feedback, anti-windup);
/// `None` for a law that ticks its scalar law. Exhaustive: a new law must be placed here.
fn law_masks(law: Law) -> Option<(bool, bool, bool)> {
    match law {
        Law::Ismc => Some((false, false, false)),
        Law::IsmcAntiwindup => Some((false, false, true)),
        Law::Smc => Some((true, false, false)),
        Law::StateFeedback => Some((false, true, false)),
        Law::SuperTwisting => None,
    }
}

/// Whether φ runs in packs here (`Some(is_sign)`), `None` for a switching function that
/// ticks the scalar law. Exhaustive: a new switching function must be placed here.
fn switching_mask(switching: Switching) -> Option<bool> {
    match switching {
        Switching::BoundaryLayer => Some(false),
        Switching::Sign => Some(true),
        Switching::Tanh => None,
    }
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
        let masks = match (law_masks(c.law), switching_mask(c.switching)) {
            (Some(m), Some(sign)) => Some((m, sign)),
            _ => None,
        };
        let here = exact_estimate
            && law.excitation().is_none()
            && law.precision() == Precision::F64
            && masks.is_some();
        self.here.set(l, here);
        let Some(((smc, state_feedback, antiwindup), sign)) = masks.filter(|_| here) else {
            return false;
        };
        self.c.zip_mut(c, |p, v| p[l] = *v);
        self.smc.set(l, smc);
        self.state_feedback.set(l, state_feedback);
        self.antiwindup.set(l, antiwindup);
        self.sign.set(l, sign);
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
            *x = dot(&self.c.fy[i], y) + dot(&self.c.f1[i], &q);
        }
        let u_c = [-dot(&self.c.k[0], &xhat), -dot(&self.c.k[1], &xhat)];
        let gx = [dot(&self.c.g[0], &xhat), dot(&self.c.g[1], &xhat)];
        let s = [
            self.smc.select(gx[0], gx[0] + z[0]),
            self.smc.select(gx[1], gx[1] + z[1]),
        ];
        let zero = Pack::default();
        let mut v = [zero; 2];
        for (vi, si) in v.iter_mut().zip(s) {
            let layer = si / (si.abs() + self.c.delta);
            let sign = si.gt(zero).select(
                Pack::splat(1.0),
                si.lt(zero).select(Pack::splat(-1.0), zero),
            );
            let phi = self.sign.select(sign, layer);
            *vi = phi * self.c.mu + si * self.c.k_s;
        }
        let mut u_unclipped = [zero; 2];
        let mut u = [zero; 2];
        let mut u_int = [zero; 2];
        for r in 0..2 {
            let corrected = u_c[r] - dot(&self.c.gb_inv[r], &v);
            u_unclipped[r] = self.state_feedback.select(u_c[r], corrected);
            let low = -self.c.torque_limit;
            let w = u_unclipped[r];
            u[r] = w.lt(low).select(
                low,
                w.gt(self.c.torque_limit).select(self.c.torque_limit, w),
            );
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
            let sum = dot(&self.c.phi[i], &self.state) + dot(&self.c.gamma[i], &w);
            *n = sum.abs().lt(self.c.flush_below).select(zero, sum);
        }
        for (st, n) in self.state.iter_mut().zip(next) {
            *st = ticking.select(n, *st);
        }
        TickLanes { u, xhat, s }
    }
}
