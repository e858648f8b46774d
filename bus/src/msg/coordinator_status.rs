//! coordinator → anyone listening (world's recorder, launcher's progress,
//! tools): what the coordinator knows after tick k (service `status`).

use super::{check, Bounds, Reject, Validate};
use fleet_common::scenario::MAX_VEHICLES;
use iceoryx2::prelude::ZeroCopySend;

/// Most curve points a status carries (the curve is subsampled to fit).
pub const MAX_CURVE: usize = 256;

/// Field order: tick, phase, n_active, flags, pieces, curve_len, n_joining, inputs,
/// active, centroid, desired, radius_error, angle_error, field_at_centre, radius, curve.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::Status::v4")]
pub struct StatusMsg {
    pub tick: u64,
    pub phase: u32,
    pub n_active: u32,
    pub flags: u32,
    pub pieces: u32,
    pub curve_len: u32,
    /// Vehicles flying to their slot before joining the polygon.
    pub n_joining: u32,
    /// The vehicles whose report the coordinator decided on (bit i: vehicle
    /// i; in lockstep, their reports of this tick). A replay decides on
    /// exactly these: a report that came in after the decision (a
    /// restarted vehicle's first, say) is recorded but was not used.
    pub inputs: u64,
    /// Active vehicle ids in cyclic (CCW) order; first `n_active` valid.
    pub active: [u32; MAX_VEHICLES],
    pub centroid: [f64; 2],
    pub desired: [f64; 2],
    pub radius_error: f64,
    pub angle_error: f64,
    /// Meaningful only with `HAS_FIELD`.
    pub field_at_centre: f64,
    /// The formation radius the coordinator commands (adaptive size changes it).
    pub radius: f64,
    pub curve: [[f64; 2]; MAX_CURVE],
}

impl StatusMsg {
    pub const ISOCLINE_FOUND: u32 = 1;
    pub const POLYGON_ERROR: u32 = 2;
    pub const HAS_FIELD: u32 = 4;

    pub fn empty() -> Self {
        StatusMsg {
            tick: 0,
            phase: 0,
            n_active: 0,
            flags: 0,
            pieces: 0,
            curve_len: 0,
            n_joining: 0,
            inputs: 0,
            active: [0; MAX_VEHICLES],
            centroid: [0.0; 2],
            desired: [0.0; 2],
            radius_error: 0.0,
            angle_error: 0.0,
            field_at_centre: 0.0,
            radius: 0.0,
            curve: [[0.0; 2]; MAX_CURVE],
        }
    }

    pub fn isocline_found(&self) -> bool {
        self.flags & Self::ISOCLINE_FOUND != 0
    }
}

impl Validate for StatusMsg {
    fn validate(&self, b: &Bounds) -> Result<(), Reject> {
        if !(1..=3).contains(&self.phase) {
            return Err(Reject::OutOfRange("phase"));
        }
        if self.n_active as usize > b.vehicles {
            return Err(Reject::OutOfRange("n_active"));
        }
        if (self.n_active + self.n_joining.min(MAX_VEHICLES as u32)) as usize > b.vehicles {
            return Err(Reject::OutOfRange("n_joining"));
        }
        if b.vehicles < 64 && self.inputs >> b.vehicles != 0 {
            return Err(Reject::OutOfRange("inputs"));
        }
        if self.curve_len as usize > MAX_CURVE {
            return Err(Reject::OutOfRange("curve_len"));
        }
        for &id in &self.active[..self.n_active as usize] {
            super::check_vehicle(id, b)?;
        }
        check("centroid.x", self.centroid[0], b.max_coord)?;
        check("centroid.y", self.centroid[1], b.max_coord)?;
        check("desired.x", self.desired[0], b.max_coord)?;
        check("desired.y", self.desired[1], b.max_coord)?;
        check("radius_error", self.radius_error, 1e6)?;
        check("angle_error", self.angle_error, 100.0)?;
        check("radius", self.radius, b.max_coord)?;
        if self.radius < 0.0 {
            return Err(Reject::OutOfRange("radius"));
        }
        if self.flags & Self::HAS_FIELD != 0 {
            check("field_at_centre", self.field_at_centre, b.max_value)?;
        }
        for p in &self.curve[..self.curve_len as usize] {
            check("curve", p[0], b.max_coord)?;
            check("curve", p[1], b.max_coord)?;
        }
        Ok(())
    }
}
