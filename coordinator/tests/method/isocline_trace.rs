//! Isocline reconstruction (docs/method.md §7) on fields whose level sets are
//! known exactly: linear fields (Wachspress reproduces them, so the isocline
//! is a straight line) and paraboloids traced directly (circles).

use fleet_common::geom::{cross, v2, wrap_angle, Vec2};
use fleet_coordinator::interp::Wachspress;
use fleet_coordinator::isocline::{
    closest_point, reconstruct, trace_field, trace_field_from, trace_near, LevelField,
    TraceOutcome, TraceParams,
};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// Formation radius r_P, field units.
const R_P: f64 = 100.0;
/// Every deviation bound of this file: 1e-6 × r_P.
const TOL: f64 = 1e-6 * R_P;

fn regular(n: usize, r: f64, phase: f64) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let a = phase + TAU * i as f64 / n as f64;
            v2(r * a.cos(), r * a.sin())
        })
        .collect()
}

fn polygon(v: &[Vec2]) -> Wachspress {
    Wachspress::new(v, 1e-9 * R_P, 0.01).unwrap()
}

/// Distance from p to the polygon's boundary (segments).
fn boundary_distance(v: &[Vec2], p: Vec2) -> f64 {
    (0..v.len())
        .map(|i| closest_point(&[v[i], v[(i + 1) % v.len()]], p).unwrap().3)
        .fold(f64::INFINITY, f64::min)
}

fn vertex_centroid(v: &[Vec2]) -> Vec2 {
    v.iter().fold(Vec2::zeros(), |a, q| a + q) / v.len() as f64
}

fn no_clip(level: f64) -> TraceParams {
    TraceParams {
        level,
        safety_margin: -1.0,
        ..TraceParams::default()
    }
}

/// Checks a reconstruction of the linear field `a + b·p` at `level` on the
/// polygon `v`, clip off and on; returns the largest deviation from the line.
fn check_linear(v: &[Vec2], a: f64, b: Vec2, level: f64) -> Result<f64, TestCaseError> {
    let w = polygon(v);
    let vals: Vec<f64> = v.iter().map(|q| a + b.dot(q)).collect();
    let off_line = |p: Vec2| (a + b.dot(&p) - level).abs() / b.norm();
    let iso = reconstruct(&w, &vals, &no_clip(level)).expect("the line crosses the polygon");
    prop_assert_eq!(iso.pieces, 1);
    prop_assert!(!iso.closed);
    prop_assert_eq!(iso.outcome(), TraceOutcome::Exited);
    let exit = iso.exit.expect("exit");
    prop_assert_eq!(iso.points[0], iso.entry);
    prop_assert_eq!(*iso.points.last().unwrap(), exit);
    prop_assert!(iso.points.len() >= 2);
    let mut dev: f64 = 0.0;
    for p in &iso.points {
        dev = dev.max(off_line(*p));
        prop_assert!(w.contains(*p));
    }
    prop_assert!(dev <= TOL, "off the line by {dev}");
    for end in [iso.entry, exit] {
        let d = boundary_distance(v, end);
        prop_assert!(d <= TOL, "end {end:?} is {d} from the boundary");
    }
    for s in iso.points.windows(2) {
        prop_assert!((s[1] - s[0]).norm() <= 5.0 * (1.0 + 1e-9));
    }

    // Safety circle on (m_s = 10): the samples from the first to the last inside r_s.
    let params = TraceParams {
        level,
        ..TraceParams::default()
    };
    let qbar = vertex_centroid(v);
    let r_s = v
        .iter()
        .map(|q| (q - qbar).norm())
        .fold(f64::INFINITY, f64::min)
        - 10.0;
    let clipped = reconstruct(&w, &vals, &params).unwrap();
    let inside = |p: &Vec2| (p - qbar).norm() <= r_s;
    let first = iso.points.iter().position(inside);
    let last = iso.points.iter().rposition(inside);
    match (first, last) {
        (Some(i), Some(j)) if j > i => {
            prop_assert_eq!(&clipped.points[..], &iso.points[i..=j]);
            prop_assert!(clipped.points.iter().all(inside));
        }
        _ => {
            // Fewer than two samples inside: the segment nearest the centre is kept.
            let k = closest_point(&iso.points, qbar).unwrap().1;
            prop_assert_eq!(&clipped.points[..], &iso.points[k..k + 2]);
        }
    }
    prop_assert_eq!(clipped.entry, iso.entry);
    prop_assert_eq!(clipped.exit, iso.exit);
    Ok(dev)
}

#[test]
fn linear_field_regular_pentagon_is_a_straight_line() {
    let v = regular(5, R_P, 0.3);
    let mut worst: f64 = 0.0;
    for i in 0..24 {
        let th = 0.37 * i as f64;
        let b = v2(th.cos(), th.sin()) * (0.01 + 0.05 * (i % 5) as f64);
        let p0 = v2(60.0 * (1.3 * th).cos(), 60.0 * (0.7 * th).sin());
        let level = 7.0 + b.dot(&p0);
        worst = worst.max(check_linear(&v, 7.0, b, level).unwrap());
    }
    eprintln!("linear field, pentagon: max deviation from the line {worst:.3e}");
}

#[test]
fn safety_clip_keeps_nearest_segment_when_none_inside() {
    // The line x = 95 cuts the corner at vertex 0 (100, 0), outside r_s = 90.
    let v = regular(5, R_P, 0.0);
    let b = v2(1.0, 0.0);
    check_linear(&v, 0.0, b, 95.0).unwrap();
    let w = polygon(&v);
    let vals: Vec<f64> = v.iter().map(|q| q.x).collect();
    let iso = reconstruct(
        &w,
        &vals,
        &TraceParams {
            level: 95.0,
            ..TraceParams::default()
        },
    )
    .unwrap();
    assert_eq!(iso.points.len(), 2);
}

fn random_polygon() -> impl Strategy<Value = Vec<Vec2>> {
    (3usize..=12)
        .prop_flat_map(|n| {
            (
                prop::collection::vec(0.0..0.8f64, n),
                prop::collection::vec(-1.0..1.0f64, n),
                0.0..TAU,
            )
        })
        .prop_filter_map("not convex", |(ja, jr, ph)| {
            let n = ja.len();
            let v: Vec<Vec2> = (0..n)
                .map(|i| {
                    let a = ph + TAU * (i as f64 + ja[i]) / n as f64;
                    let r = R_P * (1.0 + 0.3 * jr[i] / (n * n) as f64);
                    v2(r * a.cos(), r * a.sin())
                })
                .collect();
            Wachspress::new(&v, 1e-9 * R_P, 0.05).ok().map(|_| v)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    /// Random convex polygons of radius r_P, random linear fields and levels
    /// through a random interior point: the curve is the exact line.
    #[test]
    fn linear_field_random_polygon_is_a_straight_line(
        v in random_polygon(), th in 0.0..TAU, mag in 1e-3..10.0f64, a in -100.0..100.0f64,
        lam in prop::collection::vec(0.01..1.0f64, 12)
    ) {
        let s: f64 = lam.iter().take(v.len()).sum();
        let p0 = v.iter().zip(&lam).fold(Vec2::zeros(), |acc, (q, l)| acc + q * (l / s));
        let b = v2(th.cos(), th.sin()) * mag;
        check_linear(&v, a, b, a + b.dot(&p0))?;
    }
}

/// `f(p) = ‖p - c‖²`: its level `R²` is the circle of radius R about c.
struct Paraboloid {
    c: Vec2,
}

impl LevelField for Paraboloid {
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)> {
        let d = p - self.c;
        Some((d.norm_squared(), d * 2.0))
    }
}

#[test]
fn paraboloid_centred_inside_closes_on_a_circle() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    let field = Paraboloid { c: v2(10.0, -5.0) };
    let radius = 50.0;
    let params = no_clip(radius * radius);
    // No edge brackets a contour lying wholly inside: a_γ = 0 for the boundary search.
    assert!(trace_field(&field, &w, &params).is_none());
    let mut worst: f64 = 0.0;
    // Predictor error h²/2R is squared by each Newton step: h = 20 (0.4 R) needs a third.
    for (h, newton_iters) in [(2.0, 2), (5.0, 2), (20.0, 3)] {
        let params = TraceParams {
            step: h,
            newton_iters,
            ..params
        };
        let iso = trace_field_from(&field, &w, v2(70.0, 3.0), &params).expect("closed contour");
        assert!(iso.closed);
        assert_eq!(iso.outcome(), TraceOutcome::Closed);
        assert_eq!(iso.exit, None);
        assert_eq!(iso.pieces, 1);
        assert_eq!(iso.points.first(), iso.points.last());
        let mut turn = 0.0;
        for s in iso.points.windows(2) {
            let dev = ((s[0] - field.c).norm() - radius).abs();
            worst = worst.max(dev);
            assert!(dev <= TOL, "h = {h}: off the circle by {dev}");
            let (a0, a1) = (s[0] - field.c, s[1] - field.c);
            turn += wrap_angle(a1.y.atan2(a1.x) - a0.y.atan2(a0.x));
            assert!((s[1] - s[0]).norm() <= h * (1.0 + 1e-9));
        }
        assert!((turn.abs() - TAU).abs() < 1e-9, "winds {turn} rad");
        // Forward is along ∇f^⊥ (higher values on the right): counter-clockwise about a minimum.
        assert!(turn > 0.0);
        let n_expected = TAU * radius / h;
        assert!((iso.points.len() as f64) < n_expected + 3.0);
        assert!((iso.points.len() as f64) > n_expected - 2.0);
        // The safety circle (r_s = 90) contains the whole contour.
        let clipped = trace_field_from(
            &field,
            &w,
            v2(70.0, 3.0),
            &TraceParams {
                safety_margin: 10.0,
                ..params
            },
        )
        .unwrap();
        assert_eq!(clipped.points, iso.points);
    }
    assert!(worst <= TOL, "off the circle by {worst}");
    eprintln!("paraboloid inside: max deviation from the circle {worst:.3e}");
}

#[test]
fn paraboloid_centred_outside_gives_an_arc_that_exits() {
    let v = regular(5, R_P, 0.0); // vertex 0 at (100, 0)
    let w = polygon(&v);
    let field = Paraboloid { c: v2(150.0, 0.0) };
    let radius = 80.0;
    let mut worst: f64 = 0.0;
    for h in [2.0, 5.0, 20.0] {
        let params = TraceParams {
            step: h,
            ..no_clip(radius * radius)
        };
        let iso = trace_field(&field, &w, &params).expect("the arc crosses the polygon");
        assert!(!iso.closed);
        assert_eq!(iso.pieces, 1);
        let exit = iso.exit.expect("exits");
        for end in [iso.entry, exit] {
            assert!(boundary_distance(&v, end) <= TOL);
            assert!(((end - field.c).norm() - radius).abs() <= TOL);
        }
        assert!((iso.entry - exit).norm() > 50.0);
        for p in &iso.points {
            worst = worst.max(((p - field.c).norm() - radius).abs());
            assert!(w.contains(*p));
        }
    }
    assert!(worst <= TOL, "off the circle by {worst}");
    eprintln!("paraboloid outside: max deviation from the circle {worst:.3e}");
}

#[test]
fn nonlinear_interpolant_stays_on_its_level() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    let vals = [3.0, -1.0, 0.5, 4.0, 2.0];
    let params = no_clip(1.2);
    let iso = reconstruct(&w, &vals, &params).unwrap();
    assert_eq!(iso.pieces, 1);
    for p in &iso.points {
        let f = w.value(&vals, *p).unwrap();
        assert!((f - 1.2).abs() <= 1e-9 * 5.0, "f̃ = {f}");
    }
    assert!(boundary_distance(&v, iso.exit.unwrap()) <= TOL);
}

#[test]
fn no_bracketing_edge_is_none() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    let vals = [3.0, 1.0, 0.5, 4.0, 2.0];
    assert!(reconstruct(&w, &vals, &no_clip(0.4)).is_none());
    assert!(reconstruct(&w, &vals, &no_clip(4.1)).is_none());
    assert!(reconstruct(&w, &vals, &no_clip(f64::NAN)).is_none());
}

#[test]
fn saddle_gives_two_pieces_and_keeps_the_nearest() {
    // Square; values + - + - (2 at q_2): two hyperbola-like branches, one
    // around q_0 and one around q_2, the latter nearer the centre.
    let v = vec![
        v2(-50.0, -50.0),
        v2(50.0, -50.0),
        v2(50.0, 50.0),
        v2(-50.0, 50.0),
    ];
    let w = polygon(&v);
    let vals = [1.0, -1.0, 2.0, -1.0];
    let params = no_clip(0.3);
    let iso = reconstruct(&w, &vals, &params).unwrap();
    assert_eq!(iso.pieces, 2);
    let exit = iso.exit.unwrap();
    for end in [iso.entry, exit] {
        assert!(
            (end.x - 50.0).abs() <= TOL || (end.y - 50.0).abs() <= TOL,
            "{end:?}"
        );
    }
    let d_kept = closest_point(&iso.points, Vec2::zeros()).unwrap().3;
    let other = trace_field_from(&(&w, &vals[..]), &w, v2(-24.0, -24.0), &params).unwrap();
    let d_other = closest_point(&other.points, Vec2::zeros()).unwrap().3;
    assert!(d_kept < d_other, "{d_kept} vs {d_other}");
    for p in other.points {
        assert!(p.x < 0.0 && p.y < 0.0);
    }
}

/// `f = x · max(0, -y)`: zero, with zero gradient, on the whole half y ≥ 0.
struct HalfFlat;

impl LevelField for HalfFlat {
    fn value_gradient(&self, p: Vec2) -> Option<(f64, Vec2)> {
        let m = (-p.y).max(0.0);
        Some((p.x * m, v2(m, if p.y < 0.0 { -p.x } else { 0.0 })))
    }
}

#[test]
fn flat_field_terminates_without_nan() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    // All vertex values at the level: no edge brackets it.
    assert!(reconstruct(&w, &[2.0; 5], &no_clip(2.0)).is_none());
    // Partly flat at the level: the level is only the flat boundary chain.
    let vals = [0.0, 0.0, 0.0, 1.0, 1.0];
    if let Some(iso) = reconstruct(&w, &vals, &no_clip(0.0)) {
        assert!(iso
            .points
            .iter()
            .all(|p| p.x.is_finite() && p.y.is_finite()));
    }
    // Analytic constant field from a seed: the gradient vanishes, no curve.
    struct Const;
    impl LevelField for Const {
        fn value_gradient(&self, _: Vec2) -> Option<(f64, Vec2)> {
            Some((1.0, Vec2::zeros()))
        }
    }
    assert!(trace_field_from(&Const, &w, Vec2::zeros(), &no_clip(1.0)).is_none());
    // The line x = 0 runs into a flat region at y = 0: the trace stops there.
    let v = regular(5, R_P, TAU / 4.0);
    let w = polygon(&v);
    let iso = trace_field(&HalfFlat, &w, &no_clip(0.0)).unwrap();
    assert_eq!(iso.outcome(), TraceOutcome::StepCap);
    assert!(iso.points.iter().all(|p| p.x.abs() <= TOL && p.y <= 5.0));
    assert!(iso.points.len() >= 10);
}

#[test]
fn step_cap_stops_the_trace() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    let vals: Vec<f64> = v.iter().map(|q| q.y).collect();
    let params = TraceParams {
        max_steps: 3,
        ..no_clip(0.0)
    };
    let iso = reconstruct(&w, &vals, &params).unwrap();
    assert_eq!(iso.outcome(), TraceOutcome::StepCap);
    assert_eq!(iso.exit, None);
    assert_eq!(iso.points.len(), 4);
}

#[test]
fn direction_points_inward_at_entry() {
    let v = regular(5, R_P, 0.3);
    let w = polygon(&v);
    let vals = [3.0, -1.0, 0.5, 4.0, 2.0];
    let iso = reconstruct(&w, &vals, &no_clip(1.2)).unwrap();
    // The second sample is inside, away from the entry's edge.
    let d = iso.points[1] - iso.points[0];
    let k = (0..5)
        .min_by(|&i, &j| {
            let di = boundary_distance(&[v[i], v[(i + 1) % 5]], iso.entry);
            let dj = boundary_distance(&[v[j], v[(j + 1) % 5]], iso.entry);
            di.total_cmp(&dj)
        })
        .unwrap();
    assert!(cross(v[(k + 1) % 5] - v[k], d) > 0.0);
}

#[test]
fn closest_point_on_polyline() {
    assert_eq!(closest_point(&[], v2(0.0, 0.0)), None);
    assert_eq!(
        closest_point(&[v2(3.0, 4.0)], v2(0.0, 0.0)),
        Some((v2(3.0, 4.0), 0, 0.0, 5.0))
    );
    let pts = [v2(0.0, 0.0), v2(10.0, 0.0), v2(10.0, 10.0)];
    let (q, k, t, d) = closest_point(&pts, v2(12.0, 4.0)).unwrap();
    assert_eq!((q, k, d), (v2(10.0, 4.0), 1, 2.0));
    assert!((t - 0.4).abs() < 1e-15);
    let (q, k, t, d) = closest_point(&pts, v2(-3.0, -4.0)).unwrap();
    assert_eq!((q, k, t, d), (v2(0.0, 0.0), 0, 0.0, 5.0));
}

/// Regression: a line entering 0.32 from an acute (73°) corner. The first step
/// must follow the curve (gradient sampled just inside the ε band), not the
/// edge normal, which would leave through the other edge at once.
#[test]
fn linear_field_entering_near_a_vertex() {
    let v = vec![
        v2(-99.26423713680734, 12.108312254301953),
        v2(-62.327229394596216, -78.20048897541103),
        v2(89.00015040103729, 45.59575888822052),
    ];
    let lam = [0.3493679687772285, 0.01, 0.9361374407699002];
    let s: f64 = lam.iter().sum();
    let p0 = v
        .iter()
        .zip(&lam)
        .fold(Vec2::zeros(), |acc, (q, l)| acc + q * (l / s));
    let th: f64 = 5.563417122614685;
    let b = v2(th.cos(), th.sin()) * 0.001;
    check_linear(&v, 0.0, b, b.dot(&p0)).unwrap();
}

/// Arclength of a polyline.
fn length(pts: &[Vec2]) -> f64 {
    pts.windows(2).map(|s| (s[1] - s[0]).norm()).sum()
}

/// `tracking.trace_reach`: on a curved field in a large polygon (32
/// vertices, radius 640), the local trace from a point near the curve is
/// the stretch of the whole trace about that point, at most `reach` either
/// side (plus a step); its closest point to the centre is the whole
/// trace's (to 0.01 in distance, a tenth of a step along the curve: the
/// two are sampled at different points); on the interpolant of vertex values too. A seed whose
/// projection fails falls back to the whole trace.
#[test]
fn a_trace_within_reach_is_the_stretch_of_the_whole_trace_the_strategy_reads() {
    let v = regular(32, 640.0, 0.1);
    let w = polygon(&v);
    let field = Paraboloid {
        c: v2(900.0, 150.0),
    };
    let params = TraceParams {
        level: 800.0_f64.powi(2),
        ..TraceParams::default()
    };
    let whole = trace_field(&field, &w, &params).expect("the arc crosses the polygon");
    let centre = vertex_centroid(&v);
    let q_whole = closest_point(&whole.points, centre).unwrap();
    for reach in [20.0, 50.0, 200.0] {
        for seed in [centre, q_whole.0, q_whole.0 + v2(3.0, -4.0)] {
            let near = trace_near(&field, &w, seed, &params, reach).expect("a stretch");
            let span = length(&near.points);
            assert!(
                span <= 2.0 * reach + 2.0 * params.step + TOL,
                "reach {reach}: {span} long"
            );
            assert!(span < length(&whole.points));
            for p in &near.points {
                let off = closest_point(&whole.points, *p).unwrap().3;
                assert!(off <= 0.05, "reach {reach}: {off} off the whole trace");
            }
            let q = closest_point(&near.points, centre).unwrap();
            assert!(
                (q.0 - q_whole.0).norm() <= 0.1 * params.step && (q.3 - q_whole.3).abs() <= 0.01,
                "reach {reach}: closest point {:?} against {:?}",
                q.0,
                q_whole.0
            );
        }
    }
    // The interpolant of vertex values (the paper's reconstruction).
    let vals: Vec<f64> = v
        .iter()
        .map(|q| field.value_gradient(*q).unwrap().0)
        .collect();
    let whole = reconstruct(&w, &vals, &params).expect("a curve");
    let q_whole = closest_point(&whole.points, centre).unwrap();
    let near = trace_near(&(&w, vals.as_slice()), &w, q_whole.0, &params, 50.0).unwrap();
    let q = closest_point(&near.points, centre).unwrap();
    assert!(
        (q.0 - q_whole.0).norm() <= 0.1 * params.step && (q.3 - q_whole.3).abs() <= 0.01,
        "{:?} against {:?}",
        q.0,
        q_whole.0
    );
    assert!(length(&near.points) <= 2.0 * 50.0 + 2.0 * params.step + TOL);
    // A seed outside the polygon cannot be projected: the whole trace.
    let fallback = trace_near(&field, &w, v2(5000.0, 0.0), &params, 50.0).unwrap();
    assert_eq!(
        fallback.points,
        trace_field(&field, &w, &params).unwrap().points
    );
}
