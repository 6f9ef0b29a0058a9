#![doc = include_str!("../README.md")]
// A hosted build of the C API links std (its panic handler); everything else is `no_std`.
#![cfg_attr(not(all(feature = "capi", not(target_os = "none"))), no_std)]
#![deny(missing_docs)]

pub mod capi;
mod constants;
mod excitation;
mod float;
mod law;
mod pwm;

pub use constants::{Constants, Field, Invalid};
pub use excitation::{Excitation, ExcitationSpec};
use law::sign;
pub use law::{Law, Switching};
pub use pwm::duty_for_voltage;

/// A bare-metal static library needs a panic handler; the laws never panic on finite input.
#[cfg(all(feature = "capi", target_os = "none"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

pub use float::Float;

/// The word a made [`Controller`] and [`Excitation`] hold first ("twip" in ASCII).
pub const READY: u32 = 0x7477_6970;

pub use capi::{ABI, TWIP_OK};

/// What one tick computed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Tick<T> {
    /// The command sent, clipped to the limit [N·m].
    pub u: [T; 2],
    /// The command before the clip [N·m].
    pub u_unclipped: [T; 2],
    /// The nominal torque u_c = −K·x̂ [N·m].
    pub u_c: [T; 2],
    /// The sliding variable.
    pub s: [T; 2],
    /// The estimate x̂.
    pub xhat: [T; 6],
}

/// A law with its constants and its states.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Controller<T> {
    /// [`READY`] once made by [`Controller::new`]: the C API reads it before anything else, to
    /// refuse a controller that was never initialised.
    ready: u32,
    c: Constants<T>,
    /// (q̂, z).
    state: [T; 5],
    /// Super-twisting's integral w.
    twist: [T; 2],
    /// Whether [`Controller::start`] has run (else [`Controller::update`] runs it first).
    started: bool,
}

/// Σ_j m_j·v_j, summed left to right from the first term (as nalgebra's products do).
///
/// Straight-line code for the lengths the laws use: a firmware build is optimised for size
/// (`opt-level = "s"`), where a loop is not unrolled and its counter and branch cost more than
/// its multiply and add. The order of the operations is the loop's, so the bits are too.
#[inline(always)]
fn dot<T: Float, const N: usize>(m: &[T; N], v: &[T; N]) -> T {
    // (As slices, so that the arms of the other lengths compile; the length is a constant, so
    // the checks and the other arms fold away.)
    let (m, v): (&[T], &[T]) = (m, v);
    macro_rules! chain {
        ($($j:literal)*) => {{
            let mut acc = m[0] * v[0];
            $( acc = acc + m[$j] * v[$j]; )*
            acc
        }};
    }
    match N {
        2 => chain!(1),
        3 => chain!(1 2),
        5 => chain!(1 2 3 4),
        6 => chain!(1 2 3 4 5),
        7 => chain!(1 2 3 4 5 6),
        _ => {
            let mut acc = m[0] * v[0];
            for j in 1..N {
                acc = acc + m[j] * v[j];
            }
            acc
        }
    }
}

/// M·v for an R×N matrix, its rows straight-line as [`dot`]'s terms.
#[inline(always)]
fn mul<T: Float, const R: usize, const N: usize>(m: &[[T; N]; R], v: &[T; N]) -> [T; R] {
    let mut out = [T::ZERO; R];
    {
        let (o, rows): (&mut [T], &[[T; N]]) = (&mut out, m);
        macro_rules! rows {
            ($($i:literal)*) => {{ $( o[$i] = dot(&rows[$i], v); )* }};
        }
        match R {
            2 => rows!(0 1),
            3 => rows!(0 1 2),
            5 => rows!(0 1 2 3 4),
            6 => rows!(0 1 2 3 4 5),
            _ => {
                for (o, row) in o.iter_mut().zip(rows) {
                    *o = dot(row, v);
                }
            }
        }
    }
    out
}

/// v clamped to [lo, hi] (NaN passes through, as `f64::clamp`).
#[inline(always)]
fn clamp<T: Float>(v: T, lo: T, hi: T) -> T {
    if v < lo {
        lo
    } else if v > hi {
        hi
    } else {
        v
    }
}

impl<T: Float> Controller<T> {
    /// A controller with `constants`, its states zero until [`Controller::start`].
    #[must_use]
    pub const fn new(constants: Constants<T>) -> Self {
        Controller {
            ready: READY,
            c: constants,
            state: [T::ZERO; 5],
            twist: [T::ZERO; 2],
            started: false,
        }
    }

    /// The constants.
    #[must_use]
    pub fn constants(&self) -> &Constants<T> {
        &self.c
    }

    /// Sets the states for the first reading y0: q̂ = −L1·y0 (the rates unknown, taken as
    /// zero) and z = −G·x̂(0), so that s(0) = 0.
    pub fn start(&mut self, y0: [T; 3]) {
        let l1y = mul(&self.c.l1, &y0);
        let q0 = [-l1y[0], -l1y[1], -l1y[2]];
        let xhat = self.estimate_with(&q0, &y0);
        let gx = mul(&self.c.g, &xhat);
        self.state = [q0[0], q0[1], q0[2], -gx[0], -gx[1]];
        self.twist = [T::ZERO; 2];
        self.started = true;
    }

    /// Whether the law has been started (by [`Controller::start`], or by the first
    /// [`Controller::update`]).
    #[must_use]
    pub fn is_started(&self) -> bool {
        self.started
    }

    /// x̂ = Fy·y + F1·q̂.
    #[inline(always)]
    fn estimate_with(&self, q: &[T; 3], y: &[T; 3]) -> [T; 6] {
        let a = mul(&self.c.fy, y);
        let b = mul(&self.c.f1, q);
        core::array::from_fn(|i| a[i] + b[i])
    }

    /// The estimate x̂ for reading `y` with the current q̂ (Eq. 65).
    #[must_use]
    pub fn estimate(&self, y: [T; 3]) -> [T; 6] {
        let q = [self.state[0], self.state[1], self.state[2]];
        self.estimate_with(&q, &y)
    }

    /// The sliding-mode correction (G·B)⁻¹·(μ·φ(s) + k·s).
    #[inline(always)]
    fn correction(&self, s: &[T; 2]) -> [T; 2] {
        let c = &self.c;
        let phi = s.map(|si| c.switching.apply(si, c.delta));
        let v = [phi[0] * c.mu + s[0] * c.k_s, phi[1] * c.mu + s[1] * c.k_s];
        mul(&c.gb_inv, &v)
    }

    /// One tick: the command for reading `y`, and the states advanced to the next tick.
    /// `seen_disturbance` is what the observer adds to the sent command (the disturbance at
    /// the tick when it is fed the applied torque; zero on a robot).
    #[inline]
    pub fn tick(&mut self, y: [T; 3], seen_disturbance: [T; 2]) -> Tick<T> {
        self.tick_with(y, seen_disturbance, None)
    }

    /// [`Controller::tick`] with `excitation` (an identification experiment's torques,
    /// [`Excitation::tick`]) added to the command before the limit. The law is told of it:
    /// the observer sees the command sent, excitation and all, and the integral's nominal
    /// torque includes it, so the sliding variable does not take the excitation for a
    /// disturbance to reject. `Tick::u_c` stays the law's own −K·x̂.
    pub fn tick_with(
        &mut self,
        y: [T; 3],
        seen_disturbance: [T; 2],
        excitation: Option<[T; 2]>,
    ) -> Tick<T> {
        // (By reference: a copy of the constants would be a kilobyte moved every tick.)
        let c = &self.c;
        let z = [self.state[3], self.state[4]];
        let xhat = self.estimate(y);
        let u_c = self.nominal(&xhat);
        // s = G·x̂ + z (Eq. 46); for the SMC, whose `g` holds S, σ = S·x̂ with no integral.
        let gx = mul(&c.g, &xhat);
        let s = if c.law == Law::Smc {
            gx
        } else {
            [gx[0] + z[0], gx[1] + z[1]]
        };
        let u_unclipped = match c.law {
            Law::StateFeedback => u_c,
            Law::Ismc | Law::IsmcAntiwindup | Law::Smc => {
                let v = self.correction(&s);
                [u_c[0] - v[0], u_c[1] - v[1]]
            }
            Law::SuperTwisting => {
                let v = [
                    c.st_k1 * s[0].abs().sqrt() * sign(s[0]) + self.twist[0],
                    c.st_k1 * s[1].abs().sqrt() * sign(s[1]) + self.twist[1],
                ];
                let w = mul(&c.gb_inv, &v);
                [u_c[0] - w[0], u_c[1] - w[1]]
            }
        };
        let (u_unclipped, u_known) = match excitation {
            None => (u_unclipped, u_c),
            Some(e) => (
                [u_unclipped[0] + e[0], u_unclipped[1] + e[1]],
                [u_c[0] + e[0], u_c[1] + e[1]],
            ),
        };
        let l = c.torque_limit;
        let u = u_unclipped.map(|v| clamp(v, -l, l));
        let u_int = if c.law == Law::IsmcAntiwindup {
            [
                u_known[0] + (u[0] - u_unclipped[0]),
                u_known[1] + (u[1] - u_unclipped[1]),
            ]
        } else {
            u_known
        };
        let u_obs = [u[0] + seen_disturbance[0], u[1] + seen_disturbance[1]];
        let (law, period, st_k2) = (c.law, c.period, c.st_k2);
        self.advance(y, u_obs, u_int);
        if law == Law::SuperTwisting {
            let step = period * st_k2;
            self.twist = [
                self.twist[0] + step * sign(s[0]),
                self.twist[1] + step * sign(s[1]),
            ];
        }
        Tick {
            u,
            u_unclipped,
            u_c,
            s,
            xhat,
        }
    }

    /// Advances (q̂, z) to the next tick: Φ·(q̂, z) + Γ·(y, u_obs, u_int), for reading `y`, the
    /// torque the observer is fed `u_obs` and the nominal torque the integral is fed `u_int`.
    pub fn advance(&mut self, y: [T; 3], u_obs: [T; 2], u_int: [T; 2]) {
        let c = &self.c;
        let w = [y[0], y[1], y[2], u_obs[0], u_obs[1], u_int[0], u_int[1]];
        let a = mul(&c.phi, &self.state);
        let b = mul(&c.gamma, &w);
        for i in 0..5 {
            let v = a[i] + b[i];
            self.state[i] = if v.abs() < c.flush_below { T::ZERO } else { v };
        }
    }

    /// The nominal torque u_c = −K·x̂ for estimate `xhat` (Eq. 45).
    #[must_use]
    pub fn nominal(&self, xhat: &[T; 6]) -> [T; 2] {
        let kx = mul(&self.c.k, xhat);
        [-kx[0], -kx[1]]
    }

    /// [`Controller::tick`]'s command alone: the torques [T_L, T_R] to send [N·m]. The
    /// first call, unless [`Controller::start`] came before it, starts the law on its reading
    /// (so a timer interrupt needs no flag of its own).
    pub fn update(&mut self, y: [T; 3], seen_disturbance: [T; 2]) -> [T; 2] {
        if !self.started {
            self.start(y);
        }
        self.tick(y, seen_disturbance).u
    }

    /// The states (q̂, z) for the next tick.
    #[must_use]
    pub fn state(&self) -> &[T; 5] {
        &self.state
    }

    /// Super-twisting's integral w.
    #[must_use]
    pub fn twist(&self) -> &[T; 2] {
        &self.twist
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small made-up design: K, G and the observer maps chosen by hand, Φ = I, Γ = 0 (so the
    /// states stay as `start` set them unless a test advances them).
    fn constants(law: Law, limit: f64) -> Constants<f64> {
        let mut phi = [[0.0; 5]; 5];
        for (i, row) in phi.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        let mut fy = [[0.0; 3]; 6];
        let mut f1 = [[0.0; 3]; 6];
        for j in 0..3 {
            fy[2 * j][j] = 1.0;
            fy[2 * j + 1][j] = 2.0;
            f1[2 * j + 1][j] = 1.0;
        }
        Constants {
            law,
            switching: Switching::BoundaryLayer,
            k: [
                [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                [6.0, 5.0, 4.0, 3.0, 2.0, 1.0],
            ],
            g: [
                [0.0, 1.0, 0.0, -1.0, 0.0, 0.5],
                [0.0, 1.0, 0.0, -1.0, 0.0, -0.5],
            ],
            gb_inv: [[1.0, 0.0], [0.0, 1.0]],
            fy,
            f1,
            l1: [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]],
            phi,
            gamma: [[0.0; 7]; 5],
            mu: 2.0,
            k_s: 3.0,
            delta: 0.1,
            st_k1: 3.0,
            st_k2: 4.4,
            period: 0.004,
            torque_limit: limit,
            flush_below: 1e-100,
        }
    }

    #[test]
    fn start_zeroes_the_sliding_variable_and_state_feedback_is_minus_k_xhat() {
        let mut c = Controller::new(constants(Law::StateFeedback, f64::INFINITY));
        let y = [0.1, 0.2, 0.3];
        c.start(y);
        let t = c.tick(y, [0.0; 2]);
        assert_eq!(t.s, [0.0, 0.0], "z(0) = −G·x̂(0)");
        // x̂ = (0.1, 0, 0.2, 0, 0.3, 0) since q̂ = −2y cancels Fy's 2y in the rates.
        assert_eq!(t.xhat, [0.1, 0.0, 0.2, 0.0, 0.3, 0.0]);
        let want = [-(0.1 + 0.6 + 1.5), -(0.6 + 0.8 + 0.6)];
        for (u, w) in t.u.iter().zip(want) {
            assert!((u - w).abs() < 1e-15, "{u} vs {w}");
        }
    }

    #[test]
    fn the_limit_is_applied_inside_the_law_and_the_anti_windup_integral_sees_it() {
        let y = [0.1, 0.2, 0.3];
        let mut free = Controller::new(constants(Law::Ismc, f64::INFINITY));
        free.start(y);
        let unlimited = free.tick(y, [0.0; 2]);
        assert!(unlimited.u.iter().any(|u| u.abs() > 1.0));
        let mut c = constants(Law::IsmcAntiwindup, 1.0);
        c.gamma[3][5] = 1.0; // z1 integrates the integral's torque input
        let mut law = Controller::new(c);
        law.start(y);
        let t = law.tick(y, [0.0; 2]);
        assert!(t.u.iter().all(|u| u.abs() <= 1.0), "{:?}", t.u);
        assert_eq!(t.u_unclipped, unlimited.u);
        // z1 gained u_c + (u − u_unclipped): the nominal torque less what the limit took off.
        let fed = t.u_c[0] + (t.u[0] - t.u_unclipped[0]);
        assert_eq!(law.state()[3], fed);
        assert!((fed - t.u_c[0]).abs() > 0.1, "the limit took something off");
    }

    #[test]
    fn the_first_update_starts_the_law_on_its_reading_and_a_start_is_not_redone() {
        let c = constants(Law::Ismc, 5.0);
        let ys = |k: usize| [0.1 - 0.001 * k as f64, 0.2, -0.05 * k as f64];
        let mut explicit = Controller::new(c);
        explicit.start(ys(0));
        let mut implicit = Controller::new(c);
        assert!(!implicit.is_started());
        for k in 0..20 {
            assert_eq!(
                implicit.update(ys(k), [0.0; 2]),
                explicit.update(ys(k), [0.0; 2])
            );
        }
        assert!(implicit.is_started());
        // Started on another reading, the first update does not start it again.
        let mut other = Controller::new(c);
        other.start([0.0; 3]);
        let mut fresh = Controller::new(c);
        assert_ne!(other.update(ys(5), [0.0; 2]), fresh.update(ys(5), [0.0; 2]));
    }

    #[test]
    fn validation_refuses_what_a_law_cannot_run() {
        let good = constants(Law::Smc, f64::INFINITY);
        assert_eq!(good.validate(), Ok(()));
        let mut c = good;
        c.g[1][3] = f64::NAN;
        assert_eq!(c.validate(), Err(Invalid::Value));
        let mut c = good;
        c.period = 0.0;
        assert_eq!(c.validate(), Err(Invalid::Value));
        let mut c = good;
        c.mu = f64::INFINITY;
        assert_eq!(c.validate(), Err(Invalid::Value));
        let mut c = good;
        c.torque_limit = -1.0;
        assert_eq!(c.validate(), Err(Invalid::Value));
        assert_eq!(good.to::<f32>().validate(), Ok(()));
        // φ divides by δ: 0 and a negative δ are refused where a law switches with it, and
        // not for the sign function or state feedback, which never read it.
        for delta in [0.0, -0.1, -0.0] {
            let mut c = good;
            c.delta = delta;
            assert_eq!(c.validate(), Err(Invalid::Value), "delta {delta}");
            c.switching = Switching::Tanh;
            assert_eq!(c.validate(), Err(Invalid::Value), "tanh, delta {delta}");
            c.switching = Switching::Sign;
            assert_eq!(c.validate(), Ok(()), "sign, delta {delta}");
            c.switching = Switching::BoundaryLayer;
            c.law = Law::StateFeedback;
            assert_eq!(c.validate(), Ok(()), "state feedback, delta {delta}");
        }
    }

    #[test]
    fn the_field_table_is_the_structs_layout() {
        // Every value is visited once, in memory order: the table's shapes add up to the
        // struct's size after its two codes.
        let n: usize = Constants::<f64>::FIELDS
            .iter()
            .map(|f| f.rows * f.cols)
            .sum();
        assert_eq!(8 + 8 * n, core::mem::size_of::<Constants<f64>>());
        assert_eq!(8 + 4 * n, core::mem::size_of::<Constants<f32>>());
        let c = constants(Law::Ismc, 2.5);
        let base = (&c as *const Constants<f64>).cast::<u8>();
        let mut at = 8;
        c.for_each(|field, values| {
            // SAFETY: both pointers are into `c`.
            let offset = unsafe { values.as_ptr().cast::<u8>().offset_from(base) };
            assert_eq!(offset, at as isize, "{}", field.name);
            assert_eq!(values.len(), field.rows * field.cols);
            at += 8 * values.len();
        });
        assert_eq!(c.to::<f32>().torque_limit, 2.5);
    }

    #[test]
    fn f32_follows_f64_to_single_precision() {
        let c = constants(Law::SuperTwisting, 5.0);
        let mut a = Controller::new(c);
        let mut b = Controller::<f32>::new(c.to());
        let y = [0.05, -0.1, 0.2];
        a.start(y);
        b.start(y.map(|v| v as f32));
        for k in 0..50 {
            let yk = y.map(|v| v * (1.0 - 0.01 * k as f64));
            let ua = a.update(yk, [0.0; 2]);
            let ub = b.update(yk.map(|v| v as f32), [0.0; 2]);
            for (p, q) in ua.iter().zip(ub) {
                assert!(
                    (p - f64::from(q)).abs() < 1e-5 * (1.0 + p.abs()),
                    "tick {k}: {p} vs {q}"
                );
            }
        }
        assert!(a.twist()[0] != 0.0, "super-twisting integrated");
    }
}
