//! The launcher behind `launch.sh` (binary `fleet`): resolves the command
//! line into one validated scenario, starts the fleet's processes (or runs
//! the in-process reference loop), shows progress, injects faults, stops
//! everything cleanly, writes the summary and the plots, and hosts the
//! `compare`, `sweep` and `bench` commands.

pub mod bench;
pub mod cli;
pub mod compare;
pub mod fleet;
pub mod hosts;
pub mod live;
pub mod placement;
pub mod plot;
pub mod progress;
pub mod reference;
pub mod report;
pub mod run;
pub mod skeleton;
pub mod supervise;
pub mod sweep;
pub mod targets;
