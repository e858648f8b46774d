//! vehicle → coordinator (and the world's recorder): vehicle i's report for
//! tick k (service `report`): its pose and its sensor's reading.

use super::{check, check_vehicle, Bounds, Reject, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Field order: tick, vehicle, flags, x, y, theta, measurement.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::Report::v1")]
pub struct Report {
    pub tick: u64,
    pub vehicle: u32,
    pub flags: u32,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Meaningful only with `HAS_MEASUREMENT`.
    pub measurement: f64,
}

impl Report {
    pub const HAS_MEASUREMENT: u32 = 1;
    pub fn measurement(&self) -> Option<f64> {
        (self.flags & Self::HAS_MEASUREMENT != 0).then_some(self.measurement)
    }
}

impl Validate for Report {
    fn validate(&self, b: &Bounds) -> Result<(), Reject> {
        check_vehicle(self.vehicle, b)?;
        check("x", self.x, b.max_coord)?;
        check("y", self.y, b.max_coord)?;
        check("theta", self.theta, 10.0)?;
        if self.measurement().is_some() {
            check("measurement", self.measurement, b.max_value)?;
        }
        if self.flags & !Self::HAS_MEASUREMENT != 0 {
            return Err(Reject::OutOfRange("flags"));
        }
        Ok(())
    }
}
