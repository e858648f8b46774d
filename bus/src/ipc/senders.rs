//! Who sent a message: a sample's node id checked against the name of the
//! node it claims to come from (or against this domain's link tunnels, for
//! a name on another host).

use super::fleet::Fleet;
use std::time::Duration;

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
#[derive(Debug)]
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
