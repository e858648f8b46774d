//! The lockstep fleet's message pattern with no work in it: a "world" (the
//! bench process), N "vehicles" and a "coordinator" (each its own process,
//! the launcher binary's hidden `bench-skeleton` command) exchange one
//! 8-byte message per hop exactly as the fleet does: truth → vehicles →
//! reports → coordinator → setpoint → vehicles → commands → world, every
//! hop a send + notify and the fleet's own lockstep wait (looking for the
//! sample for up to [`LOCKSTEP_SPIN`], then asleep on the listener) + drain.
//! Its tick rate is the ceiling of any lockstep fleet built on these four
//! hops on the same host.
//!
//! With a `step` the coordinator peer also keeps its CPU busy for that long
//! per tick before it sends the setpoint, where the fleet's coordinator
//! runs its step (reconstruction, trace, strategy): given the step's
//! measured cost, that rate is the ceiling of a fleet whose only work is
//! the step, which no change outside the step can pass.

use fleet_bus::ipc::{self, Fleet, FleetNode, Pub, ServiceSpec, Sub};
use fleet_bus::process::LOCKSTEP_SPIN;
use std::time::{Duration, Instant};

const fn spec(name: &'static str) -> ServiceSpec {
    ServiceSpec {
        name,
        max_publishers: 40,
        max_subscribers: 40,
        buffer: 16,
    }
}
const TRUTH: ServiceSpec = spec("skel-truth");
const REPORT: ServiceSpec = spec("skel-report");
const SETPOINT: ServiceSpec = spec("skel-setpoint");
const COMMAND: ServiceSpec = spec("skel-command");
const STOP: u64 = u64::MAX;
/// A peer that hears nothing for this long gives up.
const SILENCE: Duration = Duration::from_secs(20);

fn pack(tick: u64, id: usize) -> u64 {
    (tick << 8) | id as u64
}

/// Why the empty-fleet floor could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum FloorError {
    #[error("cannot start a peer process: {0}")]
    Spawn(std::io::Error),
    #[error("iceoryx2: {0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
    #[error("{0}")]
    Peer(&'static str),
    #[error("tick {0}: the skeleton peers stopped answering")]
    Stalled(u64),
    #[error("unknown role {0}")]
    UnknownRole(String),
}

fn err(e: impl std::error::Error + Send + Sync + 'static) -> FloorError {
    FloorError::Ipc(Box::new(e))
}

/// Waits on `sub` until `f` says done; false after [`SILENCE`] of nothing
/// or as soon as `stop` (asked whenever a wait times out) says so.
fn wait_until(
    sub: &mut Sub<u64>,
    mut f: impl FnMut(u64) -> bool,
    mut stop: impl FnMut() -> Result<bool, FloorError>,
) -> Result<bool, FloorError> {
    let mut last = Instant::now();
    loop {
        let mut done = false;
        let mut any = false;
        sub.drain(|v, _| {
            any = true;
            done |= f(*v);
        })
        .map_err(err)?;
        if done {
            return Ok(true);
        }
        if any {
            last = Instant::now();
        }
        if last.elapsed() > SILENCE || ipc::termination_requested() {
            return Ok(false);
        }
        if !sub
            .wait_spinning(LOCKSTEP_SPIN, Duration::from_millis(20))
            .map_err(err)?
            && stop()?
        {
            return Ok(false);
        }
    }
}

/// Keeps this CPU busy for `d` (the coordinator peer's stand-in for the
/// coordinator's step).
fn busy_for(d: Duration) {
    if d.is_zero() {
        return; // the plain floor: no clock read in its tick
    }
    let start = Instant::now();
    while start.elapsed() < d {
        std::hint::spin_loop();
    }
}

/// One peer process: `vehicle` (with `id`) or `coordinator` (of `n`, busy
/// for `step` per tick before its setpoint).
pub fn peer(fleet_name: &str, role: &str, id: usize, n: usize, step: Duration) -> i32 {
    let run = || -> Result<(), FloorError> {
        let fleet = Fleet::new(fleet_name).map_err(err)?;
        let node = fleet.node(&format!("{role}-{id}")).map_err(err)?;
        match role {
            "vehicle" => vehicle(&node, id),
            "coordinator" => coordinator(&node, n, step),
            _ => Err(FloorError::UnknownRole(role.to_string())),
        }
    };
    match run() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench-skeleton {role} {id}: {e}");
            1
        }
    }
}

/// A vehicle of the empty fleet: its truth, then its report, then waits for
/// its setpoint (resending the report if the coordinator connected late),
/// then its command; until the world's stop.
fn vehicle(node: &FleetNode, id: usize) -> Result<(), FloorError> {
    let mut truth: Sub<u64> = node.subscriber(&TRUTH).map_err(err)?;
    let mut setpoint: Sub<u64> = node.subscriber(&SETPOINT).map_err(err)?;
    let mut report: Pub<u64> = node.publisher(&REPORT).map_err(err)?;
    let mut command: Pub<u64> = node.publisher(&COMMAND).map_err(err)?;
    let mut done: Option<u64> = None;
    loop {
        let mut tick = None;
        if !wait_until(
            &mut truth,
            |v| {
                if v == STOP || done.is_none_or(|d| v > d) {
                    tick = Some(v);
                    true
                } else {
                    false
                }
            },
            || Ok(false),
        )? {
            return Err(FloorError::Peer("no truth"));
        }
        let t = tick.expect("set when done");
        if t == STOP {
            return Ok(());
        }
        report.send(&pack(t, id)).map_err(err)?;
        let mut resend = Instant::now();
        let mut got = false;
        while !got {
            setpoint.drain(|v, _| got |= *v == t).map_err(err)?;
            if !got
                && !setpoint
                    .wait_spinning(LOCKSTEP_SPIN, Duration::from_millis(50))
                    .map_err(err)?
            {
                if resend.elapsed() > Duration::from_millis(50) {
                    // The coordinator may have connected late.
                    report.send(&pack(t, id)).map_err(err)?;
                    resend = Instant::now();
                }
                if ipc::termination_requested() {
                    return Ok(());
                }
            }
        }
        command.send(&pack(t, id)).map_err(err)?;
        done = Some(t);
    }
}

/// The coordinator of the empty fleet: once every one of the `n` vehicles
/// reported a tick, busy for `step`, then the tick's setpoint; until the
/// world's stop.
fn coordinator(node: &FleetNode, n: usize, step: Duration) -> Result<(), FloorError> {
    let mut report: Sub<u64> = node.subscriber(&REPORT).map_err(err)?;
    let mut truth: Sub<u64> = node.quiet_subscriber(&TRUTH).map_err(err)?;
    let mut setpoint: Pub<u64> = node.publisher(&SETPOINT).map_err(err)?;
    let mut seen: std::collections::BTreeMap<u64, u64> = Default::default();
    loop {
        let mut stop = false;
        truth.drain(|v, _| stop |= *v == STOP).map_err(err)?;
        if stop {
            return Ok(());
        }
        let mut ready = Vec::new();
        let ok = wait_until(
            &mut report,
            |v| {
                let (t, i) = (v >> 8, (v & 0xFF) as usize);
                let mask = seen.entry(t).or_default();
                let before = *mask;
                *mask |= 1 << i;
                if before != *mask && mask.count_ones() as usize == n {
                    ready.push(t);
                }
                !ready.is_empty()
            },
            || {
                // The world's stop, while every vehicle is idle.
                truth.drain(|v, _| stop |= *v == STOP).map_err(err)?;
                Ok(stop)
            },
        )?;
        for t in ready {
            busy_for(step);
            setpoint.send(&t).map_err(err)?;
            seen = seen.split_off(&(t + 1));
        }
        if !ok {
            truth.drain(|v, _| stop |= *v == STOP).map_err(err)?;
            return if stop {
                Ok(())
            } else {
                Err(FloorError::Peer("no reports"))
            };
        }
    }
}

/// Runs `ticks` lockstep ticks of the empty fleet with `n` vehicles, its
/// coordinator peer busy for `step` per tick (zero: the plain floor), on
/// the fleet `name` (default: one of this process's own); returns ticks
/// per second over ticks 1.. (tick 0 waits for everyone to connect).
pub fn run(name: Option<&str>, n: usize, ticks: u64, step: Duration) -> Result<f64, FloorError> {
    Ok(run_fleet(name, n, ticks, &[None], step)?[0])
}

/// Ticks an empty fleet runs after it moves to another placement before
/// its rate is measured (the moved processes settle on their new CPUs).
const SETTLE_TICKS: u64 = 30;

/// [`run`] with one fleet moved between placements: for each entry of
/// `placements` it puts this thread and every peer on those CPUs (`None`:
/// the CPUs this thread had when called), lets [`SETTLE_TICKS`] pass and
/// measures `ticks` ticks. Returns the rate of each phase, in order.
pub fn run_phases(
    n: usize,
    ticks: u64,
    placements: &[Option<&[usize]>],
) -> Result<Vec<f64>, FloorError> {
    run_fleet(None, n, ticks, placements, Duration::ZERO)
}

/// The longest step the coordinator peer takes (a longer one is a mistake,
/// and would trip the peers' silence); the world refuses one, and only
/// the world starts the peers.
const MAX_STEP: Duration = Duration::from_secs(1);

/// Puts this thread and every peer on `cpus`. Onto more than one CPU they
/// are first dealt out one CPU each in turn, then let free on all of
/// them: the scheduler keeps a process where it is, and a fleet widened
/// from one core would otherwise stay stacked there until the load
/// balancer spreads it, tens of milliseconds on a busy 2-core VM (a
/// 300-tick measurement "unpinned" then measured one core again). A fleet
/// the launcher starts is spread as its processes start, so this measures
/// what the fleet will get.
fn move_fleet(peers: &[std::process::Child], cpus: &[usize]) -> std::io::Result<()> {
    let ids = std::iter::once(0).chain(peers.iter().map(std::process::Child::id));
    if cpus.len() > 1 {
        for (k, id) in ids.clone().enumerate() {
            crate::placement::set_affinity_of(id, &cpus[k % cpus.len()..][..1])?;
        }
    }
    for id in ids {
        crate::placement::set_affinity_of(id, cpus)?;
    }
    Ok(())
}

/// [`run_phases`] with the coordinator peer busy for `step` per tick.
fn run_fleet(
    name: Option<&str>,
    n: usize,
    ticks: u64,
    placements: &[Option<&[usize]>],
    step: Duration,
) -> Result<Vec<f64>, FloorError> {
    if !(1..=fleet_common::scenario::MAX_VEHICLES).contains(&n) || ticks < 2 {
        return Err(FloorError::Peer(
            "the floor needs 1 to 64 vehicles and at least 2 ticks",
        ));
    }
    if step > MAX_STEP {
        return Err(FloorError::Peer("the floor's step is at most 1 s"));
    }
    let fleet_name = name.map_or_else(
        || format!("bench-skel-{}", std::process::id()),
        str::to_string,
    );
    let fleet = Fleet::new(&fleet_name).map_err(err)?;
    let mut floor = Floor::start(&fleet, &fleet_name, n, step)?;
    let result = floor.phases(ticks, placements);
    floor.stop();
    fleet.cleanup_dead_nodes();
    fleet.remove_domain_if_unused();
    result
}

/// The world's side of an empty fleet: its truth out, every vehicle's
/// command back, and the peer processes.
struct Floor {
    n: usize,
    truth: Pub<u64>,
    command: Sub<u64>,
    peers: Vec<std::process::Child>,
    /// The CPUs this thread had when called.
    home: Vec<usize>,
    // Dropped last: the ports before their node.
    _node: FleetNode,
}

impl Floor {
    /// The world's node and ports, and the coordinator and `n` vehicle
    /// peers (this executable's `bench-skeleton`).
    fn start(
        fleet: &Fleet,
        fleet_name: &str,
        n: usize,
        step: Duration,
    ) -> Result<Floor, FloorError> {
        let node = fleet.node("world").map_err(err)?;
        let truth: Pub<u64> = node.publisher(&TRUTH).map_err(err)?;
        let command: Sub<u64> = node.subscriber(&COMMAND).map_err(err)?;
        let exe = std::env::current_exe().map_err(FloorError::Spawn)?;
        let spawn = |role: &str, id: usize| {
            std::process::Command::new(&exe)
                .args(["bench-skeleton", "--fleet", fleet_name, "--role", role])
                .args(["--id", &id.to_string(), "--n", &n.to_string()])
                .args(["--step-ns", &step.as_nanos().to_string()])
                .spawn()
                .map_err(FloorError::Spawn)
        };
        let mut peers = vec![spawn("coordinator", 0)?];
        for i in 0..n {
            peers.push(spawn("vehicle", i)?);
        }
        Ok(Floor {
            n,
            truth,
            command,
            peers,
            home: crate::placement::allowed_cpus(),
            _node: node,
        })
    }

    /// Each placement in turn: the fleet moved there, settled, and `ticks`
    /// ticks timed. Each phase's clock starts after tick 0 (everyone
    /// connecting) or after the settling ticks that follow a move.
    fn phases(
        &mut self,
        ticks: u64,
        placements: &[Option<&[usize]>],
    ) -> Result<Vec<f64>, FloorError> {
        let mut rates = Vec::with_capacity(placements.len());
        let mut start = Instant::now();
        let mut t = 0u64;
        for (p, cpus) in placements.iter().enumerate() {
            if p > 0 || cpus.is_some() {
                move_fleet(&self.peers, cpus.unwrap_or(&self.home)).map_err(FloorError::Spawn)?;
            }
            let settle = if p == 0 { 1 } else { SETTLE_TICKS };
            for k in 0..settle + ticks {
                if k == settle {
                    start = Instant::now();
                }
                self.tick(t)?;
                t += 1;
            }
            rates.push(ticks as f64 / start.elapsed().as_secs_f64());
        }
        Ok(rates)
    }

    /// One tick: the truth out, every vehicle's command back.
    fn tick(&mut self, t: u64) -> Result<(), FloorError> {
        let n = self.n;
        self.truth.send(&t).map_err(err)?;
        let mut mask = 0u64;
        let begun = Instant::now();
        while mask.count_ones() as usize != n {
            self.command
                .drain(|v, _| {
                    if v >> 8 == t {
                        mask |= 1 << (v & 0xFF);
                    }
                })
                .map_err(err)?;
            if mask.count_ones() as usize == n {
                break;
            }
            if !self
                .command
                .wait_spinning(LOCKSTEP_SPIN, Duration::from_millis(20))
                .map_err(err)?
            {
                // A peer that is gone will never answer.
                if self
                    .peers
                    .iter_mut()
                    .any(|p| p.try_wait().ok().flatten().is_some())
                {
                    return Err(FloorError::Peer("a peer exited"));
                }
                // Peers still connecting (tick 0): say it again.
                self.truth.send(&t).map_err(err)?;
            }
            if begun.elapsed() > SILENCE {
                return Err(FloorError::Stalled(t));
            }
        }
        Ok(())
    }

    /// This thread back home, every peer stopped (killed after 5 s), and
    /// the world's ports and node dropped (before the fleet's clean-up).
    fn stop(mut self) {
        let _ = crate::placement::set_affinity_of(0, &self.home);
        let _ = self.truth.send(&STOP);
        for mut p in std::mem::take(&mut self.peers) {
            let deadline = Instant::now() + Duration::from_secs(5);
            loop {
                match p.try_wait() {
                    Ok(Some(_)) => break,
                    _ if Instant::now() > deadline => {
                        let _ = p.kill();
                        let _ = p.wait();
                        break;
                    }
                    _ => {
                        let _ = self.truth.send(&STOP);
                        std::thread::sleep(Duration::from_millis(10));
                    }
                }
            }
        }
    }
}
