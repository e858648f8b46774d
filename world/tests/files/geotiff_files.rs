//! GeoTIFF terrains (docs/terrain.md): the shipped Strait of Georgia grid,
//! converted to a GeoTIFF the way `gdal_translate` converts an ESRI ASCII
//! grid, loads to the very grid the `.asc` gives, through `load_terrain`
//! too, so a run on either file is the same run.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use fleet_common::scenario::{TerrainConfig, TerrainKind};
use fleet_world::terrain::geotiff::{self, CrsKind};
use fleet_world::terrain::load_terrain;
use fleet_world::terrain::AscGrid;
use fleet_world::terrain::Terrain;
use tiff::encoder::colortype::{ColorType, Gray32Float, Gray64Float};
use tiff::encoder::{Compression, DeflateLevel, TiffEncoder, TiffValue};
use tiff::tags::Tag;

fn strait_asc() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../terrain/strait_of_georgia.asc")
}

/// The asc header's numbers, parsed as GDAL's AAIGrid driver does.
fn header(text: &str) -> (u32, u32, f64, f64, f64, String) {
    let get = |key: &str| {
        text.lines()
            .find_map(|l| {
                let mut t = l.split_whitespace();
                (t.next()?.eq_ignore_ascii_case(key)).then(|| t.next().map(str::to_string))?
            })
            .unwrap_or_else(|| panic!("no {key}"))
    };
    (
        get("ncols").parse().unwrap(),
        get("nrows").parse().unwrap(),
        get("xllcorner").parse().unwrap(),
        get("yllcorner").parse().unwrap(),
        get("cellsize").parse().unwrap(),
        get("NODATA_value"),
    )
}

/// Writes `asc` as a single-band GeoTIFF of sample type `C`: rows north
/// first, tiepoint (0, 0) at the north-west corner `(xll, yll + nrows·cs)`,
/// scale `(cs, cs)`, PixelIsArea, GDAL_NODATA, Deflate.
fn write_geotiff<C: ColorType>(asc: &AscGrid, text: &str, conv: fn(f64) -> C::Inner, out: &Path)
where
    [C::Inner]: TiffValue,
{
    let (ncols, nrows, xll, yll, cs, nodata) = header(text);
    let north_first: Vec<C::Inner> = asc
        .values()
        .chunks(asc.ncols)
        .rev()
        .flatten()
        .map(|&v| conv(v))
        .collect();
    let mut buf = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut buf)
        .unwrap()
        .with_compression(Compression::Deflate(DeflateLevel::Balanced));
    let mut img = enc.new_image::<C>(ncols, nrows).unwrap();
    let dir = img.encoder();
    dir.write_tag(Tag::ModelPixelScaleTag, &[cs, cs, 0.0][..])
        .unwrap();
    let top = yll + nrows as f64 * cs;
    dir.write_tag(Tag::ModelTiepointTag, &[0.0, 0.0, 0.0, xll, top, 0.0][..])
        .unwrap();
    // Projected, PixelIsArea, user-defined CRS.
    let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32767];
    dir.write_tag(Tag::GeoKeyDirectoryTag, &keys[..]).unwrap();
    dir.write_tag(Tag::GdalNodata, nodata.as_str()).unwrap();
    img.write_data(&north_first).unwrap();
    std::fs::write(out, buf.into_inner()).unwrap();
}

fn out_dir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn strait_of_georgia_as_f64_geotiff_is_the_same_grid() {
    let text = std::fs::read_to_string(strait_asc()).unwrap();
    let asc = AscGrid::load(&strait_asc()).unwrap();
    let tif = out_dir("strait_f64").join("strait_of_georgia.tif");
    write_geotiff::<Gray64Float>(&asc, &text, |v| v, &tif);

    let g = geotiff::load(&tif).unwrap();
    assert_eq!(g.crs, CrsKind::Projected);
    assert_eq!((g.epsg, g.tangent_plane), (None, None));
    assert_eq!((g.grid.ncols, g.grid.nrows), (asc.ncols, asc.nrows));
    assert_eq!(g.grid.cellsize.to_bits(), asc.cellsize.to_bits());
    assert_eq!(g.grid.x0.to_bits(), asc.x0.to_bits());
    assert_eq!(g.grid.y0.to_bits(), asc.y0.to_bits());
    assert_eq!(g.grid.nodata, Some(-9999.0));
    assert_eq!(g.grid.nodata, asc.nodata);
    assert!(g
        .grid
        .values()
        .iter()
        .zip(asc.values())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // Every field, the name too; a GeoTIFF also keeps its georeferencing
    // (for writing a map back in it), which an `.asc` has none of.
    let source = g.grid.source.expect("a GeoTIFF's georeferencing");
    assert_eq!((source.ncols, source.nrows), (asc.ncols, asc.nrows));
    assert_eq!((source.dx, source.dy), (asc.cellsize, asc.cellsize));
    assert_eq!(
        source.crs,
        fleet_world::terrain::Crs::Projected { epsg: None }
    );
    assert_eq!(asc.source, None);
    let mut without = g.grid.clone();
    without.source = None;
    assert_eq!(without, asc);

    // Through the scenario path: the extension picks the reader.
    let cfg = |file: &Path| TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some(file.display().to_string()),
        ..TerrainConfig::default()
    };
    let from_tif = load_terrain(&cfg(&tif), Path::new("/")).unwrap();
    let from_asc = load_terrain(&cfg(&strait_asc()), Path::new("/")).unwrap();
    match (&from_tif, &from_asc) {
        (Terrain::Grid(a), Terrain::Grid(b)) => assert_eq!(**a, **b),
        _ => panic!("not grid terrains"),
    }
    assert_eq!(from_tif.bounds(), from_asc.bounds());
}

#[test]
fn strait_of_georgia_as_f32_geotiff_agrees_to_f32_rounding() {
    let text = std::fs::read_to_string(strait_asc()).unwrap();
    let asc = AscGrid::load(&strait_asc()).unwrap();
    let tif = out_dir("strait_f32").join("strait_of_georgia.tiff");
    write_geotiff::<Gray32Float>(&asc, &text, |v| v as f32, &tif);
    let g = geotiff::load(&tif).unwrap().grid;
    assert_eq!(
        (g.x0, g.y0, g.cellsize, g.nodata),
        (asc.x0, asc.y0, asc.cellsize, asc.nodata)
    );
    for row in 0..asc.nrows {
        for col in 0..asc.ncols {
            match (g.get(col, row), asc.get(col, row)) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-4, "({col}, {row}): {a} vs {b}"),
                (None, None) => {}
                other => panic!("({col}, {row}): {other:?}"),
            }
        }
    }
}

#[test]
fn a_bad_geotiff_terrain_names_the_file() {
    let bad = out_dir("bad_terrain").join("broken.tif");
    std::fs::write(&bad, b"II*\0garbage").unwrap();
    let cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some("broken.tif".into()),
        ..TerrainConfig::default()
    };
    let e = match load_terrain(&cfg, bad.parent().unwrap()) {
        Ok(_) => panic!("loaded a broken file"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("broken.tif") && e.contains("GeoTIFF"), "{e}");
}
