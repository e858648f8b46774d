//! `[sensor]`: each vehicle's sensor model.

use super::error::{finite, invalid, non_negative, ScenarioError};
use serde::{Deserialize, Serialize};

/// The sensor model of each vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    pub noise: NoiseKind,
    /// Half-width for `uniform`, standard deviation for `gaussian`.
    pub noise_level: f64,
    /// Constant bias added to every reading.
    pub bias: f64,
    /// Probability in [0, 1) that a reading is missing.
    pub dropout: f64,
}
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseKind {
    Exact,
    Uniform,
    Gaussian,
}
impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            noise: NoiseKind::Exact,
            noise_level: 0.0,
            bias: 0.0,
            dropout: 0.0,
        }
    }
}

impl SensorConfig {
    pub(super) fn validate(&self) -> Result<(), ScenarioError> {
        non_negative("sensor.noise_level", self.noise_level)?;
        finite("sensor.bias", self.bias)?;
        non_negative("sensor.dropout", self.dropout)?;
        if self.dropout >= 1.0 {
            return Err(invalid("sensor.dropout", "must be in [0, 1)"));
        }
        Ok(())
    }
}
