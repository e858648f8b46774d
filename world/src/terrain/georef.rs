//! Where a grid's cells are on the Earth, as its file says: the shape, the
//! corner, the cell sizes and the coordinate system, in the file's own
//! units (degrees for a grid in longitude and latitude).

/// The coordinate system of a grid's corners and cell sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crs {
    /// Degrees of longitude (x) and latitude (y), of the EPSG datum given
    /// (4326 for WGS 84).
    Geographic { epsg: u16 },
    /// Projected coordinates in metres (or the field's units), of the EPSG
    /// system given, or a local one without a code (a tangent plane, an
    /// analytic field's frame).
    Projected { epsg: Option<u16> },
}

/// Where a grid's cells are: its shape, the north-west corner of its
/// north-west cell, its cell sizes, its CRS. The same as a GeoTIFF's or an
/// ESRI ASCII grid's header says, in the file's own units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeoref {
    pub ncols: usize,
    pub nrows: usize,
    /// x (easting or longitude) of the grid's west edge.
    pub west: f64,
    /// y (northing or latitude) of the grid's north edge.
    pub north: f64,
    /// Cell size along x and along y (both > 0).
    pub dx: f64,
    pub dy: f64,
    pub crs: Crs,
}

impl GridGeoref {
    /// The centre of cell (`col`, `row`), rows counted from the north.
    pub fn centre(&self, col: usize, row: usize) -> (f64, f64) {
        (
            self.west + (col as f64 + 0.5) * self.dx,
            self.north - (row as f64 + 0.5) * self.dy,
        )
    }
}
