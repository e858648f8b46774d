//! What every fleet process is told on its command line by the launcher,
//! and the timing rules of the two time modes.

use fleet_common::scenario::{Scenario, ScenarioError};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Time mode of an IPC run (docs/architecture.md "Two time modes").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeMode {
    /// Deterministic: the world advances when every live vehicle answered.
    Lockstep,
    /// The world advances on the wall clock, `speed` × real time.
    Realtime { speed: f64 },
}

/// A `--mode` / `--speed` pair that names no time mode ([`TimeMode::parse`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeModeError {
    /// The realtime speed-up is out of range.
    #[error("--speed must be in (0, 1000], got {}", fleet_common::decimal::readable(*.0))]
    Speed(f64),
    /// The mode is none of the known ones.
    #[error("unknown mode `{0}` (expected lockstep, realtime or reference)")]
    UnknownMode(String),
}

/// The scenario file a process was given cannot be used ([`load_scenario`]).
#[derive(Debug, thiserror::Error)]
pub enum LoadScenarioError {
    /// The file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a valid scenario.
    #[error("{}: {source}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        source: ScenarioError,
    },
}

impl TimeMode {
    /// The time mode named by `--mode` (`lockstep` or `realtime`), with
    /// realtime's `--speed`.
    pub fn parse(mode: &str, speed: f64) -> Result<TimeMode, TimeModeError> {
        match mode {
            "lockstep" => Ok(TimeMode::Lockstep),
            "realtime" => {
                if !(speed.is_finite() && speed > 0.0 && speed <= 1000.0) {
                    return Err(TimeModeError::Speed(speed));
                }
                Ok(TimeMode::Realtime { speed })
            }
            other => Err(TimeModeError::UnknownMode(other.to_string())),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            TimeMode::Lockstep => "lockstep",
            TimeMode::Realtime { .. } => "realtime",
        }
    }

    /// Wall-clock length of one tick in realtime mode.
    pub fn tick_period(&self, dt: f64) -> Option<Duration> {
        match self {
            TimeMode::Lockstep => None,
            TimeMode::Realtime { speed } => Some(Duration::from_secs_f64(dt / speed)),
        }
    }

    /// How many ticks behind the newest a message may be and still pass
    /// the gate (to be used, or dropped as late, by the rules of its
    /// service): `floor` in lockstep, where a message that old can only be
    /// a replay; in realtime also one second of wall time, since a process
    /// that a busy host did not schedule for that long is slow, not
    /// hostile (at ×100 and dt = 0.1 s, 1,000 ticks).
    pub fn late_window(&self, floor: u64, dt: f64) -> u64 {
        match self {
            TimeMode::Lockstep => floor,
            TimeMode::Realtime { speed } => {
                let per_s = speed / dt;
                if per_s.is_finite() && per_s > 0.0 {
                    floor.max(per_s.min(1e12).ceil() as u64)
                } else {
                    floor
                }
            }
        }
    }

    /// How long a vehicle waits for the setpoint answering its report
    /// before acting without it: generous in lockstep (only a dead or
    /// overloaded coordinator makes it expire); in realtime two ticks but at
    /// least 10 ms, since the coordinator answers every tick promptly (a
    /// listener's timeout is only as fine as the kernel's jiffies, so short
    /// timeouts would come several milliseconds late anyway).
    pub fn setpoint_wait(&self, dt: f64) -> Duration {
        match self {
            TimeMode::Lockstep => Duration::from_secs(5),
            TimeMode::Realtime { speed } => Duration::from_secs_f64((2.0 * dt / speed).max(0.01)),
        }
    }

    /// How long a reader looks for its next input before it sleeps
    /// ([`crate::ipc::Sub::wait_spinning`]): [`LOCKSTEP_SPIN`] in lockstep,
    /// where a tick's inputs come right behind each other; none in
    /// realtime, where they come at a tick's time.
    pub fn input_spin(&self) -> Duration {
        match self {
            TimeMode::Lockstep => LOCKSTEP_SPIN,
            TimeMode::Realtime { .. } => Duration::ZERO,
        }
    }

    /// How long the coordinator waits for the rest of a tick's reports once
    /// the first arrived.
    pub fn report_wait(&self, dt: f64) -> Duration {
        match self {
            TimeMode::Lockstep => Duration::from_secs(5),
            TimeMode::Realtime { speed } => Duration::from_secs_f64(0.3 * dt / speed),
        }
    }
}

/// Slice of a blocking wait after which a process re-checks peers'
/// liveness (dead-node detection) and termination requests.
pub const LIVENESS_SLICE: Duration = Duration::from_millis(20);

/// How long a lockstep process looks for its next input (the world for
/// the commands, the coordinator for the reports, a vehicle for its truth
/// and its setpoint) without sleeping, giving its CPU away between looks
/// ([`crate::ipc::Sub::wait_spinning`]), before it sleeps on the listener.
///
/// A lockstep tick is four hops in a row, and each hop's data is in shared
/// memory microseconds after it is sent; what costs is the sleep and the
/// wake-up around it (the notification's `sendto` that wakes a sleeper,
/// the sleeper's scheduling, on a VM an IPI to a halted vCPU; a sleeper
/// also waits behind any busy process for its turn). A reader still
/// looking when the sample lands needs none of it, and the sender's
/// notification then finds one pending and makes no syscall. 1 ms spans
/// a hop's gap up to N = 32, where the coordinator's step alone takes
/// about 180 µs (at N = 32, 400 µs left some readers asleep every tick and
/// ran 10-25 % slower; 2 ms ran as 1 ms). A peer that is slower than that,
/// or stopped, costs each reader at most 1 ms of looking before each sleep
/// of [`LIVENESS_SLICE`]. Realtime never spins: its inputs come at a
/// tick's time, not right behind each other.
pub const LOCKSTEP_SPIN: Duration = Duration::from_millis(1);

/// How long without any sign of the world a vehicle or the coordinator
/// waits before concluding the world is gone.
pub const WORLD_SILENCE: Duration = Duration::from_secs(2);

/// The fleet's node names (the names its processes go by on the bus,
/// in logs and in the run directory's file names).
pub use fleet_common::node::{vehicle_node, COORDINATOR_NODE, LAUNCHER_NODE, WORLD_NODE};

/// Exit status of a process that stopped because the world went away.
pub const EXIT_WORLD_LOST: i32 = 3;
/// Exit status of a process stopped by SIGINT/SIGTERM.
pub const EXIT_INTERRUPTED: i32 = 130;

/// Loads the scenario a process was given (the launcher writes the fully
/// resolved scenario into the run directory and passes that file).
pub fn load_scenario(path: &Path) -> Result<Scenario, LoadScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|source| LoadScenarioError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Scenario::from_toml(&text).map_err(|source| LoadScenarioError::Invalid {
        path: path.to_path_buf(),
        source,
    })
}

/// The command line every fleet process shares (set by the launcher).
#[derive(clap::Args, Debug, Clone)]
pub struct ProcessArgs {
    /// Fleet name: the iceoryx2 namespace.
    #[arg(long)]
    pub fleet: String,
    /// The resolved scenario file (the launcher writes it into the run directory).
    #[arg(long)]
    pub scenario: PathBuf,
    /// lockstep or realtime.
    #[arg(long, default_value = "lockstep")]
    pub mode: String,
    /// Realtime speed-up factor.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// The host this process runs on when the fleet spans hosts (its
    /// iceoryx2 domain, bridged to the others by the link tunnel).
    #[arg(long)]
    pub host: Option<String>,
    /// Node names that run on other hosts, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub remote: Vec<String>,
}

impl ProcessArgs {
    /// The fleet's namespace as this process sees it (its host's domain
    /// when the fleet spans hosts).
    pub fn fleet(&self) -> Result<crate::ipc::Fleet, crate::ipc::FleetNameError> {
        let f = crate::ipc::Fleet::in_domain(&self.fleet, self.host.as_deref())?;
        Ok(f.with_remote(self.remote.clone()))
    }

    /// The time mode of `--mode` and `--speed`.
    pub fn time_mode(&self) -> Result<TimeMode, TimeModeError> {
        TimeMode::parse(&self.mode, self.speed)
    }
}

/// `tracing` to stderr (the launcher sends each process's stderr to its
/// log file in the run directory), level from RUST_LOG, else `default`
/// (`info` for the fleet's processes, `warn` for the launcher, whose
/// terminal shows only progress and the result table).
pub fn init_logging_with(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .try_init();
    crate::ipc::init_iceoryx_logging();
}

/// [`init_logging_with`] at `info`.
pub fn init_logging() {
    init_logging_with("info");
}

/// CPU time and peak memory of this process, for the steady-state CPU
/// figure: `mark()` once the run is warm (tick ≥ [`CpuMeter::WARM_TICK`]),
/// `record()` at exit. Start-up (node creation, service opening) and
/// shutdown are left out of the steady figure on purpose; the totals stay
/// in `cpu_total_s`.
#[derive(Debug, Clone, Default)]
pub struct CpuMeter {
    mark: Option<Sample>,
    stop: Option<Sample>,
    last_tick: u64,
}

/// CPU seconds, the wall clock, voluntary context switches and the tick,
/// at one moment.
#[derive(Debug, Clone, Copy)]
struct Sample {
    cpu_s: f64,
    at: std::time::Instant,
    switches: u64,
    tick: u64,
}

impl Sample {
    fn now(tick: u64) -> Sample {
        Sample {
            cpu_s: self_usage().0,
            at: std::time::Instant::now(),
            switches: voluntary_switches(),
            tick,
        }
    }
}

/// Voluntary context switches of this process so far: each one is a wait
/// that blocked, so their count per tick is the process's wake-ups per
/// tick.
pub fn voluntary_switches() -> u64 {
    // SAFETY: getrusage fills the struct we pass it.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe {
        libc::getrusage(libc::RUSAGE_SELF, &mut ru);
    }
    ru.ru_nvcsw.max(0) as u64
}

/// (user + system CPU seconds, peak RSS in kB) of this process.
///
/// The peak is `VmHWM` of /proc/self/status, the high-water mark of this
/// program's own memory: getrusage's `ru_maxrss` would also count the
/// launcher's memory at the moment it spawned us (Linux carries it over
/// the exec), which made a 9 MB vehicle read as 45 MB.
pub fn self_usage() -> (f64, u64) {
    // SAFETY: getrusage fills the struct we pass it.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe {
        libc::getrusage(libc::RUSAGE_SELF, &mut ru);
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let hwm = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(ru.ru_maxrss as u64);
    (tv(ru.ru_utime) + tv(ru.ru_stime), hwm)
}

impl CpuMeter {
    /// Ticks after which a run counts as warm.
    pub const WARM_TICK: u64 = 100;

    /// Notes the CPU time at the first warm tick.
    pub fn tick(&mut self, tick: u64) {
        self.last_tick = tick;
        if self.mark.is_none() && tick >= Self::WARM_TICK {
            self.mark = Some(Sample::now(tick));
        }
    }

    /// Ends the steady window (at the last tick, before shutdown work).
    pub fn stop(&mut self) {
        if self.stop.is_none() {
            self.stop = Some(Sample::now(self.last_tick));
        }
    }

    /// Fills the CPU and memory fields of `stats`.
    pub fn record(&self, stats: &mut fleet_common::rundir::IpcStats) {
        let (cpu, rss) = self_usage();
        stats.cpu_total_s = cpu;
        stats.max_rss_kb = rss;
        if let Some(m) = self.mark {
            let s = self.stop.unwrap_or_else(|| Sample::now(self.last_tick));
            stats.cpu_steady_s = Some(s.cpu_s - m.cpu_s);
            stats.steady_wall_s = Some((s.at - m.at).as_secs_f64());
            let ticks = s.tick.saturating_sub(m.tick);
            stats.wakeups_per_tick =
                (ticks > 0).then(|| s.switches.saturating_sub(m.switches) as f64 / ticks as f64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_message_passes_for_a_second_of_wall_time_in_realtime_only() {
        assert_eq!(TimeMode::Lockstep.late_window(50, 0.1), 50);
        // ×100 at dt = 0.1 s: 1,000 ticks a wall second.
        assert_eq!(
            TimeMode::Realtime { speed: 100.0 }.late_window(50, 0.1),
            1000
        );
        // ×1 at dt = 0.1 s: 10 ticks a second, under the floor.
        assert_eq!(TimeMode::Realtime { speed: 1.0 }.late_window(50, 0.1), 50);
        assert_eq!(TimeMode::Realtime { speed: 4.0 }.late_window(50, 0.0), 50);
        assert_eq!(
            TimeMode::Realtime { speed: 4.0 }.late_window(50, f64::NAN),
            50
        );
    }
}
