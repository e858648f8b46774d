//! The run directory of ARCHITECTURE.md: `vehicles.csv`, `formation.csv`
//! and `summary.json`. One writer serves the world process and the
//! in-process reference loop, so both write byte-identical files for the
//! same ticks.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so the
//! CSV holds exactly the f64 values of the simulation.

use crate::dynamics::Pose;
use crate::metrics::{Figures, MetricsAccumulator, TrueIsocline};
use crate::terrain::Terrain;
use fleet_common::geom::Vec2;
use fleet_common::scenario::Scenario;
use serde_json::{json, Value};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One vehicle's row for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleRow {
    pub id: usize,
    pub pose: Pose,
    pub v: f64,
    pub omega: f64,
    pub measured: Option<f64>,
    pub true_value: Option<f64>,
    pub alive: bool,
}

/// The formation's row for one tick (what the coordinator reported).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationRow {
    pub centroid: Vec2,
    pub desired_centre: Vec2,
    pub phase: u32,
    pub active: usize,
    pub isocline_found: bool,
    pub radius_error: f64,
    pub angle_error: f64,
    /// Vehicles flying to their slot before joining (an extra column).
    pub joining: usize,
}

/// Everything about a run that is not per tick, for `summary.json`.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub mode: String,
    pub wall_time_s: f64,
    pub started: usize,
    pub final_active: usize,
    pub messages_rejected: u64,
    /// Rejections per service (name → count).
    pub rejected_by_service: Vec<(String, u64)>,
    /// One object per injected fault.
    pub faults: Vec<Value>,
    /// IPC figures (messages per service, latency), when over IPC.
    pub ipc: Option<Value>,
    /// How the run ended, e.g. "completed" or "world lost".
    pub status: String,
    /// Wall time of ticks 1.. (the steady tick loop, without start-up and
    /// tick 0, which waits for every process to connect).
    pub tick_loop_s: Option<f64>,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes the run directory and measures the run as it goes.
pub struct RunRecorder {
    dir: PathBuf,
    vehicles: BufWriter<File>,
    formation: BufWriter<File>,
    truth: TrueIsocline,
    terrain: Terrain,
    metrics: MetricsAccumulator,
    ticks: u64,
    dt: f64,
}

impl RunRecorder {
    /// Creates `dir` (and parents) and the CSV files with their headers.
    pub fn create(dir: &Path, sc: &Scenario, terrain: &Terrain) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let mut vehicles =
            BufWriter::with_capacity(1 << 20, File::create(dir.join("vehicles.csv"))?);
        writeln!(
            vehicles,
            "t,vehicle,x,y,theta,v,omega,measured,true_value,alive"
        )?;
        let mut formation =
            BufWriter::with_capacity(1 << 18, File::create(dir.join("formation.csv"))?);
        writeln!(
            formation,
            "t,cx,cy,desired_cx,desired_cy,phase,active,isocline_found,distance_to_isocline,level_error,radius_error,angle_error,joining"
        )?;
        std::fs::write(dir.join("scenario.toml"), sc.to_toml())?;
        Ok(RunRecorder {
            dir: dir.to_path_buf(),
            vehicles,
            formation,
            truth: TrueIsocline::extract(terrain, sc.level),
            terrain: terrain.clone(),
            metrics: MetricsAccumulator::new(sc.formation.radius),
            ticks: 0,
            dt: sc.dt,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The true isocline the run is measured against.
    pub fn truth(&self) -> &TrueIsocline {
        &self.truth
    }

    /// Records tick `tick`: one row per vehicle, one formation row.
    /// Returns the distance of the centroid to the true isocline.
    pub fn tick(
        &mut self,
        tick: u64,
        vehicles: &[VehicleRow],
        f: &FormationRow,
    ) -> std::io::Result<f64> {
        let t = tick as f64 * self.dt;
        for r in vehicles {
            writeln!(
                self.vehicles,
                "{},{},{},{},{},{},{},{},{},{}",
                t,
                r.id,
                r.pose.x,
                r.pose.y,
                r.pose.theta,
                r.v,
                r.omega,
                opt(r.measured),
                opt(r.true_value),
                r.alive as u8
            )?;
        }
        let keeping = f.phase == fleet_common::control::Phase::Keeping as u32;
        let (d, le) = self.metrics.tick(
            &self.truth,
            &self.terrain,
            t,
            f.centroid,
            f.radius_error,
            f.angle_error,
            keeping,
        );
        self.metrics
            .omegas(vehicles.iter().filter(|r| r.alive).map(|r| r.omega));
        writeln!(
            self.formation,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            t,
            f.centroid.x,
            f.centroid.y,
            f.desired_centre.x,
            f.desired_centre.y,
            f.phase,
            f.active,
            f.isocline_found as u8,
            d,
            le,
            f.radius_error,
            f.angle_error,
            f.joining
        )?;
        self.ticks = tick + 1;
        Ok(d)
    }

    /// Figures so far.
    pub fn figures(&self) -> Figures {
        self.metrics.finish(&self.truth)
    }

    /// Flushes the CSVs and writes `summary.json`; returns the summary.
    pub fn finish(mut self, sc: &Scenario, info: &RunInfo) -> std::io::Result<Value> {
        self.vehicles.flush()?;
        self.formation.flush()?;
        let fig = self.figures();
        let summary = summary_json(
            sc,
            info,
            &fig,
            self.ticks,
            self.ticks as f64 * self.dt,
            &self.terrain,
        );
        let text = serde_json::to_string_pretty(&summary).expect("json");
        std::fs::write(self.dir.join("summary.json"), text + "\n")?;
        Ok(summary)
    }
}

fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// The summary object (ARCHITECTURE.md "Run directory contract").
pub fn summary_json(
    sc: &Scenario,
    info: &RunInfo,
    f: &Figures,
    ticks: u64,
    sim_time: f64,
    terrain: &Terrain,
) -> Value {
    let r = sc.formation.radius;
    let mut v = json!({
        "scenario": sc.name,
        "seed": sc.seed,
        "mode": info.mode,
        "status": info.status,
        "terrain": terrain.name(),
        "strategy": sc.tracking.strategy.as_str(),
        "level": sc.level,
        "formation_radius": r,
        "ticks": ticks,
        "sim_time_s": sim_time,
        "wall_time_s": info.wall_time_s,
        "tick_loop_s": info.tick_loop_s,
        "tracking": {
            "rms_distance": num(f.rms_distance),
            "p95_distance": num(f.p95_distance),
            "max_distance": num(f.max_distance),
            "mean_distance": num(f.mean_distance),
            "rms_distance_rel": num(f.rms_distance / r),
            "p95_distance_rel": num(f.p95_distance / r),
            "mean_level_error": num(f.mean_level_error),
            "coverage": num(f.coverage),
            "first_contact_s": f.first_contact_s,
            "loop_time_s": f.loop_time_s,
            "isocline_length": num(f.isocline_length),
        },
        "formation": {
            "rms_radius_error_rel": num(f.rms_radius_error_rel),
            "rms_angle_error_rad": num(f.rms_angle_error_rad),
        },
        "smoothness": {
            "rms_path_curvature": num(f.rms_path_curvature),
            "rms_omega": num(f.rms_omega),
        },
        "vehicles": { "started": info.started, "final_active": info.final_active },
        "messages": {
            "rejected": info.messages_rejected,
            "rejected_by_service": info.rejected_by_service.iter().map(|(k, n)| (k.clone(), json!(n))).collect::<serde_json::Map<_, _>>(),
        },
        "faults": info.faults,
    });
    if let Some(ipc) = &info.ipc {
        v["ipc"] = ipc.clone();
    }
    v
}
