//! The launcher behind `launch.sh`: resolves the command line into one
//! validated scenario, starts the fleet's processes (or runs the reference
//! loop), shows progress, injects faults, stops everything cleanly and
//! completes the run directory.

pub mod cli;
pub mod compare;
pub mod fleet;
pub mod hosts;
pub mod progress;
pub mod report;
pub mod run;
