//! The integral sliding mode controller, Eqs. (46)–(52).
//!
//! s = G·x̂ + z,  ż = −G·(A·x̂ + B·u_c),  z(0) = −G·x̂(0)  (so s(0) = 0, Eqs. 46–49)
//! u = u_c − (G·B)⁻¹·(μ·φ(s) + k·s),  u_c = −K·x̂        (Eqs. 45, 50–52)
//!
//! G = (BᵀB)⁻¹Bᵀ is the left pseudo-inverse of B, so G·B = I. φ is the switching function:
//! the boundary layer s/(|s| + δ) of Eq. (52) by default, sgn(s) of Eq. (50), or tanh(s/δ).
//!
//! The integral state z is part of the closed-loop state that the simulator integrates (with
//! the plant and the observer, docs/reproduction.md §6), so [`Ismc::control`] is a pure function
//! of (x̂, z): the RK4 stages may evaluate it at states that are never accepted.

use nalgebra::{Matrix2, Matrix2x6, Matrix6, Matrix6x2, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::plant::model::{Input, State};

/// The function φ that replaces sgn(s) in the discontinuous part of the control (Eqs. 50, 52),
/// owned by the firmware crate so that the simulated and the flashed law share one definition.
pub use twip_firmware::Switching;

/// Which control law runs in the loop. In scenario files and CSV by [`ControllerKind::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// The full ISMC law, Eq. (52).
    Ismc,
    /// u = −K·x̂ alone: the ISMC with its discontinuous part off. This is the paper's "LQR"
    /// baseline, which has "the same feedback gain matrix" (docs/reproduction.md §3).
    StateFeedback,
    /// u = −K_lqr·x̂ with K_lqr the optimal gain for the scenario's Q and R
    /// ([`crate::lti::lqr::lqr`]): a true LQR, with the same observer.
    Lqr,
    /// The conventional sliding mode controller: u = u_c − (S·B)⁻¹·(μ·φ(σ) + k·σ) on the
    /// linear surface σ = S·x̂, S = Bᵀ·P with P the Lyapunov matrix of A − B·K, without the
    /// ISMC's integral term, so σ(0) = S·x̂(0) ≠ 0 and there is a reaching phase (Utkin,
    /// *Sliding Modes in Control and Optimization*, 1992). A discrete-time law
    /// ([`crate::control::sampled`]).
    Smc,
    /// The super-twisting (second-order) SMC on the ISMC's sliding variable s: continuous
    /// control v = k1·|s|^½·sign(s) + w, ẇ = k2·sign(s) (Levant, Int. J. Control 58, 1993;
    /// gains as Moreno and Osorio, CDC 2008). A discrete-time law.
    SuperTwisting,
    /// The ISMC with back-calculation anti-windup for the torque limit: the integral is fed
    /// the nominal torque corrected by what the limit took off, u_c + (u_sent − u), so that it
    /// tracks the torque the wheels get (Åström and Rundqwist, ACC 1989, for the PI case).
    /// Without a limit it is the ISMC. A discrete-time law.
    IsmcAntiwindup,
    /// A user's [`crate::control::Controller`], by the name it was given (from Rust code only:
    /// not in scenario files).
    Custom(&'static str),
}

crate::names::closed_set!(ControllerKind, "controller");

impl ControllerKind {
    /// Every built-in law.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::Ismc,
        ControllerKind::Smc,
        ControllerKind::SuperTwisting,
        ControllerKind::IsmcAntiwindup,
        ControllerKind::StateFeedback,
        ControllerKind::Lqr,
    ];

    /// Whether the law exists only in discrete time (run by the sampled loop, at every step
    /// when the scenario has no `[sampling]`).
    #[must_use]
    pub fn is_discrete_only(self) -> bool {
        matches!(
            self,
            ControllerKind::Smc
                | ControllerKind::SuperTwisting
                | ControllerKind::IsmcAntiwindup
                | ControllerKind::Custom(_)
        )
    }

    /// Whether the law has a sliding variable (and so a reaching time).
    #[must_use]
    pub fn is_sliding(self) -> bool {
        !matches!(
            self,
            ControllerKind::StateFeedback | ControllerKind::Lqr | ControllerKind::Custom(_)
        )
    }

    /// The name used in scenario files and CSV (`ismc`, `state_feedback`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Ismc => "ismc",
            ControllerKind::StateFeedback => "state_feedback",
            ControllerKind::Lqr => "lqr",
            ControllerKind::Smc => "smc",
            ControllerKind::SuperTwisting => "super_twisting",
            ControllerKind::IsmcAntiwindup => "ismc_antiwindup",
            ControllerKind::Custom(name) => name,
        }
    }

    /// The firmware law that runs this kind in the sampled loop: state feedback for the
    /// "LQR" baselines (their gain in `k`) and for a user's law (which the loop does not run
    /// through the firmware).
    #[must_use]
    pub fn law(self) -> twip_firmware::Law {
        use twip_firmware::Law;
        match self {
            ControllerKind::Ismc => Law::Ismc,
            ControllerKind::IsmcAntiwindup => Law::IsmcAntiwindup,
            ControllerKind::Smc => Law::Smc,
            ControllerKind::SuperTwisting => Law::SuperTwisting,
            ControllerKind::StateFeedback | ControllerKind::Lqr | ControllerKind::Custom(_) => {
                Law::StateFeedback
            }
        }
    }

    /// The label the paper's tables use (`ISMC`, `LQR`).
    #[must_use]
    pub fn paper_label(self) -> &'static str {
        match self {
            ControllerKind::Ismc => "ISMC",
            ControllerKind::StateFeedback => "LQR",
            ControllerKind::Lqr => "optimal LQR",
            ControllerKind::Smc => "SMC",
            ControllerKind::SuperTwisting => "super-twisting",
            ControllerKind::IsmcAntiwindup => "ISMC + anti-windup",
            ControllerKind::Custom(name) => name,
        }
    }
}

impl Serialize for ControllerKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ControllerKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        ControllerKind::from_name(&name).map_err(|_| {
            serde::de::Error::custom(format!(
                "unknown controller `{name}`, expected one of {}",
                ControllerKind::ALL
                    .map(|k| format!("`{}`", k.name()))
                    .join(", ")
            ))
        })
    }
}

/// The tuning of the sliding-mode part: μ, k, δ and φ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcTuning {
    /// μ > 0, the gain of the switching term (paper: 2).
    pub mu: f64,
    /// k ≥ 0, the gain of the proportional reaching term (paper: 3).
    pub k: f64,
    /// δ > 0, the boundary-layer width (docs/reproduction.md §4: 0.1).
    pub delta: f64,
    /// The switching function φ.
    pub switching: Switching,
    /// k1 of the super-twisting law (the |s|^½ gain).
    pub st_k1: f64,
    /// k2 of the super-twisting law (the integral gain).
    pub st_k2: f64,
}

impl Default for IsmcTuning {
    fn default() -> Self {
        IsmcTuning {
            mu: 2.0,
            k: 3.0,
            delta: 0.1,
            switching: Switching::BoundaryLayer,
            // k1 = 1.5·√L, k2 = 1.1·L for a perturbation of the s-dynamics whose rate is at
            // most L = 4 (the paper's 0.3 N·m disturbances give 0.3; the rest is margin for
            // the observer's error and the nonlinear plant).
            st_k1: 3.0,
            st_k2: 4.4,
        }
    }
}

impl IsmcTuning {
    /// Checks μ > 0, k ≥ 0, δ > 0, all finite.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        let checks = [
            ("mu", self.mu, self.mu > 0.0, "> 0"),
            ("k", self.k, self.k >= 0.0, ">= 0"),
            ("delta", self.delta, self.delta > 0.0, "> 0"),
            ("st_k1", self.st_k1, self.st_k1 > 0.0, "> 0"),
            ("st_k2", self.st_k2, self.st_k2 > 0.0, "> 0"),
        ];
        for (name, v, ok, rule) in checks {
            if !v.is_finite() || !ok {
                return Err(Error::input(
                    name,
                    format!("{v:?} must be finite and {rule}"),
                ));
            }
        }
        Ok(())
    }
}

/// What the controller puts out at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// The commanded torque u (T_L, T_R) [N·m].
    pub u: Input,
    /// The sliding variable s = G·x̂ + z (Eq. 46).
    pub s: Vector2<f64>,
    /// ż = −G·(A·x̂ + B·u_c) (Eq. 48).
    pub z_dot: Vector2<f64>,
}

/// The ISMC (or, with [`ControllerKind::StateFeedback`], its continuous part alone).
///
/// The matrices G, G·A, G·B and (G·B)⁻¹ are computed once from (A, B) by [`Ismc::new`] and
/// are private, so they always belong together; read them through the accessors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ismc {
    /// K (2×6), u_c = −K·x̂.
    k_gain: Matrix2x6<f64>,
    /// G = (BᵀB)⁻¹Bᵀ (2×6).
    g: Matrix2x6<f64>,
    /// (G·B)⁻¹ (2×2); the identity up to rounding for the pseudo-inverse G.
    gb_inv: Matrix2<f64>,
    /// G·A (2×6), precomputed for ż.
    ga: Matrix2x6<f64>,
    /// G·B (2×2), precomputed for ż.
    gb: Matrix2<f64>,
    /// μ, k, δ, φ.
    tuning: IsmcTuning,
    /// ISMC or state feedback alone.
    kind: ControllerKind,
}

/// The left pseudo-inverse G = (BᵀB)⁻¹Bᵀ of B.
///
/// # Errors
/// [`Error::Numerical`] when B does not have full column rank.
pub fn left_pseudo_inverse(b: &Matrix6x2<f64>) -> Result<Matrix2x6<f64>> {
    let btb = b.transpose() * b;
    let inv = btb
        .try_inverse()
        .ok_or_else(|| Error::Numerical("BᵀB is singular: B lacks full column rank".into()))?;
    Ok(inv * b.transpose())
}

impl Ismc {
    /// The controller for the linear model (A, B) with gain K.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a bad tuning; [`Error::Numerical`] when B lacks full column
    /// rank.
    pub fn new(
        a: &Matrix6<f64>,
        b: &Matrix6x2<f64>,
        k_gain: Matrix2x6<f64>,
        tuning: IsmcTuning,
        kind: ControllerKind,
    ) -> Result<Self> {
        tuning.validate()?;
        let g = left_pseudo_inverse(b)?;
        let gb = g * b;
        let gb_inv = gb
            .try_inverse()
            .ok_or_else(|| Error::Numerical("G·B is singular".into()))?;
        Ok(Ismc {
            k_gain,
            g,
            gb_inv,
            ga: g * a,
            gb,
            tuning,
            kind,
        })
    }

    /// The same law with another gain K and kind (G and its products depend on (A, B) only,
    /// so they stay valid): how the state-feedback and LQR baselines share the ISMC's design.
    #[must_use]
    pub fn with_gain(&self, k_gain: Matrix2x6<f64>, kind: ControllerKind) -> Self {
        Ismc {
            k_gain,
            kind,
            ..*self
        }
    }

    /// K (2×6), u_c = −K·x̂ (Eq. 45).
    #[must_use]
    pub fn k_gain(&self) -> &Matrix2x6<f64> {
        &self.k_gain
    }

    /// G = (BᵀB)⁻¹Bᵀ (2×6), the left pseudo-inverse of B (Eq. 46).
    #[must_use]
    pub fn g(&self) -> &Matrix2x6<f64> {
        &self.g
    }

    /// (G·B)⁻¹ (2×2); the identity up to rounding for the pseudo-inverse G (Eq. 52).
    #[must_use]
    pub fn gb_inv(&self) -> &Matrix2<f64> {
        &self.gb_inv
    }

    /// G·A (2×6), for ż (Eq. 48).
    #[must_use]
    pub fn ga(&self) -> &Matrix2x6<f64> {
        &self.ga
    }

    /// G·B (2×2), for ż (Eq. 48).
    #[must_use]
    pub fn gb(&self) -> &Matrix2<f64> {
        &self.gb
    }

    /// μ, k, δ and the switching function.
    #[must_use]
    pub fn tuning(&self) -> &IsmcTuning {
        &self.tuning
    }

    /// ISMC, state feedback or LQR.
    #[must_use]
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// z(0) = −G·x̂(0), which makes s(0) = 0 (Eq. 49).
    #[must_use]
    pub fn initial_integral(&self, xhat0: &State) -> Vector2<f64> {
        -(self.g * xhat0)
    }

    /// u from its continuous part u_c = −K·x̂ and the sliding variable s (Eqs. 50–52).
    #[inline]
    #[must_use]
    pub fn control_from(&self, uc: &Vector2<f64>, s: &Vector2<f64>) -> Input {
        match self.kind {
            ControllerKind::StateFeedback | ControllerKind::Lqr | ControllerKind::Custom(_) => *uc,
            // Super-twisting's switching part has a state; the sampled controller adds it.
            ControllerKind::SuperTwisting => *uc,
            ControllerKind::Ismc | ControllerKind::Smc | ControllerKind::IsmcAntiwindup => {
                let t = &self.tuning;
                let phi = s.map(|si| t.switching.apply(si, t.delta));
                uc - self.gb_inv * (phi * t.mu + s * t.k)
            }
        }
    }

    /// The control law at estimate x̂ and integral state z (Eqs. 45–52).
    #[inline]
    #[must_use]
    pub fn control(&self, xhat: &State, z: &Vector2<f64>) -> ControlOutput {
        let uc = -(self.k_gain * xhat);
        let s = self.g * xhat + z;
        let z_dot = -(self.ga * xhat + self.gb * uc);
        let u = self.control_from(&uc, &s);
        ControlOutput { u, s, z_dot }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tuning_validation_names_the_parameter() {
        let bad = IsmcTuning {
            delta: 0.0,
            ..IsmcTuning::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("delta"));
        let nan = IsmcTuning {
            mu: f64::NAN,
            ..IsmcTuning::default()
        };
        assert!(nan.validate().unwrap_err().to_string().contains("mu"));
    }
}
