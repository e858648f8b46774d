use super::*;

fn spec() -> GridSpec {
    GridSpec {
        ncols: 30,
        nrows: 20,
        x0: 100.0,
        y0: -50.0,
        dx: 2.0,
        dy: 3.0,
    }
}

#[test]
fn row_zero_is_the_southern_edge() {
    let s = spec();
    assert_eq!(s.centre(0, 0), [101.0, -48.5]);
    assert_eq!(s.centre(29, 19), [159.0, 8.5]);
    assert_eq!(s.cell_of(100.0, -50.0), Some((0, 0)));
    assert_eq!(s.cell_of(159.99, 9.99), Some((29, 19)));
    assert_eq!(s.cell_of(160.0, 0.0), None, "the east edge is outside");
    assert_eq!(s.cell_of(99.999, 0.0), None);
    assert_eq!(s.cell_of(f64::NAN, 0.0), None);
    for col in 0..30 {
        for row in 0..20 {
            let [x, y] = s.centre(col, row);
            assert_eq!(s.cell_of(x, y), Some((col, row)));
        }
    }
    assert_eq!(s.index(3, 2), 63);
}

#[test]
fn bad_specs_are_rejected() {
    let bad = |f: fn(&mut GridSpec)| {
        let mut s = spec();
        f(&mut s);
        s.validate().unwrap_err()
    };
    assert!(matches!(bad(|s| s.ncols = 0), GridError::Empty { .. }));
    assert!(matches!(bad(|s| s.dx = 0.0), GridError::BadGeometry { .. }));
    assert!(matches!(
        bad(|s| s.dy = -1.0),
        GridError::BadGeometry { .. }
    ));
    assert!(matches!(
        bad(|s| s.x0 = f64::NAN),
        GridError::BadGeometry { .. }
    ));
    assert!(matches!(
        bad(|s| s.dx = 1e308),
        GridError::BadGeometry { .. }
    ));
    assert!(matches!(
        bad(|s| {
            s.ncols = 100_000;
            s.nrows = 100_000
        }),
        GridError::TooLarge { .. }
    ));
    assert!(matches!(
        bad(|s| {
            s.ncols = usize::MAX;
            s.nrows = 2
        }),
        GridError::TooLarge { .. }
    ));
    assert!(matches!(
        Grid::new(spec(), vec![None; 5]),
        Err(GridError::WrongLength {
            expected: 600,
            got: 5
        })
    ));
    assert!(Grid::empty(GridSpec { nrows: 0, ..spec() }).is_err());
}

#[test]
fn values_are_row_major_south_first_and_non_finite_is_nodata() {
    let mut values = vec![Some(1.0); 600];
    values[31] = Some(f64::NAN);
    let mut g = Grid::new(spec(), values).unwrap();
    assert_eq!(g.get(1, 1), None);
    assert_eq!(g.get(30, 0), None, "outside");
    assert!(g.set(2, 1, Some(7.0)));
    assert_eq!(g.values()[32], Some(7.0));
    assert!(!g.set(0, 20, Some(1.0)));
    g.set(0, 0, Some(f64::INFINITY));
    assert_eq!(g.get(0, 0), None);
    assert_eq!(g.count_some(), 598);
    assert_eq!(g.min_max(), Some((1.0, 7.0)));
    let f = Grid::from_fn(
        spec(),
        |x, y| if x > 150.0 { f64::NAN } else { x + 10.0 * y },
    )
    .unwrap();
    let [x, y] = spec().centre(4, 7);
    assert_eq!(f.get(4, 7), Some(x + 10.0 * y));
    assert_eq!(f.get(29, 7), None);
}

#[test]
fn bilinear_sampling_is_exact_for_bilinear_fields() {
    let field = |x: f64, y: f64| 3.0 - 0.5 * x + 2.0 * y + 0.01 * x * y;
    let g = Grid::from_fn(spec(), field).unwrap();
    for (x, y) in [
        (101.0, -48.5),
        (101.3, -47.0),
        (133.7, 1.234),
        (159.0, 8.5),
        (120.0, -10.0),
    ] {
        let v = g.sample(x, y).unwrap();
        assert!((v - field(x, y)).abs() < 1e-9, "({x}, {y}): {v}");
    }
    // Outside the lattice of centres: no extrapolation.
    assert_eq!(g.sample(100.5, 0.0), None);
    assert_eq!(g.sample(130.0, 9.0), None);
    assert_eq!(g.sample(f64::NAN, 0.0), None);
    // A NODATA corner spoils the square.
    let mut h = g.clone();
    h.set(5, 5, None);
    let [cx, cy] = spec().centre(5, 5);
    assert_eq!(h.sample(cx + 0.5, cy + 0.5), None);
    assert_eq!(h.sample(cx - 0.5, cy - 0.5), None);
    assert!(h.sample(cx + 2.5, cy).is_some());
    // A single row: only its centre line.
    let row = Grid::from_fn(GridSpec { nrows: 1, ..spec() }, field).unwrap();
    assert!((row.sample(110.0, -48.5).unwrap() - field(110.0, -48.5)).abs() < 1e-9);
    assert_eq!(row.sample(110.0, -48.4), None);
}

#[test]
fn gradient_magnitude_by_central_differences() {
    let plane = Grid::from_fn(spec(), |x, y| 3.0 * x + 4.0 * y).unwrap();
    for v in plane.gradient_magnitude().values() {
        assert!((v.unwrap() - 5.0).abs() < 1e-9);
    }
    // Central differences are exact for quadratics inside the grid.
    let bowl = Grid::from_fn(spec(), |x, y| x * x + 0.5 * y * y).unwrap();
    let g = bowl.gradient_magnitude();
    for (col, row) in [(1, 1), (10, 7), (28, 18)] {
        let [x, y] = spec().centre(col, row);
        assert!((g.get(col, row).unwrap() - (2.0 * x).hypot(y)).abs() < 1e-6);
    }
    // NODATA blanks the cell and its neighbours that need it.
    let mut holed = plane.clone();
    holed.set(10, 10, None);
    let g = holed.gradient_magnitude();
    for (col, row) in [(10, 10), (9, 10), (11, 10), (10, 9), (10, 11)] {
        assert_eq!(g.get(col, row), None);
    }
    assert!(g.get(9, 9).is_some());
    // One row: the y derivative is taken as 0.
    let line = Grid::from_fn(GridSpec { nrows: 1, ..spec() }, |x, _| 2.0 * x).unwrap();
    assert!((line.gradient_magnitude().get(3, 0).unwrap() - 2.0).abs() < 1e-9);
}
