//! A survey run (docs/survey.md): its plan, made before any process starts
//! ([`plan`]), and its products, made from the run directory once every
//! process has stopped: the charted isobaths (`chart.geojson`), the map of
//! every reading (`map.tif`), its error (`map_error.tif`), the figure
//! (`map.png`), the mission's checkpoints (`survey.csv`) and the summary's
//! `survey` object.

mod charting;
mod files;
mod lanes;
pub(crate) mod plan;
mod products;

use fleet_common::geom::Vec2;
use fleet_common::rundir::{
    FormationFigures, FormationRecord, RunDir, Summary, SurveySummary, Tracking,
};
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
    let cell = survey.map_cell.unwrap_or(r_p / 5.0);
    let track: Vec<Vec2> = rows
        .iter()
        .filter(|r| r.phase == 2)
        .map(|r| Vec2::new(r.centroid.0, r.centroid.1))
        .collect();
    let swath = (survey.pattern == Pattern::Isoclines).then_some((&track[..], 1.5 * r_p));
    let chart = products::chart_map(region, cell, &readings, &levels, swath)?;
    let judge = charting::Judge {
        out: &grid,
        chart: &chart,
        terrain,
        region,
        r_p,
        rows,
    };
    let mut charts = Vec::with_capacity(levels.len());
    let mut lines = Vec::with_capacity(levels.len());
    for (k, &level) in levels.iter().enumerate() {
        let tracked = (survey.pattern == Pattern::Isoclines).then_some(k <= done);
        let (file_lines, level_chart) = charting::chart_level(&judge, level, tracked);
        charts.push(level_chart);
        lines.push((level, file_lines));
    }
    let path_km = files::path_km(&dir).map_err(|e| e.to_string())?;
    keep_survey_figures(s, survey.pattern);
    s.survey = Some(SurveySummary {
        pattern: survey.pattern.as_str().to_string(),
        levels_done: done,
        levels_total: levels.len(),
        ended: match last.map(|l| l.state) {
            Some(2) if survey.pattern == Pattern::Lawnmower => "all-lanes",
            Some(2) => "all-levels",
            Some(3) => "budget",
            _ => "duration",
        }
        .to_string(),
        path_km,
        lane_spacing: survey
            .lane_spacing
            .filter(|_| survey.pattern == Pattern::Lawnmower),
        lane_angle: (survey.pattern == Pattern::Lawnmower).then_some(survey.lane_angle),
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
        readings_rmse: products::rmse_at_readings(&readings, terrain, cell)?,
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

/// The run's figures that mean something for a survey. The world measures
/// the distance to one level (the first); a survey's tracking figures are
/// per level, in `survey.levels[]`, so only the contact is kept. A
/// lawnmower's vehicles fly apart: there is no polygon to measure.
fn keep_survey_figures(s: &mut Summary, pattern: Pattern) {
    let t = &s.tracking;
    s.tracking = Tracking {
        first_contact_s: t.first_contact_s,
        closest_distance: t.closest_distance,
        closest_at_s: t.closest_at_s,
        ..Tracking::default()
    };
    if pattern == Pattern::Lawnmower {
        s.formation = FormationFigures::default();
    }
}
