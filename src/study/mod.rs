//! Studies built on the simulator: scenario files ([`scenario`]), batches of runs
//! ([`batch`]), sweeps, Monte-Carlo and limit searches ([`sweep`]), stability
//! margins ([`margins`]), designs tuned for the hardware ([`tune`]), the paper's tables and
//! claims ([`paper`]), an output folder's animated page ([`view`]), and the request that stops
//! the long ones early ([`interrupt`]).

pub mod balance;
pub mod batch;
pub mod compare;
pub mod figures;
pub mod fleet;
pub mod identify;
pub mod interrupt;
pub mod margins;
pub mod paper;
pub mod scenario;
pub mod stop;
pub mod sweep;
pub mod tune;
pub mod view;
