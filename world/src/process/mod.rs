//! The world process: owns the truth, integrates the dynamics, records the
//! run directory. Lockstep: tick k+1 starts when every live vehicle's
//! command for tick k is in (dead vehicles are found through iceoryx2's
//! dead-node detection, so they never stall the fleet). Realtime: ticks on
//! the wall clock, zero-order hold of each vehicle's newest command.

mod bus;
mod error;
mod inputs;

use crate::rundir::{RunInfo, RunRecorder, VehicleRow};
use crate::sim::check_start;
use crate::terrain::load_terrain;
use crate::World;
use bus::{put_own, Bus, RecordingError};
pub use error::WorldError;
use fleet_bus::gate::Gate;
use fleet_bus::ipc::{self, Fleet, FleetNode, Pub, Sub};
use fleet_bus::msg::{
    Bounds, Command, FaultSignal, Report, SetpointFrame, StatusMsg, TruthFrame, VehicleTruth,
};
use fleet_bus::process::{self, ProcessArgs, TimeMode, EXIT_INTERRUPTED};
use fleet_bus::record::{self, Payload, Service};
use fleet_bus::watchdog::Pulse;
use fleet_common::rundir::{IpcStats, LatencyStats, PortStats};
use fleet_common::scenario::Scenario;
use inputs::{formation_row, note_command, rule, STALE_TICKS};
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long the world waits in lockstep for a live vehicle's command.
const COMMAND_DEADLINE: Duration = Duration::from_secs(10);
/// How often the world re-sends the current truth while waiting (covers a
/// reader that subscribed just after the send).
const RESEND: Duration = Duration::from_millis(50);
/// How long the world holds for the launcher's fault acknowledgement.
const FAULT_ACK_DEADLINE: Duration = Duration::from_secs(60);

/// Options of the world process beyond the common ones.
#[derive(Debug, Clone, Default)]
pub struct WorldOptions {
    /// Lockstep ticks before which the world waits for the launcher to
    /// inject a fault.
    pub hold_ticks: Vec<u64>,
    /// Write `bus.rec` into the run directory.
    pub record: bool,
}

/// Runs the world. Returns the exit status.
pub fn run(args: &ProcessArgs, opts: &WorldOptions) -> Result<i32, WorldError> {
    let wall = Instant::now();
    let mut w = WorldProcess::open(args, opts)?;
    let mut interrupted = false;
    for tick in 0..w.sc.ticks() {
        if tick == 1 {
            w.tick_loop = Some(Instant::now());
        }
        w.pulse.at_tick(tick);
        w.hold_for_fault_if_due(tick)?;
        w.cpu.tick(tick);
        let frame = w.publish_truth(tick)?;
        w.write_rows_due()?;
        w.clear_lockstep_inputs();
        if !w.collect_commands(tick, &frame)? {
            interrupted = true;
            break;
        }
        w.follow_clock(tick);
        let apply = w.commands_to_apply(tick);
        w.rows_due = Some((tick, w.rows_of_tick(&apply)));
        if !matches!(w.mode, TimeMode::Lockstep) {
            // Realtime: the world has the rest of the period to itself;
            // after the next truth the vehicles are at work.
            w.write_rows_due()?;
        }
        w.world.step(&apply);
        w.readmit_reporting(tick);
        if w.survey_ended(tick)? {
            info!(tick, "the survey ended: the run stops here");
            break;
        }
    }
    w.write_rows_due()?;
    w.cpu.stop();
    w.stop_fleet()?;
    // Measuring a long run takes a while and does not beat: say where the
    // world is first (at its last tick, the launcher waits longer).
    w.pulse.beat_now();
    w.finish(wall, interrupted)
}

/// The world's ports (and the recording, which sees every message).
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

/// Everything the world's loop works with.
struct WorldProcess<'a> {
    args: &'a ProcessArgs,
    opts: &'a WorldOptions,
    sc: Scenario,
    mode: TimeMode,
    fleet: Fleet,
    p: Ports,
    /// Kept after the ports (fields drop in order: the ports first).
    _node: FleetNode,
    world: World,
    rec: RunRecorder,
    gate: Gate,
    /// The watchdog's heartbeat.
    pulse: Pulse,
    stats: IpcStats,
    latencies: Vec<f64>,
    /// Send time of each tick's truth, by tick modulo 1024.
    sent_ns: Vec<u64>,
    status_of: Option<StatusMsg>,
    measured: Vec<Option<f64>>,
    /// Newest command of each vehicle: (tick, v, ω).
    cmds: Vec<Option<(u64, f64, f64)>>,
    /// Newest tick each vehicle reported on.
    reported: Vec<Option<u64>>,
    /// Since which tick each vehicle has been dead (lockstep readmission).
    dead_since: Vec<Option<u64>>,
    /// The newest tick the world held before (lockstep faults).
    held_at: Option<u64>,
    period: Option<Duration>,
    next_tick_at: Instant,
    cpu: process::CpuMeter,
    tick_loop: Option<Instant>,
    /// Lockstep: the rows of the tick before, written once the next truth
    /// is out, so that the run directory's CSVs and metrics are off the
    /// path the fleet waits on (the vehicles and the coordinator work on
    /// the new tick meanwhile).
    rows_due: Option<(u64, Vec<VehicleRow>)>,
}

impl<'a> WorldProcess<'a> {
    /// Loads the scenario and the terrain, opens the node, the ports, the
    /// recording and the run directory.
    fn open(args: &'a ProcessArgs, opts: &'a WorldOptions) -> Result<Self, WorldError> {
        let sc = process::load_scenario(&args.scenario)?;
        let mode = args.time_mode()?;
        let base = args.scenario.parent().unwrap_or(Path::new("."));
        let terrain = load_terrain(&sc.terrain, base)?;
        check_start(&sc, &terrain)?;
        crate::current::load_scenario_grids(&sc, base)?;
        let fleet = args.fleet()?;
        let node = fleet.node(process::WORLD_NODE)?;
        let p = Ports {
            truth: node.publisher(&ipc::TRUTH)?,
            fault: node.publisher(&ipc::FAULT)?,
            command: match mode {
                TimeMode::Lockstep => node.subscriber(&ipc::COMMAND),
                TimeMode::Realtime { .. } => node.quiet_subscriber(&ipc::COMMAND),
            }?,
            report: node.quiet_subscriber(&ipc::REPORT)?,
            status: node.quiet_subscriber(&ipc::STATUS)?,
            fault_ack: node.subscriber(&ipc::FAULT_ACK)?,
            setpoint: if opts.record {
                Some(node.quiet_subscriber(&ipc::SETPOINT)?)
            } else {
                None
            },
            bus: if opts.record {
                Some(open_recording(args, mode, sc.record_every())?)
            } else {
                None
            },
        };
        let n = sc.vehicles;
        let world = World::new(&sc, terrain.clone());
        let rec = RunRecorder::create(&args.out, &sc, &terrain).map_err(WorldError::RunDir)?;
        let gate = Gate::new(&fleet, Bounds::for_scenario(&sc));
        let pulse = Pulse::open(&node)?;
        let mut w = WorldProcess {
            args,
            opts,
            mode,
            fleet,
            p,
            _node: node,
            world,
            rec,
            gate,
            pulse,
            stats: IpcStats {
                node: process::WORLD_NODE.into(),
                ..Default::default()
            },
            latencies: Vec::new(),
            sent_ns: vec![0u64; 1024],
            status_of: None,
            measured: vec![None; n],
            cmds: vec![None; n],
            reported: vec![None; n],
            dead_since: vec![None; n],
            held_at: None,
            period: mode.tick_period(sc.dt),
            next_tick_at: Instant::now(),
            cpu: process::CpuMeter::default(),
            tick_loop: None,
            rows_due: None,
            sc,
        };
        w.refresh_alive();
        info!(
            mode = mode.name(),
            vehicles = n,
            ticks = w.sc.ticks(),
            "world up"
        );
        Ok(w)
    }

    /// A vehicle is alive while its node is (dead or missing nodes are
    /// not). A vehicle on another host counts as alive here; realtime mode
    /// then judges it by its commands.
    fn refresh_alive(&mut self) {
        let nodes = self.fleet.nodes();
        for (i, a) in self.world.alive.iter_mut().enumerate() {
            let name = process::vehicle_node(i);
            *a = self.fleet.is_remote(&name) || nodes.iter().any(|n| n.alive && n.name == name);
        }
    }

    /// Lockstep: a vehicle counted dead that reported on a tick after the
    /// world found it dead is back (restarted by the launcher's restart
    /// policy, at a tick the wall clock chose): it counts from the next
    /// tick on, whose truth says so to everyone, and the world waits for
    /// it from then on. Its old process saw no truth after that tick, so
    /// none of its reports can readmit it; a fresh process may lag the
    /// world by any number of ticks (on a busy machine, many), and is
    /// readmitted all the same. (A scheduled restart is admitted at its
    /// tick, after the hold.)
    fn readmit_reporting(&mut self, tick: u64) {
        if !matches!(self.mode, TimeMode::Lockstep) {
            return;
        }
        for (i, a) in self.world.alive.iter_mut().enumerate() {
            if *a {
                self.dead_since[i] = None;
                continue;
            }
            let since = *self.dead_since[i].get_or_insert(tick);
            if self.reported[i] > Some(since) {
                info!(vehicle = i, tick, "vehicle is back");
                *a = true;
                self.dead_since[i] = None;
            }
        }
    }

    /// Lockstep, before a fault's tick: hold until the launcher injected it
    /// (the tick before on disk first, as a world killed during the hold
    /// would leave it). Several faults at one tick (a kill and a restart,
    /// say) are held for one after the other, in the launcher's order.
    fn hold_for_fault_if_due(&mut self, tick: u64) -> Result<(), WorldError> {
        if !matches!(self.mode, TimeMode::Lockstep) {
            return Ok(());
        }
        let due: Vec<u32> = (0..self.opts.hold_ticks.len())
            .filter(|&k| self.opts.hold_ticks[k] == tick)
            .map(|k| k as u32)
            .collect();
        if due.is_empty() {
            return Ok(());
        }
        self.write_rows_due()?;
        for index in due {
            self.hold_for_fault(tick, index)?;
        }
        self.refresh_alive();
        self.held_at = Some(tick);
        Ok(())
    }

    /// Announces the hold, waits for the launcher's ack.
    fn hold_for_fault(&mut self, tick: u64, index: u32) -> Result<(), WorldError> {
        let p = &mut self.p;
        let sig = FaultSignal {
            tick,
            index,
            _pad: 0,
        };
        p.fault.send(&sig)?;
        put_own(&mut p.bus, tick, || Payload::Fault(sig));
        let start = Instant::now();
        let mut last = start;
        loop {
            self.pulse.beat();
            let mut acked = false;
            let bus = &mut p.bus;
            p.fault_ack.drain(|a, sender| {
                let mine = a.tick == tick && a.index == index;
                acked |= mine;
                if let Some(b) = bus {
                    b.put(tick, sender, mine, || Payload::FaultAck(*a));
                }
            })?;
            if acked {
                return Ok(());
            }
            if ipc::termination_requested() {
                return Err(WorldError::InterruptedInHold);
            }
            if start.elapsed() > FAULT_ACK_DEADLINE {
                return Err(WorldError::NoFaultAck { tick });
            }
            if !p.fault_ack.wait(process::LIVENESS_SLICE)? && last.elapsed() > RESEND {
                p.fault.send(&sig)?;
                last = Instant::now();
            }
        }
    }

    /// Sends tick `tick`'s truth: every vehicle's pose and reading.
    fn publish_truth(&mut self, tick: u64) -> Result<TruthFrame, WorldError> {
        let n = self.sc.vehicles;
        let world = &self.world;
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
                v: world.applied[i].0,
                omega: world.applied[i].1,
            };
        }
        if self.held_at == Some(tick) {
            frame.flags |= TruthFrame::HELD;
        }
        frame.sent_ns = ipc::monotonic_ns();
        self.sent_ns[(tick % 1024) as usize] = frame.sent_ns;
        self.p.truth.send(&frame)?;
        put_own(&mut self.p.bus, tick, || Payload::Truth(frame));
        Ok(frame)
    }

    /// Lockstep: the commands and readings of the last tick are spent.
    fn clear_lockstep_inputs(&mut self) {
        if matches!(self.mode, TimeMode::Lockstep) {
            self.cmds.iter_mut().for_each(|c| *c = None);
            self.measured.iter_mut().for_each(|m| *m = None);
        }
    }

    /// Collects the commands of tick `tick` (and the reports and status
    /// that precede them): in lockstep until every live vehicle answered,
    /// in realtime until the tick's time is up. False when interrupted.
    fn collect_commands(&mut self, tick: u64, frame: &TruthFrame) -> Result<bool, WorldError> {
        let n = self.sc.vehicles;
        let started = Instant::now();
        let mut last_send = started;
        loop {
            self.pulse.beat();
            if ipc::termination_requested() {
                return Ok(false);
            }
            self.drain_inputs(tick)?;
            match self.period {
                None => {
                    let missing: Vec<usize> = (0..n)
                        .filter(|&i| {
                            self.world.alive[i] && self.cmds[i].is_none_or(|c| c.0 != tick)
                        })
                        .collect();
                    if missing.is_empty() {
                        return Ok(true);
                    }
                    let spin = self.mode.input_spin();
                    let woken = self
                        .p
                        .command
                        .wait_spinning(spin, process::LIVENESS_SLICE)?;
                    if !woken {
                        // Quiet for a slice: is anyone we wait for dead?
                        let before = self.world.alive.clone();
                        self.refresh_alive();
                        for i in missing {
                            if before[i] && !self.world.alive[i] {
                                warn!(vehicle = i, tick, "vehicle process is dead");
                            }
                        }
                        if last_send.elapsed() >= RESEND {
                            self.p.truth.send(frame)?;
                            last_send = Instant::now();
                        }
                        if started.elapsed() > COMMAND_DEADLINE {
                            self.stats.missed_deadlines += 1;
                            warn!(tick, "command deadline passed; going on without");
                            return Ok(true);
                        }
                    }
                }
                // Realtime, first tick: wait like lockstep until everyone has
                // answered once (processes are still connecting), then run
                // on the clock from there.
                Some(_) if tick == 0 => {
                    let all_in = (0..n).all(|i| !self.world.alive[i] || self.cmds[i].is_some());
                    if all_in || started.elapsed() > COMMAND_DEADLINE {
                        self.next_tick_at = Instant::now();
                        return Ok(true);
                    }
                    if !self.p.command.wait(process::LIVENESS_SLICE)?
                        && last_send.elapsed() >= RESEND
                    {
                        self.p.truth.send(frame)?;
                        last_send = Instant::now();
                    }
                }
                Some(period) => {
                    let now = Instant::now();
                    let due = self.next_tick_at + period;
                    if now >= due {
                        return Ok(true);
                    }
                    // Sleep on the clock to the next tick (a listener's timeout
                    // is rounded up to the kernel's jiffies, up to several ms
                    // late); the commands wait in their queue meanwhile and
                    // carry their own send times for the latency. A slow
                    // motion's long tick is slept in slices, each followed by
                    // a heartbeat and a look at the stop flag: a tick longer
                    // than the hang timeout is not a hang.
                    std::thread::sleep((due - now).min(process::LIVENESS_SLICE));
                }
            }
        }
    }

    /// Everything waiting on the world's inputs, through the gate.
    fn drain_inputs(&mut self, tick: u64) -> Result<(), WorldError> {
        let behind = self.mode.late_window(STALE_TICKS, self.sc.dt);
        let WorldProcess {
            p,
            gate,
            cmds,
            measured,
            status_of,
            sent_ns,
            latencies,
            reported,
            ..
        } = self;
        p.command.drain(|c, sender| {
            let from = process::vehicle_node(c.vehicle as usize);
            let rule = rule(Service::Command, &from, c.tick, tick, behind);
            if !bus::pass(gate, &mut p.bus, tick, c, sender, &rule, || {
                Payload::Command(*c)
            }) {
                return;
            }
            note_command(c, tick, cmds, sent_ns, latencies);
        })?;
        p.report.drain(|r, sender| {
            let from = process::vehicle_node(r.vehicle as usize);
            let rule = rule(Service::Report, &from, r.tick, tick, behind);
            if bus::pass(gate, &mut p.bus, tick, r, sender, &rule, || {
                Payload::Report(*r)
            }) {
                let i = r.vehicle as usize;
                reported[i] = reported[i].max(Some(r.tick));
                if r.tick == tick || measured[i].is_none() {
                    measured[i] = r.measurement();
                }
            }
        })?;
        p.status.drain(|s, sender| {
            let rule = rule(
                Service::Status,
                process::COORDINATOR_NODE,
                s.tick,
                tick,
                behind,
            );
            if bus::pass(gate, &mut p.bus, tick, s, sender, &rule, || {
                Payload::Status(*s)
            }) && status_of.is_none_or(|o| s.tick >= o.tick)
            {
                *status_of = Some(*s);
            }
        })?;
        if let Some(sp) = &mut p.setpoint {
            sp.drain(|f, sender| {
                // Setpoints are drained only to be recorded.
                let rule = rule(
                    Service::Setpoint,
                    process::COORDINATOR_NODE,
                    f.tick,
                    tick,
                    behind,
                )
                .uncounted();
                bus::pass(gate, &mut p.bus, tick, f, sender, &rule, || {
                    Payload::Setpoint(*f)
                });
            })?;
        }
        Ok(())
    }

    /// Realtime: the next tick's time, and liveness by the commands.
    fn follow_clock(&mut self, tick: u64) {
        let Some(period) = self.period else {
            return;
        };
        self.next_tick_at += period;
        let now = Instant::now();
        if now > self.next_tick_at + 10 * period {
            self.next_tick_at = now; // overloaded: do not try to catch up
        }
        // Realtime liveness without listing nodes (a listing costs about
        // 3 ms here): a vehicle is alive while its commands keep coming.
        for (i, a) in self.world.alive.iter_mut().enumerate() {
            *a = self.cmds[i].is_some_and(|c| tick.saturating_sub(c.0) <= STALE_TICKS)
                || (tick < STALE_TICKS && *a);
        }
    }

    /// The (v, ω) each vehicle applies this tick (None: stopped).
    fn commands_to_apply(&self, tick: u64) -> Vec<Option<(f64, f64)>> {
        (0..self.sc.vehicles)
            .map(|i| {
                self.cmds[i]
                    .filter(|c| self.world.alive[i] && tick.saturating_sub(c.0) <= STALE_TICKS)
                    .map(|c| (c.1, c.2))
            })
            .collect()
    }

    /// Tick `tick`'s rows as the world is before its step, with the
    /// commands it applies and the readings the vehicles reported.
    fn rows_of_tick(&self, apply: &[Option<(f64, f64)>]) -> Vec<VehicleRow> {
        let sc = &self.sc;
        let world = &self.world;
        let limits = crate::dynamics::Limits {
            v_max: sc.vehicle.v_max,
            omega_max: sc.vehicle.omega_max,
            allow_reverse: sc.vehicle.allow_reverse,
        };
        (0..sc.vehicles)
            .map(|i| {
                let (v, omega) = apply[i]
                    .map(|(v, w)| limits.apply(v, w))
                    .unwrap_or((0.0, 0.0));
                let pose = world.poses[i];
                VehicleRow {
                    id: i,
                    x: pose.x,
                    y: pose.y,
                    theta: pose.theta,
                    v,
                    omega,
                    measured: if world.alive[i] {
                        self.measured[i]
                    } else {
                        None
                    },
                    true_value: if world.alive[i] {
                        world.reading(i)
                    } else {
                        None
                    },
                    alive: world.alive[i],
                }
            })
            .collect()
    }

    /// Writes the rows due (and the coordinator's status of their tick,
    /// the newest the world has) into the run directory, flushes the
    /// recording.
    fn write_rows_due(&mut self) -> Result<(), WorldError> {
        let Some((tick, rows)) = self.rows_due.take() else {
            return Ok(());
        };
        let frow = formation_row(
            &self.status_of,
            tick,
            self.mode,
            &rows,
            self.sc.survey.is_some(),
        );
        self.rec
            .tick(tick, &rows, &frow)
            .map_err(WorldError::RunDir)?;
        if let Some(b) = &mut self.p.bus {
            b.flush()?;
        }
        Ok(())
    }

    /// Whether the coordinator said the survey ended at tick `tick` (lockstep)
    /// or by its newest status (realtime). In lockstep the status of the
    /// tick is published before its setpoints, so it is there once every
    /// vehicle's command is: one more look at the inputs finds it, and the
    /// run stops at the same tick as the reference loop's.
    fn survey_ended(&mut self, tick: u64) -> Result<bool, WorldError> {
        if self.sc.survey.is_none() {
            return Ok(false);
        }
        let lockstep = matches!(self.mode, TimeMode::Lockstep);
        if lockstep && self.status_of.is_none_or(|s| s.tick < tick) {
            self.drain_inputs(tick)?;
        }
        Ok(self
            .status_of
            .is_some_and(|s| s.survey_ended() && (!lockstep || s.tick == tick)))
    }

    /// Tells everyone the run is over; closes the recording.
    fn stop_fleet(&mut self) -> Result<(), WorldError> {
        let ticks = self.sc.ticks();
        let mut stop = TruthFrame::new(ticks, self.sc.vehicles);
        stop.flags = TruthFrame::STOP;
        self.p.truth.send(&stop)?;
        put_own(&mut self.p.bus, ticks, || Payload::Truth(stop));
        if let Some(b) = &mut self.p.bus {
            b.flush()?;
            let (frames, bytes) = b.written();
            info!(frames, bytes, "recording bus.rec written");
        }
        Ok(())
    }

    /// Finishes the run directory and writes the world's IPC counters.
    fn finish(self, wall: Instant, interrupted: bool) -> Result<i32, WorldError> {
        let WorldProcess {
            args,
            sc,
            mode,
            p,
            world,
            rec,
            gate,
            mut stats,
            latencies,
            cpu,
            tick_loop,
            ..
        } = self;
        let info = RunInfo {
            mode: mode.name().into(),
            wall_time_s: wall.elapsed().as_secs_f64(),
            started: sc.vehicles,
            final_active: world.alive.iter().filter(|a| **a).count(),
            status: if interrupted {
                "interrupted".into()
            } else {
                "completed".into()
            },
            tick_loop_s: tick_loop.map(|t| t.elapsed().as_secs_f64()),
            guard_stops: world.guard_stops,
        };
        rec.finish(&sc, &info).map_err(WorldError::RunDir)?;
        stats.latency_us = LatencyStats::from_samples(latencies);
        gate.note_reasons(&mut stats);
        stats.note_foreign(p.command.name, p.command.foreign);
        stats.note_foreign(p.report.name, p.report.foreign);
        stats.note_foreign(p.status.name, p.status.foreign);
        let received = |s: &'static str, received: u64, foreign: u64| {
            PortStats::new(s, 0, received, gate.rejected(s) + foreign)
        };
        stats.ports = vec![
            PortStats::new(p.truth.name, p.truth.sent, 0, 0),
            received(p.command.name, p.command.received, p.command.foreign),
            received(p.report.name, p.report.received, p.report.foreign),
            received(p.status.name, p.status.received, p.status.foreign),
            PortStats::new(p.fault.name, p.fault.sent, 0, 0),
            PortStats::new(p.fault_ack.name, 0, p.fault_ack.received, 0),
        ];
        if let Some(sp) = &p.setpoint {
            stats.ports.push(PortStats::new(sp.name, 0, sp.received, 0));
        }
        cpu.record(&mut stats);
        stats.write(&args.out);
        info!(interrupted, "world down");
        Ok(if interrupted { EXIT_INTERRUPTED } else { 0 })
    }
}

/// Opens `bus.rec` in the run directory, its header naming the run,
/// keeping the accepted messages of every `every`-th tick.
fn open_recording(args: &ProcessArgs, mode: TimeMode, every: u64) -> Result<Bus, RecordingError> {
    let header = record::Header {
        version: record::VERSION,
        mode: mode.name().into(),
        speed: args.speed,
        fleet: args.fleet.clone(),
        scenario_toml: std::fs::read_to_string(&args.scenario).map_err(|source| {
            RecordingError::Scenario {
                path: args.scenario.clone(),
                source,
            }
        })?,
    };
    Bus::create(
        args.out.join(fleet_common::rundir::BUS_RECORDING),
        &header,
        every,
    )
}
