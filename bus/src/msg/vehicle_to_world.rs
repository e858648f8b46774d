//! vehicle → world: vehicle i's command for tick k (service `command`).

use super::{check, check_vehicle, Bounds, Reject, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Field order: tick, vehicle, sent_ns, v, omega.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::Command::v2")]
pub struct Command {
    pub tick: u64,
    pub vehicle: u32,
    pub _pad: u32,
    /// CLOCK_MONOTONIC when sent, ns: with the truth frame's `sent_ns`, the
    /// sensor-to-command latency.
    pub sent_ns: u64,
    /// Forward speed, units/s.
    pub v: f64,
    /// Turn rate, rad/s.
    pub omega: f64,
}

impl Validate for Command {
    fn validate(&self, b: &Bounds) -> Result<(), Reject> {
        check_vehicle(self.vehicle, b)?;
        check("v", self.v, b.max_speed)?;
        check("omega", self.omega, b.max_turn)?;
        Ok(())
    }
}
