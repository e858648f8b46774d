//! Who is in the polygon when vehicles report late or come and go.

use fleet_common::control::Phase;
use fleet_common::geom::v2;
use fleet_common::scenario::Scenario;
use fleet_coordinator::{Coordinator, Report};

/// Five vehicles scattered far apart (several r_P from each other), as a
/// fleet is before phase 1 has formed anything.
fn scattered() -> Vec<Report> {
    [
        (-400.0, 0.0),
        (0.0, 350.0),
        (380.0, 40.0),
        (150.0, -420.0),
        (-250.0, -300.0),
    ]
    .iter()
    .enumerate()
    .map(|(id, &(x, y))| Report {
        id,
        pos: v2(x, y),
        theta: 0.0,
        measurement: Some(x + y),
    })
    .collect()
}

/// A start on which only two vehicles' first reports were in time (a busy
/// host) holds, and the others, once they report, are members of the
/// polygon being formed, not joiners flying to a slot of a formation that
/// does not exist yet.
#[test]
fn vehicles_reporting_late_at_the_start_form_the_polygon_with_the_others() {
    let sc = Scenario::default();
    let all = scattered();
    let mut co = Coordinator::new(&sc);
    let (_, first) = co.step(0, &all[..2]);
    assert_eq!(first.phase, Phase::Holding);
    let (sp, status) = co.step(1, &all);
    assert_eq!(status.phase, Phase::Forming, "{status:?}");
    assert_eq!(status.active.len(), 5, "{status:?}");
    assert!(status.joining.is_empty(), "{status:?}");
    assert_eq!(sp.len(), 5);
}

/// The same held start once the fleet has formed and is keeping: a
/// vehicle far away that reports for the first time flies to its slot.
#[test]
fn a_far_newcomer_to_a_kept_polygon_joins_through_its_slot() {
    let sc = Scenario::default();
    let r = sc.formation.radius;
    let mut reports: Vec<Report> = (0..4)
        .map(|id| {
            let t = 2.0 * std::f64::consts::PI * id as f64 / 4.0;
            Report {
                id,
                pos: v2(r * t.cos(), r * t.sin()),
                theta: 0.0,
                measurement: Some(0.0),
            }
        })
        .collect();
    let mut co = Coordinator::new(&sc);
    co.resume_keeping(&reports);
    let (_, kept) = co.step(0, &reports);
    assert_eq!(kept.phase, Phase::Keeping, "{kept:?}");
    reports.push(Report {
        id: 4,
        pos: v2(10.0 * r, 0.0),
        theta: 0.0,
        measurement: Some(0.0),
    });
    let (_, status) = co.step(1, &reports);
    assert_eq!(status.joining, vec![4], "{status:?}");
    assert_eq!(status.active.len(), 4, "{status:?}");
}
