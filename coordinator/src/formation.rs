//! Formation geometry (the paper's eqs 2-8): offsets from the centroid,
//! the cyclic order, and the two normalised error numbers of
//! docs/method.md §2.

use fleet_common::geom::{centroid, cross, Vec2};
use std::f64::consts::PI;

/// Sorts vehicle ids counter-clockwise by their angle around the centroid
/// of `members` (docs/method.md §3: pursuit needs this order, or it can
/// converge to a star polygon). Ties are broken by id, so the order is a
/// pure function of the input.
pub fn ccw_order(members: &[(usize, Vec2)]) -> Vec<usize> {
    let pts: Vec<Vec2> = members.iter().map(|m| m.1).collect();
    let c = centroid(&pts).unwrap_or_else(Vec2::zeros);
    let mut keyed: Vec<(f64, usize)> = members
        .iter()
        .map(|(id, p)| {
            let d = p - c;
            (d.y.atan2(d.x), *id)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    keyed.into_iter().map(|k| k.1).collect()
}

/// The angle from `a` to `b` counter-clockwise, in [0, 2π).
pub fn ccw_angle(a: Vec2, b: Vec2) -> f64 {
    let g = cross(a, b).atan2(a.dot(&b));
    if g < 0.0 {
        g + 2.0 * PI
    } else {
        g
    }
}

/// How far a polygon (vertices in cyclic order) is from the regular N-gon.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FormationError {
    /// RMS of (‖x_i‖ - r_P) / r_P.
    pub radius_rms_rel: f64,
    /// RMS of (g_i - 2π/N), rad; g_i the CCW angle from x_i to x_{i+1}.
    pub angle_rms: f64,
    /// RMS of (‖x_i‖ - ρ̄)/ρ̄: the shape's radius spread, whatever its size.
    pub spread_rel: f64,
    /// ρ̄, the mean distance from the centroid.
    pub mean_radius: f64,
    /// Orientation atan2 of x_0 (eq 8, with atan2).
    pub orientation: f64,
}

/// Formation error of `pts` (cyclic order) against radius `r_p` (eqs 2-8).
pub fn formation_error(pts: &[Vec2], r_p: f64) -> FormationError {
    let n = pts.len();
    let Some(c) = centroid(pts) else {
        return FormationError::default();
    };
    let nf = n as f64;
    let radii: Vec<f64> = pts.iter().map(|p| (p - c).norm()).collect();
    let mean = radii.iter().sum::<f64>() / nf;
    let radius_rms_rel = (radii.iter().map(|r| (r - r_p).powi(2)).sum::<f64>() / nf).sqrt() / r_p;
    let spread_rel = if mean > 0.0 {
        (radii.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / nf).sqrt() / mean
    } else {
        f64::INFINITY
    };
    let ideal = 2.0 * PI / nf;
    let mut a2 = 0.0;
    for i in 0..n {
        let g = ccw_angle(pts[i] - c, pts[(i + 1) % n] - c);
        a2 += (g - ideal).powi(2);
    }
    let x0 = pts[0] - c;
    FormationError {
        radius_rms_rel,
        angle_rms: (a2 / nf).sqrt(),
        spread_rel,
        mean_radius: mean,
        orientation: x0.y.atan2(x0.x),
    }
}

/// The potential G_p of eq 7: Σ(‖x_i‖ - r_P)² + Σ(g_i - 2π/N)².
pub fn potential(pts: &[Vec2], r_p: f64) -> f64 {
    let e = formation_error(pts, r_p);
    let n = pts.len() as f64;
    n * (e.radius_rms_rel * r_p).powi(2) + n * e.angle_rms.powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn regular(n: usize, r: f64, c: Vec2, phase: f64) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let a = phase + 2.0 * PI * i as f64 / n as f64;
                c + v2(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn regular_polygon_has_zero_error() {
        for n in 3..10 {
            let p = regular(n, 100.0, v2(5.0, -7.0), 0.3);
            let e = formation_error(&p, 100.0);
            assert!(e.radius_rms_rel < 1e-12 && e.angle_rms < 1e-12 && e.spread_rel < 1e-12);
            assert!((e.orientation - 0.3).abs() < 1e-12);
            assert!(potential(&p, 100.0) < 1e-18);
            let e2 = formation_error(&p, 50.0);
            assert!((e2.radius_rms_rel - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn order_is_counter_clockwise() {
        let p = regular(6, 10.0, v2(0.0, 0.0), 0.0);
        let members = vec![
            (4, p[2]),
            (9, p[0]),
            (1, p[4]),
            (7, p[1]),
            (3, p[5]),
            (2, p[3]),
        ];
        let order = ccw_order(&members);
        // angles: p[0]=0 → id 9, p[1] → 7, p[2] → 4, p[3] = π → 2 (atan2 gives π), p[4] → 1, p[5] → 3
        // sorted from -π: p[4] (-2π/3) id 1, p[5] id 3, p[0] id 9, p[1] id 7, p[2] id 4, p[3] id 2
        assert_eq!(order, vec![1, 3, 9, 7, 4, 2]);
    }

    #[test]
    fn a_star_order_has_large_angle_error() {
        let p = regular(5, 100.0, v2(0.0, 0.0), 0.0);
        let star = vec![p[0], p[2], p[4], p[1], p[3]];
        let e = formation_error(&star, 100.0);
        assert!(e.angle_rms > 1.0, "{e:?}");
    }
}
