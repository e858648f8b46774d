//! The true isocline of a field that changes in time
//! ([`crate::terrain::FieldSeries`], docs/ocean.md "Model output").
//!
//! The isocline is extracted (marching squares on the field of that time,
//! as for a frozen grid) on a lattice of times `k · h`, `h` a twentieth of
//! the shortest interval between frames. At time t between lattice times
//! `k h` and `(k + 1) h` the distance from the formation centre to the
//! isocline is the linear interpolation of its signed distances to the two
//! isoclines (negative on the side below the level),
//! `|(1 - w) d_k + w d_{k+1}|` with `w = t/h - k`: exact for an isocline
//! that moves at a steady velocity between them, and never more than the
//! distance the isocline moves in `h` off. The level error is the
//! field of time t at the centre minus the level.

use crate::metrics::{Measured, TrueIsocline};
use crate::terrain::Terrain;
use fleet_common::geom::Vec2;

/// The isocline at one lattice time and the field it was extracted from.
#[derive(Debug)]
struct Node {
    k: i64,
    truth: TrueIsocline,
    field: Terrain,
}

impl Node {
    fn at(terrain: &Terrain, level: f64, k: i64, h: f64) -> Node {
        let field = terrain
            .snapshot_at(k as f64 * h)
            .unwrap_or_else(|| terrain.clone());
        Node {
            k,
            truth: TrueIsocline::extract(&field, level),
            field,
        }
    }
}

/// The true isocline of a field that changes in time, extracted as the
/// ticks come (two lattice times kept).
#[derive(Debug)]
pub struct SeriesTruth {
    terrain: Terrain,
    level: f64,
    h: f64,
    a: Node,
    b: Node,
    /// Isoclines extracted so far.
    pub extractions: u64,
}

impl SeriesTruth {
    /// The moving truth of `terrain` at `level`; `None` for a field that
    /// does not change in time.
    pub fn new(terrain: &Terrain, level: f64) -> Option<SeriesTruth> {
        let h = terrain.series()?.truth_step();
        Some(SeriesTruth {
            a: Node::at(terrain, level, 0, h),
            b: Node::at(terrain, level, 1, h),
            terrain: terrain.clone(),
            level,
            h,
            extractions: 2,
        })
    }

    /// The lattice step, s.
    pub fn step(&self) -> f64 {
        self.h
    }

    /// Measures the centre `c` at time `t`; returns the measurement and
    /// the isocline and field of the nearer lattice time.
    pub fn measure(&mut self, c: Vec2, t: f64) -> (Measured, &TrueIsocline, &Terrain) {
        let u = (t / self.h).max(0.0);
        let k = u.floor() as i64;
        if k != self.a.k {
            let (level, h) = (self.level, self.h);
            if k == self.b.k {
                let next = Node::at(&self.terrain, level, k + 1, h);
                self.a = std::mem::replace(&mut self.b, next);
                self.extractions += 1;
            } else {
                self.a = Node::at(&self.terrain, level, k, h);
                self.b = Node::at(&self.terrain, level, k + 1, h);
                self.extractions += 2;
            }
        }
        let w = u - k as f64;
        let level = self.level;
        // Signed by the side of the isocline (the field above or below the
        // level), so that a centre the isocline crosses between the two
        // lattice times is interpolated through zero, not round it.
        let signed = |n: &Node| {
            let d = n.truth.index.distance(c);
            match n.field.truth_value(c) {
                Some(f) if f < level => -d,
                _ => d,
            }
        };
        let distance = if w == 0.0 {
            self.a.truth.index.distance(c)
        } else {
            ((1.0 - w) * signed(&self.a) + w * signed(&self.b)).abs()
        };
        let level_error = self
            .terrain
            .value_at(c, t)
            .map(|f| (f - self.level).abs())
            .unwrap_or(f64::NAN);
        let near = if w < 0.5 { &self.a } else { &self.b };
        (
            Measured {
                distance,
                level_error,
            },
            &near.truth,
            &near.field,
        )
    }
}
