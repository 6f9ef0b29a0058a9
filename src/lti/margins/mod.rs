//! Stability margins of a single-input single-output loop L, given in state space: the gain
//! margins (the factors on L, below and above 1, at which the closed loop loses stability),
//! the phase margin at the gain crossover, the delay margin and the balanced disk margin.
//!
//! L(s) = c·(sI − a)⁻¹·b + d (continuous) or L(z) = c·(zI − a)⁻¹·b + d at z = e^{jωT}
//! (sampled every T); the loop is closed by negative feedback, u = −y, so the closed loop is
//! a − b·c/(1 + d), and under a gain g, a − g·b·c/(1 + g·d).
//!
//! - **Gain margins.** The closed loop under a gain g can change stability only where
//!   g·L(jω) = −1, that is at the phase crossovers (Im L = 0) with g = −1/Re L > 0. Those
//!   candidates cut (0, ∞) into intervals of constant stability; each interval is tested at
//!   one inner point by the closed loop's eigenvalues. The margins are the ends of the stable
//!   run of intervals around g = 1: `gain_low` (0 when the loop stays stable down to no
//!   feedback) and `gain_high` (`None` when it stays stable for every larger gain).
//! - **Phase margin.** At each gain crossover (|L| = 1), 180° + ∠L, wrapped to (−180°, 180°];
//!   the margin is the one of least magnitude, with its crossover frequency.
//! - **Delay margin.** The least added delay τ > 0 that puts a crossover on −1:
//!   τ = (phase margin in rad, taken in [0, 2π)) / ω over every crossover. For a sampled loop it
//!   is read as a continuous delay e^{−jωτ} at the plant input (exact for whole periods).
//! - **Disk margin** (balanced, skew 0): α = 2 / max_ω |S − T|, S = 1/(1 + L), T = L/(1 + L);
//!   the loop stays stable for every gain and phase change f inside the disk
//!   |(f − 1)/(f + 1)| < α/2, and the disk's gain range is [(2 − α)/(2 + α), (2 + α)/(2 − α)]
//!   with phase ±2·atan(α/2).
//!
//! Crossovers are found on a logarithmic grid of frequencies (where the sign of Im L or of
//! |L| − 1 changes) and refined by bisection; the peak of |S − T| by golden-section search
//! around the grid's largest.

use nalgebra::{Complex, DMatrix, DVector, RowDVector};

use crate::error::{Error, Result};
use crate::lti::analysis::eigenvalues;

/// The time domain of a loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Domain {
    /// Continuous time, s = jω.
    Continuous,
    /// Sampled every `period` seconds, z = e^{jω·period}.
    Sampled {
        /// The sample period T \[s\].
        period: f64,
    },
}

/// A SISO loop transfer L in state space.
#[derive(Debug, Clone, PartialEq)]
pub struct Loop {
    /// n×n.
    pub a: DMatrix<f64>,
    /// n×1.
    pub b: DVector<f64>,
    /// 1×n.
    pub c: RowDVector<f64>,
    /// The direct term.
    pub d: f64,
    /// Continuous or sampled.
    pub domain: Domain,
}

/// The margins of a loop (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// The least factor on L, below 1, down to which the closed loop stays stable (0: any).
    pub gain_low: f64,
    /// The largest factor on L, above 1, up to which it stays stable (`None`: any).
    pub gain_high: Option<f64>,
    /// The phase margin \[deg\] (`None`: |L| never crosses 1).
    pub phase_deg: Option<f64>,
    /// The gain crossover of the phase margin \[rad/s\].
    pub crossover: Option<f64>,
    /// The delay margin \[s\] (`None`: no crossover).
    pub delay: Option<f64>,
    /// The balanced disk margin α.
    pub disk: f64,
    /// The frequency of the disk margin's peak of |S − T| \[rad/s\].
    pub disk_frequency: f64,
    /// The phase crossover of the margin `gain_high` or else `gain_low` \[rad/s\], if any.
    pub phase_crossover: Option<f64>,
}

/// Points of the logarithmic frequency grid per decade.
const PER_DECADE: usize = 400;

impl Loop {
    /// The number of states.
    #[must_use]
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Checks the shapes and that every entry is finite.
    ///
    /// # Errors
    /// [`Error::Shape`] / [`Error::InvalidInput`].
    pub fn validate(&self) -> Result<()> {
        let n = self.a.nrows();
        if self.a.ncols() != n || self.b.nrows() != n || self.c.ncols() != n {
            return Err(Error::Shape(format!(
                "a loop needs a square a and b, c of its size: a {}×{}, b {}, c {}",
                self.a.nrows(),
                self.a.ncols(),
                self.b.nrows(),
                self.c.ncols()
            )));
        }
        let entries = self.a.iter().chain(self.b.iter()).chain(self.c.iter());
        if !entries.chain([&self.d]).all(|v| v.is_finite()) {
            return Err(Error::input(
                "loop",
                "an entry of a, b, c or d is not finite",
            ));
        }
        if let Domain::Sampled { period } = self.domain
            && !(period.is_finite() && period > 0.0)
        {
            return Err(Error::input("period", format!("{period:?} must be > 0")));
        }
        Ok(())
    }

    /// The point of the complex plane at frequency ω: jω or e^{jωT}.
    fn point(&self, w: f64) -> Complex<f64> {
        match self.domain {
            Domain::Continuous => Complex::new(0.0, w),
            Domain::Sampled { period } => Complex::from_polar(1.0, w * period),
        }
    }

    /// L at frequency ω \[rad/s\]; `None` where (pI − a) is singular (a pole on the axis).
    #[must_use]
    pub fn response(&self, w: f64) -> Option<Complex<f64>> {
        Evaluator::new(self).at(w)
    }

    /// Whether the loop closed under gain g (u = −g·y) is stable: eigenvalues in the open
    /// left half-plane, or inside the unit circle.
    ///
    /// # Errors
    /// [`Error::Numerical`] when the eigenvalues cannot be computed, or 1 + g·d = 0.
    pub fn closed_stable(&self, g: f64) -> Result<bool> {
        let den = 1.0 + g * self.d;
        if den == 0.0 {
            return Err(Error::Numerical(format!(
                "the loop under gain {g} has 1 + g·d = 0"
            )));
        }
        let cl = &self.a - (&self.b * &self.c) * (g / den);
        let eig = eigenvalues(&cl)?;
        Ok(match self.domain {
            Domain::Continuous => eig.iter().all(|e| e.re < 0.0),
            Domain::Sampled { .. } => eig.iter().all(|e| e.norm() < 1.0),
        })
    }

    /// The frequency grid: logarithmic, from well below the slowest to well above the fastest
    /// pole (continuous) or up to the Nyquist frequency π/T (sampled).
    fn grid(&self) -> Result<Vec<f64>> {
        let eig = eigenvalues(&self.a)?;
        let scales: Vec<f64> = eig
            .iter()
            .map(|e| match self.domain {
                Domain::Continuous => e.norm(),
                Domain::Sampled { period } => e.ln().norm() / period,
            })
            .filter(|v| v.is_finite() && *v > 1e-12)
            .collect();
        let lo = scales.iter().copied().fold(1.0, f64::min) * 1e-3;
        let hi = match self.domain {
            Domain::Continuous => scales.iter().copied().fold(1.0, f64::max) * 1e3,
            Domain::Sampled { period } => std::f64::consts::PI / period,
        };
        let decades = (hi / lo).log10();
        let count = ((decades * PER_DECADE as f64).ceil() as usize).max(2);
        let mut w: Vec<f64> = (0..=count)
            .map(|i| lo * 10f64.powf(decades * i as f64 / count as f64))
            .collect();
        if let Domain::Sampled { period } = self.domain {
            // The Nyquist frequency itself, where L is real.
            *w.last_mut().expect("two points") = std::f64::consts::PI / period;
        }
        Ok(w)
    }

    /// L on the frequency grid the margins are searched on (logarithmic; up to the Nyquist
    /// frequency for a sampled loop), where it is finite.
    ///
    /// # Errors
    /// [`Error::Numerical`] when the eigenvalues of `a` cannot be computed.
    pub fn frequency_response(&self) -> Result<Vec<(f64, Complex<f64>)>> {
        let l = Evaluator::new(self);
        Ok(self
            .grid()?
            .into_iter()
            .filter_map(|w| l.at(w).map(|v| (w, v)))
            .collect())
    }

    /// The margins of the loop.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] / [`Error::Shape`] as [`Loop::validate`]; [`Error::Numerical`]
    /// when the loop closed as it is (g = 1) is not stable (margins are measured from a
    /// stable loop) or an eigenvalue problem fails.
    pub fn margins(&self) -> Result<Margins> {
        self.validate()?;
        if !self.closed_stable(1.0)? {
            return Err(Error::Numerical(
                "the closed loop is not stable: it has no margins".into(),
            ));
        }
        let pts = self.frequency_response()?;
        let at = Evaluator::new(self);
        // Phase crossovers: Im L changes sign (or is zero at the Nyquist frequency).
        let mut candidates: Vec<(f64, f64)> = Vec::new();
        let mut push_candidate = |w: f64, l: Complex<f64>| {
            let g = -1.0 / l.re;
            if g.is_finite() && g > 0.0 {
                candidates.push((g, w));
            }
        };
        // L is real at ω = 0 (where finite) and, continuous, as ω → ∞ (L → d).
        if let Some(l) = at.at(0.0) {
            push_candidate(0.0, Complex::new(l.re, 0.0));
        }
        if self.domain == Domain::Continuous {
            push_candidate(f64::INFINITY, Complex::new(self.d, 0.0));
        }
        for pair in pts.windows(2) {
            let ((w0, l0), (w1, l1)) = (pair[0], pair[1]);
            if l0.im == 0.0 {
                push_candidate(w0, l0);
            } else if l0.im.signum() != l1.im.signum() && l1.im != 0.0 {
                let w = at.bisect(w0, w1, |l| l.im);
                if let Some(l) = at.at(w) {
                    push_candidate(w, l);
                }
            }
        }
        if let Some(&(w, l)) = pts.last()
            && (l.im == 0.0 || matches!(self.domain, Domain::Sampled { .. }))
        {
            push_candidate(w, Complex::new(l.re, 0.0));
        }
        let (gain_low, gain_high, phase_crossover) = self.gain_margins(&mut candidates)?;
        // Gain crossovers.
        let mut crossings: Vec<(f64, f64)> = Vec::new(); // (ω, phase margin [rad])
        for pair in pts.windows(2) {
            let ((w0, l0), (w1, l1)) = (pair[0], pair[1]);
            let (f0, f1) = (l0.norm() - 1.0, l1.norm() - 1.0);
            if f0 == 0.0 || f0.signum() != f1.signum() {
                let w = if f0 == 0.0 {
                    w0
                } else {
                    at.bisect(w0, w1, |l| l.norm() - 1.0)
                };
                if let Some(l) = at.at(w) {
                    crossings.push((w, wrap_pi(std::f64::consts::PI + l.arg())));
                }
            }
        }
        let worst = crossings
            .iter()
            .copied()
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let delay = crossings
            .iter()
            .map(|&(w, pm)| pm.rem_euclid(std::f64::consts::TAU) / w)
            .min_by(f64::total_cmp);
        // The disk margin: the peak of |S − T| = |1 − L| / |1 + L|.
        let dist = |l: Complex<f64>| (Complex::new(1.0, 0.0) - l).norm() / (l + 1.0).norm();
        let (mut w_peak, mut peak) = pts
            .iter()
            .map(|&(w, l)| (w, dist(l)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .ok_or_else(|| Error::Numerical("no point of the frequency response".into()))?;
        if let Some(i) = pts.iter().position(|p| p.0 == w_peak) {
            let lo = pts[i.saturating_sub(1)].0;
            let hi = pts[(i + 1).min(pts.len() - 1)].0;
            let (w, v) = golden_max(lo, hi, |w| at.at(w).map_or(0.0, dist));
            if v > peak {
                (w_peak, peak) = (w, v);
            }
        }
        Ok(Margins {
            gain_low,
            gain_high,
            phase_deg: worst.map(|(_, pm)| pm.to_degrees()),
            crossover: worst.map(|(w, _)| w),
            delay,
            disk: 2.0 / peak,
            disk_frequency: w_peak,
            phase_crossover,
        })
    }

    /// The ends of the stable run of gains around 1, from the candidate gains (with their
    /// phase crossovers), and the phase crossover of the nearer end.
    fn gain_margins(
        &self,
        candidates: &mut Vec<(f64, f64)>,
    ) -> Result<(f64, Option<f64>, Option<f64>)> {
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        candidates.dedup_by(|a, b| (a.0 - b.0).abs() <= 1e-12 * b.0);
        // Stability between consecutive candidates, at the geometric midpoint.
        let inner = |lo: f64, hi: Option<f64>| match hi {
            Some(hi) if lo > 0.0 => (lo * hi).sqrt(),
            Some(hi) => hi / 2.0,
            None => lo * 2.0,
        };
        let above = candidates.partition_point(|c| c.0 <= 1.0);
        let mut high = None;
        for i in above..candidates.len() {
            let next = candidates.get(i + 1).map(|c| c.0);
            if !self.closed_stable(inner(candidates[i].0, next))? {
                high = Some(candidates[i]);
                break;
            }
        }
        let mut low = None;
        for i in (0..above).rev() {
            let prev = if i == 0 { 0.0 } else { candidates[i - 1].0 };
            if !self.closed_stable(inner(prev, Some(candidates[i].0)))? {
                low = Some(candidates[i]);
                break;
            }
        }
        let crossover = high.or(low).map(|c| c.1);
        Ok((low.map_or(0.0, |c| c.0), high.map(|c| c.0), crossover))
    }
}

/// L(p) = c·(pI − a)⁻¹·b + d evaluated at many points: a = Q·H·Qᵀ reduced once to upper
/// Hessenberg form H (orthogonal, so as well conditioned as a), after which each point is an
/// O(n²) elimination on pI − H instead of an O(n³) LU of pI − a (Laub, 1981).
struct Evaluator<'a> {
    looped: &'a Loop,
    /// H, row-major.
    h: Vec<f64>,
    /// Qᵀ·b.
    b: Vec<f64>,
    /// c·Q.
    c: Vec<f64>,
}

impl<'a> Evaluator<'a> {
    fn new(looped: &'a Loop) -> Self {
        let n = looped.order();
        if n == 0 {
            return Evaluator {
                looped,
                h: Vec::new(),
                b: Vec::new(),
                c: Vec::new(),
            };
        }
        let (q, h) = looped.a.clone().hessenberg().unpack();
        let b = q.transpose() * &looped.b;
        let c = &looped.c * &q;
        Evaluator {
            looped,
            h: (0..n * n).map(|k| h[(k / n, k % n)]).collect(),
            b: b.iter().copied().collect(),
            c: c.iter().copied().collect(),
        }
    }

    /// L at frequency ω; `None` where pI − H is singular or L is not finite.
    fn at(&self, w: f64) -> Option<Complex<f64>> {
        let n = self.b.len();
        let p = self.looped.point(w);
        // m = pI − H (upper Hessenberg), x = Qᵀ·b; eliminate the one subdiagonal entry of
        // each column, the larger of the two rows as the pivot.
        let mut m: Vec<Complex<f64>> = self
            .h
            .iter()
            .enumerate()
            .map(|(k, &v)| {
                let e = Complex::new(-v, 0.0);
                if k / n == k % n { e + p } else { e }
            })
            .collect();
        let mut x: Vec<Complex<f64>> = self.b.iter().map(|&v| Complex::new(v, 0.0)).collect();
        for k in 0..n.saturating_sub(1) {
            let (top, below) = (k * n, (k + 1) * n);
            if m[below + k].norm_sqr() > m[top + k].norm_sqr() {
                for j in k..n {
                    m.swap(top + j, below + j);
                }
                x.swap(k, k + 1);
            }
            let pivot = m[top + k];
            if pivot == Complex::new(0.0, 0.0) {
                return None;
            }
            let f = m[below + k] / pivot;
            if f != Complex::new(0.0, 0.0) {
                for j in k + 1..n {
                    let v = m[top + j];
                    m[below + j] -= f * v;
                }
                let v = x[k];
                x[k + 1] -= f * v;
            }
        }
        for k in (0..n).rev() {
            let mut v = x[k];
            for j in k + 1..n {
                v -= m[k * n + j] * x[j];
            }
            let pivot = m[k * n + k];
            if pivot == Complex::new(0.0, 0.0) {
                return None;
            }
            x[k] = v / pivot;
        }
        let l = (0..n).fold(Complex::new(self.looped.d, 0.0), |acc, i| {
            acc + x[i] * self.c[i]
        });
        (l.re.is_finite() && l.im.is_finite()).then_some(l)
    }

    /// The frequency in [w0, w1] where `f(L)` changes sign, by bisection in log ω.
    fn bisect(&self, w0: f64, w1: f64, f: impl Fn(Complex<f64>) -> f64) -> f64 {
        let (mut lo, mut hi) = (w0, w1);
        let sign_lo = self.at(lo).map_or(0.0, &f).signum();
        for _ in 0..60 {
            let mid = (lo * hi).sqrt();
            match self.at(mid) {
                Some(l) if f(l).signum() == sign_lo => lo = mid,
                _ => hi = mid,
            }
        }
        (lo * hi).sqrt()
    }
}

/// An angle wrapped to (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// The maximum of `f` on [lo, hi] by golden-section search: (argmax, max).
fn golden_max(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..80 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc > fd { (c, fc) } else { (d, fd) }
}

/// The gain factor `g` in dB.
#[must_use]
pub fn db(g: f64) -> f64 {
    20.0 * g.log10()
}

#[cfg(test)]
mod tests;
