//! The terrain a scenario names: an analytic field, or a grid file read by
//! the reader its extension picks.

use super::georef::{Crs, GridGeoref};
use super::geotiff;
use super::grid::{AscGrid, GridError};
use super::reproject::project_geographic;
use super::{Rugged, Terrain};
use fleet_common::scenario::{TerrainConfig, TerrainKind};
use std::path::Path;
use std::sync::Arc;

/// Builds the terrain a scenario names. A grid file path is taken relative
/// to `base_dir` unless absolute; a `.tif`/`.tiff` file is read as a
/// GeoTIFF, a NetCDF file (`.nc`, or NetCDF's first bytes) as NetCDF,
/// anything else as an ESRI ASCII grid. `terrain.scale` and
/// `terrain.offset` are applied to its values (identity by default).
pub fn load_terrain(cfg: &TerrainConfig, base_dir: &Path) -> Result<Terrain, GridError> {
    let t = match cfg.kind {
        TerrainKind::Hills => Terrain::Hills,
        TerrainKind::Rugged => Terrain::Rugged(Rugged::new(
            cfg.rugged_seed,
            cfg.rugged_amplitude,
            cfg.rugged_cell,
        )),
        TerrainKind::Grid => {
            let file = cfg.file.as_deref().unwrap_or("");
            let p = Path::new(file);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                base_dir.join(p)
            };
            let t = if geotiff::is_geotiff_path(&p) {
                netcdf_only(cfg, &p)?;
                Terrain::Grid(Arc::new(geotiff::load_with_origin(&p, cfg.origin)?.grid))
            } else if is_netcdf(&p) {
                load_netcdf(cfg, &p)?
            } else {
                netcdf_only(cfg, &p)?;
                Terrain::Grid(Arc::new(load_asc(&p, cfg.origin)?))
            };
            if cfg.origin.is_some() && t.tangent_plane().is_none() {
                return Err(GridError::Geographic {
                    path: p.display().to_string(),
                    reason: "terrain.origin (--origin) is for grids in longitude and latitude; \
                             this one is in metres"
                        .into(),
                });
            }
            t
        }
    };
    Ok(t.affine(cfg.scale, cfg.offset))
}

/// Whether `p` is a NetCDF file (by extension or first bytes).
fn is_netcdf(p: &Path) -> bool {
    #[cfg(feature = "netcdf")]
    return super::netcdf::is_netcdf_path(p);
    #[cfg(not(feature = "netcdf"))]
    return p.extension().is_some_and(|e| e.eq_ignore_ascii_case("nc"));
}

/// A NetCDF grid with the scenario's variable, window, depth and origin; a
/// variable with several time steps is a [`Terrain::Series`].
fn load_netcdf(cfg: &TerrainConfig, p: &Path) -> Result<Terrain, GridError> {
    #[cfg(feature = "netcdf")]
    {
        use super::netcdf;
        let req = netcdf::NetcdfRequest {
            var: cfg.var.clone(),
            window: cfg.window,
            depth: cfg.depth,
            origin: cfg.origin,
        };
        let src = netcdf::read_source(p, &req)?;
        let err = |reason: String| GridError::NetCdf {
            path: p.display().to_string(),
            reason,
        };
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "grid".into());
        let mut grids = Vec::with_capacity(src.frames.len());
        for frame in &src.frames {
            grids.push(
                netcdf::to_world(&src, frame.clone(), &name, cfg.origin)
                    .map_err(err)?
                    .grid,
            );
        }
        if grids.len() == 1 {
            return Ok(Terrain::Grid(Arc::new(grids.remove(0))));
        }
        Ok(Terrain::Series(Arc::new(super::FieldSeries::new(
            grids,
            src.times_s,
        ))))
    }
    #[cfg(not(feature = "netcdf"))]
    {
        let _ = cfg;
        Err(GridError::NetCdf {
            path: p.display().to_string(),
            reason: "this build of the world has no NetCDF reader (cargo feature `netcdf`)".into(),
        })
    }
}

/// `terrain.var`, `terrain.window` and `terrain.depth` are for NetCDF files.
fn netcdf_only(cfg: &TerrainConfig, p: &Path) -> Result<(), GridError> {
    let given: Vec<&str> = [
        ("terrain.var (--var)", cfg.var.is_some()),
        ("terrain.window (--window)", cfg.window.is_some()),
        ("terrain.depth (--depth)", cfg.depth.is_some()),
    ]
    .iter()
    .filter(|(_, on)| *on)
    .map(|(k, _)| *k)
    .collect();
    if given.is_empty() {
        return Ok(());
    }
    Err(GridError::Geographic {
        path: p.display().to_string(),
        reason: format!("{} apply to NetCDF files only", given.join(", ")),
    })
}

/// An ESRI ASCII grid; with a `.prj` beside it (same stem) whose CRS is
/// geographic (`GEOGCS[…]`, `GEOGCRS[…]`), its header is in degrees
/// (`xllcorner` a longitude, `yllcorner` a latitude, `cellsize` in degrees
/// of both) and the grid is projected onto
/// the tangent plane at `origin` (default its centre), as a geographic
/// GeoTIFF is. Without a `.prj`, a header that looks like degrees is
/// warned about: it runs in the file's units as they are.
fn load_asc(p: &Path, origin: Option<[f64; 2]>) -> Result<AscGrid, GridError> {
    let mut grid = AscGrid::load(p)?;
    grid.source = Some(header_georef(&grid, Crs::Projected { epsg: None }));
    let prj = p.with_extension("prj");
    let shown = || p.display().to_string();
    let Ok(wkt) = std::fs::read_to_string(&prj) else {
        let (w, s) = (grid.x0, grid.y0);
        let (e, n) = (
            w + grid.cellsize * (grid.ncols - 1) as f64,
            s + grid.cellsize * (grid.nrows - 1) as f64,
        );
        if grid.cellsize < 0.1 && w >= -180.0 && e <= 360.0 && s >= -90.0 && n <= 90.0 {
            tracing::warn!(
                "{}: its coordinates look like degrees (x {w:.4} to {e:.4}, y {s:.4} to {n:.4},                  cells of {}) but nothing says so: they are taken as metres. If they are                  longitude and latitude, put a {} with GEOGCS[\"WGS 84\", …] beside it",
                shown(),
                grid.cellsize,
                prj.display()
            );
        }
        return Ok(grid);
    };
    let head = wkt.trim_start().to_ascii_uppercase();
    if head.starts_with("PROJCS") || head.starts_with("PROJCRS") {
        return Ok(grid);
    }
    if !(head.starts_with("GEOGCS") || head.starts_with("GEOGCRS")) {
        return Err(GridError::Geographic {
            path: prj.display().to_string(),
            reason: "expected a WKT coordinate system, GEOGCS[…] (longitude and latitude) or \
                     PROJCS[…] (metres)"
                .into(),
        });
    }
    let src = AscGrid::from_parts(
        grid.ncols,
        grid.nrows,
        1.0,
        (0.0, 0.0),
        grid.nodata,
        grid.values().to_vec(),
        &grid.name,
    );
    let (mut projected, plane) = project_geographic(
        &src,
        (grid.x0, grid.y0),
        (grid.cellsize, grid.cellsize),
        &grid.name,
        origin,
    )
    .map_err(|reason| GridError::Geographic {
        path: shown(),
        reason,
    })?;
    tracing::info!(
        grid = grid.name,
        origin_lat_deg = plane.origin_lat_deg,
        origin_lon_deg = plane.origin_lon_deg,
        cellsize_m = projected.cellsize,
        projection_error_m = plane.projection_error_m,
        "geographic grid (.prj) projected onto the local tangent plane"
    );
    projected.source = Some(header_georef(&grid, Crs::Geographic { epsg: 4326 }));
    Ok(projected)
}

/// Where an ESRI ASCII grid's header puts its cells, in the file's units.
fn header_georef(grid: &AscGrid, crs: Crs) -> GridGeoref {
    let cs = grid.cellsize;
    GridGeoref {
        ncols: grid.ncols,
        nrows: grid.nrows,
        west: grid.x0 - 0.5 * cs,
        north: grid.y0 + (grid.nrows as f64 - 0.5) * cs,
        dx: cs,
        dy: cs,
        crs,
    }
}
