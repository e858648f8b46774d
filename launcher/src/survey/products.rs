//! A survey's products from its run directory: every reading mapped onto
//! the output grid (the terrain's own cells, or the region's), the map's
//! error against the truth, each level's charted isoline against the true
//! one, and the summary of it all.

use fleet_common::geom::Vec2;
use fleet_common::rundir::{MapFigures, RunDir, RunDirError};
use fleet_common::scenario::{Pattern, Scenario, TerrainKind};
use fleet_survey::grid::{Grid, GridSpec};
use fleet_survey::map::{self, MapOptions, Method, Reading};
use fleet_survey::metrics::{self, MapErrors};
use fleet_world::terrain::{Crs, GridGeoref, TangentPlane};
use fleet_world::Terrain;

/// The cells the map is made on: their georeference (as the terrain's file
/// had it, or the region's own grid), where each cell's centre is in the
/// fleet's metres, and the truth there.
#[derive(Debug)]
pub(crate) struct OutputGrid {
    pub(crate) georef: GridGeoref,
    /// Rows from the north: each cell's centre in metres (the fleet's
    /// frame), its true value (`None` on land or off the terrain), and
    /// whether it is in the region.
    pub(crate) centres: Vec<[f64; 2]>,
    pub(crate) truth: Vec<Option<f64>>,
    pub(crate) inside: Vec<bool>,
    /// The tangent plane of a grid in degrees (its chart is written in
    /// degrees).
    pub(crate) plane: Option<TangentPlane>,
    /// The cell size in metres, about.
    pub(crate) cell_m: f64,
}

impl OutputGrid {
    /// The terrain's own cells where it came from a file (its shape,
    /// transform and CRS), else the region on cells of `survey.map_cell`
    /// (default r_P / 5) in the fleet's frame.
    pub(crate) fn of(sc: &Scenario, terrain: &Terrain, region: [f64; 4]) -> OutputGrid {
        let cell = sc
            .survey
            .as_ref()
            .and_then(|s| s.map_cell)
            .unwrap_or(sc.formation.radius / 5.0);
        let georef = terrain.source().unwrap_or_else(|| {
            let [x0, y0, x1, y1] = region;
            GridGeoref {
                ncols: ((x1 - x0) / cell).ceil().max(1.0) as usize,
                nrows: ((y1 - y0) / cell).ceil().max(1.0) as usize,
                west: x0,
                north: y1,
                dx: cell,
                dy: cell,
                crs: Crs::Projected { epsg: None },
            }
        });
        let plane = match georef.crs {
            Crs::Geographic { .. } => terrain.tangent_plane(),
            Crs::Projected { .. } => None,
        };
        let cell_m = match plane {
            Some(p) => p.source_cell_m.0.min(p.source_cell_m.1),
            None => georef.dx.min(georef.dy),
        };
        let n = georef.ncols * georef.nrows;
        let (mut centres, mut truth, mut inside) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let [x0, y0, x1, y1] = region;
        for row in 0..georef.nrows {
            for col in 0..georef.ncols {
                let (u, v) = georef.centre(col, row);
                let [x, y] = match plane {
                    Some(p) => {
                        let (x, y) = p.to_xy(v, u);
                        [x, y]
                    }
                    None => [u, v],
                };
                let t = terrain.truth_value(Vec2::new(x, y));
                centres.push([x, y]);
                inside.push(t.is_some() && x >= x0 && x <= x1 && y >= y0 && y <= y1);
                truth.push(t);
            }
        }
        OutputGrid {
            georef,
            centres,
            truth,
            inside,
            plane,
            cell_m,
        }
    }

    /// A survey-crate grid of `values` (rows from the north here, from the
    /// south there), on cells of `cell_m` metres from (0, 0): for the
    /// metrics, whose gradients must be per metre.
    pub(crate) fn metric_grid(&self, values: &[Option<f64>]) -> Grid {
        let g = &self.georef;
        let spec = GridSpec {
            ncols: g.ncols,
            nrows: g.nrows,
            x0: 0.0,
            y0: 0.0,
            dx: self.cell_m,
            dy: self.cell_m,
        };
        Grid::new(spec, self.south_first(values)).expect("the values fill the grid")
    }

    /// Rows from the north turned into rows from the south.
    fn south_first(&self, values: &[Option<f64>]) -> Vec<Option<f64>> {
        let n = self.georef.ncols;
        let mut out = Vec::with_capacity(values.len());
        for row in (0..self.georef.nrows).rev() {
            out.extend_from_slice(&values[row * n..(row + 1) * n]);
        }
        out
    }

    /// A line in the fleet's metres in the file's units (degrees for a
    /// grid in degrees, `[lon, lat]`).
    pub(crate) fn to_file(&self, line: &[[f64; 2]]) -> Vec<[f64; 2]> {
        match self.plane {
            Some(pl) => line
                .iter()
                .filter_map(|p| pl.to_lat_lon(p[0], p[1]).map(|(lat, lon)| [lon, lat]))
                .collect(),
            None => line.to_vec(),
        }
    }
}

/// Every reading of `vehicles.csv` (live vehicles that read), with, for an
/// isocline survey, the gradient of the plane fitted to the tick's readings
/// of the polygon (the formation's own gradient estimate).
pub(crate) fn readings(dir: &RunDir, pattern: Pattern) -> Result<Vec<(f64, Reading)>, RunDirError> {
    let mut out: Vec<(f64, Reading)> = Vec::new();
    let mut tick: Vec<(f64, Reading)> = Vec::new();
    let flush = |tick: &mut Vec<(f64, Reading)>, out: &mut Vec<(f64, Reading)>| {
        if pattern == Pattern::Isoclines {
            if let Some(g) = plane_gradient(tick.iter().map(|(_, r)| r)) {
                for (_, r) in tick.iter_mut() {
                    r.gradient = Some(g);
                }
            }
        }
        out.append(tick);
    };
    dir.for_each_vehicle(|r| {
        if tick.first().is_some_and(|(t, _)| *t != r.t) {
            flush(&mut tick, &mut out);
        }
        if let (true, Some(m)) = (r.row.alive, r.row.measured) {
            tick.push((r.t, Reading::new(r.row.x, r.row.y, m)));
        }
    })?;
    flush(&mut tick, &mut out);
    Ok(out)
}

/// The gradient of the least-squares plane through three or more readings
/// (`None` for fewer, or collinear ones).
fn plane_gradient<'a>(rs: impl Iterator<Item = &'a Reading>) -> Option<[f64; 2]> {
    let pts: Vec<&Reading> = rs.collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my, mv) = pts.iter().fold((0.0, 0.0, 0.0), |(a, b, c), r| {
        (a + r.x / n, b + r.y / n, c + r.value / n)
    });
    let (mut sxx, mut sxy, mut syy, mut sxv, mut syv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in &pts {
        let (x, y, v) = (r.x - mx, r.y - my, r.value - mv);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sxv += x * v;
        syv += y * v;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() <= 1e-12 * (sxx * syy).max(f64::MIN_POSITIVE) || det.is_nan() {
        return None;
    }
    let g = [(syy * sxv - sxy * syv) / det, (sxx * syv - sxy * sxv) / det];
    g.iter().all(|v| v.is_finite()).then_some(g)
}

/// A map of the readings at the output grid's cells (`None` outside their
/// convex hull), readings merged within a quarter of a cell.
pub(crate) fn map_values(
    out: &OutputGrid,
    readings: &[Reading],
    method: Method,
) -> Result<Vec<Option<f64>>, String> {
    let opts = MapOptions {
        merge_radius: (out.cell_m / 4.0).max(map::MERGE_RADIUS),
    };
    map::reconstruct_points(readings, &out.centres, method, &opts)
        .map(|(v, _)| v)
        .map_err(|e| e.to_string())
}

/// The map's error figures over the region.
pub(crate) fn errors(out: &OutputGrid, values: &[Option<f64>], depth: bool) -> MapErrors {
    let (map, truth) = (out.metric_grid(values), out.metric_grid(&out.truth));
    let nrows = out.georef.nrows;
    let ncols = out.georef.ncols;
    let inside = |col: usize, row: usize| out.inside[(nrows - 1 - row) * ncols + col];
    metrics::map_errors(&map, &truth, inside, depth).expect("the same cells")
}

/// The map's figures as the summary has them.
pub(crate) fn figures(e: &MapErrors) -> MapFigures {
    MapFigures {
        map_rmse: e.rmse,
        map_rmse_rel: e.rmse_rel,
        map_p95: e.p95,
        steep_rmse: e.steep_rmse,
        iho_1a_fraction: e.iho_1a_fraction,
        covered_fraction: e.covered_fraction.unwrap_or(0.0),
    }
}

/// Whether the field is in metres of height or depth, for IHO S-44: a grid
/// file (bathymetry), or an analytic field given units by `terrain.scale`
/// and `terrain.offset` (as `auv-hills` makes its seamount's depths).
pub(crate) fn is_depth(sc: &Scenario) -> bool {
    sc.terrain.kind == TerrainKind::Grid || sc.terrain.scale != 1.0 || sc.terrain.offset != 0.0
}

/// Fine cells per side of a block of [`chart_map`]'s first, coarse pass.
const BLOCK: usize = 8;

/// The map the charts are drawn from: natural neighbour on cells of
/// `cell` metres over the region (readings merged within a quarter of a
/// cell), so that a chart is not limited by the terrain file's cells.
/// Only the cells a chart of `levels` needs are evaluated, the others are
/// NODATA: a first pass at the centres of blocks of [`BLOCK`]² cells finds
/// the blocks where the map crosses a level (or meets the hull's edge),
/// and the cells of those blocks and their neighbours are evaluated. With
/// a `swath` (an isocline survey's track) only cells within `reach` of it
/// count. (An isoline closed inside a single block, less than about
/// `BLOCK` cells across, can be missed.)
pub(crate) fn chart_map(
    region: [f64; 4],
    cell: f64,
    readings: &[Reading],
    levels: &[f64],
    swath: Option<(&[Vec2], f64)>,
) -> Result<Grid, String> {
    let [x0, y0, x1, y1] = region;
    let spec = GridSpec {
        ncols: ((x1 - x0) / cell).ceil().max(1.0) as usize,
        nrows: ((y1 - y0) / cell).ceil().max(1.0) as usize,
        x0,
        y0,
        dx: cell,
        dy: cell,
    };
    spec.validate()
        .map_err(|e| format!("the chart's grid: {e}"))?;
    let opts = MapOptions {
        merge_radius: (cell / 4.0).max(map::MERGE_RADIUS),
    };
    let map =
        map::interpolant(readings, Method::NaturalNeighbour, &opts).map_err(|e| e.to_string())?;
    let blocks = GridSpec {
        ncols: spec.ncols.div_ceil(BLOCK),
        nrows: spec.nrows.div_ceil(BLOCK),
        dx: cell * BLOCK as f64,
        dy: cell * BLOCK as f64,
        ..spec
    };
    let centres: Vec<[f64; 2]> = (0..blocks.len())
        .map(|k| blocks.centre(k % blocks.ncols, k / blocks.ncols))
        .collect();
    let (coarse, _) = map.at(&centres);
    let needed = crossing_blocks(&blocks, &coarse, levels);
    let mut wanted = vec![false; spec.len()];
    for (k, w) in wanted.iter_mut().enumerate() {
        let (c, r) = (k % spec.ncols, k / spec.ncols);
        *w = needed[blocks.index(c / BLOCK, r / BLOCK)];
    }
    if let Some((path, reach)) = swath {
        let near = near(&spec, path, reach);
        for (w, n) in wanted.iter_mut().zip(near) {
            *w &= n;
        }
    }
    let cells: Vec<usize> = (0..spec.len()).filter(|&k| wanted[k]).collect();
    let points: Vec<[f64; 2]> = cells
        .iter()
        .map(|&k| spec.centre(k % spec.ncols, k / spec.ncols))
        .collect();
    let (v, _) = map.at(&points);
    let mut values = vec![None; spec.len()];
    for (&k, v) in cells.iter().zip(v) {
        values[k] = v;
    }
    Grid::new(spec, values).map_err(|e| e.to_string())
}

/// The blocks whose own value and their eight neighbours' straddle a
/// level, or that have a neighbour outside the hull while inside it
/// themselves, and the blocks next to those.
fn crossing_blocks(blocks: &GridSpec, coarse: &[Option<f64>], levels: &[f64]) -> Vec<bool> {
    let (nc, nr) = (blocks.ncols as i64, blocks.nrows as i64);
    let at = |c: i64, r: i64| -> Option<Option<f64>> {
        (c >= 0 && r >= 0 && c < nc && r < nr).then(|| coarse[(r * nc + c) as usize])
    };
    let mut hit = vec![false; coarse.len()];
    for r in 0..nr {
        for c in 0..nc {
            let (mut lo, mut hi, mut edge, mut any) =
                (f64::INFINITY, f64::NEG_INFINITY, false, false);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    match at(c + dc, r + dr) {
                        Some(Some(v)) => {
                            lo = lo.min(v);
                            hi = hi.max(v);
                            any = true;
                        }
                        Some(None) => edge = true,
                        None => {}
                    }
                }
            }
            let crosses = levels.iter().any(|&l| lo <= l && l <= hi);
            hit[(r * nc + c) as usize] = any && (crosses || edge);
        }
    }
    // One more block round each, for isolines that bend between centres.
    let mut grown = hit.clone();
    for r in 0..nr {
        for c in 0..nc {
            if hit[(r * nc + c) as usize] {
                for dr in -1..=1 {
                    for dc in -1..=1 {
                        if at(c + dc, r + dr).is_some() {
                            grown[((r + dr) * nc + c + dc) as usize] = true;
                        }
                    }
                }
            }
        }
    }
    grown
}

/// The most readings [`rmse_at_readings`] samples.
const AT_READINGS: usize = 20_000;

/// RMS of (map − truth) at a sample of the readings' own positions, the
/// map merging readings within a quarter of `cell`: `None` without
/// readings where the truth is known.
pub(crate) fn rmse_at_readings(
    readings: &[Reading],
    terrain: &Terrain,
    cell: f64,
) -> Result<Option<f64>, String> {
    let stride = readings.len().div_ceil(AT_READINGS).max(1);
    let points: Vec<[f64; 2]> = readings
        .iter()
        .step_by(stride)
        .map(|r| [r.x, r.y])
        .collect();
    let opts = MapOptions {
        merge_radius: (cell / 4.0).max(map::MERGE_RADIUS),
    };
    let (v, _) = map::reconstruct_points(readings, &points, Method::NaturalNeighbour, &opts)
        .map_err(|e| e.to_string())?;
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, m) in points.iter().zip(v) {
        if let (Some(m), Some(t)) = (m, terrain.truth_value(Vec2::new(p[0], p[1]))) {
            sum += (m - t).powi(2);
            n += 1;
        }
    }
    Ok((n > 0).then(|| (sum / n as f64).sqrt()))
}

/// The cells of `spec` whose centre is within `reach` of a point of
/// `path` (points closer together than a cell, as a track at a tick's
/// step is, cover every cell between them).
fn near(spec: &GridSpec, path: &[Vec2], reach: f64) -> Vec<bool> {
    let mut wanted = vec![false; spec.len()];
    let span = (reach / spec.dx.min(spec.dy)).ceil() as i64 + 1;
    let mut last: Option<(usize, usize)> = None;
    for p in path {
        let Some((c, r)) = spec.cell_of(p.x, p.y) else {
            continue;
        };
        if last == Some((c, r)) {
            continue;
        }
        last = Some((c, r));
        for dr in -span..=span {
            for dc in -span..=span {
                let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                if cc < 0 || rr < 0 || cc >= spec.ncols as i64 || rr >= spec.nrows as i64 {
                    continue;
                }
                let q = spec.centre(cc as usize, rr as usize);
                if (q[0] - p.x).hypot(q[1] - p.y) <= reach {
                    wanted[spec.index(cc as usize, rr as usize)] = true;
                }
            }
        }
    }
    wanted
}
