//! # twip — the observer-based ISMC for a two-wheeled inverted pendulum
//!
//! A reproduction of "Observer-Based Integral Sliding Mode Controller for a Two-Wheeled
//! Inverted Pendulum", under the reading of the paper fixed in `REPRODUCTION.md`.
//! (Crate doc walk-through to follow.)
#![deny(missing_docs)]

pub mod batch;
pub mod design;
pub mod disturbance;
pub mod error;
pub mod indices;
pub mod ismc;
pub mod linearize;
pub mod model;
pub mod observer;
pub mod output;
pub mod paper;
pub mod params;
pub mod place;
pub mod rk4;
pub mod scenario;
pub mod simulate;
pub mod variation;

pub use error::{Error, Result};
pub use nalgebra::Complex;
