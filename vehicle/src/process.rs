//! The vehicle process: the adapter between the fleet's services and
//! [`Onboard`]. Per tick: wait for the world's truth, report the sensor
//! reading, wait (bounded) for the coordinator's setpoint, send the
//! command. Sleeps on iceoryx2 events throughout.

use crate::Onboard;
use fleet_common::control::Setpoint;
use fleet_common::ipc::{self, Fleet, Pub, Sub};
use fleet_common::msg::{Bounds, Command, Report, SetpointFrame, TruthFrame, Validate};
use fleet_common::process::{
    self, IpcStats, PortStats, ProcessArgs, TimeMode, EXIT_INTERRUPTED, EXIT_WORLD_LOST,
};
use fleet_common::Vec2;
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// How often an unanswered report is sent again (lockstep).
const RESEND: Duration = Duration::from_millis(50);

struct Ports {
    truth: Sub<TruthFrame>,
    setpoint: Sub<SetpointFrame>,
    report: Pub<Report>,
    command: Pub<Command>,
}

/// Runs vehicle `id` until the world says stop; returns the exit status.
pub fn run(args: &ProcessArgs, id: usize) -> Result<i32, String> {
    let sc = process::load_scenario(&args.scenario)?;
    if id >= sc.vehicles {
        return Err(format!(
            "--id {id}: the scenario has {} vehicles (ids 0..{})",
            sc.vehicles,
            sc.vehicles - 1
        ));
    }
    let mode = args.time_mode()?;
    let fleet = args.fleet()?;
    let node_name = process::vehicle_node(id);
    let node = fleet.node(&node_name).map_err(|e| e.to_string())?;
    let mut p = Ports {
        truth: node.subscriber(&ipc::TRUTH).map_err(|e| e.to_string())?,
        // Realtime: the setpoint is only read when the next truth arrives
        // (no second wake-up per tick).
        setpoint: match mode {
            TimeMode::Lockstep => node.subscriber(&ipc::SETPOINT),
            TimeMode::Realtime { .. } => node.quiet_subscriber(&ipc::SETPOINT),
        }
        .map_err(|e| e.to_string())?,
        report: node.publisher(&ipc::REPORT).map_err(|e| e.to_string())?,
        command: node.publisher(&ipc::COMMAND).map_err(|e| e.to_string())?,
    };
    let bounds = Bounds::for_scenario(&sc);
    let mut senders = ipc::Senders::new(&fleet);
    let mut onboard = Onboard::new(&sc, id);
    let mut stats = IpcStats {
        node: node_name.clone(),
        ..Default::default()
    };
    info!(vehicle = id, mode = mode.name(), "vehicle up");
    let mut last_tick: Option<u64> = None;
    let mut cpu = process::CpuMeter::default();
    let mut last_sign_of_world = Instant::now();
    // Newest setpoint seen (realtime acts on it when this tick's is late).
    let mut newest_sp: Option<(u64, Setpoint)> = None;
    let mut coordinator_seen_dead = false;
    let mut link_silence_noted = false;
    let code = loop {
        if ipc::termination_requested() {
            break EXIT_INTERRUPTED;
        }
        let mut frame: Option<TruthFrame> = None;
        let mut stop = false;
        let mut rejected = 0;
        p.truth
            .drain(|f, sender| {
                if !senders.is(sender, process::WORLD_NODE) {
                    rejected += 1;
                    stats.note_reject("truth", "not sent by the world's node");
                    return;
                }
                if let Err(why) = f.validate(&bounds) {
                    rejected += 1;
                    stats.note_reject("truth", why);
                    return;
                }
                if f.stop() {
                    stop = true;
                }

                if frame.is_none_or(|g| f.tick > g.tick) {
                    frame = Some(*f);
                }
            })
            .map_err(|e| e.to_string())?;
        p.truth.rejected += rejected;
        if stop {
            cpu.stop();
            break 0;
        }
        let Some(f) = frame.filter(|f| last_tick.is_none_or(|t| f.tick > t)) else {
            if !p
                .truth
                .wait(process::LIVENESS_SLICE)
                .map_err(|e| e.to_string())?
            {
                if last_sign_of_world.elapsed() > process::WORLD_SILENCE
                    && !fleet.is_alive(process::WORLD_NODE)
                {
                    warn!(vehicle = id, "the world is gone; stopping");
                    break EXIT_WORLD_LOST;
                }
                if fleet.is_remote(process::WORLD_NODE)
                    && !link_silence_noted
                    && last_sign_of_world.elapsed() > process::WORLD_SILENCE
                {
                    // On another host, silence is a cut link until the
                    // launcher says otherwise: keep waiting for it.
                    warn!(
                        vehicle = id,
                        "no truth from the world (on another host) for 2 s; waiting for the link"
                    );
                    link_silence_noted = true;
                }
            } else {
                if link_silence_noted {
                    info!(vehicle = id, "the world is heard again");
                    link_silence_noted = false;
                }
                last_sign_of_world = Instant::now();
            }
            continue;
        };
        last_sign_of_world = Instant::now();
        last_tick = Some(f.tick);
        cpu.tick(f.tick);
        let me = f.vehicles[id];

        let m = onboard.sense(me.value());
        let report = Report {
            tick: f.tick,
            vehicle: id as u32,
            flags: if m.is_some() {
                Report::HAS_MEASUREMENT
            } else {
                0
            },
            x: me.x,
            y: me.y,
            theta: me.theta,
            measurement: m.unwrap_or(0.0),
        };
        p.report.send(&report).map_err(|e| e.to_string())?;
        let sp = match mode {
            // Lockstep: wait for the coordinator's answer to this report.
            TimeMode::Lockstep => wait_setpoint(
                &mut p,
                &fleet,
                &mut senders,
                &bounds,
                &mut stats,
                &report,
                id,
                &mut coordinator_seen_dead,
            )?,
            // Realtime: act at once on the newest setpoint, while it is
            // fresh (1 s); then the vehicle holds station.
            TimeMode::Realtime { .. } => {
                if let Some(s) = newest_setpoint(&mut p, &mut senders, &bounds, &mut stats, id)? {
                    newest_sp = Some(s);
                }
                newest_sp
                    .filter(|(t, _)| (f.tick.saturating_sub(*t) as f64) * sc.dt <= 1.0)
                    .map(|(_, s)| s)
            }
        };
        let (v, omega) = onboard.command(Vec2::new(me.x, me.y), me.theta, sp.as_ref());
        p.command
            .send(&Command {
                tick: f.tick,
                vehicle: id as u32,
                _pad: 0,
                sent_ns: ipc::monotonic_ns(),
                v,
                omega,
            })
            .map_err(|e| e.to_string())?;
    };
    stats.ports = vec![
        PortStats::new(
            p.truth.name,
            0,
            p.truth.received,
            p.truth.rejected + p.truth.foreign,
        ),
        PortStats::new(
            p.setpoint.name,
            0,
            p.setpoint.received,
            p.setpoint.rejected + p.setpoint.foreign,
        ),
        PortStats::new(p.report.name, p.report.sent, 0, 0),
        PortStats::new(p.command.name, p.command.sent, 0, 0),
    ];
    stats.note_foreign(p.truth.name, p.truth.foreign);
    stats.note_foreign(p.setpoint.name, p.setpoint.foreign);
    cpu.record(&mut stats);
    stats.write(&args.out);
    info!(vehicle = id, code, "vehicle down");
    Ok(code)
}

/// The newest valid setpoint from the coordinator's node waiting in the
/// queue, with its tick.
fn newest_setpoint(
    p: &mut Ports,
    senders: &mut ipc::Senders,
    bounds: &Bounds,
    stats: &mut IpcStats,
    id: usize,
) -> Result<Option<(u64, Setpoint)>, String> {
    let mut got: Option<(u64, Setpoint)> = None;
    let mut rejected = 0;
    p.setpoint
        .drain(|f, sender| match f.validate(bounds) {
            Ok(()) if senders.is(sender, process::COORDINATOR_NODE) => {
                if got.is_none_or(|(t, _)| f.tick > t) {
                    got = f.entries[id].to_setpoint().map(|s| (f.tick, s));
                }
            }
            Ok(()) => {
                rejected += 1;
                stats.note_reject("setpoint", "not sent by the coordinator's node");
            }
            Err(why) => {
                rejected += 1;
                stats.note_reject("setpoint", why);
            }
        })
        .map_err(|e| e.to_string())?;
    p.setpoint.rejected += rejected;
    Ok(got)
}

/// Lockstep: waits for the setpoint answering `report`, re-sending the
/// report every [`RESEND`] (a coordinator that has just started may not
/// have been listening yet; the coordinator ignores repeats). Returns None
/// when none comes in time, or at once while the coordinator is known dead
/// (holding station costs no waiting); a restarted coordinator is noticed
/// by its node.
#[allow(clippy::too_many_arguments)]
fn wait_setpoint(
    p: &mut Ports,
    fleet: &Fleet,
    senders: &mut ipc::Senders,
    bounds: &Bounds,
    stats: &mut IpcStats,
    report: &Report,
    id: usize,
    coordinator_dead: &mut bool,
) -> Result<Option<Setpoint>, String> {
    let tick = report.tick;
    if *coordinator_dead {
        if !fleet.is_alive(process::COORDINATOR_NODE) {
            return Ok(None);
        }
        info!(vehicle = id, tick, "the coordinator is back");
        *coordinator_dead = false;
    }
    let start = Instant::now();
    let deadline = start + TimeMode::Lockstep.setpoint_wait(0.0);
    let mut last_send = start;
    loop {
        let mut got = None;
        let mut rejected = 0;
        p.setpoint
            .drain(|f, sender| match f.validate(bounds) {
                Ok(()) if !senders.is(sender, process::COORDINATOR_NODE) => {
                    rejected += 1;
                    stats.note_reject("setpoint", "not sent by the coordinator's node");
                }
                Ok(()) if f.tick == tick => got = f.entries[id].to_setpoint(),
                Ok(()) => {}
                Err(why) => {
                    rejected += 1;
                    stats.note_reject("setpoint", why);
                }
            })
            .map_err(|e| e.to_string())?;
        p.setpoint.rejected += rejected;
        if got.is_some() {
            return Ok(got);
        }
        let now = Instant::now();
        if now >= deadline {
            debug!(vehicle = id, tick, "no setpoint in time");
            return Ok(None);
        }
        let slice = process::LIVENESS_SLICE.min(deadline - now);
        if !p.setpoint.wait(slice).map_err(|e| e.to_string())? {
            if !fleet.is_alive(process::COORDINATOR_NODE) {
                warn!(
                    vehicle = id,
                    tick, "coordinator is not alive: holding station"
                );
                *coordinator_dead = true;
                return Ok(None);
            }
            if last_send.elapsed() >= RESEND {
                p.report.send(report).map_err(|e| e.to_string())?;
                last_send = Instant::now();
            }
        }
    }
}
