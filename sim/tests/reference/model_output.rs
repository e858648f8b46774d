//! A field that changes in time given as a NetCDF time series
//! (docs/ocean.md "Model output"): the paper's `hills` translating at 10 %
//! of the cruise speed toward 0° (`scenarios/moving-field.toml`, the
//! coping keys on), written frame by frame (1 s apart, 50 m cells) as a
//! NetCDF-3 file, is tracked with RMS within 1.5 × that of the same grid
//! standing still and within 1.2 × that of the same motion given
//! analytically (`[field_motion]`). The test prints the three figures.

use fleet_common::geom::v2;
use fleet_common::scenario::{Scenario, TerrainKind};
use fleet_sim::run_reference;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::{hills, load_terrain};
use std::path::Path;

/// Writes hills translated by `speed` (units/s, toward +x) at `times` on
/// 50 m nodes covering the hills domain and the distance it moves.
fn write_series(path: &Path, times: &[f64], speed: f64) {
    fleet_tests::cdf1::write_translating(path, |x, y| hills(v2(x, y)), times, speed, 50.0).unwrap();
}

#[test]
fn a_translating_series_is_tracked_as_the_analytic_motion() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/moving-field.toml");
    let analytic = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let motion = analytic.field_motion.clone().expect("a moving field");
    let speed = motion.velocity[0];
    assert_eq!(motion.velocity[1], 0.0);
    let scratch = Scratch::new("model-output");
    let times: Vec<f64> = (0..=analytic.duration as usize).map(|t| t as f64).collect();
    let moving = scratch.join("hills_moving.nc");
    let still = scratch.join("hills_still.nc");
    write_series(&moving, &times, speed);
    write_series(&still, &[0.0], speed);
    let from_file = |file: &Path| {
        let mut sc = analytic.clone();
        sc.field_motion = None;
        sc.terrain.kind = TerrainKind::Grid;
        sc.terrain.file = Some(file.to_string_lossy().into_owned());
        sc
    };
    let rms = |sc: &Scenario, tag: &str| {
        let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
        let m = run_reference(sc, terrain, &scratch.join(tag), &[], |_, _, _| {}).unwrap();
        m.tracking
            .rms_distance_rel
            .unwrap_or_else(|| panic!("{tag}: no contact"))
    };
    let series_sc = from_file(&moving);
    let terrain = load_terrain(&series_sc.terrain, Path::new(".")).unwrap();
    assert_eq!(terrain.series().map(|s| s.times().len()), Some(times.len()));
    let r_series = rms(&series_sc, "series");
    let r_still = rms(&from_file(&still), "still");
    let r_analytic = rms(&analytic, "analytic");
    println!(
        "hills at {speed} units/s: series RMS {r_series:.4} r_P, still grid {r_still:.4}, \
         analytic motion {r_analytic:.4} ({:.2} x still, {:.2} x analytic)",
        r_series / r_still,
        r_series / r_analytic
    );
    assert!(
        r_series <= 1.5 * r_still,
        "{r_series} against still {r_still}"
    );
    assert!(
        r_series <= 1.2 * r_analytic,
        "{r_series} against analytic {r_analytic}"
    );
}
