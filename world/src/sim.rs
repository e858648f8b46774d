//! The world's state for a run: terrain, every vehicle's pose, who is
//! alive. Truth out, commands in, exact integration per tick.

use crate::current::Current;
use crate::dynamics::{step_exact, Limits, Pose};
use crate::motion::FieldMotion;
use crate::terrain::Terrain;
use fleet_common::decimal::readable;
use fleet_common::geom::{v2, Vec2};
use fleet_common::rng::Rng;
use fleet_common::scenario::{Scenario, ScenarioError};

/// Stream tag of the start placement draws.
const PLACEMENT_STREAM: u64 = 0x504c_4143_4500;

/// Start poses: N positions uniform in the disc of radius `start.spread`
/// around `start.centre`, headings uniform in (-π, π], from the seed.
pub fn initial_poses(sc: &Scenario) -> Vec<Pose> {
    let mut rng = Rng::new(sc.seed, PLACEMENT_STREAM);
    let c = v2(sc.start.centre[0], sc.start.centre[1]);
    (0..sc.vehicles)
        .map(|_| {
            let r = sc.start.spread * rng.uniform().sqrt();
            let a = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            let th = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            Pose {
                x: c.x + r * a.cos(),
                y: c.y + r * a.sin(),
                theta: th,
            }
        })
        .collect()
}

/// Checks that every start position has a reading (inside the terrain and
/// not on land); the error names `start.centre`.
pub fn check_start(sc: &Scenario, terrain: &Terrain) -> Result<(), ScenarioError> {
    for (i, p) in initial_poses(sc).iter().enumerate() {
        if terrain.value(v2(p.x, p.y)).is_none() {
            let b = terrain.bounds();
            return Err(ScenarioError::Invalid {
                key: "start.centre".into(),
                reason: format!(
                    "vehicle {i} would start at ({:.1}, {:.1}), outside the terrain or on land \
                     (terrain `{}` spans x {:.1}..{:.1}, y {:.1}..{:.1})",
                    readable(p.x),
                    readable(p.y),
                    terrain.name(),
                    b.min.x,
                    b.max.x,
                    b.min.y,
                    b.max.y
                ),
            });
        }
    }
    Ok(())
}

/// The range of the true field over its bounds, sampled on the grid that
/// the true isocline is traced on; `None` when no sample is in water.
pub fn value_range(terrain: &Terrain) -> Option<(f64, f64)> {
    let b = terrain.bounds();
    let h = terrain.truth_spacing();
    let nx = ((b.max.x - b.min.x) / h).floor() as usize + 1;
    let ny = ((b.max.y - b.min.y) / h).floor() as usize + 1;
    let mut range: Option<(f64, f64)> = None;
    for j in 0..ny {
        for i in 0..nx {
            let p = v2(b.min.x + i as f64 * h, b.min.y + j as f64 * h);
            if let Some(f) = terrain.truth_value(p) {
                let r = range.get_or_insert((f, f));
                r.0 = r.0.min(f);
                r.1 = r.1.max(f);
            }
        }
    }
    range
}

/// A level the field takes somewhere in water: outside the field's range
/// there is no isocline to track, and a run would end without contact.
pub fn check_level(sc: &Scenario, terrain: &Terrain) -> Result<(), ScenarioError> {
    let Some((lo, hi)) = value_range(terrain) else {
        return Err(ScenarioError::Invalid {
            key: "terrain".into(),
            reason: format!(
                "terrain `{}` has no water (every cell is NODATA)",
                terrain.name()
            ),
        });
    };
    if !(lo < sc.level && sc.level < hi) {
        return Err(ScenarioError::Invalid {
            key: "level".into(),
            reason: format!(
                "{} is outside the range of terrain `{}` in water, {lo} to {hi}: it has no isocline there",
                readable(sc.level),
                terrain.name()
            ),
        });
    }
    Ok(())
}

/// `--start auto`: a start centre in water, off the isocline, with room.
/// Along the longest lines of the true isocline (up to eight), at 32 points
/// evenly spaced over each, a candidate centre is put `3 r_P + spread` away
/// along the normal, on either side. A candidate qualifies when every start
/// pose is in water (as [`check_start`] checks), it is at least `2 r_P` from
/// every line of the level, and a formation fits in water at it, at its
/// foot on the line and on the way between. Of those, the one with the most
/// water round both it and its foot (the smaller [`clearance`], up to
/// 10 r_P) is taken, the first on a tie: a start in the open, not in a bay
/// or against the grid's edge. Deterministic for a scenario.
///
/// [`clearance`]: crate::metrics::clearance
pub fn auto_start(sc: &Scenario, terrain: &Terrain) -> Result<[f64; 2], ScenarioError> {
    use crate::metrics::{clearance, formation_fits};
    let truth = crate::metrics::TrueIsocline::extract(terrain, sc.level);
    let r = sc.formation.radius;
    let r_reach = sc.reach_radius();
    let off = 3.0 * r + sc.start.spread;
    let mut lines: Vec<_> = truth.lines().iter().collect();
    lines.sort_by(|a, b| b.length().total_cmp(&a.length()));
    let mut best: Option<([f64; 2], f64)> = None;
    for line in lines.iter().take(8) {
        let n = line.segment_count();
        for k in 0..32.min(n) {
            let (a, b) = line.segment(k * n / 32.min(n));
            let d = b - a;
            if d.norm() == 0.0 {
                continue;
            }
            let normal = fleet_common::geom::perp(d / d.norm());
            let foot = (a + b) * 0.5;
            for side in [1.0, -1.0] {
                let c = foot + normal * (side * off);
                let mut cand = sc.clone();
                cand.start.centre = [c.x, c.y];
                // The full polygon at the start; on the way in, the
                // smallest the fleet flies (one that fits the water
                // shrinks near the coast).
                let room = formation_fits(terrain, c, r)
                    && (0..8).all(|j| {
                        formation_fits(terrain, foot + (c - foot) * (j as f64 / 8.0), r_reach)
                    });
                if !(room
                    && check_start(&cand, terrain).is_ok()
                    && truth.index.distance(c) >= 2.0 * r)
                {
                    continue;
                }
                let score = clearance(terrain, c, 0.5 * r, 10.0 * r).min(clearance(
                    terrain,
                    foot,
                    0.5 * r,
                    10.0 * r,
                ));
                if best.is_none_or(|(_, s)| score > s) {
                    best = Some((cand.start.centre, score));
                }
            }
        }
    }
    best.map(|(c, _)| c).ok_or_else(|| ScenarioError::Invalid {
        key: "start".into(),
        reason: format!(
            "--start auto found no start in water {off:.1} off the level-{} isocline of \
             terrain `{}` with room for the formation; give --start X,Y",
            sc.level,
            terrain.name()
        ),
    })
}

/// The world of one run.
#[derive(Debug, Clone)]
pub struct World {
    pub terrain: Terrain,
    pub poses: Vec<Pose>,
    pub alive: Vec<bool>,
    /// Last applied command per vehicle.
    pub applied: Vec<(f64, f64)>,
    limits: Limits,
    dt: f64,
    /// The current the vehicles drift in (None: still water).
    current: Option<Current>,
    /// The field's motion (None: frozen).
    motion: Option<FieldMotion>,
    /// Ticks integrated so far: the world's time is `steps · dt`.
    steps: u64,
    /// Moves the world refused because they ended on land or off the
    /// field (the guard; see [`World::step`]).
    pub guard_stops: u64,
}

impl World {
    pub fn new(sc: &Scenario, terrain: Terrain) -> Self {
        let poses = initial_poses(sc);
        let n = poses.len();
        World {
            terrain,
            poses,
            alive: vec![true; n],
            applied: vec![(0.0, 0.0); n],
            limits: Limits {
                v_max: sc.vehicle.v_max,
                omega_max: sc.vehicle.omega_max,
                allow_reverse: sc.vehicle.allow_reverse,
            },
            dt: sc.dt,
            current: sc.current.as_ref().map(Current::new),
            motion: sc.field_motion.as_ref().map(FieldMotion::new),
            steps: 0,
            guard_stops: 0,
        }
    }

    /// The current the vehicles drift in, if any.
    pub fn current(&self) -> Option<&Current> {
        self.current.as_ref()
    }

    /// The world's time, s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The field value at vehicle i (None on land or outside the terrain).
    pub fn reading(&self, i: usize) -> Option<f64> {
        let p = v2(self.poses[i].x, self.poses[i].y);
        let t = self.time();
        match &self.motion {
            None => self.terrain.value_at(p, t),
            Some(m) => self.terrain.value_at(m.to_field(p, t), t),
        }
    }

    /// Whether `p` is in water at time `t`: on the field and not on land.
    fn in_water(&self, p: Vec2, t: f64) -> bool {
        match &self.motion {
            None => self.terrain.in_water_at(p, t),
            Some(m) => self.terrain.in_water_at(m.to_field(p, t), t),
        }
    }

    /// Integrates one tick. `commands[i]` is None for a vehicle that sent
    /// none: it is inert (no thrust, no turn).
    ///
    /// The guard: a vehicle in water whose step would end on land or off
    /// the field stays where it is (it still turns) and the refusal is
    /// counted in `guard_stops`. A vehicle never leaves the water; runs
    /// that stay in it are not changed.
    pub fn step(&mut self, commands: &[Option<(f64, f64)>]) {
        let t = self.time();
        for i in 0..self.poses.len() {
            let (v, w) = match commands.get(i).copied().flatten() {
                Some((v, w)) => self.limits.apply(v, w),
                None => (0.0, 0.0),
            };
            self.applied[i] = (v, w);
            let pose = self.poses[i];
            let next = match &self.current {
                None => step_exact(pose, v, w, self.dt),
                Some(c) => c.step(pose, v, w, t, self.dt),
            };
            let moved = next.x != pose.x || next.y != pose.y;
            self.poses[i] = if moved
                && !self.in_water(v2(next.x, next.y), t + self.dt)
                && self.in_water(v2(pose.x, pose.y), t)
            {
                self.guard_stops += 1;
                // Slide along the coast: the step's larger component along
                // one grid axis that stays in water, else stay. (A grid's
                // coast is a staircase of cells; without the slide a vehicle
                // in one of its corners, heading out of it at an angle,
                // could never leave.)
                let (dx, dy) = (next.x - pose.x, next.y - pose.y);
                let mut slides = [(dx, 0.0), (0.0, dy)];
                if dy.abs() > dx.abs() {
                    slides.swap(0, 1);
                }
                let slide = slides.into_iter().find(|&(sx, sy)| {
                    (sx != 0.0 || sy != 0.0)
                        && self.in_water(v2(pose.x + sx, pose.y + sy), t + self.dt)
                });
                let (sx, sy) = slide.unwrap_or((0.0, 0.0));
                Pose {
                    x: pose.x + sx,
                    y: pose.y + sy,
                    theta: next.theta,
                }
            } else {
                next
            };
        }
        self.steps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_is_seeded_and_inside_the_disc() {
        let sc = Scenario::default();
        let a = initial_poses(&sc);
        assert_eq!(a, initial_poses(&sc));
        let mut other = sc.clone();
        other.seed = 2;
        assert_ne!(a, initial_poses(&other));
        for p in &a {
            let d = ((p.x + 2300.0).powi(2) + (p.y + 1100.0).powi(2)).sqrt();
            assert!(d <= 200.0);
        }
    }

    #[test]
    fn start_outside_the_terrain_names_the_key() {
        let mut sc = Scenario::default();
        sc.start.centre = [50_000.0, 0.0];
        let err = check_start(&sc, &Terrain::Hills).unwrap_err();
        assert!(err.to_string().contains("start.centre"), "{err}");
        assert!(check_start(&Scenario::default(), &Terrain::Hills).is_ok());
    }
}
