//! The coordinator's side of a survey (see [`crate::mission`]): the ladder
//! followed after each tick of tracking, the level moved to the next rung
//! when one is done; and a lawnmower's ticks, each vehicle chasing a point
//! along its own lanes instead of keeping a formation.

use super::{Coordinator, Report, Status};
use crate::ends::EndWatch;
use crate::formation::formation_error;
use crate::mission::{Lanes, Mission};
use crate::strategy::StrategyState;
use fleet_common::control::{Phase, Setpoint};
use fleet_common::geom::{centroid, Vec2};
use fleet_common::scenario::Pattern;

impl Coordinator {
    /// Whether the scenario's survey is a lawnmower.
    pub(super) fn is_lawnmower(&self) -> bool {
        self.sc
            .survey
            .as_ref()
            .is_some_and(|s| s.pattern == Pattern::Lawnmower)
    }

    /// After a tick of tracking: the ladder's odometer, its contact with
    /// the current level and whether that level is done; on to the next
    /// rung if so. The status says where the survey stands.
    pub(super) fn follow_ladder(&mut self, reports: &[Report], status: &mut Status) {
        let Some(Mission::Ladder(ladder)) = &mut self.mission else {
            return;
        };
        let positions: Vec<(usize, Vec2)> = reports.iter().map(|r| (r.id, r.pos)).collect();
        let distance = (status.phase == Phase::Keeping && status.isocline_found)
            .then(|| distance_to(status.centroid, &status.curve))
            .flatten();
        let next = ladder.observe(
            &positions,
            status.centroid,
            distance,
            self.ends.turns(),
            self.sc.formation.radius,
        );
        let progress = ladder.progress();
        if next {
            tracing::info!(
                from = self.level,
                to = progress.level,
                done = progress.levels_done,
                "survey: level done, on to the next"
            );
            self.next_level(progress.level);
        }
        status.survey = Some(progress);
    }

    /// The level becomes `level`: the fleet climbs or descends to it, and
    /// finds its direction of travel and the ends of its isocline afresh.
    fn next_level(&mut self, level: f64) {
        self.level = level;
        self.tracked = false;
        self.orientation = None;
        self.ends = EndWatch::default();
        self.strategy = StrategyState::default();
        self.intent = Vec2::zeros();
    }

    /// One tick of a lawnmower: each vehicle chases its point along its
    /// lanes (planned at the first tick, from where the vehicles are), and
    /// holds once its lanes are flown or the budget is spent.
    pub(super) fn lawnmower(
        &mut self,
        tick: u64,
        reports: &[Report],
    ) -> (Vec<(usize, Setpoint)>, Status) {
        let rep = self.take_reports(reports);
        let positions: Vec<(usize, Vec2)> = rep.iter().map(|r| (r.id, r.pos)).collect();
        if self.mission.is_none() {
            self.mission = self.plan_lanes(&rep);
        }
        let pts: Vec<Vec2> = rep.iter().map(|r| r.pos).collect();
        let c = centroid(&pts).unwrap_or_else(Vec2::zeros);
        let mut status = self.status(tick, c, formation_error(&pts, self.radius));
        status.phase = Phase::Keeping;
        status.desired_centre = c;
        let levels = match &self.sc.survey {
            Some(s) => match &s.levels {
                fleet_common::scenario::LevelsConfig::List(v) => v.len(),
                _ => 0,
            },
            None => 0,
        };
        let Some(Mission::Lanes(lanes)) = &mut self.mission else {
            let hold = rep.iter().map(|r| (r.id, Setpoint::Hold)).collect();
            return (hold, status);
        };
        let sp = lanes
            .step(&positions)
            .into_iter()
            .map(|(id, leader)| match leader {
                Some((point, velocity)) => (id, Setpoint::Leader { point, velocity }),
                None => (id, Setpoint::Hold),
            })
            .collect();
        status.survey = Some(lanes.progress(levels));
        (sp, status)
    }

    /// The lanes of the survey for the vehicles that reported, each
    /// starting where it is; `None` (the vehicles hold) when the plan is
    /// impossible, which the launcher's checks should have refused.
    fn plan_lanes(&self, rep: &[Report]) -> Option<Mission> {
        let survey = self.sc.survey.as_ref()?;
        let n = self.sc.vehicles;
        let mut starts = vec![Vec2::zeros(); n];
        for r in rep.iter().filter(|r| r.id < n) {
            starts[r.id] = r.pos;
        }
        let k_v = self.sc.vehicle.k_v;
        let floor = self.sc.formation.radius / 10.0;
        match Lanes::new(
            survey,
            &starts,
            self.sc.tracking.beta2,
            k_v,
            floor,
            self.sc.dt,
        ) {
            Ok(l) => Some(Mission::Lanes(l)),
            Err(e) => {
                tracing::error!("survey: {e}; the vehicles hold");
                None
            }
        }
    }
}

/// The distance from `c` to the polyline `curve` (`None` when it has no
/// point).
fn distance_to(c: Vec2, curve: &[Vec2]) -> Option<f64> {
    match curve {
        [] => None,
        [p] => Some((p - c).norm()),
        _ => curve
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let ab = b - a;
                let len2 = ab.norm_squared();
                let t = if len2 > 0.0 {
                    ((c - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (a + ab * t - c).norm()
            })
            .reduce(f64::min),
    }
}
