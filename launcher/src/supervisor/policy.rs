//! `--restart-policy`: what happens to a vehicle or the coordinator that
//! dies or hangs unasked, with the restarts' backoff and limit.

use crate::options::UsageError;
use std::collections::{HashMap, VecDeque};
use std::time::{Duration, Instant};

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
}
