//! A whole survey, end to end, against analytic truth: a conical basin whose
//! isobaths are circles, surveyed once by isocline following and once by a
//! lawnmower of equal path length.

use fleet_survey::chart::accuracy;
use fleet_survey::contour::contour;
use fleet_survey::geojson::chart_geojson;
use fleet_survey::grid::{Grid, GridSpec};
use fleet_survey::ladder::{order, resolve, Levels};
use fleet_survey::lawnmower::{plan, polyline_length, spacing_for_path, Layout, Region};
use fleet_survey::map::{reconstruct, MapOutcome, Method, Reading};
use fleet_survey::metrics::map_errors;
use std::f64::consts::TAU;

const C: [f64; 2] = [200.0, 200.0];

/// Seabed height (m): −20 m at the centre, 0.2 m deeper per metre outwards
/// (a seamount): the isobath at level `z` is the circle of radius
/// `(−20 − z)/0.2` round `C`.
fn depth(x: f64, y: f64) -> f64 {
    -20.0 - 0.2 * (x - C[0]).hypot(y - C[1])
}

fn radius_of(level: f64) -> f64 {
    (-20.0 - level) / 0.2
}

fn circle(r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|k| {
            let t = TAU * (k % n) as f64 / n as f64;
            [C[0] + r * t.cos(), C[1] + r * t.sin()]
        })
        .collect()
}

/// Readings every `ds` metres along polylines, ends included.
fn read_along(paths: &[Vec<[f64; 2]>], ds: f64) -> Vec<Reading> {
    let mut out = Vec::new();
    for path in paths {
        if let Some(&[x, y]) = path.last() {
            out.push(Reading::new(x, y, depth(x, y)));
        }
        for w in path.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let n = (len / ds).ceil().max(1.0) as usize;
            for i in 0..n {
                let t = i as f64 / n as f64;
                let (x, y) = (
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                );
                out.push(Reading::new(x, y, depth(x, y)));
            }
        }
    }
    out
}

fn spec() -> GridSpec {
    GridSpec {
        ncols: 100,
        nrows: 100,
        x0: 0.0,
        y0: 0.0,
        dx: 4.0,
        dy: 4.0,
    }
}

/// The annulus between the innermost and outermost isobath followed
/// (inside the innermost ring nothing tells a map of the summit).
fn annulus(col: usize, row: usize) -> bool {
    let [x, y] = spec().centre(col, row);
    let d = (x - C[0]).hypot(y - C[1]);
    d > 55.0 && d < 145.0
}

/// The survey's region of evaluation for charts.
fn inside(x: f64, y: f64) -> bool {
    (40.0..=360.0).contains(&x) && (40.0..=360.0).contains(&y)
}

/// Levels every 10 m across the range of the field within 160 m of the
/// summit, in visiting order from a start near the summit.
fn ladder_of_the_survey() -> Vec<f64> {
    let near: Vec<f64> = (0..spec().len())
        .filter_map(|i| {
            let [x, y] = spec().centre(i % 100, i / 100);
            ((x - C[0]).hypot(y - C[1]) < 160.0).then(|| depth(x, y))
        })
        .collect();
    let lo = near.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = near.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ladder = resolve(&Levels::Resolution { vertical: 10.0 }, (lo, hi)).unwrap();
    assert_eq!(ladder, vec![-50.0, -40.0, -30.0]);
    let visits = order(&ladder, -21.0);
    assert_eq!(visits, vec![-30.0, -40.0, -50.0], "shallow end first");
    visits
}

/// Checks one survey's map and its chart of `level` (a circle of radius
/// `r`): the chart within `bound` metres of the truth and covering it, the
/// map covering `covered` of the annulus. Returns the map's RMSE there.
fn check_survey(name: &str, map: &MapOutcome, level: f64, bound: f64, covered: f64) -> f64 {
    let r = radius_of(level);
    let truth_line = vec![circle(r, 3600)];
    let a = accuracy(&contour(&map.grid, level), &truth_line, 0.5, bound, inside).unwrap();
    eprintln!("{name}: {a:?}");
    let (mean, hausdorff) = (a.mean_error.unwrap(), a.hausdorff.unwrap());
    assert!(
        mean <= hausdorff && hausdorff < bound,
        "{name}: {mean}, {hausdorff} vs {bound}"
    );
    assert!(a.charted_fraction.unwrap() > 0.99, "{name}: {a:?}");
    assert!((a.true_length - TAU * r).abs() < 0.01 * r);
    let truth = Grid::from_fn(spec(), depth).unwrap();
    let e = map_errors(&map.grid, &truth, annulus, true).unwrap();
    eprintln!("{name}: {e:?}");
    let region_cells = (0..spec().len())
        .filter(|&i| annulus(i % 100, i / 100))
        .count();
    assert_eq!(e.region_cells, region_cells);
    let got = e.covered_fraction.unwrap();
    assert!((got - covered).abs() < 1e-12, "{name}: {got} vs {covered}");
    e.rmse.unwrap()
}

#[test]
fn isocline_survey_versus_equal_effort_lawnmower() {
    // Isocline following: each isobath is a circle, ridden by one vehicle.
    let loops: Vec<Vec<[f64; 2]>> = ladder_of_the_survey()
        .iter()
        .map(|&l| circle(radius_of(l), 720))
        .collect();
    let effort: f64 = loops.iter().map(|l| polyline_length(l)).sum();
    let iso_map = reconstruct(&read_along(&loops, 2.0), &spec(), Method::NaturalNeighbour).unwrap();

    // A lawnmower of the same effort over the square holding the circles.
    let region = Region {
        x0: 40.0,
        y0: 40.0,
        x1: 360.0,
        y1: 360.0,
        angle: 0.0,
    };
    let s = spacing_for_path(&region, 1, Layout::OneLaneEach, effort).unwrap();
    let mower = plan(&region, 1, s, Layout::OneLaneEach).unwrap();
    assert!(mower.path_length() <= effort && mower.path_length() > 0.85 * effort);
    let mow_map = reconstruct(
        &read_along(&mower.paths, 2.0),
        &spec(),
        Method::NaturalNeighbour,
    )
    .unwrap();

    // The middle isobath, r = 100 m. Between lanes s apart a map is close to
    // linear interpolation across the gap, whose error in value is at most
    // f''·s²/8, with f'' ≤ 0.2/(r − s/2) on a gap cutting the circle;
    // divided by the slope 0.2, an error in position of s²/(8(r − s/2)),
    // plus a cell for the contouring. A chart from readings on the isobath
    // itself is within a cell of it.
    let (level, dx) = (-40.0, spec().dx);
    let r = radius_of(level);
    let mow_bound = s * s / (8.0 * (r - s / 2.0)) + dx;
    // Coverage: the isocline map's hull is the outer ring, holding the
    // annulus; the lawnmower's is the rectangle of its lanes, half a
    // spacing in from the region's edges across them.
    let lanes = (40.0 + s / 2.0, 360.0 - s / 2.0);
    let in_lanes = (0..spec().len())
        .filter(|&i| {
            let y = spec().centre(i % 100, i / 100)[1];
            annulus(i % 100, i / 100) && y > lanes.0 && y < lanes.1
        })
        .count();
    let all = (0..spec().len())
        .filter(|&i| annulus(i % 100, i / 100))
        .count();
    let iso_rmse = check_survey("isocline", &iso_map, level, dx, 1.0);
    let mow_rmse = check_survey(
        "lawnmower",
        &mow_map,
        level,
        mow_bound,
        in_lanes as f64 / all as f64,
    );
    assert!(iso_rmse < mow_rmse, "{iso_rmse} vs {mow_rmse}");

    let iso_chart = contour(&iso_map.grid, level);
    let json = chart_geojson(&[(level, iso_chart), (-45.0, contour(&iso_map.grid, -45.0))]);
    assert_eq!(json.matches(r#""type":"Feature""#).count(), 2);
    assert!(json.contains(r#""level":-40.0"#) && json.contains(r#""level":-45.0"#));
}
