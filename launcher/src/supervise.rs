//! Supervising the fleet's processes: the watchdog that finds a process
//! which neither answers nor dies, the restart policy, and the last lines
//! of every process's output, kept by the launcher itself so that they
//! still show when the log file cannot be written.

use super::cli::UsageError;
use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long a freshly started process has for its first heartbeat, on top
/// of `--hang-timeout` (start-up: exec, node and port creation, the
/// terrain; tens of processes at once on a loaded machine).
pub const STARTUP_GRACE: Duration = Duration::from_secs(10);

/// The default `--hang-timeout`.
pub const DEFAULT_HANG_TIMEOUT_S: f64 = 2.0;

/// `--restart-policy`: what happens to a vehicle or the coordinator that
/// dies or hangs without having been told to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RestartPolicy {
    /// Nothing: a process killed from outside or hung is a fault the
    /// fleet survives; one that exits with an error fails the run.
    Never,
    /// Restart it, at most `max` times within any `window` (systemd's
    /// `StartLimitBurst` / `StartLimitIntervalSec`); beyond that, as
    /// [`RestartPolicy::Never`].
    OnFailure { max: u32, window: Duration },
}

impl RestartPolicy {
    /// Restarts within the window when `on-failure` names no limit.
    pub const DEFAULT_MAX: u32 = 5;
    /// The window when `on-failure` names none, s.
    pub const DEFAULT_WINDOW_S: f64 = 60.0;

    /// Parses `never`, `on-failure`, `on-failure:MAX` or
    /// `on-failure:MAX/WINDOW` (WINDOW in seconds).
    pub fn parse(s: &str) -> Result<RestartPolicy, UsageError> {
        let bad = || {
            UsageError(format!(
                "--restart-policy {s}: expected never, on-failure, on-failure:MAX or on-failure:MAX/WINDOW (e.g. on-failure:3/30)"
            ))
        };
        match s.split_once(':') {
            None if s == "never" => Ok(RestartPolicy::Never),
            None if s == "on-failure" => Ok(RestartPolicy::OnFailure {
                max: Self::DEFAULT_MAX,
                window: Duration::from_secs_f64(Self::DEFAULT_WINDOW_S),
            }),
            Some(("on-failure", limit)) => {
                let (max, window) = match limit.split_once('/') {
                    Some((m, w)) => (m, Some(w)),
                    None => (limit, None),
                };
                let max: u32 = max.trim().parse().map_err(|_| bad())?;
                let window = match window {
                    Some(w) => w.trim().parse::<f64>().map_err(|_| bad())?,
                    None => Self::DEFAULT_WINDOW_S,
                };
                if !(window.is_finite() && window > 0.0 && window <= 1e6) {
                    return Err(bad());
                }
                Ok(RestartPolicy::OnFailure {
                    max,
                    window: Duration::from_secs_f64(window),
                })
            }
            _ => Err(bad()),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            RestartPolicy::Never => "never".into(),
            RestartPolicy::OnFailure { max, window } => {
                format!("on-failure:{max}/{}", window.as_secs_f64())
            }
        }
    }
}

/// The restarts of each process within the policy's window, and when the
/// next one is due (the backoff).
#[derive(Debug)]
pub struct Restarts {
    policy: RestartPolicy,
    done: HashMap<String, VecDeque<Instant>>,
}

/// What the policy says about a process that just failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Restart it after this backoff; it is restart number `n` in the window.
    Restart { after: Duration, n: u32 },
    /// The policy is `never`.
    No,
    /// The limit is reached: `n` restarts within the window already.
    LimitReached { n: u32 },
}

impl Restarts {
    /// The first backoff; each further restart in the window doubles it,
    /// up to [`Self::MAX_BACKOFF`].
    pub const FIRST_BACKOFF: Duration = Duration::from_millis(100);
    pub const MAX_BACKOFF: Duration = Duration::from_secs(2);

    pub fn new(policy: RestartPolicy) -> Self {
        Restarts {
            policy,
            done: HashMap::new(),
        }
    }

    /// Decides on process `name`, failed at `now`, and counts the restart
    /// if there is one.
    pub fn failed(&mut self, name: &str, now: Instant) -> Verdict {
        let RestartPolicy::OnFailure { max, window } = self.policy else {
            return Verdict::No;
        };
        let past = self.done.entry(name.to_string()).or_default();
        while past
            .front()
            .is_some_and(|t| now.duration_since(*t) > window)
        {
            past.pop_front();
        }
        let n = past.len() as u32;
        if n >= max {
            return Verdict::LimitReached { n };
        }
        past.push_back(now);
        let after = Self::FIRST_BACKOFF
            .saturating_mul(1u32 << n.min(16))
            .min(Self::MAX_BACKOFF);
        Verdict::Restart { after, n: n + 1 }
    }
}

/// The launcher's side of the watchdog: when each watched process last
/// showed it was alive.
#[derive(Debug)]
pub struct Watchdog {
    timeout: Duration,
    last: HashMap<String, Instant>,
    polled: Instant,
}

impl Watchdog {
    pub fn new(timeout: Duration) -> Self {
        Watchdog {
            timeout,
            last: HashMap::new(),
            polled: Instant::now(),
        }
    }

    /// Process `name` was just started: its first heartbeat is due within
    /// the timeout plus [`STARTUP_GRACE`].
    pub fn started(&mut self, name: &str) {
        self.last
            .insert(name.to_string(), Instant::now() + STARTUP_GRACE);
    }

    /// A heartbeat of `name` arrived (the first one ends its start-up
    /// grace).
    pub fn heard(&mut self, name: &str) {
        if let Some(t) = self.last.get_mut(name) {
            *t = Instant::now();
        }
    }

    /// Called once per pass of the launcher's loop. If the launcher itself
    /// did not run for a good part of the timeout (the whole machine or VM
    /// was paused, or overloaded), every process's silence is forgiven by
    /// that much: a stall of everyone is no process's hang.
    pub fn poll(&mut self) {
        let now = Instant::now();
        let gap = now.duration_since(self.polled);
        self.polled = now;
        if gap > self.timeout / 2 {
            tracing::warn!(
                gap_s = gap.as_secs_f64(),
                "the launcher itself was not running; the watchdog forgives that stall"
            );
            for t in self.last.values_mut() {
                *t += gap;
            }
        }
    }

    /// The watched processes silent for longer than the timeout, with
    /// their silence.
    pub fn hung(&self) -> Vec<(String, Duration)> {
        let now = Instant::now();
        let mut v: Vec<(String, Duration)> = self
            .last
            .iter()
            .filter(|(_, t)| now > **t + self.timeout)
            .map(|(n, t)| (n.clone(), now.duration_since(*t)))
            .collect();
        v.sort();
        v
    }
}

/// The last lines a process wrote, and whether its log could be written.
#[derive(Debug, Default)]
pub struct LogTail {
    lines: VecDeque<String>,
    /// The first failure to write the log file.
    pub write_error: Option<String>,
}

impl LogTail {
    /// Lines kept per process.
    pub const KEEP: usize = 40;

    /// The line that says why the process ended: its last error (the
    /// process's own `name: ...` line, or a tracing line at ERROR), else
    /// its last line.
    pub fn last_error_line(&self) -> Option<String> {
        self.lines
            .iter()
            .rev()
            .find(|l| l.contains(" ERROR ") || (l.contains(": ") && !l.contains(" INFO ")))
            .or_else(|| self.lines.back())
            .map(|l| l.trim().to_string())
    }
}

/// The last lines of one process, shared with the thread that copies its
/// output into its log file.
pub type Tail = Arc<Mutex<LogTail>>;

/// Copies a child's output (`from`, its stdout and stderr) into its log
/// file `log` at `path`, keeping the last lines in memory. A failure to
/// write the file is noted once; the copying goes on (the child must
/// never block on a full pipe), so the last lines are still there.
pub fn tee(from: std::io::PipeReader, mut log: File, path: PathBuf) -> Tail {
    let tail: Tail = Arc::new(Mutex::new(LogTail::default()));
    let t = tail.clone();
    let shown = path.display().to_string();
    let spawned = std::thread::Builder::new()
        .name("log-tee".into())
        .spawn(move || {
            let mut r = BufReader::new(from);
            let mut line = Vec::new();
            let mut broken = false;
            loop {
                line.clear();
                match r.read_until(b'\n', &mut line) {
                    Ok(0) | Err(_) => break,
                    Ok(_) => {}
                }
                if !broken {
                    if let Err(e) = log.write_all(&line) {
                        broken = true;
                        if let Ok(mut t) = t.lock() {
                            t.write_error = Some(format!("cannot write {}: {e}", path.display()));
                        }
                    }
                }
                let text = String::from_utf8_lossy(&line).trim_end().to_string();
                if let Ok(mut t) = t.lock() {
                    if t.lines.len() == LogTail::KEEP {
                        t.lines.pop_front();
                    }
                    t.lines.push_back(text);
                }
            }
        });
    if let Err(e) = spawned {
        tracing::warn!("cannot start the log copier for {shown}: {e}");
    }
    tail
}

/// What a failed process left to say: its last error line, and the log
/// (or why the log could not be written).
pub fn failure_note(tail: &Tail, log: &std::path::Path) -> String {
    let Ok(t) = tail.lock() else {
        return format!("see {}", log.display());
    };
    let last = t
        .last_error_line()
        .map(|l| format!("its last line: `{l}`; "))
        .unwrap_or_default();
    match &t.write_error {
        Some(e) => format!("{last}its log is incomplete: {e}"),
        None => format!("{last}see {}", log.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restart_policies_parse_and_bad_ones_say_what_is_expected() {
        assert_eq!(RestartPolicy::parse("never").unwrap(), RestartPolicy::Never);
        assert_eq!(
            RestartPolicy::parse("on-failure").unwrap(),
            RestartPolicy::OnFailure {
                max: 5,
                window: Duration::from_secs(60)
            }
        );
        assert_eq!(
            RestartPolicy::parse("on-failure:3/30").unwrap(),
            RestartPolicy::OnFailure {
                max: 3,
                window: Duration::from_secs(30)
            }
        );
        assert_eq!(
            RestartPolicy::parse("on-failure:2").unwrap(),
            RestartPolicy::OnFailure {
                max: 2,
                window: Duration::from_secs(60)
            }
        );
        for bad in [
            "",
            "always",
            "on-failure:",
            "on-failure:x",
            "on-failure:3/0",
            "on-failure:3/-1",
            "on-failure:3/nan",
            "on-failure:-1",
        ] {
            let e = RestartPolicy::parse(bad).unwrap_err().0;
            assert!(e.contains("expected never, on-failure"), "{bad}: {e}");
        }
    }

    #[test]
    fn restarts_back_off_and_stop_at_the_limit_within_the_window() {
        let mut r = Restarts::new(RestartPolicy::OnFailure {
            max: 3,
            window: Duration::from_secs(10),
        });
        let t0 = Instant::now();
        let v: Vec<Verdict> = (0..4)
            .map(|k| r.failed("vehicle-2", t0 + Duration::from_secs(k)))
            .collect();
        assert_eq!(
            v,
            [
                Verdict::Restart {
                    after: Duration::from_millis(100),
                    n: 1
                },
                Verdict::Restart {
                    after: Duration::from_millis(200),
                    n: 2
                },
                Verdict::Restart {
                    after: Duration::from_millis(400),
                    n: 3
                },
                Verdict::LimitReached { n: 3 },
            ]
        );
        // Another process has its own count; past the window the count
        // starts again.
        assert!(matches!(
            r.failed("coordinator", t0),
            Verdict::Restart { n: 1, .. }
        ));
        assert!(matches!(
            r.failed("vehicle-2", t0 + Duration::from_secs(30)),
            Verdict::Restart { n: 1, .. }
        ));
        let mut never = Restarts::new(RestartPolicy::Never);
        assert_eq!(never.failed("vehicle-0", t0), Verdict::No);
    }

    #[test]
    fn the_last_error_line_is_the_processs_own_error() {
        let mut t = LogTail::default();
        for l in [
            "2026-12-16T10:00:00Z  INFO fleet_world::process: world up mode=\"lockstep\"",
            "world: cannot write /x/vehicles.csv: No space left on device (os error 28)",
        ] {
            t.lines.push_back(l.to_string());
        }
        assert_eq!(
            t.last_error_line().unwrap(),
            "world: cannot write /x/vehicles.csv: No space left on device (os error 28)"
        );
        let empty = LogTail::default();
        assert_eq!(empty.last_error_line(), None);
    }

    #[test]
    fn a_watchdog_finds_the_silent_process_only() {
        let mut w = Watchdog::new(Duration::from_millis(0));
        w.last
            .insert("vehicle-1".into(), Instant::now() - Duration::from_secs(1));
        w.last
            .insert("vehicle-2".into(), Instant::now() + Duration::from_secs(60));
        let hung: Vec<String> = w.hung().into_iter().map(|(n, _)| n).collect();
        assert_eq!(hung, ["vehicle-1"]);
    }
}
