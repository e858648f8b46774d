//! Non-holonomic point tracking of a virtual leader (the paper's eqs 25-27):
//!
//! `v = k_v (q_d - q)·(cos θ, sin θ)`,
//! `ω = k_ω wrap(θ_d - θ) + θ̇_d`, `θ_d = atan2(y_d - y, x_d - x)`.
//!
//! θ̇_d is computed analytically from the leader's velocity and the
//! vehicle's own (last commanded) velocity: with `d = q_d - q`,
//! `θ̇_d = (d × ḋ) / ‖d‖²`. Near `q_d = q` the bearing is undefined: within
//! `hold_radius` the vehicle holds its heading (ω = 0).

use fleet_common::geom::{cross, heading, wrap_angle, Vec2};

/// Gains and limits of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerGains {
    /// k_v, 1/s.
    pub k_v: f64,
    /// k_ω, 1/s.
    pub k_omega: f64,
    /// Within this distance of the leader, hold the heading (units).
    pub hold_radius: f64,
    /// The controller saturates its own turn rate here (rad/s).
    pub omega_max: f64,
    /// The controller saturates its own speed here (units/s).
    pub v_max: f64,
}

/// Point-tracking controller state: the vehicle's last commanded speed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointTracker {
    last_v: f64,
}

impl PointTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget the last command (after a hold or a restart).
    pub fn reset(&mut self) {
        self.last_v = 0.0;
    }

    /// One control step: returns `(v, ω)` driving the vehicle at `pos`,
    /// heading `theta`, toward the leader at `leader` moving with
    /// `leader_vel`.
    pub fn step(
        &mut self,
        g: &TrackerGains,
        pos: Vec2,
        theta: f64,
        leader: Vec2,
        leader_vel: Vec2,
    ) -> (f64, f64) {
        self.step_in_current(g, pos, theta, leader, leader_vel, Vec2::zeros())
    }

    /// [`PointTracker::step`] in water moving at `current` (an estimate):
    /// the law runs in the water's frame, where the leader moves at
    /// `leader_vel - current` and the vehicle is a plain unicycle, toward the
    /// leader shifted by `-current / k_v`. In steady state the proportional
    /// law trails a leader by its water-frame velocity over k_v; the shift
    /// puts the vehicle where it trails in still water (docs/ocean.md).
    /// With `current = 0` this is the paper's law exactly.
    pub fn step_in_current(
        &mut self,
        g: &TrackerGains,
        pos: Vec2,
        theta: f64,
        leader: Vec2,
        leader_vel: Vec2,
        current: Vec2,
    ) -> (f64, f64) {
        let leader = leader - current / g.k_v;
        let leader_vel = leader_vel - current;
        let h = heading(theta);
        let d = leader - pos;
        let dist2 = d.norm_squared();
        let v = (g.k_v * d.dot(&h)).clamp(-g.v_max, g.v_max);
        let omega = if dist2.sqrt() <= g.hold_radius {
            0.0
        } else {
            let theta_d = d.y.atan2(d.x);
            let d_dot = leader_vel - h * self.last_v;
            let theta_d_rate = cross(d, d_dot) / dist2;
            g.k_omega * wrap_angle(theta_d - theta) + theta_d_rate
        };
        let omega = if omega.is_finite() {
            omega.clamp(-g.omega_max, g.omega_max)
        } else {
            0.0
        };
        self.last_v = v;
        (v, omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn gains() -> TrackerGains {
        TrackerGains {
            k_v: 5.5,
            k_omega: 50.0,
            hold_radius: 1.0,
            omega_max: 20.0,
            v_max: 600.0,
        }
    }

    /// Closed loop with exact unicycle integration: the vehicle converges
    /// onto a leader moving on a straight line, lagging it by V/k_v.
    #[test]
    fn follows_a_moving_leader() {
        let g = gains();
        let mut t = PointTracker::new();
        let (mut x, mut y, mut th) = (0.0f64, -30.0f64, 2.0f64);
        let vel = v2(100.0, 0.0);
        let dt = 0.01;
        let mut lead = v2(0.0, 0.0);
        for _ in 0..1000 {
            let (v, w) = t.step(&g, v2(x, y), th, lead, vel);
            // exact arc
            if w.abs() < 1e-9 {
                x += v * dt * th.cos();
                y += v * dt * th.sin();
            } else {
                x += v / w * ((th + w * dt).sin() - th.sin());
                y -= v / w * ((th + w * dt).cos() - th.cos());
            }
            th += w * dt;
            lead += vel * dt;
        }
        let lag = lead - v2(x, y);
        assert!((lag.x - 100.0 / 5.5).abs() < 0.5, "lag {lag:?}");
        assert!(lag.y.abs() < 0.1, "lateral {lag:?}");
    }

    #[test]
    fn holds_heading_at_the_leader_and_never_nan() {
        let g = gains();
        let mut t = PointTracker::new();
        let (v, w) = t.step(&g, v2(1.0, 1.0), 0.3, v2(1.0, 1.0), v2(0.0, 0.0));
        assert_eq!((v, w), (0.0, 0.0));
        let (v, w) = t.step(&g, v2(0.0, 0.0), 0.0, v2(1e300, -1e300), v2(1e300, 0.0));
        assert!(v.is_finite() && w.is_finite());
    }
}
