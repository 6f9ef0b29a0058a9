//! The searched designs: the unit box the swarm moves in, the design values a point of it
//! stands for (the columns of the trade-off front), and the scenario TOML of those values.
//!
//! A design's values, in order, for `state_feedback`, `ismc` and `ismc_antiwindup`:
//!
//! - `pole1_re, pole1_im, pole2_re, pole2_im`: the balance (sum) channel's two conjugate pairs
//!   of closed-loop poles of A − B·K, σ·(−1 ± j·r) with σ in [0.5, 25] rad/s, r in [0.02, 1];
//!   `yaw_re, yaw_im`: the yaw channel's pair, the same ranges (decoupled placement,
//!   docs/reproduction.md §2);
//! - `observer1, observer2, observer3`: the observer poles of the x2, x4 and x6 estimates
//!   (Aq = −L1 is diagonal for this plant, so pole i sets the bandwidth of velocity i alone),
//!   each in [−ω_i, −3] rad/s with ω_i from [`observer_bounds`];
//! - `mu, k, delta` for the ISMC family: μ in [0.1, 20], k in [0.1, 30], δ in [0.005, 1].
//!
//! For `lqr`, `q1`…`q6` (the diagonal of Q, each in [10⁻³, 10³]) and `r` (R = r·I, in
//! [10⁻², 10²]) take the place of the poles, and the observer poles follow them. Rates and
//! gains are mapped logarithmically from the unit box.

use crate::control::ismc::ControllerKind;
use crate::study::scenario::Scenario;

/// The observer poles' range before the sensors bound it \[rad/s\]: −60 … −3.
pub const OBSERVER_RANGE: (f64, f64) = (3.0, 60.0);

/// The share of the torque limit that the sensor's noise may put on a wheel through one
/// velocity estimate ([`observer_bounds`]).
pub const SENSOR_TORQUE_SHARE: f64 = 0.1;

/// Whether `kind` has the ISMC's μ, k and δ.
fn is_ismc(kind: ControllerKind) -> bool {
    matches!(kind, ControllerKind::Ismc | ControllerKind::IsmcAntiwindup)
}

/// The fastest observer pole each velocity estimate may have, from the scenario's `[sensor]`
/// \[rad/s\].
///
/// The rule: velocity i (x2, x4, x6) is estimated from reading i (x1, x3, x5) by a filter of
/// bandwidth ω_i whose gain above ω_i is ω_i, so a reading's noise of standard deviation
/// σ_i = √(noise_i² + quantum_i²/12) per tick reaches the estimate as about ω_i·σ_i, and the
/// wheel's torque as |K_i|·ω_i·σ_i, with K_i the untuned design's largest gain on that
/// velocity (its LQR gain for `lqr`). The bound is the ω_i at which that torque noise is
/// [`SENSOR_TORQUE_SHARE`] of the command's limit (the stall torque when a torque kind has no
/// limit; with a DC motor the supply, with a speed loop the speed limit):
/// ω_i = 0.1·u_max / (|K_i|·σ_i), at most 60 rad/s. A reading without noise or quanta, a
/// velocity without gain, or motors without a limit bound nothing: 60 rad/s.
#[must_use]
pub fn observer_bounds(base: &Scenario, kind: ControllerKind) -> [f64; 3] {
    let hi = OBSERVER_RANGE.1;
    let Some(hw) = base.hardware else {
        return [hi; 3];
    };
    let Some(u_max) = hw.actuator.command_bound() else {
        return [hi; 3];
    };
    let gain = |row: usize, col: usize| -> f64 {
        match (kind, &base.design.lqr) {
            (ControllerKind::Lqr, Some(l)) => l.k.get((row, col)).copied().unwrap_or(0.0),
            _ => base.design.feedback.k[(row, col)],
        }
    };
    let s = &hw.sensor;
    std::array::from_fn(|i| {
        let sigma = (s.noise[i].powi(2) + s.quantum[i].powi(2) / 12.0).sqrt();
        let k = gain(0, 2 * i + 1).abs().max(gain(1, 2 * i + 1).abs());
        let bound = SENSOR_TORQUE_SHARE * u_max / (k * sigma);
        if bound.is_finite() && bound > 0.0 {
            bound.min(hi)
        } else {
            hi
        }
    })
}

/// The box the swarm searches for one controller: the unit cube's coordinates and what they
/// stand for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Family {
    /// The controller.
    pub kind: ControllerKind,
    /// Each observer pole's rate range \[rad/s\] (lowest, fastest).
    pub observer: [(f64, f64); 3],
}

/// u in [0, 1] onto [lo, hi], logarithmically.
fn log_range(u: f64, lo: f64, hi: f64) -> f64 {
    lo * (hi / lo).powf(u.clamp(0.0, 1.0))
}

impl Family {
    /// The family of `kind` in `base`: the observer poles bounded by the sensors.
    #[must_use]
    pub fn new(base: &Scenario, kind: ControllerKind) -> Self {
        let bounds = observer_bounds(base, kind);
        Family {
            kind,
            observer: bounds.map(|b| (OBSERVER_RANGE.0.min(b), b)),
        }
    }

    /// The columns of a design's values (see the module docs), in order.
    #[must_use]
    pub fn columns(kind: ControllerKind) -> Vec<&'static str> {
        let mut c: Vec<&'static str> = if kind == ControllerKind::Lqr {
            vec!["q1", "q2", "q3", "q4", "q5", "q6", "r"]
        } else {
            vec![
                "pole1_re", "pole1_im", "pole2_re", "pole2_im", "yaw_re", "yaw_im",
            ]
        };
        c.extend(["observer1", "observer2", "observer3"]);
        if is_ismc(kind) {
            c.extend(["mu", "k", "delta"]);
        }
        c
    }

    /// The number of coordinates of the unit box.
    #[must_use]
    pub fn dimension(&self) -> usize {
        Self::columns(self.kind).len()
    }

    /// The design values of unit point `u` (missing coordinates at the box's middle).
    #[must_use]
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        let mut i = 0;
        let mut next = || {
            let v = u.get(i).copied().unwrap_or(0.5);
            i += 1;
            v
        };
        let mut out = Vec::with_capacity(self.dimension());
        if self.kind == ControllerKind::Lqr {
            for _ in 0..6 {
                out.push(log_range(next(), 1e-3, 1e3));
            }
            out.push(log_range(next(), 1e-2, 1e2));
        } else {
            for _ in 0..3 {
                let sigma = log_range(next(), 0.5, 25.0);
                let r = log_range(next(), 0.02, 1.0);
                out.extend([-sigma, sigma * r]);
            }
        }
        for (lo, hi) in self.observer {
            out.push(-log_range(next(), lo, hi));
        }
        if is_ismc(self.kind) {
            out.push(log_range(next(), 0.1, 20.0));
            out.push(log_range(next(), 0.1, 30.0));
            out.push(log_range(next(), 0.005, 1.0));
        }
        out
    }
}

/// The scenario's TOML with the design `values` (in [`Family::columns`] order) for `kind`:
/// `[design]` (and `[lqr]`) replaced, and `controllers = [kind]` (the file's one design).
#[must_use]
pub fn apply(base: &toml::Table, kind: ControllerKind, values: &[f64]) -> toml::Table {
    use toml::Value;
    let v = |i: usize| Value::Float(values.get(i).copied().unwrap_or(f64::NAN));
    let pair = |i: usize| -> [Value; 2] {
        let (re, im) = (values.get(i).copied(), values.get(i + 1).copied());
        let (re, im) = (re.unwrap_or(f64::NAN), im.unwrap_or(f64::NAN));
        [
            Value::Array(vec![Value::Float(re), Value::Float(im)]),
            Value::Array(vec![Value::Float(re), Value::Float(-im)]),
        ]
    };
    let mut t = base.clone();
    t.insert(
        "controllers".into(),
        Value::Array(vec![Value::String(kind.name().into())]),
    );
    let mut design = match t.remove("design") {
        Some(Value::Table(d)) => d,
        _ => toml::Table::new(),
    };
    let observer_at = if kind == ControllerKind::Lqr {
        let mut lqr = toml::Table::new();
        lqr.insert("q".into(), Value::Array((0..6).map(v).collect()));
        lqr.insert("r".into(), Value::Array(vec![v(6), v(6)]));
        t.insert("lqr".into(), Value::Table(lqr));
        7
    } else {
        let poles: Vec<Value> = [0, 2, 4].into_iter().flat_map(pair).collect();
        design.insert("poles".into(), Value::Array(poles));
        design.insert("yaw_poles".into(), Value::Array(pair(4).to_vec()));
        design.insert("placement".into(), Value::String("decoupled".into()));
        design.remove("gain");
        6
    };
    design.insert(
        "observer_poles".into(),
        Value::Array((observer_at..observer_at + 3).map(v).collect()),
    );
    if is_ismc(kind) {
        for (i, key) in ["mu", "k", "delta"].into_iter().enumerate() {
            design.insert(key.into(), v(observer_at + 3 + i));
        }
    }
    t.insert("design".into(), Value::Table(design));
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_values_have_one_entry_per_column_for_every_family() {
        for kind in [
            ControllerKind::StateFeedback,
            ControllerKind::Lqr,
            ControllerKind::Ismc,
            ControllerKind::IsmcAntiwindup,
        ] {
            let f = Family {
                kind,
                observer: [(3.0, 60.0); 3],
            };
            let n = Family::columns(kind).len();
            assert_eq!(f.values(&vec![0.3; n]).len(), n, "{}", kind.name());
        }
    }

    #[test]
    fn the_observer_poles_lie_in_their_own_ranges() {
        let f = Family {
            kind: ControllerKind::IsmcAntiwindup,
            observer: [(3.0, 60.0), (3.0, 35.0), (2.0, 2.0)],
        };
        let lo = f.values(&[0.0; 12]);
        let hi = f.values(&[1.0; 12]);
        assert_eq!(&lo[6..9], &[-3.0, -3.0, -2.0]);
        assert!((hi[6] + 60.0).abs() < 1e-12 && (hi[7] + 35.0).abs() < 1e-12);
        assert_eq!(hi[8], -2.0);
    }
}
