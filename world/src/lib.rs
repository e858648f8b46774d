//! The world: terrain fields, unicycle dynamics and the truth (true
//! isoclines and tracking metrics), and the run directory. No IPC here;
//! `main.rs` is the adapter.

pub mod asc;
pub mod bus;
pub mod contour;
pub mod current;
pub mod dynamics;
pub mod error;
pub mod geotiff;
mod inputs;
pub mod metrics;
pub mod motion;
pub mod process;
pub mod rundir;
pub mod sim;
pub mod terrain;

pub use dynamics::Pose;
pub use sim::World;
pub use terrain::Terrain;
