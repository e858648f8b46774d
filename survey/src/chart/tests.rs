use super::index::point_segment_distance;
use super::*;
use std::f64::consts::{PI, SQRT_2, TAU};

/// A closed circle of radius `r` round `c`, `n` vertices (first repeated).
fn circle(c: [f64; 2], r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|k| {
            let t = TAU * (k % n) as f64 / n as f64;
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect()
}

/// The arc of the circle from angle `a` to `b` (rad).
fn arc(c: [f64; 2], r: f64, a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|k| {
            let t = a + (b - a) * k as f64 / n as f64;
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect()
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn index_distances_equal_brute_force() {
    let mut rng = Rng(0x1234_5678);
    let mut lines = Vec::new();
    for _ in 0..40 {
        let mut p = [1000.0 * rng.next(), 500.0 * rng.next()];
        let mut line = vec![p];
        for _ in 0..20 {
            p = [
                p[0] + 30.0 * (rng.next() - 0.5),
                p[1] + 30.0 * (rng.next() - 0.5),
            ];
            line.push(p);
        }
        lines.push(line);
    }
    // A long straight segment and an isolated point too.
    lines.push(vec![[-200.0, -50.0], [1300.0, 700.0]]);
    lines.push(vec![[600.0, 900.0]]);
    let index = distance_to(&lines);
    let segs: Vec<[f64; 4]> = lines
        .iter()
        .flat_map(|l| {
            if l.len() == 1 {
                vec![[l[0][0], l[0][1], l[0][0], l[0][1]]]
            } else {
                l.windows(2)
                    .map(|w| [w[0][0], w[0][1], w[1][0], w[1][1]])
                    .collect()
            }
        })
        .collect();
    assert_eq!(index.len(), segs.len());
    for _ in 0..3000 {
        // Queries inside and well outside the segments' bounding box.
        let q = [-800.0 + 2600.0 * rng.next(), -700.0 + 2000.0 * rng.next()];
        let want = segs
            .iter()
            .map(|s| point_segment_distance(q, s))
            .fold(f64::INFINITY, f64::min);
        let got = index.distance(q).unwrap();
        assert!((got - want).abs() < 1e-9, "{q:?}: {got} vs {want}");
    }
}

#[test]
fn empty_and_degenerate_indexes() {
    assert_eq!(distance_to(&[]).distance([0.0, 0.0]), None);
    assert!(distance_to(&[vec![]]).is_empty());
    let one = distance_to(&[vec![[3.0, 4.0]]]);
    assert!((one.distance([0.0, 0.0]).unwrap() - 5.0).abs() < 1e-12);
    assert_eq!(one.distance([f64::NAN, 0.0]), None);
    // A non-finite point splits its polyline: no segment bridges it.
    let split = distance_to(&[vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [f64::NAN, 0.0],
        [10.0, 10.0],
        [0.0, 10.0],
    ]]);
    assert_eq!(split.len(), 2);
    assert!((split.distance([0.0, 5.0]).unwrap() - 5.0).abs() < 1e-12);
    // All segments on one horizontal line.
    let flat = distance_to(&[vec![[0.0, 2.0], [5.0, 2.0], [9.0, 2.0]]]);
    assert!((flat.distance([4.0, -1.0]).unwrap() - 3.0).abs() < 1e-12);
}

#[test]
fn larger_circle_has_mean_error_equal_to_the_radius_difference() {
    let truth = vec![circle([0.0, 0.0], 100.0, 3600)];
    let charted = vec![circle([0.0, 0.0], 101.0, 3600)];
    let a = accuracy(&charted, &truth, 1.0, 1.5, |_, _| true).unwrap();
    let mean = a.mean_error.unwrap();
    assert!((mean - 1.0).abs() < 1e-3, "{mean}");
    assert!((a.hausdorff.unwrap() - 1.0).abs() < 1e-3);
    assert_eq!(a.charted_fraction, Some(1.0));
    assert!((a.true_length - TAU * 100.0).abs() < 0.01);
    assert!((a.charted_length - TAU * 101.0).abs() < 0.01);
    // A tolerance below the offset charts nothing.
    let strict = accuracy(&charted, &truth, 1.0, 0.5, |_, _| true).unwrap();
    assert_eq!(strict.charted_fraction, Some(0.0));
}

#[test]
fn half_charted_circle() {
    let r = 100.0;
    let truth = vec![circle([0.0, 0.0], r, 3600)];
    let charted = vec![arc([0.0, 0.0], r, 0.0, PI, 1800)];
    let a = accuracy(&charted, &truth, 0.5, 0.01, |_, _| true).unwrap();
    let f = a.charted_fraction.unwrap();
    assert!((f - 0.5).abs() < 1e-3, "{f}");
    assert!(a.mean_error.unwrap() < 1e-9);
    // The bottom of the true circle is r·√2 from the chart's ends.
    assert!(
        (a.hausdorff.unwrap() - r * SQRT_2).abs() < 0.01 * r,
        "{:?}",
        a.hausdorff
    );
    // Only y > −50 reachable: 240° of true circle, 180° of it charted, and
    // the farthest reachable true point (−30°) is 2r·sin 15° from (r, 0).
    let m = accuracy(&charted, &truth, 0.5, 0.01, |_, y| y > -50.0).unwrap();
    assert!(
        (m.charted_fraction.unwrap() - 0.75).abs() < 2e-3,
        "{:?}",
        m.charted_fraction
    );
    let h = 2.0 * r * (PI / 12.0).sin();
    assert!(
        (m.hausdorff.unwrap() - h).abs() < 0.5,
        "{:?} vs {h}",
        m.hausdorff
    );
    assert!((m.true_length - TAU * r * 240.0 / 360.0).abs() < 1.0);
}

#[test]
fn empty_chart_charts_nothing_without_nans() {
    let truth = vec![circle([0.0, 0.0], 50.0, 360)];
    let a = accuracy(&[], &truth, 1.0, 1.0, |_, _| true).unwrap();
    assert_eq!(a.charted_fraction, Some(0.0));
    assert_eq!(a.mean_error, None);
    assert_eq!(a.hausdorff, None);
    assert_eq!(a.charted_length, 0.0);
    // Nothing of the truth in the region: no fraction either.
    let b = accuracy(&truth, &truth, 1.0, 1.0, |_, _| false).unwrap();
    assert_eq!(b.charted_fraction, None);
    assert_eq!(b.hausdorff, None);
    assert!(b.mean_error.unwrap() < 1e-9);
}

#[test]
fn bad_arguments_are_errors() {
    let t = vec![circle([0.0, 0.0], 50.0, 36)];
    assert!(matches!(
        accuracy(&t, &t, 0.0, 1.0, |_, _| true),
        Err(ChartError::BadStep(_))
    ));
    assert!(matches!(
        accuracy(&t, &t, f64::NAN, 1.0, |_, _| true),
        Err(ChartError::BadStep(_))
    ));
    assert!(matches!(
        accuracy(&t, &t, 1.0, -1.0, |_, _| true),
        Err(ChartError::BadTolerance(_))
    ));
    assert!(matches!(
        accuracy(&t, &t, 1e-9, 1.0, |_, _| true),
        Err(ChartError::TooManySamples { .. })
    ));
}
