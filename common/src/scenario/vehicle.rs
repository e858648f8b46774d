//! `[vehicle]`: the vehicles' limits and their point-tracking gains.

use super::error::{each, invalid, non_negative, positive, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

/// Vehicle limits (enforced by the world) and point-tracking gains (eqs 25-27).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    pub v_max: f64,
    pub omega_max: f64,
    pub allow_reverse: bool,
    /// k_v of eq 25, 1/s.
    pub k_v: f64,
    /// k_ω of eq 26, 1/s. Needs k_ω·dt < 2 for the discrete loop.
    pub k_omega: f64,
    /// Time constant of the filter on the leader bearing rate θ̇_id, s.
    pub bearing_rate_tau: f64,
    /// Below this distance to its leader a vehicle holds its heading.
    pub hold_radius: f64,
}
impl Default for VehicleConfig {
    fn default() -> Self {
        VehicleConfig {
            v_max: 600.0,
            omega_max: 20.0,
            allow_reverse: false,
            k_v: 5.5,
            k_omega: 50.0,
            bearing_rate_tau: 0.05,
            hold_radius: 0.1,
        }
    }
}

impl VehicleConfig {
    /// `dt` is the scenario's tick: the discrete heading loop needs
    /// k_ω·dt < 2 and the speed loop k_v·dt < 1.
    pub(super) fn validate(&self, dt: f64) -> Result<(), ScenarioError> {
        each(
            &[
                ("vehicle.v_max", self.v_max),
                ("vehicle.omega_max", self.omega_max),
                ("vehicle.k_v", self.k_v),
                ("vehicle.k_omega", self.k_omega),
            ],
            positive,
        )?;
        each(
            &[
                ("vehicle.bearing_rate_tau", self.bearing_rate_tau),
                ("vehicle.hold_radius", self.hold_radius),
            ],
            non_negative,
        )?;
        if self.k_omega * dt >= 2.0 {
            return Err(invalid(
                "vehicle.k_omega",
                format!(
                    "k_omega·dt = {}·{} = {} must be < 2 for the discrete heading loop to be stable",
                    self.k_omega,
                    dt,
                    self.k_omega * dt
                ),
            ));
        }
        if self.k_v * dt >= 1.0 {
            return Err(invalid(
                "vehicle.k_v",
                format!("k_v·dt must be < 1, got {}", readable(self.k_v * dt)),
            ));
        }
        Ok(())
    }
}
