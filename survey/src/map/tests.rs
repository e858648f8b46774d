use super::*;
use crate::grid::GridSpec;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn spec() -> GridSpec {
    GridSpec {
        ncols: 60,
        nrows: 50,
        x0: 0.0,
        y0: 0.0,
        dx: 2.0,
        dy: 2.0,
    }
}

/// Random readings of `f` (with its gradient `g` if given) in the disc of
/// radius 45 m round (60, 50).
fn scattered(
    n: usize,
    seed: u64,
    f: impl Fn(f64, f64) -> f64,
    g: Option<&dyn Fn(f64, f64) -> [f64; 2]>,
) -> Vec<Reading> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|_| {
            let (r, t) = (45.0 * rng.next().sqrt(), std::f64::consts::TAU * rng.next());
            let (x, y) = (60.0 + r * t.cos(), 50.0 + r * t.sin());
            Reading {
                x,
                y,
                value: f(x, y),
                gradient: g.map(|g| g(x, y)),
            }
        })
        .collect()
}

/// Convex hull (anticlockwise, Andrew's monotone chain).
fn hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// Signed distance-like margin of `q` inside a convex anticlockwise polygon
/// (positive inside): the smallest distance to an edge line.
fn margin(poly: &[[f64; 2]], q: [f64; 2]) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            (ex * (q[1] - a[1]) - ey * (q[0] - a[0])) / ex.hypot(ey)
        })
        .fold(f64::INFINITY, f64::min)
}

fn check_exact(out: &MapOutcome, readings: &[Reading], f: impl Fn(f64, f64) -> f64, tol: f64) {
    let h = hull(&readings.iter().map(|r| [r.x, r.y]).collect::<Vec<_>>());
    let s = out.grid.spec();
    let (mut inside, mut outside) = (0, 0);
    for row in 0..s.nrows {
        for col in 0..s.ncols {
            let [x, y] = s.centre(col, row);
            let m = margin(&h, [x, y]);
            let v = out.grid.get(col, row);
            if m > 1e-6 {
                let v = v.unwrap_or_else(|| panic!("({x}, {y}) inside the hull is None"));
                assert!((v - f(x, y)).abs() < tol, "({x}, {y}): {v} vs {}", f(x, y));
                inside += 1;
            } else if m < -1e-6 {
                assert_eq!(v, None, "({x}, {y}) outside the hull");
                outside += 1;
            }
        }
    }
    assert!(
        inside > 1000 && outside > 500,
        "{inside} inside, {outside} outside"
    );
}

#[test]
fn linear_fields_are_reproduced_inside_the_hull_by_both_methods() {
    let f = |x: f64, y: f64| 12.5 - 0.3 * x + 0.8 * y;
    let readings = scattered(400, 11, f, None);
    for method in [
        Method::NaturalNeighbour,
        Method::SibsonC1 { flatness: 0.5 },
        Method::SibsonC1 { flatness: 1.0 },
    ] {
        let out = reconstruct(&readings, &spec(), method).unwrap();
        check_exact(&out, &readings, f, 1e-9);
        assert_eq!(out.vertices, 400);
        let estimated = if method == Method::NaturalNeighbour {
            0
        } else {
            400
        };
        assert_eq!(out.estimated_gradients, estimated, "{method:?}");
        assert_eq!((out.skipped, out.merged, out.non_finite_cells), (0, 0, 0));
    }
}

#[test]
fn sibson_c1_with_exact_gradients_reproduces_a_paraboloid() {
    let f = |x: f64, y: f64| {
        -40.0 + 0.2 * x - 0.1 * y + 0.01 * ((x - 55.0).powi(2) + (y - 47.0).powi(2))
    };
    let g = |x: f64, y: f64| [0.2 + 0.02 * (x - 55.0), -0.1 + 0.02 * (y - 47.0)];
    let readings = scattered(300, 5, f, Some(&g));
    // Sibson's original (0.5) and, as the module docs show, any flatness.
    for flatness in [0.5, 0.0, 1.0, 2.0] {
        let out = reconstruct(&readings, &spec(), Method::SibsonC1 { flatness }).unwrap();
        assert_eq!(out.estimated_gradients, 0);
        check_exact(&out, &readings, f, 1e-9);
    }
    // Plain natural neighbours are not exact for it.
    let nn = reconstruct(&readings, &spec(), Method::NaturalNeighbour).unwrap();
    assert!(worst_error(&nn, f) > 1e-3);
}

/// Largest |map − f| over the mapped cells.
fn worst_error(out: &MapOutcome, f: impl Fn(f64, f64) -> f64) -> f64 {
    let s = out.grid.spec();
    (0..s.len())
        .filter_map(|i| {
            let [x, y] = s.centre(i % s.ncols, i / s.ncols);
            Some((out.grid.values()[i]? - f(x, y)).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn sibson_c1_is_not_exact_for_a_saddle() {
    // Quadratic precision covers a + b·p + c·|p|² only: a saddle, whose
    // quadratic part is not a multiple of |p|², is approximated.
    let f = |x: f64, y: f64| 0.01 * ((x - 55.0).powi(2) - (y - 47.0).powi(2));
    let g = |x: f64, y: f64| [0.02 * (x - 55.0), -0.02 * (y - 47.0)];
    let readings = scattered(300, 5, f, Some(&g));
    let out = reconstruct(&readings, &spec(), Method::SibsonC1 { flatness: 0.5 }).unwrap();
    let worst = worst_error(&out, f);
    assert!(worst > 1e-4 && worst < 1.0, "{worst}");
}

#[test]
fn the_map_equals_a_reading_at_its_position() {
    let mut rng = Rng(99);
    let s = spec();
    // Readings on some cell centres, with values unrelated to any field,
    // plus scattered ones.
    let mut readings: Vec<Reading> = (0..200)
        .map(|_| {
            let (col, row) = (
                (rng.next() * 40.0) as usize + 10,
                (rng.next() * 30.0) as usize + 10,
            );
            let [x, y] = s.centre(col, row);
            Reading::with_gradient(x, y, 100.0 * rng.next(), [rng.next(), -rng.next()])
        })
        .collect();
    readings.extend(scattered(200, 3, |x, y| (x * 0.1).sin() + y, None));
    for method in [Method::NaturalNeighbour, Method::SibsonC1 { flatness: 0.5 }] {
        let out = reconstruct(&readings, &s, method).unwrap();
        for r in &readings[..200] {
            let (col, row) = s.cell_of(r.x, r.y).unwrap();
            // Repeated cells were merged: compare with the mean there.
            let same: Vec<f64> = readings[..200]
                .iter()
                .filter(|q| q.x == r.x && q.y == r.y)
                .map(|q| q.value)
                .collect();
            let mean = same.iter().sum::<f64>() / same.len() as f64;
            let v = out.grid.get(col, row).unwrap();
            assert!(
                (v - mean).abs() < 1e-9,
                "{method:?} at ({}, {}): {v} vs {mean}",
                r.x,
                r.y
            );
        }
    }
}

#[test]
fn non_finite_readings_are_skipped_and_counted() {
    let f = |x: f64, y: f64| x - 2.0 * y;
    let mut readings = scattered(300, 8, f, None);
    readings.push(Reading::new(f64::NAN, 1.0, 1.0));
    readings.push(Reading::new(1.0, f64::INFINITY, 1.0));
    readings.push(Reading::new(50.0, 50.0, f64::NAN));
    readings.push(Reading::new(1e300, 5.0, 1.0)); // beyond spade's 2^201 limit
    readings.push(Reading::with_gradient(
        60.0,
        50.0,
        f(60.0, 50.0),
        [f64::NAN, 0.0],
    ));
    let out = reconstruct(&readings, &spec(), Method::SibsonC1 { flatness: 0.5 }).unwrap();
    assert_eq!(out.skipped, 4);
    assert_eq!(out.vertices, 301);
    assert_eq!(
        out.estimated_gradients, 301,
        "a NaN gradient counts as none"
    );
    check_exact(&out, &readings[..300], f, 1e-9);
}

#[test]
fn readings_at_the_same_position_are_merged_into_their_mean() {
    let f = |x: f64, y: f64| 0.5 * x + y;
    let mut readings = scattered(300, 21, f, None);
    let [cx, cy] = spec().centre(30, 25);
    // A vehicle holding station: 1000 readings at one spot, values 0..999,
    // some a fraction of a nanometre off.
    for k in 0..1000 {
        let jitter = if k % 2 == 0 { 0.0 } else { 3e-10 };
        readings.push(Reading::with_gradient(
            cx + jitter,
            cy,
            k as f64,
            [k as f64, 1.0],
        ));
    }
    // 10 nm away is a different position.
    readings.push(Reading::new(cx + 1e-8, cy + 20.0, 7.0));
    let out = reconstruct(&readings, &spec(), Method::NaturalNeighbour).unwrap();
    assert_eq!(out.merged, 999);
    assert_eq!(out.vertices, 302);
    let v = out.grid.get(30, 25).unwrap();
    assert!((v - 499.5).abs() < 1e-6, "{v}");
}

#[test]
fn a_wider_merge_radius_keeps_linear_fields_exact() {
    let f = |x: f64, y: f64| 3.0 + 0.25 * x - 0.75 * y;
    // Dense readings along a few tracks, 0.15 m apart.
    let mut readings = Vec::new();
    for k in 0..6 {
        let y0 = 10.0 + 16.0 * k as f64;
        for i in 0..700 {
            let x = 10.0 + 0.15 * i as f64;
            let y = y0 + 3.0 * (0.05 * x).sin();
            readings.push(Reading::new(x, y, f(x, y)));
        }
    }
    let options = MapOptions { merge_radius: 0.5 };
    let out = reconstruct_with(&readings, &spec(), Method::NaturalNeighbour, &options).unwrap();
    assert!(
        out.vertices < readings.len() / 3,
        "{} vertices",
        out.vertices
    );
    assert_eq!(out.merged + out.vertices, readings.len());
    let mapped: Vec<(usize, f64)> = out
        .grid
        .values()
        .iter()
        .enumerate()
        .filter_map(|(i, v)| Some((i, (*v)?)))
        .collect();
    assert!(mapped.len() > 500);
    for (i, v) in mapped {
        let [x, y] = spec().centre(i % 60, i / 60);
        assert!((v - f(x, y)).abs() < 1e-9);
    }
    for bad in [0.0, -1.0, f64::NAN] {
        let o = MapOptions { merge_radius: bad };
        assert!(matches!(
            reconstruct_with(&readings, &spec(), Method::NaturalNeighbour, &o),
            Err(MapError::BadMergeRadius(_))
        ));
    }
}

#[test]
fn unusable_input_gives_errors_that_say_why() {
    let nn = Method::NaturalNeighbour;
    assert_eq!(
        reconstruct(&[], &spec(), nn),
        Err(MapError::NoReadings { skipped: 0 })
    );
    let nans = vec![Reading::new(f64::NAN, 0.0, 0.0); 5];
    assert_eq!(
        reconstruct(&nans, &spec(), nn),
        Err(MapError::NoReadings { skipped: 5 })
    );
    let line: Vec<Reading> = (0..10)
        .map(|i| Reading::new(i as f64, 2.0 * i as f64, 1.0))
        .collect();
    let err = reconstruct(&line, &spec(), nn).unwrap_err();
    assert_eq!(err, MapError::Degenerate { vertices: 10 });
    assert!(err.to_string().contains("span an area"));
    let two = [Reading::new(0.0, 0.0, 1.0), Reading::new(1.0, 1.0, 1.0)];
    assert!(matches!(
        reconstruct(&two, &spec(), nn),
        Err(MapError::Degenerate { vertices: 2 })
    ));
    let ok = scattered(10, 1, |_, _| 0.0, None);
    let bad_spec = GridSpec { ncols: 0, ..spec() };
    assert!(matches!(
        reconstruct(&ok, &bad_spec, nn),
        Err(MapError::Grid(_))
    ));
    for flatness in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            reconstruct(&ok, &spec(), Method::SibsonC1 { flatness }),
            Err(MapError::BadFlatness(_))
        ));
    }
}

#[test]
fn maps_are_deterministic_across_threads() {
    let readings = scattered(2000, 77, |x, y| (0.1 * x).sin() * (0.07 * y).cos(), None);
    let a = reconstruct(&readings, &spec(), Method::SibsonC1 { flatness: 0.5 }).unwrap();
    let b = reconstruct(&readings, &spec(), Method::SibsonC1 { flatness: 0.5 }).unwrap();
    assert_eq!(a, b);
}
