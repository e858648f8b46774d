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

mod error;
mod layout;
mod net;
mod tunnel;

pub use error::HostError;
pub use layout::Layout;
pub use net::{enter_namespace, netns_name, stale_namespaces, Net};
pub use tunnel::{TunnelKind, TUNNEL_CRATE, TUNNEL_VERSION};

use crate::fault::Target;
use error::file_err;
use fleet_bus::ipc::{Fleet, FleetNode, HeldService};
use fleet_bus::process;
use std::path::{Path, PathBuf};
use tunnel::{process_cpu_s, Tunnel};

/// The workspace: `$ISOFL_ROOT`, else two levels above `target/<profile>`
/// where the launcher runs from.
pub fn project_root() -> PathBuf {
    if let Ok(p) = std::env::var("ISOFL_ROOT") {
        return PathBuf::from(p);
    }
    let bin = crate::child::bin_dir();
    bin.parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Where one process runs when the fleet spans hosts.
#[derive(Debug, Clone)]
pub struct Placement {
    pub host: String,
    pub netns: Option<PathBuf>,
    pub remote: Vec<String>,
}

/// Everything a fleet across hosts sets up, torn down on drop.
#[derive(Debug)]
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
