//! The closed loop's hot path: the loop of [`super::ClosedLoop`] in coordinates where a stage
//! is cheap.
//!
//! The loop state X = (x, q̂, z) is carried as W = (x, q̂, s) with s = G·x̂ + z, a linear
//! change of variables. RK4 commutes with linear changes of variables, so stepping W gives
//! the same trajectory as stepping X, to rounding. In W the sliding variable is a state, so a
//! stage needs no matrix product before the switching law, and the integral's derivative
//! folds into one product with the observer's:
//!
//! ṡ = G·x̂' + ż = G·Fy·ẏ + G·F1·q̂' − G·(A − B·K)·x̂, with ẏ = (x2, x4, x6),
//!
//! so that (q̂', ṡ, u_c) = N·(y, q̂, ẏ) + N_u·u_obs for two constant matrices built once.
//! Everything is in fixed-size arrays; nothing is allocated.

use nalgebra::SMatrix;

use crate::ismc::{ControllerKind, Ismc, Switching};
use crate::model::{Input, State};
use crate::observer::TwipObserver;
use crate::variation::PlantSchedule;

use super::ObserverInput;

/// Lanes of W: x in 0..6, q̂ in 6..9, s in 9..11, and one unused lane (always 0).
pub(crate) const LANES: usize = 12;
/// A kernel state W, or its derivative.
pub(crate) type Lanes = [f64; LANES];

/// Rows of N: q̂' (0..3), ṡ (3..5), u_c (5..7), and one zero row.
const ROWS: usize = 8;
/// Columns of N: y (0..3), q̂ (3..6), ẏ (6..9).
const COLS: usize = 9;
/// Lane of the first row of N in W.
const Q_LANE: usize = 6;
/// Lane of s in W.
const S_LANE: usize = 9;

/// The constant matrices of a stage, column by column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Kernel {
    /// N, column-major: column j is the effect of input j on the rows.
    n: [[f64; ROWS]; COLS],
    /// N_u, column-major: the effect of the observer's torque on the rows (u_c rows 0).
    n_u: [[f64; ROWS]; 2],
    /// (G·B)⁻¹·μ and (G·B)⁻¹·k, row-major.
    gamma_mu: [[f64; 2]; 2],
    gamma_k: [[f64; 2]; 2],
    /// G·Fy and G·F1, row-major: s = G·x̂ + z.
    g_fy: [[f64; 3]; 2],
    g_f1: [[f64; 3]; 2],
    delta: f64,
    switching: Switching,
    sliding: bool,
    applied: bool,
}

impl Kernel {
    pub(crate) fn new(o: &TwipObserver, c: &Ismc, observer_input: ObserverInput) -> Self {
        let g_fy = c.g * o.fy;
        let g_f1 = c.g * o.f1;
        // −G·(A − B·K) = −G·A + G·B·K.
        let h = c.gb * c.k_gain - c.ga;
        let h_fy = h * o.fy;
        let h_f1 = h * o.f1;
        let gf1_lq = g_f1 * o.lq;
        let gf1_aq = g_f1 * o.aq;
        let gf1_bq = g_f1 * o.bq;
        let k_fy = -(c.k_gain * o.fy);
        let k_f1 = -(c.k_gain * o.f1);
        let mut n = [[0.0; ROWS]; COLS];
        put(&mut n, 0, 0, &o.lq);
        put(&mut n, 0, 3, &o.aq);
        put(&mut n, 3, 0, &(gf1_lq + h_fy));
        put(&mut n, 3, 3, &(gf1_aq + h_f1));
        put(&mut n, 3, 6, &g_fy);
        put(&mut n, 5, 0, &k_fy);
        put(&mut n, 5, 3, &k_f1);
        let mut n_u = [[0.0; ROWS]; 2];
        put(&mut n_u, 0, 0, &o.bq);
        put(&mut n_u, 3, 0, &gf1_bq);
        let t = &c.tuning;
        let m2 = |m: nalgebra::Matrix2<f64>| [[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]];
        let m23 = |m: nalgebra::Matrix2x3<f64>| {
            [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            ]
        };
        Kernel {
            n,
            n_u,
            gamma_mu: m2(c.gb_inv * t.mu),
            gamma_k: m2(c.gb_inv * t.k),
            g_fy: m23(g_fy),
            g_f1: m23(g_f1),
            delta: t.delta,
            switching: t.switching,
            sliding: c.kind == ControllerKind::Ismc,
            applied: observer_input == ObserverInput::Applied,
        }
    }

    /// s = G·(Fy·y + F1·q̂) + z.
    pub(crate) fn sliding_variable(&self, y: &[f64; 3], q: &[f64; 3], z: &[f64; 2]) -> [f64; 2] {
        std::array::from_fn(|i| {
            let mut acc = z[i];
            for j in 0..3 {
                acc += self.g_fy[i][j] * y[j] + self.g_f1[i][j] * q[j];
            }
            acc
        })
    }

    /// z = s − G·(Fy·y + F1·q̂).
    pub(crate) fn integral(&self, y: &[f64; 3], q: &[f64; 3], s: &[f64; 2]) -> [f64; 2] {
        std::array::from_fn(|i| {
            let mut acc = 0.0;
            for j in 0..3 {
                acc += self.g_fy[i][j] * y[j] + self.g_f1[i][j] * q[j];
            }
            s[i] - acc
        })
    }

    /// The derivative of W at time t under disturbance d, with the controller's u.
    #[inline(always)]
    pub(crate) fn stage(
        &self,
        plant: &PlantSchedule,
        t: f64,
        w: &Lanes,
        d: &Input,
    ) -> (Lanes, Input) {
        let input = [w[0], w[2], w[4], w[6], w[7], w[8], w[1], w[3], w[5]];
        let mut v = [0.0; ROWS];
        for (col, x) in self.n.iter().zip(input) {
            for (vi, ni) in v.iter_mut().zip(col) {
                *vi += ni * x;
            }
        }
        let uc = [v[5], v[6]];
        let u = if self.sliding {
            let s = [w[S_LANE], w[S_LANE + 1]];
            let phi = s.map(|si| self.switching.apply(si, self.delta));
            let g = &self.gamma_mu;
            let k = &self.gamma_k;
            [
                uc[0] - (g[0][0] * phi[0] + g[0][1] * phi[1]) - (k[0][0] * s[0] + k[0][1] * s[1]),
                uc[1] - (g[1][0] * phi[0] + g[1][1] * phi[1]) - (k[1][0] * s[0] + k[1][1] * s[1]),
            ]
        } else {
            uc
        };
        let applied = [u[0] + d[0], u[1] + d[1]];
        let seen = if self.applied { applied } else { u };
        let x = State::new(w[0], w[1], w[2], w[3], w[4], w[5]);
        let dx = plant.deriv(t, &x, &Input::new(applied[0], applied[1]));
        let mut k = [0.0; LANES];
        k[..6].copy_from_slice(dx.as_slice());
        for i in 0..5 {
            k[Q_LANE + i] = v[i] + self.n_u[0][i] * seen[0] + self.n_u[1][i] * seen[1];
        }
        (k, Input::new(u[0], u[1]))
    }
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
