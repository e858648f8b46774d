//! Helpers for the integration tests that spawn the real binaries: the
//! harness (a watchdog on every run, a fleet name per test, checks that
//! nothing is left behind), a rogue publisher for hostile-message tests,
//! scratch directories, and a NetCDF-3 classic writer.

pub mod cdf1;
pub mod harness;
pub mod scratch;
