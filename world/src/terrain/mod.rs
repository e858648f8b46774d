//! Terrain fields the fleet measures (docs/method.md §9, docs/architecture.md
//! "Terrain input"): the analytic `hills`, the paper's `rugged` terrain
//! (hills plus a fixed seeded perturbation) and grids read from files.
//!
//! The readers stand in a row with no circle: [`grid`] is the grid every
//! file becomes, [`plane`] the tangent plane of a grid in degrees and
//! [`reproject`] the resampling onto it, [`asc`], [`geotiff`] and `netcdf`
//! the file formats, [`load`] the choice between them for a scenario.
//!
//! Units: positions in field units (metres for real terrain); field values
//! in the field's own unit (depth or height, metres for real terrain).

pub mod asc;
mod bounds;
pub mod georef;
pub mod geotiff;
mod grid;
mod load;
#[cfg(feature = "netcdf")]
pub mod netcdf;
mod plane;
mod reproject;
mod series;

pub use bounds::Bounds;
pub use georef::{Crs, GridGeoref};
pub use grid::{AscGrid, GridError, MAX_CELLS};
pub use load::load_terrain;
pub use plane::{TangentPlane, MAX_GEOGRAPHIC_SPAN_DEG};
pub use series::FieldSeries;

use std::sync::Arc;

use fleet_common::geom::{v2, Vec2};
use fleet_common::rng::Rng;

/// Domain of `hills` and `rugged`: x in [-6000, 8000], y in [-6000, 6000].
pub const HILLS_BOUNDS: Bounds =
    Bounds::new(Vec2::new(-6000.0, -6000.0), Vec2::new(8000.0, 6000.0));

/// Amplitude (height units) and spread σ (field units) of the two hills.
const HILL_A: (f64, f64) = (5750.0, 1650.0);
const HILL_B: (f64, f64) = (1800.0, 1270.0);
/// Centre of the second hill.
const HILL_B_CENTRE: Vec2 = Vec2::new(2550.0, 0.0);

/// The `hills` field of docs/method.md §9, exactly:
///
/// `f(p) = 5750 exp(-|p|²/(2·1650²)) + 1800 exp(-|p - (2550, 0)|²/(2·1270²))`
///
/// Peak about 6034; its level 4000 is one closed contour about 10 360 long.
/// Defined on the whole plane; [`Terrain::value`] restricts it to [`HILLS_BOUNDS`].
pub fn hills(p: Vec2) -> f64 {
    let q = p - HILL_B_CENTRE;
    HILL_A.0 * (-p.norm_squared() / (2.0 * HILL_A.1 * HILL_A.1)).exp()
        + HILL_B.0 * (-q.norm_squared() / (2.0 * HILL_B.1 * HILL_B.1)).exp()
}

/// Analytic gradient `∇f(p)` of [`hills`] (height units per field unit):
/// each term `A exp(-|p-c|²/(2σ²))` contributes `-(p-c)/σ² · A exp(…)`.
pub fn hills_gradient(p: Vec2) -> Vec2 {
    let q = p - HILL_B_CENTRE;
    let sa = HILL_A.1 * HILL_A.1;
    let sb = HILL_B.1 * HILL_B.1;
    let ea = HILL_A.0 * (-p.norm_squared() / (2.0 * sa)).exp();
    let eb = HILL_B.0 * (-q.norm_squared() / (2.0 * sb)).exp();
    -p * (ea / sa) - q * (eb / sb)
}

/// Side of the perturbation lattice of [`Rugged`] (10 × 10 values).
pub const RUGGED_LATTICE: usize = 10;
/// RNG stream of the rugged perturbation ("rugged" in ASCII).
pub const RUGGED_STREAM: u64 = 0x7275_6767_6564;
/// Default seed of the rugged perturbation.
pub const RUGGED_SEED: u64 = 1;
/// Default amplitude: the paper's uniform noise in [-60, 60] (docs/method.md §9).
pub const RUGGED_AMPLITUDE: f64 = 60.0;
/// Default lattice spacing (field units): about the distance a vehicle covers
/// in one control tick at the paper's tangential speed, so consecutive
/// readings are nearly independent, like the paper's "uniform noise".
pub const RUGGED_CELL: f64 = 5.0;

/// The paper's rugged terrain (docs/method.md §9, Fig 5b): [`hills`] plus a
/// fixed seeded perturbation.
///
/// The perturbation is a 10 × 10 lattice of values drawn uniformly from
/// `[-amplitude, amplitude]` with `Rng::new(seed, RUGGED_STREAM)` in
/// row-major order (row 0 = lowest y, column 0 = lowest x), tiled
/// periodically over the plane with lattice spacing `cell` (field units) and
/// sampled bilinearly with wrap-around, so it is continuous everywhere and
/// bounded by `amplitude`. With the defaults (seed 1, amplitude 60, cell 5)
/// the spacing is about one control tick of travel at the paper's tangential
/// speed, so readings decorrelate tick to tick. Tracking metrics are measured
/// against the smooth `hills` isocline ([`Terrain::truth_value`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Rugged {
    seed: u64,
    amplitude: f64,
    cell: f64,
    /// Row-major, `RUGGED_LATTICE²` values (heap-allocated to keep [`Terrain`] small).
    lattice: Vec<f64>,
}

impl Rugged {
    /// The perturbed field for `seed`, `amplitude` (height units, ≥ 0) and
    /// lattice spacing `cell` (field units, > 0; a non-positive or non-finite
    /// `cell` is replaced by [`RUGGED_CELL`]).
    pub fn new(seed: u64, amplitude: f64, cell: f64) -> Self {
        let amplitude = amplitude.abs();
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            RUGGED_CELL
        };
        let mut rng = Rng::new(seed, RUGGED_STREAM);
        let lattice = (0..RUGGED_LATTICE * RUGGED_LATTICE)
            .map(|_| rng.range(-amplitude, amplitude))
            .collect();
        Rugged {
            seed,
            amplitude,
            cell,
            lattice,
        }
    }

    /// The seed the lattice was drawn with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Perturbation amplitude (height units).
    pub fn amplitude(&self) -> f64 {
        self.amplitude
    }

    /// Lattice spacing (field units).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The perturbation alone at `p`: bilinear on the periodic lattice, in
    /// `[-amplitude, amplitude]`.
    pub fn perturbation(&self, p: Vec2) -> f64 {
        let n = RUGGED_LATTICE as f64;
        let (i0, tx) = wrap_coord(p.x / self.cell, n);
        let (j0, ty) = wrap_coord(p.y / self.cell, n);
        let i1 = (i0 + 1) % RUGGED_LATTICE;
        let j1 = (j0 + 1) % RUGGED_LATTICE;
        let at = |i: usize, j: usize| self.lattice[j * RUGGED_LATTICE + i];
        let south = at(i0, j0) * (1.0 - tx) + at(i1, j0) * tx;
        let north = at(i0, j1) * (1.0 - tx) + at(i1, j1) * tx;
        south * (1.0 - ty) + north * ty
    }

    /// The rugged field `hills(p) + perturbation(p)` on the whole plane.
    pub fn value(&self, p: Vec2) -> f64 {
        hills(p) + self.perturbation(p)
    }
}

impl Default for Rugged {
    /// Seed 1, amplitude 60, cell 5 (see [`Rugged`]).
    fn default() -> Self {
        Rugged::new(RUGGED_SEED, RUGGED_AMPLITUDE, RUGGED_CELL)
    }
}

/// Lattice index in `0..n` and fractional part in [0, 1) of coordinate `u`
/// (in cells) on a lattice of period `n`.
fn wrap_coord(u: f64, n: f64) -> (usize, f64) {
    if !u.is_finite() {
        return (0, 0.0);
    }
    let w = u.rem_euclid(n); // [0, n]; can round up to n itself
    let i = w.floor();
    let t = w - i;
    ((i as usize) % RUGGED_LATTICE, t)
}

/// A terrain the world samples (docs/architecture.md "Terrain input").
#[derive(Debug, Clone)]
pub enum Terrain {
    /// The smooth analytic [`hills`] on [`HILLS_BOUNDS`].
    Hills,
    /// [`Rugged`] on [`HILLS_BOUNDS`].
    Rugged(Rugged),
    /// An ESRI ASCII grid, bilinear between cell centres; NODATA is land.
    Grid(Arc<AscGrid>),
    /// A grid that changes in time ([`FieldSeries`]); every method without
    /// a time sees its first frame, the `_at` methods the field at a time.
    Series(Arc<FieldSeries>),
    /// Another terrain in other units: `scale · f + offset` for the values
    /// and the truth (`terrain.scale`, `terrain.offset`; docs/method.md §12).
    Affine {
        inner: Arc<Terrain>,
        scale: f64,
        offset: f64,
    },
}

impl Terrain {
    /// Field value at `p` (field units in, height units out); `None` when `p`
    /// is outside [`Terrain::bounds`] or on land. For a grid, `None` also when
    /// a bilinear neighbour carrying weight is NODATA (see [`AscGrid::sample`]).
    pub fn value(&self, p: Vec2) -> Option<f64> {
        match self {
            Terrain::Hills => HILLS_BOUNDS.contains(p).then(|| hills(p)),
            Terrain::Rugged(r) => HILLS_BOUNDS.contains(p).then(|| r.value(p)),
            Terrain::Grid(g) => g.sample(p),
            Terrain::Series(s) => s.first().sample(p),
            Terrain::Affine {
                inner,
                scale,
                offset,
            } => inner.value(p).map(|f| scale * f + offset),
        }
    }

    /// Whether [`Terrain::value`] is defined at `p` (on the field, not on
    /// land), without computing an analytic field's value.
    pub fn in_water(&self, p: Vec2) -> bool {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => HILLS_BOUNDS.contains(p),
            Terrain::Grid(g) => g.sample(p).is_some(),
            Terrain::Series(s) => s.first().sample(p).is_some(),
            Terrain::Affine { inner, .. } => inner.in_water(p),
        }
    }

    /// `scale · self + offset`; the terrain itself when that is the identity.
    pub fn affine(self, scale: f64, offset: f64) -> Terrain {
        if scale == 1.0 && offset == 0.0 {
            self
        } else {
            Terrain::Affine {
                inner: Arc::new(self),
                scale,
                offset,
            }
        }
    }

    /// The region where the field is defined: [`HILLS_BOUNDS`], or the
    /// rectangle spanned by the grid's cell centres.
    pub fn bounds(&self) -> Bounds {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => HILLS_BOUNDS,
            Terrain::Grid(g) => g.bounds(),
            Terrain::Series(s) => s.first().bounds(),
            Terrain::Affine { inner, .. } => inner.bounds(),
        }
    }

    /// The field whose isocline is the truth for the metrics (docs/method.md
    /// §9-10): the smooth `hills` for both `Hills` and `Rugged`, the grid
    /// itself for `Grid`.
    pub fn truth_value(&self, p: Vec2) -> Option<f64> {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => Terrain::Hills.value(p),
            Terrain::Grid(g) => g.sample(p),
            Terrain::Series(s) => s.first().sample(p),
            Terrain::Affine {
                inner,
                scale,
                offset,
            } => inner.truth_value(p).map(|f| scale * f + offset),
        }
    }

    /// Marching-squares spacing (field units) for the true isocline
    /// (docs/method.md §10): 10 for hills and rugged (halving it changes
    /// distances to the level-4000 contour by under 0.1, i.e. under 0.1 % of
    /// r_P = 100; pinned by a test), the cell size for a grid (marching squares
    /// on the cell centres themselves).
    pub fn truth_spacing(&self) -> f64 {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => 10.0,
            Terrain::Grid(g) => g.cellsize,
            Terrain::Series(s) => s.first().cellsize,
            Terrain::Affine { inner, .. } => inner.truth_spacing(),
        }
    }

    /// For a grid that came in longitude and latitude, the tangent plane
    /// its metres are on.
    pub fn tangent_plane(&self) -> Option<TangentPlane> {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => None,
            Terrain::Grid(g) => g.plane,
            Terrain::Series(s) => s.first().plane,
            Terrain::Affine { inner, .. } => inner.tangent_plane(),
        }
    }

    /// For a grid read from a file, where the file put its cells (its
    /// shape, corner, cell sizes and CRS).
    pub fn source(&self) -> Option<GridGeoref> {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => None,
            Terrain::Grid(g) => g.source,
            Terrain::Series(s) => s.first().source,
            Terrain::Affine { inner, .. } => inner.source(),
        }
    }

    /// The cell size of a grid (field units); `None` for an analytic field.
    pub fn cellsize(&self) -> Option<f64> {
        match self {
            Terrain::Hills | Terrain::Rugged(_) => None,
            Terrain::Grid(g) => Some(g.cellsize),
            Terrain::Series(s) => Some(s.first().cellsize),
            Terrain::Affine { inner, .. } => inner.cellsize(),
        }
    }

    /// `"hills"`, `"rugged"`, or the grid's name (its file stem).
    pub fn name(&self) -> String {
        match self {
            Terrain::Hills => "hills".to_string(),
            Terrain::Rugged(_) => "rugged".to_string(),
            Terrain::Grid(g) => g.name.clone(),
            Terrain::Series(s) => s.first().name.clone(),
            Terrain::Affine { inner, .. } => inner.name(),
        }
    }

    /// The field at `p` at time `t`: [`Terrain::value`] for a field that
    /// does not change in time.
    pub fn value_at(&self, p: Vec2, t: f64) -> Option<f64> {
        match self {
            Terrain::Series(s) => s.value_at(p, t),
            Terrain::Affine {
                inner,
                scale,
                offset,
            } => inner.value_at(p, t).map(|f| scale * f + offset),
            _ => self.value(p),
        }
    }

    /// Whether the field is defined at `p` at time `t`.
    pub fn in_water_at(&self, p: Vec2, t: f64) -> bool {
        match self {
            Terrain::Series(s) => s.value_at(p, t).is_some(),
            Terrain::Affine { inner, .. } => inner.in_water_at(p, t),
            _ => self.in_water(p),
        }
    }

    /// The series of a field that changes in time.
    pub fn series(&self) -> Option<&FieldSeries> {
        match self {
            Terrain::Series(s) => Some(s),
            Terrain::Affine { inner, .. } => inner.series(),
            _ => None,
        }
    }

    /// A field that changes in time as the grid it is at time `t` (in the
    /// same units: `terrain.scale`, `offset` applied); `None` for any other.
    pub fn snapshot_at(&self, t: f64) -> Option<Terrain> {
        match self {
            Terrain::Series(s) => Some(Terrain::Grid(Arc::new(s.snapshot(t)))),
            Terrain::Affine {
                inner,
                scale,
                offset,
            } => inner.snapshot_at(t).map(|g| g.affine(*scale, *offset)),
            _ => None,
        }
    }
}

/// The peak of [`hills`] and its position, found by fixed-step gradient
/// ascent from the origin (used by tests and scenario sanity checks).
pub fn hills_peak() -> (Vec2, f64) {
    let mut p = v2(0.0, 0.0);
    // Fixed-step ascent: the Hessian at the peak is about 5750/1650² ≈ 2e-3.
    for _ in 0..10_000 {
        p += hills_gradient(p) * 300.0;
    }
    (p, hills(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hills_peak_is_about_6034() {
        let (p, f) = hills_peak();
        assert!(
            hills_gradient(p).norm() < 1e-9,
            "not a stationary point: {p:?}"
        );
        assert!((f - 6034.0).abs() < 1.0, "peak {f} at {p:?}");
        // A coarse scan finds nothing higher.
        let mut best = f64::MIN;
        for i in -100..=100 {
            for j in -20..=20 {
                best = best.max(hills(v2(i as f64 * 40.0, j as f64 * 40.0)));
            }
        }
        assert!(best <= f + 1e-9);
    }

    #[test]
    fn hills_gradient_matches_finite_differences() {
        let mut rng = Rng::new(7, 1);
        let h = 1e-3;
        for _ in 0..500 {
            let p = v2(rng.range(-6000.0, 8000.0), rng.range(-6000.0, 6000.0));
            let g = hills_gradient(p);
            let gx = (hills(p + v2(h, 0.0)) - hills(p - v2(h, 0.0))) / (2.0 * h);
            let gy = (hills(p + v2(0.0, h)) - hills(p - v2(0.0, h))) / (2.0 * h);
            let err = (g - v2(gx, gy)).norm();
            assert!(
                err < 1e-6 * (1.0 + g.norm()),
                "at {p:?}: {g:?} vs ({gx}, {gy})"
            );
        }
    }

    #[test]
    fn bounds_helpers() {
        assert!(HILLS_BOUNDS.contains(v2(-6000.0, 6000.0)));
        assert!(!HILLS_BOUNDS.contains(v2(8000.1, 0.0)));
        assert_eq!(HILLS_BOUNDS.width(), 14000.0);
        assert_eq!(HILLS_BOUNDS.height(), 12000.0);
        assert_eq!(HILLS_BOUNDS.center(), v2(1000.0, 0.0));
    }

    #[test]
    fn rugged_is_continuous_across_tile_seams() {
        let r = Rugged::default();
        let period = RUGGED_LATTICE as f64 * r.cell();
        let eps = 1e-9;
        // Lipschitz bound of the bilinear perturbation: 2·amplitude per cell
        // along each axis.
        let lip = 2.0 * 2.0 * r.amplitude() / r.cell();
        for k in -3..=3 {
            let seam = k as f64 * period;
            for m in 0..50 {
                let t = m as f64 * 1.37 - 30.0;
                for (a, b) in [
                    (v2(seam - eps, t), v2(seam + eps, t)),
                    (v2(t, seam - eps), v2(t, seam + eps)),
                ] {
                    let d = (r.perturbation(a) - r.perturbation(b)).abs();
                    assert!(d <= lip * 2.0 * eps + 1e-9, "jump {d} at seam {seam}");
                }
            }
        }
        // Periodic: one period away gives the same perturbation.
        let p = v2(12.3, -45.6);
        let d = r.perturbation(p) - r.perturbation(p + v2(period, -2.0 * period));
        assert!(d.abs() < 1e-9);
        // Lattice nodes hit the drawn values exactly.
        assert_eq!(r.perturbation(v2(0.0, 0.0)), r.lattice[0]);
        assert_eq!(
            r.perturbation(v2(3.0 * r.cell(), 2.0 * r.cell())),
            r.lattice[23]
        );
    }

    #[test]
    fn rugged_stays_within_hills_plus_minus_amplitude() {
        let r = Rugged::default();
        let mut rng = Rng::new(3, 3);
        let mut spread: f64 = 0.0;
        for _ in 0..20_000 {
            let p = v2(rng.range(-6000.0, 8000.0), rng.range(-6000.0, 6000.0));
            let d = r.value(p) - hills(p);
            assert!(d.abs() <= 60.0, "{d} at {p:?}");
            spread = spread.max(d.abs());
        }
        assert!(spread > 30.0, "perturbation suspiciously small: {spread}");
    }

    #[test]
    fn rugged_is_deterministic_per_seed() {
        let a = Rugged::new(1, 60.0, 5.0);
        let b = Rugged::new(1, 60.0, 5.0);
        let c = Rugged::new(2, 60.0, 5.0);
        assert_eq!(a, b);
        assert_eq!(a, Rugged::default());
        let p = v2(101.7, -3.2);
        assert_eq!(a.value(p), b.value(p));
        assert_ne!(a.value(p), c.value(p));
        assert_ne!(a.lattice, c.lattice);
    }

    #[test]
    fn terrain_variants() {
        let p = v2(-2300.0, -1100.0);
        assert_eq!(Terrain::Hills.value(p), Some(hills(p)));
        assert_eq!(Terrain::Hills.value(v2(9000.0, 0.0)), None);
        let rugged = Terrain::Rugged(Rugged::default());
        assert_ne!(rugged.value(p), Some(hills(p)));
        assert_eq!(rugged.truth_value(p), Some(hills(p)));
        assert_eq!(rugged.bounds(), HILLS_BOUNDS);
        assert_eq!(rugged.truth_spacing(), 10.0);
        assert_eq!(Terrain::Hills.name(), "hills");
        let depth = Terrain::Hills.affine(-2.0, 10.0);
        assert_eq!(depth.value(p), Some(-2.0 * hills(p) + 10.0));
        assert_eq!(depth.truth_value(p), Some(-2.0 * hills(p) + 10.0));
        assert_eq!(depth.value(v2(9000.0, 0.0)), None);
        assert_eq!(depth.name(), "hills");
        assert_eq!(depth.truth_spacing(), 10.0);
        assert!(matches!(Terrain::Hills.affine(1.0, 0.0), Terrain::Hills));
        assert_eq!(rugged.name(), "rugged");
    }
}
