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
    /// The share of the ticks from first contact on in which the fleet
    /// kept its polygon on the isocline (phase `keeping`); `None` without
    /// contact.
    #[serde(default)]
    pub tracking_fraction: Option<f64>,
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
    /// The share of the ticks from first contact on in which the fleet
    /// kept its polygon on the isocline (phase `keeping`), from every tick
    /// (`Metrics::tracking_fraction`); `null` without contact.
    #[serde(default)]
    pub tracking_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ipc: Option<IpcSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hosts: Option<HostsSummary>,
    /// Where the fleet's processes ran (`--cpus`).
    #[serde(default)]
    pub placement: Option<Placement>,
    /// A survey's chart, map and path (docs/survey.md); absent for a run
    /// that tracked one isocline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survey: Option<SurveySummary>,
}

impl Summary {
    /// The summary of a run of `sc` from the world's figures `m`, before
    /// its faults, counters, placement and status are judged.
    pub fn of_metrics(sc: &crate::scenario::Scenario, m: Metrics) -> Summary {
        Summary {
            scenario: sc.name.clone(),
            seed: sc.seed,
            mode: m.mode,
            status: m.status,
            terrain: m.terrain,
            strategy: sc.tracking.strategy.as_str().to_string(),
            level: sc.level,
            formation_radius: sc.formation.radius,
            ticks: m.ticks,
            sim_time_s: m.sim_time_s,
            wall_time_s: m.wall_time_s,
            tick_loop_s: m.tick_loop_s,
            ticks_per_s: None,
            guard_stops: m.guard_stops,
            reason: None,
            provenance: None,
            tracking: m.tracking,
            formation: m.formation,
            smoothness: m.smoothness,
            vehicles: m.vehicles,
            messages: Messages::default(),
            faults: Vec::new(),
            final_phase: None,
            holding_since_s: None,
            tracking_fraction: m.tracking_fraction,
            ipc: None,
            hosts: None,
            placement: None,
            survey: None,
        }
    }
}

/// How a survey went: how far its ladder got, how far the vehicles went,
/// how good its map and its chart are. Map figures are over the survey's
/// region, in field units (`_rel`: of the field's range there); chart
/// figures per level, in field units and as fractions of r_P (`_rel`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SurveySummary {
    /// `isoclines` or `lawnmower`.
    pub pattern: String,
    /// The levels charted to the end (isoclines: each tracked until its
    /// loop closed or both ends of its stretch were reached; lawnmower:
    /// every lane flown, all levels), and how many there were.
    pub levels_done: usize,
    pub levels_total: usize,
    /// What ended the survey: `all-levels`, `budget` or `duration`.
    pub ended: String,
    /// Distance travelled, summed over the vehicles, km.
    pub path_km: f64,
    /// Lawnmower: the lane spacing flown, field units.
    #[serde(default)]
    pub lane_spacing: Option<f64>,
    /// Lawnmower: the lanes' direction, rad counter-clockwise from east.
    #[serde(default)]
    pub lane_angle: Option<f64>,
    /// The region `[x0, y0, x1, y1]` the map and the chart are judged over.
    pub region: [f64; 4],
    /// Cells of the region (in water), and the fraction the map covers
    /// (inside the convex hull of the readings).
    pub region_cells: usize,
    pub covered_fraction: f64,
    /// The map's error against the truth: RMSE, its share of the field's
    /// range over the region, the 95th percentile of |error|, the RMSE on
    /// the steepest half of the region's cells, and (depths only) the
    /// fraction of cells within IHO S-44 Order 1a's vertical uncertainty.
    pub map_rmse: Option<f64>,
    pub map_rmse_rel: Option<f64>,
    pub map_p95: Option<f64>,
    pub steep_rmse: Option<f64>,
    pub iho_1a_fraction: Option<f64>,
    /// The same for the gradient-aware map (Sibson's C¹ interpolant with
    /// the formation's gradient estimates).
    #[serde(default)]
    pub gradient_map: Option<MapFigures>,
    /// Readings the map was built from.
    pub readings: usize,
    /// RMS difference between the chart's map (natural neighbour) at the
    /// readings' own positions (a sample of at most 20,000) and the true
    /// field there: no more than the sensor noise when the map is
    /// faithful to its data (field units).
    #[serde(default)]
    pub readings_rmse: Option<f64>,
    /// Each level's chart.
    pub levels: Vec<LevelChart>,
}

/// A map's error figures (as in [`SurveySummary`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MapFigures {
    pub map_rmse: Option<f64>,
    pub map_rmse_rel: Option<f64>,
    pub map_p95: Option<f64>,
    pub steep_rmse: Option<f64>,
    pub iho_1a_fraction: Option<f64>,
    pub covered_fraction: f64,
}

/// One level's charted isoline against the true one, over the region.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LevelChart {
    pub level: f64,
    /// Mean distance of the charted isoline to the true one, in the map's
    /// units (metres for bathymetry), and as a fraction of r_P.
    pub mean_error: Option<f64>,
    pub mean_error_rel: Option<f64>,
    /// Hausdorff distance between the two, map units and of r_P.
    pub hausdorff: Option<f64>,
    pub hausdorff_rel: Option<f64>,
    /// The fraction of the true isoline's length (in the region) that lies
    /// within r_P / 10 of the charted one.
    pub charted_fraction: Option<f64>,
    /// Length of the true isoline in the region, map units.
    pub true_length: f64,
    /// The connected pieces of the true isoline the survey could reach (an
    /// isocline survey: those its track touched; a lawnmower: all), their
    /// length in the region, and the fraction of it charted within r_P /
    /// 10. The mean and Hausdorff distances are to these pieces.
    #[serde(default)]
    pub reachable_length: f64,
    #[serde(default)]
    pub reachable_charted_fraction: Option<f64>,
    /// Isoclines: the fraction of the piece of the true isoline the fleet
    /// reached (see `reachable_length`) within r_P of the centre's path
    /// while it tracked this level, and when it started and stopped
    /// tracking it, s.
    #[serde(default)]
    pub coverage: Option<f64>,
    #[serde(default)]
    pub tracked_from_s: Option<f64>,
    #[serde(default)]
    pub tracked_to_s: Option<f64>,
    /// Isoclines: RMS distance of the formation's centre to the true
    /// isoline while the fleet tracked this level, map units and of r_P.
    #[serde(default)]
    pub tracking_rms: Option<f64>,
    #[serde(default)]
    pub tracking_rms_rel: Option<f64>,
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
    /// Ran to its end without doing what it was for: a survey that did not
    /// chart its last level, or a fleet that lost its coordinator after
    /// first contact and was without one at the end; `reason` says what
    /// was missing (exit 4).
    Degraded,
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
            RunStatus::Degraded => "degraded",
        }
    }

    pub fn parse(s: &str) -> Option<RunStatus> {
        [
            RunStatus::Completed,
            RunStatus::Holding,
            RunStatus::NoContact,
            RunStatus::Interrupted,
            RunStatus::Failed,
            RunStatus::Degraded,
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
            RunStatus::Degraded => 4,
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
