//! The three tracking strategies of the paper's section 4 (eqs 58-68) and
//! the level-climb fallback. Each turns what the coordinator knows this tick
//! (centroid, interpolant, reconstructed curve) into the velocity of the
//! virtual centre `q̄̇_d`, before the slow-down of eq 30.

use crate::interp::Wachspress;
use crate::isocline::closest_point;
use fleet_common::geom::{cross, unit, wrap_angle, Vec2};
use fleet_common::scenario::{Strategy, TrackingConfig};

/// What the strategies see.
pub struct TrackInput<'a> {
    /// Formation centroid q̄.
    pub centroid: Vec2,
    /// Virtual centre q̄_d (before this tick's motion).
    pub desired_centre: Vec2,
    /// Interpolant on the current polygon.
    pub interp: &'a Wachspress,
    /// Vertex values f_i in polygon order.
    pub values: &'a [f64],
    /// The reconstructed isocline γ (after the safety clip), if any.
    pub curve: Option<&'a [Vec2]>,
    /// Level c_d.
    pub level: f64,
    /// Control step, s.
    pub dt: f64,
}

/// Per-run strategy state (only the lookahead strategy keeps any).
#[derive(Debug, Clone, Default)]
pub struct StrategyState {
    /// Heading φ_c of the virtual centre (strategy 3).
    heading: Option<f64>,
    /// Last bearing φ_d to the lookahead point, and its rate.
    last_bearing: Option<f64>,
    bearing_rate: f64,
}

/// Closest point Q of γ to q̄ and the unit tangent there, oriented so that
/// higher field values lie on its left (docs/method.md §8).
///
/// The tangent is the direction of γ's segment holding Q (the traced level
/// set of f̃ itself, eq 60's ∇f̃^⊥ up to the trace step), with its sign fixed
/// by the interpolant's gradient at the centroid: `T × ∇f̃(q̄) > 0`. The
/// gradient at Q itself is not used because near an edge it is the edge
/// blend's (eq 49), which only has a component along the edge.
pub struct CurveFrame {
    pub q: Vec2,
    pub segment: usize,
    pub t: f64,
    pub distance: f64,
    pub tangent: Vec2,
    /// N_γ = n(Q - q̄) (erratum of eq 59); zero when q̄ is on γ.
    pub normal: Vec2,
}

/// Frame of γ at the point closest to the centroid.
pub fn curve_frame(inp: &TrackInput<'_>, curve: &[Vec2]) -> Option<CurveFrame> {
    curve_frame_at(inp, curve, inp.centroid)
}

/// Frame of γ at the point closest to `p`.
pub fn curve_frame_at(inp: &TrackInput<'_>, curve: &[Vec2], p: Vec2) -> Option<CurveFrame> {
    let (q, segment, t, distance) = closest_point(curve, p)?;
    let seg = curve[(segment + 1).min(curve.len() - 1)] - curve[segment];
    let seg_dir = unit(seg, 1e-12)?;
    let g = inp
        .interp
        .value_gradient(inp.values, inp.centroid)
        .map(|(_, g)| g)
        .unwrap_or_else(Vec2::zeros);
    let tangent = if cross(seg_dir, g) >= 0.0 {
        seg_dir
    } else {
        -seg_dir
    };
    let normal = unit(q - p, 1e-9).unwrap_or_else(Vec2::zeros);
    Some(CurveFrame {
        q,
        segment,
        t,
        distance,
        tangent,
        normal,
    })
}

/// Level climb (the a_γ = 0 branch of eqs 58 and 67):
/// `β3 (c_d - f̃(q̄)) ∇f̃(q̄)`, capped at `climb_speed_max`.
pub fn climb(cfg: &TrackingConfig, inp: &TrackInput<'_>) -> Vec2 {
    let Some((f, g)) = inp.interp.value_gradient(inp.values, inp.centroid) else {
        return Vec2::zeros();
    };
    let v = g * (cfg.beta3 * (inp.level - f));
    let s = v.norm();
    if !s.is_finite() {
        return Vec2::zeros();
    }
    if s > cfg.climb_speed_max {
        v * (cfg.climb_speed_max / s)
    } else {
        v
    }
}

/// σ of eq 63 with the β of eq 64: `σ(u) = 1/(1 + exp(-4β(u - ε)))`,
/// `β = |ln(δ/(1-δ))| / (4Δ)`. docs/method.md §8 reading: ε is the centre of
/// the switch and Δ its half-width (the paper prints both as ε).
pub fn sigmoid(cfg: &TrackingConfig, d: f64) -> f64 {
    let delta = cfg.sigmoid_delta;
    let beta = (delta / (1.0 - delta)).ln().abs() / (4.0 * cfg.sigmoid_delta_band);
    1.0 / (1.0 + (-4.0 * beta * (d - cfg.sigmoid_epsilon)).exp())
}

impl StrategyState {
    /// Desired velocity of the virtual centre for this tick.
    pub fn velocity(&mut self, cfg: &TrackingConfig, inp: &TrackInput<'_>) -> Vec2 {
        let frame = inp.curve.and_then(|c| curve_frame(inp, c).map(|f| (c, f)));
        let Some((curve, f)) = frame else {
            self.last_bearing = None;
            let v = climb(cfg, inp);
            if let Some(u) = unit(v, 1e-9) {
                self.heading = Some(u.y.atan2(u.x));
            }
            return v;
        };
        match cfg.strategy {
            Strategy::NormalTangent => {
                // Eq 58. Optional softening of the constant-magnitude normal
                // term within `normal_softening` of γ (0 = the paper's form).
                let k = if cfg.normal_softening > 0.0 {
                    (f.distance / cfg.normal_softening).min(1.0)
                } else {
                    1.0
                };
                f.normal * (cfg.beta1 * k) + f.tangent * cfg.beta2
            }
            Strategy::Sigmoid => {
                // Eqs 61-64.
                let s = sigmoid(cfg, f.distance);
                f.normal * (cfg.sigmoid_v_n * s) + f.tangent * (cfg.sigmoid_v_t * (1.0 - s))
            }
            Strategy::Lookahead => self.lookahead(cfg, inp, curve, &f),
            // `gradient-kf` moves by its filter (crate::kf, control.rs); this
            // is only its fallback before the filter has an estimate.
            Strategy::GradientKf => climb(cfg, inp),
        }
    }

    /// Strategy 3 (eqs 65-68): the virtual centre is a unicycle with heading
    /// φ_c steering at the lookahead point L = γ(τ_c + D τ_l).
    fn lookahead(
        &mut self,
        cfg: &TrackingConfig,
        inp: &TrackInput<'_>,
        curve: &[Vec2],
        f: &CurveFrame,
    ) -> Vec2 {
        // Eq 66: D from the traversal direction of the segment holding Q.
        let seg = curve[(f.segment + 1).min(curve.len() - 1)] - curve[f.segment];
        let dir = if seg.dot(&f.tangent) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let l = point_along(curve, f.segment, f.t, dir * cfg.lookahead_length);
        let to_l = l - inp.centroid;
        let dist = to_l.norm();
        // On acquiring γ (no curve last tick) the centre's heading starts
        // along γ's tangent rather than the climb direction, so the
        // centre turns onto the curve instead of overshooting it.
        if self.last_bearing.is_none() {
            self.heading = Some(f.tangent.y.atan2(f.tangent.x));
        }
        let phi_c = self.heading.unwrap_or(0.0);
        let phi_d = if dist > 1e-9 {
            to_l.y.atan2(to_l.x)
        } else {
            f.tangent.y.atan2(f.tangent.x)
        };
        // φ̇_d by the plain one-tick difference: any low-pass filter here
        // lags the feed-forward and the centre then oscillates about γ
        // (a 0.1 s filter raised the RMS distance from 2.4 % to 2.9 % of r_P
        // on paper-fig6b, 0.3 s to 16 %).
        self.bearing_rate = match self.last_bearing {
            Some(prev) => wrap_angle(phi_d - prev) / inp.dt,
            None => 0.0,
        };
        self.last_bearing = Some(phi_d);
        let dphi = wrap_angle(phi_d - phi_c);
        // Eq 67 (longitudinal speed), with two departures: never backwards,
        // and the distance factor ‖q̄ - L‖/ρ_T capped at 1 so that the centre
        // never asks for more than the nominal speed v_n while it is still
        // far from γ (uncapped, it overshoots the curve on approach).
        let v = (cfg.lookahead_v_n * (dist / cfg.lookahead_rho).min(1.0) * dphi.cos()).max(0.0);
        let omega = cfg.lookahead_k * dphi + self.bearing_rate;
        let phi_new = wrap_angle(phi_c + omega * inp.dt);
        self.heading = Some(phi_new);
        Vec2::new(phi_new.cos(), phi_new.sin()) * v
    }
}

/// The point at signed arclength `ds` from the point at parameter `t` of
/// segment `k` of the polyline, clamped to its ends.
pub fn point_along(pts: &[Vec2], k: usize, t: f64, ds: f64) -> Vec2 {
    let n = pts.len();
    if n == 1 {
        return pts[0];
    }
    let k = k.min(n - 2);
    let mut pos = pts[k] + (pts[k + 1] - pts[k]) * t;
    let mut left = ds.abs();
    if ds >= 0.0 {
        let mut i = k + 1;
        loop {
            let step = (pts[i] - pos).norm();
            if step >= left {
                return pos + (pts[i] - pos) * (left / step.max(1e-300));
            }
            left -= step;
            pos = pts[i];
            if i + 1 >= n {
                return pos;
            }
            i += 1;
        }
    } else {
        let mut i = k as isize;
        loop {
            let pi = pts[i as usize];
            let step = (pi - pos).norm();
            if step >= left {
                return pos + (pi - pos) * (left / step.max(1e-300));
            }
            left -= step;
            pos = pi;
            if i == 0 {
                return pos;
            }
            i -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    #[test]
    fn sigmoid_switch_band() {
        let cfg = TrackingConfig::default(); // ε = 10, Δ = 5, δ = 1e-5
        assert!(sigmoid(&cfg, 15.0) >= 1.0 - 1e-5 - 1e-12);
        assert!(sigmoid(&cfg, 5.0) <= 1e-5 + 1e-12);
        assert!((sigmoid(&cfg, 10.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn walking_along_a_polyline_clamps_at_the_ends() {
        let pts = [v2(0.0, 0.0), v2(10.0, 0.0), v2(10.0, 10.0)];
        assert_eq!(point_along(&pts, 0, 0.5, 3.0), v2(8.0, 0.0));
        assert_eq!(point_along(&pts, 0, 0.5, 8.0), v2(10.0, 3.0));
        assert_eq!(point_along(&pts, 0, 0.5, 100.0), v2(10.0, 10.0));
        assert_eq!(point_along(&pts, 1, 0.5, -7.0), v2(8.0, 0.0));
        assert_eq!(point_along(&pts, 1, 0.5, -100.0), v2(0.0, 0.0));
    }
}
