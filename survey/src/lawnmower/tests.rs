use super::*;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

fn rect(w: f64, h: f64, angle: f64) -> Region {
    Region {
        x0: 0.0,
        y0: 0.0,
        x1: w,
        y1: h,
        angle,
    }
}

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
}

fn assert_path(got: &[[f64; 2]], want: &[[f64; 2]]) {
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(close(*g, *w), "{got:?} != {want:?}");
    }
}

#[test]
fn one_vehicle_mows_boustrophedon_half_a_spacing_in() {
    let p = plan(&rect(100.0, 40.0, 0.0), 1, 10.0, Layout::OneLaneEach).unwrap();
    assert_eq!(p.lanes, 4);
    let want = [
        [0.0, 5.0],
        [100.0, 5.0],
        [100.0, 15.0],
        [0.0, 15.0],
        [0.0, 25.0],
        [100.0, 25.0],
        [100.0, 35.0],
        [0.0, 35.0],
    ];
    assert_path(&p.paths[0], &want);
    assert!((p.path_length() - (4.0 * 100.0 + 3.0 * 10.0)).abs() < 1e-9);
    assert_eq!(p.vehicle_lengths().len(), 1);
}

#[test]
fn last_lane_sits_half_a_spacing_in_from_the_far_edge() {
    let p = plan(&rect(100.0, 40.0, 0.0), 1, 15.0, Layout::OneLaneEach).unwrap();
    let ys: Vec<f64> = p.paths[0].iter().step_by(2).map(|q| q[1]).collect();
    assert_eq!(p.lanes, 3);
    for (y, want) in ys.iter().zip([7.5, 22.5, 32.5]) {
        assert!((y - want).abs() < 1e-9, "{ys:?}");
    }
    // A spacing wider than the region gives one lane along the middle.
    let p = plan(&rect(100.0, 40.0, 0.0), 1, 50.0, Layout::OneLaneEach).unwrap();
    assert_path(&p.paths[0], &[[0.0, 20.0], [100.0, 20.0]]);
}

#[test]
fn lanes_along_north_are_spaced_east_west() {
    let p = plan(&rect(100.0, 40.0, FRAC_PI_2), 1, 10.0, Layout::OneLaneEach).unwrap();
    assert_eq!(p.lanes, 10);
    assert!((p.path_length() - (10.0 * 40.0 + 9.0 * 10.0)).abs() < 1e-9);
    for q in &p.paths[0] {
        assert!(
            q[1].abs() < 1e-9 || (q[1] - 40.0).abs() < 1e-9,
            "lane ends on the edges"
        );
    }
}

/// Distance (m) from `p` to segment `a`–`b`.
fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn rotated_lanes_cover_the_whole_rectangle() {
    for angle in [0.05, 0.3, FRAC_PI_4, 1.2, 2.5, -0.7, 3.1] {
        let region = Region {
            x0: 10.0,
            y0: -20.0,
            x1: 130.0,
            y1: 60.0,
            angle,
        };
        let s = 7.0;
        let p = plan(&region, 1, s, Layout::OneLaneEach).unwrap();
        let lanes: Vec<_> = p.paths[0].chunks(2).map(|c| (c[0], c[1])).collect();
        assert_eq!(lanes.len(), p.lanes);
        for seg in &lanes {
            for q in [seg.0, seg.1] {
                assert!(
                    q[0] > 10.0 - 1e-9
                        && q[0] < 130.0 + 1e-9
                        && q[1] > -20.0 - 1e-9
                        && q[1] < 60.0 + 1e-9
                );
            }
        }
        let (mut worst, mut worst_inner): (f64, f64) = (0.0, 0.0);
        for i in 0..=240 {
            for j in 0..=160 {
                let q = [10.0 + 0.5 * i as f64, -20.0 + 0.5 * j as f64];
                let d = lanes
                    .iter()
                    .map(|(a, b)| to_segment(q, *a, *b))
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(d);
                let margin = (q[0] - 10.0)
                    .min(130.0 - q[0])
                    .min(q[1] + 20.0)
                    .min(60.0 - q[1]);
                if margin >= s / angle.sin().abs().min(angle.cos().abs()).max(1e-3) {
                    worst_inner = worst_inner.max(d);
                }
            }
        }
        // Every point is within one spacing of a lane; away from edges that
        // cut the lanes obliquely, within half a spacing.
        assert!(worst <= s + 1e-9, "angle {angle}: {worst}");
        assert!(
            worst_inner <= 0.5 * s + 1e-9,
            "angle {angle}: {worst_inner}"
        );
    }
}

#[test]
fn strips_are_contiguous_and_cover_each_lane_once() {
    let p = plan(&rect(200.0, 120.0, 0.0), 3, 10.0, Layout::OneLaneEach).unwrap();
    assert_eq!(p.lanes, 12);
    let mut ys: Vec<f64> = Vec::new();
    for path in &p.paths {
        assert_eq!(path.len(), 8, "four lanes each");
        ys.extend(path.iter().step_by(2).map(|q| q[1]));
    }
    let want: Vec<f64> = (0..12).map(|k| 5.0 + 10.0 * k as f64).collect();
    assert_eq!(ys, want);
    for l in p.vehicle_lengths() {
        assert!((l - (4.0 * 200.0 + 3.0 * 10.0)).abs() < 1e-9);
    }
}

/// The smallest possible longest strip over every split of `n` lanes
/// (costs from `cost(a, b)`) into at most `v` contiguous runs.
fn brute_force_min_max(n: usize, v: usize, cost: &dyn Fn(usize, usize) -> f64) -> f64 {
    if v == 1 || n == 1 {
        return cost(0, n - 1);
    }
    let mut best = cost(0, n - 1);
    for split in 1..n {
        let rest = brute_force_min_max(n - split, v - 1, &|a, b| cost(a + split, b + split));
        best = best.min(cost(0, split - 1).max(rest));
    }
    best
}

#[test]
fn strips_are_balanced_as_well_as_any_split() {
    for (h, s, v, w) in [
        (100.0, 10.0, 3, 50.0),
        (70.0, 9.0, 4, 30.0),
        (95.0, 11.0, 2, 300.0),
    ] {
        let region = rect(w, h, 0.0);
        let p = plan(&region, v, s, Layout::OneLaneEach).unwrap();
        let lanes = Frame::new(&region).unwrap().lanes(s).unwrap();
        let cost = |a: usize, b: usize| {
            let turns: f64 = (a..b).map(|k| lanes[k + 1].v - lanes[k].v).sum();
            (b - a + 1) as f64 * w + turns
        };
        let best = brute_force_min_max(lanes.len(), v, &cost);
        let ours = p.vehicle_lengths().into_iter().fold(0.0, f64::max);
        assert!(ours <= best + 1e-6, "{ours} > {best}");
        assert!(
            p.paths.iter().all(|path| !path.is_empty()),
            "every vehicle works"
        );
    }
}

#[test]
fn more_vehicles_than_lanes_leaves_some_idle() {
    let p = plan(&rect(100.0, 20.0, 0.0), 4, 10.0, Layout::OneLaneEach).unwrap();
    assert_eq!(p.lanes, 2);
    assert_eq!(p.paths.iter().filter(|path| path.is_empty()).count(), 2);
    assert!((p.path_length() - 200.0).abs() < 1e-9);
}

#[test]
fn line_abreast_passes_cover_vehicles_lanes_each() {
    let p = plan(&rect(100.0, 60.0, 0.0), 3, 10.0, Layout::LineAbreast).unwrap();
    assert_eq!(p.lanes, 6);
    for (i, path) in p.paths.iter().enumerate() {
        let (y0, y1) = (5.0 + 10.0 * i as f64, 35.0 + 10.0 * i as f64);
        assert_path(path, &[[0.0, y0], [100.0, y0], [100.0, y1], [0.0, y1]]);
    }
    assert!((p.path_length() - 3.0 * 230.0).abs() < 1e-9);
    // 7 lanes: the third pass is moved back to end half a spacing in.
    let p = plan(&rect(100.0, 70.0, 0.0), 3, 10.0, Layout::LineAbreast).unwrap();
    let last: Vec<f64> = p.paths.iter().map(|path| path[5][1]).collect();
    assert_eq!(last, vec![45.0, 55.0, 65.0]);
}

#[test]
fn line_abreast_wider_than_the_region_makes_one_centred_pass() {
    let p = plan(&rect(100.0, 20.0, 0.0), 3, 10.0, Layout::LineAbreast).unwrap();
    let ys: Vec<f64> = p.paths.iter().map(|path| path[0][1]).collect();
    assert_eq!(ys, vec![0.0, 10.0, 20.0]);
    assert!((p.path_length() - 300.0).abs() < 1e-9);
}

#[test]
fn bad_plans_are_rejected_with_reasons() {
    let r = rect(100.0, 40.0, 0.0);
    for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            plan(&r, 1, s, Layout::OneLaneEach),
            Err(PlanError::BadSpacing(_))
        ));
    }
    assert_eq!(
        plan(&r, 0, 10.0, Layout::LineAbreast),
        Err(PlanError::NoVehicles)
    );
    assert!(matches!(
        plan(&r, usize::MAX, 10.0, Layout::LineAbreast),
        Err(PlanError::TooManyVehicles { .. })
    ));
    assert!(matches!(
        spacing_for_path(&r, 5000, Layout::OneLaneEach, 100.0),
        Err(PlanError::TooManyVehicles { .. })
    ));
    for bad in [
        rect(0.0, 40.0, 0.0),
        rect(100.0, -1.0, 0.0),
        rect(f64::NAN, 40.0, 0.0),
    ] {
        assert!(matches!(
            plan(&bad, 1, 10.0, Layout::OneLaneEach),
            Err(PlanError::EmptyRegion { .. })
        ));
    }
    assert!(matches!(
        plan(&rect(1.0, 1.0, f64::NAN), 1, 1.0, Layout::OneLaneEach),
        Err(PlanError::BadAngle(_))
    ));
    let err = plan(&rect(10.0, 1e6, 0.0), 1, 1.0, Layout::OneLaneEach).unwrap_err();
    assert!(
        matches!(
            err,
            PlanError::TooManyLanes {
                lanes: 1_000_000,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("wider spacing"));
    for t in [0.0, -5.0, f64::NAN] {
        assert!(matches!(
            spacing_for_path(&r, 1, Layout::OneLaneEach, t),
            Err(PlanError::BadPathLength(_))
        ));
    }
}

#[test]
fn spacing_for_path_matches_the_analytic_lane_count() {
    // Lanes 100 m long across a 40 m width: at s = 40/N one vehicle runs
    // L(N) = 100·N + (40 − 40/N).
    let r = rect(100.0, 40.0, 0.0);
    let s = spacing_for_path(&r, 1, Layout::OneLaneEach, 430.0).unwrap();
    assert!((s - 10.0).abs() < 1e-12, "{s}");
    let s = spacing_for_path(&r, 1, Layout::OneLaneEach, 429.9).unwrap();
    assert!((s - 40.0 / 3.0).abs() < 1e-12, "{s}");
    // Too short for even one lane: the single lane.
    let s = spacing_for_path(&r, 1, Layout::OneLaneEach, 50.0).unwrap();
    assert!((s - 40.0).abs() < 1e-12);
}

#[test]
fn spacing_for_path_is_the_best_of_every_sampled_spacing() {
    for (layout, vehicles, target) in [
        (Layout::OneLaneEach, 1, 2345.0),
        (Layout::OneLaneEach, 3, 5000.0),
        (Layout::LineAbreast, 3, 4000.0),
        (Layout::LineAbreast, 2, 1234.0),
    ] {
        let r = rect(120.0, 90.0, 0.0);
        let s = spacing_for_path(&r, vehicles, layout, target).unwrap();
        let ours = plan(&r, vehicles, s, layout).unwrap().path_length();
        assert!(ours <= target, "{layout:?}: {ours} > {target}");
        for k in 0..3000 {
            let trial = 0.5 + 0.03 * k as f64;
            let l = plan(&r, vehicles, trial, layout).unwrap().path_length();
            assert!(
                l > target || l <= ours + 1e-9,
                "{layout:?} s={trial}: {l} beats {ours}"
            );
        }
    }
}

#[test]
fn spacing_for_path_on_rotated_regions_stays_below_the_target() {
    for angle in [0.4, FRAC_PI_4, 2.0] {
        for layout in [Layout::OneLaneEach, Layout::LineAbreast] {
            let r = Region {
                x0: 0.0,
                y0: 0.0,
                x1: 300.0,
                y1: 200.0,
                angle,
            };
            let target = 6000.0;
            let s = spacing_for_path(&r, 3, layout, target).unwrap();
            let l = plan(&r, 3, s, layout).unwrap().path_length();
            assert!(l <= target && l > 0.8 * target, "{angle} {layout:?}: {l}");
        }
    }
}
