//! How a run ends, truthfully: every summary says `completed`,
//! `no-contact`, `interrupted` or `failed` (with the reason), the exit code
//! follows the status, every summary records the program, its command line
//! and the date, and a level or start that cannot work is refused before
//! anything starts (exit 2).

use fleet_common::rundir::RunStatus;
use fleet_tests::harness::{assert_nothing_left, fleet_pids, interrupt, Launch};
use fleet_tests::scratch::Scratch;
use std::time::Duration;

const DEADLINE: Duration = Duration::from_secs(120);

#[test]
fn a_completed_run_says_so_and_records_its_provenance() {
    let launch = Launch::new("completed")
        .no_fleet_arg()
        .mode("reference")
        .args(&["--set", "formation.radius=90"])
        .deadline(DEADLINE);
    let a = launch.command_line();
    let r = launch.run();
    assert_eq!(r.status.code(), Some(0), "{}", r.stderr);
    let out = &r.out;
    let s = r.summary();
    assert_eq!(s.status, "completed");
    assert_eq!(s.reason, None);
    assert_eq!(s.formation_radius, 90.0, "--set reached the run");
    assert!(s.tracking.rms_distance.is_some());
    let p = s.provenance.expect("provenance");
    assert_eq!(p.version, env!("CARGO_PKG_VERSION"));
    assert_eq!(&p.command_line[1..], &a[..], "the command line as given");
    // 2026-12-16T21:05:09Z
    assert_eq!(p.date.len(), 20, "{}", p.date);
    assert!(
        p.date.ends_with('Z') && p.date.as_bytes()[10] == b'T',
        "{}",
        p.date
    );
    // Built from a git checkout: the commit is a 40-digit hash.
    if let Some(c) = &p.commit {
        assert!(
            c.len() == 40 && c.bytes().all(|b| b.is_ascii_hexdigit()),
            "{c}"
        );
    }
    // The scenario on file carries the override, so the run can be repeated.
    let text = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    let sc = fleet_common::scenario::Scenario::from_toml(&text).unwrap();
    assert_eq!(sc.formation.radius, 90.0);
}

/// Too short to reach the isocline: the distances are null, not 0, the
/// exit code is 3 and the line says how close it came.
#[test]
fn a_run_that_never_reaches_the_isocline_is_no_contact() {
    let r = Launch::new("nocontact")
        .no_fleet_arg()
        .mode("reference")
        .args(&["--duration", "5"])
        .deadline(DEADLINE)
        .run();
    assert_eq!(
        r.status.code(),
        Some(RunStatus::NoContact.exit_code()),
        "{}",
        r.stderr
    );
    let s = r.summary();
    assert_eq!(s.status, "no-contact");
    let t = &s.tracking;
    for (name, v) in [
        ("rms", t.rms_distance),
        ("p95", t.p95_distance),
        ("max", t.max_distance),
        ("mean", t.mean_distance),
        ("rms_rel", t.rms_distance_rel),
    ] {
        assert_eq!(v, None, "{name} must be null without contact");
    }
    assert_eq!(t.first_contact_s, None);
    let closest = t.closest_distance.expect("closest approach");
    assert!(closest > 0.05 * s.formation_radius, "{closest}");
    let reason = s.reason.expect("a reason");
    assert!(reason.contains("at best"), "{reason}");
    assert!(r.stderr.contains("no contact:"), "{}", r.stderr);
    assert!(r.stdout.contains("no-contact"), "{}", r.stdout);
}

/// Ctrl-C in the middle of a lockstep run: exit 130, and the summary, the
/// CSVs and the plots of what ran are there.
#[test]
fn an_interrupted_run_keeps_its_files() {
    let (child, run) = Launch::new("outcome-int")
        .mode("lockstep")
        .args(&["--duration", "100000"])
        .deadline(DEADLINE)
        .start_until_tick(500);
    let (fleet, out) = (&run.fleet, &run.out);
    let st = interrupt(child, Duration::from_secs(30));
    assert_eq!(st.code(), Some(130), "{st}");
    let s = run.summary();
    assert_eq!(s.status, "interrupted");
    assert!(s.reason.as_deref().unwrap_or("").contains("signal"));
    assert!(s.ticks >= 500, "{} ticks", s.ticks);
    assert!(s.sim_time_s < 100_000.0);
    for f in [
        "vehicles.csv",
        "formation.csv",
        "metrics.json",
        "plot.svg",
        "plot.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(fleet_pids(fleet).is_empty());
    assert_nothing_left(fleet);
}

/// The world killed: the run fails (exit 1) and still leaves a summary of
/// the ticks it ran, with the reason.
#[test]
fn a_failed_run_writes_its_summary_with_the_reason() {
    let r = Launch::new("outcome-fail")
        .mode("lockstep")
        .args(&["--duration", "10", "--kill", "world@3"])
        .deadline(DEADLINE)
        .run();
    assert_eq!(r.status.code(), Some(1), "{}", r.stderr);
    let s = r.summary();
    assert_eq!(s.status, "failed");
    let reason = s.reason.expect("a reason");
    assert!(reason.contains("world was killed"), "{reason}");
    // The ticks before the kill are measured (from formation.csv).
    assert!(
        (250..=310).contains(&s.ticks),
        "{} ticks before a kill at 3 s",
        s.ticks
    );
    assert!(s.provenance.is_some());
    assert!(r.stderr.contains("summary.json"), "{}", r.stderr);
    assert!(fleet_pids(&r.fleet).is_empty());
    assert_nothing_left(&r.fleet);
}

/// A level the field never takes and a start on land are refused before
/// anything starts, with the range or the reason.
#[test]
fn impossible_levels_and_starts_are_refused() {
    let dir = Scratch::new("refused");
    let out = dir.join("run");
    // No `--quiet`, no `--fleet`, and the same run directory each time.
    let refused = |extra: &[&str]| {
        Launch::new("refused")
            .no_fleet_arg()
            .loud()
            .mode("reference")
            .args(extra)
            .out(&out)
            .deadline(DEADLINE)
            .run()
    };
    let r = refused(&["--level", "1e9"]);
    assert_eq!(r.status.code(), Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("`level`") && r.stderr.contains("outside the range"),
        "{}",
        r.stderr
    );
    let r = refused(&["--start", "1e6,0"]);
    assert_eq!(r.status.code(), Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("`start.centre`"), "{}", r.stderr);
    for (set, needle) in [
        ("tracking.nope=1", "unknown field"),
        ("tracking.beta1=fast", "invalid type"),
        ("noequals", "expected KEY=VALUE"),
    ] {
        let r = refused(&["--set", set]);
        assert_eq!(r.status.code(), Some(2), "{set}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{set}: {}", r.stderr);
    }
    assert!(!out.exists(), "nothing is written for a refused run");
}

/// `--start auto` finds a start in water off the isocline, on the paper's
/// field and on real bathymetry, and the fleet reaches and follows it.
#[test]
fn start_auto_reaches_the_isocline() {
    let strait = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/strait-of-georgia.toml"
    );
    for (tag, scenario) in [("hills", "paper-fig5a"), ("strait", strait)] {
        let r = Launch::new(tag)
            .no_fleet_arg()
            .mode("reference")
            .scenario(scenario)
            .args(&["--start", "auto"])
            .deadline(DEADLINE)
            .run();
        assert_eq!(r.status.code(), Some(0), "{tag}: {}", r.stderr);
        let out = &r.out;
        let s = r.summary();
        let sc = fleet_common::scenario::Scenario::from_toml(
            &std::fs::read_to_string(out.join("scenario.toml")).unwrap(),
        )
        .unwrap();
        let rows = fleet_common::rundir::RunDir::new(out)
            .read_formation()
            .unwrap();
        println!(
            "{tag}: start {:?}, distance at t = 0 {:.1} ({:.1} r_P), first contact {:?} s, coverage {:?}",
            sc.start.centre,
            rows[0].distance,
            rows[0].distance / s.formation_radius,
            s.tracking.first_contact_s,
            s.tracking.coverage
        );
        assert_eq!(s.status, "completed", "{tag}");
        assert!(
            rows[0].distance >= 1.5 * s.formation_radius,
            "{tag}: started {} from the isocline",
            rows[0].distance
        );
        assert!(s.tracking.coverage.unwrap() >= 0.95, "{tag}");
    }
}
