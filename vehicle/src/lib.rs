//! One vehicle's on-board software: the non-holonomic point-tracking
//! controller, the cyclic-pursuit rule and the sensor model. No IPC in the
//! mathematics; the vehicle process's adapter is [`process`], behind the
//! default cargo feature `process` (without it the crate builds without
//! the bus).

pub mod drift;
pub mod nav;
pub mod onboard;
#[cfg(feature = "process")]
pub mod process;
pub mod pursuit;
pub mod sensor;
pub mod tracking;

pub use onboard::Onboard;
pub use pursuit::pursuit_command;
pub use sensor::Sensor;
pub use tracking::{PointTracker, TrackerGains};
