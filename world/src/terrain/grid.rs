//! The grid every terrain file becomes: cells of one size, row 0 at the
//! south, NODATA for land, sampled bilinearly between cell centres.

use super::bounds::Bounds;
use super::georef::GridGeoref;
use super::plane::TangentPlane;
use fleet_common::geom::{v2, Vec2};

/// Largest accepted `ncols · nrows` (10⁸ cells, 800 MB of `f64`).
pub const MAX_CELLS: usize = 100_000_000;

/// Why an ESRI ASCII grid could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// A line that is neither a header line nor numbers (non-numeric or
    /// non-finite value, unknown header key, not UTF-8, empty file).
    #[error("line {line}: {reason}")]
    Parse { line: usize, reason: String },
    /// A required header key is absent.
    #[error("missing header key `{key}`")]
    MissingKey { key: &'static str },
    /// A header key with an unusable value (non-numeric, zero or negative
    /// size, given twice, grid too large).
    #[error("header key `{key}` on line {line}: {reason}")]
    BadHeader {
        key: String,
        line: usize,
        reason: String,
    },
    /// The data section does not hold exactly `nrows · ncols` values.
    #[error("expected {expected} values ({nrows} rows × {ncols} columns), found {found}")]
    WrongCount {
        expected: usize,
        found: usize,
        nrows: usize,
        ncols: usize,
    },
    /// The file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io { path: String, reason: String },
    /// A GeoTIFF that could not be used (not a TIFF, truncated, several
    /// bands, an unsupported sample format, no georeference, too large...),
    /// see [`super::geotiff`].
    #[error("GeoTIFF {path}: {reason}")]
    GeoTiff { path: String, reason: String },
    /// A NetCDF file that could not be used (not NetCDF, no coordinate
    /// variable, dimensions out of order, no such variable, several
    /// candidates...), see `super::netcdf`.
    #[error("NetCDF {path}: {reason}")]
    NetCdf { path: String, reason: String },
    /// A grid in longitude and latitude (an `.asc` with a geographic `.prj`)
    /// that could not be projected, or a `.prj` that could not be used.
    #[error("{path}: {reason}")]
    Geographic { path: String, reason: String },
}

/// A parsed grid, sampled bilinearly between cell centres.
#[derive(Debug, Clone, PartialEq)]
pub struct AscGrid {
    /// Number of columns (west to east).
    pub ncols: usize,
    /// Number of rows (south to north).
    pub nrows: usize,
    /// Cell size (field units).
    pub cellsize: f64,
    /// x of the centre of the south-west cell (field units).
    pub x0: f64,
    /// y of the centre of the south-west cell (field units).
    pub y0: f64,
    /// The NODATA marker (land), if the header gave one.
    pub nodata: Option<f64>,
    /// Row-major, row 0 = south.
    values: Vec<f64>,
    /// Display name (the file stem for [`AscGrid::load`]).
    pub name: String,
    /// For a grid that came in longitude and latitude: the tangent plane
    /// it was projected onto (docs/terrain.md, "Geographic grids").
    pub plane: Option<TangentPlane>,
    /// Where the file put its cells (its shape, corner, cell sizes and
    /// CRS, in the file's own units), for writing products on the same
    /// cells; `None` for a grid made in memory.
    pub source: Option<GridGeoref>,
}
/// Tolerance (in cells) within which a position snaps onto a cell centre.
const SNAP: f64 = 1e-9;

impl AscGrid {
    /// A grid from its parts, `values` row-major with row 0 = south (for
    /// readers of other formats). The caller guarantees
    /// `values.len() == ncols · nrows`, both at least 1, a finite positive
    /// `cellsize` and finite values.
    pub(crate) fn from_parts(
        ncols: usize,
        nrows: usize,
        cellsize: f64,
        (x0, y0): (f64, f64),
        nodata: Option<f64>,
        values: Vec<f64>,
        name: &str,
    ) -> Self {
        debug_assert_eq!(values.len(), ncols * nrows);
        AscGrid {
            ncols,
            nrows,
            cellsize,
            x0,
            y0,
            nodata,
            values,
            name: name.to_string(),
            plane: None,
            source: None,
        }
    }

    /// Value of cell (`col`, `row_from_south`); `None` for NODATA or out of range.
    pub fn get(&self, col: usize, row_from_south: usize) -> Option<f64> {
        if col >= self.ncols || row_from_south >= self.nrows {
            return None;
        }
        let v = *self.values.get(row_from_south * self.ncols + col)?;
        (Some(v) != self.nodata).then_some(v)
    }

    /// Centre of cell (`col`, `row_from_south`) in field units.
    pub fn cell_center(&self, col: usize, row_from_south: usize) -> Vec2 {
        v2(
            self.x0 + col as f64 * self.cellsize,
            self.y0 + row_from_south as f64 * self.cellsize,
        )
    }

    /// Bilinear interpolation between the four surrounding cell centres.
    ///
    /// `None` outside [`AscGrid::bounds`], or when a neighbour that carries
    /// weight is NODATA (inside a cell all four carry weight; on the segment
    /// between two centres only those two; at a centre only that cell).
    /// Positions within 10⁻⁹ cell of a centre line snap onto it, so sampling
    /// at `cell_center` returns the cell's value exactly.
    pub fn sample(&self, p: Vec2) -> Option<f64> {
        let (i0, i1, tx) = axis((p.x - self.x0) / self.cellsize, self.ncols)?;
        let (j0, j1, ty) = axis((p.y - self.y0) / self.cellsize, self.nrows)?;
        let mut sum = 0.0;
        for (i, j, w) in [
            (i0, j0, (1.0 - tx) * (1.0 - ty)),
            (i1, j0, tx * (1.0 - ty)),
            (i0, j1, (1.0 - tx) * ty),
            (i1, j1, tx * ty),
        ] {
            if w > 0.0 {
                sum += w * self.get(i, j)?;
            }
        }
        Some(sum)
    }

    /// The rectangle spanned by the cell centres (field units).
    pub fn bounds(&self) -> Bounds {
        Bounds::new(
            v2(self.x0, self.y0),
            self.cell_center(self.ncols.saturating_sub(1), self.nrows.saturating_sub(1)),
        )
    }

    /// Smallest and largest value over the cells that are not NODATA;
    /// `None` when every cell is NODATA.
    pub fn min_max(&self) -> Option<(f64, f64)> {
        self.values
            .iter()
            .filter(|&&v| Some(v) != self.nodata)
            .fold(None, |acc, &v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })
    }

    /// Replaces the values (the same count, row-major, row 0 = south).
    pub(crate) fn set_values(&mut self, values: Vec<f64>) {
        debug_assert_eq!(values.len(), self.values.len());
        self.values = values;
    }

    /// All values, row-major with row 0 = south (NODATA cells hold the marker).
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// Cell indices `(i0, i1)` and weight of `i1` for a coordinate `u` in cells
/// from the first centre along an axis of `n` centres; `None` outside.
fn axis(u: f64, n: usize) -> Option<(usize, usize, f64)> {
    if !u.is_finite() || n == 0 {
        return None;
    }
    let r = u.round();
    let u = if (u - r).abs() < SNAP { r } else { u };
    if u < 0.0 || u > (n - 1) as f64 {
        return None;
    }
    let i0 = (u.floor() as usize).min(n.saturating_sub(2));
    let i1 = (i0 + 1).min(n - 1);
    Some((i0, i1, u - i0 as f64))
}
