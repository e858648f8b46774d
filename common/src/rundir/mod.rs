//! The run directory: every file a run leaves, who writes it, and how it
//! is read back. One module writes and reads them all, so the launcher,
//! the plots, `compare` and the tests agree on names, columns and types.
//!
//! | file | writer | when |
//! |---|---|---|
//! | `scenario.toml` | the launcher | before any process starts |
//! | `vehicles.csv`, `formation.csv` | the world (the launcher's reference loop in reference mode) | every tick |
//! | `metrics.json` | the same | at the end: the figures measured against the truth |
//! | `ipc-<node>.json`, `<node>.log` | each process, its own | at its end / as it runs |
//! | `bus.rec` | the world, with `--record` | every tick |
//! | `summary.json`, plots | the launcher | once, after every process has stopped |
//!
//! Numbers in the CSVs are written with Rust's shortest round-trip
//! formatting, so they hold exactly the f64 values of the simulation, and
//! the same ticks give byte-identical files whichever process writes them.

mod csv;
mod ipc;
mod summary;
#[cfg(test)]
mod tests;

pub use csv::{
    CsvWriters, FormationRecord, SurveyColumns, VehicleRecord, VehicleRow, SURVEY_COLUMNS,
};
pub use ipc::{
    IpcStats, IpcSummary, Latency, LatencyStats, Messages, PortStats, ProcessIpc, ServiceTotals,
};
pub use summary::{
    finite, FaultRecord, FormationFigures, HostsSummary, LevelChart, MapFigures, Metrics,
    Placement, PlacementProbe, Provenance, RunStatus, Smoothness, Summary, SurveySummary, Tracking,
    VehicleCounts,
};

use crate::scenario::Scenario;
use csv::CsvReader;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The launcher's copy of the resolved scenario.
pub const SCENARIO: &str = "scenario.toml";
/// One row per vehicle per tick.
pub const VEHICLES: &str = "vehicles.csv";
/// One row per tick: the formation as the coordinator reported it.
pub const FORMATION: &str = "formation.csv";
/// The world's figures of merit.
pub const METRICS: &str = "metrics.json";
/// The run's summary, written once by the launcher.
pub const SUMMARY: &str = "summary.json";
/// The world's recording of the bus (`--record`).
pub const BUS_RECORDING: &str = "bus.rec";

/// `ipc-<node>.json`: what process `node` counted.
pub fn ipc_stats_file(node: &str) -> String {
    format!("ipc-{node}.json")
}

/// `<node>.log`: the log of process `node`.
pub fn log_file(node: &str) -> String {
    format!("{node}.log")
}

/// Logs that this process writes `path` (info level, in the process's own
/// log): every writer of a run-directory file says so once, which is how
/// the tests check that each file has one writer.
pub fn log_write(path: &Path) {
    let file = path.file_name().unwrap_or_default().to_string_lossy();
    tracing::info!(%file, "run directory: writes {file}");
}

/// `vehicles.csv`'s header.
pub const VEHICLES_HEADER: &str = "t,vehicle,x,y,theta,v,omega,measured,true_value,alive";
/// The two columns `vehicles.csv` gains on a terrain that came in
/// longitude and latitude: each position in degrees.
pub const LAT_LON_COLUMNS: &str = ",lat,lon";

/// Latitude and longitude (degrees) of a position (x, y) in metres.
pub type LatLon = Box<dyn Fn(f64, f64) -> Option<(f64, f64)> + Send>;
/// `formation.csv`'s header.
pub const FORMATION_HEADER: &str = "t,cx,cy,desired_cx,desired_cy,phase,active,isocline_found,distance_to_isocline,level_error,radius_error,angle_error,joining";

/// Why a run-directory file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {reason}", path.display())]
    Json { path: PathBuf, reason: String },
    #[error("{} line {line}: {reason}", path.display())]
    Csv {
        path: PathBuf,
        line: usize,
        reason: String,
    },
}

/// A run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// The run directory at `path` (nothing is created).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir { path: path.into() }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of `name` inside the run directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes `name` whole or not at all: the text goes to a hidden
    /// `.NAME.part` first and is renamed over `name` once written, so a
    /// full disk or a process killed mid-write never leaves a half JSON
    /// file for a reader to choke on.
    fn write_text(&self, name: &str, text: &str) -> Result<(), RunDirError> {
        let path = self.file(name);
        let part = self.file(&format!(".{name}.part"));
        log_write(&path);
        std::fs::write(&part, text)
            .and_then(|()| std::fs::rename(&part, &path))
            .map_err(|source| {
                let _ = std::fs::remove_file(&part);
                RunDirError::Write { path, source }
            })
    }

    fn read_text(&self, name: &str) -> Result<String, RunDirError> {
        let path = self.file(name);
        std::fs::read_to_string(&path).map_err(|source| RunDirError::Read { path, source })
    }

    fn write_json<T: Serialize>(&self, name: &str, value: &T) -> Result<(), RunDirError> {
        let text = serde_json::to_string_pretty(value).map_err(|e| RunDirError::Json {
            path: self.file(name),
            reason: e.to_string(),
        })?;
        self.write_text(name, &(text + "\n"))
    }

    fn read_json<T: for<'de> Deserialize<'de>>(&self, name: &str) -> Result<T, RunDirError> {
        let text = self.read_text(name)?;
        serde_json::from_str(&text).map_err(|e| RunDirError::Json {
            path: self.file(name),
            reason: e.to_string(),
        })
    }

    /// Writes `scenario.toml` (the launcher, before the processes start).
    pub fn write_scenario(&self, sc: &Scenario) -> Result<PathBuf, RunDirError> {
        self.write_text(SCENARIO, &sc.to_toml())?;
        Ok(self.file(SCENARIO))
    }

    /// Writes `metrics.json` (the world, at the end of its run).
    pub fn write_metrics(&self, m: &Metrics) -> Result<(), RunDirError> {
        self.write_json(METRICS, m)
    }

    pub fn read_metrics(&self) -> Result<Metrics, RunDirError> {
        self.read_json(METRICS)
    }

    /// Writes `summary.json` (the launcher, once).
    pub fn write_summary(&self, s: &Summary) -> Result<(), RunDirError> {
        self.write_json(SUMMARY, s)
    }

    pub fn read_summary(&self) -> Result<Summary, RunDirError> {
        self.read_json(SUMMARY)
    }

    /// Writes `ipc-<node>.json` (each process, its own).
    pub fn write_ipc_stats(&self, st: &IpcStats) -> Result<(), RunDirError> {
        self.write_json(&ipc_stats_file(&st.node), st)
    }

    /// Every `ipc-*.json` of the run, in file-name order.
    pub fn read_ipc_stats(&self) -> Result<Vec<IpcStats>, RunDirError> {
        let rd = std::fs::read_dir(&self.path).map_err(|source| RunDirError::Read {
            path: self.path.clone(),
            source,
        })?;
        let mut names: Vec<String> = rd
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("ipc-") && n.ends_with(".json"))
            .collect();
        names.sort();
        names.iter().map(|n| self.read_json(n)).collect()
    }

    /// Creates `vehicles.csv` and `formation.csv` with their headers.
    pub fn create_csvs(&self) -> Result<CsvWriters, RunDirError> {
        self.create_csvs_with(None, false)
    }

    /// [`RunDir::create_csvs`]; with `lat_lon`, `vehicles.csv` has the
    /// columns `lat,lon` too; with `survey`, `formation.csv` has the
    /// survey's columns ([`SURVEY_COLUMNS`]).
    pub fn create_csvs_with(
        &self,
        lat_lon: Option<LatLon>,
        survey: bool,
    ) -> Result<CsvWriters, RunDirError> {
        let open = |name: &str, cap: usize, header: &str| -> Result<_, RunDirError> {
            let path = self.file(name);
            log_write(&path);
            let mut w = BufWriter::with_capacity(
                cap,
                File::create(&path).map_err(|source| RunDirError::Write {
                    path: path.clone(),
                    source,
                })?,
            );
            writeln!(w, "{header}").map_err(|source| RunDirError::Write { path, source })?;
            Ok(w)
        };
        Ok(CsvWriters {
            vehicles: open(
                VEHICLES,
                1 << 20,
                &match lat_lon {
                    Some(_) => format!("{VEHICLES_HEADER}{LAT_LON_COLUMNS}"),
                    None => VEHICLES_HEADER.to_string(),
                },
            )?,
            lat_lon,
            formation: open(
                FORMATION,
                1 << 18,
                &match survey {
                    true => format!("{FORMATION_HEADER}{SURVEY_COLUMNS}"),
                    false => FORMATION_HEADER.to_string(),
                },
            )?,
            dir: self.clone(),
            ticks: 0,
            line: Vec::new(),
        })
    }

    /// Every row of `formation.csv`, parsed by column name.
    pub fn read_formation(&self) -> Result<Vec<FormationRecord>, RunDirError> {
        self.formation_rows(false)
    }

    /// The rows of `formation.csv` up to the first that does not parse:
    /// what a process killed in the middle of a write left.
    pub fn read_formation_prefix(&self) -> Result<Vec<FormationRecord>, RunDirError> {
        self.formation_rows(true)
    }

    fn formation_rows(&self, prefix: bool) -> Result<Vec<FormationRecord>, RunDirError> {
        let mut csv = CsvReader::open(&self.file(FORMATION))?;
        let c = csv.columns(&[
            "t",
            "cx",
            "cy",
            "desired_cx",
            "desired_cy",
            "phase",
            "active",
            "isocline_found",
            "distance_to_isocline",
            "level_error",
            "radius_error",
            "angle_error",
        ])?;
        let joining = csv.column("joining").ok();
        let survey = csv
            .columns(&["level", "survey_state", "levels_done", "survey_path"])
            .ok();
        let mut rows = Vec::new();
        loop {
            match csv.next_row() {
                Ok(true) => {}
                Ok(false) => break,
                Err(_) if prefix => break,
                Err(e) => return Err(e),
            }
            let row = (|| -> Result<FormationRecord, RunDirError> {
                Ok(FormationRecord {
                    t: csv.f64(c[0])?,
                    centroid: (csv.f64(c[1])?, csv.f64(c[2])?),
                    desired_centre: (csv.f64_or_nan(c[3])?, csv.f64_or_nan(c[4])?),
                    phase: csv.uint(c[5])? as u32,
                    active: csv.uint(c[6])? as usize,
                    isocline_found: csv.uint(c[7])? != 0,
                    distance: csv.f64_or_nan(c[8])?,
                    level_error: csv.f64_or_nan(c[9])?,
                    radius_error: csv.f64_or_nan(c[10])?,
                    angle_error: csv.f64_or_nan(c[11])?,
                    joining: match joining {
                        Some(j) => csv.uint(j)? as usize,
                        None => 0,
                    },
                    survey: match &survey {
                        Some(s) => Some(SurveyColumns {
                            level: csv.f64_or_nan(s[0])?,
                            state: csv.uint(s[1])? as u32,
                            levels_done: csv.uint(s[2])? as u32,
                            path: csv.f64_or_nan(s[3])?,
                        }),
                        None => None,
                    },
                })
            })();
            match row {
                Ok(r) => rows.push(r),
                Err(_) if prefix => break,
                Err(e) => return Err(e),
            }
        }
        Ok(rows)
    }

    /// Streams `vehicles.csv` row by row (parsed by column name) into `f`,
    /// without holding the file in memory: an hour-long run has millions
    /// of rows.
    pub fn for_each_vehicle(&self, mut f: impl FnMut(&VehicleRecord)) -> Result<(), RunDirError> {
        let mut csv = CsvReader::open(&self.file(VEHICLES))?;
        let c = csv.columns(&[
            "t",
            "vehicle",
            "x",
            "y",
            "theta",
            "v",
            "omega",
            "measured",
            "true_value",
            "alive",
        ])?;
        while csv.next_row()? {
            f(&VehicleRecord {
                t: csv.f64(c[0])?,
                row: VehicleRow {
                    id: csv.uint(c[1])? as usize,
                    x: csv.f64(c[2])?,
                    y: csv.f64(c[3])?,
                    theta: csv.f64(c[4])?,
                    v: csv.f64(c[5])?,
                    omega: csv.f64(c[6])?,
                    measured: csv.opt_f64(c[7])?,
                    true_value: csv.opt_f64(c[8])?,
                    alive: csv.uint(c[9])? != 0,
                },
            });
        }
        Ok(())
    }

    /// Every row of `vehicles.csv`.
    pub fn read_vehicles(&self) -> Result<Vec<VehicleRecord>, RunDirError> {
        let mut v = Vec::new();
        self.for_each_vehicle(|r| v.push(*r))?;
        Ok(v)
    }
}
