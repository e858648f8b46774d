//! Navigation error (docs/ocean.md, `[navigation]`): the vehicle's position
//! estimate is the truth plus an error that drifts — a random walk of
//! `drift_rate` units/√s per axis, plus `drift_fraction` of the distance
//! travelled along a direction drawn at each fix — and is reset by a fix
//! every `fix_interval` s to an error of `fix_noise` (per axis, Gaussian).
//! The heading is taken as known. Seeded per vehicle from the scenario seed.

use fleet_common::geom::{v2, Vec2};
use fleet_common::rng::Rng;
use fleet_common::scenario::{NavigationConfig, Scenario};

/// Stream tag of the navigation draws.
const NAV_STREAM: u64 = 0x4e41_5600_0000_0000;

#[derive(Debug, Clone)]
pub struct Navigator {
    cfg: NavigationConfig,
    dt: f64,
    fix_every: u64,
    rng: Rng,
    error: Vec2,
    /// Direction of the dead-reckoning drift until the next fix.
    dir: Vec2,
    /// The last tick located, its truth and its estimate.
    last: Option<(u64, Vec2, Vec2)>,
}

impl Navigator {
    /// None when the scenario has no navigation error.
    pub fn new(sc: &Scenario, id: usize) -> Option<Self> {
        let cfg = sc.navigation.clone()?;
        Some(Navigator {
            fix_every: ((cfg.fix_interval / sc.dt).round() as u64).max(1),
            cfg,
            dt: sc.dt,
            rng: Rng::new(sc.seed, NAV_STREAM + id as u64),
            error: Vec2::zeros(),
            dir: v2(1.0, 0.0),
            last: None,
        })
    }

    /// True when tick `tick` brings a position fix.
    pub fn is_fix(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.fix_every)
    }

    /// The position estimate at `tick` of a vehicle truly at `truth`
    /// (the same answer when asked twice for one tick).
    pub fn locate(&mut self, tick: u64, truth: Vec2) -> Vec2 {
        if let Some((t, _, est)) = self.last {
            if t == tick {
                return est;
            }
        }
        if self.is_fix(tick) || self.last.is_none() {
            self.error = v2(self.rng.normal(), self.rng.normal()) * self.cfg.fix_noise;
            let a = self.rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            self.dir = v2(a.cos(), a.sin());
        } else if let Some((t, p, _)) = self.last {
            let elapsed = (tick.saturating_sub(t)) as f64 * self.dt;
            let walk =
                v2(self.rng.normal(), self.rng.normal()) * (self.cfg.drift_rate * elapsed.sqrt());
            self.error += walk + self.dir * (self.cfg.drift_fraction * (truth - p).norm());
        }
        let est = truth + self.error;
        self.last = Some((tick, truth, est));
        est
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift_grows_with_distance_and_fixes_reset_it() {
        let sc = Scenario {
            navigation: Some(NavigationConfig {
                drift_rate: 0.0,
                drift_fraction: 0.01,
                fix_interval: 10.0,
                fix_noise: 0.0,
            }),
            ..Scenario::default()
        };
        let mut n = Navigator::new(&sc, 0).unwrap();
        // 100 units/s along x: after 9.99 s, 999 units travelled, 9.99 off.
        let mut last = 0.0;
        for tick in 0..1000u64 {
            let truth = v2(tick as f64, 0.0);
            let est = n.locate(tick, truth);
            // Asked again for the same tick: the same answer, no new draw.
            assert_eq!(n.locate(tick, truth), est);
            last = (est - truth).norm();
        }
        assert!((last - 9.99).abs() < 1e-9, "{last}");
        let truth = v2(1000.0, 0.0);
        assert_eq!(n.locate(1000, truth), truth);
    }
}
