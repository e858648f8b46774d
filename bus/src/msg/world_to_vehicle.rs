//! world → vehicles: the truth of tick k (service `truth`). One frame holds
//! every vehicle's pose and the true field value at it; vehicle i reads
//! entry i only. The world also uses the frame's flags to tell everyone the
//! run is over.

use super::{check, Bounds, Reject, Validate};
use fleet_common::scenario::MAX_VEHICLES;
use iceoryx2::prelude::ZeroCopySend;

/// One vehicle's truth.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::VehicleTruth::v2")]
pub struct VehicleTruth {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// True field value at (x, y); meaningful only with `HAS_VALUE`.
    pub value: f64,
    pub flags: u32,
    pub _pad: u32,
    /// The speed and turn rate the vehicle applied over the last tick
    /// (after the world's limits; 0 without a command). The acoustic link
    /// model sends them in the vehicle's modem report (docs/comms.md).
    pub v: f64,
    pub omega: f64,
}

impl VehicleTruth {
    pub const ALIVE: u32 = 1;
    pub const HAS_VALUE: u32 = 2;
    pub const EMPTY: VehicleTruth = VehicleTruth {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        value: 0.0,
        flags: 0,
        _pad: 0,
        v: 0.0,
        omega: 0.0,
    };
    pub fn alive(&self) -> bool {
        self.flags & Self::ALIVE != 0
    }
    pub fn value(&self) -> Option<f64> {
        (self.flags & Self::HAS_VALUE != 0).then_some(self.value)
    }
}

/// Field order: tick, sent_ns, flags, n, vehicles.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::TruthFrame::v2")]
pub struct TruthFrame {
    pub tick: u64,
    /// CLOCK_MONOTONIC when sent, ns (for latency).
    pub sent_ns: u64,
    pub flags: u32,
    /// Vehicles in the scenario.
    pub n: u32,
    pub vehicles: [VehicleTruth; MAX_VEHICLES],
}

impl TruthFrame {
    /// The run is over: everyone stops.
    pub const STOP: u32 = 1;
    /// The run failed (the world is going down with an error).
    pub const FAILED: u32 = 2;
    /// Lockstep: the world held before this tick while the launcher
    /// injected a scheduled fault; who is alive may have changed, and every
    /// process that watches a peer's node looks again at this tick.
    pub const HELD: u32 = 4;

    pub fn new(tick: u64, n: usize) -> Self {
        TruthFrame {
            tick,
            sent_ns: 0,
            flags: 0,
            n: n as u32,
            vehicles: [VehicleTruth::EMPTY; MAX_VEHICLES],
        }
    }
    pub fn stop(&self) -> bool {
        self.flags & Self::STOP != 0
    }
    pub fn held(&self) -> bool {
        self.flags & Self::HELD != 0
    }
}

impl Validate for TruthFrame {
    fn validate(&self, b: &Bounds) -> Result<(), Reject> {
        if self.n as usize != b.vehicles {
            return Err(Reject::OutOfRange("n"));
        }
        for v in &self.vehicles[..b.vehicles] {
            check("x", v.x, b.max_coord)?;
            check("y", v.y, b.max_coord)?;
            check("theta", v.theta, 10.0)?;
            check("v", v.v, b.max_speed)?;
            check("omega", v.omega, b.max_turn)?;
            if v.value().is_some() {
                check("value", v.value, b.max_value)?;
            }
        }
        Ok(())
    }
}
