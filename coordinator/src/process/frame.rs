//! The coordinator's tick on the world's truth frame: the links simulated
//! from where the frame puts every vehicle (the process fleet and its
//! replay share this).

use crate::links::{Links, Truth};
use crate::{Coordinator, Report, Status};
use fleet_bus::msg::TruthFrame;
use fleet_common::control::Setpoint;
use fleet_common::geom::v2;
use fleet_common::scenario::Scenario;

/// Every vehicle at tick `frame.tick` of the process fleet: the world's
/// truth frame (true pose, the motion applied over the last tick) and
/// the reports of the tick, one per vehicle id (a vehicle that reported
/// is alive; its report holds its position estimate and reading).
pub(crate) fn truth_of_frame(frame: &TruthFrame, reports: &[Option<Report>]) -> Vec<Truth> {
    reports
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = frame.vehicles[i];
            Truth {
                alive: r.is_some(),
                pos: v2(t.x, t.y),
                located: r.map_or(v2(t.x, t.y), |r| r.pos),
                theta: t.theta,
                v: t.v,
                omega: t.omega,
                measurement: r.and_then(|r| r.measurement),
            }
        })
        .collect()
}

/// One tick of `coord` in the process fleet (and in its replay) behind
/// `links`: [`Links::step`] on the world's truth frame of the tick and
/// the tick's reports, one per vehicle id. The links are built at the
/// first tick (again after a restart: `links` is then `None`), starting
/// from where the frame puts every vehicle.
pub(crate) fn step_on_frame(
    links: &mut Option<Links>,
    sc: &Scenario,
    coord: &mut Coordinator,
    tick: u64,
    frame: &TruthFrame,
    reports: &[Option<Report>],
) -> (Vec<(usize, Setpoint)>, Status) {
    if links.is_none() {
        let start = truth_of_frame(frame, &vec![None; reports.len()]);
        *links = Links::new(sc, &start, tick as f64 * sc.dt);
    }
    match links {
        Some(l) => l.step(coord, tick, &truth_of_frame(frame, reports)),
        // Ideal links: the reports as they stand.
        None => coord.step(tick, &reports.iter().flatten().copied().collect::<Vec<_>>()),
    }
}
