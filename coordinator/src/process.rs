//! The coordinator process: collects the vehicles' reports of a tick,
//! runs [`Coordinator::step`], publishes the status and the setpoints.
//! Lost vehicles are found through iceoryx2's dead-node detection while it
//! waits; a restarted coordinator (`--resume`) rebuilds its state from the
//! vehicles' reports and goes straight to formation keeping.

use crate::{Coordinator, Report, Status};
use fleet_common::geom::v2;
use fleet_common::ipc::{self, Pub, Sub};
use fleet_common::msg::{
    self, Bounds, SetpointEntry, SetpointFrame, StatusMsg, TruthFrame, Validate,
};
use fleet_common::process::{
    self, IpcStats, PortStats, ProcessArgs, TimeMode, EXIT_INTERRUPTED, EXIT_WORLD_LOST,
};
use fleet_common::scenario::MAX_VEHICLES;
use std::collections::BTreeMap;
use std::time::Instant;
use tracing::{info, warn};

struct Ports {
    report: Sub<msg::Report>,
    truth: Sub<TruthFrame>,
    setpoint: Pub<SetpointFrame>,
    status: Pub<StatusMsg>,
}

/// Converts a status to its wire form (the curve subsampled to fit).
pub fn status_msg(s: &Status) -> StatusMsg {
    let mut m = StatusMsg::empty();
    m.tick = s.tick;
    m.phase = s.phase as u32;
    m.n_active = s.active.len().min(MAX_VEHICLES) as u32;
    for (k, &id) in s.active.iter().take(MAX_VEHICLES).enumerate() {
        m.active[k] = id as u32;
    }
    m.centroid = [s.centroid.x, s.centroid.y];
    m.desired = [s.desired_centre.x, s.desired_centre.y];
    m.radius_error = s.error.radius_rms_rel;
    m.radius = s.radius;
    m.angle_error = s.error.angle_rms;
    if s.isocline_found {
        m.flags |= StatusMsg::ISOCLINE_FOUND;
    }
    if s.polygon_error.is_some() {
        m.flags |= StatusMsg::POLYGON_ERROR;
    }
    if let Some(f) = s.field_at_centre {
        m.flags |= StatusMsg::HAS_FIELD;
        m.field_at_centre = f;
    }
    m.pieces = s.pieces as u32;
    m.n_joining = s.joining.len() as u32;
    let n = s.curve.len();
    let cap = msg::coordinator_status::MAX_CURVE;
    let stride = n.div_ceil(cap).max(1);
    let mut k = 0;
    for p in s.curve.iter().step_by(stride).take(cap) {
        m.curve[k] = [p.x, p.y];
        k += 1;
    }
    m.curve_len = k as u32;
    m
}

/// A vehicle's report as the coordinator uses it.
pub fn report_of(r: &msg::Report) -> Report {
    Report {
        id: r.vehicle as usize,
        pos: v2(r.x, r.y),
        theta: r.theta,
        measurement: r.measurement(),
    }
}

/// The setpoint frame of tick `tick` for `n` vehicles.
pub fn setpoint_frame(
    tick: u64,
    n: usize,
    setpoints: &[(usize, fleet_common::control::Setpoint)],
    status: &Status,
) -> SetpointFrame {
    let mut frame = SetpointFrame::new(tick, status.phase as u32, n);
    for (id, sp) in setpoints {
        frame.entries[*id] = SetpointEntry::from_setpoint(sp);
    }
    frame
}

/// Runs the coordinator until the world says stop; returns the exit status.
pub fn run(args: &ProcessArgs, resume: bool) -> Result<i32, String> {
    let sc = process::load_scenario(&args.scenario)?;
    let mode = args.time_mode()?;
    let fleet = args.fleet()?;
    let node = fleet
        .node(process::COORDINATOR_NODE)
        .map_err(|e| e.to_string())?;
    let e = |e: ipc::IpcError| e.to_string();
    let mut p = Ports {
        report: node.subscriber(&ipc::REPORT).map_err(e)?,
        truth: node.quiet_subscriber(&ipc::TRUTH).map_err(e)?,
        setpoint: node.publisher(&ipc::SETPOINT).map_err(e)?,
        status: node.publisher(&ipc::STATUS).map_err(e)?,
    };
    let bounds = Bounds::for_scenario(&sc);
    let n = sc.vehicles;
    let mut coord = Coordinator::new(&sc);
    let mut stats = IpcStats {
        node: process::COORDINATOR_NODE.into(),
        ..Default::default()
    };
    let mut rejected_reports = 0u64;
    let mut rejected_truth = 0u64;
    // Vehicles whose report each tick waits for.
    let nodes = fleet.nodes();
    let mut expected: Vec<bool> = (0..n)
        .map(|i| {
            !resume
                || nodes
                    .iter()
                    .any(|x| x.alive && x.name == process::vehicle_node(i))
        })
        .collect();
    let mut senders = ipc::Senders::new(&fleet);
    let mut pending: BTreeMap<u64, Vec<Option<Report>>> = BTreeMap::new();
    let mut latest: Vec<Option<(u64, Report)>> = vec![None; n];
    let mut last_done: Option<u64> = None;
    let mut first_seen: Option<Instant> = None;
    let mut need_resume = resume;
    let mut world_tick = 0u64;
    // Which vehicles the world counts as alive at each tick (lockstep: the
    // reports to wait for, so that a joining vehicle joins at the same tick
    // in every run).
    let mut alive_at: BTreeMap<u64, Vec<bool>> = BTreeMap::new();
    let mut cpu = process::CpuMeter::default();
    let mut last_sign_of_world = Instant::now();
    info!(mode = mode.name(), resume, "coordinator up");
    let code = loop {
        if ipc::termination_requested() {
            break EXIT_INTERRUPTED;
        }
        let mut stop = false;
        p.truth
            .drain(|f, sender| match f.validate(&bounds) {
                Ok(()) if !senders.is(sender, process::WORLD_NODE) => {
                    rejected_truth += 1;
                    stats.note_reject("truth", "not sent by the world's node");
                }
                Ok(()) => {
                    stop |= f.stop();
                    world_tick = world_tick.max(f.tick);
                    let alive: Vec<bool> = f.vehicles[..n].iter().map(|v| v.alive()).collect();
                    alive_at.insert(f.tick, alive);
                }
                Err(why) => {
                    rejected_truth += 1;
                    stats.note_reject("truth", why);
                }
            })
            .map_err(e)?;
        if stop {
            cpu.stop();
            break 0;
        }
        let horizon = last_done.map_or(world_tick, |t| t.max(world_tick));
        p.report
            .drain(|r, publisher| {
                let ok = r
                    .validate(&bounds)
                    .and_then(|_| msg::check_tick(r.tick, horizon, 50, 1000));
                if let Err(why) = ok {
                    rejected_reports += 1;
                    stats.note_reject("report", why);
                    return;
                }
                let id = r.vehicle as usize;
                if !senders.is(publisher, &process::vehicle_node(id)) {
                    rejected_reports += 1;
                    stats.note_reject("report", msg::Reject::Impostor(r.vehicle));
                    return;
                }
                if last_done.is_some_and(|d| r.tick <= d) {
                    return; // late or repeated: already decided
                }
                let rep = report_of(r);
                if !expected[id] {
                    info!(vehicle = id, tick = r.tick, "vehicle joined");
                    expected[id] = true;
                }
                latest[id] = Some((r.tick, rep));
                pending.entry(r.tick).or_insert_with(|| vec![None; n])[id] = Some(rep);
            })
            .map_err(e)?;
        // Lockstep: the one pending tick. Realtime: the oldest pending tick,
        // decided at once when a newer tick has begun (a late vehicle must
        // not hold up the others; it acts on the newest setpoint it has).
        let realtime = matches!(mode, TimeMode::Realtime { .. });
        let chosen = if realtime {
            pending.iter().next()
        } else {
            pending.iter().next_back()
        };
        let newer_begun = realtime && pending.len() > 1;
        let Some((&target, _)) = chosen else {
            if !p.report.wait(process::LIVENESS_SLICE).map_err(e)? {
                if last_sign_of_world.elapsed() > process::WORLD_SILENCE
                    && !fleet.is_alive(process::WORLD_NODE)
                {
                    warn!("the world is gone; stopping");
                    break EXIT_WORLD_LOST;
                }
            } else {
                last_sign_of_world = Instant::now();
            }
            continue;
        };
        last_sign_of_world = Instant::now();
        let got = pending[&target].clone();
        let first = *first_seen.get_or_insert_with(Instant::now);
        if !realtime {
            if let Some(alive) = alive_at.get(&target) {
                for i in 0..n {
                    if alive[i] && !expected[i] {
                        info!(vehicle = i, tick = target, "vehicle joined");
                        expected[i] = true;
                    }
                }
            }
            alive_at = alive_at.split_off(&target.saturating_sub(1));
        }
        let complete = (0..n).all(|i| !expected[i] || got[i].is_some());
        let timed_out = first.elapsed() > mode.report_wait(sc.dt) || newer_begun;
        if !complete && !timed_out {
            let left = mode.report_wait(sc.dt).saturating_sub(first.elapsed());
            if !p
                .report
                .wait(left.min(process::LIVENESS_SLICE))
                .map_err(e)?
                // Lockstep: a quiet slice means someone may be dead; ask the
                // node list (about 3 ms). Realtime never lists nodes here: a
                // late report is normal jitter, and a silent vehicle drops
                // out when its newest report is 0.5 s old.
                && !realtime
            {
                let nodes = fleet.nodes();
                for i in 0..n {
                    if expected[i]
                        && got[i].is_none()
                        && !nodes
                            .iter()
                            .any(|x| x.alive && x.name == process::vehicle_node(i))
                    {
                        warn!(vehicle = i, tick = target, "vehicle lost");
                        expected[i] = false;
                    }
                }
            }
            continue;
        }
        // Decide tick `target`.
        let mut reports: Vec<Report> = got.iter().flatten().copied().collect();
        if matches!(mode, TimeMode::Realtime { .. }) {
            for i in 0..n {
                if expected[i] && got[i].is_none() {
                    if let Some((t, r)) = latest[i] {
                        if (target.saturating_sub(t) as f64) * sc.dt <= 0.5 {
                            reports.push(r);
                        }
                    }
                }
            }
        }
        if need_resume && reports.len() >= 3 {
            coord.resume_keeping(&reports);
            need_resume = false;
            info!(
                tick = target,
                vehicles = reports.len(),
                "state rebuilt from reports; keeping formation"
            );
        }
        let (setpoints, status) = coord.step(target, &reports);
        p.status.send(&status_msg(&status)).map_err(e)?;
        p.setpoint
            .send(&setpoint_frame(target, n, &setpoints, &status))
            .map_err(e)?;
        last_done = Some(target);
        cpu.tick(target);
        first_seen = None;
        pending = pending.split_off(&(target + 1));
    };
    stats.ports = vec![
        PortStats::new(
            "report",
            0,
            p.report.received,
            rejected_reports + p.report.foreign,
        ),
        PortStats::new(
            "truth",
            0,
            p.truth.received,
            rejected_truth + p.truth.foreign,
        ),
        PortStats::new("setpoint", p.setpoint.sent, 0, 0),
        PortStats::new("status", p.status.sent, 0, 0),
    ];
    stats.note_foreign("report", p.report.foreign);
    stats.note_foreign("truth", p.truth.foreign);
    cpu.record(&mut stats);
    stats.write(&args.out);
    info!(code, "coordinator down");
    Ok(code)
}
