//! Lawnmower surveys: parallel transects over a rectangle.
//!
//! A [`Region`] is an axis-aligned rectangle (metres) and a lane direction
//! `a` (radians): lanes run along `û = (cos a, sin a)` and are spaced along
//! `n̂ = (−sin a, cos a)`. In the lane frame (coordinates `u = p·û`,
//! `v = p·n̂`) the rectangle spans `v ∈ [v_min, v_max]`, width
//! `W = v_max − v_min`, and is covered by `N = ⌈W/s⌉` lanes for a lane
//! spacing `s`:
//!
//! - lane `k < N − 1` lies at `v_k = v_min + (k + ½)·s`, half a spacing in
//!   from the near edge, and the last lane at `v_max − ½·s`, half a spacing
//!   in from the far edge (so the last gap is at most `s`); a single lane
//!   (`W ≤ s`) runs along the middle, `v = (v_min + v_max)/2`;
//! - each lane is the part of its line inside the rectangle, so the lanes
//!   span the whole rectangle for any angle and no vehicle leaves it.
//!
//! Every point of the rectangle is then within `s/2` across the lanes of a
//! lane's line, and within `s` of a lane itself: where an edge cuts the
//! lanes obliquely the lanes end on it, and the corner between two lane
//! ends is farther than `s/2` from both (the tests check both bounds).
//!
//! A [`Plan`] gives each vehicle a polyline of waypoints: lanes joined by
//! straight turns. [`Layout`] says how the vehicles share the lanes.

mod partition;
mod search;
#[cfg(test)]
mod tests;

pub use search::spacing_for_path;
use thiserror::Error;

/// The most lanes a plan may have.
pub const MAX_LANES: usize = 100_000;

/// The most vehicles a plan may have.
pub const MAX_VEHICLES: usize = 1000;

/// An axis-aligned rectangle `[x0, x1] × [y0, y1]` (m) to survey, with the
/// direction of its lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Western edge (m).
    pub x0: f64,
    /// Southern edge (m).
    pub y0: f64,
    /// Eastern edge (m, > x0).
    pub x1: f64,
    /// Northern edge (m, > y0).
    pub y1: f64,
    /// Direction of the lanes (rad, anticlockwise from east): lanes run
    /// along `(cos angle, sin angle)`.
    pub angle: f64,
}

/// How the vehicles share the lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The lanes are cut into one contiguous strip per vehicle, each mown
    /// boustrophedon (alternate lanes in opposite directions) by its
    /// vehicle alone; the strips are balanced by path length (see
    /// [`plan`]).
    OneLaneEach,
    /// All vehicles move together side by side, one lane spacing apart: each
    /// pass covers as many lanes as there are vehicles, passes alternate in
    /// direction, and every vehicle runs the full length of the pass (the
    /// union of its lanes' extents). The last pass is moved back to end half
    /// a spacing in from the far edge (overlapping the one before) so that
    /// the formation keeps its spacing; a formation wider than the region
    /// makes a single pass centred on it.
    LineAbreast,
}

/// Why a plan could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// The rectangle has no area or non-finite corners.
    #[error(
        "region [{x0}, {x1}] × [{y0}, {y1}] m is empty or not finite: \
         give finite corners with x1 > x0 and y1 > y0"
    )]
    EmptyRegion {
        /// Western edge given.
        x0: f64,
        /// Southern edge given.
        y0: f64,
        /// Eastern edge given.
        x1: f64,
        /// Northern edge given.
        y1: f64,
    },
    /// The lane angle is not finite.
    #[error("lane angle {0} rad must be finite")]
    BadAngle(f64),
    /// Zero vehicles.
    #[error("a plan needs at least one vehicle")]
    NoVehicles,
    /// More than [`MAX_VEHICLES`] vehicles.
    #[error("{vehicles} vehicles are more than the {max} a plan may have")]
    TooManyVehicles {
        /// Vehicles given.
        vehicles: usize,
        /// The limit, [`MAX_VEHICLES`].
        max: usize,
    },
    /// The lane spacing is not a positive finite number.
    #[error("lane spacing {0} m must be a finite number > 0")]
    BadSpacing(f64),
    /// The spacing gives more than [`MAX_LANES`] lanes.
    #[error(
        "lane spacing {spacing} m needs {lanes} lanes across {width} m, more than the {max} \
         allowed: use a wider spacing"
    )]
    TooManyLanes {
        /// Spacing given (m).
        spacing: f64,
        /// Width across the lanes (m).
        width: f64,
        /// Lanes needed (saturating).
        lanes: usize,
        /// The limit, [`MAX_LANES`].
        max: usize,
    },
    /// The target path length is not a positive finite number.
    #[error("target path length {0} m must be a finite number > 0")]
    BadPathLength(f64),
}

/// A lawnmower plan: one polyline of waypoints (m) per vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Waypoints of each vehicle, in order; empty for a vehicle left without
    /// a lane (more vehicles than lanes in [`Layout::OneLaneEach`]).
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Lane spacing `s` (m).
    pub lane_spacing: f64,
    /// Lane direction (rad).
    pub angle: f64,
    /// Number of lanes `N` covering the region.
    pub lanes: usize,
}

impl Plan {
    /// Total path length of all vehicles (m): the sum of every polyline's
    /// segment lengths, lanes and the straight turns between them.
    pub fn path_length(&self) -> f64 {
        self.vehicle_lengths().iter().sum()
    }

    /// Path length of each vehicle (m), in the order of [`Plan::paths`].
    pub fn vehicle_lengths(&self) -> Vec<f64> {
        self.paths.iter().map(|p| polyline_length(p)).collect()
    }
}

/// Length of a polyline (m): `Σ |pᵢ₊₁ − pᵢ|`.
pub fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// The lane frame of a region: unit vectors and the rectangle's extent.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) region: Region,
    u: [f64; 2],
    n: [f64; 2],
    pub(crate) v_min: f64,
    pub(crate) v_max: f64,
}

/// One lane: its offset `v` and its extent `[ua, ub]` along `û`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lane {
    pub(crate) v: f64,
    pub(crate) ua: f64,
    pub(crate) ub: f64,
}

impl Frame {
    /// Validates the region and computes its lane frame.
    pub(crate) fn new(region: &Region) -> Result<Frame, PlanError> {
        let Region {
            x0,
            y0,
            x1,
            y1,
            angle,
        } = *region;
        let finite = [x0, y0, x1, y1].iter().all(|c| c.is_finite());
        if !(finite && x1 > x0 && y1 > y0 && (x1 - x0).is_finite() && (y1 - y0).is_finite()) {
            return Err(PlanError::EmptyRegion { x0, y0, x1, y1 });
        }
        if !angle.is_finite() {
            return Err(PlanError::BadAngle(angle));
        }
        let (s, c) = angle.sin_cos();
        let n = [-s, c];
        let vs = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]].map(|p| p[0] * n[0] + p[1] * n[1]);
        let v_min = vs.iter().copied().fold(f64::INFINITY, f64::min);
        let v_max = vs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Ok(Frame {
            region: *region,
            u: [c, s],
            n,
            v_min,
            v_max,
        })
    }

    /// Width across the lanes, `W = v_max − v_min` (m).
    pub(crate) fn width(&self) -> f64 {
        self.v_max - self.v_min
    }

    /// The point with lane coordinates `(u, v)`: `u·û + v·n̂`.
    pub(crate) fn point(&self, u: f64, v: f64) -> [f64; 2] {
        [u * self.u[0] + v * self.n[0], u * self.u[1] + v * self.n[1]]
    }

    /// The extent `[ua, ub]` along `û` of the line at offset `v` inside the
    /// rectangle, or `None` if the line misses it (by more than rounding).
    pub(crate) fn clip(&self, v: f64) -> Option<(f64, f64)> {
        let r = &self.region;
        let (mut ta, mut tb) = (f64::NEG_INFINITY, f64::INFINITY);
        for (lo, hi, u, base) in [
            (r.x0, r.x1, self.u[0], v * self.n[0]),
            (r.y0, r.y1, self.u[1], v * self.n[1]),
        ] {
            if u.abs() < 1e-12 {
                let slack = 1e-9 * (hi - lo);
                if base < lo - slack || base > hi + slack {
                    return None;
                }
            } else {
                let (a, b) = ((lo - base) / u, (hi - base) / u);
                ta = ta.max(a.min(b));
                tb = tb.min(a.max(b));
            }
        }
        let scale = self.width().max(r.x1 - r.x0).max(r.y1 - r.y0);
        if ta > tb + 1e-9 * scale {
            return None;
        }
        Some(if ta > tb {
            (0.5 * (ta + tb), 0.5 * (ta + tb))
        } else {
            (ta, tb)
        })
    }

    /// The number of lanes `N = max(1, ⌈W/s − 10⁻⁹⌉)` for spacing `s`.
    pub(crate) fn lane_count(&self, spacing: f64) -> Result<usize, PlanError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(PlanError::BadSpacing(spacing));
        }
        let width = self.width();
        let n = (width / spacing - 1e-9).ceil().max(1.0);
        if n.is_nan() || n > MAX_LANES as f64 {
            let lanes = if n < usize::MAX as f64 {
                n as usize
            } else {
                usize::MAX
            };
            return Err(PlanError::TooManyLanes {
                spacing,
                width,
                lanes,
                max: MAX_LANES,
            });
        }
        Ok(n as usize)
    }

    /// Offset of lane `k` of `n` at spacing `s` (see the module docs).
    pub(crate) fn lane_offset(&self, k: usize, n: usize, s: f64) -> f64 {
        if n == 1 {
            0.5 * (self.v_min + self.v_max)
        } else if k + 1 == n {
            self.v_max - 0.5 * s
        } else {
            self.v_min + (k as f64 + 0.5) * s
        }
    }

    /// The lanes at spacing `s`, in order of increasing `v`; lanes whose
    /// line misses the rectangle (only possible through rounding) are left
    /// out.
    pub(crate) fn lanes(&self, s: f64) -> Result<Vec<Lane>, PlanError> {
        let n = self.lane_count(s)?;
        Ok((0..n)
            .filter_map(|k| {
                let v = self.lane_offset(k, n, s);
                self.clip(v).map(|(ua, ub)| Lane { v, ua, ub })
            })
            .collect())
    }
}

/// Plans a lawnmower survey of `region` by `vehicles` vehicles with lanes
/// `lane_spacing` metres apart.
///
/// [`Layout::OneLaneEach`]: the `N` lanes are cut into at most `vehicles`
/// contiguous strips so that the longest vehicle path is as short as the
/// search can make it (bisection on that longest length, each candidate
/// packed greedily from the first lane; exact whenever removing lanes from a
/// strip never lengthens it, as for axis-aligned lanes); if that leaves
/// vehicles idle and strips with several lanes, the longest strips are
/// split so that as many vehicles as possible work. Each vehicle starts at
/// the `u_a` end of its first lane and alternates direction.
///
/// [`Layout::LineAbreast`]: see its docs; vehicle 0 is the one at the
/// smallest `v` (nearest the `v_min` edge).
///
/// Errors: an empty or non-finite region, a non-finite angle, no vehicles
/// or more than [`MAX_VEHICLES`], a spacing that is not positive and
/// finite, or more than [`MAX_LANES`] lanes.
pub fn plan(
    region: &Region,
    vehicles: usize,
    lane_spacing: f64,
    layout: Layout,
) -> Result<Plan, PlanError> {
    let frame = Frame::new(region)?;
    check_vehicles(vehicles)?;
    let lanes = frame.lanes(lane_spacing)?;
    let paths = match layout {
        Layout::OneLaneEach => partition::strips(&frame, &lanes, vehicles),
        Layout::LineAbreast => line_abreast(&frame, lanes.len(), vehicles, lane_spacing),
    };
    Ok(Plan {
        paths,
        lane_spacing,
        angle: region.angle,
        lanes: lanes.len(),
    })
}

/// Checks the number of vehicles: 1 ..= [`MAX_VEHICLES`].
pub(crate) fn check_vehicles(vehicles: usize) -> Result<(), PlanError> {
    match vehicles {
        0 => Err(PlanError::NoVehicles),
        v if v > MAX_VEHICLES => Err(PlanError::TooManyVehicles {
            vehicles,
            max: MAX_VEHICLES,
        }),
        _ => Ok(()),
    }
}

/// The paths of a line-abreast formation of `vehicles` over `n` lanes.
fn line_abreast(frame: &Frame, n: usize, vehicles: usize, s: f64) -> Vec<Vec<[f64; 2]>> {
    let passes = n.div_ceil(vehicles).max(1);
    let mut paths = vec![Vec::with_capacity(2 * passes); vehicles];
    for pass in 0..passes {
        let offsets: Vec<f64> = (0..vehicles)
            .map(|i| {
                if n <= vehicles {
                    let c = 0.5 * (frame.v_min + frame.v_max);
                    c + (i as f64 - 0.5 * (vehicles - 1) as f64) * s
                } else if pass + 1 == passes {
                    frame.v_max - (0.5 + (vehicles - 1 - i) as f64) * s
                } else {
                    frame.v_min + ((pass * vehicles + i) as f64 + 0.5) * s
                }
            })
            .collect();
        let (ua, ub) = pass_extent(frame, &offsets);
        let (from, to) = if pass.is_multiple_of(2) {
            (ua, ub)
        } else {
            (ub, ua)
        };
        for (path, &v) in paths.iter_mut().zip(&offsets) {
            path.push(frame.point(from, v));
            path.push(frame.point(to, v));
        }
    }
    paths
}

/// The extent along `û` a pass must run so that each of its lanes is
/// covered: the union of the lanes' extents inside the rectangle (or, if no
/// lane meets it, the extent of the formation's centre line).
fn pass_extent(frame: &Frame, offsets: &[f64]) -> (f64, f64) {
    let hull = offsets.iter().filter_map(|&v| frame.clip(v)).fold(
        None,
        |acc: Option<(f64, f64)>, (a, b)| {
            Some(acc.map_or((a, b), |(lo, hi)| (lo.min(a), hi.max(b))))
        },
    );
    hull.or_else(|| {
        let mid = offsets.iter().sum::<f64>() / offsets.len() as f64;
        frame.clip(mid)
    })
    .unwrap_or((0.0, 0.0))
}
