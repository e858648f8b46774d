use super::*;
use crate::grid::{Grid, GridSpec};

fn spec() -> GridSpec {
    GridSpec {
        ncols: 20,
        nrows: 10,
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        dy: 1.0,
    }
}

#[test]
fn constant_offset_gives_exact_figures() {
    // Truth: a depth plane from −10 m (west) to −29 m (east); the map is
    // everywhere 0.3 m too shallow.
    let truth = Grid::from_fn(spec(), |x, _| -10.0 - (x - 0.5)).unwrap();
    let map = Grid::from_fn(spec(), |x, _| -10.0 - (x - 0.5) + 0.3).unwrap();
    let e = map_errors(&map, &truth, |_, _| true, true).unwrap();
    assert!((e.rmse.unwrap() - 0.3).abs() < 1e-12);
    assert!((e.rmse_rel.unwrap() - 0.3 / 19.0).abs() < 1e-12);
    assert!((e.p95.unwrap() - 0.3).abs() < 1e-12);
    assert!((e.steep_rmse.unwrap() - 0.3).abs() < 1e-12);
    assert_eq!(e.iho_1a_fraction, Some(1.0));
    assert_eq!(
        (e.cells, e.region_cells, e.covered_fraction),
        (200, 200, Some(1.0))
    );
    let off = map_errors(&map, &truth, |_, _| true, false).unwrap();
    assert_eq!(off.iho_1a_fraction, None);
}

#[test]
fn iho_limit_grows_with_depth() {
    // TVU: 0.5 m at the surface, √(0.25 + (0.013·100)²) ≈ 1.393 m at 100 m.
    assert!((iho_1a_tvu(0.0) - 0.5).abs() < 1e-15);
    assert!((iho_1a_tvu(100.0) - (0.25f64 + 1.69).sqrt()).abs() < 1e-12);
    // Error 1 m everywhere: within the limit only where
    // 0.25 + (0.013·d)² ≥ 1, i.e. d ≥ √0.75/0.013 ≈ 66.6 m.
    let s = GridSpec {
        ncols: 100,
        nrows: 1,
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        dy: 1.0,
    };
    let truth = Grid::from_fn(s, |x, _| -(x - 0.5)).unwrap(); // depths 0..99 m
    let map = Grid::from_fn(s, |x, _| -(x - 0.5) + 1.0).unwrap();
    let e = map_errors(&map, &truth, |_, _| true, true).unwrap();
    let d_min = 0.75f64.sqrt() / 0.013;
    let want = (0..100).filter(|&d| d as f64 >= d_min).count() as f64 / 100.0;
    assert!(
        (e.iho_1a_fraction.unwrap() - want).abs() < 1e-12,
        "{:?} vs {want}",
        e.iho_1a_fraction
    );
}

#[test]
fn region_coverage_percentile_and_steep_half() {
    // Truth: flat in the west half, steep in the east half (slope 3).
    let truth =
        Grid::from_fn(spec(), |x, _| if x < 10.0 { 0.0 } else { 3.0 * (x - 10.0) }).unwrap();
    // Map: error 1 in the east half, 0 in the west; NODATA in column 0.
    let mut map = Grid::from_fn(spec(), |x, _| {
        let t = if x < 10.0 { 0.0 } else { 3.0 * (x - 10.0) };
        t + if x < 10.0 { 0.0 } else { 1.0 }
    })
    .unwrap();
    for row in 0..10 {
        map.set(0, row, None);
    }
    // Region: rows 0..5 only.
    let e = map_errors(&map, &truth, |_, row| row < 5, false).unwrap();
    assert_eq!(e.region_cells, 100);
    assert_eq!(e.cells, 95);
    assert!((e.covered_fraction.unwrap() - 0.95).abs() < 1e-12);
    // 50 of 95 errors are 1: rmse = √(50/95); the 91st smallest is 1.
    assert!((e.rmse.unwrap() - (50.0f64 / 95.0).sqrt()).abs() < 1e-12);
    assert_eq!(e.p95, Some(1.0));
    // Slopes: 0 in columns 0..=8, 0.75 in column 9 ((f₁₀ − f₈)/2), 2.25 in
    // column 10, 3 beyond: the steepest 50 cells are columns 10..=19, all
    // with error 1.
    assert!((e.steep_rmse.unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn error_grid_is_map_minus_truth_where_both_exist() {
    let truth = Grid::from_fn(spec(), |x, y| x + y).unwrap();
    let mut map = Grid::from_fn(spec(), |x, y| 2.0 * (x + y)).unwrap();
    map.set(3, 4, None);
    let err = error_grid(&map, &truth).unwrap();
    assert_eq!(err.get(3, 4), None);
    let [x, y] = spec().centre(7, 2);
    assert!((err.get(7, 2).unwrap() - (x + y)).abs() < 1e-12);
    let other = Grid::from_fn(GridSpec { ncols: 5, ..spec() }, |_, _| 0.0).unwrap();
    assert!(matches!(
        error_grid(&other, &truth),
        Err(MetricsError::SpecMismatch { .. })
    ));
    assert!(map_errors(&other, &truth, |_, _| true, false).is_err());
}

#[test]
fn empty_region_gives_no_figures() {
    let truth = Grid::from_fn(spec(), |x, _| x).unwrap();
    let e = map_errors(&truth, &truth, |_, _| false, true).unwrap();
    assert_eq!(
        (
            e.rmse,
            e.p95,
            e.steep_rmse,
            e.iho_1a_fraction,
            e.covered_fraction
        ),
        (None, None, None, None, None)
    );
    assert_eq!((e.cells, e.region_cells), (0, 0));
    let nothing = Grid::empty(spec()).unwrap();
    let e = map_errors(&nothing, &truth, |_, _| true, false).unwrap();
    assert_eq!(
        (e.cells, e.region_cells, e.covered_fraction),
        (0, 200, Some(0.0))
    );
}
