//! Starting, watching and stopping the processes of one fleet.

mod tail;

pub use crate::child::{bin_dir, stop_child, terminate, wait_child};
use crate::fault::Target;
use fleet_bus::ipc::Fleet;
use fleet_bus::process;
use std::fs::File;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
pub use tail::{failure_note, tee, LogTail, Tail};

/// One child process and what we expect of it.
#[derive(Debug)]
pub struct Proc {
    pub target: Target,
    pub child: Child,
    /// Killed on purpose (fault injection): its death is not a failure.
    pub expected_death: bool,
    pub exit: Option<ExitStatus>,
    /// Its log file, and its last lines (kept by the launcher).
    pub log: PathBuf,
    pub tail: Tail,
}

/// Why a fleet process could not be started.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    #[error("cannot find the `{bin}` binary next to the launcher ({}); build the workspace first (cargo build --release)", exe.display())]
    NoBinary { bin: &'static str, exe: PathBuf },
    #[error("log file for {name}: {source}")]
    Log {
        name: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Namespace(#[from] crate::hosts::HostError),
    #[error("cannot start {}: {source}", exe.display())]
    Start {
        exe: PathBuf,
        source: std::io::Error,
    },
}

/// How a fleet process is started.
#[derive(Debug)]
pub struct Spawner {
    pub bin_dir: PathBuf,
    pub fleet: String,
    pub scenario: PathBuf,
    pub mode: String,
    pub speed: f64,
    pub out: PathBuf,
    pub hold_ticks: Vec<u64>,
    /// The world records the bus (`--record`).
    pub record: bool,
    /// Where each process runs when the fleet spans hosts (`--hosts`).
    pub placements: Vec<(Target, crate::hosts::Placement)>,
}

impl Spawner {
    fn common(&self, cmd: &mut Command) {
        cmd.arg("--fleet")
            .arg(&self.fleet)
            .arg("--scenario")
            .arg(&self.scenario)
            .arg("--mode")
            .arg(&self.mode)
            .arg("--speed")
            .arg(self.speed.to_string())
            .arg("--out")
            .arg(&self.out);
    }

    /// Starts `target`; its stdout and stderr go through the launcher to
    /// `<out>/<name>.log` (appended, so a restarted process keeps the
    /// earlier log), the last lines kept in [`Proc::tail`].
    pub fn spawn(&self, target: Target, resume: bool) -> Result<Proc, SpawnError> {
        let (bin, name) = match target {
            Target::World => ("world", "world".to_string()),
            Target::Coordinator => ("coordinator", "coordinator".to_string()),
            Target::Vehicle(i) => ("vehicle", process::vehicle_node(i)),
        };
        let exe = self.bin_dir.join(bin);
        if !exe.is_file() {
            return Err(SpawnError::NoBinary { bin, exe });
        }
        let log_path = self.out.join(fleet_common::rundir::log_file(&name));
        let log = File::options()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(|source| SpawnError::Log {
                name: name.clone(),
                source,
            })?;
        let (reader, writer) = std::io::pipe().map_err(|source| SpawnError::Log {
            name: name.clone(),
            source,
        })?;
        let writer2 = writer.try_clone().map_err(|source| SpawnError::Log {
            name: name.clone(),
            source,
        })?;
        let mut cmd = Command::new(&exe);
        match target {
            Target::Vehicle(i) => {
                cmd.arg("--id").arg(i.to_string());
            }
            Target::Coordinator if resume => {
                cmd.arg("--resume");
            }
            Target::World => {
                if !self.hold_ticks.is_empty() {
                    let t: Vec<String> = self.hold_ticks.iter().map(u64::to_string).collect();
                    cmd.arg("--hold-ticks").arg(t.join(","));
                }
                if self.record {
                    cmd.arg("--record");
                }
            }
            _ => {}
        }
        self.common(&mut cmd);
        if let Some((_, pl)) = self.placements.iter().find(|(t, _)| *t == target) {
            cmd.arg("--host").arg(&pl.host);
            if !pl.remote.is_empty() {
                cmd.arg("--remote").arg(pl.remote.join(","));
            }
            // Across hosts a vehicle never gives up on a silent world (the
            // link may come back): a SIGKILLed launcher must take it down.
            crate::hosts::enter_namespace(&mut cmd, pl.netns.as_deref(), true)?;
        }
        // Each child in its own process group: a Ctrl-C reaches the launcher
        // only, which then stops the fleet in order.
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::from(writer))
            .stderr(Stdio::from(writer2))
            .spawn()
            .map_err(|source| SpawnError::Start {
                exe: exe.clone(),
                source,
            })?;
        // `cmd` holds the pipe's write ends: drop it, so the copier sees
        // the end of the output when the child exits.
        drop(cmd);
        let tail = tee(reader, log, log_path.clone());
        Ok(Proc {
            target,
            child,
            expected_death: false,
            exit: None,
            log: log_path,
            tail,
        })
    }
}

/// SIGKILL and reap (the node's file lock is released when this returns).
pub fn kill_now(p: &mut Proc) {
    let _ = p.child.kill();
    if let Ok(st) = p.child.wait() {
        p.exit = Some(st);
    }
}

/// Stops every process still running: SIGTERM, up to `grace` to exit, then
/// SIGKILL; then removes what dead nodes left behind.
pub fn stop_all(procs: &mut [Proc], fleet: &Fleet, grace: Duration) {
    for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
        terminate(&p.child);
    }
    wait_exits(procs, grace);
    for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
        kill_now(p);
    }
    fleet.cleanup_dead_nodes();
}

/// Records the exit status of every process that has ended.
pub fn reap(procs: &mut [Proc]) {
    for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
        if let Ok(Some(st)) = p.child.try_wait() {
            p.exit = Some(st);
        }
    }
}

/// Waits up to `grace` for every process to end by itself, recording exit
/// statuses. std offers no timed wait for a child, so this polls the
/// children's status every 5 ms (only at shutdown, a few seconds at most).
pub fn wait_exits(procs: &mut [Proc], grace: Duration) {
    let end = Instant::now() + grace;
    reap(procs);
    while Instant::now() < end && procs.iter().any(|p| p.exit.is_none()) {
        std::thread::sleep(Duration::from_millis(5)); // sync-ok: polling child exit, bounded by `grace`
        reap(procs);
    }
}

/// Waits until the node `name` is alive, or `timeout` (a restart: iceoryx2
/// has no event for a node's creation, so this polls the node list).
pub fn wait_node(fleet: &Fleet, name: &str, timeout: Duration) -> bool {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if fleet.is_alive(name) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5)); // sync-ok: polling the node list, bounded by `timeout`
    }
    false
}
