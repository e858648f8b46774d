//! How a run ends, and why it failed: one line for the user, saying what
//! to look at.

use crate::hosts::HostError;
use crate::procs::SpawnError;
use fleet_common::rundir::RunDirError;
use std::path::PathBuf;

/// How a run ended, for the exit status.
#[derive(Debug)]
pub enum Outcome {
    Completed(PathBuf),
    Failed(RunError),
    Interrupted,
}

/// Why a run failed: one line for the user, saying what to look at.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("the run directory {} already exists and is not empty; choose another --out", .0.display())]
    OutNotEmpty(PathBuf),
    #[error("cannot create the run directory {}: {source}", path.display())]
    CreateOut {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    #[error("reference run: {0}")]
    Reference(RunDirError),
    #[error("fleet `{fleet}` is already running on this host (nodes: {}); pick another --fleet", nodes.join(", "))]
    FleetRunning { fleet: String, nodes: Vec<String> },
    #[error("{0}")]
    Ipc(Box<dyn std::error::Error + Send + Sync>),
    #[error(transparent)]
    Spawn(#[from] SpawnError),
    #[error(transparent)]
    Hosts(#[from] HostError),
    #[error("{name} failed ({status}); {note}")]
    ProcessFailed {
        name: String,
        status: std::process::ExitStatus,
        /// Its last error line and its log.
        note: String,
    },
    #[error("{name} failed ({status}) after {restarts} restarts; the restart limit ({policy}) is reached: giving up; {note}")]
    GaveUp {
        name: String,
        status: std::process::ExitStatus,
        restarts: u32,
        policy: String,
        note: String,
    },
    #[error("the world hung (no heartbeat for {silence_s:.1} s, --hang-timeout {timeout_s} s) and was killed; the run cannot go on without it")]
    WorldHung { silence_s: f64, timeout_s: f64 },
    #[error("the world was killed (fault injection): the run stopped")]
    WorldKilled,
    #[error("restarted {0} did not come up within 20 s")]
    RestartTimeout(String),
    #[error("--cut and --reconnect need --hosts")]
    CutWithoutHosts,
    #[error("the world ended without its figures: {0}")]
    NoMetrics(RunDirError),
    #[error("survey: {0}")]
    Survey(String),
    #[error("plots: {0}")]
    Plots(#[from] fleet_plot::PlotError),
    #[error("--cpus {cpus}: cannot run there: {source}")]
    Cpus {
        cpus: String,
        source: std::io::Error,
    },
}

impl RunError {
    /// A run refused before any of its processes started, for a reason
    /// the user can fix on the command line (another `--out`, another
    /// `--fleet`): exit status 2, like any other bad input.
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            RunError::OutNotEmpty(_) | RunError::CreateOut { .. } | RunError::FleetRunning { .. }
        )
    }
}
