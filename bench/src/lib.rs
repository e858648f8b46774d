//! `launch.sh bench [--quick]`: throughput of the reference loop and of the
//! lockstep fleet over IPC for N = 3, 5, 8, 16, 32, realtime latency and
//! CPU, peak memory, and the raw iceoryx2 round trip between two processes
//! (the floor of the fleet's per-hop cost). One JSON object per line:
//! `{"measure": NAME, "vehicles": N, "value": X, "unit": U}`.

mod campaign;
mod costs;
mod echo;
mod hosts;
mod lockstep;
mod month;
mod netcdf;
mod step;
pub mod targets;

pub use echo::echo;
pub use hosts::run_hosts;
pub use month::run_month;
pub use netcdf::run_netcdf;
pub use step::run_step;

use campaign::campaign_speed;
use costs::{acoustic_cost, live_cost, recording_cost, ros2_cost, VIEWER_PAIRS};
use echo::{event_round_trip, num_cpus, timer_oversleep};
use lockstep::{floor_at, lockstep_placements, realtime_placements, reference_split, trace_share};

use fleet_bus::ipc::{self, Fleet, ServiceSpec};
use fleet_common::rundir::{Latency, RunDir, RunDirError, Summary};
use fleet_common::scenario::Scenario;
use fleet_launcher::options::{Link, Mode, Network, RunArgs, UsageError};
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
    #[error("{0}")]
    Scenario(String),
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
    #[error(transparent)]
    Floor(#[from] fleet_launcher::placement::floor::FloorError),
}

impl BenchError {
    /// An IPC failure.
    pub fn ipc(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        BenchError::Ipc(Box::new(e))
    }
}

pub(crate) fn line(measure: &str, vehicles: Option<usize>, value: f64, unit: &str) {
    crate::targets::keep(measure, vehicles, None, value);
    println!(
        "{}",
        json!({"measure": measure, "vehicles": vehicles, "value": value, "unit": unit})
    );
}

/// A figure measured at one placement (`unpinned`, `one-core`, `auto`).
pub(crate) fn line_at(measure: &str, vehicles: usize, placement: &str, value: f64, unit: &str) {
    crate::targets::keep(measure, Some(vehicles), Some(placement), value);
    println!(
        "{}",
        json!({"measure": measure, "vehicles": vehicles, "placement": placement,
               "value": value, "unit": unit})
    );
}

pub(crate) fn run_one(
    dir: &Path,
    tag: &str,
    sc: &Scenario,
    mode: Mode,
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
        mode,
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
pub(crate) fn latency(s: &Summary) -> Option<&Latency> {
    s.ipc.as_ref()?.sensor_to_command_latency.as_ref()
}

/// [`scenario`] for the throughput runs: `duration` at N = 32, and
/// longer by 32 / N below it, so that every run's tick loop lasts long
/// enough to measure on a fast host too (at 35 000 ticks/s, 60 s of N = 5
/// were over in 0.17 s, and the ratios of such pairs moved by a fifth).
pub(crate) fn lockstep_scenario(n: usize, duration: f64) -> Scenario {
    scenario(n, duration * (32.0 / n as f64).max(1.0))
}

/// The floor's ticks for a fleet run of `sc`: as many as the run's own.
pub(crate) fn floor_ticks(sc: &Scenario) -> u64 {
    sc.ticks().max(1000)
}

pub(crate) fn scenario(n: usize, duration: f64) -> Scenario {
    let mut sc = Scenario::builtin("paper-fig5a").expect("built-in");
    sc.name = format!("bench-n{n}");
    sc.vehicles = n;
    sc.duration = duration;
    // Keep the polygon's sides near the N = 5 size for large N.
    sc.formation.radius = 100.0 * (n as f64 / 5.0).max(1.0);
    sc.start.spread = 2.0 * sc.formation.radius;
    sc
}

pub(crate) fn rate(s: &Summary) -> f64 {
    s.ticks_per_s.unwrap_or(0.0)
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

/// `bench ros2`: the ROS 2 bridge's cost alone (lockstep ticks/s and
/// realtime p99 with it over without, N = 5); returns the exit status.
pub fn run_ros2(quick: bool) -> i32 {
    let dir = std::env::temp_dir().join(format!("isocline-fleet-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("bench: {e}");
        return 2;
    }
    let (duration, rt_secs, pairs) = if quick {
        (10.0, 10.0, 2)
    } else {
        (60.0, 20.0, VIEWER_PAIRS)
    };
    let res = ros2_cost(&dir, duration, rt_secs, pairs);
    let _ = std::fs::remove_dir_all(&dir);
    match res {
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

pub(crate) fn run_in(dir: &Path, quick: bool) -> Result<(), BenchError> {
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
        let r = run_one(dir, &format!("ref-{n}"), &sc, Mode::Reference, |_| {})?;
        let l = run_one(dir, &format!("lock-{n}"), &sc, Mode::Lockstep, |_| {})?;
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
