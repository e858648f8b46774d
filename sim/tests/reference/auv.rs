//! `scenarios/auv-hills.toml`, the paper's set-up at the scale of a small
//! AUV (docs/comms.md): r_P = 100 m, cruise 1.5 m/s, at most 2 m/s and
//! 0.3 rad/s, dt = 0.1 s, about two hours of simulated time. With ideal
//! links the reference loop forms the pentagon, reaches the 600 m isobath
//! and goes all the way round it: RMS distance of the centre to the true
//! isobath ≤ 5 % of r_P after first contact, coverage ≥ 0.98.

use fleet_common::rundir::Metrics;
use fleet_common::scenario::{LinkModelKind, Scenario};
use fleet_coordinator::Status;
use fleet_sim::{run_reference_to, Record};
use fleet_world::terrain::{load_terrain, Terrain};
use std::path::Path;

/// One reference run of hours of simulated time, measured as a run with
/// files is but with no row formatted: these tests read only its metrics.
fn metrics(sc: &Scenario, terrain: Terrain, mut watch: impl FnMut(&Status)) -> Metrics {
    run_reference_to(sc, terrain, Record::MetricsOnly(None), &[], |_, s, _| {
        watch(s);
        true
    })
    .expect("run")
    .expect("never stopped")
}

#[test]
fn auv_hills_forms_reaches_and_loops_the_isobath_with_ideal_links() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/auv-hills.toml");
    let text = std::fs::read_to_string(&path).expect("read the scenario");
    let sc = Scenario::from_toml(&text).expect("valid scenario");
    assert_eq!(sc.comms.model, LinkModelKind::Ideal);
    assert_eq!(sc.formation.radius, 100.0);
    assert_eq!(
        (sc.vehicle.v_max, sc.vehicle.omega_max, sc.dt),
        (2.0, 0.3, 0.1)
    );
    let terrain = load_terrain(&sc.terrain, path.parent().unwrap()).expect("terrain");
    let mut phases_seen = [false; 4];
    let m = metrics(&sc, terrain, |status| {
        phases_seen[status.phase as usize] = true;
    });
    let t = &m.tracking;
    println!(
        "auv-hills: rms {:.4} r_P, p95 {:.4} r_P, max {:.2} m, coverage {:.4}, first contact {:.0} s, \
         loop {:.0} s, radius rms {:.2e}",
        t.rms_distance_rel.unwrap_or(f64::NAN),
        t.p95_distance_rel.unwrap_or(f64::NAN),
        t.max_distance.unwrap_or(f64::NAN),
        t.coverage.unwrap_or(f64::NAN),
        t.first_contact_s.unwrap_or(f64::NAN),
        t.loop_time_s.unwrap_or(f64::NAN),
        m.formation.rms_radius_error_rel.unwrap_or(f64::NAN),
    );
    assert!(
        phases_seen[1] && phases_seen[2],
        "formed and kept: {phases_seen:?}"
    );
    assert!(t.first_contact_s.is_some(), "never reached the isobath");
    let rms = t.rms_distance_rel.unwrap();
    assert!(rms <= 0.05, "RMS distance {rms:.4} r_P > 0.05");
    let cov = t.coverage.unwrap();
    assert!(cov >= 0.98, "coverage {cov}");
    assert!(t.loop_time_s.is_some(), "did not go all the way round");
}

/// `scenarios/auv-strait-of-georgia.toml`: the same vehicles and gains on
/// the real Strait of Georgia grid (its 375 m isobath, 112 km long, about
/// 21 h of simulated time at 1.5 m/s). With ideal links and with acoustic
/// links (a 6 s TDMA cycle with 10 % loss, the coordinator on vehicle 0)
/// the reference loop reaches the isobath and goes all the way round it:
/// RMS ≤ 5 % of r_P, coverage ≥ 0.98.
#[test]
fn auv_strait_of_georgia_goes_round_the_real_isobath_over_ideal_and_acoustic_links() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/auv-strait-of-georgia.toml");
    let text = std::fs::read_to_string(&path).expect("read the scenario");
    let ideal = Scenario::from_toml(&text).expect("valid scenario");
    assert_eq!(
        (ideal.vehicle.v_max, ideal.vehicle.omega_max, ideal.dt),
        (2.0, 0.3, 0.1)
    );
    let mut acoustic = ideal.clone();
    acoustic.comms.model = LinkModelKind::Acoustic;
    acoustic.comms.coordinator = "vehicle-0".into();
    acoustic.comms.slot = 1.2;
    acoustic.comms.loss_p0 = 0.1;
    acoustic.comms.loss_max = 0.1;
    acoustic.validate().unwrap();
    let terrain = load_terrain(&ideal.terrain, path.parent().unwrap()).expect("terrain");
    // The two missions of 21 h on the suite's two cores at once.
    let runs: Vec<(&str, Metrics)> = std::thread::scope(|s| {
        let runs: Vec<_> = [("ideal", &ideal), ("acoustic", &acoustic)]
            .map(|(name, sc)| {
                let terrain = terrain.clone();
                (name, s.spawn(move || metrics(sc, terrain, |_| {})))
            })
            .into_iter()
            .collect();
        runs.into_iter()
            .map(|(name, h)| (name, h.join().expect("a run panicked")))
            .collect()
    });
    for (name, m) in runs {
        let t = &m.tracking;
        let rms = t.rms_distance_rel.unwrap_or(f64::NAN);
        let cov = t.coverage.unwrap_or(f64::NAN);
        println!(
            "auv-strait-of-georgia, {name} links: rms {rms:.4} r_P, p95 {:.4} r_P, max {:.1} m, \
             coverage {cov:.4}, first contact {:.0} s, loop {:.0} s, isobath {:.0} m, radius rms {:.2e}",
            t.p95_distance_rel.unwrap_or(f64::NAN),
            t.max_distance.unwrap_or(f64::NAN),
            t.first_contact_s.unwrap_or(f64::NAN),
            t.loop_time_s.unwrap_or(f64::NAN),
            t.isocline_length.unwrap_or(f64::NAN),
            m.formation.rms_radius_error_rel.unwrap_or(f64::NAN),
        );
        assert!(
            t.first_contact_s.is_some(),
            "{name}: never reached the isobath"
        );
        assert!(
            t.isocline_length.unwrap() > 100_000.0,
            "{name}: tracked another line"
        );
        assert!(
            t.loop_time_s.is_some(),
            "{name}: did not go all the way round"
        );
        assert!(rms <= 0.05, "{name}: RMS distance {rms:.4} r_P > 0.05");
        assert!(cov >= 0.98, "{name}: coverage {cov}");
    }
}

/// `auv-hills` in currents (docs/ocean.md, "At the scale of an AUV"): a
/// steady current of 20 % of the cruise speed (0.3 m/s) from each of 8
/// directions, and a semi-diurnal tide of 30 % (0.45 m/s peak, axis 0° and
/// 90°, from the flood's peak). With the on-board current estimate the RMS
/// distance stays within 1.5 × the still-water figure and the coverage ≥
/// 0.98. The paper's method's figures over the same currents are the sweeps
/// `scenarios/sweeps/current-directions.toml` and `current-tide.toml`.
#[test]
fn auv_hills_keeps_tracking_in_a_current_from_any_direction_and_in_a_tide() {
    use fleet_common::scenario::{CurrentConfig, TidalCurrent};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/auv-hills.toml");
    let base = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let cruise = base.tracking.beta2;
    assert_eq!(cruise, 1.5);
    let mut cases: Vec<(String, Option<CurrentConfig>)> = vec![("still water".into(), None)];
    for k in 0..8 {
        let d = k as f64 * std::f64::consts::FRAC_PI_4;
        cases.push((
            format!("steady 0.3 m/s toward {:>3}°", k * 45),
            Some(CurrentConfig {
                velocity: [0.2 * cruise * d.cos(), 0.2 * cruise * d.sin()],
                ..CurrentConfig::default()
            }),
        ));
    }
    for axis in [0.0f64, 90.0] {
        cases.push((
            format!("tide 0.45 m/s, axis {axis:>3}°"),
            Some(CurrentConfig {
                tidal: Some(TidalCurrent {
                    direction: axis.to_radians(),
                    amplitude: 0.3 * cruise,
                    period: 44712.0,
                    phase: 0.0,
                }),
                ..CurrentConfig::default()
            }),
        ));
    }
    let terrain = load_terrain(&base.terrain, path.parent().unwrap()).unwrap();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(vec![None; cases.len()]);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((_, current)) = cases.get(i) else {
                    break;
                };
                let mut sc = base.clone();
                sc.current = current.clone();
                sc.onboard.current_estimate = current.is_some();
                let m = metrics(&sc, terrain.clone(), |_| {});
                let fig = (
                    m.tracking.rms_distance_rel.unwrap_or(f64::INFINITY),
                    m.tracking.coverage.unwrap_or(0.0),
                    m.status.clone(),
                );
                results.lock().unwrap()[i] = Some(fig);
            });
        }
    });
    let results: Vec<_> = results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(Option::unwrap)
        .collect();
    let (rms0, cov0, _) = results[0].clone();
    let mut table = format!(
        "still water: RMS {:.3} % of r_P, coverage {cov0:.4}\n",
        100.0 * rms0
    );
    let mut failures = Vec::new();
    for ((name, _), (rms, cov, status)) in cases.iter().zip(&results).skip(1) {
        table += &format!(
            "{name}, estimate: RMS {:.3} % ({:.2}×), coverage {cov:.4}, {status}\n",
            100.0 * rms,
            rms / rms0
        );
        if !(*rms <= 1.5 * rms0 && *cov >= 0.98 && status == "completed") {
            failures.push(name.clone());
        }
    }
    println!("{table}");
    assert!(cov0 >= 0.98, "still water: coverage {cov0}");
    assert!(failures.is_empty(), "failed: {failures:?}\n{table}");
}
