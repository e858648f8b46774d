//! Every test that starts the fleet's real processes (or the launcher),
//! as modules of one test binary: the suite links once. Each test gives
//! its fleet its own name and its run its own scratch folder, waits on
//! events with deadlines, and has a watchdog (`fleet_tests::harness`).
//! The tests of the mathematics live with their crates, and those that
//! only drive the reference loop with `fleet-sim`; docs/testing.md lists
//! every test file.

mod beyond_paper;
mod chaos;
mod comms;
mod currents;
mod faults;
mod geographic;
mod golden;
mod hosts;
mod ipc;
mod layers;
mod live;
mod narrow_water;
mod netcdf;
mod open_isobaths;
mod outcomes;
mod placement;
mod realtime;
mod recording;
mod ros2;
mod run_directory;
mod signals;
mod supervision;
mod survey;
mod sweep;
