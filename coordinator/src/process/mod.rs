//! The coordinator process: collects the vehicles' reports of a tick,
//! runs [`Coordinator::step`], publishes the status and the setpoints.
//! Lost vehicles are found through iceoryx2's dead-node detection while it
//! waits; a restarted coordinator (`--resume`) rebuilds its state from the
//! vehicles' reports and goes straight to formation keeping.

mod frame;
pub mod replay;

use crate::links::Links;
use crate::{Coordinator, Report, Status};
use fleet_bus::gate::{Gate, Rule};
use fleet_bus::ipc::{self, Fleet, FleetNode, Pub, Sub};
use fleet_bus::msg::{self, Bounds, SetpointEntry, SetpointFrame, StatusMsg, TruthFrame};
use fleet_bus::process::{
    self, LoadScenarioError, ProcessArgs, TimeMode, TimeModeError, EXIT_INTERRUPTED,
    EXIT_WORLD_LOST,
};
use fleet_bus::watchdog::Pulse;
use fleet_common::geom::v2;
use fleet_common::rundir::{IpcStats, PortStats};
use fleet_common::scenario::{Scenario, MAX_VEHICLES};
pub(crate) use frame::step_on_frame;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Why the coordinator stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum CoordinatorError {
    /// The scenario file cannot be used.
    #[error(transparent)]
    Scenario(#[from] LoadScenarioError),
    /// `--mode` / `--speed` name no time mode.
    #[error(transparent)]
    Mode(#[from] TimeModeError),
    /// The bus: the fleet's domain, the node, a port, a send, a wait or
    /// a receive failed.
    #[error(transparent)]
    Ipc(fleet_bus::ipc::IpcError),
}

fleet_bus::from_ipc_errors!(CoordinatorError);

/// Reports further ahead of the newest tick than this are refused.
const REPORT_AHEAD: u64 = 1000;
/// Reports further behind the newest tick than this are refused (in
/// realtime, than this or a second of wall time: see
/// [`TimeMode::late_window`]; a late report passes and is dropped as
/// already decided).
const REPORT_BEHIND: u64 = 50;
/// Realtime: how long the first decision waits for every vehicle's first
/// report (one that never comes, a vehicle dead at the start, is left out
/// after this and joins when it reports).
const FIRST_REPORTS_DEADLINE: Duration = Duration::from_secs(2);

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
    m.level = s.level;
    if let Some(p) = &s.survey {
        m.survey_levels_done = p.levels_done as u32;
        m.survey_path = p.path;
        m.survey_state = match p.ended {
            None => StatusMsg::SURVEY_RUNNING,
            Some(crate::mission::Ended::AllLevels) => StatusMsg::SURVEY_ALL_LEVELS,
            Some(crate::mission::Ended::Budget) => StatusMsg::SURVEY_BUDGET,
        };
    }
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

/// The status's `inputs`: bit i set when vehicle i's report was decided on.
pub fn inputs_mask(seen: &[Option<Report>]) -> u64 {
    seen.iter()
        .take(64)
        .enumerate()
        .filter(|(_, r)| r.is_some())
        .fold(0, |m, (i, _)| m | 1 << i)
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
pub fn run(args: &ProcessArgs, resume: bool) -> Result<i32, CoordinatorError> {
    let mut c = CoordinatorProcess::open(args, resume)?;
    let code = loop {
        c.pulse.beat();
        if ipc::termination_requested() {
            break EXIT_INTERRUPTED;
        }
        if c.drain_truth()? {
            c.cpu.stop();
            break 0;
        }
        c.gate_reports()?;
        let Some((target, newer_begun)) = c.tick_to_decide() else {
            if let Some(code) = c.wait_for_reports()? {
                break code;
            }
            continue;
        };
        c.last_sign_of_world = Instant::now();
        if let Some(got) = c.reports_if_complete(target, newer_begun)? {
            c.decide(target, &got)?;
        }
    };
    c.write_stats();
    if c.older_truths > 0 {
        info!(
            ticks = c.older_truths,
            "ticks decided on an older truth frame than their own (the world's came late)"
        );
    }
    info!(code, "coordinator down");
    Ok(code)
}

/// Everything the coordinator's loop works with.
struct CoordinatorProcess<'a> {
    args: &'a ProcessArgs,
    sc: Scenario,
    mode: TimeMode,
    fleet: Fleet,
    p: Ports,
    /// Kept after the ports (fields drop in order: the ports first).
    _node: FleetNode,
    gate: Gate,
    coord: Coordinator,
    stats: IpcStats,
    /// Vehicles whose report each tick waits for.
    expected: Vec<bool>,
    /// The tick at which each vehicle was last found dead (lockstep).
    lost_at: Vec<Option<u64>>,
    pending: BTreeMap<u64, Vec<Option<Report>>>,
    latest: Vec<Option<(u64, Report)>>,
    /// Each vehicle's report the last decision used, with its tick: a
    /// vehicle whose report for a tick is missing while a newer one has
    /// come is seen where it was then, not ahead of the tick decided.
    used: Vec<Option<(u64, Report)>>,
    last_done: Option<u64>,
    first_seen: Option<Instant>,
    need_resume: bool,
    world_tick: u64,
    /// A restarted coordinator learns the world's tick from its first
    /// truth frame; until then its reports wait in their queue
    /// ([`Self::gate_reports`]).
    awaiting_truth: bool,
    /// Which vehicles the world counts as alive at each tick (lockstep:
    /// the reports to wait for, so that a joining vehicle joins at the
    /// same tick in every run).
    alive_at: BTreeMap<u64, Vec<bool>>,
    cpu: process::CpuMeter,
    last_sign_of_world: Instant,
    /// The watchdog's heartbeat.
    pulse: Pulse,
    /// `[comms] model = "acoustic"`: the coordinator decides behind the
    /// link model (docs/comms.md), built at its first decision.
    acoustic: bool,
    links: Option<Links>,
    /// The world's truth frames not yet decided (acoustic links only: the
    /// model's ranges and the vehicles' applied motion), and the newest one
    /// decided on, for a tick whose own frame is late.
    truths: BTreeMap<u64, TruthFrame>,
    /// Realtime: ticks decided on an older truth frame than their own
    /// (the world's frame came late on a busy host).
    older_truths: u64,
}

impl<'a> CoordinatorProcess<'a> {
    /// Loads the scenario, opens the node and the ports; a resumed
    /// coordinator waits for the vehicles whose nodes are alive.
    fn open(args: &'a ProcessArgs, resume: bool) -> Result<Self, CoordinatorError> {
        let sc = process::load_scenario(&args.scenario)?;
        let mode = args.time_mode()?;
        let fleet = args.fleet()?;
        let node = fleet.node(process::COORDINATOR_NODE)?;
        let p = Ports {
            report: node.subscriber(&ipc::REPORT)?,
            truth: node.quiet_subscriber(&ipc::TRUTH)?,
            setpoint: node.publisher(&ipc::SETPOINT)?,
            status: node.publisher(&ipc::STATUS)?,
        };
        let n = sc.vehicles;
        let coord = Coordinator::new(&sc);
        let nodes = fleet.nodes();
        let expected: Vec<bool> = (0..n)
            .map(|i| {
                !resume
                    || nodes
                        .iter()
                        .any(|x| x.alive && x.name == process::vehicle_node(i))
            })
            .collect();
        let gate = Gate::new(&fleet, Bounds::for_scenario(&sc));
        let mut pulse = Pulse::open(&node)?;
        // The first heartbeat before the "up" line: a process whose log
        // says it is up is watched by the launcher's hang timeout (before
        // its first heartbeat it is in its start-up grace).
        pulse.beat();
        info!(mode = mode.name(), resume, "coordinator up");
        Ok(CoordinatorProcess {
            args,
            mode,
            fleet,
            p,
            _node: node,
            gate,
            coord,
            stats: IpcStats {
                node: process::COORDINATOR_NODE.into(),
                ..Default::default()
            },
            expected,
            lost_at: vec![None; n],
            pending: BTreeMap::new(),
            latest: vec![None; n],
            used: vec![None; n],
            last_done: None,
            first_seen: None,
            need_resume: resume,
            world_tick: 0,
            awaiting_truth: resume,
            alive_at: BTreeMap::new(),
            cpu: process::CpuMeter::default(),
            last_sign_of_world: Instant::now(),
            pulse,
            acoustic: sc.comms.model == fleet_common::scenario::LinkModelKind::Acoustic,
            links: None,
            truths: BTreeMap::new(),
            older_truths: 0,
            sc,
        })
    }

    /// Drains the world's truth through the gate: the newest tick and who
    /// is alive at each. True once the world says stop.
    fn drain_truth(&mut self) -> Result<bool, CoordinatorError> {
        let mut stop = false;
        let n = self.sc.vehicles;
        let CoordinatorProcess {
            p,
            gate,
            world_tick,
            awaiting_truth,
            alive_at,
            acoustic,
            truths,
            last_done,
            ..
        } = self;
        let rule = Rule::new(ipc::TRUTH.name, process::WORLD_NODE);
        p.truth.drain(|f, sender| {
            if gate.admit(f, sender, &rule) {
                *awaiting_truth = false;
                stop |= f.stop();
                *world_tick = (*world_tick).max(f.tick);
                let alive: Vec<bool> = f.vehicles[..n].iter().map(|v| v.alive()).collect();
                alive_at.insert(f.tick, alive);
                if *acoustic && !f.stop() && last_done.is_none_or(|d| f.tick > d) {
                    truths.insert(f.tick, *f);
                    while truths.len() > 4096 {
                        truths.pop_first();
                    }
                }
            }
        })?;
        Ok(stop)
    }

    /// Drains the vehicles' reports through the gate into the pending
    /// ticks (a report of a tick already decided is dropped).
    ///
    /// A restarted coordinator leaves them in their queue until its first
    /// truth frame: the world's publisher connects to a new subscriber at
    /// its next send, and the vehicles' may do so a tick sooner, so their
    /// reports of the world's current tick could otherwise come first and
    /// be refused (and counted) as implausibly ahead of tick 0.
    fn gate_reports(&mut self) -> Result<(), CoordinatorError> {
        if self.awaiting_truth {
            return Ok(());
        }
        let n = self.sc.vehicles;
        let behind = self.mode.late_window(REPORT_BEHIND, self.sc.dt);
        let horizon = self
            .last_done
            .map_or(self.world_tick, |t| t.max(self.world_tick));
        let CoordinatorProcess {
            p,
            gate,
            expected,
            pending,
            latest,
            last_done,
            ..
        } = self;
        p.report.drain(|r, publisher| {
            let id = r.vehicle as usize;
            let from = process::vehicle_node(id);
            let rule = Rule::new(ipc::REPORT.name, &from)
                .ticks(r.tick, horizon, behind, REPORT_AHEAD)
                .impostor(r.vehicle);
            if !gate.admit(r, publisher, &rule) {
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
            // The first report of a tick counts, as in a replay (a vehicle
            // restarted within the tick may report it twice).
            pending.entry(r.tick).or_insert_with(|| vec![None; n])[id].get_or_insert(rep);
        })?;
        Ok(())
    }

    /// The tick to decide next, and whether a newer one has begun.
    /// Lockstep: the one pending tick. Realtime: the oldest pending tick,
    /// decided at once when a newer tick has begun (a late vehicle must
    /// not hold up the others; it acts on the newest setpoint it has).
    fn tick_to_decide(&self) -> Option<(u64, bool)> {
        let realtime = matches!(self.mode, TimeMode::Realtime { .. });
        let chosen = if realtime {
            self.pending.iter().next()
        } else {
            self.pending.iter().next_back()
        };
        let newer_begun = realtime && self.pending.len() > 1;
        chosen.map(|(&target, _)| (target, newer_begun))
    }

    /// Nothing pending: sleeps for a slice on the reports. Some exit
    /// status once the world is gone.
    fn wait_for_reports(&mut self) -> Result<Option<i32>, CoordinatorError> {
        // Reports left queued for the first truth frame: looking for
        // samples would find them at once, again and again; sleep on
        // their notifications instead.
        let spin = match self.awaiting_truth {
            true => Duration::ZERO,
            false => self.mode.input_spin(),
        };
        if !self.p.report.wait_spinning(spin, process::LIVENESS_SLICE)? {
            if self.last_sign_of_world.elapsed() > process::WORLD_SILENCE
                && !self.fleet.is_alive(process::WORLD_NODE)
            {
                warn!("the world is gone; stopping");
                return Ok(Some(EXIT_WORLD_LOST));
            }
        } else {
            self.last_sign_of_world = Instant::now();
        }
        Ok(None)
    }

    /// The reports of tick `target` once it is to be decided: every
    /// expected vehicle answered, or the wait is over. Otherwise waits a
    /// slice for more (lockstep: noting the vehicles lost) and returns None.
    fn reports_if_complete(
        &mut self,
        target: u64,
        newer_begun: bool,
    ) -> Result<Option<Vec<Option<Report>>>, CoordinatorError> {
        let n = self.sc.vehicles;
        let realtime = matches!(self.mode, TimeMode::Realtime { .. });
        let got = self.pending[&target].clone();
        let first = *self.first_seen.get_or_insert_with(Instant::now);
        if !realtime {
            if let Some(alive) = self.alive_at.get(&target) {
                // The world's truth of a tick can still count a vehicle
                // that died during it (the world had not looked yet): one
                // found dead at this tick or later does not join again by
                // that truth, only by a report or a later tick's truth.
                let (expected, lost_at) = (&mut self.expected, &self.lost_at);
                for i in 0..n {
                    if alive[i] && !expected[i] && lost_at[i].is_none_or(|l| target > l) {
                        info!(vehicle = i, tick = target, "vehicle joined");
                        expected[i] = true;
                    }
                }
            }
            self.alive_at = self.alive_at.split_off(&target.saturating_sub(1));
        }
        let complete = (0..n).all(|i| !self.expected[i] || got[i].is_some());
        // Realtime, first decision: every vehicle has reported this tick
        // before the world starts its clock (it waits for all of them at
        // tick 0), so wait for all of their reports as the world did. On a
        // busy host they trickle in over milliseconds; deciding on the
        // first few would start the fleet with a polygon of two or three
        // and the rest flying in as joiners.
        let starting = realtime && self.last_done.is_none() && !self.need_resume;
        let report_wait = if starting {
            FIRST_REPORTS_DEADLINE
        } else {
            self.mode.report_wait(self.sc.dt)
        };
        let timed_out = first.elapsed() > report_wait || (newer_begun && !starting);
        if complete || timed_out {
            return Ok(Some(got));
        }
        let left = report_wait.saturating_sub(first.elapsed());
        let slice = left.min(process::LIVENESS_SLICE);
        let woken = self.p.report.wait_spinning(self.mode.input_spin(), slice)?;
        if !woken
            // Lockstep: a quiet slice means someone may be dead; ask the
            // node list (about 3 ms). Realtime never lists nodes here: a
            // late report is normal jitter, and a silent vehicle drops
            // out when its newest report is 0.5 s old.
            && !realtime
        {
            let nodes = self.fleet.nodes();
            let (expected, lost_at) = (&mut self.expected, &mut self.lost_at);
            for i in 0..n {
                if expected[i]
                    && got[i].is_none()
                    && !nodes
                        .iter()
                        .any(|x| x.alive && x.name == process::vehicle_node(i))
                {
                    warn!(vehicle = i, tick = target, "vehicle lost");
                    expected[i] = false;
                    lost_at[i] = Some(target);
                }
            }
        }
        Ok(None)
    }

    /// Decides tick `target` on the reports `got`: steps the coordinator,
    /// publishes the status and the setpoints.
    fn decide(&mut self, target: u64, got: &[Option<Report>]) -> Result<(), CoordinatorError> {
        let n = self.sc.vehicles;
        let mut reports: Vec<Report> = got.iter().flatten().copied().collect();
        // Every vehicle as the coordinator sees it this tick (realtime: a
        // late vehicle by its newest report while it is fresh).
        let mut seen = got.to_vec();
        if matches!(self.mode, TimeMode::Realtime { .. }) {
            let (expected, latest, used) = (&self.expected, &self.latest, &mut self.used);
            for i in 0..n {
                if let Some(r) = got[i] {
                    used[i] = Some((target, r));
                    continue;
                }
                if !expected[i] {
                    continue;
                }
                // The newest report up to this tick: a report from a later
                // tick would have the vehicle jump ahead and back.
                let last = latest[i].filter(|&(t, _)| t <= target).or(used[i]);
                if let Some((t, r)) = last {
                    if (target.saturating_sub(t) as f64) * self.sc.dt <= 0.5 {
                        reports.push(r);
                        seen[i] = Some(r);
                        used[i] = last;
                    }
                }
            }
        }
        if self.need_resume && reports.len() >= 3 {
            self.coord.resume_keeping(&reports);
            self.need_resume = false;
            info!(
                tick = target,
                vehicles = reports.len(),
                joining = ?self.coord.joining(),
                "state rebuilt from reports; keeping formation"
            );
        }
        let (setpoints, status) = if self.acoustic {
            self.step_behind_links(target, &seen)?
        } else {
            self.coord.step(target, &reports)
        };
        let mut msg = status_msg(&status);
        msg.inputs = inputs_mask(&seen);
        self.p.status.send(&msg)?;
        self.p
            .setpoint
            .send(&setpoint_frame(target, n, &setpoints, &status))?;
        self.last_done = Some(target);
        self.cpu.tick(target);
        self.pulse.at_tick(target);
        self.first_seen = None;
        self.pending = self.pending.split_off(&(target + 1));
        // The newest frame decided on stays: a tick whose own frame is late
        // (realtime on a busy host) is decided on it, not on ideal links.
        let keep = self.truths.range(..=target).next_back().map(|(&t, _)| t);
        self.truths = self.truths.split_off(&keep.unwrap_or(target + 1));
        Ok(())
    }

    /// Acoustic links: steps the coordinator on what has reached it by tick
    /// `target` and answers each vehicle with the setpoint it holds. The
    /// model's ranges come from the world's truth frame of the tick (sent
    /// before any vehicle could report it; drained again if it came in
    /// after the reports).
    fn step_behind_links(
        &mut self,
        target: u64,
        got: &[Option<Report>],
    ) -> Result<(Vec<(usize, fleet_common::control::Setpoint)>, Status), CoordinatorError> {
        if !self.truths.contains_key(&target) {
            self.drain_truth()?;
        }
        let frame = match self.truths.range(..=target).next_back() {
            Some((&t, f)) => {
                if t != target {
                    self.older_truths += 1;
                    if self.older_truths == 1 {
                        warn!(
                            tick = target,
                            truth = t,
                            "no truth of this tick yet: the links use the newest one \
                             (counted; the total is logged at the end)"
                        );
                    }
                }
                *f
            }
            None => {
                warn!(
                    tick = target,
                    "no truth frame yet: these reports pass as over ideal links"
                );
                let reports: Vec<Report> = got.iter().flatten().copied().collect();
                return Ok(self.coord.step(target, &reports));
            }
        };
        Ok(step_on_frame(
            &mut self.links,
            &self.sc,
            &mut self.coord,
            target,
            &frame,
            got,
        ))
    }

    /// Writes the coordinator's IPC counters into the run directory.
    fn write_stats(&mut self) {
        let (p, gate, stats) = (&self.p, &self.gate, &mut self.stats);
        let (report, truth) = (ipc::REPORT.name, ipc::TRUTH.name);
        stats.ports = vec![
            PortStats::new(
                report,
                0,
                p.report.received,
                gate.rejected(report) + p.report.foreign,
            ),
            PortStats::new(
                truth,
                0,
                p.truth.received,
                gate.rejected(truth) + p.truth.foreign,
            ),
            PortStats::new(ipc::SETPOINT.name, p.setpoint.sent, 0, 0),
            PortStats::new(ipc::STATUS.name, p.status.sent, 0, 0),
        ];
        gate.note_reasons(stats);
        stats.note_foreign(report, p.report.foreign);
        stats.note_foreign(truth, p.truth.foreign);
        self.cpu.record(stats);
        stats.write(&self.args.out);
    }
}
