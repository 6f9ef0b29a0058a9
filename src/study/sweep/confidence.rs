//! How sure a Monte-Carlo answer is: the exact (Clopper–Pearson) interval of a proportion, and
//! the sample count the Chernoff–Hoeffding bound asks for.
//!
//! A robustness claim from random samples is the randomized-algorithms view of robust control
//! (Tempo, Calafiore and Dabbene, *Randomized Algorithms for Analysis and Control of Uncertain
//! Systems*, Springer, 2nd ed. 2013): with k of N independent samples holding, the probability
//! p of holding is estimated by p̂ = k/N.
//!
//! - **Clopper–Pearson** (Clopper and Pearson, Biometrika 26, 1934): the two-sided interval at
//!   confidence 1 − α is [p_L, p_U] with P(X ≥ k | p_L) = α/2 and P(X ≤ k | p_U) = α/2,
//!   X ~ Binomial(N, p); p_L = 0 for k = 0 and p_U = 1 for k = N. Through the beta function:
//!   p_L = B⁻¹(α/2; k, N − k + 1) and p_U = B⁻¹(1 − α/2; k + 1, N − k). It is exact
//!   (conservative): its coverage is at least 1 − α for every p.
//! - **Chernoff–Hoeffding** (Hoeffding, JASA 58, 1963; Tempo et al., Ch. 8): N ≥ ln(2/δ)/(2ε²)
//!   samples make P(|p̂ − p| ≥ ε) ≤ δ whatever p is: with confidence 1 − δ the probability of
//!   holding is within ε of the observed fraction. The count does not depend on the number of
//!   uncertain parameters.

use statrs::function::beta::beta_reg;

use crate::error::{Error, Result};

/// The x in [0, 1] with I_x(a, b) = q, by bisection (I_x, the regularised incomplete beta
/// function, increases in x).
fn beta_quantile(q: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if beta_reg(a, b, mid) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Refuses a confidence level outside (0, 1).
///
/// # Errors
/// [`Error::InvalidInput`] (`--confidence`).
pub fn check_confidence(confidence: f64) -> Result<()> {
    if confidence > 0.0 && confidence < 1.0 {
        Ok(())
    } else {
        Err(Error::input(
            "confidence",
            format!("{confidence:?} must lie strictly between 0 and 1"),
        ))
    }
}

/// The two-sided Clopper–Pearson interval of a proportion: `held` of `runs` at confidence
/// `confidence` (e.g. 0.95).
///
/// # Errors
/// [`Error::InvalidInput`] for `held > runs`, no runs, or a confidence outside (0, 1).
pub fn clopper_pearson(held: usize, runs: usize, confidence: f64) -> Result<(f64, f64)> {
    if runs == 0 || held > runs {
        return Err(Error::input(
            "proportion",
            format!("{held} of {runs} runs has no interval"),
        ));
    }
    check_confidence(confidence)?;
    let alpha = 1.0 - confidence;
    let (k, n) = (held as f64, runs as f64);
    let lo = if held == 0 {
        0.0
    } else {
        beta_quantile(alpha / 2.0, k, n - k + 1.0)
    };
    let hi = if held == runs {
        1.0
    } else {
        beta_quantile(1.0 - alpha / 2.0, k + 1.0, n - k)
    };
    Ok((lo, hi))
}

/// The number of samples the Chernoff–Hoeffding bound asks for: the least N with
/// N ≥ ln(2/δ)/(2ε²).
///
/// # Errors
/// [`Error::InvalidInput`] (`--certify`) unless 0 < ε < 1 and 0 < δ < 1.
pub fn chernoff_samples(epsilon: f64, delta: f64) -> Result<usize> {
    if !(epsilon > 0.0 && epsilon < 1.0 && delta > 0.0 && delta < 1.0) {
        return Err(Error::input(
            "certify",
            format!("EPS = {epsilon:?} and DELTA = {delta:?} must both lie in (0, 1)"),
        ));
    }
    let n = (2.0 / delta).ln() / (2.0 * epsilon * epsilon);
    Ok(n.ceil() as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ends_and_the_bound() {
        assert_eq!(clopper_pearson(0, 10, 0.95).expect("ok").0, 0.0);
        assert_eq!(clopper_pearson(10, 10, 0.95).expect("ok").1, 1.0);
        // All 10 of 10: p_L = (α/2)^(1/N).
        let (lo, _) = clopper_pearson(10, 10, 0.95).expect("ok");
        assert!((lo - 0.025f64.powf(0.1)).abs() < 1e-12, "{lo}");
        assert!(clopper_pearson(3, 2, 0.95).is_err());
        assert!(clopper_pearson(1, 2, 1.0).is_err());
        // ε = 0.05, δ = 0.01: ln(200)/0.005 = 1059.66 → 1060.
        assert_eq!(chernoff_samples(0.05, 0.01).expect("ok"), 1060);
        assert!(chernoff_samples(0.0, 0.1).is_err());
    }
}
