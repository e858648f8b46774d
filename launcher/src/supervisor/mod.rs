//! The supervisor of a fleet run: it claims the fleet's namespace, creates
//! the services, starts the processes, and then, pass after pass of its
//! loop, shows progress ([`Supervisor::poll`]), injects the faults that are
//! due ([`inject`]), watches for processes that hang or die and restarts
//! them as the policy says ([`watch`]), until the world ends the run or a
//! signal stops it; then it stops whoever is left and completes the summary
//! ([`Supervisor::stop`]).

mod inject;
pub mod policy;
mod watch;
pub mod watchdog;

use crate::error::{Outcome, RunError};
use crate::fault::{Fault, Target};
use crate::finish::{finish_summary, Ended};
use crate::hosts::{self, HostRun};
use crate::options::RunArgs;
use crate::plan::Plan;
use crate::procs::{bin_dir, stop_all, wait_exits, Proc, SpawnError, Spawner};
use crate::progress::Progress;
use fleet_bus::ipc::{self, Fleet, FleetNode, Pub, Senders, Sub};
use fleet_bus::msg::{Bounds, FaultSignal, Heartbeat, StatusMsg, TruthFrame, Validate};
use fleet_bus::process::{self, TimeMode};
use fleet_common::control::Phase;
use fleet_common::rundir::{HostsSummary, Metrics, RunDir};
use fleet_world::metrics::TrueIsocline;
use inject::Injected;
use policy::Restarts;
use std::path::Path;
use std::time::{Duration, Instant};
use watchdog::Watchdog;

/// How long the launcher sleeps on the world's fault signal between passes
/// when nothing comes: progress needs no more than ten updates a second.
const PASS: Duration = Duration::from_millis(100);

fn ipc_err(e: impl std::error::Error + Send + Sync + 'static) -> RunError {
    RunError::Ipc(Box::new(e))
}

/// Runs a planned fleet to its end: the outcome, with `summary.json`
/// written where the fleet got as far as running.
pub(crate) fn run_fleet(
    a: &RunArgs,
    plan: &Plan,
    tm: TimeMode,
    scenario_file: &Path,
    show: bool,
) -> Outcome {
    let wall = Instant::now();
    let (fleet, node) = match claim(a, plan) {
        Ok(v) => v,
        Err(e) => return Outcome::Failed(e),
    };
    let outcome = supervise(a, plan, tm, scenario_file, show, &fleet, &node, wall);
    drop(node);
    release(a, &fleet);
    outcome.unwrap_or_else(Outcome::Failed)
}

/// Opens, starts, runs and stops the supervisor.
#[allow(clippy::too_many_arguments)]
fn supervise(
    a: &RunArgs,
    plan: &Plan,
    tm: TimeMode,
    scenario_file: &Path,
    show: bool,
    fleet: &Fleet,
    node: &FleetNode,
    wall: Instant,
) -> Result<Outcome, RunError> {
    let mut s = Supervisor::open(a, plan, tm, scenario_file, show, fleet, node)?;
    if let Err(e) = s.start() {
        stop_all(&mut s.procs, fleet, Duration::from_secs(3));
        return Ok(Outcome::Failed(e.into()));
    }
    let result = s.run();
    s.stop(result, wall)
}

/// The fleet's namespace, cleaned of what a SIGKILLed fleet of the same
/// name left, and the launcher's node in it; refused if another fleet of
/// this name is running.
fn claim(a: &RunArgs, plan: &Plan) -> Result<(Fleet, FleetNode), RunError> {
    let fleet = match &plan.layout {
        None => Fleet::new(&a.fleet).expect("validated by the plan"),
        Some(l) => hosts::domains(&a.fleet, l)?.swap_remove(0),
    };
    let cleaned = fleet.cleanup_dead_nodes();
    if cleaned > 0 {
        tracing::info!(cleaned, "removed stale resources of dead nodes");
    }
    // Another fleet of this name is running if any of its own processes
    // is (observers and tools in the namespace do not count).
    let ours = |name: &str| {
        name == process::WORLD_NODE
            || name == process::COORDINATOR_NODE
            || name == process::LAUNCHER_NODE
            || name.starts_with("vehicle-")
    };
    let alive: Vec<String> = fleet
        .nodes()
        .into_iter()
        .filter(|n| n.alive && ours(&n.name))
        .map(|n| n.name)
        .collect();
    if !alive.is_empty() {
        return Err(RunError::FleetRunning {
            fleet: a.fleet.clone(),
            nodes: alive,
        });
    }
    let node = fleet.node(process::LAUNCHER_NODE).map_err(ipc_err)?;
    Ok((fleet, node))
}

/// The fleet's domain removed once the launcher's node is gone; what is
/// left behind all the same is said in the log.
fn release(a: &RunArgs, fleet: &Fleet) {
    fleet.remove_domain_if_unused();
    let left = Fleet::new(&a.fleet)
        .map(|f| f.leftover_files())
        .unwrap_or_default();
    // With --live or --ros2 the bridge's node still holds the domain: its
    // caller clears it.
    if !left.is_empty() && a.live.is_none() && a.ros2.is_none() {
        tracing::warn!(files = ?left, "shared-memory resources of the fleet are left behind");
    }
    let netns_left = hosts::stale_namespaces(&a.fleet);
    if !netns_left.is_empty() {
        tracing::warn!(namespaces = ?netns_left, "network namespaces of the fleet are left behind");
    }
}

/// What the launcher reads and sends on the fleet's bus.
struct Ports {
    status: Sub<StatusMsg>,
    fault: Sub<FaultSignal>,
    fault_ack: Pub<FaultSignal>,
    heartbeats: Sub<Heartbeat>,
    senders: Senders,
}

/// One fleet run under supervision.
pub(crate) struct Supervisor<'a> {
    a: &'a RunArgs,
    plan: &'a Plan,
    fleet: &'a Fleet,
    show: bool,
    lockstep: bool,
    ports: Ports,
    host_run: Option<HostRun>,
    spawner: Spawner,
    /// Every process started, in order (it only grows).
    procs: Vec<Proc>,
    prog: Progress,
    truth: TrueIsocline,
    bounds: Bounds,
    /// The faults of the command line, and whether each was injected.
    injected: Vec<Injected>,
    /// The newest tick the fleet reached, as far as the launcher knows.
    newest_tick: u64,
    watchdog: Watchdog,
    /// How many of `procs` the watchdog knows.
    watched: usize,
    restarts: Restarts,
    /// Restarts the policy scheduled: (when, whom).
    due: Vec<(Instant, Target)>,
    /// Faults nobody scheduled: hangs, deaths, the policy's restarts.
    unplanned: Vec<Fault>,
    /// The world's silence when the watchdog found it hung, s.
    world_hung: Option<f64>,
}

impl<'a> Supervisor<'a> {
    /// Creates every service with its QoS before anyone opens it, the
    /// launcher's ports, the hosts' links (`--hosts`), and the spawner.
    fn open(
        a: &'a RunArgs,
        plan: &'a Plan,
        tm: TimeMode,
        scenario_file: &Path,
        show: bool,
        fleet: &'a Fleet,
        node: &FleetNode,
    ) -> Result<Self, RunError> {
        node.ensure_service::<TruthFrame>(&ipc::TRUTH)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_bus::msg::Report>(&ipc::REPORT)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_bus::msg::SetpointFrame>(&ipc::SETPOINT)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_bus::msg::Command>(&ipc::COMMAND)
            .map_err(ipc_err)?;
        let ports = Ports {
            status: node
                .quiet_subscriber::<StatusMsg>(&ipc::STATUS)
                .map_err(ipc_err)?,
            fault: node
                .subscriber::<FaultSignal>(&ipc::FAULT)
                .map_err(ipc_err)?,
            fault_ack: node
                .publisher::<FaultSignal>(&ipc::FAULT_ACK)
                .map_err(ipc_err)?,
            heartbeats: node
                .quiet_subscriber::<Heartbeat>(&ipc::HEARTBEAT)
                .map_err(ipc_err)?,
            senders: Senders::new(fleet),
        };
        let lockstep = matches!(tm, TimeMode::Lockstep);
        let host_run = match &plan.layout {
            None => None,
            Some(l) => {
                let kind = plan.tunnel.expect("planned with the layout");
                let r = HostRun::start(&a.fleet, l.clone(), a.net.as_str(), kind, &plan.out, node)?;
                tracing::info!(net = r.net.kind(), hosts = ?l.describe(), "fleet across hosts");
                if show {
                    eprintln!("hosts ({}): {}", r.net.kind(), l.describe().join("; "));
                }
                Some(r)
            }
        };
        let spawner = Spawner {
            bin_dir: bin_dir(),
            fleet: a.fleet.clone(),
            scenario: std::fs::canonicalize(scenario_file).unwrap_or(scenario_file.to_path_buf()),
            mode: tm.name().into(),
            speed: a.speed,
            out: std::fs::canonicalize(&plan.out).unwrap_or(plan.out.clone()),
            hold_ticks: match lockstep {
                true => plan.faults.iter().map(|f| f.tick).collect(),
                false => Vec::new(),
            },
            record: a.record,
            placements: host_run
                .as_ref()
                .map(HostRun::placements)
                .unwrap_or_default(),
        };
        Ok(Supervisor {
            a,
            plan,
            fleet,
            show,
            lockstep,
            ports,
            host_run,
            spawner,
            procs: Vec::new(),
            prog: Progress::new(show, plan.sc.ticks(), plan.sc.dt),
            truth: TrueIsocline::extract(&plan.terrain, plan.sc.level),
            bounds: Bounds::for_scenario(&plan.sc),
            injected: plan.faults.iter().map(|&f| Injected::new(f)).collect(),
            newest_tick: 0,
            watchdog: Watchdog::new(plan.hang_timeout),
            watched: 0,
            restarts: Restarts::new(plan.restart_policy),
            due: Vec::new(),
            unplanned: Vec::new(),
            world_hung: None,
        })
    }

    /// Starts the coordinator, every vehicle, then the world (which starts
    /// the clock).
    fn start(&mut self) -> Result<(), SpawnError> {
        self.spawn(Target::Coordinator, false)?;
        for i in 0..self.plan.sc.vehicles {
            self.spawn(Target::Vehicle(i), false)?;
        }
        self.spawn(Target::World, false)
    }

    fn spawn(&mut self, t: Target, resume: bool) -> Result<(), SpawnError> {
        let p = self.spawner.spawn(t, resume)?;
        self.procs.push(p);
        Ok(())
    }

    /// Passes until the run ends; an error inside a pass fails the run like
    /// a failed process (the fleet is stopped and the summary says why).
    fn run(&mut self) -> Outcome {
        loop {
            match self.poll() {
                Ok(None) => {}
                Ok(Some(o)) => return o,
                Err(e) => return Outcome::Failed(e),
            }
        }
    }

    /// One pass: the newest status, the faults due, the processes' ends,
    /// the hosts' links, the watchdog, the deaths and the restarts due.
    fn poll(&mut self) -> Result<Option<Outcome>, RunError> {
        if ipc::termination_requested() {
            return Ok(Some(Outcome::Interrupted));
        }
        // Sleeps until the world holds for a fault, or a pass's length. A
        // signal interrupts the wait: that is Ctrl-C.
        if self.ports.fault.wait(PASS).is_err() && ipc::termination_requested() {
            return Ok(Some(Outcome::Interrupted));
        }
        self.read_status()?;
        self.inject_due()?;
        crate::procs::reap(&mut self.procs);
        if let Some(why) = self
            .host_run
            .as_mut()
            .and_then(|r| r.check_tunnels(self.show))
        {
            return Ok(Some(Outcome::Failed(why.into())));
        }
        if let Some(o) = self.world_ended() {
            return Ok(Some(o));
        }
        self.watch()?;
        if let Some(e) = self.deaths() {
            return Ok(Some(Outcome::Failed(e)));
        }
        self.restart_due()?;
        Ok(None)
    }

    /// The coordinator's newest valid status: progress and the tick.
    fn read_status(&mut self) -> Result<(), RunError> {
        let mut newest: Option<StatusMsg> = None;
        let (bounds, senders) = (&self.bounds, &mut self.ports.senders);
        self.ports
            .status
            .drain(|s, sender| {
                if s.validate(bounds).is_ok()
                    && senders.is(sender, process::COORDINATOR_NODE)
                    && newest.is_none_or(|n| s.tick >= n.tick)
                {
                    newest = Some(*s);
                }
            })
            .map_err(ipc_err)?;
        if let Some(s) = newest {
            self.newest_tick = self.newest_tick.max(s.tick);
            let c = fleet_common::geom::v2(s.centroid[0], s.centroid[1]);
            let phase = Phase::from_u32(s.phase).map(|p| p.as_str()).unwrap_or("?");
            self.prog.update(
                s.tick,
                phase,
                s.n_active as usize,
                Some(self.truth.index.distance(c)),
            );
        }
        Ok(())
    }

    /// The world's end: completed when it exits by itself with success, a
    /// failure otherwise (an error, a kill or a hang).
    fn world_ended(&self) -> Option<Outcome> {
        let w = self
            .procs
            .iter()
            .find(|p| p.target == Target::World && p.exit.is_some() && !p.expected_death);
        if let Some(w) = w {
            let st = w.exit.expect("exited");
            return Some(match st.success() {
                true => Outcome::Completed(self.plan.out.clone()),
                false => Outcome::Failed(RunError::ProcessFailed {
                    name: "the world process".into(),
                    status: st,
                    note: crate::procs::failure_note(&w.tail, &w.log),
                }),
            });
        }
        self.procs
            .iter()
            .any(|p| p.target == Target::World && p.expected_death)
            .then(|| {
                Outcome::Failed(match self.world_hung {
                    Some(silence_s) => RunError::WorldHung {
                        silence_s,
                        timeout_s: self.plan.hang_timeout.as_secs_f64(),
                    },
                    None => RunError::WorldKilled,
                })
            })
    }

    /// Stops the fleet (after a grace for those that stop by themselves)
    /// and writes the summary of what ran.
    fn stop(mut self, result: Outcome, wall: Instant) -> Result<Outcome, RunError> {
        self.prog.finish();
        self.stop_processes(&result);
        let hosts = self.hosts_summary(wall);
        if let Some(mut r) = self.host_run.take() {
            r.shutdown();
        }
        let faults = self.faults();
        let ended = Ended::of(&result);
        let Some(metrics) = self.metrics(&ended)? else {
            return Ok(result);
        };
        let wall_s = Some(wall.elapsed().as_secs_f64());
        if let Err(e) = finish_summary(self.plan, metrics, &faults, wall_s, hosts, &ended) {
            match ended {
                Ended::Ran => return Err(e),
                _ => tracing::warn!(error = %e, "the summary of the stopped run is incomplete"),
            }
        }
        Ok(result)
    }

    /// After a completed run (the world said stop) and after the world's
    /// death, the others stop by themselves: they get time to, then whoever
    /// is left is stopped.
    fn stop_processes(&mut self, result: &Outcome) {
        let world_gone = self
            .procs
            .iter()
            .any(|p| p.target == Target::World && p.exit.is_some());
        let grace = match result {
            Outcome::Completed(_) => Duration::from_secs(10),
            _ if world_gone => process::WORLD_SILENCE + Duration::from_secs(3),
            _ => Duration::ZERO,
        };
        // A process on a host cut off at the end cannot hear the stop:
        // stopped now rather than waiting the grace out.
        if let Some(r) = &self.host_run {
            for p in self
                .procs
                .iter()
                .filter(|p| p.exit.is_none() && r.is_cut_off(p.target))
            {
                tracing::info!(
                    process = p.target.label(),
                    "its host is cut off: stopped now, it cannot hear the world's stop"
                );
                crate::procs::terminate(&p.child);
            }
        }
        wait_exits(&mut self.procs, grace);
        stop_all(&mut self.procs, self.fleet, Duration::from_secs(3));
    }

    /// The hosts and their links' CPU, for a run across hosts.
    fn hosts_summary(&self, wall: Instant) -> Option<HostsSummary> {
        self.host_run.as_ref().map(|r| {
            let cpu = r.tunnel_cpu_s();
            let wall_s = wall.elapsed().as_secs_f64();
            HostsSummary {
                net: r.net.kind().to_string(),
                link: self.a.link.as_str().to_string(),
                hosts: r.layout.describe(),
                link_cpu_s: cpu,
                link_cpu_percent_of_one_core: 100.0 * cpu / wall_s.max(1e-9),
            }
        })
    }

    /// Every fault of the run, in time order: those injected, and those
    /// nobody scheduled.
    fn faults(&self) -> Vec<Fault> {
        let mut faults: Vec<Fault> = self
            .injected
            .iter()
            .filter(|i| i.done)
            .map(|i| i.fault)
            .chain(self.unplanned.iter().copied())
            .collect();
        faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        faults
    }

    /// The world's figures; when it wrote none (it was stopped or killed),
    /// those of the ticks on file; `None` when there are none at all.
    fn metrics(&self, ended: &Ended) -> Result<Option<Metrics>, RunError> {
        let dir = RunDir::new(&self.plan.out);
        let e = match dir.read_metrics() {
            Ok(m) => return Ok(Some(m)),
            Err(e) => e,
        };
        if matches!(ended, Ended::Ran) {
            return Err(RunError::NoMetrics(e));
        }
        let rows = match dir.read_formation_prefix() {
            Ok(rows) => rows,
            Err(e) => {
                tracing::warn!(error = %e, "no summary: the world left no figures");
                return Ok(None);
            }
        };
        let final_active = self
            .procs
            .iter()
            .filter(|p| matches!(p.target, Target::Vehicle(_)))
            .filter(|p| p.exit.is_none_or(|st| st.success()))
            .count();
        let info = fleet_world::rundir::RunInfo {
            mode: self.spawner.mode.clone(),
            started: self.plan.sc.vehicles,
            final_active,
            ..Default::default()
        };
        Ok(Some(fleet_world::rundir::metrics_from_formation(
            &self.plan.sc,
            &self.plan.terrain,
            &rows,
            &info,
        )))
    }
}
