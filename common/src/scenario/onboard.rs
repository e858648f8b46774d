//! `[onboard]`: vehicle software beyond the paper.

use super::error::{finite_positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// Vehicle software beyond the paper (docs/ocean.md). Every option is off
/// by default: the vehicles then run the paper's controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OnboardConfig {
    /// Estimate the current from the drift between the motion the vehicle
    /// commanded and the motion it observed, and track the leader through
    /// the water (`fleet_vehicle::drift`).
    pub current_estimate: bool,
    /// Time constant of the current estimate's low-pass filter, s.
    pub current_tau: f64,
}

impl Default for OnboardConfig {
    fn default() -> Self {
        OnboardConfig {
            current_estimate: false,
            current_tau: 0.5,
        }
    }
}

impl OnboardConfig {
    pub fn is_default(&self) -> bool {
        *self == OnboardConfig::default()
    }
}

impl OnboardConfig {
    pub(super) fn validate(&self) -> Result<(), ScenarioError> {
        finite_positive("onboard.current_tau", self.current_tau)
    }
}
