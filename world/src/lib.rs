//! The world: terrain fields, unicycle dynamics and the truth (true
//! isoclines and tracking metrics), and the run directory's rows. The
//! mathematics has no IPC in it; the world process's adapter is
//! [`process`], behind the default cargo feature `process` (without it the
//! crate builds without the bus).

pub mod contour;
pub mod current;
pub mod dynamics;
pub mod metrics;
pub mod motion;
pub mod moving_truth;
#[cfg(feature = "process")]
pub mod process;
pub mod rundir;
pub mod sim;
pub mod terrain;

pub use dynamics::Pose;
pub use sim::World;
pub use terrain::Terrain;
