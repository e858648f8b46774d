//! All iceoryx2 plumbing of the fleet, once: the fleet namespace (a config
//! prefix per fleet name), node creation, the services with their QoS,
//! publish + notify, wait + drain, liveness of peers and clean-up of dead
//! nodes. Nothing else in the workspace names an iceoryx2 type.
//!
//! Every pub-sub service is paired with an event service of the same name:
//! a publisher `notify()`s after each `send()`, a reader sleeps on the
//! listener with a timeout (no busy polling).

use crate::scenario::MAX_VEHICLES;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

/// An IPC failure, with what was being done.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcError {
    pub what: String,
}

impl std::fmt::Display for IpcError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.what)
    }
}

impl std::error::Error for IpcError {}

fn err(what: impl Into<String>, e: impl Debug) -> IpcError {
    IpcError {
        what: format!("{}: {e:?}", what.into()),
    }
}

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
const PEERS: usize = MAX_VEHICLES + 8;

/// world → vehicles.
pub const TRUTH: ServiceSpec = ServiceSpec {
    name: "truth",
    max_publishers: 4,
    max_subscribers: PEERS,
    buffer: 4,
};
/// vehicles → coordinator, world.
pub const REPORT: ServiceSpec = ServiceSpec {
    name: "report",
    max_publishers: PEERS,
    max_subscribers: 8,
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
    max_subscribers: 16,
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

/// Every service of a fleet.
pub const ALL_SERVICES: [ServiceSpec; 7] =
    [TRUTH, REPORT, SETPOINT, COMMAND, STATUS, FAULT, FAULT_ACK];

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

/// A fleet's namespace: the iceoryx2 config whose prefix isolates it.
#[derive(Debug, Clone)]
pub struct Fleet {
    name: String,
    config: Config,
}

/// Liveness of a node as the file locks tell it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    pub name: String,
    pub alive: bool,
    /// iceoryx2's unique node id (what a sample's header names as sender).
    pub id: u128,
}

impl Fleet {
    /// Validates the fleet name (1 to 32 of `A-Z a-z 0-9 _ -`) and builds
    /// its config (prefix `isofl_<name>_`).
    pub fn new(name: &str) -> Result<Fleet, IpcError> {
        if name.is_empty()
            || name.len() > 32
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(IpcError {
                what: format!(
                    "invalid fleet name `{name}`: use 1 to 32 letters, digits, `_` or `-`"
                ),
            });
        }
        let mut config = Config::global_config().clone();
        let prefix = format!("isofl_{name}_");
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|e| err(format!("fleet prefix {prefix}"), e))?;
        Ok(Fleet {
            name: name.to_string(),
            config,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file-name prefix of every resource of this fleet.
    pub fn prefix(&self) -> String {
        format!("isofl_{}_", self.name)
    }

    /// Creates a node named `node_name` (e.g. `world`, `vehicle-3`).
    pub fn node(&self, node_name: &str) -> Result<FleetNode, IpcError> {
        let name =
            NodeName::new(node_name).map_err(|e| err(format!("node name {node_name}"), e))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&self.config)
            .create::<ipc::Service>()
            .map_err(|e| {
                err(
                    format!("cannot create node `{node_name}` in fleet `{}`", self.name),
                    e,
                )
            })?;
        self.restrict_permissions();
        Ok(FleetNode {
            node,
            name: node_name.to_string(),
        })
    }

    /// iceoryx2 creates its per-prefix node counter (`…global_mgmt` in
    /// /dev/shm) readable and writable by everyone; every other resource is
    /// the owner's only. Narrow it to the owner too (only the owner's
    /// processes belong to a fleet).
    fn restrict_permissions(&self) {
        use std::os::unix::fs::PermissionsExt;
        let prefix = self.prefix();
        let Ok(rd) = std::fs::read_dir("/dev/shm") else {
            return;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with(&prefix) && name.ends_with(".global_mgmt") {
                if let Ok(m) = e.metadata() {
                    if m.permissions().mode() & 0o077 != 0 {
                        let _ = std::fs::set_permissions(
                            e.path(),
                            std::fs::Permissions::from_mode(0o600),
                        );
                    }
                }
            }
        }
    }

    /// Every node of the fleet and whether its process is alive.
    pub fn nodes(&self) -> Vec<NodeInfo> {
        let mut out = Vec::new();
        let _ = Node::<ipc::Service>::list(&self.config, |state| {
            match state {
                NodeState::Alive(v) => out.push(NodeInfo {
                    name: v
                        .details()
                        .as_ref()
                        .map(|d| d.name().to_string())
                        .unwrap_or_default(),
                    alive: true,
                    id: v.id().value(),
                }),
                NodeState::Dead(v) => out.push(NodeInfo {
                    name: v
                        .details()
                        .as_ref()
                        .map(|d| d.name().to_string())
                        .unwrap_or_default(),
                    alive: false,
                    id: v.id().value(),
                }),
                _ => {}
            }
            CallbackProgression::Continue
        });
        out
    }

    /// Whether a node of that name is alive (a dead or missing node is not).
    pub fn is_alive(&self, node_name: &str) -> bool {
        self.nodes().iter().any(|n| n.alive && n.name == node_name)
    }

    /// Removes the stale resources of every dead node of the fleet
    /// (iceoryx2's clean-up after a SIGKILL); returns how many it removed.
    pub fn cleanup_dead_nodes(&self) -> usize {
        let mut dead = Vec::new();
        let _ = Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Dead(v) = state {
                dead.push(v);
            }
            CallbackProgression::Continue
        });
        let n = dead.len();
        for v in dead {
            let _ = v.try_remove_stale_resources();
        }
        n
    }

    /// Removes the fleet's last shared-memory file, iceoryx2's persistent
    /// per-prefix node counter (`…node.<version>.global_mgmt`), once no node
    /// of the fleet exists any more. Returns whether it removed it.
    ///
    /// The launcher calls this after its own node is gone and every process
    /// it started has exited; it refuses while any node (alive or dead) of
    /// the fleet is listed, which is iceoryx2's condition for the removal.
    pub fn remove_domain_if_unused(&self) -> bool {
        self.cleanup_dead_nodes();
        if !self.nodes().is_empty() {
            return false;
        }
        // SAFETY: no node of this prefix exists (checked just above), so no
        // process uses this iceoryx2 domain; that is the function's contract.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&self.config) }
            .unwrap_or(false)
    }

    /// Files of this fleet left in shared memory or iceoryx2's folder (for
    /// tests and the launcher's final check).
    pub fn leftover_files(&self) -> Vec<PathBuf> {
        let prefix = self.prefix();
        let mut out = Vec::new();
        let root = PathBuf::from(self.config.global.root_path().to_string());
        for dir in [PathBuf::from("/dev/shm"), root] {
            scan(&dir, &prefix, &mut out, 0);
        }
        out.sort();
        out
    }
}

fn scan(dir: &std::path::Path, prefix: &str, out: &mut Vec<PathBuf>, depth: usize) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with(prefix) {
            out.push(p);
        } else if depth < 4 && p.is_dir() {
            scan(&p, prefix, out, depth + 1);
        }
    }
}

/// A process's node in the fleet.
pub struct FleetNode {
    node: Node<ipc::Service>,
    name: String,
}

impl FleetNode {
    pub fn name(&self) -> &str {
        &self.name
    }

    fn service_name(spec: &ServiceSpec) -> Result<ServiceName, IpcError> {
        ServiceName::new(spec.name).map_err(|e| err(format!("service name {}", spec.name), e))
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        IpcError,
    > {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .publish_subscribe::<T>()
            .max_publishers(spec.max_publishers)
            .max_subscribers(spec.max_subscribers)
            .subscriber_max_buffer_size(spec.buffer)
            .history_size(0)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|e| err(format!("cannot open service `{}`", spec.name), e))
    }

    fn event(
        &self,
        spec: &ServiceSpec,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, IpcError> {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .event()
            .max_notifiers(spec.max_publishers)
            .max_listeners(spec.max_subscribers)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|e| err(format!("cannot open event service `{}`", spec.name), e))
    }

    /// Opens (or creates) both halves of a service without keeping ports:
    /// the launcher does this first so every service exists with its QoS.
    pub fn ensure_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<(), IpcError> {
        self.pubsub::<T>(spec)?;
        self.event(spec)?;
        Ok(())
    }

    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Pub<T>, IpcError> {
        let ps = self.pubsub::<T>(spec)?;
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| err(format!("cannot publish on `{}`", spec.name), e))?;
        let notifier = self
            .event(spec)?
            .notifier_builder()
            .create()
            .map_err(|e| err(format!("cannot notify on `{}`", spec.name), e))?;
        Ok(Pub {
            publisher,
            notifier,
            name: spec.name,
            sent: 0,
        })
    }

    /// A subscriber that can sleep until its publishers notify.
    pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Sub<T>, IpcError> {
        let mut sub = self.quiet_subscriber(spec)?;
        sub.listener = Some(
            self.event(spec)?
                .listener_builder()
                .create()
                .map_err(|e| err(format!("cannot listen on `{}`", spec.name), e))?,
        );
        Ok(sub)
    }

    /// A subscriber without a listener: for a reader that only drains at
    /// times of its own choosing. Publishers then do not wake it (each
    /// listener costs the publisher a syscall per notification).
    pub fn quiet_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Sub<T>, IpcError> {
        let ps = self.pubsub::<T>(spec)?;
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(spec.buffer)
            .create()
            .map_err(|e| err(format!("cannot subscribe to `{}`", spec.name), e))?;
        Ok(Sub {
            subscriber,
            listener: None,
            name: spec.name,
            received: 0,
            rejected: 0,
        })
    }
}

/// Publisher + notifier of one service.
pub struct Pub<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    pub name: &'static str,
    pub sent: u64,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Pub<T> {
    /// Writes `value` into a loaned sample, sends it and wakes the readers.
    pub fn send(&mut self, value: &T) -> Result<(), IpcError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(format!("loan on `{}`", self.name), e))?;
        let sample = sample.write_payload(*value);
        sample
            .send()
            .map_err(|e| err(format!("send on `{}`", self.name), e))?;
        self.notifier
            .notify()
            .map_err(|e| err(format!("notify on `{}`", self.name), e))?;
        self.sent += 1;
        Ok(())
    }

    /// Unique id of this publisher (what receivers see as the sender).
    pub fn id(&self) -> u128 {
        self.publisher.id().value()
    }
}

/// Subscriber + listener of one service.
pub struct Sub<T: Debug + ZeroCopySend + Copy + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    pub name: &'static str,
    pub received: u64,
    pub rejected: u64,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sub<T> {
    /// Sleeps until a notification arrives or `timeout` passes; false only
    /// when the whole timeout passed in silence. Pending notifications are
    /// consumed. A quiet subscriber sleeps for the whole timeout.
    ///
    /// iceoryx2's `timed_wait` sometimes returns at once with no event
    /// counted (at N = 32, after one lockstep tick in eight); that is a
    /// wake-up, not a quiet slice: taking it for silence made the callers
    /// list the nodes (milliseconds each) in the middle of a tick.
    pub fn wait(&self, timeout: Duration) -> Result<bool, IpcError> {
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(false);
        };
        let start = std::time::Instant::now();
        let n = listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| err(format!("wait on `{}`", self.name), e))?;
        Ok(n > 0 || start.elapsed() < timeout)
    }

    /// Receives every pending sample: `f(payload, sender's node id)`.
    pub fn drain(&mut self, mut f: impl FnMut(&T, u128)) -> Result<usize, IpcError> {
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let id = sample.header().node_id().value();
                    f(sample.payload(), id);
                    n += 1;
                }
                Ok(None) => break,
                Err(e) => return Err(err(format!("receive on `{}`", self.name), e)),
            }
        }
        self.received += n as u64;
        Ok(n)
    }
}

/// Monotonic clock in ns (CLOCK_MONOTONIC; the same clock in every process
/// of the machine, so latencies across processes are comparable).
pub fn monotonic_ns() -> u64 {
    use iceoryx2_bb_posix::clock::{ClockType, Time};
    Time::now_with_clock(ClockType::Monotonic)
        .map(|t| t.as_duration().as_nanos() as u64)
        .unwrap_or(0)
}

/// Who sent a message: maps a sample's node id to the node's name, so a
/// receiver can insist that `vehicle-3`'s report comes from the node named
/// `vehicle-3` (a rogue process in the fleet's namespace is refused even
/// when its values are plausible). Node names are looked up again when an
/// unknown id appears, at most every 20 ms.
pub struct Senders {
    fleet: Fleet,
    names: std::collections::HashMap<u128, String>,
    /// The first node seen under each name owns it (names are not unique).
    owner: std::collections::HashMap<String, u128>,
    last_refresh: Option<std::time::Instant>,
}

impl Senders {
    pub fn new(fleet: &Fleet) -> Self {
        Senders {
            fleet: fleet.clone(),
            names: Default::default(),
            owner: Default::default(),
            last_refresh: None,
        }
    }

    fn refresh(&mut self) {
        if self
            .last_refresh
            .is_some_and(|t| t.elapsed() < Duration::from_millis(20))
        {
            return;
        }
        self.last_refresh = Some(std::time::Instant::now());
        let nodes = self.fleet.nodes();
        // An owner whose node is gone (dead or removed) gives its name up.
        self.owner
            .retain(|_, id| nodes.iter().any(|n| n.id == *id && n.alive));
        self.names.clear();
        for n in nodes.iter().filter(|n| n.alive) {
            self.names.insert(n.id, n.name.clone());
        }
        for n in nodes.iter().filter(|n| n.alive) {
            self.owner.entry(n.name.clone()).or_insert(n.id);
        }
    }

    /// True if node `id` is the owner of the name `expected`.
    pub fn is(&mut self, id: u128, expected: &str) -> bool {
        if self.owner.get(expected) == Some(&id) {
            return true;
        }
        self.refresh();
        self.owner.get(expected) == Some(&id)
    }
}
