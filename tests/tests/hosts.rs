//! The fleet across hosts (`--hosts`): each host a network namespace with
//! a veth link to the world's host and an iceoryx2 domain of its own,
//! bridged by one link tunnel per host. Realtime mode, `paper-fig5a`:
//! tracking within the realtime bounds, a cut host lost within a second and
//! back after its reconnection, Ctrl-C, and nothing left behind (processes,
//! namespaces, shared memory).
//!
//! Where network namespaces cannot be made here (no root, no `ip`), every
//! test prints why and passes without running. The first test to run
//! installs the link tunnel into `.tools/` (about 5 minutes, once): that
//! build alone would be a fifth of the suite's time, so these tests are
//! left out of `cargo test --workspace` and run with
//! `cargo test -p fleet-tests --test fleet -- --ignored hosts::`.
//! The tests run one at a time: each is a realtime run of 13 processes on
//! two cores.

use fleet_common::rundir::{RunDir, Summary};
use fleet_tests::harness::{assert_nothing_left, Launch, Ran};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Why network namespaces cannot be used here, if they cannot (probed
/// once per test binary).
fn no_namespaces() -> Option<String> {
    static PROBE: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    PROBE.get_or_init(probe_namespaces).clone()
}

fn probe_namespaces() -> Option<String> {
    let name = format!("isofl-probe-{}", std::process::id());
    let add = std::process::Command::new("ip")
        .args(["netns", "add", &name])
        .output();
    match add {
        Err(e) => Some(format!("cannot run `ip`: {e}")),
        Ok(o) if !o.status.success() => Some(format!(
            "`ip netns add` failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Ok(_) => {
            let _ = std::process::Command::new("ip")
                .args(["netns", "del", &name])
                .output();
            None
        }
    }
}

macro_rules! needs_namespaces {
    () => {
        if let Some(why) = no_namespaces() {
            println!("SKIPPED: network namespaces are not available here ({why})");
            return;
        }
    };
}

/// Processes whose working directory is inside `dir` (the tunnels run in
/// `<run>/link/<host>`).
fn processes_in(dir: &Path) -> Vec<String> {
    let dir = std::fs::canonicalize(dir).unwrap_or(dir.to_path_buf());
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir("/proc") {
        for e in rd.flatten() {
            if let Ok(cwd) = std::fs::read_link(e.path().join("cwd")) {
                if cwd.starts_with(&dir) {
                    out.push(format!(
                        "{} in {}",
                        e.file_name().to_string_lossy(),
                        cwd.display()
                    ));
                }
            }
        }
    }
    out
}

/// Nothing of the fleet left: nodes, files, namespaces, tunnel processes.
fn assert_all_gone(fleet: &str, run: &Path) {
    assert_nothing_left(fleet);
    let ns = fleet_launcher::hosts::stale_namespaces(fleet);
    assert!(ns.is_empty(), "namespaces left behind: {ns:?}");
    let procs = processes_in(run);
    assert!(procs.is_empty(), "processes left behind: {procs:?}");
}

/// A realtime `paper-fig5a` run named `tag` split as `spec` over `net`,
/// with `extra` options.
fn hosts_run(tag: &str, spec: &str, net: &str, extra: &[&str]) -> Launch {
    Launch::new(tag)
        .scenario("paper-fig5a")
        .mode("realtime")
        .args(&["--hosts", spec, "--net", net])
        .args(extra)
}

/// Runs [`hosts_run`]; checks it completed and left nothing, returns its
/// summary and the run.
fn run_hosts(
    tag: &str,
    spec: &str,
    net: &str,
    extra: &[&str],
    deadline: Duration,
) -> (Summary, Ran) {
    let f = hosts_run(tag, spec, net, extra).deadline(deadline).run();
    assert!(f.status.success(), "{}", f.stderr);
    assert_all_gone(&f.fleet, &f.out);
    let s = f.summary();
    assert_eq!(
        s.hosts.as_ref().map(|h| h.net.as_str()),
        Some(net),
        "summary.json has the hosts"
    );
    (s, f)
}

/// The realtime single-host bounds (1.5× the lockstep ones) on a run's
/// summary; prints the figures under `label`.
fn assert_realtime_bounds(s: &Summary, label: &str) {
    let t = &s.tracking;
    let rms = t.rms_distance_rel.unwrap();
    let p95 = t.p95_distance_rel.unwrap();
    let cov = t.coverage.unwrap();
    let r = s.formation.rms_radius_error_rel.unwrap();
    let lat = s
        .ipc
        .as_ref()
        .and_then(|i| i.sensor_to_command_latency.as_ref());
    println!(
        "{label}: RMS {rms:.4} r_P, p95 {p95:.4} r_P, coverage {cov:.4}, radius error {r:.4}, \
         latency p50 {:?} µs, p99 {:?} µs",
        lat.map(|l| l.p50_us),
        lat.map(|l| l.p99_us)
    );
    assert_eq!(s.vehicles.final_active, 5, "{:?}", s.vehicles);
    assert!(rms <= 1.5 * 0.025, "RMS {rms}");
    assert!(p95 <= 1.5 * 0.04, "p95 {p95}");
    assert!(r <= 1.5 * 0.01, "radius error {r}");
    assert_eq!(s.messages.rejected, 0);
    // A loop takes 27 s: shorter runs cannot cover it.
    if s.sim_time_s >= 45.0 {
        assert!(cov >= 0.98, "coverage {cov}");
    }
}

/// The install of the link tunnel (first run only) counts against no
/// run's deadline: it happens here, before any fleet starts.
fn tunnel_installed() {
    let t0 = Instant::now();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace");
    let exe = fleet_launcher::hosts::TunnelKind::Fleet
        .exe_in(root)
        .unwrap_or_else(|e| panic!("{e}"));
    if t0.elapsed() > Duration::from_secs(5) {
        println!(
            "installed {} in {:.0} s",
            exe.display(),
            t0.elapsed().as_secs_f64()
        );
    }
}

/// Point 1: the world and coordinator on one host, the five vehicles on
/// five others; the realtime single-host bounds (themselves 1.5× the
/// lockstep ones) hold.
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn fig5a_across_six_hosts_tracks_within_the_realtime_bounds() {
    needs_namespaces!();
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let (s, _run) = run_hosts(
        "hosts",
        "split",
        "netns",
        &["--duration", "45"],
        Duration::from_secs(240),
    );
    assert_eq!(s.hosts.as_ref().map(|h| h.hosts.len()), Some(6));
    assert_realtime_bounds(&s, "six hosts, 45 s");
}

/// Point 3: vehicle 2's host is cut off (its veth down) at 8 s and
/// reconnected at 14 s. The loss is detected within 1 s, the 4-gon forms
/// and keeps tracking; the vehicle rejoins within 30 s of the reconnection.
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn a_cut_host_is_lost_within_a_second_and_rejoins_after_reconnecting() {
    needs_namespaces!();
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let (s, run) = run_hosts(
        "cut",
        "split",
        "netns",
        &["--duration", "40", "--cut", "2@8", "--reconnect", "2@14"],
        Duration::from_secs(240),
    );
    let faults = &s.faults;
    println!("faults: {}", serde_json::to_string(faults).unwrap());
    let cut = &faults[0];
    assert_eq!(cut.kind, "cut");
    let lost = cut.detected_s.expect("the cut was detected") - 8.0;
    assert!(lost <= 1.0, "the cut host was noticed after {lost:.2} s");
    let reformed = cut.reformed_s.expect("the 4-gon re-formed");
    let back = &faults[1];
    assert_eq!(back.kind, "reconnect");
    let rejoin = back.detected_s.expect("the vehicle rejoined") - 14.0;
    assert!(rejoin <= 30.0, "rejoined after {rejoin:.1} s");
    // The 4-gon tracked between the re-forming and the reconnection.
    let rows = RunDir::new(&run.out)
        .read_formation()
        .unwrap_or_else(|e| panic!("{e}"));
    let four_keeping = rows
        .iter()
        .filter(|r| r.t > reformed && r.t < 14.0)
        .all(|r| r.active == 4 && r.phase == 2);
    assert!(
        four_keeping,
        "the 4-gon did not keep tracking from {reformed} s to the reconnection"
    );
    assert_eq!(s.vehicles.final_active, 5, "{:?}", s.vehicles);
    println!("lost after {lost:.2} s, re-formed at {reformed:.2} s, rejoined after {rejoin:.2} s");
}

/// Point 5: Ctrl-C in the middle of a run across hosts stops everything
/// and removes the namespaces, the tunnels and the shared memory.
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn ctrl_c_across_hosts_leaves_nothing_behind() {
    needs_namespaces!();
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let (child, run) = hosts_run("hostsint", "split", "netns", &[])
        .deadline(Duration::from_secs(120))
        .start_until_tick_on(Some("h0"), 300);
    let status = fleet_tests::harness::interrupt(child, Duration::from_secs(30));
    assert_eq!(status.code(), Some(130), "{status}");
    assert_all_gone(&run.fleet, &run.out);
}

/// The fallback where namespaces cannot be made: separate iceoryx2 domains
/// on the loopback network. Here also the coordinator on a host of its
/// own, so its traffic with the vehicles is routed through the world's
/// host. Runs everywhere (no root needed).
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn on_loopback_with_the_coordinator_on_its_own_host_the_fleet_tracks() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let (s, _run) = run_hosts(
        "hostslo",
        "world/coordinator/each",
        "loopback",
        &["--duration", "30"],
        Duration::from_secs(180),
    );
    assert_eq!(s.hosts.as_ref().map(|h| h.hosts.len()), Some(7));
    assert_realtime_bounds(&s, "loopback, 7 hosts, 30 s");
    assert_eq!(s.final_phase.as_deref(), Some("keeping"));
}

/// Point 5 for a failed run: the world killed mid-run stops the run with
/// an error, and the namespaces, tunnels and shared memory still go.
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn a_failed_run_across_hosts_leaves_nothing_behind() {
    needs_namespaces!();
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let f = hosts_run("hostsfail", "split", "netns", &["--kill", "world@3"])
        .deadline(Duration::from_secs(120))
        .run();
    assert_eq!(f.status.code(), Some(1), "{}", f.stderr);
    assert!(f.stderr.contains("the world was killed"), "{}", f.stderr);
    assert_all_gone(&f.fleet, &f.out);
}

/// A host still cut off when the run ends cannot hear the world's stop:
/// the launcher stops its process at once instead of waiting out the 10 s
/// grace, and the run completes with the 4-gon keeping.
#[test]
#[ignore = "builds the link tunnel (Zenoh, about 5 minutes) on first use: cargo test -p fleet-tests --test fleet -- --ignored hosts::"]
fn a_host_still_cut_at_the_end_does_not_hold_up_the_finish() {
    needs_namespaces!();
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    tunnel_installed();
    let t0 = Instant::now();
    let (s, run) = run_hosts(
        "cutend",
        "split",
        "netns",
        &["--duration", "20", "--cut", "2@8"],
        Duration::from_secs(120),
    );
    let stderr = &run.stderr;
    let wall = t0.elapsed().as_secs_f64();
    println!("20 s run with vehicle 2's host cut from 8 s: {wall:.1} s wall");
    // The launcher stops the cut-off vehicle at once instead of waiting
    // out the grace for a stop it cannot hear.
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("host is cut off: stopped now") && l.contains("vehicle-2")),
        "{stderr}"
    );
    assert_eq!(s.vehicles.final_active, 4, "{:?}", s.vehicles);
    assert_eq!(s.final_phase.as_deref(), Some("keeping"));
}
