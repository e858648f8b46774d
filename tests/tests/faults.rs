//! Faults the fleet survives (docs/architecture.md, "Faults the fleet survives"),
//! injected for real: SIGKILL of OS processes, fresh processes started
//! again, a rogue process on the bus. Every run has a watchdog and its own
//! fleet name; every test checks that nothing is left behind.

use fleet_common::rundir::{FormationRecord, RunDir, Summary};
use fleet_tests::harness::{assert_nothing_left, fleet_pids, wait_for_tick, Launch, Ran};
use std::path::Path;
use std::time::{Duration, Instant};

const ROGUE: &str = env!("CARGO_BIN_EXE_rogue");
const R_P: f64 = 100.0;

/// A run with `extra` that must succeed (and leave nothing behind): its
/// summary, and the run.
fn run(tag: &str, extra: &[&str]) -> (Summary, Ran) {
    let f = Launch::new(tag).args(extra).run();
    assert!(f.status.success(), "{tag}: {}\n{}", f.status, f.stderr);
    (f.summary(), f)
}

fn fault(s: &Summary, i: usize) -> (f64, f64, Option<f64>) {
    let f = &s.faults[i];
    (f.at_s, f.detected_s.expect("fault detected"), f.reformed_s)
}

/// Every row of `dir/formation.csv`.
fn read_formation(dir: &Path) -> Vec<FormationRecord> {
    RunDir::new(dir)
        .read_formation()
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The formation's changes of phase, active count and joiners, one line
/// each: what a failed assertion prints, to tell a slow start from a
/// stuck formation.
fn formation_story(dir: &Path) -> String {
    let rows = RunDir::new(dir).read_formation().unwrap_or_default();
    let mut out = String::new();
    let mut last = None;
    for r in &rows {
        let key = (r.phase, r.active, r.joining, r.isocline_found);
        if last != Some(key) {
            out += &format!(
                "t={:.2} phase={} active={} joining={} found={} distance={:.1}\n",
                r.t, r.phase, r.active, r.joining, r.isocline_found, r.distance
            );
            last = Some(key);
        }
    }
    out
}

/// RMS distance to the true isocline over the rows from `t0` on.
fn rms_after(rows: &[FormationRecord], t0: f64) -> f64 {
    let d: Vec<f64> = rows
        .iter()
        .filter(|r| r.t >= t0)
        .map(|r| r.distance)
        .collect();
    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
}

#[test]
fn killing_one_vehicle_mid_loop_reforms_a_square_and_keeps_tracking() {
    let (s, r) = run("kill1", &["--kill", "2@25"]);
    let (at, detected, reformed) = fault(&s, 0);
    let reformed = reformed.expect("re-formed");
    let rows = read_formation(&r.out);
    let after = rms_after(&rows, reformed);
    println!(
        "kill vehicle 2 at {at} s: detected after {:.2} s, 4-gon re-formed after {:.2} s, RMS after {:.4} r_P, coverage {:?}",
        detected - at,
        reformed - at,
        after / R_P,
        s.tracking.coverage
    );
    assert!(detected - at <= 1.0);
    assert!(reformed - at <= 30.0);
    assert!(after <= 0.04 * R_P, "RMS after re-forming {after}");
    assert!(s.tracking.coverage.unwrap() >= 0.98);
    assert_eq!(s.vehicles.final_active, 4);
    let last = rows.last().unwrap();
    assert_eq!(last.active, 4);
    assert!(
        last.radius_error < 0.02 && last.angle_error < 0.05,
        "{last:?}"
    );
}

#[test]
fn two_kills_still_track_and_a_third_holds() {
    let (s, r) = run("kill2", &["--kill", "1@20", "--kill", "3@30"]);
    let (at, detected, reformed) = fault(&s, 1);
    let reformed = reformed.expect("re-formed as a triangle");
    let rows = read_formation(&r.out);
    let after = rms_after(&rows, reformed);
    println!(
        "5 → 3: second kill detected after {:.2} s, re-formed after {:.2} s, RMS after {:.4} r_P",
        detected - at,
        reformed - at,
        after / R_P
    );
    assert_eq!(s.vehicles.final_active, 3);
    assert!(after <= 0.04 * R_P, "RMS after re-forming {after}");
    assert!(s.tracking.coverage.unwrap() >= 0.98);
    assert_eq!(s.final_phase.as_deref(), Some("keeping"));

    let (s3, f3) = run(
        "kill3",
        &["--kill", "1@20", "--kill", "3@30", "--kill", "4@40"],
    );
    println!(
        "5 → 2: status `{}`, since {:?} s",
        s3.status, s3.holding_since_s
    );
    assert_eq!(s3.final_phase.as_deref(), Some("holding"));
    assert_eq!(s3.status, "holding: fewer than three vehicles left");
    assert!((s3.holding_since_s.unwrap() - 40.0).abs() <= 1.0);
    assert!(f3.stdout.contains("holding since"), "{}", f3.stdout);
}

#[test]
fn a_restarted_vehicle_rejoins_and_the_pentagon_comes_back() {
    let (s, r) = run("rejoin", &["--kill", "2@20", "--restart", "2@28"]);
    let (at, detected, reformed) = fault(&s, 1);
    let reformed = reformed.expect("pentagon re-formed");
    println!(
        "restart vehicle 2 at {at} s: noticed after {:.2} s, regular pentagon after {:.2} s",
        detected - at,
        reformed - at
    );
    assert!(reformed - at <= 30.0);
    assert_eq!(s.vehicles.final_active, 5);
    let last = read_formation(&r.out).pop().unwrap();
    assert_eq!(last.active, 5);
    assert!(
        last.radius_error < 0.02 && last.angle_error < 0.05,
        "{last:?}"
    );
}

#[test]
fn a_restarted_coordinator_resumes_tracking_without_restarting_vehicles() {
    let (s, r) = run(
        "coord",
        &["--kill", "coordinator@20", "--restart", "coordinator@25"],
    );
    let (at, _, reformed) = fault(&s, 1);
    let reformed = reformed.expect("tracking again");
    println!(
        "coordinator restarted at {at} s: tracking again after {:.2} s",
        reformed - at
    );
    assert!(reformed - at <= 10.0);
    for i in 0..5 {
        let log = std::fs::read_to_string(r.file(&format!("vehicle-{i}.log"))).unwrap();
        assert_eq!(
            log.matches("vehicle up").count(),
            1,
            "vehicle {i} was restarted:\n{log}"
        );
        assert!(
            log.contains("holding station"),
            "vehicle {i} never held station:\n{log}"
        );
    }
    let coord = std::fs::read_to_string(r.file("coordinator.log")).unwrap();
    assert!(coord.contains("state rebuilt from reports"), "{coord}");
    assert!(s.tracking.coverage.unwrap() >= 0.98);
    // The restarted coordinator's first reports are no attack: it waits
    // for the world's tick before it judges them (it refused one to five
    // as "implausibly ahead of 0" when it judged them against tick 0).
    assert_eq!(
        s.messages.rejected,
        0,
        "{:?}: {:?}",
        s.messages.rejected_by_service,
        std::fs::read_to_string(r.file("ipc-coordinator.json"))
    );
}

/// Vehicle 2 restarted at 100 s where it died at 5 s, thousands of field
/// units behind the fleet, and the coordinator killed and restarted while
/// it flies back: the resumed coordinator leaves it out of the polygon and
/// lets it join through its slot. As a vertex it made every leader's speed
/// so large that the vehicles refused the setpoints.
#[test]
fn a_coordinator_restarted_while_a_vehicle_flies_back_lets_it_join() {
    let (s, r) = run(
        "coordjoin",
        &[
            "--duration",
            "112",
            "--kill",
            "2@5",
            "--restart",
            "2@100",
            "--kill",
            "coordinator@100.02",
            "--restart",
            "coordinator@100.05",
        ],
    );
    let coord = std::fs::read_to_string(r.file("coordinator.log")).unwrap();
    let rebuilt = coord
        .lines()
        .find(|l| l.contains("state rebuilt from reports"))
        .unwrap_or_else(|| panic!("{coord}"));
    assert!(rebuilt.contains("joining=[2]"), "{rebuilt}");
    for st in RunDir::new(&r.out).read_ipc_stats().unwrap() {
        let refused: Vec<_> = st
            .reject_reasons
            .iter()
            .filter(|r| r.starts_with("setpoint"))
            .collect();
        assert!(refused.is_empty(), "{}: {refused:?}", st.node);
    }
    let (at, _, reformed) = fault(&s, 3);
    let reformed = reformed.expect("the pentagon back");
    println!(
        "coordinator restarted at {at} s with vehicle 2 on its way: five again after {:.2} s",
        reformed - at
    );
    assert_eq!(s.vehicles.final_active, 5);
}

#[test]
fn killing_the_world_stops_everything_quickly() {
    let start = Instant::now();
    let f = Launch::new("world")
        .args(&["--kill", "world@5"])
        .deadline(Duration::from_secs(120))
        .run();
    let wall = start.elapsed();
    println!(
        "world killed at t = 5 s: launcher exited {} after {:.2} s in all",
        f.status,
        wall.as_secs_f64()
    );
    assert!(!f.status.success());
    assert!(f.stderr.contains("world"), "{}", f.stderr);
    for i in 0..5 {
        let log = std::fs::read_to_string(f.file(&format!("vehicle-{i}.log"))).unwrap();
        assert!(
            log.contains("the world is gone"),
            "vehicle {i} did not notice:\n{log}"
        );
    }
}

#[test]
fn after_sigkill_of_every_process_the_next_launch_works() {
    let (mut launcher, first) = Launch::new("sigkill")
        .mode("realtime")
        .args(&["--speed", "4"])
        .deadline(Duration::from_secs(60))
        .start_until_tick(300);
    let fleet = &first.fleet;
    let pids = fleet_pids(fleet);
    assert_eq!(
        pids.len(),
        8,
        "launcher + 7 fleet processes, found {pids:?}"
    );
    // SAFETY: SIGKILL to processes this test started (directly or not).
    unsafe {
        libc::kill(launcher.id() as i32, libc::SIGKILL);
        for p in &pids {
            libc::kill(*p, libc::SIGKILL);
        }
    }
    let _ = launcher.wait();
    // The orphans are reaped by init; wait (with a deadline) until gone.
    let end = Instant::now() + Duration::from_secs(10);
    while !fleet_pids(fleet).is_empty() {
        assert!(Instant::now() < end, "killed processes linger");
        std::thread::yield_now();
    }
    let f = Launch::new("sigkill")
        .fleet(fleet)
        .args(&["--duration", "20"])
        .deadline(Duration::from_secs(120))
        .run();
    assert!(f.status.success(), "{}", f.stderr);
    let s = f.summary();
    assert_eq!(s.ticks, 2000);
    assert!(s.tracking.rms_distance_rel.unwrap() <= 0.025);
}

/// A lockstep fleet named `tag` (`extra` options) with a `rogue`
/// (`rogue_args`) started once it reaches tick 100; returns the run
/// directory's summary and the run (the test checks that nothing is left
/// once the rogue is gone too). Before the rogue starts, checks that the
/// fleet's files are the owner's only. The hang watchdog, lockstep's only
/// wall-clock path, gets 30 s: a flood on a machine busy with the other
/// tests' fleets can stall a process for longer than the default 2 s, and
/// this is about messages, not hangs.
fn run_with_rogue(tag: &str, extra: &[&str], rogue_args: &[&str]) -> (Summary, Ran) {
    let launch = Launch::new(tag)
        .args(&["--hang-timeout", "30"])
        .args(extra)
        .no_leftover_check();
    let name = launch.fleet_name().to_string();
    let fleet = name.as_str();
    let launcher = std::thread::spawn(move || launch.run());
    assert!(
        wait_for_tick(fleet, 100, Duration::from_secs(60)),
        "the fleet never got going"
    );
    // The fleet's shared-memory and socket files are the owner's only.
    let files = fleet_bus::ipc::Fleet::new(fleet).unwrap().leftover_files();
    assert!(!files.is_empty());
    for f in &files {
        use std::os::unix::fs::PermissionsExt;
        if let Ok(m) = std::fs::metadata(f) {
            assert_eq!(
                m.permissions().mode() & 0o077,
                0,
                "{} is open to others",
                f.display()
            );
        }
    }
    let rogue = std::process::Command::new(ROGUE)
        .args(["--fleet", fleet, "--vehicles", "5", "--seconds", "120"])
        .args(rogue_args)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let f = launcher.join().unwrap();
    let rogue_out = rogue.wait_with_output().unwrap();
    assert!(f.status.success(), "{}", f.stderr);
    println!("{}", String::from_utf8_lossy(&rogue_out.stdout).trim());
    let s = f.summary();
    println!(
        "rejected: total {}, by service {:?}",
        s.messages.rejected, s.messages.rejected_by_service
    );
    assert!(
        s.faults.is_empty(),
        "faults under the rogue: {:?}",
        s.faults
    );
    (s, f)
}

/// The control law never saw the rogue's messages: the run's vehicles are
/// the reference run's (`extra`: the same scenario options).
fn assert_is_the_reference_run(run: &Ran, extra: &[&str]) {
    let r = Launch::new("reference")
        .no_fleet_arg()
        .mode("reference")
        .args(extra)
        .deadline(Duration::from_secs(60))
        .run();
    assert!(r.status.success());
    assert!(
        std::fs::read(run.file("vehicles.csv")).unwrap()
            == std::fs::read(r.file("vehicles.csv")).unwrap()
    );
}

#[test]
fn a_rogue_publisher_is_rejected_counted_and_changes_nothing() {
    let (s, run) = run_with_rogue("rogue", &[], &["--rate", "2000"]);
    let rej = &s.messages.rejected_by_service;
    for service in ["truth", "report", "setpoint", "command", "status"] {
        assert!(
            rej.get(service).copied().unwrap_or(0) > 0,
            "nothing rejected on {service}: {rej:?}"
        );
    }
    assert!(s.messages.rejected > 1000);
    let t = &s.tracking;
    assert!(t.rms_distance_rel.unwrap() <= 0.025);
    assert!(t.p95_distance_rel.unwrap() <= 0.04);
    assert_is_the_reference_run(&run, &[]);
    assert_nothing_left(&run.fleet);
}

/// A peer whose messages carry another layout fingerprint (a build for
/// another architecture, byte order or version) is refused by every
/// receiver before its values are even looked at: counted, named in the
/// reasons, and the run is the reference run.
#[test]
fn a_peer_with_another_message_layout_is_refused_and_counted() {
    let short = ["--duration", "20"];
    let (s, run) = run_with_rogue("foreign", &short, &["--rate", "500", "--foreign-layout"]);
    // Each receiver counted them on each service it reads, and says why.
    let ipc = s.ipc.as_ref().expect("summary.json has the IPC figures");
    for (process, services) in [
        ("world", &["command", "report", "status"][..]),
        ("coordinator", &["report", "truth"][..]),
        ("vehicle-1", &["truth", "setpoint"][..]),
    ] {
        let reasons = ipc
            .processes
            .get(process)
            .map(|p| format!("{:?}", p.reject_reasons))
            .unwrap_or_default();
        for service in services {
            assert!(
                reasons.contains(&format!("{service}: ")) && reasons.contains("layout fingerprint"),
                "{process} does not name the layout on {service}: {reasons}"
            );
        }
    }
    assert!(s.messages.rejected > 100);
    assert_is_the_reference_run(&run, &short);
    assert_nothing_left(&run.fleet);
}

#[test]
fn a_fault_run_in_lockstep_is_reproducible() {
    let extra = [
        "--kill",
        "2@20",
        "--restart",
        "2@28",
        "--kill",
        "coordinator@35",
        "--restart",
        "coordinator@38",
    ];
    let (_, a) = run("reproA", &extra);
    let (_, b) = run("reproB", &extra);
    let va = std::fs::read(a.file("vehicles.csv")).unwrap();
    assert!(
        va == std::fs::read(b.file("vehicles.csv")).unwrap(),
        "two runs of the same faults differ"
    );
}

/// A vehicle killed by hand (`kill -9`, not through the launcher) is a
/// fault like any other: the fleet goes on with four and completes, a
/// square again by the end. The kill comes at 15 s and the run ends at
/// 60 s: on a host whose cores are busy with other work the realtime
/// square was still 7.5 % off its radius at 40 s.
#[test]
fn a_vehicle_killed_by_hand_is_survived() {
    // A wall-clock run whose timing is checked: one such fleet at a time.
    let _turn = fleet_tests::harness::wall_clock_turn();
    let launch = Launch::new("byhand")
        .mode("realtime")
        .args(&["--speed", "4", "--duration", "60"])
        .deadline(Duration::from_secs(120));
    let fleet = launch.fleet_name().to_string();
    let launcher = std::thread::spawn(move || launch.run());
    assert!(
        wait_for_tick(&fleet, 1500, Duration::from_secs(60)),
        "the fleet never got going"
    );
    let victim = fleet_pids(&fleet)
        .into_iter()
        .find(|&p| {
            let cmd = std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default();
            let a: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
            a.first().is_some_and(|exe| exe.ends_with(b"/vehicle"))
                && a.windows(2).any(|w| w[0] == b"--id" && w[1] == b"2")
        })
        .expect("vehicle 2's process");
    // SAFETY: SIGKILL to a process of this test's fleet.
    unsafe {
        libc::kill(victim, libc::SIGKILL);
    }
    let f = launcher.join().unwrap();
    let story = formation_story(&f.out);
    assert!(f.status.success(), "{}\n{story}", f.stderr);
    let s = f.summary();
    assert_eq!(s.vehicles.final_active, 4, "{story}");
    let last = read_formation(&f.out).pop().unwrap();
    assert_eq!(last.active, 4);
    assert!(last.radius_error < 0.02, "{last:?}");
    assert_nothing_left(&fleet);
}
