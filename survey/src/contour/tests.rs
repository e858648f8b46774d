use super::*;
use crate::grid::{Grid, GridSpec};

fn spec(n: usize, d: f64) -> GridSpec {
    GridSpec {
        ncols: n,
        nrows: n,
        x0: 0.0,
        y0: 0.0,
        dx: d,
        dy: d,
    }
}

/// Signed area (m², anticlockwise positive) of a closed polyline.
fn signed_area(p: &[[f64; 2]]) -> f64 {
    0.5 * p
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
}

fn is_closed(p: &[[f64; 2]]) -> bool {
    p.len() > 3 && p.first() == p.last()
}

#[test]
fn cone_contour_is_a_circle_of_the_right_radius() {
    let d = 2.0;
    let g = Grid::from_fn(spec(100, d), |x, y| (x - 101.0).hypot(y - 97.0)).unwrap();
    for r in [11.3, 40.0, 77.7] {
        let lines = contour(&g, r);
        assert_eq!(lines.len(), 1, "one loop at r = {r}");
        let ring = &lines[0];
        assert!(is_closed(ring));
        for p in ring {
            let dist = (p[0] - 101.0).hypot(p[1] - 97.0);
            assert!((dist - r).abs() < 0.05 * d, "r = {r}: point at {dist}");
        }
        // Values grow outwards and the above side is on the left: clockwise.
        let area = signed_area(ring);
        assert!(area < 0.0);
        let rel =
            (area.abs() - std::f64::consts::PI * r * r).abs() / (std::f64::consts::PI * r * r);
        assert!(rel < 0.01, "r = {r}: area off by {rel}");
    }
}

#[test]
fn hill_contour_runs_anticlockwise() {
    let g = Grid::from_fn(spec(60, 1.0), |x, y| {
        -((x - 30.0).powi(2) + (y - 30.0).powi(2))
    })
    .unwrap();
    let lines = contour(&g, -400.0);
    assert_eq!(lines.len(), 1);
    assert!(signed_area(&lines[0]) > 0.0);
    for p in &lines[0] {
        let dist = (p[0] - 30.0).hypot(p[1] - 30.0);
        assert!((dist - 20.0).abs() < 0.05);
    }
}

#[test]
fn plane_contour_is_a_straight_line() {
    let g = Grid::from_fn(spec(50, 1.5), |x, y| 0.3 * x + 0.7 * y).unwrap();
    let lines = contour(&g, 30.0);
    assert_eq!(lines.len(), 1);
    let line = &lines[0];
    assert!(!is_closed(line) && line.len() > 10);
    for p in line {
        assert!((0.3 * p[0] + 0.7 * p[1] - 30.0).abs() < 1e-9);
    }
    // Level outside the field's range: nothing.
    assert!(contour(&g, 1e6).is_empty());
    assert!(contour(&g, f64::NAN).is_empty());
}

#[test]
fn nodata_cuts_the_isoline() {
    let s = spec(40, 1.0);
    let mut g = Grid::from_fn(s, |x, y| (x - 20.0).hypot(y - 20.0)).unwrap();
    for row in 15..25 {
        for col in 28..40 {
            g.set(col, row, None);
        }
    }
    let lines = contour(&g, 10.0);
    assert_eq!(lines.len(), 1, "one open arc");
    assert!(!is_closed(&lines[0]));
    for p in &lines[0] {
        // No square with a NODATA corner contributes: nothing east of the
        // centre line of column 27 in rows 14..25.
        let inside_hole = p[0] > 27.5 && p[1] > 14.5 && p[1] < 24.5;
        assert!(!inside_hole, "{p:?}");
    }
}

#[test]
fn saddles_follow_the_mean_of_the_corners() {
    let s = GridSpec {
        ncols: 2,
        nrows: 2,
        x0: 0.0,
        y0: 0.0,
        dx: 1.0,
        dy: 1.0,
    };
    // SW = 1, SE = 0, NE = 1, NW = 0 (row 0 first).
    let g = Grid::new(s, vec![Some(1.0), Some(0.0), Some(0.0), Some(1.0)]).unwrap();
    // Mean 0.5 ≥ 0.5: the above corners are joined, the below ones cut off.
    let lines = contour(&g, 0.5);
    assert_eq!(lines.len(), 2);
    let centres: Vec<[f64; 2]> = lines
        .iter()
        .map(|l| [(l[0][0] + l[1][0]) / 2.0, (l[0][1] + l[1][1]) / 2.0])
        .collect();
    assert!(
        centres.iter().any(|c| c[0] > 1.0 && c[1] < 1.0),
        "cuts off SE: {lines:?}"
    );
    assert!(
        centres.iter().any(|c| c[0] < 1.0 && c[1] > 1.0),
        "cuts off NW: {lines:?}"
    );
    // Mean 0.5 < 0.6: the above corners are cut off.
    let lines = contour(&g, 0.6);
    let centres: Vec<[f64; 2]> = lines
        .iter()
        .map(|l| [(l[0][0] + l[1][0]) / 2.0, (l[0][1] + l[1][1]) / 2.0])
        .collect();
    assert!(
        centres.iter().any(|c| c[0] < 1.0 && c[1] < 1.0),
        "cuts off SW: {lines:?}"
    );
    assert!(
        centres.iter().any(|c| c[0] > 1.0 && c[1] > 1.0),
        "cuts off NE: {lines:?}"
    );
    assert_eq!(contour(&g, 0.6), lines, "deterministic");
}

#[test]
fn two_separate_hills_give_two_loops() {
    let g = Grid::from_fn(spec(80, 1.0), |x, y| {
        let a = (-((x - 20.0).powi(2) + (y - 40.0).powi(2)) / 50.0).exp();
        let b = (-((x - 60.0).powi(2) + (y - 40.0).powi(2)) / 50.0).exp();
        a + b
    })
    .unwrap();
    let lines = contour(&g, 0.5);
    assert_eq!(lines.len(), 2);
    assert!(lines.iter().all(|l| is_closed(l)));
}
