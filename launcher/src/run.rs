//! One run: resolve, start the fleet (or the reference loop), show
//! progress, inject faults, stop cleanly, complete `summary.json` and print
//! the result table.

use super::cli::{parse_fault, resolve_scenario, Fault, FaultKind, RunArgs, Target, UsageError};
use super::fleet::{
    bin_dir, kill_now, reap, stop_all, wait_exits, wait_node, Proc, SpawnError, Spawner,
};
use super::hosts::{self, HostError, HostRun, Layout};
use super::progress::Progress;
use super::report;
use crate::placement::{self, with_cpus, Cpus};
use crate::reference::{run_reference, RefKill};
use crate::supervise::{failure_note, RestartPolicy, Restarts, Verdict, Watchdog};
use fleet_common::control::Phase;
use fleet_common::ipc::{self, Fleet};
use fleet_common::msg::{Bounds, FaultSignal, Heartbeat, StatusMsg, TruthFrame, Validate};
use fleet_common::process::{self, TimeMode};
use fleet_common::rundir::{
    HostsSummary, IpcSummary, Metrics, Placement, RunDir, RunDirError, RunStatus, Summary,
};
use fleet_common::scenario::Scenario;
use fleet_world::metrics::TrueIsocline;
use fleet_world::sim::{check_level, check_start, load_terrain};
use fleet_world::Terrain;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How a run ended, for the exit status.
#[derive(Debug)]
pub enum Outcome {
    Completed(PathBuf),
    Failed(RunError),
    Interrupted,
}

/// Why a run failed: one line for the user, saying what to look at.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("the run directory {} already exists and is not empty; choose another --out", .0.display())]
    OutNotEmpty(PathBuf),
    #[error("cannot create the run directory {}: {source}", path.display())]
    CreateOut {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    #[error("reference run: {0}")]
    Reference(RunDirError),
    #[error("fleet `{fleet}` is already running on this host (nodes: {}); pick another --fleet", nodes.join(", "))]
    FleetRunning { fleet: String, nodes: Vec<String> },
    #[error("{0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
    #[error(transparent)]
    Spawn(#[from] SpawnError),
    #[error(transparent)]
    Hosts(#[from] HostError),
    #[error("{name} failed ({status}); {note}")]
    ProcessFailed {
        name: String,
        status: std::process::ExitStatus,
        /// Its last error line and its log.
        note: String,
    },
    #[error("{name} failed ({status}) after {restarts} restarts; the restart limit ({policy}) is reached: giving up; {note}")]
    GaveUp {
        name: String,
        status: std::process::ExitStatus,
        restarts: u32,
        policy: String,
        note: String,
    },
    #[error("the world hung (no heartbeat for {silence_s:.1} s, --hang-timeout {timeout_s} s) and was killed; the run cannot go on without it")]
    WorldHung { silence_s: f64, timeout_s: f64 },
    #[error("the world was killed (fault injection): the run stopped")]
    WorldKilled,
    #[error("restarted {0} did not come up within 20 s")]
    RestartTimeout(String),
    #[error("--cut and --reconnect need --hosts")]
    CutWithoutHosts,
    #[error("the world ended without its figures: {0}")]
    NoMetrics(RunDirError),
    #[error("plots: {0}")]
    Plots(#[from] crate::plot::PlotError),
    #[error("--cpus {cpus}: cannot run there: {source}")]
    Cpus {
        cpus: String,
        source: std::io::Error,
    },
}

impl RunError {
    /// A run refused before any of its processes started, for a reason
    /// the user can fix on the command line (another `--out`, another
    /// `--fleet`): exit status 2, like any other bad input.
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            RunError::OutNotEmpty(_) | RunError::CreateOut { .. } | RunError::FleetRunning { .. }
        )
    }
}

fn ipc_err(e: impl std::error::Error + Send + Sync + 'static) -> RunError {
    RunError::Ipc(Box::new(e))
}

/// Everything checked before a single process starts.
pub struct Plan {
    pub sc: Scenario,
    pub terrain: Terrain,
    pub faults: Vec<Fault>,
    pub out: PathBuf,
    pub mode: String,
    pub time_mode: Option<TimeMode>,
    /// `--hosts`: which process runs on which host, and the link tunnel.
    pub layout: Option<Layout>,
    pub tunnel: Option<hosts::TunnelKind>,
    /// `--cpus` as asked, and the CPUs it resolved to (`None`: unpinned).
    pub cpus_requested: Cpus,
    pub cpus: Option<Vec<usize>>,
    /// The oldest measurement (seconds) `auto` reuses instead of measuring
    /// (`FLEET_PROBE_REUSE_S`, 300 by default; 0 always measures).
    pub probe_reuse_s: f64,
    /// What `auto` measured to choose `cpus`, once [`execute`] has.
    pub probe: Option<fleet_common::rundir::PlacementProbe>,
    /// `--hang-timeout` and `--restart-policy`.
    pub hang_timeout: Duration,
    pub restart_policy: RestartPolicy,
    /// The program, its command line and the start date, for the summary.
    pub provenance: fleet_common::rundir::Provenance,
}

/// Resolves and validates everything; any error is one line for the user.
pub fn plan(a: &RunArgs) -> Result<Plan, UsageError> {
    let (mut sc, _) = resolve_scenario(a)?;
    let terrain = load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    fleet_world::current::load_scenario_grids(&sc, Path::new("."))
        .map_err(|e| UsageError(e.to_string()))?;
    // A start in degrees is put on the terrain's tangent plane.
    if let Some((s, [lat, lon])) = a
        .start
        .as_deref()
        .and_then(|s| crate::cli::parse_lat_lon(s, false).map(|ll| (s, ll)))
    {
        let plane = terrain.tangent_plane().ok_or_else(|| {
            UsageError(format!(
                "--start {s}: a start in degrees needs a terrain in longitude and latitude; \
                 `{}` is in its own units: give X,Y",
                terrain.name()
            ))
        })?;
        let (x, y) = plane.to_xy(lat, lon);
        sc.start.centre = [x, y];
    }
    check_level(&sc, &terrain)?;
    if a.start.as_deref() == Some("auto") {
        sc.start.centre = fleet_world::sim::auto_start(&sc, &terrain)?;
        tracing::info!(centre = ?sc.start.centre, "--start auto");
    }
    check_start(&sc, &terrain)?;
    let time_mode = match a.mode.as_str() {
        "reference" => None,
        m => Some(TimeMode::parse(m, a.speed).map_err(|e| UsageError(e.to_string()))?),
    };
    Fleet::new(&a.fleet).map_err(|e| UsageError(e.to_string()))?;
    let mut faults = Vec::new();
    for k in &a.kill {
        faults.push(parse_fault(k, FaultKind::Kill, &sc)?);
    }
    for r in &a.restart {
        faults.push(parse_fault(r, FaultKind::Restart, &sc)?);
    }
    for c in &a.cut {
        faults.push(parse_fault(c, FaultKind::Cut, &sc)?);
    }
    for c in &a.reconnect {
        faults.push(parse_fault(c, FaultKind::Reconnect, &sc)?);
    }
    // An empty --cpus from a struct literal means the default.
    let cpus_requested = match a.cpus.as_str() {
        "" => Cpus::Auto,
        s => Cpus::parse(s)?,
    };
    let cpus = cpus_requested.resolve();
    // Zero (a struct literal's default) means the default.
    let hang_s = match a.hang_timeout {
        0.0 => crate::supervise::DEFAULT_HANG_TIMEOUT_S,
        t => t,
    };
    let min_hang = fleet_common::watchdog::MIN_HANG_TIMEOUT.as_secs_f64();
    if !(hang_s.is_finite() && (min_hang..=86_400.0).contains(&hang_s)) {
        return Err(UsageError(format!(
            "--hang-timeout {}: expected seconds between {min_hang} and 86400 (heartbeats come every {} ms)",
            a.hang_timeout,
            fleet_common::watchdog::HEARTBEAT_PERIOD.as_millis()
        )));
    }
    let restart_policy = match a.restart_policy.as_str() {
        "" => RestartPolicy::Never,
        p => RestartPolicy::parse(p)?,
    };
    let layout = match &a.hosts {
        None => None,
        Some(spec) => Some(Layout::parse(spec, sc.vehicles)?),
    };
    let tunnel = match &layout {
        Some(_) => Some(hosts::TunnelKind::parse(&a.link)?),
        None => None,
    };
    if let Some(l) = &layout {
        if !matches!(a.net.as_str(), "auto" | "netns" | "loopback") {
            return Err(UsageError(format!(
                "--net {}: expected auto, netns or loopback",
                a.net
            )));
        }
        if time_mode.is_some_and(|t| matches!(t, TimeMode::Lockstep)) || time_mode.is_none() {
            return Err(UsageError(
                "--hosts runs the fleet in realtime mode only (add --mode realtime): across hosts a lockstep tick would wait out every link hiccup".into(),
            ));
        }
        if a.record {
            return Err(UsageError(
                "--record with --hosts is not supported: the recording and its replay assume one host's arrival order".into(),
            ));
        }
        for f in faults
            .iter()
            .filter(|f| matches!(f.kind, FaultKind::Cut | FaultKind::Reconnect))
        {
            if l.host_of(f.target) == 0 {
                return Err(UsageError(format!(
                    "--{} {}: it runs on the world's host, the hub of the link; cut another host",
                    f.kind.as_str(),
                    f.target.label()
                )));
            }
        }
    } else if faults
        .iter()
        .any(|f| matches!(f.kind, FaultKind::Cut | FaultKind::Reconnect))
    {
        return Err(UsageError(
            "--cut and --reconnect cut a host's link: they need --hosts".into(),
        ));
    }
    faults.sort_by_key(|f| f.tick);
    if time_mode.is_none()
        && faults
            .iter()
            .any(|f| f.kind == FaultKind::Restart || !matches!(f.target, Target::Vehicle(_)))
    {
        return Err(UsageError(
            "--mode reference simulates vehicle kills only (no processes to restart or kill)"
                .into(),
        ));
    }
    if time_mode.is_none() && a.record {
        return Err(UsageError(
            "--record records the fleet's bus: use --mode lockstep or realtime".into(),
        ));
    }
    let out = match &a.out {
        Some(o) => o.clone(),
        None => PathBuf::from("runs").join(format!("{}-{}", sc.name, report::timestamp())),
    };
    Ok(Plan {
        sc,
        terrain,
        faults,
        out,
        mode: a.mode.clone(),
        time_mode,
        layout,
        tunnel,
        cpus_requested,
        cpus,
        probe_reuse_s: placement::reuse_age_s(),
        probe: None,
        hang_timeout: Duration::from_secs_f64(hang_s),
        restart_policy,
        provenance: report::provenance(),
    })
}

/// Runs a planned run to the end.
pub fn execute(a: &RunArgs, mut plan: Plan) -> Outcome {
    if std::fs::read_dir(&plan.out).is_ok_and(|mut d| d.next().is_some()) {
        return Outcome::Failed(RunError::OutNotEmpty(plan.out.clone()));
    }
    if let Err(source) = std::fs::create_dir_all(&plan.out) {
        return Outcome::Failed(RunError::CreateOut {
            path: plan.out.clone(),
            source,
        });
    }
    let scenario_file = match RunDir::new(&plan.out).write_scenario(&plan.sc) {
        Ok(p) => p,
        Err(e) => return Outcome::Failed(e.into()),
    };
    if plan
        .cpus_requested
        .measures(plan.time_mode, plan.sc.vehicles)
    {
        (plan.cpus, plan.probe) = placement::measure_auto(plan.sc.vehicles, plan.probe_reuse_s);
    }
    let show = !a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let run = || match plan.time_mode {
        None => run_ref(&plan, show),
        Some(tm) => run_fleet(a, &plan, tm, &scenario_file, show),
    };
    match with_cpus(plan.cpus.as_deref(), run) {
        Ok(Outcome::Failed(e @ RunError::FleetRunning { .. })) => {
            // Refused before anything started: take back the run
            // directory made for it (it holds only scenario.toml).
            let _ = std::fs::remove_file(&scenario_file);
            let _ = std::fs::remove_dir(&plan.out);
            Outcome::Failed(e)
        }
        Ok(o) => o,
        Err(source) => Outcome::Failed(RunError::Cpus {
            cpus: plan.cpus_requested.as_str(),
            source,
        }),
    }
}

fn run_ref(plan: &Plan, show: bool) -> Outcome {
    let kills: Vec<RefKill> = plan
        .faults
        .iter()
        .filter_map(|f| match f.target {
            Target::Vehicle(id) => Some(RefKill { id, tick: f.tick }),
            _ => None,
        })
        .collect();
    let mut prog = Progress::new(show, plan.sc.ticks(), plan.sc.dt);
    let res = run_reference(
        &plan.sc,
        plan.terrain.clone(),
        &plan.out,
        &kills,
        |tick, _, d| {
            if tick % 100 == 0 {
                prog.update(tick, "", 0, Some(d))
            }
        },
    );
    prog.finish();
    match res {
        Ok(m) => {
            let ended = match m.status.as_str() {
                "interrupted" => Ended::Interrupted,
                _ => Ended::Ran,
            };
            match (finish_summary(plan, m, &[], None, None, &ended), ended) {
                (Err(e), Ended::Ran) => Outcome::Failed(e),
                (Err(e), _) => {
                    tracing::warn!(error = %e, "the summary of the stopped run is incomplete");
                    Outcome::Interrupted
                }
                (Ok(_), Ended::Ran) => Outcome::Completed(plan.out.clone()),
                (Ok(_), _) => Outcome::Interrupted,
            }
        }
        Err(e) => Outcome::Failed(RunError::Reference(e)),
    }
}

struct Injected {
    fault: Fault,
    done: bool,
}

fn run_fleet(a: &RunArgs, plan: &Plan, tm: TimeMode, scenario_file: &Path, show: bool) -> Outcome {
    let wall = Instant::now();
    let fleet = match &plan.layout {
        None => Fleet::new(&a.fleet).expect("validated"),
        Some(l) => match hosts::domains(&a.fleet, l) {
            Ok(mut d) => d.swap_remove(0),
            Err(e) => return Outcome::Failed(e.into()),
        },
    };
    // Leftovers of an earlier fleet of this name that was SIGKILLed.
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
        return Outcome::Failed(RunError::FleetRunning {
            fleet: a.fleet.clone(),
            nodes: alive,
        });
    }
    let node = match fleet.node(process::LAUNCHER_NODE) {
        Ok(n) => n,
        Err(e) => return Outcome::Failed(ipc_err(e)),
    };
    let outcome = (|| -> Result<Outcome, RunError> {
        // Create every service with its QoS before anyone opens it.
        node.ensure_service::<TruthFrame>(&ipc::TRUTH)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_common::msg::Report>(&ipc::REPORT)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_common::msg::SetpointFrame>(&ipc::SETPOINT)
            .map_err(ipc_err)?;
        node.ensure_service::<fleet_common::msg::Command>(&ipc::COMMAND)
            .map_err(ipc_err)?;
        let mut status = node
            .quiet_subscriber::<StatusMsg>(&ipc::STATUS)
            .map_err(ipc_err)?;
        let mut fault_sub = node
            .subscriber::<FaultSignal>(&ipc::FAULT)
            .map_err(ipc_err)?;
        let mut fault_ack = node
            .publisher::<FaultSignal>(&ipc::FAULT_ACK)
            .map_err(ipc_err)?;
        let lockstep = matches!(tm, TimeMode::Lockstep);
        let mut host_run = match &plan.layout {
            None => None,
            Some(l) => {
                let kind = plan.tunnel.expect("planned with the layout");
                let r = HostRun::start(&a.fleet, l.clone(), &a.net, kind, &plan.out, &node)?;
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
            hold_ticks: if lockstep {
                plan.faults.iter().map(|f| f.tick).collect()
            } else {
                Vec::new()
            },
            record: a.record,
            placements: host_run
                .as_ref()
                .map(HostRun::placements)
                .unwrap_or_default(),
        };
        let mut procs: Vec<Proc> = Vec::new();
        let start = |procs: &mut Vec<Proc>, t: Target, resume: bool| -> Result<(), SpawnError> {
            procs.push(spawner.spawn(t, resume)?);
            Ok(())
        };
        let started = (|| {
            start(&mut procs, Target::Coordinator, false)?;
            for i in 0..plan.sc.vehicles {
                start(&mut procs, Target::Vehicle(i), false)?;
            }
            start(&mut procs, Target::World, false)
        })();
        if let Err(msg) = started {
            stop_all(&mut procs, &fleet, Duration::from_secs(3));
            return Ok(Outcome::Failed(msg.into()));
        }
        let truth = TrueIsocline::extract(&plan.terrain, plan.sc.level);
        let bounds = Bounds::for_scenario(&plan.sc);
        let mut prog = Progress::new(show, plan.sc.ticks(), plan.sc.dt);
        let mut injected: Vec<Injected> = plan
            .faults
            .iter()
            .map(|&fault| Injected { fault, done: false })
            .collect();
        let mut newest_tick = 0u64;
        let mut senders = ipc::Senders::new(&fleet);
        let mut heartbeats = node
            .quiet_subscriber::<Heartbeat>(&ipc::HEARTBEAT)
            .map_err(ipc_err)?;
        // The watchdog watches the processes of this host (across hosts,
        // those of the others are judged by their link); `watched` of
        // `procs` (which only grows) are known to it.
        let local = |t: Target| plan.layout.as_ref().is_none_or(|l| l.host_of(t) == 0);
        let mut watchdog = Watchdog::new(plan.hang_timeout);
        let mut watched = 0;
        let mut restarts = Restarts::new(plan.restart_policy);
        // Restarts the policy scheduled: (when, whom).
        let mut due: Vec<(Instant, Target)> = Vec::new();
        let dt = plan.sc.dt;
        // Faults nobody scheduled: hangs, deaths, the policy's restarts.
        let mut unplanned: Vec<Fault> = Vec::new();
        let mut world_hung: Option<f64> = None;
        // An error inside the loop fails the run like a failed process: the
        // fleet is stopped and the summary says why.
        let result = (|| -> Result<Outcome, RunError> {
            Ok(loop {
                if ipc::termination_requested() {
                    break Outcome::Interrupted;
                }
                // Sleep until the world holds for a fault, or 100 ms: progress
                // needs no more than ten updates a second.
                // A signal interrupts the wait: that is Ctrl-C, handled above.
                if fault_sub.wait(Duration::from_millis(100)).is_err()
                    && ipc::termination_requested()
                {
                    break Outcome::Interrupted;
                }
                let mut newest: Option<StatusMsg> = None;
                status
                    .drain(|s, sender| {
                        if s.validate(&bounds).is_ok()
                            && senders.is(sender, process::COORDINATOR_NODE)
                            && newest.is_none_or(|n| s.tick >= n.tick)
                        {
                            newest = Some(*s);
                        }
                    })
                    .map_err(ipc_err)?;
                if let Some(s) = newest {
                    newest_tick = newest_tick.max(s.tick);
                    let c = fleet_common::geom::v2(s.centroid[0], s.centroid[1]);
                    let phase = Phase::from_u32(s.phase).map(|p| p.as_str()).unwrap_or("?");
                    prog.update(
                        s.tick,
                        phase,
                        s.n_active as usize,
                        Some(truth.index.distance(c)),
                    );
                }
                // Faults: lockstep on the world's hold signal, realtime by the status tick.
                let mut holds: Vec<FaultSignal> = Vec::new();
                fault_sub
                    .drain(|f, sender| {
                        if senders.is(sender, process::WORLD_NODE) {
                            holds.push(*f)
                        }
                    })
                    .map_err(ipc_err)?;
                for h in holds {
                    if let Some(inj) = injected.get_mut(h.index as usize) {
                        if !inj.done && inj.fault.tick == h.tick {
                            inject(&spawner, &mut procs, &fleet, &inj.fault, host_run.as_mut())?;
                            inj.done = true;
                        }
                    }
                    // Acknowledge even a repeated signal: the world is waiting.
                    fault_ack.send(&h).map_err(ipc_err)?;
                }
                if !lockstep {
                    for inj in injected
                        .iter_mut()
                        .filter(|i| !i.done && newest_tick >= i.fault.tick)
                    {
                        inject(&spawner, &mut procs, &fleet, &inj.fault, host_run.as_mut())?;
                        inj.done = true;
                    }
                }
                reap(&mut procs);
                if let Some(why) = host_run.as_mut().and_then(|r| r.check_tunnels(show)) {
                    break Outcome::Failed(why.into());
                }
                if let Some(w) = procs
                    .iter()
                    .find(|p| p.target == Target::World && p.exit.is_some() && !p.expected_death)
                {
                    let st = w.exit.expect("exited");
                    if st.success() {
                        break Outcome::Completed(plan.out.clone());
                    }
                    break Outcome::Failed(RunError::ProcessFailed {
                        name: "the world process".into(),
                        status: st,
                        note: failure_note(&w.tail, &w.log),
                    });
                }
                if procs
                    .iter()
                    .any(|p| p.target == Target::World && p.expected_death)
                {
                    break Outcome::Failed(match world_hung {
                        Some(silence_s) => RunError::WorldHung {
                            silence_s,
                            timeout_s: plan.hang_timeout.as_secs_f64(),
                        },
                        None => RunError::WorldKilled,
                    });
                }
                // The watchdog: new processes in, heartbeats in, hung
                // processes killed.
                for p in &procs[watched..] {
                    if local(p.target) {
                        watchdog.started(&p.target.label());
                    }
                }
                watched = procs.len();
                // The world's heartbeat carries its tick: realtime faults fall
                // due by it when no coordinator's status comes.
                heartbeats
                    .drain(|hb, sender| {
                        if let Some(name) = senders.name_of(sender) {
                            if name == process::WORLD_NODE {
                                newest_tick = newest_tick.max(hb.tick);
                            }
                            watchdog.heard(&name);
                        }
                    })
                    .map_err(ipc_err)?;
                watchdog.poll();
                for (name, silence) in watchdog.hung() {
                    let Some(p) = procs
                        .iter_mut()
                        .find(|p| p.exit.is_none() && p.target.label() == name)
                    else {
                        continue;
                    };
                    let target = p.target;
                    p.expected_death = true;
                    kill_now(p);
                    let fault = Fault::at_tick(target, FaultKind::Hung, newest_tick, dt);
                    let at = fault.at_s;
                    tracing::warn!(
                        process = name,
                        silence_s = silence.as_secs_f64(),
                        at_s = at,
                        "hung: no heartbeat within --hang-timeout; killed"
                    );
                    if show {
                        eprintln!(
                            "\n{name} hung (no heartbeat for {:.1} s): killed at t = {at:.2} s",
                            silence.as_secs_f64()
                        );
                    }
                    unplanned.push(fault);
                    if target == Target::World {
                        world_hung = Some(silence.as_secs_f64());
                    } else {
                        let verdict = restarts.failed(&name, Instant::now());
                        if let Verdict::Restart { after, n } = verdict {
                            note_restart(show, &name, n, after, "hung");
                            due.push((Instant::now() + after, target));
                        }
                    }
                }
                // A vehicle or the coordinator that died unasked: restarted if
                // the policy says so; otherwise killed from outside (e.g. `kill
                // -9` by hand) is a fault the fleet survives, like `--kill`,
                // and an exit with an error fails the run.
                let mut failed: Option<RunError> = None;
                for p in procs
                    .iter_mut()
                    .filter(|p| p.exit.is_some() && !p.expected_death && p.target != Target::World)
                {
                    use std::os::unix::process::ExitStatusExt;
                    let st = p.exit.expect("exited");
                    if st.success() {
                        continue;
                    }
                    let name = p.target.label();
                    p.expected_death = true;
                    unplanned.push(Fault::at_tick(p.target, FaultKind::Died, newest_tick, dt));
                    let verdict = restarts.failed(&name, Instant::now());
                    tracing::warn!(process = name, status = %st, ?verdict, "died unasked");
                    match verdict {
                        Verdict::Restart { after, n } => {
                            note_restart(show, &name, n, after, &st.to_string());
                            due.push((Instant::now() + after, p.target));
                        }
                        _ if st.signal().is_some() => {
                            if show {
                                eprintln!(
                                    "\n{name} was killed ({st}); the fleet goes on without it"
                                );
                            }
                        }
                        Verdict::LimitReached { n } => {
                            failed.get_or_insert(RunError::GaveUp {
                                name,
                                status: st,
                                restarts: n,
                                policy: plan.restart_policy.describe(),
                                note: failure_note(&p.tail, &p.log),
                            });
                        }
                        Verdict::No => {
                            failed.get_or_insert(RunError::ProcessFailed {
                                name,
                                status: st,
                                note: failure_note(&p.tail, &p.log),
                            });
                        }
                    }
                }
                if let Some(e) = failed {
                    break Outcome::Failed(e);
                }
                // Restarts whose backoff is over.
                let now = Instant::now();
                for (_, target) in due.iter().filter(|(t, _)| *t <= now) {
                    // What the dead one left, before its successor's node.
                    fleet.cleanup_dead_nodes();
                    start(&mut procs, *target, *target == Target::Coordinator)?;
                    unplanned.push(Fault::at_tick(*target, FaultKind::Restart, newest_tick, dt));
                }
                due.retain(|(t, _)| *t > now);
            })
        })()
        .unwrap_or_else(Outcome::Failed);
        prog.finish();
        // Completed: the others saw the world's stop and are exiting.
        // After a completed run (the world said stop) and after the world's
        // death, the others stop by themselves: give them time to, then
        // stop whoever is left.
        let world_gone = procs
            .iter()
            .any(|p| p.target == Target::World && p.exit.is_some());
        let grace = match &result {
            Outcome::Completed(_) => Duration::from_secs(10),
            _ if world_gone => process::WORLD_SILENCE + Duration::from_secs(3),
            _ => Duration::ZERO,
        };
        // A process on a host cut off at the end cannot hear the stop:
        // stop it now rather than wait the grace out.
        if let Some(r) = &host_run {
            for p in procs
                .iter()
                .filter(|p| p.exit.is_none() && r.is_cut_off(p.target))
            {
                tracing::info!(
                    process = p.target.label(),
                    "its host is cut off: stopped now, it cannot hear the world's stop"
                );
                super::fleet::terminate(&p.child);
            }
        }
        wait_exits(&mut procs, grace);
        stop_all(&mut procs, &fleet, Duration::from_secs(3));
        let hosts_json = host_run.as_ref().map(|r| {
            let cpu = r.tunnel_cpu_s();
            let wall_s = wall.elapsed().as_secs_f64();
            HostsSummary {
                net: r.net.kind().to_string(),
                link: a.link.clone(),
                hosts: r.layout.describe(),
                link_cpu_s: cpu,
                link_cpu_percent_of_one_core: 100.0 * cpu / wall_s.max(1e-9),
            }
        });
        if let Some(mut r) = host_run.take() {
            r.shutdown();
        }
        let mut faults: Vec<Fault> = injected
            .iter()
            .filter(|i| i.done)
            .map(|i| i.fault)
            .chain(unplanned.iter().copied())
            .collect();
        faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        let ended = Ended::of(&result);
        let dir = RunDir::new(&plan.out);
        let metrics = match dir.read_metrics() {
            Ok(m) => m,
            Err(e) if matches!(ended, Ended::Ran) => return Err(RunError::NoMetrics(e)),
            // The world did not write its figures: those of the ticks on file.
            Err(_) => match dir.read_formation_prefix() {
                Ok(rows) => fleet_world::rundir::metrics_from_formation(
                    &plan.sc,
                    &plan.terrain,
                    &rows,
                    &fleet_world::rundir::RunInfo {
                        mode: tm.name().into(),
                        started: plan.sc.vehicles,
                        final_active: procs
                            .iter()
                            .filter(|p| matches!(p.target, Target::Vehicle(_)))
                            .filter(|p| p.exit.is_none_or(|st| st.success()))
                            .count(),
                        ..Default::default()
                    },
                ),
                Err(e) => {
                    tracing::warn!(error = %e, "no summary: the world left no figures");
                    return Ok(result);
                }
            },
        };
        if let Err(e) = finish_summary(
            plan,
            metrics,
            &faults,
            Some(wall.elapsed().as_secs_f64()),
            hosts_json,
            &ended,
        ) {
            match ended {
                Ended::Ran => return Err(e),
                _ => tracing::warn!(error = %e, "the summary of the stopped run is incomplete"),
            }
        }
        Ok(result)
    })();
    drop(node);
    fleet.remove_domain_if_unused();
    let left = Fleet::new(&a.fleet)
        .map(|f| f.leftover_files())
        .unwrap_or_default();
    // With --live the bridge's node still holds the domain: main clears it.
    if !left.is_empty() && a.live.is_none() {
        tracing::warn!(files = ?left, "shared-memory resources of the fleet are left behind");
    }
    let netns_left = hosts::stale_namespaces(&a.fleet);
    if !netns_left.is_empty() {
        tracing::warn!(namespaces = ?netns_left, "network namespaces of the fleet are left behind");
    }
    match outcome {
        Ok(o) => o,
        Err(e) => Outcome::Failed(e),
    }
}

/// Says that the restart policy restarts `name` (its `n`-th restart in the
/// window) after `after`, because of `why`.
fn note_restart(show: bool, name: &str, n: u32, after: Duration, why: &str) {
    tracing::warn!(
        process = name,
        n,
        backoff_ms = after.as_millis() as u64,
        why,
        "restarting"
    );
    if show {
        eprintln!(
            "\n{name} {why}: restart {n} in {} ms (--restart-policy)",
            after.as_millis()
        );
    }
}

/// SIGKILLs or restarts a process now, or cuts or reconnects its host.
fn inject(
    spawner: &Spawner,
    procs: &mut Vec<Proc>,
    fleet: &Fleet,
    f: &Fault,
    host_run: Option<&mut HostRun>,
) -> Result<(), RunError> {
    tracing::info!(
        target = f.target.label(),
        kind = f.kind.as_str(),
        at = f.at_s,
        "injecting fault"
    );
    match f.kind {
        FaultKind::Cut | FaultKind::Reconnect => {
            let r = host_run.ok_or(RunError::CutWithoutHosts)?;
            let k = r.layout.host_of(f.target);
            if f.kind == FaultKind::Cut {
                Ok(r.cut(k)?)
            } else {
                Ok(r.reconnect(k)?)
            }
        }
        // Found, never scheduled.
        FaultKind::Hung | FaultKind::Died => Ok(()),
        FaultKind::Kill => {
            for p in procs
                .iter_mut()
                .filter(|p| p.target == f.target && p.exit.is_none())
            {
                // Dead already but not yet reaped (killed from outside a
                // moment ago): that death is its own, recorded as `died`
                // by the run's loop; the scheduled kill finds no one.
                if let Ok(Some(st)) = p.child.try_wait() {
                    p.exit = Some(st);
                    continue;
                }
                p.expected_death = true;
                kill_now(p);
            }
            Ok(())
        }
        FaultKind::Restart => {
            if procs
                .iter()
                .any(|p| p.target == f.target && p.exit.is_none())
            {
                // Scheduled for a process that was to die first (killed
                // from outside, say) but did not: nothing to restart.
                tracing::warn!(
                    target = f.target.label(),
                    at = f.at_s,
                    "restart: the process is still running; nothing to restart"
                );
                return Ok(());
            }
            let name = match f.target {
                Target::Vehicle(i) => process::vehicle_node(i),
                Target::Coordinator => process::COORDINATOR_NODE.to_string(),
                Target::World => unreachable!("refused by the command line"),
            };
            let p = spawner.spawn(f.target, f.target == Target::Coordinator)?;
            procs.push(p);
            if !wait_node(fleet, &name, Duration::from_secs(20)) {
                return Err(RunError::RestartTimeout(name));
            }
            Ok(())
        }
    }
}

/// How the fleet's part of a run ended, for `summary.json`.
enum Ended {
    /// The world ran to the end of the scenario.
    Ran,
    /// SIGINT or SIGTERM.
    Interrupted,
    /// A process the fleet cannot do without failed: why.
    Failed(String),
}

impl Ended {
    fn of(o: &Outcome) -> Ended {
        match o {
            Outcome::Completed(_) => Ended::Ran,
            Outcome::Interrupted => Ended::Interrupted,
            Outcome::Failed(e) => Ended::Failed(e.to_string()),
        }
    }
}

/// Writes `summary.json`, once: the world's metrics, the faults (with
/// detection and re-forming times from `formation.csv`), the IPC counters
/// of every process, the launcher's wall time and (across hosts) the hosts
/// and their tunnels, how the run ended and why; then the plots. A run
/// that was stopped or failed gets the summary of the ticks it ran.
fn finish_summary(
    plan: &Plan,
    m: Metrics,
    faults: &[Fault],
    wall: Option<f64>,
    hosts: Option<HostsSummary>,
    ended: &Ended,
) -> Result<Summary, RunError> {
    let dir = RunDir::new(&plan.out);
    let rows = match ended {
        Ended::Ran => dir.read_formation()?,
        _ => dir.read_formation_prefix()?,
    };
    let faults = &died_when_the_world_saw_it(&dir, faults, plan.sc.dt);
    let ipc = match plan.time_mode {
        Some(_) => match dir.read_ipc_stats() {
            Ok(stats) => Some(IpcSummary::merge(&stats)),
            Err(e) if matches!(ended, Ended::Ran) => return Err(e.into()),
            // A killed process leaves no counters.
            Err(_) => None,
        },
        None => None,
    };
    let mut s = Summary {
        scenario: plan.sc.name.clone(),
        seed: plan.sc.seed,
        mode: m.mode,
        status: m.status,
        terrain: m.terrain,
        strategy: plan.sc.tracking.strategy.as_str().to_string(),
        level: plan.sc.level,
        formation_radius: plan.sc.formation.radius,
        ticks: m.ticks,
        sim_time_s: m.sim_time_s,
        wall_time_s: wall.unwrap_or(m.wall_time_s),
        tick_loop_s: m.tick_loop_s,
        ticks_per_s: None,
        guard_stops: m.guard_stops,
        reason: None,
        provenance: Some(plan.provenance.clone()),
        tracking: m.tracking,
        formation: m.formation,
        smoothness: m.smoothness,
        vehicles: m.vehicles,
        messages: ipc.as_ref().map(IpcSummary::messages).unwrap_or_default(),
        faults: faults
            .iter()
            .map(|f| report::fault_record(f, &rows, plan.sc.formation.radius))
            .collect(),
        final_phase: None,
        holding_since_s: None,
        ipc,
        hosts,
        placement: Some(Placement {
            requested: plan.cpus_requested.as_str(),
            cpus: plan.cpus.clone(),
            label: placement::describe(plan.cpus.as_deref()),
            probe: plan.probe,
        }),
    };
    // How the formation ended: a fleet that fell below three vehicles holds
    // its centre; say so, and since when.
    if let Some(last) = rows.last() {
        let phase = Phase::from_u32(last.phase)
            .map(|p| p.as_str())
            .unwrap_or("unknown");
        s.final_phase = Some(phase.to_string());
        if last.phase == Phase::Holding as u32 {
            s.holding_since_s = rows
                .iter()
                .rev()
                .take_while(|r| r.phase == Phase::Holding as u32)
                .last()
                .map(|r| r.t);
            s.status = RunStatus::Holding.as_str().into();
        }
    }
    match ended {
        Ended::Failed(why) => {
            s.status = RunStatus::Failed.as_str().into();
            s.reason = Some(why.clone());
        }
        Ended::Interrupted => {
            s.status = RunStatus::Interrupted.as_str().into();
            s.reason = Some(format!(
                "stopped by a signal (Ctrl-C or SIGTERM) at t = {:.2} s of {:.2} s",
                s.sim_time_s, plan.sc.duration
            ));
        }
        Ended::Ran if s.tracking.first_contact_s.is_none() && s.holding_since_s.is_none() => {
            s.status = RunStatus::NoContact.as_str().into();
            s.reason = Some(no_contact_reason(&plan.sc, &s, &rows));
        }
        Ended::Ran => {}
    }
    // Throughput of the steady tick loop (ticks 1..; start-up, tick 0's
    // wait for every process to connect and the plots are in wall_time_s).
    let ticks = s.ticks as f64;
    s.ticks_per_s = match s.tick_loop_s {
        Some(l) if l > 0.0 && ticks > 1.0 => Some((ticks - 1.0) / l),
        _ if s.wall_time_s > 0.0 => Some(ticks / s.wall_time_s),
        _ => None,
    };
    dir.write_summary(&s)?;
    match (write_plots(plan, faults, &s), ended) {
        (Err(e), Ended::Ran) => return Err(e),
        (Err(e), _) => tracing::warn!(error = %e, "no plots of the stopped run"),
        (Ok(()), _) => {}
    }
    Ok(s)
}

/// A vehicle that died unasked is found by the launcher when it next looks
/// (every 100 ms of wall time: in lockstep that can be seconds of simulated
/// time later). The world marked it dead at the tick it stopped answering:
/// `vehicles.csv`'s `alive` column. Each `died` fault of a vehicle moves to
/// the tick nearest the launcher's notice at which the world's view of that
/// vehicle went from alive to dead (usually before it; a tick after when the
/// launcher saw the process gone first).
fn died_when_the_world_saw_it(dir: &RunDir, faults: &[Fault], dt: f64) -> Vec<Fault> {
    let mut out = faults.to_vec();
    let wanted: Vec<usize> = faults
        .iter()
        .filter_map(|f| match (f.target, f.kind) {
            (Target::Vehicle(i), FaultKind::Died) => Some(i),
            _ => None,
        })
        .collect();
    if wanted.is_empty() {
        return out;
    }
    // Per vehicle: the times it went from alive to dead.
    let mut last_alive: std::collections::HashMap<usize, bool> = Default::default();
    let mut deaths: std::collections::HashMap<usize, Vec<f64>> = Default::default();
    let read = dir.for_each_vehicle(|r| {
        let id = r.row.id;
        if !wanted.contains(&id) {
            return;
        }
        let was = last_alive.insert(id, r.row.alive).unwrap_or(true);
        if was && !r.row.alive {
            deaths.entry(id).or_default().push(r.t);
        }
    });
    if let Err(e) = read {
        tracing::warn!(error = %e, "died faults keep the launcher's time");
        return out;
    }
    for f in out.iter_mut() {
        if let (Target::Vehicle(i), FaultKind::Died) = (f.target, f.kind) {
            // The world's record nearest the launcher's: the launcher may
            // see the process gone a tick before the world marks it dead,
            // or many ticks after.
            if let Some(t) = deaths.get(&i).and_then(|d| {
                d.iter()
                    .min_by(|a, b| (*a - f.at_s).abs().total_cmp(&(*b - f.at_s).abs()))
            }) {
                f.tick = (t / dt).round() as u64;
                f.at_s = *t;
            }
        }
    }
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    out
}

/// Why a run that ran to its end never came within the contact distance,
/// as far as its figures tell: how close it came, and where it stopped.
pub(crate) fn no_contact_reason(
    sc: &Scenario,
    s: &Summary,
    rows: &[fleet_common::rundir::FormationRecord],
) -> String {
    let r = sc.formation.radius;
    let closest = match (s.tracking.closest_distance, s.tracking.closest_at_s) {
        (Some(d), Some(t)) => format!(
            "the formation's centre came within {d:.4} ({:.1} % of r_P) of the isocline at best, at t = {t:.2} s",
            100.0 * d / r
        ),
        _ => "the formation's centre never had a distance to the isocline (is the level in the field's range?)".into(),
    };
    let contact = format!(
        "contact is {:.4} (5 % of r_P) while keeping the polygon",
        0.05 * r
    );
    // Still closing in over the last tenth of the run?
    let n = rows.len();
    if rows.is_empty() {
        return format!("{closest}; {contact}");
    }
    let why = match (rows.last(), n.checked_sub(n / 10 + 1).and_then(|k| rows.get(k))) {
        (Some(last), _) if last.phase != Phase::Keeping as u32 => format!(
            "the polygon was not formed at the end (phase {})",
            Phase::from_u32(last.phase).map(|p| p.as_str()).unwrap_or("unknown")
        ),
        (Some(last), Some(earlier))
            if last.distance.is_finite()
                && earlier.distance.is_finite()
                && last.distance < earlier.distance - 0.01 * r =>
        {
            format!(
                "it was still closing in at the end ({:.4} → {:.4} over the last {:.1} s): a longer --duration may reach it",
                earlier.distance,
                last.distance,
                last.t - earlier.t
            )
        }
        _ => match sc.tracking.control {
            fleet_common::scenario::ControlForm::Paper => "it stopped closing in: with tracking.control = \"paper\" the level climb's speed depends on the field's units (β3); try tracking.control = \"unit-free\"".into(),
            fleet_common::scenario::ControlForm::UnitFree => "it stopped closing in: check that the level is in the field's range near the start, and the climb gains (tracking.climb_gain, tracking.climb_speed_max)".into(),
        },
    };
    format!("{closest}; {contact}; {why}")
}

/// `plot.svg`, `plot.png` and `tracking.svg` in the run directory.
fn write_plots(plan: &Plan, faults: &[Fault], s: &Summary) -> Result<(), RunError> {
    let vehicles = match faults
        .iter()
        .any(|f| matches!(f.target, Target::Vehicle(_)))
    {
        true => RunDir::new(&plan.out).read_vehicles()?,
        false => Vec::new(),
    };
    let truth = TrueIsocline::extract(&plan.terrain, plan.sc.level);
    let marks: Vec<crate::plot::FaultMark> = faults
        .iter()
        .map(|f| crate::plot::FaultMark {
            label: format!(
                "{} {}",
                f.target.label(),
                match f.kind {
                    FaultKind::Kill => "killed",
                    FaultKind::Restart => "restarted",
                    FaultKind::Cut => "cut off",
                    FaultKind::Reconnect => "reconnected",
                    FaultKind::Hung => "hung",
                    FaultKind::Died => "died",
                }
            ),
            t: f.at_s,
            at: match f.target {
                Target::Vehicle(id) => report::vehicle_position(&vehicles, id, f.at_s),
                _ => None,
            },
        })
        .collect();
    let title = format!(
        "{} — strategy {}, {} mode",
        plan.sc.name,
        plan.sc.tracking.strategy.as_str(),
        s.mode
    );
    crate::plot::write_plots(&plan.out, &plan.terrain, &truth, &title, &marks)
        .map_err(RunError::from)
}
