//! `--live`, `--mcap`, `--rosbag`, the exports and `top`: the launcher's side of
//! watching a fleet. The work is done by the `fleet-bridge` binary (its
//! own process: the fleet never waits for it, and a bridge that dies
//! takes nothing with it); this starts and stops it.

use super::procs::{bin_dir, stop_child};
use std::io::{BufRead, BufReader, Read};
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// The bridge's executable, next to the launcher.
pub const BRIDGE_BIN: &str = "fleet-bridge";

/// The default address of `--live`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How long the bridge may take to listen.
const START_TIMEOUT: Duration = Duration::from_secs(20);

/// `--live`'s address: `HOST:PORT` or `PORT` (on 127.0.0.1), numeric.
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    if let Ok(p) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], p)));
    }
    s.parse::<SocketAddr>().map_err(|_| {
        format!("--live {s}: expected HOST:PORT or PORT with a numeric address, e.g. --live 127.0.0.1:8765")
    })
}

fn bridge_exe() -> Result<std::path::PathBuf, String> {
    sibling_exe(BRIDGE_BIN)
}

/// The binary `name` next to the launcher.
fn sibling_exe(name: &str) -> Result<std::path::PathBuf, String> {
    let exe = bin_dir().join(name);
    if exe.is_file() {
        Ok(exe)
    } else {
        Err(format!(
            "cannot find the `{name}` binary next to the launcher ({}); build the workspace first (cargo build --release)",
            exe.display()
        ))
    }
}

/// The ROS 2 bridge's executable, next to the launcher.
pub const ROS2_BIN: &str = "fleet-ros2";

/// Spawns `cmd` in its own process group and waits for its first stdout
/// line to start with `ready`; the child and the rest of that line. An
/// exit or a silence past [`START_TIMEOUT`] is the child's last error line
/// (`what` names the option).
fn start_ready(mut cmd: Command, ready: &str, what: &str) -> Result<(Child, String), String> {
    // Its own process group: a Ctrl-C reaches the launcher, which
    // stops the bridge after the fleet.
    use std::os::unix::process::CommandExt;
    cmd.process_group(0);
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {:?}: {e}", cmd.get_program()))?;
    let stdout = child.stdout.take().expect("piped");
    let mut stderr = child.stderr.take().expect("piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = BufReader::new(stdout).lines();
        let first = lines.next().and_then(Result::ok);
        let _ = tx.send(first);
        // Keep draining, so the bridge never blocks on a full pipe.
        for _ in lines {}
    });
    match rx.recv_timeout(START_TIMEOUT) {
        Ok(Some(line)) if line.starts_with(ready) => {
            // Its warnings go to the launcher's stderr.
            std::thread::spawn(move || {
                let mut buf = [0u8; 4096];
                while let Ok(n) = stderr.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    use std::io::Write;
                    let _ = std::io::stderr().write_all(&buf[..n]);
                }
            });
            let rest = line.trim_start_matches(ready).trim().to_string();
            Ok((child, rest))
        }
        other => {
            let _ = child.kill();
            let _ = child.wait();
            let mut err = String::new();
            let _ = stderr.read_to_string(&mut err);
            let line = err
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(|l| l.trim_start_matches("error: ").to_string());
            Err(line.unwrap_or_else(|| match other {
                Err(_) => format!("{what}: the bridge did not start within {START_TIMEOUT:?}"),
                _ => format!("{what}: the bridge exited"),
            }))
        }
    }
}

/// A running bridge process.
#[derive(Debug)]
pub struct Bridge {
    child: Child,
    /// Where it listens (the port the system gave for port 0), or the
    /// ROS 2 domain it publishes on.
    pub addr: String,
}

impl Bridge {
    /// Starts the bridge of fleet `fleet` for run directory `run_dir` and
    /// waits until it listens. A port in use is its one-line error.
    pub fn start(fleet: &str, addr: SocketAddr, run_dir: &Path) -> Result<Bridge, String> {
        let exe = bridge_exe()?;
        let run_dir = std::path::absolute(run_dir).unwrap_or_else(|_| run_dir.to_path_buf());
        let mut cmd = Command::new(&exe);
        cmd.arg("live")
            .arg("--fleet")
            .arg(fleet)
            .arg("--addr")
            .arg(addr.to_string())
            .arg("--run-dir")
            .arg(&run_dir)
            .arg("--parent")
            .arg(std::process::id().to_string());
        let (child, addr) = start_ready(cmd, "listening on", &format!("--live {addr}"))?;
        Ok(Bridge { child, addr })
    }

    /// Starts the ROS 2 bridge (`fleet-ros2`) of fleet `fleet` on ROS 2
    /// domain `domain` (`None`: its `ROS_DOMAIN_ID`, else 0) and waits
    /// until its publishers exist; `addr` is the domain it uses.
    pub fn start_ros2(fleet: &str, domain: Option<&str>, run_dir: &Path) -> Result<Bridge, String> {
        let exe = sibling_exe(ROS2_BIN)?;
        let run_dir = std::path::absolute(run_dir).unwrap_or_else(|_| run_dir.to_path_buf());
        let mut cmd = Command::new(&exe);
        cmd.arg("--fleet")
            .arg(fleet)
            .arg("--run-dir")
            .arg(&run_dir)
            .arg("--parent")
            .arg(std::process::id().to_string());
        if let Some(d) = domain {
            cmd.arg("--domain").arg(d);
        }
        let (child, addr) = start_ready(cmd, "publishing on ROS 2 domain", "--ros2")?;
        Ok(Bridge { child, addr })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGTERM, up to 3 s to exit, then SIGKILL; reaped either way (a
    /// bridge that died already is only reaped).
    pub fn stop(mut self) {
        if let Ok(Some(_)) = self.child.try_wait() {
            return;
        }
        stop_child(&mut self.child, Duration::from_secs(3));
    }
}

/// Runs `fleet-bridge ARGS...` with the launcher's terminal; its exit code.
pub fn run_bridge(args: &[&std::ffi::OsStr]) -> i32 {
    let exe = match bridge_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    match Command::new(&exe).args(args).status() {
        Ok(st) => st.code().unwrap_or(1),
        Err(e) => {
            eprintln!("error: cannot start {}: {e}", exe.display());
            2
        }
    }
}

/// `--mcap`: writes `run.mcap` into the finished run's directory.
pub fn write_mcap(dir: &Path) -> Result<(), String> {
    export_with("export-mcap", dir)
}

/// `--rosbag`: writes the rosbag2 directory `rosbag` into the finished
/// run's directory.
pub fn write_rosbag(dir: &Path) -> Result<(), String> {
    export_with("export-rosbag", dir)
}

/// Runs the bridge's export `sub` of `dir`; its last error line.
fn export_with(sub: &str, dir: &Path) -> Result<(), String> {
    let exe = bridge_exe()?;
    let out = Command::new(&exe)
        .arg(sub)
        .arg(dir)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    if out.status.success() {
        Ok(())
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        Err(err
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("the export failed")
            .trim_start_matches("error: ")
            .to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses() {
        assert_eq!(parse_addr(DEFAULT_ADDR).unwrap().port(), 8765);
        assert_eq!(parse_addr("0").unwrap().port(), 0);
        assert!(parse_addr("localhost:80").is_err());
        assert!(parse_addr("127.0.0.1:99999").is_err());
    }
}
