//! The terms of the TWIP's observer that are exactly zero, which the lanes skip where every
//! lane has them, and the checks of finiteness that guard that shortcut.

use crate::lti::pack::{Mask, Pack};
use crate::sim::kernel::{self, Q_LANE};

use super::Packs;

/// The terms of the observer's rows of N (rows 2..5: q̂' = Lq·y + Aq·q̂) that can be non-zero
/// for the TWIP with real observer poles, as (column j of (y, q̂), row). The derivatives of
/// y = (x1, x3, x5) are the unmeasured states and the linearised accelerations do not depend
/// on the rates, so the observer's direct design (`TwipObserver`, Eqs. 53–65) has L1 = −Λ,
/// Λ the poles on the diagonal: Aq = Λ, and Lq = C1·A·F − Λ² adds to its diagonal only the
/// pitch's gravity terms, in the rows of x2 and x4. Complex poles (a 2×2 block of Λ) or
/// another plant take the full rows.
pub(super) const OBSERVER_TERMS: [(usize, usize); 7] =
    [(0, 2), (1, 2), (3, 2), (1, 3), (4, 3), (2, 4), (5, 4)];

/// Whether the observer's rows of `n` are zero outside [`OBSERVER_TERMS`].
pub(super) fn has_twip_observer_zeros(n: &[[f64; kernel::ROWS]; 6]) -> bool {
    (0..6).all(|j| (2..5).all(|r| OBSERVER_TERMS.contains(&(j, r)) || n[j][r] == 0.0))
}

/// (y, q̂) of W in every lane: what the stage's product and the estimate read.
#[inline(always)]
pub(super) fn y_and_qhat(w: &Packs) -> [Pack; 6] {
    [w[0], w[2], w[4], w[Q_LANE], w[Q_LANE + 1], w[Q_LANE + 2]]
}

/// Whether every value is finite in every lane, by their sum: finite when they all are but for
/// an overflow, which only sends the caller down its full path.
#[inline(always)]
pub(super) fn sum_is_finite(v: &[Pack; 6]) -> bool {
    (v[0] + v[1] + v[2] + v[3] + v[4] + v[5]).is_finite().all()
}

/// The lanes whose states are all finite.
#[cold]
#[inline(never)]
pub(super) fn all_finite(w: &Packs) -> Mask {
    w.iter().fold(Mask::splat(true), |m, s| m & s.is_finite())
}

/// Whether the rows of the rates (x2, x4, x6) of x̂ = [Fy F1]·(y, q̂) are zero but for their
/// own output and q̂ (column j and 3 + j of row 2j + 1): x̂ = q̂ + L1·y with L1 diagonal, as the
/// real observer poles that give [`OBSERVER_TERMS`] make it.
pub(super) fn has_twip_estimator_zeros(e: &[[f64; 6]; 6]) -> bool {
    (0..3).all(|j| (0..6).all(|col| col == j || col == 3 + j || e[col][2 * j + 1] == 0.0))
}

/// The name of lane `l`'s first state that is not finite, as `kernel::first_non_finite`.
pub(super) fn first_non_finite(w: &Packs, l: usize) -> &'static str {
    let mut lanes = [0.0; kernel::LANES];
    for (dst, s) in lanes.iter_mut().zip(w) {
        *dst = s[l];
    }
    kernel::first_non_finite(&lanes).unwrap_or("state")
}

#[cfg(test)]
mod tests {
    use nalgebra::Complex;

    use super::*;
    use crate::control::design::{Design, DesignSpec};
    use crate::plant::params::Params;
    use crate::sim::closed_loop::ObserverInput;
    use crate::sim::kernel::Kernel;

    /// Whether the loop of `spec` has the TWIP's zeros in its observer rows and in its
    /// estimate (the two must agree: they come from the same L1).
    fn observer_rows_sparse(spec: DesignSpec) -> bool {
        let d = Design::new(spec).expect("design");
        let k = Kernel::new(&d.observer, &d.ismc, ObserverInput::Applied);
        let (rows, estimate) = (
            has_twip_observer_zeros(&k.m.n),
            has_twip_estimator_zeros(&k.m.estimator),
        );
        assert_eq!(rows, estimate, "the two patterns come from the same L1");
        rows
    }

    #[test]
    fn real_observer_poles_give_the_zero_terms_a_complex_pair_does_not() {
        // The lanes skip the observer's zero terms only where every lane has them; the
        // paper's design must, or the lanes lose a tenth of their speed unseen.
        let real = |p: [f64; 3]| p.map(|v| Complex::new(v, 0.0)).to_vec();
        assert!(observer_rows_sparse(DesignSpec::default()));
        assert!(observer_rows_sparse(DesignSpec {
            observer_poles: real([-5.0, -9.0, -30.0]),
            params: Params {
                m_b: 30.0,
                l: 0.3,
                ..Params::default()
            },
            ..DesignSpec::default()
        }));
        assert!(!observer_rows_sparse(DesignSpec {
            observer_poles: vec![
                Complex::new(-18.0, 3.0),
                Complex::new(-18.0, -3.0),
                Complex::new(-16.0, 0.0)
            ],
            ..DesignSpec::default()
        }));
    }
}
