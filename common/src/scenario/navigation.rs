//! `[navigation]`: each vehicle's error in knowing where it is.

use super::error::{invalid, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

/// Navigation error (docs/ocean.md): each vehicle's position estimate
/// drifts from the truth and is reset by fixes. Vehicles and coordinator act
/// on the estimates; readings are taken where the vehicle is; the metrics
/// use the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationConfig {
    /// Random-walk drift, units/√s (per axis).
    pub drift_rate: f64,
    /// Dead-reckoning drift as a fraction of the distance travelled, along
    /// a direction drawn afresh at every fix.
    pub drift_fraction: f64,
    /// Time between position fixes, s (> 0).
    pub fix_interval: f64,
    /// Standard deviation of a fix's error, units (per axis).
    pub fix_noise: f64,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        NavigationConfig {
            drift_rate: 0.0,
            drift_fraction: 0.0,
            fix_interval: 60.0,
            fix_noise: 0.0,
        }
    }
}

impl NavigationConfig {
    /// `dt` is the scenario's tick: fixes come at most once a tick.
    pub(super) fn validate(&self, dt: f64) -> Result<(), ScenarioError> {
        let n = self;
        let keys = [
            ("navigation.drift_rate", n.drift_rate),
            ("navigation.drift_fraction", n.drift_fraction),
            ("navigation.fix_noise", n.fix_noise),
        ];
        for (key, v) in keys {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    key,
                    format!("must be a finite number ≥ 0, got {}", readable(v)),
                ));
            }
        }
        if !(n.fix_interval.is_finite() && n.fix_interval > 0.0) {
            return Err(invalid(
                "navigation.fix_interval",
                format!(
                    "must be a finite number of seconds > 0, got {}",
                    readable(n.fix_interval)
                ),
            ));
        }
        if n.fix_interval < dt {
            return Err(invalid(
                "navigation.fix_interval",
                format!(
                    "{} s is shorter than a tick (dt = {} s)",
                    n.fix_interval, dt
                ),
            ));
        }
        if n.drift_fraction >= 1.0 {
            return Err(invalid("navigation.drift_fraction", "must be < 1"));
        }
        Ok(())
    }
}
