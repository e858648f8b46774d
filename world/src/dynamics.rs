//! Non-holonomic unicycle dynamics (docs/method.md §1, the paper's eq 1):
//! `ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω`, integrated exactly for inputs held
//! constant over a step (a circular arc, or a straight line when |ω| is
//! tiny), so the result does not depend on the step size.

use fleet_common::geom::wrap_angle;

/// Planar pose: position (units) and heading θ (rad, wrapped to (-π, π]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// The physical limits the world enforces on every command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// |v| ≤ v_max, units/s.
    pub v_max: f64,
    /// |ω| ≤ ω_max, rad/s.
    pub omega_max: f64,
    /// When false, v < 0 is clamped to 0.
    pub allow_reverse: bool,
}

impl Limits {
    /// Saturates a command; a non-finite component becomes 0 (an inert
    /// vehicle), so a NaN can never enter the integration.
    pub fn apply(&self, v: f64, omega: f64) -> (f64, f64) {
        let v = if v.is_finite() { v } else { 0.0 };
        let omega = if omega.is_finite() { omega } else { 0.0 };
        let v_lo = if self.allow_reverse { -self.v_max } else { 0.0 };
        (
            v.clamp(v_lo, self.v_max),
            omega.clamp(-self.omega_max, self.omega_max),
        )
    }
}

/// Below this |ω·dt| the arc is integrated as a straight line (its
/// second-order term is under 1e-18 of the step).
const STRAIGHT: f64 = 1e-9;

/// Exact integration over `dt` seconds of a constant `(v, ω)`.
pub fn step_exact(p: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    let dth = omega * dt;
    let (x, y);
    if dth.abs() < STRAIGHT {
        // Midpoint heading keeps the straight-line limit second-order exact.
        let th = p.theta + 0.5 * dth;
        x = p.x + v * dt * th.cos();
        y = p.y + v * dt * th.sin();
    } else {
        let r = v / omega;
        let th1 = p.theta + dth;
        x = p.x + r * (th1.sin() - p.theta.sin());
        y = p.y - r * (th1.cos() - p.theta.cos());
    }
    Pose {
        x,
        y,
        theta: wrap_angle(p.theta + dth),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: Pose, b: Pose) -> f64 {
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
    }

    #[test]
    fn step_size_does_not_matter_for_constant_inputs() {
        let p0 = Pose {
            x: 1.0,
            y: -2.0,
            theta: 0.3,
        };
        for &(v, w) in &[(10.0, 0.7), (5.0, -2.0), (3.0, 0.0), (0.0, 1.0)] {
            let one = step_exact(p0, v, w, 1.0);
            let mut many = p0;
            for _ in 0..1000 {
                many = step_exact(many, v, w, 0.001);
            }
            assert!(dist(one, many) < 1e-9, "v={v} w={w}");
            assert!(wrap_angle(one.theta - many.theta).abs() < 1e-9);
        }
    }

    #[test]
    fn full_circle_returns_home() {
        let p0 = Pose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let w = 0.5;
        let p = step_exact(p0, 2.0, w, 2.0 * std::f64::consts::PI / w);
        assert!(dist(p, p0) < 1e-9);
        // Quarter circle of radius v/ω = 4 turning left ends at (4, 4).
        let q = step_exact(p0, 2.0, w, std::f64::consts::FRAC_PI_2 / w);
        assert!((q.x - 4.0).abs() < 1e-9 && (q.y - 4.0).abs() < 1e-9);
    }

    #[test]
    fn limits_saturate_and_neutralise_nan() {
        let l = Limits {
            v_max: 10.0,
            omega_max: 1.0,
            allow_reverse: false,
        };
        assert_eq!(l.apply(20.0, -3.0), (10.0, -1.0));
        assert_eq!(l.apply(-5.0, 0.5), (0.0, 0.5));
        assert_eq!(l.apply(f64::NAN, f64::INFINITY), (0.0, 0.0));
        let r = Limits {
            allow_reverse: true,
            ..l
        };
        assert_eq!(r.apply(-50.0, 0.0), (-10.0, 0.0));
    }
}
