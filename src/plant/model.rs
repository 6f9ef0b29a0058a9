//! The nonlinear TWIP plant, Eqs. (1)–(14), with the corrections of docs/reproduction.md §1.

use nalgebra::{SVector, Vector2, Vector6};
use serde::{Deserialize, Serialize};

use std::ops::Div;

use crate::error::Result;
use crate::lti::pack::Real;
use crate::plant::params::{Derived, Params};

/// The plant state x = (x1..x6) = (position \[m\], velocity [m/s], pitch θ \[rad\], pitch rate
/// [rad/s], yaw ψ \[rad\], yaw rate [rad/s]), Eq. (35).
pub type State = Vector6<f64>;
/// The wheel torques u = (T_L, T_R) [N·m], Eq. (36).
pub type Input = Vector2<f64>;
/// The measured outputs y = (x1, x3, x5), Eq. (37).
pub type Output = SVector<f64, 3>;

/// Index of x1, the straight-line position \[m\].
pub const X1: usize = 0;
/// Index of x2, the straight-line velocity [m/s].
pub const X2: usize = 1;
/// Index of x3, the pitch angle θ \[rad\].
pub const X3: usize = 2;
/// Index of x4, the pitch rate [rad/s].
pub const X4: usize = 3;
/// Index of x5, the yaw angle ψ \[rad\].
pub const X5: usize = 4;
/// Index of x6, the yaw rate [rad/s].
pub const X6: usize = 5;
/// The names of the six states, in order (used for CSV headers).
pub const STATE_NAMES: [&str; 6] = ["x1", "x2", "x3", "x4", "x5", "x6"];
/// The indices of the measured outputs y = (x1, x3, x5).
pub const OUTPUTS: [usize; 3] = [X1, X3, X5];
/// The names of the measured outputs.
pub const OUTPUT_NAMES: [&str; 3] = ["x1", "x3", "x5"];

/// A continuous-time plant ẋ = f(x, u) with a fixed-size state and input.
pub trait Plant<const N: usize, const M: usize> {
    /// The time derivative of the state.
    fn deriv(&self, x: &SVector<f64, N>, u: &SVector<f64, M>) -> SVector<f64, N>;
}

/// The sign of b4 in Eq. (11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum B4Sign {
    /// b4 = −(p16·cos x3 + p17)/η1: a forward torque pitches the body back, as the Lagrange
    /// equations say (docs/reproduction.md §1). The default.
    #[default]
    Physical,
    /// b4 = +(p16·cos x3 + p17)/η1, as Eq. (11) is printed.
    AsPrinted,
}

impl B4Sign {
    /// −1 for [`B4Sign::Physical`], +1 as printed.
    pub(crate) fn factor(self) -> f64 {
        match self {
            B4Sign::Physical => -1.0,
            B4Sign::AsPrinted => 1.0,
        }
    }
}

/// The nonlinear two-wheeled inverted pendulum, Eqs. (1)–(14).
///
/// The constants p1..p18 are computed once, at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twip {
    params: Params,
    derived: Derived,
    b4_sign: B4Sign,
}

impl Twip {
    /// A TWIP with the given parameters, after [`Params::validate`].
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameters`] when a parameter is not finite or not physical.
    pub fn new(params: Params, b4_sign: B4Sign) -> Result<Self> {
        params.validate()?;
        Ok(Twip {
            params,
            derived: params.derived(),
            b4_sign,
        })
    }

    /// A TWIP from parameters known to be valid (checked by the caller).
    pub(crate) fn from_valid(params: Params, b4_sign: B4Sign) -> Self {
        Twip {
            params,
            derived: params.derived(),
            b4_sign,
        }
    }

    /// The parameters this plant was built with.
    #[must_use]
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The derived constants p1..p18.
    #[must_use]
    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// The sign convention for b4.
    #[must_use]
    pub fn b4_sign(&self) -> B4Sign {
        self.b4_sign
    }

    /// Eqs. (2), (4), (6): the accelerations (ẋ2, ẋ4, ẋ6) for torques T_L, T_R.
    #[inline(always)]
    fn accelerations(&self, x: &State, u: &Input) -> [f64; 3] {
        accelerations(
            &self.derived.p,
            self.b4_sign.factor(),
            crate::plant::trig::sincos(x[X3]),
            [x[X2], x[X4], x[X6]],
            [u[0], u[1]],
        )
    }

    /// The mechanical energy E (docs/reproduction.md §1), conserved when T_L = T_R = 0:
    ///
    /// E = ½M·x2² + m_B·l·cos(x3)·x2·x4 + ½I_p·x4² + ½η2(x3)·x6² + m_B·g·l·cos(x3),
    /// with M = m_B + 2m_W + 2J/r² and I_p = I2 + m_B·l².
    #[must_use]
    pub fn energy(&self, x: &State) -> f64 {
        let q = &self.params;
        let p = &self.derived.p;
        let (s, c) = crate::plant::trig::sincos(x[X3]);
        let eta2 = p[3] + p[4] * s * s;
        0.5 * self.derived.mass * x[X2] * x[X2]
            + q.m_b * q.l * c * x[X2] * x[X4]
            + 0.5 * self.derived.pitch_inertia * x[X4] * x[X4]
            + 0.5 * eta2 * x[X6] * x[X6]
            + q.m_b * q.g * q.l * c
    }
}

/// Eqs. (2), (4), (6) for one state or a pack of states (the lane engine): the accelerations
/// (ẋ2, ẋ4, ẋ6) from p1..p18, the sign factor of b4, (sin x3, cos x3), the rates (x2, x4, x6)
/// and the torques (T_L, T_R).
///
/// a_i(x)·x3 carries sin(x3)/x3·x3, computed as sin(x3) (no division, no special case).
/// ẋ2 and ẋ4 share 1/η1, computed once.
#[inline(always)]
pub(crate) fn accelerations<T: Real>(
    p: &[T; 19],
    b4_factor: T,
    (s, c): (T, T),
    [v, w, r]: [T; 3],
    [u_l, u_r]: [T; 2],
) -> [T; 3]
where
    f64: Div<T, Output = T>,
{
    let s2 = s * s;
    let inv_eta1 = 1.0 / (p[1] + p[2] * s2); // Eq. (13)
    let eta2 = p[3] + p[4] * s2; // Eq. (14)
    let sum = u_l + u_r;
    let diff = u_l - u_r;
    let r2 = r * r;
    // Eq. (7) × x3 and Eq. (10) with η1(x3).
    let a2x3 = s * (p[5] * c + p[6] * w * w + p[7] * r2 + p[8] * c * c * r2);
    let b2 = p[14] * c + p[15];
    // Eq. (8) × x3 and Eq. (11) with the sign of `b4_sign`.
    let a4x3 = s * (p[9] + p[10] * w * w * c + p[11] * c * r2);
    let b4 = b4_factor * (p[16] * c + p[17]);
    // Eq. (9) × x3 and Eq. (12) with η2(x3).
    let a6x3 = s * (p[12] * w * r * c + p[13] * v * r);
    let b6 = p[18];
    [
        (a2x3 + b2 * sum) * inv_eta1,
        (a4x3 + b4 * sum) * inv_eta1,
        (a6x3 + b6 * diff) / eta2,
    ]
}

impl Plant<6, 2> for Twip {
    /// Eqs. (1)–(6).
    #[inline(always)]
    fn deriv(&self, x: &State, u: &Input) -> State {
        let [dv, dw, dr] = self.accelerations(x, u);
        State::new(x[X2], dv, x[X4], dw, x[X6], dr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn twip() -> Twip {
        Twip::new(Params::default(), B4Sign::Physical).expect("Table 1 is valid")
    }

    #[test]
    fn upright_at_rest_is_an_equilibrium() {
        let f = twip().deriv(&State::zeros(), &Input::zeros());
        assert_eq!(f, State::zeros());
    }

    #[test]
    fn forward_torque_pushes_base_forward_and_pitches_back() {
        let f = twip().deriv(&State::zeros(), &Input::new(1.0, 1.0));
        assert!(f[X2] > 0.0 && f[X4] < 0.0, "{f}");
        let printed = Twip::new(Params::default(), B4Sign::AsPrinted).expect("valid");
        let g = printed.deriv(&State::zeros(), &Input::new(1.0, 1.0));
        assert!(g[X4] > 0.0 && (g[X4] + f[X4]).abs() < 1e-12);
    }

    #[test]
    fn invalid_parameters_are_refused() {
        let q = Params {
            l: 0.0,
            ..Params::default()
        };
        assert!(Twip::new(q, B4Sign::Physical).is_err());
    }
}
