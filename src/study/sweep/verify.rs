//! What a row of a shard must be for a merge to take it: its point and controller where the
//! shard's order puts them, the grid values and Monte-Carlo factors of its point under the
//! recorded seed, and an outcome, fall time, `t_end` and `holds` that agree with each other.

use crate::error::Result;
use crate::study::sweep::spec::{SweepSpec, grid_values};
use crate::study::sweep::table::{SweepColumn, SweepHeader, prefix_cells};

/// The columns of a row that the summary and the checks read.
pub(crate) struct Columns {
    /// Also the number of cells before it: point, grid values, sample and factors.
    pub(crate) controller: usize,
    pub(crate) outcome: usize,
    pub(crate) holds: usize,
    pub(crate) t_end: usize,
    pub(crate) fall_t: usize,
    pub(crate) settling: usize,
    pub(crate) itae: [usize; 3],
}

impl Columns {
    pub(crate) fn of(header: &[String]) -> Self {
        use SweepColumn as C;
        let h = SweepHeader::of(header.to_vec());
        let at = |c: SweepColumn| h.get(c).unwrap_or(0);
        Columns {
            controller: at(C::Controller),
            outcome: at(C::Outcome),
            holds: at(C::Holds),
            t_end: at(C::TEnd),
            fall_t: at(C::FallT),
            settling: at(C::SettlingTime),
            itae: [at(C::ItaeX1), at(C::ItaeX3), at(C::ItaeX5)],
        }
    }
}

/// The cells a row of `point` must begin with: the point, its grid values, its sample and
/// the factors that sample draws (so rows made with another seed do not pass), written as a
/// sweep writes them ([`prefix_cells`]).
pub(crate) fn expected_prefix(spec: &SweepSpec, point: usize) -> Result<Vec<String>> {
    let samples = spec.monte_carlo.map_or(1, |m| m.samples);
    let values = grid_values(spec, point / samples);
    let drawn = match &spec.monte_carlo {
        None => None,
        Some(mc) => {
            let sample = point % samples;
            let (f, kf) = mc.draw(sample, spec.perturb_keys.len())?;
            Some((sample, f, kf))
        }
    };
    let (sample, key_factors) = match &drawn {
        Some((i, f, kf)) => (Some((*i, f)), &kf[..]),
        None => (None, &[][..]),
    };
    Ok(prefix_cells(spec, point, &values, sample, key_factors))
}

/// Why a row of `point` for `controller` cannot be one the sweep made, if it cannot.
pub(crate) fn row_fault(
    rec: &csv::StringRecord,
    cols: &Columns,
    prefix: &[String],
    point: usize,
    controller: &str,
) -> Option<String> {
    let cell = |c: usize| rec.get(c).unwrap_or("");
    if cell(0) != point.to_string() {
        return Some(format!(
            "is of point `{}` where its shard's next row is of point {point}",
            cell(0)
        ));
    }
    if cell(cols.controller) != controller {
        return Some(format!(
            "names controller `{}` where the sweep's next is `{controller}` (its controllers \
             are those of the manifest, each once a point, in order)",
            cell(cols.controller)
        ));
    }
    if let Some(i) = (1..cols.controller).find(|&i| rec.get(i) != prefix.get(i).map(String::as_str))
    {
        return Some(format!(
            "has `{}` in column {} where point {point} of this sweep has `{}` (its grid value, \
             sample or factor under the manifest's seed)",
            cell(i),
            i + 1,
            prefix.get(i).map_or("", String::as_str)
        ));
    }
    let outcome = cell(cols.outcome);
    let completed = outcome == "completed";
    let ended = outcome.starts_with("fell at t = ") || outcome.starts_with("diverged (");
    if !completed && !ended {
        return Some(format!("has the outcome `{outcome}`, which no run has"));
    }
    let holds = match cell(cols.holds) {
        "true" => true,
        "false" => false,
        other => return Some(format!("has holds = `{other}`, not true or false")),
    };
    let number = |c: usize| cell(c).parse::<f64>().ok();
    if number(cols.t_end).is_none() {
        return Some(format!("has t_end = `{}`, not a number", cell(cols.t_end)));
    }
    let fall = cell(cols.fall_t);
    if completed && !fall.is_empty() {
        return Some(format!("is `completed` but has a fall time ({fall})"));
    }
    if ended {
        let Some(t) = fall.parse::<f64>().ok() else {
            return Some(format!("is `{outcome}` without a fall time"));
        };
        if fall != cell(cols.t_end) || !outcome.contains(&format!("at t = {t:.3} s")) {
            return Some(format!(
                "has fall_t = {fall}, but t_end = {} and its outcome says `{outcome}`",
                cell(cols.t_end)
            ));
        }
    }
    let settled = !cell(cols.settling).is_empty();
    if holds != (completed && settled) {
        return Some(format!(
            "has holds = {holds} with outcome `{outcome}` and settling_time `{}` (a run \
             holds when it completes with every output settled)",
            cell(cols.settling)
        ));
    }
    if let Some(&c) = cols.itae.iter().find(|&&c| number(c).is_none()) {
        return Some(format!(
            "has `{}` in column {}, not a number",
            cell(c),
            c + 1
        ));
    }
    None
}
