//! GeoTIFF files written by the tests, read back.

use super::georef::{GEOKEYS_TAG, SCALE_TAG, TIEPOINT_TAG, TRANSFORM_TAG};
use super::*;
use crate::terrain::plane::{Enu, WGS84_A, WGS84_E2, WGS84_F};
use fleet_common::geom::v2;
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
    let b =
        striped::<colortype::GrayI16>(w, h, &vals, Compression::Lzw, Predictor::Horizontal, &geo);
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
    let big_a = 1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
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
    let lat2 =
        (su1 * cs + cu1 * ss * ca1).atan2((1.0 - f) * (sin_alpha * sin_alpha + tmp * tmp).sqrt());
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
    let b = striped::<colortype::Gray64Float>(w, h, &vals, Compression::Lzw, Predictor::None, &geo);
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
