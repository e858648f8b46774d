//! A chaos campaign in the spirit of Jepsen: many runs, each with a random
//! schedule of kill (SIGKILL, or `--kill`), stop (SIGSTOP) and continue (SIGCONT) of
//! random vehicles and of the coordinator at random ticks, under the
//! restart policies `never` and `on-failure` (the policy restarts what
//! dies or hangs), in lockstep and in realtime. Every run must end within
//! its deadline, with a status and a fault list true to its schedule, and
//! leave nothing behind; a lockstep run without hangs (restarts by the
//! policy included) must equal its replay, tick for tick.
//!
//! The campaign is seeded: `CHAOS_SEED` (default below) and `CHAOS_RUNS`
//! (runs per mode, default 12: the suite's size; the bigger campaigns are
//! in docs/testing.md) choose it; every schedule is printed with
//! its run's seed, so a failure can be run again alone with
//! `CHAOS_SEED=<seed> CHAOS_RUNS=1`.

use fleet_common::rng::Rng;
use fleet_common::rundir::{RunStatus, Summary};
use fleet_tests::harness::{
    args, assert_nothing_left, fleet_pids, gone_within, pids_of, run_launcher, sibling_exe, signal,
    wait_exit, wait_for_tick, Launch,
};
use std::path::Path;
use std::time::{Duration, Instant};

const DEFAULT_SEED: u64 = 0x00c4_a05e;
const VEHICLES: usize = 5;
/// The watchdog's timeout in the campaign: a stop shorter than
/// [`SHORT_STOP_MAX`] is never a hang, one of [`LONG_STOP`] always is.
const HANG_TIMEOUT_S: f64 = 1.0;
const SHORT_STOP_MAX: Duration = Duration::from_millis(400);
const LONG_STOP: Duration = Duration::from_millis(1800);
/// The realtime runs' speed-up.
const SPEED: f64 = 6.0;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Who {
    Vehicle(usize),
    Coordinator,
}

impl Who {
    fn label(&self) -> String {
        match self {
            Who::Vehicle(i) => format!("vehicle-{i}"),
            Who::Coordinator => "coordinator".into(),
        }
    }

    fn pids(&self, fleet: &str) -> Vec<i32> {
        match self {
            Who::Vehicle(i) => pids_of(fleet, "vehicle", Some(*i)),
            Who::Coordinator => pids_of(fleet, "coordinator", None),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Act {
    /// SIGKILL from outside, at a tick the wall clock chooses.
    Kill,
    /// `--kill P@T`: scheduled, lands exactly on its tick.
    PlannedKill,
    /// Stopped for this long, then continued.
    Stop(Duration),
}

#[derive(Debug, Clone, Copy)]
struct Op {
    tick: u64,
    who: Who,
    act: Act,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Lockstep,
    Realtime,
}

/// One run's plan, drawn from its seed.
#[derive(Debug)]
struct Schedule {
    seed: u64,
    mode: Mode,
    /// The run's length.
    ticks: u64,
    on_failure: bool,
    ops: Vec<Op>,
}

/// Wall time a lockstep run's tick loop should last: its second half
/// must outlast what the launcher does on the wall clock after a fault
/// (the hang timeout, restart backoffs of up to 800 ms, a vehicle's
/// start-up), as the ops fall in its first half.
const LOCKSTEP_WALL_S: f64 = 2.3;

impl Mode {
    /// The run's length on this host: realtime 16 s at 6× (under 3 s of
    /// wall time); lockstep at least 60 s of fig5a (first contact at
    /// 12.8 s), and as many ticks as this host runs in
    /// [`LOCKSTEP_WALL_S`]: on a fast host 6 000 lockstep ticks are over
    /// in a fraction of a second, before a restarted vehicle is back or
    /// a hang is detected. `CHAOS_TICKS` sets it (to replay a run seen
    /// elsewhere).
    fn ticks(&self) -> u64 {
        static LOCKSTEP: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
        match self {
            Mode::Lockstep => *LOCKSTEP.get_or_init(|| {
                if let Some(t) = std::env::var("CHAOS_TICKS")
                    .ok()
                    .and_then(|s| s.parse().ok())
                {
                    return t;
                }
                let rate = lockstep_rate();
                let t =
                    ((rate * LOCKSTEP_WALL_S / 100.0).ceil() as u64 * 100).clamp(6_000, 200_000);
                println!("chaos: lockstep runs {rate:.0} ticks/s here: {t} ticks a run");
                t
            }),
            Mode::Realtime => 1_600,
        }
    }
}

/// This host's lockstep tick rate for the campaign's fleet (a 2 000-tick
/// run without faults).
fn lockstep_rate() -> f64 {
    let f = Launch::new("chaos-rate")
        .scenario("paper-fig5a")
        .mode("lockstep")
        .args(&["--duration", "20"])
        .deadline(Duration::from_secs(120))
        .run();
    assert!(f.status.success(), "{}\n{}", f.status, f.stderr);
    f.summary().ticks_per_s.expect("a lockstep run's rate")
}

fn draw(seed: u64, mode: Mode) -> Schedule {
    let mut r = Rng::new(seed, 0xc4a0);
    let on_failure = r.uniform() < 0.5;
    let n_ops = 1 + (r.uniform() * 4.0) as usize;
    let ticks = mode.ticks();
    let mut ops: Vec<Op> = (0..n_ops)
        .map(|_| {
            // Events in the first half of the run (after start-up), so
            // that a restart is back before the end.
            let tick = (r.range(0.05, 0.5) * ticks as f64) as u64;
            let who = if r.uniform() < 0.2 {
                Who::Coordinator
            } else {
                Who::Vehicle((r.uniform() * VEHICLES as f64) as usize % VEHICLES)
            };
            let u = r.uniform();
            let act = if u < 0.15 && matches!(who, Who::Vehicle(_)) {
                Act::PlannedKill
            } else if u < 0.35 {
                Act::Kill
            } else if u < 0.75 {
                Act::Stop(Duration::from_secs_f64(
                    r.range(0.05, SHORT_STOP_MAX.as_secs_f64()),
                ))
            } else {
                Act::Stop(LONG_STOP)
            };
            Op { tick, who, act }
        })
        .collect();
    ops.sort_by_key(|o| o.tick);
    Schedule {
        seed,
        mode,
        ticks,
        on_failure,
        ops,
    }
}

/// What the test did to each target, to check the run's account against.
#[derive(Debug, Default)]
struct Done {
    /// (target, fault kind the launcher must record).
    expected_faults: Vec<(String, &'static str)>,
    /// Vehicles the run must end without.
    lost: Vec<usize>,
    /// Any long stop (a hang).
    hung: bool,
    /// Vehicles killed by the launcher's schedule.
    lost_planned: Vec<String>,
    /// Targets whose restart the run's end may have overtaken.
    unsure: Vec<String>,
    /// Vehicles killed by the launcher's schedule under `on-failure`, which
    /// restarts each at once if it was running.
    planned_restarts: Vec<String>,
    /// Targets killed as the run ended (the world gone by the time the
    /// victim was): the launcher may or may not have seen the death.
    overtaken: Vec<String>,
}

/// Waits until the fleet has reached `tick` (by the coordinator's status);
/// false if the launcher exited first, if there is no coordinator to say
/// so (killed or hung under the policy `never`), or past `until`. The
/// launcher's exit is checked before each observer node is created: an
/// observer created in a fleet's domain after the fleet ended would
/// itself leave the domain's files behind.
fn reach(
    child: &mut std::process::Child,
    fleet: &str,
    tick: u64,
    until: Instant,
    coordinator_restarts: bool,
) -> bool {
    while Instant::now() < until {
        if child.try_wait().ok().flatten().is_some() {
            return false;
        }
        if !coordinator_restarts && pids_of(fleet, "coordinator", None).is_empty() {
            return false;
        }
        if wait_for_tick(fleet, tick, Duration::from_millis(200)) {
            return true;
        }
    }
    false
}

/// How many times `who`'s log in the run directory `out` says it is up
/// (once per process started under its name).
fn ups(out: &Path, who: &Who) -> usize {
    let (log, line) = match who {
        Who::Coordinator => ("coordinator.log".to_string(), "coordinator up"),
        Who::Vehicle(i) => (format!("vehicle-{i}.log"), "vehicle up"),
    };
    std::fs::read_to_string(out.join(log)).map_or(0, |t| t.matches(line).count())
}

/// Runs `s`, applying its schedule; checks everything; returns the summary.
fn run(s: &Schedule, k: usize) -> Summary {
    let tag = format!("chaos-{:?}{k}", s.mode).to_lowercase();
    let dur = (s.ticks as f64 * 0.01).to_string();
    let hang = HANG_TIMEOUT_S.to_string();
    let mut launch = Launch::new(&tag).scenario("paper-fig5a").args(&[
        "--duration",
        &dur,
        "--hang-timeout",
        &hang,
        "--restart-policy",
        if s.on_failure {
            "on-failure:10/60"
        } else {
            "never"
        },
    ]);
    launch = match s.mode {
        Mode::Lockstep => launch.mode("lockstep").args(&["--record"]),
        Mode::Realtime => launch
            .mode("realtime")
            .args(&["--speed", &SPEED.to_string()]),
    };
    for op in s.ops.iter().filter(|o| o.act == Act::PlannedKill) {
        let Who::Vehicle(i) = op.who else {
            unreachable!("planned kills are drawn for vehicles")
        };
        launch = launch.args(&["--kill", &format!("{i}@{}", op.tick as f64 * 0.01)]);
    }
    let started = Instant::now();
    let deadline = Duration::from_secs(90);
    let (mut child, ran) = launch.deadline(Duration::from_secs(60)).start_until_tick(1);
    let (fleet, out) = (&ran.fleet, &ran.out);
    let first_tick = Instant::now();
    let until = started + deadline;
    let mut done = Done::default();
    // Scheduled kills are the launcher's, each at its tick (recorded even
    // when the vehicle was already gone). `never` leaves them dead;
    // `on-failure` restarts each at once, within the kill's hold: a
    // restart the campaign does not wait for (a vehicle gone already has
    // none, and another op may kill it again).
    for op in s.ops.iter().filter(|o| o.act == Act::PlannedKill) {
        let name = op.who.label();
        done.expected_faults.push((name.clone(), "kill"));
        match s.on_failure {
            true => done.planned_restarts.push(name),
            false => done.lost_planned.push(name),
        }
    }
    let mut dead: Vec<String> = Vec::new();
    for op in &s.ops {
        if !reach(&mut child, fleet, op.tick, until, s.on_failure) {
            break; // the run is over (or stuck: the deadline below says which)
        }
        if s.mode == Mode::Realtime {
            // Realtime runs on during a stop: the ops a long stop delayed
            // may come too close to the end for the launcher to act on
            // them (a kill after the world's end is no fault of the run, a
            // hang needs the timeout). The run's tick now, from the wall
            // clock since tick 1.
            let now = 1.0 + first_tick.elapsed().as_secs_f64() * SPEED / 0.01;
            let left_s = (s.ticks as f64 - now) * 0.01 / SPEED;
            if left_s < HANG_TIMEOUT_S + 1.2 {
                break;
            }
        }
        if op.act == Act::PlannedKill {
            continue; // the launcher's
        }
        let name = op.who.label();
        let pids = op.who.pids(fleet);
        let [pid] = pids[..] else {
            continue; // gone and not back (yet): nothing to do to it
        };
        let ups_before = ups(out, &op.who);
        match op.act {
            Act::Kill => {
                signal(pid, libc::SIGKILL);
                // A lockstep run's last thousand ticks can take a few
                // milliseconds: a kill that lands as the world ends is no
                // fault of the run, and the launcher may stop supervising
                // before it sees it. Sure only if the world outlived the
                // victim (reaped by the launcher).
                let _ = gone_within(pid, Duration::from_secs(5));
                if pids_of(fleet, "world", None).is_empty() {
                    done.overtaken.push(name);
                } else {
                    done.expected_faults.push((name.clone(), "died"));
                    dead.push(name);
                }
            }
            Act::PlannedKill => unreachable!("done by the launcher, above"),
            Act::Stop(d) => {
                signal(pid, libc::SIGSTOP);
                std::thread::sleep(d); // sync-ok: the length of the stop is the stimulus
                signal(pid, libc::SIGCONT);
                if d >= LONG_STOP {
                    done.hung = true;
                    done.expected_faults.push((name.clone(), "hung"));
                    dead.push(name);
                }
            }
        }
        if s.on_failure {
            // The policy restarts it; wait until it is back, so the next
            // op finds it (the launcher's backoff is 100-800 ms here).
            if let Some(n) = dead.pop() {
                let back = Instant::now();
                let mut seen = false;
                while back.elapsed() < Duration::from_secs(10) {
                    // A successor, not the victim still being torn down
                    // (a SIGKILLed process is listed for a moment after),
                    // and past its start-up: its log says it is up, after
                    // its first heartbeat. A long stop before that fell in
                    // the launcher's start-up grace and was no hang.
                    if matches!(op.who.pids(fleet)[..], [p] if p != pid)
                        && ups(out, &op.who) > ups_before
                    {
                        seen = true;
                        break;
                    }
                    if child.try_wait().ok().flatten().is_some() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(10)); // sync-ok: polling for the restarted process, bounded
                }
                if seen {
                    done.expected_faults.push((n, "restart"));
                } else {
                    done.unsure.push(n);
                }
            }
        }
    }
    let st = wait_exit(child, deadline.saturating_sub(started.elapsed()));
    let wall = started.elapsed();
    for n in dead.iter().chain(&done.lost_planned) {
        if let Some(i) = n.strip_prefix("vehicle-") {
            done.lost.push(i.parse().unwrap());
        }
    }
    done.lost.sort();
    done.lost.dedup();
    let sum = ran.summary();
    let ctx = || format!("run {k} {s:?}: done {done:?}, faults {:?}", sum.faults);
    // Fewer than three vehicles cannot keep a polygon: the run says so.
    let left = VEHICLES - done.lost.len();
    // A coordinator lost for good (killed or hung under `never`).
    let no_coordinator = dead.iter().any(|n| n == "coordinator");
    // A run whose faults kept it from the isocline says so (exit 3); one
    // that lost its coordinator after contact is degraded (exit 4).
    let status = if sum.tracking.first_contact_s.is_none() && (left >= 3 || no_coordinator) {
        RunStatus::NoContact
    } else if no_coordinator {
        RunStatus::Degraded
    } else if left < 3 {
        RunStatus::Holding
    } else {
        RunStatus::Completed
    };
    let ended = RunStatus::parse(&sum.status);
    assert!(
        matches!(
            ended,
            Some(
                RunStatus::Completed
                    | RunStatus::Holding
                    | RunStatus::NoContact
                    | RunStatus::Degraded
            )
        ),
        "{}",
        ctx()
    );
    assert_eq!(
        st.code(),
        ended.map(RunStatus::exit_code),
        "run {k} {s:?}: the launcher exited {st} for status {}",
        sum.status
    );
    if done.unsure.is_empty() && done.overtaken.is_empty() {
        assert_eq!(sum.status, status.as_str(), "{}", ctx());
    }
    assert_eq!(sum.ticks, s.ticks, "{}", ctx());
    // A restart the run's end overtook may or may not have happened.
    let unsure_vehicles = done
        .unsure
        .iter()
        .chain(&done.overtaken)
        .chain(&done.planned_restarts)
        .filter(|n| n.starts_with("vehicle-"))
        .count();
    // A restarted vehicle rejoins a lockstep fleet at the first tick it
    // reports on after its restart; a fresh process on a busy machine can
    // take longer than the rest of a short run (a few thousand ticks are a
    // fraction of a second). Such a restart has no detection; the campaign
    // checks that restarts do rejoin.
    let not_back = sum
        .faults
        .iter()
        .filter(|f| {
            f.kind == "restart" && f.target.starts_with("vehicle-") && f.detected_s.is_none()
        })
        .count();
    let active = sum.vehicles.final_active;
    let most = VEHICLES - done.lost.len();
    assert!(
        (most.saturating_sub(unsure_vehicles + not_back)..=most).contains(&active),
        "final_active {active}: {}",
        ctx()
    );
    let mut recorded: Vec<(String, &str)> = sum
        .faults
        .iter()
        .map(|f| (f.target.clone(), f.kind.as_str()))
        .collect();
    // A fault of `n` of this kind beyond those the campaign expects of it
    // is dropped once: one the run's end may or may not have let happen.
    let drop_one_extra = |recorded: &mut Vec<(String, &str)>, n: &str, kind: &str| {
        let count = |v: &[(String, &str)]| v.iter().filter(|(t, k)| t == n && *k == kind).count();
        if count(recorded) > count(&done.expected_faults) {
            if let Some(k) = recorded.iter().rposition(|(t, k)| t == n && *k == kind) {
                recorded.remove(k);
            }
        }
    };
    // At most one restart per overtaken one may be there, beyond the
    // restarts the campaign saw come back.
    for n in done.unsure.iter().chain(&done.planned_restarts) {
        drop_one_extra(&mut recorded, n, "restart");
    }
    // A kill as the run ended: its death may be there, and after it at
    // most a restart.
    for n in &done.overtaken {
        drop_one_extra(&mut recorded, n, "died");
        drop_one_extra(&mut recorded, n, "restart");
    }
    let mut expected = done.expected_faults.clone();
    recorded.sort();
    expected.sort();
    assert_eq!(recorded, expected, "{}", ctx());
    assert!(fleet_pids(fleet).is_empty(), "{}", ctx());
    assert_nothing_left(fleet);
    // A lockstep run without hangs equals its replay, outside kills, short
    // stops and the policy's restarts included. (A vehicle restarted at a
    // wall-clock moment can report at a tick the coordinator has decided
    // but the world has not left: the recording then holds a report the
    // coordinator never used, and the status's `inputs` tells the replay
    // to leave it out.)
    if s.mode == Mode::Lockstep && !done.hung {
        let r = run_launcher(
            &sibling_exe("coordinator"),
            &args(&["--replay", out.join("bus.rec").to_str().unwrap()]),
            Duration::from_secs(120),
        );
        assert!(
            r.status.success() && r.stdout.contains("replay matched on every tick"),
            "run {k} {s:?}: the replay differs: {}{}",
            r.stdout,
            r.stderr
        );
    }
    println!(
        "chaos run {k}: seed {:#x} {:?} policy {} ops {} in {:.1} s: ok",
        s.seed,
        s.mode,
        if s.on_failure { "on-failure" } else { "never" },
        s.ops.len(),
        wall.as_secs_f64()
    );
    sum
}

/// The campaigns run one at a time: each run's timing is its schedule.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn campaign(mode: Mode) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // Realtime runs are checked against the wall clock: no other realtime
    // fleet beside them (taken after the campaigns' own lock, so that a
    // realtime campaign waiting for the lockstep one holds up nobody).
    let _turn = matches!(mode, Mode::Realtime).then(fleet_tests::harness::wall_clock_turn);
    let seed = std::env::var("CHAOS_SEED")
        .ok()
        .and_then(|s| {
            let s = s.trim_start_matches("0x");
            u64::from_str_radix(s, 16).ok()
        })
        .unwrap_or(DEFAULT_SEED);
    let runs: usize = std::env::var("CHAOS_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12);
    println!("chaos campaign: seed {seed:#x}, {runs} runs in {mode:?}");
    let mut master = Rng::new(seed, mode as u64);
    // Vehicle restarts in the campaign, and of them those back in the fleet.
    let mut restarts = (0usize, 0usize);
    for k in 0..runs {
        // The first run of a campaign has the campaign's own seed, so a
        // printed run seed replays alone with CHAOS_RUNS=1.
        let run_seed = if k == 0 { seed } else { master.next_u64() };
        let s = draw(run_seed, mode);
        println!(
            "chaos run {k}: seed {run_seed:#x}, {} ops: {:?}",
            s.ops.len(),
            s.ops
        );
        let sum = run(&s, k);
        for f in sum
            .faults
            .iter()
            .filter(|f| f.kind == "restart" && f.target.starts_with("vehicle-"))
        {
            restarts.0 += 1;
            restarts.1 += usize::from(f.detected_s.is_some());
        }
    }
    println!(
        "chaos campaign: {} vehicle restarts, {} back in the fleet before the run's end",
        restarts.0, restarts.1
    );
    assert!(
        restarts.0 == 0 || restarts.1 > 0,
        "no restarted vehicle ever rejoined the fleet ({} restarts)",
        restarts.0
    );
}

#[test]
fn chaos_campaign_lockstep() {
    campaign(Mode::Lockstep);
}

#[test]
fn chaos_campaign_realtime() {
    campaign(Mode::Realtime);
}
