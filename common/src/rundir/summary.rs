//! `summary.json` and `metrics.json`: the run's figures of merit, its
//! faults, its status and where it came from.

use super::ipc::{IpcSummary, Messages};
use serde::{Deserialize, Serialize};

/// A figure that may not exist (no contact, no loop): `null` in JSON,
/// never 0 or NaN.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// How close the formation's centre stayed to the true isocline, in field
/// units (distances) and as fractions of the formation radius (`_rel`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    pub rms_distance: Option<f64>,
    pub p95_distance: Option<f64>,
    pub max_distance: Option<f64>,
    pub mean_distance: Option<f64>,
    pub rms_distance_rel: Option<f64>,
    pub p95_distance_rel: Option<f64>,
    pub mean_level_error: Option<f64>,
    /// Fraction of the true isocline's length passed within the contact
    /// distance.
    pub coverage: Option<f64>,
    pub first_contact_s: Option<f64>,
    pub loop_time_s: Option<f64>,
    pub isocline_length: Option<f64>,
    /// The centre's smallest distance to the isocline over the whole run
    /// and when it was reached: how close a run without contact came.
    #[serde(default)]
    pub closest_distance: Option<f64>,
    #[serde(default)]
    pub closest_at_s: Option<f64>,
    /// For an isocline that is not a closed loop in water (it runs into
    /// land or off the grid): the length of the stretch the formation can
    /// reach, of which `coverage` is then the fraction passed, and how often
    /// the fleet turned round at its ends. Null for a closed loop.
    #[serde(default)]
    pub reachable_length: Option<f64>,
    #[serde(default)]
    pub turns: Option<u32>,
}

/// How regular the polygon stayed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FormationFigures {
    pub rms_radius_error_rel: Option<f64>,
    pub rms_angle_error_rad: Option<f64>,
}

/// How smooth the centre's path and the turn rates were.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Smoothness {
    pub rms_path_curvature: Option<f64>,
    pub rms_omega: Option<f64>,
}

/// Vehicles at the start and at the end.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VehicleCounts {
    pub started: usize,
    pub final_active: usize,
}

/// What the world measured against the truth (`metrics.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// `lockstep`, `realtime` or `reference`.
    pub mode: String,
    /// `completed` or `interrupted` (the world's view of its own run).
    pub status: String,
    pub terrain: String,
    pub ticks: u64,
    pub sim_time_s: f64,
    /// The world's wall time, start to finish.
    pub wall_time_s: f64,
    /// Wall time of ticks 1.. (the steady tick loop, without start-up and
    /// tick 0, which waits for every process to connect).
    pub tick_loop_s: Option<f64>,
    /// Moves the world's guard refused: a vehicle's step that would have
    /// ended on land or off the field (it stayed where it was).
    #[serde(default)]
    pub guard_stops: u64,
    pub tracking: Tracking,
    pub formation: FormationFigures,
    pub smoothness: Smoothness,
    pub vehicles: VehicleCounts,
}

/// One injected fault and how the fleet answered it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    /// `vehicle-2`, `coordinator` or `world`.
    pub target: String,
    /// `kill`, `restart`, `cut` or `reconnect`.
    pub kind: String,
    pub at_s: f64,
    /// When the fleet noticed.
    pub detected_s: Option<f64>,
    /// When the polygon was back in shape and tracking.
    pub reformed_s: Option<f64>,
}

/// The hosts of a run across hosts and their link tunnels.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HostsSummary {
    pub net: String,
    pub link: String,
    pub hosts: Vec<String>,
    pub link_cpu_s: f64,
    pub link_cpu_percent_of_one_core: f64,
}

/// `summary.json`: the run's figures of merit, written once by the
/// launcher from the world's `metrics.json`, the processes' counters and
/// the faults it injected. Figures that do not exist are `null`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    /// `lockstep`, `realtime` or `reference`.
    pub mode: String,
    /// How the run ended (see [`RunStatus`]): `completed`, `no-contact`,
    /// `interrupted`, `failed`, or `holding: …` when fewer than three
    /// vehicles were left.
    pub status: String,
    /// Why: the failure, the interruption, how close a run without contact
    /// came; `null` for a completed run.
    #[serde(default)]
    pub reason: Option<String>,
    /// Which program made the run, how it was called and when.
    #[serde(default)]
    pub provenance: Option<Provenance>,
    pub terrain: String,
    pub strategy: String,
    pub level: f64,
    pub formation_radius: f64,
    pub ticks: u64,
    pub sim_time_s: f64,
    /// The launcher's wall time over IPC; the loop's in reference mode.
    pub wall_time_s: f64,
    pub tick_loop_s: Option<f64>,
    /// Ticks per second of the steady tick loop.
    pub ticks_per_s: Option<f64>,
    /// Moves the world's guard refused (land or off the field).
    #[serde(default)]
    pub guard_stops: u64,
    pub tracking: Tracking,
    pub formation: FormationFigures,
    pub smoothness: Smoothness,
    pub vehicles: VehicleCounts,
    pub messages: Messages,
    pub faults: Vec<FaultRecord>,
    /// The coordinator's phase at the last tick (`forming`, `keeping`, …).
    pub final_phase: Option<String>,
    /// Since when the fleet held its centre with fewer than three vehicles.
    pub holding_since_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ipc: Option<IpcSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hosts: Option<HostsSummary>,
    /// Where the fleet's processes ran (`--cpus`).
    #[serde(default)]
    pub placement: Option<Placement>,
}

/// How a run ended: the `status` of `summary.json` and the launcher's
/// exit code (docs/architecture.md, "How a run ends").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Ran to its end with contact (exit 0).
    Completed,
    /// Ran to its end with fewer than three vehicles, holding its centre
    /// (exit 0: the fleet did what it should).
    Holding,
    /// Ran to its end without ever coming within the contact distance of
    /// the isocline: every distance is `null` (exit 3).
    NoContact,
    /// Stopped by SIGINT or SIGTERM; the files of what ran are there (exit 130).
    Interrupted,
    /// A process the fleet cannot do without failed (exit 1).
    Failed,
}

impl RunStatus {
    pub const HOLDING_TEXT: &'static str = "holding: fewer than three vehicles left";

    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Holding => Self::HOLDING_TEXT,
            RunStatus::NoContact => "no-contact",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Failed => "failed",
        }
    }

    pub fn parse(s: &str) -> Option<RunStatus> {
        [
            RunStatus::Completed,
            RunStatus::Holding,
            RunStatus::NoContact,
            RunStatus::Interrupted,
            RunStatus::Failed,
        ]
        .into_iter()
        .find(|r| r.as_str() == s || (*r == RunStatus::Holding && s.starts_with("holding")))
    }

    /// The launcher's exit code for a run that ended so.
    pub fn exit_code(self) -> i32 {
        match self {
            RunStatus::Completed | RunStatus::Holding => 0,
            RunStatus::Failed => 1,
            RunStatus::NoContact => 3,
            RunStatus::Interrupted => 130,
        }
    }
}

/// Which program made a run, how it was called and when.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The launcher's version (`fleet --version`).
    pub version: String,
    /// The git commit the launcher was built from, when known.
    pub commit: Option<String>,
    /// The command line, one argument per element.
    pub command_line: Vec<String>,
    /// When the run started, UTC, ISO 8601.
    pub date: String,
}

/// Where the fleet's processes ran.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// `--cpus` as given: `auto`, `all` or a list.
    pub requested: String,
    /// The CPUs every process was pinned to; `null`: not pinned.
    pub cpus: Option<Vec<usize>>,
    /// `unpinned`, `cpu 0`, `cpus 0-1`.
    pub label: String,
    /// What `auto` measured before it chose (a lockstep fleet small enough
    /// for one core): the empty-fleet floor at both placements.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe: Option<PlacementProbe>,
}

/// The empty-fleet floor (the lockstep fleet's hops with no work) measured
/// unpinned and on one core, in ticks per second, and whether that
/// measurement was an earlier run's.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PlacementProbe {
    pub unpinned_floor_ticks_per_s: f64,
    pub one_core_floor_ticks_per_s: f64,
    /// Set when an earlier run's measurement was reused: how old it was,
    /// in seconds. Absent when it was measured for this run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reused_after_s: Option<f64>,
}
