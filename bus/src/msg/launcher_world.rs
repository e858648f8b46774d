//! launcher ↔ world (services `fault` and `fault-ack`): in lockstep mode
//! the world stops before the tick of a scheduled fault and waits until the
//! launcher has injected it, so a fault lands exactly at its tick.

use iceoryx2::prelude::ZeroCopySend;

/// Field order: tick, index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::FaultSignal::v1")]
pub struct FaultSignal {
    /// The tick the world is holding at.
    pub tick: u64,
    /// Index of the fault in the launcher's schedule.
    pub index: u32,
    pub _pad: u32,
}
