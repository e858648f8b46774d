//! The fleet in a current (docs/ocean.md), on the paper's fig 5a setup
//! (`paper-fig5a`: hills, level 4000, five vehicles, r_P = 100, the
//! formation cruising along the isocline at β2 = 400 units/s):
//!
//! 1. A steady current of 20 % of the cruise speed (80 units/s) from each
//!    of 8 directions, and a tide of 30 % amplitude (120 units/s, period
//!    20 s): with the on-board current estimate (`onboard.current_estimate`)
//!    the RMS distance of the centre to the true isocline stays within
//!    1.5 × the still-water figure and the coverage ≥ 0.98. The paper's
//!    method (no estimate) is run on the same currents and its figures are
//!    printed beside them.
//! 2. Lockstep over IPC writes the same `vehicles.csv` as the reference loop
//!    with a current on (a tide plus a vortex, the estimate on) and
//!    navigation error and a moving field (its estimate and feed-forward
//!    on), with and without a vehicle killed.
//! 3. Navigation error: exact navigation (no drift, exact fixes) writes
//!    the same `vehicles.csv` as none; a drift of 1 unit per 100 travelled
//!    with fixes every 60 s (σ = 2) completes, and its RMS against the
//!    truth is printed beside shorter fix intervals.
//! 4. A moving field (10 % of the cruise speed, three directions): with
//!    the coping options (`tracking.field_rate`,
//!    `tracking.isocline_feed_forward`) every strategy keeps the RMS
//!    distance within 2 × the static figure and the coverage ≥ 0.98; the
//!    figures of the paper's method beside them are printed by an ignored
//!    test (docs/ocean.md "Moving fields").

use fleet_common::rundir::Metrics;
use fleet_common::scenario::{
    CurrentConfig, NavigationConfig, Scenario, TidalCurrent, VortexCurrent,
};
use fleet_sim::run_reference;
use fleet_tests::harness::Launch;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::f64::consts::PI;
use std::path::Path;
use std::time::Duration;

/// The formation's cruise speed along the isocline on `paper-fig5a` (β2).
const CRUISE: f64 = 400.0;

fn run(sc: &Scenario, tag: &str) -> Metrics {
    sc.validate().unwrap();
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let dir = Scratch::new(tag);
    run_reference(sc, terrain, dir.path(), &[], |_, _, _| {}).unwrap()
}

fn figures(m: &Metrics) -> (f64, f64) {
    (
        m.tracking.rms_distance.unwrap_or(f64::INFINITY),
        m.tracking.coverage.unwrap_or(0.0),
    )
}

fn in_current(current: CurrentConfig, estimate: bool) -> Scenario {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.current = Some(current);
    sc.onboard.current_estimate = estimate;
    sc
}

fn steady(speed: f64, direction: f64) -> CurrentConfig {
    CurrentConfig {
        velocity: [speed * direction.cos(), speed * direction.sin()],
        ..CurrentConfig::default()
    }
}

fn tide(amplitude: f64, direction: f64) -> CurrentConfig {
    CurrentConfig {
        tidal: Some(TidalCurrent {
            direction,
            amplitude,
            period: 20.0,
            phase: 0.0,
        }),
        ..CurrentConfig::default()
    }
}

#[test]
fn the_current_estimate_keeps_tracking_in_steady_and_tidal_currents() {
    let still = run(&Scenario::builtin("paper-fig5a").unwrap(), "cur-still");
    let (rms0, cov0) = figures(&still);
    // The estimate in still water changes nothing that matters.
    let mut est = Scenario::builtin("paper-fig5a").unwrap();
    est.onboard.current_estimate = true;
    let (rms_e, cov_e) = figures(&run(&est, "cur-still-est"));
    println!("still water: paper RMS {rms0:.3} coverage {cov0:.4}; estimate RMS {rms_e:.3} coverage {cov_e:.4}");
    let mut cases: Vec<(String, CurrentConfig)> = (0..8)
        .map(|k| {
            let dir = k as f64 * PI / 4.0;
            (
                format!("steady 20 % from {:>3}°", k * 45),
                steady(0.2 * CRUISE, dir),
            )
        })
        .collect();
    for k in [0, 3] {
        let dir = k as f64 * PI / 4.0;
        cases.push((
            format!("tide 30 %, axis {:>3}°", k * 45),
            tide(0.3 * CRUISE, dir),
        ));
    }
    let mut table = String::new();
    let mut failures = Vec::new();
    for (i, (name, c)) in cases.iter().enumerate() {
        let (rms_p, cov_p) = figures(&run(&in_current(c.clone(), false), &format!("cur-p{i}")));
        let (rms_c, cov_c) = figures(&run(&in_current(c.clone(), true), &format!("cur-e{i}")));
        table += &format!(
            "{name}: paper RMS {rms_p:8.3} ({:5.2}×) cov {cov_p:.4} | estimate RMS {rms_c:7.3} ({:4.2}×) cov {cov_c:.4}\n",
            rms_p / rms0,
            rms_c / rms0
        );
        if !(rms_c <= 1.5 * rms0 && cov_c >= 0.98) {
            failures.push(name.clone());
        }
    }
    println!("still-water RMS {rms0:.3}, coverage {cov0:.4}\n{table}");
    assert!(failures.is_empty(), "failed: {failures:?}\n{table}");
}

fn sha_free_read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn lockstep_equals_the_reference_loop_in_a_current() {
    let dir = Scratch::new("cur-lock");
    let mut sc = in_current(tide(0.3 * CRUISE, 0.5), true);
    let c = sc.current.as_mut().unwrap();
    c.velocity = [20.0, -30.0];
    c.vortex = Some(VortexCurrent {
        centre: [-2000.0, -800.0],
        speed: 60.0,
        radius: 400.0,
    });
    sc.navigation = Some(NavigationConfig {
        drift_rate: 0.5,
        drift_fraction: 0.01,
        fix_interval: 5.0,
        fix_noise: 2.0,
    });
    sc.field_motion = Some(fleet_common::scenario::FieldMotionConfig {
        velocity: [-20.0, 15.0],
        rotation_rate: 0.002,
        centre: [0.0, 0.0],
    });
    // The moving field's estimate and feed-forward, with forgetting and
    // bias correction: their state must be as deterministic as the rest.
    sc.tracking.bias_correction = true;
    sc.tracking.fit_memory = 0.5;
    // And a current on a pair of u/v grids beside the scenario file (its
    // relative paths), over the whole field.
    let area = (-7500.0, -6500.0, 500.0);
    let asc = |name: &str, f: fn(f64, f64) -> f64| {
        std::fs::write(
            dir.join(name),
            fleet_world::terrain::asc::asc_text((30, 26), area, f),
        )
        .unwrap()
    };
    asc("u.asc", |x, _| 30.0 * (x / 1500.0).sin());
    asc("v.asc", |_, y| 20.0 * (y / 1200.0).cos());
    c.grid = Some(fleet_common::scenario::GridCurrent {
        u: "u.asc".into(),
        v: "v.asc".into(),
        scale: 0.5,
        u_var: None,
        v_var: None,
        depth: None,
    });
    let mut sc = coping(sc);
    sc.duration = 40.0;
    sc.name = "current-lockstep".into();
    let file = dir.join("current.toml");
    std::fs::write(&file, sc.to_toml()).unwrap();
    for kill in [None, Some("2@20")] {
        let mut csv = Vec::new();
        for mode in ["reference", "lockstep"] {
            let tag = format!("cur-{mode}-{}", kill.is_some());
            let mut launch = Launch::new(&tag).scenario(&file).mode(mode);
            if let Some(k) = kill {
                launch = launch.args(&["--kill", k]);
            }
            let a = launch.command_line();
            let f = launch.run();
            assert!(f.status.success(), "{a:?}: {}\n{}", f.status, f.stderr);
            csv.push(sha_free_read(&f.file("vehicles.csv")));
        }
        assert!(
            csv[0] == csv[1],
            "lockstep differs from the reference loop (kill {kill:?})"
        );
        if kill.is_none() {
            // The grids count: the same run without them differs.
            let mut no_grid = sc.clone();
            no_grid.current.as_mut().unwrap().grid = None;
            let out = dir.join("no-grid");
            let terrain = load_terrain(&no_grid.terrain, Path::new(".")).unwrap();
            run_reference(&no_grid, terrain, &out, &[], |_, _, _| {}).unwrap();
            assert!(sha_free_read(&out.join("vehicles.csv")) != csv[0]);
            // The current is on: the same run in still water (and exact
            // navigation) differs.
            let mut still = sc.clone();
            still.current = None;
            still.navigation = None;
            still.field_motion = None;
            let out = dir.join("still");
            let terrain = load_terrain(&still.terrain, Path::new(".")).unwrap();
            run_reference(&still, terrain, &out, &[], |_, _, _| {}).unwrap();
            assert!(sha_free_read(&out.join("vehicles.csv")) != csv[0]);
        }
    }
}

/// Current grids the launcher cannot use: one clear line naming the key,
/// exit 2, no process started and nothing left behind.
#[test]
fn current_grids_of_different_shapes_are_refused_with_one_line() {
    let dir = Scratch::new("cur-bad-grid");
    let area = (-7500.0, -6500.0, 500.0);
    std::fs::write(
        dir.join("u.asc"),
        fleet_world::terrain::asc::asc_text((30, 26), area, |_, _| 1.0),
    )
    .unwrap();
    std::fs::write(
        dir.join("v.asc"),
        fleet_world::terrain::asc::asc_text((30, 27), area, |_, _| 1.0),
    )
    .unwrap();
    let mut sc = in_current(tide(0.3 * CRUISE, 0.5), false);
    sc.current.as_mut().unwrap().grid = Some(fleet_common::scenario::GridCurrent {
        u: "u.asc".into(),
        v: "v.asc".into(),
        scale: 1.0,
        u_var: None,
        v_var: None,
        depth: None,
    });
    let file = dir.join("bad.toml");
    std::fs::write(&file, sc.to_toml()).unwrap();
    let f = Launch::new("cur-bad-grid")
        .scenario(&file)
        .mode("lockstep")
        .deadline(Duration::from_secs(60))
        .run();
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    let lines: Vec<&str> = f.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{}", f.stderr);
    assert!(
        lines[0].contains("current.grid: the u and v grids differ in shape"),
        "{}",
        lines[0]
    );
}

/// Figures for the docs: RMS and coverage against the current's speed
/// (0 to 50 % of the cruise speed, from 45°), and in a vortex and a shear
/// layer across the isocline's loop, the paper's method beside the
/// estimate. Asserts that in a steady current every vehicle's estimate
/// ends within 1 % of the true current.
#[test]
fn figures_against_current_speed_and_the_estimate_finds_the_current() {
    use fleet_common::scenario::ShearCurrent;
    use fleet_sim::RefSim;
    let mut rows = String::new();
    for pct in [0, 10, 20, 30, 40, 50] {
        let c = steady(pct as f64 / 100.0 * CRUISE, PI / 4.0);
        let mut line = format!("steady {pct:>2} %:");
        for est in [false, true] {
            let m = run(
                &in_current(c.clone(), est),
                &format!("cur-sweep-{pct}-{est}"),
            );
            let (rms, cov) = figures(&m);
            line += &format!(
                " {} RMS {rms:7.3} cov {cov:.4} radius err {:.4} |",
                if est { "estimate" } else { "paper" },
                m.formation.rms_radius_error_rel.unwrap_or(f64::NAN)
            );
        }
        rows += &line;
        rows.push('\n');
    }
    let spatial = [
        (
            "vortex 30 %",
            CurrentConfig {
                vortex: Some(VortexCurrent {
                    centre: [0.0, 0.0],
                    speed: 0.3 * CRUISE,
                    radius: 1500.0,
                }),
                ..CurrentConfig::default()
            },
        ),
        (
            "shear 30 %",
            CurrentConfig {
                shear: Some(ShearCurrent {
                    direction: 0.0,
                    speed: 0.3 * CRUISE,
                    centre: [0.0, 0.0],
                    width: 500.0,
                }),
                ..CurrentConfig::default()
            },
        ),
    ];
    for (name, c) in spatial {
        let mut line = format!("{name}:");
        for est in [false, true] {
            let m = run(&in_current(c.clone(), est), &format!("cur-{name}-{est}"));
            let (rms, cov) = figures(&m);
            line += &format!(
                " {} RMS {rms:7.3} cov {cov:.4} radius err {:.4} |",
                if est { "estimate" } else { "paper" },
                m.formation.rms_radius_error_rel.unwrap_or(f64::NAN)
            );
        }
        rows += &line;
        rows.push('\n');
    }
    println!("{rows}");
    // The estimate in closed loop.
    let c = steady(0.2 * CRUISE, 2.0);
    let sc = in_current(c.clone(), true);
    let terrain = load_terrain(&sc.terrain, Path::new(".")).unwrap();
    let mut sim = RefSim::new(&sc, terrain);
    for _ in 0..1000 {
        sim.control();
        sim.advance();
    }
    let truth = fleet_common::geom::v2(c.velocity[0], c.velocity[1]);
    for v in &sim.vehicles {
        let e = v.current_estimate();
        println!("vehicle {}: estimate {e:?}, truth {truth:?}", v.id);
        assert!((e - truth).norm() < 0.01 * truth.norm(), "{e:?}");
    }
}

#[test]
fn navigation_error_runs_against_the_truth() {
    let base = Scenario::builtin("paper-fig5a").unwrap();
    let dir = Scratch::new("nav-exact");
    let terrain = load_terrain(&base.terrain, Path::new(".")).unwrap();
    run_reference(&base, terrain.clone(), &dir.join("none"), &[], |_, _, _| {}).unwrap();
    let mut exact = base.clone();
    exact.navigation = Some(NavigationConfig::default());
    run_reference(&exact, terrain, &dir.join("exact"), &[], |_, _, _| {}).unwrap();
    assert!(
        sha_free_read(&dir.join("none").join("vehicles.csv"))
            == sha_free_read(&dir.join("exact").join("vehicles.csv")),
        "exact navigation changed the run"
    );
    let (rms0, cov0) = figures(&run(&base, "nav-0"));
    println!("exact navigation: RMS {rms0:.3} coverage {cov0:.4}");
    for fix in [60.0, 20.0, 5.0, 1.0] {
        for est in [false, true] {
            let mut sc = base.clone();
            sc.navigation = Some(NavigationConfig {
                drift_rate: 0.0,
                drift_fraction: 0.01,
                fix_interval: fix,
                fix_noise: 2.0,
            });
            sc.onboard.current_estimate = est;
            let m = run(&sc, &format!("nav-{fix}-{est}"));
            let (rms, cov) = figures(&m);
            println!(
                "drift 1 %, fixes every {fix:>4} s, σ 2, estimate {est}: RMS {rms:.3} coverage {cov:.4} radius error {:.4}",
                m.formation.rms_radius_error_rel.unwrap_or(f64::NAN)
            );
            assert!(rms.is_finite() && m.status == "completed");
        }
    }
}

/// A scenario that copes with a moving field (docs/method.md §14): the fit
/// estimates `∂f/∂t` and the centre moves with the isocline's estimated
/// velocity.
fn coping(mut sc: Scenario) -> Scenario {
    sc.tracking.field_rate = true;
    sc.tracking.isocline_feed_forward = true;
    sc
}

fn translating(speed: f64, dir_deg: f64) -> fleet_common::scenario::FieldMotionConfig {
    let d = dir_deg.to_radians();
    fleet_common::scenario::FieldMotionConfig {
        velocity: [speed * d.cos(), speed * d.sin()],
        ..Default::default()
    }
}

fn turning(rate: f64) -> fleet_common::scenario::FieldMotionConfig {
    fleet_common::scenario::FieldMotionConfig {
        rotation_rate: rate,
        centre: [0.0, 0.0],
        ..Default::default()
    }
}

/// The three strategies with bias correction on (the paper's method
/// otherwise, its static figure the reference).
fn moving_field_bases() -> Vec<Scenario> {
    ["paper-fig5a", "paper-fig6a", "paper-fig6b"]
        .iter()
        .map(|name| {
            let mut base = Scenario::builtin(name).unwrap();
            base.tracking.bias_correction = true;
            base
        })
        .collect()
}

/// A field translating at 10 % of the cruise speed toward 0°, 135° and
/// 270°: with the coping options on, the three strategies (bias correction
/// on) keep the RMS distance to the isocline of each tick's time within
/// 2 × the static figure of the paper's method and the coverage (in the
/// field's frame) ≥ 0.98. The paper's method misses these bounds (no
/// contact toward 0°; docs/ocean.md "Moving fields" has its figures, and
/// `moving_field_figures` prints them).
#[test]
fn a_moving_field_is_tracked_by_every_strategy() {
    let mut table = String::new();
    let mut failures = Vec::new();
    for base in moving_field_bases() {
        let name = base.name.clone();
        let (rms0, cov0) = figures(&run(&base, &format!("mf-{name}")));
        let strategy = base.tracking.strategy.as_str();
        table += &format!("{strategy:>15} static (paper's method): RMS {rms0:.3} cov {cov0:.4}\n");
        for dir_deg in [0.0f64, 135.0, 270.0] {
            let mut sc = coping(base.clone());
            sc.field_motion = Some(translating(0.1 * CRUISE, dir_deg));
            let (rms, cov) = figures(&run(&sc, &format!("mf-{name}-{dir_deg}")));
            table += &format!(
                "{strategy:>15} moving 10 % toward {dir_deg:>3}°, coping: RMS {rms:.3} ({:.2}×) cov {cov:.4}\n",
                rms / rms0
            );
            if !(rms <= 2.0 * rms0 && cov >= 0.98) {
                failures.push(format!("{strategy} {dir_deg}°"));
            }
        }
    }
    println!("{table}");
    assert!(failures.is_empty(), "failed: {failures:?}\n{table}");
}

/// `scenarios/moving-field.toml` is the normal-tangent case toward 0° of
/// the test above.
#[test]
fn the_moving_field_scenario_file_is_the_tested_case() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/moving-field.toml");
    let file = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    file.validate().unwrap();
    let mut sc = coping(moving_field_bases().remove(0));
    sc.field_motion = Some(translating(0.1 * CRUISE, 0.0));
    sc.name = file.name.clone();
    assert_eq!(file, sc);
}

/// Figures for docs/ocean.md: the paper's method beside the coping one
/// (and with forgetting), static, translating at 10 % and 20 % of the
/// cruise speed, turning at 0.01 rad/s about the origin. Prints only;
/// run with `--ignored` (45 runs).
#[test]
#[ignore = "figures for the docs (45 runs); the bounds are asserted by a_moving_field_is_tracked_by_every_strategy"]
fn moving_field_figures() {
    let mut table = String::new();
    for base in moving_field_bases() {
        let name = base.name.clone();
        let strategy = base.tracking.strategy.as_str();
        let methods: [(&str, Scenario); 3] = [
            ("paper's method", base.clone()),
            ("coping", coping(base.clone())),
            ("coping, fit_memory 0.5 s", {
                let mut sc = coping(base.clone());
                sc.tracking.fit_memory = 0.5;
                sc
            }),
        ];
        for (label, m) in methods {
            let mut line = format!("{strategy:>15} {label:>26}:");
            let cases = [
                ("static", None),
                ("10 % 0°", Some(translating(0.1 * CRUISE, 0.0))),
                ("10 % 135°", Some(translating(0.1 * CRUISE, 135.0))),
                ("10 % 270°", Some(translating(0.1 * CRUISE, 270.0))),
                ("20 % 0°", Some(translating(0.2 * CRUISE, 0.0))),
                ("20 % 135°", Some(translating(0.2 * CRUISE, 135.0))),
                ("20 % 270°", Some(translating(0.2 * CRUISE, 270.0))),
                ("turning", Some(turning(0.01))),
            ];
            for (k, (case, motion)) in cases.into_iter().enumerate() {
                let mut sc = m.clone();
                sc.field_motion = motion;
                let (rms, cov) = figures(&run(&sc, &format!("mff-{name}-{k}-{}", label.len())));
                line += &format!(" {case} {rms:.3}/{cov:.3} |");
            }
            table += &line;
            table.push('\n');
        }
    }
    println!("{table}");
}
