//! every fleet process → launcher (service `heartbeat`): the process's
//! loop is still turning. The launcher's watchdog declares a process hung
//! when its heartbeats stop while it has not died (docs/architecture.md,
//! "Hangs and the watchdog").

use iceoryx2::prelude::ZeroCopySend;

/// Field order: tick, seq.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::Heartbeat::v1")]
pub struct Heartbeat {
    /// The newest tick the process has worked on.
    pub tick: u64,
    /// Heartbeats sent before this one.
    pub seq: u64,
}
