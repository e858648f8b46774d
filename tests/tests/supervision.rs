//! The launcher as a supervisor: a process that stops answering without
//! dying is declared hung and killed (`--hang-timeout`), a process that
//! dies is restarted as `--restart-policy` allows, and a failure says what
//! the process said last, even when its log cannot be written.

use fleet_tests::harness::{
    assert_nothing_left, fleet_exe, fleet_pids, gone_within, pid_of, signal, wait_exit, Launch, Ran,
};
use fleet_tests::scratch::Scratch;
use std::path::Path;
use std::time::{Duration, Instant};

/// A `paper-fig5a` run named `tag`, quiet, with `extra`.
fn fig5a(tag: &str, extra: &[&str]) -> Launch {
    Launch::new(tag).scenario("paper-fig5a").args(extra)
}

/// Lockstep, one vehicle stopped for good, `--restart-policy never`:
/// declared hung within `--hang-timeout` + 1 s; the run completes with
/// four vehicles keeping formation on the isocline, the fault recorded as
/// `hung`.
#[test]
fn lockstep_a_vehicle_stopped_for_good_is_declared_hung_and_the_fleet_goes_on() {
    // `never`: the hung vehicle stays out (the default restarts it).
    let (child, run) = fig5a("hung", &["--duration", "100", "--restart-policy", "never"])
        .deadline(Duration::from_secs(120))
        .start_until_tick(2000);
    let fleet = &run.fleet;
    let pid = pid_of(fleet, "vehicle", Some(2));
    signal(pid, libc::SIGSTOP);
    let timeout = Duration::from_secs(2); // the default --hang-timeout
    let gone = gone_within(pid, timeout + Duration::from_secs(1));
    assert!(
        gone.is_some(),
        "the stopped vehicle is still there {:?} after its stop",
        timeout + Duration::from_secs(1)
    );
    println!("a stopped vehicle declared hung and gone after {gone:?}");
    let st = wait_exit(child, Duration::from_secs(120));
    assert!(st.success(), "{st}");
    let s = run.summary();
    assert_eq!(s.status, "completed");
    assert_eq!(s.vehicles.final_active, 4, "{:?}", s.vehicles);
    assert_eq!(s.final_phase.as_deref(), Some("keeping"));
    let hung: Vec<_> = s.faults.iter().filter(|f| f.kind == "hung").collect();
    assert_eq!(hung.len(), 1, "{:?}", s.faults);
    assert_eq!(hung[0].target, "vehicle-2");
    assert!(hung[0].at_s >= 20.0, "{:?}", hung[0]);
    assert!(hung[0].reformed_s.is_some(), "{:?}", hung[0]);
    assert!(fleet_pids(fleet).is_empty());
    assert_nothing_left(fleet);
}

/// A fleet (`extra`, `--restart-policy on-failure`) started until tick
/// 2000, then its coordinator SIGKILLed from outside: the run (its fleet
/// name and run directory), the launcher and the killed pid.
fn coordinator_killed_at_tick_2000(tag: &str, extra: &[&str]) -> (Ran, std::process::Child, i32) {
    let mut a = extra.to_vec();
    a.extend(["--restart-policy", "on-failure"]);
    let (child, run) = fig5a(tag, &a)
        .deadline(Duration::from_secs(90))
        .start_until_tick(2000);
    let old = pid_of(&run.fleet, "coordinator", None);
    signal(old, libc::SIGKILL);
    (run, child, old)
}

/// `--restart-policy on-failure`: the coordinator SIGKILLed from outside
/// at 20 s is back within 2 s, and the fleet tracks again.
#[test]
fn on_failure_a_killed_coordinator_is_back_within_2_s_and_tracking_resumes() {
    // A wall-clock run whose timing is checked: one such fleet at a time.
    let _turn = fleet_tests::harness::wall_clock_turn();
    let (run, child, old) =
        coordinator_killed_at_tick_2000("policy", &["--mode", "realtime", "--duration", "30"]);
    let killed = Instant::now();
    let f = fleet_bus::ipc::Fleet::new(&run.fleet).unwrap();
    let mut back = None;
    while killed.elapsed() < Duration::from_secs(2) {
        let nodes = f.nodes();
        let alive = nodes
            .iter()
            .any(|n| n.alive && n.name == "coordinator" && n.pid.is_some_and(|p| p as i32 != old));
        if alive {
            back = Some(killed.elapsed());
            break;
        }
        std::thread::sleep(Duration::from_millis(10)); // sync-ok: polling the node list, bounded by 2 s
    }
    assert!(back.is_some(), "no new coordinator within 2 s");
    println!("the killed coordinator was back after {back:?}");
    let st = wait_exit(child, Duration::from_secs(90));
    assert!(st.success(), "{st}");
    let s = run.summary();
    assert_eq!(s.status, "completed");
    let kinds: Vec<(&str, &str)> = s
        .faults
        .iter()
        .map(|f| (f.target.as_str(), f.kind.as_str()))
        .collect();
    assert_eq!(
        kinds,
        [("coordinator", "died"), ("coordinator", "restart")],
        "{:?}",
        s.faults
    );
    let restart = &s.faults[1];
    assert!(
        restart.reformed_s.is_some(),
        "tracking did not resume: {restart:?}"
    );
    assert_eq!(s.final_phase.as_deref(), Some("keeping"));
    assert_nothing_left(&run.fleet);
}

/// The ticks in the lines of `log` that contain `what` (`tick=N`).
fn ticks_logged(log: &str, what: &str) -> Vec<u64> {
    log.lines()
        .filter(|l| l.contains(what))
        .filter_map(|l| l.split("tick=").nth(1))
        .filter_map(|t| t.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok())
        .collect()
}

/// Lockstep, `on-failure`: the coordinator SIGKILLed from outside is
/// restarted by the policy at a wall-clock moment, and its first frames
/// tell the vehicles (holding station meanwhile) that it is back, within
/// a few ticks of its first decision. Looking for its node instead, every
/// 100 ms of wall time, left them holding station 1 177-2 124 ticks more.
#[test]
fn on_failure_in_lockstep_the_vehicles_follow_a_restarted_coordinator_at_once() {
    let (run, child, _) = coordinator_killed_at_tick_2000("policylock", &["--duration", "600"]);
    let st = wait_exit(child, Duration::from_secs(180));
    assert!(st.success(), "{st}");
    let coord = std::fs::read_to_string(run.file("coordinator.log")).unwrap();
    let rebuilt = ticks_logged(&coord, "state rebuilt from reports");
    assert_eq!(rebuilt.len(), 1, "{coord}");
    for i in 0..5 {
        let log = std::fs::read_to_string(run.file(&format!("vehicle-{i}.log"))).unwrap();
        let back = ticks_logged(&log, "the coordinator is back");
        assert_eq!(back.len(), 1, "vehicle {i}:\n{log}");
        let late = back[0] - rebuilt[0].min(back[0]);
        println!("vehicle {i}: following the coordinator {late} ticks after its first decision");
        assert!(late <= 100, "vehicle {i}: {late} ticks\n{log}");
    }
    assert_eq!(run.summary().status, "completed");
    assert_nothing_left(&run.fleet);
}

/// A folder of the fleet's binaries in which `vehicle --id 2` fails at
/// once each time it starts (the others are the real ones).
fn bins_with_a_crashing_vehicle(dir: &Path) -> std::path::PathBuf {
    let real = Path::new(fleet_exe()).parent().unwrap().to_path_buf();
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    for b in ["world", "coordinator"] {
        std::os::unix::fs::symlink(real.join(b), bins.join(b)).unwrap();
    }
    let script = format!(
        "#!/bin/sh\ncase \" $* \" in *\" --id 2 \"*) echo \"vehicle: cannot open the sonar driver\" >&2; exit 3;; esac\nexec {} \"$@\"\n",
        real.join("vehicle").display()
    );
    let v = bins.join("vehicle");
    std::fs::write(&v, script).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&v, std::fs::Permissions::from_mode(0o755)).unwrap();
    bins
}

/// A vehicle that crashes at once each time it starts is restarted MAX
/// times, then given up: the run fails with one line that says so and
/// what the vehicle said.
#[test]
fn a_vehicle_crashing_at_every_start_is_given_up_after_max_restarts() {
    let tag = "giveup";
    let dir = Scratch::new(tag);
    let bins = bins_with_a_crashing_vehicle(dir.path());
    let f = fig5a(
        tag,
        &[
            "--mode",
            "realtime",
            "--duration",
            "20",
            "--restart-policy",
            "on-failure:3/60",
        ],
    )
    .env("FLEET_BIN_DIR", bins.to_str().unwrap())
    .deadline(Duration::from_secs(60))
    .run();
    assert_eq!(f.status.code(), Some(1), "{}", f.stderr);
    let line = f
        .stderr
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("no error line: {}", f.stderr));
    for part in [
        "vehicle-2 failed (exit status: 3) after 3 restarts",
        "restart limit (on-failure:3/60) is reached: giving up",
        "vehicle: cannot open the sonar driver",
    ] {
        assert!(line.contains(part), "`{part}` missing from: {line}");
    }
    let log = std::fs::read_to_string(f.file("vehicle-2.log")).unwrap();
    assert_eq!(
        log.matches("cannot open the sonar driver").count(),
        4,
        "one start and three restarts: {log}"
    );
    assert!(
        f.wall < Duration::from_secs(20),
        "gave up only after {:?}",
        f.wall
    );
    assert!(fleet_pids(&f.fleet).is_empty());
    assert_nothing_left(&f.fleet);
}

/// A full disk under `--out` (a 1 MB tmpfs): the run exits non-zero with a
/// line naming the file that could not be written and "no space", and
/// leaves no process and no shared-memory file. Needs root to mount the
/// tmpfs; otherwise the test says SKIPPED and why.
#[test]
fn a_full_disk_names_the_file_and_leaves_nothing_behind() {
    let tag = "diskfull";
    let dir = Scratch::new(tag);
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        println!("SKIPPED: mounting a small tmpfs needs root");
        return;
    }
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mnt)
        .status();
    if !mounted.as_ref().is_ok_and(|s| s.success()) {
        println!(
            "SKIPPED: cannot mount a tmpfs at {} ({mounted:?})",
            mnt.display()
        );
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(&mnt);
    let out = mnt.join("run");
    let f = fig5a(tag, &[])
        .out(&out)
        .deadline(Duration::from_secs(120))
        .run();
    let fleet = &f.fleet;
    assert_eq!(f.status.code(), Some(1), "{}", f.stderr);
    let line = f
        .stderr
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("no error line: {}", f.stderr));
    println!("{line}");
    assert!(
        line.to_lowercase().contains("no space"),
        "no `no space` in: {line}"
    );
    assert!(
        line.contains(&format!("{}/", out.display()))
            && [".csv", ".log", ".json", ".toml"]
                .iter()
                .any(|e| line.contains(e)),
        "the file is not named in: {line}"
    );
    // Every JSON file there is whole (written under another name and
    // renamed), and no part of one is left.
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".part"), "left behind: {name}");
        if name.ends_with(".json") {
            let text = std::fs::read_to_string(e.path()).unwrap();
            assert!(
                serde_json::from_str::<serde_json::Value>(&text).is_ok(),
                "{name} is not whole: {text:?}"
            );
        }
    }
    assert!(fleet_pids(fleet).is_empty());
    assert_nothing_left(fleet);
}

/// Lockstep, a vehicle killed from outside: the launcher notices within
/// its 100 ms poll, which in lockstep is many ticks later; the `died` fault
/// is dated by the world's own record of the death (`vehicles.csv`), so the
/// fleet's detection follows it closely and the re-forming is measured.
#[test]
fn lockstep_a_vehicle_killed_from_outside_is_dated_by_the_world() {
    let (child, run) = fig5a("died-at", &["--mode", "lockstep", "--duration", "90"])
        .deadline(Duration::from_secs(120))
        .start_until_tick(1500);
    signal(pid_of(&run.fleet, "vehicle", Some(2)), libc::SIGKILL);
    let st = wait_exit(child, Duration::from_secs(120));
    assert!(st.success(), "{st}");
    let s = run.summary();
    let died = s
        .faults
        .iter()
        .find(|f| f.target == "vehicle-2" && f.kind == "died")
        .unwrap_or_else(|| panic!("no died fault: {:?}", s.faults));
    // The world's last tick with the vehicle alive, then dead.
    let rows = fleet_common::rundir::RunDir::new(&run.out)
        .read_vehicles()
        .unwrap();
    let first_dead = rows
        .iter()
        .find(|r| r.row.id == 2 && !r.row.alive)
        .map(|r| r.t)
        .expect("vehicle 2 dead in vehicles.csv");
    println!("died at {} s (world: {first_dead} s): {died:?}", died.at_s);
    assert_eq!(died.at_s, first_dead);
    let detected = died.detected_s.expect("detected");
    assert!(
        (0.0..=1.0).contains(&(detected - died.at_s)),
        "detected {detected} s for a death at {} s",
        died.at_s
    );
    assert!(died.reformed_s.is_some(), "{died:?}");
    assert_nothing_left(&run.fleet);
}

/// A realtime fleet (×2) whose coordinator is stopped (SIGSTOP) for 4 s at
/// 20 s and then continued, with `extra`: the launcher's exit and the run.
fn coordinator_stopped_for_4_s(tag: &str, extra: &[&str]) -> (std::process::ExitStatus, Ran) {
    let _turn = fleet_tests::harness::wall_clock_turn();
    let mut a = vec!["--mode", "realtime", "--speed", "2"];
    a.extend_from_slice(extra);
    let (child, run) = fig5a(tag, &a)
        .deadline(Duration::from_secs(90))
        .start_until_tick(2000);
    let pid = pid_of(&run.fleet, "coordinator", None);
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(4)); // sync-ok: the length of the stop is the stimulus
    signal(pid, libc::SIGCONT);
    let st = wait_exit(child, Duration::from_secs(90));
    assert_nothing_left(&run.fleet);
    (st, run)
}

/// The kinds of `target`'s faults in the summary, in order.
fn fault_kinds<'a>(s: &'a fleet_common::rundir::Summary, target: &str) -> Vec<&'a str> {
    s.faults
        .iter()
        .filter(|f| f.target == target)
        .map(|f| f.kind.as_str())
        .collect()
}

/// By default a coordinator the watchdog kills for hanging (stopped 4 s,
/// past the 2 s `--hang-timeout`) is restarted: the stall costs a few
/// seconds, not the mission. The run completes and covers the loop.
#[test]
fn by_default_a_coordinator_stopped_for_4_s_is_restarted_and_the_loop_closed() {
    let (st, run) = coordinator_stopped_for_4_s("stallon", &[]);
    let s = run.summary();
    assert!(st.success(), "{st}: {} {:?}", s.status, s.reason);
    assert_eq!(s.status, "completed", "{:?}", s.reason);
    assert_eq!(
        fault_kinds(&s, "coordinator"),
        ["hung", "restart"],
        "{:?}",
        s.faults
    );
    let cov = s.tracking.coverage.unwrap_or(0.0);
    let frac = s.tracking_fraction.unwrap_or(0.0);
    println!("stalled coordinator restarted: coverage {cov:.3}, tracking {frac:.3} of the time after contact");
    assert!(cov >= 0.9, "coverage {cov}");
    assert!(
        frac < 1.0,
        "the stall is not in the tracking fraction: {frac}"
    );
}

/// The same stall under `--restart-policy never`: the hung coordinator is
/// not replaced and the vehicles hold station to the end, so the run is
/// `degraded` (exit 4), its reason saying since when and why.
#[test]
fn never_a_coordinator_stopped_for_4_s_leaves_the_run_degraded() {
    let (st, run) = coordinator_stopped_for_4_s(
        "stalloff",
        &["--restart-policy", "never", "--duration", "30"],
    );
    let s = run.summary();
    assert_eq!(s.status, "degraded", "{:?}", s.reason);
    assert_eq!(st.code(), Some(4), "{st}");
    let why = s.reason.clone().unwrap_or_default();
    assert!(
        why.contains("without its coordinator from t = ") && why.contains("hung"),
        "{why}"
    );
    assert_eq!(fault_kinds(&s, "coordinator"), ["hung"], "{:?}", s.faults);
    let frac = s.tracking_fraction.expect("contact was made");
    assert!(frac < 0.8, "tracking fraction {frac}");
    println!("degraded: {why}");
}

/// Lockstep, `--kill coordinator@20`: by default the kill is a fault the
/// run must survive without its coordinator, so it ends `degraded` (exit
/// 4) with the reason naming the kill; with `--restart-policy on-failure`
/// the killed coordinator is restarted at once, within the kill's hold,
/// and the run closes the loop and completes, deterministically; a
/// `--restart coordinator@20` at the kill's own tick does the same.
#[test]
fn a_killed_coordinator_degrades_the_run_unless_the_policy_restarts_it() {
    let lost = fig5a("killcoord", &["--kill", "coordinator@20"]).run();
    let s = lost.summary();
    assert_eq!(lost.status.code(), Some(4), "{}", lost.stderr);
    assert_eq!(s.status, "degraded");
    let why = s.reason.clone().unwrap_or_default();
    assert!(
        why.contains("from t = 20.00 s (--kill)") && why.contains("on-failure"),
        "{why}"
    );
    assert!(
        lost.stderr
            .contains("degraded: the fleet was without its coordinator"),
        "{}",
        lost.stderr
    );
    let restarted = |tag: &str| {
        fig5a(
            tag,
            &["--kill", "coordinator@20", "--restart-policy", "on-failure"],
        )
        .run()
    };
    let kept = restarted("killcoordpol");
    let k = kept.summary();
    assert!(kept.status.success(), "{}", kept.stderr);
    assert_eq!(k.status, "completed", "{:?}", k.reason);
    assert_eq!(
        fault_kinds(&k, "coordinator"),
        ["kill", "restart"],
        "{:?}",
        k.faults
    );
    assert!(k.faults.iter().all(|f| f.at_s == 20.0), "{:?}", k.faults);
    let cov = k.tracking.coverage.unwrap_or(0.0);
    assert!(cov >= 0.95, "coverage {cov}");
    // Made within the kill's hold, the restart keeps lockstep
    // deterministic: the same run again writes the same bytes.
    let again = restarted("killcoordpol2");
    assert!(again.status.success(), "{}", again.stderr);
    assert!(
        std::fs::read(kept.file("vehicles.csv")).unwrap()
            == std::fs::read(again.file("vehicles.csv")).unwrap(),
        "two lockstep runs with the policy's restart differ"
    );
    // A planned restart at the kill's own tick is held for too (the world
    // holds for every fault of a tick) and does what the policy does.
    let planned = fig5a(
        "killcoordsame",
        &["--kill", "coordinator@20", "--restart", "coordinator@20"],
    )
    .run();
    assert!(planned.status.success(), "{}", planned.stderr);
    assert_eq!(planned.summary().status, "completed");
    assert!(
        std::fs::read(kept.file("vehicles.csv")).unwrap()
            == std::fs::read(planned.file("vehicles.csv")).unwrap(),
        "a --restart at the kill's tick differs from the policy's restart"
    );
    println!(
        "killed coordinator: degraded at tracking {:.3}; restarted by the policy: coverage {cov:.3}",
        s.tracking_fraction.unwrap_or(f64::NAN)
    );
}
