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

use crate::decimal::{push_f64, push_opt, push_u64};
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
        self.create_csvs_with(None)
    }

    /// [`RunDir::create_csvs`]; with `lat_lon`, `vehicles.csv` has the
    /// columns `lat,lon` too.
    pub fn create_csvs_with(&self, lat_lon: Option<LatLon>) -> Result<CsvWriters, RunDirError> {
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
            formation: open(FORMATION, 1 << 18, FORMATION_HEADER)?,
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

/// A CSV file read line by line, its columns found by header name; errors
/// name the file and the 1-based line.
struct CsvReader {
    path: PathBuf,
    reader: std::io::BufReader<File>,
    header: Vec<String>,
    line: usize,
    buf: String,
    /// Byte ranges of the current row's fields in `buf`.
    fields: Vec<(usize, usize)>,
}

impl CsvReader {
    fn open(path: &Path) -> Result<CsvReader, RunDirError> {
        let file = File::open(path).map_err(|source| RunDirError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut csv = CsvReader {
            path: path.to_path_buf(),
            reader: std::io::BufReader::with_capacity(1 << 20, file),
            header: Vec::new(),
            line: 0,
            buf: String::new(),
            fields: Vec::new(),
        };
        if !csv.next_line()? {
            return Err(csv.err("empty file, no header".into()));
        }
        csv.header = csv
            .buf
            .trim()
            .split(',')
            .map(|h| h.trim().to_string())
            .collect();
        Ok(csv)
    }

    fn err(&self, reason: String) -> RunDirError {
        RunDirError::Csv {
            path: self.path.clone(),
            line: self.line.max(1),
            reason,
        }
    }

    fn column(&self, name: &str) -> Result<usize, RunDirError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| RunDirError::Csv {
                path: self.path.clone(),
                line: 1,
                reason: format!("no column `{name}` in the header"),
            })
    }

    fn columns(&self, names: &[&str]) -> Result<Vec<usize>, RunDirError> {
        names.iter().map(|n| self.column(n)).collect()
    }

    /// The next non-blank line into `buf`; false at the end.
    fn next_line(&mut self) -> Result<bool, RunDirError> {
        loop {
            self.buf.clear();
            let n =
                std::io::BufRead::read_line(&mut self.reader, &mut self.buf).map_err(|source| {
                    RunDirError::Read {
                        path: self.path.clone(),
                        source,
                    }
                })?;
            if n == 0 {
                return Ok(false);
            }
            self.line += 1;
            if !self.buf.trim().is_empty() {
                return Ok(true);
            }
        }
    }

    /// The next row, split into fields; false at the end. A row must have
    /// as many fields as the header.
    fn next_row(&mut self) -> Result<bool, RunDirError> {
        if !self.next_line()? {
            return Ok(false);
        }
        self.fields.clear();
        let text = self.buf.trim_end_matches(['\n', '\r']);
        let mut start = 0;
        for part in text.split(',') {
            self.fields.push((start, start + part.len()));
            start += part.len() + 1;
        }
        if self.fields.len() != self.header.len() {
            let reason = format!(
                "{} fields, the header has {}",
                self.fields.len(),
                self.header.len()
            );
            return Err(self.err(reason));
        }
        Ok(true)
    }

    fn field(&self, col: usize) -> &str {
        let (a, b) = self.fields[col];
        self.buf[a..b].trim()
    }

    fn f64(&self, col: usize) -> Result<f64, RunDirError> {
        let s = self.field(col);
        s.parse()
            .map_err(|_| self.err(format!("{} = {s:?} is not a number", self.header[col])))
    }

    /// A figure that may be missing (empty): NaN then.
    fn f64_or_nan(&self, col: usize) -> Result<f64, RunDirError> {
        Ok(self.opt_f64(col)?.unwrap_or(f64::NAN))
    }

    fn opt_f64(&self, col: usize) -> Result<Option<f64>, RunDirError> {
        if self.field(col).is_empty() {
            Ok(None)
        } else {
            self.f64(col).map(Some)
        }
    }

    fn uint(&self, col: usize) -> Result<u64, RunDirError> {
        let s = self.field(col);
        s.parse().map_err(|_| {
            self.err(format!(
                "{} = {s:?} is not a whole number",
                self.header[col]
            ))
        })
    }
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

/// A row of `vehicles.csv` as read back: the time and the row written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleRecord {
    pub t: f64,
    pub row: VehicleRow,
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
    /// Formation rows written: both files are flushed every
    /// [`CsvWriters::FLUSH_TICKS`] ticks, so that a world killed mid-run
    /// leaves the ticks before it on disk.
    ticks: u64,
    lat_lon: Option<LatLon>,
    /// The rows of one call, built before they are written.
    line: Vec<u8>,
}

impl CsvWriters {
    /// Ticks between flushes of the per-tick files.
    pub const FLUSH_TICKS: u64 = 256;
    fn err(&self, name: &str) -> impl FnOnce(std::io::Error) -> RunDirError {
        let path = self.dir.file(name);
        move |source| RunDirError::Write { path, source }
    }

    /// One row per vehicle at time `t`.
    pub fn vehicles(&mut self, t: f64, rows: &[VehicleRow]) -> Result<(), RunDirError> {
        let line = &mut self.line;
        line.clear();
        for r in rows {
            push_f64(line, t);
            line.push(b',');
            push_u64(line, r.id as u64);
            line.push(b',');
            for x in [r.x, r.y, r.theta, r.v, r.omega] {
                push_f64(line, x);
                line.push(b',');
            }
            push_opt(line, r.measured);
            line.push(b',');
            push_opt(line, r.true_value);
            line.push(b',');
            push_u64(line, u64::from(r.alive));
            match self.lat_lon.as_ref().map(|f| f(r.x, r.y)) {
                None => {}
                Some(Some((lat, lon))) => {
                    line.push(b',');
                    push_f64(line, lat);
                    line.push(b',');
                    push_f64(line, lon);
                }
                Some(None) => line.extend_from_slice(b",,"),
            }
            line.push(b'\n');
        }
        self.vehicles
            .write_all(&self.line)
            .map_err(self.err(VEHICLES))
    }

    /// The formation's row at time `t`.
    pub fn formation(&mut self, r: &FormationRecord) -> Result<(), RunDirError> {
        let line = &mut self.line;
        line.clear();
        for x in [
            r.t,
            r.centroid.0,
            r.centroid.1,
            r.desired_centre.0,
            r.desired_centre.1,
        ] {
            push_f64(line, x);
            line.push(b',');
        }
        for k in [r.phase.into(), r.active as u64, r.isocline_found.into()] {
            push_u64(line, k);
            line.push(b',');
        }
        for x in [r.distance, r.level_error, r.radius_error, r.angle_error] {
            push_f64(line, x);
            line.push(b',');
        }
        push_u64(line, r.joining as u64);
        line.push(b'\n');
        self.formation
            .write_all(&self.line)
            .map_err(self.err(FORMATION))?;
        self.ticks += 1;
        if self.ticks.is_multiple_of(Self::FLUSH_TICKS) {
            self.flush()?;
        }
        Ok(())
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
    /// Wake-ups (blocking waits) per tick over the steady window.
    #[serde(default)]
    pub wakeups_per_tick: Option<f64>,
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
    /// Wake-ups (blocking waits) per tick of every process together over
    /// the steady window.
    pub wakeups_per_tick: Option<f64>,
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
                    wakeups_per_tick: st.wakeups_per_tick,
                },
            );
        }
        s.cpu_percent_of_one_core =
            (s.steady_wall_s > 0.0).then(|| 100.0 * s.cpu_steady_s / s.steady_wall_s);
        s.peak_rss_mb = peak_rss_kb as f64 / 1024.0;
        let w: Vec<f64> = stats.iter().filter_map(|st| st.wakeups_per_tick).collect();
        s.wakeups_per_tick = (!w.is_empty()).then(|| w.iter().sum());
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
        assert_eq!(back, vec![VehicleRecord { t: 0.01, row: v }]);
        assert_eq!(d.read_formation().unwrap(), vec![f]);
        std::fs::remove_dir_all(d.path()).unwrap();
    }

    #[test]
    fn a_bad_csv_names_the_file_and_line() {
        let d = scratch("bad");
        std::fs::write(d.file(FORMATION), format!("{FORMATION_HEADER}\n0,1,2\n")).unwrap();
        let e = d.read_formation().unwrap_err().to_string();
        assert!(e.contains("formation.csv line 2"), "{e}");
        assert!(e.contains("3 fields, the header has 13"), "{e}");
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
