//! Fitting the water (beyond the paper; docs/method.md §15). An isobath
//! that runs closer to the coast, or to the grid's edge, than the formation
//! radius leaves no room for the polygon: the world's guard holds back the
//! vehicles on the land side, the shape breaks and, by eq 30, the centre
//! waits for them. The coordinator sees no land. It sees a vehicle that
//! does not go where it is told: [`WaterFit`] watches each vehicle's
//! progress towards the leader point it was sent, and a vehicle that heads
//! for its leader, is told to move (by the tracking law `v = k_v (q_d -
//! q)·h`, clamped at v_max) and makes less than a quarter of that headway,
//! for [`PIN_TICKS`] ticks in a row, is held back.
//!
//! Where a vehicle was held back, the coast (or the edge) is: the watch
//! remembers those points while they are within [`FORGET`] × r_P of the
//! centroid, and the room the water leaves is [`ROOM_SHARE`] × the
//! distance from the centroid to the nearest of them. While a vehicle is
//! held back the radius shrinks at [`SHRINK_RATE`] × v_max, down to
//! `formation.water_min_radius` × r_P; otherwise it moves towards the
//! room (or the nominal, or adaptive, radius if that is smaller), shrinking
//! at that rate and growing at [`GROW_RATE`] × v_max. So along a narrow
//! shelf the polygon stays about as wide as the water, and grows back as
//! the fleet leaves the points it met. The polygon is only
//! scaled about its centre, as by the adaptive radius (the same radial
//! feed-forward of ṙ), so it stays regular and convex and its vehicles
//! apart. Rates and distances are in the vehicles' own terms (their top
//! speed, the formation radius). Tuned at the paper's scale: at an AUV's,
//! where a vehicle trails its leader by tens of metres along the track, a
//! vehicle sliding along a straight coast still makes most of its headway
//! and is not seen as held (docs/method.md §15).
//!
//! The watch uses the positions the coordinator is given: on acoustic
//! links, a vehicle's position between its reports is propagated from its
//! reported speed, so a held vehicle shows only at its next report.

use crate::control::Report;
use fleet_common::geom::{unit, Vec2};

/// A vehicle that makes less than this share of the headway its tracking
/// law asks for is not getting through.
pub const HEADWAY_SHARE: f64 = 0.25;
/// Ticks in a row it must be so to count as held back.
pub const PIN_TICKS: u32 = 3;
/// Shrink rate while a vehicle is held back, × v_max.
pub const SHRINK_RATE: f64 = 0.25;
/// Grow rate, × v_max.
pub const GROW_RATE: f64 = 0.01;
/// Points where vehicles were held back are forgotten farther than this
/// from the centroid, × r_P.
pub const FORGET: f64 = 2.0;
/// The share of the distance to the nearest such point the radius may
/// take.
pub const ROOM_SHARE: f64 = 0.9;
/// While the water holds the polygon in, the centre slows in the curve's
/// bends (`crate::strategy::bend_slowdown`) with this power: in a narrow
/// inlet the polygon, shrunk, sees a sharp corner only just before it.
pub const BEND_POWER: f64 = 2.0;
/// At most this many points are kept (the oldest is dropped), and a new
/// one within [`POINT_SPACING`] × r_P of one kept is not added.
pub const MAX_POINTS: usize = 64;
pub const POINT_SPACING: f64 = 0.05;
/// A leader closer than this (× r_P) to its vehicle asks for no headway
/// worth watching.
pub const MIN_LAG: f64 = 0.02;

/// What the watch needs of the vehicles and the formation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaterParams {
    /// Nominal radius r_P.
    pub nominal: f64,
    /// Smallest radius.
    pub min: f64,
    /// The vehicles' top speed and tracking gain k_v.
    pub v_max: f64,
    pub k_v: f64,
    pub dt: f64,
}

/// The radius cap fitting the water.
#[derive(Debug, Clone)]
pub struct WaterFit {
    p: WaterParams,
    cap: f64,
    /// Where vehicles were held back.
    blocked: Vec<Vec2>,
    /// The radius wanted at the last tick.
    wanted: f64,
    /// Each vehicle's position at the last tick and its ticks held back.
    last: Vec<Option<Vec2>>,
    held: Vec<u32>,
}

impl WaterFit {
    pub fn new(p: WaterParams, vehicles: usize) -> WaterFit {
        WaterFit {
            p,
            cap: p.nominal,
            blocked: Vec::new(),
            wanted: p.nominal,
            last: vec![None; vehicles],
            held: vec![0; vehicles],
        }
    }

    /// Forgets the vehicles' last positions (the polygon was re-formed or
    /// its leaders were moved): the next tick only records them.
    pub fn forget(&mut self) {
        self.last.iter_mut().for_each(|l| *l = None);
        self.held.iter_mut().for_each(|h| *h = 0);
    }

    /// Whether vehicle `r`, sent last tick to `leader`, is held back this
    /// tick (and records its position).
    fn held_back(&mut self, r: &Report, leader: Option<Vec2>) -> bool {
        let Some(slot) = self.last.get_mut(r.id) else {
            return false;
        };
        let before = slot.replace(r.pos);
        let (Some(before), Some(leader)) = (before, leader) else {
            self.held[r.id] = 0;
            return false;
        };
        let h = Vec2::new(r.theta.cos(), r.theta.sin());
        let d = leader - before;
        let asked = (self.p.k_v * d.dot(&h)).clamp(0.0, self.p.v_max) * self.p.dt;
        let heading_for_it = unit(d, 1e-12).is_some_and(|u| u.dot(&h) > 0.5);
        let made = (r.pos - before).dot(&h);
        let stuck = heading_for_it
            && d.norm() > MIN_LAG * self.p.nominal
            && asked > 0.0
            && made < HEADWAY_SHARE * asked;
        let n = &mut self.held[r.id];
        *n = if stuck { n.saturating_add(1) } else { 0 };
        *n >= PIN_TICKS
    }

    /// One tick: `ordered` the polygon's vehicles, `leaders` the leader
    /// point each was sent last tick (by id), `c` their centroid, `wanted`
    /// the radius the formation would have without the water (nominal or
    /// adaptive). Returns the cap on the radius and its rate (units/s).
    pub fn step(
        &mut self,
        ordered: &[Report],
        leaders: &[Option<Vec2>],
        c: Vec2,
        wanted: f64,
    ) -> (f64, f64) {
        let mut any = false;
        for r in ordered {
            let leader = leaders.get(r.id).copied().flatten();
            if self.held_back(r, leader) {
                any = true;
                self.remember(r.pos);
            }
        }
        let reach = FORGET * self.p.nominal;
        self.blocked.retain(|b| (b - c).norm() <= reach);
        let room = self
            .blocked
            .iter()
            .map(|b| ROOM_SHARE * (b - c).norm())
            .fold(f64::INFINITY, f64::min);
        self.wanted = wanted;
        let top = wanted.max(self.p.min);
        let target = room.min(wanted).clamp(self.p.min, top);
        let (dt, v) = (self.p.dt, self.p.v_max);
        let before = self.cap;
        self.cap = if any {
            self.cap - SHRINK_RATE * v * dt
        } else if self.cap > target {
            (self.cap - SHRINK_RATE * v * dt).max(target)
        } else {
            (self.cap + GROW_RATE * v * dt).min(target)
        };
        self.cap = self.cap.clamp(self.p.min, top);
        (self.cap, (self.cap - before) / dt)
    }

    /// Remembers `p` where a vehicle was held back.
    fn remember(&mut self, p: Vec2) {
        let near = POINT_SPACING * self.p.nominal;
        if self.blocked.iter().any(|b| (b - p).norm() < near) {
            return;
        }
        if self.blocked.len() >= MAX_POINTS {
            self.blocked.remove(0);
        }
        self.blocked.push(p);
    }

    /// Whether the water held the formation in at the last tick (its cap
    /// below the radius wanted then).
    pub fn squeezing(&self) -> bool {
        self.cap < self.wanted
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> WaterParams {
        WaterParams {
            nominal: 100.0,
            min: 25.0,
            v_max: 600.0,
            k_v: 5.5,
            dt: 0.01,
        }
    }

    fn report(id: usize, pos: Vec2) -> Report {
        Report {
            id,
            pos,
            theta: 0.0,
            measurement: Some(0.0),
        }
    }

    #[test]
    fn a_vehicle_that_gets_through_never_shrinks_the_polygon() {
        let mut w = WaterFit::new(params(), 2);
        let leaders = vec![Some(Vec2::new(1000.0, 0.0)), None];
        for k in 0..100 {
            // Moving at the speed its law asks for (600, saturated).
            let r = report(0, Vec2::new(6.0 * k as f64, 0.0));
            let (cap, _) = w.step(&[r], &leaders, r.pos, 100.0);
            assert_eq!(cap, 100.0);
        }
        assert!(!w.squeezing());
    }

    #[test]
    fn a_held_vehicle_shrinks_it_and_the_room_it_met_bounds_the_growth() {
        let mut w = WaterFit::new(params(), 1);
        // Held at the origin, its leader 50 ahead; the centroid 60 behind.
        let leaders = vec![Some(Vec2::new(50.0, 0.0))];
        let held = report(0, Vec2::zeros());
        let c = Vec2::new(-60.0, 0.0);
        let caps: Vec<f64> = (0..200)
            .map(|_| w.step(&[held], &leaders, c, 100.0).0)
            .collect();
        // Recorded at tick 0, stuck from tick 1, held from tick PIN_TICKS.
        let first = PIN_TICKS as usize;
        assert_eq!(caps[first - 1], 100.0);
        assert!((caps[first] - (100.0 - SHRINK_RATE * 600.0 * 0.01)).abs() < 1e-9);
        assert_eq!(*caps.last().unwrap(), 25.0);
        assert!(w.squeezing());
        // Free again (its leader reached): it grows at GROW_RATE v_max up
        // to ROOM_SHARE of the distance to where it was held, 54.
        let free = vec![Some(Vec2::zeros())];
        let (cap, rate) = w.step(&[held], &free, c, 100.0);
        assert!((cap - 25.0 - GROW_RATE * 6.0).abs() < 1e-9 && rate > 0.0);
        for _ in 0..2000 {
            w.step(&[held], &free, c, 100.0);
        }
        assert!((w.step(&[held], &free, c, 100.0).0 - ROOM_SHARE * 60.0).abs() < 1e-9);
        // Farther than FORGET r_P from it, the point is forgotten and the
        // polygon grows back to what is wanted (80 here).
        let far = Vec2::new(-250.0, 0.0);
        for _ in 0..2000 {
            w.step(&[held], &free, far, 80.0);
        }
        assert_eq!(w.step(&[held], &free, far, 80.0).0, 80.0);
        assert!(!w.squeezing());
    }

    #[test]
    fn a_vehicle_turning_towards_its_leader_is_not_held() {
        // The leader is behind the vehicle: the law asks for no headway.
        let mut w = WaterFit::new(params(), 1);
        let leaders = vec![Some(Vec2::new(-50.0, 0.0))];
        for _ in 0..50 {
            let r = report(0, Vec2::zeros());
            assert_eq!(w.step(&[r], &leaders, r.pos, 100.0).0, 100.0);
        }
    }
}
