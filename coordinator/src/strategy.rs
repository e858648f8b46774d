//! The three tracking strategies of the paper's section 4 (eqs 58-68) and
//! the level-climb fallback. Each turns what the coordinator knows this tick
//! (centroid, interpolant, reconstructed curve) into the velocity of the
//! virtual centre `q̄̇_d`, before the slow-down of eq 30.

use crate::interp::Wachspress;
use crate::isocline::closest_point;
use fleet_common::geom::{cross, unit, wrap_angle, Vec2};
use fleet_common::scenario::{ControlForm, Strategy, TrackingConfig};

/// What the strategies see.
#[derive(Debug)]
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
    /// Direction of travel: ±1, the tangent keeps `orientation · ∇f̃` on
    /// its left. 1 in the paper's form (higher values on the left); in the
    /// unit-free form the sign that puts the side the fleet came from on
    /// the right ([`orientation`], docs/method.md §12).
    pub orientation: f64,
    /// Slowing in bends ([`bend_slowdown`], normal-tangent only): the
    /// power (0 = off) and how far ahead along γ the bend is measured.
    pub bend_power: f64,
    pub bend_length: f64,
}

/// The unit-free direction of travel (docs/method.md §12): +1 when the
/// fleet came from below the level (`f̃(q̄) < c_d` when first measured), -1
/// from above, so that `orientation · ∇f̃` always points away from the side
/// the fleet came from. Replacing f by `a f + b` (and c_d by `a c_d + b`)
/// flips both the sign and ∇f̃ when a < 0, so the product and the motion
/// do not change. `None` while the centre is exactly on the level.
pub fn orientation(field_at_centre: f64, level: f64) -> Option<f64> {
    if field_at_centre < level {
        Some(1.0)
    } else if field_at_centre > level {
        Some(-1.0)
    } else {
        None
    }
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
/// higher values of `orientation · f̃` lie on its left (docs/method.md §8,
/// §12).
///
/// The tangent is the direction of γ's segment holding Q (the traced level
/// set of f̃ itself, eq 60's ∇f̃^⊥ up to the trace step), with its sign fixed
/// by the interpolant's gradient at the centroid: `T × o ∇f̃(q̄) > 0` (o the
/// orientation). The
/// gradient at Q itself is not used because near an edge it is the edge
/// blend's (eq 49), which only has a component along the edge.
#[derive(Debug)]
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
        .map(|(_, g)| g * inp.orientation)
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

/// Level climb (the a_γ = 0 branch of eqs 58 and 67), capped at
/// `climb_speed_max`:
/// - `paper`: `β3 (c_d - f̃(q̄)) ∇f̃(q̄)`, whose speed goes with the square of
///   the field's units;
/// - `unit-free` (docs/method.md §12): `k_c e n(∇f̃(q̄))` with the estimated
///   signed distance to the level `e = (c_d - f̃(q̄))/‖∇f̃(q̄)‖` (a length)
///   and `k_c = climb_gain` (1/s). Where the gradient vanishes (relative to
///   the field's values over the polygon) it does not move.
pub fn climb(cfg: &TrackingConfig, inp: &TrackInput<'_>) -> Vec2 {
    let Some((f, g)) = inp.interp.value_gradient(inp.values, inp.centroid) else {
        return Vec2::zeros();
    };
    let v = match cfg.control {
        ControlForm::Paper => g * (cfg.beta3 * (inp.level - f)),
        ControlForm::UnitFree => {
            let gn = g.norm();
            if !(gn.is_finite() && gn > flat_gradient(inp)) {
                return Vec2::zeros();
            }
            let e = (inp.level - f) / gn;
            (g / gn) * (cfg.climb_gain * e)
        }
    };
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

/// A gradient norm at or below which the interpolant counts as flat: 1e-12
/// of the spread of the vertex values over the polygon's diameter (scales
/// with the field's units, ignores its offset). Exactly flat readings give 0.
fn flat_gradient(inp: &TrackInput<'_>) -> f64 {
    let (lo, hi) = inp
        .values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let v = inp.interp.vertices();
    let mut diam: f64 = 0.0;
    for a in v {
        for b in v {
            diam = diam.max((a - b).norm());
        }
    }
    if hi > lo && diam > 0.0 {
        1e-12 * (hi - lo) / diam
    } else {
        0.0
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
                let slow = bend_slowdown(curve, &f, inp.bend_length, inp.bend_power);
                f.normal * (cfg.beta1 * k) + f.tangent * (cfg.beta2 * slow)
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

/// The share of the tangent speed kept where γ bends ahead of the
/// closest point: `max(cos(θ)^power, BEND_MIN)` with θ the turn of γ from
/// Q to the point `length` further along it (twice the angle between the
/// tangent at Q and the chord to that point: exact on a circular arc), 0
/// when γ bends by a right angle or more. 1 with `power = 0`.
pub fn bend_slowdown(curve: &[Vec2], f: &CurveFrame, length: f64, power: f64) -> f64 {
    if power <= 0.0 {
        return 1.0;
    }
    let seg = curve[(f.segment + 1).min(curve.len() - 1)] - curve[f.segment];
    let dir = if seg.dot(&f.tangent) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let ahead = point_along(curve, f.segment, f.t, dir * length);
    let Some(chord) = unit(ahead - f.q, 1e-9) else {
        return 1.0;
    };
    let theta = 2.0 * chord.dot(&f.tangent).clamp(-1.0, 1.0).acos();
    theta.cos().max(0.0).powf(power).max(BEND_MIN)
}

/// The least share of the tangent speed [`bend_slowdown`] keeps.
pub const BEND_MIN: f64 = 0.1;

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

    fn pentagon() -> Vec<Vec2> {
        (0..5)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / 5.0;
                v2(100.0 * a.cos(), 100.0 * a.sin())
            })
            .collect()
    }

    #[test]
    fn unit_free_climb_goes_by_the_distance_to_the_level() {
        let verts = pentagon();
        let w = Wachspress::new(&verts, 1e-6, 1e-3).unwrap();
        let mut cfg = TrackingConfig::default();
        assert_eq!(cfg.control, ControlForm::UnitFree);
        for (a, b) in [(1.0, 0.0), (1e-3, 5.0), (-1e3, 7.0), (1e6, -3.0)] {
            // f = 0.5 x + 2 in other units; level 102: 200 units to +x.
            let vals: Vec<f64> = verts.iter().map(|q| a * (0.5 * q.x + 2.0) + b).collect();
            let mut inp = TrackInput {
                centroid: v2(0.0, 0.0),
                desired_centre: v2(0.0, 0.0),
                interp: &w,
                values: &vals,
                curve: None,
                level: a * 102.0 + b,
                dt: 0.01,
                orientation: 1.0,
                bend_power: 0.0,
                bend_length: 100.0,
            };
            let v = climb(&cfg, &inp);
            assert!((v - v2(100.0, 0.0)).norm() < 1e-6, "a = {a}: {v:?}");
            // Far away: saturated at the climb speed.
            inp.level = a * 10_002.0 + b;
            let v = climb(&cfg, &inp);
            assert!((v - v2(cfg.climb_speed_max, 0.0)).norm() < 1e-6, "{v:?}");
        }
        // A flat field does not move the centre (and gives no NaN).
        let flat = [3.0; 5];
        let inp = TrackInput {
            centroid: v2(0.0, 0.0),
            desired_centre: v2(0.0, 0.0),
            interp: &w,
            values: &flat,
            curve: None,
            level: 10.0,
            dt: 0.01,
            orientation: 1.0,
            bend_power: 0.0,
            bend_length: 100.0,
        };
        assert_eq!(climb(&cfg, &inp), v2(0.0, 0.0));
        // The paper's form goes with the square of the units.
        cfg.control = ControlForm::Paper;
        let speed = |a: f64| {
            let vals: Vec<f64> = verts.iter().map(|q| a * 0.5 * q.x).collect();
            let inp = TrackInput {
                values: &vals,
                level: a * 10.0,
                ..inp
            };
            climb(&cfg, &inp).norm()
        };
        assert!((speed(2.0) / speed(1.0) - 4.0).abs() < 1e-9);
    }

    #[test]
    fn orientation_keeps_the_side_the_fleet_came_from() {
        assert_eq!(orientation(1.0, 2.0), Some(1.0));
        assert_eq!(orientation(3.0, 2.0), Some(-1.0));
        assert_eq!(orientation(2.0, 2.0), None);
        // f and -f (level negated too): o ∇f̃ is the same vector.
        let g = v2(0.3, -0.4);
        let o1 = orientation(1.0, 2.0).unwrap();
        let o2 = orientation(-1.0, -2.0).unwrap();
        assert_eq!(g * o1, -g * o2);
    }

    #[test]
    fn bends_ahead_slow_the_tangent_speed() {
        let frame = |curve: &[Vec2]| CurveFrame {
            q: curve[0],
            segment: 0,
            t: 0.0,
            distance: 0.0,
            tangent: unit(curve[1] - curve[0], 1e-12).unwrap(),
            normal: v2(0.0, 0.0),
        };
        let straight = [v2(0.0, 0.0), v2(50.0, 0.0), v2(100.0, 0.0)];
        assert_eq!(bend_slowdown(&straight, &frame(&straight), 100.0, 2.0), 1.0);
        // A quarter circle of radius 100 ahead: θ = π/2 over its arc.
        let arc: Vec<Vec2> = (0..=64)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_2 * k as f64 / 64.0;
                v2(100.0 * a.sin(), 100.0 * (1.0 - a.cos()))
            })
            .collect();
        let len = 100.0 * std::f64::consts::FRAC_PI_4; // half the arc: θ = π/4
        let s = bend_slowdown(&arc, &frame(&arc), len, 2.0);
        // cos²(π/4), less the half-segment the polyline's first chord
        // turns from the true tangent.
        assert!((s - 0.5).abs() < 0.03, "{s}");
        // A right-angle corner keeps only the floor; power 0 is off.
        let corner = [v2(0.0, 0.0), v2(10.0, 0.0), v2(10.0, 90.0)];
        assert_eq!(
            bend_slowdown(&corner, &frame(&corner), 100.0, 2.0),
            BEND_MIN
        );
        assert_eq!(bend_slowdown(&corner, &frame(&corner), 100.0, 0.0), 1.0);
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
