//! The survey's files: `chart.geojson`, `map.tif`, `map_error.tif`,
//! `map.png` and `survey.csv`, each written whole (into a temporary name,
//! then renamed).

use super::products::{self, OutputGrid};
use fleet_common::rundir::{log_write, FormationRecord, RunDir, RunDirError};
use fleet_common::scenario::{Pattern, Scenario};
use fleet_plot::survey::{survey_png, Raster, SurveyFigure};
use fleet_survey::map::{Method, Reading};
use fleet_world::terrain::geotiff::write::write_f32;
use fleet_world::Terrain;
use std::collections::BTreeMap;
use std::path::Path;

/// Every product, and what it is made of.
pub(super) struct Products<'a> {
    pub(super) grid: &'a OutputGrid,
    /// The natural-neighbour map at the grid's cells.
    pub(super) map: &'a [Option<f64>],
    /// Each level's charted isoline, in the map's units.
    pub(super) lines: &'a [(f64, Vec<Vec<[f64; 2]>>)],
    /// Every reading with its time.
    pub(super) timed: &'a [(f64, Reading)],
    pub(super) rows: &'a [FormationRecord],
    pub(super) sc: &'a Scenario,
    pub(super) terrain: &'a Terrain,
}

/// GeoTIFF NODATA.
const NODATA: f32 = -9999.0;

impl Products<'_> {
    /// Writes every file into `dir`.
    pub(super) fn write(&self, dir: &RunDir) -> Result<(), String> {
        let file = |name: &str| dir.file(name);
        write_whole(&file("chart.geojson"), |p| {
            std::fs::write(p, fleet_survey::geojson::chart_geojson(self.lines))
                .map_err(|e| e.to_string())
        })?;
        let g = &self.grid.georef;
        write_whole(&file("map.tif"), |p| {
            write_f32(p, g, self.map, NODATA).map_err(|e| e.to_string())
        })?;
        let error: Vec<Option<f64>> = self
            .map
            .iter()
            .zip(&self.grid.truth)
            .map(|(m, t)| Some((*m)? - (*t)?))
            .collect();
        write_whole(&file("map_error.tif"), |p| {
            write_f32(p, g, &error, NODATA).map_err(|e| e.to_string())
        })?;
        write_whole(&file("map.png"), |p| {
            survey_png(p, &self.figure(dir, &error)).map_err(|e| e.to_string())
        })?;
        let csv = self.checkpoints()?;
        write_whole(&file("survey.csv"), |p| {
            std::fs::write(p, &csv).map_err(|e| e.to_string())
        })
    }

    /// The four panels of `map.png`, in the map's units.
    fn figure(&self, dir: &RunDir, error: &[Option<f64>]) -> SurveyFigure {
        let g = &self.grid.georef;
        let raster = |values: &[Option<f64>]| Raster {
            ncols: g.ncols,
            nrows: g.nrows,
            values: values.to_vec(),
        };
        let to_map = |x: f64, y: f64| -> [f64; 2] {
            match self.grid.plane.and_then(|p| p.to_lat_lon(x, y)) {
                Some((lat, lon)) => [lon, lat],
                None => [x, y],
            }
        };
        let mut by_vehicle: BTreeMap<usize, Vec<[f64; 2]>> = BTreeMap::new();
        let _ = dir.for_each_vehicle(|r| {
            if r.row.alive {
                by_vehicle
                    .entry(r.row.id)
                    .or_default()
                    .push(to_map(r.row.x, r.row.y));
            }
        });
        let true_lines = self
            .lines
            .iter()
            .flat_map(|(level, _)| super::charting::true_lines(self.terrain, *level))
            .map(|l| l.iter().map(|p| to_map(p[0], p[1])).collect())
            .collect();
        SurveyFigure {
            title: format!(
                "{} — {} survey of {} levels",
                self.sc.name,
                self.sc.survey.as_ref().map_or("", |s| s.pattern.as_str()),
                self.lines.len()
            ),
            extent: [
                g.west,
                g.north - g.nrows as f64 * g.dy,
                g.west + g.ncols as f64 * g.dx,
                g.north,
            ],
            truth: raster(&self.grid.truth),
            map: raster(self.map),
            error: raster(error),
            tracks: by_vehicle.into_values().collect(),
            charted: self.lines.iter().flat_map(|(_, l)| l.clone()).collect(),
            true_lines,
        }
    }

    /// `survey.csv`: at each checkpoint (each level done; a lawnmower's
    /// every fifth of its path) and at the end, the path so far and the
    /// map of the readings so far.
    fn checkpoints(&self) -> Result<String, String> {
        let mut out = String::from(
            "checkpoint,t_s,distance_km,levels_done,readings,map_rmse,map_rmse_rel,map_p95,steep_rmse,covered_fraction\n",
        );
        let depth = products::is_depth(self.sc);
        for (k, (t, km, done)) in self.checkpoint_times().into_iter().enumerate() {
            let readings: Vec<Reading> = self
                .timed
                .iter()
                .take_while(|(rt, _)| *rt <= t)
                .map(|(_, r)| *r)
                .collect();
            let e = match products::map_values(self.grid, &readings, Method::NaturalNeighbour) {
                Ok(map) => Some(products::errors(self.grid, &map, depth)),
                Err(_) => None,
            };
            let f = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
            out += &format!(
                "{k},{t},{km},{done},{},{},{},{},{},{}\n",
                readings.len(),
                f(e.and_then(|e| e.rmse)),
                f(e.and_then(|e| e.rmse_rel)),
                f(e.and_then(|e| e.p95)),
                f(e.and_then(|e| e.steep_rmse)),
                f(e.and_then(|e| e.covered_fraction)),
            );
        }
        Ok(out)
    }

    /// (time, path km, levels done) of each checkpoint, in order.
    fn checkpoint_times(&self) -> Vec<(f64, f64, u32)> {
        let survey_of =
            |r: &FormationRecord| r.survey.map_or((0.0, 0), |s| (s.path, s.levels_done));
        let mut v: Vec<(f64, f64, u32)> = Vec::new();
        let lawnmower = self
            .sc
            .survey
            .as_ref()
            .is_some_and(|s| s.pattern == Pattern::Lawnmower);
        let total = self.rows.last().map_or(0.0, |r| survey_of(r).0);
        let mut next_fifth = 1;
        let mut last_done = 0;
        for r in self.rows {
            let (path, done) = survey_of(r);
            let due = match lawnmower {
                true => total > 0.0 && next_fifth < 5 && path >= total * next_fifth as f64 / 5.0,
                false => done > last_done,
            };
            if due {
                v.push((r.t, path / 1000.0, done));
                next_fifth += 1;
                last_done = done;
            }
        }
        if let Some(r) = self.rows.last() {
            let (path, done) = survey_of(r);
            if v.last().is_none_or(|c| c.0 < r.t) {
                v.push((r.t, path / 1000.0, done));
            }
        }
        v
    }
}

/// The true path the vehicles travelled, summed, km (from `vehicles.csv`).
pub(super) fn path_km(dir: &RunDir) -> Result<f64, RunDirError> {
    let mut last: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    let mut path = 0.0;
    dir.for_each_vehicle(|r| {
        let p = (r.row.x, r.row.y);
        if let Some(q) = last.insert(r.row.id, p) {
            if r.row.alive {
                path += (p.0 - q.0).hypot(p.1 - q.1);
            }
        }
    })?;
    Ok(path / 1000.0)
}

/// Writes `path` whole: into a temporary name beside it first, then renamed.
fn write_whole(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    log_write(path);
    // `map.tmp.png`: writers that pick the format by the extension keep it.
    let tmp = path.with_extension(format!(
        "tmp.{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    write(&tmp).map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}
