//! Forming the polygon from random starts: for N = 3..8, 20 seeds each, vehicles placed
//! uniformly at random in a disc of radius 2·r_P with random headings.
//! The formation must reach a regular N-gon in counter-clockwise order
//! (RMS angle error < 0.02 rad, radius spread < 1 %) within 30 s of
//! simulated time without ever collapsing, and formation keeping must then
//! hold the radius within 1 % of r_P.

use fleet_common::control::Phase;
use fleet_common::geom::{centroid, v2, Vec2};
use fleet_common::scenario::Scenario;
use fleet_coordinator::formation::formation_error;
use fleet_sim::RefSim;
use fleet_world::Terrain;

struct Outcome {
    formed_at: Option<f64>,
    min_mean_radius: f64,
    keeping_radius_err: f64,
    ccw: bool,
}

fn run(n: usize, seed: u64) -> Outcome {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.vehicles = n;
    sc.seed = seed;
    sc.start.spread = 2.0 * sc.formation.radius;
    // Far from the isocline, so the keeping check sees a climbing (moving) formation.
    sc.start.centre = [-4000.0, -3000.0];
    let r_p = sc.formation.radius;
    let mut sim = RefSim::new(&sc, Terrain::Hills);
    let mut formed_at = None;
    let mut min_mean_radius = f64::INFINITY;
    let mut keeping_since = None;
    let mut keeping_radius_err: f64 = 0.0;
    let mut ccw = false;
    let ticks_30s = (30.0 / sc.dt) as u64;
    let keep_check = (10.0 / sc.dt) as u64;
    for tick in 0..(ticks_30s + 2 * keep_check) {
        let status = sim.control();
        let pts: Vec<Vec2> = status
            .active
            .iter()
            .map(|&i| {
                let p = sim.world.poses[i];
                v2(p.x, p.y)
            })
            .collect();
        let e = formation_error(&pts, r_p);
        if tick > 0 {
            min_mean_radius = min_mean_radius.min(e.mean_radius);
        }
        if formed_at.is_none() && tick <= ticks_30s && e.angle_rms < 0.02 && e.spread_rel < 0.01 {
            formed_at = Some(tick as f64 * sc.dt);
            // Counter-clockwise: every consecutive pair turns left about the centroid.
            let c = centroid(&pts).unwrap();
            ccw = (0..pts.len()).all(|k| {
                let a = pts[k] - c;
                let b = pts[(k + 1) % pts.len()] - c;
                a.x * b.y - a.y * b.x > 0.0
            });
        }
        if status.phase == Phase::Keeping && keeping_since.is_none() {
            keeping_since = Some(tick);
        }
        if let Some(k0) = keeping_since {
            if tick >= k0 + keep_check {
                keeping_radius_err = keeping_radius_err.max(e.radius_rms_rel);
            }
        }
        sim.advance();
    }
    assert!(
        keeping_since.is_some(),
        "N={n} seed={seed}: never entered formation keeping"
    );
    Outcome {
        formed_at,
        min_mean_radius,
        keeping_radius_err,
        ccw,
    }
}

#[test]
fn random_starts_form_a_regular_polygon_and_keep_its_radius() {
    let mut worst_time: f64 = 0.0;
    let mut worst_keep: f64 = 0.0;
    let mut min_radius = f64::INFINITY;
    let mut failures = Vec::new();
    for n in 3..=8 {
        for seed in 1..=20 {
            let o = run(n, seed);
            min_radius = min_radius.min(o.min_mean_radius);
            worst_keep = worst_keep.max(o.keeping_radius_err);
            match o.formed_at {
                Some(t) => worst_time = worst_time.max(t),
                None => failures.push(format!("N={n} seed={seed}: not formed in 30 s")),
            }
            if o.formed_at.is_some() && !o.ccw {
                failures.push(format!("N={n} seed={seed}: not counter-clockwise"));
            }
            if o.min_mean_radius < 0.2 * 100.0 {
                failures.push(format!(
                    "N={n} seed={seed}: collapsed (mean radius {:.1})",
                    o.min_mean_radius
                ));
            }
            if o.keeping_radius_err >= 0.01 {
                failures.push(format!(
                    "N={n} seed={seed}: keeping radius error {:.4}",
                    o.keeping_radius_err
                ));
            }
        }
    }
    println!(
        "120 starts: slowest formation {worst_time:.2} s, smallest mean radius {min_radius:.1}, \
         worst radius error while keeping {:.5} (relative)",
        worst_keep
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
