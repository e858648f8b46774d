//! A vehicle's whole on-board loop as one plain struct: sense, then act on
//! the coordinator's setpoint. The process adapter and the in-process
//! reference loop both drive exactly this.

use crate::drift::DriftEstimator;
use crate::nav::Navigator;
use crate::{pursuit_command, PointTracker, Sensor, TrackerGains};
use fleet_common::control::Setpoint;
use fleet_common::scenario::Scenario;
use fleet_common::Vec2;

/// One vehicle's controller state.
#[derive(Debug, Clone)]
pub struct Onboard {
    pub id: usize,
    gains: TrackerGains,
    tracker: PointTracker,
    sensor: Sensor,
    /// Last leader point received: where to hold station without setpoints.
    last_leader: Option<Vec2>,
    /// The on-board current estimate (`onboard.current_estimate`).
    drift: Option<DriftEstimator>,
    /// The navigation error (`[navigation]`).
    nav: Option<Navigator>,
}

impl Onboard {
    pub fn new(sc: &Scenario, id: usize) -> Self {
        Onboard {
            id,
            gains: TrackerGains {
                k_v: sc.vehicle.k_v,
                k_omega: sc.vehicle.k_omega,
                hold_radius: sc.vehicle.hold_radius,
                omega_max: sc.vehicle.omega_max,
                v_max: sc.vehicle.v_max,
            },
            tracker: PointTracker::new(),
            sensor: Sensor::new(&sc.sensor, sc.seed, id),
            last_leader: None,
            drift: sc.onboard.current_estimate.then(|| DriftEstimator::new(sc)),
            nav: Navigator::new(sc, id),
        }
    }

    /// The sensor reading of the true field value at the vehicle.
    pub fn sense(&mut self, true_value: Option<f64>) -> Option<f64> {
        self.sensor.measure(true_value)
    }

    /// Where the vehicle thinks it is at `tick` when it truly is at
    /// `truth` (the truth without `[navigation]`). It reports and steers
    /// from this position.
    pub fn locate(&mut self, tick: u64, truth: Vec2) -> Vec2 {
        match &mut self.nav {
            None => truth,
            Some(n) => n.locate(tick, truth),
        }
    }

    /// The current the vehicle estimates it drifts in (zero when it does
    /// not estimate one).
    pub fn current_estimate(&self) -> Vec2 {
        self.drift
            .as_ref()
            .map_or(Vec2::zeros(), DriftEstimator::estimate)
    }

    /// The command `(v, ω)` for tick `tick`, from the pose observed then.
    /// `setpoint` is None when the coordinator's setpoint did not arrive:
    /// the vehicle then holds station at its last leader point (or stops if
    /// it never had one).
    pub fn command(
        &mut self,
        tick: u64,
        pos: Vec2,
        theta: f64,
        setpoint: Option<&Setpoint>,
    ) -> (f64, f64) {
        let Some(drift) = &mut self.drift else {
            return self.steer(pos, theta, setpoint, Vec2::zeros());
        };
        // A fix jumps the position estimate: no drift to learn from.
        if self.nav.as_ref().is_some_and(|n| n.is_fix(tick)) {
            drift.skip();
        } else {
            drift.observe(tick, pos, theta);
        }
        let c = drift.estimate();
        let (v, w) = self.steer(pos, theta, setpoint, c);
        if let Some(d) = &mut self.drift {
            d.commanded(tick, pos, theta, v, w);
        }
        (v, w)
    }

    /// The paper's steering, through water moving at `current`.
    fn steer(
        &mut self,
        pos: Vec2,
        theta: f64,
        setpoint: Option<&Setpoint>,
        current: Vec2,
    ) -> (f64, f64) {
        match setpoint {
            Some(Setpoint::Hold) => {
                self.tracker.reset();
                (0.0, 0.0)
            }
            Some(Setpoint::Pursuit {
                target,
                k_v,
                k_omega,
            }) => {
                self.last_leader = None;
                self.tracker.reset();
                let (v, w) = pursuit_command(pos, theta, *target, *k_v, *k_omega, 1.0);
                (
                    v.clamp(-self.gains.v_max, self.gains.v_max),
                    w.clamp(-self.gains.omega_max, self.gains.omega_max),
                )
            }
            Some(Setpoint::Leader { point, velocity }) => {
                self.last_leader = Some(*point);
                self.tracker
                    .step_in_current(&self.gains, pos, theta, *point, *velocity, current)
            }
            None => match self.last_leader {
                Some(p) => {
                    self.tracker
                        .step_in_current(&self.gains, pos, theta, p, Vec2::zeros(), current)
                }
                None => {
                    self.tracker.reset();
                    (0.0, 0.0)
                }
            },
        }
    }
}
