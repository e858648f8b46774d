//! The reference loop on the paper's five runs (docs/method.md §9) meets
//! the accuracy bounds set for them, measured from first contact to the end:
//! RMS and p95 distance of the formation centre to the true isocline (in
//! units of r_P), formation radius error, and coverage of the closed
//! contour. Each test prints its measured numbers.

use fleet_common::rundir::Metrics;
use fleet_common::scenario::Scenario;
use fleet_sim::run_reference;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::path::Path;

fn run(name: &str) -> Metrics {
    let sc = Scenario::builtin(name).unwrap();
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let dir = Scratch::new(name);
    let s = run_reference(&sc, terrain, dir.path(), &[], |_, _, _| {}).unwrap();
    let t = &s.tracking;
    println!(
        "{name}: rms {:.4} r_P, p95 {:.4} r_P, max {:.2}, coverage {:.4}, first contact {:.2} s, loop {:.2} s, \
         radius rms {:.2e}, angle rms {:.2e}",
        t.rms_distance_rel.unwrap(),
        t.p95_distance_rel.unwrap(),
        t.max_distance.unwrap(),
        t.coverage.unwrap(),
        t.first_contact_s.unwrap(),
        t.loop_time_s.unwrap_or(f64::NAN),
        s.formation.rms_radius_error_rel.unwrap(),
        s.formation.rms_angle_error_rad.unwrap(),
    );
    s
}

fn check(s: &Metrics, rms_max: f64, p95_max: Option<f64>) {
    let t = &s.tracking;
    let rms = t.rms_distance_rel.unwrap();
    let p95 = t.p95_distance_rel.unwrap();
    assert!(t.first_contact_s.is_some(), "never reached the isocline");
    assert!(rms <= rms_max, "RMS distance {rms:.4} r_P > {rms_max}");
    if let Some(p) = p95_max {
        assert!(p95 <= p, "p95 distance {p95:.4} r_P > {p}");
    }
    let cov = t.coverage.unwrap();
    assert!(cov >= 0.98, "coverage {cov}");
    assert!(t.loop_time_s.is_some(), "did not go all the way round");
    let r = s.formation.rms_radius_error_rel.unwrap();
    assert!(r <= 0.01, "radius RMS error {r}");
}

#[test]
fn paper_fig5a_small_normal_forcing() {
    check(&run("paper-fig5a"), 0.025, Some(0.04));
}

#[test]
fn paper_fig5b_rugged_terrain() {
    check(&run("paper-fig5b"), 0.04, Some(0.08));
}

#[test]
fn paper_fig5c_high_normal_gain() {
    check(&run("paper-fig5c"), 0.025, Some(0.04));
}

#[test]
fn paper_fig6a_smooth_switching() {
    check(&run("paper-fig6a"), 0.05, None);
}

#[test]
fn paper_fig6b_lookahead() {
    check(&run("paper-fig6b"), 0.025, Some(0.04));
}

/// Two reference runs of the same scenario and seed write byte-identical
/// `vehicles.csv` (with noisy, dropping sensors, so the seeded streams are
/// exercised too); another seed writes a different one.
#[test]
fn reference_runs_are_deterministic() {
    let mut sc = Scenario::builtin("paper-fig5b").unwrap();
    sc.duration = 15.0;
    sc.sensor.noise = fleet_common::scenario::NoiseKind::Gaussian;
    sc.sensor.noise_level = 5.0;
    sc.sensor.dropout = 0.05;
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let a = Scratch::new("det-a");
    let b = Scratch::new("det-b");
    let c = Scratch::new("det-c");
    run_reference(&sc, terrain.clone(), a.path(), &[], |_, _, _| {}).unwrap();
    run_reference(&sc, terrain.clone(), b.path(), &[], |_, _, _| {}).unwrap();
    let mut other = sc.clone();
    other.seed = 99;
    run_reference(&other, terrain, c.path(), &[], |_, _, _| {}).unwrap();
    let va = std::fs::read(a.join("vehicles.csv")).unwrap();
    let vb = std::fs::read(b.join("vehicles.csv")).unwrap();
    let vc = std::fs::read(c.join("vehicles.csv")).unwrap();
    assert!(va.len() > 100_000, "vehicles.csv has {} bytes", va.len());
    assert!(va == vb, "same seed, different vehicles.csv");
    assert!(va != vc, "another seed gave the same vehicles.csv");
    assert_eq!(
        std::fs::read(a.join("formation.csv")).unwrap(),
        std::fs::read(b.join("formation.csv")).unwrap()
    );
}

/// Each scenario file under `scenarios/` parses strictly and equals the
/// built-in scenario of the same name.
#[test]
fn scenario_files_match_the_builtins() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    for name in fleet_common::scenario::BUILTIN_NAMES {
        let path = dir.join(format!("{name}.toml"));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let sc = Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(sc, Scenario::builtin(name).unwrap(), "{name}");
    }
}
