//! Unit-free control (docs/method.md §12), through the in-process reference
//! loop:
//!
//! 1. Invariance: with the field replaced by `a f + b` (`terrain.scale`,
//!    `terrain.offset`) and the level by `a c + b`, the formation centre's
//!    path stays within 0.1 % of r_P of the path on `f`, at every tick, for
//!    every strategy, with bias correction on and off, with the adaptive
//!    radius and with `gradient-kf`, on `hills` and on the real grid
//!    `terrain/strait_of_georgia.asc`; a = -1 included (same path, not the
//!    mirror traversal).
//! 2. Default gains on any units: synthetic grids of 20 m to 2 km cells, in
//!    metres of altitude, metres of depth and a temperature-like field, are
//!    reached and followed (RMS distance ≤ 5 % of r_P after first contact,
//!    coverage ≥ 0.95); and the grid of the report that motivated the form
//!    (60 × 60 cells of 100 m, level -300, every key at its default) is
//!    followed where the paper's form barely moves.
//!
//! Each test prints its measured numbers.

use fleet_common::geom::Vec2;
use fleet_common::rundir::Metrics;
use fleet_common::scenario::{ControlForm, Scenario, Strategy, TerrainKind};
use fleet_sim::{run_reference, RefSim};
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// The centroid of the formation at every tick, and the share of ticks
/// with the isocline inside the polygon (the strategies at work).
fn centre_path(sc: &Scenario, base: &Path) -> (Vec<Vec2>, f64) {
    let terrain = load_terrain(&sc.terrain, base).unwrap();
    let mut sim = RefSim::new(sc, terrain);
    let mut out = Vec::with_capacity(sc.ticks() as usize);
    let mut found = 0usize;
    for _ in 0..sc.ticks() {
        let status = sim.control();
        out.push(status.centroid);
        found += usize::from(status.isocline_found);
        sim.advance();
    }
    let share = found as f64 / out.len().max(1) as f64;
    (out, share)
}

/// Runs `sc` and returns the run's metrics (measured against the truth).
fn metrics(sc: &Scenario, base: &Path, tag: &str) -> Metrics {
    let terrain = load_terrain(&sc.terrain, base).unwrap();
    let dir = Scratch::new(tag);
    run_reference(sc, terrain, dir.path(), &[], |_, _, _| {}).unwrap()
}

/// The same scenario in other units: `a f + b`, level `a c + b`.
fn in_units(sc: &Scenario, a: f64, b: f64) -> Scenario {
    let mut s = sc.clone();
    s.terrain.scale = sc.terrain.scale * a;
    s.terrain.offset = sc.terrain.offset * a + b;
    s.level = a * sc.level + b;
    s
}

/// The tracking variants of the invariance test.
fn variants(base: &Scenario) -> Vec<(String, Scenario)> {
    let mut out = Vec::new();
    for st in [
        Strategy::NormalTangent,
        Strategy::Sigmoid,
        Strategy::Lookahead,
    ] {
        for bias in [false, true] {
            let mut s = base.clone();
            s.tracking.strategy = st;
            s.tracking.bias_correction = bias;
            out.push((format!("{} bias {}", st.as_str(), bias), s));
        }
    }
    let r = base.formation.radius;
    let mut s = base.clone();
    s.tracking.bias_correction = true;
    s.formation.adaptive_radius = Some([0.6 * r, 1.5 * r]);
    out.push(("normal-tangent adaptive".into(), s));
    let mut s = base.clone();
    s.tracking.strategy = Strategy::GradientKf;
    s.tracking.bias_correction = false;
    out.push(("gradient-kf".into(), s));
    out
}

/// Units (a, b) the invariance test compares with (1, 0).
const UNITS: [(f64, f64); 4] = [(1e-3, -2.5), (1.0, 1234.5), (1e3, 4.0e5), (-1.0, 100.0)];

fn check_invariance(label: &str, base: &Scenario, dir: &Path) {
    let mut report = String::new();
    let mut worst: f64 = 0.0;
    for (name, sc) in variants(base) {
        let r_p = sc.formation.radius;
        let (reference, tracking) = centre_path(&sc, dir);
        // The run has to reach the curve, or the test says little.
        assert!(
            tracking > 0.3,
            "{label} {name}: the isocline was in the polygon {tracking} of the time"
        );
        for (a, b) in UNITS {
            let (path, _) = centre_path(&in_units(&sc, a, b), dir);
            assert_eq!(path.len(), reference.len());
            let (k, dev) = path
                .iter()
                .zip(&reference)
                .map(|(p, q)| (p - q).norm())
                .enumerate()
                .fold((0, 0.0f64), |m, (k, d)| if d > m.1 { (k, d) } else { m });
            let rel = dev / r_p;
            worst = worst.max(rel);
            writeln!(
                report,
                "{label} {name:<26} a = {a:>6} b = {b:>8}: max deviation {:.2e} r_P (tick {k})",
                rel
            )
            .unwrap();
            assert!(
                rel <= 1e-3,
                "{label} {name}, a = {a}, b = {b}: the centre is {dev} off the path on f \
                 (> 0.1 % of r_P) at tick {k}\n{report}"
            );
        }
        writeln!(
            report,
            "{label} {name:<26} on the curve {:.0} % of the ticks",
            tracking * 100.0
        )
        .unwrap();
    }
    println!("{report}{label}: worst deviation {worst:.2e} r_P");
}

#[test]
fn hills_path_does_not_depend_on_the_field_units() {
    let mut sc = Scenario::builtin("paper-fig5a").unwrap();
    sc.tracking.control = ControlForm::UnitFree;
    // Forming, the climb (about 4 s) and some 10 s on the curve.
    sc.duration = 18.0;
    check_invariance("hills", &sc, Path::new("."));
}

#[test]
fn real_grid_path_does_not_depend_on_the_field_units() {
    let dir = scenarios_dir();
    let text = std::fs::read_to_string(dir.join("strait-of-georgia.toml")).unwrap();
    let mut sc = Scenario::from_toml(&text).unwrap();
    assert_eq!(sc.terrain.kind, TerrainKind::Grid);
    assert_eq!(sc.tracking.control, ControlForm::UnitFree);
    sc.duration = 18.0;
    check_invariance("strait-of-georgia", &sc, &dir);
}

/// A paper-like scenario scaled in space: every length and speed of the
/// defaults (made for r_P = 100) multiplied by `r_p / 100`, so that the
/// formation's dynamics are those of the default at a different size.
/// The field-dependent gains are not touched: there are none.
fn scaled_defaults(r_p: f64) -> Scenario {
    let s = r_p / 100.0;
    let mut sc = Scenario {
        name: "units".into(),
        ..Scenario::default()
    };
    sc.formation.radius = r_p;
    sc.start.spread *= s;
    sc.vehicle.v_max *= s;
    sc.vehicle.hold_radius *= s;
    sc.formation.centre_wait /= s;
    let t = &mut sc.tracking;
    t.bias_correction = false;
    t.beta1 *= s;
    t.beta2 *= s;
    t.climb_speed_max *= s;
    t.sigmoid_v_n *= s;
    t.sigmoid_v_t *= s;
    t.sigmoid_epsilon *= s;
    t.sigmoid_delta_band *= s;
    t.lookahead_v_n *= s;
    t.lookahead_rho *= s;
    t.lookahead_length *= s;
    t.trace_step *= s;
    t.safety_margin *= s;
    t.kf_speed *= s;
    t.kf_normal_speed_max *= s;
    sc
}

/// Writes an ESRI ASCII grid of `n × n` cells of `h` centred on the origin,
/// sampling `f` at the cell centres.
fn write_grid(path: &Path, n: usize, h: f64, f: impl Fn(Vec2) -> f64) {
    let corner = -0.5 * n as f64 * h;
    let mut text = format!(
        "ncols {n}\nnrows {n}\nxllcorner {corner}\nyllcorner {corner}\ncellsize {h}\nNODATA_value -99999\n"
    );
    for row in (0..n).rev() {
        let y = corner + (row as f64 + 0.5) * h;
        let line: Vec<String> = (0..n)
            .map(|col| {
                let x = corner + (col as f64 + 0.5) * h;
                format!("{:.9e}", f(Vec2::new(x, y)))
            })
            .collect();
        text.push_str(&line.join(" "));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

struct Field {
    name: &'static str,
    /// Value at the centre's peak, and the amplitude of the bump.
    base: f64,
    amplitude: f64,
}

/// Altitude (a hill, metres), depth (the same hill negated: a basin of
/// positive depths), temperature (°C, a warm core of a few degrees).
const FIELDS: [Field; 3] = [
    Field {
        name: "altitude",
        base: 200.0,
        amplitude: 800.0,
    },
    Field {
        name: "depth",
        base: -200.0,
        amplitude: -800.0,
    },
    Field {
        name: "temperature",
        base: 8.0,
        amplitude: 5.0,
    },
];

#[test]
fn default_gains_follow_the_level_in_any_units_and_at_any_cell_size() {
    let scratch = Scratch::new("units-grids");
    let mut report = String::new();
    for h in [20.0, 200.0, 2000.0] {
        // A Gaussian bump of σ = 30 cells; its level at radius R = 25 cells;
        // r_P = R/10 (the paper's contour is 8-30 radii round).
        let n = 120;
        let sigma = 30.0 * h;
        let radius = 25.0 * h;
        let r_p = radius / 10.0;
        for field in &FIELDS {
            let shape = |p: Vec2| (-p.norm_squared() / (2.0 * sigma * sigma)).exp();
            let f = |p: Vec2| field.base + field.amplitude * shape(p);
            let level = field.base + field.amplitude * (-0.5 * (radius / sigma).powi(2)).exp();
            let file = scratch.join(&format!("{}-{h}.asc", field.name));
            write_grid(&file, n, h, f);
            let mut sc = scaled_defaults(r_p);
            sc.terrain.kind = TerrainKind::Grid;
            sc.terrain.file = Some(file.to_string_lossy().into_owned());
            sc.level = level;
            // 6 r_P outside the level (the grid reaches 60 cells = 24 r_P).
            sc.start.centre = [0.0, -(radius + 6.0 * r_p)];
            sc.duration = 30.0;
            let m = metrics(&sc, scratch.path(), "units-grid");
            let t = &m.tracking;
            let grad =
                field.amplitude.abs() * radius / (sigma * sigma) * shape(Vec2::new(radius, 0.0));
            let line = format!(
                "{:<11} cells {h:>6} m, r_P {r_p:>6} m, level {level:>9.3}, |∇f| at the level {grad:.2e}/m: \
                 first contact {:?} s, RMS {:?} r_P, p95 {:?}, coverage {:?}",
                field.name,
                t.first_contact_s,
                t.rms_distance_rel,
                t.p95_distance_rel,
                t.coverage
            );
            writeln!(report, "{line}").unwrap();
            let rms = t.rms_distance_rel.unwrap_or(f64::INFINITY);
            let cov = t.coverage.unwrap_or(0.0);
            assert!(
                t.first_contact_s.is_some() && rms <= 0.05 && cov >= 0.95,
                "{line}\n{report}"
            );
        }
    }
    println!("{report}");
}

/// The report's set-up: a user grid in metres, 60 × 60 cells of 100 m,
/// level -300, every other key at its default.
#[test]
fn a_user_grid_in_metres_is_followed_with_the_default_gains() {
    let scratch = Scratch::new("units-user");
    let file = scratch.join("basin.asc");
    // Heights of a basin: -50 m at the rim, -450 m at the centre; the
    // -300 m isobath is a circle of about 1.45 km.
    let sigma = 1500.0;
    write_grid(&file, 60, 100.0, |p| {
        -50.0 - 400.0 * (-p.norm_squared() / (2.0 * sigma * sigma)).exp()
    });
    let mut sc = Scenario {
        name: "user-grid".into(),
        ..Scenario::default()
    };
    sc.terrain.kind = TerrainKind::Grid;
    sc.terrain.file = Some(file.to_string_lossy().into_owned());
    sc.level = -300.0;
    sc.start.centre = [0.0, -2450.0];
    sc.duration = 40.0;
    let m = metrics(&sc, scratch.path(), "units-user");
    let t = &m.tracking;
    println!(
        "unit-free: first contact {:?} s, RMS {:?} r_P, p95 {:?}, coverage {:?}",
        t.first_contact_s, t.rms_distance_rel, t.p95_distance_rel, t.coverage
    );
    assert!(t.first_contact_s.is_some_and(|s| s < 15.0));
    assert!(t.rms_distance_rel.unwrap() <= 0.05);
    assert!(t.coverage.unwrap() >= 0.95);
    // The paper's climb, β3 (c - f) ∇f with β3 = 0.1, moves at a few cm/s here.
    sc.tracking.control = ControlForm::Paper;
    sc.duration = 20.0;
    let (path, _) = centre_path(&sc, scratch.path());
    let moved = (path[path.len() - 1] - path[(5.0 / sc.dt) as usize]).norm();
    println!("paper: the centre moved {moved:.1} m from 5 s to 20 s");
    assert!(moved < 50.0, "{moved}");
}
