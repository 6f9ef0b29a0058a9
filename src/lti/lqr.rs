//! The linear-quadratic regulator: the continuous algebraic Riccati equation
//!
//! AᵀP + P·A − P·B·R⁻¹·Bᵀ·P + Q = 0,   K = R⁻¹·Bᵀ·P,   u = −K·x,
//!
//! which minimises ∫ (xᵀQx + uᵀRu) dt. P is computed from the matrix sign function of the
//! Hamiltonian H = [[A, −B·R⁻¹·Bᵀ], [−Q, −Aᵀ]] (Newton's iteration with determinant scaling),
//! then polished by Newton–Kleinman steps (one Lyapunov solve each), and the residual is
//! checked.
//!
//! ## Reference
//!
//! R. Byers, "Solving the algebraic Riccati equation with the matrix sign function", Linear
//! Algebra Appl. 85, 267–279, 1987. D. Kleinman, "On an iterative technique for Riccati
//! equation computations", IEEE TAC 13(1), 114–115, 1968.

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::lti::eigenvalues;

/// A solved LQR problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Lqr {
    /// K = R⁻¹·Bᵀ·P (m×n), u = −K·x.
    pub k: DMatrix<f64>,
    /// The stabilising solution P = Pᵀ ≥ 0 of the Riccati equation (n×n).
    pub p: DMatrix<f64>,
    /// ‖AᵀP + PA − PBR⁻¹BᵀP + Q‖_F relative to ‖AᵀP‖_F + ‖PBR⁻¹BᵀP‖_F + ‖Q‖_F.
    pub residual: f64,
    /// eig(A − B·K), sorted.
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// Sign-function iterations.
    pub sign_iterations: usize,
    /// Newton–Kleinman refinement steps.
    pub newton_steps: usize,
}

/// Relative residual above which the solution is refused.
pub const CARE_RESIDUAL_TOL: f64 = 1e-9;

fn shape(what: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.shape() != (rows, cols) {
        return Err(Error::Shape(format!(
            "{what} must be {rows}×{cols}, got {}×{}",
            m.nrows(),
            m.ncols()
        )));
    }
    if !m.iter().all(|v| v.is_finite()) {
        return Err(Error::input(what, "has non-finite entries"));
    }
    Ok(())
}

fn symmetric(what: &str, m: &DMatrix<f64>) -> Result<()> {
    let asym = (m - m.transpose()).amax();
    if asym > 1e-12 * m.amax().max(1.0) {
        return Err(Error::input(
            what,
            format!("is not symmetric (max |M − Mᵀ| = {asym:e})"),
        ));
    }
    Ok(())
}

/// The Riccati residual AᵀP + P·A − P·G·P + Q and its relative size.
fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let atp = a.transpose() * p;
    let pgp = p * g * p;
    let res = &atp + atp.transpose() - &pgp + q;
    res.norm() / (2.0 * atp.norm() + pgp.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

/// Solves the Lyapunov equation A_kᵀ·X + X·A_k = −C by the Kronecker form
/// (I ⊗ A_kᵀ + A_kᵀ ⊗ I)·vec X = −vec C (for the small systems of this crate); the result is
/// symmetrised. `None` when the operator is singular (A_k has eigenvalues λ_i + λ_j = 0).
#[must_use]
pub fn lyapunov(ak: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ak.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let akt = ak.transpose();
    let op = eye.kronecker(&akt) + akt.kronecker(&eye);
    let rhs = DMatrix::from_column_slice(n * n, 1, (-c).as_slice());
    let x = op.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    Some((&x + x.transpose()) * 0.5)
}

/// Solves the LQR problem for (A, B) with weights Q (n×n, symmetric ≥ 0) and R (m×m,
/// symmetric > 0).
///
/// # Errors
/// [`Error::Shape`] / [`Error::InvalidInput`] for inconsistent or non-finite input, a Q that is
/// not symmetric positive semidefinite or an R that is not symmetric positive definite;
/// [`Error::Numerical`] when there is no stabilising solution ((A, B) not stabilisable or
/// (Q, A) not detectable: the Hamiltonian has eigenvalues on the imaginary axis) or the
/// residual stays above [`CARE_RESIDUAL_TOL`].
pub fn lqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<Lqr> {
    let n = a.nrows();
    let m = b.ncols();
    if n == 0 || m == 0 {
        return Err(Error::Shape("LQR needs n, m ≥ 1".into()));
    }
    shape("A", a, n, n)?;
    shape("B", b, n, m)?;
    shape("Q", q, n, n)?;
    shape("R", r, m, m)?;
    symmetric("Q", q)?;
    symmetric("R", r)?;
    let qeig = nalgebra::SymmetricEigen::try_new(q.clone(), f64::EPSILON, 10_000)
        .ok_or_else(|| Error::Numerical("eigenvalues of Q did not converge".into()))?;
    if qeig.eigenvalues.min() < -1e-12 * q.amax().max(1.0) {
        return Err(Error::input("Q", "is not positive semidefinite"));
    }
    let r_inv = r
        .clone()
        .cholesky()
        .ok_or_else(|| Error::input("R", "is not positive definite"))?
        .inverse();
    let g = b * &r_inv * b.transpose();
    let g = (&g + g.transpose()) * 0.5;

    // The Hamiltonian and its sign.
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let no_solution = || {
        Error::Numerical(
            "the Hamiltonian has eigenvalues on the imaginary axis: no stabilising solution \
             ((A, B) not stabilisable or (Q, A) not detectable)"
                .into(),
        )
    };
    let mut sign_iterations = 0;
    let mut scaling = true;
    loop {
        sign_iterations += 1;
        let lu = z.clone().lu();
        let inv = lu.try_inverse().ok_or_else(no_solution)?;
        // Determinant scaling c = |det Z|^(−1/2n), from the LU factors (no overflow).
        let c = if scaling {
            let lu = z.clone().lu();
            let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
            (-log_det / (2 * n) as f64).exp()
        } else {
            1.0
        };
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if !z.iter().all(|v| v.is_finite()) {
            return Err(no_solution());
        }
        if change < 1e-2 {
            scaling = false;
        }
        if change < 1e-13 {
            break;
        }
        if sign_iterations >= 100 {
            return Err(no_solution());
        }
    }
    // (sign(H) + I)·[I; P] = 0: [W12; W22 + I]·P = −[W11 + I; W21], in the least-squares sense.
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(z.view((0, 0), (n, n)) + &eye));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&z.view((n, 0), (n, n)));
    let p = lhs
        .svd(true, true)
        .solve(&(-rhs), 1e-14)
        .map_err(|e| Error::Numerical(format!("solving for P: {e}")))?;
    let mut p = (&p + p.transpose()) * 0.5;

    // Newton–Kleinman polish: P ← solution of (A − GP)ᵀX + X(A − GP) = −(Q + P·G·P).
    let mut res = residual(a, &g, q, &p);
    let mut newton_steps = 0;
    while newton_steps < 4 && res > 1e-14 {
        let ak = a - &g * &p;
        let Some(next) = lyapunov(&ak, &(q + &p * &g * &p)) else {
            break;
        };
        let next_res = residual(a, &g, q, &next);
        newton_steps += 1;
        if next_res.is_nan() || next_res >= res {
            break;
        }
        p = next;
        res = next_res;
    }
    if res > CARE_RESIDUAL_TOL {
        return Err(Error::Numerical(format!(
            "Riccati residual {res:e} above {CARE_RESIDUAL_TOL:e}"
        )));
    }
    let k = &r_inv * b.transpose() * &p;
    let closed_loop_poles = eigenvalues(&(a - b * &k))?;
    if let Some(pole) = closed_loop_poles.iter().find(|p| p.re >= 0.0) {
        return Err(Error::Numerical(format!(
            "the Riccati solution does not stabilise: closed-loop pole {pole}"
        )));
    }
    Ok(Lqr {
        k,
        p,
        residual: res,
        closed_loop_poles,
        sign_iterations,
        newton_steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_riccati_has_its_closed_form() {
        // ẋ = a·x + u, q, r = 1: p = a + √(a² + q), k = p.
        let (a, q) = (1.5, 4.0);
        let sol = lqr(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, 1.0),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, 1.0),
        )
        .expect("solvable");
        let p = a + (a * a + q).sqrt();
        assert!(
            (sol.p[(0, 0)] - p).abs() < 1e-12,
            "{} vs {p}",
            sol.p[(0, 0)]
        );
        assert!((sol.closed_loop_poles[0].re + (a * a + q).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn double_integrator_matches_the_textbook_gain() {
        // ẍ = u, Q = I, R = 1: K = [1, √3].
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let sol = lqr(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).expect("ok");
        assert!((sol.k[(0, 0)] - 1.0).abs() < 1e-12 && (sol.k[(0, 1)] - 3f64.sqrt()).abs() < 1e-12);
        assert!(sol.residual < 1e-14);
    }

    #[test]
    fn bad_weights_and_unstabilisable_pairs_are_errors() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let eye = DMatrix::<f64>::identity(2, 2);
        let one = DMatrix::identity(1, 1);
        // The mode at 2 is unstable and not driven by u.
        assert!(lqr(&a, &b, &eye, &one).is_err());
        let bb = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert!(
            lqr(&a, &bb, &(-&eye), &one)
                .unwrap_err()
                .to_string()
                .contains("semidefinite")
        );
        assert!(
            lqr(&a, &bb, &eye, &(-&one))
                .unwrap_err()
                .to_string()
                .contains("positive definite")
        );
        let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
        assert!(
            lqr(&a, &bb, &asym, &one)
                .unwrap_err()
                .to_string()
                .contains("symmetric")
        );
    }
}
