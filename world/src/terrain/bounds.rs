//! Axis-aligned rectangles in field units.

use fleet_common::geom::Vec2;

/// An axis-aligned rectangle `[min.x, max.x] × [min.y, max.y]` (field units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// South-west corner.
    pub min: Vec2,
    /// North-east corner.
    pub max: Vec2,
}

impl Bounds {
    /// The rectangle with corners `min` (south-west) and `max` (north-east).
    pub const fn new(min: Vec2, max: Vec2) -> Self {
        Bounds { min, max }
    }

    /// Whether `p` lies in the closed rectangle (edges included).
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Extent along x, `max.x - min.x`.
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    /// Extent along y, `max.y - min.y`.
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    /// Centre of the rectangle.
    pub fn center(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }
}
