//! The fleet's vocabulary, with no transport in it: geometry, the seeded
//! RNG, the scenario and its validation, the acoustic link model, the
//! control phases, the node names, number formatting, statistics, and the
//! run directory (every file a run leaves, written and read by one module).
//! The bus that carries the fleet's messages is the `fleet-bus` crate.

pub mod comms;
pub mod control;
pub mod decimal;
pub mod geom;
pub mod node;
pub mod rng;
pub mod rundir;
pub mod scenario;
pub mod stats;

pub use geom::Vec2;
