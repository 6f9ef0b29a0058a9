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

/// The controllability matrix [B, AB, …, A^(n−1)B].
///
/// # Errors
/// [`Error::Shape`] when A is not square or B has a different number of rows.
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    if !a.is_square() || b.nrows() != n {
        return Err(Error::Shape(format!(
            "A is {}×{}, B is {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    let m = b.ncols();
    let mut out = DMatrix::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        out.columns_mut(k * m, m).copy_from(&block);
        block = a * &block;
    }
    Ok(out)
}

/// Relative tolerance used by [`controllability_rank`] and [`observability_rank`].
pub const RANK_RTOL: f64 = 1e-10;

/// The rank of the controllability matrix (n means (A, B) is controllable).
///
/// # Errors
/// As [`controllability_matrix`].
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<usize> {
    Ok(rank(&controllability_matrix(a, b)?, RANK_RTOL))
}

/// The rank of the observability matrix [C; CA; …; CA^(n−1)] (n means (A, C) is observable).
///
/// # Errors
/// [`Error::Shape`] when A is not square or C has a different number of columns.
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
    controllability_rank(&a.transpose(), &c.transpose())
}
