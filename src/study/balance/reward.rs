//! The task's reward and the bound on its observations, one lane or a [`Pack`] of lanes: the
//! scalar forms are the packed ones on a single lane, so a single env and a packed fleet agree
//! bit for bit.

use std::f64::consts::FRAC_PI_2;

use crate::lti::pack::{Mask, Pack, Real};

/// The reward's weights on x1² … x6²: position, speed, pitch (1/(π/2)², so a fall costs 1),
/// pitch rate, yaw, yaw rate.
pub const WEIGHTS: [f64; 6] = [0.1, 0.01, 1.0 / (FRAC_PI_2 * FRAC_PI_2), 0.01, 0.1, 0.01];

/// The reward's weight on |a|², a the action in [−1, 1]².
pub const ACTION_WEIGHT: f64 = 0.001;

/// The bound on every observation entry: f32's largest (a state that is no longer finite is
/// reported as ±this).
pub const BOUND: f64 = f32::MAX as f64;

/// The bounded reward, in [0, 1]: 1 − min(1, Σ wᵢ·xᵢ² + 0.001·|a|²), 0 on an ending fall.
#[must_use]
pub fn reward(x: &[f64; 6], a: [f64; 2], terminated: bool) -> f64 {
    let mut m = Mask::splat(false);
    m.set(0, terminated);
    rewards(&x.map(Pack::splat), &a.map(Pack::splat), m)[0]
}

/// [`reward`] of every lane: the states x, the actions a, and the lanes whose episode ended
/// in a fall.
#[must_use]
pub fn rewards(x: &[Pack; 6], a: &[Pack; 2], terminated: Mask) -> Pack {
    let mut cost = ACTION_WEIGHT * (a[0] * a[0] + a[1] * a[1]);
    for (xi, w) in x.iter().zip(WEIGHTS) {
        cost += w * *xi * *xi;
    }
    // Beyond 1 and NaN alike cost 1.
    let one = Pack::splat(1.0);
    let capped = terminated | cost.is_nan() | cost.gt(one);
    1.0 - capped.select(one, cost)
}

/// An observation entry within ±[`BOUND`] (NaN as +BOUND).
#[must_use]
pub fn bounded(v: f64) -> f64 {
    bounded_lanes(Pack::splat(v))[0]
}

/// [`bounded`] in every lane.
#[must_use]
pub fn bounded_lanes(v: Pack) -> Pack {
    let (low, high) = (Pack::splat(-BOUND), Pack::splat(BOUND));
    // `f64::clamp`, then NaN.
    v.is_nan().select(high, Real::clamp(v, low, high))
}
