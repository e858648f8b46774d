//! Reading a run directory for the plots: `formation.csv` in full,
//! `vehicles.csv` streamed and decimated (each path keeps at most about
//! [`MAX_POINTS`] points), polygon snapshots, and the figures of
//! `summary.json` when it is there.

use super::PlotError;
use fleet_common::rundir::RunDir;
use std::collections::BTreeMap;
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
    pub(crate) fn load(dir: &Path) -> Result<Run, PlotError> {
        let rd = RunDir::new(dir);
        let formation = read_formation(&rd)?;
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
        let (vehicles, snapshots) = read_vehicles(&rd, stride, snapshot_every)?;
        Ok(Run {
            formation,
            vehicles,
            snapshots,
            snapshot_every,
            summary: read_summary(dir),
        })
    }

    /// Number of vehicles with a path.
    pub(crate) fn vehicle_count(&self) -> usize {
        self.vehicles.len()
    }

    /// The formation radius: from `summary.json`, else the median over the
    /// snapshots of the mean vertex distance to the vertices' centroid.
    pub(crate) fn radius(&self) -> Option<f64> {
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
    pub(crate) fn first_contact(&self) -> Option<f64> {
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
    pub(crate) fn rms_distance(&self) -> Option<f64> {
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
    pub(crate) fn centre_at(&self, t: f64) -> Option<P> {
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

fn read_formation(dir: &RunDir) -> Result<Vec<FormationRow>, PlotError> {
    Ok(dir
        .read_formation()?
        .iter()
        .map(|r| FormationRow {
            t: r.t,
            c: r.centroid,
            phase: r.phase,
            distance: r.distance,
            radius_error: r.radius_error,
        })
        .collect())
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
    dir: &RunDir,
    stride: usize,
    snapshot_every: f64,
) -> Result<(Vec<VehiclePath>, Vec<Snapshot>), PlotError> {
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
    dir.for_each_vehicle(|r| {
        let (t, p) = (r.t, (r.row.x, r.row.y));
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
        let track = tracks.entry(r.row.id).or_default();
        track.path.id = r.row.id;
        track.row(p, r.row.alive, tick % stride == 0);
        if let (Some(s), true) = (snap.as_mut(), r.row.alive) {
            s.vertices.push(p);
        }
    })?;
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
    let Ok(v) = RunDir::new(path).read_summary() else {
        return Summary::default();
    };
    Summary {
        present: true,
        rms_distance: v.tracking.rms_distance,
        first_contact_s: v.tracking.first_contact_s,
        formation_radius: Some(v.formation_radius),
    }
}
