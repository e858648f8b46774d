//! On-board current estimate (docs/ocean.md): the vehicle compares where it
//! is with where its last command would have taken it through still water;
//! the difference over the tick is the current's mean velocity. A first-order
//! low-pass filter (time constant τ) smooths the estimate.
//!
//! The prediction repeats the world's exact unicycle arc
//! (`fleet_world::dynamics::step_exact`) with the command as the world
//! applies it (saturated, no reverse unless allowed), so in a steady uniform
//! current the drift of one tick is the current itself.

use fleet_common::geom::{v2, wrap_angle, Vec2};
use fleet_common::scenario::Scenario;

/// Below this |ω·dt| the arc is a straight line (as in the world).
const STRAIGHT: f64 = 1e-9;

/// The exact through-water displacement of a unicycle over `dt` with
/// `(v, ω)` held, from heading `theta`.
pub fn arc_displacement(theta: f64, v: f64, omega: f64, dt: f64) -> Vec2 {
    let dth = omega * dt;
    if dth.abs() < STRAIGHT {
        let th = theta + 0.5 * dth;
        v2(v * dt * th.cos(), v * dt * th.sin())
    } else {
        let r = v / omega;
        let th1 = theta + dth;
        v2(
            r * (th1.sin() - theta.sin()),
            -(r * (th1.cos() - theta.cos())),
        )
    }
}

/// The estimate's state.
#[derive(Debug, Clone, PartialEq)]
pub struct DriftEstimator {
    dt: f64,
    tau: f64,
    v_max: f64,
    omega_max: f64,
    allow_reverse: bool,
    estimate: Vec2,
    /// The last command: (tick, position, heading, v, ω as applied).
    last: Option<(u64, Vec2, f64, f64, f64)>,
}

impl DriftEstimator {
    pub fn new(sc: &Scenario) -> Self {
        DriftEstimator {
            dt: sc.dt,
            tau: sc.onboard.current_tau,
            v_max: sc.vehicle.v_max,
            omega_max: sc.vehicle.omega_max,
            allow_reverse: sc.vehicle.allow_reverse,
            estimate: Vec2::zeros(),
            last: None,
        }
    }

    /// The current estimated so far, units/s.
    pub fn estimate(&self) -> Vec2 {
        self.estimate
    }

    /// Takes the pose observed at `tick`: if the last command was of the
    /// tick before, the drift over that tick updates the estimate (a gap,
    /// as after a restart or a held tick, is skipped).
    pub fn observe(&mut self, tick: u64, pos: Vec2, theta: f64) {
        if let Some((t0, p0, th0, v, w)) = self.last {
            if tick == t0 + 1 && wrap_angle(th0 + w * self.dt - theta).abs() < 1e-6 {
                let drift = (pos - p0 - arc_displacement(th0, v, w, self.dt)) / self.dt;
                let gain = (self.dt / self.tau).min(1.0);
                self.estimate += (drift - self.estimate) * gain;
            }
        }
        self.last = None;
    }

    /// Forgets the last command without learning from it.
    pub fn skip(&mut self) {
        self.last = None;
    }

    /// Notes the command sent at `tick` from the pose observed then.
    pub fn commanded(&mut self, tick: u64, pos: Vec2, theta: f64, v: f64, omega: f64) {
        let v = if v.is_finite() { v } else { 0.0 };
        let omega = if omega.is_finite() { omega } else { 0.0 };
        let lo = if self.allow_reverse { -self.v_max } else { 0.0 };
        self.last = Some((
            tick,
            pos,
            theta,
            v.clamp(lo, self.v_max),
            omega.clamp(-self.omega_max, self.omega_max),
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_current_is_found_within_a_few_time_constants() {
        let sc = Scenario::default();
        let mut e = DriftEstimator::new(&sc);
        let c = v2(30.0, -50.0);
        let (mut p, mut th) = (v2(0.0, 0.0), 0.2);
        for tick in 0..300u64 {
            e.observe(tick, p, th);
            let (v, w) = (200.0, 0.8);
            e.commanded(tick, p, th, v, w);
            p += arc_displacement(th, v, w, sc.dt) + c * sc.dt;
            th = wrap_angle(th + w * sc.dt);
        }
        // 3 s = 6 τ: the filter has converged to e^-6 of the step.
        assert!((e.estimate() - c).norm() < 0.3, "{:?}", e.estimate());
        // A gap in the ticks leaves the estimate as it was.
        let before = e.estimate();
        e.commanded(400, p, th, 0.0, 0.0);
        e.observe(405, p + v2(1e3, 0.0), th);
        assert_eq!(e.estimate(), before);
    }
}
