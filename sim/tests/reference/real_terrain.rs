//! The fleet on real bathymetry: `scenarios/strait-of-georgia.toml` tracks
//! the closed 375 m isobath (height -375 m) of the central Strait of Georgia
//! on the shipped grid `terrain/strait_of_georgia.asc` (source, licence and
//! processing in `terrain/README.md`), through the in-process reference
//! loop. Acceptance: the true isobath the fleet tracks is closed
//! and at least 50 r_P long, the fleet goes all the way round it (coverage
//! ≥ 0.95) and its centre stays within an RMS distance of 20 % of r_P after
//! first contact. The test prints the measured numbers and the grid's cell
//! size against r_P.

use fleet_common::geom::v2;
use fleet_common::scenario::{Scenario, TerrainKind};
use fleet_sim::run_reference;
use fleet_tests::scratch::Scratch;
use fleet_world::metrics::TrueIsocline;
use fleet_world::terrain::load_terrain;
use fleet_world::terrain::{AscGrid, Terrain};
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn scenario_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/strait-of-georgia.toml")
}

/// The shipped strait scenario, its folder, its terrain, the grid and its
/// NODATA value: what the copies of the grid in other formats start from.
struct Shipped {
    sc: Scenario,
    dir: PathBuf,
    terrain: Terrain,
    g: Arc<AscGrid>,
    nodata: f64,
}

fn shipped_grid() -> Shipped {
    let path = scenario_path();
    let sc = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let terrain = load_terrain(&sc.terrain, &dir).expect("load the grid");
    let Terrain::Grid(g) = &terrain else {
        panic!("not a grid")
    };
    let g = Arc::clone(g);
    let nodata = g.nodata.expect("the shipped grid has NODATA");
    Shipped {
        sc,
        dir,
        terrain,
        g,
        nodata,
    }
}

#[test]
fn strait_of_georgia_375m_isobath() {
    let path = scenario_path();
    let text = std::fs::read_to_string(&path).expect("read the scenario");
    let sc = Scenario::from_toml(&text).expect("valid scenario");
    assert_eq!(sc.terrain.kind, TerrainKind::Grid);
    let dir = path.parent().unwrap();
    let grid_file = dir.join(sc.terrain.file.as_deref().unwrap());
    let bytes = std::fs::metadata(&grid_file).expect("grid file").len();
    assert!(bytes < 1_000_000, "grid is {bytes} bytes, not under 1 MB");
    let terrain = load_terrain(&sc.terrain, dir).expect("load the grid");
    let r_p = sc.formation.radius;
    let Terrain::Grid(g) = &terrain else {
        panic!("not a grid")
    };
    println!(
        "grid {}: {} x {} cells of {:.1} m = {:.2} r_P (refined x12 from the source's 2' \
         Mercator cells of {:.0} m = {:.1} r_P), {bytes} bytes",
        g.name,
        g.ncols,
        g.nrows,
        g.cellsize,
        g.cellsize / r_p,
        g.cellsize * 12.0,
        g.cellsize * 12.0 / r_p,
    );

    // The isobath nearest the start, extracted independently of the run.
    let truth = TrueIsocline::extract(&terrain, sc.level);
    let c = v2(sc.start.centre[0], sc.start.centre[1]);
    let (d0, idx, _) = truth
        .index
        .nearest(c)
        .expect("the level exists on the grid");
    let line = &truth.lines()[idx];
    println!(
        "level {}: nearest line {:.0} m from the start, closed {}, {:.0} m long ({:.0} r_P)",
        sc.level,
        d0,
        line.closed,
        line.length(),
        line.length() / r_p
    );
    assert!(line.closed, "the isobath nearest the start is not closed");
    assert!(
        d0 > r_p,
        "the start is not outside the formation's reach of the isobath"
    );

    let scratch = Scratch::new("real-terrain");
    let s = run_reference(&sc, terrain, scratch.path(), &[], |_, _, _| {}).unwrap();
    let t = &s.tracking;
    let rms = t.rms_distance_rel.unwrap();
    let p95 = t.p95_distance_rel.unwrap();
    let cov = t.coverage.unwrap();
    let len = t.isocline_length.unwrap();
    println!(
        "strait-of-georgia: rms {:.4} r_P, p95 {:.4} r_P, max {:.1} m, coverage {:.4}, \
         first contact {:.2} s, loop {:.2} s, isobath {:.0} m ({:.0} r_P), radius rms {:.2e}",
        rms,
        p95,
        t.max_distance.unwrap(),
        cov,
        t.first_contact_s.unwrap_or(f64::NAN),
        t.loop_time_s.unwrap_or(f64::NAN),
        len,
        len / r_p,
        s.formation.rms_radius_error_rel.unwrap(),
    );
    assert!(t.first_contact_s.is_some(), "never reached the isobath");
    assert!(
        (len - line.length()).abs() < 1e-6 * line.length(),
        "the run tracked another line ({len} m) than the one nearest the start ({} m)",
        line.length()
    );
    assert!(len >= 50.0 * r_p, "isobath {len} m shorter than 50 r_P");
    assert!(
        t.loop_time_s.is_some(),
        "did not go all the way round the closed isobath"
    );
    assert!(cov >= 0.95, "coverage {cov}");
    assert!(rms <= 0.20, "RMS distance {rms:.4} r_P > 0.20");
    assert_eq!(s.vehicles.final_active, s.vehicles.started);
}

/// The shipped grid written as a GeoTIFF (f64 samples, Deflate, NODATA in
/// the GDAL_NODATA tag, a projected CRS, the corner tie point and the
/// pixel scale) runs exactly as the `.asc`: the same `vehicles.csv`, byte
/// for byte.
#[test]
fn strait_of_georgia_from_a_geotiff_equals_the_ascii_grid() {
    use tiff::encoder::{colortype::Gray64Float, Compression, DeflateLevel, TiffEncoder};
    use tiff::tags::Tag;
    let Shipped {
        sc,
        dir,
        terrain,
        g,
        nodata,
    } = shipped_grid();
    let dir = dir.as_path();
    let (w, h) = (g.ncols, g.nrows);
    // GeoTIFF rows run north first.
    let mut data = Vec::with_capacity(w * h);
    for r in (0..h).rev() {
        for c in 0..w {
            data.push(g.get(c, r).unwrap_or(nodata));
        }
    }
    let scratch = Scratch::new("geotiff-run");
    let tif = scratch.join("strait_of_georgia.tif");
    {
        let file = std::fs::File::create(&tif).unwrap();
        let mut enc = TiffEncoder::new(std::io::BufWriter::new(file))
            .unwrap()
            .with_compression(Compression::Deflate(DeflateLevel::Balanced));
        let mut img = enc.new_image::<Gray64Float>(w as u32, h as u32).unwrap();
        let cs = g.cellsize;
        // The north-west corner of the north-west cell (pixel is area).
        let (x_nw, y_nw) = (g.x0 - 0.5 * cs, g.y0 + (h as f64 - 0.5) * cs);
        let d = img.encoder();
        d.write_tag(Tag::Unknown(33550), &[cs, cs, 0.0][..])
            .unwrap();
        d.write_tag(Tag::Unknown(33922), &[0.0, 0.0, 0.0, x_nw, y_nw, 0.0][..])
            .unwrap();
        // GeoKeys: projected model (1024 = 1), pixel is area (1025 = 1),
        // UTM zone 10N (3072 = 32610), the grid's local frame in metres.
        let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32610];
        d.write_tag(Tag::Unknown(34735), &keys[..]).unwrap();
        d.write_tag(Tag::Unknown(42113), format!("{nodata}").as_str())
            .unwrap();
        img.write_data(&data).unwrap();
    }
    let mut from_tif = sc.clone();
    from_tif.terrain.file = Some(tif.to_string_lossy().into_owned());
    let tif_terrain = load_terrain(&from_tif.terrain, dir).expect("load the GeoTIFF");
    let a = scratch.join("asc");
    let b = scratch.join("tif");
    run_reference(&sc, terrain, &a, &[], |_, _, _| {}).unwrap();
    let m = run_reference(&from_tif, tif_terrain, &b, &[], |_, _, _| {}).unwrap();
    assert!(
        m.tracking.first_contact_s.is_some(),
        "never reached the isobath"
    );
    let va = std::fs::read(a.join("vehicles.csv")).unwrap();
    let vb = std::fs::read(b.join("vehicles.csv")).unwrap();
    assert!(va.len() > 1_000_000, "{} bytes", va.len());
    assert!(
        va == vb,
        "vehicles.csv from the GeoTIFF differs from the .asc run"
    );
}

/// An isobath that runs into the coast (the 200 m isobath of the shipped
/// grid, from the grid's south-east edge to its west edge past the coast):
/// the world's guard keeps every vehicle in water, however hard the
/// control pushes it toward land, and counts the refused moves; the fleet
/// follows the isobath to its end and turns round there (it left the grid,
/// the centre 75 km away, before the guard, and waited at the end before
/// it turned), covering the stretch it can reach.
#[test]
fn an_isobath_into_the_coast_never_puts_a_vehicle_on_land() {
    let path = scenario_path();
    let mut sc = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let dir = path.parent().unwrap();
    let terrain = load_terrain(&sc.terrain, dir).unwrap();
    sc.level = -200.0;
    sc.duration = 300.0;
    sc.start.centre = fleet_world::sim::auto_start(&sc, &terrain).unwrap();
    let scratch = Scratch::new("open-isobath");
    let m = run_reference(&sc, terrain, scratch.path(), &[], |_, _, _| {}).unwrap();
    let rows = fleet_tests::harness::assert_always_in_water(scratch.path(), "200 m isobath");
    let t = &m.tracking;
    let line = format!(
        "200 m isobath: guard stops {}, first contact {:?} s, turns {:?}, reachable {:?} m of {:?} m, \
         coverage {:?}, RMS {:?}, p95 {:?}, max {:?} m",
        m.guard_stops,
        t.first_contact_s,
        t.turns,
        t.reachable_length,
        t.isocline_length,
        t.coverage,
        t.rms_distance,
        t.p95_distance,
        t.max_distance
    );
    println!("{line}");
    assert_eq!(rows, sc.ticks() * sc.vehicles as u64);
    assert!(
        m.guard_stops > 0,
        "the isobath does not reach the coast here"
    );
    assert!(t.first_contact_s.is_some(), "{line}");
    // 71 km of reachable stretch: in 300 s the fleet reaches one end,
    // turns, and has covered all of it on the way back.
    assert!(t.turns.unwrap_or(0) >= 1, "{line}: never turned round");
    assert!(t.coverage.unwrap_or(0.0) >= 0.95, "{line}");
}

/// The shipped grid as NetCDF runs exactly as the `.asc`: a NetCDF-3
/// classic copy (written here, float64, x/y in metres, `_FillValue` for
/// land) and the NetCDF-4 copy Python's netCDF4 wrote
/// (`world/tests/fixtures/netcdf/strait_of_georgia_nc4.nc`, deflate and
/// shuffle) each give the same `vehicles.csv`, byte for byte.
#[test]
fn strait_of_georgia_from_netcdf_equals_the_ascii_grid() {
    let Shipped {
        sc,
        dir,
        terrain,
        g,
        nodata,
    } = shipped_grid();
    let dir = dir.as_path();
    let x: Vec<f64> = (0..g.ncols).map(|i| g.cell_center(i, 0).x).collect();
    let y: Vec<f64> = (0..g.nrows).map(|j| g.cell_center(0, j).y).collect();
    let values: Vec<f64> = (0..g.nrows)
        .flat_map(|r| (0..g.ncols).map(move |c| (c, r)))
        .map(|(c, r)| g.get(c, r).unwrap_or(nodata))
        .collect();
    let scratch = Scratch::new("netcdf-run");
    let classic = scratch.join("strait_of_georgia.nc");
    fleet_tests::cdf1::write(
        &classic,
        &fleet_tests::cdf1::Grid {
            y_name: "y",
            x_name: "x",
            y: &y,
            x: &x,
            units: ("m", "m"),
            var: "height",
            values: &values,
            fill: Some(nodata),
            times: None,
        },
    )
    .unwrap();
    let nc4 = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../world/tests/fixtures/netcdf/strait_of_georgia_nc4.nc");
    let a = scratch.join("asc");
    run_reference(&sc, terrain, &a, &[], |_, _, _| {}).unwrap();
    let va = std::fs::read(a.join("vehicles.csv")).unwrap();
    assert!(va.len() > 1_000_000, "{} bytes", va.len());
    for (label, file) in [("classic", &classic), ("netcdf-4", &nc4)] {
        let mut from_nc = sc.clone();
        from_nc.terrain.file = Some(file.to_string_lossy().into_owned());
        let nc_terrain = load_terrain(&from_nc.terrain, dir).expect("load the NetCDF copy");
        let b = scratch.join(label);
        let m = run_reference(&from_nc, nc_terrain, &b, &[], |_, _, _| {}).unwrap();
        assert!(
            m.tracking.first_contact_s.is_some(),
            "{label}: never reached the isobath"
        );
        let vb = std::fs::read(b.join("vehicles.csv")).unwrap();
        assert!(
            va == vb,
            "vehicles.csv from the {label} copy differs from the .asc run"
        );
    }
}
