//! The fixed-size `#[repr(C)]` messages the processes exchange over
//! iceoryx2, one module per direction of travel (read the file list to read
//! the protocol). Field order is part of the format; every type has a
//! stable `type_name` with a version, so a process built with another
//! layout cannot open the service.
//!
//! Every message carries the fleet tick and its sender; receivers validate
//! every field ([`Validate`]) and count what they reject.

pub mod coordinator_status;
pub mod coordinator_to_vehicle;
pub mod heartbeat;
pub mod launcher_world;
pub mod layout;
pub mod vehicle_to_coordinator;
pub mod vehicle_to_world;
pub mod world_to_vehicle;

pub use coordinator_status::StatusMsg;
pub use coordinator_to_vehicle::{SetpointEntry, SetpointFrame};
pub use heartbeat::Heartbeat;
pub use launcher_world::FaultSignal;
pub use vehicle_to_coordinator::Report;
pub use vehicle_to_world::Command;
pub use world_to_vehicle::{TruthFrame, VehicleTruth};

use std::fmt;

/// Why a received message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    NonFinite(&'static str),
    OutOfRange(&'static str),
    UnknownVehicle(u32),
    StaleTick {
        tick: u64,
        current: u64,
    },
    FutureTick {
        tick: u64,
        current: u64,
    },
    BadKind(u32),
    /// A second publisher speaks for a vehicle that already has one.
    Impostor(u32),
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reject::NonFinite(k) => write!(f, "`{k}` is not finite"),
            Reject::OutOfRange(k) => write!(f, "`{k}` is out of range"),
            Reject::UnknownVehicle(v) => write!(f, "unknown vehicle id {v}"),
            Reject::StaleTick { tick, current } => write!(f, "tick {tick} is older than {current}"),
            Reject::FutureTick { tick, current } => {
                write!(f, "tick {tick} is implausibly ahead of {current}")
            }
            Reject::BadKind(k) => write!(f, "unknown kind {k}"),
            Reject::Impostor(v) => write!(f, "a second publisher claims vehicle {v}"),
        }
    }
}

/// Physical plausibility bounds a receiver checks messages against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Number of vehicles in the scenario (ids 0..n).
    pub vehicles: usize,
    /// |x|, |y| of any position must stay below this (field units).
    pub max_coord: f64,
    /// |v| and leader speeds must stay below this (units/s).
    pub max_speed: f64,
    /// |ω| must stay below this (rad/s).
    pub max_turn: f64,
    /// |field value| must stay below this.
    pub max_value: f64,
}

impl Bounds {
    /// Bounds for a scenario: coordinates within 10⁷, speeds within 10×
    /// v_max, turn rates within 10× ω_max, values within 10¹².
    pub fn for_scenario(sc: &fleet_common::scenario::Scenario) -> Self {
        Bounds {
            vehicles: sc.vehicles,
            max_coord: 1e7,
            max_speed: 10.0 * sc.vehicle.v_max,
            max_turn: 10.0 * sc.vehicle.omega_max.max(1.0),
            max_value: 1e12,
        }
    }
}

pub(crate) fn check(name: &'static str, v: f64, max_abs: f64) -> Result<(), Reject> {
    if !v.is_finite() {
        return Err(Reject::NonFinite(name));
    }
    if v.abs() > max_abs {
        return Err(Reject::OutOfRange(name));
    }
    Ok(())
}

pub(crate) fn check_vehicle(id: u32, b: &Bounds) -> Result<(), Reject> {
    if (id as usize) < b.vehicles {
        Ok(())
    } else {
        Err(Reject::UnknownVehicle(id))
    }
}

/// Tick plausibility: not older than `current - past`, not newer than
/// `current + ahead`.
pub fn check_tick(tick: u64, current: u64, past: u64, ahead: u64) -> Result<(), Reject> {
    if tick + past < current {
        return Err(Reject::StaleTick { tick, current });
    }
    if tick > current + ahead {
        return Err(Reject::FutureTick { tick, current });
    }
    Ok(())
}

/// Field-by-field validation of a received message.
pub trait Validate {
    fn validate(&self, b: &Bounds) -> Result<(), Reject>;
}
