//! General linear-system analysis: eigenvalues, numerical rank, controllability and
//! observability of a pair (A, B) or (A, C) of any size.

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};

/// The eigenvalues of a square matrix, sorted by real part then imaginary part.
///
/// # Errors
/// [`Error::Shape`] for a non-square matrix, [`Error::InvalidInput`] for non-finite entries,
/// [`Error::Numerical`] when the Schur iteration does not converge.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>> {
    if !a.is_square() {
        return Err(Error::Shape(format!(
            "eigenvalues need a square matrix, got {}×{}",
            a.nrows(),
            a.ncols()
        )));
    }
    if !a.iter().all(|v| v.is_finite()) {
        return Err(Error::input("matrix", "has non-finite entries"));
    }
    if a.nrows() == 0 {
        return Ok(Vec::new());
    }
    let schur = nalgebra::Schur::try_new(a.clone(), f64::EPSILON, 10_000)
        .ok_or_else(|| Error::Numerical("Schur iteration did not converge".into()))?;
    let mut eig: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    sort_poles(&mut eig);
    Ok(eig)
}

/// Sorts poles by real part, then imaginary part (a total order; NaN last).
pub fn sort_poles(poles: &mut [Complex<f64>]) {
    poles.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// The numerical rank of a matrix: the number of singular values above
/// `rtol·σ_max` (zero for a zero matrix).
#[must_use]
pub fn rank(m: &DMatrix<f64>, rtol: f64) -> usize {
    if m.is_empty() {
        return 0;
    }
    let sv = m.clone().singular_values();
    let smax = sv.max();
    if smax <= 0.0 || !smax.is_finite() {
        return 0;
    }
    sv.iter().filter(|&&s| s > rtol * smax).count()
}

/// Refuses a pair (A, B) whose shapes do not fit: A square, B with A's rows.
fn check_pair(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<()> {
    if !a.is_square() || b.nrows() != a.nrows() {
        return Err(Error::Shape(format!(
            "A is {}×{}, B is {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    Ok(())
}

/// The controllability matrix [B, AB, …, A^(n−1)B].
///
/// # Errors
/// [`Error::Shape`] when A is not square or B has a different number of rows.
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    check_pair(a, b)?;
    let m = b.ncols();
    let mut out = DMatrix::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        out.columns_mut(k * m, m).copy_from(&block);
        block = a * &block;
    }
    Ok(out)
}

/// Relative tolerance of [`rank`] where the crate uses it on a matrix of its own (B, the
/// observer's C·A·F1).
pub const RANK_RTOL: f64 = 1e-10;

/// The dimension of the controllable subspace of (A, B), by the orthogonal staircase
/// reduction (the controllability form of Rosenbrock; SLICOT's AB01OD, MATLAB's `ctrbf`).
///
/// Step by step, an SVD splits the current input matrix into its range, of dimension r_k, and
/// the rest; the state is rotated so that the range comes first, and the step repeats on the
/// part of A that the range does not reach, with the block of A coupling the two as its new
/// input matrix. The sum of the r_k is the answer. Every transformation is orthogonal, so
/// nothing is raised to the n-th power: the Krylov matrix [B, AB, …, A^(n−1)B], whose singular
/// values can span 40 decades for a controllable 10-state pair, is never formed. A singular
/// value counts when it exceeds n·ε·max(‖A‖_F, ‖B‖_F).
///
/// # Errors
/// [`Error::Shape`] when A is not square or B has a different number of rows;
/// [`Error::InvalidInput`] for non-finite entries.
pub fn controllable_dimension(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<usize> {
    let n = a.nrows();
    check_pair(a, b)?;
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return Err(Error::input("(A, B)", "has non-finite entries"));
    }
    let tol = n as f64 * f64::EPSILON * a.norm().max(b.norm());
    let mut a_k = a.clone();
    let mut b_k = b.clone();
    let mut reached = 0;
    while a_k.nrows() > 0 && b_k.ncols() > 0 {
        let rows = a_k.nrows();
        // Zero columns pad B_k to at least `rows` columns, so that U comes out square.
        let mut padded = DMatrix::zeros(rows, b_k.ncols().max(rows));
        padded.columns_mut(0, b_k.ncols()).copy_from(&b_k);
        let svd = nalgebra::SVD::new(padded, true, false);
        let r = svd.singular_values.iter().filter(|&&s| s > tol).count();
        if r == 0 {
            break;
        }
        reached += r;
        if r == rows {
            break;
        }
        let Some(u) = svd.u else {
            return Err(Error::Numerical("SVD did not return U".into()));
        };
        let rotated = u.transpose() * &a_k * &u;
        b_k = rotated.view((r, 0), (rows - r, r)).into_owned();
        a_k = rotated.view((r, r), (rows - r, rows - r)).into_owned();
    }
    Ok(reached)
}

/// The rank of (A, B)'s controllability: the dimension of its controllable subspace by the
/// staircase reduction ([`controllable_dimension`]); n means (A, B) is controllable.
///
/// # Errors
/// As [`controllable_dimension`].
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<usize> {
    controllable_dimension(a, b)
}

/// The rank of (A, C)'s observability: the controllable dimension of the dual pair (Aᵀ, Cᵀ);
/// n means (A, C) is observable.
///
/// # Errors
/// [`Error::Shape`] when A is not square or C has a different number of columns;
/// [`Error::InvalidInput`] for non-finite entries.
pub fn observability_rank(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<usize> {
    if c.ncols() != a.nrows() {
        return Err(Error::Shape(format!(
            "A is {}×{}, C is {}×{}",
            a.nrows(),
            a.ncols(),
            c.nrows(),
            c.ncols()
        )));
    }
    controllable_dimension(&a.transpose(), &c.transpose())
}
