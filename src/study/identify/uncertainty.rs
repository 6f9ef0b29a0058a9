//! What a fit knows: the residual variance, the covariance of u and the log's information at
//! the optimum, and each key's estimate with its 95 % interval (the module docs of
//! `identify`, "Uncertainty").

use nalgebra::DMatrix;

use super::{Context, Estimate, IDENTIFIABLE_SHRINK, Z95, data_cost};
use crate::error::{Error, Result};

/// The residual variance σ̂² (at least 1), the covariance of u and the log's Fisher
/// information at (u, delay) (see the module docs).
///
/// # Errors
/// [`Error::Numerical`] when the information matrix is singular; as the filter.
pub(super) fn uncertainty(
    ctx: &Context,
    u: &[f64],
    delay: usize,
) -> Result<(f64, DMatrix<f64>, DMatrix<f64>)> {
    let p = u.len();
    let r = ctx.residuals(u, delay)?;
    let n_data = r.len() - p;
    // The whitened innovations' variance, never below 1 (the noise the filter was told of):
    // residuals smaller than the sensors' own noise (a log of zeros) do not make the
    // intervals narrower than the sensors allow.
    let sigma2 = (data_cost(&r, p) / (n_data.saturating_sub(p).max(1)) as f64).max(1.0);
    if p == 0 {
        return Ok((sigma2, DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
    }
    let j = ctx.jacobian(u, delay)?;
    let jd = j.rows(0, n_data);
    let fisher = (jd.transpose() * jd) / sigma2;
    let prior = DMatrix::from_fn(
        p,
        p,
        |a, b| {
            if a == b { ctx.prior(a).powi(-2) } else { 0.0 }
        },
    );
    let cov = (&fisher + prior)
        .try_inverse()
        .ok_or_else(|| Error::Numerical("the fit's information matrix is singular".into()))?;
    Ok((sigma2, cov, fisher))
}

/// Each key's estimate at u with the covariance `cov`: its value, 95 % interval, whether
/// the log shrinks its prior σ tenfold ([`IDENTIFIABLE_SHRINK`]), and how much the logs excite
/// it: the prior σ over the σ the logs alone give (√F_ii·σ_prior, F the information).
pub(super) fn estimates_of(
    ctx: &Context,
    u: &[f64],
    cov: &DMatrix<f64>,
    fisher: &DMatrix<f64>,
) -> Vec<Estimate> {
    (0..u.len())
        .map(|i| {
            let sd = cov[(i, i)].max(0.0).sqrt();
            Estimate {
                key: ctx.keys[i].canonical(),
                initial: ctx.value(i, 0.0),
                value: ctx.value(i, u[i]),
                low: ctx.value(i, u[i] - Z95 * sd),
                high: ctx.value(i, u[i] + Z95 * sd),
                identifiable: sd < IDENTIFIABLE_SHRINK * ctx.prior(i),
                combination: None,
                at_bound: None,
                excitation: fisher[(i, i)].max(0.0).sqrt() * ctx.prior(i),
            }
        })
        .collect()
}
