//! The coordinator's mathematics: formation geometry, Wachspress
//! interpolation on the polygon, isocline reconstruction, formation control
//! and the tracking strategies. No IPC here; `main.rs` is the adapter.

pub mod adaptive;
pub mod control;
pub mod ends;
pub mod formation;
pub mod interp;
pub mod isocline;
pub mod kf;
pub mod links;
pub mod process;
pub mod quadfit;
pub mod replay;
pub mod strategy;

pub use control::{Coordinator, Report, Status};
