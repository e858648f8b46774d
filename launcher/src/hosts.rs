//! A fleet across hosts (`--hosts SPEC`): each host is an iceoryx2 domain
//! of its own (prefix `isofl_<fleet>_<host>.`), bridged to the others by
//! one `iox2-link-tunnel-zenoh` per host. Host 0 holds the world and is
//! the hub: its tunnel is a Zenoh router that listens on its links, every
//! other host's tunnel is a Zenoh client that connects to it.
//!
//! On one machine the hosts are network namespaces (`isofl-<tag>-<k>`),
//! each linked to the hub's namespace by a veth pair (10.77.k.1 on the hub,
//! 10.77.k.2 on host k); nothing reaches the machine's own network. Where
//! namespaces cannot be made (no root, no `ip`), the hosts share the
//! loopback network and are separate iceoryx2 domains only; the launcher
//! says so. Everything made here is removed when [`HostRun`] is dropped:
//! tunnels stopped, namespaces (and their veths) deleted.

use crate::fault::Target;
use crate::options::UsageError;
use fleet_bus::ipc::{self, Fleet, FleetNode, HeldService};
use fleet_bus::process;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Which processes run on which host; host 0 holds the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub hosts: Vec<Vec<Target>>,
}

impl Layout {
    /// Parses `split` or `world+coordinator/0+1/2/each`.
    pub fn parse(spec: &str, vehicles: usize) -> Result<Layout, UsageError> {
        let bad = |why: String| UsageError(format!("--hosts {spec}: {why}"));
        let spec_t = spec.trim();
        let text = if spec_t == "split" {
            "world+coordinator/each"
        } else {
            spec_t
        };
        let mut hosts: Vec<Vec<Target>> = Vec::new();
        let mut each = false;
        for group in text.split('/') {
            let group = group.trim();
            if group == "each" {
                if each {
                    return Err(bad("`each` appears twice".into()));
                }
                each = true;
                hosts.push(Vec::new()); // filled below
                continue;
            }
            let mut members = Vec::new();
            for m in group.split('+').map(str::trim) {
                let t = match m {
                    "world" => Target::World,
                    "coordinator" => Target::Coordinator,
                    "" => return Err(bad("an empty host (two `/` or `+` in a row?)".into())),
                    "each" => return Err(bad("`each` stands alone between `/`".into())),
                    id => {
                        let i: usize = id.parse().map_err(|_| {
                            bad(format!(
                                "`{id}` is not `world`, `coordinator`, a vehicle id or `each`"
                            ))
                        })?;
                        if i >= vehicles {
                            return Err(bad(format!(
                                "vehicle {i} does not exist (the fleet has vehicles 0..{})",
                                vehicles - 1
                            )));
                        }
                        Target::Vehicle(i)
                    }
                };
                if members.contains(&t) || hosts.iter().any(|h| h.contains(&t)) {
                    return Err(bad(format!("{} is placed twice", t.label())));
                }
                members.push(t);
            }
            hosts.push(members);
        }
        if each {
            let at = hosts.iter().position(Vec::is_empty).expect("each slot");
            let rest: Vec<Vec<Target>> = (0..vehicles)
                .map(Target::Vehicle)
                .filter(|t| !hosts.iter().any(|h| h.contains(t)))
                .map(|t| vec![t])
                .collect();
            hosts.splice(at..at + 1, rest);
        }
        let placed = |t: &Target| hosts.iter().any(|h| h.contains(t));
        let mut missing: Vec<String> = [Target::World, Target::Coordinator]
            .into_iter()
            .chain((0..vehicles).map(Target::Vehicle))
            .filter(|t| !placed(t))
            .map(|t| t.label())
            .collect();
        if !missing.is_empty() {
            missing.truncate(6);
            return Err(bad(format!(
                "not placed: {} (name every process, or end with `/each`)",
                missing.join(", ")
            )));
        }
        // The world's host first: it is the hub.
        let w = hosts
            .iter()
            .position(|h| h.contains(&Target::World))
            .expect("placed");
        hosts.swap(0, w);
        if hosts.len() < 2 {
            return Err(bad("only one host; drop --hosts to run on one host".into()));
        }
        if hosts.len() > 200 {
            return Err(bad(format!("{} hosts; at most 200", hosts.len())));
        }
        Ok(Layout { hosts })
    }

    pub fn host_name(k: usize) -> String {
        format!("h{k}")
    }

    pub fn host_of(&self, t: Target) -> usize {
        self.hosts
            .iter()
            .position(|h| h.contains(&t))
            .expect("every process is placed")
    }

    /// Node names of the fleet's processes that are not on host `k`.
    pub fn remote_of(&self, k: usize) -> Vec<String> {
        self.hosts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .flat_map(|(_, h)| h.iter().map(|t| t.label()))
            .collect()
    }

    /// The linked services host `k` reads and writes: (reads, writes).
    fn traffic(&self, k: usize) -> (Vec<&'static str>, Vec<&'static str>) {
        let (mut r, mut w) = (Vec::new(), Vec::new());
        for t in &self.hosts[k] {
            let (reads, writes): (&[&str], &[&str]) = match t {
                // The world reads reports and the status for the run directory.
                Target::World => (&["command", "report", "status"], &["truth"]),
                Target::Coordinator => (&["report", "truth"], &["setpoint", "status"]),
                Target::Vehicle(_) => (&["truth", "setpoint"], &["report", "command"]),
            };
            r.extend_from_slice(reads);
            w.extend_from_slice(writes);
        }
        if k == 0 {
            r.push("status"); // the launcher's progress line
        }
        r.sort();
        r.dedup();
        w.sort();
        w.dedup();
        (r, w)
    }

    /// The services host `k`'s tunnel bridges: those it reads or writes.
    pub fn bridged(&self, k: usize) -> Vec<&'static str> {
        let (mut r, w) = self.traffic(k);
        r.extend(w);
        r.sort();
        r.dedup();
        r
    }

    /// The services host `k` writes that another host reads: its tunnel
    /// wakes on their notifications.
    pub fn outbound(&self, k: usize) -> Vec<&'static str> {
        let (_, w) = self.traffic(k);
        w.into_iter()
            .filter(|s| (0..self.hosts.len()).any(|j| j != k && self.traffic(j).0.contains(s)))
            .collect()
    }

    /// One line per host, for the log and the summary.
    pub fn describe(&self) -> Vec<String> {
        self.hosts
            .iter()
            .enumerate()
            .map(|(k, h)| {
                let m: Vec<String> = h.iter().map(|t| t.label()).collect();
                format!("{}: {}", Self::host_name(k), m.join(" + "))
            })
            .collect()
    }
}

/// Which build of the iceoryx2 link over Zenoh each host runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TunnelKind {
    /// `isofl-link-tunnel` (tools/link-tunnel): upstream's engine,
    /// discovering on a timer.
    Fleet,
    /// Upstream's `iox2-link-tunnel-zenoh`, discovering on every wake-up.
    Upstream,
}

/// The pinned upstream tunnel: crate and version.
pub const TUNNEL_CRATE: &str = "iceoryx2-integrations-zenoh-link-tunnel-cli";
pub const TUNNEL_VERSION: &str = "0.10.0";

impl TunnelKind {
    pub fn parse(s: &str) -> Result<TunnelKind, UsageError> {
        match s {
            "isofl" => Ok(TunnelKind::Fleet),
            "upstream" => Ok(TunnelKind::Upstream),
            _ => Err(UsageError(format!(
                "--link {s}: expected isofl (the fleet's build of the link, the default) or upstream (iox2-link-tunnel-zenoh)"
            ))),
        }
    }

    pub fn exe_name(&self) -> &'static str {
        match self {
            TunnelKind::Fleet => ipc::LINK_TUNNEL_EXES[0],
            TunnelKind::Upstream => ipc::LINK_TUNNEL_EXES[1],
        }
    }

    /// Where the executable is, installing it into the tools folder on
    /// first use (`cargo install --locked`, pinned versions).
    pub fn exe(&self) -> Result<PathBuf, HostError> {
        self.exe_in(&project_root())
    }

    /// [`Self::exe`] for the workspace at `root`.
    pub fn exe_in(&self, root: &Path) -> Result<PathBuf, HostError> {
        let tools = root.join(".tools");
        let install = tools.join(format!("{}-{TUNNEL_VERSION}", self.exe_name()));
        let exe = install.join("bin").join(self.exe_name());
        if exe.is_file() {
            return Ok(exe);
        }
        std::fs::create_dir_all(&tools).map_err(file_err(&tools))?;
        // One installer at a time (tests start several fleets at once).
        let lock_path = tools.join("install.lock");
        let lock = File::create(&lock_path).map_err(file_err(&lock_path))?;
        // SAFETY: flock(2) on a descriptor we own; released when `lock` closes.
        unsafe {
            use std::os::fd::AsRawFd;
            libc::flock(lock.as_raw_fd(), libc::LOCK_EX);
        }
        if exe.is_file() {
            return Ok(exe);
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let log_path = tools.join(format!("install-{}.log", self.exe_name()));
        eprintln!(
            "installing the link tunnel {} into {} (first use only, about 5 minutes on 2 cores; log: {})",
            self.exe_name(),
            install.display(),
            log_path.display()
        );
        let log = File::create(&log_path).map_err(file_err(&log_path))?;
        let log2 = log.try_clone().map_err(file_err(&log_path))?;
        let mut cmd = Command::new(&cargo);
        cmd.args(["install", "--locked", "--root"]).arg(&install);
        match self {
            TunnelKind::Fleet => {
                let src = root.join("tools").join("link-tunnel");
                cmd.arg("--path").arg(src);
            }
            TunnelKind::Upstream => {
                cmd.args([TUNNEL_CRATE, "--version", TUNNEL_VERSION]);
            }
        }
        // Keep the build between installs (a second tunnel reuses it).
        cmd.arg("--target-dir").arg(tools.join("build"));
        let st = cmd
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(log2)
            .status()
            .map_err(|source| HostError::Exec {
                program: format!("{cargo} install"),
                source,
            })?;
        drop(lock);
        if !st.success() || !exe.is_file() {
            return Err(HostError::Install {
                exe: self.exe_name(),
                status: st,
                log: log_path,
            });
        }
        Ok(exe)
    }
}

/// Why the hosts of a fleet could not be set up or changed.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    #[error("{}: {source}", path.display())]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot run `{program}`: {source}")]
    Exec {
        program: String,
        source: std::io::Error,
    },
    #[error("`ip {args}` failed: {stderr}")]
    Ip { args: String, stderr: String },
    #[error("installing the link tunnel {exe} failed ({status}); see {}", log.display())]
    Install {
        exe: &'static str,
        status: std::process::ExitStatus,
        log: PathBuf,
    },
    #[error("the link tunnel of host {host} exited ({status}); see {}", log.display())]
    TunnelExited {
        host: String,
        status: std::process::ExitStatus,
        log: PathBuf,
    },
    #[error("no free TCP port on 127.0.0.1: {0}")]
    NoPort(std::io::Error),
    #[error("the hosts' iceoryx2 domains: {0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
}

fn file_err(path: &Path) -> impl FnOnce(std::io::Error) -> HostError + '_ {
    move |source| HostError::File {
        path: path.to_path_buf(),
        source,
    }
}

/// The workspace: `$ISOFL_ROOT`, else two levels above `target/<profile>`
/// where the launcher runs from.
pub fn project_root() -> PathBuf {
    if let Ok(p) = std::env::var("ISOFL_ROOT") {
        return PathBuf::from(p);
    }
    let bin = super::procs::bin_dir();
    bin.parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The hosts' network.
#[derive(Debug)]
pub enum Net {
    /// One namespace per host, `names[k]`.
    Netns { names: Vec<String> },
    /// Every host on the loopback network; the hub listens on `port`.
    Loopback { port: u16 },
}

const ZENOH_PORT: u16 = 7447;

fn run_ip(args: &[&str]) -> Result<(), HostError> {
    let out = Command::new("ip")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| HostError::Exec {
            program: "ip".into(),
            source,
        })?;
    if out.status.success() {
        Ok(())
    } else {
        Err(HostError::Ip {
            args: args.join(" "),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        })
    }
}

/// A short tag of the fleet name for namespace names.
fn tag(fleet: &str) -> String {
    format!(
        "{:08x}",
        fleet_bus::msg::layout::fnv1a(fleet.as_bytes()) as u32
    )
}

/// The namespace of host `k` of fleet `fleet`.
pub fn netns_name(fleet: &str, k: usize) -> String {
    format!("isofl-{}-{k}", tag(fleet))
}

/// Namespaces of this fleet left by a launcher that was SIGKILLed.
pub fn stale_namespaces(fleet: &str) -> Vec<String> {
    let prefix = format!("isofl-{}-", tag(fleet));
    let mut v: Vec<String> = std::fs::read_dir("/var/run/netns")
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

impl Net {
    /// Sets up `hosts` namespaces linked to the hub's, or says why not.
    fn netns(fleet: &str, hosts: usize) -> Result<Net, HostError> {
        for stale in stale_namespaces(fleet) {
            tracing::info!(netns = stale, "removing a namespace left by an earlier run");
            let _ = run_ip(&["netns", "del", &stale]);
        }
        let names: Vec<String> = (0..hosts).map(|k| netns_name(fleet, k)).collect();
        let mut made = Vec::new();
        let result = (|| {
            for n in &names {
                run_ip(&["netns", "add", n])?;
                made.push(n.clone());
                run_ip(&["-n", n, "link", "set", "lo", "up"])?;
            }
            let hub = &names[0];
            for (k, n) in names.iter().enumerate().skip(1) {
                let hub_if = format!("l{k}");
                run_ip(&[
                    "-n", hub, "link", "add", &hub_if, "type", "veth", "peer", "name", "l0",
                    "netns", n,
                ])?;
                let hub_addr = format!("10.77.{k}.1/24");
                let host_addr = format!("10.77.{k}.2/24");
                run_ip(&["-n", hub, "addr", "add", &hub_addr, "dev", &hub_if])?;
                run_ip(&["-n", n, "addr", "add", &host_addr, "dev", "l0"])?;
                run_ip(&["-n", hub, "link", "set", &hub_if, "up"])?;
                run_ip(&["-n", n, "link", "set", "l0", "up"])?;
            }
            Ok(())
        })();
        match result {
            Ok(()) => Ok(Net::Netns { names }),
            Err(e) => {
                for n in made {
                    let _ = run_ip(&["netns", "del", &n]);
                }
                Err(e)
            }
        }
    }

    fn loopback() -> Result<Net, HostError> {
        let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(HostError::NoPort)?;
        let port = l.local_addr().map_err(HostError::NoPort)?.port();
        Ok(Net::Loopback { port })
    }

    /// The namespace file of host `k` (None on loopback).
    pub fn netns_path(&self, k: usize) -> Option<PathBuf> {
        match self {
            Net::Netns { names } => Some(Path::new("/var/run/netns").join(&names[k])),
            Net::Loopback { .. } => None,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Net::Netns { .. } => "netns",
            Net::Loopback { .. } => "loopback",
        }
    }

    /// The Zenoh configuration of host `k`'s tunnel (JSON5).
    fn zenoh_config(&self, k: usize, hosts: usize) -> String {
        let (mode, listen, connect): (&str, Vec<String>, Vec<String>) = match (self, k) {
            (Net::Netns { .. }, 0) => (
                "router",
                (1..hosts)
                    .map(|j| format!("tcp/10.77.{j}.1:{ZENOH_PORT}"))
                    .collect(),
                vec![],
            ),
            (Net::Netns { .. }, k) => (
                "client",
                vec![],
                vec![format!("tcp/10.77.{k}.1:{ZENOH_PORT}")],
            ),
            (Net::Loopback { port }, 0) => {
                ("router", vec![format!("tcp/127.0.0.1:{port}")], vec![])
            }
            (Net::Loopback { port }, _) => {
                ("client", vec![], vec![format!("tcp/127.0.0.1:{port}")])
            }
        };
        let list = |v: &[String]| {
            v.iter()
                .map(|e| format!("\"{e}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            r#"{{
  mode: "{mode}",
  listen: {{ endpoints: [{}] }},
  connect: {{ endpoints: [{}], timeout_ms: -1, exit_on_failure: false }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  adminspace: {{ enabled: false }},
  metadata: {{ name: "isocline-fleet-{}" }},
}}
"#,
            list(&listen),
            list(&connect),
            Layout::host_name(k)
        )
    }

    /// Takes host `k`'s link down (true) or up (false).
    fn set_link(&self, k: usize, down: bool) -> Result<(), HostError> {
        match self {
            Net::Netns { names } => run_ip(&[
                "-n",
                &names[k],
                "link",
                "set",
                "l0",
                if down { "down" } else { "up" },
            ]),
            Net::Loopback { .. } => Ok(()),
        }
    }

    fn teardown(&mut self) {
        if let Net::Netns { names } = self {
            for n in names.drain(..) {
                if let Err(e) = run_ip(&["netns", "del", &n]) {
                    tracing::warn!(netns = n, error = %e, "cannot delete the namespace");
                }
            }
        }
    }
}

/// Where one process runs when the fleet spans hosts.
#[derive(Debug, Clone)]
pub struct Placement {
    pub host: String,
    pub netns: Option<PathBuf>,
    pub remote: Vec<String>,
}

/// One host's link tunnel.
struct Tunnel {
    kind: TunnelKind,
    child: Option<Child>,
    /// CPU seconds of the tunnel processes that have stopped.
    cpu_s: f64,
    /// The services it bridges, and those whose local notifications wake it.
    allow: Vec<&'static str>,
    wake_on: Vec<&'static str>,
    dir: PathBuf,
    log: PathBuf,
    netns: Option<PathBuf>,
}

/// Everything a fleet across hosts sets up, torn down on drop.
pub struct HostRun {
    pub layout: Layout,
    pub net: Net,
    exe: PathBuf,
    tunnels: Vec<Tunnel>,
    /// Per non-hub host: the launcher's node and the services it holds
    /// open (the hub's are held on the launcher's own node).
    held: Vec<(FleetNode, Vec<HeldService>)>,
    hub_held: Vec<HeldService>,
    domains: Vec<Fleet>,
    /// Hosts currently cut off (by `--cut` or a tunnel that died).
    cut: Vec<bool>,
}

/// The host domains of fleet `name` (h0 = the hub).
pub fn domains(name: &str, layout: &Layout) -> Result<Vec<Fleet>, HostError> {
    (0..layout.hosts.len())
        .map(|k| {
            Fleet::on_host(name, &Layout::host_name(k))
                .map(|f| f.with_remote(layout.remote_of(k)))
                .map_err(|e| HostError::Ipc(Box::new(e)))
        })
        .collect()
}

impl HostRun {
    /// Sets up the network, holds every linked service with its QoS in
    /// every domain, and starts one tunnel per host. `hub_node` is the
    /// launcher's node in the hub's domain.
    pub fn start(
        fleet: &str,
        layout: Layout,
        net_choice: &str,
        kind: TunnelKind,
        out: &Path,
        hub_node: &FleetNode,
    ) -> Result<HostRun, HostError> {
        let exe = kind.exe()?;
        let hosts = layout.hosts.len();
        let net = match net_choice {
            "netns" => Net::netns(fleet, hosts)?,
            "loopback" => Net::loopback()?,
            _ => match Net::netns(fleet, hosts) {
                Ok(n) => n,
                Err(why) => {
                    eprintln!(
                        "note: cannot make network namespaces ({why}); the hosts share the loopback network and are separate iceoryx2 domains only"
                    );
                    Net::loopback()?
                }
            },
        };
        let domains = domains(fleet, &layout)?;
        let mut run = HostRun {
            layout,
            net,
            exe,
            tunnels: Vec::new(),
            held: Vec::new(),
            hub_held: Vec::new(),
            domains,
            cut: vec![false; hosts],
        };
        fn e(e: impl std::error::Error + Send + Sync + 'static) -> HostError {
            HostError::Ipc(Box::new(e))
        }
        run.hub_held = hub_node
            .hold_linked_services(&run.layout.bridged(0))
            .map_err(e)?;
        for (k, d) in run.domains.iter().enumerate().skip(1) {
            d.cleanup_dead_nodes();
            let node = d.node(process::LAUNCHER_NODE).map_err(e)?;
            let held = node
                .hold_linked_services(&run.layout.bridged(k))
                .map_err(e)?;
            run.held.push((node, held));
        }
        let link_dir = out.join("link");
        for k in 0..hosts {
            let dir = link_dir.join(Layout::host_name(k));
            let cfg = dir.join("config");
            std::fs::create_dir_all(&cfg).map_err(file_err(&cfg))?;
            let toml = cfg.join("iceoryx2.toml");
            std::fs::write(&toml, run.domains[k].config_toml().map_err(e)?)
                .map_err(file_err(&toml))?;
            let zenoh = dir.join("zenoh.json5");
            std::fs::write(&zenoh, run.net.zenoh_config(k, hosts)).map_err(file_err(&zenoh))?;
            let mut t = Tunnel {
                kind,
                child: None,
                cpu_s: 0.0,
                allow: run.layout.bridged(k),
                wake_on: run.layout.outbound(k),
                dir,
                log: out.join(format!("link-{}.log", Layout::host_name(k))),
                netns: run.net.netns_path(k),
            };
            t.start(&run.exe)?;
            run.tunnels.push(t);
        }
        Ok(run)
    }

    /// Where each process runs: its host's name, namespace and the names
    /// on the other hosts.
    pub fn placements(&self) -> Vec<(Target, Placement)> {
        let mut v = Vec::new();
        for (k, h) in self.layout.hosts.iter().enumerate() {
            for &t in h {
                v.push((
                    t,
                    Placement {
                        host: Layout::host_name(k),
                        netns: self.net.netns_path(k),
                        remote: self.layout.remote_of(k),
                    },
                ));
            }
        }
        v
    }

    /// Cuts host `k` off (its veth down; on loopback its tunnel stopped).
    pub fn cut(&mut self, k: usize) -> Result<(), HostError> {
        self.cut[k] = true;
        match self.net {
            Net::Netns { .. } => self.net.set_link(k, true),
            Net::Loopback { .. } => {
                self.tunnels[k].stop();
                Ok(())
            }
        }
    }

    /// Reconnects host `k`.
    pub fn reconnect(&mut self, k: usize) -> Result<(), HostError> {
        self.cut[k] = false;
        match self.net {
            Net::Netns { .. } => self.net.set_link(k, false),
            Net::Loopback { .. } => {
                let exe = self.exe.clone();
                self.tunnels[k].start(&exe)
            }
        }
    }

    /// Tunnels that exited by themselves. On another host than the world's
    /// that host is cut off, as by `--cut`: logged (and printed when
    /// `show`), the fleet goes on. The hub's tunnel is every host's link:
    /// its exit is returned as the run's failure.
    pub fn check_tunnels(&mut self, show: bool) -> Option<HostError> {
        for (k, t) in self.tunnels.iter_mut().enumerate() {
            let Some(c) = &mut t.child else {
                continue;
            };
            let Ok(Some(st)) = c.try_wait() else {
                continue;
            };
            t.child = None;
            let what = HostError::TunnelExited {
                host: Layout::host_name(k),
                status: st,
                log: t.log.clone(),
            };
            if k == 0 {
                return Some(what);
            }
            self.cut[k] = true;
            tracing::warn!("{what}; the host is cut off");
            if show {
                eprintln!("\n{what}; the host is cut off, the fleet goes on");
            }
        }
        None
    }

    /// True if `t` runs on a host that is cut off now: it cannot hear the
    /// world's stop at the end of the run.
    pub fn is_cut_off(&self, t: Target) -> bool {
        self.cut[self.layout.host_of(t)]
    }

    /// CPU seconds the tunnels used so far (running ones included).
    pub fn tunnel_cpu_s(&self) -> f64 {
        self.tunnels
            .iter()
            .map(|t| t.cpu_s + t.child.as_ref().map_or(0.0, |c| process_cpu_s(c.id())))
            .sum()
    }

    /// Stops the tunnels, lets go of the held services, removes what the
    /// domains left and deletes the namespaces.
    pub fn shutdown(&mut self) {
        for t in &mut self.tunnels {
            t.stop();
        }
        self.hub_held.clear();
        self.held.clear();
        for d in &self.domains {
            d.cleanup_dead_nodes();
        }
        for d in &self.domains[1..] {
            d.remove_domain_if_unused();
        }
        self.net.teardown();
    }
}

impl Drop for HostRun {
    fn drop(&mut self) {
        self.shutdown();
    }
}

impl Tunnel {
    fn start(&mut self, exe: &Path) -> Result<(), HostError> {
        let log = File::options()
            .create(true)
            .append(true)
            .open(&self.log)
            .map_err(file_err(&self.log))?;
        let log2 = log.try_clone().map_err(file_err(&self.log))?;
        let mut cmd = Command::new(exe);
        cmd.current_dir(&self.dir)
            .arg("--zenoh-config")
            .arg("zenoh.json5");
        match self.kind {
            // Always reactive; discovery every 100 ms while the fleet
            // starts, then every 5 s; a propagation pass at least every 1 ms.
            TunnelKind::Fleet => cmd.args(["--discover-ms", "100", "--propagate-us", "1000"]),
            // Reactive, and a 100 ms poll to discover between wake-ups.
            TunnelKind::Upstream => cmd.arg("--reactive").arg("--poll").arg("100"),
        };
        // Bridge only what this host's processes read or write, and wake on
        // the local notifications of what leaves it: every wake-up costs
        // the tunnel a discovery pass (it parses every service's
        // configuration), so needless ones slow the link down.
        for s in &self.allow {
            cmd.arg("--allow").arg(s);
        }
        for s in &self.wake_on {
            cmd.arg("--listener").arg(s);
        }
        cmd.env(
            "RUST_LOG",
            std::env::var("ISOFL_TUNNEL_LOG").unwrap_or("warn".into()),
        );
        enter_namespace(&mut cmd, self.netns.as_deref(), true)?;
        let child = cmd
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(log2)
            .spawn()
            .map_err(|source| HostError::Exec {
                program: exe.display().to_string(),
                source,
            })?;
        self.child = Some(child);
        Ok(())
    }

    /// SIGTERM, up to 3 s, then SIGKILL.
    fn stop(&mut self) {
        let Some(mut c) = self.child.take() else {
            return;
        };
        self.cpu_s += process_cpu_s(c.id());
        super::procs::stop_child(&mut c, Duration::from_secs(3));
    }
}

/// User + system CPU seconds of process `pid` (0 if it cannot be read).
fn process_cpu_s(pid: u32) -> f64 {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return 0.0;
    };
    // Fields after the command name (which may hold spaces) in parentheses.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, 12 and 13 here.
    let ticks: f64 = [11usize, 12]
        .iter()
        .filter_map(|&i| f.get(i).and_then(|v| v.parse::<f64>().ok()))
        .sum();
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    ticks / hz
}

/// Makes `cmd` start inside the network namespace `netns` (if any) and,
/// with `die_with_parent`, end when the launcher dies (a SIGKILLed
/// launcher must not leave tunnels running).
pub fn enter_namespace(
    cmd: &mut Command,
    netns: Option<&Path>,
    die_with_parent: bool,
) -> Result<(), HostError> {
    use std::os::fd::{AsRawFd, OwnedFd};
    use std::os::unix::process::CommandExt;
    let fd: Option<OwnedFd> = match netns {
        Some(p) => Some(File::open(p).map_err(file_err(p))?.into()),
        None => None,
    };
    let raw = fd.as_ref().map(|f| f.as_raw_fd());
    // SAFETY: between fork and exec the closure calls only setns(2) and
    // prctl(2), both async-signal-safe; `fd` outlives the spawn because the
    // closure owns it.
    unsafe {
        cmd.pre_exec(move || {
            let _keep = &fd;
            if die_with_parent {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            }
            if let Some(raw) = raw {
                if libc::setns(raw, libc::CLONE_NEWNET) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
            }
            Ok(())
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_puts_the_world_and_coordinator_together_and_each_vehicle_alone() {
        let l = Layout::parse("split", 3).unwrap();
        assert_eq!(
            l.hosts,
            vec![
                vec![Target::World, Target::Coordinator],
                vec![Target::Vehicle(0)],
                vec![Target::Vehicle(1)],
                vec![Target::Vehicle(2)],
            ]
        );
        assert_eq!(l.remote_of(0), ["vehicle-0", "vehicle-1", "vehicle-2"]);
        assert_eq!(
            l.remote_of(2),
            ["world", "coordinator", "vehicle-0", "vehicle-2"]
        );
        // The hub reads reports, commands and the status; it sends truth
        // and setpoints out; a vehicle host sends reports and commands.
        assert_eq!(l.outbound(0), ["setpoint", "truth"]);
        assert_eq!(l.outbound(1), ["command", "report"]);
        assert_eq!(l.bridged(1), ["command", "report", "setpoint", "truth"]);
        assert_eq!(
            l.bridged(0),
            ["command", "report", "setpoint", "status", "truth"]
        );
    }

    #[test]
    fn explicit_groups_and_each_and_the_world_host_first() {
        let l = Layout::parse("0+1/coordinator/world/each", 4).unwrap();
        assert_eq!(l.hosts[0], vec![Target::World]);
        assert_eq!(l.hosts.len(), 5);
        assert_eq!(l.host_of(Target::Vehicle(3)), 4);
        // A coordinator away from the world sends its status to the hub.
        let c = l.host_of(Target::Coordinator);
        assert!(l.outbound(c).contains(&"status"));
    }

    #[test]
    fn bad_layouts_say_what_is_wrong() {
        let err = |s: &str| Layout::parse(s, 3).unwrap_err().0;
        assert!(err("world/coordinator").contains("not placed: vehicle-0"));
        assert!(err("world+coordinator/0/0/each").contains("placed twice"));
        assert!(err("world+coordinator/7/each").contains("vehicle 7 does not exist"));
        assert!(err("world+coordinator//each").contains("empty host"));
        assert!(err("world+coordinator/x/each").contains("`x` is not"));
        assert!(err("world+coordinator+0+1+2").contains("only one host"));
        assert!(err("each/each").contains("twice"));
    }

    #[test]
    fn zenoh_configs_make_the_hub_a_router_the_others_clients() {
        let net = Net::Netns {
            names: vec!["a".into(), "b".into(), "c".into()],
        };
        let hub = net.zenoh_config(0, 3);
        assert!(hub.contains("mode: \"router\""));
        assert!(hub.contains("tcp/10.77.1.1:7447") && hub.contains("tcp/10.77.2.1:7447"));
        let h2 = net.zenoh_config(2, 3);
        assert!(h2.contains("mode: \"client\"") && h2.contains("tcp/10.77.2.1:7447"));
        assert!(h2.contains("multicast: { enabled: false }"));
        let lo = Net::Loopback { port: 4242 };
        assert!(lo.zenoh_config(1, 3).contains("tcp/127.0.0.1:4242"));
    }
}
