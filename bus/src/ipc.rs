//! All iceoryx2 plumbing of the fleet, once: the fleet namespace (a config
//! prefix per fleet name), node creation, the services with their QoS,
//! publish + notify, wait + drain, liveness of peers and clean-up of dead
//! nodes. Nothing else in the workspace names an iceoryx2 type.
//!
//! Every pub-sub service is paired with an event service of the same name:
//! a publisher `notify()`s after each `send()`, a reader sleeps on the
//! listener with a timeout (no busy polling).

use fleet_common::scenario::MAX_VEHICLES;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

/// The bound of every message type (for code generic over messages).
pub use iceoryx2::prelude::ZeroCopySend;

mod error;
pub use error::{
    ConfigTomlError, FleetNameError, NodeCreateError, PortCreateError, ReceiveError, SendError,
    ServiceOpenError, WaitCause, WaitError,
};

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
    /// The host this process runs on when the fleet spans hosts (each host
    /// is an iceoryx2 domain of its own, bridged by the link tunnel).
    host: Option<String>,
    /// Node names that live on other hosts: their samples reach this
    /// domain through the link tunnel's node, and their nodes cannot be
    /// listed from here.
    remote: Vec<String>,
}

/// Liveness of a node as the file locks tell it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    pub name: String,
    pub alive: bool,
    /// iceoryx2's unique node id (what a sample's header names as sender).
    pub id: u128,
    /// The process that created the node.
    pub pid: Option<u32>,
}

impl Fleet {
    /// Validates the fleet name (1 to 32 of `A-Z a-z 0-9 _ -`) and builds
    /// its config (prefix `isofl_<name>_`).
    pub fn new(name: &str) -> Result<Fleet, FleetNameError> {
        if name.is_empty()
            || name.len() > 32
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(FleetNameError::Fleet(name.to_string()));
        }
        let mut config = Config::global_config().clone();
        let prefix = format!("isofl_{name}_");
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|e| FleetNameError::Prefix {
                prefix: prefix.clone(),
                cause: format!("{e:?}"),
            })?;
        Ok(Fleet {
            name: name.to_string(),
            config,
            host: None,
            remote: Vec::new(),
        })
    }

    /// The fleet's domain on host `host` (1 to 8 of `a-z 0-9`) when the
    /// fleet spans hosts: prefix `isofl_<name>_<host>.`, so that every
    /// host's resources still start with the fleet's own prefix.
    pub fn on_host(name: &str, host: &str) -> Result<Fleet, FleetNameError> {
        let mut f = Fleet::new(name)?;
        if host.is_empty()
            || host.len() > 8
            || !host
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit())
        {
            return Err(FleetNameError::Host(host.to_string()));
        }
        f.host = Some(host.to_string());
        let prefix = f.prefix();
        f.config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|e| FleetNameError::Prefix {
                prefix: prefix.clone(),
                cause: format!("{e:?}"),
            })?;
        Ok(f)
    }

    /// [`Fleet::new`], or [`Fleet::on_host`] when `host` is given.
    pub fn in_domain(name: &str, host: Option<&str>) -> Result<Fleet, FleetNameError> {
        match host {
            None => Fleet::new(name),
            Some(h) => Fleet::on_host(name, h),
        }
    }

    /// Declares the node names that run on other hosts.
    pub fn with_remote(mut self, names: Vec<String>) -> Fleet {
        self.remote = names;
        self
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// True if the node `name` runs on another host.
    pub fn is_remote(&self, name: &str) -> bool {
        self.remote.iter().any(|r| r == name)
    }

    /// The file-name prefix of every resource of this fleet (of this host's
    /// domain when the fleet spans hosts).
    pub fn prefix(&self) -> String {
        match &self.host {
            None => format!("isofl_{}_", self.name),
            Some(h) => format!("isofl_{}_{h}.", self.name),
        }
    }

    /// This domain's iceoryx2 configuration as TOML: what the link tunnel
    /// of this host reads (from `config/iceoryx2.toml` under its working
    /// directory) so that it joins exactly this domain.
    pub fn config_toml(&self) -> Result<String, ConfigTomlError> {
        Ok(toml::to_string(&self.config)?)
    }

    /// Creates a node named `node_name` (e.g. `world`, `vehicle-3`).
    pub fn node(&self, node_name: &str) -> Result<FleetNode, NodeCreateError> {
        let name = NodeName::new(node_name).map_err(|e| NodeCreateError::Name {
            name: node_name.to_string(),
            cause: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&self.config)
            .create::<ipc::Service>()
            .map_err(|cause| NodeCreateError::Create {
                node: node_name.to_string(),
                fleet: self.name.clone(),
                cause,
            })?;
        self.restrict_permissions();
        Ok(FleetNode {
            node,
            name: node_name.to_string(),
            linked: !self.remote.is_empty(),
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
                    pid: v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32),
                }),
                NodeState::Dead(v) => out.push(NodeInfo {
                    name: v
                        .details()
                        .as_ref()
                        .map(|d| d.name().to_string())
                        .unwrap_or_default(),
                    alive: false,
                    id: v.id().value(),
                    pid: v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32),
                }),
                _ => {}
            }
            CallbackProgression::Continue
        });
        out
    }

    /// Whether a node of that name is alive (a dead or missing node is not).
    /// A node on another host cannot be listed from here: it counts as
    /// alive, and its messages (or their absence) tell the rest.
    pub fn is_alive(&self, node_name: &str) -> bool {
        self.is_remote(node_name) || self.nodes().iter().any(|n| n.alive && n.name == node_name)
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

/// The user header of every sample: the sender's message layout
/// fingerprint ([`crate::msg::layout`]). A receiver drops (and counts) a
/// sample whose fingerprint is not its own: across hosts, a peer built for
/// another architecture, byte order or version.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("isocline_fleet::WireHeader::v1")]
pub struct WireHeader {
    pub layout: u64,
}

/// A process's node in the fleet.
pub struct FleetNode {
    node: Node<ipc::Service>,
    name: String,
    /// Some publishers are on other hosts (see [`Sub::wait`]).
    linked: bool,
}

impl FleetNode {
    pub fn name(&self) -> &str {
        &self.name
    }

    fn service_name(spec: &ServiceSpec) -> Result<ServiceName, ServiceOpenError> {
        ServiceName::new(spec.name).map_err(|e| ServiceOpenError::Name {
            service: spec.name,
            cause: format!("{e:?}"),
        })
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            ipc::Service,
            T,
            WireHeader,
        >,
        ServiceOpenError,
    > {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .publish_subscribe::<T>()
            .user_header::<WireHeader>()
            .max_publishers(spec.max_publishers)
            .max_subscribers(spec.max_subscribers)
            .subscriber_max_buffer_size(spec.buffer)
            .history_size(0)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|cause| ServiceOpenError::PubSub {
                service: spec.name,
                cause,
            })
    }

    fn event(
        &self,
        spec: &ServiceSpec,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, ServiceOpenError>
    {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .event()
            // The fleet notifies with the default event id only. Every
            // drain of a listener swaps each id's counter (256 by
            // default): about a microsecond a wake-up, a dozen a tick.
            .event_id_max_value(0)
            .max_notifiers(spec.max_publishers)
            .max_listeners(spec.max_subscribers)
            .max_nodes(PEERS + 8)
            .open_or_create()
            .map_err(|cause| ServiceOpenError::Event {
                service: spec.name,
                cause,
            })
    }

    /// Opens (or creates) both halves of a service without keeping ports:
    /// the launcher does this first so every service exists with its QoS.
    pub fn ensure_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<(), ServiceOpenError> {
        self.hold_service::<T>(spec).map(drop)
    }

    /// Creates both halves of a service with its QoS and keeps them open
    /// until the returned handle is dropped: on a host of a fleet that
    /// spans hosts, so the link tunnel finds the fleet's QoS instead of
    /// creating the service with its defaults.
    pub fn hold_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<HeldService, ServiceOpenError> {
        Ok(HeldService {
            _parts: vec![
                Box::new(self.pubsub::<T>(spec)?),
                Box::new(self.event(spec)?),
            ],
        })
    }

    /// [`Self::hold_service`] for the services named in `names`, of those a
    /// link carries (the fault services stay on the world's host: they
    /// serve lockstep only).
    pub fn hold_linked_services(
        &self,
        names: &[&str],
    ) -> Result<Vec<HeldService>, ServiceOpenError> {
        use crate::msg::{Command, Report, SetpointFrame, StatusMsg, TruthFrame};
        let mut v = Vec::new();
        for n in names {
            v.push(match *n {
                "truth" => self.hold_service::<TruthFrame>(&TRUTH)?,
                "report" => self.hold_service::<Report>(&REPORT)?,
                "setpoint" => self.hold_service::<SetpointFrame>(&SETPOINT)?,
                "command" => self.hold_service::<Command>(&COMMAND)?,
                "status" => self.hold_service::<StatusMsg>(&STATUS)?,
                other => return Err(ServiceOpenError::NotLinked(other.to_string())),
            });
        }
        Ok(v)
    }

    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Pub<T>, PortCreateError> {
        let ps = self.pubsub::<T>(spec)?;
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|cause| PortCreateError::Publisher {
                service: spec.name,
                cause,
            })?;
        let notifier = self
            .event(spec)?
            .notifier_builder()
            .create()
            .map_err(|cause| PortCreateError::Notifier {
                service: spec.name,
                cause,
            })?;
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
    ) -> Result<Sub<T>, PortCreateError> {
        let mut sub = self.quiet_subscriber(spec)?;
        sub.listener = Some(
            self.event(spec)?
                .listener_builder()
                .create()
                .map_err(|cause| PortCreateError::Listener {
                    service: spec.name,
                    cause,
                })?,
        );
        Ok(sub)
    }

    /// A subscriber without a listener: for a reader that only drains at
    /// times of its own choosing. Publishers then do not wake it (each
    /// listener costs the publisher a syscall per notification).
    pub fn quiet_subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<Sub<T>, PortCreateError> {
        let ps = self.pubsub::<T>(spec)?;
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(spec.buffer)
            .create()
            .map_err(|cause| PortCreateError::Subscriber {
                service: spec.name,
                cause,
            })?;
        Ok(Sub {
            subscriber,
            listener: None,
            name: spec.name,
            received: 0,
            foreign: 0,
            linked: self.linked,
        })
    }
}

/// Services kept open by [`FleetNode::hold_service`].
pub struct HeldService {
    _parts: Vec<Box<dyn std::any::Any>>,
}

/// Publisher + notifier of one service.
pub struct Pub<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, WireHeader>,
    notifier: Notifier<ipc::Service>,
    pub name: &'static str,
    pub sent: u64,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Pub<T> {
    /// Writes `value` into a loaned sample, sends it and wakes the readers.
    pub fn send(&mut self, value: &T) -> Result<(), SendError> {
        self.send_with_layout(value, crate::msg::layout::fingerprint())
    }

    /// [`Self::send`] with another layout fingerprint in the header: for
    /// tests of the refusal of a foreign peer.
    #[doc(hidden)]
    pub fn send_with_layout(&mut self, value: &T, layout: u64) -> Result<(), SendError> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|cause| SendError::Loan {
                service: self.name,
                cause,
            })?;
        *sample.user_header_mut() = WireHeader { layout };
        let sample = sample.write_payload(*value);
        sample.send().map_err(|cause| SendError::Send {
            service: self.name,
            cause,
        })?;
        self.notifier.notify().map_err(|cause| SendError::Notify {
            service: self.name,
            cause,
        })?;
        self.sent += 1;
        Ok(())
    }

    /// Unique id of this publisher (what receivers see as the sender).
    pub fn id(&self) -> u128 {
        self.publisher.id().value()
    }
}

/// Sleeps in `ppoll(2)` until `listener`'s socket is readable or `timeout`
/// passes: true if readable. A signal ends the sleep early and counts as
/// readable (a wake-up: the caller looks at its samples and its stop flag).
fn poll_readable(listener: &Listener<ipc::Service>, timeout: Duration) -> std::io::Result<bool> {
    // SAFETY: the descriptor belongs to the listener, which outlives the
    // call; ppoll only reads it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if rc >= 0 {
        return Ok(rc > 0);
    }
    let e = std::io::Error::last_os_error();
    if e.kind() == std::io::ErrorKind::Interrupted {
        Ok(true)
    } else {
        Err(e)
    }
}

/// How long a linked reader woken without a sample waits for it.
pub const RELAY_GRACE: Duration = Duration::from_millis(2);

/// Subscriber + listener of one service.
pub struct Sub<T: Debug + ZeroCopySend + Copy + 'static> {
    subscriber: Subscriber<ipc::Service, T, WireHeader>,
    listener: Option<Listener<ipc::Service>>,
    pub name: &'static str,
    pub received: u64,
    /// Samples dropped because their layout fingerprint is not ours (also
    /// counted in `received`, never handed to the caller).
    pub foreign: u64,
    linked: bool,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sub<T> {
    /// Sleeps until a notification arrives or `timeout` passes; false only
    /// when the whole timeout passed in silence. Pending notifications are
    /// consumed. A quiet subscriber sleeps for the whole timeout. A wait
    /// interrupted by a signal returns as a wake-up, never as an error.
    ///
    /// The sleep is a `ppoll(2)` on the listener's socket, then iceoryx2's
    /// non-blocking `try_wait` takes the notifications: two or three
    /// syscalls a wake-up. iceoryx2's own `timed_wait` makes seven (it switches the
    /// socket to blocking and back with two `fcntl` each way and sets its
    /// receive timeout with `setsockopt` before every wait), and a wake-up
    /// is what a tick of sleeping readers is made of (12 a tick at N = 5;
    /// a lockstep reader looks first, [`Self::wait_spinning`]).
    ///
    /// A wake-up with nothing to take (a notification another wait took
    /// already, or one iceoryx2 did not count) is a wake-up, not a quiet
    /// slice: taking it for silence made the callers list the nodes
    /// (milliseconds each) in the middle of a tick.
    pub fn wait(&self, timeout: Duration) -> Result<bool, WaitError> {
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(false);
        };
        let ready = poll_readable(listener, timeout).map_err(|e| WaitError {
            service: self.name,
            cause: WaitCause::Poll(e),
        })?;
        let n = match listener.try_wait(|_| {}) {
            Ok(n) => n,
            Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => 0,
            Err(cause) => {
                return Err(WaitError {
                    service: self.name,
                    cause: WaitCause::Listener(cause),
                })
            }
        };
        // `ppoll` says not ready only once the whole timeout has passed.
        let woken = ready || n > 0;
        if woken && self.linked {
            self.await_relayed_sample();
        }
        Ok(woken)
    }

    /// [`Self::wait`] for a reader whose sample is due right away (a
    /// lockstep hop: the sender is at work on it, or the rest of a batch is
    /// right behind the first): for up to `spin` it gives its CPU away
    /// (`sched_yield`) and looks for a sample without sleeping, and only
    /// then sleeps as [`Self::wait`] does. A yield runs whoever has work
    /// on this CPU, the sender among them; a reader found looking needs no
    /// wake-up, which on some hosts costs tens of microseconds. It looks
    /// at the subscriber's queue in shared memory rather than at the
    /// listener (a `try_wait` is a syscall or two per look); the sample's
    /// notification stays pending, so the sender's next ones make no
    /// syscall, and the next sleep takes them all at once.
    pub fn wait_spinning(&self, spin: Duration, timeout: Duration) -> Result<bool, WaitError> {
        if self.listener.is_none() || spin.is_zero() {
            return self.wait(timeout);
        }
        let start = std::time::Instant::now();
        while start.elapsed() < spin.min(timeout) {
            // The samples themselves, in shared memory: no syscall per
            // look. Their notifications stay queued; the next `wait`
            // takes them in one go.
            if self.subscriber.has_samples().unwrap_or(true) {
                return Ok(true);
            }
            std::thread::yield_now();
        }
        self.wait(timeout.saturating_sub(start.elapsed()))
    }

    /// The link tunnel relays a service's samples and its notifications
    /// through separate bridges, in an order of its own: a notification
    /// from another host can arrive a moment before its sample, and nothing
    /// wakes the reader again when the sample lands. So on a linked host a
    /// wake-up without a sample waits briefly for one: polled every 20 µs,
    /// at most [`RELAY_GRACE`] (the tunnel moves both in one pass, tens of
    /// microseconds apart).
    fn await_relayed_sample(&self) {
        let start = std::time::Instant::now();
        while !self.subscriber.has_samples().unwrap_or(true) && start.elapsed() < RELAY_GRACE {
            std::thread::sleep(Duration::from_micros(20)); // sync-ok: bounded wait for a relayed sample
        }
    }

    /// Receives every pending sample: `f(payload, sender's node id)`. A
    /// sample with another layout fingerprint is dropped and counted in
    /// `foreign` (the first one of each port is logged as an error).
    pub fn drain(&mut self, mut f: impl FnMut(&T, u128)) -> Result<usize, ReceiveError> {
        let mut n = 0;
        let ours = crate::msg::layout::fingerprint();
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let id = sample.header().node_id().value();
                    n += 1;
                    let theirs = sample.user_header().layout;
                    if theirs != ours {
                        if self.foreign == 0 {
                            tracing::error!(
                                service = self.name,
                                "refused a sample whose message layout fingerprint is {theirs:016x}, \
                                 ours is {ours:016x}: its sender was built for another architecture, \
                                 byte order or version of isocline-fleet (every host of a fleet must \
                                 run the same build for the same architecture)"
                            );
                        }
                        self.foreign += 1;
                        continue;
                    }
                    f(sample.payload(), id);
                }
                Ok(None) => break,
                Err(cause) => {
                    return Err(ReceiveError {
                        service: self.name,
                        cause,
                    })
                }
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
///
/// When the fleet spans hosts, a sample from another host arrives through
/// this host's link tunnel, with the tunnel's node as its sender: a name
/// that lives on another host is accepted only from a live link-tunnel
/// node of this domain (recognised by its process's executable), and a
/// local name never is.
pub struct Senders {
    fleet: Fleet,
    /// Live nodes of link tunnels in this domain.
    links: std::collections::HashSet<u128>,
    names: std::collections::HashMap<u128, String>,
    /// The first node seen under each name owns it (names are not unique).
    owner: std::collections::HashMap<String, u128>,
    last_refresh: Option<std::time::Instant>,
}

impl Senders {
    pub fn new(fleet: &Fleet) -> Self {
        Senders {
            fleet: fleet.clone(),
            links: Default::default(),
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
        self.links.clear();
        if !self.fleet.remote.is_empty() {
            for n in nodes.iter().filter(|n| n.alive && n.name.is_empty()) {
                if n.pid.is_some_and(is_link_process) {
                    self.links.insert(n.id);
                }
            }
        }
        for n in nodes.iter().filter(|n| n.alive) {
            self.owner.entry(n.name.clone()).or_insert(n.id);
        }
    }

    /// The name node `id` owns in this domain, if any (a sender on another
    /// host shows as its link tunnel, which owns no name).
    pub fn name_of(&mut self, id: u128) -> Option<String> {
        let find = |s: &Self| {
            s.owner
                .iter()
                .find(|(_, owner)| **owner == id)
                .map(|(name, _)| name.clone())
        };
        if let Some(n) = find(self) {
            return Some(n);
        }
        self.refresh();
        find(self)
    }

    /// True if node `id` is the owner of the name `expected` (for a name on
    /// another host: if `id` is this domain's link tunnel).
    pub fn is(&mut self, id: u128, expected: &str) -> bool {
        if self.fleet.is_remote(expected) {
            if self.links.contains(&id) {
                return true;
            }
            self.refresh();
            return self.links.contains(&id);
        }
        if self.owner.get(expected) == Some(&id) {
            return true;
        }
        self.refresh();
        self.owner.get(expected) == Some(&id)
    }
}

/// The executables of the iceoryx2 link over Zenoh a fleet accepts as
/// its hosts' tunnels: the fleet's own build of the link
/// (`tools/link-tunnel`) and upstream's command.
pub const LINK_TUNNEL_EXES: [&str; 2] = ["isofl-link-tunnel", "iox2-link-tunnel-zenoh"];

/// True if process `pid` runs a link tunnel's executable.
fn is_link_process(pid: u32) -> bool {
    std::fs::read_link(format!("/proc/{pid}/exe"))
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().to_string()))
        .is_some_and(|n| LINK_TUNNEL_EXES.contains(&n.as_str()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    const SPEC: ServiceSpec = ServiceSpec {
        name: "wait-test",
        max_publishers: 2,
        max_subscribers: 2,
        buffer: 8,
    };

    fn fleet(tag: &str) -> Fleet {
        Fleet::new(&format!("{tag}-{}", std::process::id())).expect("fleet name")
    }

    /// Nothing of `fleet` is left in shared memory once its nodes are gone.
    fn assert_clean(fleet: &Fleet) {
        fleet.remove_domain_if_unused();
        assert_eq!(fleet.leftover_files(), Vec::<PathBuf>::new());
    }

    /// Silence is a whole quiet timeout; a notification wakes the wait and
    /// is taken by it, with every one sent before it, so the next wait is
    /// quiet again.
    #[test]
    fn wait_wakes_on_a_notification_and_takes_it() {
        let fleet = fleet("wait");
        let node = fleet.node("waiter").expect("node");
        let mut tx = node.publisher::<u64>(&SPEC).expect("publisher");
        let mut rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
        let quiet = Duration::from_millis(30);
        let t = Instant::now();
        assert!(!rx.wait(quiet).expect("wait"), "woken with nothing sent");
        assert!(t.elapsed() >= quiet, "a quiet wait ended early");
        for v in 1..=3 {
            tx.send(&v).expect("send");
        }
        let t = Instant::now();
        assert!(rx.wait(Duration::from_secs(20)).expect("wait"));
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "woken at the timeout"
        );
        assert!(!rx.wait(quiet).expect("wait"), "a notification was left");
        let mut got = Vec::new();
        rx.drain(|v, _| got.push(*v)).expect("drain");
        assert_eq!(got, [1, 2, 3]);
        drop((tx, rx, node));
        assert_clean(&fleet);
    }

    /// A lockstep look: a sample already there ends it at once, without a
    /// sleep; its notification stays pending (so a sender's next ones make
    /// no syscall) and the next sleep takes it as a wake-up with nothing
    /// new; silence is the whole look and then the whole quiet sleep.
    #[test]
    fn a_look_finds_a_sample_without_sleeping_and_leaves_its_notification() {
        let fleet = fleet("look");
        let node = fleet.node("looker").expect("node");
        let mut tx = node.publisher::<u64>(&SPEC).expect("publisher");
        let mut rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
        let (spin, quiet) = (Duration::from_millis(20), Duration::from_millis(30));
        let t = Instant::now();
        assert!(
            !rx.wait_spinning(spin, quiet).expect("look"),
            "woken by nothing"
        );
        assert!(t.elapsed() >= quiet, "a quiet look ended early");
        tx.send(&7).expect("send");
        tx.send(&8).expect("send");
        assert!(rx
            .wait_spinning(spin, Duration::from_secs(20))
            .expect("look"));
        let mut got = Vec::new();
        rx.drain(|v, _| got.push(*v)).expect("drain");
        assert_eq!(got, [7, 8]);
        // The notifications of 7 and 8, untouched by the look.
        let t = Instant::now();
        assert!(
            rx.wait(Duration::from_secs(20)).expect("wait"),
            "no notification left"
        );
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "woken at the timeout"
        );
        assert!(
            !rx.wait(quiet).expect("wait"),
            "a notification was left twice"
        );
        drop((tx, rx, node));
        assert_clean(&fleet);
    }

    extern "C" fn ignore(_: libc::c_int) {}

    /// A signal ends a wait early, as a wake-up, never as an error.
    #[test]
    fn a_signal_ends_a_wait_as_a_wake_up() {
        // SAFETY: an empty handler for SIGUSR1, which nothing else in this
        // test binary uses.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = ignore as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            assert_eq!(libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut()), 0);
        }
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        let (id_tx, id_rx) = std::sync::mpsc::channel();
        std::thread::scope(|s| {
            s.spawn(|| {
                // The ports stay on the thread that made them.
                let fleet = fleet("wait-signal");
                let node = fleet.node("waiter").expect("node");
                let tx = node.publisher::<u64>(&SPEC).expect("publisher");
                let rx = node.subscriber::<u64>(&SPEC).expect("subscriber");
                // SAFETY: pthread_self has no preconditions.
                id_tx.send(unsafe { libc::pthread_self() }).expect("id");
                let t = Instant::now();
                let woken = rx.wait(Duration::from_secs(60));
                done_tx
                    .send((woken.map_err(|e| e.to_string()), t.elapsed()))
                    .expect("done");
                drop((tx, rx, node));
                assert_clean(&fleet);
            });
            let thread = id_rx.recv().expect("the waiter's id");
            let deadline = Instant::now() + Duration::from_secs(20);
            // Signal until the wait ends: one that lands before the thread
            // is in its wait is handled and the next one ends it.
            let (woken, took) = loop {
                // SAFETY: the thread is alive until it has sent its result.
                unsafe { libc::pthread_kill(thread, libc::SIGUSR1) };
                match done_rx.recv_timeout(Duration::from_millis(5)) {
                    Ok(r) => break r,
                    Err(_) if Instant::now() < deadline => continue,
                    Err(e) => panic!("the wait did not end on a signal: {e}"),
                }
            };
            assert_eq!(woken, Ok(true));
            assert!(took < Duration::from_secs(30), "ended at its timeout");
        });
    }
}
