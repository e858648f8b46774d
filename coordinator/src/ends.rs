//! Turning round at the end of an open isocline (docs/method.md §13).
//!
//! An isocline that runs into the coast or off the grid has ends. There the
//! world's guard refuses the vehicles' moves onto land, the polygon stops
//! and, by eq 30, the virtual centre waits for it: the fleet would sit at the
//! end for the rest of the run. The coordinator sees no land; it sees that
//! it stopped. [`EndWatch`] compares the path the strategy commanded with the
//! distance the formation's centroid actually moved: once the strategy has
//! asked for one formation radius of travel, a net displacement below
//! `stall · commanded`, measured along the displacement it asked for (a
//! fleet sliding along the coast sideways is not getting through), means
//! the way is blocked, and the fleet turns round
//! (the direction of travel along the isocline is reversed). After a turn
//! the watch rests until the fleet has left the turning point by a radius:
//! its vehicles first turn round on their circles.
//!
//! The measure is unit-free (lengths relative to the radius, no speed or
//! time constant), and it cannot fire on a fleet that moves as commanded:
//! on any curve, a path of length r_P has a chord of at least
//! `2 sin(1/2) ≈ 0.96 r_P` when its curvature radius is ≥ r_P, and ≈ 0.84 r_P
//! for a loop of radius r_P/2. The watch restarts whenever the set of
//! vehicles changes or a joiner is on its way (the formation then waits by
//! design, eq 30).

use fleet_common::geom::{unit, Vec2};

/// Watches the formation's progress against what the strategy commanded.
#[derive(Debug, Clone, Default)]
pub struct EndWatch {
    /// Centroid where the current window began.
    anchor: Option<Vec2>,
    /// Path length the strategy commanded since then, and the sum of its
    /// velocities × dt (the displacement it asked for).
    commanded: f64,
    asked: Vec2,
    /// Turns made so far.
    turns: u32,
    /// Centroid at the last turn: the watch rests until the fleet has left
    /// it by one radius (the vehicles first turn on the spot, and a fleet
    /// turning round has not yet moved).
    turned_at: Option<Vec2>,
}

impl EndWatch {
    /// Forgets the current window (membership changed, not tracking); a
    /// rest after a turn stays.
    pub fn restart(&mut self) {
        self.anchor = None;
        self.commanded = 0.0;
        self.asked = Vec2::zeros();
    }

    /// One tick of tracking: `c` the centroid, `v` the strategy's velocity
    /// of the centre before the formation's wait (eq 30), `r_p` the
    /// formation radius, `stall` the threshold. True when the fleet is
    /// blocked and must turn round: it moved less than `stall` of one
    /// radius of commanded travel. The window then starts afresh, and the
    /// watch rests until the fleet has left the turning point by a radius.
    pub fn blocked(&mut self, c: Vec2, v: Vec2, dt: f64, r_p: f64, stall: f64) -> bool {
        if let Some(t) = self.turned_at {
            if (c - t).norm() < r_p {
                return false;
            }
            self.turned_at = None;
            self.restart();
        }
        let Some(anchor) = self.anchor else {
            self.restart();
            self.anchor = Some(c);
            return false;
        };
        let speed = v.norm();
        if !(speed.is_finite() && c.iter().all(|x| x.is_finite())) {
            self.restart();
            return false;
        }
        self.commanded += speed * dt;
        self.asked += v * dt;
        if self.commanded < r_p {
            return false;
        }
        // Progress is measured along the displacement asked for, so that a
        // fleet sliding along the coast or the grid's edge, sideways to
        // where it is going, is not taken for one that gets through.
        let moved = c - anchor;
        let progress = match unit(self.asked, 1e-12) {
            Some(u) if self.asked.norm() >= 0.5 * self.commanded => moved.dot(&u),
            _ => moved.norm(),
        };
        let stuck = progress < stall * self.commanded;
        self.restart();
        self.anchor = Some(c);
        if stuck {
            self.turns += 1;
            self.turned_at = Some(c);
        }
        stuck
    }

    /// How often the fleet turned round.
    pub fn turns(&self) -> u32 {
        self.turns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    /// Drives the watch with a centroid path `c(k)` and a constant
    /// commanded velocity; returns the ticks at which it fired.
    fn fire_ticks(path: impl Fn(usize) -> Vec2, v: Vec2, ticks: usize) -> Vec<usize> {
        fire_ticks_with(path, |_| v, ticks)
    }

    /// The same with a commanded velocity `v(k)`.
    fn fire_ticks_with(
        path: impl Fn(usize) -> Vec2,
        v: impl Fn(usize) -> Vec2,
        ticks: usize,
    ) -> Vec<usize> {
        let mut w = EndWatch::default();
        (0..ticks)
            .filter(|&k| w.blocked(path(k), v(k), DT, 100.0, 0.2))
            .collect()
    }

    #[test]
    fn a_fleet_moving_as_commanded_never_turns() {
        // Straight at 400 units/s, commanded 400.
        let v = Vec2::new(400.0, 0.0);
        assert!(fire_ticks(|k| Vec2::new(4.0 * k as f64, 0.0), v, 5000).is_empty());
        // Round a small circle (radius r_P/2) at the commanded speed and
        // heading.
        let r = 50.0;
        let circle = |k: usize| {
            let a = 4.0 * k as f64 / r;
            Vec2::new(r * a.cos(), r * a.sin())
        };
        let along = |k: usize| {
            let a = 4.0 * k as f64 / r;
            Vec2::new(-a.sin(), a.cos()) * 400.0
        };
        assert!(fire_ticks_with(circle, along, 5000).is_empty());
        // Half the commanded speed (a formation slowed by eq 30).
        assert!(fire_ticks(|k| Vec2::new(2.0 * k as f64, 0.0), v, 5000).is_empty());
    }

    #[test]
    fn a_blocked_fleet_turns_once_per_radius_of_commanded_travel() {
        // Stuck at one point, commanded 400 units/s: r_P = 100 of commanded
        // path in 25 ticks; then it rests while the fleet has not moved away.
        let v = Vec2::new(400.0, 0.0);
        let fired = fire_ticks(|_| Vec2::new(3.0, 4.0), v, 1000);
        assert_eq!(fired, vec![25]);
        // Blocked again after going back one radius (at 4 units a tick from
        // tick 26): it rests until tick 51, then 25 ticks of a window in
        // which it moves 100; then stuck at tick 100, fired at 126.
        let path = |k: usize| Vec2::new(4.0 * (k.clamp(26, 100) - 26) as f64, 0.0);
        assert_eq!(fire_ticks(path, v, 300), vec![25, 126]);
        // Creeping at a tenth of the commanded speed is blocked too.
        let fired = fire_ticks(|k| Vec2::new(0.4 * k as f64, 0.0), v, 30);
        assert_eq!(fired, vec![25]);
    }

    #[test]
    fn a_fleet_sliding_sideways_along_the_coast_is_blocked() {
        // Commanded east at 400 units/s; the guard lets it slide north at
        // 2 units a tick: it moves, but not where it is going.
        let v = Vec2::new(400.0, 0.0);
        let fired = fire_ticks(|k| Vec2::new(0.0, 2.0 * k as f64), v, 30);
        assert_eq!(fired, vec![25]);
    }

    #[test]
    fn restart_and_bad_numbers_forget_the_window() {
        let mut w = EndWatch::default();
        let v = Vec2::new(400.0, 0.0);
        for _ in 0..20 {
            assert!(!w.blocked(Vec2::zeros(), v, DT, 100.0, 0.2));
        }
        w.restart();
        for _ in 0..20 {
            assert!(!w.blocked(Vec2::zeros(), v, DT, 100.0, 0.2));
        }
        assert!(!w.blocked(Vec2::zeros(), Vec2::new(f64::NAN, 0.0), DT, 100.0, 0.2));
        assert_eq!(w.turns(), 0);
        let fired = (0..30)
            .filter(|_| w.blocked(Vec2::zeros(), v, DT, 100.0, 0.2))
            .count();
        assert_eq!((fired, w.turns()), (1, 1));
    }
}
