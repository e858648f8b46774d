//! Property tests of the Wachspress interpolant (docs/method.md §5-6) over
//! random strictly convex polygons of 3 to 12 vertices.

use fleet_common::geom::{cross, perp, v2, Vec2};
use fleet_coordinator::interp::{check_convex, PolygonError, Wachspress};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// Minimal corner |sin| of the generated polygons.
const MIN_CORNER: f64 = 0.05;
/// ε of eq 41 relative to the polygon's diameter.
const EPS_REL: f64 = 1e-9;
/// The near-edge jump bound constant: `jump ≤ C_JUMP · ε · (max f - min f) / min edge`.
/// The largest ratio seen over 20 000 random polygons was 1.98.
const C_JUMP: f64 = 4.0;

/// A random convex CCW polygon: sorted jittered angles on a circle, jittered
/// radii, stretched (aspect ≤ 3), rotated, scaled by 10^[-2, 3], translated.
fn polygon() -> impl Strategy<Value = Vec<Vec2>> {
    (3usize..=12)
        .prop_flat_map(|n| {
            (
                prop::collection::vec(0.0..0.8f64, n),
                prop::collection::vec(-1.0..1.0f64, n),
                1.0..3.0f64,
                0.0..TAU,
                -2.0..3.0f64,
                (-10.0..10.0f64, -10.0..10.0f64),
            )
        })
        .prop_filter_map(
            "not strictly convex",
            |(ja, jr, stretch, rot, lscale, (tx, ty))| {
                let n = ja.len();
                let s = 10f64.powf(lscale);
                let (c, sn) = (rot.cos(), rot.sin());
                let v: Vec<Vec2> = (0..n)
                    .map(|i| {
                        let a = TAU * (i as f64 + ja[i]) / n as f64;
                        let r = 1.0 + 0.3 * jr[i] / (n * n) as f64;
                        let (x, y) = (r * a.cos() * stretch, r * a.sin());
                        v2(s * (c * x - sn * y + tx), s * (sn * x + c * y + ty))
                    })
                    .collect();
                check_convex(&v, MIN_CORNER).ok().map(|_| v)
            },
        )
}

fn diameter(v: &[Vec2]) -> f64 {
    let mut d: f64 = 0.0;
    for a in v {
        for b in v {
            d = d.max((a - b).norm());
        }
    }
    d
}

fn min_edge(v: &[Vec2]) -> f64 {
    (0..v.len())
        .map(|i| (v[(i + 1) % v.len()] - v[i]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// Distance from p (inside) to the boundary.
fn boundary_distance(v: &[Vec2], p: Vec2) -> f64 {
    (0..v.len())
        .map(|i| {
            let e = v[(i + 1) % v.len()] - v[i];
            cross(e, p - v[i]) / e.norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// A polygon, a point given by a random convex combination (weights cubed
/// to reach near the boundary too), and random vertex values in [-1, 1].
fn case() -> impl Strategy<Value = (Vec<Vec2>, Vec2, Vec<f64>)> {
    polygon().prop_flat_map(|v| {
        let n = v.len();
        (
            Just(v),
            prop::collection::vec(1e-3..1.0f64, n),
            prop::collection::vec(-1.0..1.0f64, n),
        )
            .prop_map(|(v, lam, f)| {
                let s: f64 = lam.iter().map(|l| l * l * l).sum();
                let p = v
                    .iter()
                    .zip(&lam)
                    .fold(Vec2::zeros(), |acc, (q, l)| acc + q * (l * l * l / s));
                (v, p, f)
            })
    })
}

fn build(v: &[Vec2]) -> Wachspress {
    Wachspress::new(v, EPS_REL * diameter(v), MIN_CORNER).expect("generated polygon is convex")
}

proptest! {
    /// Σα = 1, 0 ≤ α ≤ 1, Σα q = p, and a linear field is reproduced.
    #[test]
    fn interior_partition_positivity_linear_precision(
        (v, p, _f) in case(), a in -10.0..10.0f64, b in (-1.0..1.0f64, -1.0..1.0f64)
    ) {
        let w = build(&v);
        let diam = diameter(&v);
        prop_assume!(boundary_distance(&v, p) > 2.0 * w.edge_eps());
        let mut al = vec![0.0; v.len()];
        prop_assert!(w.coordinates(p, &mut al));
        let sum: f64 = al.iter().sum();
        prop_assert!((sum - 1.0).abs() < 1e-12, "Σα = {sum}");
        for x in &al {
            prop_assert!(*x >= 0.0 && *x <= 1.0 + 1e-15, "α = {x}");
        }
        let rep = v.iter().zip(&al).fold(Vec2::zeros(), |acc, (q, x)| acc + q * *x);
        prop_assert!((rep - p).norm() <= 1e-9 * diam, "Σαq - p = {}", (rep - p).norm());
        // Linear field a + b·p, b scaled so the field varies by O(1) over the polygon.
        let b = v2(b.0, b.1) / diam;
        let lin = |q: Vec2| a + b.dot(&q);
        let vals: Vec<f64> = v.iter().map(|q| lin(*q)).collect();
        let fmax = vals.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let got = w.value(&vals, p).unwrap();
        prop_assert!((got - lin(p)).abs() <= 1e-9 * fmax, "{got} vs {}", lin(p));
        let (gv, gg) = w.value_gradient(&vals, p).unwrap();
        prop_assert!((gv - got).abs() <= 1e-12 * fmax);
        prop_assert!((gg - b).norm() <= 1e-7 * b.norm().max(1.0 / diam), "∇ {gg:?} vs {b:?}");
    }

    /// α_i(q_j) = δ_ij, and the value at a vertex is that vertex's value.
    #[test]
    fn kronecker_at_vertices((v, _p, f) in case()) {
        let w = build(&v);
        let mut al = vec![0.0; v.len()];
        for (j, q) in v.iter().enumerate() {
            prop_assert!(w.coordinates(*q, &mut al));
            for (i, x) in al.iter().enumerate() {
                prop_assert_eq!(*x, if i == j { 1.0 } else { 0.0 });
            }
            prop_assert_eq!(w.value(&f, *q), Some(f[j]));
            let (fv, g) = w.value_gradient(&f, *q).unwrap();
            prop_assert_eq!(fv, f[j]);
            prop_assert!(g.x.is_finite() && g.y.is_finite());
        }
    }

    /// On an edge (and within ε of it) the value is the linear blend of its ends.
    #[test]
    fn edge_is_linear_blend((v, _p, f) in case(), k in 0usize..12, tau in 0.0..=1.0f64, off in -1.0..1.0f64) {
        let w = build(&v);
        let n = v.len();
        let k = k % n;
        let e = v[(k + 1) % n] - v[k];
        let on = v[k] + e * tau;
        let want = (1.0 - tau) * f[k] + tau * f[(k + 1) % n];
        let got = w.value(&f, on).unwrap();
        prop_assert!((got - want).abs() <= 1e-12, "on edge: {got} vs {want}");
        let nrm = perp(e) / e.norm();
        let near = on + nrm * (off * w.edge_eps());
        let got = w.value(&f, near).unwrap();
        prop_assert!((got - want).abs() <= 1e-12, "in the ε band: {got} vs {want}");
    }

    /// α is invariant under translation, rotation and uniform scaling.
    #[test]
    fn similarity_invariance((v, p, _f) in case(), rot in 0.0..TAU, ls in -2.0..2.0f64, t in (-100.0..100.0f64, -100.0..100.0f64)) {
        let w = build(&v);
        prop_assume!(boundary_distance(&v, p) > 2.0 * w.edge_eps());
        let s = 10f64.powf(ls);
        let diam = diameter(&v);
        let (c, sn) = (rot.cos(), rot.sin());
        let tr = |q: Vec2| v2(s * (c * q.x - sn * q.y) + t.0 * diam * s, s * (sn * q.x + c * q.y) + t.1 * diam * s);
        let v2s: Vec<Vec2> = v.iter().map(|q| tr(*q)).collect();
        let w2 = Wachspress::new(&v2s, w.edge_eps() * s, MIN_CORNER).unwrap();
        let (mut a1, mut a2) = (vec![0.0; v.len()], vec![0.0; v.len()]);
        prop_assert!(w.coordinates(p, &mut a1));
        prop_assert!(w2.coordinates(tr(p), &mut a2));
        for (x, y) in a1.iter().zip(&a2) {
            prop_assert!((x - y).abs() <= 1e-8, "{x} vs {y}");
        }
    }

    /// ∇f̃ (product form, §6) matches central finite differences of f̃.
    #[test]
    fn gradient_matches_finite_differences((v, p, f) in case()) {
        let w = build(&v);
        let diam = diameter(&v);
        let rho = boundary_distance(&v, p);
        prop_assume!(rho > 1e-3 * diam);
        let (_, g) = w.value_gradient(&f, p).unwrap();
        // Step relative to the distance to the boundary, where f̃ varies fastest.
        let h = 1e-4 * rho;
        let fd = |d: Vec2| (w.value(&f, p + d).unwrap() - w.value(&f, p - d).unwrap()) / (2.0 * h);
        let gfd = v2(fd(v2(h, 0.0)), fd(v2(0.0, h)));
        let range = f.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - f.iter().cloned().fold(f64::INFINITY, f64::min);
        let scale = g.norm().max(range / diam);
        prop_assert!((g - gfd).norm() <= 1e-5 * scale, "∇ {g:?} vs FD {gfd:?}");
    }

    /// Leaving the ε band for the interior formula jumps by at most
    /// C_JUMP · ε · (max f - min f) / (min edge) (the jump is ε |∂f̃/∂n| to
    /// first order), for ε = 1e-4, 1e-6, 1e-8 × diameter, so it → 0 with ε.
    #[test]
    fn edge_band_continuity((v, _p, f) in case(), k in 0usize..12, tau in 0.2..0.8f64) {
        let n = v.len();
        let k = k % n;
        let diam = diameter(&v);
        let range = f.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - f.iter().cloned().fold(f64::INFINITY, f64::min);
        let e = v[(k + 1) % n] - v[k];
        let base = v[k] + e * tau;
        let nrm = perp(e) / e.norm();
        let mut jumps = Vec::new();
        for rel in [1e-4, 1e-6, 1e-8] {
            let eps = rel * diam;
            let w = Wachspress::new(&v, eps, MIN_CORNER).unwrap();
            let fin = w.value(&f, base + nrm * (eps * (1.0 - 1e-4))).unwrap();
            let fout = w.value(&f, base + nrm * (eps * (1.0 + 1e-4))).unwrap();
            let jump = (fin - fout).abs();
            let bound = C_JUMP * eps * range / min_edge(&v);
            prop_assert!(jump <= bound + 1e-13, "ε = {eps}: jump {jump} > {bound}");
            jumps.push(jump);
        }
        // The bound is ∝ ε, so the jump → 0 with ε; over 10^4 in ε it drops at least 10×.
        prop_assert!(jumps[2] <= 0.1 * jumps[0] + 1e-13, "{jumps:?}");
    }
}

fn regular(n: usize, r: f64) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            v2(r * a.cos(), r * a.sin())
        })
        .collect()
}

#[test]
fn rejects_too_few_vertices() {
    let v = [v2(0.0, 0.0), v2(1.0, 0.0)];
    assert_eq!(
        check_convex(&v, 0.01),
        Err(PolygonError::TooFewVertices { n: 2 })
    );
    assert!(Wachspress::new(&v, 1e-9, 0.01).is_err());
}

#[test]
fn rejects_non_finite() {
    let mut v = regular(5, 1.0);
    v[3].y = f64::NAN;
    assert_eq!(
        check_convex(&v, 0.01),
        Err(PolygonError::NonFinite { vertex: 3 })
    );
}

#[test]
fn rejects_pushed_in_vertex() {
    let mut v = regular(6, 100.0);
    v[2] *= 0.3;
    assert_eq!(
        check_convex(&v, 0.01),
        Err(PolygonError::NonConvex { vertex: 2 })
    );
}

#[test]
fn rejects_clockwise() {
    let mut v = regular(5, 100.0);
    v.reverse();
    assert_eq!(check_convex(&v, 0.01), Err(PolygonError::Clockwise));
}

#[test]
fn rejects_star_pentagon() {
    let r = regular(5, 100.0);
    let star: Vec<Vec2> = [0, 2, 4, 1, 3].iter().map(|&i| r[i]).collect();
    // Every corner turns left by 4π/5; the running turn passes 2π at corner 2.
    assert_eq!(
        check_convex(&star, 0.01),
        Err(PolygonError::NonConvex { vertex: 2 })
    );
}

#[test]
fn rejects_duplicate_vertex() {
    let r = regular(5, 100.0);
    let v = vec![r[0], r[1], r[2], r[2], r[3], r[4]];
    assert_eq!(
        check_convex(&v, 0.01),
        Err(PolygonError::Degenerate { vertex: 3 })
    );
}

#[test]
fn rejects_collinear_corner() {
    let v = [v2(0.0, 0.0), v2(1.0, 0.0), v2(2.0, 0.0), v2(1.0, 1.0)];
    assert_eq!(
        check_convex(&v, 0.01),
        Err(PolygonError::Degenerate { vertex: 1 })
    );
}

#[test]
fn accepts_regular_and_contains() {
    for n in 3..=12 {
        let v = regular(n, 100.0);
        assert_eq!(check_convex(&v, 0.01), Ok(()));
        let w = Wachspress::new(&v, 1e-7, 0.01).unwrap();
        assert_eq!(w.len(), n);
        assert!(!w.is_empty());
        assert!(w.contains(v2(0.0, 0.0)));
        assert!(w.contains(v[0]));
        assert!(!w.contains(v2(101.0, 0.0)));
        let vals = vec![1.0; n];
        assert_eq!(w.value(&vals, v2(200.0, 0.0)), None);
        let mut out = vec![7.0; n];
        assert!(!w.coordinates(v2(200.0, 0.0), &mut out));
        assert!(out.iter().all(|x| *x == 7.0));
    }
    // Centre of a regular polygon: all coordinates equal.
    let w = Wachspress::new(&regular(7, 3.0), 1e-9, 0.01).unwrap();
    let mut a = vec![0.0; 7];
    assert!(w.coordinates(v2(0.0, 0.0), &mut a));
    assert!(a.iter().all(|x| (x - 1.0 / 7.0).abs() < 1e-15));
}

/// On a fixed polygon the near-edge jump is proportional to ε (→ 0 with ε).
#[test]
fn edge_band_jump_proportional_to_eps() {
    let v = regular(5, 100.0);
    let f = [1.0, -2.0, 0.5, 3.0, -1.0];
    let e = v[1] - v[0];
    let base = v[0] + e * 0.4;
    let nrm = perp(e) / e.norm();
    let mut prev: Option<f64> = None;
    for k in 3..=10 {
        let eps = 10f64.powi(-k) * 100.0;
        let w = Wachspress::new(&v, eps, 0.01).unwrap();
        let fin = w.value(&f, base + nrm * (eps * (1.0 - 1e-4))).unwrap();
        let fout = w.value(&f, base + nrm * (eps * (1.0 + 1e-4))).unwrap();
        let jump = (fin - fout).abs();
        let per_eps = jump / eps;
        assert!(
            per_eps <= C_JUMP * 5.0 / min_edge(&v),
            "ε = {eps}: jump {jump}"
        );
        if let Some(p) = prev {
            assert!((per_eps / p - 1.0).abs() < 0.05, "jump/ε {per_eps} vs {p}");
        }
        prev = Some(per_eps);
    }
}
