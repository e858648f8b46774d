//! A survey mission (docs/survey.md): a ladder of levels tracked one after
//! another ([`Ladder`]), or parallel transects each vehicle flies on its
//! own ([`Lanes`]); the path the vehicles travelled, against an optional
//! budget; and when the survey is done.
//!
//! A level of the ladder is done when its isocline has been covered: the
//! formation's centre came within the contact distance (5 % of r_P) of the
//! reconstructed isocline, went away from that point by more than two
//! radii and came back within half a radius of it, heading the way it
//! left (a closed loop); or its track since contact closed on itself
//! anywhere (within half a radius of a point it had passed at least six
//! radii of travel before, heading the same way: a loop whose contact was
//! made off it); or the fleet turned round at both ends of an open
//! isoline (its second turn after contact). An open isoline retraced
//! after a turn passes its own track heading the other way, so it does not
//! close. Then the next level of the ladder becomes the target:
//! the tracking strategy climbs or descends to it along the reconstructed
//! gradient (the level climb of eq 58), the formation kept as it is.

use fleet_common::geom::Vec2;
use fleet_common::scenario::{LaneLayout, LevelsConfig, Pattern, Scenario, SurveyConfig};
use fleet_survey::lawnmower::{self, Layout, Region};

/// The contact distance as a fraction of r_P (docs/method.md §10).
const CONTACT: f64 = 0.05;
/// A loop closes when the centre, having been farther than `LEAVE` radii
/// from where it made contact, comes back within `RETURN` radii of it, or
/// comes back within `RETURN` radii of its own track (below).
const LEAVE: f64 = 2.0;
const RETURN: f64 = 0.5;
/// The centre's track since contact keeps a point every `TRACK_STEP` radii
/// of travel; it closes on itself when the centre comes within `RETURN`
/// radii of a point at least `LOOP_MIN` radii of travel behind, heading
/// within 45° of the way it headed there (so that an open isoline
/// retraced after a turn at its end, which passes its points heading the
/// other way, does not close).
const TRACK_STEP: f64 = 0.25;
const LOOP_MIN: f64 = 6.0;
const SAME_WAY: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Why a survey ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// Every level was charted (every lane flown).
    AllLevels,
    /// The path budget was spent.
    Budget,
}

impl Ended {
    /// As in `summary.json`'s `survey.ended`.
    pub fn as_str(self) -> &'static str {
        match self {
            Ended::AllLevels => "all-levels",
            Ended::Budget => "budget",
        }
    }
}

/// Where a survey stands, for the status of a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// The level tracked now (the last one once done).
    pub level: f64,
    /// Levels (isoclines) done so far.
    pub levels_done: usize,
    /// The path travelled, summed over the vehicles (field units).
    pub path: f64,
    /// Why the survey ended, once it has.
    pub ended: Option<Ended>,
}

/// The path each vehicle travelled, summed, and the budget it is held to.
#[derive(Debug, Clone)]
struct Odometer {
    last: Vec<Option<Vec2>>,
    path: f64,
    budget: Option<f64>,
}

impl Odometer {
    fn new(vehicles: usize, budget_km: Option<f64>) -> Self {
        Odometer {
            last: vec![None; vehicles],
            path: 0.0,
            budget: budget_km.map(|b| b * 1000.0),
        }
    }

    /// Adds each reported vehicle's step since its last report; true once
    /// the budget is spent.
    fn add(&mut self, positions: &[(usize, Vec2)]) -> bool {
        for &(id, p) in positions {
            if let Some(slot) = self.last.get_mut(id) {
                if let Some(q) = *slot {
                    let step = (p - q).norm();
                    if step.is_finite() {
                        self.path += step;
                    }
                }
                *slot = Some(p);
            }
        }
        self.budget.is_some_and(|b| self.path >= b)
    }
}

/// The contact with the current level, and what the centre did since.
#[derive(Debug, Clone)]
struct Contact {
    /// Turns at an end the fleet had made when contact was made.
    turns: u32,
    track: Track,
}

/// The centre's track since contact, a point every [`TRACK_STEP`] radii.
#[derive(Debug, Clone)]
struct Track {
    /// Each kept point: where, the travel to it, the unit direction of the
    /// step that reached it (the first, the contact point, has none).
    points: Vec<(Vec2, f64, Vec2)>,
    /// The centre went farther than [`LEAVE`] radii from the contact point.
    left: bool,
}

impl Track {
    fn new(at: Vec2) -> Self {
        Track {
            points: vec![(at, 0.0, Vec2::zeros())],
            left: false,
        }
    }

    /// The centre is at `c`; true when the track has closed: back within
    /// [`RETURN`] radii of the contact point after leaving it by [`LEAVE`],
    /// or of a later point of the track (checked as each point is kept),
    /// heading the same way both times (see [`TRACK_STEP`]).
    fn closes(&mut self, c: Vec2, r_p: f64) -> bool {
        let (contact, _, _) = self.points[0];
        let away = (c - contact).norm();
        self.left |= away > LEAVE * r_p;
        let heading = |k: usize| self.points.get(k).map(|p| p.2);
        if let (true, Some(first), Some(now)) =
            (self.left, heading(1), heading(self.points.len() - 1))
        {
            if away < RETURN * r_p && first.dot(&now) >= SAME_WAY {
                return true;
            }
        }
        let &(last, travel, _) = self.points.last().expect("the contact point");
        let step = (c - last).norm();
        if !(step.is_finite() && step >= TRACK_STEP * r_p) {
            return false;
        }
        let dir = (c - last) / step;
        let travel = travel + step;
        let closed = self.points[1..].iter().any(|&(p, at, d)| {
            travel - at >= LOOP_MIN * r_p
                && (c - p).norm() < RETURN * r_p
                && d.dot(&dir) >= SAME_WAY
        });
        self.points.push((c, travel, dir));
        closed
    }
}

/// The levels, in the order they are visited, and the one tracked now.
#[derive(Debug, Clone)]
pub struct Ladder {
    levels: Vec<f64>,
    index: usize,
    contact: Option<Contact>,
    odometer: Odometer,
    ended: Option<Ended>,
}

impl Ladder {
    /// The ladder `levels` (already in visiting order), budgeted.
    pub fn new(levels: Vec<f64>, vehicles: usize, budget_km: Option<f64>) -> Self {
        Ladder {
            levels,
            index: 0,
            contact: None,
            odometer: Odometer::new(vehicles, budget_km),
            ended: None,
        }
    }

    /// The level tracked now.
    pub fn level(&self) -> f64 {
        self.levels[self.index.min(self.levels.len() - 1)]
    }

    /// Where the survey stands.
    pub fn progress(&self) -> Progress {
        Progress {
            level: self.level(),
            levels_done: self.index.min(self.levels.len()),
            path: self.odometer.path,
            ended: self.ended,
        }
    }

    /// One tick: the vehicles' positions (by id), the centroid `c`, its
    /// distance to the reconstructed isocline of the current level (`None`
    /// when there is none), the turns at ends made so far, r_P. True when
    /// the fleet moves on to the next level this tick.
    pub fn observe(
        &mut self,
        positions: &[(usize, Vec2)],
        c: Vec2,
        distance: Option<f64>,
        turns: u32,
        r_p: f64,
    ) -> bool {
        if self.ended.is_some() {
            return false;
        }
        if self.odometer.add(positions) {
            self.ended = Some(Ended::Budget);
            return false;
        }
        let Some(contact) = &mut self.contact else {
            if distance.is_some_and(|d| d <= CONTACT * r_p) {
                self.contact = Some(Contact {
                    turns,
                    track: Track::new(c),
                });
            }
            return false;
        };
        let closed = contact.track.closes(c, r_p);
        let both_ends = turns >= contact.turns + 2;
        if !(closed || both_ends) {
            return false;
        }
        self.index += 1;
        self.contact = None;
        if self.index >= self.levels.len() {
            self.ended = Some(Ended::AllLevels);
            return false;
        }
        true
    }
}

/// A lawnmower: each vehicle follows its own polyline (from where it
/// started to the end of its lanes) by chasing a point a fixed distance
/// ahead of its projection on the path.
#[derive(Debug, Clone)]
pub struct Lanes {
    /// Per vehicle id: its path, and how far along it the vehicle is.
    paths: Vec<Option<Path>>,
    /// The chased point's distance ahead of the vehicle's projection: the
    /// distance the point tracker trails a leader moving at `speed` by
    /// (speed / k_v), so that the vehicle flies at about `speed`.
    lookahead: f64,
    speed: f64,
    odometer: Odometer,
    ended: Option<Ended>,
    spacing: f64,
    /// A path is flown once the vehicle's projection is this close to its
    /// end: the chased point stops there, and a point tracker only
    /// approaches a point that stands still.
    arrival: f64,
    /// Ticks without progress before a vehicle's path skips to its next
    /// waypoint (two minutes).
    stall_limit: u32,
}

/// One vehicle's polyline, and its progress along it (arc length).
#[derive(Debug, Clone)]
struct Path {
    points: Vec<Vec2>,
    /// Arc length at each point.
    at: Vec<f64>,
    /// The vehicle's projection, arc length (only ever grows).
    s: f64,
    /// Where the projection was when it last moved on by a metre, and the
    /// ticks since.
    mark: f64,
    stalled: u32,
}

impl Path {
    fn new(points: Vec<Vec2>) -> Self {
        let mut at = Vec::with_capacity(points.len());
        let mut s = 0.0;
        for (k, p) in points.iter().enumerate() {
            if k > 0 {
                s += (p - points[k - 1]).norm();
            }
            at.push(s);
        }
        Path {
            points,
            at,
            s: 0.0,
            mark: 0.0,
            stalled: 0,
        }
    }

    fn length(&self) -> f64 {
        self.at.last().copied().unwrap_or(0.0)
    }

    /// The point at arc length `s` (clamped to the path), and the unit
    /// direction of its segment.
    fn point(&self, s: f64) -> (Vec2, Vec2) {
        let s = s.clamp(0.0, self.length());
        let k = self
            .at
            .partition_point(|&a| a <= s)
            .clamp(1, self.points.len().max(2) - 1);
        let (a, b) = (self.points[k - 1], self.points[k]);
        let len = self.at[k] - self.at[k - 1];
        let dir = if len > 0.0 {
            (b - a) / len
        } else {
            Vec2::zeros()
        };
        (a + dir * (s - self.at[k - 1]), dir)
    }

    /// Counts a tick without a metre of progress; after `limit` of them
    /// (a vehicle held by a coast the plan did not know, say) the
    /// projection skips to the path's next waypoint.
    fn watch_progress(&mut self, limit: u32) {
        if self.s >= self.mark + 1.0 {
            self.mark = self.s;
            self.stalled = 0;
            return;
        }
        self.stalled += 1;
        if self.stalled > limit {
            let k = self.at.partition_point(|&a| a <= self.s);
            self.s = self.at.get(k).copied().unwrap_or(self.length());
            self.mark = self.s;
            self.stalled = 0;
        }
    }

    /// Moves the projection forward to the point of the path nearest `q`
    /// within `window` of arc length ahead (the vehicle never goes back).
    fn advance(&mut self, q: Vec2, window: f64) {
        let end = (self.s + window).min(self.length());
        let mut best = (f64::INFINITY, self.s);
        let first = self.at.partition_point(|&a| a <= self.s).saturating_sub(1);
        for k in first.max(1)..self.points.len() {
            if self.at[k - 1] > end {
                break;
            }
            let (a, b) = (self.points[k - 1], self.points[k]);
            let ab = b - a;
            let len2 = ab.norm_squared();
            let t = if len2 > 0.0 {
                ((q - a).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let s = (self.at[k - 1] + t * (self.at[k] - self.at[k - 1])).clamp(self.s, end);
            let d = (self.point(s).0 - q).norm();
            if d < best.0 {
                best = (d, s);
            }
        }
        self.s = best.1;
    }
}

impl Lanes {
    /// The plan of `survey` over its region for the vehicles starting at
    /// `starts` (by id), flown at `speed` by vehicles of gain `k_v`.
    pub fn new(
        survey: &SurveyConfig,
        starts: &[Vec2],
        speed: f64,
        k_v: f64,
        lookahead_floor: f64,
        dt: f64,
    ) -> Result<Self, String> {
        let [x0, y0, x1, y1] = survey
            .region
            .ok_or("a lawnmower needs its region (survey.region)")?;
        let spacing = survey
            .lane_spacing
            .ok_or("a lawnmower needs its lane spacing (survey.lane_spacing)")?;
        let region = Region {
            x0,
            y0,
            x1,
            y1,
            angle: survey.lane_angle,
        };
        let layout = match survey.layout {
            LaneLayout::OneLaneEach => Layout::OneLaneEach,
            LaneLayout::LineAbreast => Layout::LineAbreast,
        };
        // The launcher's plan, cut to water; else the region's own.
        let strips = match survey.lanes.is_empty() {
            false => survey.lanes.clone(),
            true => {
                lawnmower::plan(&region, starts.len(), spacing, layout)
                    .map_err(|e| e.to_string())?
                    .paths
            }
        };
        // The strips go across the lanes in order; so do the vehicles, by
        // where they start across the lanes (the shortest transits).
        let across = |p: &Vec2| -survey.lane_angle.sin() * p.x + survey.lane_angle.cos() * p.y;
        let mut by_across: Vec<usize> = (0..starts.len()).collect();
        by_across.sort_by(|&a, &b| across(&starts[a]).total_cmp(&across(&starts[b])));
        let mut paths = vec![None; starts.len()];
        for (lanes, &id) in strips.iter().zip(&by_across) {
            let mut points = vec![starts[id]];
            points.extend(lanes.iter().map(|p| Vec2::new(p[0], p[1])));
            paths[id] = Some(Path::new(points));
        }
        Ok(Lanes {
            paths,
            lookahead: (speed / k_v).max(lookahead_floor),
            speed,
            odometer: Odometer::new(starts.len(), survey.budget_km),
            ended: None,
            spacing,
            arrival: lookahead_floor,
            stall_limit: (120.0 / dt).ceil().min(f64::from(u32::MAX)) as u32,
        })
    }

    /// The lane spacing flown.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Where the survey stands (`level` is unused by a lawnmower: 0).
    pub fn progress(&self, levels: usize) -> Progress {
        Progress {
            level: 0.0,
            levels_done: if self.ended == Some(Ended::AllLevels) {
                levels
            } else {
                0
            },
            path: self.odometer.path,
            ended: self.ended,
        }
    }

    /// One tick: each reported vehicle's leader point (the chased point)
    /// and velocity; every vehicle holds once its path is flown or the
    /// budget is spent.
    pub fn step(&mut self, positions: &[(usize, Vec2)]) -> Vec<(usize, Option<(Vec2, Vec2)>)> {
        if self.odometer.add(positions) && self.ended.is_none() {
            self.ended = Some(Ended::Budget);
        }
        let mut out = Vec::with_capacity(positions.len());
        let mut all_done = true;
        for &(id, q) in positions {
            let Some(Some(path)) = self.paths.get_mut(id) else {
                out.push((id, None));
                continue;
            };
            path.advance(q, 4.0 * self.lookahead);
            path.watch_progress(self.stall_limit);
            let done = path.s >= path.length() - self.arrival || self.ended.is_some();
            all_done &= done;
            if done {
                out.push((id, None));
                continue;
            }
            let (point, dir) = path.point(path.s + self.lookahead);
            out.push((id, Some((point, dir * self.speed))));
        }
        if all_done && self.ended.is_none() && !positions.is_empty() {
            self.ended = Some(Ended::AllLevels);
        }
        out
    }
}

/// The survey of a scenario, as the coordinator flies it.
#[derive(Debug, Clone)]
pub enum Mission {
    Ladder(Ladder),
    Lanes(Lanes),
}

impl Mission {
    /// The ladder of a scenario's survey (its levels resolved against the
    /// terrain and put in visiting order by the launcher, a list), or its
    /// lanes from where the vehicles are (`starts`, by id); `None` without
    /// a survey.
    pub fn of(sc: &Scenario, starts: &[Vec2]) -> Result<Option<Mission>, String> {
        let Some(s) = &sc.survey else {
            return Ok(None);
        };
        Ok(Some(match s.pattern {
            Pattern::Isoclines => {
                let LevelsConfig::List(levels) = &s.levels else {
                    return Err("the survey's levels are not resolved into a list".into());
                };
                if levels.is_empty() {
                    return Err("the survey has no levels".into());
                }
                Mission::Ladder(Ladder::new(levels.clone(), sc.vehicles, s.budget_km))
            }
            Pattern::Lawnmower => Mission::Lanes(Lanes::new(
                s,
                starts,
                sc.tracking.beta2,
                sc.vehicle.k_v,
                sc.formation.radius / 10.0,
                sc.dt,
            )?),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point of the circle of radius 1000 about the origin, at `a` rad.
    fn on_circle(a: f64) -> Vec2 {
        Vec2::new(1000.0 * a.cos(), 1000.0 * a.sin())
    }

    /// Feeds `l` the centre going round that circle a degree a tick, in
    /// contact, for `ks`; the first `k` at which the ladder moved on.
    fn first_switch(l: &mut Ladder, ks: std::ops::RangeInclusive<u32>, r: f64) -> Option<u32> {
        let mut switched = None;
        for k in ks {
            let c = on_circle(k as f64 * std::f64::consts::TAU / 360.0);
            if l.observe(&[(0, c)], c, Some(1.0), 0, r) {
                switched.get_or_insert(k);
            }
        }
        switched
    }

    #[test]
    fn a_level_is_done_when_its_loop_closes_and_the_budget_ends_the_ladder() {
        let r = 100.0;
        let mut l = Ladder::new(vec![1.0, 2.0], 1, None);
        // Round a circle of radius 1000 about the origin, in contact.
        let switched = first_switch(&mut l, 0..=400, r);
        let at = on_circle;
        // Contact at k = 0, left after 2 radii, back within half a radius
        // of the start at about k = 357 (2.9° short of the full turn),
        // heading the way it left.
        let k = switched.expect("the loop closed");
        assert!((355..=360).contains(&k), "{k}");
        assert_eq!(l.level(), 2.0);
        assert_eq!(l.progress().levels_done, 1);
        // Two turns at ends after contact end the second level.
        assert!(!l.observe(&[(0, at(0.0))], at(0.0), Some(0.0), 5, r));
        assert!(!l.observe(&[(0, at(0.0))], at(0.0), None, 6, r));
        assert!(!l.observe(&[(0, at(0.0))], at(0.0), None, 7, r));
        assert_eq!(l.progress().ended, Some(Ended::AllLevels));
        assert_eq!(l.progress().levels_done, 2);
        // A budget of 1 km: spent after 1 km of path.
        let mut b = Ladder::new(vec![1.0, 2.0], 2, Some(1.0));
        for k in 0..=100 {
            let p = Vec2::new(5.0 * k as f64, 0.0);
            b.observe(&[(0, p), (1, p)], p, None, 0, r);
        }
        assert_eq!(b.progress().ended, Some(Ended::Budget));
        assert!((b.progress().path - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn a_loop_closes_on_the_track_when_the_contact_was_made_off_it() {
        let r = 100.0;
        let mut l = Ladder::new(vec![1.0, 2.0], 1, None);
        // Contact one radius outside the loop (the reconstruction was off
        // there), then round the circle of radius 1000 twice: the centre
        // never comes back within half a radius of the contact point.
        let contact = Vec2::new(1100.0, 0.0);
        assert!(!l.observe(&[(0, contact)], contact, Some(1.0), 0, r));
        let switched = first_switch(&mut l, 1..=720, r);
        // The track's first points on the circle (at k = 1, heading in
        // from the contact, and k = 3, heading round) are passed again
        // after one turn, the second one heading the same way.
        let k = switched.expect("the track closed");
        assert!((355..=366).contains(&k), "{k}");
        assert_eq!(l.level(), 2.0);
    }

    #[test]
    fn an_open_isoline_retraced_after_a_turn_does_not_close() {
        let r = 100.0;
        let mut l = Ladder::new(vec![1.0, 2.0], 1, None);
        // Out along a line 3 km, a U-turn of 40 m radius, and back along
        // the same line (20 m aside): the track passes its own points,
        // heading the other way.
        let mut path: Vec<Vec2> = (0..=300).map(|k| Vec2::new(10.0 * k as f64, 0.0)).collect();
        for k in 1..=18 {
            let a = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 18.0;
            path.push(Vec2::new(3000.0 + 20.0 * a.cos(), 20.0 + 20.0 * a.sin()));
        }
        path.extend((0..=300).rev().map(|k| Vec2::new(10.0 * k as f64, 40.0)));
        for c in path {
            assert!(!l.observe(&[(0, c)], c, Some(1.0), 0, r), "closed at {c:?}");
        }
        assert_eq!(l.level(), 1.0);
        // A second turn at an end after contact is what ends it.
        let c = Vec2::new(0.0, 40.0);
        assert!(l.observe(&[(0, c)], c, Some(1.0), 2, r));
        assert_eq!(l.level(), 2.0);
    }

    #[test]
    fn a_lane_follower_chases_a_point_ahead_and_ends_at_the_path_end() {
        let mut p = Path::new(vec![
            Vec2::zeros(),
            Vec2::new(100.0, 0.0),
            Vec2::new(100.0, 50.0),
        ]);
        assert_eq!(p.length(), 150.0);
        let (pt, dir) = p.point(120.0);
        assert!(
            (pt - Vec2::new(100.0, 20.0)).norm() < 1e-12
                && (dir - Vec2::new(0.0, 1.0)).norm() < 1e-12
        );
        p.advance(Vec2::new(60.0, 3.0), 200.0);
        assert!((p.s - 60.0).abs() < 1e-9);
        // It never goes back.
        p.advance(Vec2::new(10.0, 0.0), 200.0);
        assert!((p.s - 60.0).abs() < 1e-9);
        p.advance(Vec2::new(101.0, 49.0), 200.0);
        assert!((p.s - 149.0).abs() < 1e-9, "{}", p.s);
    }

    /// Vehicles that follow their chased points (a point tracker of gain
    /// k_v with the chased velocity fed forward) fly their lanes and the
    /// lawnmower ends: the last chased point stands still at the path's
    /// end, and arriving within the tolerance is arriving.
    #[test]
    fn a_lawnmower_of_point_trackers_ends_when_every_path_is_flown() {
        let survey = SurveyConfig {
            pattern: Pattern::Lawnmower,
            region: Some([0.0, 0.0, 1000.0, 600.0]),
            lane_spacing: Some(100.0),
            ..SurveyConfig::default()
        };
        let mut q = vec![Vec2::new(-50.0, -50.0), Vec2::new(1050.0, 650.0)];
        let (speed, k_v, dt) = (1.5, 0.02, 0.5);
        let mut lanes = Lanes::new(&survey, &q, speed, k_v, 10.0, dt).unwrap();
        let mut ticks = 0;
        while lanes.progress(1).ended.is_none() && ticks < 100_000 {
            let at: Vec<(usize, Vec2)> = q.iter().copied().enumerate().collect();
            for (id, lead) in lanes.step(&at) {
                if let Some((p, v)) = lead {
                    let step = dt * (v + k_v * (p - q[id]));
                    q[id] += step;
                }
            }
            ticks += 1;
        }
        assert_eq!(
            lanes.progress(1).ended,
            Some(Ended::AllLevels),
            "{ticks} ticks"
        );
        // Six lanes of 1 km, three per vehicle, and the turns: about 3.4 km
        // each at 1.5 m/s is about 4,500 ticks of 0.5 s.
        assert!(ticks < 6000, "{ticks} ticks");
        assert!(
            lanes.progress(1).path > 6000.0,
            "{}",
            lanes.progress(1).path
        );
    }
}
