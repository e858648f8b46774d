//! Shared pieces of isocline-fleet: geometry, the seeded RNG, scenario and
//! configuration types, the message structs exchanged over iceoryx2 and the
//! IPC plumbing (the only place that touches iceoryx2).

pub mod comms;
pub mod control;
pub mod decimal;
pub mod gate;
pub mod geom;
pub mod ipc;
pub mod msg;
pub mod process;
pub mod record;
pub mod rng;
pub mod rundir;
pub mod watchdog;

pub use geom::Vec2;
pub mod scenario;
