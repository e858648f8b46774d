//! `[formation]`: forming (phase 1) and keeping (phase 2) the polygon,
//! and the adaptive radius.

use super::error::{
    each, finite, finite_non_negative, finite_positive, invalid, non_negative, positive,
    ScenarioError,
};
use super::tracking::TrackingConfig;
use serde::{Deserialize, Serialize};

/// Phase-1 method (see `fleet_coordinator::forming`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Forming {
    /// Deviated cyclic pursuit of holonomic virtual points with radius
    /// regulation; each vehicle tracks its point (eqs 25-27).
    VirtualPursuit,
    /// The paper's unicycle cyclic pursuit (eqs 9-11) with the radius
    /// regulated through the gain k_v.
    Pursuit,
}
/// Whether the polygon shrinks to fit narrow water (beyond the paper; see
/// `fleet_coordinator::water`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FitWater {
    /// On for gridded terrain, which has edges and may have land; off on
    /// the analytic fields (the paper's runs).
    Auto,
    On,
    Off,
}

/// Forming (phase 1) and keeping (phase 2) the polygon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationConfig {
    /// Desired radius r_P.
    pub radius: f64,
    /// How phase 1 forms the polygon: `virtual-pursuit` (default, robust)
    /// or `pursuit` (the paper's unicycle cyclic pursuit, eqs 9-11).
    pub forming: Forming,
    /// Gain k of the deviated cyclic pursuit of the virtual points, 1/s.
    pub virtual_pursuit_gain: f64,
    /// Time scale of cyclic pursuit: k_ω of eq 10 (k_v follows from the
    /// critical ratio k_v/k_ω = π/(2N sin(π/N))).
    pub pursuit_k_omega: f64,
    /// Gain of the radius regulation added to pursuit (see vehicle::pursuit).
    pub pursuit_radius_gain: f64,
    /// Shape error (RMS angle error, rad, and RMS relative radius spread)
    /// below which pursuit has formed the polygon.
    pub shape_threshold: f64,
    /// How long the shape must stay below the threshold, s.
    pub shape_hold: f64,
    /// Longest time spent in pursuit before switching anyway, s.
    pub pursuit_timeout: f64,
    /// β1, β2, β3 of eq 15 (radial, side-equalising, centre-translation).
    pub beta_radial: f64,
    pub beta_side: f64,
    pub beta_centre: f64,
    /// Saturation u0 of η(u) = u0 tanh(u/u0); 0 means η = identity.
    pub eta_saturation: f64,
    /// c of eq 29 (leader path speed scale).
    pub leader_speed: f64,
    /// α_i of eq 29: leader waits for a lagging vehicle, 1/units.
    pub leader_wait: f64,
    /// α_0 of eq 30: the virtual centre slows while out of shape, 1/units.
    pub centre_wait: f64,
    /// Add the virtual centre's velocity to every leader (docs/method.md §4).
    pub feed_forward: bool,
    /// Adaptive formation size (beyond the paper): `[r_min, r_max]`, units;
    /// absent = fixed radius. See `fleet_coordinator::adaptive`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive_radius: Option<[f64; 2]>,
    /// Predicted centre error the adaptive radius aims at, × `radius`.
    pub adaptive_error: f64,
    /// Largest rate of change of the adaptive radius, × `radius` per s.
    pub adaptive_rate: f64,
    /// Weight of the readings' scatter in the adaptive radius (see
    /// `fleet_coordinator::adaptive`); 0 sizes for the bias alone.
    pub adaptive_noise: f64,
    /// Shrink the polygon where the coast or the grid's edge holds a
    /// vehicle back, and grow it back where there is room: `auto` (on for
    /// gridded terrain), `on`, `off`.
    pub fit_water: FitWater,
    /// The smallest radius fitting the water shrinks to, × `radius`.
    pub water_min_radius: f64,
}

impl FormationConfig {
    /// The smallest radius whose safety circle (eq 57) is not empty.
    pub fn safety_margin_floor(&self, t: &TrackingConfig) -> f64 {
        t.safety_margin.max(0.0)
    }
}
impl Default for FormationConfig {
    fn default() -> Self {
        FormationConfig {
            radius: 100.0,
            forming: Forming::VirtualPursuit,
            virtual_pursuit_gain: 1.0,
            pursuit_k_omega: 1.0,
            pursuit_radius_gain: 1.0,
            shape_threshold: 0.01,
            shape_hold: 1.0,
            pursuit_timeout: 30.0,
            beta_radial: 2.0,
            beta_side: 2.0,
            beta_centre: 2.0,
            eta_saturation: 0.0,
            leader_speed: 1.0,
            leader_wait: 0.0,
            centre_wait: 1e-4,
            feed_forward: true,
            adaptive_radius: None,
            adaptive_error: 0.005,
            adaptive_rate: 0.2,
            adaptive_noise: 0.16,
            fit_water: FitWater::Auto,
            water_min_radius: 0.25,
        }
    }
}

impl FormationConfig {
    /// The tracking section is read for the trace's safety margin, which
    /// the adaptive radius's minimum must exceed.
    pub(super) fn validate(&self, tracking: &TrackingConfig) -> Result<(), ScenarioError> {
        each(
            &[
                ("formation.radius", self.radius),
                ("formation.pursuit_k_omega", self.pursuit_k_omega),
                ("formation.virtual_pursuit_gain", self.virtual_pursuit_gain),
                ("formation.shape_threshold", self.shape_threshold),
                ("formation.leader_speed", self.leader_speed),
            ],
            positive,
        )?;
        each(
            &[
                ("formation.pursuit_radius_gain", self.pursuit_radius_gain),
                ("formation.shape_hold", self.shape_hold),
                ("formation.pursuit_timeout", self.pursuit_timeout),
                ("formation.eta_saturation", self.eta_saturation),
                ("formation.leader_wait", self.leader_wait),
                ("formation.centre_wait", self.centre_wait),
            ],
            non_negative,
        )?;
        each(
            &[
                ("formation.beta_radial", self.beta_radial),
                ("formation.beta_side", self.beta_side),
                ("formation.beta_centre", self.beta_centre),
            ],
            finite,
        )?;
        self.validate_adaptive(tracking)?;
        self.validate_water()
    }

    /// `water_min_radius`: in (0, 1].
    fn validate_water(&self) -> Result<(), ScenarioError> {
        let m = self.water_min_radius;
        if !(m.is_finite() && m > 0.0 && m <= 1.0) {
            return Err(invalid(
                "formation.water_min_radius",
                format!("must be in (0, 1] (a fraction of formation.radius), got {m}"),
            ));
        }
        Ok(())
    }

    /// The keys of the adaptive radius (beyond the paper).
    fn validate_adaptive(&self, tracking: &TrackingConfig) -> Result<(), ScenarioError> {
        finite_non_negative("formation.adaptive_noise", self.adaptive_noise)?;
        each(
            &[
                ("formation.adaptive_error", self.adaptive_error),
                ("formation.adaptive_rate", self.adaptive_rate),
            ],
            finite_positive,
        )?;
        let Some([lo, hi]) = self.adaptive_radius else {
            return Ok(());
        };
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(invalid(
                "formation.adaptive_radius",
                format!("must be [MIN, MAX] with 0 < MIN ≤ MAX, got [{lo}, {hi}]"),
            ));
        }
        if lo < self.safety_margin_floor(tracking) {
            return Err(invalid(
                "formation.adaptive_radius",
                format!(
                    "MIN = {lo} must exceed the trace's safety margin tracking.safety_margin = {} \
                     (the safety circle would be empty)",
                    tracking.safety_margin
                ),
            ));
        }
        Ok(())
    }
}
