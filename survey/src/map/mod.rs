//! Maps of the seabed reconstructed from scattered readings.
//!
//! [`reconstruct`] triangulates the readings (Delaunay, by `spade`) and
//! evaluates a natural-neighbour interpolant at every cell centre of a
//! [`GridSpec`]:
//!
//! - [`Method::NaturalNeighbour`] is Sibson's interpolant
//!   `f(p) = Σᵢ wᵢ(p)·fᵢ`, with `wᵢ(p)` the natural-neighbour (Sibson)
//!   coordinates of `p`: inserting `p` would give it a Voronoi cell carved
//!   out of its neighbours' cells, and `wᵢ` is the part taken from reading
//!   `i`'s cell divided by the new cell's area. It is continuous,
//!   interpolates the readings and reproduces linear fields exactly
//!   (`Σ wᵢ = 1`, `Σ wᵢ·xᵢ = p`).
//! - [`Method::SibsonC1`] blends in each reading's gradient `gᵢ`: with
//!   `ζᵢ(p) = fᵢ + gᵢ·(p − xᵢ)`, `rᵢ = |p − xᵢ|` and `uᵢ = wᵢ / rᵢ^{2k}`,
//!   `f(p) = (α·Z₀ + β·ξ) / (α + β)` where `Z₀ = Σ wᵢfᵢ`,
//!   `ξ = Σ uᵢζᵢ / Σ uᵢ`, `α = Σ uᵢrᵢ² / Σ uᵢ`, `β = Σ wᵢrᵢ²` and `k` is the
//!   *flatness*; `k = 0.5` is Sibson's original C¹ interpolant
//!   (`uᵢ = wᵢ/rᵢ`).
//!
//!   With exact gradients it reproduces every *spherical quadratic*
//!   `q(p) = a + b·p + c·|p|²` (planes and paraboloids of revolution), and
//!   for any flatness, not just 0.5: then `ζᵢ(p) = q(p) − c·rᵢ²`, so
//!   `ξ = q(p) − c·α`, while the natural-neighbour coordinates' linear
//!   precision (`Σ wᵢxᵢ = p`) gives `Σ wᵢ|xᵢ|² = |p|² + Σ wᵢrᵢ²`, so
//!   `Z₀ = q(p) + c·β`; the blend `(α(q + cβ) + β(q − cα))/(α + β)` is
//!   `q(p)`. Other quadratics (a saddle, say) are only approximated.
//!
//! Cells outside the convex hull of the readings stay `None`: nothing is
//! extrapolated. Readings whose position or value is not finite are skipped;
//! readings within [`MERGE_RADIUS`] of one another (a vehicle holding
//! station reports the same position thousands of times) become one vertex
//! carrying their mean value and mean gradient ([`MapOptions`] can widen
//! that radius to thin readings that are much denser than the grid).

mod build;
mod merge;
mod query;
#[cfg(test)]
mod tests;

use crate::grid::{Grid, GridError, GridSpec};
use spade::{DelaunayTriangulation, Triangulation};
use thiserror::Error;

/// Readings closer than this (metres, Euclidean) to an earlier reading's
/// position are merged into that reading's vertex (the default of
/// [`MapOptions::merge_radius`]).
pub const MERGE_RADIUS: f64 = 1e-9;

/// One reading of the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// East coordinate (m).
    pub x: f64,
    /// North coordinate (m).
    pub y: f64,
    /// The field's value there (field units, e.g. metres of height).
    pub value: f64,
    /// The field's gradient `[∂f/∂x, ∂f/∂y]` there (field units per metre),
    /// if the vehicle measured it. A non-finite gradient counts as absent.
    pub gradient: Option<[f64; 2]>,
}

impl Reading {
    /// A reading without a gradient.
    pub fn new(x: f64, y: f64, value: f64) -> Reading {
        Reading {
            x,
            y,
            value,
            gradient: None,
        }
    }

    /// A reading with a measured gradient.
    pub fn with_gradient(x: f64, y: f64, value: f64, gradient: [f64; 2]) -> Reading {
        Reading {
            x,
            y,
            value,
            gradient: Some(gradient),
        }
    }
}

/// The interpolant a map is built with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Sibson's natural-neighbour interpolation (C⁰ at the readings, exact
    /// for linear fields). Gradients are ignored.
    NaturalNeighbour,
    /// Sibson's C¹ natural-neighbour interpolation using each reading's
    /// gradient; vertices without one get a gradient estimated from the
    /// triangulation (spade's estimate: the normalised sum of the normals
    /// of the triangles around the vertex, which weights them by area; exact
    /// for planes). `flatness` (≥ 0, finite) is the exponent `k` of the
    /// module docs: `0.5` gives Sibson's original interpolant; larger values
    /// follow the gradients more closely near the readings. With exact
    /// gradients every flatness reproduces paraboloids of revolution.
    SibsonC1 {
        /// Exponent `k` of the distance weighting, `wᵢ / rᵢ^{2k}`.
        flatness: f64,
    },
}

/// A reconstructed map and what went into it.
#[derive(Debug, Clone, PartialEq)]
pub struct MapOutcome {
    /// The map: interpolated values at the cell centres inside the convex
    /// hull of the readings, `None` outside it.
    pub grid: Grid,
    /// Vertices of the triangulation (distinct reading positions).
    pub vertices: usize,
    /// Readings skipped because their position or value was not finite, or
    /// a coordinate was beyond what the triangulation can represent
    /// (|x| or |y| above 2²⁰¹ ≈ 3·10⁶⁰ m).
    pub skipped: usize,
    /// Readings merged into an earlier reading's vertex (within the merge
    /// radius, [`MERGE_RADIUS`] by default).
    pub merged: usize,
    /// Vertices whose gradient was estimated from the triangulation because
    /// none of their readings had one ([`Method::SibsonC1`] only; 0 for
    /// [`Method::NaturalNeighbour`]).
    pub estimated_gradients: usize,
    /// Cells inside the hull whose interpolated value came out non-finite
    /// (numerically degenerate neighbourhoods); they are left `None`.
    pub non_finite_cells: usize,
}

/// Why a map could not be reconstructed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    /// The grid spec is unusable.
    #[error("bad grid: {0}")]
    Grid(#[from] GridError),
    /// No usable reading.
    #[error(
        "no usable reading ({skipped} skipped for non-finite positions or values): \
         give at least three readings with finite x, y and value"
    )]
    NoReadings {
        /// Readings skipped.
        skipped: usize,
    },
    /// The distinct reading positions do not span an area.
    #[error(
        "the {vertices} distinct reading positions are all on one line (or fewer than three): \
         a map needs readings that span an area"
    )]
    Degenerate {
        /// Distinct positions.
        vertices: usize,
    },
    /// The flatness of [`Method::SibsonC1`] is negative or not finite.
    #[error("flatness {0} must be a finite number ≥ 0 (0.5 is Sibson's original C1 interpolant)")]
    BadFlatness(f64),
    /// The merge radius of [`MapOptions`] is not a positive finite number.
    #[error("merge radius {0} m must be a finite number > 0 (the default is 1e-9 m)")]
    BadMergeRadius(f64),
    /// The triangulation rejected a vertex (should not happen: positions are
    /// validated first).
    #[error("the triangulation rejected a reading: {0}")]
    Triangulation(String),
}

/// A vertex of the triangulation: a distinct reading position with the mean
/// value and mean gradient of the readings merged into it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Vertex {
    pub(crate) position: spade::Point2<f64>,
    pub(crate) value: f64,
    pub(crate) gradient: Option<[f64; 2]>,
}

impl spade::HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.position
    }
}

/// The triangulation type used for maps.
pub(crate) type Tin = DelaunayTriangulation<Vertex, (), (), (), query::ThreadLocalHint>;

/// Tuning of [`reconstruct_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapOptions {
    /// Readings within this distance (m) of an earlier reading that started
    /// a vertex are merged into that vertex. The default,
    /// [`MERGE_RADIUS`] = 10⁻⁹ m, merges only readings at the same position.
    ///
    /// A larger radius (say a quarter of a cell) thins readings that are far
    /// denser along a track than the grid can show: a point's natural
    /// neighbours along a track number about `2·√(h·D)/s` for a track `h`
    /// metres away, tracks `D` apart and readings `s` apart along them, so
    /// with 0.15 m spacing and tracks hundreds of metres apart each cell
    /// costs thousands of neighbours. Merged vertices sit at the mean
    /// position with the mean value, which keeps natural-neighbour maps of
    /// linear fields exact.
    pub merge_radius: f64,
}

impl Default for MapOptions {
    fn default() -> Self {
        MapOptions {
            merge_radius: MERGE_RADIUS,
        }
    }
}

/// Reconstructs the field on `spec`'s cell centres from scattered readings,
/// merging only readings at the same position ([`MERGE_RADIUS`]); see
/// [`reconstruct_with`] for the steps and errors.
pub fn reconstruct(
    readings: &[Reading],
    spec: &GridSpec,
    method: Method,
) -> Result<MapOutcome, MapError> {
    reconstruct_with(readings, spec, method, &MapOptions::default())
}

/// Reconstructs the field on `spec`'s cell centres from scattered readings.
///
/// Steps: skip readings with a non-finite (or unrepresentable) position or
/// value (counted in [`MapOutcome::skipped`]); merge readings within
/// `options.merge_radius` of an earlier one into its vertex, averaging
/// positions, values and gradients ([`MapOutcome::merged`]); triangulate
/// (Delaunay, inserting along a Hilbert curve); for [`Method::SibsonC1`]
/// estimate the missing gradients; then evaluate the interpolant at every
/// cell centre in two threads, row by row in a serpentine order so that
/// each point location starts next to the last one. Cells outside the
/// convex hull are `None`.
///
/// Errors: a bad grid spec, a bad flatness or merge radius, no usable
/// reading, or positions that do not span an area.
pub fn reconstruct_with(
    readings: &[Reading],
    spec: &GridSpec,
    method: Method,
    options: &MapOptions,
) -> Result<MapOutcome, MapError> {
    spec.validate()?;
    let p = prepare(readings, method, options)?;
    let (values, non_finite_cells) = query::evaluate(&p.tin, &p.gradients, spec, method);
    Ok(MapOutcome {
        grid: Grid::from_parts(*spec, values),
        vertices: p.tin.num_vertices(),
        skipped: p.skipped,
        merged: p.merged,
        estimated_gradients: p.estimated_gradients,
        non_finite_cells,
    })
}

/// The interpolant of [`reconstruct_with`] at arbitrary `points` (metres),
/// for an output grid that is not regular in metres (a grid in longitude
/// and latitude, its cells' centres put on a tangent plane): one value per
/// point, `None` outside the hull, and how many came out non-finite.
pub fn reconstruct_points(
    readings: &[Reading],
    points: &[[f64; 2]],
    method: Method,
    options: &MapOptions,
) -> Result<(Vec<Option<f64>>, usize), MapError> {
    Ok(interpolant(readings, method, options)?.at(points))
}

/// The interpolant of the readings, triangulated once, to evaluate at as
/// many sets of points as wanted ([`Interpolant::at`]).
pub fn interpolant(
    readings: &[Reading],
    method: Method,
    options: &MapOptions,
) -> Result<Interpolant, MapError> {
    Ok(Interpolant {
        prepared: prepare(readings, method, options)?,
        method,
    })
}

/// The readings' interpolant ([`interpolant`]).
pub struct Interpolant {
    prepared: Prepared,
    method: Method,
}

impl std::fmt::Debug for Interpolant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Interpolant")
            .field("vertices", &self.prepared.tin.num_vertices())
            .field("method", &self.method)
            .finish()
    }
}

impl Interpolant {
    /// The interpolant at `points` (metres; in an order that keeps
    /// neighbours together), `None` outside the hull, and how many came
    /// out non-finite.
    pub fn at(&self, points: &[[f64; 2]]) -> (Vec<Option<f64>>, usize) {
        let p = &self.prepared;
        query::evaluate_points(&p.tin, &p.gradients, points, self.method)
    }
}

/// The triangulation of the readings, ready to interpolate.
struct Prepared {
    tin: Tin,
    gradients: Vec<[f64; 2]>,
    skipped: usize,
    merged: usize,
    estimated_gradients: usize,
}

/// Checks the method and the options, merges and triangulates the
/// readings, and (Sibson C¹) estimates the gradients they lack.
fn prepare(
    readings: &[Reading],
    method: Method,
    options: &MapOptions,
) -> Result<Prepared, MapError> {
    if let Method::SibsonC1 { flatness } = method {
        if !(flatness.is_finite() && flatness >= 0.0) {
            return Err(MapError::BadFlatness(flatness));
        }
    }
    let radius = options.merge_radius;
    if !(radius.is_finite() && radius > 0.0) {
        return Err(MapError::BadMergeRadius(radius));
    }
    let merged = merge::merge_readings(readings, radius);
    if merged.vertices.is_empty() {
        return Err(MapError::NoReadings {
            skipped: merged.skipped,
        });
    }
    let tin = build::triangulate(merged.vertices)?;
    if tin.num_inner_faces() == 0 {
        return Err(MapError::Degenerate {
            vertices: tin.num_vertices(),
        });
    }
    let (gradients, estimated_gradients) = match method {
        Method::NaturalNeighbour => (Vec::new(), 0),
        Method::SibsonC1 { .. } => query::vertex_gradients(&tin),
    };
    Ok(Prepared {
        tin,
        gradients,
        skipped: merged.skipped,
        merged: merged.merged,
        estimated_gradients,
    })
}
