//! The nonlinear TWIP plant, Eqs. (1)–(14), with the corrections of docs/reproduction.md §1.

use nalgebra::{SVector, Vector2, Vector6};
use serde::{Deserialize, Serialize};

use std::ops::Div;

use crate::error::{Error, Result};
use crate::lti::pack::Real;
use crate::plant::drive::Drive;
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
/// The constants p1..p18 are computed once, at construction. With a [`Drive`] that is not
/// plain (a voltage or speed command, a rotor, frictions), the input is the actuator's command
/// and the accelerations come from the mass matrix (`DrivenTerms`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twip {
    params: Params,
    derived: Derived,
    b4_sign: B4Sign,
    /// The actuator's dynamics, when they are not plain.
    driven: Option<DrivenTerms<f64>>,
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
            driven: None,
        })
    }

    /// A TWIP from parameters known to be valid (checked by the caller).
    pub(crate) fn from_valid(params: Params, b4_sign: B4Sign) -> Self {
        Twip {
            params,
            derived: params.derived(),
            b4_sign,
            driven: None,
        }
    }

    /// This TWIP driven by `drive`: its input becomes the actuator's command, and the rotor,
    /// the frictions and the drive's torque law enter its derivative. A plain drive leaves
    /// the plant as it is.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`design.b4_sign`) for a drive that is not plain on the
    /// printed sign of b4, which no mass matrix gives.
    pub fn with_drive(self, drive: Drive) -> Result<Self> {
        if !drive.is_plain() && self.b4_sign == B4Sign::AsPrinted {
            return Err(Error::input(
                "design.b4_sign",
                "as_printed is the paper's sign of b4, which no mechanics gives; a motor \
                 model (kind, rotor_inertia, frictions) needs b4_sign = \"physical\"",
            ));
        }
        Ok(self.driven_by(drive))
    }

    /// [`Twip::with_drive`] for a drive already checked against the sign of b4.
    pub(crate) fn driven_by(mut self, drive: Drive) -> Self {
        self.driven = (!drive.is_plain()).then(|| DrivenTerms::new(&self.params, &drive));
        self
    }

    /// The actuator's dynamics ([`Drive::PLAIN`] for the paper's wheels).
    #[must_use]
    pub fn drive(&self) -> Drive {
        self.driven.map_or(Drive::PLAIN, |t| t.drive)
    }

    /// The terms of the driven accelerations, when the drive is not plain.
    pub(crate) fn driven_terms(&self) -> Option<&DrivenTerms<f64>> {
        self.driven.as_ref()
    }

    /// ẋ with the input `held` held at the wheels and the disturbance torque `d` added to the
    /// wheels': for the paper's wheels `deriv(x, held + d)`; with a drive, its torque law,
    /// rotor and frictions at this state.
    #[inline(always)]
    #[must_use]
    pub fn deriv_held(&self, x: &State, held: &Input, d: &Input) -> State {
        match &self.driven {
            None => self.deriv(x, &(held + d)),
            Some(terms) => {
                let [dv, dw, dr] = driven_accelerations(
                    terms,
                    crate::plant::trig::sincos(x[X3]),
                    [x[X2], x[X4], x[X6]],
                    [held[0], held[1]],
                    [d[0], d[1]],
                    Terms::of(&terms.drive),
                );
                State::new(x[X2], dv, x[X4], dw, x[X6], dr)
            }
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

/// The constants of the driven plant's accelerations, for one plant or a pack of plants
/// (each lane its own): the mass matrix of (x, θ) with the rotors' inertia, the yaw inertia,
/// and the drive's numbers, folded where the algebra allows (the stage's operations are the
/// driven plant's cost: `benches/goals.sh` holds it to 1.1 × the paper's wheels).
///
/// The rotors' kinetic energy ½·J_r·(ω_L² + ω_R²), J_r = J_m·n², with ω = φ̇ − θ̇, adds
/// 2·J_r/r² to M11, −2·J_r/r to M12, 2·J_r to M22 and 2·J_r·d²/r² to the yaw inertia, all
/// constant, so it brings no Coriolis terms (docs/actuators.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DrivenTerms<T> {
    /// M11 = m_B + 2·m_W + 2·J/r² + 2·J_r/r².
    pub(crate) m11: T,
    /// m_B·l (M12 = m_B·l·cos θ − 2·J_r/r).
    pub(crate) mbl: T,
    /// 2·J_r/r.
    pub(crate) rotor_coupling: T,
    /// M22 = I2 + m_B·l² + 2·J_r.
    pub(crate) m22: T,
    /// M11·M22 (det M = M11·M22 − M12²).
    pub(crate) m11_m22: T,
    /// m_B·g·l.
    pub(crate) mbgl: T,
    /// p4 = I1 + m_B·l² − I3 (η2 = p3 + 2·J_r·d²/r² + p4·sin²θ), and 2·p4.
    pub(crate) p4: T,
    pub(crate) two_p4: T,
    /// p3 + 2·J_r·d²/r².
    pub(crate) yaw: T,
    /// d, r, 1/r and d/r (the stage multiplies by 1/r: its divisions are its cost).
    pub(crate) d: T,
    pub(crate) r: T,
    pub(crate) inv_r: T,
    pub(crate) d_over_r: T,
    /// The drive's gain, back and limit (its torque clip(gain·c − back·ω, ±limit), the
    /// trace's torque).
    pub(crate) gain: T,
    pub(crate) back: T,
    pub(crate) limit: T,
    /// In the stage, T = clip(gain·c − back_total·ω, ±limit) − viscous_out·ω: without a
    /// limit the viscous friction folds into back (back_total = back + b_m, viscous_out 0).
    pub(crate) back_total: T,
    pub(crate) viscous_out: T,
    /// The floor friction's generalised forces −b_w·φ̇, summed over the wheels: −floor_x·ẋ
    /// on x (floor_x = 2·b_w/r²) and −floor_psi·ψ̇ on ψ (floor_psi = 2·b_w·d²/r²).
    pub(crate) floor_x: T,
    pub(crate) floor_psi: T,
    /// c_f and 1/ω_c.
    pub(crate) coulomb: T,
    pub(crate) inv_coulomb_speed: T,
    /// The drive these came from.
    pub(crate) drive: Drive,
}

/// Which of the driven stage's optional terms to compute: a limit on the drive's torque, a
/// floor friction, a Coulomb friction. For one plant, whether it has them; for a pack,
/// whether any lane has them (a lane without a term computes it as an exact zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Terms {
    pub(crate) clipped: bool,
    pub(crate) floor: bool,
    pub(crate) coulomb: bool,
}

impl Terms {
    /// The terms of one plant's drive.
    pub(crate) fn of(drive: &Drive) -> Self {
        Terms {
            clipped: drive.limit.is_finite(),
            floor: drive.floor != 0.0,
            coulomb: drive.coulomb != 0.0,
        }
    }

    /// The terms either has.
    pub(crate) fn or(self, other: Terms) -> Self {
        Terms {
            clipped: self.clipped || other.clipped,
            floor: self.floor || other.floor,
            coulomb: self.coulomb || other.coulomb,
        }
    }
}

impl<T: Copy> DrivenTerms<T> {
    /// The numbers, in declaration order (the one list of them, with
    /// [`DrivenTerms::filled`]).
    pub(crate) fn numbers_mut(&mut self) -> [&mut T; 22] {
        [
            &mut self.m11,
            &mut self.mbl,
            &mut self.rotor_coupling,
            &mut self.m22,
            &mut self.m11_m22,
            &mut self.mbgl,
            &mut self.p4,
            &mut self.two_p4,
            &mut self.yaw,
            &mut self.d,
            &mut self.r,
            &mut self.inv_r,
            &mut self.d_over_r,
            &mut self.gain,
            &mut self.back,
            &mut self.limit,
            &mut self.back_total,
            &mut self.viscous_out,
            &mut self.floor_x,
            &mut self.floor_psi,
            &mut self.coulomb,
            &mut self.inv_coulomb_speed,
        ]
    }

    /// Terms with every number `v` and the drive `drive`, for [`DrivenTerms::numbers_mut`]
    /// to fill.
    pub(crate) fn filled(v: T, drive: Drive) -> Self {
        DrivenTerms {
            m11: v,
            mbl: v,
            rotor_coupling: v,
            m22: v,
            m11_m22: v,
            mbgl: v,
            p4: v,
            two_p4: v,
            yaw: v,
            d: v,
            r: v,
            inv_r: v,
            d_over_r: v,
            gain: v,
            back: v,
            limit: v,
            back_total: v,
            viscous_out: v,
            floor_x: v,
            floor_psi: v,
            coulomb: v,
            inv_coulomb_speed: v,
            drive,
        }
    }
}

impl DrivenTerms<f64> {
    /// These terms as T: every number in every lane of a pack, or as it is.
    pub(crate) fn splat<T: Real>(&self) -> DrivenTerms<T> {
        let mut from = *self;
        let mut out = DrivenTerms::filled(T::splat(0.0), self.drive);
        for (o, v) in out.numbers_mut().into_iter().zip(from.numbers_mut()) {
            *o = T::splat(*v);
        }
        out
    }

    /// The terms of the plant `q` driven by `drive`.
    pub(crate) fn new(q: &Params, drive: &Drive) -> Self {
        let derived = q.derived();
        let jr = drive.rotor;
        let r2 = q.r * q.r;
        let (m11, m22) = (
            derived.mass + 2.0 * jr / r2,
            derived.pitch_inertia + 2.0 * jr,
        );
        let clipped = drive.limit.is_finite();
        DrivenTerms {
            m11,
            mbl: q.m_b * q.l,
            rotor_coupling: 2.0 * jr / q.r,
            m22,
            m11_m22: m11 * m22,
            mbgl: q.m_b * q.g * q.l,
            p4: derived.p[4],
            two_p4: 2.0 * derived.p[4],
            yaw: derived.p[3] + 2.0 * jr * q.d * q.d / r2,
            d: q.d,
            r: q.r,
            inv_r: 1.0 / q.r,
            d_over_r: q.d / q.r,
            gain: drive.gain,
            back: drive.back,
            limit: drive.limit,
            back_total: if clipped {
                drive.back
            } else {
                drive.back + drive.viscous
            },
            viscous_out: if clipped { drive.viscous } else { 0.0 },
            floor_x: 2.0 * drive.floor / r2,
            floor_psi: 2.0 * drive.floor * q.d * q.d / r2,
            coulomb: drive.coulomb,
            inv_coulomb_speed: 1.0 / drive.coulomb_speed,
            drive: *drive,
        }
    }
}

/// The accelerations (ẋ2, ẋ4, ẋ6) of the driven plant, for one state or a pack of states,
/// from the Lagrange equations of the paper's model (docs/reproduction.md §1) with the
/// generalised forces of the wheels' torques:
///
/// M·(ẍ, θ̈) = (Q_x + m_B·l·sin θ·(θ̇² + ψ̇²), Q_θ + m_B·g·l·sin θ + p4·sin θ·cos θ·ψ̇²),
/// η2·ψ̈ = Q_ψ − (2·p4·cos θ·θ̇ + m_B·l·ẋ)·sin θ·ψ̇,
///
/// Q_x = (T_L + T_R + F_L + F_R)/r, Q_θ = −(T_L + T_R), Q_ψ = d·(T_R − T_L + F_R − F_L)/r, with
/// T = τ − b_m·ω − c_f·tanh(ω/ω_c) + disturbance on each wheel and F = −b_w·φ̇ (summed over
/// the wheels, −2·b_w/r²·ẋ on x and −2·b_w·d²/r²·ψ̇ on ψ). With a plain drive these are
/// Eqs. (2), (4), (6) (a test compares them). `terms` says which optional terms to compute.
#[inline(always)]
pub(crate) fn driven_accelerations<T: Real>(
    k: &DrivenTerms<T>,
    (s, c): (T, T),
    [v, w, yaw_rate]: [T; 3],
    held: [T; 2],
    dist: [T; 2],
    terms: Terms,
) -> [T; 3]
where
    f64: Div<T, Output = T>,
{
    let turn = k.d * yaw_rate;
    let rel = [(v - turn) * k.inv_r - w, (v + turn) * k.inv_r - w];
    let mut wheel = [T::splat(0.0); 2];
    for i in 0..2 {
        let mut t = k.gain * held[i] - k.back_total * rel[i];
        if terms.clipped {
            t = t.clamp(-k.limit, k.limit) - k.viscous_out * rel[i];
        }
        t = t + dist[i];
        if terms.coulomb {
            t = t - k.coulomb * (rel[i] * k.inv_coulomb_speed).tanh();
        }
        wheel[i] = t;
    }
    let sum = wheel[0] + wheel[1];
    let mut q_x = sum * k.inv_r;
    let mut q_psi = k.d_over_r * (wheel[1] - wheel[0]);
    if terms.floor {
        q_x = q_x - k.floor_x * v;
        q_psi = q_psi - k.floor_psi * yaw_rate;
    }
    let yaw2 = yaw_rate * yaw_rate;
    let rhs_x = q_x + k.mbl * s * (w * w + yaw2);
    let rhs_theta = (k.mbgl * s + k.p4 * s * c * yaw2) - sum;
    let rhs_psi = q_psi - (k.two_p4 * c * w + k.mbl * v) * s * yaw_rate;
    let m12 = k.mbl * c - k.rotor_coupling;
    let inv_det = 1.0 / (k.m11_m22 - m12 * m12);
    let eta2 = k.yaw + k.p4 * s * s;
    [
        (k.m22 * rhs_x - m12 * rhs_theta) * inv_det,
        (k.m11 * rhs_theta - m12 * rhs_x) * inv_det,
        rhs_psi / eta2,
    ]
}
impl Plant<6, 2> for Twip {
    /// Eqs. (1)–(6); with a drive, the command held and no disturbance.
    #[inline(always)]
    fn deriv(&self, x: &State, u: &Input) -> State {
        if self.driven.is_some() {
            return self.deriv_held(x, u, &Input::zeros());
        }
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

    /// One classical RK4 step of ẋ = g(x) (the plant layer's own, for its tests).
    fn rk4(g: &mut impl FnMut(&State) -> State, x: &State, h: f64) -> State {
        let k1 = g(x);
        let k2 = g(&(x + k1 * (h / 2.0)));
        let k3 = g(&(x + k2 * (h / 2.0)));
        let k4 = g(&(x + k3 * h));
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    /// A drive with every term: gear 30, a rotor, the three frictions and a DC motor of
    /// k_e = k_t = 0.02, R = 2 Ω (gain n·k_t/R, back n²·k_t·k_e/R, by hand).
    fn motor() -> Drive {
        let n = 30.0;
        Drive {
            torque: false,
            command_unit: "V",
            gain: n * 0.02 / 2.0,
            back: n * n * 0.02 * 0.02 / 2.0,
            limit: f64::INFINITY,
            viscous: 0.05,
            floor: 0.02,
            coulomb: 0.3,
            coulomb_speed: 0.5,
            rotor: 2e-5 * n * n,
        }
    }

    /// Some states and inputs well away from the upright, all rates non-zero.
    fn cases() -> Vec<(State, Input)> {
        let mut out = Vec::new();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let x = State::from_fn(|i, _| next() * [1.0, 2.0, 1.2, 3.0, 3.0, 2.0][i]);
            out.push((x, Input::new(5.0 * next(), 5.0 * next())));
        }
        out
    }

    #[test]
    fn the_mass_matrix_form_with_a_plain_drive_is_the_papers_equations() {
        let plant = twip();
        let terms = DrivenTerms::new(plant.params(), &Drive::PLAIN);
        let mut checked = 0;
        for (x, u) in cases() {
            let paper = plant.deriv(&x, &u);
            let [dv, dw, dr] = driven_accelerations(
                &terms,
                crate::plant::trig::sincos(x[X3]),
                [x[X2], x[X4], x[X6]],
                [u[0], u[1]],
                [0.0, 0.0],
                Terms::default(),
            );
            for (a, b) in [(paper[X2], dv), (paper[X4], dw), (paper[X6], dr)] {
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(1.0),
                    "{a} vs {b} at {x}"
                );
            }
            checked += 1;
        }
        assert_eq!(checked, 200);
    }

    /// The energy of the paper's model plus the rotors' ½·J_r·(ω_L² + ω_R²), written from
    /// the kinetic energy, not from the code's mass matrix.
    fn energy_with_rotors(plant: &Twip, jr: f64, x: &State) -> f64 {
        let q = plant.params();
        let wl = (x[X2] - q.d * x[X6]) / q.r - x[X4];
        let wr = (x[X2] + q.d * x[X6]) / q.r - x[X4];
        plant.energy(x) + 0.5 * jr * (wl * wl + wr * wr)
    }

    #[test]
    fn the_power_of_the_wheel_torques_is_the_rate_of_the_energy() {
        // dE/dt along the motion equals Σ T·ω + F·φ̇: the drive's and frictions' torques
        // times the speeds they act on (T on ω, F on the wheel's spin), for every state.
        let drive = motor();
        let plant = twip().with_drive(drive).expect("physical sign");
        let q = *plant.params();
        let mut checked = 0;
        for (x, c) in cases() {
            let dx = plant.deriv(&x, &c);
            let h = 1e-6;
            let grad = State::from_fn(|i, _| {
                let (mut xp, mut xm) = (x, x);
                xp[i] += h;
                xm[i] -= h;
                (energy_with_rotors(&plant, drive.rotor, &xp)
                    - energy_with_rotors(&plant, drive.rotor, &xm))
                    / (2.0 * h)
            });
            let rate = grad.dot(&dx);
            let spin = [(x[X2] - q.d * x[X6]) / q.r, (x[X2] + q.d * x[X6]) / q.r];
            let mut power = 0.0;
            for i in 0..2 {
                let w = spin[i] - x[X4];
                let tau = drive.gain * c[i] - drive.back * w;
                let t = tau - drive.viscous * w - drive.coulomb * (w / drive.coulomb_speed).tanh();
                power += t * w - drive.floor * spin[i] * spin[i];
            }
            assert!(
                (rate - power).abs() <= 1e-6 * power.abs().max(1.0),
                "dE/dt {rate} vs power {power} at {x}"
            );
            checked += 1;
        }
        assert_eq!(checked, 200);
    }

    #[test]
    fn a_dc_motor_spins_the_robot_to_its_no_load_speed_from_its_stall_torque() {
        // +V on the right wheel, −V on the left: the robot turns on the spot (x2 and θ stay
        // 0), and without friction each wheel's motor runs up to its no-load speed V/(n·k_e)
        // (ω = ±d·ψ̇/r), from the datasheet's stall torque n·k_t·V/R at rest.
        let (v, n, ke, kt, r_m) = (6.0, 30.0, 0.02, 0.025, 2.0);
        let drive = Drive {
            gain: n * kt / r_m,
            back: n * kt * n * ke / r_m,
            torque: false,
            command_unit: "V",
            rotor: 2e-5 * n * n,
            ..Drive::PLAIN
        };
        let plant = twip().with_drive(drive).expect("physical");
        let q = *plant.params();
        let c = Input::new(-v, v);
        // At rest: the yaw inertia with the rotors, 2·J_m·n²·d²/r² more than p3.
        let eta2 = plant.derived().p[3] + 2.0 * 2e-5 * n * n * q.d * q.d / (q.r * q.r);
        let stall = n * kt * v / r_m;
        let f = plant.deriv(&State::zeros(), &c);
        let expected = q.d * 2.0 * stall / (q.r * eta2);
        assert!(
            (f[X6] - expected).abs() < 1e-12 * expected,
            "{} vs {expected}",
            f[X6]
        );
        let mut x = State::zeros();
        let dt = 1e-3;
        for _ in 0..60_000 {
            let mut g = |x: &State| plant.deriv(x, &c);
            x = rk4(&mut g, &x, dt);
        }
        let no_load = v / (n * ke);
        let wheel = q.d * x[X6] / q.r;
        assert!(
            (wheel - no_load).abs() < 1e-9 * no_load,
            "{wheel} vs {no_load}"
        );
        assert!(x[X2].abs() < 1e-12 && x[X3].abs() < 1e-12, "{x}");
    }

    #[test]
    fn rotors_keep_the_energy_when_nothing_drives_or_brakes() {
        let drive = Drive {
            rotor: 5e-5 * 30.0 * 30.0,
            ..Drive::PLAIN
        };
        let plant = twip().with_drive(drive).expect("physical");
        let mut x = State::new(0.0, 0.4, 0.3, -0.5, 0.0, 0.8);
        let e0 = energy_with_rotors(&plant, drive.rotor, &x);
        for _ in 0..1000 {
            let mut g = |x: &State| plant.deriv(x, &Input::zeros());
            x = rk4(&mut g, &x, 1e-4);
        }
        let e1 = energy_with_rotors(&plant, drive.rotor, &x);
        assert!((e1 - e0).abs() < 1e-9 * e0.abs(), "{e0} -> {e1}");
        // The rotors matter: the paper's energy alone is not kept.
        assert!(
            (plant.energy(&x) - twip().energy(&State::new(0.0, 0.4, 0.3, -0.5, 0.0, 0.8))).abs()
                > 1e-6
        );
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
