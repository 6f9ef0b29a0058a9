//! The closed loop's hot path: the loop of [`super::ClosedLoop`] in coordinates where a stage
//! is cheap.
//!
//! The loop state X = (x, q̂, z) is carried as W = (x, s, q̂) with s = G·x̂ + z (Eq. 46), a linear
//! change of variables. RK4 commutes with linear changes of variables, so stepping W gives
//! the same trajectory as stepping X, to rounding. In W the sliding variable is a state, so a
//! stage needs no matrix product before the switching law, and the integral's derivative
//! folds into one product with the observer's:
//!
//! ṡ = G·x̂' + ż = G·Fy·ẏ + G·F1·q̂' − G·(A − B·K)·x̂, with ẏ = (x2, x4, x6), x̂ from Eq. (65),
//! q̂' from Eq. (63) and ż = −G·(A·x̂ + B·u_c) from Eq. (48). Then u follows from (u_c, s) by
//! Eq. (52), and (ṡ, q̂', u_c) = N·(y, q̂) + N_ẏ·ẏ + N_u·u_obs for constant matrices built once
//! (N_ẏ = G·Fy feeds ṡ only, N_u = (G·F1·Bq, Bq) feeds ṡ and q̂' only).
//! Everything is in fixed-size arrays; nothing is allocated.

use nalgebra::SMatrix;

use crate::control::ismc::{ControllerKind, Ismc, Switching};
use crate::control::observer::TwipObserver;
use crate::plant::model::{Input, Plant, State, Twip};
use crate::plant::variation::PlantSchedule;

use super::loop_state::{LoopState, ObserverInput};

/// Lanes of W: x in 0..6, s in 6..8, q̂ in 8..11, and one unused lane (always 0). Pairs of
/// lanes line up with pairs of rows of N, so the compiler can use two-wide vector operations.
pub(crate) const LANES: usize = 12;
/// A kernel state W, or its derivative.
pub(crate) type Lanes = [f64; LANES];

/// Lane of s in W.
pub(super) const S_LANE: usize = 6;
/// Lane of q̂ in W.
pub(super) const Q_LANE: usize = 8;
/// Rows of N: ṡ (0..2), q̂' (2..5), a zero row (the unused lane), u_c (6..8). Rows 0..6 are
/// the derivative's lanes 6..12.
pub(super) const ROWS: usize = 8;
/// The row of u_c.
pub(super) const UC_ROW: usize = 6;

/// The matrices a stage multiplies by, each entry an `E`: a number for one loop, a pack for
/// the lane engine's loops (each lane its own).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Matrices<E> {
    /// N, column-major: column j is the effect of (y, q̂)_j on the rows.
    pub(super) n: [[E; ROWS]; 6],
    /// G·Fy, column-major: the effect of ẏ on ṡ.
    pub(super) n_dy: [[E; 2]; 3],
    /// N_u, column-major: the effect of the observer's torque on ṡ and q̂'.
    pub(super) n_u: [[E; 6]; 2],
    /// (G·B)⁻¹·μ and (G·B)⁻¹·k, row-major.
    pub(super) gamma_mu: [[E; 2]; 2],
    pub(super) gamma_k: [[E; 2]; 2],
    /// [Fy F1], column-major: x̂ = Fy·y + F1·q̂ (Eq. 65).
    pub(super) estimator: [[E; 6]; 6],
}

/// The entries of every field of a [`Matrices`], column by column, one field after another,
/// through `iter` or `iter_mut`: the one place that lists the fields for the iterators.
macro_rules! entries_of {
    ($m:expr, $iter:ident) => {
        ($m.n.$iter().flatten())
            .chain($m.n_dy.$iter().flatten())
            .chain($m.n_u.$iter().flatten())
            .chain($m.gamma_mu.$iter().flatten())
            .chain($m.gamma_k.$iter().flatten())
            .chain($m.estimator.$iter().flatten())
    };
}

impl<E> Matrices<E> {
    /// Every entry, in one fixed order (the fields', each column by column).
    pub(super) fn entries(&self) -> impl Iterator<Item = &E> {
        entries_of!(self, iter)
    }

    /// Every entry, in the order of [`Matrices::entries`].
    pub(super) fn entries_mut(&mut self) -> impl Iterator<Item = &mut E> {
        entries_of!(self, iter_mut)
    }
}

impl Matrices<f64> {
    /// Whether the two are the same bit for bit (so that products by either give the same
    /// bits: unlike `==`, 0 and −0 differ here).
    pub(super) fn same_bits(&self, other: &Self) -> bool {
        self.entries()
            .zip(other.entries())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// The constants of a stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Kernel {
    /// The matrices of the stage's products.
    pub(super) m: Matrices<f64>,
    /// G·Fy and G·F1, row-major: s = G·x̂ + z.
    pub(super) g_fy: [[f64; 3]; 2],
    pub(super) g_f1: [[f64; 3]; 2],
    pub(super) delta: f64,
    pub(super) switching: Switching,
    pub(super) sliding: bool,
    pub(super) applied: bool,
}

impl Kernel {
    pub(crate) fn new(o: &TwipObserver, c: &Ismc, observer_input: ObserverInput) -> Self {
        let g_fy = c.g() * o.fy;
        let g_f1 = c.g() * o.f1;
        // −G·(A − B·K) = −G·A + G·B·K.
        let h = c.gb() * c.k_gain() - c.ga();
        let mut n = [[0.0; ROWS]; 6];
        put(&mut n, 0, 0, &(g_f1 * o.lq + h * o.fy));
        put(&mut n, 0, 3, &(g_f1 * o.aq + h * o.f1));
        put(&mut n, 2, 0, &o.lq);
        put(&mut n, 2, 3, &o.aq);
        put(&mut n, UC_ROW, 0, &(-(c.k_gain() * o.fy)));
        put(&mut n, UC_ROW, 3, &(-(c.k_gain() * o.f1)));
        let mut n_dy = [[0.0; 2]; 3];
        put(&mut n_dy, 0, 0, &g_fy);
        let mut n_u = [[0.0; 6]; 2];
        put(&mut n_u, 0, 0, &(g_f1 * o.bq));
        put(&mut n_u, 2, 0, &o.bq);
        let mut estimator = [[0.0; 6]; 6];
        put(&mut estimator, 0, 0, &o.fy);
        put(&mut estimator, 0, 3, &o.f1);
        let t = c.tuning();
        let m2 = |m: nalgebra::Matrix2<f64>| [[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]];
        let m23 = |m: nalgebra::Matrix2x3<f64>| {
            [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            ]
        };
        Kernel {
            m: Matrices {
                n,
                n_dy,
                n_u,
                gamma_mu: m2(c.gb_inv() * t.mu),
                gamma_k: m2(c.gb_inv() * t.k),
                estimator,
            },
            g_fy: m23(g_fy),
            g_f1: m23(g_f1),
            delta: t.delta,
            switching: t.switching,
            sliding: c.kind() == ControllerKind::Ismc,
            applied: observer_input == ObserverInput::Applied,
        }
    }

    /// W from the loop state X = (x, q̂, z).
    pub(crate) fn kernel_state(&self, state: &LoopState) -> Lanes {
        let mut w = [0.0; LANES];
        w[..6].copy_from_slice(&state.as_slice()[..6]);
        w[Q_LANE..Q_LANE + 3].copy_from_slice(&state.as_slice()[6..9]);
        let g_xhat = self.g_xhat(&w);
        w[S_LANE] = state[9] + g_xhat[0];
        w[S_LANE + 1] = state[10] + g_xhat[1];
        w
    }

    /// The loop state X = (x, q̂, z) from W.
    pub(crate) fn loop_state(&self, w: &Lanes) -> LoopState {
        let g_xhat = self.g_xhat(w);
        let mut x = LoopState::zeros();
        x.as_mut_slice()[..6].copy_from_slice(&w[..6]);
        x.as_mut_slice()[6..9].copy_from_slice(&w[Q_LANE..Q_LANE + 3]);
        x[9] = w[S_LANE] - g_xhat[0];
        x[10] = w[S_LANE + 1] - g_xhat[1];
        x
    }

    /// The estimate x̂ = Fy·y + F1·q̂ (Eq. 65) at W, in the order of
    /// [`TwipObserver::estimate`] (Fy·y and F1·q̂ each summed over their columns, then added),
    /// so that both give the same bits.
    #[inline(always)]
    pub(crate) fn estimate(&self, w: &Lanes) -> State {
        let (y, q) = (output(w), observer_state(w));
        let e = &self.m.estimator;
        let mut from_y = [0.0; 6];
        let mut from_q = [0.0; 6];
        for i in 0..6 {
            from_y[i] = e[0][i] * y[0] + e[1][i] * y[1] + e[2][i] * y[2];
            from_q[i] = e[3][i] * q[0] + e[4][i] * q[1] + e[5][i] * q[2];
        }
        State::from_fn(|i, _| from_y[i] + from_q[i])
    }

    /// G·x̂ = G·(Fy·y + F1·q̂), the difference s − z.
    fn g_xhat(&self, w: &Lanes) -> [f64; 2] {
        let (y, q) = (output(w), observer_state(w));
        std::array::from_fn(|i| {
            let mut acc = 0.0;
            for j in 0..3 {
                acc += self.g_fy[i][j] * y[j] + self.g_f1[i][j] * q[j];
            }
            acc
        })
    }

    /// The derivative of W at time t under disturbance d, with the controller's u.
    #[inline(always)]
    pub(crate) fn stage<P: StagePlant>(
        &self,
        plant: &P,
        t: f64,
        w: &Lanes,
        d: &Input,
    ) -> (Lanes, Input) {
        let input = [w[0], w[2], w[4], w[Q_LANE], w[Q_LANE + 1], w[Q_LANE + 2]];
        let mut v = [0.0; ROWS];
        let m = &self.m;
        for (vi, ni) in v.iter_mut().zip(&m.n[0]) {
            *vi = ni * input[0];
        }
        for (col, x) in m.n[1..].iter().zip(&input[1..]) {
            for (vi, ni) in v.iter_mut().zip(col) {
                *vi += ni * x;
            }
        }
        for (col, dy) in m.n_dy.iter().zip([w[1], w[3], w[5]]) {
            v[0] += col[0] * dy;
            v[1] += col[1] * dy;
        }
        let uc = [v[UC_ROW], v[UC_ROW + 1]];
        let u = if self.sliding {
            let s = sliding_variable(w);
            let phi = s.map(|si| self.switching.apply(si, self.delta));
            let g = &m.gamma_mu;
            let k = &m.gamma_k;
            [
                uc[0] - (g[0][0] * phi[0] + g[0][1] * phi[1]) - (k[0][0] * s[0] + k[0][1] * s[1]),
                uc[1] - (g[1][0] * phi[0] + g[1][1] * phi[1]) - (k[1][0] * s[0] + k[1][1] * s[1]),
            ]
        } else {
            uc
        };
        let applied = [u[0] + d[0], u[1] + d[1]];
        let seen = if self.applied { applied } else { u };
        let dx = plant.at(t, &plant_state(w), &Input::new(applied[0], applied[1]));
        let mut k = [0.0; LANES];
        k[..6].copy_from_slice(dx.as_slice());
        for i in 0..6 {
            k[S_LANE + i] = v[i] + m.n_u[0][i] * seen[0] + m.n_u[1][i] * seen[1];
        }
        (k, Input::new(u[0], u[1]))
    }
}

/// The plant as a stage sees it: ẋ at time t. A trait rather than a closure so that the
/// settled plant's derivative is inlined into each of the four stages.
pub(crate) trait StagePlant {
    /// ẋ = f(t, x, T).
    fn at(&self, t: f64, x: &State, u: &Input) -> State;
}

/// A plant that no longer changes.
impl StagePlant for Twip {
    #[inline(always)]
    fn at(&self, _t: f64, x: &State, u: &Input) -> State {
        self.deriv(x, u)
    }
}

/// A plant whose parameters may still be moving at t.
impl StagePlant for PlantSchedule {
    #[inline]
    fn at(&self, t: f64, x: &State, u: &Input) -> State {
        self.deriv(t, x, u)
    }
}

/// The plant state x in W.
#[inline(always)]
pub(crate) fn plant_state(w: &Lanes) -> State {
    State::new(w[0], w[1], w[2], w[3], w[4], w[5])
}

/// y = (x1, x3, x5) in W.
#[inline(always)]
pub(crate) fn output(w: &Lanes) -> [f64; 3] {
    [w[0], w[2], w[4]]
}

/// q̂ in W.
#[inline(always)]
pub(crate) fn observer_state(w: &Lanes) -> [f64; 3] {
    [w[Q_LANE], w[Q_LANE + 1], w[Q_LANE + 2]]
}

/// s in W.
#[inline(always)]
pub(crate) fn sliding_variable(w: &Lanes) -> [f64; 2] {
    [w[S_LANE], w[S_LANE + 1]]
}

/// Whether the loop's states in W (all lanes but the unused one) are finite.
#[inline(always)]
pub(crate) fn is_finite(w: &Lanes) -> bool {
    w[..LANES - 1].iter().all(|v| v.is_finite())
}

/// Writes `m` into a column-major array at rows `row0..`, columns `col0..`.
fn put<const R: usize, const C: usize, const NR: usize, const NC: usize>(
    dst: &mut [[f64; NR]; NC],
    row0: usize,
    col0: usize,
    m: &SMatrix<f64, R, C>,
) {
    for (j, column) in m.column_iter().enumerate() {
        for (i, v) in column.iter().enumerate() {
            dst[col0 + j][row0 + i] = *v;
        }
    }
}

/// The names of W's lanes, in order (the unused lane last).
const LANE_NAMES: [&str; LANES] = [
    "x1", "x2", "x3", "x4", "x5", "x6", "s1", "s2", "q1", "q2", "q3", "unused",
];

/// The name of the first non-finite lane of W, if any.
pub(crate) fn first_non_finite(w: &Lanes) -> Option<&'static str> {
    w[..LANES - 1]
        .iter()
        .position(|v| !v.is_finite())
        .map(|i| LANE_NAMES[i])
}
