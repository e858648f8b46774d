//! NetCDF terrain through the `fleet` command (docs/terrain.md "NetCDF"):
//! a file written by Python's netCDF4 with CF geographic coordinates (the
//! paper's `hills` in degrees, packed shorts, deflate and shuffle) is read,
//! projected and tracked with RMS ≤ 5 % of r_P in metres, alone and as a
//! window; every bad file, and every bad option, is one line and exit 2;
//! a field that changes in time runs in lockstep as in the reference loop.

use fleet_tests::harness::Launch;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../world/tests/fixtures/netcdf")
        .join(name)
}

/// The paper's start, (-2300, -1100) in hills' frame, as the fixture puts
/// hills: centred on 45° N, 10° E, its x offset by 1000 m, on a sphere of
/// 6 371 km.
fn start() -> String {
    let r = 6_371_000.0_f64;
    let lat = 45.0 + (-1100.0 / r).to_degrees();
    let lon = 10.0 + (-3300.0 / (r * 45f64.to_radians().cos())).to_degrees();
    format!("{lat:.7}N,{lon:.7}E")
}

#[test]
fn a_cf_geographic_file_from_python_is_tracked_in_metres() {
    let nc = fixture("hills_degrees.nc");
    let start = start();
    // The whole grid, and a window of it (0.1° × 0.16°) round the loop.
    for (tag, extra) in [
        ("nc-geo", vec![]),
        ("nc-geo-window", vec!["--window", "44.95,9.92,45.05,10.08"]),
    ] {
        let mut args = vec!["--terrain", nc.to_str().unwrap(), "--start", &start];
        args.extend(extra);
        let r = Launch::new(tag)
            .no_fleet_arg()
            .mode("reference")
            .args(&args)
            .deadline(Duration::from_secs(120))
            .run();
        r.expect_code(0);
        let s = r.summary();
        let rms = s.tracking.rms_distance_rel.expect("contact");
        let cov = s.tracking.coverage.unwrap();
        println!(
            "{tag}: RMS {rms:.4} r_P, coverage {cov:.4}, first contact {:?} s",
            s.tracking.first_contact_s
        );
        assert!(rms <= 0.05, "{tag}: RMS {rms} r_P");
        assert!(cov >= 0.95, "{tag}: coverage {cov}");
        let header = std::fs::read_to_string(r.file("vehicles.csv")).unwrap();
        assert!(header.lines().next().unwrap().ends_with(",lat,lon"));
    }
}

#[test]
fn bad_files_and_options_are_one_line_and_exit_2() {
    let f = |n: &str| fixture(n).to_string_lossy().into_owned();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![f("bad_not_netcdf.nc")], "not a NetCDF file"),
        (vec![f("bad_no_coord.nc")], "no coordinate variable `lat`"),
        (vec![f("bad_lon_lat.nc")], "x before y"),
        (vec![f("bad_uneven.nc")], "not equally spaced"),
        (
            vec![f("two_vars.nc")],
            "several variables could be the field",
        ),
        (
            vec![f("two_vars.nc"), "--var".into(), "bathymetry".into()],
            "no grid variable `bathymetry`",
        ),
        (
            vec![f("classic_geo.nc"), "--window".into(), "49,-123".into()],
            "--window 49,-123: expected LAT0,LON0,LAT1,LON1",
        ),
        (
            vec![f("classic_geo.nc"), "--window".into(), "10,10,11,11".into()],
            "holds 0 node(s)",
        ),
        (
            vec![f("series.nc"), "--var".into(), "temp".into()],
            "pick one with --depth",
        ),
    ];
    for (i, (args, want)) in cases.iter().enumerate() {
        let mut all = vec!["--terrain".to_string()];
        all.extend(args.iter().cloned());
        let r = Launch::new(&format!("nc-bad-{i}"))
            .no_fleet_arg()
            .mode("reference")
            .args_owned(all)
            .deadline(Duration::from_secs(30))
            .run();
        r.expect_code(2);
        let lines: Vec<&str> = r.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{args:?}: {}", r.stderr);
        assert!(lines[0].contains(want), "{args:?}: {}", lines[0]);
    }
}

/// A field that changes in time through the real processes: `hills`
/// translating at 40 units/s (`scenarios/moving-field.toml` without its
/// `[field_motion]`), given as 13 NetCDF frames 5 s apart on 100 m cells.
/// The world process serves the field of each tick: lockstep writes the
/// reference loop's `vehicles.csv` byte for byte, the fleet tracks the
/// moving isocline (RMS ≤ 5 % of r_P) and coverage, which has no fixed
/// line on such a field, is null.
#[test]
fn a_time_series_runs_in_lockstep_as_in_the_reference_loop() {
    use fleet_common::geom::v2;
    use fleet_common::scenario::{Scenario, TerrainKind};
    let dir = fleet_tests::scratch::Scratch::new("nc-series");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/moving-field.toml");
    let mut sc = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let speed = sc.field_motion.take().expect("a moving field").velocity[0];
    let times: Vec<f64> = (0..13).map(|k| 5.0 * k as f64).collect();
    let nc = dir.join("hills_moving.nc");
    // 100 m nodes over the hills domain and the 2,400 m the field moves.
    fleet_tests::cdf1::write_translating(
        &nc,
        |x, y| fleet_world::terrain::hills(v2(x, y)),
        &times,
        speed,
        100.0,
    )
    .unwrap();
    sc.terrain.kind = TerrainKind::Grid;
    sc.terrain.file = Some(nc.to_string_lossy().into_owned());
    let file = dir.join("series.toml");
    std::fs::write(&file, sc.to_toml()).unwrap();
    let runs: Vec<_> = ["reference", "lockstep"]
        .iter()
        .map(|mode| {
            let r = Launch::new(&format!("nc-series-{mode}"))
                .scenario(&file)
                .mode(mode)
                .deadline(Duration::from_secs(180))
                .run();
            r.expect_code(0);
            r
        })
        .collect();
    let s = runs[0].summary();
    let rms = s.tracking.rms_distance_rel.expect("contact");
    println!("hills series in lockstep: RMS {rms:.4} r_P");
    assert!(rms <= 0.05, "RMS {rms} r_P");
    assert_eq!(s.tracking.coverage, None);
    let a = std::fs::read(runs[0].file("vehicles.csv")).unwrap();
    let b = std::fs::read(runs[1].file("vehicles.csv")).unwrap();
    assert!(a.len() > 100_000, "{} bytes", a.len());
    assert!(
        a == b,
        "lockstep's vehicles.csv differs from the reference loop's"
    );
}
