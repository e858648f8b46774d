//! The in-process reference loop, the launcher's pieces and helpers for
//! the integration tests that spawn the real binaries.

pub mod reference;
pub mod scratch;
