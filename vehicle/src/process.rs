//! The vehicle process: the adapter between the fleet's services and
//! [`Onboard`]. Per tick: wait for the world's truth, report the sensor
//! reading, wait (bounded) for the coordinator's setpoint, send the
//! command. Sleeps on iceoryx2 events throughout.

use crate::Onboard;
use fleet_bus::gate::{Gate, Rule};
use fleet_bus::ipc::{self, Fleet, FleetNode, Pub, Sub};
use fleet_bus::msg::{Bounds, Command, Report, SetpointFrame, TruthFrame, VehicleTruth};
use fleet_bus::process::{
    self, LoadScenarioError, ProcessArgs, TimeMode, TimeModeError, EXIT_INTERRUPTED,
    EXIT_WORLD_LOST,
};
use fleet_bus::watchdog::Pulse;
use fleet_common::control::Setpoint;
use fleet_common::rundir::{IpcStats, PortStats};
use fleet_common::scenario::Scenario;
use fleet_common::Vec2;
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// How often an unanswered report is sent again (lockstep).
const RESEND: Duration = Duration::from_millis(50);
/// How often a vehicle holding station for a dead coordinator looks for
/// its return between held ticks (lockstep).
const COORDINATOR_RECHECK: Duration = Duration::from_millis(100);

/// Why a vehicle stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum VehicleError {
    /// The scenario file cannot be used.
    #[error(transparent)]
    Scenario(#[from] LoadScenarioError),
    /// `--id` names no vehicle of the scenario.
    #[error("--id {id}: the scenario has {vehicles} vehicles (ids 0..{})", vehicles.saturating_sub(1))]
    UnknownId {
        /// The id given.
        id: usize,
        /// The scenario's vehicles.
        vehicles: usize,
    },
    /// `--mode` / `--speed` name no time mode.
    #[error(transparent)]
    Mode(#[from] TimeModeError),
    /// The bus: the fleet's domain, the node, a port, a send, a wait or
    /// a receive failed.
    #[error(transparent)]
    Ipc(fleet_bus::ipc::IpcError),
}

fleet_bus::from_ipc_errors!(VehicleError);

/// Runs vehicle `id` until the world says stop; returns the exit status.
pub fn run(args: &ProcessArgs, id: usize) -> Result<i32, VehicleError> {
    let mut v = VehicleProcess::open(args, id)?;
    let code = loop {
        v.pulse.beat();
        if ipc::termination_requested() {
            break EXIT_INTERRUPTED;
        }
        match v.drain_truth()? {
            Truth::Stop => {
                v.cpu.stop();
                break 0;
            }
            Truth::Nothing => {
                if let Some(code) = v.wait_for_truth()? {
                    break code;
                }
            }
            Truth::Frame(f) => {
                let report = v.sense(&f);
                if matches!(v.mode, TimeMode::Lockstep) {
                    // The setpoint answers this report: report first.
                    v.p.report.send(&report)?;
                    let sp = v.setpoint_for(&report)?;
                    v.send_command(&f, sp.as_ref())?;
                } else {
                    // Realtime acts on the newest setpoint it has, which
                    // does not wait for this report: the command goes out
                    // first, and the report (and the coordinator's
                    // wake-up) is off the path from truth to command.
                    let sp = v.setpoint_for(&report)?;
                    v.send_command(&f, sp.as_ref())?;
                    v.p.report.send(&report)?;
                }
            }
        }
    };
    v.write_stats();
    info!(vehicle = id, code, "vehicle down");
    Ok(code)
}

struct Ports {
    truth: Sub<TruthFrame>,
    setpoint: Sub<SetpointFrame>,
    report: Pub<Report>,
    command: Pub<Command>,
}

/// What the truth queue held.
enum Truth {
    /// The world says the run is over.
    Stop,
    /// No frame newer than the last one acted on.
    Nothing,
    /// The newest frame, newer than the last one acted on (what this
    /// vehicle takes of it).
    Frame(Seen),
}

/// What a vehicle takes of the world's truth frame of a tick.
#[derive(Debug, Clone, Copy)]
struct Seen {
    tick: u64,
    /// The world held before this tick for a scheduled fault.
    held: bool,
    /// This vehicle's own entry.
    me: VehicleTruth,
}

/// Everything one vehicle's loop works with.
struct VehicleProcess<'a> {
    args: &'a ProcessArgs,
    id: usize,
    sc: Scenario,
    mode: TimeMode,
    fleet: Fleet,
    p: Ports,
    /// Kept after the ports (fields drop in order: the ports first).
    _node: FleetNode,
    gate: Gate,
    onboard: Onboard,
    stats: IpcStats,
    last_tick: Option<u64>,
    cpu: process::CpuMeter,
    last_sign_of_world: Instant,
    /// Newest setpoint seen (realtime acts on it when this tick's is late).
    newest_sp: Option<(u64, Setpoint)>,
    /// Truth that came while a setpoint was awaited (lockstep), for the
    /// next pass of the loop.
    early_truth: Option<Truth>,
    coordinator_seen_dead: bool,
    /// The tick at which the coordinator was found dead: a frame of it or
    /// later from the coordinator's node is a restarted one's.
    coordinator_dead_at: u64,
    /// When the dead coordinator's node was last looked for.
    coordinator_checked: Option<Instant>,
    /// The truth acted on is of a tick the world held before.
    held: bool,
    link_silence_noted: bool,
    /// The watchdog's heartbeat.
    pulse: Pulse,
}

impl<'a> VehicleProcess<'a> {
    /// Loads the scenario, opens the node and the ports.
    fn open(args: &'a ProcessArgs, id: usize) -> Result<Self, VehicleError> {
        let sc = process::load_scenario(&args.scenario)?;
        if id >= sc.vehicles {
            return Err(VehicleError::UnknownId {
                id,
                vehicles: sc.vehicles,
            });
        }
        let mode = args.time_mode()?;
        let fleet = args.fleet()?;
        let node_name = process::vehicle_node(id);
        let node = fleet.node(&node_name)?;
        let p = Ports {
            truth: node.subscriber(&ipc::TRUTH)?,
            // Realtime: the setpoint is only read when the next truth arrives
            // (no second wake-up per tick).
            setpoint: match mode {
                TimeMode::Lockstep => node.subscriber(&ipc::SETPOINT),
                TimeMode::Realtime { .. } => node.quiet_subscriber(&ipc::SETPOINT),
            }?,
            report: node.publisher(&ipc::REPORT)?,
            command: node.publisher(&ipc::COMMAND)?,
        };
        let gate = Gate::new(&fleet, Bounds::for_scenario(&sc));
        let onboard = Onboard::new(&sc, id);
        let mut pulse = Pulse::open(&node)?;
        // The first heartbeat before the "up" line: a process whose log
        // says it is up is watched by the launcher's hang timeout (before
        // its first heartbeat it is in its start-up grace).
        pulse.beat();
        info!(vehicle = id, mode = mode.name(), "vehicle up");
        Ok(VehicleProcess {
            args,
            id,
            sc,
            mode,
            fleet,
            p,
            _node: node,
            gate,
            onboard,
            stats: IpcStats {
                node: node_name,
                ..Default::default()
            },
            last_tick: None,
            cpu: process::CpuMeter::default(),
            last_sign_of_world: Instant::now(),
            newest_sp: None,
            early_truth: None,
            coordinator_seen_dead: false,
            coordinator_dead_at: 0,
            coordinator_checked: None,
            held: false,
            link_silence_noted: false,
            pulse,
        })
    }

    /// Drains the truth queue through the gate.
    fn drain_truth(&mut self) -> Result<Truth, VehicleError> {
        if let Some(t) = self.early_truth.take() {
            return Ok(t);
        }
        let mut frame: Option<Seen> = None;
        let mut stop = false;
        let (gate, id) = (&mut self.gate, self.id);
        let rule = Rule::new(ipc::TRUTH.name, process::WORLD_NODE).sender_first();
        self.p.truth.drain(|f, sender| {
            if !gate.admit(f, sender, &rule) {
                return;
            }
            if f.stop() {
                stop = true;
            }
            if frame.is_none_or(|g| f.tick > g.tick) {
                // Its own entry only: the frame has room for every vehicle
                // (3.6 KB), and copying it twice a tick showed in profiles.
                frame = Some(Seen {
                    tick: f.tick,
                    held: f.held(),
                    me: f.vehicles[id],
                });
            }
        })?;
        if stop {
            return Ok(Truth::Stop);
        }
        Ok(
            match frame.filter(|f| self.last_tick.is_none_or(|t| f.tick > t)) {
                Some(f) => Truth::Frame(f),
                None => Truth::Nothing,
            },
        )
    }

    /// Sleeps for a slice on the truth; notes the world's silence. Some
    /// exit status once the world is gone.
    fn wait_for_truth(&mut self) -> Result<Option<i32>, VehicleError> {
        let id = self.id;
        let spin = self.mode.input_spin();
        if !self.p.truth.wait_spinning(spin, process::LIVENESS_SLICE)? {
            let silent = self.last_sign_of_world.elapsed() > process::WORLD_SILENCE;
            if silent && !self.fleet.is_alive(process::WORLD_NODE) {
                warn!(vehicle = id, "the world is gone; stopping");
                return Ok(Some(EXIT_WORLD_LOST));
            }
            if self.fleet.is_remote(process::WORLD_NODE)
                && !self.link_silence_noted
                && self.last_sign_of_world.elapsed() > process::WORLD_SILENCE
            {
                // On another host, silence is a cut link until the
                // launcher says otherwise: keep waiting for it.
                warn!(
                    vehicle = id,
                    "no truth from the world (on another host) for 2 s; waiting for the link"
                );
                self.link_silence_noted = true;
            }
        } else {
            if self.link_silence_noted {
                info!(vehicle = id, "the world is heard again");
                self.link_silence_noted = false;
            }
            self.last_sign_of_world = Instant::now();
        }
        Ok(None)
    }

    /// Senses at the pose of truth `f`: the report to send.
    fn sense(&mut self, f: &Seen) -> Report {
        self.last_sign_of_world = Instant::now();
        self.last_tick = Some(f.tick);
        self.held = f.held;
        self.cpu.tick(f.tick);
        self.pulse.at_tick(f.tick);
        let me = f.me;
        let m = self.onboard.sense(me.value());
        let pos = self.onboard.locate(f.tick, Vec2::new(me.x, me.y));
        Report {
            tick: f.tick,
            vehicle: self.id as u32,
            flags: if m.is_some() {
                Report::HAS_MEASUREMENT
            } else {
                0
            },
            x: pos.x,
            y: pos.y,
            theta: me.theta,
            measurement: m.unwrap_or(0.0),
        }
    }

    /// The setpoint to act on after `report`.
    fn setpoint_for(&mut self, report: &Report) -> Result<Option<Setpoint>, VehicleError> {
        Ok(match self.mode {
            // Lockstep: wait for the coordinator's answer to this report.
            TimeMode::Lockstep => self.wait_setpoint(report)?,
            // Realtime: act at once on the newest setpoint, while it is
            // fresh (1 s); then the vehicle holds station.
            TimeMode::Realtime { .. } => {
                if let Some(s) = self.newest_setpoint()? {
                    self.newest_sp = Some(s);
                }
                let dt = self.sc.dt;
                self.newest_sp
                    .filter(|(t, _)| (report.tick.saturating_sub(*t) as f64) * dt <= 1.0)
                    .map(|(_, s)| s)
            }
        })
    }

    /// Steers toward `sp` from truth `f`'s pose and sends the command.
    fn send_command(&mut self, f: &Seen, sp: Option<&Setpoint>) -> Result<(), VehicleError> {
        let me = f.me;
        let pos = self.onboard.locate(f.tick, Vec2::new(me.x, me.y));
        let (v, omega) = self.onboard.command(f.tick, pos, me.theta, sp);
        self.p.command.send(&Command {
            tick: f.tick,
            vehicle: self.id as u32,
            _pad: 0,
            sent_ns: ipc::monotonic_ns(),
            v,
            omega,
        })?;
        Ok(())
    }

    /// The newest valid setpoint from the coordinator's node waiting in
    /// the queue, with its tick.
    fn newest_setpoint(&mut self) -> Result<Option<(u64, Setpoint)>, VehicleError> {
        let mut got: Option<(u64, Setpoint)> = None;
        let (gate, id) = (&mut self.gate, self.id);
        let rule = Rule::new(ipc::SETPOINT.name, process::COORDINATOR_NODE);
        self.p.setpoint.drain(|f, sender| {
            if gate.admit(f, sender, &rule) && got.is_none_or(|(t, _)| f.tick > t) {
                got = f.entries[id].to_setpoint().map(|s| (f.tick, s));
            }
        })?;
        Ok(got)
    }

    /// Lockstep: takes the setpoint frames waiting (every one goes
    /// through the gate): this vehicle's setpoint of `tick`, whether a
    /// frame of `tick` answered (a refused one of the coordinator's own
    /// does, without a setpoint), and whether the coordinator's node sent
    /// any frame of tick `since` or later.
    fn drain_setpoints(
        &mut self,
        tick: u64,
        since: u64,
    ) -> Result<(Option<Setpoint>, bool, bool), VehicleError> {
        let id = self.id;
        let rule = Rule::new(ipc::SETPOINT.name, process::COORDINATOR_NODE);
        let (mut got, mut answered, mut recent) = (None, false, false);
        let gate = &mut self.gate;
        self.p.setpoint.drain(|f, sender| {
            let admitted = gate.admit(f, sender, &rule);
            // Who sent a refused frame is looked up only where it matters.
            let own = |gate: &mut Gate| admitted || gate.sent_by(sender, &rule);
            if !recent && f.tick >= since {
                recent = own(gate);
            }
            if f.tick != tick {
                return;
            }
            if admitted {
                got = f.entries[id].to_setpoint();
                answered = true;
            } else if !answered && own(gate) {
                // The coordinator's own frame of this tick, refused (and
                // counted): it is the answer, without a setpoint. Waiting
                // out the deadline instead would hold the whole lockstep
                // fleet for it, tick after tick.
                answered = true;
            }
        })?;
        Ok((got, answered, recent))
    }

    /// Lockstep: waits for the setpoint answering `report`, re-sending the
    /// report every [`RESEND`] (a coordinator that has just started may
    /// not have been listening yet; the coordinator ignores repeats).
    /// Returns None when none comes in time, or at once while the
    /// coordinator is known dead (holding station costs no waiting); a
    /// restarted coordinator is noticed by its node.
    fn wait_setpoint(&mut self, report: &Report) -> Result<Option<Setpoint>, VehicleError> {
        let (tick, id) = (report.tick, self.id);
        if self.coordinator_seen_dead {
            // A restarted coordinator decides on the reports the vehicles
            // send meanwhile: a frame of it is the first sign it is back.
            let (got, answered, back) = self.drain_setpoints(tick, self.coordinator_dead_at)?;
            if !back {
                // Listing the nodes costs milliseconds: look again at a
                // tick the world held for a scheduled fault (a scheduled
                // restart lands there, and is seen at that very tick) and
                // otherwise at most every COORDINATOR_RECHECK.
                let due = self.held
                    || self
                        .coordinator_checked
                        .is_none_or(|t| t.elapsed() >= COORDINATOR_RECHECK);
                if !due {
                    return Ok(None);
                }
                self.coordinator_checked = Some(Instant::now());
                if !self.fleet.is_alive(process::COORDINATOR_NODE) {
                    return Ok(None);
                }
            }
            info!(vehicle = id, tick, "the coordinator is back");
            self.coordinator_seen_dead = false;
            if answered {
                return Ok(got);
            }
        }
        let start = Instant::now();
        let deadline = start + TimeMode::Lockstep.setpoint_wait(0.0);
        let mut last_send = start;
        loop {
            self.pulse.beat();
            let (got, answered, _) = self.drain_setpoints(tick, u64::MAX)?;
            // The frame of this tick is the answer, with or without an
            // entry for this vehicle (a vehicle the coordinator does not
            // count yet, e.g. restarted, gets none): no use waiting on.
            if answered {
                return Ok(got);
            }
            // The world moved on to a newer tick without this vehicle's
            // command (it does not count it yet, e.g. just restarted):
            // this tick's setpoint may never come; act on the newer truth.
            // (A resent frame of this tick is no news.)
            match self.drain_truth()? {
                Truth::Nothing => {}
                newer => {
                    debug!(vehicle = id, tick, "the world moved on");
                    self.early_truth = Some(newer);
                    return Ok(None);
                }
            }
            let now = Instant::now();
            if now >= deadline {
                debug!(vehicle = id, tick, "no setpoint in time");
                return Ok(None);
            }
            let slice = process::LIVENESS_SLICE.min(deadline - now);
            let spin = self.mode.input_spin();
            if !self.p.setpoint.wait_spinning(spin, slice)? {
                if !self.fleet.is_alive(process::COORDINATOR_NODE) {
                    warn!(
                        vehicle = id,
                        tick, "coordinator is not alive: holding station"
                    );
                    self.coordinator_seen_dead = true;
                    self.coordinator_dead_at = tick;
                    self.coordinator_checked = Some(Instant::now());
                    return Ok(None);
                }
                if last_send.elapsed() >= RESEND {
                    self.p.report.send(report)?;
                    last_send = Instant::now();
                }
            }
        }
    }

    /// Writes the vehicle's IPC counters into the run directory.
    fn write_stats(&mut self) {
        let (p, gate, stats) = (&self.p, &self.gate, &mut self.stats);
        stats.ports = vec![
            PortStats::new(
                p.truth.name,
                0,
                p.truth.received,
                gate.rejected(p.truth.name) + p.truth.foreign,
            ),
            PortStats::new(
                p.setpoint.name,
                0,
                p.setpoint.received,
                gate.rejected(p.setpoint.name) + p.setpoint.foreign,
            ),
            PortStats::new(p.report.name, p.report.sent, 0, 0),
            PortStats::new(p.command.name, p.command.sent, 0, 0),
        ];
        gate.note_reasons(stats);
        stats.note_foreign(p.truth.name, p.truth.foreign);
        stats.note_foreign(p.setpoint.name, p.setpoint.foreign);
        self.cpu.record(stats);
        stats.write(&self.args.out);
    }
}
