//! The world process: owns the truth, integrates the dynamics, records the
//! run directory. Lockstep: tick k+1 starts when every live vehicle's
//! command for tick k is in (dead vehicles are found through iceoryx2's
//! dead-node detection, so they never stall the fleet). Realtime: ticks on
//! the wall clock, zero-order hold of each vehicle's newest command.

use crate::rundir::{FormationRow, RunInfo, RunRecorder, VehicleRow};
use crate::sim::{check_start, load_terrain};
use crate::World;
use fleet_common::geom::{centroid, v2, Vec2};
use fleet_common::ipc::{self, Fleet, Pub, Sub};
use fleet_common::msg::{
    Bounds, Command, FaultSignal, Report, SetpointFrame, StatusMsg, TruthFrame, Validate,
    VehicleTruth,
};
use fleet_common::process::{
    self, IpcStats, LatencyStats, PortStats, ProcessArgs, TimeMode, EXIT_INTERRUPTED,
};
use fleet_common::record::{self, Frame, Payload, Service};
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long the world waits in lockstep for a live vehicle's command.
const COMMAND_DEADLINE: Duration = Duration::from_secs(10);
/// How often the world re-sends the current truth while waiting (covers a
/// reader that subscribed just after the send).
const RESEND: Duration = Duration::from_millis(50);
/// Realtime: a command older than this many ticks is no longer applied.
const STALE_TICKS: u64 = 50;
/// Realtime latency: ticks a vehicle may skip and still have the next
/// command count as the (late) answer to them.
const SKIPPED_TICKS: u64 = 10;

struct Ports {
    truth: Pub<TruthFrame>,
    fault: Pub<FaultSignal>,
    command: Sub<Command>,
    report: Sub<Report>,
    status: Sub<StatusMsg>,
    fault_ack: Sub<FaultSignal>,
    /// Recording only: the coordinator's setpoints, and the recording.
    setpoint: Option<Sub<SetpointFrame>>,
    bus: Option<Bus>,
}

/// The bus recording (`--record`): every message the world sends or
/// receives, flushed once per tick. The first write error is kept and
/// ends the run.
struct Bus {
    w: record::Writer,
    err: Option<std::io::Error>,
}

impl Bus {
    fn put(&mut self, tick: u64, sender: u128, accepted: bool, payload: Payload) {
        if self.err.is_some() {
            return;
        }
        let frame = Frame {
            tick,
            recv_ns: ipc::monotonic_ns(),
            sender,
            accepted,
            payload,
        };
        if let Err(e) = self.w.write(&frame) {
            self.err = Some(e);
        }
    }

    fn flush(&mut self) -> Result<(), String> {
        if self.err.is_none() {
            if let Err(e) = self.w.flush() {
                self.err = Some(e);
            }
        }
        match &self.err {
            Some(e) => Err(format!("recording bus.rec: {e}")),
            None => Ok(()),
        }
    }
}

/// Records a message the world itself sends (built only when recording:
/// a truth frame is 2.6 kB).
fn put_own(bus: &mut Option<Bus>, tick: u64, payload: impl FnOnce() -> Payload) {
    if let Some(b) = bus {
        b.put(tick, 0, true, payload());
    }
}

/// Options of the world process beyond the common ones.
#[derive(Debug, Clone, Default)]
pub struct WorldOptions {
    /// Lockstep ticks before which the world waits for the launcher to
    /// inject a fault.
    pub hold_ticks: Vec<u64>,
    /// Write `bus.rec` into the run directory.
    pub record: bool,
}

struct Rejects {
    senders: ipc::Senders,
    stats: IpcStats,
    command: u64,
    report: u64,
    status: u64,
}

/// Runs the world. Returns the exit status.
pub fn run(args: &ProcessArgs, opts: &WorldOptions) -> Result<i32, String> {
    let hold_ticks = &opts.hold_ticks;
    let wall = Instant::now();
    let sc = process::load_scenario(&args.scenario)?;
    let mode = args.time_mode()?;
    let base = args.scenario.parent().unwrap_or(Path::new("."));
    let terrain = load_terrain(&sc.terrain, base).map_err(|e| format!("terrain: {e}"))?;
    check_start(&sc, &terrain).map_err(|e| e.to_string())?;
    let fleet = args.fleet()?;
    let node = fleet.node(process::WORLD_NODE).map_err(|e| e.to_string())?;
    let e = |e: ipc::IpcError| e.to_string();
    let mut p = Ports {
        truth: node.publisher(&ipc::TRUTH).map_err(e)?,
        fault: node.publisher(&ipc::FAULT).map_err(e)?,
        command: match mode {
            TimeMode::Lockstep => node.subscriber(&ipc::COMMAND),
            TimeMode::Realtime { .. } => node.quiet_subscriber(&ipc::COMMAND),
        }
        .map_err(e)?,
        report: node.quiet_subscriber(&ipc::REPORT).map_err(e)?,
        status: node.quiet_subscriber(&ipc::STATUS).map_err(e)?,
        fault_ack: node.subscriber(&ipc::FAULT_ACK).map_err(e)?,
        setpoint: if opts.record {
            Some(node.quiet_subscriber(&ipc::SETPOINT).map_err(e)?)
        } else {
            None
        },
        bus: if opts.record {
            let header = record::Header {
                version: record::VERSION,
                mode: mode.name().into(),
                speed: args.speed,
                fleet: args.fleet.clone(),
                scenario_toml: std::fs::read_to_string(&args.scenario)
                    .map_err(|e| format!("{}: {e}", args.scenario.display()))?,
            };
            let path = args.out.join("bus.rec");
            let w = record::Writer::create(&path, &header)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Some(Bus { w, err: None })
        } else {
            None
        },
    };
    let bounds = Bounds::for_scenario(&sc);
    let n = sc.vehicles;
    let mut world = World::new(&sc, terrain.clone());
    let mut rec =
        RunRecorder::create(&args.out, &sc, &terrain).map_err(|e| format!("run directory: {e}"))?;
    let mut rj = Rejects {
        senders: ipc::Senders::new(&fleet),
        stats: IpcStats {
            node: process::WORLD_NODE.into(),
            ..Default::default()
        },
        command: 0,
        report: 0,
        status: 0,
    };
    refresh_alive(&fleet, &mut world);
    info!(
        mode = mode.name(),
        vehicles = n,
        ticks = sc.ticks(),
        "world up"
    );
    let mut latencies: Vec<f64> = Vec::new();
    let mut sent_ns = vec![0u64; 1024];
    let mut status_of: Option<StatusMsg> = None;
    let mut measured: Vec<Option<f64>> = vec![None; n];
    let mut cmds: Vec<Option<(u64, f64, f64)>> = vec![None; n];
    let period = mode.tick_period(sc.dt);
    let mut next_tick_at = Instant::now();
    let mut interrupted = false;
    let mut cpu = process::CpuMeter::default();
    let mut tick_loop = None;
    'ticks: for tick in 0..sc.ticks() {
        if tick == 1 {
            tick_loop = Some(Instant::now());
        }
        if let Some(index) = hold_ticks.iter().position(|&t| t == tick) {
            if matches!(mode, TimeMode::Lockstep) {
                hold_for_fault(&mut p, tick, index as u32)?;
                refresh_alive(&fleet, &mut world);
            }
        }
        cpu.tick(tick);
        let mut frame = TruthFrame::new(tick, n);
        for i in 0..n {
            let pose = world.poses[i];
            let value = world.reading(i);
            frame.vehicles[i] = VehicleTruth {
                x: pose.x,
                y: pose.y,
                theta: pose.theta,
                value: value.unwrap_or(0.0),
                flags: (if world.alive[i] {
                    VehicleTruth::ALIVE
                } else {
                    0
                }) | (if value.is_some() {
                    VehicleTruth::HAS_VALUE
                } else {
                    0
                }),
                _pad: 0,
            };
        }
        frame.sent_ns = ipc::monotonic_ns();
        sent_ns[(tick % 1024) as usize] = frame.sent_ns;
        p.truth.send(&frame).map_err(e)?;
        put_own(&mut p.bus, tick, || Payload::Truth(frame));
        if matches!(mode, TimeMode::Lockstep) {
            for c in cmds.iter_mut() {
                *c = None;
            }
            measured.iter_mut().for_each(|m| *m = None);
        }
        // Collect commands (and the reports and status that precede them).
        let started = Instant::now();
        let mut last_send = started;
        loop {
            if ipc::termination_requested() {
                interrupted = true;
                break 'ticks;
            }
            drain_inputs(
                &mut p,
                &bounds,
                &mut rj,
                tick,
                &mut cmds,
                &mut measured,
                &mut status_of,
                &sent_ns,
                &mut latencies,
            )?;
            match (mode, period) {
                (TimeMode::Lockstep, _) => {
                    let missing: Vec<usize> = (0..n)
                        .filter(|&i| world.alive[i] && cmds[i].is_none_or(|c| c.0 != tick))
                        .collect();
                    if missing.is_empty() {
                        break;
                    }
                    if !p.command.wait(process::LIVENESS_SLICE).map_err(e)? {
                        // Quiet for a slice: is anyone we wait for dead?
                        let before = world.alive.clone();
                        refresh_alive(&fleet, &mut world);
                        for i in missing {
                            if before[i] && !world.alive[i] {
                                warn!(vehicle = i, tick, "vehicle process is dead");
                            }
                        }
                        if last_send.elapsed() >= RESEND {
                            p.truth.send(&frame).map_err(e)?;
                            last_send = Instant::now();
                        }
                        if started.elapsed() > COMMAND_DEADLINE {
                            rj.stats.missed_deadlines += 1;
                            warn!(tick, "command deadline passed; going on without");
                            break;
                        }
                    }
                }
                // Realtime, first tick: wait like lockstep until everyone has
                // answered once (processes are still connecting), then run
                // on the clock from there.
                (TimeMode::Realtime { .. }, Some(_)) if tick == 0 => {
                    let all_in = (0..n).all(|i| !world.alive[i] || cmds[i].is_some());
                    if all_in || started.elapsed() > COMMAND_DEADLINE {
                        next_tick_at = Instant::now();
                        break;
                    }
                    if !p.command.wait(process::LIVENESS_SLICE).map_err(e)?
                        && last_send.elapsed() >= RESEND
                    {
                        p.truth.send(&frame).map_err(e)?;
                        last_send = Instant::now();
                    }
                }
                (TimeMode::Realtime { .. }, Some(period)) => {
                    let now = Instant::now();
                    let due = next_tick_at + period;
                    if now >= due {
                        break;
                    }
                    // Sleep on the clock to the next tick (a listener's timeout
                    // is rounded up to the kernel's jiffies, up to several ms
                    // late); the commands wait in their queue meanwhile and
                    // carry their own send times for the latency.
                    std::thread::sleep(due - now);
                }
                (TimeMode::Realtime { .. }, None) => unreachable!("realtime has a period"),
            }
        }
        if let Some(period) = period {
            next_tick_at += period;
            let now = Instant::now();
            if now > next_tick_at + 10 * period {
                next_tick_at = now; // overloaded: do not try to catch up
            }
            // Realtime liveness without listing nodes (a listing costs about
            // 3 ms here): a vehicle is alive while its commands keep coming.
            for (i, a) in world.alive.iter_mut().enumerate() {
                *a = cmds[i].is_some_and(|c| tick.saturating_sub(c.0) <= STALE_TICKS)
                    || (tick < STALE_TICKS && *a);
            }
        }
        // Commands to apply this tick.
        let apply: Vec<Option<(f64, f64)>> = (0..n)
            .map(|i| {
                cmds[i]
                    .filter(|c| world.alive[i] && tick.saturating_sub(c.0) <= STALE_TICKS)
                    .map(|c| (c.1, c.2))
            })
            .collect();
        let limits = crate::dynamics::Limits {
            v_max: sc.vehicle.v_max,
            omega_max: sc.vehicle.omega_max,
            allow_reverse: sc.vehicle.allow_reverse,
        };
        let rows: Vec<VehicleRow> = (0..n)
            .map(|i| {
                let (v, omega) = apply[i]
                    .map(|(v, w)| limits.apply(v, w))
                    .unwrap_or((0.0, 0.0));
                VehicleRow {
                    id: i,
                    pose: world.poses[i],
                    v,
                    omega,
                    measured: if world.alive[i] { measured[i] } else { None },
                    true_value: if world.alive[i] {
                        world.reading(i)
                    } else {
                        None
                    },
                    alive: world.alive[i],
                }
            })
            .collect();
        let frow = formation_row(&status_of, tick, mode, &world);
        rec.tick(tick, &rows, &frow)
            .map_err(|e| format!("run directory: {e}"))?;
        if let Some(b) = &mut p.bus {
            b.flush()?;
        }
        world.step(&apply);
    }
    cpu.stop();
    // Tell everyone the run is over.
    let mut stop = TruthFrame::new(sc.ticks(), n);
    stop.flags = TruthFrame::STOP;
    p.truth.send(&stop).map_err(e)?;
    put_own(&mut p.bus, sc.ticks(), || Payload::Truth(stop));
    if let Some(b) = &mut p.bus {
        b.flush()?;
        info!(
            frames = b.w.frames,
            bytes = b.w.bytes,
            "recording bus.rec written"
        );
    }
    let info = RunInfo {
        mode: mode.name().into(),
        wall_time_s: wall.elapsed().as_secs_f64(),
        started: n,
        final_active: world.alive.iter().filter(|a| **a).count(),
        status: if interrupted {
            "interrupted".into()
        } else {
            "completed".into()
        },
        tick_loop_s: tick_loop.map(|t| t.elapsed().as_secs_f64()),
    };
    rec.finish(&sc, &info)
        .map_err(|e| format!("run directory: {e}"))?;
    rj.stats.latency_us = LatencyStats::from_samples(latencies);
    rj.stats.note_foreign(p.command.name, p.command.foreign);
    rj.stats.note_foreign(p.report.name, p.report.foreign);
    rj.stats.note_foreign(p.status.name, p.status.foreign);
    rj.stats.ports = vec![
        PortStats::new(p.truth.name, p.truth.sent, 0, 0),
        PortStats::new(
            p.command.name,
            0,
            p.command.received,
            rj.command + p.command.foreign,
        ),
        PortStats::new(
            p.report.name,
            0,
            p.report.received,
            rj.report + p.report.foreign,
        ),
        PortStats::new(
            p.status.name,
            0,
            p.status.received,
            rj.status + p.status.foreign,
        ),
        PortStats::new(p.fault.name, p.fault.sent, 0, 0),
        PortStats::new(p.fault_ack.name, 0, p.fault_ack.received, 0),
    ];
    if let Some(sp) = &p.setpoint {
        rj.stats
            .ports
            .push(PortStats::new(sp.name, 0, sp.received, 0));
    }
    cpu.record(&mut rj.stats);
    rj.stats.write(&args.out);
    info!(interrupted, "world down");
    Ok(if interrupted { EXIT_INTERRUPTED } else { 0 })
}

/// A vehicle is alive while its node is (dead or missing nodes are not).
/// A vehicle on another host counts as alive here; realtime mode then
/// judges it by its commands.
fn refresh_alive(fleet: &Fleet, world: &mut World) {
    let nodes = fleet.nodes();
    for (i, a) in world.alive.iter_mut().enumerate() {
        let name = process::vehicle_node(i);
        *a = fleet.is_remote(&name) || nodes.iter().any(|n| n.alive && n.name == name);
    }
}

/// Lockstep fault injection: announce the hold, wait for the launcher's ack.
fn hold_for_fault(p: &mut Ports, tick: u64, index: u32) -> Result<(), String> {
    let sig = FaultSignal {
        tick,
        index,
        _pad: 0,
    };
    p.fault.send(&sig).map_err(|e| e.to_string())?;
    put_own(&mut p.bus, tick, || Payload::Fault(sig));
    let start = Instant::now();
    let mut last = start;
    loop {
        let mut acked = false;
        let bus = &mut p.bus;
        p.fault_ack
            .drain(|a, sender| {
                let mine = a.tick == tick && a.index == index;
                acked |= mine;
                if let Some(b) = bus {
                    b.put(tick, sender, mine, Payload::FaultAck(*a));
                }
            })
            .map_err(|e| e.to_string())?;
        if acked {
            return Ok(());
        }
        if ipc::termination_requested() {
            return Err("interrupted while holding for a fault".into());
        }
        if start.elapsed() > Duration::from_secs(60) {
            return Err(format!(
                "no fault acknowledgement for tick {tick} within 60 s"
            ));
        }
        if !p
            .fault_ack
            .wait(process::LIVENESS_SLICE)
            .map_err(|e| e.to_string())?
            && last.elapsed() > RESEND
        {
            p.fault.send(&sig).map_err(|e| e.to_string())?;
            last = Instant::now();
        }
    }
}

/// What every message the world drains goes through: [`accept`], the
/// recording (with the verdict), and on refusal the count and the reason.
struct Gate<'a> {
    b: &'a Bounds,
    tick: u64,
    rj: &'a mut Rejects,
    bus: &'a mut Option<Bus>,
}

impl Gate<'_> {
    /// True if `m` (tick `msg_tick`, from node `sender`, which must be the
    /// node named `from`) is to be used. `payload` is built only when
    /// recording (a status is 4.4 kB).
    fn pass<M: Validate>(
        &mut self,
        m: &M,
        msg_tick: u64,
        sender: u128,
        from: &str,
        service: Service,
        payload: impl FnOnce() -> Payload,
    ) -> bool {
        let verdict = accept(
            m,
            msg_tick,
            self.tick,
            self.b,
            &mut self.rj.senders,
            sender,
            from,
        );
        if let Some(b) = self.bus {
            b.put(self.tick, sender, verdict.is_ok(), payload());
        }
        let Err(why) = verdict else {
            return true;
        };
        let count = match service {
            Service::Command => &mut self.rj.command,
            Service::Report => &mut self.rj.report,
            Service::Status => &mut self.rj.status,
            // Setpoints are drained only to be recorded.
            _ => return false,
        };
        *count += 1;
        self.rj.stats.note_reject(service.name(), why);
        false
    }
}

#[allow(clippy::too_many_arguments)]
fn drain_inputs(
    p: &mut Ports,
    b: &Bounds,
    rj: &mut Rejects,
    tick: u64,
    cmds: &mut [Option<(u64, f64, f64)>],
    measured: &mut [Option<f64>],
    status_of: &mut Option<StatusMsg>,
    sent_ns: &[u64],
    latencies: &mut Vec<f64>,
) -> Result<(), String> {
    let mut gate = Gate {
        b,
        tick,
        rj,
        bus: &mut p.bus,
    };
    let err = |e: ipc::IpcError| e.to_string();
    p.command
        .drain(|c, sender| {
            let from = process::vehicle_node(c.vehicle as usize);
            if !gate.pass(c, c.tick, sender, &from, Service::Command, || {
                Payload::Command(*c)
            }) {
                return;
            }
            let i = c.vehicle as usize;
            if cmds[i].is_none_or(|old| c.tick > old.0) {
                // From a truth frame's send to the send of the first
                // command that answers it: this command's own tick and,
                // when the vehicle skipped ticks (their frames came late, it
                // acted on the newest), each skipped one, up to
                // SKIPPED_TICKS back (a longer gap is an outage, not a
                // latency).
                let first = cmds[i]
                    .map(|old| old.0 + 1)
                    .unwrap_or(c.tick)
                    .max(c.tick.saturating_sub(SKIPPED_TICKS));
                for k in first..=c.tick {
                    let sent = sent_ns[(k % 1024) as usize];
                    // Steady state only (as the CPU figure): the first
                    // second holds each process's first contact with the
                    // others (sender lookups, page faults).
                    let warm = k >= process::CpuMeter::WARM_TICK;
                    if warm && sent > 0 && c.sent_ns >= sent && tick - k < 1024 {
                        latencies.push((c.sent_ns - sent) as f64 / 1e3);
                    }
                }
                cmds[i] = Some((c.tick, c.v, c.omega));
            }
        })
        .map_err(err)?;
    p.report
        .drain(|r, sender| {
            let from = process::vehicle_node(r.vehicle as usize);
            if gate.pass(r, r.tick, sender, &from, Service::Report, || {
                Payload::Report(*r)
            }) && (r.tick == tick || measured[r.vehicle as usize].is_none())
            {
                measured[r.vehicle as usize] = r.measurement();
            }
        })
        .map_err(err)?;
    p.status
        .drain(|s, sender| {
            let from = process::COORDINATOR_NODE;
            if gate.pass(s, s.tick, sender, from, Service::Status, || {
                Payload::Status(*s)
            }) && status_of.is_none_or(|o| s.tick >= o.tick)
            {
                *status_of = Some(*s);
            }
        })
        .map_err(err)?;
    if let Some(sp) = &mut p.setpoint {
        sp.drain(|f, sender| {
            let from = process::COORDINATOR_NODE;
            gate.pass(f, f.tick, sender, from, Service::Setpoint, || {
                Payload::Setpoint(*f)
            });
        })
        .map_err(err)?;
    }
    Ok(())
}

/// A received message is used only if its fields are valid, its tick is
/// plausible (at most `STALE_TICKS` old, never ahead of the world) and it
/// comes from the node entitled to send it (`name`; its id is in the
/// message for vehicles, so a message for `vehicle-3` must come from the
/// node `vehicle-3`).
#[allow(clippy::too_many_arguments)]
fn accept<M: Validate>(
    m: &M,
    msg_tick: u64,
    tick: u64,
    b: &Bounds,
    senders: &mut ipc::Senders,
    sender: u128,
    name: &str,
) -> Result<(), fleet_common::msg::Reject> {
    m.validate(b)?;
    fleet_common::msg::check_tick(msg_tick, tick, STALE_TICKS, 0)?;
    if senders.is(sender, name) {
        Ok(())
    } else {
        Err(fleet_common::msg::Reject::Impostor(u32::MAX))
    }
}

/// The formation row of tick `tick`: from the coordinator's status of that
/// tick (lockstep) or its newest (realtime); without one, the world's own
/// centroid of the live vehicles, phase 0.
fn formation_row(
    status: &Option<StatusMsg>,
    tick: u64,
    mode: TimeMode,
    world: &World,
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
        },
        None => {
            let pts: Vec<Vec2> = (0..world.poses.len())
                .filter(|&i| world.alive[i])
                .map(|i| v2(world.poses[i].x, world.poses[i].y))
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
            }
        }
    }
}
