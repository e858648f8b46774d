//! Planar geometry shared by every crate: the vector type, angle wrapping,
//! the 2-D cross product and the signed triangle area of docs/method.md §5.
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
