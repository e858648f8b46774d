//! GeoTIFF grids (`.tif`, `.tiff`), docs/terrain.md.
//!
//! Reads the single-band GeoTIFFs that GEBCO, EMODnet, NOAA and
//! `gdal_translate` produce into an [`AscGrid`], so the rest of the world
//! sees the same grid whatever the file format:
//!
//! - samples: `i8`, `u8`, `i16`, `u16`, `i32`, `u32`, `f32`, `f64`; striped
//!   or tiled; uncompressed, LZW or Deflate (with or without a horizontal
//!   predictor);
//! - NODATA: the `GDAL_NODATA` tag (42113, ASCII, e.g. `-9999` or `nan`);
//!   NaN and infinite samples are NODATA too;
//! - georeference: `ModelPixelScale` (33550) + `ModelTiepoint` (33922), or
//!   `ModelTransformation` (34264) without rotation or shear; the
//!   `GeoKeyDirectory` (34735) says whether the coordinates are projected
//!   (field units, normally metres) or geographic (degrees), and whether a
//!   tiepoint is a cell's corner (`PixelIsArea`, the default) or its centre
//!   (`PixelIsPoint`);
//! - rows are flipped so that row 0 is the south, as [`AscGrid`] wants.
//!
//! A projected grid must have square cells ([`AscGrid`] has one cell
//! size). A geographic grid is projected onto the WGS84 tangent plane at
//! its centre (local east/north, metres) and resampled bilinearly onto a
//! square grid; [`TangentPlane`] reports the origin and the projection's
//! worst position error over the grid against the ellipsoidal azimuthal
//! equidistant projection (exact distances and bearings from the origin).
//!
//! Every problem is a [`GridError::GeoTiff`] naming the file and the
//! reason; nothing here panics on file data.

use std::io::Cursor;
use std::path::Path;

use fleet_common::geom::v2;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::{TiffError, TiffFormatError};

use crate::asc::{AscGrid, GridError, MAX_CELLS};

/// Largest extent, in degrees of latitude or longitude, of a geographic
/// grid: beyond it a single tangent plane distorts too much.
pub const MAX_GEOGRAPHIC_SPAN_DEG: f64 = 20.0;

/// What the grid's coordinates were in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrsKind {
    /// Projected (or unspecified): coordinates in field units, taken as is.
    Projected,
    /// Geographic: degrees of longitude and latitude, projected on loading.
    Geographic,
}

/// How a geographic grid was put into metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentPlane {
    /// Latitude of the origin (0, 0), the centre of the source grid (degrees).
    pub origin_lat_deg: f64,
    /// Longitude of the origin (degrees east).
    pub origin_lon_deg: f64,
    /// The source cell's size at the origin, east and north (metres).
    pub source_cell_m: (f64, f64),
    /// Worst distance over the grid between a point's tangent-plane position
    /// and its position by exact geodesic distance and bearing from the
    /// origin (metres).
    pub projection_error_m: f64,
}

impl TangentPlane {
    /// (latitude, longitude) in degrees of the point (`x`, `y`) metres east
    /// and north of the origin on the plane; `None` beyond the limb.
    pub fn to_lat_lon(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        Enu::new(self.origin_lat_deg, self.origin_lon_deg).inverse(x, y)
    }

    /// (x, y) metres east and north of the origin of (`lat`, `lon`) degrees.
    pub fn to_xy(&self, lat: f64, lon: f64) -> (f64, f64) {
        Enu::new(self.origin_lat_deg, self.origin_lon_deg).forward(lat, lon)
    }
}

/// A GeoTIFF read into a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoTiffGrid {
    /// The grid, in field units (metres for a geographic source).
    pub grid: AscGrid,
    /// What the file's coordinates were.
    pub crs: CrsKind,
    /// The EPSG code of the file's CRS (`ProjectedCSTypeGeoKey` or
    /// `GeographicTypeGeoKey`), if it gave one.
    pub epsg: Option<u16>,
    /// For a geographic source, how it was projected.
    pub tangent_plane: Option<TangentPlane>,
}

/// Whether `path` names a GeoTIFF by its extension (`.tif`, `.tiff`, any case).
pub fn is_geotiff_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"))
}

/// Reads the GeoTIFF at `path`; the grid's name is the file stem.
///
/// # Errors
/// [`GridError::Io`] when the file cannot be read, otherwise
/// [`GridError::GeoTiff`] as [`decode`].
pub fn load(path: &Path) -> Result<GeoTiffGrid, GridError> {
    load_with_origin(path, None)
}

/// [`load`], a geographic grid projected about `origin` (latitude,
/// longitude in degrees) instead of its centre.
pub fn load_with_origin(path: &Path, origin: Option<[f64; 2]>) -> Result<GeoTiffGrid, GridError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| GridError::Io {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "grid".to_string());
    decode_with_origin(&bytes, &name, origin).map_err(|reason| GridError::GeoTiff {
        path: shown,
        reason,
    })
}

/// Decodes a GeoTIFF held in memory; `name` becomes the grid's name.
///
/// # Errors
/// The reason the bytes are not a usable GeoTIFF, as text (wrapped in a
/// [`GridError::GeoTiff`] with the path by [`load`]).
pub fn decode(bytes: &[u8], name: &str) -> Result<GeoTiffGrid, String> {
    decode_with_origin(bytes, name, None)
}

/// [`decode`] with the origin of a geographic grid's tangent plane.
pub fn decode_with_origin(
    bytes: &[u8],
    name: &str,
    origin_lat_lon: Option<[f64; 2]>,
) -> Result<GeoTiffGrid, String> {
    let limits = {
        let mut l = Limits::default();
        l.decoding_buffer_size = MAX_CELLS * 8;
        l.ifd_value_size = 64 << 20;
        l
    };
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(tiff_reason)?
        .with_limits(limits);
    let (width, height) = dec.dimensions().map_err(tiff_reason)?;
    let (ncols, nrows) = (width as usize, height as usize);
    if ncols == 0 || nrows == 0 {
        return Err(format!("empty image ({ncols} × {nrows} pixels)"));
    }
    let cells = ncols as u128 * nrows as u128;
    if cells > MAX_CELLS as u128 {
        return Err(format!(
            "{ncols} × {nrows} = {cells} cells exceeds the limit of {MAX_CELLS} cells"
        ));
    }
    let layout = Layout::read(&mut dec)?;
    let geo = Georef::read(&mut dec, ncols, nrows)?;
    let keys = GeoKeys::read(&mut dec)?;
    let nodata = read_nodata(&mut dec)?;

    let raw = dec.read_image().map_err(tiff_reason)?;
    let (values, is_f32) = to_f64(raw, layout)?;
    if values.len() != ncols * nrows {
        return Err(format!(
            "decoded {} samples, expected {} ({ncols} × {nrows}); is the file corrupt?",
            values.len(),
            ncols * nrows
        ));
    }
    // NODATA as the samples store it: an f32 band holds the marker rounded to f32.
    let nodata = nodata.map(|v| if is_f32 { v as f32 as f64 } else { v });
    let (values, nodata) = finite_nodata(values, nodata);
    let (values, origin, step) = orient(values, ncols, nrows, &geo, keys.point);

    match keys.kind {
        CrsKind::Projected => {
            let (dx, dy) = step;
            if (dx - dy).abs() > 1e-9 * dx.max(dy) {
                return Err(format!(
                    "non-square cells ({dx} × {dy} in x and y): the grid needs square \
                     cells; resample first, e.g. `gdal_warp -tr {s} {s} in.tif out.tif`",
                    s = dx.min(dy)
                ));
            }
            let grid = AscGrid::from_parts(ncols, nrows, dx, origin, nodata, values, name);
            Ok(GeoTiffGrid {
                grid,
                crs: CrsKind::Projected,
                epsg: keys.epsg,
                tangent_plane: None,
            })
        }
        CrsKind::Geographic => {
            let src = AscGrid::from_parts(ncols, nrows, 1.0, (0.0, 0.0), nodata, values, name);
            let (grid, plane) = project_geographic(&src, origin, step, name, origin_lat_lon)?;
            tracing::info!(
                grid = name,
                origin_lat_deg = plane.origin_lat_deg,
                origin_lon_deg = plane.origin_lon_deg,
                cellsize_m = grid.cellsize,
                ncols = grid.ncols,
                nrows = grid.nrows,
                projection_error_m = plane.projection_error_m,
                "geographic GeoTIFF projected onto the local tangent plane"
            );
            Ok(GeoTiffGrid {
                grid,
                crs: CrsKind::Geographic,
                epsg: keys.epsg,
                tangent_plane: Some(plane),
            })
        }
    }
}

/// A `tiff` crate error as a reason for the user.
fn tiff_reason(e: TiffError) -> String {
    match e {
        TiffError::FormatError(
            TiffFormatError::TiffSignatureNotFound | TiffFormatError::TiffSignatureInvalid,
        ) => "not a TIFF file (no `II*` or `MM*` signature); expected a GeoTIFF".into(),
        TiffError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            format!("the file is truncated ({e})")
        }
        TiffError::IoError(e) => format!("the file is truncated or corrupt ({e})"),
        TiffError::FormatError(e) => format!("corrupt or truncated TIFF: {e}"),
        TiffError::UnsupportedError(e) => format!("unsupported TIFF layout: {e}"),
        TiffError::LimitsExceeded => {
            format!("the image or a tag is too large (limit {MAX_CELLS} cells)")
        }
        e => format!("cannot decode the TIFF: {e}"),
    }
}

/// The sample layout, checked before any pixel is decoded.
#[derive(Debug, Clone, Copy)]
struct Layout {
    bits: u16,
    format: u16,
}

impl Layout {
    fn read(dec: &mut Decoder<Cursor<&[u8]>>) -> Result<Self, String> {
        let samples = tag_u16s(dec, Tag::SamplesPerPixel)?.map_or(1, |v| v[0]);
        if samples != 1 {
            return Err(format!(
                "{samples} bands (SamplesPerPixel = {samples}): only single-band grids \
                 are read; extract one band, e.g. `gdal_translate -b 1 in.tif out.tif`"
            ));
        }
        let bits = tag_u16s(dec, Tag::BitsPerSample)?.map_or(1, |v| v[0]);
        let format = tag_u16s(dec, Tag::SampleFormat)?.map_or(1, |v| v[0]);
        let ok = match format {
            1 | 2 => matches!(bits, 8 | 16 | 32),
            3 => matches!(bits, 32 | 64),
            _ => false,
        };
        if !ok {
            let kind = match format {
                1 => "unsigned integer",
                2 => "signed integer",
                3 => "floating-point",
                4 => "untyped (void)",
                5 => "complex integer",
                6 => "complex floating-point",
                _ => "unknown",
            };
            return Err(format!(
                "unsupported sample format: {bits}-bit {kind} (SampleFormat = {format}, \
                 BitsPerSample = {bits}); supported: 8/16/32-bit integers, \
                 32/64-bit floats"
            ));
        }
        Ok(Layout { bits, format })
    }
}

/// A tag's values as `u16`s, `None` when absent; an empty list is an error.
fn tag_u16s(dec: &mut Decoder<Cursor<&[u8]>>, tag: Tag) -> Result<Option<Vec<u16>>, String> {
    let name = format!("{tag:?}");
    match dec.find_tag(tag).map_err(tiff_reason)? {
        None => Ok(None),
        Some(v) => {
            let v = v.into_u16_vec().map_err(|e| format!("tag {name}: {e}"))?;
            if v.is_empty() {
                return Err(format!("tag {name} is empty"));
            }
            Ok(Some(v))
        }
    }
}

/// A tag's values as `f64`s, `None` when absent.
fn tag_f64s(
    dec: &mut Decoder<Cursor<&[u8]>>,
    tag: u16,
    name: &str,
) -> Result<Option<Vec<f64>>, String> {
    match dec.find_tag(Tag::Unknown(tag)).map_err(tiff_reason)? {
        None => Ok(None),
        Some(v) => v
            .into_f64_vec()
            .map(Some)
            .map_err(|e| format!("tag {name} ({tag}) is not a list of numbers: {e}")),
    }
}

/// The affine map from raster (column, row) coordinates, with (0, 0) the
/// north-west corner of the first pixel, to model coordinates:
/// `x = x_at + dx·(i − i_at)`, `y = y_at + dy·(j − j_at)`.
#[derive(Debug, Clone, Copy)]
struct Georef {
    i_at: f64,
    j_at: f64,
    x_at: f64,
    y_at: f64,
    dx: f64,
    dy: f64,
}

const SCALE_TAG: u16 = 33550;
const TIEPOINT_TAG: u16 = 33922;
const TRANSFORM_TAG: u16 = 34264;
const GEOKEYS_TAG: u16 = 34735;
const NODATA_TAG: u16 = 42113;

impl Georef {
    fn read(dec: &mut Decoder<Cursor<&[u8]>>, ncols: usize, nrows: usize) -> Result<Self, String> {
        let scale = tag_f64s(dec, SCALE_TAG, "ModelPixelScale")?;
        let tie = tag_f64s(dec, TIEPOINT_TAG, "ModelTiepoint")?;
        let transform = tag_f64s(dec, TRANSFORM_TAG, "ModelTransformation")?;
        let g = match (scale, tie, transform) {
            (Some(s), Some(t), _) => {
                if s.len() < 2 {
                    return Err(format!(
                        "ModelPixelScale (33550) has {} values, expected 3",
                        s.len()
                    ));
                }
                if t.len() < 6 || t.len() % 6 != 0 {
                    return Err(format!(
                        "ModelTiepoint (33922) has {} values, expected 6",
                        t.len()
                    ));
                }
                if t.len() > 6 {
                    tracing::warn!(
                        tiepoints = t.len() / 6,
                        "GeoTIFF with several tiepoints and a pixel scale: using the first"
                    );
                }
                Georef {
                    i_at: t[0],
                    j_at: t[1],
                    x_at: t[3],
                    y_at: t[4],
                    dx: s[0],
                    dy: -s[1],
                }
            }
            (None, Some(t), None) if t.len() > 6 => {
                return Err(format!(
                    "{} tiepoints (ground control points) and no ModelPixelScale: the grid \
                     is not regular; warp it first, e.g. `gdalwarp in.tif out.tif`",
                    t.len() / 6
                ))
            }
            (_, _, Some(m)) => {
                if m.len() != 16 {
                    return Err(format!(
                        "ModelTransformation (34264) has {} values, expected 16",
                        m.len()
                    ));
                }
                if m[1] != 0.0 || m[4] != 0.0 {
                    return Err(format!(
                        "ModelTransformation (34264) rotates or shears the grid \
                         (terms {} and {}): only north-up grids are read; warp it first, \
                         e.g. `gdalwarp in.tif out.tif`",
                        m[1], m[4]
                    ));
                }
                Georef {
                    i_at: 0.0,
                    j_at: 0.0,
                    x_at: m[3],
                    y_at: m[7],
                    dx: m[0],
                    dy: m[5],
                }
            }
            (s, t, None) => {
                let has = match (s.is_some(), t.is_some()) {
                    (true, false) => " (ModelPixelScale without ModelTiepoint)",
                    (false, true) => " (ModelTiepoint without ModelPixelScale)",
                    _ => "",
                };
                return Err(format!(
                    "no georeference{has}: expected ModelPixelScale (33550) + \
                     ModelTiepoint (33922), or ModelTransformation (34264); is this a \
                     plain image? Georeference it, e.g. `gdal_translate -a_ullr ulx uly \
                     lrx lry -a_srs EPSG:32610 in.tif out.tif`"
                ));
            }
        };
        let all = [g.i_at, g.j_at, g.x_at, g.y_at, g.dx, g.dy];
        if all.iter().any(|v| !v.is_finite()) || g.dx == 0.0 || g.dy == 0.0 {
            return Err(format!(
                "unusable georeference: cell size {} × {} (must be non-zero), \
                 tiepoint raster ({}, {}) at model ({}, {})",
                g.dx, -g.dy, g.i_at, g.j_at, g.x_at, g.y_at
            ));
        }
        let far = |v: f64| v.abs() > 1e15;
        if far(g.x_at) || far(g.y_at) || far(g.dx * ncols as f64) || far(g.dy * nrows as f64) {
            return Err("unusable georeference: coordinates beyond 10¹⁵".into());
        }
        Ok(g)
    }
}

/// What the GeoKeyDirectory says.
#[derive(Debug, Clone, Copy)]
struct GeoKeys {
    kind: CrsKind,
    /// `PixelIsPoint`: a tiepoint is a cell centre.
    point: bool,
    epsg: Option<u16>,
}

impl GeoKeys {
    fn read(dec: &mut Decoder<Cursor<&[u8]>>) -> Result<Self, String> {
        let Some(dir) = tag_u16s(dec, Tag::Unknown(GEOKEYS_TAG))? else {
            tracing::warn!("GeoTIFF without a GeoKeyDirectory: coordinates taken as metres");
            return Ok(GeoKeys {
                kind: CrsKind::Projected,
                point: false,
                epsg: None,
            });
        };
        let bad = |why: &str| format!("GeoKeyDirectory (34735) is malformed: {why}");
        if dir.len() < 4 {
            return Err(bad("shorter than its 4-value header"));
        }
        let n = dir[3] as usize;
        if dir.len() < 4 + 4 * n {
            return Err(bad(&format!(
                "{n} keys declared but {} values present",
                dir.len()
            )));
        }
        // Keys stored in the directory itself (location 0), by id.
        let key = |id: u16| {
            dir[4..4 + 4 * n]
                .chunks_exact(4)
                .find(|k| k[0] == id && k[1] == 0)
                .map(|k| k[3])
        };
        let model = key(1024);
        let raster = key(1025);
        let geographic_cs = key(2048);
        let projected_cs = key(3072);
        let kind = match model {
            Some(1) => CrsKind::Projected,
            Some(2) => CrsKind::Geographic,
            Some(3) => {
                return Err(
                    "geocentric CRS (GTModelTypeGeoKey = 3): expected a projected \
                            (metres) or geographic (degrees) grid"
                        .into(),
                )
            }
            _ if projected_cs.is_none() && geographic_cs.is_some() => CrsKind::Geographic,
            _ => {
                tracing::warn!(
                    model_type = model,
                    "GeoTIFF without a projected or geographic model type: \
                     coordinates taken as metres"
                );
                CrsKind::Projected
            }
        };
        if let (CrsKind::Projected, Some(u)) = (kind, key(3076)) {
            if u != 9001 {
                tracing::warn!(
                    linear_units = u,
                    "projected GeoTIFF not in metres (ProjLinearUnitsGeoKey ≠ 9001): \
                     coordinates taken as field units"
                );
            }
        }
        if let (CrsKind::Geographic, Some(u)) = (kind, key(2054)) {
            if u != 9102 {
                return Err(format!(
                    "geographic GeoTIFF with angular unit {u} (GeogAngularUnitsGeoKey): \
                     only degrees (9102) are read"
                ));
            }
        }
        let point = match raster {
            None | Some(1) => false,
            Some(2) => true,
            Some(v) => {
                return Err(format!(
                    "GTRasterTypeGeoKey (1025) = {v} is neither PixelIsArea (1) nor \
                     PixelIsPoint (2)"
                ))
            }
        };
        let epsg = match kind {
            CrsKind::Projected => projected_cs,
            CrsKind::Geographic => geographic_cs,
        }
        .filter(|&c| c != 0 && c != 32767);
        Ok(GeoKeys { kind, point, epsg })
    }
}

/// The `GDAL_NODATA` tag's value, if any.
fn read_nodata(dec: &mut Decoder<Cursor<&[u8]>>) -> Result<Option<f64>, String> {
    let Some(v) = dec
        .find_tag(Tag::Unknown(NODATA_TAG))
        .map_err(tiff_reason)?
    else {
        return Ok(None);
    };
    let text = v
        .into_string()
        .map_err(|e| format!("GDAL_NODATA (42113) is not ASCII text: {e}"))?;
    let t = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
    if t.is_empty() {
        return Ok(None);
    }
    let v = match t.to_ascii_lowercase().as_str() {
        "nan" | "-nan" | "+nan" => f64::NAN,
        _ => t.parse::<f64>().map_err(|_| {
            let shown: String = t.chars().take(40).flat_map(char::escape_debug).collect();
            format!("GDAL_NODATA (42113) `{shown}` is not a number")
        })?,
    };
    Ok(Some(v))
}

/// The decoded samples as `f64`, and whether they were `f32`.
fn to_f64(raw: DecodingResult, layout: Layout) -> Result<(Vec<f64>, bool), String> {
    fn conv<T: Copy + Into<f64>>(v: Vec<T>) -> Vec<f64> {
        v.into_iter().map(Into::into).collect()
    }
    Ok(match raw {
        DecodingResult::U8(v) => (conv(v), false),
        DecodingResult::I8(v) => (conv(v), false),
        DecodingResult::U16(v) => (conv(v), false),
        DecodingResult::I16(v) => (conv(v), false),
        DecodingResult::U32(v) => (conv(v), false),
        DecodingResult::I32(v) => (conv(v), false),
        DecodingResult::F32(v) => (conv(v), true),
        DecodingResult::F64(v) => (v, false),
        _ => {
            return Err(format!(
                "unsupported sample format: {}-bit (SampleFormat = {})",
                layout.bits, layout.format
            ))
        }
    })
}

/// Makes NODATA a finite marker: NaN and infinite samples (and a NaN
/// `GDAL_NODATA`) become the marker, which is the given value if finite,
/// otherwise -9999 or, if a sample holds that, a value below every sample.
fn finite_nodata(mut values: Vec<f64>, nodata: Option<f64>) -> (Vec<f64>, Option<f64>) {
    if let Some(v) = nodata.filter(|v| v.is_finite()) {
        if values.iter().all(|x| x.is_finite()) {
            return (values, Some(v));
        }
    } else if values.iter().all(|x| x.is_finite()) {
        // A NaN/infinite marker no sample holds: no NODATA at all.
        return (values, None);
    }
    let marker = match nodata.filter(|v| v.is_finite()) {
        Some(v) => v,
        None => {
            let lowest = values
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold(f64::INFINITY, f64::min);
            if values.contains(&-9999.0) {
                (lowest - 1.0).floor()
            } else {
                -9999.0
            }
        }
    };
    for x in &mut values {
        if !x.is_finite() {
            *x = marker;
        }
    }
    (values, Some(marker))
}

/// Puts the samples south-first and west-first and finds the centre of the
/// south-west cell and the (positive) cell steps in x and y.
fn orient(
    values: Vec<f64>,
    ncols: usize,
    nrows: usize,
    g: &Georef,
    point: bool,
) -> (Vec<f64>, (f64, f64), (f64, f64)) {
    // Raster coordinate of a pixel's centre relative to its index.
    let off = if point { 0.0 } else { 0.5 };
    let (flip_x, flip_y) = (g.dx < 0.0, g.dy < 0.0);
    // Index of the westmost column and the southmost row in the file.
    let west = if flip_x { ncols - 1 } else { 0 };
    let south = if flip_y { nrows - 1 } else { 0 };
    let edge = |at_model: f64, step: f64, at_raster: f64, index: usize, flip: bool| {
        // The outer edge of the extreme cell (its corner for PixelIsArea),
        // then half a cell in: the same arithmetic as an ESRI `xllcorner`.
        let outer = if flip {
            index as f64 + 1.0
        } else {
            index as f64
        };
        let corner = at_model + step * (outer + off - 0.5 - at_raster);
        corner + 0.5 * step.abs()
    };
    let x0 = edge(g.x_at, g.dx, g.i_at, west, flip_x);
    let y0 = edge(g.y_at, g.dy, g.j_at, south, flip_y);
    let values = if flip_x || flip_y {
        let mut out = Vec::with_capacity(values.len());
        for r in 0..nrows {
            let src_row = if flip_y { nrows - 1 - r } else { r };
            let row = &values[src_row * ncols..(src_row + 1) * ncols];
            if flip_x {
                out.extend(row.iter().rev());
            } else {
                out.extend_from_slice(row);
            }
        }
        out
    } else {
        values
    };
    (values, (x0, y0), (g.dx.abs(), g.dy.abs()))
}

// --- Geographic grids ----------------------------------------------------

/// WGS84 semi-major axis (m).
const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared.
const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// The WGS84 tangent plane at (`lat0`, `lon0`): east and north in metres of
/// the orthogonal projection of a point of the ellipsoid onto the plane
/// tangent at the origin (local ENU with the up component dropped).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Enu {
    lat0: f64,
    lon0: f64,
    sin0: f64,
    cos0: f64,
    /// The origin in the frame rotated so that its longitude is 0.
    o: [f64; 3],
}

impl Enu {
    /// The plane at (`lat0_deg`, `lon0_deg`).
    pub(crate) fn new(lat0_deg: f64, lon0_deg: f64) -> Self {
        let lat0 = lat0_deg.to_radians();
        let (sin0, cos0) = lat0.sin_cos();
        let n0 = WGS84_A / (1.0 - WGS84_E2 * sin0 * sin0).sqrt();
        Enu {
            lat0: lat0_deg,
            lon0: lon0_deg,
            sin0,
            cos0,
            o: [n0 * cos0, 0.0, n0 * (1.0 - WGS84_E2) * sin0],
        }
    }

    /// (east, north) of (`lat_deg`, `lon_deg`).
    pub(crate) fn forward(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let (s, c) = lat_deg.to_radians().sin_cos();
        let (sl, cl) = wrap_deg(lon_deg - self.lon0).to_radians().sin_cos();
        let n = WGS84_A / (1.0 - WGS84_E2 * s * s).sqrt();
        let p = [n * c * cl, n * c * sl, n * (1.0 - WGS84_E2) * s];
        let d = [p[0] - self.o[0], p[1], p[2] - self.o[2]];
        (d[1], -self.sin0 * d[0] + self.cos0 * d[2])
    }

    /// (lat, lon) in degrees of the ellipsoid point that projects to
    /// (`east`, `north`) on the origin's side; `None` beyond the limb.
    pub(crate) fn inverse(&self, east: f64, north: f64) -> Option<(f64, f64)> {
        let (a2, b2) = (WGS84_A * WGS84_A, WGS84_A * WGS84_A * (1.0 - WGS84_E2));
        let q = |u: [f64; 3], v: [f64; 3]| (u[0] * v[0] + u[1] * v[1]) / a2 + u[2] * v[2] / b2;
        let w = [-north * self.sin0, east, north * self.cos0];
        let up = [self.cos0, 0.0, self.sin0];
        let p = [self.o[0] + w[0], w[1], self.o[2] + w[2]];
        // q(O + w + t·up) = 1 with q(O) = 1: a t² + b t + c = 0.
        let a = q(up, up);
        let b = 2.0 * q(p, up);
        let c = 2.0 * q(self.o, w) + q(w, w);
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 || !disc.is_finite() {
            return None;
        }
        let t = -2.0 * c / (b + disc.sqrt());
        let x = [p[0] + t * up[0], p[1], p[2] + t * up[2]];
        let lon = wrap_deg(self.lon0 + x[1].atan2(x[0]).to_degrees());
        let lat = x[2].atan2((1.0 - WGS84_E2) * x[0].hypot(x[1])).to_degrees();
        Some((lat, lon))
    }

    /// The position of (`lat_deg`, `lon_deg`) in the ellipsoidal azimuthal
    /// equidistant projection at the origin: geodesic distance `s` along
    /// bearing `α`, as (s·sin α, s·cos α); `None` if Vincenty's iteration
    /// fails (near-antipodal points only).
    pub(crate) fn azimuthal_equidistant(&self, lat_deg: f64, lon_deg: f64) -> Option<(f64, f64)> {
        let (s, az) = vincenty_inverse(self.lat0, self.lon0, lat_deg, lon_deg)?;
        Some((s * az.sin(), s * az.cos()))
    }
}

/// `d` wrapped into (-180, 180].
fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Vincenty's inverse geodesic problem on WGS84: distance (m) and initial
/// bearing (radians clockwise from north) from point 1 to point 2.
fn vincenty_inverse(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> Option<(f64, f64)> {
    let f = WGS84_F;
    let b = WGS84_A * (1.0 - f);
    let l = wrap_deg(lon2 - lon1).to_radians();
    let u1 = ((1.0 - f) * lat1.to_radians().tan()).atan();
    let u2 = ((1.0 - f) * lat2.to_radians().tan()).atan();
    let (su1, cu1) = u1.sin_cos();
    let (su2, cu2) = u2.sin_cos();
    let mut lambda = l;
    for _ in 0..200 {
        let (sl, cl) = lambda.sin_cos();
        let sin_sigma = ((cu2 * sl).powi(2) + (cu1 * su2 - su1 * cu2 * cl).powi(2)).sqrt();
        if sin_sigma == 0.0 {
            return Some((0.0, 0.0));
        }
        let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
        let sigma = sin_sigma.atan2(cos_sigma);
        let sin_alpha = cu1 * cu2 * sl / sin_sigma;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        let cos_2sm = if cos2_alpha != 0.0 {
            cos_sigma - 2.0 * su1 * su2 / cos2_alpha
        } else {
            0.0
        };
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let prev = lambda;
        lambda = l
            + (1.0 - c)
                * f
                * sin_alpha
                * (sigma
                    + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        if (lambda - prev).abs() < 1e-13 {
            let u_sq = cos2_alpha * (WGS84_A * WGS84_A - b * b) / (b * b);
            let big_a =
                1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
            let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
            let d_sigma = big_b
                * sin_sigma
                * (cos_2sm
                    + big_b / 4.0
                        * (cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * sin_sigma * sin_sigma)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            let s = b * big_a * (sigma - d_sigma);
            let (sl, cl) = lambda.sin_cos();
            let az = (cu2 * sl).atan2(cu1 * su2 - su1 * cu2 * cl);
            return Some((s, az));
        }
    }
    None
}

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
    let (lat0, lon0) = match origin {
        None => (lat_s + 0.5 * span_lat, wrap_deg(lon_w + 0.5 * span_lon)),
        Some([lat, lon]) => {
            // Near the grid: the plane's error grows with the square of the
            // distance from the origin.
            let inside_lat = (lat_s - span_lat..=lat_n + span_lat).contains(&lat);
            let dl = wrap_deg(lon - (lon_w + 0.5 * span_lon)).abs();
            if !(lat.is_finite() && lon.is_finite() && inside_lat && dl <= span_lon.max(1e-9) * 1.5)
            {
                return Err(format!(
                    "origin ({lat}, {lon}) is not on or next to the grid (latitude {lat_s:.6} to \
                     {lat_n:.6}, longitude {lon_w:.6} to {:.6})",
                    lon_w + span_lon
                ));
            }
            (lat, wrap_deg(lon))
        }
    };
    let enu = Enu::new(lat0, lon0);
    let lon_e = lon_w + span_lon;

    // The source's metric spacing at the origin: the output's cell is the finer.
    let s0 = lat0.to_radians().sin();
    let w = (1.0 - WGS84_E2 * s0 * s0).sqrt();
    let n0 = WGS84_A / w;
    let m0 = WGS84_A * (1.0 - WGS84_E2) / (w * w * w);
    let sx = n0 * lat0.to_radians().cos() * dlon.to_radians();
    let sy = m0 * dlat.to_radians();
    let cs = sx.min(sy);
    if !(cs.is_finite() && cs > 0.0) {
        return Err(format!(
            "geographic grid at latitude {lat0:.6} has a degenerate cell \
             ({sx} m × {sy} m)"
        ));
    }

    // The largest axis-aligned rectangle inside the projected centres:
    // each bound is the innermost point of its edge, sampled densely.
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
            let u = ((lon0 + wrap_deg(lon - lon0) - lon_w) / dlon).clamp(0.0, umax);
            let v = ((lat - lat_s) / dlat).clamp(0.0, vmax);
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
    let mut grid = AscGrid::from_parts(ncols, nrows, cs, (x0, y0), marker, values, name);

    // Worst position error against the azimuthal equidistant projection,
    // over a lattice that includes the corners and edges.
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
    let plane = TangentPlane {
        origin_lat_deg: lat0,
        origin_lon_deg: lon0,
        source_cell_m: (sx, sy),
        projection_error_m: worst,
    };
    grid.plane = Some(plane);
    Ok((grid, plane))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiff::encoder::colortype::{self, ColorType};
    use tiff::encoder::compression::{CompressionAlgorithm, Deflate, Lzw};
    use tiff::encoder::{Compression, DeflateLevel, Predictor, TiffEncoder, TiffValue};

    /// The GeoTIFF tags a test file carries.
    #[derive(Clone, Default)]
    struct Geo {
        scale: Option<Vec<f64>>,
        tiepoint: Option<Vec<f64>>,
        transform: Option<Vec<f64>>,
        keys: Option<Vec<u16>>,
        nodata: Option<&'static str>,
        /// Tags written last, overriding the encoder's own.
        extra: Vec<(u16, Vec<u16>)>,
        /// The same, as LONG values.
        extra32: Vec<(u16, Vec<u32>)>,
    }

    /// A GeoKeyDirectory with the given (id, value) keys.
    fn keys(entries: &[(u16, u16)]) -> Vec<u16> {
        let mut v = vec![1, 1, 0, entries.len() as u16];
        for &(id, value) in entries {
            v.extend([id, 0, 1, value]);
        }
        v
    }

    fn projected(raster: u16) -> Vec<u16> {
        keys(&[(1024, 1), (1025, raster), (3072, 32610)])
    }

    fn geographic(raster: u16) -> Vec<u16> {
        keys(&[(1024, 2), (1025, raster), (2048, 4326), (2054, 9102)])
    }

    /// Corner (x, y) of the north-west cell and a square cell size.
    fn north_up(x: f64, y: f64, cs: f64, keys: Vec<u16>) -> Geo {
        Geo {
            scale: Some(vec![cs, cs, 0.0]),
            tiepoint: Some(vec![0.0, 0.0, 0.0, x, y, 0.0]),
            keys: Some(keys),
            ..Geo::default()
        }
    }

    impl Geo {
        fn write<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
            &self,
            dir: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
        ) {
            if let Some(v) = &self.scale {
                dir.write_tag(Tag::Unknown(SCALE_TAG), &v[..]).unwrap();
            }
            if let Some(v) = &self.tiepoint {
                dir.write_tag(Tag::Unknown(TIEPOINT_TAG), &v[..]).unwrap();
            }
            if let Some(v) = &self.transform {
                dir.write_tag(Tag::Unknown(TRANSFORM_TAG), &v[..]).unwrap();
            }
            if let Some(v) = &self.keys {
                dir.write_tag(Tag::Unknown(GEOKEYS_TAG), &v[..]).unwrap();
            }
            if let Some(s) = self.nodata {
                dir.write_tag(Tag::Unknown(NODATA_TAG), s).unwrap();
            }
            for (tag, v) in &self.extra {
                dir.write_tag(Tag::Unknown(*tag), &v[..]).unwrap();
            }
            for (tag, v) in &self.extra32 {
                dir.write_tag(Tag::Unknown(*tag), &v[..]).unwrap();
            }
        }
    }

    /// A striped GeoTIFF written by the `tiff` encoder, rows north first.
    fn striped<C: ColorType>(
        w: u32,
        h: u32,
        data: &[C::Inner],
        compression: Compression,
        predictor: Predictor,
        geo: &Geo,
    ) -> Vec<u8>
    where
        [C::Inner]: TiffValue,
    {
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf)
            .unwrap()
            .with_compression(compression)
            .with_predictor(predictor);
        let mut img = enc.new_image::<C>(w, h).unwrap();
        img.rows_per_strip(2).unwrap(); // several strips
        geo.write(img.encoder());
        img.write_data(data).unwrap();
        buf.into_inner()
    }

    #[derive(Clone, Copy, Debug)]
    enum Comp {
        None,
        Lzw,
        Deflate,
    }

    /// A tiled f32 GeoTIFF assembled with the encoder's low-level directory
    /// API (the image encoder writes strips only).
    fn tiled_f32(w: u32, h: u32, tile: u32, data: &[f32], comp: Comp, geo: &Geo) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut dir = enc.image_directory().unwrap();
        let (across, down) = (w.div_ceil(tile), h.div_ceil(tile));
        let (mut offsets, mut counts) = (Vec::new(), Vec::new());
        for ty in 0..down {
            for tx in 0..across {
                let mut raw = Vec::new();
                for r in 0..tile {
                    for c in 0..tile {
                        let (x, y) = (tx * tile + c, ty * tile + r);
                        let v = if x < w && y < h {
                            data[(y * w + x) as usize]
                        } else {
                            0.0
                        };
                        raw.extend_from_slice(&v.to_ne_bytes());
                    }
                }
                let mut out = Vec::new();
                match comp {
                    Comp::None => out = raw,
                    Comp::Lzw => {
                        Lzw.write_to(&mut out, &raw).unwrap();
                    }
                    Comp::Deflate => {
                        Deflate::default().write_to(&mut out, &raw).unwrap();
                    }
                }
                offsets.push(dir.write_data(&out[..]).unwrap() as u32);
                counts.push(out.len() as u32);
            }
        }
        let method: u16 = match comp {
            Comp::None => 1,
            Comp::Lzw => 5,
            Comp::Deflate => 8,
        };
        dir.write_tag(Tag::ImageWidth, w).unwrap();
        dir.write_tag(Tag::ImageLength, h).unwrap();
        dir.write_tag(Tag::BitsPerSample, 32u16).unwrap();
        dir.write_tag(Tag::Compression, method).unwrap();
        dir.write_tag(Tag::PhotometricInterpretation, 1u16).unwrap();
        dir.write_tag(Tag::SamplesPerPixel, 1u16).unwrap();
        dir.write_tag(Tag::SampleFormat, 3u16).unwrap();
        dir.write_tag(Tag::TileWidth, tile).unwrap();
        dir.write_tag(Tag::TileLength, tile).unwrap();
        dir.write_tag(Tag::TileOffsets, &offsets[..]).unwrap();
        dir.write_tag(Tag::TileByteCounts, &counts[..]).unwrap();
        geo.write(&mut dir);
        dir.finish().unwrap();
        buf.into_inner()
    }

    /// A field value for file row `r` (from the north) and column `c`.
    fn field(c: u32, r: u32) -> f64 {
        (7 * c + 3 * r) as f64 % 97.0
    }

    fn data<T>(w: u32, h: u32, f: impl Fn(f64) -> T) -> Vec<T> {
        (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| f(field(c, r)))
            .collect()
    }

    /// Every cell of `g` holds `field` of the file cell it came from.
    fn assert_field(g: &AscGrid, w: u32, h: u32) {
        assert_eq!((g.ncols, g.nrows), (w as usize, h as usize));
        for r in 0..h {
            for c in 0..w {
                let south = (h - 1 - r) as usize;
                assert_eq!(g.get(c as usize, south), Some(field(c, r)), "({c}, {r})");
            }
        }
    }

    fn ok(bytes: &[u8]) -> GeoTiffGrid {
        decode(bytes, "t").unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn u8_striped_uncompressed_pixel_is_area() {
        let (w, h) = (5, 4);
        let geo = north_up(1000.0, 2000.0, 10.0, projected(1));
        let b = striped::<colortype::Gray8>(
            w,
            h,
            &data(w, h, |v| v as u8),
            Compression::Uncompressed,
            Predictor::None,
            &geo,
        );
        let t = ok(&b);
        assert_eq!(t.crs, CrsKind::Projected);
        assert_eq!(t.epsg, Some(32610));
        assert_eq!(t.tangent_plane, None);
        let g = &t.grid;
        assert_field(g, w, h);
        // Corner at (1000, 2000) is the NW cell's corner: SW centre half a cell in.
        assert_eq!(
            (g.cellsize, g.x0, g.y0),
            (10.0, 1005.0, 2000.0 - 40.0 + 5.0)
        );
        assert_eq!(g.nodata, None);
        assert_eq!(g.name, "t");
    }

    #[test]
    fn every_integer_type_and_float_type_reads() {
        let (w, h) = (3, 5);
        let geo = north_up(0.0, 50.0, 10.0, projected(1));
        let c = Compression::Uncompressed;
        let p = Predictor::None;
        let files = [
            striped::<colortype::GrayI8>(w, h, &data(w, h, |v| v as i8), c, p, &geo),
            striped::<colortype::Gray16>(w, h, &data(w, h, |v| v as u16), c, p, &geo),
            striped::<colortype::GrayI16>(w, h, &data(w, h, |v| v as i16), c, p, &geo),
            striped::<colortype::Gray32>(w, h, &data(w, h, |v| v as u32), c, p, &geo),
            striped::<colortype::GrayI32>(w, h, &data(w, h, |v| v as i32), c, p, &geo),
            striped::<colortype::Gray32Float>(w, h, &data(w, h, |v| v as f32), c, p, &geo),
            striped::<colortype::Gray64Float>(w, h, &data(w, h, |v| v), c, p, &geo),
        ];
        for b in &files {
            let g = ok(b).grid;
            assert_field(&g, w, h);
            assert_eq!((g.x0, g.y0), (5.0, 5.0));
        }
    }

    #[test]
    fn i16_lzw_with_predictor_nodata_and_pixel_is_point() {
        let (w, h) = (6, 5);
        let mut vals = data(w, h, |v| v as i16 - 40);
        vals[0] = -32768; // the north-west cell
        let geo = Geo {
            nodata: Some("-32768"),
            ..north_up(100.0, 200.0, 2.0, projected(2))
        };
        let b = striped::<colortype::GrayI16>(
            w,
            h,
            &vals,
            Compression::Lzw,
            Predictor::Horizontal,
            &geo,
        );
        let g = ok(&b).grid;
        assert_eq!(g.nodata, Some(-32768.0));
        assert_eq!(g.get(0, 4), None);
        assert_eq!(g.get(1, 4), Some(field(1, 0) - 40.0));
        assert_eq!(g.get(5, 0), Some(field(5, 4) - 40.0));
        // PixelIsPoint: the tiepoint is the NW cell's centre.
        assert_eq!((g.x0, g.y0, g.cellsize), (100.0, 200.0 - 8.0, 2.0));
        assert_eq!(g.cell_center(0, 4), v2(100.0, 200.0));
    }

    #[test]
    fn f32_deflate_with_nan_nodata() {
        let (w, h) = (4, 4);
        let mut vals = data(w, h, |v| v as f32 + 0.25);
        vals[5] = f32::NAN; // row 1 from the north, column 1
        let geo = Geo {
            nodata: Some("nan"),
            ..north_up(0.0, 40.0, 10.0, projected(1))
        };
        let b = striped::<colortype::Gray32Float>(
            w,
            h,
            &vals,
            Compression::Deflate(DeflateLevel::Best),
            Predictor::None,
            &geo,
        );
        let g = ok(&b).grid;
        assert_eq!(g.nodata, Some(-9999.0));
        assert_eq!(g.get(1, 2), None);
        assert_eq!(g.get(0, 0), Some(field(0, 3) + 0.25));
        assert_eq!(g.min_max().map(|m| m.0), Some(0.25));
    }

    #[test]
    fn f32_nodata_is_compared_at_f32_precision() {
        let (w, h) = (2, 2);
        let vals = [-99999.9_f32, 1.0, 2.0, 3.0];
        let geo = Geo {
            nodata: Some("-99999.9"),
            ..north_up(0.0, 20.0, 10.0, projected(1))
        };
        let b = striped::<colortype::Gray32Float>(
            w,
            h,
            &vals,
            Compression::Uncompressed,
            Predictor::None,
            &geo,
        );
        let g = ok(&b).grid;
        assert_eq!(g.get(0, 1), None);
        assert_eq!(g.min_max(), Some((1.0, 3.0)));
    }

    #[test]
    fn f64_model_transformation_north_up_and_south_up() {
        let (w, h) = (3, 4);
        let vals = data(w, h, |v| v * 0.5);
        #[rustfmt::skip]
        let m = vec![
            25.0, 0.0, 0.0, -500.0,
            0.0, -25.0, 0.0, 800.0,
            0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 1.0,
        ];
        let geo = Geo {
            transform: Some(m.clone()),
            keys: Some(projected(1)),
            ..Geo::default()
        };
        let c = Compression::Uncompressed;
        let b = striped::<colortype::Gray64Float>(w, h, &vals, c, Predictor::None, &geo);
        let g = ok(&b).grid;
        assert_eq!(
            (g.cellsize, g.x0, g.y0),
            (25.0, -487.5, 800.0 - 100.0 + 12.5)
        );
        assert_eq!(g.get(2, 3), Some(field(2, 0) * 0.5));
        // South-up: row 0 of the file is the south.
        let mut m2 = m;
        m2[5] = 25.0;
        m2[7] = 700.0;
        let geo = Geo {
            transform: Some(m2),
            ..geo
        };
        let b = striped::<colortype::Gray64Float>(w, h, &vals, c, Predictor::None, &geo);
        let g = ok(&b).grid;
        assert_eq!((g.x0, g.y0), (-487.5, 712.5));
        assert_eq!(g.get(2, 0), Some(field(2, 0) * 0.5));
        assert_eq!(g.get(1, 3), Some(field(1, 3) * 0.5));
    }

    #[test]
    fn tiled_uncompressed_lzw_and_deflate() {
        // 16 × 16 tiles (the TIFF rule) over a 20 × 18 grid: partial edge tiles.
        let (w, h) = (20, 18);
        let vals = data(w, h, |v| v as f32);
        let geo = Geo {
            nodata: Some("-9999"),
            ..north_up(0.0, 180.0, 10.0, projected(1))
        };
        for comp in [Comp::None, Comp::Lzw, Comp::Deflate] {
            let b = tiled_f32(w, h, 16, &vals, comp, &geo);
            let g = decode(&b, "t")
                .unwrap_or_else(|e| panic!("{comp:?}: {e}"))
                .grid;
            assert_field(&g, w, h);
            assert_eq!((g.x0, g.y0, g.nodata), (5.0, 5.0, Some(-9999.0)));
        }
    }

    /// The message of decoding `bytes`, which must fail.
    fn err(bytes: &[u8]) -> String {
        match decode(bytes, "t") {
            Ok(_) => panic!("decoded a bad file"),
            Err(e) => e,
        }
    }

    fn small_f32(geo: &Geo) -> Vec<u8> {
        let (w, h) = (4, 3);
        striped::<colortype::Gray32Float>(
            w,
            h,
            &data(w, h, |v| v as f32),
            Compression::Uncompressed,
            Predictor::None,
            geo,
        )
    }

    #[test]
    fn not_a_tiff_truncated_and_empty_are_errors() {
        for junk in [
            &b""[..],
            b"ncols 3\nnrows 2\n",
            b"\x89PNG\r\n\x1a\n",
            b"II*",
        ] {
            let e = err(junk);
            assert!(e.contains("not a TIFF") || e.contains("truncated"), "{e}");
        }
        assert!(err(b"\x89PNG\r\n\x1a\n").contains("not a TIFF"));
        let good = small_f32(&north_up(0.0, 30.0, 10.0, projected(1)));
        ok(&good);
        // Cut anywhere: an error, never a panic.
        for len in 0..good.len() {
            let _ = err(&good[..len]);
        }
        // Cut inside the pixel data (the encoder writes it after the header).
        let e = err(&good[..12]);
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn bigtiff_reads() {
        let (w, h) = (3, 2);
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new_big(&mut buf).unwrap();
        let mut img = enc.new_image::<colortype::GrayI16>(w, h).unwrap();
        north_up(0.0, 20.0, 10.0, projected(1)).write(img.encoder());
        img.write_data(&data(w, h, |v| v as i16)).unwrap();
        let g = ok(&buf.into_inner()).grid;
        assert_field(&g, w, h);
    }

    #[test]
    fn other_compressions_are_refused() {
        let mut geo = north_up(0.0, 30.0, 10.0, projected(1));
        geo.extra = vec![(259, vec![7])]; // JPEG
        let e = err(&small_f32(&geo));
        assert!(e.contains("unsupported"), "{e}");
    }

    #[test]
    fn multi_band_is_refused() {
        let geo = north_up(0.0, 30.0, 10.0, projected(1));
        let b = striped::<colortype::RGB8>(
            2,
            2,
            &[0; 12],
            Compression::Uncompressed,
            Predictor::None,
            &geo,
        );
        let e = err(&b);
        assert!(
            e.contains("3 bands") && e.contains("SamplesPerPixel"),
            "{e}"
        );
    }

    #[test]
    fn unsupported_sample_formats_are_refused() {
        // Complex floats (SampleFormat 6) and 1-bit samples.
        let mut geo = north_up(0.0, 30.0, 10.0, projected(1));
        geo.extra = vec![(339, vec![6])];
        let e = err(&small_f32(&geo));
        assert!(
            e.contains("unsupported sample format") && e.contains("complex"),
            "{e}"
        );
        geo.extra = vec![(258, vec![1]), (339, vec![1])];
        let e = err(&small_f32(&geo));
        assert!(
            e.contains("unsupported sample format") && e.contains("1-bit"),
            "{e}"
        );
    }

    #[test]
    fn georeference_problems_are_named() {
        let e = err(&small_f32(&Geo::default()));
        assert!(
            e.contains("no georeference") && e.contains("ModelTiepoint"),
            "{e}"
        );
        let mut geo = north_up(0.0, 30.0, 10.0, projected(1));
        geo.tiepoint = None;
        let e = err(&small_f32(&geo));
        assert!(e.contains("ModelPixelScale without ModelTiepoint"), "{e}");
        #[rustfmt::skip]
        let rotated = vec![
            10.0, 2.0, 0.0, 0.0,
            -2.0, -10.0, 0.0, 30.0,
            0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 1.0,
        ];
        let geo = Geo {
            transform: Some(rotated),
            keys: Some(projected(1)),
            ..Geo::default()
        };
        let e = err(&small_f32(&geo));
        assert!(e.contains("rotates or shears"), "{e}");
        let mut geo = north_up(0.0, 30.0, 10.0, projected(1));
        geo.scale = Some(vec![10.0, 20.0, 0.0]);
        let e = err(&small_f32(&geo));
        assert!(e.contains("non-square") && e.contains("10 × 20"), "{e}");
        geo.scale = Some(vec![0.0, 10.0, 0.0]);
        assert!(err(&small_f32(&geo)).contains("non-zero"));
        let geo = north_up(0.0, 30.0, 10.0, keys(&[(1024, 3)]));
        assert!(err(&small_f32(&geo)).contains("geocentric"));
        let geo = north_up(0.0, 30.0, 10.0, keys(&[(1024, 1), (1025, 7)]));
        assert!(err(&small_f32(&geo)).contains("GTRasterTypeGeoKey"));
        let geo = north_up(0.0, 30.0, 10.0, vec![1, 1, 0, 5, 1024]);
        assert!(err(&small_f32(&geo)).contains("GeoKeyDirectory"));
        let geo = Geo {
            nodata: Some("none"),
            ..north_up(0.0, 30.0, 10.0, projected(1))
        };
        assert!(err(&small_f32(&geo)).contains("GDAL_NODATA"));
    }

    #[test]
    fn too_many_cells_is_refused_before_decoding() {
        let mut geo = north_up(0.0, 30.0, 10.0, projected(1));
        // Declare 20 000 × 20 000 pixels in one tile over a 4 × 3 file.
        geo.extra32 = vec![
            (256, vec![20_000]),
            (257, vec![20_000]),
            (322, vec![20_000]),
            (323, vec![20_000]),
        ];
        let e = err(&tiled_f32(4, 3, 16, &[0.0; 12], Comp::None, &geo));
        assert!(e.contains("limit of 100000000 cells"), "{e}");
    }

    #[test]
    fn load_names_the_file() {
        let dir = std::env::temp_dir().join(format!("fleet-geotiff-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.tif");
        std::fs::write(&p, b"not a tiff at all").unwrap();
        let e = load(&p).unwrap_err();
        let s = e.to_string();
        assert!(matches!(e, GridError::GeoTiff { .. }), "{s}");
        assert!(s.contains("bad.tif") && s.contains("not a TIFF"), "{s}");
        let e = load(&dir.join("missing.tif")).unwrap_err();
        assert!(matches!(&e, GridError::Io { path, .. } if path.ends_with("missing.tif")));
        let good = small_f32(&north_up(0.0, 30.0, 10.0, projected(1)));
        let p = dir.join("good.TIFF");
        std::fs::write(&p, good).unwrap();
        assert!(is_geotiff_path(&p));
        assert_eq!(load(&p).unwrap().grid.name, "good");
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(!is_geotiff_path(Path::new("a.asc")));
    }

    // --- geographic ---

    /// Vincenty's direct problem on WGS84 (test-only, independent of the
    /// inverse used by the reader): the point at `s` metres along bearing
    /// `az` (radians) from (lat1, lon1), in degrees.
    fn vincenty_direct(lat1: f64, lon1: f64, az: f64, s: f64) -> (f64, f64) {
        let (a, f) = (WGS84_A, WGS84_F);
        let b = a * (1.0 - f);
        let tan_u1 = (1.0 - f) * lat1.to_radians().tan();
        let cu1 = 1.0 / (1.0 + tan_u1 * tan_u1).sqrt();
        let su1 = tan_u1 * cu1;
        let (sa1, ca1) = az.sin_cos();
        let sigma1 = tan_u1.atan2(ca1);
        let sin_alpha = cu1 * sa1;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        let u_sq = cos2_alpha * (a * a - b * b) / (b * b);
        let big_a =
            1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
        let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
        let mut sigma = s / (b * big_a);
        let mut cos_2sm;
        loop {
            cos_2sm = (2.0 * sigma1 + sigma).cos();
            let (ss, cs) = sigma.sin_cos();
            let ds = big_b
                * ss
                * (cos_2sm
                    + big_b / 4.0
                        * (cs * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * ss * ss)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            let next = s / (b * big_a) + ds;
            if (next - sigma).abs() < 1e-14 {
                sigma = next;
                break;
            }
            sigma = next;
        }
        let (ss, cs) = sigma.sin_cos();
        let tmp = su1 * ss - cu1 * cs * ca1;
        let lat2 = (su1 * cs + cu1 * ss * ca1)
            .atan2((1.0 - f) * (sin_alpha * sin_alpha + tmp * tmp).sqrt());
        let lambda = (ss * sa1).atan2(cu1 * cs - su1 * ss * ca1);
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let l = lambda
            - (1.0 - c)
                * f
                * sin_alpha
                * (sigma + c * ss * (cos_2sm + c * cs * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        (lat2.to_degrees(), lon1 + l.to_degrees())
    }

    #[test]
    fn tangent_plane_round_trips_and_geodesics_agree_with_the_meridian_arc() {
        let enu = Enu::new(49.25, -123.9);
        assert_eq!(enu.forward(49.25, -123.9), (0.0, 0.0));
        for (lat, lon) in [
            (49.0, -124.3),
            (49.5, -123.5),
            (49.25, -123.9),
            (48.1, -125.0),
        ] {
            let (e, n) = enu.forward(lat, lon);
            let (la, lo) = enu.inverse(e, n).unwrap();
            assert!(
                (la - lat).abs() < 1e-10 && (lo - lon).abs() < 1e-10,
                "{la} {lo}"
            );
        }
        // Meridian arc 49.25° → 49.75° by Simpson's rule on M(φ).
        let m = |phi: f64| {
            let s = phi.sin();
            WGS84_A * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s).powf(1.5)
        };
        let (p0, p1) = (49.25_f64.to_radians(), 49.75_f64.to_radians());
        let k = 1000;
        let hstep = (p1 - p0) / k as f64;
        let arc: f64 = (0..=k)
            .map(|i| {
                let w = if i == 0 || i == k {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * m(p0 + i as f64 * hstep)
            })
            .sum::<f64>()
            * hstep
            / 3.0;
        let (x, y) = enu.azimuthal_equidistant(49.75, -123.9).unwrap();
        assert!(x.abs() < 1e-6 && (y - arc).abs() < 1e-3, "{x} {y} vs {arc}");
        // Direct and inverse problems agree.
        for (az, s) in [(0.3, 20_000.0), (2.0, 35_000.0), (-1.2, 5_000.0)] {
            let (lat, lon) = vincenty_direct(49.25, -123.9, az, s);
            let (x, y) = enu.azimuthal_equidistant(lat, lon).unwrap();
            assert!((x - s * f64::sin(az)).abs() < 1e-4 && (y - s * f64::cos(az)).abs() < 1e-4);
        }
    }

    #[test]
    fn geographic_grid_is_projected_within_its_stated_error() {
        // 30″ cells over 49.0–49.5 °N, 124.3–123.5 °W (about 58 × 56 km).
        let d = 1.0 / 120.0;
        let (w, h) = (97u32, 61u32);
        let (lon_w, lat_n) = (-124.3, 49.5);
        // A field linear in degrees: bilinear interpolation is exact on it.
        let f = |lat: f64, lon: f64| 1000.0 * (lat - 49.25) + 600.0 * (lon + 123.9);
        let vals: Vec<f64> = (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| f(lat_n - r as f64 * d, lon_w + c as f64 * d))
            .collect();
        // PixelIsArea: the tiepoint is the NW cell's corner.
        let geo = north_up(lon_w - d / 2.0, lat_n + d / 2.0, d, geographic(1));
        let b =
            striped::<colortype::Gray64Float>(w, h, &vals, Compression::Lzw, Predictor::None, &geo);
        let t = ok(&b);
        assert_eq!((t.crs, t.epsg), (CrsKind::Geographic, Some(4326)));
        let plane = t.tangent_plane.unwrap();
        assert!((plane.origin_lat_deg - 49.25).abs() < 1e-12, "{plane:?}");
        assert!((plane.origin_lon_deg + 123.9).abs() < 1e-12, "{plane:?}");
        let err = plane.projection_error_m;
        assert!(err > 0.0 && err < 1.0, "{plane:?}");
        let g = &t.grid;
        let (sx, sy) = plane.source_cell_m;
        assert!(
            (sx - 606.7).abs() < 0.1 && (sy - 926.8).abs() < 0.1,
            "{sx} {sy}"
        );
        assert_eq!(g.cellsize, sx);
        assert_eq!(g.nodata, None);
        let bounds = g.bounds();
        assert!(
            bounds.min.x < -28_000.0 && bounds.max.x > 28_000.0,
            "{bounds:?}"
        );
        assert!(
            bounds.min.y < -27_000.0 && bounds.max.y > 27_000.0,
            "{bounds:?}"
        );
        // Gradient bound of f in field units per metre.
        let grad = ((1000.0 / (sy / d)).powi(2) + (600.0 / (sx / d)).powi(2)).sqrt() * 1.01;
        let mut worst = 0.0_f64;
        for k in 0..48 {
            let az = k as f64 * std::f64::consts::TAU / 48.0;
            for s in [0.0, 3_000.0, 12_000.0, 25_000.0, 38_000.0] {
                let (lat, lon) = vincenty_direct(49.25, -123.9, az, s);
                let p = v2(s * az.sin(), s * az.cos());
                let Some(got) = g.sample(p) else {
                    assert!(s > 27_000.0, "no value at {p:?}");
                    continue; // beyond the grid's edge
                };
                worst = worst.max((got - f(lat, lon)).abs() / grad);
            }
        }
        assert!(
            worst <= err + 1e-3,
            "position error {worst} m > stated {err} m"
        );
    }

    #[test]
    fn geographic_limits_are_errors() {
        let d = 0.5;
        let (w, h) = (50u32, 3u32); // 24.5° of longitude
        let vals = vec![0.0; (w * h) as usize];
        let geo = north_up(0.0, 10.0, d, geographic(1));
        let c = Compression::Uncompressed;
        let b = striped::<colortype::Gray64Float>(w, h, &vals, c, Predictor::None, &geo);
        let e = err(&b);
        assert!(e.contains("at most 20°") && e.contains("crop"), "{e}");
        let geo = north_up(0.0, 95.0, d, geographic(1));
        let b = striped::<colortype::Gray64Float>(4, 3, &vals[..12], c, Predictor::None, &geo);
        assert!(err(&b).contains("outside -90 to 90"));
    }

    #[test]
    fn geographic_nodata_stays_land() {
        let d = 0.01;
        let (w, h) = (5u32, 5u32);
        let mut vals = vec![-50.0; 25];
        vals[12] = -9999.0; // the centre cell
        let geo = Geo {
            nodata: Some("-9999"),
            ..north_up(10.0, 60.0, d, geographic(2))
        };
        let c = Compression::Uncompressed;
        let b = striped::<colortype::Gray64Float>(w, h, &vals, c, Predictor::None, &geo);
        let t = ok(&b);
        let plane = t.tangent_plane.unwrap();
        // PixelIsPoint: the tiepoint is the NW centre, so the centre is 0.02° in.
        assert!(
            (plane.origin_lat_deg - 59.98).abs() < 1e-12
                && (plane.origin_lon_deg - 10.02).abs() < 1e-12
        );
        let g = &t.grid;
        assert_eq!(g.nodata, Some(-9999.0));
        assert_eq!(g.sample(v2(0.0, 0.0)), None);
        assert_eq!(g.sample(v2(g.x0, g.y0)), Some(-50.0));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(512))]
        /// Corrupting a valid file (striped LZW, tiled Deflate, geographic)
        /// anywhere gives an error or a grid, never a panic.
        #[test]
        fn corrupt_files_never_panic(
            which in 0usize..3,
            edits in proptest::collection::vec((0usize..4096, proptest::prelude::any::<u8>()), 1..8),
            cut in 0usize..4096,
        ) {
            let (w, h) = (20, 18);
            let vals = data(w, h, |v| v as f32);
            let mut b = match which {
                0 => striped::<colortype::Gray32Float>(
                    w, h, &vals, Compression::Lzw, Predictor::None,
                    &Geo { nodata: Some("-9999"), ..north_up(0.0, 180.0, 10.0, projected(1)) },
                ),
                1 => tiled_f32(w, h, 16, &vals, Comp::Deflate, &north_up(0.0, 180.0, 10.0, projected(2))),
                _ => tiled_f32(w, h, 16, &vals, Comp::None, &north_up(-3.0, 50.0, 0.01, geographic(1))),
            };
            for (at, byte) in edits {
                let n = b.len();
                b[at % n] = byte;
            }
            if cut < b.len() && cut % 3 == 0 {
                b.truncate(cut);
            }
            let _ = decode(&b, "t");
        }
    }
}
