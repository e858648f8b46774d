//! The fleet over iceoryx2, run through the real launcher and the real
//! binaries (built by `cargo test --workspace`): lockstep equals the
//! reference loop byte for byte (so lockstep meets the reference's
//! accuracy bounds), two fleets side by side, and bad input that leaves
//! nothing behind. Realtime runs are in `realtime.rs`.

use fleet_tests::harness::{args, assert_nothing_left, fleet_name, run_launcher, summary};
use fleet_tests::scratch::Scratch;
use std::time::Duration;

fn run_ok(mut a: Vec<String>, deadline: Duration) -> fleet_tests::harness::Finished {
    a.push("--quiet".into());
    let f = run_launcher(fleet_tests::harness::fleet_exe(), &a, deadline);
    assert!(
        f.status.success(),
        "launcher failed: {}\n{}",
        f.status,
        f.stderr
    );
    f
}

fn lockstep_equals_reference(scenario: &str) {
    let dir = Scratch::new(scenario);
    let fleet = fleet_name(&format!("eq{}", &scenario[scenario.len() - 2..]));
    let ipc = dir.join("lockstep");
    let reference = dir.join("reference");
    let f = run_ok(
        args(&[
            "--scenario",
            scenario,
            "--mode",
            "lockstep",
            "--fleet",
            &fleet,
            "--out",
            ipc.to_str().unwrap(),
        ]),
        Duration::from_secs(300),
    );
    assert!(f.stdout.contains("Results:"), "{}", f.stdout);
    run_ok(
        args(&[
            "--scenario",
            scenario,
            "--mode",
            "reference",
            "--out",
            reference.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    let a = std::fs::read(ipc.join("vehicles.csv")).unwrap();
    let b = std::fs::read(reference.join("vehicles.csv")).unwrap();
    assert!(
        a.len() > 1_000_000,
        "vehicles.csv is only {} bytes",
        a.len()
    );
    assert!(
        a == b,
        "{scenario}: lockstep vehicles.csv differs from the reference run"
    );
    let s = summary(&ipc);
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
    assert_nothing_left(&fleet);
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
    let dir = Scratch::new("two");
    let names = [fleet_name("sideA"), fleet_name("sideB")];
    let outs = [dir.join("a"), dir.join("b")];
    let handles: Vec<_> = names
        .iter()
        .zip(outs.iter())
        .map(|(n, o)| {
            let a = args(&[
                "--duration",
                "14",
                "--fleet",
                n,
                "--out",
                o.to_str().unwrap(),
                "--quiet",
            ]);
            std::thread::spawn(move || {
                run_launcher(
                    fleet_tests::harness::fleet_exe(),
                    &a,
                    Duration::from_secs(200),
                )
            })
        })
        .collect();
    for h in handles {
        let f = h.join().unwrap();
        assert!(f.status.success(), "{}", f.stderr);
    }
    let reference = dir.join("ref");
    run_ok(
        args(&[
            "--duration",
            "14",
            "--mode",
            "reference",
            "--out",
            reference.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    let r = std::fs::read(reference.join("vehicles.csv")).unwrap();
    for o in &outs {
        assert!(
            std::fs::read(o.join("vehicles.csv")).unwrap() == r,
            "{} differs from the reference",
            o.display()
        );
    }
    for n in &names {
        assert_nothing_left(n);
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
    for (mut a, key) in cases {
        if !a.contains(&"--fleet".to_string()) {
            a.extend(args(&["--fleet", &fleet]));
        }
        a.extend(args(&["--out", dir.join("run").to_str().unwrap()]));
        let f = run_launcher(
            fleet_tests::harness::fleet_exe(),
            &a,
            Duration::from_secs(60),
        );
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
    use fleet_tests::harness::{fleet_pids, interrupt, start_until_tick};
    let dir = Scratch::new("sigint");
    let fleet = fleet_name("sigint");
    let out = dir.join("run");
    let a = args(&[
        "--fleet",
        &fleet,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--mode",
        "realtime",
        "--duration",
        "60",
    ]);
    let launcher = start_until_tick(
        fleet_tests::harness::fleet_exe(),
        &a,
        &fleet,
        100,
        Duration::from_secs(60),
    );
    let status = interrupt(launcher, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130), "{status}");
    assert!(
        fleet_pids(&fleet).is_empty(),
        "processes left: {:?}",
        fleet_pids(&fleet)
    );
    assert_nothing_left(&fleet);
}

/// A run directory that is not empty and a fleet name in use are bad
/// input like any other: exit status 2 and one line naming the option,
/// the other run's files untouched, and nothing made for the refused run
/// (no directory, no process, no shared memory of its own).
#[test]
fn a_used_out_directory_or_fleet_name_is_refused_with_status_2() {
    use fleet_tests::harness::{interrupt, start_until_tick};
    let dir = Scratch::new("refuse");
    let used = dir.join("used");
    std::fs::create_dir_all(&used).unwrap();
    std::fs::write(used.join("summary.json"), "another run's").unwrap();
    let fleet = fleet_name("refuse");
    let a = args(&["--fleet", &fleet, "--out", used.to_str().unwrap()]);
    let f = run_launcher(
        fleet_tests::harness::fleet_exe(),
        &a,
        Duration::from_secs(60),
    );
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
    let first = args(&[
        "--fleet",
        &fleet,
        "--out",
        dir.join("first").to_str().unwrap(),
        "--quiet",
        "--mode",
        "realtime",
        "--duration",
        "60",
    ]);
    let running = start_until_tick(
        fleet_tests::harness::fleet_exe(),
        &first,
        &fleet,
        10,
        Duration::from_secs(60),
    );
    let second = dir.join("second");
    let f = run_launcher(
        fleet_tests::harness::fleet_exe(),
        &args(&["--fleet", &fleet, "--out", second.to_str().unwrap()]),
        Duration::from_secs(60),
    );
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
