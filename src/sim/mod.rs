//! The simulator: the closed loop of plant, observer and controller ([`closed_loop`]), its
//! fast RK4 step (`kernel`), runs stepped by the caller or to the end ([`run`]), how a run
//! ended ([`outcome`]), the generic RK4 step ([`rk4`]), the performance indices
//! ([`indices`]), many runs at once in SIMD lanes ([`lanes`]), and the loop with a sampled controller, delay, motors and sensors
//! ([`sampled`]).

pub mod closed_loop;
pub mod indices;
mod kernel;
pub mod lanes;
mod loop_state;
pub mod outcome;
pub mod rk4;
pub mod run;
pub mod sampled;

pub use closed_loop::{ClosedLoop, LOOP_STATES, LoopState, ObserverInput, Sample, measure};
pub use lanes::{HeldPlant, LANE_WIDTH, SampledRun, simulate_lanes, simulate_sampled_lanes};
pub use outcome::Outcome;
pub use run::{
    DEFAULT_MAX_STEPS, Recorder, Run, RunSummary, SimConfig, TickInfo, human_bytes, simulate,
};
pub use sampled::{
    Hardware, InFlight, MAX_DELAY_PERIODS, SampledLoop, SamplingSpec, simulate_sampled,
};
