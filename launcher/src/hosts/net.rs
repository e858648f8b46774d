//! The hosts' network: a network namespace per host linked to the hub by
//! veth pairs, or the shared loopback; and starting a process inside a
//! host's namespace.

use super::error::{file_err, HostError};
use super::layout::Layout;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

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
    pub(super) fn netns(fleet: &str, hosts: usize) -> Result<Net, HostError> {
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

    pub(super) fn loopback() -> Result<Net, HostError> {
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
    pub(super) fn zenoh_config(&self, k: usize, hosts: usize) -> String {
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
    pub(super) fn set_link(&self, k: usize, down: bool) -> Result<(), HostError> {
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

    pub(super) fn teardown(&mut self) {
        if let Net::Netns { names } = self {
            for n in names.drain(..) {
                if let Err(e) = run_ip(&["netns", "del", &n]) {
                    tracing::warn!(netns = n, error = %e, "cannot delete the namespace");
                }
            }
        }
    }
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
    pub(super) fn zenoh_configs_make_the_hub_a_router_the_others_clients() {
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
