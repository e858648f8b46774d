//! Writing a grid as a GeoTIFF: one band of 32-bit floats, rows north
//! first, Deflate-compressed, georeferenced by `ModelPixelScale` and
//! `ModelTiepoint` (the north-west corner of the north-west cell, cells as
//! areas) and a `GeoKeyDirectory` naming the CRS, with `GDAL_NODATA`.
//! GDAL, QGIS and every GeoTIFF reader take such a file.

use super::georef::{GEOKEYS_TAG, NODATA_TAG, SCALE_TAG, TIEPOINT_TAG};
use crate::terrain::georef::{Crs, GridGeoref};
use crate::terrain::GridError;
use std::path::Path;
use tiff::encoder::colortype::Gray32Float;
use tiff::encoder::{Compression, DeflateLevel, TiffEncoder};
use tiff::tags::Tag;

/// Writes `values` (row-major, the north row first, `None` for NODATA) as
/// the GeoTIFF `path` georeferenced by `g`; NODATA is written as `nodata`
/// and named in the file.
///
/// # Errors
/// [`GridError::GeoTiff`] when the values do not fill the grid, the grid
/// is empty or the file cannot be written.
pub fn write_f32(
    path: &Path,
    g: &GridGeoref,
    values: &[Option<f64>],
    nodata: f32,
) -> Result<(), GridError> {
    let fail = |reason: String| GridError::GeoTiff {
        path: path.display().to_string(),
        reason,
    };
    if g.ncols == 0 || g.nrows == 0 || values.len() != g.ncols * g.nrows {
        return Err(fail(format!(
            "{} values do not fill a {} × {} grid",
            values.len(),
            g.ncols,
            g.nrows
        )));
    }
    if !(g.dx > 0.0 && g.dy > 0.0 && g.west.is_finite() && g.north.is_finite()) {
        return Err(fail(
            "the grid's corner and cell sizes must be finite, cells > 0".into(),
        ));
    }
    let data: Vec<f32> = values
        .iter()
        .map(|v| v.map_or(nodata, |x| x as f32))
        .collect();
    let file = std::fs::File::create(path).map_err(|e| fail(e.to_string()))?;
    let mut out = std::io::BufWriter::new(file);
    write_image(&mut out, g, &data, nodata).map_err(fail)?;
    std::io::Write::flush(&mut out).map_err(|e| fail(e.to_string()))
}

/// The image and its tags.
fn write_image(
    out: &mut std::io::BufWriter<std::fs::File>,
    g: &GridGeoref,
    data: &[f32],
    nodata: f32,
) -> Result<(), String> {
    let fail = |e: tiff::TiffError| e.to_string();
    let mut enc = TiffEncoder::new(out)
        .map_err(fail)?
        .with_compression(Compression::Deflate(DeflateLevel::Balanced));
    let (w, h) = (g.ncols as u32, g.nrows as u32);
    let mut img = enc.new_image::<Gray32Float>(w, h).map_err(fail)?;
    let dir = img.encoder();
    let tags = [
        (SCALE_TAG, vec![g.dx, g.dy, 0.0]),
        (TIEPOINT_TAG, vec![0.0, 0.0, 0.0, g.west, g.north, 0.0]),
    ];
    for (tag, v) in tags {
        dir.write_tag(Tag::Unknown(tag), &v[..]).map_err(fail)?;
    }
    dir.write_tag(Tag::Unknown(GEOKEYS_TAG), &keys(g)[..])
        .map_err(fail)?;
    let nodata_text = format!("{nodata}");
    dir.write_tag(Tag::Unknown(NODATA_TAG), nodata_text.as_str())
        .map_err(fail)?;
    img.write_data(data).map_err(fail)
}

/// The GeoKey directory of this CRS (cells as areas).
fn keys(g: &GridGeoref) -> Vec<u16> {
    let mut entries: Vec<(u16, u16)> = vec![(1025, 1)];
    match g.crs {
        Crs::Geographic { epsg } => entries.extend([(1024, 2), (2048, epsg), (2054, 9102)]),
        Crs::Projected { epsg } => {
            // 32767: user-defined (a local system without a code).
            entries.extend([(1024, 1), (3072, epsg.unwrap_or(32767)), (3076, 9001)]);
        }
    }
    entries.sort_unstable();
    let mut v = vec![1, 1, 0, entries.len() as u16];
    for (id, value) in entries {
        v.extend([id, 0, 1, value]);
    }
    v
}
