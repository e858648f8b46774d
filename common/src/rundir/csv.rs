//! The CSV files of a run: `vehicles.csv` and `formation.csv`, their rows,
//! their writer and their reader.

use super::*;
use crate::decimal::{push_f64, push_opt, push_u64};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// A CSV file read line by line, its columns found by header name; errors
/// name the file and the 1-based line.
pub(super) struct CsvReader {
    path: PathBuf,
    reader: std::io::BufReader<File>,
    header: Vec<String>,
    line: usize,
    buf: String,
    /// Byte ranges of the current row's fields in `buf`.
    fields: Vec<(usize, usize)>,
}

impl CsvReader {
    pub(super) fn open(path: &Path) -> Result<CsvReader, RunDirError> {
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

    pub(super) fn err(&self, reason: String) -> RunDirError {
        RunDirError::Csv {
            path: self.path.clone(),
            line: self.line.max(1),
            reason,
        }
    }

    pub(super) fn column(&self, name: &str) -> Result<usize, RunDirError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| RunDirError::Csv {
                path: self.path.clone(),
                line: 1,
                reason: format!("no column `{name}` in the header"),
            })
    }

    pub(super) fn columns(&self, names: &[&str]) -> Result<Vec<usize>, RunDirError> {
        names.iter().map(|n| self.column(n)).collect()
    }

    /// The next non-blank line into `buf`; false at the end.
    pub(super) fn next_line(&mut self) -> Result<bool, RunDirError> {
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
    pub(super) fn next_row(&mut self) -> Result<bool, RunDirError> {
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

    pub(super) fn field(&self, col: usize) -> &str {
        let (a, b) = self.fields[col];
        self.buf[a..b].trim()
    }

    pub(super) fn f64(&self, col: usize) -> Result<f64, RunDirError> {
        let s = self.field(col);
        s.parse()
            .map_err(|_| self.err(format!("{} = {s:?} is not a number", self.header[col])))
    }

    /// A figure that may be missing (empty): NaN then.
    pub(super) fn f64_or_nan(&self, col: usize) -> Result<f64, RunDirError> {
        Ok(self.opt_f64(col)?.unwrap_or(f64::NAN))
    }

    pub(super) fn opt_f64(&self, col: usize) -> Result<Option<f64>, RunDirError> {
        if self.field(col).is_empty() {
            Ok(None)
        } else {
            self.f64(col).map(Some)
        }
    }

    pub(super) fn uint(&self, col: usize) -> Result<u64, RunDirError> {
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
    /// A survey's columns; `None` for a run that tracks one isocline.
    pub survey: Option<SurveyColumns>,
}

/// What a survey's row of `formation.csv` adds: the level tracked, the
/// survey's state (0 none, 1 running, 2 ended with its last level, 3 ended
/// by its budget), the levels done and the path so far (field units,
/// summed over the vehicles, as the coordinator counts it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveyColumns {
    pub level: f64,
    pub state: u32,
    pub levels_done: u32,
    pub path: f64,
}

/// The extra columns of `formation.csv` in a survey's run.
pub const SURVEY_COLUMNS: &str = ",level,survey_state,levels_done,survey_path";

/// The writers of the two per-tick CSVs.
pub struct CsvWriters {
    pub(super) vehicles: BufWriter<File>,
    pub(super) formation: BufWriter<File>,
    pub(super) dir: RunDir,
    /// Formation rows written: both files are flushed every
    /// [`CsvWriters::FLUSH_TICKS`] ticks, so that a world killed mid-run
    /// leaves the ticks before it on disk.
    pub(super) ticks: u64,
    pub(super) lat_lon: Option<LatLon>,
    /// The rows of one call, built before they are written.
    pub(super) line: Vec<u8>,
}

impl std::fmt::Debug for CsvWriters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvWriters")
            .field("dir", &self.dir)
            .field("ticks", &self.ticks)
            .field("lat_lon", &self.lat_lon.is_some())
            .finish_non_exhaustive()
    }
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
        if let Some(s) = &r.survey {
            line.push(b',');
            push_f64(line, s.level);
            for k in [s.state, s.levels_done] {
                line.push(b',');
                push_u64(line, k.into());
            }
            line.push(b',');
            push_f64(line, s.path);
        }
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
