//! The georeference of a GeoTIFF: its model tags (pixel scale, tiepoint,
//! transformation) and its GeoKey directory.

use super::*;

/// The affine map from raster (column, row) coordinates, with (0, 0) the
/// north-west corner of the first pixel, to model coordinates:
/// `x = x_at + dx·(i − i_at)`, `y = y_at + dy·(j − j_at)`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Georef {
    pub(super) i_at: f64,
    pub(super) j_at: f64,
    pub(super) x_at: f64,
    pub(super) y_at: f64,
    pub(super) dx: f64,
    pub(super) dy: f64,
}

pub(super) const SCALE_TAG: u16 = 33550;
pub(super) const TIEPOINT_TAG: u16 = 33922;
pub(super) const TRANSFORM_TAG: u16 = 34264;
pub(super) const GEOKEYS_TAG: u16 = 34735;
pub(super) const NODATA_TAG: u16 = 42113;

impl Georef {
    /// The georeference from the model tags: `ModelPixelScale` +
    /// `ModelTiepoint`, or `ModelTransformation` without rotation or
    /// shear; checked to be usable for an `ncols × nrows` grid.
    pub(super) fn read(
        dec: &mut Decoder<Cursor<&[u8]>>,
        ncols: usize,
        nrows: usize,
    ) -> Result<Self, String> {
        let scale = tag_f64s(dec, SCALE_TAG, "ModelPixelScale")?;
        let tie = tag_f64s(dec, TIEPOINT_TAG, "ModelTiepoint")?;
        let transform = tag_f64s(dec, TRANSFORM_TAG, "ModelTransformation")?;
        let g = match (scale, tie, transform) {
            (Some(s), Some(t), _) => Georef::from_scale_and_tiepoint(&s, &t)?,
            (None, Some(t), None) if t.len() > 6 => {
                return Err(format!(
                    "{} tiepoints (ground control points) and no ModelPixelScale: the grid \
                     is not regular; warp it first, e.g. `gdalwarp in.tif out.tif`",
                    t.len() / 6
                ))
            }
            (_, _, Some(m)) => Georef::from_transformation(&m)?,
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
        g.check(ncols, nrows)?;
        Ok(g)
    }

    /// From the pixel scale `s` (dx, dy, dz) and the first tiepoint of `t`
    /// (raster i, j, k, then model x, y, z): rows go south, so
    /// `dy = -s[1]`.
    fn from_scale_and_tiepoint(s: &[f64], t: &[f64]) -> Result<Georef, String> {
        if s.len() < 2 {
            return Err(format!(
                "ModelPixelScale (33550) has {} values, expected 3",
                s.len()
            ));
        }
        if t.len() < 6 || !t.len().is_multiple_of(6) {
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
        Ok(Georef {
            i_at: t[0],
            j_at: t[1],
            x_at: t[3],
            y_at: t[4],
            dx: s[0],
            dy: -s[1],
        })
    }

    /// From the 4 × 4 `ModelTransformation` `m` (row-major), whose
    /// rotation and shear terms `m[1]`, `m[4]` must be zero: `x = m[0]·i +
    /// m[3]`, `y = m[5]·j + m[7]`.
    fn from_transformation(m: &[f64]) -> Result<Georef, String> {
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
        Ok(Georef {
            i_at: 0.0,
            j_at: 0.0,
            x_at: m[3],
            y_at: m[7],
            dx: m[0],
            dy: m[5],
        })
    }

    /// Refuses a georeference with a non-finite term or a zero cell size,
    /// or one whose coordinates over `ncols × nrows` reach beyond 10¹⁵.
    fn check(&self, ncols: usize, nrows: usize) -> Result<(), String> {
        let g = self;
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
        Ok(())
    }
}

/// What the GeoKeyDirectory says.
#[derive(Debug, Clone, Copy)]
pub(super) struct GeoKeys {
    pub(super) kind: CrsKind,
    /// `PixelIsPoint`: a tiepoint is a cell centre.
    pub(super) point: bool,
    pub(super) epsg: Option<u16>,
}

impl GeoKeys {
    /// The CRS kind, the raster type and the EPSG code from the
    /// GeoKeyDirectory (projected, in metres, without one).
    pub(super) fn read(dec: &mut Decoder<Cursor<&[u8]>>) -> Result<Self, String> {
        let Some(dir) = tag_u16s(dec, Tag::Unknown(GEOKEYS_TAG))? else {
            tracing::warn!("GeoTIFF without a GeoKeyDirectory: coordinates taken as metres");
            return Ok(GeoKeys {
                kind: CrsKind::Projected,
                point: false,
                epsg: None,
            });
        };
        let keys = KeyDirectory::new(&dir)?;
        let model = keys.get(1024);
        let raster = keys.get(1025);
        let geographic_cs = keys.get(2048);
        let projected_cs = keys.get(3072);
        let kind = crs_kind(model, projected_cs, geographic_cs)?;
        check_units(kind, &keys)?;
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

/// The keys of a GeoKeyDirectory: after its 4-value header (whose last
/// value is the number of keys), 4 values a key (id, location, count,
/// value).
struct KeyDirectory<'a> {
    keys: &'a [u16],
}

impl<'a> KeyDirectory<'a> {
    /// The keys of directory `dir`, checked to hold as many as it declares.
    fn new(dir: &'a [u16]) -> Result<Self, String> {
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
        Ok(KeyDirectory {
            keys: &dir[4..4 + 4 * n],
        })
    }

    /// Key `id`'s value when stored in the directory itself (location 0).
    fn get(&self, id: u16) -> Option<u16> {
        self.keys
            .chunks_exact(4)
            .find(|k| k[0] == id && k[1] == 0)
            .map(|k| k[3])
    }
}

/// Projected or geographic, from the model type (1024) or, without one,
/// from which CS key (projected 3072, geographic 2048) is given; a
/// geocentric CRS is refused, anything else is taken as metres.
fn crs_kind(
    model: Option<u16>,
    projected_cs: Option<u16>,
    geographic_cs: Option<u16>,
) -> Result<CrsKind, String> {
    Ok(match model {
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
    })
}

/// The units of the coordinates: a projected grid not in metres (3076 ≠
/// 9001) is taken in field units with a warning; a geographic grid must be
/// in degrees (2054 = 9102).
fn check_units(kind: CrsKind, keys: &KeyDirectory) -> Result<(), String> {
    if let (CrsKind::Projected, Some(u)) = (kind, keys.get(3076)) {
        if u != 9001 {
            tracing::warn!(
                linear_units = u,
                "projected GeoTIFF not in metres (ProjLinearUnitsGeoKey ≠ 9001): \
                 coordinates taken as field units"
            );
        }
    }
    if let (CrsKind::Geographic, Some(u)) = (kind, keys.get(2054)) {
        if u != 9102 {
            return Err(format!(
                "geographic GeoTIFF with angular unit {u} (GeogAngularUnitsGeoKey): \
                 only degrees (9102) are read"
            ));
        }
    }
    Ok(())
}
