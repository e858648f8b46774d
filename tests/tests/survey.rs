//! Survey missions through the real fleet (`./launch.sh survey`): a ladder
//! of isoclines on `hills` charted level after level with transits between
//! them, byte for byte as the reference loop flies it; a vehicle killed in a
//! transit; a path budget; bad `[survey]` input; the chart on the shipped
//! Strait of Georgia grid; the map against the sensor noise; the lawnmower
//! on the same path; and `map.tif` read back by GDAL, an independent
//! GeoTIFF reader.

use fleet_common::geom::Vec2;
use fleet_common::rundir::{FormationRecord, RunDir, Summary, SurveySummary};
use fleet_tests::harness::{Launch, Ran};
use fleet_tests::scratch::Scratch;
use fleet_world::metrics::TrueIsocline;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name)
}

/// `survey` on `file` with `extra`, in `mode`.
fn survey(tag: &str, file: &str, mode: &str, extra: &[&str]) -> Ran {
    let launch = Launch::new(tag)
        .args(&["survey"])
        .scenario(scenario(file))
        .mode(mode)
        .args(extra)
        .deadline(Duration::from_secs(240));
    let launch = match mode {
        "reference" => launch.no_fleet_arg(),
        _ => launch,
    };
    let r = launch.run();
    assert!(r.status.success(), "{tag}: {}\n{}", r.status, r.stderr);
    r
}

fn survey_of(s: &Summary) -> &SurveySummary {
    s.survey.as_ref().expect("a survey's summary has `survey`")
}

fn rows(r: &Ran) -> Vec<FormationRecord> {
    RunDir::new(&r.out).read_formation().unwrap()
}

/// Each level of an isocline survey: tracked round (coverage ≥ 0.95) and
/// charted to r_P / 10 over ≥ 95 % of the stretch reached.
fn assert_every_level_charted(tag: &str, v: &SurveySummary) {
    assert_eq!(v.levels_done, v.levels_total, "{tag}: {v:?}");
    assert_eq!(v.ended, "all-levels", "{tag}");
    for l in &v.levels {
        let cov = l.coverage.unwrap_or(0.0);
        let charted = l.reachable_charted_fraction.unwrap_or(0.0);
        let mean = l.mean_error_rel.unwrap_or(f64::INFINITY);
        println!(
            "{tag} level {}: coverage {cov:.3}, chart mean {:.2} % of r_P, charted {:.3} of {:.0} m reached",
            l.level,
            100.0 * mean,
            charted,
            l.reachable_length
        );
        assert!(cov >= 0.95, "{tag} level {}: coverage {cov}", l.level);
        assert!(mean <= 0.1, "{tag} level {}: mean {mean} r_P", l.level);
        assert!(
            charted >= 0.95,
            "{tag} level {}: charted {charted}",
            l.level
        );
        assert!(l.reachable_length > 0.0, "{tag} level {}", l.level);
    }
}

/// The times the ladder moved on (the `level` column changing), with the
/// level it moved to.
fn switches(rows: &[FormationRecord]) -> Vec<(f64, f64)> {
    rows.windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0].survey?, w[1].survey?);
            (a.level != b.level).then_some((w[1].t, b.level))
        })
        .collect()
}

/// When the centre first came within 5 % of r_P of `level`'s true
/// isoline after `from` s.
fn contact_after(rows: &[FormationRecord], level: f64, from: f64, r_p: f64) -> Option<f64> {
    let terrain = fleet_world::Terrain::Hills;
    let truth = TrueIsocline::extract(&terrain, level);
    rows.iter()
        .filter(|r| r.t >= from)
        .find(|r| truth.index.distance(Vec2::new(r.centroid.0, r.centroid.1)) <= 0.05 * r_p)
        .map(|r| r.t)
}

/// Three levels of `hills`: each tracked round and charted to r_P / 10,
/// the ladder climbing between them (a transit: at each switch the centre
/// is off the next isoline and reaches it later), `levels_done` counting
/// up in the status; the lockstep fleet writes the same `vehicles.csv`,
/// `formation.csv` and `chart.geojson` as the reference loop, byte for
/// byte, and every product of the run directory.
#[test]
fn a_survey_of_three_levels_on_hills_climbs_from_level_to_level_as_the_reference_loop_does() {
    let lock = survey("svy-lock", "survey-hills.toml", "lockstep", &[]);
    let refr = survey("svy-ref", "survey-hills.toml", "reference", &[]);
    for f in ["vehicles.csv", "formation.csv", "chart.geojson"] {
        assert!(
            std::fs::read(lock.file(f)).unwrap() == std::fs::read(refr.file(f)).unwrap(),
            "lockstep and reference differ in {f}"
        );
    }
    let s = lock.summary();
    assert_eq!(s.status, "completed", "{:?}", s.reason);
    let v = survey_of(&s);
    assert_every_level_charted("hills", v);
    assert_eq!(v.pattern, "isoclines");
    let rows = rows(&lock);
    let sw = switches(&rows);
    assert_eq!(
        sw.iter().map(|s| s.1).collect::<Vec<_>>(),
        vec![4000.0, 4500.0],
        "the ladder climbs from 3500 to 4000 to 4500"
    );
    let r_p = s.formation_radius;
    for &(t, level) in &sw {
        let contact = contact_after(&rows, level, t, r_p).expect("reaches the next level");
        assert!(contact > t, "level {level}: no transit at {t} s");
        println!("transit to {level}: {t:.2} s to {contact:.2} s");
    }
    let done: Vec<u32> = rows
        .iter()
        .filter_map(|r| r.survey)
        .map(|c| c.levels_done)
        .collect();
    assert!(
        done.windows(2).all(|w| w[1] >= w[0]),
        "levels_done only grows"
    );
    assert_eq!(done.last(), Some(&3));
    // The products: the chart has one feature per level.
    let chart: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lock.file("chart.geojson")).unwrap())
            .unwrap();
    let levels: Vec<f64> = chart["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["properties"]["level"].as_f64().unwrap())
        .collect();
    assert_eq!(levels, vec![3500.0, 4000.0, 4500.0]);
    for f in ["map.tif", "map_error.tif", "map.png", "survey.csv"] {
        assert!(lock.file(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(lock.file("survey.csv")).unwrap();
    assert!(csv.starts_with("checkpoint,t_s,distance_km,levels_done,readings,map_rmse"));
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
}

/// A vehicle SIGKILLed while the fleet climbs from the first level to the
/// second: the four left re-form, and the survey goes on to chart every
/// level as before.
#[test]
fn a_vehicle_killed_in_a_transit_is_survived_and_the_survey_completes() {
    let refr = survey("svy-kill-ref", "survey-hills.toml", "reference", &[]);
    let rows = rows(&refr);
    let r_p = refr.summary().formation_radius;
    let (t, level) = switches(&rows)[0];
    let contact = contact_after(&rows, level, t, r_p).unwrap();
    let kill = format!("2@{:.2}", t + 0.4 * (contact - t));
    let r = survey(
        "svy-kill",
        "survey-hills.toml",
        "lockstep",
        &["--kill", &kill],
    );
    let s = r.summary();
    assert_eq!(s.status, "completed", "{:?}", s.reason);
    assert_eq!(s.vehicles.final_active, 4);
    assert_eq!(s.faults.len(), 1);
    assert!(s.faults[0].detected_s.is_some(), "{:?}", s.faults[0]);
    assert_every_level_charted("kill", survey_of(&s));
}

/// A budget of 60 km (a third of the ladder's path) ends the survey
/// during its first levels: `ended = "budget"`, the run `completed` (it
/// did what it was asked) with the levels it reached. The coordinator's
/// odometer stops within a tick's travel of the five vehicles past the
/// budget. In lockstep the run stops at that tick, so the true path is as
/// long. In realtime the world stops at the first status that says so,
/// and the true path is no shorter than the odometer: the odometer sums
/// the reported positions in the order of their ticks, whose chords are
/// never longer than the path flown (a late vehicle seen where it will be
/// and then where it was would count its path twice).
#[test]
fn a_path_budget_ends_the_survey_with_its_status_in_lockstep_and_realtime() {
    // A wall-clock run whose timing is checked: one such fleet at a time.
    let _turn = fleet_tests::harness::wall_clock_turn();
    // Five vehicles at up to v_max = 600 for one tick of 10 ms, in km.
    let tick_km = 5.0 * 600.0 * 0.01 / 1000.0;
    for mode in ["lockstep", "realtime"] {
        let tag = format!("svy-budget-{mode}");
        let extra: &[&str] = match mode {
            "realtime" => &["--speed", "4", "--budget-km", "60"],
            _ => &["--budget-km", "60"],
        };
        let r = survey(&tag, "survey-hills.toml", mode, extra);
        let s = r.summary();
        assert_eq!(s.status, "completed", "{mode}: {:?}", s.reason);
        let v = survey_of(&s);
        assert_eq!(v.ended, "budget", "{mode}");
        assert!(v.levels_done < v.levels_total, "{mode}: {v:?}");
        let rows = rows(&r);
        let spent = rows
            .iter()
            .position(|r| {
                r.survey
                    .is_some_and(|c| c.state == fleet_bus::msg::StatusMsg::SURVEY_BUDGET)
            })
            .expect("the status says the budget is spent");
        let odometer_km = rows[spent].survey.unwrap().path / 1000.0;
        println!(
            "{mode}: odometer {odometer_km} km, true path {} km for a budget of 60 km",
            v.path_km
        );
        assert_eq!(
            spent,
            rows.len() - 1,
            "{mode}: the world stops at the status"
        );
        // The budget ends at the first decision whose odometer reaches it:
        // the one before had not.
        let before_km = spent
            .checked_sub(1)
            .and_then(|k| rows[k].survey)
            .map(|c| c.path / 1000.0)
            .expect("a decision before the budget's");
        assert!(
            before_km < 60.0 && odometer_km >= 60.0,
            "{mode}: the odometer went from {before_km} km to {odometer_km} km"
        );
        // In lockstep every vehicle reports every tick, so that decision
        // adds one tick's travel at most. (In realtime a vehicle whose
        // reports came late adds its travel since its last one used, which
        // no fixed number of ticks bounds.)
        if mode == "lockstep" {
            assert!(
                odometer_km <= 60.0 + tick_km,
                "lockstep: the coordinator's odometer {odometer_km} km"
            );
        }
        match mode {
            "lockstep" => assert!(
                (v.path_km - odometer_km).abs() < 1e-6,
                "lockstep: path {} km against the odometer's {odometer_km} km",
                v.path_km
            ),
            _ => assert!(
                v.path_km >= odometer_km - 1e-6,
                "realtime: path {} km is shorter than the odometer's {odometer_km} km",
                v.path_km
            ),
        }
    }
}

/// Levels outside the field's range, a step of 0, a budget of 0 (from the
/// command line and from a scenario file): one line naming the key, exit
/// 2, nothing started.
#[test]
fn bad_survey_input_is_one_clear_line_and_exit_2() {
    let dir = Scratch::new("svy-bad");
    let file = dir.join("bad.toml");
    let text = std::fs::read_to_string(scenario("survey-hills.toml"))
        .unwrap()
        .replace(
            "levels = [3500.0, 4000.0, 4500.0]",
            "levels = { from = 3500.0, to = 4500.0, step = 0.0 }",
        );
    std::fs::write(&file, text).unwrap();
    let hills = scenario("survey-hills.toml");
    let hills = hills.to_str().unwrap();
    for (argv, says) in [
        (
            vec!["--scenario", hills, "--levels", "99999"],
            "survey.levels",
        ),
        (
            vec!["--scenario", hills, "--levels", "3500:4500:0"],
            "survey.levels.step",
        ),
        (
            vec!["--scenario", hills, "--budget-km", "0"],
            "survey.budget_km",
        ),
        (
            vec!["--scenario", file.to_str().unwrap()],
            "survey.levels.step",
        ),
    ] {
        let r = Launch::new("svy-bad").args(&["survey"]).args(&argv).run();
        r.expect_code(2);
        let lines: Vec<&str> = r.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{argv:?}: {}", r.stderr);
        assert!(lines[0].starts_with("error: "), "{}", lines[0]);
        assert!(lines[0].contains(says), "{argv:?}: {}", lines[0]);
        assert!(!r.out.join("vehicles.csv").exists());
    }
}

/// The shipped Strait of Georgia grid at AUV scale: the 325, 350 and
/// 375 m isobaths each charted within r_P / 10 over ≥ 95 % of the piece
/// the fleet reached; and `map.tif` as GDAL reads it: the grid's shape and
/// transform, NODATA outside the region, the map's values inside it.
#[test]
fn the_strait_of_georgia_survey_charts_its_isobaths_and_gdal_reads_its_map() {
    let r = survey(
        "svy-sog",
        "survey-auv-strait-of-georgia.toml",
        "reference",
        &[],
    );
    let s = r.summary();
    let v = survey_of(&s);
    assert_every_level_charted("strait-of-georgia", v);
    let grid =
        fleet_world::terrain::AscGrid::load(&scenario("../terrain/strait_of_georgia.asc")).unwrap();
    // The header's corner, from the centre of the south-west cell.
    let west = grid.x0 - grid.cellsize / 2.0;
    let north = grid.y0 + (grid.nrows as f64 - 0.5) * grid.cellsize;
    let info = gdalinfo(&r.file("map.tif"));
    let band = &info["bands"][0];
    assert_eq!(info["size"], serde_json::json!([grid.ncols, grid.nrows]));
    let gt = geo_transform(&info);
    let expect = [west, grid.cellsize, 0.0, north, 0.0, -grid.cellsize];
    for (a, b) in gt.iter().zip(expect) {
        assert!(
            (a - b).abs() <= 1e-6 * b.abs().max(1.0),
            "{gt:?} against {expect:?}"
        );
    }
    let nodata = band["noDataValue"].as_f64().expect("a NODATA value");
    // Every pixel as GDAL decodes it (an ASCII grid of the GeoTIFF).
    let values = gdal_pixels(&r.file("map.tif"), &Scratch::new("svy-sog-asc"));
    let [x0, y0, x1, y1] = v.region;
    let (mut outside, mut inside_valid) = (0, 0);
    for (k, &z) in values.iter().enumerate() {
        let (col, row) = (k % grid.ncols, k / grid.ncols);
        let x = west + (col as f64 + 0.5) * grid.cellsize;
        let y = north - (row as f64 + 0.5) * grid.cellsize;
        let inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
        if !inside {
            assert_eq!(z, nodata, "pixel ({col}, {row}) outside the region");
            outside += 1;
        } else if z != nodata {
            assert!((-1500.0..=0.0).contains(&z), "pixel ({col}, {row}): {z}");
            inside_valid += 1;
        }
    }
    println!("map.tif: {outside} NODATA pixels outside the region, {inside_valid} mapped inside");
    assert!(outside > 0 && inside_valid > 1000);
}

/// `survey-auv-hills` with 0.5 m of sensor noise: the map at the readings
/// is within the noise of the truth; then a lawnmower on the same path
/// (`--match-path`) flies its lanes to the end, within a few per cent of
/// that path, and charts the same levels from its own map.
#[test]
fn the_map_is_within_the_sensor_noise_and_a_lawnmower_matches_the_path() {
    let iso = survey("svy-auv", "survey-auv-hills.toml", "reference", &[]);
    let s = iso.summary();
    let v = survey_of(&s);
    assert_every_level_charted("auv-hills", v);
    let at = v.readings_rmse.unwrap();
    println!("map at the readings: RMSE {at:.3} m against 0.5 m of noise");
    assert!(at <= 0.5, "{at}");
    let dir = iso.out.to_str().unwrap();
    let mow = survey(
        "svy-mow",
        "survey-auv-hills.toml",
        "reference",
        &["--match-path", dir],
    );
    let m = mow.summary();
    let w = survey_of(&m);
    assert_eq!(w.pattern, "lawnmower");
    assert_eq!(w.ended, "all-lanes");
    // The lanes' direction is the scenario's (east-west unless it says),
    // and only a lawnmower has one.
    assert_eq!((w.lane_angle, v.lane_angle), (Some(0.0), None));
    let ratio = w.path_km / v.path_km;
    println!(
        "lawnmower: {:.1} km at lanes {:.1} m apart against {:.1} km ({ratio:.3})",
        w.path_km,
        w.lane_spacing.unwrap(),
        v.path_km
    );
    assert!((0.95..1.05).contains(&ratio), "{ratio}");
    assert_eq!(w.levels.len(), 3);
    assert!(w.levels.iter().all(|l| l.mean_error.is_some()));
    assert!(m.formation.rms_radius_error_rel.is_none());
}

/// A survey of a GeoTIFF in UTM zone 10 N: `map.tif` has the input's
/// transform and CRS as GDAL reads them.
#[test]
fn map_tif_keeps_a_geotiffs_georeferencing_as_gdal_reads_it() {
    let dir = Scratch::new("svy-tif");
    let tif = dir.join("knoll.tif");
    // A knoll 40 m high on a 60 m deep plain, 10 m cells.
    let (ncols, nrows, cell) = (120usize, 100usize, 10.0);
    let (west, north) = (500_000.0, 5_400_000.0);
    let mut z = Vec::with_capacity(ncols * nrows);
    for row in 0..nrows {
        for col in 0..ncols {
            let (x, y) = (col as f64 * cell - 600.0, 500.0 - row as f64 * cell);
            z.push(Some(
                -60.0 + 40.0 * (-(x * x + y * y) / (2.0 * 250.0f64.powi(2))).exp(),
            ));
        }
    }
    let georef = fleet_world::terrain::GridGeoref {
        ncols,
        nrows,
        west,
        north,
        dx: cell,
        dy: cell,
        crs: fleet_world::terrain::Crs::Projected { epsg: Some(32610) },
    };
    fleet_world::terrain::geotiff::write::write_f32(&tif, &georef, &z, -9999.0).unwrap();
    let r = Launch::new("svy-tif")
        .args(&["survey", "--terrain", tif.to_str().unwrap()])
        .args(&[
            "--levels",
            "-45,-35",
            "--start",
            "auto",
            "--mode",
            "reference",
        ])
        .args(&["--set", "formation.radius=20", "--budget-km", "4"])
        .no_fleet_arg()
        .run();
    assert!(r.status.success(), "{}", r.stderr);
    let info = gdalinfo(&r.file("map.tif"));
    assert_eq!(info["size"], serde_json::json!([ncols, nrows]));
    let gt = geo_transform(&info);
    assert_eq!(gt, vec![west, cell, 0.0, north, 0.0, -cell]);
    let wkt = info["coordinateSystem"]["wkt"].as_str().unwrap_or("");
    assert!(
        wkt.contains("UTM zone 10N") && wkt.contains("32610"),
        "{wkt}"
    );
    assert!(info["bands"][0]["noDataValue"].as_f64().is_some());
}

/// `gdalinfo -json`'s geotransform: west, cell width, 0, north, 0, −cell
/// height.
fn geo_transform(info: &serde_json::Value) -> Vec<f64> {
    info["geoTransform"]
        .as_array()
        .expect("gdalinfo gives a geoTransform")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// `gdalinfo -json FILE`, GDAL installed from Debian's packages when it is
/// missing.
fn gdalinfo(file: &Path) -> serde_json::Value {
    ensure_gdal();
    let out = Command::new("gdalinfo")
        .args(["-json"])
        .arg(file)
        .output()
        .expect("gdalinfo runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("gdalinfo's JSON")
}

/// Every pixel of band 1 as GDAL decodes it (row 0 north), by way of an
/// ESRI ASCII grid written by `gdal_translate`.
fn gdal_pixels(file: &Path, dir: &Scratch) -> Vec<f64> {
    ensure_gdal();
    let asc = dir.join("map.asc");
    let out = Command::new("gdal_translate")
        .args(["-q", "-of", "AAIGrid"])
        .arg(file)
        .arg(&asc)
        .output()
        .expect("gdal_translate runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&asc).unwrap();
    text.lines()
        .filter(|l| !l.starts_with(|c: char| c.is_ascii_alphabetic()))
        .flat_map(|l| l.split_whitespace().map(|v| v.parse::<f64>().unwrap()))
        .collect()
}

/// GDAL's command-line tools, from Debian's `gdal-bin` if they are missing
/// (as root, which CI is); otherwise the test says what to install.
fn ensure_gdal() {
    static ONCE: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let mut ok = ONCE.lock().unwrap_or_else(|e| e.into_inner());
    if *ok {
        return;
    }
    let have = || {
        Command::new("gdalinfo")
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if !have() {
        let apt = |args: &[&str]| {
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .output()
                .is_ok_and(|o| o.status.success())
        };
        let install = ["install", "-y", "-q", "--no-install-recommends", "gdal-bin"];
        if !apt(&install) {
            apt(&["update", "-q"]);
            apt(&install);
        }
    }
    assert!(
        have(),
        "GDAL's gdalinfo is needed to read map.tif independently: install Debian's gdal-bin"
    );
    *ok = true;
}
