//! The controller side, designed on the nominal linear model: the state-feedback gain K
//! ([`design`], Eq. 45), the integral sliding mode law and its baselines ([`ismc`],
//! Eqs. 46–52), the reduced-order observer ([`observer`], Eqs. 53–65), and the controller as
//! firmware runs it, sampled with its states discretised ([`sampled`]), and the
//! [`Controller`] trait for laws of your own ([`controller`]).

pub mod controller;
pub mod design;
pub mod ismc;
pub mod observer;
pub mod sampled;
pub mod summary;

pub use controller::{Controller, ControllerFactory, Reading};
pub use design::{Design, DesignSpec, GainMethod};
pub use ismc::{ControllerKind, Ismc, IsmcTuning, Switching};
pub use observer::{ObserverGain, ReducedOrderObserver, TwipObserver};
pub use sampled::{Discretization, SampledController, Tick};
pub use summary::DesignSummary;
