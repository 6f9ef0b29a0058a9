//! The vocabulary of the laws: which law runs ([`Law`]) and the switching function φ of the
//! sliding-mode laws ([`Switching`]). The simulator re-exports both; their names are the
//! ones scenario files, CSV and `twip export` use, and their codes the C API's `uint32_t`s.

use crate::float::Float;

/// Which law the controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
#[repr(u32)]
pub enum Law {
    /// The paper's ISMC (Eq. 52): u_c − (G·B)⁻¹·(μ·φ(s) + k·s), its integral fed u_c.
    Ismc = 0,
    /// The ISMC whose integral is fed u_c + (u_sent − u) (back-calculation anti-windup).
    IsmcAntiwindup = 1,
    /// The conventional SMC on σ = S·x̂ (no integral), `g` holding S and `gb_inv` (S·B)⁻¹.
    Smc = 2,
    /// The super-twisting SMC on the ISMC's s.
    SuperTwisting = 3,
    /// u = −K·x̂ alone (state feedback, or an LQR gain in `k`).
    StateFeedback = 4,
}

impl Law {
    /// Every law, in the order of their codes.
    pub const ALL: [Law; 5] = [
        Law::Ismc,
        Law::IsmcAntiwindup,
        Law::Smc,
        Law::SuperTwisting,
        Law::StateFeedback,
    ];

    /// The law's name in scenario files and CSV (`ismc`, `ismc_antiwindup`, …).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Law::Ismc => "ismc",
            Law::IsmcAntiwindup => "ismc_antiwindup",
            Law::Smc => "smc",
            Law::SuperTwisting => "super_twisting",
            Law::StateFeedback => "state_feedback",
        }
    }

    /// The law of C code `code` (its discriminant), `None` for a value out of range.
    #[must_use]
    pub const fn from_code(code: u32) -> Option<Law> {
        match code {
            0 => Some(Law::Ismc),
            1 => Some(Law::IsmcAntiwindup),
            2 => Some(Law::Smc),
            3 => Some(Law::SuperTwisting),
            4 => Some(Law::StateFeedback),
            _ => None,
        }
    }

    /// Whether the law has an integral state z (Eq. 46), so that s(0) = 0.
    #[must_use]
    pub const fn has_integral(self) -> bool {
        match self {
            Law::Ismc | Law::IsmcAntiwindup | Law::SuperTwisting => true,
            Law::Smc | Law::StateFeedback => false,
        }
    }
}

/// The switching function φ of the sliding-mode laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
#[repr(u32)]
pub enum Switching {
    /// φ(s) = s/(|s| + δ): the boundary layer of the paper's Eq. (52). The default.
    #[default]
    BoundaryLayer = 0,
    /// φ(s) = sgn(s), Eq. (50), with sgn(0) = 0: the ideal discontinuous law (chatters).
    Sign = 1,
    /// φ(s) = tanh(s/δ): a smooth alternative with the same slope 1/δ at s = 0.
    Tanh = 2,
}

impl Switching {
    /// Every switching function, in the order of their codes.
    pub const ALL: [Switching; 3] = [Switching::BoundaryLayer, Switching::Sign, Switching::Tanh];

    /// The name in scenario files (`boundary_layer`, `sign`, `tanh`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Switching::BoundaryLayer => "boundary_layer",
            Switching::Sign => "sign",
            Switching::Tanh => "tanh",
        }
    }

    /// The switching function of C code `code`, `None` for a value out of range.
    #[must_use]
    pub const fn from_code(code: u32) -> Option<Switching> {
        match code {
            0 => Some(Switching::BoundaryLayer),
            1 => Some(Switching::Sign),
            2 => Some(Switching::Tanh),
            _ => None,
        }
    }

    /// φ(s) for one component, with boundary-layer width `delta`. Every engine that switches
    /// (the firmware's tick, the continuous ISMC, the lanes' scalar fallback) calls this.
    #[inline(always)]
    #[must_use]
    pub fn apply<T: Float>(self, s: T, delta: T) -> T {
        match self {
            Switching::BoundaryLayer => s / (s.abs() + delta),
            Switching::Sign => sign(s),
            Switching::Tanh => (s / delta).tanh(),
        }
    }
}

/// sign(v), sign(0) = 0 (and NaN).
#[inline(always)]
pub(crate) fn sign<T: Float>(v: T) -> T {
    if v > T::ZERO {
        T::ONE
    } else if v < T::ZERO {
        -T::ONE
    } else {
        T::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_names_and_all_agree() {
        for (i, l) in Law::ALL.into_iter().enumerate() {
            assert_eq!(l as u32, i as u32);
            assert_eq!(Law::from_code(i as u32), Some(l));
        }
        assert_eq!(Law::from_code(Law::ALL.len() as u32), None);
        for (i, s) in Switching::ALL.into_iter().enumerate() {
            assert_eq!(s as u32, i as u32);
            assert_eq!(Switching::from_code(i as u32), Some(s));
        }
        assert_eq!(Switching::from_code(u32::MAX), None);
        assert_eq!(Law::SuperTwisting.name(), "super_twisting");
        assert_eq!(Switching::BoundaryLayer.name(), "boundary_layer");
    }

    #[test]
    fn phi_is_each_functions_formula() {
        let d = 0.1_f64;
        assert_eq!(Switching::BoundaryLayer.apply(0.3, d), 0.3 / (0.3 + 0.1));
        assert_eq!(Switching::BoundaryLayer.apply(-0.3, d), -0.3 / (0.3 + 0.1));
        assert_eq!(Switching::Sign.apply(-1e-30, d), -1.0);
        assert_eq!(Switching::Sign.apply(0.0, d), 0.0);
        assert_eq!(Switching::Tanh.apply(0.05, d), libm::tanh(0.5));
        assert_eq!(
            Switching::Tanh.apply(0.05_f32, 0.1_f32),
            libm::tanhf(0.05 / 0.1)
        );
    }
}
