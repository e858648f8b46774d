//! What the coordinator asks of a vehicle, as plain values (the wire form is
//! in `msg::coordinator_to_vehicle`).

use crate::Vec2;

/// The coordinator's instruction to one vehicle for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Stop where you are (v = 0, ω = 0).
    Hold,
    /// Phase 1: cyclic pursuit of `target` (vehicle i+1's position) with
    /// `v = k_v r`, `ω = k_ω α` (eqs 9-11); k_v already carries the
    /// coordinator's radius-regulation factor.
    Pursuit {
        target: Vec2,
        k_v: f64,
        k_omega: f64,
    },
    /// Phase 2: track the virtual leader at `point` moving with `velocity`
    /// (eqs 25-27).
    Leader { point: Vec2, velocity: Vec2 },
}

/// Formation phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Phase 1: cyclic pursuit forms the polygon's shape.
    Forming = 1,
    /// Phase 2: virtual leaders keep the formation; the centre tracks.
    Keeping = 2,
    /// Fewer than three vehicles: the formation holds its centre.
    Holding = 3,
}

impl Phase {
    pub fn from_u32(v: u32) -> Option<Phase> {
        match v {
            1 => Some(Phase::Forming),
            2 => Some(Phase::Keeping),
            3 => Some(Phase::Holding),
            _ => None,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Forming => "forming",
            Phase::Keeping => "keeping",
            Phase::Holding => "holding",
        }
    }
}
