//! The plant: Table 1's parameters ([`params`]), the nonlinear TWIP of Eqs. (1)–(32)
//! ([`model`]), its change over a run ([`variation`]), the disturbance torques
//! ([`disturbance`]), sin and cos of the pitch ([`trig`]), its linearisation at the upright equilibrium ([`linearize`]), and the
//! hardware around it: the wheel motors ([`actuator`], whose dynamics inside the derivative
//! are a [`drive::Drive`]) and the sensors ([`sensor`]).

pub mod actuator;
pub mod disturbance;
pub mod drive;
pub mod linearize;
pub mod model;
pub mod params;
pub mod sensor;
pub mod trig;
pub mod variation;

pub use actuator::{ActuatorKind, ActuatorSpec};
pub use disturbance::{Disturbance, Term, Waveform};
pub use drive::Drive;
pub use linearize::{LinearTwip, output_matrix};
pub use model::{B4Sign, Input, Output, Plant, State, Twip};
pub use params::{ParamMask, Params};
pub use sensor::{Sensor, SensorSpec};
pub use variation::{PlantSchedule, Variation};
