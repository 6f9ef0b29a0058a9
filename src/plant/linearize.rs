//! Linearisation of the TWIP at the upright equilibrium (Eqs. 33–37): the analytic A, B, C and
//! a central-difference Jacobian to cross-check them. The general tools (eigenvalues, ranks) are
//! in [`crate::lti`].

use nalgebra::{DMatrix, Matrix3x6, Matrix6, Matrix6x2, SMatrix, SVector};

use crate::error::{Error, Result};
use crate::plant::model::{B4Sign, Input, Plant, State, Twip, X1, X2, X3, X4, X5, X6};

/// A linear time-invariant system ẋ = A·x + B·u, y = C·x of the TWIP's sizes (Eqs. 33–34).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearTwip {
    /// The state matrix A (6×6).
    pub a: Matrix6<f64>,
    /// The input matrix B (6×2); columns T_L, T_R.
    pub b: Matrix6x2<f64>,
    /// The output matrix C (3×6) picking x1, x3, x5 (Eq. 37).
    pub c: Matrix3x6<f64>,
}

/// The output matrix C of Eq. (37): y = (x1, x3, x5).
#[must_use]
pub fn output_matrix() -> Matrix3x6<f64> {
    let mut c = Matrix3x6::zeros();
    c[(0, X1)] = 1.0;
    c[(1, X3)] = 1.0;
    c[(2, X5)] = 1.0;
    c
}

impl LinearTwip {
    /// The analytic Jacobians of Eqs. (1)–(6) at x = 0, u = 0.
    ///
    /// A has ones at (x1, x2), (x3, x4), (x5, x6), A\[x2\]\[x3\] = p5/p1 and A\[x4\]\[x3\] = p9/p1;
    /// B\[x2\]\[·\] = (p14 + p15)/p1, B\[x4\]\[·\] = ∓(p16 + p17)/p1 (sign of `b4_sign`),
    /// B\[x6\] = ±p18/p3 (+ for T_L).
    #[must_use]
    pub fn at_upright(twip: &Twip) -> Self {
        let p = &twip.derived().p;
        let mut a = Matrix6::zeros();
        a[(X1, X2)] = 1.0;
        a[(X3, X4)] = 1.0;
        a[(X5, X6)] = 1.0;
        a[(X2, X3)] = p[5] / p[1];
        a[(X4, X3)] = p[9] / p[1];
        let b4 = match twip.b4_sign() {
            B4Sign::Physical => -(p[16] + p[17]) / p[1],
            B4Sign::AsPrinted => (p[16] + p[17]) / p[1],
        };
        let b2 = (p[14] + p[15]) / p[1];
        let b6 = p[18] / p[3];
        let b = Matrix6x2::new(0.0, 0.0, b2, b2, 0.0, 0.0, b4, b4, 0.0, 0.0, b6, -b6);
        LinearTwip {
            a,
            b,
            c: output_matrix(),
        }
    }

    /// A as a dynamic matrix, for the general algorithms.
    #[must_use]
    pub fn a_dyn(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(6, 6, self.a.as_slice())
    }

    /// B as a dynamic matrix.
    #[must_use]
    pub fn b_dyn(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(6, 2, self.b.as_slice())
    }

    /// C as a dynamic matrix.
    #[must_use]
    pub fn c_dyn(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(3, 6, self.c.as_slice())
    }
}

/// Central-difference Jacobians (∂f/∂x, ∂f/∂u) of a plant at an equilibrium (x0, u0).
///
/// The step for each coordinate is `h·max(1, |x0_i|)`; the truncation error is O(h²).
///
/// # Errors
/// [`Error::InvalidInput`] when `h` is not a positive finite number, or when (x0, u0) is not an
/// equilibrium (|f(x0, u0)| > 1e-9): linearising elsewhere gives an affine, not a linear, model.
pub fn numeric_jacobian<P, const N: usize, const M: usize>(
    plant: &P,
    x0: &SVector<f64, N>,
    u0: &SVector<f64, M>,
    h: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>)>
where
    P: Plant<N, M>,
{
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::input(
            "h",
            format!("step {h} must be positive and finite"),
        ));
    }
    let f0 = plant.deriv(x0, u0);
    if !f0.iter().all(|v| v.is_finite()) || f0.amax() > 1e-9 {
        return Err(Error::input(
            "linearisation point",
            format!("not an equilibrium: |f(x0, u0)| = {:e}", f0.amax()),
        ));
    }
    let mut a = SMatrix::<f64, N, N>::zeros();
    for i in 0..N {
        let step = h * x0[i].abs().max(1.0);
        let (mut xp, mut xm) = (*x0, *x0);
        xp[i] += step;
        xm[i] -= step;
        let col = (plant.deriv(&xp, u0) - plant.deriv(&xm, u0)) / (2.0 * step);
        a.set_column(i, &col);
    }
    let mut b = SMatrix::<f64, N, M>::zeros();
    for i in 0..M {
        let step = h * u0[i].abs().max(1.0);
        let (mut up, mut um) = (*u0, *u0);
        up[i] += step;
        um[i] -= step;
        let col = (plant.deriv(x0, &up) - plant.deriv(x0, &um)) / (2.0 * step);
        b.set_column(i, &col);
    }
    Ok((a, b))
}

/// The numeric Jacobian of the TWIP at the upright equilibrium, as a [`LinearTwip`].
///
/// # Errors
/// As [`numeric_jacobian`].
pub fn numeric_linearisation(twip: &Twip, h: f64) -> Result<LinearTwip> {
    let (a, b) = numeric_jacobian(twip, &State::zeros(), &Input::zeros(), h)?;
    Ok(LinearTwip {
        a,
        b,
        c: output_matrix(),
    })
}

/// The linearisation of a driven TWIP at the upright equilibrium, in its command's unit:
/// the central-difference Jacobian of [`Twip::deriv`] with the command held (with a plain
/// drive, [`LinearTwip::at_upright`], the analytic one).
///
/// # Errors
/// As [`numeric_jacobian`].
pub fn at_command(twip: &Twip) -> Result<LinearTwip> {
    if twip.driven_terms().is_none() {
        return Ok(LinearTwip::at_upright(twip));
    }
    numeric_linearisation(twip, 1e-6)
}

/// The linear model a design (and its margins) works on: [`at_command`] of the TWIP with its
/// drive's Coulomb friction left out (the slope of its smoothed tanh at ω = 0 is no damping at
/// speed; the law meets the friction as a disturbance, docs/actuators.md).
///
/// # Errors
/// As [`at_command`].
pub fn for_design(twip: &Twip) -> Result<LinearTwip> {
    at_command(&twip.driven_by(twip.drive().without_coulomb()))
}

/// The fastest time constant of a driven TWIP's linearisation \[s\]: 1/max|λ| over its
/// eigenvalues λ with Re λ < 0, the stiffest motion an explicit integrator must follow
/// (∞ when there is none).
///
/// # Errors
/// As [`at_command`] and [`crate::lti::analysis::eigenvalues`].
pub fn fastest_time_constant(twip: &Twip) -> Result<f64> {
    let linear = at_command(twip)?;
    let fastest = crate::lti::analysis::eigenvalues(&linear.a_dyn())?
        .into_iter()
        .filter(|l| l.re < 0.0)
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    Ok(1.0 / fastest)
}
