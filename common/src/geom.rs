//! Planar geometry shared by every crate: the vector type, angle wrapping,
//! the 2-D cross product, the signed triangle area of docs/method.md §5 and
//! a polygon's formation error (§2).
//!
//! Units: positions in field units (metres for real terrain), angles in rad.

/// A planar vector or point, `(x, y)`.
pub type Vec2 = nalgebra::Vector2<f64>;

/// Shorthand constructor for [`Vec2`].
#[inline]
pub fn v2(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

/// Wraps an angle to (-π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    if a > -PI && a <= PI {
        return a;
    }
    let mut r = a.rem_euclid(2.0 * PI); // [0, 2π)
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// The z component of the 3-D cross product `a × b`.
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Rotation by +90°: `R(x, y) = (-y, x)`.
#[inline]
pub fn perp(a: Vec2) -> Vec2 {
    Vec2::new(-a.y, a.x)
}

/// Signed area `A(a, b, c) = ½ (b - a) × (c - a)`; positive for a
/// counter-clockwise triple (docs/method.md §5).
#[inline]
pub fn signed_area(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    0.5 * cross(b - a, c - a)
}

/// `n(u) = u / ‖u‖`, or `None` when `‖u‖` is below `tiny` (direction undefined).
#[inline]
pub fn unit(u: Vec2, tiny: f64) -> Option<Vec2> {
    let n = u.norm();
    if n > tiny && n.is_finite() {
        Some(u / n)
    } else {
        None
    }
}

/// Centroid (mean) of a set of points; `None` when empty.
pub fn centroid(points: &[Vec2]) -> Option<Vec2> {
    if points.is_empty() {
        return None;
    }
    let mut s = Vec2::zeros();
    for p in points {
        s += p;
    }
    Some(s / points.len() as f64)
}

/// Unit vector at heading `theta`.
#[inline]
pub fn heading(theta: f64) -> Vec2 {
    Vec2::new(theta.cos(), theta.sin())
}

/// The angle from `a` to `b` counter-clockwise, in [0, 2π).
pub fn ccw_angle(a: Vec2, b: Vec2) -> f64 {
    use std::f64::consts::PI;
    let g = cross(a, b).atan2(a.dot(&b));
    if g < 0.0 {
        g + 2.0 * PI
    } else {
        g
    }
}

/// How far a polygon (vertices in cyclic order) is from the regular N-gon
/// (the paper's eqs 2-8). The coordinator measures it on the positions it
/// knows, the world on the true ones.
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
    use std::f64::consts::PI;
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5 + 4.0 * PI) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn signed_area_orientation() {
        let a = v2(0.0, 0.0);
        let b = v2(1.0, 0.0);
        let c = v2(0.0, 1.0);
        assert_eq!(signed_area(a, b, c), 0.5);
        assert_eq!(signed_area(a, c, b), -0.5);
    }
}
