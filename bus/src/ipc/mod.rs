//! All iceoryx2 plumbing of the fleet, once: the fleet namespace (a config
//! prefix per fleet name), node creation, the services with their QoS,
//! publish + notify, wait + drain, liveness of peers and clean-up of dead
//! nodes. Nothing else in the workspace names an iceoryx2 type.
//!
//! Every pub-sub service is paired with an event service of the same name:
//! a publisher `notify()`s after each `send()`, a reader sleeps on the
//! listener with a timeout (no busy polling).

mod error;
mod fleet;
mod node;
mod ports;
mod senders;
mod spec;

use iceoryx2::prelude::*;

/// The bound of every message type (for code generic over messages).
pub use iceoryx2::prelude::ZeroCopySend;

pub use error::{
    ConfigTomlError, FleetNameError, IpcError, NodeCreateError, PortCreateError, ReceiveError,
    SendError, ServiceOpenError, WaitCause, WaitError,
};
pub use fleet::{Fleet, NodeInfo};
pub use node::{FleetNode, HeldService};
pub use ports::{Pub, Sub, WireHeader, RELAY_GRACE};
pub use senders::{Senders, LINK_TUNNEL_EXES};
pub use spec::{
    ServiceSpec, ALL_SERVICES, COMMAND, FAULT, FAULT_ACK, HEARTBEAT, REPORT, SETPOINT, STATUS,
    TRUTH,
};

/// Quiets iceoryx2's own logger (its warnings go through `tracing` at the
/// level RUST_LOG sets; below warnings by default).
pub fn init_iceoryx_logging() {
    let level = match std::env::var("RUST_LOG").unwrap_or_default().as_str() {
        s if s.contains("trace") => LogLevel::Trace,
        s if s.contains("debug") => LogLevel::Debug,
        _ => LogLevel::Error,
    };
    set_log_level(level);
}

/// True once SIGINT or SIGTERM arrived (iceoryx2 nodes install the
/// handler; the signal is latched here because iceoryx2 reports it once).
pub fn termination_requested() -> bool {
    use std::sync::atomic::{AtomicBool, Ordering};
    static TERMINATION: AtomicBool = AtomicBool::new(false);
    if iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
        TERMINATION.store(true, Ordering::Relaxed);
    }
    TERMINATION.load(Ordering::Relaxed)
}

/// Monotonic clock in ns (CLOCK_MONOTONIC; the same clock in every process
/// of the machine, so latencies across processes are comparable).
pub fn monotonic_ns() -> u64 {
    use iceoryx2_bb_posix::clock::{ClockType, Time};
    Time::now_with_clock(ClockType::Monotonic)
        .map(|t| t.as_duration().as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests;
