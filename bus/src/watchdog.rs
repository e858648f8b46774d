//! The process side of the fleet's watchdog: every fleet process sends a
//! heartbeat from its loop, at most every [`HEARTBEAT_PERIOD`], and from
//! inside each of its waits. A process whose loop stops turning (stopped
//! by a signal, blocked in a driver, spinning) stops beating; the launcher
//! then declares it hung after `--hang-timeout` and kills it.
//!
//! A heartbeat is sent from the loop itself, never from a thread of its
//! own: a timer thread would go on beating for a loop that hangs.

use crate::ipc::{FleetNode, PortCreateError, Pub, HEARTBEAT};
use crate::msg::Heartbeat;
use std::time::{Duration, Instant};

/// How often a process's heartbeat is sent (at most).
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(100);

/// The shortest `--hang-timeout` the launcher accepts: several heartbeat
/// periods, so that one late beat is never taken for a hang.
pub const MIN_HANG_TIMEOUT: Duration = Duration::from_millis(500);

/// A process's heartbeat sender.
#[derive(Debug)]
pub struct Pulse {
    port: Pub<Heartbeat>,
    last: Option<Instant>,
    tick: u64,
    failed: bool,
}

impl Pulse {
    /// Opens the heartbeat port on `node`.
    pub fn open(node: &FleetNode) -> Result<Pulse, PortCreateError> {
        Ok(Pulse {
            port: node.publisher(&HEARTBEAT)?,
            last: None,
            tick: 0,
            failed: false,
        })
    }

    /// Notes the tick the process works on and beats if a period passed.
    pub fn at_tick(&mut self, tick: u64) {
        self.tick = self.tick.max(tick);
        self.beat();
    }

    /// Sends a heartbeat now, whenever the last one was: the last word
    /// before a stretch of work that does not beat (the world's end of
    /// run, which the launcher gives a grace once the beat says the last
    /// tick is done).
    pub fn beat_now(&mut self) {
        self.last = None;
        self.beat();
    }

    /// Sends a heartbeat if [`HEARTBEAT_PERIOD`] passed since the last one.
    /// A heartbeat that cannot be sent is logged once and otherwise
    /// ignored: it is advice to the launcher, never a reason to stop.
    pub fn beat(&mut self) {
        let now = Instant::now();
        if self.last.is_some_and(|l| now - l < HEARTBEAT_PERIOD) {
            return;
        }
        self.last = Some(now);
        let hb = Heartbeat {
            tick: self.tick,
            seq: self.port.sent,
        };
        if let Err(e) = self.port.send(&hb) {
            if !self.failed {
                tracing::warn!("heartbeat: {e}");
                self.failed = true;
            }
        }
    }
}
