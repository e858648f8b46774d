//! NetCDF terrains (docs/terrain.md "NetCDF"): the fixtures of
//! `tests/fixtures/netcdf/`, written by Python's netCDF4 (Unidata's
//! netCDF-C underneath) with `tools/make_netcdf_fixtures.py`, read back to
//! the values that script computed, in every layout: NetCDF-3 classic and
//! 64-bit offset, NetCDF-4 with deflate and shuffle, packed shorts,
//! `_FillValue` and `missing_value`, descending latitude, projected x/y, a
//! window, a time series with depth levels; and every bad file refused
//! with its reason.

use std::path::{Path, PathBuf};

use fleet_common::scenario::{TerrainConfig, TerrainKind};
use fleet_world::terrain::netcdf::{self, NetcdfRequest, SourceGrid};
use fleet_world::terrain::{load_terrain, AscGrid, GridError, Terrain};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/netcdf")
        .join(name)
}

/// The small fixtures' field, as the script computes it.
fn field(lat: f64, lon: f64) -> f64 {
    -100.0 - 2000.0 * (lat - 49.0) + 1500.0 * (lon + 123.5)
}

/// The script's node coordinates: 8 longitudes, 6 latitudes, 0.01° apart.
fn node(col: usize, row: usize) -> (f64, f64) {
    (49.0 + row as f64 * 0.01, -123.5 + col as f64 * 0.01)
}

fn source(name: &str, req: &NetcdfRequest) -> SourceGrid {
    netcdf::read_source(&fixture(name), req).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn value(s: &SourceGrid, col: usize, row: usize) -> f64 {
    s.frames[0][row * s.ncols + col]
}

fn refused(name: &str, req: &NetcdfRequest) -> String {
    match netcdf::read_source(&fixture(name), req) {
        Err(GridError::NetCdf { path, reason }) => {
            assert!(path.ends_with(name), "{path}");
            assert!(!reason.contains('\n'), "one line: {reason}");
            reason
        }
        other => panic!("{name}: expected a NetCDF error, got {other:?}"),
    }
}

fn assert_small_geographic(s: &SourceGrid) {
    assert!(s.geographic);
    assert_eq!((s.ncols, s.nrows), (8, 6));
    assert_eq!((s.x0, s.y0), (-123.5, 49.0));
    assert!((s.dx - 0.01).abs() < 1e-12 && (s.dy - 0.01).abs() < 1e-12);
}

#[test]
fn classic_float64_reads_back_the_writers_values_exactly() {
    let s = source("classic_geo.nc", &NetcdfRequest::default());
    assert_small_geographic(&s);
    assert_eq!(s.variable, "elevation");
    for row in 0..6 {
        for col in 0..8 {
            let (lat, lon) = node(col, row);
            assert_eq!(value(&s, col, row), field(lat, lon), "node ({col}, {row})");
        }
    }
}

#[test]
fn offset64_descending_latitude_is_flipped_south_first_with_its_fill_value() {
    let s = source("offset64_desc.nc", &NetcdfRequest::default());
    assert_small_geographic(&s);
    for row in 0..6 {
        for col in 0..8 {
            let v = value(&s, col, row);
            if row == 5 && col < 2 {
                assert!(
                    v.is_nan(),
                    "the north row's first nodes are _FillValue: {v}"
                );
            } else {
                let (lat, lon) = node(col, row);
                assert_eq!(v, field(lat, lon) as f32 as f64, "node ({col}, {row})");
            }
        }
    }
}

#[test]
fn nc4_deflate_shuffle_packed_shorts_are_unpacked_and_both_markers_masked() {
    let s = source("nc4_packed.nc", &NetcdfRequest::default());
    assert_small_geographic(&s);
    for row in 0..6 {
        for col in 0..8 {
            let v = value(&s, col, row);
            if (row, col) == (0, 7) || (row, col) == (5, 0) {
                assert!(
                    v.is_nan(),
                    "({col}, {row}) is _FillValue/missing_value: {v}"
                );
            } else {
                let (lat, lon) = node(col, row);
                let packed = ((field(lat, lon) + 1000.0) / 0.5).round();
                assert_eq!(v, packed * 0.5 - 1000.0, "node ({col}, {row})");
            }
        }
    }
}

#[test]
fn a_projected_grid_is_used_in_its_own_metres() {
    let g = netcdf::load(&fixture("nc4_projected.nc"), &NetcdfRequest::default()).unwrap();
    assert_eq!(g.variable, "height");
    assert!(g.tangent_plane.is_none());
    let a: &AscGrid = &g.grid;
    assert_eq!(
        (a.ncols, a.nrows, a.cellsize, a.x0, a.y0),
        (7, 5, 50.0, 500.0, 1000.0)
    );
    assert_eq!(a.nodata, None);
    for row in 0..5 {
        for col in 0..7 {
            assert_eq!(a.get(col, row), Some(3.0 * col as f64 - 7.0 * row as f64));
        }
    }
}

#[test]
fn a_geographic_grid_is_projected_onto_its_tangent_plane() {
    let g = netcdf::load(&fixture("classic_geo.nc"), &NetcdfRequest::default()).unwrap();
    let p = g.tangent_plane.expect("projected");
    assert!((p.origin_lat_deg - 49.025).abs() < 1e-9, "{p:?}");
    assert!((p.origin_lon_deg + 123.465).abs() < 1e-9, "{p:?}");
    // The field is linear in degrees: at the origin it is the centre's
    // value, to the resampling's rounding (10⁻⁴ is 5·10⁻⁸ degree, 5 mm).
    let v = g.grid.sample(fleet_common::geom::v2(0.0, 0.0)).unwrap();
    assert!((v - field(49.025, -123.465)).abs() < 1e-4, "{v}");
    // Square cells as fine as 0.01° of longitude at 49° N (730 m); the
    // 0.05° of latitude (5.56 km) hold a whole number of them.
    let cs = g.grid.cellsize;
    assert!((cs - 730.0).abs() < 5.0, "{cs}");
    let b = g.grid.bounds();
    let h = b.max.y - b.min.y;
    assert!(h <= 5560.0 && h > 5560.0 - cs, "{b:?}");
}

#[test]
fn a_window_reads_only_its_nodes() {
    let req = NetcdfRequest {
        window: Some([49.01, -123.49, 49.03, -123.46]),
        ..NetcdfRequest::default()
    };
    for name in ["classic_geo.nc", "offset64_desc.nc", "nc4_packed.nc"] {
        let s = source(name, &req);
        assert_eq!((s.ncols, s.nrows), (4, 3), "{name}");
        assert!(
            (s.x0 + 123.49).abs() < 1e-12 && (s.y0 - 49.01).abs() < 1e-12,
            "{name}"
        );
        let (lat, lon) = node(1, 1);
        assert!((value(&s, 0, 0) - field(lat, lon)).abs() < 0.5, "{name}");
    }
    // Longitudes given east of 180 (0..360) find the same nodes.
    let east = NetcdfRequest {
        window: Some([49.01, 236.51, 49.03, 236.54]),
        ..NetcdfRequest::default()
    };
    assert_eq!(
        source("classic_geo.nc", &east),
        source("classic_geo.nc", &req)
    );
    let tiny = NetcdfRequest {
        window: Some([49.011, -123.49, 49.012, -123.46]),
        ..NetcdfRequest::default()
    };
    let e = refused("classic_geo.nc", &tiny);
    assert!(e.contains("latitude") && e.contains("at least 2"), "{e}");
    // Across the 180° meridian (179 to -179): refused, not read as the
    // whole width between them.
    let across = NetcdfRequest {
        window: Some([49.01, 179.0, 49.03, -179.0]),
        ..NetcdfRequest::default()
    };
    let e = refused("classic_geo.nc", &across);
    assert!(e.contains("180° meridian") && e.contains("358"), "{e}");
    // A projected window is x0, y0, x1, y1.
    let req = NetcdfRequest {
        window: Some([550.0, 1000.0, 650.0, 1100.0]),
        ..NetcdfRequest::default()
    };
    let s = source("nc4_projected.nc", &req);
    assert_eq!((s.ncols, s.nrows, s.x0, s.y0), (3, 3, 550.0, 1000.0));
}

#[test]
fn several_grids_need_var_and_a_missing_one_is_named() {
    let e = refused("two_vars.nc", &NetcdfRequest::default());
    assert!(e.contains("elevation, tid") && e.contains("--var"), "{e}");
    let tid = NetcdfRequest {
        var: Some("tid".into()),
        ..NetcdfRequest::default()
    };
    assert!(source("two_vars.nc", &tid).frames[0]
        .iter()
        .all(|&v| v == 1.0));
    let nope = NetcdfRequest {
        var: Some("depth".into()),
        ..NetcdfRequest::default()
    };
    let e = refused("two_vars.nc", &nope);
    assert!(
        e.contains("no grid variable `depth`") && e.contains("elevation, tid"),
        "{e}"
    );
}

#[test]
fn bad_files_are_refused_each_with_its_reason() {
    let none = NetcdfRequest::default();
    let e = refused("bad_not_netcdf.nc", &none);
    assert!(e.contains("not a NetCDF file"), "{e}");
    let e = refused("bad_no_coord.nc", &none);
    assert!(e.contains("no coordinate variable `lat`"), "{e}");
    let e = refused("bad_lon_lat.nc", &none);
    assert!(e.contains("x before y") && e.contains("(lon, lat)"), "{e}");
    let e = refused("bad_uneven.nc", &none);
    assert!(
        e.contains("not equally spaced") && e.contains("value 3"),
        "{e}"
    );
    let depth = NetcdfRequest {
        depth: Some(50.0),
        ..NetcdfRequest::default()
    };
    let e = refused("classic_geo.nc", &depth);
    assert!(e.contains("no depth dimension"), "{e}");
    match netcdf::read_source(&fixture("absent.nc"), &none) {
        Err(GridError::Io { .. }) => {}
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

#[test]
fn a_time_series_reads_every_step_at_the_chosen_depth() {
    let req = |depth: Option<f64>| NetcdfRequest {
        var: Some("temp".into()),
        depth,
        ..NetcdfRequest::default()
    };
    let e = refused("series.nc", &req(None));
    assert!(
        e.contains("2 levels (0, 50)") && e.contains("--depth"),
        "{e}"
    );
    let e = refused("series.nc", &req(Some(20.0)));
    assert!(e.contains("no depth level 20"), "{e}");
    let s = source("series.nc", &req(Some(50.0)));
    assert_eq!(s.times_s, vec![0.0, 3600.0, 7200.0]);
    assert_eq!(s.frames.len(), 3);
    for (k, f) in s.frames.iter().enumerate() {
        let (lat, lon) = node(3, 2);
        let want =
            12.0 + 0.5 * k as f64 - 0.02 * 50.0 + 100.0 * (lat - 49.0) - 30.0 * (lon + 123.5);
        assert_eq!(f[2 * 8 + 3], want as f32 as f64, "step {k}");
    }
}

/// The shipped grid as NetCDF-4 (float64, deflate and shuffle, x/y in
/// metres, `_FillValue` for land) loads to the very grid the `.asc` gives.
#[test]
fn the_shipped_grid_as_netcdf4_is_the_ascii_grid() {
    let asc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../terrain/strait_of_georgia.asc");
    let a = AscGrid::load(&asc).unwrap();
    let cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some(fixture("strait_of_georgia_nc4.nc").display().to_string()),
        ..TerrainConfig::default()
    };
    let Terrain::Grid(n) = load_terrain(&cfg, Path::new(".")).unwrap() else {
        panic!("not a grid")
    };
    assert_eq!(
        (n.ncols, n.nrows, n.cellsize, n.x0, n.y0, n.nodata),
        (a.ncols, a.nrows, a.cellsize, a.x0, a.y0, a.nodata)
    );
    assert!(n.values() == a.values(), "values differ");
}

#[test]
fn netcdf_keys_on_another_format_are_refused() {
    let cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some("../terrain/strait_of_georgia.asc".into()),
        var: Some("elevation".into()),
        ..TerrainConfig::default()
    };
    let e = load_terrain(&cfg, Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap_err();
    assert!(e.to_string().contains("NetCDF files only"), "{e}");
}

/// The 3-step series (hourly, `temp` at 50 m) is a field linear in time
/// between its frames; the metrics' truth moves with it: a point on the
/// isocline of time t is at distance 0 from it at t, at every time, and far
/// from the isocline of time 0 once the field has moved.
#[test]
fn a_time_series_is_linear_in_time_and_its_isocline_moves_with_it() {
    use fleet_common::geom::v2;
    use fleet_world::moving_truth::SeriesTruth;
    let cfg = TerrainConfig {
        kind: TerrainKind::Grid,
        file: Some(fixture("series.nc").display().to_string()),
        var: Some("temp".into()),
        depth: Some(50.0),
        ..TerrainConfig::default()
    };
    let terrain = load_terrain(&cfg, Path::new(".")).unwrap();
    let series = terrain.series().expect("a time series");
    assert_eq!(series.times(), &[0.0, 3600.0, 7200.0]);
    let p = v2(120.0, -340.0);
    let f = |t: f64| terrain.value_at(p, t).unwrap();
    // Linear in time: 0.5 °C an hour at every point.
    assert!((f(1800.0) - 0.5 * (f(0.0) + f(3600.0))).abs() < 1e-9);
    assert!(
        (f(3600.0) - f(0.0) - 0.5).abs() < 1e-5,
        "{}",
        f(3600.0) - f(0.0)
    );
    assert!((f(5400.0) - f(3600.0) - 0.25).abs() < 1e-5);
    assert_eq!(f(9000.0), f(7200.0), "held after the last step");
    assert_eq!(
        terrain.value(p),
        Some(f(0.0)),
        "the time-free value is the first frame"
    );

    let level = f(2000.0);
    let mut truth = SeriesTruth::new(&terrain, level).unwrap();
    assert_eq!(truth.step(), 180.0);
    for t in [0.0, 450.0, 1999.0, 2000.0, 2001.0, 3600.0] {
        let (m, _, _) = truth.measure(p, t);
        // The point is on the isocline at t = 2000 s; the isocline moves
        // about 0.5 / |∇f| ≈ 560 m an hour, so it is 0.16 m/s off at
        // other times.
        let want = (t - 2000.0).abs() * 0.5 / 3600.0;
        let grad = {
            let e = 10.0;
            let gx = (terrain.value_at(p + v2(e, 0.0), t).unwrap()
                - terrain.value_at(p - v2(e, 0.0), t).unwrap())
                / (2.0 * e);
            let gy = (terrain.value_at(p + v2(0.0, e), t).unwrap()
                - terrain.value_at(p - v2(0.0, e), t).unwrap())
                / (2.0 * e);
            gx.hypot(gy)
        };
        let want_m = want / grad;
        assert!(
            (m.distance - want_m).abs() < 0.01 * want_m + 0.05,
            "t {t}: distance {} m, expected {want_m} m",
            m.distance
        );
        assert!((m.level_error - want).abs() < 1e-6, "t {t}: {m:?}");
    }
    assert!(truth.extractions <= 4 + 3600 / 180, "{}", truth.extractions);
}

/// `[current.grid]` from the series' `u` and `v` at 50 m: the current of
/// each time, linear between the hourly steps (u = 0.1 (k + 1), v = 0.01 -
/// 0.05 k m/s at step k).
#[test]
fn currents_from_a_model_file_change_in_time() {
    use fleet_common::geom::v2;
    use fleet_common::scenario::{CurrentConfig, GridCurrent};
    use fleet_world::current::{load_grids, Current};
    let file = fixture("series.nc").display().to_string();
    let cfg = CurrentConfig {
        grid: Some(GridCurrent {
            u: file.clone(),
            v: file,
            scale: 1.0,
            u_var: Some("u".into()),
            v_var: Some("v".into()),
            depth: Some(50.0),
        }),
        ..CurrentConfig::default()
    };
    let origin = Some([49.025, -123.465]);
    let none = load_grids(&cfg, Path::new("."), None, 2.0).unwrap_err();
    assert!(none.to_string().contains("needs terrain.origin"), "{none}");
    load_grids(&cfg, Path::new("."), origin, 2.0).unwrap();
    let c = Current::new(&cfg);
    let p = v2(300.0, -200.0);
    for (t, u, v) in [
        (0.0, 0.1, 0.01),
        (1800.0, 0.15, -0.015),
        (3600.0, 0.2, -0.04),
        (7200.0, 0.3, -0.09),
        (9000.0, 0.3, -0.09),
    ] {
        let at = c.at(p, t);
        // float32 storage: 10⁻⁷ m/s.
        assert!(
            (at.x - u).abs() < 1e-7 && (at.y - v).abs() < 1e-7,
            "t {t}: {at:?}"
        );
    }
    let slow = load_grids(&cfg, Path::new("."), origin, 0.25).unwrap_err();
    assert!(slow.to_string().contains("not slower"), "{slow}");
}
