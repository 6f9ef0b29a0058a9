//! Pole placement by state feedback: u = −K·x with eig(A − B·K) = the requested poles.
//!
//! - [`place`] / [`place_with`]: robust multi-input placement for any controllable (A, B)
//!   (Tits–Yang, or KNV method 0), reporting the achieved poles and cond(X);
//! - [`place_single_input`]: Ackermann's formula, exact and unique for one input;
//! - the checks shared by both: poles finite, complex poles with their conjugates, and the
//!   comparison of achieved with requested poles.

mod robust;

pub use robust::{PlaceMethod, PlaceOptions, Placement, place, place_with};

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::lti::{controllability_matrix, controllable_dimension, eigenvalues};

/// Checks a requested pole set: every pole finite, and every complex pole (imaginary part
/// non-zero) paired with its conjugate, with equal multiplicity.
///
/// # Errors
/// [`Error::Placement`] naming the offending pole.
pub fn check_poles(poles: &[Complex<f64>]) -> Result<()> {
    for p in poles {
        if !(p.re.is_finite() && p.im.is_finite()) {
            return Err(Error::Placement(format!("pole {p} is not finite")));
        }
    }
    for p in poles.iter().filter(|p| p.im != 0.0) {
        let same = poles.iter().filter(|q| *q == p).count();
        let conj = poles.iter().filter(|q| **q == p.conj()).count();
        if same != conj {
            return Err(Error::Placement(format!(
                "complex pole {p} appears {same} time(s) but its conjugate {} appears {conj} time(s)",
                p.conj()
            )));
        }
    }
    Ok(())
}

/// The coefficients of the monic real polynomial with the given roots, highest power first:
/// `[1, c1, …, cn]` for sⁿ + c1·sⁿ⁻¹ + … + cn. Conjugate pairs make the coefficients real;
/// [`check_poles`] should have been called first.
#[must_use]
pub fn characteristic_polynomial(poles: &[Complex<f64>]) -> Vec<f64> {
    let mut c = vec![Complex::new(1.0, 0.0)];
    for &p in poles {
        let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i] += ci;
            next[i + 1] -= ci * p;
        }
        c = next;
    }
    c.into_iter().map(|z| z.re).collect()
}

/// The largest distance from a requested pole to its achieved partner, relative to
/// max(1, |requested|). Poles are paired greedily, nearest first.
#[must_use]
pub fn pole_mismatch(requested: &[Complex<f64>], achieved: &[Complex<f64>]) -> f64 {
    if requested.len() != achieved.len() {
        return f64::INFINITY;
    }
    let mut used = vec![false; achieved.len()];
    let mut worst: f64 = 0.0;
    for r in requested {
        let best = achieved
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .min_by(|(_, x), (_, y)| (**x - r).norm().total_cmp(&(**y - r).norm()));
        let Some((i, a)) = best else {
            return f64::INFINITY;
        };
        used[i] = true;
        worst = worst.max((a - r).norm() / r.norm().max(1.0));
    }
    worst
}

/// The checks every placement shares once A is n×n and B has n rows: n poles, finite A and
/// B, and a pole set that [`check_poles`] accepts.
fn check_pole_count_and_entries(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[Complex<f64>],
) -> Result<()> {
    let n = a.nrows();
    if poles.len() != n {
        return Err(Error::Shape(format!(
            "{} poles requested for a system of order {n}",
            poles.len()
        )));
    }
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return Err(Error::Placement("A or B has non-finite entries".into()));
    }
    check_poles(poles)
}

/// Refuses an uncontrollable pair, naming the dimension of its controllable subspace (the
/// staircase reduction, [`controllable_dimension`]).
fn check_controllable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<()> {
    let n = a.nrows();
    let r = controllable_dimension(a, b)?;
    if r < n {
        return Err(Error::Placement(format!(
            "(A, B) is not controllable: controllability rank {r} < {n}"
        )));
    }
    Ok(())
}

/// Relative pole error above which a computed gain is refused as inaccurate.
pub const PLACEMENT_RTOL: f64 = 1e-6;

/// Single-input pole placement by Ackermann's formula: K = e_nᵀ·𝒞⁻¹·φ(A), with 𝒞 the
/// controllability matrix and φ the desired characteristic polynomial. The gain is unique.
///
/// Returns the 1×n gain K with eig(A − b·K) = `poles`. The achieved poles are checked against
/// the requested ones (to [`PLACEMENT_RTOL`]), so an ill-conditioned problem is an error rather
/// than a wrong gain.
///
/// # Errors
/// [`Error::Shape`] for a non-square A, a B with other than one column or other than n rows, or
/// a pole count other than n; [`Error::Placement`] for bad poles, an uncontrollable pair (with
/// its controllability rank), or an inaccurate result.
pub fn place_single_input(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[Complex<f64>],
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    if !a.is_square() || b.nrows() != n || b.ncols() != 1 {
        return Err(Error::Shape(format!(
            "single-input placement needs A n×n and B n×1, got A {}×{} and B {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    if n == 0 {
        return Err(Error::Shape(
            "a system of order 0 has no poles to place".into(),
        ));
    }
    check_pole_count_and_entries(a, b, poles)?;
    let ctrb = controllability_matrix(a, b)?;
    check_controllable(a, b)?;
    // w solves 𝒞ᵀ·w = e_n, so wᵀ = e_nᵀ·𝒞⁻¹.
    let mut e_n = DMatrix::zeros(n, 1);
    e_n[(n - 1, 0)] = 1.0;
    let w = ctrb
        .transpose()
        .lu()
        .solve(&e_n)
        .ok_or_else(|| Error::Placement("controllability matrix is singular".into()))?;
    // φ(A) by Horner's scheme.
    let coeffs = characteristic_polynomial(poles);
    let mut phi = DMatrix::<f64>::zeros(n, n);
    for &c in &coeffs {
        phi = &phi * a;
        for i in 0..n {
            phi[(i, i)] += c;
        }
    }
    let k = w.transpose() * phi;
    let achieved = eigenvalues(&(a - b * &k))?;
    let err = pole_mismatch(poles, &achieved);
    if err > PLACEMENT_RTOL {
        return Err(Error::Placement(format!(
            "placed poles are off by {err:e} (relative): the problem is ill-conditioned"
        )));
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn double_integrator_gain_is_the_textbook_one() {
        // ẍ = u with poles −1, −2: s² + 3s + 2, so K = [2, 3].
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let k = place_single_input(&a, &b, &[c(-1.0, 0.0), c(-2.0, 0.0)]).expect("placeable");
        assert!(
            (k[(0, 0)] - 2.0).abs() < 1e-12 && (k[(0, 1)] - 3.0).abs() < 1e-12,
            "{k}"
        );
    }

    #[test]
    fn complex_pair_is_placed() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 2.0, -1.0, 0.5]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let poles = [c(-1.0, 2.0), c(-1.0, -2.0), c(-3.0, 0.0)];
        let k = place_single_input(&a, &b, &poles).expect("placeable");
        let eig = eigenvalues(&(&a - &b * k)).expect("eig");
        assert!(pole_mismatch(&poles, &eig) < 1e-10, "{eig:?}");
    }

    #[test]
    fn refuses_lone_complex_pole_and_uncontrollable_pair() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let err = place_single_input(&a, &b, &[c(-1.0, 1.0), c(-2.0, 0.0)]).unwrap_err();
        assert!(err.to_string().contains("conjugate"), "{err}");
        let b0 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let err = place_single_input(&a, &b0, &[c(-1.0, 0.0), c(-2.0, 0.0)]).unwrap_err();
        assert!(err.to_string().contains("controllability rank 1"), "{err}");
        let err = place_single_input(&a, &b, &[c(-1.0, 0.0)]).unwrap_err();
        assert!(matches!(err, Error::Shape(_)), "{err}");
    }

    #[test]
    fn polynomial_of_conjugate_pair_is_real() {
        // (s + 1 − 2i)(s + 1 + 2i) = s² + 2s + 5.
        let p = characteristic_polynomial(&[c(-1.0, 2.0), c(-1.0, -2.0)]);
        assert_eq!(p, vec![1.0, 2.0, 5.0]);
    }
}
