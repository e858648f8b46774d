//! The coordinator's mathematics: formation geometry, Wachspress
//! interpolation on the polygon, isocline reconstruction, formation control
//! and the tracking strategies, the links' model as the coordinator sees
//! it. No IPC in the mathematics; the coordinator process's adapter and the
//! replay of a recording are [`process`], behind the default cargo feature
//! `process` (without it the crate builds without the bus).

pub mod adaptive;
pub mod control;
pub mod ends;
pub mod formation;
pub mod interp;
pub mod isocline;
pub mod kf;
pub mod links;
pub mod mission;
#[cfg(feature = "process")]
pub mod process;
pub mod quadfit;
pub mod strategy;
pub mod water;

pub use control::{Coordinator, Report, Status};
