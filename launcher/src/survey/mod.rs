//! A survey run (docs/survey.md): its plan, made before any process starts
//! ([`plan`]), and its products, made from the run directory once every
//! process has stopped: the charted isobaths (`chart.geojson`), the map of
//! every reading (`map.tif`), its error (`map_error.tif`), the figure
//! (`map.png`), the mission's checkpoints (`survey.csv`) and the summary's
//! `survey` object.

mod files;
pub(crate) mod plan;
mod products;

use fleet_common::rundir::{FormationRecord, RunDir, Summary, SurveySummary};
use fleet_common::scenario::{LevelsConfig, Pattern, Scenario};
use fleet_survey::map::{Method, Reading};
use fleet_world::Terrain;
use products::OutputGrid;
use std::path::Path;

/// Sibson's C¹ interpolant's flatness (Sibson's own choice).
const FLATNESS: f64 = 0.5;

/// Makes the survey's products in `out` and its summary; `rows` are
/// `formation.csv`'s. A run without a survey gets nothing.
pub(crate) fn finish(
    sc: &Scenario,
    terrain: &Terrain,
    out: &Path,
    rows: &[FormationRecord],
    s: &mut Summary,
) -> Result<(), String> {
    let Some(survey) = &sc.survey else {
        return Ok(());
    };
    let levels = match &survey.levels {
        LevelsConfig::List(v) => v.clone(),
        _ => return Err("the survey's levels were not resolved".into()),
    };
    let region = survey.region.ok_or("the survey has no region")?;
    let dir = RunDir::new(out);
    let timed = products::readings(&dir, survey.pattern).map_err(|e| e.to_string())?;
    let readings: Vec<Reading> = timed.iter().map(|(_, r)| *r).collect();
    let grid = OutputGrid::of(sc, terrain, region);
    let depth = products::is_depth(sc);
    let r_p = sc.formation.radius;
    let map = products::map_values(&grid, &readings, Method::NaturalNeighbour)?;
    let errors = products::errors(&grid, &map, depth);
    let smooth = products::map_values(&grid, &readings, Method::SibsonC1 { flatness: FLATNESS })?;
    let gradient = products::figures(&products::errors(&grid, &smooth, depth));
    let last = rows.last().and_then(|r| r.survey);
    let done = last.map_or(0, |l| l.levels_done as usize);
    let mut charts = Vec::with_capacity(levels.len());
    let mut lines = Vec::with_capacity(levels.len());
    for (k, &level) in levels.iter().enumerate() {
        let (file_lines, acc, _) = products::chart_level(&grid, &map, terrain, level, region, r_p);
        let tracked = survey.pattern == Pattern::Isoclines && k <= done;
        charts.push(products::level_chart(
            level, &acc, rows, terrain, r_p, tracked,
        ));
        lines.push((level, file_lines));
    }
    let path_km = files::path_km(&dir).map_err(|e| e.to_string())?;
    s.survey = Some(SurveySummary {
        pattern: survey.pattern.as_str().to_string(),
        levels_done: done,
        levels_total: levels.len(),
        ended: match last.map(|l| l.state) {
            Some(2) => "all-levels",
            Some(3) => "budget",
            _ => "duration",
        }
        .to_string(),
        path_km,
        lane_spacing: survey
            .lane_spacing
            .filter(|_| survey.pattern == Pattern::Lawnmower),
        region,
        region_cells: errors.region_cells,
        covered_fraction: errors.covered_fraction.unwrap_or(0.0),
        map_rmse: errors.rmse,
        map_rmse_rel: errors.rmse_rel,
        map_p95: errors.p95,
        steep_rmse: errors.steep_rmse,
        iho_1a_fraction: errors.iho_1a_fraction,
        gradient_map: Some(gradient),
        readings: readings.len(),
        levels: charts,
    });
    let products = files::Products {
        grid: &grid,
        map: &map,
        lines: &lines,
        timed: &timed,
        rows,
        sc,
        terrain,
    };
    products.write(&dir)
}
