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

use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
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

    fn write_text(&self, name: &str, text: &str) -> Result<(), RunDirError> {
        let path = self.file(name);
        log_write(&path);
        std::fs::write(&path, text).map_err(|source| RunDirError::Write { path, source })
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

    /// The text of `scenario.toml`.
    pub fn read_scenario_text(&self) -> Result<String, RunDirError> {
        self.read_text(SCENARIO)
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
    pub fn write_ipc_stats(&self, st: &crate::process::IpcStats) -> Result<(), RunDirError> {
        self.write_json(&ipc_stats_file(&st.node), st)
    }

    /// Every `ipc-*.json` of the run, in file-name order.
    pub fn read_ipc_stats(&self) -> Result<Vec<crate::process::IpcStats>, RunDirError> {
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
            vehicles: open(VEHICLES, 1 << 20, VEHICLES_HEADER)?,
            formation: open(FORMATION, 1 << 18, FORMATION_HEADER)?,
            dir: self.clone(),
        })
    }

    /// Every row of `formation.csv`, parsed by column name.
    pub fn read_formation(&self) -> Result<Vec<FormationRecord>, RunDirError> {
        let path = self.file(FORMATION);
        let text = self.read_text(FORMATION)?;
        let table = Table::parse(&path, &text)?;
        let col = |n: &str| table.column(&path, n);
        let (t, phase, active) = (col("t")?, col("phase")?, col("active")?);
        let (cx, cy, found) = (col("cx")?, col("cy")?, col("isocline_found")?);
        let (dcx, dcy) = (col("desired_cx")?, col("desired_cy")?);
        let (dist, level) = (col("distance_to_isocline")?, col("level_error")?);
        let (radius, angle) = (col("radius_error")?, col("angle_error")?);
        let joining = table.header.iter().position(|h| *h == "joining");
        table
            .rows
            .iter()
            .map(|(line, f)| {
                let num = |i: usize| parse_f64(&path, *line, f, i);
                Ok(FormationRecord {
                    t: num(t)?,
                    centroid: (num(cx)?, num(cy)?),
                    desired_centre: (num(dcx)?, num(dcy)?),
                    phase: parse_int(&path, *line, f, phase)? as u32,
                    active: parse_int(&path, *line, f, active)? as usize,
                    isocline_found: parse_int(&path, *line, f, found)? != 0,
                    distance: num(dist)?,
                    level_error: num(level)?,
                    radius_error: num(radius)?,
                    angle_error: num(angle)?,
                    joining: match joining {
                        Some(j) => parse_int(&path, *line, f, j)? as usize,
                        None => 0,
                    },
                })
            })
            .collect()
    }

    /// Every row of `vehicles.csv`, parsed by column name.
    pub fn read_vehicles(&self) -> Result<Vec<VehicleRecord>, RunDirError> {
        let path = self.file(VEHICLES);
        let text = self.read_text(VEHICLES)?;
        let table = Table::parse(&path, &text)?;
        let col = |n: &str| table.column(&path, n);
        let (t, id, x, y, th) = (
            col("t")?,
            col("vehicle")?,
            col("x")?,
            col("y")?,
            col("theta")?,
        );
        let (v, om, meas, truth, alive) = (
            col("v")?,
            col("omega")?,
            col("measured")?,
            col("true_value")?,
            col("alive")?,
        );
        table
            .rows
            .iter()
            .map(|(line, f)| {
                let num = |i: usize| parse_f64(&path, *line, f, i);
                let opt = |i: usize| match f.get(i) {
                    Some(&"") => Ok(None),
                    _ => num(i).map(Some),
                };
                Ok(VehicleRecord {
                    t: num(t)?,
                    id: parse_int(&path, *line, f, id)? as usize,
                    x: num(x)?,
                    y: num(y)?,
                    theta: num(th)?,
                    v: num(v)?,
                    omega: num(om)?,
                    measured: opt(meas)?,
                    true_value: opt(truth)?,
                    alive: parse_int(&path, *line, f, alive)? != 0,
                })
            })
            .collect()
    }
}

/// A CSV split into its header and its rows (with 1-based line numbers).
struct Table<'a> {
    header: Vec<&'a str>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

impl<'a> Table<'a> {
    fn parse(path: &Path, text: &'a str) -> Result<Self, RunDirError> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| RunDirError::Csv {
                path: path.to_path_buf(),
                line: 1,
                reason: "empty file, no header".into(),
            })?
            .split(',')
            .collect();
        let rows = lines
            .enumerate()
            .filter(|(_, l)| !l.is_empty())
            .map(|(i, l)| (i + 2, l.split(',').collect()))
            .collect();
        Ok(Table { header, rows })
    }

    fn column(&self, path: &Path, name: &str) -> Result<usize, RunDirError> {
        self.header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| RunDirError::Csv {
                path: path.to_path_buf(),
                line: 1,
                reason: format!("no column `{name}` in the header"),
            })
    }
}

fn field<'a>(path: &Path, line: usize, f: &[&'a str], i: usize) -> Result<&'a str, RunDirError> {
    f.get(i).copied().ok_or_else(|| RunDirError::Csv {
        path: path.to_path_buf(),
        line,
        reason: format!("{} fields, expected at least {}", f.len(), i + 1),
    })
}

fn parse_f64(path: &Path, line: usize, f: &[&str], i: usize) -> Result<f64, RunDirError> {
    let s = field(path, line, f, i)?;
    s.parse().map_err(|_| RunDirError::Csv {
        path: path.to_path_buf(),
        line,
        reason: format!("field {} is `{s}`, not a number", i + 1),
    })
}

fn parse_int(path: &Path, line: usize, f: &[&str], i: usize) -> Result<u64, RunDirError> {
    let s = field(path, line, f, i)?;
    s.parse().map_err(|_| RunDirError::Csv {
        path: path.to_path_buf(),
        line,
        reason: format!("field {} is `{s}`, not a whole number", i + 1),
    })
}

/// One vehicle's row for one tick, as written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleRow {
    pub id: usize,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    pub measured: Option<f64>,
    pub true_value: Option<f64>,
    pub alive: bool,
}

/// A row of `vehicles.csv` as read back (with its time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleRecord {
    pub t: f64,
    pub id: usize,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    pub measured: Option<f64>,
    pub true_value: Option<f64>,
    pub alive: bool,
}

/// A row of `formation.csv` as read back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationRecord {
    pub t: f64,
    pub centroid: (f64, f64),
    pub desired_centre: (f64, f64),
    pub phase: u32,
    pub active: usize,
    pub isocline_found: bool,
    /// Distance of the centroid to the true isocline.
    pub distance: f64,
    pub level_error: f64,
    pub radius_error: f64,
    pub angle_error: f64,
    /// Vehicles flying to their slot before joining.
    pub joining: usize,
}

/// The writers of the two per-tick CSVs.
pub struct CsvWriters {
    vehicles: BufWriter<File>,
    formation: BufWriter<File>,
    dir: RunDir,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

impl CsvWriters {
    fn err(&self, name: &str) -> impl FnOnce(std::io::Error) -> RunDirError {
        let path = self.dir.file(name);
        move |source| RunDirError::Write { path, source }
    }

    /// One row per vehicle at time `t`.
    pub fn vehicles(&mut self, t: f64, rows: &[VehicleRow]) -> Result<(), RunDirError> {
        for r in rows {
            writeln!(
                self.vehicles,
                "{},{},{},{},{},{},{},{},{},{}",
                t,
                r.id,
                r.x,
                r.y,
                r.theta,
                r.v,
                r.omega,
                opt(r.measured),
                opt(r.true_value),
                r.alive as u8
            )
            .map_err(self.err(VEHICLES))?;
        }
        Ok(())
    }

    /// The formation's row at time `t`.
    pub fn formation(&mut self, r: &FormationRecord) -> Result<(), RunDirError> {
        writeln!(
            self.formation,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.t,
            r.centroid.0,
            r.centroid.1,
            r.desired_centre.0,
            r.desired_centre.1,
            r.phase,
            r.active,
            r.isocline_found as u8,
            r.distance,
            r.level_error,
            r.radius_error,
            r.angle_error,
            r.joining
        )
        .map_err(self.err(FORMATION))
    }

    /// Flushes both files.
    pub fn flush(&mut self) -> Result<(), RunDirError> {
        self.vehicles.flush().map_err(self.err(VEHICLES))?;
        self.formation.flush().map_err(self.err(FORMATION))
    }
}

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

/// Rejected messages.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Messages {
    pub rejected: u64,
    pub rejected_by_service: BTreeMap<String, u64>,
}

/// Totals of one service over every process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServiceTotals {
    pub sent: u64,
    pub received: u64,
    pub rejected: u64,
}

/// Sensor-to-command latency percentiles, µs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    pub samples: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// One process's counters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProcessIpc {
    pub ports: Vec<crate::process::PortStats>,
    pub reject_reasons: Vec<String>,
}

/// The IPC figures of a run over processes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IpcSummary {
    pub services: BTreeMap<String, ServiceTotals>,
    pub sensor_to_command_latency: Option<Latency>,
    pub missed_deadlines: u64,
    pub cpu_total_s: f64,
    pub cpu_steady_s: f64,
    pub steady_wall_s: f64,
    pub cpu_percent_of_one_core: Option<f64>,
    pub peak_rss_mb: f64,
    pub processes: BTreeMap<String, ProcessIpc>,
}

impl IpcSummary {
    /// Merges every process's `ipc-<node>.json`.
    pub fn merge(stats: &[crate::process::IpcStats]) -> IpcSummary {
        let mut s = IpcSummary::default();
        let mut peak_rss_kb = 0u64;
        for st in stats {
            for port in &st.ports {
                let e = s.services.entry(port.service.clone()).or_default();
                e.sent += port.sent;
                e.received += port.received;
                e.rejected += port.rejected;
            }
            if let Some(l) = &st.latency_us {
                s.sensor_to_command_latency = Some(Latency {
                    samples: l.samples,
                    p50_us: l.p50,
                    p99_us: l.p99,
                    max_us: l.max,
                });
            }
            s.missed_deadlines += st.missed_deadlines;
            s.cpu_total_s += st.cpu_total_s;
            s.cpu_steady_s += st.cpu_steady_s.unwrap_or(0.0);
            if st.node == crate::process::WORLD_NODE {
                s.steady_wall_s = st.steady_wall_s.unwrap_or(0.0);
            }
            peak_rss_kb = peak_rss_kb.max(st.max_rss_kb);
            s.processes.insert(
                st.node.clone(),
                ProcessIpc {
                    ports: st.ports.clone(),
                    reject_reasons: st.reject_reasons.clone(),
                },
            );
        }
        s.cpu_percent_of_one_core =
            (s.steady_wall_s > 0.0).then(|| 100.0 * s.cpu_steady_s / s.steady_wall_s);
        s.peak_rss_mb = peak_rss_kb as f64 / 1024.0;
        s
    }

    /// Rejections: the total and per service.
    pub fn messages(&self) -> Messages {
        Messages {
            rejected: self.services.values().map(|v| v.rejected).sum(),
            rejected_by_service: self
                .services
                .iter()
                .map(|(k, v)| (k.clone(), v.rejected))
                .collect(),
        }
    }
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
    /// `completed`, `interrupted`, or `holding: …` when fewer than three
    /// vehicles were left.
    pub status: String,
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> RunDir {
        let p = std::env::temp_dir().join(format!("rundir-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        RunDir::new(p)
    }

    #[test]
    fn csv_rows_round_trip_exactly() {
        let d = scratch("csv");
        let mut w = d.create_csvs().unwrap();
        let v = VehicleRow {
            id: 3,
            x: 0.1 + 0.2,
            y: -1e-300,
            theta: std::f64::consts::PI,
            v: 600.0,
            omega: -0.0,
            measured: None,
            true_value: Some(4000.000000001),
            alive: true,
        };
        w.vehicles(0.01, &[v]).unwrap();
        let f = FormationRecord {
            t: 0.01,
            centroid: (1.5, -2.25),
            desired_centre: (3.0, 4.0),
            phase: 2,
            active: 5,
            isocline_found: true,
            distance: 0.125,
            level_error: -3.5,
            radius_error: 1e-13,
            angle_error: 2e-13,
            joining: 1,
        };
        w.formation(&f).unwrap();
        w.flush().unwrap();
        let back = d.read_vehicles().unwrap();
        assert_eq!(back.len(), 1);
        let b = back[0];
        assert_eq!((b.t, b.id, b.x, b.y, b.theta), (0.01, 3, v.x, v.y, v.theta));
        assert_eq!(
            (b.measured, b.true_value, b.alive),
            (None, v.true_value, true)
        );
        assert_eq!(d.read_formation().unwrap(), vec![f]);
        std::fs::remove_dir_all(d.path()).unwrap();
    }

    #[test]
    fn a_bad_csv_names_the_file_and_line() {
        let d = scratch("bad");
        std::fs::write(d.file(FORMATION), format!("{FORMATION_HEADER}\n0,1,2\n")).unwrap();
        let e = d.read_formation().unwrap_err().to_string();
        assert!(e.contains("formation.csv line 2"), "{e}");
        std::fs::write(d.file(VEHICLES), "t,vehicle\n").unwrap();
        let e = d.read_vehicles().unwrap_err().to_string();
        assert!(e.contains("no column `x`"), "{e}");
        std::fs::remove_dir_all(d.path()).unwrap();
    }

    #[test]
    fn summary_round_trips_with_nulls() {
        let d = scratch("sum");
        let s = Summary {
            scenario: "x".into(),
            tracking: Tracking {
                rms_distance: finite(f64::NAN),
                coverage: Some(1.0),
                ..Default::default()
            },
            ..Default::default()
        };
        d.write_summary(&s).unwrap();
        let text = std::fs::read_to_string(d.file(SUMMARY)).unwrap();
        assert!(text.contains("\"rms_distance\": null"), "{text}");
        assert_eq!(d.read_summary().unwrap(), s);
        std::fs::remove_dir_all(d.path()).unwrap();
    }
}
