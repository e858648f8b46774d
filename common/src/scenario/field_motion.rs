//! `[field_motion]`: a field that moves rigidly.

use super::error::{invalid, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

/// A field that moves rigidly (docs/ocean.md): the field at time t is the
/// field at time 0 rotated by `rotation_rate · t` about `centre` and then
/// translated by `velocity · t`: `f(p, t) = f₀(R(-ω t)(p - centre - v t) + centre)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldMotionConfig {
    /// Translation velocity, units/s.
    pub velocity: [f64; 2],
    /// Rotation rate, rad/s (> 0 counter-clockwise).
    pub rotation_rate: f64,
    /// Centre of the rotation (at time 0).
    pub centre: [f64; 2],
}

impl Default for FieldMotionConfig {
    fn default() -> Self {
        FieldMotionConfig {
            velocity: [0.0, 0.0],
            rotation_rate: 0.0,
            centre: [0.0, 0.0],
        }
    }
}

impl FieldMotionConfig {
    /// `v_max` is the vehicles' top speed, which the field must not outrun.
    pub(super) fn validate(&self, v_max: f64) -> Result<(), ScenarioError> {
        let m = self;
        let keys = [
            ("field_motion.velocity", m.velocity[0]),
            ("field_motion.velocity", m.velocity[1]),
            ("field_motion.rotation_rate", m.rotation_rate),
            ("field_motion.centre", m.centre[0]),
            ("field_motion.centre", m.centre[1]),
        ];
        for (key, v) in keys {
            if !v.is_finite() {
                return Err(invalid(
                    key,
                    format!("must be a finite number, got {}", readable(v)),
                ));
            }
        }
        let speed = m.velocity[0].hypot(m.velocity[1]);
        if speed >= v_max {
            return Err(invalid(
                "field_motion.velocity",
                format!(
                    "a field moving at {speed} units/s outruns the vehicles (vehicle.v_max = {})",
                    v_max
                ),
            ));
        }
        Ok(())
    }
}
