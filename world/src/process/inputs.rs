//! What the world makes of its inputs: the gate's rule for them, the
//! commands and their latencies, the formation row of a tick.

use crate::rundir::{FormationRow, VehicleRow};
use fleet_bus::gate::Rule;
use fleet_bus::msg::{Command, StatusMsg};
use fleet_bus::process::{self, TimeMode};
use fleet_bus::record::Service;
use fleet_common::geom::{centroid, v2, Vec2};
use fleet_common::rundir::SurveyColumns;

/// Realtime: a command older than this many ticks is no longer applied.
pub(crate) const STALE_TICKS: u64 = 50;
/// Realtime latency: ticks a vehicle may skip and still have the next
/// command count as the (late) answer to them.
const SKIPPED_TICKS: u64 = 10;

/// The world's rule for a message of `service` from node `from`: fields,
/// then a tick at most `behind` old (the mode's
/// [`TimeMode::late_window`] of [`STALE_TICKS`]: a late message passes,
/// and a command older than [`STALE_TICKS`] is not applied) and never
/// ahead of the world's `tick`, then the sender.
pub(crate) fn rule<'a>(
    service: Service,
    from: &'a str,
    msg_tick: u64,
    tick: u64,
    behind: u64,
) -> Rule<'a> {
    Rule::new(service.name(), from)
        .ticks(msg_tick, tick, behind, 0)
        .impostor(u32::MAX)
}

/// Takes an accepted command as vehicle `c.vehicle`'s newest, with the
/// latencies it answers.
pub(crate) fn note_command(
    c: &Command,
    tick: u64,
    cmds: &mut [Option<(u64, f64, f64)>],
    sent_ns: &[u64],
    latencies: &mut Vec<f64>,
) {
    let i = c.vehicle as usize;
    if cmds[i].is_none_or(|old| c.tick > old.0) {
        // From a truth frame's send to the send of the first command that
        // answers it: this command's own tick and, when the vehicle skipped
        // ticks (their frames came late, it acted on the newest), each
        // skipped one, up to SKIPPED_TICKS back (a longer gap is an outage,
        // not a latency).
        let first = cmds[i]
            .map(|old| old.0 + 1)
            .unwrap_or(c.tick)
            .max(c.tick.saturating_sub(SKIPPED_TICKS));
        for k in first..=c.tick {
            let sent = sent_ns[(k % 1024) as usize];
            // Steady state only (as the CPU figure): the first second holds
            // each process's first contact with the others (sender lookups,
            // page faults).
            let warm = k >= process::CpuMeter::WARM_TICK;
            if warm && sent > 0 && c.sent_ns >= sent && tick - k < 1024 {
                latencies.push((c.sent_ns - sent) as f64 / 1e3);
            }
        }
        cmds[i] = Some((c.tick, c.v, c.omega));
    }
}

/// The formation row of tick `tick`: from the coordinator's status of that
/// tick (lockstep) or its newest (realtime); without one, the world's own
/// centroid of the live vehicles, phase 0. `rows` are the tick's true
/// vehicle rows. With `survey`, the survey's columns from the newest
/// status (stale or not: the level tracked does not change while the
/// coordinator is silent).
pub(crate) fn formation_row(
    status: &Option<StatusMsg>,
    tick: u64,
    mode: TimeMode,
    rows: &[VehicleRow],
    survey: bool,
) -> FormationRow {
    let mut row = tick_row(status, tick, mode, rows);
    row.survey = survey.then(|| survey_columns(status.as_ref()));
    row
}

/// A survey's columns of the newest status (NaN and zero before any).
pub(crate) fn survey_columns(status: Option<&StatusMsg>) -> SurveyColumns {
    match status {
        Some(s) => SurveyColumns {
            level: s.level,
            state: s.survey_state,
            levels_done: s.survey_levels_done,
            path: s.survey_path,
        },
        None => SurveyColumns {
            level: f64::NAN,
            state: 0,
            levels_done: 0,
            path: f64::NAN,
        },
    }
}

/// [`formation_row`] without the survey's columns.
fn tick_row(
    status: &Option<StatusMsg>,
    tick: u64,
    mode: TimeMode,
    rows: &[VehicleRow],
) -> FormationRow {
    let fresh = status.filter(|s| match mode {
        TimeMode::Lockstep => s.tick == tick,
        TimeMode::Realtime { .. } => tick.saturating_sub(s.tick) <= STALE_TICKS,
    });
    match fresh {
        Some(s) => FormationRow {
            centroid: v2(s.centroid[0], s.centroid[1]),
            desired_centre: v2(s.desired[0], s.desired[1]),
            phase: s.phase,
            active: s.n_active as usize,
            isocline_found: s.isocline_found(),
            radius_error: s.radius_error,
            angle_error: s.angle_error,
            joining: s.n_joining as usize,
            survey: None,
        }
        .on_truth(
            rows,
            s.active[..(s.n_active as usize).min(s.active.len())]
                .iter()
                .map(|&i| i as usize),
            s.radius,
        ),
        None => {
            let pts: Vec<Vec2> = rows
                .iter()
                .filter(|r| r.alive)
                .map(|r| v2(r.x, r.y))
                .collect();
            let c = centroid(&pts).unwrap_or_else(|| v2(f64::NAN, f64::NAN));
            FormationRow {
                centroid: c,
                desired_centre: v2(f64::NAN, f64::NAN),
                phase: 0,
                active: pts.len(),
                isocline_found: false,
                radius_error: f64::NAN,
                angle_error: f64::NAN,
                joining: 0,
                survey: None,
            }
        }
    }
}
