//! The reduced-order observer of Eqs. (53)–(65).
//!
//! With y = C·x measured and y1 = C1·x to be estimated ([C; C1] invertible, Eq. 54), write
//! [F F1] = [C; C1]⁻¹ (Eq. 55) and q = y1 − L1·y. Then
//!
//! q̂' = Aq·q̂ + Bq·u + Lq·y                                   (Eq. 63)
//! x̂ = (F + F1·L1)·y + F1·q̂                                  (Eq. 65)
//!
//! with Aq = (C1 − L1·C)·A·F1, Bq = (C1 − L1·C)·B and Lq = (C1 − L1·C)·A·(F + F1·L1). The
//! printed "F − F1·L1" in Eq. (63) is a typo (docs/reproduction.md §5): only "+" agrees with Eq. (65)
//! and gives the error dynamics e' = Aq·e for e = q − q̂. L1 places eig(Aq) at the observer
//! poles.

use nalgebra::{Complex, DMatrix, Matrix3, Matrix3x2, Matrix6x3, SMatrix};

use crate::error::{Error, Result};
use crate::lti::place::{PLACEMENT_RTOL, check_poles, pole_mismatch};
use crate::lti::{RANK_RTOL, eigenvalues, rank};
use crate::plant::linearize::LinearTwip;
use crate::plant::model::{Input, Output, State, X2, X4, X6};

/// A reduced-order observer designed for a general (A, B, C) with dynamic sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedOrderObserver {
    /// F (n×p), the first block of [C; C1]⁻¹ (Eq. 55).
    pub f: DMatrix<f64>,
    /// F1 (n×r), the second block of [C; C1]⁻¹ (Eq. 55).
    pub f1: DMatrix<f64>,
    /// The observer gain L1 (r×p), Eq. (61).
    pub l1: DMatrix<f64>,
    /// Aq = (C1 − L1·C)·A·F1 (r×r), Eq. (63).
    pub aq: DMatrix<f64>,
    /// Bq = (C1 − L1·C)·B (r×m), Eq. (63).
    pub bq: DMatrix<f64>,
    /// Lq = (C1 − L1·C)·A·(F + F1·L1) (r×p), Eq. (63) with the sign fixed.
    pub lq: DMatrix<f64>,
    /// The eigenvalues of Aq as achieved (sorted).
    pub achieved_poles: Vec<Complex<f64>>,
}

/// The real block-diagonal matrix with the given eigenvalues: a real pole on the diagonal, a
/// pair a ± bi as the block [[a, b], [−b, a]].
fn real_block_diagonal(poles: &[Complex<f64>]) -> DMatrix<f64> {
    let n = poles.len();
    let mut m = DMatrix::zeros(n, n);
    let mut i = 0;
    let mut rest: Vec<Complex<f64>> = poles.to_vec();
    while let Some(p) = rest.first().copied() {
        rest.remove(0);
        if p.im == 0.0 {
            m[(i, i)] = p.re;
            i += 1;
        } else {
            if let Some(j) = rest.iter().position(|q| *q == p.conj()) {
                rest.remove(j);
            }
            let b = p.im.abs();
            m[(i, i)] = p.re;
            m[(i + 1, i + 1)] = p.re;
            m[(i, i + 1)] = b;
            m[(i + 1, i)] = -b;
            i += 2;
        }
    }
    m
}

/// How L1 is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObserverGain {
    /// L1 = (C1·A·F1 − Λ)·(C·A·F1)⁺ when C·A·F1 has full column rank (exact, and the TWIP's
    /// case), the robust dual placement otherwise. The default.
    #[default]
    Auto,
    /// Always the dual problem: L1ᵀ = place((C1·A·F1)ᵀ, (C·A·F1)ᵀ, poles) (Tits–Yang).
    RobustDual,
}

impl ReducedOrderObserver {
    /// [`ReducedOrderObserver::design_with`] with [`ObserverGain::Auto`].
    ///
    /// # Errors
    /// As [`ReducedOrderObserver::design_with`].
    pub fn design(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        c1: &DMatrix<f64>,
        poles: &[Complex<f64>],
    ) -> Result<Self> {
        Self::design_with(a, b, c, c1, poles, ObserverGain::Auto)
    }

    /// Designs the observer for ẋ = A·x + B·u, y = C·x, with y1 = C1·x the part to estimate and
    /// the observer poles `poles` (r of them, r = n − p).
    ///
    /// eig(Aq) = eig(C1·A·F1 − L1·C·A·F1) is placed at `poles`. Where C·A·F1 has full column
    /// rank r (the TWIP's C·A·F1 = I), L1 solves L1·(C·A·F1) = C1·A·F1 − Λ exactly, Λ a real
    /// matrix with eigenvalues `poles`; otherwise (or with [`ObserverGain::RobustDual`]) L1 comes
    /// from the dual problem eig((C1·A·F1)ᵀ − (C·A·F1)ᵀ·L1ᵀ), placed robustly.
    ///
    /// # Errors
    /// [`Error::Shape`] for inconsistent sizes or a pole count other than r;
    /// [`Error::InvalidInput`] when [C; C1] is singular or an entry is not finite;
    /// [`Error::Placement`] for bad poles, an unobservable pair (C·A·F1, C1·A·F1), or an
    /// inaccurate result.
    pub fn design_with(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DMatrix<f64>,
        c1: &DMatrix<f64>,
        poles: &[Complex<f64>],
        gain: ObserverGain,
    ) -> Result<Self> {
        let n = a.nrows();
        let p = c.nrows();
        let r = c1.nrows();
        if !a.is_square() || b.nrows() != n || c.ncols() != n || c1.ncols() != n || p + r != n {
            return Err(Error::Shape(format!(
                "observer needs A n×n, B n×m, C p×n, C1 (n−p)×n; got A {}×{}, B {}×{}, C {}×{}, C1 {}×{}",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols(),
                c.nrows(),
                c.ncols(),
                c1.nrows(),
                c1.ncols()
            )));
        }
        if poles.len() != r {
            return Err(Error::Shape(format!(
                "{} observer poles given for an observer of order {r}",
                poles.len()
            )));
        }
        if ![a, b, c, c1]
            .iter()
            .all(|m| m.iter().all(|v| v.is_finite()))
        {
            return Err(Error::input("observer matrices", "have non-finite entries"));
        }
        check_poles(poles)?;
        let mut stacked = DMatrix::zeros(n, n);
        stacked.rows_mut(0, p).copy_from(c);
        stacked.rows_mut(p, r).copy_from(c1);
        if rank(&stacked, RANK_RTOL) < n {
            return Err(Error::input("C1", "[C; C1] is singular (Eq. 54)"));
        }
        let inv = stacked
            .try_inverse()
            .ok_or_else(|| Error::input("C1", "[C; C1] is singular (Eq. 54)"))?;
        let f = inv.columns(0, p).into_owned();
        let f1 = inv.columns(p, r).into_owned();
        let a11 = c1 * a * &f1;
        let a21 = c * a * &f1;
        let direct = gain == ObserverGain::Auto && rank(&a21, RANK_RTOL) == r;
        let l1 = if direct {
            let lambda = real_block_diagonal(poles);
            let pinv = a21
                .clone()
                .pseudo_inverse(1e-12)
                .map_err(|e| Error::Numerical(format!("pseudo-inverse of C·A·F1: {e}")))?;
            (&a11 - lambda) * pinv
        } else {
            crate::lti::place::place(&a11.transpose(), &a21.transpose(), poles)
                .map_err(|e| Error::Placement(format!("observer (dual problem): {e}")))?
                .gain
                .transpose()
        };
        let proj = c1 - &l1 * c;
        let aq = &proj * a * &f1;
        let bq = &proj * b;
        let lq = &proj * a * (&f + &f1 * &l1);
        let achieved_poles = eigenvalues(&aq)?;
        let err = pole_mismatch(poles, &achieved_poles);
        if err > PLACEMENT_RTOL {
            return Err(Error::Placement(format!(
                "observer poles are off by {err:e} (relative)"
            )));
        }
        Ok(ReducedOrderObserver {
            f,
            f1,
            l1,
            aq,
            bq,
            lq,
            achieved_poles,
        })
    }

    /// The initial observer state q̂(0) = ŷ1(0) − L1·y(0) for a guess ŷ1(0) of the unmeasured
    /// part (docs/reproduction.md §5 takes ŷ1(0) = 0).
    #[must_use]
    pub fn initial_state(&self, y0: &DMatrix<f64>, y1_guess: &DMatrix<f64>) -> DMatrix<f64> {
        y1_guess - &self.l1 * y0
    }
}

/// The TWIP's observer in fixed sizes: y = (x1, x3, x5), y1 = (x2, x4, x6), q̂ ∈ ℝ³.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwipObserver {
    /// L1 (3×3).
    pub l1: Matrix3<f64>,
    /// Aq (3×3).
    pub aq: Matrix3<f64>,
    /// Bq (3×2).
    pub bq: Matrix3x2<f64>,
    /// Lq (3×3).
    pub lq: Matrix3<f64>,
    /// F + F1·L1 (6×3), the map from y in Eq. (65).
    pub fy: Matrix6x3<f64>,
    /// F1 (6×3), the map from q̂ in Eq. (65).
    pub f1: Matrix6x3<f64>,
}

/// The matrix C1 of the TWIP observer: y1 = (x2, x4, x6).
#[must_use]
pub fn twip_c1() -> SMatrix<f64, 3, 6> {
    let mut c1 = SMatrix::<f64, 3, 6>::zeros();
    c1[(0, X2)] = 1.0;
    c1[(1, X4)] = 1.0;
    c1[(2, X6)] = 1.0;
    c1
}

fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> Result<SMatrix<f64, R, C>> {
    if m.shape() != (R, C) {
        return Err(Error::Shape(format!(
            "expected {R}×{C}, got {}×{}",
            m.nrows(),
            m.ncols()
        )));
    }
    Ok(SMatrix::from_iterator(m.iter().copied()))
}

impl TwipObserver {
    /// Designs the observer for the linearised TWIP with C1 picking (x2, x4, x6).
    ///
    /// # Errors
    /// As [`ReducedOrderObserver::design`].
    pub fn design(
        linear: &LinearTwip,
        poles: &[Complex<f64>],
    ) -> Result<(Self, ReducedOrderObserver)> {
        Self::design_with(linear, poles, ObserverGain::Auto)
    }

    /// [`TwipObserver::design`] with the way L1 is computed.
    ///
    /// # Errors
    /// As [`ReducedOrderObserver::design_with`].
    pub fn design_with(
        linear: &LinearTwip,
        poles: &[Complex<f64>],
        gain: ObserverGain,
    ) -> Result<(Self, ReducedOrderObserver)> {
        let c1 = twip_c1();
        let general = ReducedOrderObserver::design_with(
            &linear.a_dyn(),
            &linear.b_dyn(),
            &linear.c_dyn(),
            &DMatrix::from_column_slice(3, 6, c1.as_slice()),
            poles,
            gain,
        )?;
        let observer = TwipObserver {
            l1: fixed(&general.l1)?,
            aq: fixed(&general.aq)?,
            bq: fixed(&general.bq)?,
            lq: fixed(&general.lq)?,
            fy: fixed(&(&general.f + &general.f1 * &general.l1))?,
            f1: fixed(&general.f1)?,
        };
        Ok((observer, general))
    }

    /// q̂(0) = −L1·y(0): the velocities are unknown at start, ŷ1(0) = 0 (docs/reproduction.md §5).
    #[must_use]
    pub fn initial_state(&self, y0: &Output) -> Output {
        -self.l1 * y0
    }

    /// Eq. (63): q̂' for the observer state q̂, torque input u and measurement y.
    #[inline]
    #[must_use]
    pub fn deriv(&self, q: &Output, u: &Input, y: &Output) -> Output {
        self.aq * q + self.bq * u + self.lq * y
    }

    /// Eq. (65): the state estimate x̂ = (F + F1·L1)·y + F1·q̂.
    #[inline]
    #[must_use]
    pub fn estimate(&self, q: &Output, y: &Output) -> State {
        self.fy * y + self.f1 * q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::model::{B4Sign, Twip};
    use crate::plant::params::Params;

    #[test]
    fn twip_l1_is_diagonal_20_18_16() {
        let twip = Twip::new(Params::default(), B4Sign::Physical).expect("valid");
        let lin = LinearTwip::at_upright(&twip);
        let poles = [-20.0, -18.0, -16.0].map(|p| Complex::new(p, 0.0));
        let (obs, _) = TwipObserver::design(&lin, &poles).expect("design");
        let expected = Matrix3::from_diagonal(&nalgebra::Vector3::new(20.0, 18.0, 16.0));
        assert!((obs.l1 - expected).amax() < 1e-12, "{}", obs.l1);
    }

    #[test]
    fn singular_c1_is_refused() {
        let twip = Twip::new(Params::default(), B4Sign::Physical).expect("valid");
        let lin = LinearTwip::at_upright(&twip);
        let c1 = lin.c_dyn(); // C1 = C makes [C; C1] singular
        let poles = [-20.0, -18.0, -16.0].map(|p| Complex::new(p, 0.0));
        let err =
            ReducedOrderObserver::design(&lin.a_dyn(), &lin.b_dyn(), &lin.c_dyn(), &c1, &poles)
                .unwrap_err();
        assert!(err.to_string().contains("singular"), "{err}");
    }

    #[test]
    fn dual_placement_gives_the_same_twip_gain() {
        let twip = Twip::new(Params::default(), B4Sign::Physical).expect("valid");
        let lin = LinearTwip::at_upright(&twip);
        let poles = [-20.0, -18.0, -16.0].map(|p| Complex::new(p, 0.0));
        let (a, b, c) = (lin.a_dyn(), lin.b_dyn(), lin.c_dyn());
        let c1 = DMatrix::from_column_slice(3, 6, twip_c1().as_slice());
        let direct = ReducedOrderObserver::design(&a, &b, &c, &c1, &poles).expect("direct");
        let dual =
            ReducedOrderObserver::design_with(&a, &b, &c, &c1, &poles, ObserverGain::RobustDual)
                .expect("dual");
        assert!(
            (&direct.l1 - &dual.l1).amax() < 1e-9,
            "{} vs {}",
            direct.l1,
            dual.l1
        );
    }

    #[test]
    fn observer_with_one_output_uses_the_dual_problem() {
        // Double integrator measured in position: n = 2, p = 1, r = 1, C·A·F1 = 1 (direct) — and
        // a triple integrator measured in position with C1 picking (x2, x3): C·A·F1 = [1, 0],
        // rank 1 < r = 2, so only the dual placement can do it.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let c = DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0]);
        let c1 = DMatrix::from_row_slice(2, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        let poles = [Complex::new(-4.0, 1.0), Complex::new(-4.0, -1.0)];
        let obs = ReducedOrderObserver::design(&a, &b, &c, &c1, &poles).expect("dual placement");
        assert!(
            pole_mismatch(&poles, &obs.achieved_poles) < 1e-10,
            "{:?}",
            obs.achieved_poles
        );
    }

    #[test]
    fn complex_observer_poles_are_placed() {
        let twip = Twip::new(Params::default(), B4Sign::Physical).expect("valid");
        let lin = LinearTwip::at_upright(&twip);
        let poles = [
            Complex::new(-5.0, 2.0),
            Complex::new(-5.0, -2.0),
            Complex::new(-9.0, 0.0),
        ];
        let (_, general) = TwipObserver::design(&lin, &poles).expect("design");
        assert!(pole_mismatch(&poles, &general.achieved_poles) < 1e-10);
    }
}
