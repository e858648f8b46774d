//! The fleet's services and the quality of service each is opened with:
//! who publishes, who subscribes and how many samples a subscriber keeps.

use fleet_common::scenario::MAX_VEHICLES;

/// Quality of service of one fleet service (both its pub-sub and event
/// halves). Everyone opens a service with the same spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSpec {
    pub name: &'static str,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    /// Per-connection subscriber buffer.
    pub buffer: usize,
}

/// Room for the scenario's vehicles, restarted ones and a few tools.
pub(super) const PEERS: usize = MAX_VEHICLES + 8;

/// Extra subscribers for watchers (the live bridge, `fleet top`): they
/// open quiet subscribers, never the fleet's own places. Publishers
/// overwrite a slow subscriber's oldest sample (iceoryx2's safe overflow,
/// on by default and never turned off here), so a watcher cannot make
/// them wait or fail.
const WATCHERS: usize = 4;

/// world → vehicles.
pub const TRUTH: ServiceSpec = ServiceSpec {
    name: "truth",
    max_publishers: 4,
    max_subscribers: PEERS + WATCHERS,
    buffer: 4,
};
/// vehicles → coordinator, world.
pub const REPORT: ServiceSpec = ServiceSpec {
    name: "report",
    max_publishers: PEERS,
    max_subscribers: 8 + WATCHERS,
    buffer: 16,
};
/// coordinator → vehicles.
pub const SETPOINT: ServiceSpec = ServiceSpec {
    name: "setpoint",
    max_publishers: 4,
    max_subscribers: PEERS,
    buffer: 4,
};
/// vehicles → world.
pub const COMMAND: ServiceSpec = ServiceSpec {
    name: "command",
    max_publishers: PEERS,
    max_subscribers: 8,
    buffer: 16,
};
/// coordinator → anyone.
pub const STATUS: ServiceSpec = ServiceSpec {
    name: "status",
    max_publishers: 4,
    max_subscribers: 16 + WATCHERS,
    buffer: 8,
};
/// world → launcher: holding before a fault's tick.
pub const FAULT: ServiceSpec = ServiceSpec {
    name: "fault",
    max_publishers: 4,
    max_subscribers: 8,
    buffer: 8,
};
/// launcher → world: the fault was injected.
pub const FAULT_ACK: ServiceSpec = ServiceSpec {
    name: "fault-ack",
    max_publishers: 4,
    max_subscribers: 8,
    buffer: 8,
};

/// every fleet process → launcher: the watchdog's heartbeats.
pub const HEARTBEAT: ServiceSpec = ServiceSpec {
    name: "heartbeat",
    max_publishers: PEERS,
    max_subscribers: 8,
    buffer: 4,
};

/// Every service of a fleet.
pub const ALL_SERVICES: [ServiceSpec; 8] = [
    TRUTH, REPORT, SETPOINT, COMMAND, STATUS, FAULT, FAULT_ACK, HEARTBEAT,
];
