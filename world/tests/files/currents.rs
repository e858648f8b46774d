//! The world in a current (docs/ocean.md):
//!
//! 1. A vehicle at rest drifts with the current exactly: a steady current
//!    carries it `c t`, a tide the closed-form integral of its speed (to
//!    1e-9 units over 60 s, i.e. rounding).
//! 2. The world's tick (exact arc + exact drift, or exact arc + RK4 drift
//!    for a spatial current) agrees with a fine, independent integration of
//!    the full equations `ṗ = v (cos θ, sin θ) + c(p, t)`, `θ̇ = ω` (classical
//!    RK4 on (x, y, θ) at dt/100): within 1e-6 units after 20 s for a
//!    turning vehicle in a vortex, a shear and a tide together, and the
//!    error shrinks like dt⁴ (halving dt divides it by more than 10).
//! 3. Without a current the world moves exactly as before (bit for bit).
//! 4. A current on a pair of u/v grids: a pair holding one uniform current
//!    carries a vehicle at rest exactly as that uniform current does; the
//!    grids are bilinear between cell centres, zero off them; grids of
//!    different shapes, a current faster than the vehicles and a missing
//!    file are each refused with an error naming the key.

use fleet_common::geom::{v2, Vec2};
use fleet_common::scenario::{CurrentConfig, Scenario, ShearCurrent, TidalCurrent, VortexCurrent};
use fleet_world::current::Current;
use fleet_world::dynamics::step_exact;
use fleet_world::{Pose, Terrain, World};
use std::f64::consts::TAU;

fn tide() -> TidalCurrent {
    TidalCurrent {
        direction: 0.6,
        amplitude: 120.0,
        period: 20.0,
        phase: 0.4,
    }
}

fn spatial() -> CurrentConfig {
    CurrentConfig {
        velocity: [15.0, -10.0],
        tidal: Some(tide()),
        vortex: Some(VortexCurrent {
            centre: [-2200.0, -1000.0],
            speed: 150.0,
            radius: 300.0,
        }),
        shear: Some(ShearCurrent {
            direction: 2.0,
            speed: 60.0,
            centre: [-2400.0, -1200.0],
            width: 150.0,
        }),
        grid: None,
    }
}

fn world_with(current: Option<CurrentConfig>, dt: f64) -> World {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.dt = dt;
    // (coarse steps for the convergence rate: not a valid scenario, whose
    // heading loop needs k_ω·dt < 2, but a valid world)
    sc.current = current;
    World::new(&sc, Terrain::Hills)
}

#[test]
fn a_vehicle_at_rest_drifts_with_a_steady_current_exactly() {
    let c = v2(80.0, -35.0);
    let mut w = world_with(
        Some(CurrentConfig {
            velocity: [c.x, c.y],
            ..CurrentConfig::default()
        }),
        0.01,
    );
    let start = w.poses.clone();
    let n = 6000;
    for _ in 0..n {
        w.step(&vec![None; start.len()]);
    }
    let t = w.time();
    assert!((t - 60.0).abs() < 1e-9);
    for (p, p0) in w.poses.iter().zip(&start) {
        let err = (v2(p.x, p.y) - (v2(p0.x, p0.y) + c * t)).norm();
        assert!(err < 1e-9, "drift error {err}");
        assert_eq!(p.theta, p0.theta);
    }
}

#[test]
fn a_vehicle_at_rest_drifts_with_the_tide_exactly() {
    let td = tide();
    let mut w = world_with(
        Some(CurrentConfig {
            tidal: Some(td.clone()),
            ..CurrentConfig::default()
        }),
        0.01,
    );
    let start = w.poses.clone();
    for _ in 0..6000 {
        w.step(&vec![None; start.len()]);
    }
    let t = w.time();
    let wgt = TAU / td.period;
    let s = td.amplitude * ((wgt * t + td.phase).sin() - td.phase.sin()) / wgt;
    let d = v2(td.direction.cos(), td.direction.sin()) * s;
    for (p, p0) in w.poses.iter().zip(&start) {
        let err = (v2(p.x, p.y) - (v2(p0.x, p0.y) + d)).norm();
        assert!(err < 1e-9, "tidal drift error {err}");
    }
}

/// Independent fine integration: RK4 on the full state (x, y, θ).
fn reference(c: &Current, p0: Pose, v: f64, w: f64, t_end: f64, h: f64) -> Pose {
    let f = |x: Vec2, th: f64, t: f64| v2(th.cos(), th.sin()) * v + c.at(x, t);
    let n = (t_end / h).round() as usize;
    let (mut x, mut th) = (v2(p0.x, p0.y), p0.theta);
    for k in 0..n {
        let t = k as f64 * h;
        let k1 = f(x, th, t);
        let k2 = f(x + k1 * (h / 2.0), th + w * h / 2.0, t + h / 2.0);
        let k3 = f(x + k2 * (h / 2.0), th + w * h / 2.0, t + h / 2.0);
        let k4 = f(x + k3 * h, th + w * h, t + h);
        x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        th += w * h;
    }
    Pose {
        x: x.x,
        y: x.y,
        theta: th,
    }
}

fn world_error(dt: f64, v: f64, w: f64, t_end: f64) -> f64 {
    let cfg = spatial();
    let mut world = world_with(Some(cfg.clone()), dt);
    let p0 = world.poses[0];
    let n = (t_end / dt).round() as usize;
    for _ in 0..n {
        world.step(&vec![Some((v, w)); world.poses.len()]);
    }
    let r = reference(&Current::new(&cfg), p0, v, w, t_end, dt / 100.0);
    let p = world.poses[0];
    (v2(p.x, p.y) - v2(r.x, r.y)).norm()
}

#[test]
fn spatial_currents_integrate_consistently_with_a_fine_reference() {
    let (v, w, t_end) = (300.0, 0.4, 20.0);
    let e = world_error(0.01, v, w, t_end);
    println!("spatial current, 20 s, dt 0.01: |world - fine reference| = {e:.3e} units");
    assert!(e < 1e-6, "error {e}");
    // Fourth order: coarse steps show the rate above rounding.
    let e1 = world_error(0.2, v, w, t_end);
    let e2 = world_error(0.1, v, w, t_end);
    println!("dt 0.2: {e1:.3e}, dt 0.1: {e2:.3e}, ratio {:.1}", e1 / e2);
    assert!(e1 / e2 > 10.0, "ratio {}", e1 / e2);
    // A vehicle at rest in the spatial current too.
    let e0 = world_error(0.01, 0.0, 0.0, t_end);
    println!("at rest: {e0:.3e}");
    assert!(e0 < 1e-6, "at rest {e0}");
}

#[test]
fn uniform_and_tidal_steps_do_not_depend_on_the_step_size() {
    let cfg = CurrentConfig {
        velocity: [40.0, 20.0],
        tidal: Some(tide()),
        ..CurrentConfig::default()
    };
    let c = Current::new(&cfg);
    let p0 = Pose {
        x: 1.0,
        y: 2.0,
        theta: 0.3,
    };
    let one = c.step(p0, 250.0, 0.7, 2.0, 1.0);
    let mut many = p0;
    for k in 0..1000 {
        many = c.step(many, 250.0, 0.7, 2.0 + k as f64 * 1e-3, 1e-3);
    }
    assert!((v2(one.x, one.y) - v2(many.x, many.y)).norm() < 1e-9);
}

#[test]
fn still_water_moves_exactly_as_before() {
    let mut w = world_with(None, 0.01);
    let mut poses = w.poses.clone();
    for k in 0..500 {
        let cmd = (100.0 + k as f64, 0.01 * k as f64 - 2.0);
        w.step(&vec![Some(cmd); poses.len()]);
        for p in &mut poses {
            *p = step_exact(*p, cmd.0, cmd.1, 0.01);
        }
    }
    assert_eq!(w.poses, poses);
}

#[test]
fn a_moving_fields_isocline_at_t_is_the_transformed_isocline_at_0() {
    use fleet_common::scenario::FieldMotionConfig;
    use fleet_world::metrics::TrueIsocline;
    use fleet_world::motion::FieldMotion;
    let cfg = FieldMotionConfig {
        velocity: [40.0, -25.0],
        rotation_rate: 0.02,
        centre: [-1000.0, 500.0],
    };
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.field_motion = Some(cfg.clone());
    sc.validate().unwrap();
    let mut w = World::new(&sc, Terrain::Hills);
    for _ in 0..2500 {
        w.step(&vec![None; w.poses.len()]);
    }
    let t = w.time();
    let m = FieldMotion::new(&cfg);
    let iso = TrueIsocline::extract(&Terrain::Hills, sc.level);
    let mut checked = 0;
    for line in iso.lines() {
        for q in line.points.iter().step_by(25) {
            // The point of the isocline at time 0, carried to time t, reads
            // there what it read at time 0.
            let p = m.from_field(*q, t);
            w.poses[0].x = p.x;
            w.poses[0].y = p.y;
            let now = w.reading(0).unwrap();
            let then = Terrain::Hills.value(*q).unwrap();
            assert!(
                (now - then).abs() < 1e-6 * then.abs().max(1.0),
                "{now} vs {then}"
            );
            checked += 1;
        }
    }
    assert!(checked > 10);
    // And the field did move: the same place reads otherwise.
    let q = iso.lines()[0].points[0];
    w.poses[0].x = q.x;
    w.poses[0].y = q.y;
    assert!((w.reading(0).unwrap() - sc.level).abs() > 1.0);
}

/// Writes an ESRI ASCII grid valued `f` at its cell centres.
fn write_asc(
    path: &std::path::Path,
    cells: (usize, usize),
    area: (f64, f64, f64),
    f: impl Fn(f64, f64) -> f64,
) {
    std::fs::write(path, fleet_world::terrain::asc::asc_text(cells, area, f)).unwrap();
}

fn grid_current(dir: &std::path::Path, u: &str, v: &str) -> CurrentConfig {
    CurrentConfig {
        grid: Some(fleet_common::scenario::GridCurrent {
            u: dir.join(u).to_string_lossy().into_owned(),
            v: dir.join(v).to_string_lossy().into_owned(),
            scale: 1.0,
            u_var: None,
            v_var: None,
            depth: None,
        }),
        ..CurrentConfig::default()
    }
}

#[test]
fn a_current_on_grids_drifts_like_the_current_it_holds() {
    use fleet_world::current::load_grids;
    let dir = tempfile::tempdir().unwrap();
    let area = (-8000.0, -7000.0, 500.0);
    write_asc(&dir.path().join("u.asc"), (32, 28), area, |_, _| 80.0);
    write_asc(&dir.path().join("v.asc"), (32, 28), area, |_, _| -35.0);
    let cfg = grid_current(dir.path(), "u.asc", "v.asc");
    let grids = load_grids(&cfg, dir.path(), None, 600.0).unwrap().unwrap();
    let mut w = world_with(Some(cfg.clone()), 0.01);
    let mut uniform = world_with(
        Some(CurrentConfig {
            velocity: [80.0, -35.0],
            ..CurrentConfig::default()
        }),
        0.01,
    );
    for _ in 0..1000 {
        w.step(&[None; 5]);
        uniform.step(&[None; 5]);
    }
    for (a, b) in w.poses.iter().zip(&uniform.poses) {
        let d = v2(a.x - b.x, a.y - b.y).norm();
        assert!(d < 1e-9, "grid drift differs from the uniform one by {d}");
    }
    // Bilinear between centres (a linear field is reproduced), zero off
    // the grid.
    write_asc(&dir.path().join("lu.asc"), (32, 28), area, |x, y| {
        0.01 * x - 0.02 * y
    });
    let lin = grid_current(dir.path(), "lu.asc", "v.asc");
    let g = load_grids(&lin, dir.path(), None, 600.0).unwrap().unwrap();
    let p = v2(-1234.5, 2345.6);
    assert!((g.at(p, 0.0).x - (0.01 * p.x - 0.02 * p.y)).abs() < 1e-9);
    assert_eq!(g.at(v2(20_000.0, 0.0), 0.0), Vec2::zeros());
    assert!((grids.fastest().0 - (80.0f64.hypot(35.0))).abs() < 1e-9);
}

#[test]
fn bad_current_grids_name_their_key() {
    use fleet_world::current::load_grids;
    let dir = tempfile::tempdir().unwrap();
    let area = (-8000.0, -7000.0, 500.0);
    write_asc(&dir.path().join("u.asc"), (32, 28), area, |_, _| 10.0);
    write_asc(&dir.path().join("v.asc"), (32, 28), area, |_, _| 10.0);
    write_asc(&dir.path().join("v-wide.asc"), (33, 28), area, |_, _| 10.0);
    write_asc(&dir.path().join("v-fast.asc"), (32, 28), area, |x, _| {
        if x > 0.0 {
            700.0
        } else {
            0.0
        }
    });
    let cases = [
        (
            "u.asc",
            "v-wide.asc",
            "current.grid: the u and v grids differ in shape",
        ),
        ("u.asc", "v-fast.asc", "current.grid: a current of"),
        ("missing.asc", "v.asc", "current.grid.u:"),
        ("u.asc", "missing.asc", "current.grid.v:"),
    ];
    for (u, v, want) in cases {
        let e = load_grids(&grid_current(dir.path(), u, v), dir.path(), None, 600.0)
            .expect_err(want)
            .to_string();
        assert!(e.starts_with(want), "{u}, {v}: {e}");
    }
    assert!(load_grids(
        &grid_current(dir.path(), "u.asc", "v.asc"),
        dir.path(),
        None,
        600.0
    )
    .is_ok());
}
