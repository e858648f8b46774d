//! `[tracking]`: reconstructing the isocline and the tracking strategy,
//! with the options beyond the paper (bias correction, the fit,
//! `gradient-kf`, open isoclines, moving fields).

use super::error::{each, finite, finite_positive, invalid, non_negative, positive, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};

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
    /// Beyond the paper, for large polygons: trace only the stretch of the
    /// isocline within this arclength (units) either side of the centre's
    /// projection onto it, the stretch the strategies read, instead of the
    /// whole curve across the polygon. 0 (the default): the whole curve,
    /// as the paper. docs/long-missions.md.
    pub trace_reach: f64,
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
            trace_reach: 0.0,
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

impl TrackingConfig {
    /// `dt` is the scenario's tick (the fit's longest window is bounded in
    /// ticks).
    pub(super) fn validate(&self, dt: f64) -> Result<(), ScenarioError> {
        self.validate_paper()?;
        self.validate_trace()?;
        self.validate_fit(dt)?;
        self.validate_beyond_paper()
    }

    /// The gains of the paper's three strategies.
    fn validate_paper(&self) -> Result<(), ScenarioError> {
        each(
            &[
                ("tracking.beta1", self.beta1),
                ("tracking.beta2", self.beta2),
                ("tracking.beta3", self.beta3),
                ("tracking.climb_gain", self.climb_gain),
                ("tracking.climb_speed_max", self.climb_speed_max),
            ],
            non_negative,
        )?;
        each(
            &[
                ("tracking.normal_softening", self.normal_softening),
                ("tracking.sigmoid_v_n", self.sigmoid_v_n),
                ("tracking.sigmoid_v_t", self.sigmoid_v_t),
                ("tracking.sigmoid_epsilon", self.sigmoid_epsilon),
                ("tracking.sigmoid_delta_band", self.sigmoid_delta_band),
                ("tracking.sigmoid_delta", self.sigmoid_delta),
                ("tracking.lookahead_v_n", self.lookahead_v_n),
                ("tracking.lookahead_rho", self.lookahead_rho),
                ("tracking.lookahead_length", self.lookahead_length),
                ("tracking.lookahead_k", self.lookahead_k),
            ],
            finite,
        )?;
        if !(self.sigmoid_delta > 0.0 && self.sigmoid_delta < 0.5) {
            return Err(invalid("tracking.sigmoid_delta", "must be in (0, 0.5)"));
        }
        if self.sigmoid_delta_band <= 0.0 {
            return Err(invalid("tracking.sigmoid_delta_band", "must be > 0"));
        }
        if self.lookahead_rho <= 0.0 {
            return Err(invalid("tracking.lookahead_rho", "must be > 0"));
        }
        Ok(())
    }

    /// The trace of the isocline in the polygon (eqs 41, 56, 57).
    fn validate_trace(&self) -> Result<(), ScenarioError> {
        positive("tracking.trace_step", self.trace_step)?;
        finite("tracking.safety_margin", self.safety_margin)?;
        non_negative("tracking.edge_eps", self.edge_eps)?;
        non_negative("tracking.trace_reach", self.trace_reach)?;
        if self.strategy == Strategy::Lookahead
            && self.trace_reach > 0.0
            && self.trace_reach < self.lookahead_length
        {
            return Err(invalid(
                "tracking.trace_reach",
                "must be 0 or at least tracking.lookahead_length with the lookahead strategy (the stretch it reads)",
            ));
        }
        if self.trace_newton_iters > 20 {
            return Err(invalid("tracking.trace_newton_iters", "must be ≤ 20"));
        }
        if self.trace_max_steps == 0 || self.trace_max_steps > 1_000_000 {
            return Err(invalid(
                "tracking.trace_max_steps",
                "must be between 1 and 10^6",
            ));
        }
        Ok(())
    }

    /// The quadratic fit of bias correction, the adaptive radius and moving
    /// fields.
    fn validate_fit(&self, dt: f64) -> Result<(), ScenarioError> {
        each(
            &[
                ("tracking.fit_window", self.fit_window),
                ("tracking.fit_reach", self.fit_reach),
            ],
            finite_positive,
        )?;
        if !(self.fit_memory.is_finite() && self.fit_memory >= 0.0) {
            return Err(invalid(
                "tracking.fit_memory",
                format!(
                    "must be a finite number of seconds ≥ 0 (0: no forgetting), got {}",
                    readable(self.fit_memory)
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.fit_smoothing) {
            return Err(invalid(
                "tracking.fit_smoothing",
                format!("must be in [0, 1], got {}", readable(self.fit_smoothing)),
            ));
        }
        if !(1..=6).contains(&self.fit_levels) {
            return Err(invalid(
                "tracking.fit_levels",
                format!("must be between 1 and 6, got {}", self.fit_levels),
            ));
        }
        if self.fit_window * (1u64 << (self.fit_levels.clamp(1, 6) - 1)) as f64 / dt > 100_000.0 {
            return Err(invalid(
                "tracking.fit_window",
                format!("{} s is more than 10^5 ticks", self.fit_window),
            ));
        }
        Ok(())
    }

    /// `gradient-kf`, the turn at the ends of open isoclines and the
    /// isocline's own motion.
    fn validate_beyond_paper(&self) -> Result<(), ScenarioError> {
        each(
            &[
                ("tracking.kf_memory", self.kf_memory),
                ("tracking.kf_speed", self.kf_speed),
                ("tracking.kf_normal_gain", self.kf_normal_gain),
                ("tracking.kf_normal_speed_max", self.kf_normal_speed_max),
            ],
            finite_positive,
        )?;
        if !(self.turn_stall > 0.0 && self.turn_stall < 1.0) {
            return Err(invalid(
                "tracking.turn_stall",
                format!("must be in (0, 1), got {}", readable(self.turn_stall)),
            ));
        }
        if !(self.isocline_speed_max.is_finite() && self.isocline_speed_max > 0.0) {
            return Err(invalid(
                "tracking.isocline_speed_max",
                format!(
                    "must be a finite speed > 0, got {}",
                    readable(self.isocline_speed_max)
                ),
            ));
        }
        if self.isocline_feed_forward && !self.field_rate {
            return Err(invalid(
                "tracking.isocline_feed_forward",
                "needs tracking.field_rate = true (the isocline's velocity comes from the fit's ∂f/∂t)",
            ));
        }
        Ok(())
    }
}
