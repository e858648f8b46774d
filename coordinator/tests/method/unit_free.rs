//! The unit-free direction of travel of a restarted coordinator
//! (docs/method.md §12): it cannot know which side the fleet came from, so
//! it keeps the vehicles going the way they are heading, whatever the sign
//! of the field.

use fleet_common::geom::{v2, Vec2};
use fleet_common::scenario::Scenario;
use fleet_coordinator::{Coordinator, Report};

/// The virtual centre's x after a few ticks of a coordinator restarted on a
/// regular pentagon across the level line y = 0 of `a y`, every vehicle
/// heading `theta`.
fn centre_x_after_resume(a: f64, theta: f64) -> f64 {
    let sc = Scenario {
        level: 0.0,
        ..Scenario::default()
    };
    let pts: Vec<Vec2> = (0..5)
        .map(|i| {
            let t = 0.3 + 2.0 * std::f64::consts::PI * i as f64 / 5.0;
            v2(100.0 * t.cos(), 100.0 * t.sin())
        })
        .collect();
    let reports: Vec<Report> = pts
        .iter()
        .enumerate()
        .map(|(id, p)| Report {
            id,
            pos: *p,
            theta,
            measurement: Some(a * p.y),
        })
        .collect();
    let mut co = Coordinator::new(&sc);
    co.resume_keeping(&reports);
    let mut x = 0.0;
    for tick in 0..5 {
        let (_, status) = co.step(tick, &reports);
        x = status.desired_centre.x;
    }
    x
}

#[test]
fn a_restarted_coordinator_keeps_the_fleet_going_its_way() {
    for a in [1.0, -1.0, 1e-3, -1e3] {
        let back = centre_x_after_resume(a, std::f64::consts::PI);
        let ahead = centre_x_after_resume(a, 0.0);
        assert!(back < -1.0 && ahead > 1.0, "a = {a}: {back} {ahead}");
    }
}
