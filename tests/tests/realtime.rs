//! Realtime mode (the world on the wall clock): tracking within 1.5× of
//! the lockstep bounds at 1× and sped up, and the whole fleet's CPU use at
//! 1× (no busy polling). These tests run one at a time: each measures
//! wall-clock behaviour that concurrent fleets would disturb.

use fleet_tests::harness::{args, assert_nothing_left, fleet_name, run_launcher, summary};
use fleet_tests::scratch::Scratch;
use std::sync::Mutex;
use std::time::Duration;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// CPU time (user + system) of every reaped descendant so far, s.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage fills the struct we pass.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe {
        libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru);
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

fn realtime_run(speed: &str, duration: &str, tag: &str) -> (serde_json::Value, f64, f64) {
    let dir = Scratch::new(tag);
    let fleet = fleet_name(tag);
    let cpu0 = children_cpu_s();
    let f = run_launcher(
        fleet_tests::harness::fleet_exe(),
        &args(&[
            "--scenario",
            "paper-fig5a",
            "--mode",
            "realtime",
            "--speed",
            speed,
            "--duration",
            duration,
            "--fleet",
            &fleet,
            "--out",
            dir.path().to_str().unwrap(),
            "--quiet",
        ]),
        Duration::from_secs(300),
    );
    assert!(f.status.success(), "{}", f.stderr);
    let cpu = children_cpu_s() - cpu0;
    assert_nothing_left(&fleet);
    (summary(dir.path()), cpu, f.wall.as_secs_f64())
}

fn check_bounds(speed: &str) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (s, _, wall) = realtime_run(speed, "45", &format!("rt{speed}"));
    let t = &s["tracking"];
    let rms = t["rms_distance_rel"].as_f64().unwrap();
    let p95 = t["p95_distance_rel"].as_f64().unwrap();
    let cov = t["coverage"].as_f64().unwrap();
    let lat = &s["ipc"]["sensor_to_command_latency"];
    println!(
        "realtime ×{speed}: RMS {rms:.4} r_P, p95 {p95:.4} r_P, coverage {cov:.4}, wall {wall:.1} s, \
         latency p50 {} µs, p99 {} µs, max {} µs",
        lat["p50_us"], lat["p99_us"], lat["max_us"]
    );
    assert!(rms <= 1.5 * 0.025, "RMS {rms}");
    assert!(p95 <= 1.5 * 0.04, "p95 {p95}");
    assert!(cov >= 0.98, "coverage {cov}");
    let r = s["formation"]["rms_radius_error_rel"].as_f64().unwrap();
    assert!(r <= 1.5 * 0.01, "radius error {r}");
}

#[test]
fn realtime_at_1x_within_bounds() {
    check_bounds("1");
}

#[test]
fn realtime_sped_up_4x_within_bounds() {
    check_bounds("4");
}

/// At 1× (100 ticks/s) the seven fleet processes together use under 5 %
/// of one core in steady state: everyone sleeps on iceoryx2 events (or, the
/// world, on the clock). Each process measures its own CPU time
/// (getrusage) from the first warm tick to the last; start-up, shutdown and
/// the launcher's plots are left out, and printed separately.
#[test]
fn realtime_fleet_uses_under_5_percent_of_a_core() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (s, tree_cpu, wall) = realtime_run("1", "20", "cpu");
    let ipc = &s["ipc"];
    let pct = ipc["cpu_percent_of_one_core"].as_f64().expect("cpu figure");
    let procs = ipc["processes"].as_object().map(|m| m.len()).unwrap_or(0);
    println!(
        "realtime ×1, 20 s: {procs} fleet processes {pct:.2} % of one core in steady state \
         ({:.2} s CPU over {:.1} s); whole launcher tree incl. start-up and plots {:.2} s CPU over {wall:.1} s wall",
        ipc["cpu_steady_s"].as_f64().unwrap_or(0.0),
        ipc["steady_wall_s"].as_f64().unwrap_or(0.0),
        tree_cpu
    );
    assert_eq!(s["ticks"], 2000);
    assert_eq!(
        procs, 7,
        "expected the world, the coordinator and five vehicles"
    );
    assert!(ipc["steady_wall_s"].as_f64().unwrap() > 15.0);
    assert!(pct < 5.0, "the fleet used {pct:.2} % of one core");
}
