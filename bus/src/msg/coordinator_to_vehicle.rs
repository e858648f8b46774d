//! coordinator → vehicles: every vehicle's setpoint for tick k (service
//! `setpoint`), one frame; vehicle i reads entry i.

use super::{check, Bounds, Reject, Validate};
use fleet_common::control::Setpoint;
use fleet_common::scenario::MAX_VEHICLES;
use fleet_common::Vec2;
use iceoryx2::prelude::ZeroCopySend;

/// One vehicle's setpoint. `kind`: 0 none, 1 hold, 2 pursuit (a = target,
/// b = (k_v, k_ω)), 3 leader (a = point, b = velocity).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::SetpointEntry::v1")]
pub struct SetpointEntry {
    pub kind: u32,
    pub _pad: u32,
    pub a: [f64; 2],
    pub b: [f64; 2],
}

impl SetpointEntry {
    pub const NONE: SetpointEntry = SetpointEntry {
        kind: 0,
        _pad: 0,
        a: [0.0; 2],
        b: [0.0; 2],
    };

    pub fn from_setpoint(s: &Setpoint) -> Self {
        match *s {
            Setpoint::Hold => SetpointEntry {
                kind: 1,
                ..Self::NONE
            },
            Setpoint::Pursuit {
                target,
                k_v,
                k_omega,
            } => SetpointEntry {
                kind: 2,
                _pad: 0,
                a: [target.x, target.y],
                b: [k_v, k_omega],
            },
            Setpoint::Leader { point, velocity } => SetpointEntry {
                kind: 3,
                _pad: 0,
                a: [point.x, point.y],
                b: [velocity.x, velocity.y],
            },
        }
    }

    pub fn to_setpoint(&self) -> Option<Setpoint> {
        let a = Vec2::new(self.a[0], self.a[1]);
        match self.kind {
            1 => Some(Setpoint::Hold),
            2 => Some(Setpoint::Pursuit {
                target: a,
                k_v: self.b[0],
                k_omega: self.b[1],
            }),
            3 => Some(Setpoint::Leader {
                point: a,
                velocity: Vec2::new(self.b[0], self.b[1]),
            }),
            _ => None,
        }
    }
}

/// Field order: tick, phase, n, entries.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::SetpointFrame::v1")]
pub struct SetpointFrame {
    pub tick: u64,
    pub phase: u32,
    pub n: u32,
    pub entries: [SetpointEntry; MAX_VEHICLES],
}

impl SetpointFrame {
    pub fn new(tick: u64, phase: u32, n: usize) -> Self {
        SetpointFrame {
            tick,
            phase,
            n: n as u32,
            entries: [SetpointEntry::NONE; MAX_VEHICLES],
        }
    }
}

impl Validate for SetpointFrame {
    fn validate(&self, b: &Bounds) -> Result<(), Reject> {
        if self.n as usize != b.vehicles {
            return Err(Reject::OutOfRange("n"));
        }
        if !(1..=3).contains(&self.phase) {
            return Err(Reject::OutOfRange("phase"));
        }
        for e in &self.entries[..b.vehicles] {
            match e.kind {
                0 | 1 => {}
                2 => {
                    check("target.x", e.a[0], b.max_coord)?;
                    check("target.y", e.a[1], b.max_coord)?;
                    check("k_v", e.b[0], 1e3)?;
                    check("k_omega", e.b[1], 1e3)?;
                    if e.b[0] < 0.0 || e.b[1] < 0.0 {
                        return Err(Reject::OutOfRange("gains"));
                    }
                }
                3 => {
                    check("point.x", e.a[0], b.max_coord)?;
                    check("point.y", e.a[1], b.max_coord)?;
                    check("velocity.x", e.b[0], b.max_speed)?;
                    check("velocity.y", e.b[1], b.max_speed)?;
                }
                k => return Err(Reject::BadKind(k)),
            }
        }
        Ok(())
    }
}
