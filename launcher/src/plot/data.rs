//! Reading a run directory for the plots: `formation.csv` in full,
//! `vehicles.csv` streamed and decimated (each path keeps at most about
//! [`MAX_POINTS`] points), polygon snapshots, and the figures of
//! `summary.json` when it is there.

use super::PlotError;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

/// Points kept per path (vehicle paths, the centre's path, time series).
pub(super) const MAX_POINTS: usize = 4000;
/// Snapshot interval of the formation polygon (s of sim time), before it is
/// stretched so that a run has at most [`MAX_SNAPSHOTS`].
const SNAPSHOT_EVERY: f64 = 5.0;
const MAX_SNAPSHOTS: usize = 40;

pub(super) type P = (f64, f64);

/// One row of `formation.csv` (the columns the plots use).
#[derive(Debug, Clone, Copy)]
pub(super) struct FormationRow {
    pub t: f64,
    pub c: P,
    pub phase: u32,
    pub distance: f64,
    pub radius_error: f64,
}

/// A vehicle's path: one segment per stretch alive.
#[derive(Debug, Clone, Default)]
pub(super) struct VehiclePath {
    pub id: usize,
    pub segments: Vec<Vec<P>>,
    /// Position at the end of the file, if alive then.
    pub last: Option<P>,
}

/// The formation polygon at time `t`: live vehicles in counter-clockwise order.
#[derive(Debug, Clone)]
pub(super) struct Snapshot {
    pub t: f64,
    pub vertices: Vec<P>,
}

/// Figures from `summary.json`, when it exists and has them.
#[derive(Debug, Clone, Default)]
pub(super) struct Summary {
    /// Whether `summary.json` was read.
    pub present: bool,
    pub rms_distance: Option<f64>,
    pub first_contact_s: Option<f64>,
    pub formation_radius: Option<f64>,
}

#[derive(Debug, Clone, Default)]
pub(super) struct Run {
    pub formation: Vec<FormationRow>,
    pub vehicles: Vec<VehiclePath>,
    pub snapshots: Vec<Snapshot>,
    pub snapshot_every: f64,
    pub summary: Summary,
}

impl Run {
    pub fn load(dir: &Path) -> Result<Run, PlotError> {
        let formation = read_formation(&dir.join("formation.csv"))?;
        let ticks = formation.len().max(1);
        let stride = ticks.div_ceil(MAX_POINTS).max(1);
        let span = match (formation.first(), formation.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        };
        let snapshot_every = SNAPSHOT_EVERY
            * (span / SNAPSHOT_EVERY / MAX_SNAPSHOTS as f64)
                .ceil()
                .max(1.0);
        let (vehicles, snapshots) =
            read_vehicles(&dir.join("vehicles.csv"), stride, snapshot_every)?;
        Ok(Run {
            formation,
            vehicles,
            snapshots,
            snapshot_every,
            summary: read_summary(dir),
        })
    }

    /// Number of vehicles with a path.
    pub fn vehicle_count(&self) -> usize {
        self.vehicles.len()
    }

    /// The formation radius: from `summary.json`, else the median over the
    /// snapshots of the mean vertex distance to the vertices' centroid.
    pub fn radius(&self) -> Option<f64> {
        if let Some(r) = self.summary.formation_radius.filter(|r| *r > 0.0) {
            return Some(r);
        }
        let mut rs: Vec<f64> = self
            .snapshots
            .iter()
            .map(|s| {
                let c = centroid(&s.vertices);
                let n = s.vertices.len() as f64;
                s.vertices.iter().map(|p| dist(*p, c)).sum::<f64>() / n
            })
            .filter(|r| r.is_finite() && *r > 0.0)
            .collect();
        rs.sort_by(f64::total_cmp);
        rs.get(rs.len() / 2).copied()
    }

    /// First contact (s): from `summary.json`, else the first tick keeping
    /// (phase 2) within 5 % of the radius of the isocline.
    pub fn first_contact(&self) -> Option<f64> {
        if self.summary.present {
            return self.summary.first_contact_s;
        }
        let r = self.radius()?;
        self.formation
            .iter()
            .find(|f| f.phase == 2 && f.distance <= 0.05 * r)
            .map(|f| f.t)
    }

    /// RMS distance of the centre to the isocline after first contact.
    pub fn rms_distance(&self) -> Option<f64> {
        if self.summary.present {
            self.summary.first_contact_s?;
            return self.summary.rms_distance;
        }
        let t0 = self.first_contact()?;
        let d: Vec<f64> = self
            .formation
            .iter()
            .filter(|f| f.t >= t0 && f.distance.is_finite())
            .map(|f| f.distance * f.distance)
            .collect();
        (!d.is_empty()).then(|| (d.iter().sum::<f64>() / d.len() as f64).sqrt())
    }

    /// The centre's position at time `t` (nearest recorded tick).
    pub fn centre_at(&self, t: f64) -> Option<P> {
        let i = self.formation.partition_point(|f| f.t < t);
        let i = i.min(self.formation.len().checked_sub(1)?);
        Some(self.formation[i].c)
    }
}

pub(super) fn centroid(v: &[P]) -> P {
    let n = v.len().max(1) as f64;
    let (sx, sy) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    (sx / n, sy / n)
}

fn dist(a: P, b: P) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// A CSV file read line by line, columns found by header name.
struct Csv {
    file: String,
    reader: BufReader<File>,
    header: Vec<String>,
    line: usize,
    buf: String,
}

/// At most this many fields per line are looked at.
const MAX_FIELDS: usize = 24;

impl Csv {
    fn open(path: &Path) -> Result<Csv, PlotError> {
        let mut csv = Csv {
            file: path.display().to_string(),
            reader: BufReader::with_capacity(1 << 20, File::open(path)?),
            header: Vec::new(),
            line: 0,
            buf: String::new(),
        };
        if !csv.next_line()? {
            return Err(csv.err(1, "empty file (no header)".into()));
        }
        csv.header = csv
            .buf
            .trim()
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        Ok(csv)
    }

    fn err(&self, line: usize, reason: String) -> PlotError {
        PlotError::Csv {
            file: self.file.clone(),
            line,
            reason,
        }
    }

    /// Indices of the named columns; an error names a missing one, or one
    /// beyond the fields the reader keeps.
    fn columns(&self, names: &[&str]) -> Result<Vec<usize>, PlotError> {
        let c: Vec<usize> = names
            .iter()
            .map(|n| self.column(n))
            .collect::<Result<_, _>>()?;
        if let Some(&max) = c.iter().max().filter(|m| **m >= MAX_FIELDS) {
            return Err(self.err(1, format!("column {max} is past the {MAX_FIELDS} read")));
        }
        Ok(c)
    }

    fn column(&self, name: &str) -> Result<usize, PlotError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| self.err(1, format!("no column `{name}` in the header")))
    }

    /// Reads the next non-blank line into `buf`; false at the end.
    fn next_line(&mut self) -> Result<bool, PlotError> {
        loop {
            self.buf.clear();
            if self.reader.read_line(&mut self.buf)? == 0 {
                return Ok(false);
            }
            self.line += 1;
            if !self.buf.trim().is_empty() {
                return Ok(true);
            }
        }
    }

    /// Splits the current line; checks it has as many fields as the header.
    fn fields(&self) -> Result<[&str; MAX_FIELDS], PlotError> {
        let mut f = [""; MAX_FIELDS];
        let mut n = 0;
        for (i, s) in self
            .buf
            .trim_end_matches(['\n', '\r'])
            .split(',')
            .enumerate()
        {
            if i < MAX_FIELDS {
                f[i] = s.trim();
            }
            n = i + 1;
        }
        if n != self.header.len() {
            let reason = format!("{n} fields, the header has {}", self.header.len());
            return Err(self.err(self.line, reason));
        }
        Ok(f)
    }

    /// Field `col`; empty is NaN (missing) unless `required`.
    fn num(&self, f: &[&str], col: usize, required: bool) -> Result<f64, PlotError> {
        let s = f[col];
        if s.is_empty() && !required {
            return Ok(f64::NAN);
        }
        s.parse::<f64>().map_err(|_| {
            let name = &self.header[col];
            self.err(self.line, format!("{name} = {s:?} is not a number"))
        })
    }
}

fn read_formation(path: &Path) -> Result<Vec<FormationRow>, PlotError> {
    let mut csv = Csv::open(path)?;
    let cols = [
        "t",
        "cx",
        "cy",
        "phase",
        "distance_to_isocline",
        "radius_error",
    ];
    let c = csv.columns(&cols)?;
    let mut rows = Vec::new();
    while csv.next_line()? {
        let f = csv.fields()?;
        let phase = csv.num(&f, c[3], false)?;
        rows.push(FormationRow {
            t: csv.num(&f, c[0], true)?,
            c: (csv.num(&f, c[1], true)?, csv.num(&f, c[2], true)?),
            phase: if phase.is_finite() { phase as u32 } else { 0 },
            distance: csv.num(&f, c[4], false)?,
            radius_error: csv.num(&f, c[5], false)?,
        });
    }
    Ok(rows)
}

/// Per-vehicle state while streaming `vehicles.csv`.
#[derive(Default)]
struct Track {
    path: VehiclePath,
    alive: bool,
    last: P,
    last_kept: bool,
}

impl Track {
    fn row(&mut self, p: P, alive: bool, keep: bool) {
        if alive {
            if !self.alive {
                self.path.segments.push(Vec::new());
            }
            let keep = keep || !self.alive;
            if keep {
                self.path.segments.last_mut().expect("segment").push(p);
            }
            self.last = p;
            self.last_kept = keep;
        } else if self.alive && !self.last_kept {
            self.path
                .segments
                .last_mut()
                .expect("segment")
                .push(self.last);
        }
        self.alive = alive;
    }
}

fn read_vehicles(
    path: &Path,
    stride: usize,
    snapshot_every: f64,
) -> Result<(Vec<VehiclePath>, Vec<Snapshot>), PlotError> {
    let mut csv = Csv::open(path)?;
    let cols = ["t", "vehicle", "x", "y", "alive"];
    let c = csv.columns(&cols)?;
    let mut tracks: BTreeMap<usize, Track> = BTreeMap::new();
    let mut snapshots = Vec::new();
    let (mut tick, mut t_cur) = (0usize, f64::NAN);
    let mut next_snap = f64::NEG_INFINITY;
    let mut snap: Option<Snapshot> = None;
    let flush = |snap: &mut Option<Snapshot>, out: &mut Vec<Snapshot>| {
        if let Some(mut s) = snap.take() {
            if s.vertices.len() >= 3 {
                ccw_sort(&mut s.vertices);
                out.push(s);
            }
        }
    };
    while csv.next_line()? {
        let f = csv.fields()?;
        let t = csv.num(&f, c[0], true)?;
        let id = csv.num(&f, c[1], true)?;
        if !(id >= 0.0 && id.fract() == 0.0) {
            return Err(csv.err(csv.line, format!("vehicle = {:?} is not an id", f[c[1]])));
        }
        let p = (csv.num(&f, c[2], true)?, csv.num(&f, c[3], true)?);
        let alive = csv.num(&f, c[4], true)? != 0.0;
        if t.to_bits() != t_cur.to_bits() {
            if !t_cur.is_nan() {
                tick += 1;
            }
            t_cur = t;
            flush(&mut snap, &mut snapshots);
            if next_snap == f64::NEG_INFINITY {
                next_snap = t;
            }
            if t >= next_snap {
                snap = Some(Snapshot {
                    t,
                    vertices: Vec::new(),
                });
                while next_snap <= t {
                    next_snap += snapshot_every;
                }
            }
        }
        let track = tracks.entry(id as usize).or_default();
        track.path.id = id as usize;
        track.row(p, alive, tick % stride == 0);
        if let (Some(s), true) = (snap.as_mut(), alive) {
            s.vertices.push(p);
        }
    }
    flush(&mut snap, &mut snapshots);
    let mut paths = Vec::with_capacity(tracks.len());
    for (_, mut tr) in tracks {
        if tr.alive {
            if !tr.last_kept {
                tr.path.segments.last_mut().expect("segment").push(tr.last);
            }
            tr.path.last = Some(tr.last);
        }
        paths.push(tr.path);
    }
    // The last tick's polygon closes the sequence of snapshots.
    let alive: Vec<P> = paths.iter().filter_map(|p| p.last).collect();
    if alive.len() >= 3 && !snapshots.last().is_some_and(|s| s.t >= t_cur) {
        let mut vertices = alive;
        ccw_sort(&mut vertices);
        snapshots.push(Snapshot { t: t_cur, vertices });
    }
    Ok((paths, snapshots))
}

/// Counter-clockwise order around the centroid (the coordinator's cyclic
/// order for a convex formation).
fn ccw_sort(v: &mut [P]) {
    let c = centroid(v);
    v.sort_by(|a, b| {
        let aa = (a.1 - c.1).atan2(a.0 - c.0);
        let ab = (b.1 - c.1).atan2(b.0 - c.0);
        aa.total_cmp(&ab)
    });
}

fn read_summary(path: &Path) -> Summary {
    let Ok(v) = fleet_common::rundir::RunDir::new(path).read_summary() else {
        return Summary::default();
    };
    Summary {
        present: true,
        rms_distance: v.tracking.rms_distance,
        first_contact_s: v.tracking.first_contact_s,
        formation_radius: Some(v.formation_radius),
    }
}
