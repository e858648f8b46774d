//! Formation geometry (the paper's eqs 2-8): offsets from the centroid,
//! the cyclic order, and the two normalised error numbers of
//! docs/method.md §2.

pub use fleet_common::geom::{ccw_angle, formation_error, FormationError};
use fleet_common::geom::{centroid, Vec2};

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
    use std::f64::consts::PI;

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
