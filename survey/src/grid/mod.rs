//! Regular grids of cell-centred values.
//!
//! A [`GridSpec`] describes `ncols × nrows` square-ish cells of `dx × dy`
//! metres whose lower-left (south-west) corner is `(x0, y0)`. Cell
//! `(col, row)` has its centre at
//!
//! ```text
//! x = x0 + (col + 0.5)·dx,    y = y0 + (row + 0.5)·dy
//! ```
//!
//! so **row 0 is the southern edge** of the grid and rows grow northwards
//! (the opposite of an ESRI ASCII file, whose first row is the northern one).
//! A [`Grid`] stores one optional value (field units) per cell, row-major
//! with row 0 first; `None` is NODATA.

use thiserror::Error;

#[cfg(test)]
mod tests;

/// The most cells a grid may have (10⁸, 1.6 GB of values): larger specs are
/// rejected rather than allocated.
pub const MAX_CELLS: usize = 100_000_000;

/// Why a grid specification or a grid's data was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GridError {
    /// Zero columns or rows.
    #[error("the grid has {ncols} × {nrows} cells: give it at least one column and one row")]
    Empty {
        /// Columns given.
        ncols: usize,
        /// Rows given.
        nrows: usize,
    },
    /// More cells than [`MAX_CELLS`].
    #[error(
        "the grid has {ncols} × {nrows} cells, more than the {max} allowed: use coarser cells"
    )]
    TooLarge {
        /// Columns given.
        ncols: usize,
        /// Rows given.
        nrows: usize,
        /// The limit, [`MAX_CELLS`].
        max: usize,
    },
    /// A non-finite origin or a cell size that is not a positive finite number.
    #[error(
        "the grid's origin ({x0}, {y0}) and cell size {dx} × {dy} m must be finite, \
         with dx > 0 and dy > 0"
    )]
    BadGeometry {
        /// Origin x given (m).
        x0: f64,
        /// Origin y given (m).
        y0: f64,
        /// Cell width given (m).
        dx: f64,
        /// Cell height given (m).
        dy: f64,
    },
    /// The values do not match the spec's cell count.
    #[error("the grid has {expected} cells but {got} values were given: give one value per cell, row 0 (south) first")]
    WrongLength {
        /// `ncols · nrows`.
        expected: usize,
        /// Values given.
        got: usize,
    },
}

/// The geometry of a regular grid: `ncols × nrows` cells of `dx × dy` m,
/// south-west corner at `(x0, y0)` m, row 0 at the southern edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    /// Number of columns (west to east).
    pub ncols: usize,
    /// Number of rows (south to north).
    pub nrows: usize,
    /// x of the grid's western edge (m).
    pub x0: f64,
    /// y of the grid's southern edge (m).
    pub y0: f64,
    /// Cell width (m, > 0).
    pub dx: f64,
    /// Cell height (m, > 0).
    pub dy: f64,
}

impl GridSpec {
    /// Checks that the spec describes a usable grid: at least one cell, at
    /// most [`MAX_CELLS`], finite origin, positive finite cell sizes, and
    /// finite coordinates for every cell centre.
    pub fn validate(&self) -> Result<(), GridError> {
        let (ncols, nrows) = (self.ncols, self.nrows);
        if ncols == 0 || nrows == 0 {
            return Err(GridError::Empty { ncols, nrows });
        }
        if ncols.checked_mul(nrows).is_none_or(|n| n > MAX_CELLS) {
            return Err(GridError::TooLarge {
                ncols,
                nrows,
                max: MAX_CELLS,
            });
        }
        let far = self.centre(ncols - 1, nrows - 1);
        let finite = [self.x0, self.y0, self.dx, self.dy, far[0], far[1]]
            .iter()
            .all(|v| v.is_finite());
        if !finite || self.dx <= 0.0 || self.dy <= 0.0 {
            return Err(GridError::BadGeometry {
                x0: self.x0,
                y0: self.y0,
                dx: self.dx,
                dy: self.dy,
            });
        }
        Ok(())
    }

    /// Number of cells, `ncols · nrows` (saturating).
    pub fn len(&self) -> usize {
        self.ncols.saturating_mul(self.nrows)
    }

    /// True when the spec has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre of cell `(col, row)` in metres:
    /// `[x0 + (col + 0.5)·dx, y0 + (row + 0.5)·dy]`. Defined for any indices,
    /// also past the grid's edge.
    pub fn centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.x0 + (col as f64 + 0.5) * self.dx,
            self.y0 + (row as f64 + 0.5) * self.dy,
        ]
    }

    /// The cell containing `(x, y)` m: `col = ⌊(x − x0)/dx⌋`,
    /// `row = ⌊(y − y0)/dy⌋`, or `None` outside the grid (or for NaN).
    /// A point on a shared cell edge belongs to the cell east / north of it;
    /// the grid's own east and north edges are outside.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fc = ((x - self.x0) / self.dx).floor();
        let fr = ((y - self.y0) / self.dy).floor();
        let inside = fc >= 0.0 && fr >= 0.0 && fc < self.ncols as f64 && fr < self.nrows as f64;
        inside.then_some((fc as usize, fr as usize))
    }

    /// Row-major index of cell `(col, row)`: `row · ncols + col`.
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.ncols + col
    }
}

/// Values on a [`GridSpec`]: one `Option<f64>` per cell (field units),
/// row-major with row 0 (south) first; `None` is NODATA.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    spec: GridSpec,
    values: Vec<Option<f64>>,
}

impl Grid {
    /// A grid from its values (row-major, row 0 first). Non-finite values
    /// are stored as `None`.
    pub fn new(spec: GridSpec, mut values: Vec<Option<f64>>) -> Result<Grid, GridError> {
        spec.validate()?;
        if values.len() != spec.len() {
            return Err(GridError::WrongLength {
                expected: spec.len(),
                got: values.len(),
            });
        }
        for v in &mut values {
            *v = v.filter(|x| x.is_finite());
        }
        Ok(Grid { spec, values })
    }

    /// A grid with every cell NODATA.
    pub fn empty(spec: GridSpec) -> Result<Grid, GridError> {
        spec.validate()?;
        Ok(Grid {
            spec,
            values: vec![None; spec.len()],
        })
    }

    /// A grid sampling `f(x, y)` at every cell centre; a non-finite result
    /// becomes `None` (so an analytic field can mark NODATA with NaN).
    pub fn from_fn(spec: GridSpec, f: impl Fn(f64, f64) -> f64) -> Result<Grid, GridError> {
        spec.validate()?;
        let mut values = Vec::with_capacity(spec.len());
        for row in 0..spec.nrows {
            for col in 0..spec.ncols {
                let [x, y] = spec.centre(col, row);
                values.push(Some(f(x, y)).filter(|v| v.is_finite()));
            }
        }
        Ok(Grid { spec, values })
    }

    /// Wraps values already known to be finite and of the right length.
    pub(crate) fn from_parts(spec: GridSpec, values: Vec<Option<f64>>) -> Grid {
        debug_assert_eq!(values.len(), spec.len());
        Grid { spec, values }
    }

    /// The grid's geometry.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// All values, row-major, row 0 (south) first.
    pub fn values(&self) -> &[Option<f64>] {
        &self.values
    }

    /// Consumes the grid, returning its values.
    pub fn into_values(self) -> Vec<Option<f64>> {
        self.values
    }

    /// The value of cell `(col, row)`; `None` for NODATA or outside the grid.
    pub fn get(&self, col: usize, row: usize) -> Option<f64> {
        if col >= self.spec.ncols || row >= self.spec.nrows {
            return None;
        }
        self.values[self.spec.index(col, row)]
    }

    /// Sets cell `(col, row)` (a non-finite value is stored as `None`);
    /// returns false, changing nothing, outside the grid.
    pub fn set(&mut self, col: usize, row: usize, value: Option<f64>) -> bool {
        if col >= self.spec.ncols || row >= self.spec.nrows {
            return false;
        }
        let i = self.spec.index(col, row);
        self.values[i] = value.filter(|v| v.is_finite());
        true
    }

    /// Number of cells holding a value.
    pub fn count_some(&self) -> usize {
        self.values.iter().filter(|v| v.is_some()).count()
    }

    /// Smallest and largest value, or `None` if every cell is NODATA.
    pub fn min_max(&self) -> Option<(f64, f64)> {
        self.values
            .iter()
            .flatten()
            .fold(None, |acc, &v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })
    }

    /// Bilinear interpolation between the four cell centres around `(x, y)`:
    /// with `fx = (x − x0)/dx − 0.5`, `i = ⌊fx⌋`, `t = fx − i` (same for y,
    /// giving `j`, `u`), the value is
    /// `(1−t)(1−u)·v[i,j] + t(1−u)·v[i+1,j] + (1−t)u·v[i,j+1] + tu·v[i+1,j+1]`.
    /// `None` outside the lattice of cell centres (no extrapolation into the
    /// outer half cell) or if any of the four corners is NODATA. Along an
    /// axis with a single cell only that cell's centre line can be sampled.
    pub fn sample(&self, x: f64, y: f64) -> Option<f64> {
        let (i0, i1, t) = axis_weights((x - self.spec.x0) / self.spec.dx - 0.5, self.spec.ncols)?;
        let (j0, j1, u) = axis_weights((y - self.spec.y0) / self.spec.dy - 0.5, self.spec.nrows)?;
        let v00 = self.get(i0, j0)?;
        let v10 = self.get(i1, j0)?;
        let v01 = self.get(i0, j1)?;
        let v11 = self.get(i1, j1)?;
        Some((1.0 - t) * (1.0 - u) * v00 + t * (1.0 - u) * v10 + (1.0 - t) * u * v01 + t * u * v11)
    }

    /// The magnitude of the gradient, `|∇f| = √((∂f/∂x)² + (∂f/∂y)²)` in
    /// field units per metre, by central differences
    /// `∂f/∂x ≈ (f[c+1] − f[c−1]) / (2·dx)` inside the grid and one-sided
    /// differences `(f[c+1] − f[c]) / dx` (or `(f[c] − f[c−1]) / dx`) in the
    /// first and last column (rows likewise with `dy`). A cell is `None` if it
    /// or any neighbour its differences need is NODATA. Along an axis with a
    /// single cell that partial derivative is taken as 0.
    pub fn gradient_magnitude(&self) -> Grid {
        let s = self.spec;
        let mut out = Vec::with_capacity(s.len());
        for row in 0..s.nrows {
            for col in 0..s.ncols {
                let g = self.get(col, row).and_then(|_| {
                    let gx = self.partial(col, row, true)?;
                    let gy = self.partial(col, row, false)?;
                    Some(gx.hypot(gy))
                });
                out.push(g);
            }
        }
        Grid::from_parts(s, out)
    }

    /// ∂f/∂x (`along_x`) or ∂f/∂y at a cell, per [`Grid::gradient_magnitude`].
    fn partial(&self, col: usize, row: usize, along_x: bool) -> Option<f64> {
        let (n, k, h) = if along_x {
            (self.spec.ncols, col, self.spec.dx)
        } else {
            (self.spec.nrows, row, self.spec.dy)
        };
        if n == 1 {
            return Some(0.0);
        }
        let at = |m: usize| {
            if along_x {
                self.get(m, row)
            } else {
                self.get(col, m)
            }
        };
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        Some((at(hi)? - at(lo)?) / ((hi - lo) as f64 * h))
    }
}

/// Splits a fractional lattice coordinate `f` on an axis of `n` centres into
/// the two neighbouring indices and the weight of the second one.
fn axis_weights(f: f64, n: usize) -> Option<(usize, usize, f64)> {
    if !(f >= 0.0 && f <= (n - 1) as f64) {
        return None;
    }
    if n == 1 {
        return Some((0, 0, 0.0));
    }
    let i = (f.floor() as usize).min(n - 2);
    Some((i, i + 1, f - i as f64))
}
