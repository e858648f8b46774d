//! NetCDF grids (`.nc`, docs/terrain.md "NetCDF"): NetCDF-3 classic and
//! 64-bit offset, NetCDF-4 (HDF5, deflate and shuffle), read by the
//! pure-Rust `netcdf-reader` crate, in the CF conventions GEBCO and the ocean
//! models write:
//!
//! - the field is a variable whose last two dimensions are y and x, each
//!   with its coordinate variable: latitude and longitude (`degrees_north`,
//!   `degrees_east`, or `standard_name`) or projected `x`/`y`; ascending
//!   or descending, equally spaced;
//! - `_FillValue`, `missing_value` and `valid_min`/`valid_max`/`valid_range`
//!   mark NODATA, as do NaN and values beyond ±10³⁶ (the NetCDF default fill
//!   of floats); `scale_factor`/`add_offset` are unpacked;
//! - dimensions before y and x are `time` (every step is read: a
//!   time-varying field) and a depth level (one is picked by its value);
//! - a window (`terrain.window`) reads only the nodes inside it.
//!
//! A geographic grid is projected onto the tangent plane as a geographic
//! GeoTIFF is ([`super::reproject`]). Every problem is a
//! [`GridError::NetCdf`] naming the file and the reason.

use std::path::Path;

use netcdf_reader::{NcFile, NcSliceInfo, NcSliceInfoElem, NcVariable};

use super::georef::{Crs, GridGeoref};
use super::geotiff::finite_nodata;
use super::grid::{AscGrid, GridError, MAX_CELLS};
use super::plane::TangentPlane;
use super::reproject::project_geographic;

mod axes;
use axes::{coordinate, role, text_attr, Regular, Role};

/// What to read from a NetCDF file besides its path (the scenario's
/// `terrain.var`, `terrain.window`, `terrain.depth`, `terrain.origin`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetcdfRequest {
    /// The variable; needed when the file holds several grids.
    pub var: Option<String>,
    /// `[lat0, lon0, lat1, lon1]` in degrees for a geographic grid,
    /// `[x0, y0, x1, y1]` in the file's units for a projected one: only the
    /// nodes inside are read.
    pub window: Option<[f64; 4]>,
    /// The depth level (the value of the depth coordinate) of a variable
    /// with a depth dimension of several levels.
    pub depth: Option<f64>,
    /// Origin `[lat, lon]` of a geographic grid's tangent plane.
    pub origin: Option<[f64; 2]>,
}

/// A NetCDF variable's nodes in the file's units, before any projection:
/// row 0 at the south, column 0 at the west, one frame per time step.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceGrid {
    /// The variable read.
    pub variable: String,
    /// Whether x and y are longitude and latitude (degrees).
    pub geographic: bool,
    pub ncols: usize,
    pub nrows: usize,
    /// x and y of the south-west node.
    pub x0: f64,
    pub y0: f64,
    /// Node spacing along x and y (both > 0).
    pub dx: f64,
    pub dy: f64,
    /// One frame per time step (one frame without a time dimension), each
    /// row-major south first; NODATA is NaN.
    pub frames: Vec<Vec<f64>>,
    /// The time of each frame in seconds after the first (empty without a
    /// time dimension).
    pub times_s: Vec<f64>,
}

/// A NetCDF grid ready for the world.
#[derive(Debug, Clone, PartialEq)]
pub struct NetcdfGrid {
    /// The grid (of the first time step), in metres for a geographic source.
    pub grid: AscGrid,
    /// The variable read.
    pub variable: String,
    /// For a geographic source, how it was projected.
    pub tangent_plane: Option<TangentPlane>,
}

/// Whether `path` names a NetCDF file: by its extension (`.nc`, `.nc4`,
/// `.cdf`, `.netcdf`, any case) or, failing that, by its first bytes
/// (`CDF` or the HDF5 signature).
pub fn is_netcdf_path(path: &Path) -> bool {
    let by_ext = path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        ["nc", "nc4", "cdf", "netcdf"]
            .iter()
            .any(|x| e.eq_ignore_ascii_case(x))
    });
    by_ext || {
        use std::io::Read;
        let mut head = [0u8; 8];
        std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
            && (head.starts_with(b"CDF") || head == *b"\x89HDF\r\n\x1a\n")
    }
}

/// Reads the grid of the NetCDF file at `path` and puts it into the
/// world's form; a geographic grid is projected onto the tangent plane.
///
/// # Errors
/// [`GridError::NetCdf`] with the path and the reason.
pub fn load(path: &Path, req: &NetcdfRequest) -> Result<NetcdfGrid, GridError> {
    let src = read_source(path, req)?;
    let err = |reason: String| GridError::NetCdf {
        path: path.display().to_string(),
        reason,
    };
    if src.frames.len() > 1 {
        return Err(err(format!(
            "`{}` has {} time steps: a field that changes in time is read as one \
             (docs/ocean.md), not as a terrain",
            src.variable,
            src.frames.len()
        )));
    }
    let name = stem(path);
    let frame = src.frames[0].clone();
    to_world(&src, frame, &name, req.origin).map_err(err)
}

/// One frame of `src` as the world's grid (projected if geographic).
pub(crate) fn to_world(
    src: &SourceGrid,
    frame: Vec<f64>,
    name: &str,
    origin: Option<[f64; 2]>,
) -> Result<NetcdfGrid, String> {
    let (values, nodata) = finite_nodata(frame, None);
    if nodata.is_some() && values.iter().all(|&v| Some(v) == nodata) {
        return Err(format!(
            "`{}` holds no value: every node is NODATA",
            src.variable
        ));
    }
    let (nc, nr) = (src.ncols, src.nrows);
    let source = GridGeoref {
        ncols: nc,
        nrows: nr,
        west: src.x0 - 0.5 * src.dx,
        north: src.y0 + (nr as f64 - 0.5) * src.dy,
        dx: src.dx,
        dy: src.dy,
        crs: if src.geographic {
            Crs::Geographic { epsg: 4326 }
        } else {
            Crs::Projected { epsg: None }
        },
    };
    let (mut grid, plane) = if src.geographic {
        let unit = AscGrid::from_parts(nc, nr, 1.0, (0.0, 0.0), nodata, values, name);
        let (grid, plane) =
            project_geographic(&unit, (src.x0, src.y0), (src.dx, src.dy), name, origin)?;
        tracing::info!(
            grid = name,
            variable = src.variable,
            origin_lat_deg = plane.origin_lat_deg,
            origin_lon_deg = plane.origin_lon_deg,
            cellsize_m = grid.cellsize,
            projection_error_m = plane.projection_error_m,
            "geographic NetCDF grid projected onto the local tangent plane"
        );
        (grid, Some(plane))
    } else {
        let (dx, dy) = (src.dx, src.dy);
        if (dx - dy).abs() > 1e-9 * dx.max(dy) {
            return Err(format!(
                "non-square cells ({dx} × {dy} in x and y): the grid needs square cells; \
                 resample first, e.g. `gdalwarp -tr {s} {s} in.nc out.tif`",
                s = dx.min(dy)
            ));
        }
        let g = AscGrid::from_parts(nc, nr, dx, (src.x0, src.y0), nodata, values, name);
        (g, None)
    };
    grid.source = Some(source);
    Ok(NetcdfGrid {
        grid,
        variable: src.variable.clone(),
        tangent_plane: plane,
    })
}

/// The file's stem, the grid's name.
fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "grid".to_string())
}

/// Reads the nodes of the requested variable (the window's, every time
/// step, the requested depth level) in the file's units.
///
/// # Errors
/// [`GridError::NetCdf`] with the path and the reason.
pub fn read_source(path: &Path, req: &NetcdfRequest) -> Result<SourceGrid, GridError> {
    let shown = path.display().to_string();
    if let Err(e) = std::fs::metadata(path) {
        return Err(GridError::Io {
            path: shown,
            reason: e.to_string(),
        });
    }
    read(path, req).map_err(|reason| GridError::NetCdf {
        path: shown,
        reason,
    })
}

fn read(path: &Path, req: &NetcdfRequest) -> Result<SourceGrid, String> {
    let file = NcFile::open(path).map_err(open_reason)?;
    let var = pick_variable(&file, req.var.as_deref())?;
    let dims: Vec<String> = var.dimensions().iter().map(|d| d.name.clone()).collect();
    let nd = dims.len();
    let (ydim, xdim) = (&dims[nd - 2], &dims[nd - 1]);
    let vname = var.name().to_string();
    let (yc, xc) = (
        coordinate(&file, ydim, &vname)?,
        coordinate(&file, xdim, &vname)?,
    );
    let roles = (
        role(ydim, file.variable(ydim).ok()),
        role(xdim, file.variable(xdim).ok()),
    );
    let geographic = match roles {
        (Role::Lat, Role::Lon) => true,
        (Role::Y | Role::Unknown, Role::X | Role::Unknown) => false,
        (Role::Lon, Role::Lat) | (Role::X, Role::Y) => {
            return Err(format!(
                "`{vname}` has its dimensions ({}) with x before y; the grid needs \
                 (…, {ydim}, {xdim}), y then x (reorder it, e.g. `ncpdq -a {xdim},{ydim}`)",
                dims.join(", ")
            ))
        }
        (a, b) => {
            return Err(format!(
                "`{vname}`'s last two dimensions ({ydim}, {xdim}) are not y and x \
                 (found {a:?} and {b:?}); the grid needs (…, latitude, longitude) or \
                 (…, y, x)"
            ))
        }
    };
    let (ya, xa) = (Regular::of(ydim, &yc)?, Regular::of(xdim, &xc)?);
    let (yr, xr) = window(req.window, geographic, &ya, &xa)?;
    let lead = leading(&file, var, req.depth)?;
    let (ny, nx) = (yr.1 - yr.0, xr.1 - xr.0);
    let frames_n = lead.times.len().max(1);
    let cells = ny as u128 * nx as u128 * frames_n as u128;
    if cells > MAX_CELLS as u128 {
        return Err(format!(
            "{nx} × {ny} nodes × {frames_n} time step(s) = {cells} exceeds the limit of \
             {MAX_CELLS}; read a window of it (--window, terrain.window)"
        ));
    }
    let mut frames = Vec::with_capacity(frames_n);
    for k in 0..frames_n {
        let mut sel: Vec<NcSliceInfoElem> = lead
            .index
            .iter()
            .map(|&i| NcSliceInfoElem::Index(i))
            .collect();
        if let Some(t) = lead.time_pos {
            sel[t] = NcSliceInfoElem::Index(k as u64);
        }
        for (a, b) in [yr, xr] {
            sel.push(NcSliceInfoElem::Slice {
                start: a as u64,
                end: b as u64,
                step: 1,
            });
        }
        let data = file
            .read_variable_slice_unpacked_masked(&vname, &NcSliceInfo { selections: sel })
            .map_err(|e| format!("cannot read `{vname}`: {e}"))?;
        let flat: Vec<f64> = data.iter().copied().collect();
        if flat.len() != nx * ny {
            return Err(format!(
                "`{vname}` read {} values for a window of {nx} × {ny}",
                flat.len()
            ));
        }
        frames.push(orient(flat, nx, ny, ya.step < 0.0, xa.step < 0.0));
    }
    let lo = |a: &Regular, (s, e): (usize, usize)| a.at(s).min(a.at(e - 1));
    Ok(SourceGrid {
        variable: vname,
        geographic,
        ncols: nx,
        nrows: ny,
        x0: lo(&xa, xr),
        y0: lo(&ya, yr),
        dx: xa.step.abs(),
        dy: ya.step.abs(),
        frames,
        times_s: lead.times,
    })
}

/// The reason `NcFile::open` failed, for a person.
fn open_reason(e: netcdf_reader::Error) -> String {
    match e {
        netcdf_reader::Error::InvalidMagic => "not a NetCDF file (neither NetCDF-3 `CDF` nor \
                                               NetCDF-4/HDF5 signature)"
            .to_string(),
        e => format!("not a readable NetCDF file: {e}"),
    }
}

/// The grid variables of the file: at least two dimensions, not a
/// coordinate variable, not cell bounds.
fn grid_variables(file: &NcFile) -> Result<Vec<&NcVariable>, String> {
    let vars = file
        .variables()
        .map_err(|e| format!("cannot list the variables: {e}"))?;
    let bounds: Vec<String> = vars.iter().filter_map(|v| text_attr(v, "bounds")).collect();
    Ok(vars
        .iter()
        .filter(|v| {
            v.dimensions().len() >= 2
                && !v.is_coordinate_variable()
                && !bounds.iter().any(|b| b == v.name())
                && !v.name().ends_with("_bnds")
                && !v.name().ends_with("_bounds")
        })
        .collect())
}

/// The variable `want`, or the file's only grid variable.
fn pick_variable<'f>(file: &'f NcFile, want: Option<&str>) -> Result<&'f NcVariable, String> {
    let grids = grid_variables(file)?;
    let names = || {
        let n: Vec<&str> = grids.iter().map(|v| v.name()).collect();
        if n.is_empty() {
            "none".to_string()
        } else {
            n.join(", ")
        }
    };
    match want {
        Some(w) => grids
            .iter()
            .copied()
            .find(|v| v.name() == w)
            .ok_or_else(|| {
                format!(
                    "no grid variable `{w}` (its grid variables: {}); name one with --var",
                    names()
                )
            }),
        None => match grids.as_slice() {
            [one] => Ok(one),
            [] => Err("no variable of two or more dimensions (a grid) in the file".to_string()),
            _ => Err(format!(
                "several variables could be the field ({}); name one with --var NAME \
                 (scenario key terrain.var)",
                names()
            )),
        },
    }
}

/// The dimensions before y and x: which index of each is read, where the
/// time dimension is and its times in seconds.
struct Leading {
    index: Vec<u64>,
    time_pos: Option<usize>,
    times: Vec<f64>,
}

fn leading(file: &NcFile, var: &NcVariable, depth: Option<f64>) -> Result<Leading, String> {
    let dims = var.dimensions();
    let vname = var.name();
    let mut out = Leading {
        index: Vec::new(),
        time_pos: None,
        times: Vec::new(),
    };
    let mut depth_used = false;
    for (pos, d) in dims[..dims.len() - 2].iter().enumerate() {
        let cv = file.variable(&d.name).ok();
        match role(&d.name, cv) {
            Role::Time if out.time_pos.is_none() => {
                let c = coordinate(file, &d.name, vname)?;
                let unit = cv.and_then(|v| text_attr(v, "units")).unwrap_or_default();
                out.times = seconds_after_first(&d.name, &c, &unit)?;
                out.time_pos = Some(pos);
                out.index.push(0);
            }
            Role::Depth if !depth_used => {
                let c = coordinate(file, &d.name, vname)?;
                out.index.push(pick_level(&d.name, &c, depth)? as u64);
                depth_used = true;
            }
            _ if d.size == 1 => out.index.push(0),
            r => {
                return Err(format!(
                    "`{vname}` has a dimension `{}` ({} values, {r:?}) before y and x that is \
                     neither time nor a depth level",
                    d.name, d.size
                ))
            }
        }
    }
    if depth.is_some() && !depth_used {
        return Err(format!(
            "--depth (terrain.depth) is given but `{vname}` has no depth dimension"
        ));
    }
    Ok(out)
}

/// The index of the level `want` (to 10⁻⁶ of its value, or 10⁻⁶ m); the
/// only level when none is asked for.
fn pick_level(dim: &str, c: &[f64], want: Option<f64>) -> Result<usize, String> {
    let shown = || {
        c.iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match want {
        None if c.len() == 1 => Ok(0),
        None => Err(format!(
            "`{dim}` has {} levels ({}); pick one with --depth (terrain.depth)",
            c.len(),
            shown()
        )),
        Some(w) => c
            .iter()
            .position(|&v| (v - w).abs() <= 1e-6 * w.abs().max(1.0))
            .ok_or_else(|| format!("no {dim} level {w}; the levels are {}", shown())),
    }
}

/// The times `c` of a CF time coordinate in seconds after the first:
/// `units` is `<unit> since <date>` with unit seconds, minutes, hours or
/// days; strictly increasing.
fn seconds_after_first(dim: &str, c: &[f64], units: &str) -> Result<Vec<f64>, String> {
    let unit = units
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_ascii_lowercase();
    let scale = match unit.trim_end_matches('s') {
        "second" | "sec" | "s" => 1.0,
        "minute" | "min" => 60.0,
        "hour" | "hr" | "h" => 3600.0,
        "day" | "d" => 86400.0,
        _ => {
            return Err(format!(
                "time coordinate `{dim}` has units `{units}`; expected `seconds|minutes|hours|days \
                 since DATE`"
            ))
        }
    };
    if let Some(i) = c.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "time coordinate `{dim}`[{i}] is not a finite number"
        ));
    }
    if let Some(i) = (1..c.len()).find(|&i| c[i] <= c[i - 1]) {
        return Err(format!(
            "time coordinate `{dim}` does not increase: value {i} is {} after {}",
            c[i],
            c[i - 1]
        ));
    }
    Ok(c.iter().map(|&t| (t - c[0]) * scale).collect())
}

/// A node range `start..end` along an axis, in the file's order.
type Span = (usize, usize);

/// The window's node ranges `(y, x)` in the file's order (the whole axes
/// without a window). A geographic window is `[lat0, lon0, lat1, lon1]`;
/// its longitudes are shifted by 360° when that puts them on the grid.
fn window(
    w: Option<[f64; 4]>,
    geographic: bool,
    ya: &Regular,
    xa: &Regular,
) -> Result<(Span, Span), String> {
    let Some(w) = w else {
        return Ok(((0, ya.n), (0, xa.n)));
    };
    let (ylo, yhi, xlo, xhi, yn, xn) = if geographic {
        let (lo, hi) = xa.range();
        if (w[3] - w[1]).abs() > 180.0 {
            // Corners may come in either order, so a window across the
            // 180° meridian (179 to -179) would read as the grid's whole
            // width (-179 to 179): refused rather than guessed.
            return Err(format!(
                "the window spans {}° of longitude ({} to {}); a window across the 180° \
                 meridian is not supported: give its longitudes on the grid's own range \
                 ({lo} to {hi}) or read the grid without a window",
                (w[3] - w[1]).abs(),
                w[1],
                w[3]
            ));
        }
        let mut l = (w[1], w[3]);
        for shift in [360.0, -360.0] {
            let inside = |a: f64| a >= lo && a <= hi;
            if !(inside(l.0) || inside(l.1)) && (inside(l.0 + shift) || inside(l.1 + shift)) {
                l = (l.0 + shift, l.1 + shift);
            }
        }
        (w[0], w[2], l.0, l.1, "latitude", "longitude")
    } else {
        (w[1], w[3], w[0], w[2], "y", "x")
    };
    Ok((ya.window(yn, ylo, yhi)?, xa.window(xn, xlo, xhi)?))
}

/// Row-major values in the file's order made south first and west first;
/// values beyond ±10³⁶ (the NetCDF default fill of floats) made NaN.
fn orient(mut v: Vec<f64>, nx: usize, ny: usize, flip_rows: bool, flip_cols: bool) -> Vec<f64> {
    for x in &mut v {
        if x.abs() > 1e36 {
            *x = f64::NAN;
        }
    }
    if flip_cols {
        v.chunks_mut(nx).for_each(|r| r.reverse());
    }
    if flip_rows {
        let mut out = Vec::with_capacity(nx * ny);
        for r in v.chunks(nx).rev() {
            out.extend_from_slice(r);
        }
        v = out;
    }
    v
}
