//! One vehicle's on-board software: the non-holonomic point-tracking
//! controller, the cyclic-pursuit rule and the sensor model. No IPC here;
//! `main.rs` is the adapter.

pub mod drift;
pub mod nav;
pub mod onboard;
pub mod process;
pub mod pursuit;
pub mod sensor;
pub mod tracking;

pub use onboard::Onboard;
pub use pursuit::pursuit_command;
pub use sensor::Sensor;
pub use tracking::{PointTracker, TrackerGains};
