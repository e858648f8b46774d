//! `[start]`: where the fleet starts.

use super::error::{each, finite, non_negative, ScenarioError};
use serde::{Deserialize, Serialize};

/// Where the fleet starts: vehicles uniformly at random in a disc around
/// `centre` with random headings, drawn from the scenario seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    pub centre: [f64; 2],
    /// Radius of the start disc.
    pub spread: f64,
}
impl Default for StartConfig {
    fn default() -> Self {
        StartConfig {
            centre: [-2300.0, -1100.0],
            spread: 200.0,
        }
    }
}

impl StartConfig {
    pub(super) fn validate(&self) -> Result<(), ScenarioError> {
        each(
            &[
                ("start.centre", self.centre[0]),
                ("start.centre", self.centre[1]),
            ],
            finite,
        )?;
        non_negative("start.spread", self.spread)
    }
}
