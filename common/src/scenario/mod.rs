//! The scenario: everything a run depends on, parsed strictly from TOML
//! (`deny_unknown_fields`) and validated, so that a bad file gets one error
//! naming the offending key. Each section of the file is a module here
//! that owns its type, its defaults and its validation; this module holds
//! the whole and the checks that span sections.
//!
//! Units: lengths in field units (metres on real bathymetry), times in s,
//! angles in rad, speeds in units/s, turn rates in rad/s.

mod builtin;
mod comms;
mod current;
mod error;
mod field_motion;
mod formation;
mod keys;
mod navigation;
mod onboard;
mod output;
mod sensor;
mod start;
mod survey;
mod terrain;
#[cfg(test)]
mod tests;
mod tracking;
mod vehicle;

pub use builtin::BUILTIN_NAMES;
pub use comms::{
    setpoint_bits, Access, CommsConfig, Coordination, LinkModelKind, LossCurve, Node, CRC_BITS,
    REPORT_BITS, SETPOINT_ENTRY_BITS, SETPOINT_HEADER_BITS,
};
pub use current::{CurrentConfig, GridCurrent, ShearCurrent, TidalCurrent, VortexCurrent};
pub use error::ScenarioError;
pub use field_motion::FieldMotionConfig;
pub use formation::{FitWater, FormationConfig, Forming};
pub use keys::parse_value;
pub use navigation::NavigationConfig;
pub use onboard::OnboardConfig;
pub use output::{OutputConfig, AUTO_ROW_TICKS};
pub use sensor::{NoiseKind, SensorConfig};
pub use start::StartConfig;
pub use survey::{LaneLayout, LevelsConfig, Pattern, SurveyConfig};
pub use terrain::{TerrainConfig, TerrainKind};
pub use tracking::{ControlForm, Strategy, TrackingConfig};
pub use vehicle::VehicleConfig;

use crate::decimal::readable;
use error::{invalid, positive};
use serde::{Deserialize, Serialize};

/// Largest fleet the message formats carry.
pub const MAX_VEHICLES: usize = 64;

/// A whole run's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name used in the run directory and the summary.
    pub name: String,
    /// Master seed: vehicle placement, sensor noise, the rugged lattice.
    pub seed: u64,
    /// Number of vehicles N (3..=MAX_VEHICLES).
    pub vehicles: usize,
    /// Isocline level c_d to track.
    pub level: f64,
    /// Simulated duration, s.
    pub duration: f64,
    /// Control period and integration step, s.
    pub dt: f64,
    pub terrain: TerrainConfig,
    pub start: StartConfig,
    pub vehicle: VehicleConfig,
    pub sensor: SensorConfig,
    pub formation: FormationConfig,
    pub tracking: TrackingConfig,
    /// The water's motion (docs/ocean.md); absent = still water.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentConfig>,
    /// On-board options beyond the paper (docs/ocean.md); all off by default.
    #[serde(skip_serializing_if = "OnboardConfig::is_default")]
    pub onboard: OnboardConfig,
    /// Navigation error (docs/ocean.md); absent = every vehicle knows
    /// exactly where it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub navigation: Option<NavigationConfig>,
    /// A field that moves (docs/ocean.md); absent = a frozen field.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_motion: Option<FieldMotionConfig>,
    /// The links between vehicles and coordinator (docs/comms.md); absent =
    /// `ideal`, today's immediate lossless links.
    #[serde(skip_serializing_if = "CommsConfig::is_default")]
    pub comms: CommsConfig,
    /// A survey mission (docs/survey.md); absent = track the one isocline
    /// of `level`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub survey: Option<SurveyConfig>,
    /// How many ticks the run directory keeps (docs/long-missions.md);
    /// absent = every tick of a run of up to 200,000 ticks.
    #[serde(skip_serializing_if = "OutputConfig::is_default")]
    pub output: OutputConfig,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "paper-fig5a".into(),
            seed: 1,
            vehicles: 5,
            level: 4000.0,
            duration: 60.0,
            dt: 0.01,
            terrain: TerrainConfig::default(),
            start: StartConfig::default(),
            vehicle: VehicleConfig::default(),
            sensor: SensorConfig::default(),
            formation: FormationConfig::default(),
            tracking: TrackingConfig::default(),
            current: None,
            onboard: OnboardConfig::default(),
            navigation: None,
            field_motion: None,
            comms: CommsConfig::default(),
            survey: None,
            output: OutputConfig::default(),
        }
    }
}

impl Scenario {
    /// Whether the formation shrinks to fit narrow water
    /// (`formation.fit_water`; `auto` is on for gridded terrain).
    pub fn fits_water(&self) -> bool {
        match self.formation.fit_water {
            FitWater::On => true,
            FitWater::Off => false,
            FitWater::Auto => self.terrain.kind == TerrainKind::Grid,
        }
    }

    /// The radius of the smallest formation the fleet flies: the one that
    /// measures which stretch of an open isocline it can reach. The
    /// nominal radius, or its `water_min_radius` share when it fits the
    /// water.
    pub fn reach_radius(&self) -> f64 {
        if self.fits_water() {
            self.formation.radius * self.formation.water_min_radius
        } else {
            self.formation.radius
        }
    }

    /// Parses a scenario from TOML text; unknown keys are errors. Keys left
    /// out take the defaults of `paper-fig5a`. The result is validated.
    pub fn from_toml(text: &str) -> Result<Scenario, ScenarioError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            ScenarioError::Parse {
                line,
                message: e.message().to_string(),
            }
        })?;
        sc.validate()?;
        Ok(sc)
    }

    /// This scenario with `key` (a dotted path, `tracking.beta1`) set to
    /// `value` (a TOML value: `0.5`, `true`, `"sigmoid"`, `[1, 2]`; a bare
    /// word is a string), checked as a scenario file is: an unknown key, a
    /// value of the wrong type or out of range is an error naming the key.
    pub fn with_value(&self, key: &str, value: &str) -> Result<Scenario, ScenarioError> {
        self.with_values(&[(key.to_string(), parse_value(key, value)?)])
    }

    /// This scenario with every `(key, value)` pair set, in order, and then
    /// validated once: the pairs may depend on each other in any order
    /// (`comms.model = "acoustic"` and `comms.coordinator = "vehicle-0"`
    /// are valid together, whichever comes first). An unknown key or a
    /// value of the wrong type is an error naming that pair's key; a value
    /// out of range, one naming the key the validation finds. The run
    /// options' spellings are taken too (`tracking.bias_correction = "on"`,
    /// `formation.adaptive_radius = "off"`).
    pub fn with_values(&self, pairs: &[(String, toml::Value)]) -> Result<Scenario, ScenarioError> {
        let mut table = keys::to_table(self);
        for (key, value) in pairs {
            keys::set_key(&mut table, key, value.clone())?;
            // The pair's own key and type, judged now, so that the error
            // names it rather than the first key the whole table fails on.
            keys::strict(table.clone()).map_err(|e| invalid(key, e))?;
        }
        let sc = keys::strict(table).map_err(|message| ScenarioError::Parse {
            line: None,
            message,
        })?;
        sc.validate()?;
        Ok(sc)
    }

    /// Serialises to TOML (round-trips through [`Scenario::from_toml`]).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The ratio of pursuit gains at which the regular polygon neither grows
    /// nor shrinks: k_v/k_ω = π / (2N sin(π/N)) (docs/method.md §3).
    pub fn critical_pursuit_ratio(n: usize) -> f64 {
        let n = n as f64;
        std::f64::consts::PI / (2.0 * n * (std::f64::consts::PI / n).sin())
    }

    /// Number of control ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// Ticks between two ticks whose rows the run directory keeps (1:
    /// every tick; `[output]`).
    pub fn row_every(&self) -> u64 {
        self.output
            .row_every(self.ticks(), self.dt, self.survey.is_some())
    }

    /// Ticks between two ticks whose accepted messages `bus.rec` keeps.
    pub fn record_every(&self) -> u64 {
        self.output
            .record_every(self.ticks(), self.dt, self.survey.is_some())
    }

    /// Checks every value that a run depends on; the error names the key.
    /// The top-level keys first, then each section in the file's order,
    /// each given the keys of other sections it depends on.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        error::finite("level", self.level)?;
        positive("duration", self.duration)?;
        positive("dt", self.dt)?;
        if self.vehicles < 3 || self.vehicles > MAX_VEHICLES {
            return Err(invalid(
                "vehicles",
                format!(
                    "must be between 3 and {MAX_VEHICLES} (a polygon needs three), got {}",
                    self.vehicles
                ),
            ));
        }
        let ticks = self.duration / self.dt;
        if ticks > 1e9 {
            return Err(invalid(
                "duration",
                format!("duration/dt = {} ticks is more than 10^9", readable(ticks)),
            ));
        }
        self.terrain.validate()?;
        self.start.validate()?;
        self.vehicle.validate(self.dt)?;
        self.sensor.validate()?;
        self.formation.validate(&self.tracking)?;
        self.tracking.validate(self.dt)?;
        self.onboard.validate()?;
        if let Some(c) = &self.current {
            c.validate(self.vehicle.v_max)?;
        }
        if let Some(n) = &self.navigation {
            n.validate(self.dt)?;
        }
        if let Some(m) = &self.field_motion {
            m.validate(self.vehicle.v_max)?;
        }
        self.comms.validate(self.vehicles)?;
        if let Some(s) = &self.survey {
            s.validate()?;
        }
        self.output.validate(self.dt)?;
        Ok(())
    }
}

/// `file` made absolute against `base` (canonical where it exists).
pub fn resolve_file(file: &str, base: &std::path::Path) -> String {
    let p = std::path::Path::new(file);
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    };
    std::fs::canonicalize(&abs)
        .unwrap_or(abs)
        .to_string_lossy()
        .into_owned()
}
