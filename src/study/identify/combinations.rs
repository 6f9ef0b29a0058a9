//! What a log does not determine: for each such parameter, the combination of the free
//! parameters it does determine (the module docs of `identify` say how).

use nalgebra::{DMatrix, SymmetricEigen};

use super::*;

/// Two parameters trade off when the log's information on them is correlated at least this
/// much (|F_jk| ≥ 0.9·√(F_jj·F_kk)).
pub(super) const TRADE_OFF: f64 = 0.9;

/// For each parameter the log does not determine, the combination of the free parameters it
/// does: the best-determined direction of the log's information restricted to the parameters
/// that trade off with it ([`TRADE_OFF`]; see the module docs).
pub(super) fn name_combinations(
    ctx: &Context,
    u: &[f64],
    fisher: &DMatrix<f64>,
    cov: &DMatrix<f64>,
    estimates: &mut [Estimate],
) {
    let p = u.len();
    // The parameters the log sees almost only together with j, j first.
    let trading = |j: usize| -> Vec<usize> {
        let mut support = vec![j];
        for k in (0..p).filter(|&k| k != j) {
            let scale = (fisher[(j, j)] * fisher[(k, k)]).sqrt();
            if scale > 0.0 && fisher[(j, k)].abs() >= TRADE_OFF * scale {
                support.push(k);
            }
        }
        support
    };
    // A parameter that trades off with one the log does not determine is not determined
    // alone either, whatever its interval (which then leans on the other's prior).
    let unseen: Vec<usize> = (0..p).filter(|&j| !estimates[j].identifiable).collect();
    for j in unseen {
        for k in trading(j) {
            estimates[k].identifiable = false;
        }
    }
    for (j, estimate) in estimates.iter_mut().enumerate().take(p) {
        if estimate.identifiable {
            continue;
        }
        let mut support = trading(j);
        support.sort_unstable();
        if support.len() < 2 {
            continue;
        }
        let sub = DMatrix::from_fn(support.len(), support.len(), |a, b| {
            fisher[(support[a], support[b])]
        });
        let e = SymmetricEigen::new(sub);
        let Some(top) =
            (0..support.len()).max_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]))
        else {
            continue;
        };
        if e.eigenvalues[top] < IDENTIFIABLE_SHRINK.powi(-2) {
            continue;
        }
        let v = e.eigenvectors.column(top);
        let lead = v.iamax();
        // d(combination) = Σ c_k dθ_k, with dθ_k = slope_k du_k: c_k = v_k / slope_k.
        let c: Vec<f64> = (0..support.len())
            .map(|a| v[a] / ctx.slope(support[a], u[support[a]]))
            .collect();
        let norm = c[lead];
        let c: Vec<f64> = c.iter().map(|x| x / norm).collect();
        let value: f64 = (0..support.len())
            .map(|a| c[a] * ctx.value(support[a], u[support[a]]))
            .sum();
        let var: f64 = (0..support.len())
            .flat_map(|a| (0..support.len()).map(move |b| (a, b)))
            .map(|(a, b)| {
                let (ka, kb) = (support[a], support[b]);
                c[a] * c[b] * ctx.slope(ka, u[ka]) * ctx.slope(kb, u[kb]) * cov[(ka, kb)]
            })
            .sum();
        let sd = var.max(0.0).sqrt();
        let terms: Vec<(String, f64)> = support
            .iter()
            .zip(&c)
            .map(|(&k, &ck)| (report::short_name(ctx.keys[k]), ck))
            .collect();
        estimate.combination = Some(Combination {
            terms,
            value,
            low: value - Z95 * sd,
            high: value + Z95 * sd,
        });
    }
}
