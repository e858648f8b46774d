//! `--restart-policy`: what happens to a vehicle or the coordinator that
//! dies or hangs unasked, with the restarts' backoff and limit.

use crate::options::UsageError;
use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

/// `--restart-policy`: what happens to a vehicle or the coordinator that
/// dies or hangs without having been told to, or is killed by `--kill`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RestartPolicy {
    /// Nothing: a process killed from outside or hung is a fault the
    /// fleet survives; one that exits with an error fails the run.
    Never,
    /// The default: a process the watchdog killed for hanging is
    /// restarted (a stall it would otherwise have come back from is not
    /// made a loss), within the same limits as `on-failure`; deaths and
    /// `--kill` as with [`RestartPolicy::Never`].
    OnHang { max: u32, window: Duration },
    /// Restart it, whether it hung, died or was killed by `--kill`, at most
    /// `max` times within any `window` (systemd's `StartLimitBurst` /
    /// `StartLimitIntervalSec`); beyond that, as [`RestartPolicy::Never`].
    OnFailure { max: u32, window: Duration },
}

/// Why a process is gone, for the policy to judge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gone {
    /// The watchdog killed it: no heartbeat within `--hang-timeout`.
    Hung,
    /// It died unasked: a crash, an error exit, a kill from outside.
    Died,
    /// `--kill` killed it.
    Killed,
}

impl RestartPolicy {
    /// Restarts within the window when `on-failure` names no limit.
    pub const DEFAULT_MAX: u32 = 5;
    /// The window when `on-failure` names none, s.
    pub const DEFAULT_WINDOW_S: f64 = 60.0;

    /// Parses `never`, `on-hang` or `on-failure`, each of the last two
    /// optionally with `:MAX` or `:MAX/WINDOW` (WINDOW in seconds).
    pub fn parse(s: &str) -> Result<RestartPolicy, UsageError> {
        let bad = || {
            UsageError(format!(
                "--restart-policy {s}: expected never, on-hang, on-failure, or on-hang/on-failure:MAX or :MAX/WINDOW (e.g. on-failure:3/30)"
            ))
        };
        let (name, limit) = match s.split_once(':') {
            Some((n, l)) => (n, Some(l)),
            None => (s, None),
        };
        let (max, window) = match limit {
            None => (Self::DEFAULT_MAX, Self::DEFAULT_WINDOW_S),
            Some(limit) => {
                let (max, window) = match limit.split_once('/') {
                    Some((m, w)) => (m, Some(w)),
                    None => (limit, None),
                };
                let max: u32 = max.trim().parse().map_err(|_| bad())?;
                let window = match window {
                    Some(w) => w.trim().parse::<f64>().map_err(|_| bad())?,
                    None => Self::DEFAULT_WINDOW_S,
                };
                (max, window)
            }
        };
        if !(window.is_finite() && window > 0.0 && window <= 1e6) {
            return Err(bad());
        }
        let window = Duration::from_secs_f64(window);
        match name {
            "never" if limit.is_none() => Ok(RestartPolicy::Never),
            "on-hang" => Ok(RestartPolicy::OnHang { max, window }),
            "on-failure" => Ok(RestartPolicy::OnFailure { max, window }),
            _ => Err(bad()),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            RestartPolicy::Never => "never".into(),
            RestartPolicy::OnHang { max, window } => {
                format!("on-hang:{max}/{}", window.as_secs_f64())
            }
            RestartPolicy::OnFailure { max, window } => {
                format!("on-failure:{max}/{}", window.as_secs_f64())
            }
        }
    }

    /// The limits of a policy that restarts a process gone as `why`.
    fn limits(&self, why: Gone) -> Option<(u32, Duration)> {
        match (*self, why) {
            (RestartPolicy::OnFailure { max, window }, _)
            | (RestartPolicy::OnHang { max, window }, Gone::Hung) => Some((max, window)),
            _ => None,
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
    /// The policy does not restart a process gone this way.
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

    /// Decides on process `name`, gone at `now` as `why`, and counts the
    /// restart if there is one.
    pub fn failed(&mut self, name: &str, now: Instant, why: Gone) -> Verdict {
        let Some((max, window)) = self.policy.limits(why) else {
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
            RestartPolicy::parse("on-hang:4/20").unwrap(),
            RestartPolicy::OnHang {
                max: 4,
                window: Duration::from_secs(20)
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
            "never:3",
            "on-hang:x",
        ] {
            let e = RestartPolicy::parse(bad).unwrap_err().0;
            assert!(
                e.contains("expected never, on-hang, on-failure"),
                "{bad}: {e}"
            );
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
            .map(|k| r.failed("vehicle-2", t0 + Duration::from_secs(k), Gone::Died))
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
            r.failed("coordinator", t0, Gone::Killed),
            Verdict::Restart { n: 1, .. }
        ));
        assert!(matches!(
            r.failed("vehicle-2", t0 + Duration::from_secs(30), Gone::Hung),
            Verdict::Restart { n: 1, .. }
        ));
        let mut never = Restarts::new(RestartPolicy::Never);
        for why in [Gone::Hung, Gone::Died, Gone::Killed] {
            assert_eq!(never.failed("vehicle-0", t0, why), Verdict::No);
        }
        // The default restarts a hung process only.
        let mut on_hang = Restarts::new(RestartPolicy::parse("on-hang").unwrap());
        assert_eq!(on_hang.failed("vehicle-0", t0, Gone::Died), Verdict::No);
        assert_eq!(on_hang.failed("vehicle-0", t0, Gone::Killed), Verdict::No);
        assert!(matches!(
            on_hang.failed("vehicle-0", t0, Gone::Hung),
            Verdict::Restart { n: 1, .. }
        ));
    }
}
