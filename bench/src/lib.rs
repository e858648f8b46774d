//! `launch.sh bench [--quick]`: throughput of the reference loop and of the
//! lockstep fleet over IPC for N = 3, 5, 8, 16, 32, realtime latency and
//! CPU, peak memory, and the raw iceoryx2 round trip between two processes
//! (the floor of the fleet's per-hop cost). One JSON object per line:
//! `{"measure": NAME, "vehicles": N, "value": X, "unit": U}`.

pub mod targets;

use fleet_bus::ipc::{self, Fleet, ServiceSpec};
use fleet_common::rundir::{Latency, RunDir, RunDirError, Summary};
use fleet_common::scenario::Scenario;
use fleet_launcher::options::{RunArgs, UsageError};
use fleet_launcher::placement::{with_cpus, Cpus};
use fleet_launcher::{execute, plan, Outcome, RunError};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Why a benchmark could not measure.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{0}")]
    Plan(#[from] UsageError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    #[error("interrupted")]
    Interrupted,
    #[error("{}: {source}", path.display())]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start a peer process: {0}")]
    Spawn(std::io::Error),
    #[error("iceoryx2: {0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
    #[error("{0}")]
    Peer(&'static str),
    #[error("the live bridge: {0}")]
    Bridge(String),
    #[error("tick {0}: the skeleton peers stopped answering")]
    Stalled(u64),
    #[error("unknown role {0}")]
    UnknownRole(String),
    #[error(transparent)]
    Floor(#[from] fleet_launcher::placement::floor::FloorError),
}

impl BenchError {
    /// An IPC failure.
    pub fn ipc(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        BenchError::Ipc(Box::new(e))
    }
}

const PING: ServiceSpec = ServiceSpec {
    name: "bench-ping",
    max_publishers: 2,
    max_subscribers: 2,
    buffer: 4,
};
const PONG: ServiceSpec = ServiceSpec {
    name: "bench-pong",
    max_publishers: 2,
    max_subscribers: 2,
    buffer: 4,
};
/// Sent as a ping: the echo peer stops.
const STOP: u64 = u64::MAX;

fn line(measure: &str, vehicles: Option<usize>, value: f64, unit: &str) {
    crate::targets::keep(measure, vehicles, None, value);
    println!(
        "{}",
        json!({"measure": measure, "vehicles": vehicles, "value": value, "unit": unit})
    );
}

/// A figure measured at one placement (`unpinned`, `one-core`, `auto`).
fn line_at(measure: &str, vehicles: usize, placement: &str, value: f64, unit: &str) {
    crate::targets::keep(measure, Some(vehicles), Some(placement), value);
    println!(
        "{}",
        json!({"measure": measure, "vehicles": vehicles, "placement": placement,
               "value": value, "unit": unit})
    );
}

/// The placements the bench compares: the name, `--cpus` and the CPUs it
/// resolves to in lockstep.
fn placements() -> Vec<(&'static str, Cpus)> {
    let first = fleet_launcher::placement::allowed_cpus()
        .first()
        .copied()
        .unwrap_or(0);
    vec![
        ("unpinned", Cpus::All),
        ("one-core", Cpus::List(vec![first])),
        ("auto", Cpus::Auto),
    ]
}

/// The empty-fleet floor of `n` vehicles at the placement the lockstep
/// run `s` used (the bench process plays the world, so it moves too).
fn floor_at(n: usize, s: &Summary, ticks: u64) -> Result<f64, BenchError> {
    floor_with_step_at(n, s, ticks, Duration::ZERO)
}

/// [`floor_at`] with the skeleton's coordinator busy for `step` per tick:
/// the ceiling of a fleet whose only work is its coordinator's step.
fn floor_with_step_at(
    n: usize,
    s: &Summary,
    ticks: u64,
    step: Duration,
) -> Result<f64, BenchError> {
    let pin = s.placement.as_ref().and_then(|p| p.cpus.clone());
    Ok(with_cpus(pin.as_deref(), || {
        fleet_launcher::placement::floor::run(None, n, ticks, step)
    })
    .map_err(BenchError::Spawn)??)
}

/// Runs per placement in [`lockstep_placements`], each with its floor.
const PLACEMENT_PAIRS: usize = 3;

/// Lockstep at each placement for N = 5 and 32: ticks/s, the floor at the
/// same placement, their ratio (the median of [`PLACEMENT_PAIRS`] pairs,
/// with the least and greatest), wake-ups per tick (every process
/// together, and the world's and coordinator's own), and the floor with
/// the coordinator's step in it.
fn lockstep_placements(dir: &Path, duration: f64, quick: bool) -> Result<(), BenchError> {
    let mut n5 = std::collections::BTreeMap::new();
    for n in [5usize, 32] {
        let sc = lockstep_scenario(n, duration);
        let step = coordinator_step(&sc)?;
        line(
            "coordinator_step_us",
            Some(n),
            step.as_secs_f64() * 1e6,
            "us",
        );
        let floor_ticks = floor_ticks(&sc);
        for (name, cpus) in placements() {
            // Each run followed by its floor, three times: the pair with
            // the median ratio (one pair's ratio swings by a fifth here).
            let mut pairs = Vec::new();
            for round in 0..PLACEMENT_PAIRS {
                let tag = format!("place-{name}-{n}-{round}");
                let s = run_one(dir, &tag, &sc, "lockstep", |a| a.cpus = cpus.as_str())?;
                let floor = floor_at(n, &s, floor_ticks)?;
                pairs.push((rate(&s) / floor, floor, s));
            }
            pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (least, most) = (pairs[0].0, pairs[pairs.len() - 1].0);
            let (_, floor, s) = pairs.swap_remove(pairs.len() / 2);
            let lt = rate(&s);
            line_at("lockstep_ticks_per_s", n, name, lt, "ticks/s");
            line_at("lockstep_floor_ticks_per_s", n, name, floor, "ticks/s");
            line_at("lockstep_over_floor", n, name, lt / floor, "ratio");
            line_at("lockstep_over_floor_min", n, name, least, "ratio");
            line_at("lockstep_over_floor_max", n, name, most, "ratio");
            // The same floor with the coordinator's step in it, each
            // right before a floor alone, three times: how far the step
            // by itself lets the fleet come (no change to the hops or the
            // other processes' work passes this; only a cheaper step
            // does). The pair with the median ratio.
            let ceiling_ticks =
                (80_000 / n as u64 / if quick { 4 } else { 1 }).clamp(2_000, 20_000);
            let mut ceilings = Vec::new();
            for _ in 0..PLACEMENT_PAIRS {
                let with_step = floor_with_step_at(n, &s, ceiling_ticks, step)?;
                let alone = floor_at(n, &s, ceiling_ticks)?;
                ceilings.push((with_step / alone, with_step));
            }
            ceilings.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (ceiling, with_step) = ceilings[ceilings.len() / 2];
            line_at(
                "lockstep_floor_with_step_ticks_per_s",
                n,
                name,
                with_step,
                "ticks/s",
            );
            line_at("floor_with_step_over_floor", n, name, ceiling, "ratio");
            if let Some(p) = s.placement.as_ref().and_then(|p| p.probe) {
                // What `auto` measured before it chose, and the choice.
                let (one, unpinned) = (p.one_core_floor_ticks_per_s, p.unpinned_floor_ticks_per_s);
                line_at(
                    "auto_probe_one_core_floor_ticks_per_s",
                    n,
                    name,
                    one,
                    "ticks/s",
                );
                line_at(
                    "auto_probe_unpinned_floor_ticks_per_s",
                    n,
                    name,
                    unpinned,
                    "ticks/s",
                );
                let pinned = s.placement.as_ref().is_some_and(|p| p.cpus.is_some());
                line_at(
                    "auto_chose_one_core",
                    n,
                    name,
                    f64::from(u8::from(pinned)),
                    "bool",
                );
            }
            if let Some(ipc) = &s.ipc {
                let w = ipc.wakeups_per_tick.unwrap_or(f64::NAN);
                line_at("wakeups_per_tick", n, name, w, "wake-ups (all processes)");
                for p in ["world", "coordinator", "vehicle-0"] {
                    if let Some(w) = ipc.processes.get(p).and_then(|x| x.wakeups_per_tick) {
                        line_at(&format!("wakeups_per_tick_{p}"), n, name, w, "wake-ups");
                    }
                }
            }
            if n == 5 {
                n5.insert(name, lt);
            } else if let Some(l5) = n5.get(name) {
                line_at("lockstep_n32_over_n5", 32, name, lt / l5, "ratio");
                // N = 32 at its step's ceiling over N = 5 as it ran.
                line_at(
                    "lockstep_n32_ceiling_over_n5",
                    32,
                    name,
                    with_step / l5,
                    "ratio",
                );
            }
        }
    }
    Ok(())
}

/// How much of the gap between the fleet and its floor is the trace: N = 5
/// at `auto`, the fleet as it is and with its trace cut to one step
/// (`tracking.trace_max_steps = 1`: no isocline is found, the rest of the
/// coordinator's step and every other process's work stay), each right
/// before a floor at its placement; the median ratio of three rounds each.
fn trace_share(dir: &Path, duration: f64) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let mut cut = sc.clone();
    cut.tracking.trace_max_steps = 1;
    let ticks = floor_ticks(&sc);
    let over_floor = |tag: &str, sc: &Scenario| -> Result<f64, BenchError> {
        let s = run_one(dir, tag, sc, "lockstep", |_| {})?;
        Ok(rate(&s) / floor_at(5, &s, ticks)?)
    };
    let (mut full, mut short) = (Vec::new(), Vec::new());
    for round in 0..3 {
        full.push(over_floor(&format!("trace-full-{round}"), &sc)?);
        short.push(over_floor(&format!("trace-cut-{round}"), &cut)?);
    }
    let median = fleet_common::stats::median;
    line(
        "lockstep_over_floor_with_trace",
        Some(5),
        median(&mut full),
        "ratio",
    );
    line(
        "lockstep_over_floor_trace_cut",
        Some(5),
        median(&mut short),
        "ratio",
    );
    Ok(())
}

/// Realtime ×1, N = 5 at each placement: sensor-to-command latency and
/// the fleet's CPU.
fn realtime_placements(dir: &Path, secs: f64) -> Result<Summary, BenchError> {
    let sc = scenario(5, secs);
    let mut auto = None;
    for (name, cpus) in placements() {
        let s = run_one(dir, &format!("rt-{name}"), &sc, "realtime", |a| {
            a.cpus = cpus.as_str()
        })?;
        let lat = latency(&s);
        let us = |f: fn(&Latency) -> f64| lat.map_or(f64::NAN, f);
        line_at("realtime_latency_p50_us", 5, name, us(|l| l.p50_us), "us");
        line_at("realtime_latency_p99_us", 5, name, us(|l| l.p99_us), "us");
        line_at("realtime_latency_max_us", 5, name, us(|l| l.max_us), "us");
        let cpu = s.ipc.as_ref().and_then(|i| i.cpu_percent_of_one_core);
        line_at(
            "realtime_cpu_percent",
            5,
            name,
            cpu.unwrap_or(f64::NAN),
            "percent of one core",
        );
        if name == "auto" {
            auto = Some(s);
        }
    }
    auto.ok_or(BenchError::Peer("no realtime run at the auto placement"))
}

fn run_one(
    dir: &Path,
    tag: &str,
    sc: &Scenario,
    mode: &str,
    extra: impl FnOnce(&mut RunArgs),
) -> Result<Summary, BenchError> {
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, sc.to_toml()).map_err(|source| BenchError::File {
        path: file.clone(),
        source,
    })?;
    let mut a = RunArgs {
        scenario: Some(file.to_string_lossy().into()),
        out: Some(dir.join(tag)),
        mode: mode.into(),
        speed: 1.0,
        fleet: format!("bench-{}", std::process::id()),
        quiet: true,
        ..Default::default()
    };
    extra(&mut a);
    let mut p = plan(&a)?;
    // `auto` measures for each run here: what it chooses is measured.
    p.probe_reuse_s = 0.0;
    match execute(&a, p) {
        Outcome::Completed(d) => Ok(RunDir::new(d).read_summary()?),
        Outcome::Failed(e) => Err(e.into()),
        Outcome::Interrupted => Err(BenchError::Interrupted),
    }
}

/// The realtime sensor-to-command latency of a run over IPC.
fn latency(s: &Summary) -> Option<&Latency> {
    s.ipc.as_ref()?.sensor_to_command_latency.as_ref()
}

/// [`scenario`] for the throughput runs: `duration` at N = 32, and
/// longer by 32 / N below it, so that every run's tick loop lasts long
/// enough to measure on a fast host too (at 35 000 ticks/s, 60 s of N = 5
/// were over in 0.17 s, and the ratios of such pairs moved by a fifth).
fn lockstep_scenario(n: usize, duration: f64) -> Scenario {
    scenario(n, duration * (32.0 / n as f64).max(1.0))
}

/// The floor's ticks for a fleet run of `sc`: as many as the run's own.
fn floor_ticks(sc: &Scenario) -> u64 {
    sc.ticks().max(1000)
}

fn scenario(n: usize, duration: f64) -> Scenario {
    let mut sc = Scenario::builtin("paper-fig5a").expect("built-in");
    sc.name = format!("bench-n{n}");
    sc.vehicles = n;
    sc.duration = duration;
    // Keep the polygon's sides near the N = 5 size for large N.
    sc.formation.radius = 100.0 * (n as f64 / 5.0).max(1.0);
    sc.start.spread = 2.0 * sc.formation.radius;
    sc
}

/// `run_one` with the live bridge serving the fleet, and with `viewer` a
/// viewer connected to it that subscribes to every channel.
fn run_watched(
    dir: &Path,
    tag: &str,
    sc: &Scenario,
    mode: &str,
    viewer: bool,
) -> Result<Summary, BenchError> {
    let fleet = format!("bench-{}", std::process::id());
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let bridge = fleet_launcher::live::Bridge::start(&fleet, addr, &dir.join(tag))
        .map_err(|e| BenchError::Bridge(e.to_string()))?;
    let view = if viewer {
        let exe = fleet_launcher::procs::bin_dir().join(fleet_launcher::live::BRIDGE_BIN);
        let secs = (sc.duration + 30.0).to_string();
        Some(
            std::process::Command::new(exe)
                .args(["view", "--addr", &bridge.addr, "--seconds", &secs])
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .map_err(|e| BenchError::Bridge(e.to_string()))?,
        )
    } else {
        None
    };
    // The bridge's node is in the fleet's domain until it stops: the run
    // is told it is watched, so it does not count that node as left over.
    let live = bridge.addr.clone();
    let r = run_one(dir, tag, sc, mode, |a| a.live = Some(live));
    // The bridge first: it closes its connections, and the viewer, seeing
    // the server go, ends by itself (killed first, it would leave the
    // bridge to log a connection reset without a closing handshake).
    bridge.stop();
    if let Some(mut v) = view {
        if !fleet_launcher::procs::wait_child(&mut v, Duration::from_secs(3)) {
            fleet_launcher::procs::stop_child(&mut v, Duration::from_secs(1));
        }
    }
    if let Ok(f) = fleet_bus::ipc::Fleet::new(&fleet) {
        f.remove_domain_if_unused();
    }
    r
}

/// Realtime runs the viewer's cost is measured over: alternated pairs, in
/// the order plain-viewed, viewed-plain, … so that a drift of the host's
/// load over the minutes favours neither. Two identical plain runs of this
/// host's realtime fleet differ by up to a sixth in p99; two pairs did not
/// tell a tenth apart from that.
const VIEWER_PAIRS: usize = 6;

/// The live bridge's cost: lockstep N = 5 with and without it, in three
/// alternated pairs (the median pair's ratio of ticks/s), and realtime
/// N = 5 without it and with it serving a connected viewer, in
/// [`VIEWER_PAIRS`] alternated pairs (p99 sensor-to-command latency: the
/// median of the pairs' ratios, and their least and greatest).
fn live_cost(dir: &Path, duration: f64, rt_secs: f64, pairs: usize) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let (plain, live) = median_pair(|round| {
        let p = run_one(dir, &format!("nolive-{round}"), &sc, "lockstep", |_| {})?;
        let l = run_watched(dir, &format!("live-{round}"), &sc, "lockstep", false)?;
        Ok((rate(&p), rate(&l)))
    })?;
    line("lockstep_live_ticks_per_s", Some(5), live, "ticks/s");
    line("lockstep_live_over_plain", Some(5), live / plain, "ratio");
    let rt = scenario(5, rt_secs);
    let p99 = |s: &Summary| latency(s).map_or(f64::NAN, |l| l.p99_us);
    let mut lat = Vec::new();
    for round in 0..pairs {
        let plain =
            |dir: &Path| run_one(dir, &format!("rt-nolive-{round}"), &rt, "realtime", |_| {});
        let viewed =
            |dir: &Path| run_watched(dir, &format!("rt-live-{round}"), &rt, "realtime", true);
        let (p, v) = if round % 2 == 0 {
            let p = plain(dir)?;
            (p, viewed(dir)?)
        } else {
            let v = viewed(dir)?;
            (plain(dir)?, v)
        };
        lat.push((p99(&p), p99(&v)));
    }
    let mut ratios: Vec<f64> = lat.iter().map(|(p, v)| v / p).collect();
    ratios.sort_by(f64::total_cmp);
    let mut viewed: Vec<f64> = lat.iter().map(|l| l.1).collect();
    viewed.sort_by(f64::total_cmp);
    line(
        "realtime_latency_p99_us_viewed",
        Some(5),
        fleet_common::stats::quantile(&viewed, 0.5),
        "us",
    );
    line(
        "realtime_latency_p99_viewed_over_plain",
        Some(5),
        fleet_common::stats::quantile(&ratios, 0.5),
        "ratio",
    );
    line(
        "realtime_latency_p99_viewed_over_plain_min",
        Some(5),
        ratios[0],
        "ratio",
    );
    line(
        "realtime_latency_p99_viewed_over_plain_max",
        Some(5),
        ratios[ratios.len() - 1],
        "ratio",
    );
    Ok(())
}

/// Three alternated pairs of runs (the machine is shared: a pair's two
/// runs see the same conditions): the pair whose ratio `b / a` is the
/// median, as (a, b).
fn median_pair(
    mut pair: impl FnMut(usize) -> Result<(f64, f64), BenchError>,
) -> Result<(f64, f64), BenchError> {
    let mut pairs = Vec::new();
    for round in 0..3 {
        pairs.push(pair(round)?);
    }
    pairs.sort_by(|a, b| (a.1 / a.0).total_cmp(&(b.1 / b.0)));
    Ok(pairs[1])
}

fn rate(s: &Summary) -> f64 {
    s.ticks_per_s.unwrap_or(0.0)
}

/// Lockstep N = 5 with and without `--record` (the median of three
/// alternated pairs), and the recording's size.
fn recording_cost(dir: &Path, duration: f64) -> Result<(), BenchError> {
    let sc = lockstep_scenario(5, duration);
    let mut bytes = 0u64;
    let (plain, rec) = median_pair(|round| {
        let p = run_one(dir, &format!("plain-{round}"), &sc, "lockstep", |_| {})?;
        let tag = format!("rec-{round}");
        let r = run_one(dir, &tag, &sc, "lockstep", |a| a.record = true)?;
        let file = dir.join(tag).join(fleet_common::rundir::BUS_RECORDING);
        bytes = std::fs::metadata(&file)
            .map_err(|source| BenchError::File { path: file, source })?
            .len();
        Ok((rate(&p), rate(&r)))
    })?;
    line("lockstep_recording_ticks_per_s", Some(5), rec, "ticks/s");
    line(
        "recording_cost_percent",
        Some(5),
        100.0 * (1.0 - rec / plain),
        "%",
    );
    line(
        "recording_bytes_per_tick",
        Some(5),
        bytes as f64 / sc.ticks() as f64,
        "bytes",
    );
    Ok(())
}

/// The AUV-scale scenario the link model is meant for.
fn auv_hills(ticks: u64) -> Scenario {
    let text = include_str!("../../scenarios/auv-hills.toml");
    let mut sc = Scenario::from_toml(text).expect("scenarios/auv-hills.toml loads");
    sc.duration = ticks as f64 * sc.dt;
    sc
}

/// The acoustic links' cost to the lockstep fleet: `auv-hills` N = 5 with
/// ideal links and with the acoustic model (a 6 s TDMA cycle, 10 % loss,
/// the coordinator on vehicle 0, as in docs/comms.md), the median of three
/// alternated pairs.
fn acoustic_cost(dir: &Path, ticks: u64) -> Result<(), BenchError> {
    let ideal = auv_hills(ticks);
    let mut acoustic = ideal.clone();
    let c = &mut acoustic.comms;
    c.model = fleet_common::scenario::LinkModelKind::Acoustic;
    c.coordinator = "vehicle-0".into();
    c.slot = 1.2;
    c.loss_p0 = 0.1;
    c.loss_max = 0.1;
    let (plain, linked) = median_pair(|round| {
        let p = run_one(dir, &format!("ideal-{round}"), &ideal, "lockstep", |_| {})?;
        let a = run_one(
            dir,
            &format!("acoustic-{round}"),
            &acoustic,
            "lockstep",
            |_| {},
        )?;
        Ok((rate(&p), rate(&a)))
    })?;
    line("lockstep_acoustic_ticks_per_s", Some(5), linked, "ticks/s");
    line(
        "lockstep_acoustic_over_ideal",
        Some(5),
        linked / plain,
        "ratio",
    );
    Ok(())
}

/// What campaigns spend their time in: the reference loop of
/// `paper-fig5a` with and without its per-tick rows, and `sweep` runs of
/// it (summaries only) on one job and on every core, with the sweep's
/// peak memory (which must not grow with the number of runs).
fn campaign_speed(dir: &Path, quick: bool) -> Result<(), BenchError> {
    use fleet_campaign::sweep::{run_one, Keep};
    let sc = Scenario::builtin("paper-fig5a").expect("built-in");
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    for (keep, measure) in [
        (Keep::Csv, "reference_rows_ticks_per_s"),
        (Keep::Summary, "reference_no_rows_ticks_per_s"),
    ] {
        let d = dir.join(measure);
        std::fs::create_dir_all(&d).map_err(|source| BenchError::File {
            path: d.clone(),
            source,
        })?;
        let s = run_one(&sc, &terrain, None, &d, keep, || false)
            .map_err(UsageError)?
            .ok_or(BenchError::Interrupted)?;
        line(measure, Some(5), s.ticks_per_s.unwrap_or(0.0), "ticks/s");
    }
    reference_split(&sc, &terrain)?;
    let exe = std::env::current_exe().map_err(BenchError::Spawn)?;
    let sweep = |runs: usize, jobs: usize| -> Result<(f64, f64), BenchError> {
        let spec = dir.join(format!("sweep-{runs}.toml"));
        std::fs::write(&spec, format!("base = \"paper-fig5a\"\nseeds = {runs}\n")).map_err(
            |source| BenchError::File {
                path: spec.clone(),
                source,
            },
        )?;
        let out = dir.join(format!("sweep-{runs}-{jobs}"));
        let t = Instant::now();
        let o = std::process::Command::new(&exe)
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--jobs", &jobs.to_string()])
            .output()
            .map_err(BenchError::Spawn)?;
        let wall = t.elapsed().as_secs_f64();
        if !o.status.success() {
            return Err(BenchError::Peer("a sweep failed"));
        }
        let _ = std::fs::remove_dir_all(&out);
        let text = String::from_utf8_lossy(&o.stdout);
        let rss = text
            .split("peak RSS ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        Ok((wall, rss))
    };
    let runs = if quick { 20 } else { 200 };
    let all = num_cpus();
    let (w1, _) = sweep(runs, 1)?;
    // Peak memory at the same --jobs for both sizes: it is that of the
    // runs at once, not of the number of runs.
    let (wn, rss_small) = sweep(runs, all)?;
    line_at("sweep_runs_per_s", 5, "jobs-1", runs as f64 / w1, "runs/s");
    line_at(
        "sweep_runs_per_s",
        5,
        "jobs-all",
        runs as f64 / wn,
        "runs/s",
    );
    line("sweep_jobs_all_over_jobs_1", Some(5), w1 / wn, "ratio");
    let big = if quick { 100 } else { 1000 };
    let (wb, rss_big) = sweep(big, all)?;
    line(&format!("sweep_{big}_runs_wall_s"), Some(5), wb, "s");
    line(
        &format!("sweep_{runs}_runs_peak_rss_mb"),
        Some(5),
        rss_small,
        "MB",
    );
    line(
        &format!("sweep_{big}_runs_peak_rss_mb"),
        Some(5),
        rss_big,
        "MB",
    );
    Ok(())
}

/// The measuring-only reference loop of `sc` (the coordinator's step
/// timed): the loop's wall time and the part of it spent in the step.
fn timed_reference_loop(
    sc: &Scenario,
    terrain: &fleet_world::Terrain,
) -> Result<(Duration, Duration), BenchError> {
    use fleet_sim::{formation_row, RefSim};
    use fleet_world::rundir::RunRecorder;
    let truth = std::sync::Arc::new(fleet_world::metrics::TrueIsocline::extract(
        terrain, sc.level,
    ));
    let mut sim = RefSim::new(sc, terrain.clone());
    sim.coordinator_time = Some(Duration::ZERO);
    let mut rec = RunRecorder::metrics_only_with(sc, terrain, truth);
    let t0 = Instant::now();
    for tick in 0..sc.ticks() {
        let status = sim.control();
        rec.tick(tick, &sim.rows, &formation_row(&status, &sim.rows))
            .map_err(|e| UsageError(format!("reference loop: {e}")))?;
        sim.advance();
    }
    Ok((t0.elapsed(), sim.coordinator_time.unwrap_or_default()))
}

/// The coordinator's step per tick in `sc`, averaged over the run: the
/// reference loop runs the very step the lockstep coordinator runs (the two
/// are byte-identical), with nothing of IPC in it.
fn coordinator_step(sc: &Scenario) -> Result<Duration, BenchError> {
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, Path::new("."))
        .map_err(|e| UsageError(format!("terrain: {e}")))?;
    let (_, step) = timed_reference_loop(sc, &terrain)?;
    Ok(step / u32::try_from(sc.ticks().max(1)).unwrap_or(u32::MAX))
}

/// Where a tick of the measuring-only reference loop goes: the
/// coordinator's step (the method: reconstruction, trace, strategy) against
/// everything else (world, vehicles, metrics). The loop can never be faster
/// than the coordinator's step alone allows.
fn reference_split(sc: &Scenario, terrain: &fleet_world::Terrain) -> Result<(), BenchError> {
    let (all, coordinator) = timed_reference_loop(sc, terrain)?;
    let (all, coordinator) = (all.as_secs_f64(), coordinator.as_secs_f64());
    let ticks = sc.ticks() as f64;
    line(
        "reference_coordinator_share",
        Some(5),
        coordinator / all,
        "ratio",
    );
    line(
        "reference_coordinator_only_ticks_per_s",
        Some(5),
        ticks / coordinator,
        "ticks/s",
    );
    line(
        "reference_without_coordinator_ticks_per_s",
        Some(5),
        ticks / (all - coordinator),
        "ticks/s",
    );
    Ok(())
}

/// Runs the whole benchmark; returns the exit status.
pub fn run(quick: bool, check: bool) -> i32 {
    let dir = std::env::temp_dir().join(format!("isocline-fleet-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("bench: {e}");
        return 2;
    }
    let res = run_in(&dir, quick);
    let _ = std::fs::remove_dir_all(&dir);
    match res {
        Ok(()) if check => crate::targets::check(crate::targets::Run::Fleet),
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench: {e}");
            1
        }
    }
}

/// `bench --hosts SPEC`: sensor-to-command latency of a realtime N = 5
/// fleet on one host, then split across hosts as SPEC over each link
/// tunnel asked for, one after the other in this run; with the tunnels'
/// CPU use.
pub fn run_hosts(quick: bool, check: bool, spec: &str, net: &str, link: &str) -> i32 {
    let links: Vec<&str> = match link {
        "both" => vec!["isofl", "upstream"],
        "isofl" | "upstream" => vec![link],
        other => {
            eprintln!("bench: --link {other}: expected isofl, upstream or both");
            return 2;
        }
    };
    let dir = std::env::temp_dir().join(format!("isocline-fleet-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("bench: {e}");
        return 2;
    }
    let secs = if quick { 15.0 } else { 60.0 };
    let sc = scenario(5, secs);
    let res = (|| -> Result<(), BenchError> {
        eprintln!("bench: realtime N = 5, {secs} s per run: one host, then --hosts {spec}");
        let one = run_one(&dir, "rt-one-host", &sc, "realtime", |_| {})?;
        let emit = |s: &Summary, hosts: &str, link: &str| {
            let lat = latency(s);
            let net = s.hosts.as_ref().map(|h| h.net.clone());
            for (v, m) in [
                (lat.map(|l| l.p50_us), "p50"),
                (lat.map(|l| l.p99_us), "p99"),
                (lat.map(|l| l.max_us), "max"),
            ] {
                println!(
                    "{}",
                    json!({"measure": format!("realtime_latency_{m}_us"), "vehicles": 5,
                           "hosts": hosts, "link": link, "net": net,
                           "value": v.unwrap_or(f64::NAN), "unit": "us"})
                );
            }
        };
        emit(&one, "one", "none");
        for l in &links {
            let s = run_one(&dir, &format!("rt-hosts-{l}"), &sc, "realtime", |a| {
                a.hosts = Some(spec.to_string());
                a.net = net.to_string();
                a.link = l.to_string();
            })?;
            emit(&s, spec, l);
            // The target is our own tunnel's (upstream's misses it by
            // design: docs/hosts.md).
            if *l == "isofl" {
                if let Some(p99) = latency(&s).map(|x| x.p99_us) {
                    crate::targets::keep("cross_host_latency_p99_us", Some(5), None, p99);
                }
            }
            println!(
                "{}",
                json!({"measure": "link_cpu_percent_of_one_core", "hosts": spec, "link": l,
                       "value": s.hosts.as_ref().map(|h| h.link_cpu_percent_of_one_core), "unit": "percent (all tunnels)"})
            );
            let p99 = |v: &Summary| latency(v).map(|l| l.p99_us);
            if let (Some(a), Some(b)) = (p99(&s), p99(&one)) {
                println!(
                    "{}",
                    json!({"measure": "latency_p99_hosts_over_one_host", "hosts": spec, "link": l,
                           "value": a / b, "unit": "ratio"})
                );
            }
            println!(
                "{}",
                json!({"measure": "tracking_rms_rel", "hosts": spec, "link": l,
                       "value": s.tracking.rms_distance_rel, "one_host": one.tracking.rms_distance_rel, "unit": "r_P"})
            );
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    match res {
        Ok(()) if check => crate::targets::check(crate::targets::Run::Hosts),
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench: {e}");
            1
        }
    }
}

/// One line on stderr as each part of the bench begins: which, of how
/// many, and the time so far (the whole takes minutes).
struct Stages {
    done: usize,
    started: Instant,
}

impl Stages {
    const TOTAL: usize = 9;

    fn begin(&mut self, what: &str) {
        self.done += 1;
        let s = self.started.elapsed().as_secs();
        eprintln!(
            "bench: [{}/{}] {what} ({}:{:02} so far)",
            self.done,
            Self::TOTAL,
            s / 60,
            s % 60
        );
    }
}

fn run_in(dir: &Path, quick: bool) -> Result<(), BenchError> {
    let duration = if quick { 10.0 } else { 60.0 };
    eprintln!(
        "bench: machine has {} cores; {} s of simulated time per lockstep run at N = 32, \
         {} s at N = 5 (32/N times as long below 32); about {} minutes in all",
        num_cpus(),
        duration,
        lockstep_scenario(5, duration).duration,
        if quick { "3.5" } else { "14" }
    );
    let mut stage = Stages {
        done: 0,
        started: Instant::now(),
    };
    stage.begin("reference and lockstep for N = 3, 5, 8, 16, 32, each with its floor");
    let mut ref5 = None;
    for n in [3usize, 5, 8, 16, 32] {
        let sc = lockstep_scenario(n, duration);
        let r = run_one(dir, &format!("ref-{n}"), &sc, "reference", |_| {})?;
        let l = run_one(dir, &format!("lock-{n}"), &sc, "lockstep", |_| {})?;
        let (rt, lt) = (r.ticks_per_s.unwrap_or(0.0), l.ticks_per_s.unwrap_or(0.0));
        line("reference_ticks_per_s", Some(n), rt, "ticks/s");
        line("lockstep_ticks_per_s", Some(n), lt, "ticks/s");
        line("lockstep_over_reference", Some(n), lt / rt, "ratio");
        line(
            "ipc_overhead_us_per_tick",
            Some(n),
            1e6 / lt - 1e6 / rt,
            "us",
        );
        line(
            "peak_rss_mb",
            Some(n),
            l.ipc.as_ref().map_or(0.0, |i| i.peak_rss_mb),
            "MB",
        );
        // The same four hops with no work at the fleet's own placement:
        // the ceiling of lockstep here.
        let floor = floor_at(n, &l, floor_ticks(&sc))?;
        line("lockstep_floor_ticks_per_s", Some(n), floor, "ticks/s");
        line("lockstep_over_floor", Some(n), lt / floor, "ratio");
        if n == 5 {
            ref5 = Some(lt);
        }
        if n == 32 {
            if let Some(l5) = ref5 {
                line("lockstep_n32_over_n5", Some(32), lt / l5, "ratio");
            }
        }
    }
    stage.begin("lockstep at each placement (unpinned, one core, auto), N = 5 and 32");
    lockstep_placements(dir, duration, quick)?;
    stage.begin("lockstep N = 5 with its trace and with the trace cut to one step");
    trace_share(dir, duration)?;
    stage.begin("the cost of recording");
    recording_cost(dir, duration)?;
    stage.begin("the cost of the acoustic link model");
    acoustic_cost(dir, if quick { 1000 } else { 6000 })?;
    stage.begin("the cost of the live bridge and a viewer");
    live_cost(
        dir,
        duration,
        if quick { 10.0 } else { 20.0 },
        if quick { 2 } else { VIEWER_PAIRS },
    )?;
    stage.begin("a campaign of runs");
    campaign_speed(dir, quick)?;
    stage.begin("an event round trip between two processes");
    let (p50, p99) = event_round_trip(if quick { 2000 } else { 20000 })?;
    line("event_round_trip_us", None, p50, "us");
    line("event_round_trip_p99_us", None, p99, "us");
    let rt_secs = if quick { 10.0 } else { 60.0 };
    stage.begin("realtime at each placement, then the host's timer oversleep");
    let s = realtime_placements(dir, rt_secs)?;
    let (p99, max) = timer_oversleep(if quick { 5.0 } else { 60.0 });
    line("timer_oversleep_p99_us", None, p99, "us");
    line("timer_oversleep_max_us", None, max, "us");
    line(
        "realtime_peak_rss_mb",
        Some(5),
        s.ipc.as_ref().map_or(0.0, |i| i.peak_rss_mb),
        "MB",
    );
    Ok(())
}

/// How late the host wakes a sleeping thread: `secs` of 10 ms sleeps
/// (the realtime fleet's own rhythm), p99 and max of the oversleep, µs.
/// A realtime latency can never have a smaller tail than this.
fn timer_oversleep(secs: f64) -> (f64, f64) {
    let period = Duration::from_millis(10);
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut late = Vec::new();
    while Instant::now() < end {
        let t0 = Instant::now();
        std::thread::sleep(period);
        late.push((t0.elapsed().saturating_sub(period)).as_secs_f64() * 1e6);
    }
    late.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| late[((f * (late.len() - 1) as f64) as usize).min(late.len() - 1)];
    (q(0.99), q(1.0))
}

fn num_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// p50 and p99 of `count` ping-pong round trips with an echo process (the
/// launcher binary's hidden `bench-echo` command), µs: send + notify, wait
/// + drain on each side, as every hop of the fleet does.
fn event_round_trip(count: usize) -> Result<(f64, f64), BenchError> {
    let fleet_name = format!("bench-rt-{}", std::process::id());
    let fleet = Fleet::new(&fleet_name).map_err(BenchError::ipc)?;
    let node = fleet.node("bench").map_err(BenchError::ipc)?;
    let mut ping = node.publisher::<u64>(&PING).map_err(BenchError::ipc)?;
    let mut pong = node.subscriber::<u64>(&PONG).map_err(BenchError::ipc)?;
    let exe = std::env::current_exe().map_err(BenchError::Spawn)?;
    let mut echo = std::process::Command::new(exe)
        .args(["bench-echo", "--fleet", &fleet_name])
        .spawn()
        .map_err(BenchError::Spawn)?;
    // Until the echo is listening.
    let start = Instant::now();
    let mut ready = false;
    while start.elapsed() < Duration::from_secs(10) && !ready {
        ping.send(&0).map_err(BenchError::ipc)?;
        pong.wait(Duration::from_millis(10))
            .map_err(BenchError::ipc)?;
        pong.drain(|_, _| ready = true).map_err(BenchError::ipc)?;
    }
    if !ready {
        let _ = echo.kill();
        return Err(BenchError::Peer("the echo process did not answer"));
    }
    let mut rtt = Vec::with_capacity(count);
    for i in 1..=count as u64 {
        let t0 = Instant::now();
        ping.send(&i).map_err(BenchError::ipc)?;
        let mut got = false;
        while !got {
            if !pong.wait(Duration::from_secs(2)).map_err(BenchError::ipc)? {
                let _ = echo.kill();
                return Err(BenchError::Peer("the echo process stopped answering"));
            }
            pong.drain(|v, _| got |= *v == i).map_err(BenchError::ipc)?;
        }
        rtt.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    ping.send(&STOP).map_err(BenchError::ipc)?;
    let _ = echo.wait();
    drop((ping, pong, node));
    fleet.remove_domain_if_unused();
    rtt.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| rtt[((f * (rtt.len() - 1) as f64) as usize).min(rtt.len() - 1)];
    Ok((q(0.5), q(0.99)))
}

/// The echo side of [`event_round_trip`].
pub fn echo(fleet_name: &str) -> i32 {
    let run = || -> Result<(), BenchError> {
        let fleet = Fleet::new(fleet_name).map_err(BenchError::ipc)?;
        let node = fleet.node("echo").map_err(BenchError::ipc)?;
        let mut ping = node.subscriber::<u64>(&PING).map_err(BenchError::ipc)?;
        let mut pong = node.publisher::<u64>(&PONG).map_err(BenchError::ipc)?;
        let start = Instant::now();
        loop {
            let mut vals = Vec::new();
            ping.drain(|v, _| vals.push(*v)).map_err(BenchError::ipc)?;
            for v in vals {
                if v == STOP {
                    return Ok(());
                }
                pong.send(&v).map_err(BenchError::ipc)?;
            }
            if !ping.wait(Duration::from_secs(1)).map_err(BenchError::ipc)?
                && start.elapsed() > Duration::from_secs(600)
            {
                return Err(BenchError::Peer("no ping for a long time"));
            }
            if ipc::termination_requested() {
                return Ok(());
            }
        }
    };
    match run() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench-echo: {e}");
            1
        }
    }
}
