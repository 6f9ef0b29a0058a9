//! The closed loop's state (x, q̂, z) and which torque its observer is fed: the vocabulary
//! the loop's definition (`closed_loop.rs`) and its hot path (`kernel.rs`) share.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// The number of closed-loop states: plant 6, observer 3, integral 2.
pub const LOOP_STATES: usize = 11;
/// The closed-loop state (x, q̂, z).
pub type LoopState = SVector<f64, LOOP_STATES>;

/// Which torque the observer is fed (docs/reproduction.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObserverInput {
    /// The torque applied to the wheels, u + d. Reproduces the paper's tables. The default.
    #[default]
    Applied,
    /// The commanded torque u; the disturbance is unseen by the observer.
    Commanded,
}
