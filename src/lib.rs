//! # twip — the observer-based ISMC for a two-wheeled inverted pendulum
//!
//! A reproduction of "Observer-Based Integral Sliding Mode Controller for a Two-Wheeled
//! Inverted Pendulum": the nonlinear TWIP model, its linearisation and pole placement, the
//! integral sliding mode controller, the reduced-order observer and a fixed-step RK4 closed
//! loop, with the paper's performance indices. The reading of the paper it implements (typo
//! and sign fixes, the choices the paper leaves open, the check values) is
//! `docs/reproduction.md` in the repository; the equation numbers below are the paper's.
//!
//! ## Layers
//!
//! Each layer is a folder of `src/` and uses only the layers before it:
//!
//! | layer | what it holds |
//! |---|---|
//! | [`lti`] | general linear-system tools: eigenvalues, ranks, pole placement, LQR |
//! | [`plant`] | Table 1, the TWIP model (Eqs. 1–32), variation, disturbances, linearisation |
//! | [`control`] | the gain K (Eq. 45), the ISMC and its baselines (Eqs. 46–52), the observer (Eqs. 53–65) |
//! | [`sim`] | the closed loop, its RK4 step, runs, outcomes, indices |
//! | [`io`] | CSV, traces read back by header, SVG figures, Markdown reports |
//! | [`study`] | scenario files, batches, sweeps, the paper's tables and figures |
//!
//! The modules used most also have short paths at the crate root: [`model`], [`params`],
//! [`design`], [`ismc`], [`observer`], [`scenario`], [`paper`], [`sweep`], …
//!
//! ## From model to indices
//!
//! 1. **Model** ([`params`], [`model`]): Table 1 as [`params::Params`], the constants
//!    p1..p18 of Eqs. (15)–(32) computed once, and the plant ẋ = f(x, u) of Eqs. (1)–(14) as
//!    [`model::Twip`], which implements the small [`model::Plant`] trait.
//! 2. **Linearise** ([`linearize`], [`lti`]): A and B at the upright equilibrium (Eq. 33),
//!    eigenvalues, controllability and observability ranks, and a numeric Jacobian to
//!    cross-check.
//! 3. **Place** ([`mod@place`], [`design`]): u = −K·x with eig(A − B·K) the requested poles
//!    (Eq. 45); the default splits the TWIP into its sum and yaw channels, each single-input.
//! 4. **ISMC + observer** ([`ismc`], [`observer`]): s = G·x̂ + z and the law of Eq. (52);
//!    the reduced-order observer of Eqs. (53)–(65).
//! 5. **Simulate** ([`sim`], [`rk4`]): plant, observer and integral as one 11-state
//!    system, RK4 at a fixed step, the controller evaluated at every stage; whole runs with
//!    [`sim::simulate`], or step by step with [`sim::Run`]. A fall or a divergence is an
//!    [`sim::Outcome`], not an error.
//! 6. **Indices** ([`indices`]): ITSE, ITAE, ISE, IAE, settling time, peak torque, effort and
//!    chattering, accumulated sample by sample.
//!
//! ```
//! use twip::design::{Design, DesignSpec};
//! use twip::disturbance::{Disturbance, Term};
//! use twip::ismc::ControllerKind;
//! use twip::lti::eigenvalues;
//! use twip::model::State;
//! use twip::sim::{ClosedLoop, ObserverInput, SimConfig, simulate};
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
//! let cl = ClosedLoop::from_design(
//!     &design,
//!     ControllerKind::Ismc,
//!     plant,
//!     disturbance,
//!     ObserverInput::Applied,
//! )?;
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
//! traces ([`io::csv`]); [`paper`] compares the paper's Tables 2–4 with ours.
#![deny(missing_docs)]

// The layers, each a folder, in the order they may import one another: a module uses only
// the layers above it in this list (checked by `tests/it/layers.rs`).
pub mod control;
pub mod error;
pub mod io;
pub mod lti;
pub mod names;
pub mod plant;
pub mod sim;
pub mod study;

// Short paths for the modules a user reaches for most.
pub use control::{design, ismc, observer};

pub use lti::{lqr, place};
pub use plant::{actuator, disturbance, drive, linearize, model, params, variation};
pub use sim::{indices, rk4};
pub use study::{batch, paper, scenario, sweep};

pub use error::{Error, ErrorKind, Result};

/// docs/library.md, whose examples `cargo test` runs as doctests.
#[cfg(doctest)]
#[doc = include_str!("../docs/library.md")]
mod library_md {}
pub use nalgebra::Complex;
