//! Why the world process stops with an error.

use super::bus::RecordingError;
use fleet_bus::process::{LoadScenarioError, TimeModeError};
use fleet_common::scenario::ScenarioError;

/// Why the world stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The scenario file cannot be used.
    #[error(transparent)]
    Scenario(#[from] LoadScenarioError),
    /// `--mode` / `--speed` name no time mode.
    #[error(transparent)]
    Mode(#[from] TimeModeError),
    /// The scenario's terrain cannot be loaded.
    #[error("terrain: {0}")]
    Terrain(#[from] crate::terrain::GridError),
    /// The scenario's current grids cannot be used.
    #[error(transparent)]
    CurrentGrid(#[from] crate::current::CurrentGridError),
    /// The vehicles do not start inside the terrain.
    #[error(transparent)]
    Start(#[from] ScenarioError),
    /// The bus: the fleet's domain, the node, a port, a send, a wait or
    /// a receive failed.
    #[error(transparent)]
    Ipc(fleet_bus::ipc::IpcError),
    /// The bus recording failed.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The run directory cannot be written.
    #[error(transparent)]
    RunDir(#[from] fleet_common::rundir::RunDirError),
    /// SIGINT or SIGTERM came while the world held for a fault.
    #[error("interrupted while holding for a fault")]
    InterruptedInHold,
    /// The launcher did not acknowledge a fault.
    #[error("no fault acknowledgement for tick {tick} within 60 s (is the launcher alive?)")]
    NoFaultAck {
        /// The tick held for.
        tick: u64,
    },
}

fleet_bus::from_ipc_errors!(WorldError);
