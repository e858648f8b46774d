//! coordinator → anyone listening (world's recorder, launcher's progress,
//! tools): what the coordinator knows after tick k (service `status`).

use super::{check, Bounds, Reject, Validate};
use fleet_common::scenario::MAX_VEHICLES;
use iceoryx2::prelude::ZeroCopySend;

/// Most curve points a status carries (the curve is subsampled to fit).
pub const MAX_CURVE: usize = 256;

/// Field order: tick, phase, n_active, flags, pieces, curve_len, n_joining,
/// survey_levels_done, survey_state, inputs, active, centroid, desired,
/// radius_error, angle_error, field_at_centre, radius, level, survey_path,
/// curve.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::Status::v5")]
pub struct StatusMsg {
    pub tick: u64,
    pub phase: u32,
    pub n_active: u32,
    pub flags: u32,
    pub pieces: u32,
    pub curve_len: u32,
    /// Vehicles flying to their slot before joining the polygon.
    pub n_joining: u32,
    /// A survey's levels done so far.
    pub survey_levels_done: u32,
    /// A survey's state: [`StatusMsg::SURVEY_NONE`] (no survey), running,
    /// or ended by its last level or by its budget.
    pub survey_state: u32,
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
    /// The level tracked this tick (a survey's current rung).
    pub level: f64,
    /// A survey's path so far, summed over the vehicles (field units).
    pub survey_path: f64,
    pub curve: [[f64; 2]; MAX_CURVE],
}

impl StatusMsg {
    pub const ISOCLINE_FOUND: u32 = 1;
    pub const POLYGON_ERROR: u32 = 2;
    pub const HAS_FIELD: u32 = 4;
    /// `survey_state`: no survey, running, ended (every level; the budget).
    pub const SURVEY_NONE: u32 = 0;
    pub const SURVEY_RUNNING: u32 = 1;
    pub const SURVEY_ALL_LEVELS: u32 = 2;
    pub const SURVEY_BUDGET: u32 = 3;

    pub fn empty() -> Self {
        StatusMsg {
            tick: 0,
            phase: 0,
            n_active: 0,
            flags: 0,
            pieces: 0,
            curve_len: 0,
            n_joining: 0,
            survey_levels_done: 0,
            survey_state: Self::SURVEY_NONE,
            inputs: 0,
            active: [0; MAX_VEHICLES],
            centroid: [0.0; 2],
            desired: [0.0; 2],
            radius_error: 0.0,
            angle_error: 0.0,
            field_at_centre: 0.0,
            radius: 0.0,
            level: 0.0,
            survey_path: 0.0,
            curve: [[0.0; 2]; MAX_CURVE],
        }
    }

    pub fn isocline_found(&self) -> bool {
        self.flags & Self::ISOCLINE_FOUND != 0
    }

    /// Whether a survey ended at this tick or before.
    pub fn survey_ended(&self) -> bool {
        self.survey_state >= Self::SURVEY_ALL_LEVELS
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
        check("level", self.level, b.max_value)?;
        if self.survey_state > Self::SURVEY_BUDGET {
            return Err(Reject::OutOfRange("survey_state"));
        }
        check("survey_path", self.survey_path, 1e15)?;
        if self.survey_path < 0.0 {
            return Err(Reject::OutOfRange("survey_path"));
        }
        for p in &self.curve[..self.curve_len as usize] {
            check("curve", p[0], b.max_coord)?;
            check("curve", p[1], b.max_coord)?;
        }
        Ok(())
    }
}
