//! A grid in longitude and latitude put onto square cells in metres on the
//! tangent plane at its centre (or a given origin).

use super::grid::{AscGrid, MAX_CELLS};
use super::plane::{wrap_deg, Enu, TangentPlane, MAX_GEOGRAPHIC_SPAN_DEG, WGS84_A, WGS84_E2};
use fleet_common::geom::v2;

/// Projects a geographic grid onto the tangent plane at its centre and
/// resamples it onto square cells as fine as its finer metric spacing.
///
/// `src` holds the values south-first with cellsize 1 at (0, 0), so that
/// sampling it at (u, v) interpolates at fractional column u and row v;
/// `origin` is the (lon, lat) of its south-west centre and `step` the
/// (dlon, dlat) spacing in degrees.
pub(crate) fn project_geographic(
    src: &AscGrid,
    (lon_w, lat_s): (f64, f64),
    (dlon, dlat): (f64, f64),
    name: &str,
    origin: Option<[f64; 2]>,
) -> Result<(AscGrid, TangentPlane), String> {
    let ext = Extent::of(src, (lon_w, lat_s), (dlon, dlat))?;
    let (lat0, lon0) = ext.plane_origin(origin)?;
    let enu = Enu::new(lat0, lon0);
    let (sx, sy) = metric_spacing(lat0, dlon, dlat);
    let cs = sx.min(sy);
    if !(cs.is_finite() && cs > 0.0) {
        return Err(format!(
            "geographic grid at latitude {lat0:.6} has a degenerate cell \
             ({sx} m × {sy} m)"
        ));
    }
    let nodes = Nodes::inside(&ext, &enu, cs)?;
    let values = resample(src, &ext, &enu, &nodes, lon0)?;
    let (ncols, nrows) = (nodes.ncols, nodes.nrows);
    let origin_xy = (nodes.x0, nodes.y0);
    let mut grid = AscGrid::from_parts(ncols, nrows, cs, origin_xy, src.nodata, values, name);
    let plane = TangentPlane {
        origin_lat_deg: lat0,
        origin_lon_deg: lon0,
        source_cell_m: (sx, sy),
        projection_error_m: projection_error(&enu, &nodes)?,
    };
    grid.plane = Some(plane);
    Ok((grid, plane))
}

/// The geographic grid's extent in degrees: its south-west node centre,
/// its spacing and its spans.
struct Extent {
    lon_w: f64,
    lat_s: f64,
    dlon: f64,
    dlat: f64,
    span_lon: f64,
    span_lat: f64,
    lat_n: f64,
    lon_e: f64,
}

impl Extent {
    /// The extent of `src` from its south-west node centre and spacing;
    /// an error for a grid beyond the poles or one wider than one tangent
    /// plane covers ([`MAX_GEOGRAPHIC_SPAN_DEG`]).
    fn of(
        src: &AscGrid,
        (lon_w, lat_s): (f64, f64),
        (dlon, dlat): (f64, f64),
    ) -> Result<Extent, String> {
        let span_lon = dlon * (src.ncols - 1) as f64;
        let span_lat = dlat * (src.nrows - 1) as f64;
        let lat_n = lat_s + span_lat;
        if lat_s < -90.0 || lat_n > 90.0 {
            return Err(format!(
                "geographic grid reaches latitude {:.6} to {:.6}, outside -90 to 90: \
                 are the coordinates really degrees?",
                lat_s, lat_n
            ));
        }
        if span_lon > MAX_GEOGRAPHIC_SPAN_DEG || span_lat > MAX_GEOGRAPHIC_SPAN_DEG {
            return Err(format!(
                "geographic grid spans {span_lon:.3}° of longitude × {span_lat:.3}° of latitude; \
                 one tangent plane covers at most {MAX_GEOGRAPHIC_SPAN_DEG}°: crop it, e.g. \
                 `gdal_translate -projwin ulx uly lrx lry in.tif out.tif`, or reproject it \
                 to metres with `gdalwarp -t_srs`"
            ));
        }
        Ok(Extent {
            lon_w,
            lat_s,
            dlon,
            dlat,
            span_lon,
            span_lat,
            lat_n,
            lon_e: lon_w + span_lon,
        })
    }

    /// The (latitude, longitude) of the tangent plane's origin: the grid's
    /// centre, or `origin` (latitude, longitude) if it is on or next to the
    /// grid (the plane's error grows with the square of the distance from
    /// the origin).
    fn plane_origin(&self, origin: Option<[f64; 2]>) -> Result<(f64, f64), String> {
        let Extent {
            lon_w,
            lat_s,
            span_lon,
            span_lat,
            lat_n,
            ..
        } = *self;
        Ok(match origin {
            None => (lat_s + 0.5 * span_lat, wrap_deg(lon_w + 0.5 * span_lon)),
            Some([lat, lon]) => {
                // Near the grid: the plane's error grows with the square of the
                // distance from the origin.
                let inside_lat = (lat_s - span_lat..=lat_n + span_lat).contains(&lat);
                let dl = wrap_deg(lon - (lon_w + 0.5 * span_lon)).abs();
                if !(lat.is_finite()
                    && lon.is_finite()
                    && inside_lat
                    && dl <= span_lon.max(1e-9) * 1.5)
                {
                    return Err(format!(
                        "origin ({lat}, {lon}) is not on or next to the grid (latitude {lat_s:.6} to \
                         {lat_n:.6}, longitude {lon_w:.6} to {:.6})",
                        lon_w + span_lon
                    ));
                }
                (lat, wrap_deg(lon))
            }
        })
    }
}

/// The source's metric spacing at latitude `lat0` (east, north), m: the
/// spacing `(dlon, dlat)` in degrees on the WGS84 ellipsoid's radii of
/// curvature there, `N = a / w` (prime vertical) and `M = a (1 - e²) / w³`
/// (meridian), with `w = √(1 - e² sin² φ₀)`: `(N cos φ₀ Δλ, M Δφ)`.
fn metric_spacing(lat0: f64, dlon: f64, dlat: f64) -> (f64, f64) {
    let s0 = lat0.to_radians().sin();
    let w = (1.0 - WGS84_E2 * s0 * s0).sqrt();
    let n0 = WGS84_A / w;
    let m0 = WGS84_A * (1.0 - WGS84_E2) / (w * w * w);
    let sx = n0 * lat0.to_radians().cos() * dlon.to_radians();
    let sy = m0 * dlat.to_radians();
    (sx, sy)
}

/// The output's nodes on the plane: `ncols × nrows` square cells of side
/// `cs` m, the south-west node at (`x0`, `y0`) m.
struct Nodes {
    ncols: usize,
    nrows: usize,
    cs: f64,
    x0: f64,
    y0: f64,
}

impl Nodes {
    /// The nodes of side `cs` that fit in the largest axis-aligned
    /// rectangle inside the projected centres, centred in it: each bound
    /// is the innermost point of its edge, sampled densely. An error
    /// beyond [`MAX_CELLS`] cells.
    fn inside(ext: &Extent, enu: &Enu, cs: f64) -> Result<Nodes, String> {
        let Extent {
            lon_w,
            lat_s,
            span_lon,
            span_lat,
            lat_n,
            lon_e,
            ..
        } = *ext;
        const K: usize = 256;
        let (mut x_w, mut x_e) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut y_s, mut y_n) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..=K {
            let t = k as f64 / K as f64;
            let lat = lat_s + t * span_lat;
            let lon = lon_w + t * span_lon;
            x_w = x_w.max(enu.forward(lat, lon_w).0);
            x_e = x_e.min(enu.forward(lat, lon_e).0);
            y_s = y_s.max(enu.forward(lat_s, lon).1);
            y_n = y_n.min(enu.forward(lat_n, lon).1);
        }
        let count = |lo: f64, hi: f64| -> usize {
            let n = ((hi - lo).max(0.0) / cs + 1e-9).floor();
            if n.is_finite() && n < 1e12 {
                n as usize + 1
            } else {
                usize::MAX
            }
        };
        let (ncols, nrows) = (count(x_w, x_e), count(y_s, y_n));
        let cells = ncols as u128 * nrows as u128;
        if cells > MAX_CELLS as u128 {
            return Err(format!(
                "resampled onto {cs:.3} m cells the grid would have {ncols} × {nrows} = {cells} \
                 cells, beyond the limit of {MAX_CELLS} cells"
            ));
        }
        // Centre the nodes in the available range.
        let x0 = 0.5 * (x_w + x_e) - 0.5 * (ncols - 1) as f64 * cs;
        let y0 = 0.5 * (y_s + y_n) - 0.5 * (nrows - 1) as f64 * cs;
        Ok(Nodes {
            ncols,
            nrows,
            cs,
            x0,
            y0,
        })
    }
}

/// The source sampled bilinearly at every node (row-major, south row
/// first): each node taken back to (latitude, longitude) and on to the
/// source's fractional column and row, clamped to the grid. A node
/// without a value gets the NODATA marker.
fn resample(
    src: &AscGrid,
    ext: &Extent,
    enu: &Enu,
    nodes: &Nodes,
    lon0: f64,
) -> Result<Vec<f64>, String> {
    let Nodes {
        ncols,
        nrows,
        cs,
        x0,
        y0,
    } = *nodes;
    let (umax, vmax) = ((src.ncols - 1) as f64, (src.nrows - 1) as f64);
    let marker = src.nodata;
    let mut values = Vec::with_capacity(ncols * nrows);
    for j in 0..nrows {
        let y = y0 + j as f64 * cs;
        for i in 0..ncols {
            let x = x0 + i as f64 * cs;
            let (lat, lon) = enu
                .inverse(x, y)
                .ok_or_else(|| format!("point ({x:.1}, {y:.1}) m is off the ellipsoid"))?;
            let u = ((lon0 + wrap_deg(lon - lon0) - ext.lon_w) / ext.dlon).clamp(0.0, umax);
            let v = ((lat - ext.lat_s) / ext.dlat).clamp(0.0, vmax);
            let value = match (src.sample(v2(u, v)), marker) {
                (Some(z), _) => z,
                (None, Some(m)) => m,
                (None, None) => {
                    return Err(format!(
                        "internal error: no value at ({x:.1}, {y:.1}) m in a grid without NODATA"
                    ))
                }
            };
            values.push(value);
        }
    }
    Ok(values)
}

/// Worst position error of the plane against the azimuthal equidistant
/// projection, m, over a lattice of the nodes' rectangle that includes
/// its corners and edges.
fn projection_error(enu: &Enu, nodes: &Nodes) -> Result<f64, String> {
    let Nodes {
        ncols,
        nrows,
        cs,
        x0,
        y0,
    } = *nodes;
    const L: usize = 24;
    let mut worst = 0.0_f64;
    for a in 0..=L {
        for b in 0..=L {
            let x = x0 + (ncols - 1) as f64 * cs * a as f64 / L as f64;
            let y = y0 + (nrows - 1) as f64 * cs * b as f64 / L as f64;
            let Some((lat, lon)) = enu.inverse(x, y) else {
                continue;
            };
            let (ex, ey) = enu
                .azimuthal_equidistant(lat, lon)
                .ok_or_else(|| format!("geodesic to ({lat:.6}, {lon:.6}) did not converge"))?;
            worst = worst.max((x - ex).hypot(y - ey));
        }
    }
    Ok(worst)
}
