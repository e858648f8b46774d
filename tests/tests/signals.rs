//! Signals never end a fleet process by accident: a process stopped
//! (SIGSTOP) and continued (SIGCONT) mid-run has its waits interrupted,
//! and must take that for a wake-up and go on. Only SIGINT and SIGTERM
//! stop the fleet.

use fleet_tests::harness::{
    assert_nothing_left, pid_of, signal, wait_exit, wall_clock_turn, Launch,
};
use std::time::Duration;

/// Tick at which the stall begins: the fleet is on the isocline by then
/// (first contact at about 13 s).
const STOP_TICK: u64 = 1500;

/// A realtime `paper-fig5a` run of 35 s at ×`speed` in which process
/// `bin` (`id` for a vehicle) is stopped at 15 s, while tracking, for
/// `stall` of wall time, then continued: the run completes with all five
/// vehicles, nothing is declared hung, and from 3 s after the stall on the
/// fleet tracks within 1.5× the realtime bounds. `extra` adds options.
///
/// The stall's end in simulated time is taken as `speed × stall` after
/// its start, which holds only while the world keeps up with the wall
/// clock: a run that checks what happens up to the stall's end (the
/// coordinator's, whose vehicles must hold station) runs at ×1, where a
/// world that falls behind under load still has a margin.
fn stall_and_go_on(
    tag: &str,
    (bin, id): (&str, Option<usize>),
    speed: f64,
    stall: Duration,
    extra: &[&str],
) {
    // A wall-clock run whose tracking is measured.
    let _turn = wall_clock_turn();
    let (child, run) = Launch::new(tag)
        .scenario("paper-fig5a")
        .mode("realtime")
        .args(&["--duration", "35", "--speed", &speed.to_string()])
        .args(extra)
        .deadline(Duration::from_secs(90))
        .start_until_tick(STOP_TICK);
    let (fleet, out) = (&run.fleet, &run.out);
    let pid = pid_of(fleet, bin, id);
    signal(pid, libc::SIGSTOP);
    // The stall itself: how long the process stays stopped.
    std::thread::sleep(stall); // sync-ok: the length of the stop is the stimulus
    signal(pid, libc::SIGCONT);
    let st = wait_exit(child, Duration::from_secs(120));
    assert!(
        st.success(),
        "{bin} stopped for {stall:?}: the launcher exited {st}"
    );
    let s = run.summary();
    assert_eq!(s.status, "completed", "{s:?}");
    assert_eq!(s.vehicles.final_active, 5, "{:?}", s.vehicles);
    assert!(
        s.faults.is_empty(),
        "nothing is declared hung: {:?}",
        s.faults
    );
    assert_eq!(s.ticks, 3500);
    let name = id.map_or(bin.to_string(), |i| format!("vehicle-{i}"));
    let log = std::fs::read_to_string(out.join(format!("{name}.log"))).unwrap();
    assert!(!log.contains("InterruptSignal"), "{log}");
    // The stop began at 15 s or a few ticks later (the status of its tick
    // had to be seen first); the run's clock is the wall clock sped up.
    let stop_from = STOP_TICK as f64 * 0.01;
    let stop_to = stop_from + speed * stall.as_secs_f64();
    let rundir = fleet_common::rundir::RunDir::new(out);
    if bin == "coordinator" && stall >= Duration::from_secs(2) {
        // Without setpoints for over a second the vehicles hold station:
        // none moves by more than 1 % of r_P.
        let mut held: Vec<Option<(f64, f64)>> = vec![None; 5];
        let mut moving = Vec::new();
        let r_p = s.formation_radius;
        rundir
            .for_each_vehicle(|r| {
                if r.t > stop_from + 1.8 && r.t < stop_to - 0.3 {
                    let (x0, y0) = *held[r.row.id].get_or_insert((r.row.x, r.row.y));
                    if (r.row.x - x0).hypot(r.row.y - y0) > 0.01 * r_p {
                        moving.push((r.t, r.row.id));
                    }
                }
            })
            .unwrap();
        assert!(
            moving.is_empty(),
            "vehicles moving while the coordinator was stopped: {:?}",
            &moving[..moving.len().min(5)]
        );
    }
    let r_p = s.formation_radius;
    let after: Vec<f64> = rundir
        .read_formation()
        .unwrap()
        .iter()
        .filter(|r| r.t >= stop_to + 3.0)
        .map(|r| r.distance / r_p)
        .collect();
    assert!(after.len() > 500, "{} ticks after the stall", after.len());
    let rms = (after.iter().map(|d| d * d).sum::<f64>() / after.len() as f64).sqrt();
    println!(
        "{bin} stopped {stall:?}: RMS after the stall {rms:.4} r_P over {} ticks",
        after.len()
    );
    // 1.5× the realtime bound on RMS, which is 1.5× the lockstep 0.025 r_P.
    assert!(rms <= 1.5 * 1.5 * 0.025, "RMS after the stall {rms}");
    assert_nothing_left(fleet);
}

#[test]
fn a_coordinator_stopped_for_4_s_and_continued_goes_on() {
    // Not a hang for a watchdog of 6 s: the fleet waits it out.
    stall_and_go_on(
        "sigcoord",
        ("coordinator", None),
        1.0,
        Duration::from_secs(4),
        &["--hang-timeout", "6"],
    );
}

#[test]
fn a_vehicle_stopped_for_half_a_second_is_not_hung() {
    stall_and_go_on(
        "sigveh",
        ("vehicle", Some(2)),
        2.0,
        Duration::from_millis(500),
        &[],
    );
}

#[test]
fn a_world_stopped_for_1_s_and_continued_goes_on() {
    stall_and_go_on(
        "sigworld",
        ("world", None),
        2.0,
        Duration::from_secs(1),
        &[],
    );
}
