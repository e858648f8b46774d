//! The fleet over iceoryx2, run through the real launcher and the real
//! binaries (built by `cargo test --workspace`): lockstep equals the
//! reference loop byte for byte (so lockstep meets the reference's
//! accuracy bounds), two fleets side by side, and bad input that leaves
//! nothing behind. Realtime runs are in `realtime.rs`.

use fleet_tests::harness::{args, assert_nothing_left, fleet_name, Launch, Ran};
use fleet_tests::scratch::Scratch;
use std::time::Duration;

/// Runs `launch`, which must succeed.
fn run_ok(launch: Launch) -> Ran {
    let f = launch.run();
    assert!(
        f.status.success(),
        "launcher failed: {}\n{}",
        f.status,
        f.stderr
    );
    f
}

fn lockstep_equals_reference(scenario: &str) {
    let ipc = run_ok(
        Launch::new(&format!("eq{}", &scenario[scenario.len() - 2..]))
            .scenario(scenario)
            .mode("lockstep"),
    );
    assert!(ipc.stdout.contains("Results:"), "{}", ipc.stdout);
    let reference = run_ok(
        Launch::new(scenario)
            .no_fleet_arg()
            .scenario(scenario)
            .mode("reference")
            .deadline(Duration::from_secs(120)),
    );
    let a = std::fs::read(ipc.file("vehicles.csv")).unwrap();
    let b = std::fs::read(reference.file("vehicles.csv")).unwrap();
    assert!(
        a.len() > 1_000_000,
        "vehicles.csv is only {} bytes",
        a.len()
    );
    assert!(
        a == b,
        "{scenario}: lockstep vehicles.csv differs from the reference run"
    );
    let s = ipc.summary();
    assert_eq!(s.mode, "lockstep");
    assert_eq!(s.messages.rejected, 0);
    // 6000 ticks: every vehicle sent a report and a command per tick.
    let services = &s
        .ipc
        .as_ref()
        .expect("summary.json has the IPC figures")
        .services;
    assert!(
        services.get("report").map_or(0, |v| v.sent) >= 5 * 6000,
        "{services:?}"
    );
    assert!(
        services.get("command").map_or(0, |v| v.received) >= 5 * 6000,
        "{services:?}"
    );
    println!(
        "{scenario}: lockstep over IPC {:.0} ticks/s, identical vehicles.csv ({} bytes); RMS {:.4} r_P",
        s.ticks_per_s.unwrap_or(f64::NAN),
        a.len(),
        s.tracking.rms_distance_rel.unwrap()
    );
    assert_nothing_left(&ipc.fleet);
}

#[test]
fn lockstep_equals_reference_paper_fig5a() {
    lockstep_equals_reference("paper-fig5a");
}

#[test]
fn lockstep_equals_reference_paper_fig5b() {
    lockstep_equals_reference("paper-fig5b");
}

/// Two fleets with different names at the same time: both complete, and
/// each writes exactly the reference run's vehicles.csv (nothing mixed).
#[test]
fn two_fleets_side_by_side() {
    let handles: Vec<_> = ["sideA", "sideB"]
        .into_iter()
        .map(|tag| {
            let launch = Launch::new(tag)
                .args(&["--duration", "14"])
                .deadline(Duration::from_secs(200));
            std::thread::spawn(move || launch.run())
        })
        .collect();
    let mut runs: Vec<Ran> = Vec::new();
    for h in handles {
        let f = h.join().unwrap();
        assert!(f.status.success(), "{}", f.stderr);
        runs.push(f);
    }
    let reference = run_ok(
        Launch::new("two")
            .no_fleet_arg()
            .args(&["--duration", "14"])
            .mode("reference")
            .deadline(Duration::from_secs(60)),
    );
    let r = std::fs::read(reference.file("vehicles.csv")).unwrap();
    for f in &runs {
        assert!(
            std::fs::read(f.file("vehicles.csv")).unwrap() == r,
            "{} differs from the reference",
            f.out.display()
        );
    }
    for f in &runs {
        assert_nothing_left(&f.fleet);
    }
}

/// A bad option or scenario: one clear line naming what is wrong, a
/// non-zero exit, and no process or shared-memory resource left.
#[test]
fn bad_input_gets_one_clear_line_and_leaves_nothing() {
    let dir = Scratch::new("bad");
    let bad_toml = dir.join("bad.toml");
    std::fs::write(&bad_toml, "vehicles = 5\n[formation]\nradiuss = 100.0\n").unwrap();
    let bad_asc = dir.join("bad.asc");
    std::fs::write(
        &bad_asc,
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2\n3 4\n",
    )
    .unwrap();
    let fleet = fleet_name("bad");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (args(&["--vehicles", "2"]), "vehicles"),
        (
            args(&["--scenario", "no-such-scenario"]),
            "no-such-scenario",
        ),
        (args(&["--scenario", bad_toml.to_str().unwrap()]), "radiuss"),
        (args(&["--terrain", bad_asc.to_str().unwrap()]), "cellsize"),
        (
            args(&["--terrain", "/nonexistent/grid.asc"]),
            "/nonexistent/grid.asc",
        ),
        (args(&["--kill", "9@3"]), "vehicle 9"),
        (args(&["--kill", "2"]), "P@T"),
        (args(&["--start", "1e9,0"]), "start.centre"),
        // Huge numbers are named in scientific notation, not in 300 digits.
        (args(&["--start", "1e308,0"]), "(1.000e308,"),
        (args(&["--duration", "1e300"]), "1.000e302 ticks"),
        (args(&["--strategy", "zigzag"]), "zigzag"),
        (args(&["--mode", "warp"]), "warp"),
        (args(&["--duration", "-1"]), "duration"),
        (
            args(&["--row-period", "0.005"]),
            "not a whole number of ticks",
        ),
        (args(&["--row-period", "-1"]), "output.row_period"),
        (
            args(&["--row-period", "1", "--every-tick"]),
            "cannot be used with",
        ),
        (args(&["--set", "output.rows=3"]), "rows"),
        (args(&["--fleet", "no spaces allowed"]), "fleet name"),
        (args(&["--frobnicate"]), "--frobnicate"),
        // Across hosts.
        (args(&["--hosts", "split"]), "realtime"),
        (
            args(&["--mode", "realtime", "--hosts", "world/coordinator"]),
            "not placed: vehicle-0",
        ),
        (
            args(&[
                "--mode",
                "realtime",
                "--hosts",
                "world+coordinator/1/1/each",
            ]),
            "placed twice",
        ),
        (
            args(&["--mode", "realtime", "--hosts", "split", "--net", "wifi"]),
            "--net wifi",
        ),
        (
            args(&[
                "--mode",
                "realtime",
                "--hosts",
                "split",
                "--link",
                "carrier-pigeon",
            ]),
            "--link carrier-pigeon",
        ),
        (
            args(&["--mode", "realtime", "--hosts", "split", "--cut", "world@3"]),
            "hub",
        ),
        (
            args(&["--mode", "realtime", "--cut", "2@3"]),
            "need --hosts",
        ),
        (
            args(&["--mode", "realtime", "--hosts", "split", "--record"]),
            "--record with --hosts",
        ),
    ];
    for (a, key) in cases {
        // The case's own options, then `--fleet` (unless the case names
        // one) and `--out`; no `--quiet`.
        let names_a_fleet = a.contains(&"--fleet".to_string());
        let mut launch = Launch::new("bad")
            .fleet(&fleet)
            .loud()
            .args_owned(a)
            .out(&dir.join("run"))
            .deadline(Duration::from_secs(60));
        if names_a_fleet {
            launch = launch.no_fleet_arg();
        }
        let a = launch.command_line();
        let f = launch.run();
        assert!(!f.status.success(), "{a:?} succeeded");
        let lines: Vec<&str> = f.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(
            lines.iter().any(|l| l.contains(key)),
            "{a:?}: stderr does not name `{key}`:\n{}",
            f.stderr
        );
        if !key.starts_with("--") {
            assert_eq!(
                lines.len(),
                1,
                "{a:?}: expected one line, got:\n{}",
                f.stderr
            );
        }
        assert_nothing_left(&fleet);
    }
}

/// Ctrl-C (SIGINT to the launcher) stops the whole fleet in order: exit
/// status 130, no process and no shared-memory resource left.
#[test]
fn interrupt_stops_the_fleet_cleanly() {
    use fleet_tests::harness::{fleet_pids, interrupt};
    let (launcher, run) = Launch::new("sigint")
        .mode("realtime")
        .args(&["--duration", "60"])
        .deadline(Duration::from_secs(60))
        .start_until_tick(100);
    let fleet = &run.fleet;
    let status = interrupt(launcher, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130), "{status}");
    assert!(
        fleet_pids(fleet).is_empty(),
        "processes left: {:?}",
        fleet_pids(fleet)
    );
    assert_nothing_left(fleet);
}

/// A run directory that is not empty and a fleet name in use are bad
/// input like any other: exit status 2 and one line naming the option,
/// the other run's files untouched, and nothing made for the refused run
/// (no directory, no process, no shared memory of its own).
#[test]
fn a_used_out_directory_or_fleet_name_is_refused_with_status_2() {
    use fleet_tests::harness::interrupt;
    let dir = Scratch::new("refuse");
    let used = dir.join("used");
    std::fs::create_dir_all(&used).unwrap();
    std::fs::write(used.join("summary.json"), "another run's").unwrap();
    let fleet = fleet_name("refuse");
    let f = Launch::new("refuse")
        .loud()
        .out(&used)
        .deadline(Duration::from_secs(60))
        .run();
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    let lines: Vec<&str> = f.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{}", f.stderr);
    assert!(lines[0].contains("--out"), "{}", f.stderr);
    assert_eq!(
        std::fs::read_to_string(used.join("summary.json")).unwrap(),
        "another run's"
    );
    assert_nothing_left(&fleet);

    // The same fleet name while a fleet runs under it.
    let (running, _first) = Launch::new("refuse")
        .fleet(&fleet)
        .out(&dir.join("first"))
        .mode("realtime")
        .args(&["--duration", "60"])
        .deadline(Duration::from_secs(60))
        .start_until_tick(10);
    let second = dir.join("second");
    // Nothing left is checked below, once the running fleet is stopped.
    let f = Launch::new("refuse")
        .fleet(&fleet)
        .loud()
        .out(&second)
        .deadline(Duration::from_secs(60))
        .no_leftover_check()
        .run();
    let status = interrupt(running, Duration::from_secs(20));
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    assert!(
        f.stderr.contains("already running") && f.stderr.contains("--fleet"),
        "{}",
        f.stderr
    );
    assert!(
        !second.exists(),
        "the refused run left {}",
        second.display()
    );
    assert_eq!(status.code(), Some(130), "{status}");
    assert_nothing_left(&fleet);
}
