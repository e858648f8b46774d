//! Beyond the paper (docs/beyond-the-paper.md): bias-corrected tracking, adaptive formation
//! size and the `gradient-kf` baseline meet their accuracy bounds, through
//! the in-process reference loop (identical to the lockstep fleet; one
//! fleet run of `gradient-kf` checks that too), and `launch.sh compare`
//! writes its table. Each test prints its measured numbers.

use fleet_campaign::compare::{self, CompareArgs};
use fleet_common::rundir::{Metrics, Summary};
use fleet_common::scenario::{Scenario, Strategy};
use fleet_coordinator::Status;
use fleet_launcher::options::{OnOff, RunArgs};
use fleet_launcher::resolve::resolve_scenario;
use fleet_sim::run_reference;
use fleet_tests::harness::Launch;
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn load(name: &str) -> (Scenario, PathBuf) {
    match Scenario::builtin(name) {
        Some(sc) => (sc, PathBuf::from(".")),
        None => {
            let path = scenarios_dir().join(format!("{name}.toml"));
            let text = std::fs::read_to_string(&path).unwrap();
            (Scenario::from_toml(&text).unwrap(), scenarios_dir())
        }
    }
}

/// Runs `sc` through the reference loop, calling `watch` with every
/// status; returns the run's metrics.
fn run_watch(sc: &Scenario, base: &Path, tag: &str, mut watch: impl FnMut(&Status)) -> Metrics {
    let terrain = load_terrain(&sc.terrain, base).unwrap();
    let dir = Scratch::new(tag);
    run_reference(sc, terrain, dir.path(), &[], |_, status, _| watch(status)).unwrap()
}

fn run(sc: &Scenario, base: &Path, tag: &str) -> Metrics {
    run_watch(sc, base, tag, |_| {})
}

struct Fig {
    rms: f64,
    p95: f64,
    coverage: f64,
    curvature: f64,
    omega: f64,
}

fn figs(label: &str, s: &Metrics) -> Fig {
    let t = &s.tracking;
    assert!(t.first_contact_s.is_some(), "{label}: no first contact");
    assert!(t.loop_time_s.is_some(), "{label}: no full loop");
    let f = Fig {
        rms: t.rms_distance_rel.unwrap(),
        p95: t.p95_distance_rel.unwrap(),
        coverage: t.coverage.unwrap(),
        curvature: s.smoothness.rms_path_curvature.unwrap(),
        omega: s.smoothness.rms_omega.unwrap(),
    };
    println!(
        "{label}: rms {:.4} r_P, p95 {:.4} r_P, max {:.2}, coverage {:.4}, loop {:.2} s, \
         path curvature rms {:.3e}, omega rms {:.3}, radius rms {:.2e}",
        f.rms,
        f.p95,
        t.max_distance.unwrap(),
        f.coverage,
        t.loop_time_s.unwrap(),
        f.curvature,
        f.omega,
        s.formation.rms_radius_error_rel.unwrap(),
    );
    f
}

/// Must-show 1: paper-fig5a, strategy 1 with bias correction: RMS ≤ 0.5 %
/// of r_P (uncorrected 2.02 %), with no loss of coverage or smoothness.
#[test]
fn bias_corrected_fig5a_within_half_a_percent() {
    let (sc, base) = load("paper-fig5a");
    assert!(
        !sc.tracking.bias_correction,
        "the paper's run is uncorrected"
    );
    let plain = figs("fig5a uncorrected", &run(&sc, &base, "bc5a-off"));
    let mut on = sc.clone();
    on.tracking.bias_correction = true;
    let corr = figs("fig5a bias-corrected", &run(&on, &base, "bc5a-on"));
    assert!(corr.rms <= 0.005, "RMS {:.4} r_P > 0.005", corr.rms);
    assert!(corr.rms < 0.25 * plain.rms);
    assert!(corr.coverage >= plain.coverage - 1e-3 && corr.coverage >= 0.98);
    assert!(
        corr.curvature <= 1.05 * plain.curvature && corr.omega <= 1.05 * plain.omega,
        "smoothness lost"
    );
}

/// Must-show 2: paper-fig5b (rugged), bias-corrected: RMS ≤ 2.5 % (3.53 %
/// uncorrected).
#[test]
fn bias_corrected_fig5b_rugged_within_2_5_percent() {
    let (mut sc, base) = load("paper-fig5b");
    sc.tracking.bias_correction = true;
    let f = figs("fig5b bias-corrected", &run(&sc, &base, "bc5b"));
    assert!(f.rms <= 0.025, "RMS {:.4} r_P > 0.025", f.rms);
    assert!(f.coverage >= 0.98);
}

/// Bias correction also works with the lookahead strategy (it is usable
/// with every strategy): paper-fig6b improves.
#[test]
fn bias_correction_with_lookahead() {
    let (mut sc, base) = load("paper-fig6b");
    sc.tracking.bias_correction = true;
    let f = figs("fig6b lookahead bias-corrected", &run(&sc, &base, "bc6b"));
    assert!(f.rms <= 0.015, "RMS {:.4} r_P (uncorrected 0.0234)", f.rms);
}

/// Must-show 3: on real bathymetry with the formation at the grid's feature
/// scale (scenarios/strait-of-georgia-km.toml, r_P = 1 km on 2.4 km
/// source cells), the adaptive radius at least halves the RMS distance of
/// the fixed-size paper method, same vehicles and speeds. Along the way the
/// commanded radius stays within its bounds and rate limit, and the polygon
/// is never degenerate or non-convex.
#[test]
fn adaptive_radius_halves_the_error_on_real_bathymetry() {
    let (mut sc, base) = load("strait-of-georgia-km");
    sc.tracking.bias_correction = false;
    sc.formation.adaptive_radius = None;
    let fixed = figs("strait-km fixed r_P", &run(&sc, &base, "ad-fixed"));
    let (lo, hi) = (400.0, 1500.0);
    sc.formation.adaptive_radius = Some([lo, hi]);
    let rate = sc.formation.adaptive_rate * sc.formation.radius;
    let mut prev: Option<f64> = None;
    let (mut rmin, mut rmax, mut worst_shape) = (f64::INFINITY, 0.0f64, 0.0f64);
    let mut radii: Vec<f64> = Vec::new();
    let s = run_watch(&sc, &base, "ad-adaptive", |st| {
        assert!(
            (lo..=hi).contains(&st.radius),
            "tick {}: radius {}",
            st.tick,
            st.radius
        );
        if let Some(p) = prev {
            assert!(
                (st.radius - p).abs() <= rate * sc.dt + 1e-9,
                "tick {}: radius stepped {} > {}",
                st.tick,
                st.radius - p,
                rate * sc.dt
            );
        }
        prev = Some(st.radius);
        if st.phase == fleet_common::control::Phase::Keeping {
            assert!(
                st.polygon_error.is_none(),
                "tick {}: {:?}",
                st.tick,
                st.polygon_error
            );
            worst_shape = worst_shape.max(st.error.angle_rms);
        }
        rmin = rmin.min(st.radius);
        rmax = rmax.max(st.radius);
        radii.push(st.radius);
    });
    // How the radius moved over the run: one value per 10 s.
    let trace: Vec<String> = radii
        .iter()
        .step_by((10.0 / sc.dt) as usize)
        .map(|r| format!("{r:.0}"))
        .collect();
    println!("adaptive radius every 10 s: {}", trace.join(" "));
    let adaptive = figs("strait-km adaptive", &s);
    println!(
        "adaptive radius between {rmin:.0} and {rmax:.0} m; worst angle error {worst_shape:.3} rad; \
         RMS ratio fixed/adaptive {:.2}",
        fixed.rms / adaptive.rms
    );
    assert!(
        adaptive.rms * 2.0 <= fixed.rms,
        "adaptive RMS {:.4} is not half of fixed {:.4}",
        adaptive.rms,
        fixed.rms
    );
    assert!(adaptive.coverage >= fixed.coverage - 0.01);
    assert!(rmax - rmin > 100.0, "the radius never adapted");
    assert!(worst_shape < 0.2, "the polygon lost its shape");
    let r_err = s.formation.rms_radius_error_rel.unwrap();
    assert!(
        r_err < 0.05,
        "radius error against the commanded radius {r_err}"
    );
}

/// Must-show 4: gradient-kf completes every scenario (full loop, coverage).
#[test]
fn gradient_kf_completes_every_scenario() {
    for name in [
        "paper-fig5a",
        "paper-fig5b",
        "paper-fig5c",
        "strait-of-georgia",
        "strait-of-georgia-km",
    ] {
        let (mut sc, base) = load(name);
        sc.tracking.strategy = Strategy::GradientKf;
        let f = figs(&format!("{name} gradient-kf"), &run(&sc, &base, "kf"));
        assert!(f.coverage >= 0.98, "{name}: coverage {}", f.coverage);
        assert!(f.rms <= 0.20, "{name}: RMS {}", f.rms);
        if name == "paper-fig5a" {
            assert!(
                f.rms <= 0.015 && f.p95 <= 0.03,
                "fig5a: {} {}",
                f.rms,
                f.p95
            );
        }
    }
}

/// Runs `extra` options on paper-fig5a for 25 s in lockstep over IPC and
/// in the reference loop: the same vehicles.csv; returns the lockstep
/// run's summary and its scenario.toml.
fn fleet_equals_reference(tag: &str, extra: &[&str]) -> (Summary, String) {
    let common = |launch: Launch| {
        launch
            .scenario("paper-fig5a")
            .args(&["--duration", "25"])
            .args(extra)
    };
    let f = common(Launch::new(tag)).run();
    assert!(f.status.success(), "{}\n{}", f.status, f.stderr);
    let g = common(Launch::new(&format!("{tag}-reference")))
        .mode("reference")
        .no_fleet_arg()
        .deadline(Duration::from_secs(120))
        .run();
    assert!(g.status.success(), "{}\n{}", g.status, g.stderr);
    let (ipc, reference) = (&f.out, &g.out);
    let s = f.summary();
    assert_eq!(s.mode, "lockstep");
    assert!(s.tracking.first_contact_s.is_some());
    assert!(
        std::fs::read(ipc.join("vehicles.csv")).unwrap()
            == std::fs::read(reference.join("vehicles.csv")).unwrap(),
        "{tag}: lockstep and reference differ"
    );
    println!(
        "{tag} lockstep: rms {:.4} r_P, identical to the reference",
        s.tracking.rms_distance_rel.unwrap()
    );
    let toml = std::fs::read_to_string(ipc.join("scenario.toml")).unwrap();
    (s, toml)
}

/// gradient-kf through the real fleet (lockstep over IPC): same processes,
/// same run directory, and the same vehicles.csv as the reference loop.
#[test]
fn gradient_kf_runs_in_the_fleet() {
    let (s, toml) = fleet_equals_reference("kf", &["--strategy", "gradient-kf"]);
    assert_eq!(s.strategy, "gradient-kf");
    assert!(toml.contains("strategy = \"gradient-kf\""), "{toml}");
}

/// Bias correction and the adaptive radius through the real fleet: the
/// options reach the coordinator process, which stays deterministic.
#[test]
fn bias_correction_and_adaptive_radius_run_in_the_fleet() {
    let (s, toml) = fleet_equals_reference(
        "bcad",
        &["--bias-correction", "on", "--adaptive-radius", "40,150"],
    );
    assert!(toml.contains("bias_correction = true"), "{toml}");
    assert!(toml.contains("adaptive_radius = [40.0, 150.0]"), "{toml}");
    assert!(s.tracking.rms_distance_rel.unwrap() < 0.01);
}

/// `tracking.trace_reach` through the real fleet, on a 12-vehicle polygon
/// of radius 240 with bias correction (both traces, of the interpolant
/// and of the corrected field, go local): the coordinator process stays
/// deterministic, and the fleet tracks as closely as with the whole trace.
#[test]
fn a_trace_within_reach_runs_in_the_fleet() {
    let big = [
        "--vehicles",
        "12",
        "--set",
        "formation.radius=240",
        "--set",
        "start.spread=480",
        "--bias-correction",
        "on",
    ];
    let reach: Vec<&str> = big
        .iter()
        .copied()
        .chain(["--set", "tracking.trace_reach=50"])
        .collect();
    let (s, toml) = fleet_equals_reference("reach", &reach);
    assert!(toml.contains("trace_reach = 50.0"), "{toml}");
    let whole = Launch::new("reach-whole")
        .scenario("paper-fig5a")
        .args(&["--duration", "25"])
        .args(&big)
        .mode("reference")
        .no_fleet_arg()
        .deadline(Duration::from_secs(120))
        .run();
    assert!(whole.status.success(), "{}", whole.stderr);
    let (near, all) = (
        s.tracking.rms_distance_rel.unwrap(),
        whole.summary().tracking.rms_distance_rel.unwrap(),
    );
    println!("RMS with the reach {near:.5} r_P, with the whole trace {all:.5} r_P");
    assert!((near - all).abs() <= 0.02 * all, "{near} against {all}");
}

/// The new options reach the scenario, and bad values name the option.
#[test]
fn options_parse_and_bad_values_name_the_option() {
    let a = RunArgs {
        strategy: Some(Strategy::GradientKf),
        bias_correction: Some(OnOff::Off),
        adaptive_radius: Some("40,150".into()),
        ..Default::default()
    };
    let sc = resolve_scenario(&a).unwrap();
    assert_eq!(sc.tracking.strategy, Strategy::GradientKf);
    assert!(!sc.tracking.bias_correction);
    assert_eq!(sc.formation.adaptive_radius, Some([40.0, 150.0]));
    let on = RunArgs {
        bias_correction: Some(OnOff::On),
        ..Default::default()
    };
    assert!(resolve_scenario(&on).unwrap().tracking.bias_correction);
    for (a, opt) in [
        (
            RunArgs {
                adaptive_radius: Some("150".into()),
                ..Default::default()
            },
            "--adaptive-radius",
        ),
        (
            RunArgs {
                adaptive_radius: Some("150,40".into()),
                ..Default::default()
            },
            "--adaptive-radius",
        ),
        (
            RunArgs {
                adaptive_radius: Some("nan,40".into()),
                ..Default::default()
            },
            "--adaptive-radius",
        ),
        (
            RunArgs {
                adaptive_radius: Some("2,40".into()),
                ..Default::default()
            },
            "formation.adaptive_radius",
        ),
    ] {
        let e = resolve_scenario(&a).unwrap_err().to_string();
        assert!(e.contains(opt), "{e}");
    }
    // Values outside a fixed set are refused by the command line itself:
    // one line naming the option and the value, exit 2, nothing started.
    for (opt, value) in [("--bias-correction", "yes"), ("--strategy", "gradient")] {
        let r = fleet_tests::harness::Launch::new("bad-value")
            .args(&[opt, value])
            .run();
        r.expect_code(2);
        let lines: Vec<&str> = r.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{}", r.stderr);
        assert!(lines[0].contains(&format!("{opt} {value}")), "{}", r.stderr);
    }
    // A scenario file without the new keys still loads, with correction on.
    let sc = Scenario::from_toml("vehicles = 5\n").unwrap();
    assert!(sc.tracking.bias_correction && sc.formation.adaptive_radius.is_none());
}

/// `launch.sh compare` runs every method on the same scenario and writes
/// comparison.md (a row per method, every column) and comparison.svg.
#[test]
fn compare_writes_the_table_and_the_chart() {
    let dir = Scratch::new("compare");
    let file = dir.join("short.toml");
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.name = "short-fig5a".into();
    sc.duration = 12.0;
    std::fs::write(&file, sc.to_toml()).unwrap();
    let out = dir.join("out");
    let a = CompareArgs {
        scenario: vec![file.to_string_lossy().into_owned()],
        out: Some(out.clone()),
        mode: fleet_campaign::RunMode::Reference,
        fleet: "cmp".into(),
        ..Default::default()
    };
    compare::run(&a).unwrap();
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    for m in compare::Method::ALL {
        assert!(
            md.contains(&format!("| `short-fig5a` | {} |", m.label())),
            "{md}"
        );
        assert!(out
            .join("short-fig5a")
            .join(m.label())
            .join("summary.json")
            .is_file());
    }
    for col in [
        "RMS",
        "p95",
        "max",
        "coverage",
        "loop s",
        "curvature",
        "RMS ω",
    ] {
        assert!(md.contains(col), "{col} missing");
    }
    let svg = std::fs::read_to_string(out.join("comparison.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("gradient-kf"));
    // Re-running into the same directory is refused; a bad method is named.
    assert!(compare::run(&a).unwrap_err().to_string().contains("--out"));
    let bad = CompareArgs {
        only: Some("normal-tangent,best".into()),
        out: Some(dir.join("other")),
        ..a.clone()
    };
    assert!(compare::run(&bad).unwrap_err().to_string().contains("best"));
}
