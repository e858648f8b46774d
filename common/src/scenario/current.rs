//! `[current]`: the water's motion.

use super::error::{each, finite, invalid, ScenarioError};
use super::{resolve_file, Scenario};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

/// The water's motion, the sum of a steady uniform part and optional tidal,
/// vortex and shear parts (docs/ocean.md). The world moves every vehicle by
/// its through-water motion plus this current; the vehicles are not told.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurrentConfig {
    /// Steady uniform current (east, north), units/s.
    pub velocity: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tidal: Option<TidalCurrent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vortex: Option<VortexCurrent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear: Option<ShearCurrent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridCurrent>,
}

impl Default for CurrentConfig {
    fn default() -> Self {
        CurrentConfig {
            velocity: [0.0, 0.0],
            tidal: None,
            vortex: None,
            shear: None,
            grid: None,
        }
    }
}

/// A current given on a pair of grids, its east (`u`) and north (`v`)
/// components, in any format the terrain reader takes, on the same cells
/// (docs/ocean.md). Bilinear between cell centres; zero on NODATA and off
/// the grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridCurrent {
    /// The east component's grid file (relative to the scenario file).
    pub u: String,
    /// The north component's grid file.
    pub v: String,
    /// Multiplies both components into units/s (e.g. 0.01 for cm/s).
    #[serde(default = "one")]
    pub scale: f64,
    /// For NetCDF files (`u` and `v` may name the same file): the
    /// variables of the east and north components (e.g. `uo`, `vo`), and
    /// the depth level; a variable with a `time` dimension is a current
    /// that changes in time (docs/ocean.md "Model output").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_var: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_var: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<f64>,
}

fn one() -> f64 {
    1.0
}
impl Scenario {
    /// Makes the current's grid files absolute against `base` (the
    /// scenario file's folder), so that the scenario written into a run
    /// directory names the same files.
    pub fn resolve_current_files(&mut self, base: &std::path::Path) {
        if let Some(g) = self.current.as_mut().and_then(|c| c.grid.as_mut()) {
            g.u = resolve_file(&g.u, base);
            g.v = resolve_file(&g.v, base);
        }
    }
}

/// A spatially uniform tidal stream:
/// `amplitude · cos(2π t / period + phase) · (cos direction, sin direction)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TidalCurrent {
    /// Direction of the flood stream, rad (0 = +x, counter-clockwise).
    pub direction: f64,
    /// Peak speed, units/s.
    pub amplitude: f64,
    /// Period, s (> 0).
    pub period: f64,
    /// Phase at t = 0, rad.
    #[serde(default)]
    pub phase: f64,
}

/// A Lamb–Oseen vortex: azimuthal speed
/// `speed · (r_m/r)(1 - e^{-α r²/r_m²}) / (1 - e^{-α})`, α = 1.25643, which
/// peaks at exactly `speed` on the circle of radius `radius` = r_m and falls
/// off as 1/r outside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VortexCurrent {
    pub centre: [f64; 2],
    /// Peak azimuthal speed, units/s; > 0 turns counter-clockwise.
    pub speed: f64,
    /// Radius of the peak, units (> 0).
    pub radius: f64,
}

/// A shear layer: flow along `direction` at `speed · tanh(η / width)`, η
/// the signed distance from the line through `centre` along `direction`
/// (positive on its left).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearCurrent {
    /// Direction of the flow on the left of the line, rad.
    pub direction: f64,
    /// Speed far from the line, units/s.
    pub speed: f64,
    pub centre: [f64; 2],
    /// Half-width of the layer, units (> 0).
    pub width: f64,
}

impl CurrentConfig {
    /// An upper bound of the current's speed anywhere, at any time.
    pub fn max_speed(&self) -> f64 {
        let [u, v] = self.velocity;
        (u * u + v * v).sqrt()
            + self.tidal.as_ref().map_or(0.0, |t| t.amplitude.abs())
            + self.vortex.as_ref().map_or(0.0, |w| w.speed.abs())
            + self.shear.as_ref().map_or(0.0, |s| s.speed.abs())
    }
}

impl CurrentConfig {
    /// `v_max` is the vehicles' top speed: a vehicle must be able to make
    /// way against the current.
    pub(super) fn validate(&self, v_max: f64) -> Result<(), ScenarioError> {
        if let Some(g) = &self.grid {
            for (key, file) in [("current.grid.u", &g.u), ("current.grid.v", &g.v)] {
                if file.trim().is_empty() {
                    return Err(invalid(key, "the grid file's path is empty"));
                }
            }
        }
        each(&self.numbers(), finite)?;
        self.validate_parts()?;
        self.validate_against(v_max)
    }

    /// Every number of the section, with its key.
    fn numbers(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![
            ("current.velocity", self.velocity[0]),
            ("current.velocity", self.velocity[1]),
        ];
        if let Some(g) = &self.grid {
            v.push(("current.grid.scale", g.scale));
        }
        if let Some(t) = &self.tidal {
            v.extend([
                ("current.tidal.direction", t.direction),
                ("current.tidal.amplitude", t.amplitude),
                ("current.tidal.period", t.period),
                ("current.tidal.phase", t.phase),
            ]);
        }
        if let Some(w) = &self.vortex {
            v.extend([
                ("current.vortex.centre", w.centre[0]),
                ("current.vortex.centre", w.centre[1]),
                ("current.vortex.speed", w.speed),
                ("current.vortex.radius", w.radius),
            ]);
        }
        if let Some(s) = &self.shear {
            v.extend([
                ("current.shear.direction", s.direction),
                ("current.shear.speed", s.speed),
                ("current.shear.centre", s.centre[0]),
                ("current.shear.centre", s.centre[1]),
                ("current.shear.width", s.width),
            ]);
        }
        v
    }

    /// The lengths and periods of the parts, and the tide's amplitude.
    fn validate_parts(&self) -> Result<(), ScenarioError> {
        let mut positive: Vec<(&str, f64)> = Vec::new();
        if let Some(t) = &self.tidal {
            positive.push(("current.tidal.period", t.period));
        }
        if let Some(w) = &self.vortex {
            positive.push(("current.vortex.radius", w.radius));
        }
        if let Some(s) = &self.shear {
            positive.push(("current.shear.width", s.width));
        }
        for (key, v) in positive {
            if v <= 0.0 {
                return Err(invalid(key, format!("must be > 0, got {}", readable(v))));
            }
        }
        if let Some(t) = &self.tidal {
            if t.amplitude < 0.0 {
                return Err(invalid(
                    "current.tidal.amplitude",
                    format!(
                        "must be ≥ 0 (reverse the stream with `phase` or `direction`), got {}",
                        readable(t.amplitude)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Each part, and their sum, slower than the vehicles.
    fn validate_against(&self, v_max: f64) -> Result<(), ScenarioError> {
        let [u, v] = self.velocity;
        let parts = [
            ("current.velocity", (u * u + v * v).sqrt()),
            (
                "current.tidal.amplitude",
                self.tidal.as_ref().map_or(0.0, |t| t.amplitude.abs()),
            ),
            (
                "current.vortex.speed",
                self.vortex.as_ref().map_or(0.0, |w| w.speed.abs()),
            ),
            (
                "current.shear.speed",
                self.shear.as_ref().map_or(0.0, |s| s.speed.abs()),
            ),
        ];
        for (key, speed) in parts {
            if speed >= v_max {
                return Err(invalid(
                    key,
                    format!(
                        "a current of {speed} units/s is not slower than the vehicles \
                         (vehicle.v_max = {v_max}): they could not make way against it"
                    ),
                ));
            }
        }
        if self.max_speed() >= v_max {
            return Err(invalid(
                "current",
                format!(
                    "the parts of the current add up to {} units/s, not slower than the \
                     vehicles (vehicle.v_max = {v_max})",
                    self.max_speed()
                ),
            ));
        }
        Ok(())
    }
}
