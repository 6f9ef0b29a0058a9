//! Robust multi-input pole placement: K such that eig(A − B·K) = the requested poles, with the
//! closed-loop eigenvector matrix X as well conditioned as the iteration can make it.
//!
//! ## Method
//!
//! Following Kautsky, Nichols & Van Dooren (KNV, 1985) and Tits & Yang (1996): with B = U0·Σ·Vᵀ
//! (rank r) and U1 an orthonormal basis of the complement of range(B), an eigenvector x_j of
//! A − B·K for the pole λ_j must lie in S_j = null(U1ᵀ·(A − λ_j·I)), an r-dimensional space when
//! (A, B) is controllable. Any choice of unit x_j ∈ S_j with X = [x_1 … x_n] invertible gives a
//! gain, K = V·Σ⁻¹·U0ᵀ·(A − X·Λ·X⁻¹); the robust choice maximises |det X|, which keeps X close to
//! orthogonal and the poles insensitive to perturbations.
//!
//! |det X| is maximised by coordinate ascent over the columns. With every column but x_j fixed,
//! det X is linear in x_j and largest for x_j along the projection on S_j of the normal to the
//! other columns: the rank-one update of KNV's method 0 ([`PlaceMethod::Knv0`]). Tits and Yang
//! update two columns at once ([`PlaceMethod::TitsYang`], the default): with the other n − 2
//! columns fixed and (u, v) an orthonormal basis of their complement, det X ∝ aᵀ·M·b with
//! x_i = S_i·a, x_j = S_j·b and M = S_iᵀ(u·vᵀ − v·uᵀ)S_j, so the best pair is the leading singular
//! pair of M. A complex pair λ, λ̄ has eigenvectors x, x̄ = a ± i·b; both methods update it as
//! one rank-two step, maximising the quadratic form det([u v]ᵀ[a b]) over unit x ∈ S_λ, which is
//! the leading eigenvector of a small symmetric matrix. Real arithmetic throughout, on the real
//! form X_r = [… a b …] of X.
//!
//! ## Reference
//!
//! J. Kautsky, N. K. Nichols, P. Van Dooren, "Robust pole assignment in linear state feedback",
//! Int. J. Control 41(5), 1129–1155, 1985. A. L. Tits, Y. Yang, "Globally convergent algorithms
//! for robust pole assignment by state feedback", IEEE TAC 41(10), 1432–1452, 1996.

use nalgebra::{Complex, DMatrix, DVector};

use super::{check_controllable, check_pole_count_and_entries, pole_mismatch};
use crate::error::{Error, Result};
use crate::lti::{RANK_RTOL, eigenvalues};

/// The column update of the iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlaceMethod {
    /// Tits–Yang: real poles updated two at a time (the method behind SciPy's `place_poles`
    /// and python-control's `place`). The default.
    #[default]
    TitsYang,
    /// KNV method 0: real poles updated one at a time.
    Knv0,
}

/// Options of [`place_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaceOptions {
    /// The column update.
    pub method: PlaceMethod,
    /// The most sweeps over all columns.
    pub max_iterations: usize,
    /// Stop when |det X| changes by less than this, relative, over one sweep.
    pub tolerance: f64,
}

impl Default for PlaceOptions {
    fn default() -> Self {
        PlaceOptions {
            method: PlaceMethod::TitsYang,
            max_iterations: 200,
            tolerance: 1e-6,
        }
    }
}

/// A computed placement.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// K (m×n), u = −K·x.
    pub gain: DMatrix<f64>,
    /// eig(A − B·K), sorted by real then imaginary part.
    pub achieved: Vec<Complex<f64>>,
    /// The largest relative distance between a requested pole and its achieved partner.
    pub pole_error: f64,
    /// Sweeps performed.
    pub iterations: usize,
    /// Whether |det X| settled to the tolerance within the allowed sweeps (always true where
    /// there is nothing to optimise: rank(B) = 1 or rank(B) = n).
    pub converged: bool,
    /// The closed-loop eigenvectors X (unit columns, in the order of the requested poles).
    pub eigenvectors: DMatrix<Complex<f64>>,
    /// cond₂(X): the sensitivity of the poles to perturbations of A − B·K.
    pub cond_x: f64,
    /// |det X| with unit columns (≤ 1; 1 for orthogonal X).
    pub det_x: f64,
}

/// Robust pole placement with the default options (Tits–Yang).
///
/// # Errors
/// As [`place_with`].
pub fn place(a: &DMatrix<f64>, b: &DMatrix<f64>, poles: &[Complex<f64>]) -> Result<Placement> {
    place_with(a, b, poles, &PlaceOptions::default())
}

/// One element of the pole set: a real pole, or a complex pair given by its member with
/// positive imaginary part.
#[derive(Debug, Clone)]
enum Block {
    Real {
        pole: f64,
        col: usize,
        basis: DMatrix<f64>,
    },
    Pair {
        pole: Complex<f64>,
        col: usize,
        /// Real and imaginary parts of a complex orthonormal basis of S_λ.
        re: DMatrix<f64>,
        im: DMatrix<f64>,
    },
}

fn svd(m: DMatrix<f64>, what: &str) -> Result<nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>> {
    nalgebra::SVD::try_new(m, true, true, f64::EPSILON, 10_000)
        .ok_or_else(|| Error::Numerical(format!("SVD of {what} did not converge")))
}

/// The last `k` left singular vectors of a square matrix: an orthonormal basis of the
/// complement of its range when its rank is n − k.
fn complement(m: DMatrix<f64>, k: usize) -> Result<DMatrix<f64>> {
    let n = m.nrows();
    let s = svd(m, "the eigenvector matrix")?;
    let u =
        s.u.ok_or_else(|| Error::Numerical("SVD without U".into()))?;
    Ok(u.columns(n - k, k).into_owned())
}

/// An orthonormal basis of null(M) for M with `rows` < n rows, padded to a square matrix.
fn null_space_real(m: &DMatrix<f64>, dim: usize) -> Result<DMatrix<f64>> {
    let n = m.ncols();
    let mut padded = DMatrix::zeros(n, n);
    padded.rows_mut(0, m.nrows()).copy_from(m);
    let s = svd(padded, "U1ᵀ(A − λI)")?;
    let vt = s
        .v_t
        .ok_or_else(|| Error::Numerical("SVD without V".into()))?;
    Ok(vt.rows(n - dim, dim).transpose())
}

/// A complex orthonormal basis of null(Mr + i·Mi), as (real part, imaginary part).
///
/// Works on the real form [[Mr, −Mi], [Mi, Mr]] acting on (re, im): its null space is the
/// complex null space seen as a real space of twice the dimension, closed under the rotation
/// (re, im) ↦ (−im, re) (multiplication by i). Complex Gram–Schmidt on its vectors gives the
/// basis.
fn null_space_complex(
    mr: &DMatrix<f64>,
    mi: &DMatrix<f64>,
    dim: usize,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let (p, n) = mr.shape();
    let mut big = DMatrix::zeros(2 * p, 2 * n);
    big.view_mut((0, 0), (p, n)).copy_from(mr);
    big.view_mut((0, n), (p, n)).copy_from(&(-mi));
    big.view_mut((p, 0), (p, n)).copy_from(mi);
    big.view_mut((p, n), (p, n)).copy_from(mr);
    let real_null = null_space_real(&big, 2 * dim)?;
    // Complex vectors z = re + i·im from the real null vectors; keep `dim` independent ones.
    let mut basis: Vec<DVector<Complex<f64>>> = Vec::with_capacity(dim);
    for col in real_null.column_iter() {
        if basis.len() == dim {
            break;
        }
        let mut z = DVector::from_fn(n, |k, _| Complex::new(col[k], col[n + k]));
        for q in &basis {
            let proj = q.dotc(&z);
            z -= q * proj;
        }
        let norm = z.norm();
        if norm > 1e-8 {
            basis.push(z / Complex::new(norm, 0.0));
        }
    }
    if basis.len() < dim {
        return Err(Error::Placement(
            "the eigenvector space of a complex pole has too small a dimension".into(),
        ));
    }
    let re = DMatrix::from_fn(n, dim, |i, j| basis[j][i].re);
    let im = DMatrix::from_fn(n, dim, |i, j| basis[j][i].im);
    Ok((re, im))
}

impl Block {
    fn columns(&self) -> usize {
        match self {
            Block::Real { .. } => 1,
            Block::Pair { .. } => 2,
        }
    }

    fn col(&self) -> usize {
        match self {
            Block::Real { col, .. } | Block::Pair { col, .. } => *col,
        }
    }
}

/// X_r with the columns of the listed blocks set to zero.
fn without(x: &DMatrix<f64>, blocks: &[&Block]) -> DMatrix<f64> {
    let mut y = x.clone();
    for b in blocks {
        for c in 0..b.columns() {
            y.column_mut(b.col() + c).fill(0.0);
        }
    }
    y
}

fn unit(v: DVector<f64>) -> Option<DVector<f64>> {
    let n = v.norm();
    (n > 1e-14).then(|| v / n)
}

/// Rank-one update of a real column: x = P_S·y, y the normal to the other columns.
fn update_real_one(x: &mut DMatrix<f64>, blk: &Block) -> Result<()> {
    let Block::Real { col, basis, .. } = blk else {
        return Ok(());
    };
    let y = complement(without(x, &[blk]), 1)?;
    if let Some(v) = unit(basis * (basis.transpose() * y.column(0))) {
        x.set_column(*col, &v);
    }
    Ok(())
}

/// Rank-two update of two real columns (Tits–Yang): the leading singular pair of
/// S_iᵀ(u·vᵀ − v·uᵀ)S_j.
fn update_real_pair(x: &mut DMatrix<f64>, bi: &Block, bj: &Block) -> Result<()> {
    let (
        Block::Real {
            col: ci, basis: si, ..
        },
        Block::Real {
            col: cj, basis: sj, ..
        },
    ) = (bi, bj)
    else {
        return Ok(());
    };
    let w = complement(without(x, &[bi, bj]), 2)?;
    let (u, v) = (w.column(0), w.column(1));
    let m = si.transpose() * (u * v.transpose() - v * u.transpose()) * sj;
    let s = svd(m, "the Tits–Yang pair matrix")?;
    if s.singular_values[0] <= 1e-14 {
        return Ok(());
    }
    let (uu, vt) = match (s.u, s.v_t) {
        (Some(uu), Some(vt)) => (uu, vt),
        _ => return Err(Error::Numerical("SVD without vectors".into())),
    };
    let (Some(xi), Some(xj)) = (unit(si * uu.column(0)), unit(sj * vt.row(0).transpose())) else {
        return Ok(());
    };
    x.set_column(*ci, &xi);
    x.set_column(*cj, &xj);
    Ok(())
}

/// Rank-two update of a complex pair: maximise det([u v]ᵀ[a b]) over x = a + i·b ∈ S_λ, |x| = 1.
fn update_pair(x: &mut DMatrix<f64>, blk: &Block) -> Result<()> {
    let Block::Pair { col, re, im, .. } = blk else {
        return Ok(());
    };
    let r = re.ncols();
    let w = complement(without(x, &[blk]), 2)?;
    let (u, v) = (w.column(0), w.column(1));
    // a = [Re S, −Im S]·γ, b = [Im S, Re S]·γ for γ = (Re c, Im c), x = S·c.
    let n = re.nrows();
    let mut pa = DMatrix::zeros(n, 2 * r);
    pa.columns_mut(0, r).copy_from(re);
    pa.columns_mut(r, r).copy_from(&(-im));
    let mut pb = DMatrix::zeros(n, 2 * r);
    pb.columns_mut(0, r).copy_from(im);
    pb.columns_mut(r, r).copy_from(re);
    let (pau, pav) = (pa.transpose() * u, pa.transpose() * v);
    let (pbu, pbv) = (pb.transpose() * u, pb.transpose() * v);
    let m = &pau * pbv.transpose() - &pav * pbu.transpose();
    let sym = (&m + m.transpose()) * 0.5;
    let eig = nalgebra::SymmetricEigen::try_new(sym, f64::EPSILON, 10_000)
        .ok_or_else(|| Error::Numerical("symmetric eigenproblem did not converge".into()))?;
    let Some((k, lead)) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    else {
        return Ok(());
    };
    if lead.abs() <= 1e-14 {
        return Ok(());
    }
    let gamma = eig.eigenvectors.column(k);
    let a = &pa * gamma;
    let b = &pb * gamma;
    let norm = (a.norm_squared() + b.norm_squared()).sqrt();
    if norm > 1e-14 {
        x.set_column(*col, &(a / norm));
        x.set_column(col + 1, &(b / norm));
    }
    Ok(())
}

/// |det X| for unit complex columns: 2^(pairs)·|det X_r| with ‖a‖² + ‖b‖² = 1 per pair.
fn det_measure(x: &DMatrix<f64>, blocks: &[Block]) -> f64 {
    let pairs = blocks.iter().filter(|b| b.columns() == 2).count();
    x.clone().lu().determinant().abs() * 2f64.powi(pairs as i32)
}

/// Robust pole placement for any controllable (A, B): K (m×n) with eig(A − B·K) = `poles`.
///
/// Handles any m ≤ n, real and complex-conjugate poles, and a pole repeated up to rank(B)
/// times. rank(B) = 1 gives the unique gain; rank(B) = n places with X = I.
///
/// # Errors
/// [`Error::Shape`] for a non-square A, a B with other than n rows, or a pole count other than
/// n; [`Error::Placement`] for non-finite input, a complex pole without its conjugate, a pole
/// repeated more than rank(B) times, an uncontrollable pair (with its controllability rank), or
/// an eigenvector matrix that stays singular; [`Error::InvalidInput`] for bad options. An
/// iteration that does not converge is not an error: see [`Placement::converged`].
pub fn place_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[Complex<f64>],
    opts: &PlaceOptions,
) -> Result<Placement> {
    let n = a.nrows();
    if !a.is_square() || b.nrows() != n || n == 0 || b.ncols() == 0 {
        return Err(Error::Shape(format!(
            "place needs A n×n and B n×m with n, m ≥ 1, got A {}×{} and B {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    check_pole_count_and_entries(a, b, poles)?;
    if !(opts.tolerance.is_finite() && opts.tolerance >= 0.0) {
        return Err(Error::input(
            "tolerance",
            format!("{} must be >= 0", opts.tolerance),
        ));
    }

    // B = U0·Σ·Vᵀ (rank r); U1 completes U0 to an orthonormal basis.
    let bsvd = svd(b.clone(), "B")?;
    let smax = bsvd.singular_values.max();
    let r = bsvd
        .singular_values
        .iter()
        .filter(|&&s| s > RANK_RTOL * smax)
        .count();
    if r == 0 {
        return Err(Error::Placement("B is zero".into()));
    }
    for p in poles {
        let times = poles.iter().filter(|q| *q == p).count();
        if times > r {
            return Err(Error::Placement(format!(
                "pole {p} is repeated {times} times, more than rank(B) = {r}"
            )));
        }
    }
    check_controllable(a, b)?;
    let (bu, bvt) = match (&bsvd.u, &bsvd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => return Err(Error::Numerical("SVD of B without vectors".into())),
    };
    let u0 = bu.columns(0, r).into_owned();
    let mut u0_padded = DMatrix::zeros(n, n);
    u0_padded.columns_mut(0, r).copy_from(&u0);
    let u1 = complement(u0_padded, n - r)?;

    // The blocks, their eigenvector spaces and starting columns.
    let mut blocks: Vec<Block> = Vec::new();
    let mut col = 0;
    let mut seen: Vec<Complex<f64>> = Vec::new();
    let mut x = DMatrix::zeros(n, n);
    for &p in poles.iter().filter(|p| p.im >= 0.0) {
        let occurrence = seen.iter().filter(|q| **q == p).count();
        seen.push(p);
        // A starting vector that differs between repeats of a pole.
        let mut w = DVector::from_element(r, 1.0);
        w[occurrence % r] += r as f64;
        if p.im == 0.0 {
            let basis = if r == n {
                DMatrix::identity(n, n)
            } else {
                let m = u1.transpose() * a - u1.transpose() * p.re;
                null_space_real(&m, r)?
            };
            let x0 = unit(&basis * &w).ok_or_else(|| Error::Numerical("zero start".into()))?;
            x.set_column(col, &x0);
            blocks.push(Block::Real {
                pole: p.re,
                col,
                basis,
            });
            col += 1;
        } else {
            let (re, im) = if r == n {
                (DMatrix::identity(n, n), DMatrix::zeros(n, n))
            } else {
                // U1ᵀ(A − λI) = U1ᵀA − re·U1ᵀ − i·im·U1ᵀ.
                let mr = u1.transpose() * a - u1.transpose() * p.re;
                let mi = -(u1.transpose() * p.im);
                null_space_complex(&mr, &mi, r)?
            };
            // Start from S·(w + i·w̃), with a different imaginary part so a ≠ b.
            let mut wi = DVector::from_element(r, 0.5);
            wi[(occurrence + 1) % r] -= 1.0;
            let xa = &re * &w - &im * &wi;
            let xb = &im * &w + &re * &wi;
            let norm = (xa.norm_squared() + xb.norm_squared()).sqrt();
            x.set_column(col, &(xa / norm));
            x.set_column(col + 1, &(xb / norm));
            blocks.push(Block::Pair {
                pole: p,
                col,
                re,
                im,
            });
            col += 2;
        }
    }

    let mut iterations = 0;
    let mut converged = true;
    if r == n {
        // S_j is the whole space: X = I (per pair [e_k, e_k+1]) is optimal.
        x = DMatrix::identity(n, n);
        for blk in &blocks {
            if let Block::Pair { col, .. } = blk {
                x[(*col, *col)] = std::f64::consts::FRAC_1_SQRT_2;
                x[(col + 1, col + 1)] = std::f64::consts::FRAC_1_SQRT_2;
            }
        }
    } else if r > 1 {
        converged = false;
        let mut det = det_measure(&x, &blocks);
        let reals: Vec<&Block> = blocks.iter().filter(|b| b.columns() == 1).collect();
        while iterations < opts.max_iterations {
            iterations += 1;
            match opts.method {
                PlaceMethod::TitsYang if reals.len() >= 2 => {
                    for i in 0..reals.len() {
                        for j in i + 1..reals.len() {
                            update_real_pair(&mut x, reals[i], reals[j])?;
                        }
                    }
                }
                _ => {
                    for blk in &reals {
                        update_real_one(&mut x, blk)?;
                    }
                }
            }
            for blk in blocks.iter().filter(|b| b.columns() == 2) {
                update_pair(&mut x, blk)?;
            }
            let next = det_measure(&x, &blocks);
            let change = (next - det).abs();
            det = next;
            if change <= opts.tolerance * next.max(f64::MIN_POSITIVE) {
                converged = true;
                break;
            }
        }
    }

    // X_r·Λ_r = (A − B·K)·X_r with Λ_r real block diagonal.
    let mut lambda = DMatrix::zeros(n, n);
    for blk in &blocks {
        match blk {
            Block::Real { pole, col, .. } => lambda[(*col, *col)] = *pole,
            Block::Pair { pole, col, .. } => {
                let c = *col;
                lambda[(c, c)] = pole.re;
                lambda[(c + 1, c + 1)] = pole.re;
                lambda[(c, c + 1)] = pole.im;
                lambda[(c + 1, c)] = -pole.im;
            }
        }
    }
    let xl = &x * &lambda;
    let closed = x
        .transpose()
        .lu()
        .solve(&xl.transpose())
        .ok_or_else(|| {
            Error::Placement(
                "the eigenvector matrix is singular: these poles cannot be placed".into(),
            )
        })?
        .transpose();
    let sigma_inv =
        DMatrix::from_diagonal(&DVector::from_fn(r, |i, _| 1.0 / bsvd.singular_values[i]));
    let v_r = bvt.rows(0, r).transpose();
    let gain = v_r * sigma_inv * u0.transpose() * (a - closed);
    let achieved = eigenvalues(&(a - b * &gain))?;
    let pole_error = pole_mismatch(poles, &achieved);

    // X with unit complex columns, in the order of the requested poles.
    let mut xc = DMatrix::<Complex<f64>>::zeros(n, n);
    let mut k = 0;
    for blk in &blocks {
        match blk {
            Block::Real { col, .. } => {
                xc.set_column(k, &x.column(*col).map(|v| Complex::new(v, 0.0)));
                k += 1;
            }
            Block::Pair { col, .. } => {
                let z = DVector::from_fn(n, |i, _| Complex::new(x[(i, *col)], x[(i, col + 1)]));
                let z = &z / Complex::new(z.norm(), 0.0);
                xc.set_column(k, &z);
                xc.set_column(k + 1, &z.map(|v| v.conj()));
                k += 2;
            }
        }
    }
    let sv = xc.clone().singular_values();
    let cond_x = sv.max() / sv.min();
    let det_x = det_measure(&x, &blocks);
    Ok(Placement {
        gain,
        achieved,
        pole_error,
        iterations,
        converged,
        eigenvectors: xc,
        cond_x,
        det_x,
    })
}
