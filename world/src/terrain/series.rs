//! A field given as a sequence in time (docs/ocean.md "Model output"):
//! frames on the same grid at increasing times, linear in time between
//! two frames and bilinear in space within each. Before the first time
//! the field is the first frame, after the last the last.

use std::sync::Arc;

use super::grid::AscGrid;
use fleet_common::geom::Vec2;

/// Frames of one grid geometry at increasing times (seconds of simulated
/// time; the first is 0).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSeries {
    frames: Vec<Arc<AscGrid>>,
    times_s: Vec<f64>,
}

impl FieldSeries {
    /// `frames[k]` is the field at `times_s[k]`. The caller guarantees at
    /// least two frames of the same shape, origin and cell size, and
    /// strictly increasing times.
    #[cfg_attr(not(feature = "netcdf"), allow(dead_code))]
    pub(crate) fn new(frames: Vec<AscGrid>, times_s: Vec<f64>) -> Self {
        debug_assert!(frames.len() >= 2 && frames.len() == times_s.len());
        FieldSeries {
            frames: frames.into_iter().map(Arc::new).collect(),
            times_s,
        }
    }

    /// The first frame: what every time-free use of the terrain sees
    /// (bounds, start placement, the plot's background).
    pub fn first(&self) -> &Arc<AscGrid> {
        &self.frames[0]
    }

    /// The frames, in time order.
    pub fn frames(&self) -> &[Arc<AscGrid>] {
        &self.frames
    }

    /// The frames' times, s.
    pub fn times(&self) -> &[f64] {
        &self.times_s
    }

    /// The two frames around `t` and the weight of the second.
    fn bracket(&self, t: f64) -> (usize, usize, f64) {
        let ts = &self.times_s;
        let last = ts.len() - 1;
        if t.is_nan() || t <= ts[0] {
            return (0, 0, 0.0);
        }
        if t >= ts[last] {
            return (last, last, 0.0);
        }
        let k = ts.partition_point(|&x| x <= t) - 1;
        (k, k + 1, (t - ts[k]) / (ts[k + 1] - ts[k]))
    }

    /// The field at `p` at time `t`: `(1 - a) f_k(p) + a f_{k+1}(p)`;
    /// `None` where either frame is undefined (off the grid, NODATA).
    pub fn value_at(&self, p: Vec2, t: f64) -> Option<f64> {
        let (k0, k1, a) = self.bracket(t);
        let f0 = self.frames[k0].sample(p)?;
        if a == 0.0 {
            return Some(f0);
        }
        let f1 = self.frames[k1].sample(p)?;
        Some((1.0 - a) * f0 + a * f1)
    }

    /// The grid of the field at time `t`, node by node (NODATA where
    /// either frame is).
    pub fn snapshot(&self, t: f64) -> AscGrid {
        let (k0, k1, a) = self.bracket(t);
        let (g0, g1) = (&self.frames[k0], &self.frames[k1]);
        if a == 0.0 {
            return (**g0).clone();
        }
        let mut g = (**g0).clone();
        let nodata = g0.nodata;
        let values: Vec<f64> = g0
            .values()
            .iter()
            .zip(g1.values())
            .map(|(&v0, &v1)| {
                if Some(v0) == nodata || Some(v1) == g1.nodata {
                    nodata.unwrap_or(f64::NAN)
                } else {
                    (1.0 - a) * v0 + a * v1
                }
            })
            .collect();
        g.set_values(values);
        g
    }

    /// The step of the lattice of times at which the metrics extract the
    /// true isocline (docs/ocean.md): a twentieth of the shortest interval
    /// between frames.
    pub fn truth_step(&self) -> f64 {
        self.times_s
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
            / 20.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_common::geom::v2;

    fn frame(offset: f64) -> AscGrid {
        let v: Vec<f64> = (0..9).map(|i| (i % 3) as f64 + offset).collect();
        AscGrid::from_parts(3, 3, 10.0, (0.0, 0.0), Some(-9999.0), v, "f")
    }

    #[test]
    fn linear_in_time_held_before_and_after() {
        let s = FieldSeries::new(
            vec![frame(0.0), frame(10.0), frame(40.0)],
            vec![0.0, 60.0, 120.0],
        );
        let p = v2(5.0, 5.0); // bilinear: 0.5 in every frame, plus the offset
        assert_eq!(s.value_at(p, -5.0), Some(0.5));
        assert_eq!(s.value_at(p, 0.0), Some(0.5));
        assert_eq!(s.value_at(p, 30.0), Some(5.5));
        assert_eq!(s.value_at(p, 60.0), Some(10.5));
        assert_eq!(s.value_at(p, 90.0), Some(25.5));
        assert_eq!(s.value_at(p, 500.0), Some(40.5));
        assert_eq!(s.snapshot(90.0).sample(p), Some(25.5));
        assert_eq!(s.truth_step(), 3.0);
    }
}
