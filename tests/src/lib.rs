//! The in-process reference loop, the launcher behind `launch.sh`, and
//! helpers for the integration tests that spawn the real binaries.

pub mod bench;
pub mod harness;
pub mod launcher;
pub mod reference;
pub mod scratch;
pub mod skeleton;
