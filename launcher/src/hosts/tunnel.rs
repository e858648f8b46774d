//! The link tunnels between hosts: which build each host runs (installed
//! into `.tools/` on first use), and one host's running tunnel.

use super::error::{file_err, HostError};
use super::net::enter_namespace;
use super::project_root;
use fleet_bus::ipc;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// One host's link tunnel.
#[derive(Debug)]
pub(super) struct Tunnel {
    pub(super) kind: TunnelKind,
    pub(super) child: Option<Child>,
    /// CPU seconds of the tunnel processes that have stopped.
    pub(super) cpu_s: f64,
    /// The services it bridges, and those whose local notifications wake it.
    pub(super) allow: Vec<&'static str>,
    pub(super) wake_on: Vec<&'static str>,
    pub(super) dir: PathBuf,
    pub(super) log: PathBuf,
    pub(super) netns: Option<PathBuf>,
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

impl Tunnel {
    pub(super) fn start(&mut self, exe: &Path) -> Result<(), HostError> {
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
    pub(super) fn stop(&mut self) {
        let Some(mut c) = self.child.take() else {
            return;
        };
        self.cpu_s += process_cpu_s(c.id());
        crate::child::stop_child(&mut c, Duration::from_secs(3));
    }
}

/// User + system CPU seconds of process `pid` (0 if it cannot be read).
pub(super) fn process_cpu_s(pid: u32) -> f64 {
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
