//! Narrow water: isobaths closer to the coast than the formation radius
//! (r_P = 100 m here, the -150 m isobath 50 m from the water's edge), where
//! a polygon of the nominal size does not fit. On gridded terrain the
//! formation fits the water by default (`formation.fit_water = "auto"`,
//! docs/method.md §15): it shrinks where the coast holds a vehicle back,
//! slows in the curve's bends while squeezed, and grows back where there
//! is room. On four grids built here (20 m cells, 3 km long, the isobath
//! running into the grid's west and east edges):
//!
//! 1. a shelf against a straight coast;
//! 2. the same against a ragged coast;
//! 3. a channel 260 m wide, the isobath along its north side;
//! 4. a bay 150 m wide and 400 m deep (narrower than 2 r_P) cut into a
//!    straight coast, the isobath going in and out of it;
//!
//! the reference loop, for three seeds each, keeps the centre's RMS
//! distance to the isobath after first contact within 10 % of r_P, covers
//! ≥ 95 % of the reachable stretch, turns at both ends and never puts a
//! vehicle on land or off the grid. Then the bay in lockstep over
//! iceoryx2 equals the reference loop byte for byte.
//!
//! Each run prints its numbers.

use super::open_isobaths::{lockstep_and_reference, Grid};
use fleet_common::geom::Vec2;
use fleet_common::rundir::Metrics;
use fleet_common::scenario::{Scenario, TerrainKind};
use fleet_sim::run_reference;
use fleet_tests::harness::{assert_always_in_water, assert_nothing_left};
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::path::Path;

/// A grid of 150 × 60 cells of 20 m, land where `land` says, and in water
/// a depth that grows with the distance `d` to the nearest land cell's
/// edge: 3 m a metre to -180 m at 60 m, then 0.6 m a metre (the -150 m
/// isobath 50 m out).
fn coast_grid(land: impl Fn(Vec2) -> bool) -> Grid {
    let (nx, ny, h) = (150, 60, 20.0);
    let centre = |col: usize, row: usize| {
        Vec2::new(
            Grid::corner(nx, h) + (col as f64 + 0.5) * h,
            Grid::corner(ny, h) + (row as f64 + 0.5) * h,
        )
    };
    let shore: Vec<Vec2> = (0..ny)
        .flat_map(|row| (0..nx).map(move |col| (col, row)))
        .map(|(col, row)| centre(col, row))
        .filter(|p| land(*p))
        .collect();
    Grid::new(nx, ny, h, |p| {
        if land(p) {
            return None;
        }
        let to_land = shore
            .iter()
            .map(|s| (s - p).norm())
            .fold(f64::INFINITY, f64::min);
        let d = to_land - 0.5 * h;
        Some(if d < 60.0 {
            -3.0 * d
        } else {
            -180.0 - 0.6 * (d - 60.0)
        })
    })
}

fn straight(p: Vec2) -> bool {
    p.y > 100.0
}

fn ragged(p: Vec2) -> bool {
    p.y > 100.0 + 40.0 * (p.x / 90.0).sin() + 15.0 * (p.x / 23.0).sin()
}

fn channel(p: Vec2) -> bool {
    p.y.abs() > 130.0
}

fn bay(p: Vec2) -> bool {
    p.y > 0.0 && !(p.x.abs() < 75.0 && p.y < 400.0)
}

/// The default scenario on `file` at the -150 m level for 60 s, from
/// `start` (the channel's fleet starts in a disc of 40 m: the channel is
/// narrower than the default's).
fn scenario_on(file: &Path, start: [f64; 2], spread: f64, seed: u64) -> Scenario {
    let mut sc = Scenario {
        name: "narrow-water".into(),
        seed,
        ..Scenario::default()
    };
    sc.terrain.kind = TerrainKind::Grid;
    sc.terrain.file = Some(file.to_string_lossy().into_owned());
    sc.level = -150.0;
    sc.duration = 60.0;
    sc.start.centre = start;
    sc.start.spread = spread;
    sc
}

/// Runs `sc` through the reference loop: the checks of the module doc.
fn fits_the_water(sc: &Scenario, tag: &str) -> Metrics {
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let scratch = Scratch::new(tag);
    let m = run_reference(sc, terrain, scratch.path(), &[], |_, _, _| {}).unwrap();
    let rows = assert_always_in_water(scratch.path(), tag);
    assert_eq!(rows, sc.ticks() * sc.vehicles as u64);
    let t = &m.tracking;
    let line = format!(
        "{tag}: first contact {:?} s, reachable {:.0} m, coverage {:.4}, turns {:?}, \
         guard stops {}, RMS {:.4} r_P, max {:.1} m, radius error RMS {:.3}",
        t.first_contact_s,
        t.reachable_length.unwrap_or(f64::NAN),
        t.coverage.unwrap_or(f64::NAN),
        t.turns,
        m.guard_stops,
        t.rms_distance_rel.unwrap_or(f64::NAN),
        t.max_distance.unwrap_or(f64::NAN),
        m.formation.rms_radius_error_rel.unwrap_or(f64::NAN),
    );
    println!("{line}");
    assert!(t.first_contact_s.is_some(), "{line}");
    assert!(t.reachable_length.is_some(), "{line}: not open");
    assert!(t.rms_distance_rel.unwrap_or(1.0) <= 0.10, "{line}");
    assert!(t.coverage.unwrap_or(0.0) >= 0.95, "{line}");
    assert!(
        t.turns.unwrap_or(0) >= 2,
        "{line}: did not turn at both ends"
    );
    m
}

/// Each grid, three seeds.
fn three_seeds(name: &str, land: fn(Vec2) -> bool, start: [f64; 2], spread: f64) {
    let scratch = Scratch::new(name);
    let file = scratch.join(&format!("{name}.asc"));
    coast_grid(land).write_asc(&file);
    for seed in 1..=3 {
        let sc = scenario_on(&file, start, spread, seed);
        assert!(sc.fits_water(), "a grid fits the water by default");
        fits_the_water(&sc, &format!("{name} seed {seed}"));
    }
}

#[test]
fn a_shelf_against_a_straight_coast() {
    three_seeds("straight", straight, [300.0, -250.0], 200.0);
}

#[test]
fn a_shelf_against_a_ragged_coast() {
    three_seeds("ragged", ragged, [300.0, -250.0], 200.0);
}

#[test]
fn a_channel() {
    three_seeds("channel", channel, [200.0, 0.0], 40.0);
}

#[test]
fn a_bay_narrower_than_the_formation() {
    three_seeds("bay", bay, [300.0, -250.0], 200.0);
}

/// The bay as a lockstep fleet over iceoryx2 and by the reference loop:
/// the same vehicles.csv, byte for byte.
#[test]
fn lockstep_equals_reference_in_the_bay() {
    let scratch = Scratch::new("bay-lockstep");
    let file = scratch.join("bay.asc");
    coast_grid(bay).write_asc(&file);
    let (lockstep, reference) = lockstep_and_reference("baylock", &file, "300,-250");
    let va = std::fs::read(lockstep.file("vehicles.csv")).unwrap();
    let vb = std::fs::read(reference.file("vehicles.csv")).unwrap();
    let s = lockstep.summary();
    println!(
        "bay, lockstep: {} bytes of vehicles.csv, RMS {:?} r_P, coverage {:?}, guard stops {}",
        va.len(),
        s.tracking.rms_distance_rel,
        s.tracking.coverage,
        s.guard_stops
    );
    assert!(va.len() > 1_000_000, "{} bytes", va.len());
    assert!(
        va == vb,
        "lockstep vehicles.csv differs from the reference run"
    );
    assert_eq!(s.messages.rejected, 0);
    assert_nothing_left(&lockstep.fleet);
}
