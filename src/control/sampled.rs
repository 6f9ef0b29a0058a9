//! The controller as firmware runs it: sampled every Tc, its states (observer q̂ and ISMC
//! integral z) advanced between samples by an exact (zero-order-hold) or forward-Euler
//! discretisation of their continuous equations (docs/reproduction.md §11).
//!
//! At a tick t_k the controller reads y_k and computes, with its states (q̂_k, z_k),
//!
//! x̂_k = (F + F1·L1)·y_k + F1·q̂_k (Eq. 65),  s_k = G·x̂_k + z_k (Eq. 46),
//! u_c = −K·x̂_k,  u_k = u_c + u_d(s_k) (Eq. 52; u_d = 0 for state feedback and the LQR),
//!
//! clips u_k to the torque limit, and sends it. Between ticks q̂ and z obey
//! q̂' = Aq·q̂ + Bq·u_obs + Lq·y and ż = −G·(A·x̂ + B·u_c) with y, u_obs and u_c held at their
//! tick values and x̂ moving with q̂. With c = [q̂; z] and w = [y_k; u_obs,k; u_c,k] that is
//! c' = Ac·c + Bc·w, Ac = [[Aq, 0], [−G·A·F1, 0]], Bc = [[Lq, Bq, 0], [−G·A·(F + F1·L1), 0, −G·B]].
//! [`Discretization::Zoh`] takes c_{k+1} = Φ·c_k + Γ·w_k from the matrix exponential of
//! [[Ac, Bc], [0, 0]]·Tc (as `c2d(…, 'zoh')`); [`Discretization::Euler`] takes one
//! forward-Euler step, Φ = I + Tc·Ac, Γ = Tc·Bc. u_obs is the sent (clipped) command, plus the
//! disturbance at t_k when the observer is fed the applied torque. The integral keeps using
//! the unclipped u_c: the paper's ISMC has no anti-windup.
//!
//! [`SampledController::tick`] does all of this for one sample and advances the states to the
//! next tick (the update depends only on the tick's values, so making it at t_k or at t_{k+1}
//! gives the same numbers). A user's own loop (firmware, hardware in the loop) calls
//! [`SampledController::start`] with y_0 and then `tick` once per period.

use nalgebra::{SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

use crate::control::ismc::{ControllerKind, Ismc};
use crate::control::observer::TwipObserver;
use crate::error::{Error, Result};
use crate::lti::numeric::FLUSH_BELOW;
use crate::plant::model::{Input, Output, State};

/// How the controller's states advance between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Discretization {
    /// Exact for inputs held over the period: the matrix exponential (zero-order hold).
    #[default]
    Zoh,
    /// One forward-Euler step of the period.
    Euler,
}

/// The precision the law computes in: the simulator's f64, or the f32 of a microcontroller's
/// single-precision FPU (a Cortex-M4F emulates f64 in software).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// Double precision. The default.
    #[default]
    F64,
    /// Single precision: the constants rounded to f32, the reading rounded to f32 at each
    /// tick, the command widened back to f64.
    F32,
}

/// The firmware law in one precision or the other.
// Kept inline, not boxed: the controller is `Copy` and the loop allocates nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
enum Firmware {
    F64(twip_firmware::Controller<f64>),
    F32(twip_firmware::Controller<f32>),
}

/// Narrows an f64 array to f32.
fn narrow<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// Widens an f32 array to f64.
fn widen<const N: usize>(v: [f32; N]) -> [f64; N] {
    v.map(f64::from)
}

/// The controller's states: q̂ (3) then z (2).
pub type ControllerState = SVector<f64, 5>;

/// What one tick computes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// The command sent to the wheels, clipped to the torque limit [N·m].
    pub u: Input,
    /// The command before the clip [N·m].
    pub u_unclipped: Input,
    /// The continuous part u_c = −K·x̂ [N·m].
    pub u_c: Input,
    /// The sliding variable s = G·x̂ + z.
    pub s: Vector2<f64>,
    /// The estimate x̂.
    pub xhat: State,
}

/// A sampled controller: the law, the observer, the discretised state update and its state.
///
/// The design is done here, with nalgebra; the law itself runs in the `twip-firmware` crate
/// (`firmware/`), the very code a microcontroller runs ([`SampledController::constants`]
/// gives its constants, as `twip export` writes them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledController {
    law: Ismc,
    observer: TwipObserver,
    phi: SMatrix<f64, 5, 5>,
    gamma: SMatrix<f64, 5, 7>,
    torque_limit: Option<f64>,
    period: f64,
    /// The law's constants in f64 (what `twip export` writes).
    constants: twip_firmware::Constants<f64>,
    /// The law, its constants and its states (q̂, z and super-twisting's w), in its precision.
    firmware: Firmware,
    /// The sliding variable of the latest tick.
    last_s: Vector2<f64>,
    /// An identification experiment's excitation, and its generator in the law's precision.
    excitation: Option<twip_firmware::ExcitationSpec<f64>>,
    exciter: Option<Exciter>,
}

/// The excitation's generator in the law's precision (the robot's own sequence, bit for bit).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Exciter {
    F64(twip_firmware::Excitation<f64>),
    F32(twip_firmware::Excitation<f32>),
}

/// The conventional SMC's sliding surface S = Bᵀ·P, with P the solution of
/// (A − B·K)ᵀ·P + P·(A − B·K) = −I, and (S·B)⁻¹. With it V = xᵀ·P·x decreases along the
/// nominal loop whatever the switching does, since σᵀ·(S·B)⁻¹·σ ≥ 0 (S·B = Bᵀ·P·B is
/// positive definite): a standard Lyapunov-based surface (Utkin, Guldner and Shi, *Sliding
/// Mode Control in Electro-Mechanical Systems*, 2009, ch. 3).
fn smc_surface(
    law: &Ismc,
    a: &SMatrix<f64, 6, 6>,
    b: &SMatrix<f64, 6, 2>,
) -> Result<(SMatrix<f64, 2, 6>, SMatrix<f64, 2, 2>)> {
    let acl = a - b * law.k_gain();
    let ak = nalgebra::DMatrix::from_column_slice(6, 6, acl.as_slice());
    let p = crate::lti::lyapunov(&ak, &nalgebra::DMatrix::identity(6, 6))
        .ok_or_else(|| Error::Numerical("the SMC's Lyapunov equation is singular".into()))?;
    let p = SMatrix::<f64, 6, 6>::from_column_slice(p.as_slice());
    let s = b.transpose() * p;
    let sb_inv = (s * b)
        .try_inverse()
        .ok_or_else(|| Error::Numerical("S·B of the SMC is singular".into()))?;
    Ok((s, sb_inv))
}

/// A matrix as the firmware's row-major array.
fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> [[f64; C]; R] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Ac and Bc of the module docs: the controller's states c = [q̂; z] obey
/// c' = Ac·c + Bc·[y; u_obs; u_c] between ticks (and always, in the continuous loop).
#[must_use]
pub fn continuous_dynamics(
    law: &Ismc,
    o: &TwipObserver,
) -> (SMatrix<f64, 5, 5>, SMatrix<f64, 5, 7>) {
    let mut ac = SMatrix::<f64, 5, 5>::zeros();
    ac.fixed_view_mut::<3, 3>(0, 0).copy_from(&o.aq);
    ac.fixed_view_mut::<2, 3>(3, 0)
        .copy_from(&(-(law.ga() * o.f1)));
    let mut bc = SMatrix::<f64, 5, 7>::zeros();
    bc.fixed_view_mut::<3, 3>(0, 0).copy_from(&o.lq);
    bc.fixed_view_mut::<3, 2>(0, 3).copy_from(&o.bq);
    bc.fixed_view_mut::<2, 3>(3, 0)
        .copy_from(&(-(law.ga() * o.fy)));
    bc.fixed_view_mut::<2, 2>(3, 5).copy_from(&(-law.gb()));
    (ac, bc)
}

/// Φ and Γ of the discretisation over `period`.
///
/// # Errors
/// [`Error::Numerical`] when the matrix exponential is not finite.
pub fn discretize(
    law: &Ismc,
    observer: &TwipObserver,
    period: f64,
    method: Discretization,
) -> Result<(SMatrix<f64, 5, 5>, SMatrix<f64, 5, 7>)> {
    let (ac, bc) = continuous_dynamics(law, observer);
    let (phi, gamma) = match method {
        Discretization::Euler => (SMatrix::identity() + ac * period, bc * period),
        Discretization::Zoh => {
            let mut m = SMatrix::<f64, 12, 12>::zeros();
            m.fixed_view_mut::<5, 5>(0, 0).copy_from(&(ac * period));
            m.fixed_view_mut::<5, 7>(0, 5).copy_from(&(bc * period));
            let e = m.exp();
            (
                e.fixed_view::<5, 5>(0, 0).into_owned(),
                e.fixed_view::<5, 7>(0, 5).into_owned(),
            )
        }
    };
    if !phi.iter().chain(gamma.iter()).all(|v| v.is_finite()) {
        return Err(Error::Numerical(format!(
            "the discretisation over {period:?} s is not finite"
        )));
    }
    Ok((phi, gamma))
}

impl SampledController {
    /// The controller for `law` and `observer`, ticking every `period` seconds, its command
    /// clipped to ±`torque_limit`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a period or limit that is not positive and finite;
    /// [`Error::Numerical`] as [`discretize`].
    pub fn new(
        law: Ismc,
        observer: TwipObserver,
        (a, b): (&SMatrix<f64, 6, 6>, &SMatrix<f64, 6, 2>),
        period: f64,
        method: Discretization,
        torque_limit: Option<f64>,
    ) -> Result<Self> {
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::input("period", format!("{period:?} must be > 0")));
        }
        if let Some(l) = torque_limit
            && !(l.is_finite() && l > 0.0)
        {
            return Err(Error::input("torque_limit", format!("{l:?} must be > 0")));
        }
        let (phi, gamma) = discretize(&law, &observer, period, method)?;
        let t = law.tuning();
        let (g, gb_inv) = if law.kind() == ControllerKind::Smc {
            smc_surface(&law, a, b)?
        } else {
            (*law.g(), *law.gb_inv())
        };
        let constants = twip_firmware::Constants {
            law: law.kind().law(),
            switching: t.switching,
            k: rows(law.k_gain()),
            g: rows(&g),
            gb_inv: rows(&gb_inv),
            fy: rows(&observer.fy),
            f1: rows(&observer.f1),
            l1: rows(&observer.l1),
            phi: rows(&phi),
            gamma: rows(&gamma),
            mu: t.mu,
            k_s: t.k,
            delta: t.delta,
            st_k1: t.st_k1,
            st_k2: t.st_k2,
            period,
            torque_limit: torque_limit.unwrap_or(f64::INFINITY),
            flush_below: FLUSH_BELOW,
        };
        Ok(SampledController {
            law,
            observer,
            phi,
            gamma,
            torque_limit,
            period,
            constants,
            firmware: Firmware::F64(twip_firmware::Controller::new(constants)),
            last_s: Vector2::zeros(),
            excitation: None,
            exciter: None,
        })
    }

    /// Sets the states for the first reading y_0: q̂_0 = −L1·y_0 (unknown rates taken as zero)
    /// and z_0 = −G·x̂_0, so that s_0 = 0 (docs/reproduction.md §5).
    pub fn start(&mut self, y0: &Output) {
        let y = [y0[0], y0[1], y0[2]];
        match &mut self.firmware {
            Firmware::F64(f) => f.start(y),
            Firmware::F32(f) => f.start(narrow(y)),
        }
    }

    /// The controller computing in `precision` (its states reset; call
    /// [`SampledController::start`] after).
    #[must_use]
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.firmware = match precision {
            Precision::F64 => Firmware::F64(twip_firmware::Controller::new(self.constants)),
            Precision::F32 => Firmware::F32(twip_firmware::Controller::new(self.constants.to())),
        };
        self.with_excitation(self.excitation)
    }

    /// The controller with an identification experiment's `excitation` added to its command
    /// at every tick, before the limit (`None`: none), its sequence from the start.
    #[must_use]
    pub fn with_excitation(
        mut self,
        excitation: Option<twip_firmware::ExcitationSpec<f64>>,
    ) -> Self {
        self.excitation = excitation;
        self.exciter = excitation.map(|e| match self.firmware {
            Firmware::F64(_) => Exciter::F64(twip_firmware::Excitation::new(e)),
            Firmware::F32(_) => Exciter::F32(twip_firmware::Excitation::new(e.to())),
        });
        self
    }

    /// The excitation, if the law has one.
    #[must_use]
    pub fn excitation(&self) -> Option<&twip_firmware::ExcitationSpec<f64>> {
        self.excitation.as_ref()
    }

    /// The excitation's torques at this tick (the sequence advanced), if the law has one: what
    /// the sampled loop adds to a user's law's command.
    pub fn next_excitation(&mut self) -> Option<[f64; 2]> {
        self.exciter.as_mut().map(|e| match e {
            Exciter::F64(g) => g.tick(),
            Exciter::F32(g) => widen(g.tick()),
        })
    }

    /// Checks that the law's constants survive single precision: a scalar that rounds to 0 or
    /// to a subnormal (its reciprocal or product then overflows) or past f32's largest value,
    /// or a matrix entry past f32's largest value, would make the f32 law compute NaN or ∞.
    /// Matrix entries that round to 0 are kept: they are negligible terms.
    ///
    /// # Errors
    /// [`Error::ScenarioKey`] naming the scenario key the constant comes from (`design.delta`,
    /// `design.mu`, …; `design` for the matrices), with its value.
    pub fn check_f32(&self) -> Result<()> {
        let c = &self.constants;
        let scalars = [
            ("design.mu", c.mu),
            ("design.k", c.k_s),
            ("design.delta", c.delta),
            ("design.st_k1", c.st_k1),
            ("design.st_k2", c.st_k2),
            ("sampling.period", c.period),
            ("actuator.torque_limit", c.torque_limit),
        ];
        let limit = f64::from(f32::MAX);
        let smallest = f64::from(f32::MIN_POSITIVE);
        for (key, v) in scalars {
            // No torque limit is ∞, which f32 holds.
            if v.is_infinite() && key == "actuator.torque_limit" {
                continue;
            }
            if v.abs() > limit || (v != 0.0 && v.abs() < smallest) {
                return Err(Error::key(
                    key,
                    format!(
                        "{v:?} is outside the range of precision = \"f32\" ({:e} to {:e} in \
                         magnitude): the f32 law would compute with 0 or ∞",
                        f32::MIN_POSITIVE,
                        f32::MAX
                    ),
                ));
            }
        }
        let matrices: [(&str, &[f64]); 8] = [
            ("K", c.k.as_flattened()),
            ("G", c.g.as_flattened()),
            ("(G·B)⁻¹", c.gb_inv.as_flattened()),
            ("F", c.fy.as_flattened()),
            ("F1", c.f1.as_flattened()),
            ("L1", c.l1.as_flattened()),
            ("Φ", c.phi.as_flattened()),
            ("Γ", c.gamma.as_flattened()),
        ];
        for (name, m) in matrices {
            if let Some(v) = m.iter().find(|v| v.abs() > limit) {
                return Err(Error::key(
                    "design",
                    format!(
                        "the law's {name} has an entry {v:?}, past the largest f32 ({:e}): \
                         precision = \"f32\" cannot run this design",
                        f32::MAX
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The precision the law computes in.
    #[must_use]
    pub fn precision(&self) -> Precision {
        match self.firmware {
            Firmware::F64(_) => Precision::F64,
            Firmware::F32(_) => Precision::F32,
        }
    }

    /// The estimate x̂ = (F + F1·L1)·y + F1·q̂ for reading `y` at this tick (Eq. 65).
    #[inline]
    #[must_use]
    pub fn estimate(&self, y: &Output) -> State {
        let y = [y[0], y[1], y[2]];
        State::from(match &self.firmware {
            Firmware::F64(f) => f.estimate(y),
            Firmware::F32(f) => widen(f.estimate(narrow(y))),
        })
    }

    /// The nominal torque u_c = −K·x̂ of the law for estimate `xhat` (Eq. 45).
    #[inline]
    #[must_use]
    pub fn nominal(&self, xhat: &State) -> Input {
        let x: [f64; 6] = (*xhat).into();
        Input::from(match &self.firmware {
            Firmware::F64(f) => f.nominal(&x),
            Firmware::F32(f) => widen(f.nominal(&narrow(x))),
        })
    }

    /// Advances the states to the next tick for reading `y`, the torque the observer is fed
    /// `u_obs` and the nominal torque the integral is fed `u_c`. States too small to matter
    /// are flushed to zero, so a controller at rest stays fast.
    #[inline]
    pub fn advance(&mut self, y: &Output, u_obs: &Input, u_c: &Input) {
        let (y, o, c) = ([y[0], y[1], y[2]], [u_obs[0], u_obs[1]], [u_c[0], u_c[1]]);
        match &mut self.firmware {
            Firmware::F64(f) => f.advance(y, o, c),
            Firmware::F32(f) => f.advance(narrow(y), narrow(o), narrow(c)),
        }
    }

    /// One tick: the command for reading `y`, and the states advanced to the next tick.
    /// `seen_disturbance` is what the observer adds to the sent command as the torque it is
    /// fed (the disturbance at the tick when it sees the applied torque; zero otherwise).
    #[inline]
    /// With an excitation ([`SampledController::with_excitation`]), its torques at this tick
    /// are added to the command before the limit (the firmware's `Controller::tick_with`: the
    /// observer and the integral are told of them).
    pub fn tick(&mut self, y: &Output, seen_disturbance: &Input) -> Tick {
        let (y, seen) = (
            [y[0], y[1], y[2]],
            [seen_disturbance[0], seen_disturbance[1]],
        );
        // (The generator's precision is the law's: `with_excitation` makes it so.)
        let t = match &mut self.firmware {
            Firmware::F64(f) => {
                let e = match &mut self.exciter {
                    Some(Exciter::F64(g)) => Some(g.tick()),
                    _ => None,
                };
                f.tick_with(y, seen, e)
            }
            Firmware::F32(f) => {
                let e = match &mut self.exciter {
                    Some(Exciter::F32(g)) => Some(g.tick()),
                    _ => None,
                };
                let t = f.tick_with(narrow(y), narrow(seen), e);
                twip_firmware::Tick {
                    u: widen(t.u),
                    u_unclipped: widen(t.u_unclipped),
                    u_c: widen(t.u_c),
                    s: widen(t.s),
                    xhat: widen(t.xhat),
                }
            }
        };
        let s = Vector2::from(t.s);
        self.last_s = s;
        Tick {
            u: Input::from(t.u),
            u_unclipped: Input::from(t.u_unclipped),
            u_c: Input::from(t.u_c),
            s,
            xhat: State::from(t.xhat),
        }
    }

    /// The law's constants, as the firmware crate takes them (and `twip export` writes them).
    #[must_use]
    pub fn constants(&self) -> &twip_firmware::Constants<f64> {
        &self.constants
    }

    /// The sliding variable of the latest tick.
    #[must_use]
    pub fn last_sliding(&self) -> Vector2<f64> {
        self.last_s
    }

    /// The states (q̂, z) for the next tick.
    #[must_use]
    pub fn state(&self) -> ControllerState {
        ControllerState::from(match &self.firmware {
            Firmware::F64(f) => *f.state(),
            Firmware::F32(f) => widen(*f.state()),
        })
    }

    /// The sample period Tc \[s\].
    #[must_use]
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Φ and Γ of the state update.
    #[must_use]
    pub fn update_matrices(&self) -> (&SMatrix<f64, 5, 5>, &SMatrix<f64, 5, 7>) {
        (&self.phi, &self.gamma)
    }

    /// The torque limit on the command, if any [N·m].
    #[must_use]
    pub fn torque_limit(&self) -> Option<f64> {
        self.torque_limit
    }
}
