//! The world's side of the run directory: it writes `vehicles.csv` and
//! `formation.csv` every tick and `metrics.json` at the end, measuring the
//! run against the true isocline as it goes. The same recorder serves the
//! world process and the in-process reference loop, so both write
//! byte-identical files for the same ticks. File names, columns and types
//! are those of [`fleet_common::rundir`].

use crate::metrics::{Figures, MetricsAccumulator, TrueIsocline};
use crate::terrain::Terrain;
use fleet_common::geom::{centroid, formation_error, Vec2};
use fleet_common::rundir::{
    finite, CsvWriters, FormationFigures, FormationRecord, Metrics, RunDir, RunDirError,
    Smoothness, SurveyColumns, Tracking, VehicleCounts,
};
use fleet_common::scenario::Scenario;
use std::path::Path;
use std::sync::Arc;

pub use fleet_common::rundir::VehicleRow;

/// The formation's row for one tick (what the coordinator reported, its
/// centroid and errors measured on the truth: [`FormationRow::on_truth`]).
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
    /// A survey's columns: the level tracked, the survey's state.
    pub survey: Option<SurveyColumns>,
}

impl FormationRow {
    /// This row with its centroid and formation errors measured on the
    /// truth: the true positions of the coordinator's `active` vehicles (in
    /// its cyclic order) that are alive in `vehicles`, against its commanded
    /// `radius`. The coordinator measures them on the positions it knows (a
    /// report an acoustic link delayed, a drifting navigation estimate); the
    /// metrics are of the truth. With exact navigation and ideal links the
    /// two are the same numbers, bit for bit. A row without a live active
    /// vehicle is left as it is.
    pub fn on_truth(
        mut self,
        vehicles: &[VehicleRow],
        active: impl IntoIterator<Item = usize>,
        radius: f64,
    ) -> Self {
        let mut buf = [Vec2::zeros(); fleet_common::scenario::MAX_VEHICLES];
        let mut n = 0;
        for i in active {
            let Some(r) = vehicles.get(i).filter(|r| r.id == i && r.alive) else {
                continue;
            };
            if n < buf.len() {
                buf[n] = Vec2::new(r.x, r.y);
                n += 1;
            }
        }
        let pts = &buf[..n];
        if let Some(c) = centroid(pts) {
            let e = formation_error(pts, radius);
            self.centroid = c;
            self.radius_error = e.radius_rms_rel;
            self.angle_error = e.angle_rms;
        }
        self
    }
}

/// What the recorder cannot see for itself, for `metrics.json`.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// `lockstep`, `realtime` or `reference`.
    pub mode: String,
    pub wall_time_s: f64,
    pub started: usize,
    pub final_active: usize,
    /// `completed` or `interrupted`.
    pub status: String,
    /// Wall time of ticks 1.. (the steady tick loop, without start-up and
    /// tick 0, which waits for every process to connect).
    pub tick_loop_s: Option<f64>,
    /// Moves the world's guard refused (land or off the field).
    pub guard_stops: u64,
}

/// Writes the world's files of the run directory and measures the run as
/// it goes; or, made by [`RunRecorder::metrics_only`], only measures it
/// (no file, no row formatted: what a campaign keeping summaries needs).
#[derive(Debug)]
pub struct RunRecorder {
    /// `None`: metrics only.
    files: Option<(RunDir, CsvWriters)>,
    truth: Arc<TrueIsocline>,
    terrain: Terrain,
    metrics: MetricsAccumulator,
    ticks: u64,
    dt: f64,
    motion: Option<crate::motion::FieldMotion>,
    /// A field that changes in time: its isocline at each tick's time.
    series_truth: Option<crate::moving_truth::SeriesTruth>,
    /// Rows are written for ticks 0, `row_every`, 2 `row_every`, ... and
    /// for the last tick (`[output]`); the metrics see every tick.
    row_every: u64,
    /// The newest tick's rows while they are not on file (thinned rows
    /// only): written at the end, so the file holds the final state.
    unwritten: Option<(f64, Vec<VehicleRow>, FormationRecord)>,
}

impl RunRecorder {
    /// Creates `dir` (and parents) and the CSV files with their headers.
    pub fn create(dir: &Path, sc: &Scenario, terrain: &Terrain) -> Result<Self, RunDirError> {
        std::fs::create_dir_all(dir).map_err(|source| RunDirError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
        let dir = RunDir::new(dir);
        // A grid that came in degrees: every position in degrees too.
        let lat_lon = terrain.tangent_plane().map(|p| {
            Box::new(move |x: f64, y: f64| p.to_lat_lon(x, y)) as fleet_common::rundir::LatLon
        });
        let csv = dir.create_csvs_with(lat_lon, sc.survey.is_some())?;
        let mut rec = Self::metrics_only(sc, terrain);
        rec.files = Some((dir, csv));
        Ok(rec)
    }

    /// A recorder that writes nothing: the same measurements (the same
    /// metrics, bit for bit) without formatting a single row.
    pub fn metrics_only(sc: &Scenario, terrain: &Terrain) -> Self {
        Self::metrics_only_with(
            sc,
            terrain,
            Arc::new(TrueIsocline::extract(terrain, sc.level)),
        )
    }

    /// [`RunRecorder::metrics_only`] measuring against `truth`, the true
    /// isocline of `terrain` at `sc.level` extracted once for many runs
    /// (the extraction is a large part of a short run's cost).
    pub fn metrics_only_with(sc: &Scenario, terrain: &Terrain, truth: Arc<TrueIsocline>) -> Self {
        RunRecorder {
            files: None,
            truth,
            terrain: terrain.clone(),
            metrics: MetricsAccumulator::for_scenario(sc),
            ticks: 0,
            dt: sc.dt,
            motion: sc
                .field_motion
                .as_ref()
                .map(crate::motion::FieldMotion::new),
            series_truth: crate::moving_truth::SeriesTruth::new(terrain, sc.level),
            row_every: sc.row_every(),
            unwritten: None,
        }
    }

    /// Records tick `tick`: one row per vehicle, one formation row.
    /// Returns the distance of the centroid to the true isocline.
    pub fn tick(
        &mut self,
        tick: u64,
        vehicles: &[VehicleRow],
        f: &FormationRow,
    ) -> Result<f64, RunDirError> {
        let t = tick as f64 * self.dt;
        let keeping = f.phase == fleet_common::control::Phase::Keeping as u32;
        // A moving field: the centre in the field's own frame.
        let centre = match &self.motion {
            None => f.centroid,
            Some(m) => m.to_field(f.centroid, t),
        };
        let (d, le) = match &mut self.series_truth {
            None => self.metrics.tick(
                &self.truth,
                &self.terrain,
                t,
                centre,
                f.radius_error,
                f.angle_error,
                keeping,
            ),
            Some(st) => {
                let (m, truth, field) = st.measure(centre, t);
                self.metrics.tick_measured(
                    truth,
                    field,
                    t,
                    centre,
                    m,
                    f.radius_error,
                    f.angle_error,
                    keeping,
                );
                (m.distance, m.level_error)
            }
        };
        self.metrics
            .omegas(vehicles.iter().filter(|r| r.alive).map(|r| r.omega));
        if let Some((_, csv)) = &mut self.files {
            let row = FormationRecord {
                t,
                centroid: (f.centroid.x, f.centroid.y),
                desired_centre: (f.desired_centre.x, f.desired_centre.y),
                phase: f.phase,
                active: f.active,
                isocline_found: f.isocline_found,
                distance: d,
                level_error: le,
                radius_error: f.radius_error,
                angle_error: f.angle_error,
                joining: f.joining,
                survey: f.survey,
            };
            if tick.is_multiple_of(self.row_every) {
                csv.vehicles(t, vehicles)?;
                csv.formation(&row)?;
                self.unwritten = None;
            } else {
                let mut rows = self.unwritten.take().map(|u| u.1).unwrap_or_default();
                rows.clear();
                rows.extend_from_slice(vehicles);
                self.unwritten = Some((t, rows, row));
            }
        }
        self.ticks = tick + 1;
        Ok(d)
    }

    /// Writes the newest tick's rows if thinning left them out.
    fn write_unwritten(&mut self) -> Result<(), RunDirError> {
        if let (Some((_, csv)), Some((t, rows, row))) = (&mut self.files, self.unwritten.take()) {
            csv.vehicles(t, &rows)?;
            csv.formation(&row)?;
        }
        Ok(())
    }

    /// Figures so far.
    pub fn figures(&self) -> Figures {
        let mut f = self.metrics.finish(&self.truth);
        if self.series_truth.is_some() {
            // Along which isocline? It moves and changes shape: coverage
            // and the loop time are not measured (null) for such a field.
            f.coverage = f64::NAN;
            f.loop_time_s = None;
        }
        f
    }

    /// Flushes the CSVs and writes `metrics.json` (nothing for a
    /// metrics-only recorder); returns the metrics.
    pub fn finish(mut self, sc: &Scenario, info: &RunInfo) -> Result<Metrics, RunDirError> {
        self.write_unwritten()?;
        if let Some((_, csv)) = &mut self.files {
            csv.flush()?;
        }
        let m = metrics(
            sc,
            info,
            &self.figures(),
            self.ticks,
            self.ticks as f64 * self.dt,
            &self.terrain,
        );
        if let Some((dir, _)) = &self.files {
            dir.write_metrics(&m)?;
        }
        Ok(m)
    }
}

/// The figures of a run whose world could not write `metrics.json` (it
/// was killed or failed), from the `formation.csv` it left: the tracking
/// and formation figures are those the world would have computed for the
/// ticks on file (of a thinned file, for its rows only); the turn rates
/// (smoothness) are not on file and stay `null`.
pub fn metrics_from_formation(
    sc: &Scenario,
    terrain: &Terrain,
    rows: &[FormationRecord],
    info: &RunInfo,
) -> Metrics {
    let truth = TrueIsocline::extract(terrain, sc.level);
    let mut acc = MetricsAccumulator::for_scenario(sc);
    for r in rows {
        acc.tick(
            &truth,
            terrain,
            r.t,
            Vec2::new(r.centroid.0, r.centroid.1),
            r.radius_error,
            r.angle_error,
            r.phase == fleet_common::control::Phase::Keeping as u32,
        );
    }
    let mut f = acc.finish(&truth);
    f.rms_omega = f64::NAN;
    // The rows may be thinned (`[output]`): the ticks run to the last one.
    let ticks = rows.last().map_or(0, |r| (r.t / sc.dt).round() as u64 + 1);
    metrics(sc, info, &f, ticks, ticks as f64 * sc.dt, terrain)
}

/// The world's figures of merit (docs/architecture.md, "Run directory").
pub fn metrics(
    sc: &Scenario,
    info: &RunInfo,
    f: &Figures,
    ticks: u64,
    sim_time: f64,
    terrain: &Terrain,
) -> Metrics {
    let r = sc.formation.radius;
    Metrics {
        mode: info.mode.clone(),
        status: info.status.clone(),
        terrain: terrain.name(),
        ticks,
        sim_time_s: sim_time,
        wall_time_s: info.wall_time_s,
        tick_loop_s: info.tick_loop_s,
        guard_stops: info.guard_stops,
        tracking_fraction: finite(f.tracking_fraction),
        tracking: Tracking {
            rms_distance: finite(f.rms_distance),
            p95_distance: finite(f.p95_distance),
            max_distance: finite(f.max_distance),
            mean_distance: finite(f.mean_distance),
            rms_distance_rel: finite(f.rms_distance / r),
            p95_distance_rel: finite(f.p95_distance / r),
            mean_level_error: finite(f.mean_level_error),
            coverage: finite(f.coverage),
            first_contact_s: f.first_contact_s,
            loop_time_s: f.loop_time_s,
            isocline_length: finite(f.isocline_length),
            reachable_length: f.reachable_length,
            turns: f.turns,
            closest_distance: finite(f.closest_distance),
            closest_at_s: f.closest_at_s,
        },
        formation: FormationFigures {
            rms_radius_error_rel: finite(f.rms_radius_error_rel),
            rms_angle_error_rad: finite(f.rms_angle_error_rad),
        },
        smoothness: Smoothness {
            rms_path_curvature: finite(f.rms_path_curvature),
            rms_omega: finite(f.rms_omega),
        },
        vehicles: VehicleCounts {
            started: info.started,
            final_active: info.final_active,
        },
    }
}
