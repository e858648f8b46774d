//! Scenario and configuration types: everything a run depends on, parsed
//! strictly from TOML (`deny_unknown_fields`) and validated, so that a bad
//! file gets one error naming the offending key.
//!
//! Units: lengths in field units (metres on real bathymetry), times in s,
//! angles in rad, speeds in units/s, turn rates in rad/s.

use crate::decimal::readable;
use serde::{Deserialize, Serialize};
use std::fmt;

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
}

/// Which field the world serves (docs/architecture.md "Terrain input").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// `hills`, `rugged` or `grid`.
    pub kind: TerrainKind,
    /// Grid file for `grid`: an ESRI ASCII grid (`.asc`) or a GeoTIFF
    /// (`.tif`, `.tiff`; docs/terrain.md) (relative paths are relative to the
    /// scenario file, or to the working directory for command-line options).
    pub file: Option<String>,
    /// Seed of the rugged lattice.
    pub rugged_seed: u64,
    /// Half-width of the rugged perturbation (the paper's ±60).
    pub rugged_amplitude: f64,
    /// Lattice spacing of the rugged perturbation, field units.
    pub rugged_cell: f64,
    /// Affine change of the field's units (docs/method.md §12): the world
    /// serves `scale · f + offset` for every reading and for the truth, so
    /// `scale = -1` turns heights into depths and `scale = 0.3048` feet into
    /// metres. `level` is given in the scaled units. `scale` must not be 0.
    pub scale: f64,
    pub offset: f64,
    /// For a grid in longitude and latitude: the origin (0, 0) of the
    /// tangent plane it is projected onto, `[latitude, longitude]` in
    /// degrees; absent = the grid's centre (docs/terrain.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TerrainKind {
    Hills,
    Rugged,
    Grid,
}

/// Where the fleet starts: vehicles uniformly at random in a disc around
/// `centre` with random headings, drawn from the scenario seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    pub centre: [f64; 2],
    /// Radius of the start disc.
    pub spread: f64,
}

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

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseKind {
    Exact,
    Uniform,
    Gaussian,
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
}

impl FormationConfig {
    /// The smallest radius whose safety circle (eq 57) is not empty.
    pub fn safety_margin_floor(&self, t: &TrackingConfig) -> f64 {
        t.safety_margin.max(0.0)
    }
}

/// Isocline reconstruction and the tracking strategy (docs/method.md §7-8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    pub strategy: Strategy,
    /// Form of the control law (docs/method.md §12): `unit-free` (default)
    /// makes the motion independent of the field's units (`a f + b` with
    /// the level `a c + b` moves the fleet exactly as `f`, for any a ≠ 0);
    /// `paper` is the paper's law, whose level climb depends on them.
    pub control: ControlForm,
    /// β1 (normal) and β2 (tangential) of eq 58, units/s.
    pub beta1: f64,
    pub beta2: f64,
    /// β3 of the paper's level-climb fallback of eq 58, 1/(value units² s)
    /// (`control = "paper"` only).
    pub beta3: f64,
    /// Gain of the unit-free level climb, 1/s: the centre climbs at
    /// `climb_gain · |e|`, e the estimated distance to the level
    /// (`control = "unit-free"` only).
    pub climb_gain: f64,
    /// Speed cap of the level climb, units/s.
    pub climb_speed_max: f64,
    /// Distance below which the normal term of strategy 1 is scaled by d/
    /// softening (0 keeps the paper's constant-magnitude normal term).
    pub normal_softening: f64,
    /// Strategy 2 (eqs 61-64): v_N, v_T, ε, Δ, δ.
    pub sigmoid_v_n: f64,
    pub sigmoid_v_t: f64,
    pub sigmoid_epsilon: f64,
    pub sigmoid_delta_band: f64,
    pub sigmoid_delta: f64,
    /// Strategy 3 (eqs 65-68): nominal speed v_n, desired lookahead distance
    /// ρ_T, lookahead length τ_l along γ, heading gain k.
    pub lookahead_v_n: f64,
    pub lookahead_rho: f64,
    pub lookahead_length: f64,
    pub lookahead_k: f64,
    /// Trace step h of eq 56, units.
    pub trace_step: f64,
    pub trace_newton_iters: usize,
    pub trace_max_steps: usize,
    /// m_s of eq 57, units.
    pub safety_margin: f64,
    /// ε of eq 41, units.
    pub edge_eps: f64,
    /// Bias-corrected tracking (beyond the paper): trace the level set of
    /// f̃ minus the interpolation bias predicted by a local quadratic fit
    /// (see `fleet_coordinator::quadfit`). Usable with every strategy.
    /// On by default (it measures better, README "Beyond the paper"); the
    /// paper's built-in scenarios set it off, since they reproduce the paper.
    pub bias_correction: bool,
    /// Window of the quadratic fit (bias correction, adaptive radius), s.
    pub fit_window: f64,
    /// Samples farther than this (× the formation radius) from the centroid
    /// are left out of the fit.
    pub fit_reach: f64,
    /// Rungs of the fit's scale ladder: windows `fit_window · 2^k`, reach
    /// `fit_reach · √(2^k)`, k < fit_levels (chosen per tick by Lepski's
    /// method, see `fleet_coordinator::quadfit::QuadFit`).
    pub fit_levels: usize,
    /// With bias correction: weight s ∈ [0, 1] of the fitted quadratic in
    /// the vertex values, `(1 - s) f_i + s f_fit(q_i)` (s = 1 traces the fit's
    /// own level set; it averages sensor noise over the fit's window).
    pub fit_smoothing: f64,
    /// `gradient-kf`: memory τ of the fading-memory Kalman filter, s.
    pub kf_memory: f64,
    /// `gradient-kf`: tangential speed along the estimated level curve, units/s.
    pub kf_speed: f64,
    /// `gradient-kf`: gain of the normal correction toward the level, 1/s.
    pub kf_normal_gain: f64,
    /// `gradient-kf`: saturation of the normal speed, units/s.
    pub kf_normal_speed_max: f64,
    /// Turn round at the end of an open isocline (one that runs into land
    /// or off the grid): when the fleet stops although the strategy drives
    /// it, the direction of travel is reversed (docs/method.md §13).
    /// Unit-free control only.
    pub turn_at_ends: bool,
    /// The fleet counts as stopped when, over one formation radius of
    /// commanded travel, its centroid moved less than this fraction of it.
    pub turn_stall: f64,
    /// A field that changes with time (docs/method.md §14, docs/ocean.md
    /// "Moving fields"): the quadratic fit also estimates `∂f/∂t` and
    /// `∂∇f/∂t` at the centroid, so that its model is the field of this
    /// tick rather than an average over its window. Turns the fit on.
    /// Off (the frozen field the paper assumes) by default.
    pub field_rate: bool,
    /// Forgetting of the quadratic fit, s: a reading of age a weighs
    /// `exp(-a / fit_memory)`; 0 weighs every reading of the window alike.
    pub fit_memory: f64,
    /// Move the virtual centre with the isocline's estimated velocity
    /// `-∂f/∂t ∇f / ‖∇f‖²` (its normal speed is `-∂f/∂t / ‖∇f‖`), added to
    /// the strategy's velocity in the climb and on the curve. Needs
    /// `field_rate`.
    pub isocline_feed_forward: bool,
    /// Cap of that feed-forward speed, units/s.
    pub isocline_speed_max: f64,
}

/// Form of the tracking control law (docs/method.md §12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlForm {
    /// The paper's law: level climb `β3 (c_d - f̃) ∇f̃`, tangent with higher
    /// values on the left.
    Paper,
    /// Every gain in lengths, speeds and times: level climb by the estimated
    /// distance to the level `(c_d - f̃)/‖∇f̃‖`, direction of travel keeping
    /// the side the fleet came from on the right.
    UnitFree,
}

impl ControlForm {
    pub fn parse(s: &str) -> Option<ControlForm> {
        match s {
            "paper" => Some(ControlForm::Paper),
            "unit-free" => Some(ControlForm::UnitFree),
            _ => None,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            ControlForm::Paper => "paper",
            ControlForm::UnitFree => "unit-free",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    NormalTangent,
    Sigmoid,
    Lookahead,
    /// Baseline beyond the paper: Kalman-filter estimate of value, gradient
    /// and Hessian at the centre and level-curve tracking on it.
    GradientKf,
}

impl Strategy {
    /// Every strategy, in the order of the comparison table.
    pub const ALL: [Strategy; 4] = [
        Strategy::NormalTangent,
        Strategy::Sigmoid,
        Strategy::Lookahead,
        Strategy::GradientKf,
    ];

    pub fn parse(s: &str) -> Option<Strategy> {
        match s {
            "normal-tangent" => Some(Strategy::NormalTangent),
            "sigmoid" => Some(Strategy::Sigmoid),
            "lookahead" => Some(Strategy::Lookahead),
            "gradient-kf" => Some(Strategy::GradientKf),
            _ => None,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Strategy::NormalTangent => "normal-tangent",
            Strategy::Sigmoid => "sigmoid",
            Strategy::Lookahead => "lookahead",
            Strategy::GradientKf => "gradient-kf",
        }
    }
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
        }
    }
}

impl Default for TerrainConfig {
    fn default() -> Self {
        TerrainConfig {
            kind: TerrainKind::Hills,
            file: None,
            rugged_seed: 1,
            rugged_amplitude: 60.0,
            rugged_cell: 5.0,
            scale: 1.0,
            offset: 0.0,
            origin: None,
        }
    }
}

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig {
            centre: [-2300.0, -1100.0],
            spread: 200.0,
        }
    }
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
        }
    }
}

impl Default for TrackingConfig {
    fn default() -> Self {
        TrackingConfig {
            strategy: Strategy::NormalTangent,
            control: ControlForm::UnitFree,
            beta1: 40.0,
            beta2: 400.0,
            beta3: 0.1,
            climb_gain: 0.5,
            climb_speed_max: 400.0,
            normal_softening: 0.0,
            sigmoid_v_n: 200.0,
            sigmoid_v_t: 200.0,
            sigmoid_epsilon: 10.0,
            sigmoid_delta_band: 5.0,
            sigmoid_delta: 1e-5,
            lookahead_v_n: 400.0,
            lookahead_rho: 50.0,
            lookahead_length: 50.0,
            lookahead_k: 5.0,
            trace_step: 5.0,
            trace_newton_iters: 2,
            trace_max_steps: 4000,
            safety_margin: 10.0,
            edge_eps: 1e-6,
            bias_correction: true,
            fit_window: 0.5,
            fit_reach: 3.0,
            fit_levels: 5,
            fit_smoothing: 0.0,
            kf_memory: 0.1,
            kf_speed: 400.0,
            kf_normal_gain: 3.0,
            kf_normal_speed_max: 400.0,
            turn_at_ends: true,
            turn_stall: 0.2,
            field_rate: false,
            fit_memory: 0.0,
            isocline_feed_forward: false,
            isocline_speed_max: 200.0,
        }
    }
}

/// What is wrong with a scenario; the message names the key.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// The TOML did not parse or named an unknown key.
    Parse {
        line: Option<usize>,
        message: String,
    },
    /// A key has a value out of range.
    Invalid { key: String, reason: String },
    /// A named built-in scenario does not exist.
    UnknownName { name: String },
    /// The scenario file could not be read.
    Io { path: String, reason: String },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Parse {
                line: Some(l),
                message,
            } => write!(f, "line {l}: {message}"),
            ScenarioError::Parse {
                line: None,
                message,
            } => write!(f, "{message}"),
            ScenarioError::Invalid { key, reason } => write!(f, "`{key}`: {reason}"),
            ScenarioError::UnknownName { name } => write!(
                f,
                "no scenario file or built-in scenario named `{name}` (built-ins: {})",
                BUILTIN_NAMES.join(", ")
            ),
            ScenarioError::Io { path, reason } => write!(f, "cannot read {path}: {reason}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

fn invalid(key: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.to_string(),
        reason: reason.into(),
    }
}

impl Scenario {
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
        let invalid = |reason: String| ScenarioError::Invalid {
            key: key.to_string(),
            reason,
        };
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(invalid(
                "expected a dotted key such as tracking.beta1".into(),
            ));
        }
        let mut root = toml::Table::try_from(self).expect("a scenario always serialises");
        let mut table = &mut root;
        for p in &parts[..parts.len() - 1] {
            let entry = table
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry
                .as_table_mut()
                .ok_or_else(|| invalid(format!("`{p}` is a value, not a section")))?;
        }
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"));
        let v = match parsed {
            Some(v) => v,
            None if !value.trim().is_empty() => toml::Value::String(value.to_string()),
            None => return Err(invalid("no value: expected KEY=VALUE".into())),
        };
        table.insert(parts[parts.len() - 1].to_string(), v);
        let sc: Scenario = toml::Value::Table(root)
            .try_into()
            .map_err(|e: toml::de::Error| invalid(e.message().to_string()))?;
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

    /// Checks every value that a run depends on; the error names the key.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let finite: [(&str, f64); 44] = [
            ("level", self.level),
            ("terrain.scale", self.terrain.scale),
            ("terrain.offset", self.terrain.offset),
            ("tracking.climb_gain", self.tracking.climb_gain),
            ("duration", self.duration),
            ("dt", self.dt),
            ("terrain.rugged_amplitude", self.terrain.rugged_amplitude),
            ("terrain.rugged_cell", self.terrain.rugged_cell),
            ("start.centre", self.start.centre[0]),
            ("start.centre", self.start.centre[1]),
            ("start.spread", self.start.spread),
            ("vehicle.v_max", self.vehicle.v_max),
            ("vehicle.omega_max", self.vehicle.omega_max),
            ("vehicle.k_v", self.vehicle.k_v),
            ("vehicle.k_omega", self.vehicle.k_omega),
            ("vehicle.bearing_rate_tau", self.vehicle.bearing_rate_tau),
            ("vehicle.hold_radius", self.vehicle.hold_radius),
            ("sensor.noise_level", self.sensor.noise_level),
            ("sensor.bias", self.sensor.bias),
            ("sensor.dropout", self.sensor.dropout),
            ("formation.radius", self.formation.radius),
            ("formation.pursuit_k_omega", self.formation.pursuit_k_omega),
            (
                "formation.virtual_pursuit_gain",
                self.formation.virtual_pursuit_gain,
            ),
            (
                "formation.pursuit_radius_gain",
                self.formation.pursuit_radius_gain,
            ),
            ("formation.shape_threshold", self.formation.shape_threshold),
            ("formation.shape_hold", self.formation.shape_hold),
            ("formation.pursuit_timeout", self.formation.pursuit_timeout),
            ("formation.beta_radial", self.formation.beta_radial),
            ("formation.beta_side", self.formation.beta_side),
            ("formation.beta_centre", self.formation.beta_centre),
            ("formation.eta_saturation", self.formation.eta_saturation),
            ("formation.leader_speed", self.formation.leader_speed),
            ("formation.leader_wait", self.formation.leader_wait),
            ("formation.centre_wait", self.formation.centre_wait),
            ("tracking.beta1", self.tracking.beta1),
            ("tracking.beta2", self.tracking.beta2),
            ("tracking.beta3", self.tracking.beta3),
            ("tracking.climb_speed_max", self.tracking.climb_speed_max),
            ("tracking.normal_softening", self.tracking.normal_softening),
            ("tracking.sigmoid_v_n", self.tracking.sigmoid_v_n),
            ("tracking.sigmoid_v_t", self.tracking.sigmoid_v_t),
            ("tracking.sigmoid_epsilon", self.tracking.sigmoid_epsilon),
            (
                "tracking.sigmoid_delta_band",
                self.tracking.sigmoid_delta_band,
            ),
            ("tracking.sigmoid_delta", self.tracking.sigmoid_delta),
        ];
        let more: [(&str, f64); 7] = [
            ("tracking.lookahead_v_n", self.tracking.lookahead_v_n),
            ("tracking.lookahead_rho", self.tracking.lookahead_rho),
            ("tracking.lookahead_length", self.tracking.lookahead_length),
            ("tracking.lookahead_k", self.tracking.lookahead_k),
            ("tracking.trace_step", self.tracking.trace_step),
            ("tracking.safety_margin", self.tracking.safety_margin),
            ("tracking.edge_eps", self.tracking.edge_eps),
        ];
        for (key, v) in finite.iter().chain(more.iter()) {
            if !v.is_finite() {
                return Err(invalid(
                    key,
                    format!("must be a finite number, got {}", readable(*v)),
                ));
            }
        }
        let positive: [(&str, f64); 13] = [
            (
                "formation.virtual_pursuit_gain",
                self.formation.virtual_pursuit_gain,
            ),
            ("duration", self.duration),
            ("dt", self.dt),
            ("vehicle.v_max", self.vehicle.v_max),
            ("vehicle.omega_max", self.vehicle.omega_max),
            ("vehicle.k_v", self.vehicle.k_v),
            ("vehicle.k_omega", self.vehicle.k_omega),
            ("formation.radius", self.formation.radius),
            ("formation.pursuit_k_omega", self.formation.pursuit_k_omega),
            ("formation.shape_threshold", self.formation.shape_threshold),
            ("formation.leader_speed", self.formation.leader_speed),
            ("tracking.trace_step", self.tracking.trace_step),
            ("terrain.rugged_cell", self.terrain.rugged_cell),
        ];
        for (key, v) in positive {
            if v <= 0.0 {
                return Err(invalid(key, format!("must be > 0, got {}", readable(v))));
            }
        }
        let non_negative: [(&str, f64); 18] = [
            ("start.spread", self.start.spread),
            ("vehicle.bearing_rate_tau", self.vehicle.bearing_rate_tau),
            ("vehicle.hold_radius", self.vehicle.hold_radius),
            ("sensor.noise_level", self.sensor.noise_level),
            ("sensor.dropout", self.sensor.dropout),
            ("terrain.rugged_amplitude", self.terrain.rugged_amplitude),
            (
                "formation.pursuit_radius_gain",
                self.formation.pursuit_radius_gain,
            ),
            ("formation.shape_hold", self.formation.shape_hold),
            ("formation.pursuit_timeout", self.formation.pursuit_timeout),
            ("formation.eta_saturation", self.formation.eta_saturation),
            ("formation.leader_wait", self.formation.leader_wait),
            ("formation.centre_wait", self.formation.centre_wait),
            ("tracking.beta1", self.tracking.beta1),
            ("tracking.beta2", self.tracking.beta2),
            ("tracking.beta3", self.tracking.beta3),
            ("tracking.climb_gain", self.tracking.climb_gain),
            ("tracking.climb_speed_max", self.tracking.climb_speed_max),
            ("tracking.edge_eps", self.tracking.edge_eps),
        ];
        for (key, v) in non_negative {
            if v < 0.0 {
                return Err(invalid(key, format!("must be ≥ 0, got {}", readable(v))));
            }
        }
        if self.vehicles < 3 || self.vehicles > MAX_VEHICLES {
            return Err(invalid(
                "vehicles",
                format!(
                    "must be between 3 and {MAX_VEHICLES} (a polygon needs three), got {}",
                    self.vehicles
                ),
            ));
        }
        if self.vehicle.k_omega * self.dt >= 2.0 {
            return Err(invalid(
                "vehicle.k_omega",
                format!(
                    "k_omega·dt = {}·{} = {} must be < 2 for the discrete heading loop to be stable",
                    self.vehicle.k_omega,
                    self.dt,
                    self.vehicle.k_omega * self.dt
                ),
            ));
        }
        if self.vehicle.k_v * self.dt >= 1.0 {
            return Err(invalid(
                "vehicle.k_v",
                format!(
                    "k_v·dt must be < 1, got {}",
                    readable(self.vehicle.k_v * self.dt)
                ),
            ));
        }
        if self.terrain.scale == 0.0 {
            return Err(invalid(
                "terrain.scale",
                "must not be 0 (it multiplies every field value)",
            ));
        }
        if self.sensor.dropout >= 1.0 {
            return Err(invalid("sensor.dropout", "must be in [0, 1)"));
        }
        if let Some([lat, lon]) = self.terrain.origin {
            if !((-90.0..=90.0).contains(&lat) && (-180.0..=360.0).contains(&lon)) {
                return Err(invalid(
                    "terrain.origin",
                    format!("[{lat}, {lon}] is not [latitude, longitude] in degrees"),
                ));
            }
        }
        let ticks = self.duration / self.dt;
        if ticks > 1e9 {
            return Err(invalid(
                "duration",
                format!("duration/dt = {} ticks is more than 10^9", readable(ticks)),
            ));
        }
        if self.terrain.kind == TerrainKind::Grid && self.terrain.file.is_none() {
            return Err(invalid(
                "terrain.file",
                "a `grid` terrain needs a file (an ESRI ASCII .asc grid or a GeoTIFF .tif/.tiff)",
            ));
        }
        if self.tracking.trace_newton_iters > 20 {
            return Err(invalid("tracking.trace_newton_iters", "must be ≤ 20"));
        }
        if self.tracking.trace_max_steps == 0 || self.tracking.trace_max_steps > 1_000_000 {
            return Err(invalid(
                "tracking.trace_max_steps",
                "must be between 1 and 10^6",
            ));
        }
        self.validate_beyond_paper()?;
        self.validate_ocean()?;
        self.validate_navigation()?;
        self.validate_field_motion()?;
        self.validate_comms()?;
        if !(self.tracking.sigmoid_delta > 0.0 && self.tracking.sigmoid_delta < 0.5) {
            return Err(invalid("tracking.sigmoid_delta", "must be in (0, 0.5)"));
        }
        if self.tracking.sigmoid_delta_band <= 0.0 {
            return Err(invalid("tracking.sigmoid_delta_band", "must be > 0"));
        }
        if self.tracking.lookahead_rho <= 0.0 {
            return Err(invalid("tracking.lookahead_rho", "must be > 0"));
        }
        Ok(())
    }

    /// The keys of bias correction, adaptive radius and `gradient-kf`.
    fn validate_beyond_paper(&self) -> Result<(), ScenarioError> {
        let f = &self.formation;
        let t = &self.tracking;
        if !(f.adaptive_noise.is_finite() && f.adaptive_noise >= 0.0) {
            return Err(invalid(
                "formation.adaptive_noise",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    readable(f.adaptive_noise)
                ),
            ));
        }
        let positive: [(&str, f64); 8] = [
            ("formation.adaptive_error", f.adaptive_error),
            ("formation.adaptive_rate", f.adaptive_rate),
            ("tracking.fit_window", t.fit_window),
            ("tracking.fit_reach", t.fit_reach),
            ("tracking.kf_memory", t.kf_memory),
            ("tracking.kf_speed", t.kf_speed),
            ("tracking.kf_normal_gain", t.kf_normal_gain),
            ("tracking.kf_normal_speed_max", t.kf_normal_speed_max),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    key,
                    format!("must be a finite number > 0, got {}", readable(v)),
                ));
            }
        }
        if !(t.turn_stall > 0.0 && t.turn_stall < 1.0) {
            return Err(invalid(
                "tracking.turn_stall",
                format!("must be in (0, 1), got {}", readable(t.turn_stall)),
            ));
        }
        if !(t.fit_memory.is_finite() && t.fit_memory >= 0.0) {
            return Err(invalid(
                "tracking.fit_memory",
                format!(
                    "must be a finite number of seconds ≥ 0 (0: no forgetting), got {}",
                    readable(t.fit_memory)
                ),
            ));
        }
        if !(t.isocline_speed_max.is_finite() && t.isocline_speed_max > 0.0) {
            return Err(invalid(
                "tracking.isocline_speed_max",
                format!(
                    "must be a finite speed > 0, got {}",
                    readable(t.isocline_speed_max)
                ),
            ));
        }
        if t.isocline_feed_forward && !t.field_rate {
            return Err(invalid(
                "tracking.isocline_feed_forward",
                "needs tracking.field_rate = true (the isocline's velocity comes from the fit's ∂f/∂t)",
            ));
        }
        if !(0.0..=1.0).contains(&t.fit_smoothing) {
            return Err(invalid(
                "tracking.fit_smoothing",
                format!("must be in [0, 1], got {}", readable(t.fit_smoothing)),
            ));
        }
        if !(1..=6).contains(&t.fit_levels) {
            return Err(invalid(
                "tracking.fit_levels",
                format!("must be between 1 and 6, got {}", t.fit_levels),
            ));
        }
        if t.fit_window * (1u64 << (t.fit_levels.clamp(1, 6) - 1)) as f64 / self.dt > 100_000.0 {
            return Err(invalid(
                "tracking.fit_window",
                format!("{} s is more than 10^5 ticks", t.fit_window),
            ));
        }
        if let Some([lo, hi]) = f.adaptive_radius {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(invalid(
                    "formation.adaptive_radius",
                    format!("must be [MIN, MAX] with 0 < MIN ≤ MAX, got [{lo}, {hi}]"),
                ));
            }
            if lo < f.safety_margin_floor(&self.tracking) {
                return Err(invalid(
                    "formation.adaptive_radius",
                    format!(
                        "MIN = {lo} must exceed the trace's safety margin tracking.safety_margin = {} \
                         (the safety circle would be empty)",
                        self.tracking.safety_margin
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Number of control ticks in the run.
    pub fn ticks(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// A built-in scenario by name (docs/method.md §9).
    pub fn builtin(name: &str) -> Option<Scenario> {
        let base = Scenario::default();
        let mut s = match name {
            "paper-fig5a" => base,
            "paper-fig5b" => {
                let mut s = base;
                s.terrain.kind = TerrainKind::Rugged;
                s
            }
            "paper-fig5c" => {
                let mut s = base;
                s.tracking.beta1 = 200.0;
                s
            }
            "paper-fig6a" => {
                let mut s = base;
                s.tracking.strategy = Strategy::Sigmoid;
                // v_T = 200: a loop takes about 53 s.
                s.duration = 80.0;
                s
            }
            "paper-fig6b" => {
                let mut s = base;
                s.tracking.strategy = Strategy::Lookahead;
                s
            }
            _ => return None,
        };
        // The paper's runs reproduce the paper's method.
        s.tracking.bias_correction = false;
        s.tracking.control = ControlForm::Paper;
        s.name = name.to_string();
        Some(s)
    }
}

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
}

fn one() -> f64 {
    1.0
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

impl Scenario {
    /// The keys of `[current]` and `[onboard]`.
    fn validate_ocean(&self) -> Result<(), ScenarioError> {
        let o = &self.onboard;
        if !(o.current_tau.is_finite() && o.current_tau > 0.0) {
            return Err(invalid(
                "onboard.current_tau",
                format!(
                    "must be a finite number > 0, got {}",
                    readable(o.current_tau)
                ),
            ));
        }
        let Some(c) = &self.current else {
            return Ok(());
        };
        let mut finite: Vec<(&str, f64)> = vec![
            ("current.velocity", c.velocity[0]),
            ("current.velocity", c.velocity[1]),
        ];
        if let Some(g) = &c.grid {
            finite.push(("current.grid.scale", g.scale));
            for (key, file) in [("current.grid.u", &g.u), ("current.grid.v", &g.v)] {
                if file.trim().is_empty() {
                    return Err(invalid(key, "the grid file's path is empty"));
                }
            }
        }
        if let Some(t) = &c.tidal {
            finite.extend([
                ("current.tidal.direction", t.direction),
                ("current.tidal.amplitude", t.amplitude),
                ("current.tidal.period", t.period),
                ("current.tidal.phase", t.phase),
            ]);
        }
        if let Some(w) = &c.vortex {
            finite.extend([
                ("current.vortex.centre", w.centre[0]),
                ("current.vortex.centre", w.centre[1]),
                ("current.vortex.speed", w.speed),
                ("current.vortex.radius", w.radius),
            ]);
        }
        if let Some(s) = &c.shear {
            finite.extend([
                ("current.shear.direction", s.direction),
                ("current.shear.speed", s.speed),
                ("current.shear.centre", s.centre[0]),
                ("current.shear.centre", s.centre[1]),
                ("current.shear.width", s.width),
            ]);
        }
        for (key, v) in finite {
            if !v.is_finite() {
                return Err(invalid(
                    key,
                    format!("must be a finite number, got {}", readable(v)),
                ));
            }
        }
        let mut positive: Vec<(&str, f64)> = Vec::new();
        if let Some(t) = &c.tidal {
            positive.push(("current.tidal.period", t.period));
        }
        if let Some(w) = &c.vortex {
            positive.push(("current.vortex.radius", w.radius));
        }
        if let Some(s) = &c.shear {
            positive.push(("current.shear.width", s.width));
        }
        for (key, v) in positive {
            if v <= 0.0 {
                return Err(invalid(key, format!("must be > 0, got {}", readable(v))));
            }
        }
        if let Some(t) = &c.tidal {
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
        // A vehicle must be able to make way against the current.
        let v_max = self.vehicle.v_max;
        let [u, v] = c.velocity;
        let parts = [
            ("current.velocity", (u * u + v * v).sqrt()),
            (
                "current.tidal.amplitude",
                c.tidal.as_ref().map_or(0.0, |t| t.amplitude.abs()),
            ),
            (
                "current.vortex.speed",
                c.vortex.as_ref().map_or(0.0, |w| w.speed.abs()),
            ),
            (
                "current.shear.speed",
                c.shear.as_ref().map_or(0.0, |s| s.speed.abs()),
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
        if c.max_speed() >= v_max {
            return Err(invalid(
                "current",
                format!(
                    "the parts of the current add up to {} units/s, not slower than the \
                     vehicles (vehicle.v_max = {v_max})",
                    c.max_speed()
                ),
            ));
        }
        Ok(())
    }
}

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

impl Scenario {
    /// The keys of `[navigation]`.
    fn validate_navigation(&self) -> Result<(), ScenarioError> {
        let Some(n) = &self.navigation else {
            return Ok(());
        };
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
        if n.fix_interval < self.dt {
            return Err(invalid(
                "navigation.fix_interval",
                format!(
                    "{} s is shorter than a tick (dt = {} s)",
                    n.fix_interval, self.dt
                ),
            ));
        }
        if n.drift_fraction >= 1.0 {
            return Err(invalid("navigation.drift_fraction", "must be < 1"));
        }
        Ok(())
    }
}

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

impl Scenario {
    /// The keys of `[field_motion]`.
    fn validate_field_motion(&self) -> Result<(), ScenarioError> {
        let Some(m) = &self.field_motion else {
            return Ok(());
        };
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
        if speed >= self.vehicle.v_max {
            return Err(invalid(
                "field_motion.velocity",
                format!(
                    "a field moving at {speed} units/s outruns the vehicles (vehicle.v_max = {})",
                    self.vehicle.v_max
                ),
            ));
        }
        Ok(())
    }
}

/// Names of the built-in scenarios.
pub const BUILTIN_NAMES: [&str; 5] = [
    "paper-fig5a",
    "paper-fig5b",
    "paper-fig5c",
    "paper-fig6a",
    "paper-fig6b",
];

/// Which link model carries reports and setpoints (docs/comms.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkModelKind {
    /// Every message arrives at once, never lost (the default).
    Ideal,
    /// Acoustic modems: sound speed, packet time, TDMA or ALOHA, range, loss.
    Acoustic,
}

/// Medium access of the acoustic model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Access {
    /// Fixed slots in `order`, one per sender, repeated every cycle.
    Tdma,
    /// No schedule: each sender picks a random time in every
    /// `aloha_interval`; packets overlapping at a receiver collide.
    Aloha,
}

/// How the coordinator and the vehicles use what the acoustic links bring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coordination {
    /// The coordinator propagates each vehicle from its newest report's
    /// time stamp, and each vehicle its leader point from the broadcast's
    /// (the default).
    DelayAware,
    /// Both use the newest message as it stands: a vehicle is where it last
    /// said it was, a leader point stays where it was sent (for comparison).
    Naive,
}

/// How the loss probability rises from `loss_p0` at range 0 to `loss_max`
/// at `max_range`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossCurve {
    Linear,
    /// A logistic step at `loss_midpoint · max_range`, `loss_width ·
    /// max_range` wide, rescaled to pass through both end points.
    Logistic,
}

/// The `[comms]` section (docs/comms.md). Only `model = "acoustic"` reads
/// the other keys; their ranges are checked whatever the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    pub model: LinkModelKind,
    /// Seed of every loss and access draw; absent = the scenario's seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Speed of sound, m/s.
    pub sound_speed: f64,
    /// Modem bit rate, bit/s: a packet lasts `packet_overhead + bits /
    /// bit_rate` (sizes in docs/comms.md).
    pub bit_rate: f64,
    /// Fixed part of every packet's duration (acquisition, header), s.
    pub packet_overhead: f64,
    /// Duration of every packet, s, instead of the bit-rate rule.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub packet_duration: Option<f64>,
    /// `tdma` (default) or `aloha`.
    pub access: Access,
    /// TDMA slot length, s; a packet and its flight over `max_range` must
    /// fit in one.
    pub slot: f64,
    /// TDMA slot owners in order, `"coordinator"` and `"vehicle-K"`, each
    /// once; absent = the coordinator, then every vehicle by id (the
    /// coordinator's own vehicle has no slot of its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<Vec<String>>,
    /// ALOHA: each sender sends once in every interval of this length, s.
    pub aloha_interval: f64,
    /// Beyond this distance nothing is received, m.
    pub max_range: f64,
    /// Loss probability at range 0 and at `max_range`, in [0, 1].
    pub loss_p0: f64,
    pub loss_max: f64,
    pub loss_curve: LossCurve,
    /// Logistic curve: midpoint and width as fractions of `max_range`.
    pub loss_midpoint: f64,
    pub loss_width: f64,
    /// Where the coordinator runs: `"gateway"` (a fixed surface node at
    /// `gateway`) or `"vehicle-K"` (on vehicle K: its own reports and
    /// setpoints need no modem).
    pub coordinator: String,
    /// Position of the gateway, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gateway: Option<[f64; 2]>,
    /// `delay-aware` (default) or `naive`.
    pub coordination: Coordination,
}

impl Default for CommsConfig {
    fn default() -> Self {
        CommsConfig {
            model: LinkModelKind::Ideal,
            seed: None,
            sound_speed: 1500.0,
            bit_rate: 2400.0,
            packet_overhead: 0.05,
            packet_duration: None,
            access: Access::Tdma,
            slot: 1.0,
            order: None,
            aloha_interval: 6.0,
            max_range: 1000.0,
            loss_p0: 0.0,
            loss_max: 0.2,
            loss_curve: LossCurve::Linear,
            loss_midpoint: 0.7,
            loss_width: 0.1,
            coordinator: "gateway".into(),
            gateway: None,
            coordination: Coordination::DelayAware,
        }
    }
}

/// A node of the acoustic network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Node {
    Coordinator,
    Vehicle(usize),
}

impl Node {
    /// `"coordinator"` or `"vehicle-K"`.
    pub fn parse(s: &str) -> Option<Node> {
        if s == "coordinator" {
            return Some(Node::Coordinator);
        }
        let k = s.strip_prefix("vehicle-")?;
        if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) || k.len() > 4 {
            return None;
        }
        k.parse().ok().map(Node::Vehicle)
    }
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Node::Coordinator => write!(f, "coordinator"),
            Node::Vehicle(k) => write!(f, "vehicle-{k}"),
        }
    }
}

impl CommsConfig {
    pub fn is_default(&self) -> bool {
        *self == CommsConfig::default()
    }

    /// The vehicle the coordinator runs on, or `None` for the gateway.
    /// Call on a validated scenario.
    pub fn host(&self) -> Option<usize> {
        match Node::parse(&self.coordinator) {
            Some(Node::Vehicle(k)) => Some(k),
            _ => None,
        }
    }

    /// The TDMA order as nodes (validated scenarios only).
    pub fn slot_order(&self, vehicles: usize) -> Vec<Node> {
        match &self.order {
            Some(o) => o.iter().filter_map(|s| Node::parse(s)).collect(),
            None => {
                let host = self.host();
                std::iter::once(Node::Coordinator)
                    .chain(
                        (0..vehicles)
                            .filter(|&k| Some(k) != host)
                            .map(Node::Vehicle),
                    )
                    .collect()
            }
        }
    }
}

impl Scenario {
    /// The keys of `[comms]`.
    fn validate_comms(&self) -> Result<(), ScenarioError> {
        let c = &self.comms;
        let positive: [(&str, f64); 6] = [
            ("comms.sound_speed", c.sound_speed),
            ("comms.bit_rate", c.bit_rate),
            ("comms.slot", c.slot),
            ("comms.aloha_interval", c.aloha_interval),
            ("comms.max_range", c.max_range),
            ("comms.loss_width", c.loss_width),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    key,
                    format!("must be a finite number > 0, got {}", readable(v)),
                ));
            }
        }
        if !(c.packet_overhead.is_finite() && c.packet_overhead >= 0.0) {
            return Err(invalid(
                "comms.packet_overhead",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    readable(c.packet_overhead)
                ),
            ));
        }
        if let Some(d) = c.packet_duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(
                    "comms.packet_duration",
                    format!("must be a finite number > 0, got {}", readable(d)),
                ));
            }
        }
        for (key, p) in [("comms.loss_p0", c.loss_p0), ("comms.loss_max", c.loss_max)] {
            if !(0.0..=1.0).contains(&p) {
                return Err(invalid(
                    key,
                    format!("must be in [0, 1], got {}", readable(p)),
                ));
            }
        }
        if c.loss_max < c.loss_p0 {
            return Err(invalid(
                "comms.loss_max",
                format!(
                    "must be ≥ comms.loss_p0 = {} (loss rises with range), got {}",
                    readable(c.loss_p0),
                    readable(c.loss_max)
                ),
            ));
        }
        if !(c.loss_midpoint > 0.0 && c.loss_midpoint < 1.0) {
            return Err(invalid(
                "comms.loss_midpoint",
                format!(
                    "must be in (0, 1) (a fraction of max_range), got {}",
                    readable(c.loss_midpoint)
                ),
            ));
        }
        if let Some([x, y]) = c.gateway {
            if !(x.is_finite() && y.is_finite()) {
                return Err(invalid(
                    "comms.gateway",
                    "must be two finite numbers [x, y]",
                ));
            }
        }
        let n = self.vehicles;
        let site = Node::parse(&c.coordinator);
        match site {
            Some(Node::Coordinator) | None => {
                if c.coordinator != "gateway" {
                    return Err(invalid(
                        "comms.coordinator",
                        format!(
                            "must be \"gateway\" or \"vehicle-K\" with K < {n}, got {:?}",
                            c.coordinator
                        ),
                    ));
                }
            }
            Some(Node::Vehicle(k)) if k >= n => {
                return Err(invalid(
                    "comms.coordinator",
                    format!("vehicle-{k} does not exist (vehicles = {n})"),
                ));
            }
            Some(Node::Vehicle(_)) => {}
        }
        let host = c.host();
        if let Some(order) = &c.order {
            let mut seen = std::collections::BTreeSet::new();
            for s in order {
                let node = match Node::parse(s) {
                    Some(Node::Vehicle(k)) if k >= n => {
                        return Err(invalid(
                            "comms.order",
                            format!("{s} does not exist (vehicles = {n})"),
                        ))
                    }
                    Some(node) => node,
                    None => {
                        return Err(invalid(
                            "comms.order",
                            format!("{s:?} is neither \"coordinator\" nor \"vehicle-K\""),
                        ))
                    }
                };
                if let (Node::Vehicle(k), Some(h)) = (node, host) {
                    if k == h {
                        return Err(invalid(
                            "comms.order",
                            format!(
                                "{s} carries the coordinator: its slot is the \"coordinator\" slot"
                            ),
                        ));
                    }
                }
                if !seen.insert(node) {
                    return Err(invalid("comms.order", format!("{s} appears twice")));
                }
            }
            for node in std::iter::once(Node::Coordinator)
                .chain((0..n).filter(|&k| Some(k) != host).map(Node::Vehicle))
            {
                if !seen.contains(&node) {
                    return Err(invalid("comms.order", format!("{node} has no slot")));
                }
            }
        }
        if c.model == LinkModelKind::Acoustic {
            if host.is_none() && c.gateway.is_none() {
                return Err(invalid(
                    "comms.gateway",
                    "the acoustic model with coordinator = \"gateway\" needs the gateway's position [x, y]",
                ));
            }
            if c.access == Access::Tdma {
                let guard = c.max_range / c.sound_speed;
                for node in c.slot_order(n) {
                    let bits = match node {
                        Node::Coordinator => crate::comms::setpoint_bits(n),
                        Node::Vehicle(_) => crate::comms::REPORT_BITS,
                    };
                    let packet = c
                        .packet_duration
                        .unwrap_or(c.packet_overhead + bits as f64 / c.bit_rate);
                    if packet + guard > c.slot {
                        return Err(invalid(
                            "comms.slot",
                            format!(
                                "{} s is too short for the {node}'s packet ({packet:.3} s) and its \
                                 flight over max_range ({guard:.3} s)",
                                c.slot
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(err: ScenarioError) -> String {
        match err {
            ScenarioError::Invalid { key, .. } => key,
            other => panic!("expected an Invalid error, got {other:?}"),
        }
    }

    #[test]
    fn with_value_sets_any_key_checked_as_a_file_is() {
        let sc = Scenario::builtin("paper-fig5a").unwrap();
        let s = sc.with_value("tracking.beta1", "0.5").unwrap();
        assert_eq!(s.tracking.beta1, 0.5);
        let s = s.with_value("tracking.strategy", "sigmoid").unwrap();
        assert_eq!(s.tracking.strategy, Strategy::Sigmoid);
        let s = s
            .with_value("formation.adaptive_radius", "[60, 140]")
            .unwrap();
        assert_eq!(s.formation.adaptive_radius, Some([60.0, 140.0]));
        let s = s.with_value("seed", "7").unwrap();
        assert_eq!(s.seed, 7);
        // Everything else is untouched.
        assert_eq!(
            s.with_value("seed", &sc.seed.to_string()).unwrap().vehicle,
            sc.vehicle
        );
        let err = |k: &str, v: &str| sc.with_value(k, v).unwrap_err().to_string();
        let e = err("tracking.beta9", "1");
        assert!(
            e.contains("tracking.beta9") && e.contains("unknown field"),
            "{e}"
        );
        let e = err("tracking.beta1", "fast");
        assert!(
            e.contains("tracking.beta1") && e.contains("invalid type"),
            "{e}"
        );
        let e = err("dt", "-1");
        assert!(e.contains("`dt`"), "{e}");
        let e = err("level.x", "1");
        assert!(e.contains("not a section"), "{e}");
        let e = err("tracking..beta1", "1");
        assert!(e.contains("dotted key"), "{e}");
        let e = err("vehicles", "");
        assert!(e.contains("no value"), "{e}");
    }

    #[test]
    fn builtins_validate_and_round_trip() {
        for name in BUILTIN_NAMES {
            let s = Scenario::builtin(name).unwrap();
            s.validate().unwrap();
            let back = Scenario::from_toml(&s.to_toml()).unwrap();
            assert_eq!(back, s, "{name}");
        }
        assert!(Scenario::builtin("nope").is_none());
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let err = Scenario::from_toml("vehicles = 5\n[formation]\nradiuss = 3\n").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("radiuss"), "{msg}");
        assert!(msg.starts_with("line 3"), "{msg}");
    }

    macro_rules! rejects {
        ($name:ident, $text:expr, $key:expr) => {
            #[test]
            fn $name() {
                let err = Scenario::from_toml($text).unwrap_err();
                let msg = err.to_string();
                assert_eq!(key_of(err), $key, "for {:?}", $text);
                assert!(msg.contains($key), "{msg}");
            }
        };
    }
    rejects!(rejects_two_vehicles, "vehicles = 2", "vehicles");
    rejects!(
        rejects_zero_radius,
        "[formation]\nradius = 0.0",
        "formation.radius"
    );
    rejects!(
        rejects_negative_radius,
        "[formation]\nradius = -5.0",
        "formation.radius"
    );
    rejects!(rejects_zero_dt, "dt = 0.0", "dt");
    rejects!(rejects_negative_dt, "dt = -0.01", "dt");
    rejects!(
        rejects_unstable_heading_loop_by_dt,
        "dt = 0.05",
        "vehicle.k_omega"
    );
    rejects!(
        rejects_unstable_heading_loop_by_gain,
        "[vehicle]\nk_omega = 200.0",
        "vehicle.k_omega"
    );
    rejects!(rejects_nan, "level = nan", "level");
    rejects!(
        rejects_infinity,
        "[tracking]\nbeta2 = inf",
        "tracking.beta2"
    );
    rejects!(
        rejects_certain_dropout,
        "[sensor]\ndropout = 1.0",
        "sensor.dropout"
    );
    rejects!(
        rejects_inverted_adaptive_bounds,
        "[formation]\nadaptive_radius = [150.0, 40.0]",
        "formation.adaptive_radius"
    );
    rejects!(
        rejects_adaptive_minimum_inside_the_safety_margin,
        "[formation]\nadaptive_radius = [5.0, 40.0]",
        "formation.adaptive_radius"
    );
    rejects!(
        rejects_zero_fit_window,
        "[tracking]\nfit_window = 0.0",
        "tracking.fit_window"
    );
    rejects!(
        rejects_negative_kf_memory,
        "[tracking]\nkf_memory = -1.0",
        "tracking.kf_memory"
    );
    rejects!(
        rejects_negative_fit_memory,
        "[tracking]\nfit_memory = -2.0",
        "tracking.fit_memory"
    );
    rejects!(
        rejects_zero_isocline_speed_max,
        "[tracking]\nisocline_speed_max = 0.0",
        "tracking.isocline_speed_max"
    );
    rejects!(
        rejects_isocline_feed_forward_without_field_rate,
        "[tracking]\nisocline_feed_forward = true",
        "tracking.isocline_feed_forward"
    );

    #[test]
    fn beyond_paper_keys_round_trip() {
        let mut s = Scenario::default();
        s.formation.adaptive_radius = Some([40.0, 150.0]);
        s.tracking.bias_correction = true;
        s.tracking.strategy = Strategy::GradientKf;
        let back = Scenario::from_toml(&s.to_toml()).unwrap();
        assert_eq!(back, s);
        assert_eq!(Strategy::parse("gradient-kf"), Some(Strategy::GradientKf));
        for st in Strategy::ALL {
            assert_eq!(Strategy::parse(st.as_str()), Some(st));
        }
    }

    rejects!(
        rejects_zero_terrain_scale,
        "[terrain]\nscale = 0.0",
        "terrain.scale"
    );
    rejects!(
        rejects_negative_climb_gain,
        "[tracking]\nclimb_gain = -1.0",
        "tracking.climb_gain"
    );

    #[test]
    fn control_form_defaults_to_unit_free_and_paper_runs_use_the_paper_form() {
        assert_eq!(Scenario::default().tracking.control, ControlForm::UnitFree);
        for name in BUILTIN_NAMES {
            let s = Scenario::builtin(name).unwrap();
            assert_eq!(s.tracking.control, ControlForm::Paper, "{name}");
        }
        let s = Scenario::from_toml(
            "[tracking]\ncontrol = \"paper\"\n[terrain]\nscale = -1.0\noffset = 3.5\n",
        )
        .unwrap();
        assert_eq!(s.tracking.control, ControlForm::Paper);
        assert_eq!((s.terrain.scale, s.terrain.offset), (-1.0, 3.5));
        assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
        for c in [ControlForm::Paper, ControlForm::UnitFree] {
            assert_eq!(ControlForm::parse(c.as_str()), Some(c));
        }
        assert!(Scenario::from_toml("[tracking]\ncontrol = \"metric\"\n").is_err());
    }

    rejects!(
        rejects_grid_without_file,
        "[terrain]\nkind = \"grid\"",
        "terrain.file"
    );

    rejects!(rejects_zero_comms_slot, "[comms]\nslot = 0.0", "comms.slot");
    rejects!(
        rejects_loss_above_one,
        "[comms]\nloss_max = 1.5",
        "comms.loss_max"
    );
    rejects!(
        rejects_negative_loss,
        "[comms]\nloss_p0 = -0.1",
        "comms.loss_p0"
    );
    rejects!(
        rejects_loss_falling_with_range,
        "[comms]\nloss_p0 = 0.5\nloss_max = 0.2",
        "comms.loss_max"
    );
    rejects!(
        rejects_zero_range,
        "[comms]\nmax_range = 0.0",
        "comms.max_range"
    );
    rejects!(
        rejects_zero_sound_speed,
        "[comms]\nsound_speed = 0.0",
        "comms.sound_speed"
    );
    rejects!(
        rejects_bad_coordinator_site,
        "[comms]\ncoordinator = \"boat\"",
        "comms.coordinator"
    );
    rejects!(
        rejects_coordinator_on_missing_vehicle,
        "[comms]\ncoordinator = \"vehicle-5\"",
        "comms.coordinator"
    );
    rejects!(
        rejects_acoustic_gateway_without_position,
        "[comms]\nmodel = \"acoustic\"",
        "comms.gateway"
    );
    rejects!(
        rejects_slot_shorter_than_packet_and_flight,
        "[comms]\nmodel = \"acoustic\"\ngateway = [0.0, 0.0]\nslot = 0.5",
        "comms.slot"
    );
    rejects!(
        rejects_order_missing_a_vehicle,
        "[comms]\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\"]",
        "comms.order"
    );
    rejects!(
        rejects_order_with_duplicate,
        "[comms]\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\", \"vehicle-4\"]",
        "comms.order"
    );
    rejects!(
        rejects_host_vehicle_in_order,
        "[comms]\ncoordinator = \"vehicle-1\"\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\", \"vehicle-4\"]",
        "comms.order"
    );

    #[test]
    fn unknown_link_model_is_a_parse_error_on_its_line() {
        let err = Scenario::from_toml("[comms]\nmodel = \"optical\"\n").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with("line 2") && msg.contains("optical"),
            "{msg}"
        );
        let err = Scenario::from_toml("[comms]\nslots = 1.0\n").unwrap_err();
        assert!(err.to_string().contains("slots"), "{err}");
    }

    #[test]
    fn comms_absent_is_ideal_and_round_trips() {
        let s = Scenario::default();
        assert_eq!(s.comms.model, LinkModelKind::Ideal);
        assert!(!s.to_toml().contains("[comms]"));
        let text = "[comms]\nmodel = \"acoustic\"\ngateway = [10.0, -5.0]\nloss_p0 = 0.05\n\
                    loss_max = 0.3\naccess = \"aloha\"\nloss_curve = \"logistic\"\nseed = 7\n";
        let s = Scenario::from_toml(text).unwrap();
        assert_eq!(s.comms.model, LinkModelKind::Acoustic);
        assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn wrong_type_is_a_parse_error_with_line() {
        let err = Scenario::from_toml("seed = 1\nvehicles = \"five\"\n").unwrap_err();
        match err {
            ScenarioError::Parse { line, message } => {
                assert_eq!(line, Some(2));
                assert!(message.contains("invalid type"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn critical_ratio_matches_closed_form() {
        // N = 4: π/(8 sin(π/4)) = π/(4√2)
        let r = Scenario::critical_pursuit_ratio(4);
        assert!((r - std::f64::consts::PI / (4.0 * 2f64.sqrt())).abs() < 1e-12);
    }
}

#[cfg(test)]
mod ocean_tests {
    use super::*;

    fn rejected_key(text: &str) -> String {
        match Scenario::from_toml(text) {
            Err(ScenarioError::Invalid { key, reason }) => {
                let msg = format!("`{key}`: {reason}");
                assert!(msg.contains(&key), "{msg}");
                key
            }
            other => panic!("expected an Invalid error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn no_current_by_default_and_the_toml_is_unchanged() {
        let s = Scenario::default();
        assert!(s.current.is_none());
        assert!(!s.onboard.current_estimate);
        let t = s.to_toml();
        assert!(!t.contains("current") && !t.contains("onboard"), "{t}");
    }

    #[test]
    fn current_sections_round_trip() {
        let text = "[onboard]\ncurrent_estimate = true\n\
                    [current]\nvelocity = [10.0, -20.0]\n\
                    [current.tidal]\ndirection = 1.0\namplitude = 50.0\nperiod = 20.0\n\
                    [current.vortex]\ncentre = [0.0, 0.0]\nspeed = 30.0\nradius = 500.0\n\
                    [current.shear]\ndirection = 0.5\nspeed = 20.0\ncentre = [1.0, 2.0]\nwidth = 100.0\n";
        let s = Scenario::from_toml(text).unwrap();
        let c = s.current.as_ref().unwrap();
        assert_eq!(c.velocity, [10.0, -20.0]);
        assert_eq!(c.tidal.as_ref().unwrap().phase, 0.0);
        assert!(s.onboard.current_estimate);
        assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn bad_currents_name_their_key() {
        let cases = [
            ("[current]\nvelocity = [600.0, 0.0]", "current.velocity"),
            ("[current]\nvelocity = [nan, 0.0]", "current.velocity"),
            (
                "[current.grid]\nu = \"u.asc\"\nv = \"v.asc\"\nscale = nan",
                "current.grid.scale",
            ),
            ("[current.grid]\nu = \"\"\nv = \"v.asc\"", "current.grid.u"),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 50.0\nperiod = -3.0",
                "current.tidal.period",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 50.0\nperiod = 0.0",
                "current.tidal.period",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = -5.0\nperiod = 10.0",
                "current.tidal.amplitude",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 700.0\nperiod = 10.0",
                "current.tidal.amplitude",
            ),
            (
                "[current.vortex]\ncentre = [0.0, 0.0]\nspeed = 30.0\nradius = 0.0",
                "current.vortex.radius",
            ),
            (
                "[current.vortex]\ncentre = [0.0, 0.0]\nspeed = -650.0\nradius = 10.0",
                "current.vortex.speed",
            ),
            (
                "[current.shear]\ndirection = 0.0\nspeed = 20.0\ncentre = [0.0, 0.0]\nwidth = -1.0",
                "current.shear.width",
            ),
            (
                "[current]\nvelocity = [300.0, 0.0]\n[current.tidal]\ndirection = 0.0\namplitude = 300.0\nperiod = 10.0",
                "current",
            ),
            ("[onboard]\ncurrent_tau = 0.0", "onboard.current_tau"),
            ("[navigation]\nfix_interval = 0.0", "navigation.fix_interval"),
            ("[field_motion]\nvelocity = [0.0, 650.0]", "field_motion.velocity"),
            ("[field_motion]\nrotation_rate = inf", "field_motion.rotation_rate"),
            ("[navigation]\nfix_interval = -5.0", "navigation.fix_interval"),
            ("[navigation]\ndrift_rate = -1.0", "navigation.drift_rate"),
            ("[navigation]\nfix_noise = nan", "navigation.fix_noise"),
        ];
        for (text, key) in cases {
            assert_eq!(rejected_key(text), key, "{text}");
        }
        // A slower vehicle makes the same current too fast.
        assert_eq!(
            rejected_key("[vehicle]\nv_max = 50.0\n[current]\nvelocity = [0.0, 60.0]"),
            "current.velocity"
        );
        // Missing and unknown keys are parse errors naming the key.
        for (text, word) in [
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 5.0",
                "period",
            ),
            ("[current]\nspeed = 3.0", "speed"),
        ] {
            let err = Scenario::from_toml(text).unwrap_err().to_string();
            assert!(err.contains(word), "{err}");
        }
    }
}
