//! A field that moves rigidly (docs/ocean.md, `[field_motion]`): the field
//! at time t is the field at time 0 rotated by ω t about a centre, then
//! translated by v t. The world serves `f(p, t) = f₀(to_field(p, t))`; the
//! metrics compare the formation centre with the isocline in the field's own
//! frame (`to_field`), so coverage is measured along the moving isocline.

use fleet_common::geom::{v2, Vec2};
use fleet_common::scenario::FieldMotionConfig;

#[derive(Debug, Clone, PartialEq)]
pub struct FieldMotion {
    v: Vec2,
    omega: f64,
    centre: Vec2,
}

impl FieldMotion {
    pub fn new(cfg: &FieldMotionConfig) -> Self {
        FieldMotion {
            v: v2(cfg.velocity[0], cfg.velocity[1]),
            omega: cfg.rotation_rate,
            centre: v2(cfg.centre[0], cfg.centre[1]),
        }
    }

    /// The point of the field at time 0 that is at `p` at time `t`.
    pub fn to_field(&self, p: Vec2, t: f64) -> Vec2 {
        let q = p - self.centre - self.v * t;
        let (s, c) = (-self.omega * t).sin_cos();
        v2(c * q.x - s * q.y, s * q.x + c * q.y) + self.centre
    }

    /// Where the point `q` of the field at time 0 is at time `t`.
    pub fn from_field(&self, q: Vec2, t: f64) -> Vec2 {
        let d = q - self.centre;
        let (s, c) = (self.omega * t).sin_cos();
        v2(c * d.x - s * d.y, s * d.x + c * d.y) + self.centre + self.v * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_field_inverts_from_field() {
        let m = FieldMotion::new(&FieldMotionConfig {
            velocity: [40.0, -10.0],
            rotation_rate: 0.05,
            centre: [-2000.0, 300.0],
        });
        for (q, t) in [(v2(1.0, 2.0), 0.0), (v2(-2300.0, -1100.0), 37.5)] {
            assert!((m.to_field(m.from_field(q, t), t) - q).norm() < 1e-9);
        }
    }
}
