//! A fleet's namespace (the iceoryx2 config whose prefix isolates it, one
//! domain per host when the fleet spans hosts), node creation, the listing
//! of the fleet's nodes and the clean-up of what dead ones left behind.

use super::error::{ConfigTomlError, FleetNameError, NodeCreateError};
use super::node::FleetNode;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::path::PathBuf;

/// A fleet's namespace: the iceoryx2 config whose prefix isolates it.
#[derive(Debug, Clone)]
pub struct Fleet {
    pub(super) name: String,
    pub(super) config: Config,
    /// The host this process runs on when the fleet spans hosts (each host
    /// is an iceoryx2 domain of its own, bridged by the link tunnel).
    pub(super) host: Option<String>,
    /// Node names that live on other hosts: their samples reach this
    /// domain through the link tunnel's node, and their nodes cannot be
    /// listed from here.
    pub(super) remote: Vec<String>,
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
