//! Realtime mode (the world on the wall clock): tracking within 1.5× of
//! the lockstep bounds at 1× and sped up, and a complete run at 1× with
//! every process's counters (the CPU share is printed; its bound is
//! checked by `./launch.sh bench --check`). Each test holds the wall
//! clock's turn ([`wall_clock_turn`]): a wall-clock run that concurrent
//! realtime fleets would disturb.

use fleet_common::rundir::Summary;
use fleet_tests::harness::{wall_clock_turn, Launch, Ran};
use std::time::Duration;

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

/// Runs `paper-fig5a` in realtime at `speed` for `duration` s (and any
/// `extra` options) under a fleet name of its own; checks that it left
/// nothing behind.
fn launch_realtime(tag: &str, speed: &str, duration: &str, extra: &[&str]) -> Ran {
    Launch::new(tag)
        .scenario("paper-fig5a")
        .mode("realtime")
        .args(&["--speed", speed, "--duration", duration])
        .args(extra)
        .run()
}

fn realtime_run(speed: &str, duration: &str, tag: &str) -> (Summary, f64, f64) {
    let cpu0 = children_cpu_s();
    let f = launch_realtime(tag, speed, duration, &[]);
    assert!(f.status.success(), "{}", f.stderr);
    let cpu = children_cpu_s() - cpu0;
    (f.summary(), cpu, f.wall.as_secs_f64())
}

fn check_bounds(speed: &str) {
    let _turn = wall_clock_turn();
    let (s, _, wall) = realtime_run(speed, "45", &format!("rt{speed}"));
    let t = &s.tracking;
    let rms = t.rms_distance_rel.unwrap();
    let p95 = t.p95_distance_rel.unwrap();
    let cov = t.coverage.unwrap();
    let lat = s
        .ipc
        .as_ref()
        .and_then(|i| i.sensor_to_command_latency.as_ref());
    println!(
        "realtime ×{speed}: RMS {rms:.4} r_P, p95 {p95:.4} r_P, coverage {cov:.4}, wall {wall:.1} s, \
         latency p50 {:?} µs, p99 {:?} µs, max {:?} µs",
        lat.map(|l| l.p50_us),
        lat.map(|l| l.p99_us),
        lat.map(|l| l.max_us)
    );
    assert!(rms <= 1.5 * 0.025, "RMS {rms}");
    assert!(p95 <= 1.5 * 0.04, "p95 {p95}");
    assert!(cov >= 0.98, "coverage {cov}");
    let r = s.formation.rms_radius_error_rel.unwrap();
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

/// A 20 s realtime run at 1× completes every tick, and each of the seven
/// fleet processes (the world, the coordinator, five vehicles) reports its
/// counters. The steady-state CPU share is printed here; its bound is
/// checked by `./launch.sh bench --check`, not by the test suite.
#[test]
fn realtime_fleet_completes_and_every_process_reports() {
    let _turn = wall_clock_turn();
    let (s, tree_cpu, wall) = realtime_run("1", "20", "rtfull");
    let ipc = s.ipc.as_ref().expect("summary.json has the IPC figures");
    let procs = ipc.processes.len();
    println!(
        "realtime ×1, 20 s: {procs} fleet processes {:?} % of one core in steady state \
         ({:.2} s CPU over {:.1} s); whole launcher tree incl. start-up and plots {:.2} s CPU over {wall:.1} s wall",
        ipc.cpu_percent_of_one_core,
        ipc.cpu_steady_s,
        ipc.steady_wall_s,
        tree_cpu
    );
    assert_eq!(s.ticks, 2000);
    assert_eq!(
        procs, 7,
        "expected the world, the coordinator and five vehicles"
    );
}

/// Slow motion: at ×0.004 a tick lasts 2.5 s of wall time, five times the
/// hang timeout of 0.5 s. The world sleeping to its next tick is not a
/// hang: all three ticks run, nothing is killed, and nothing is left over.
#[test]
fn slow_motion_ticks_longer_than_the_hang_timeout_are_not_a_hang() {
    let _turn = wall_clock_turn();
    let f = launch_realtime("rtslow", "0.004", "0.03", &["--hang-timeout", "0.5"]);
    // Three ticks are far too short to reach the isocline: the run ends
    // as `no-contact` (exit 3), not as `failed` (exit 1, the world hung).
    assert_eq!(f.status.code(), Some(3), "{}", f.stderr);
    assert!(!f.stderr.contains("hung"), "{}", f.stderr);
    let s = f.summary();
    assert_eq!(s.status, "no-contact");
    assert_eq!(s.ticks, 3);
    assert!(s.faults.is_empty(), "{:?}", s.faults);
    assert!(f.wall >= Duration::from_secs(5), "{:?}", f.wall);
}
