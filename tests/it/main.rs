//! The integration tests, one binary (one link at opt-level 3 instead of fifteen): each module
//! is one kind of check. Run one with `cargo test --test it MODULE::`.

mod alloc;
mod balance;
mod c_anchor;
mod claims;
mod cli;
mod cluster;
mod common;
mod controllers;
mod design;
mod export;
mod firmware;
mod fleet;
mod hardware;
mod hostile;
mod identify;
mod indices;
mod lanes;
mod layers;
mod lqr;
mod margins;
mod memory;
mod model;
mod paper;
mod place;
mod plot;
mod readme;
mod recovered;
mod reliability;
mod robustness;
mod sampled_lanes;
mod step;
mod sweep;
mod trust;
mod tune;
mod view;
