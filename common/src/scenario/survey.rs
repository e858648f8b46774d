//! `[survey]`: a survey mission, a ladder of isoclines charted one after the
//! other (`pattern = "isoclines"`) or parallel transects over a region
//! (`pattern = "lawnmower"`), the baseline it is compared with
//! (docs/survey.md).

use super::error::{finite_positive, invalid, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

/// The survey's pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Track each level of the ladder in turn, climbing or descending along
    /// the reconstructed gradient between them.
    #[default]
    Isoclines,
    /// Parallel transects over the survey's region.
    Lawnmower,
}

impl Pattern {
    /// As in the scenario file and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Pattern::Isoclines => "isoclines",
            Pattern::Lawnmower => "lawnmower",
        }
    }
}

/// How a lawnmower's vehicles share the lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LaneLayout {
    /// The lanes split into one contiguous strip per vehicle, each mown on
    /// its own.
    #[default]
    OneLaneEach,
    /// All vehicles side by side, `lane_spacing` apart, a pass covering as
    /// many lanes as there are vehicles.
    LineAbreast,
}

/// The levels of a survey: a list, a range, or a vertical resolution over
/// the field's range (field units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LevelsRaw", into = "LevelsRaw")]
pub enum LevelsConfig {
    /// `levels = [550.0, 600.0, 650.0]`.
    List(Vec<f64>),
    /// `levels = { from = 500.0, to = 700.0, step = 50.0 }`.
    Range { from: f64, to: f64, step: f64 },
    /// `levels = { resolution = 50.0 }`: every multiple strictly inside the
    /// field's range.
    Resolution { resolution: f64 },
}

/// `levels` as written: a list, or a table whose keys say which form.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum LevelsRaw {
    List(Vec<f64>),
    Table(std::collections::BTreeMap<String, f64>),
}

impl TryFrom<LevelsRaw> for LevelsConfig {
    type Error = String;

    fn try_from(raw: LevelsRaw) -> Result<Self, String> {
        let mut t = match raw {
            LevelsRaw::List(v) => return Ok(LevelsConfig::List(v)),
            LevelsRaw::Table(t) => t,
        };
        let form = match t.len() {
            1 => t
                .remove("resolution")
                .map(|resolution| LevelsConfig::Resolution { resolution }),
            3 => match (t.remove("from"), t.remove("to"), t.remove("step")) {
                (Some(from), Some(to), Some(step)) => Some(LevelsConfig::Range { from, to, step }),
                _ => None,
            },
            _ => None,
        };
        form.ok_or_else(|| {
            "levels must be a list of numbers, { from = A, to = B, step = S } or \
             { resolution = R }"
                .to_string()
        })
    }
}

impl From<LevelsConfig> for LevelsRaw {
    fn from(l: LevelsConfig) -> Self {
        match l {
            LevelsConfig::List(v) => LevelsRaw::List(v),
            LevelsConfig::Range { from, to, step } => LevelsRaw::Table(
                [("from", from), ("to", to), ("step", step)]
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v))
                    .collect(),
            ),
            LevelsConfig::Resolution { resolution } => {
                LevelsRaw::Table([("resolution".to_string(), resolution)].into())
            }
        }
    }
}

/// The `[survey]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurveyConfig {
    pub pattern: Pattern,
    /// The ladder (isoclines), and the isobaths a lawnmower's chart is
    /// measured at; visited in the order that keeps transits short.
    pub levels: LevelsConfig,
    /// The path budget summed over the vehicles, km: the survey ends once
    /// it is spent; absent = no budget.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget_km: Option<f64>,
    /// Lawnmower: the distance between lanes, field units; absent = the
    /// spacing whose plan's path is `match_path_km`, or the formation
    /// radius.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lane_spacing: Option<f64>,
    /// Lawnmower: the path (km, summed over the vehicles) the lane spacing
    /// is chosen for when none is given (`--match-path` sets it from an
    /// isocline survey's run directory).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub match_path_km: Option<f64>,
    /// Lawnmower: the direction the lanes run, rad from east
    /// (counter-clockwise).
    pub lane_angle: f64,
    pub layout: LaneLayout,
    /// The survey's region `[x0, y0, x1, y1]` (field units): the lawnmower
    /// covers it, and both patterns are judged over it. Absent = the
    /// bounding box of the ladder's true isolines grown by the formation
    /// radius, within the terrain (filled in before the run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<[f64; 4]>,
    /// The map's cell size, field units; absent = the terrain grid's own
    /// cells (an analytic field: a fifth of the formation radius).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map_cell: Option<f64>,
    /// Lawnmower: each strip's waypoints (lane ends and the coast where a
    /// lane meets land), in order, field units; filled in before the run
    /// from the region, the spacing and the terrain's water, so every
    /// process flies the same lanes. Empty = planned from the region alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lanes: Vec<Vec<[f64; 2]>>,
}

impl Default for SurveyConfig {
    fn default() -> Self {
        SurveyConfig {
            pattern: Pattern::Isoclines,
            levels: LevelsConfig::List(Vec::new()),
            budget_km: None,
            lane_spacing: None,
            match_path_km: None,
            lane_angle: 0.0,
            layout: LaneLayout::OneLaneEach,
            region: None,
            map_cell: None,
            lanes: Vec::new(),
        }
    }
}

impl SurveyConfig {
    /// The numbers of the section; the levels against the field's range are
    /// checked with the terrain, before the run.
    pub(super) fn validate(&self) -> Result<(), ScenarioError> {
        match &self.levels {
            LevelsConfig::List(v) if v.is_empty() => {
                return Err(invalid(
                    "survey.levels",
                    "no levels: give a list (levels = [550.0, 600.0]), a range \
                     (levels = { from = 500.0, to = 700.0, step = 50.0 }) or a resolution \
                     (levels = { resolution = 50.0 })",
                ))
            }
            LevelsConfig::List(v) => {
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(invalid(
                        "survey.levels",
                        format!("must be finite numbers, got {}", readable(*x)),
                    ));
                }
            }
            LevelsConfig::Range { from, to, step } => {
                for (k, v) in [("from", from), ("to", to), ("step", step)] {
                    if !v.is_finite() {
                        return Err(invalid(
                            &format!("survey.levels.{k}"),
                            format!("must be a finite number, got {}", readable(*v)),
                        ));
                    }
                }
                if *step == 0.0 {
                    return Err(invalid(
                        "survey.levels.step",
                        "must not be 0 (the distance between two levels)",
                    ));
                }
            }
            LevelsConfig::Resolution { resolution } => {
                finite_positive("survey.levels.resolution", *resolution)?
            }
        }
        if let Some(b) = self.budget_km {
            finite_positive("survey.budget_km", b)?;
        }
        if let Some(s) = self.lane_spacing {
            finite_positive("survey.lane_spacing", s)?;
        }
        if let Some(p) = self.match_path_km {
            finite_positive("survey.match_path_km", p)?;
        }
        if let Some(c) = self.map_cell {
            finite_positive("survey.map_cell", c)?;
        }
        if self
            .lanes
            .iter()
            .flatten()
            .flatten()
            .any(|v| !v.is_finite())
        {
            return Err(invalid("survey.lanes", "must be finite coordinates"));
        }
        if !self.lane_angle.is_finite() {
            return Err(invalid("survey.lane_angle", "must be a finite angle, rad"));
        }
        if let Some([x0, y0, x1, y1]) = self.region {
            if ![x0, y0, x1, y1].iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
                return Err(invalid(
                    "survey.region",
                    format!("must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1, got [{x0}, {y0}, {x1}, {y1}]"),
                ));
            }
        }
        Ok(())
    }
}
