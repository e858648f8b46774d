//! Signals never end a fleet process by accident: a process stopped
//! (SIGSTOP) and continued (SIGCONT) mid-run has its waits interrupted,
//! and must take that for a wake-up and go on. Only SIGINT and SIGTERM
//! stop the fleet.

use fleet_tests::harness::{args, assert_nothing_left, fleet_exe, fleet_name, fleet_pids};
use fleet_tests::harness::{start_until_tick, summary};
use fleet_tests::scratch::Scratch;
use std::process::{Child, ExitStatus};
use std::time::Duration;

/// The pid of the fleet's process whose executable is `bin` (and, for a
/// vehicle, whose `--id` is `id`).
fn pid_of(fleet: &str, bin: &str, id: Option<usize>) -> i32 {
    let found: Vec<i32> = fleet_pids(fleet)
        .into_iter()
        .filter(|pid| {
            let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
                return false;
            };
            let a: Vec<String> = cmd
                .split(|b| *b == 0)
                .map(|s| String::from_utf8_lossy(s).into_owned())
                .collect();
            let is_bin = a.first().is_some_and(|e| e.ends_with(&format!("/{bin}")));
            let id_ok = id.is_none_or(|i| {
                a.windows(2)
                    .any(|w| w[0] == "--id" && w[1] == i.to_string())
            });
            is_bin && id_ok
        })
        .collect();
    assert_eq!(found.len(), 1, "{bin} {id:?} of {fleet}: {found:?}");
    found[0]
}

/// Waits for the launcher's exit, failing the test past `deadline`.
fn wait_exit(child: Child, deadline: Duration) -> ExitStatus {
    let mut child = child;
    let pid = child.id() as i32;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait());
    });
    match rx.recv_timeout(deadline) {
        Ok(st) => st.expect("wait for the launcher"),
        Err(_) => {
            // SAFETY: signalling a child we started.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
            panic!("watchdog: the launcher did not finish within {deadline:?}");
        }
    }
}

/// A realtime `paper-fig5a` run of 12 s in which process `bin` (`id` for
/// a vehicle) is stopped at tick 300 for `stall` of wall time, then
/// continued: the run completes with all five vehicles.
fn stall_and_go_on(tag: &str, bin: &str, id: Option<usize>, stall: Duration) {
    let dir = Scratch::new(tag);
    let fleet = fleet_name(tag);
    let out = dir.join("run");
    let a = args(&[
        "--scenario",
        "paper-fig5a",
        "--mode",
        "realtime",
        "--duration",
        "12",
        "--quiet",
        "--fleet",
        &fleet,
        "--out",
        out.to_str().unwrap(),
    ]);
    let child = start_until_tick(fleet_exe(), &a, &fleet, 300, Duration::from_secs(60));
    let pid = pid_of(&fleet, bin, id);
    // SAFETY: signalling a process of the fleet this test started.
    unsafe {
        libc::kill(pid, libc::SIGSTOP);
    }
    // The stall itself: how long the process stays stopped.
    std::thread::sleep(stall); // sync-ok: the length of the stop is the stimulus
    unsafe {
        libc::kill(pid, libc::SIGCONT);
    }
    let st = wait_exit(child, Duration::from_secs(120));
    assert!(
        st.success(),
        "{bin} stopped for {stall:?}: the launcher exited {st}"
    );
    let s = summary(&out);
    assert_eq!(s.status, "completed", "{s:?}");
    assert_eq!(s.vehicles.final_active, 5, "{:?}", s.vehicles);
    assert_eq!(s.ticks, 1200);
    let log = std::fs::read_to_string(out.join(format!(
        "{}.log",
        id.map_or(bin.to_string(), |i| format!("vehicle-{i}"))
    )))
    .unwrap();
    assert!(!log.contains("InterruptSignal"), "{log}");
    assert_nothing_left(&fleet);
}

#[test]
fn a_coordinator_stopped_and_continued_goes_on() {
    stall_and_go_on("sigcoord", "coordinator", None, Duration::from_secs(1));
}

#[test]
fn a_vehicle_stopped_and_continued_goes_on() {
    stall_and_go_on("sigveh", "vehicle", Some(2), Duration::from_millis(500));
}
