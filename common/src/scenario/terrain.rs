//! `[terrain]`: which field the world serves.

use super::error::{finite, invalid, non_negative, positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// Which field the world serves (docs/architecture.md "Terrain input").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// `hills`, `rugged` or `grid`.
    pub kind: TerrainKind,
    /// Grid file for `grid`: an ESRI ASCII grid (`.asc`), a GeoTIFF
    /// (`.tif`, `.tiff`) or a NetCDF file (`.nc`; docs/terrain.md) (relative
    /// paths are relative to the scenario file, or to the working directory
    /// for command-line options).
    pub file: Option<String>,
    /// Seed of the rugged lattice.
    pub rugged_seed: u64,
    /// Half-width of the rugged perturbation (the paper's ±60).
    pub rugged_amplitude: f64,
    /// Lattice spacing of the rugged perturbation, field units.
    pub rugged_cell: f64,
    /// Affine change of the field's units (docs/method.md §12): the world
    /// serves `scale · f + offset` for every reading and for the truth, so
    /// `scale = -1` turns heights into depths and `scale = 0.3048` feet into
    /// metres. `level` is given in the scaled units. `scale` must not be 0.
    pub scale: f64,
    pub offset: f64,
    /// For a grid in longitude and latitude: the origin (0, 0) of the
    /// tangent plane it is projected onto, `[latitude, longitude]` in
    /// degrees; absent = the grid's centre (docs/terrain.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 2]>,
    /// For a NetCDF file: the variable to read (needed when it holds
    /// several grids).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub var: Option<String>,
    /// For a NetCDF file: read only the nodes inside this rectangle,
    /// `[lat0, lon0, lat1, lon1]` in degrees on a grid in longitude and
    /// latitude, `[x0, y0, x1, y1]` in the file's units on a projected one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<[f64; 4]>,
    /// For a NetCDF variable with depth levels: the level to read (the
    /// value of its depth coordinate, e.g. 50 for 50 m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TerrainKind {
    Hills,
    Rugged,
    Grid,
}
impl Default for TerrainConfig {
    fn default() -> Self {
        TerrainConfig {
            kind: TerrainKind::Hills,
            file: None,
            rugged_seed: 1,
            rugged_amplitude: 60.0,
            rugged_cell: 5.0,
            scale: 1.0,
            offset: 0.0,
            origin: None,
            var: None,
            window: None,
            depth: None,
        }
    }
}

impl TerrainConfig {
    pub(super) fn validate(&self) -> Result<(), ScenarioError> {
        finite("terrain.scale", self.scale)?;
        finite("terrain.offset", self.offset)?;
        non_negative("terrain.rugged_amplitude", self.rugged_amplitude)?;
        positive("terrain.rugged_cell", self.rugged_cell)?;
        if self.scale == 0.0 {
            return Err(invalid(
                "terrain.scale",
                "must not be 0 (it multiplies every field value)",
            ));
        }
        if let Some([lat, lon]) = self.origin {
            if !((-90.0..=90.0).contains(&lat) && (-180.0..=360.0).contains(&lon)) {
                return Err(invalid(
                    "terrain.origin",
                    format!("[{lat}, {lon}] is not [latitude, longitude] in degrees"),
                ));
            }
        }
        if let Some(w) = self.window {
            if w.iter().any(|v| !v.is_finite()) || w[0] == w[2] || w[1] == w[3] {
                return Err(invalid(
                    "terrain.window",
                    format!(
                        "{w:?} is not a rectangle: expected [lat0, lon0, lat1, lon1] (degrees) \
                         or [x0, y0, x1, y1] with two different corners"
                    ),
                ));
            }
        }
        if let Some(d) = self.depth {
            finite("terrain.depth", d)?;
        }
        if self.var.as_deref().is_some_and(|v| v.trim().is_empty()) {
            return Err(invalid("terrain.var", "must name a variable"));
        }
        if self.kind == TerrainKind::Grid && self.file.is_none() {
            return Err(invalid(
                "terrain.file",
                "a `grid` terrain needs a file (an ESRI ASCII .asc grid, a GeoTIFF .tif/.tiff or a \
                 NetCDF .nc)",
            ));
        }
        Ok(())
    }
}
