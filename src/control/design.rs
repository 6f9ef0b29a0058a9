//! The TWIP's state-feedback gain K of Eq. (45), u_c = −K·x, with eig(A − B·K) = the poles.
//!
//! A two-input gain for six poles is not unique. [`GainMethod::Decoupled`] (the default,
//! docs/reproduction.md §2) uses the plant's structure: at the upright equilibrium the linear model
//! splits into a "sum" channel (x1..x4 driven by T_L + T_R) and a "difference" channel (x5, x6
//! driven by T_L − T_R). Each is single-input, so the gain of each is unique, and
//! K = ½·[[k_s, k_d], [k_s, −k_d]]. [`GainMethod::Explicit`] takes a gain computed elsewhere
//! (docs/reproduction.md §2b).

use nalgebra::{Complex, DMatrix, Matrix2, Matrix2x6, Matrix6};

use crate::control::ismc::{ControllerKind, Ismc, IsmcTuning};
use crate::control::observer::{ObserverGain, ReducedOrderObserver, TwipObserver};
use crate::error::{Error, Result};
use crate::lti::eigenvalues;
use crate::lti::lqr::Lqr;
use crate::lti::place::{check_poles, place_single_input, pole_mismatch};
use crate::plant::drive::Drive;
use crate::plant::linearize::{LinearTwip, for_design};
use crate::plant::model::{B4Sign, Twip, X1, X5};
use crate::plant::params::Params;

/// How the state-feedback gain is obtained.
#[derive(Debug, Clone, PartialEq)]
pub enum GainMethod {
    /// Decoupled placement: `yaw_poles` (two of the poles) go to the yaw channel (x5, x6), the
    /// other four to the sum channel (x1..x4). docs/reproduction.md §2.
    Decoupled {
        /// The two poles given to the yaw channel.
        yaw_poles: [Complex<f64>; 2],
    },
    /// Robust MIMO placement of all six poles on the coupled plant (Tits–Yang, as SciPy's
    /// `place_poles` and python-control's `place`), see [`crate::lti::place::place`].
    Robust,
    /// A gain given explicitly, e.g. pasted from MATLAB. Refused when A − B·K is unstable,
    /// unless `allow_unstable`.
    Explicit {
        /// The gain K (2×6), u = −K·x.
        gain: Matrix2x6<f64>,
        /// Accept a gain whose closed loop has an eigenvalue with a non-negative real part.
        allow_unstable: bool,
    },
}

/// A state-feedback gain with the closed-loop poles it achieves on the linear model.
#[derive(Debug, Clone, PartialEq)]
pub struct StateFeedback {
    /// K (2×6), u = −K·x.
    pub k: Matrix2x6<f64>,
    /// eig(A − B·K), sorted.
    pub achieved: Vec<Complex<f64>>,
}

fn contains_all(haystack: &[Complex<f64>], needles: &[Complex<f64>]) -> Option<Vec<Complex<f64>>> {
    let mut rest = haystack.to_vec();
    for n in needles {
        let i = rest.iter().position(|p| p == n)?;
        rest.remove(i);
    }
    Some(rest)
}

/// A pole as `re` or `re±imi`.
fn fmt_pole(p: Complex<f64>) -> String {
    if p.im == 0.0 {
        format!("{:?}", p.re)
    } else {
        format!("{:?}{:+?}i", p.re, p.im)
    }
}

/// The state-feedback gain for the linearised TWIP.
///
/// For [`GainMethod::Decoupled`], `poles` holds all six poles and must contain the two yaw
/// poles; for [`GainMethod::Explicit`], `poles` is ignored and the achieved poles are reported.
///
/// # Errors
/// [`Error::Placement`] for a pole set that cannot be placed (wrong count, yaw poles not among
/// the poles, complex poles without conjugates, a linear model that does not decouple), and for
/// an explicit gain that is not finite or, unless allowed, not stabilising.
pub fn state_feedback(
    linear: &LinearTwip,
    poles: &[Complex<f64>],
    method: &GainMethod,
) -> Result<StateFeedback> {
    let k = match method {
        GainMethod::Decoupled { yaw_poles } => decoupled_gain(linear, poles, yaw_poles)?,
        GainMethod::Robust => robust_gain(linear, poles)?,
        GainMethod::Explicit { gain, .. } => {
            if !gain.iter().all(|v| v.is_finite()) {
                return Err(Error::Placement(
                    "the explicit gain has non-finite entries".into(),
                ));
            }
            *gain
        }
    };
    let achieved = closed_loop_poles(linear, &k)?;
    if let GainMethod::Explicit {
        allow_unstable: false,
        ..
    } = method
        && let Some(p) = achieved.iter().find(|p| p.re >= 0.0)
    {
        return Err(Error::Placement(format!(
            "the explicit gain leaves A − B·K unstable (eigenvalue {:.6}{:+.6}i); \
             set allow_unstable = true to run it anyway",
            p.re, p.im
        )));
    }
    Ok(StateFeedback { k, achieved })
}

/// eig(A − B·K), sorted.
///
/// # Errors
/// As [`eigenvalues`].
pub fn closed_loop_poles(linear: &LinearTwip, k: &Matrix2x6<f64>) -> Result<Vec<Complex<f64>>> {
    let acl = linear.a - linear.b * k;
    eigenvalues(&DMatrix::from_column_slice(6, 6, acl.as_slice()))
}

fn robust_gain(linear: &LinearTwip, poles: &[Complex<f64>]) -> Result<Matrix2x6<f64>> {
    let placed = crate::lti::place::place(&linear.a_dyn(), &linear.b_dyn(), poles)?;
    if placed.pole_error > crate::lti::place::PLACEMENT_RTOL {
        return Err(Error::Placement(format!(
            "robust placement misses the poles by {:e} (relative; cond(X) = {:.3e})",
            placed.pole_error, placed.cond_x
        )));
    }
    Ok(Matrix2x6::from_iterator(placed.gain.iter().copied()))
}

fn decoupled_gain(
    linear: &LinearTwip,
    poles: &[Complex<f64>],
    yaw_poles: &[Complex<f64>; 2],
) -> Result<Matrix2x6<f64>> {
    if poles.len() != 6 {
        return Err(Error::Placement(format!(
            "6 poles needed, {} given",
            poles.len()
        )));
    }
    check_poles(poles)?;
    check_poles(yaw_poles)?;
    let sum_poles = contains_all(poles, yaw_poles).ok_or_else(|| {
        Error::Placement(format!(
            "the yaw poles {} and {} are not both among the poles",
            yaw_poles[0], yaw_poles[1]
        ))
    })?;
    // u = T·(v, w) with v = T_L + T_R, w = T_L − T_R, T = ½[[1, 1], [1, −1]].
    let bv = (linear.b.column(0) + linear.b.column(1)) * 0.5;
    let bw = (linear.b.column(0) - linear.b.column(1)) * 0.5;
    let a = &linear.a;
    let coupling = a.view((X1, X5), (4, 2)).amax()
        + a.view((X5, X1), (2, 4)).amax()
        + bv.rows(X5, 2).amax()
        + bw.rows(X1, 4).amax();
    if coupling > 1e-12 * a.amax().max(1.0) {
        return Err(Error::Placement(
            "the linear model does not split into sum and yaw channels; use another placement"
                .into(),
        ));
    }
    let a_s = DMatrix::from_iterator(4, 4, a.view((X1, X1), (4, 4)).iter().copied());
    let b_s = DMatrix::from_iterator(4, 1, bv.rows(X1, 4).iter().copied());
    let a_d = DMatrix::from_iterator(2, 2, a.view((X5, X5), (2, 2)).iter().copied());
    let b_d = DMatrix::from_iterator(2, 1, bw.rows(X5, 2).iter().copied());
    let k_s = place_single_input(&a_s, &b_s, &sum_poles)
        .map_err(|e| Error::Placement(format!("sum channel: {e}")))?;
    let k_d = place_single_input(&a_d, &b_d, yaw_poles)
        .map_err(|e| Error::Placement(format!("yaw channel: {e}")))?;
    // v = −k_s·x_s, w = −k_d·x_d; T_L = (v + w)/2, T_R = (v − w)/2.
    let mut k = Matrix2x6::zeros();
    for j in 0..4 {
        k[(0, X1 + j)] = 0.5 * k_s[(0, j)];
        k[(1, X1 + j)] = 0.5 * k_s[(0, j)];
    }
    for j in 0..2 {
        k[(0, X5 + j)] = 0.5 * k_d[(0, j)];
        k[(1, X5 + j)] = -0.5 * k_d[(0, j)];
    }
    let achieved = closed_loop_poles(linear, &k)?;
    let err = pole_mismatch(poles, &achieved);
    if err > crate::lti::place::PLACEMENT_RTOL {
        return Err(Error::Placement(format!(
            "decoupled gain misses the poles by {err:e} (relative)"
        )));
    }
    Ok(k)
}

/// Everything the design needs: the nominal model, the poles and the ISMC tuning.
///
/// `Default` is the paper's design under docs/reproduction.md: Table 1, physical b4 sign, poles
/// (−6, −4.5, −3 ± 0.5i, −1.5 ± 0.25i) placed decoupled with −3 ± 0.5i on yaw, observer poles
/// (−20, −18, −16), μ = 2, k = 3, δ = 0.1, boundary layer.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// The nominal parameters the design is computed for.
    pub params: Params,
    /// The sign convention of b4 (Eq. 11), for the model and its linearisation.
    pub b4_sign: B4Sign,
    /// The six closed-loop poles of A − B·K.
    pub poles: Vec<Complex<f64>>,
    /// How K is obtained.
    pub method: GainMethod,
    /// The three poles of the reduced-order observer.
    pub observer_poles: Vec<Complex<f64>>,
    /// How the observer gain L1 is computed.
    pub observer_gain: ObserverGain,
    /// μ, k, δ and the switching function.
    pub tuning: IsmcTuning,
    /// The LQR weights (Q 6×6, R 2×2) for [`ControllerKind::Lqr`]; `None` computes no LQR.
    pub lqr: Option<(Matrix6<f64>, Matrix2<f64>)>,
    /// Accept requested poles (controller or observer) with Re ≥ 0, which make the loop
    /// unstable by design. Off by default: such a pole is refused, naming it.
    pub allow_unstable: bool,
    /// The actuator the law commands: with a DC motor or a speed loop, the linear model's A
    /// holds the back-EMF or the loop and the frictions, B is in the command's unit, and so
    /// are K, μ, k and the law's output ([`crate::plant::linearize::at_command`]; the
    /// Coulomb friction is left out, as a disturbance). [`Drive::PLAIN`] for the paper's.
    pub drive: Drive,
}

/// The paper's controller poles (Section 5).
#[must_use]
pub fn paper_poles() -> Vec<Complex<f64>> {
    vec![
        Complex::new(-6.0, 0.0),
        Complex::new(-4.5, 0.0),
        Complex::new(-3.0, 0.5),
        Complex::new(-3.0, -0.5),
        Complex::new(-1.5, 0.25),
        Complex::new(-1.5, -0.25),
    ]
}

/// The paper's yaw-channel poles under the decoupled placement (docs/reproduction.md §2).
#[must_use]
pub fn paper_yaw_poles() -> [Complex<f64>; 2] {
    [Complex::new(-3.0, 0.5), Complex::new(-3.0, -0.5)]
}

/// The paper's observer poles (Section 5).
#[must_use]
pub fn paper_observer_poles() -> Vec<Complex<f64>> {
    vec![
        Complex::new(-20.0, 0.0),
        Complex::new(-18.0, 0.0),
        Complex::new(-16.0, 0.0),
    ]
}

impl Default for DesignSpec {
    fn default() -> Self {
        DesignSpec {
            params: Params::default(),
            b4_sign: B4Sign::Physical,
            poles: paper_poles(),
            method: GainMethod::Decoupled {
                yaw_poles: paper_yaw_poles(),
            },
            observer_poles: paper_observer_poles(),
            observer_gain: ObserverGain::Auto,
            tuning: IsmcTuning::default(),
            lqr: None,
            allow_unstable: false,
            drive: Drive::PLAIN,
        }
    }
}

/// A computed design: the linear model, K, the observer and G.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// What it was computed from.
    pub spec: DesignSpec,
    /// The nominal plant.
    pub twip: Twip,
    /// The linearisation at the upright equilibrium.
    pub linear: LinearTwip,
    /// K and eig(A − B·K).
    pub feedback: StateFeedback,
    /// The observer in fixed sizes (for the loop).
    pub observer: TwipObserver,
    /// The observer's full design (F, F1, L1, Aq, Bq, Lq and the achieved poles).
    pub observer_design: ReducedOrderObserver,
    /// The ISMC for this design (its `kind` is [`ControllerKind::Ismc`]).
    pub ismc: Ismc,
    /// The LQR solution for the spec's weights, if it has any.
    pub lqr: Option<Lqr>,
}

impl Design {
    /// Computes the design: linearise, place K, design the observer, build the ISMC.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`poles` or `observer_poles`) for a requested pole with Re ≥ 0
    /// unless `allow_unstable`; any error of [`Twip::new`], [`state_feedback`], [`TwipObserver::design`] or
    /// [`Ismc::new`].
    pub fn new(spec: DesignSpec) -> Result<Self> {
        if !spec.allow_unstable {
            for (what, poles) in [
                ("poles", &spec.poles),
                ("observer_poles", &spec.observer_poles),
            ] {
                if let Some(p) = poles.iter().find(|p| p.re >= 0.0 || p.re.is_nan()) {
                    return Err(Error::input(
                        what,
                        format!(
                            "the pole {} has Re ≥ 0, so the loop would be unstable by design; \
                             set allow_unstable = true to run it anyway",
                            fmt_pole(*p)
                        ),
                    ));
                }
            }
        }
        let twip = Twip::new(spec.params, spec.b4_sign)?.with_drive(spec.drive)?;
        let linear = for_design(&twip)?;
        let feedback = state_feedback(&linear, &spec.poles, &spec.method)?;
        let (observer, observer_design) =
            TwipObserver::design_with(&linear, &spec.observer_poles, spec.observer_gain)?;
        let ismc = Ismc::new(
            &linear.a,
            &linear.b,
            feedback.k,
            spec.tuning,
            ControllerKind::Ismc,
        )?;
        let lqr = match &spec.lqr {
            None => None,
            Some((q, r)) => Some(
                crate::lti::lqr::lqr(
                    &linear.a_dyn(),
                    &linear.b_dyn(),
                    &DMatrix::from_column_slice(6, 6, q.as_slice()),
                    &DMatrix::from_column_slice(2, 2, r.as_slice()),
                )
                .map_err(|e| Error::input("lqr", e.to_string()))?,
            ),
        };
        Ok(Design {
            spec,
            twip,
            linear,
            feedback,
            observer,
            observer_design,
            ismc,
            lqr,
        })
    }

    /// The control law for `kind` on this design: the ISMC, its continuous part alone (state
    /// feedback, the paper's "LQR"), or u = −K_lqr·x̂ with the LQR gain.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for [`ControllerKind::Lqr`] when the spec has no LQR weights.
    pub fn controller(&self, kind: ControllerKind) -> Result<Ismc> {
        let k_gain = match (kind, &self.lqr) {
            (ControllerKind::Lqr, Some(l)) => Matrix2x6::from_iterator(l.k.iter().copied()),
            (ControllerKind::Lqr, None) => {
                return Err(Error::input("lqr", "the design has no LQR weights"));
            }
            _ => *self.ismc.k_gain(),
        };
        Ok(self.ismc.with_gain(k_gain, kind))
    }
}
