//! The launcher's side of the watchdog: when each watched process last
//! showed it was alive (its heartbeat), and which are silent too long.

use std::collections::HashMap;
use std::time::{Duration, Instant};

/// How long a freshly started process has for its first heartbeat, on top
/// of `--hang-timeout` (start-up: exec, node and port creation, the
/// terrain; tens of processes at once on a loaded machine).
pub const STARTUP_GRACE: Duration = Duration::from_secs(10);

/// How long the world has, past `--hang-timeout`, once its heartbeat says
/// it is at its last tick: it then measures the whole run (the metrics keep
/// every tick's sample) and writes its files without beating. A fixed part,
/// and a part per tick of the run: 24 days at dt = 0.1 s (20.7 M ticks)
/// get 114 s.
pub const FINISH_GRACE: Duration = Duration::from_secs(10);
/// See [`FINISH_GRACE`].
pub const FINISH_GRACE_PER_TICK: Duration = Duration::from_micros(5);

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

    /// A heartbeat of `name` that says it is finishing: its next one is due
    /// within the timeout plus `grace`.
    pub fn heard_finishing(&mut self, name: &str, grace: Duration) {
        if let Some(t) = self.last.get_mut(name) {
            *t = Instant::now() + grace;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watchdog_finds_the_silent_process_only() {
        let mut w = Watchdog::new(Duration::from_millis(0));
        w.last
            .insert("vehicle-1".into(), Instant::now() - Duration::from_secs(1));
        w.last
            .insert("vehicle-2".into(), Instant::now() + Duration::from_secs(60));
        let hung: Vec<String> = w.hung().into_iter().map(|(n, _)| n).collect();
        assert_eq!(hung, ["vehicle-1"]);
        // A process that said it is finishing has its grace.
        w.heard_finishing("vehicle-1", Duration::from_secs(60));
        assert!(w.hung().is_empty());
    }
}
