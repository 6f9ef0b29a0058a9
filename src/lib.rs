//! # twip — the observer-based ISMC for a two-wheeled inverted pendulum
//!
//! A reproduction of "Observer-Based Integral Sliding Mode Controller for a Two-Wheeled
//! Inverted Pendulum": the nonlinear TWIP model, its linearisation and pole placement, the
//! integral sliding mode controller, the reduced-order observer and a fixed-step RK4 closed
//! loop, with the paper's performance indices. The reading of the paper (typo and sign fixes,
//! the choices it leaves open) is the one in `REPRODUCTION.md`; the equation numbers below are
//! the paper's.
//!
//! ## From model to indices
//!
//! 1. **Model** ([`params`], [`model`]): Table 1 as [`params::Params`], the constants
//!    p1..p18 of Eqs. (15)–(32) computed once, and the plant ẋ = f(x, u) of Eqs. (1)–(14) as
//!    [`model::Twip`], which implements the small [`model::Plant`] trait.
//! 2. **Linearise** ([`linearize`]): A and B at the upright equilibrium (Eq. 33), eigenvalues,
//!    controllability and observability ranks, and a numeric Jacobian to cross-check.
//! 3. **Place** ([`place`], [`design`]): u = −K·x with eig(A − B·K) the requested poles
//!    (Eq. 45); the default splits the TWIP into its sum and yaw channels, each single-input.
//! 4. **ISMC + observer** ([`ismc`], [`observer`]): s = G·x̂ + z and the law of Eq. (52);
//!    the reduced-order observer of Eqs. (53)–(65).
//! 5. **Simulate** ([`simulate`], [`rk4`]): plant, observer and integral as one 11-state
//!    system, RK4 at a fixed step, the controller evaluated at every stage; whole runs with
//!    [`simulate::simulate`], or step by step with [`simulate::Run`]. A fall or a
//!    divergence is an [`simulate::Outcome`], not an error.
//! 6. **Indices** ([`indices`]): ITSE, ITAE, ISE, IAE, settling time, peak torque, effort and
//!    chattering, accumulated sample by sample.
//!
//! ```
//! use twip::design::{Design, DesignSpec};
//! use twip::disturbance::{Disturbance, Term};
//! use twip::ismc::ControllerKind;
//! use twip::linearize::eigenvalues;
//! use twip::model::State;
//! use twip::simulate::{simulate, ObserverInput, SimConfig};
//! use twip::variation::PlantSchedule;
//!
//! # fn main() -> twip::Result<()> {
//! // Model, linearisation, placement, observer and ISMC, as the paper designs them.
//! let design = Design::new(DesignSpec::default())?;
//! let open_loop = eigenvalues(&design.linear.a_dyn())?;
//! assert!((open_loop[5].re - 5.2267).abs() < 1e-4); // unstable, as the paper says
//! assert!((design.feedback.k[(0, 2)] - -63.115812).abs() < 1e-6);
//!
//! // The closed loop under the paper's continuous disturbance d_L = 0.3 sin t, d_R = 0.3 cos t.
//! let plant = PlantSchedule::fixed(design.spec.params, design.spec.b4_sign)?;
//! let disturbance = Disturbance {
//!     left: vec![Term::sine(0.3, 1.0, 0.0)],
//!     right: vec![Term::cosine(0.3, 1.0, 0.0)],
//! };
//! let cl = design.closed_loop(ControllerKind::Ismc, plant, disturbance, ObserverInput::Applied)?;
//! let config = SimConfig::new(1e-3, 20.0, State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0))?;
//! let run = simulate(&cl, &config, &mut ())?; // `()` keeps no trace; a Vec<Sample> keeps all
//!
//! // Indices of the outputs x1, x3, x5.
//! assert!(run.outcome.completed());
//! let itse_x1 = run.outputs[0].itse;
//! assert!(itse_x1 > 0.05 && itse_x1 < 0.07); // the paper: 0.060
//! # Ok(())
//! # }
//! ```
//!
//! Scenario files ([`scenario`]) wrap all of this in TOML; [`batch`] runs them and writes
//! traces ([`output`]); [`paper`] compares the paper's Tables 2–4 with ours.
#![deny(missing_docs)]

pub mod batch;
pub mod design;
pub mod disturbance;
pub mod error;
pub mod indices;
pub mod ismc;
pub mod linearize;
pub mod lqr;
pub mod model;
pub mod observer;
pub mod output;
pub mod paper;
pub mod params;
pub mod place;
pub mod plot;
pub mod report;
pub mod rk4;
pub mod scenario;
pub mod simulate;
pub mod sweep;
pub mod variation;

pub use error::{Error, Result};
pub use nalgebra::Complex;
