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

use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::{TiffError, TiffFormatError};

use super::georef::{Crs, GridGeoref};
use super::grid::{AscGrid, GridError, MAX_CELLS};
use super::plane::TangentPlane;
use super::reproject::project_geographic;

mod georef;
pub mod write;
use georef::{GeoKeys, Georef, NODATA_TAG};

/// What the grid's coordinates were in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrsKind {
    /// Projected (or unspecified): coordinates in field units, taken as is.
    Projected,
    /// Geographic: degrees of longitude and latitude, projected on loading.
    Geographic,
}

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
    let (mut dec, ncols, nrows) = open(bytes)?;
    let layout = Layout::read(&mut dec)?;
    let geo = Georef::read(&mut dec, ncols, nrows)?;
    let keys = GeoKeys::read(&mut dec)?;
    let nodata = read_nodata(&mut dec)?;
    let (values, nodata) = read_samples(&mut dec, layout, (ncols, nrows), nodata)?;
    let (values, origin, step) = orient(values, ncols, nrows, &geo, keys.point);
    let source = GridGeoref {
        ncols,
        nrows,
        west: origin.0 - 0.5 * step.0,
        north: origin.1 + (nrows as f64 - 0.5) * step.1,
        dx: step.0,
        dy: step.1,
        crs: match keys.kind {
            CrsKind::Projected => Crs::Projected { epsg: keys.epsg },
            CrsKind::Geographic => Crs::Geographic {
                epsg: keys.epsg.unwrap_or(4326),
            },
        },
    };
    let (mut grid, tangent_plane) = match keys.kind {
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
            (grid, None)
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
            (grid, Some(plane))
        }
    };
    grid.source = Some(source);
    Ok(GeoTiffGrid {
        grid,
        crs: keys.kind,
        epsg: keys.epsg,
        tangent_plane,
    })
}

/// A TIFF decoder of bytes in memory.
type MemDecoder<'a> = Decoder<Cursor<&'a [u8]>>;

/// A decoder of `bytes` within the grid's limits, and the image's size
/// (columns, rows): an error for an empty image or one beyond
/// [`MAX_CELLS`] cells.
fn open(bytes: &[u8]) -> Result<(MemDecoder<'_>, usize, usize), String> {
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
    Ok((dec, ncols, nrows))
}

/// The image's `ncols × nrows` samples as `f64`, in the file's row
/// order, and the NODATA marker as they store it (an `f32` band holds the
/// marker rounded to `f32`), with non-finite samples made NODATA.
fn read_samples(
    dec: &mut Decoder<Cursor<&[u8]>>,
    layout: Layout,
    (ncols, nrows): (usize, usize),
    nodata: Option<f64>,
) -> Result<(Vec<f64>, Option<f64>), String> {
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
    Ok(finite_nodata(values, nodata))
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
pub(crate) fn finite_nodata(mut values: Vec<f64>, nodata: Option<f64>) -> (Vec<f64>, Option<f64>) {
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

#[cfg(test)]
mod tests;
