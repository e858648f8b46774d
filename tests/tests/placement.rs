//! Where the fleet's processes run (`--cpus`): lockstep writes the same
//! bytes under every placement, `auto` measures the empty-fleet floor and
//! keeps what it measured, and the floor spends its coordinator step on
//! every tick.

use fleet_tests::harness::{assert_nothing_left, fleet_name, Launch};
use std::time::Duration;

/// Lockstep writes the same bytes wherever its processes run: `auto`
/// (which measures the floor and chooses), one core named explicitly, and
/// unpinned; the summary says where they ran and, for `auto`, what it
/// measured, and the choice follows that measurement.
#[test]
fn lockstep_is_the_same_under_every_placement() {
    let first = fleet_launcher::placement::allowed_cpus()[0].to_string();
    let one_core = format!("cpu {first}");
    let cases: [(&str, &str, Option<&str>); 3] = [
        ("auto", "auto", None),
        ("one", first.as_str(), Some(one_core.as_str())),
        ("all", "all", Some("unpinned")),
    ];
    for (tag, cpus, label) in cases {
        let launch = Launch::new(&format!("place-{tag}"))
            .scenario("paper-fig5b")
            .mode("lockstep")
            .args(&["--cpus", cpus]);
        let a = launch.command_line();
        let f = launch.run();
        assert!(f.status.success(), "{a:?}: {}\n{}", f.status, f.stderr);
        assert_eq!(
            crate::golden::sha256(&f.file("vehicles.csv")),
            crate::golden::pin("--scenario paper-fig5b").sha256,
            "--cpus {cpus}"
        );
        let p = f.summary().placement.expect("placement");
        assert_eq!(p.requested, cpus);
        match label {
            Some(label) => {
                assert_eq!(p.label, label, "--cpus {cpus}");
                assert!(p.probe.is_none(), "--cpus {cpus} measures nothing");
            }
            None if fleet_launcher::placement::allowed_cpus().len() > 1 => {
                let probe = p.probe.expect("auto measured the floor");
                assert!(
                    probe.one_core_floor_ticks_per_s > 0.0
                        && probe.unpinned_floor_ticks_per_s > 0.0,
                    "{probe:?}"
                );
                let chosen = if fleet_launcher::placement::prefers_one_core(&probe) {
                    one_core.as_str()
                } else {
                    "unpinned"
                };
                assert_eq!(p.label, chosen, "{probe:?}");
            }
            None => assert_eq!(p.label, "unpinned"),
        }
        assert_nothing_left(&f.fleet);
    }
}

/// `--cpus auto` keeps what it measured: a lockstep run right after one
/// that measured reuses the measurement and says how old it was, and
/// `FLEET_PROBE_REUSE_S=0` measures every time.
#[test]
fn auto_reuses_a_young_measurement_unless_told_not_to() {
    if fleet_launcher::placement::allowed_cpus().len() < 2 {
        eprintln!("one CPU: auto has nothing to measure");
        return;
    }
    let probe_of = |tag: &str, reuse_s: &str| {
        let launch = Launch::new(&format!("reuse-{tag}"))
            .scenario("paper-fig5a")
            .args(&["--set", "duration=0.3"])
            .env(fleet_launcher::placement::REUSE_ENV, reuse_s)
            .deadline(Duration::from_secs(120));
        let a = launch.command_line();
        let f = launch.run();
        // Too short to reach the isocline: the outcome is no-contact.
        assert_eq!(
            f.status.code(),
            Some(3),
            "{a:?}: {}\n{}",
            f.status,
            f.stderr
        );
        let placement = f.summary().placement;
        placement
            .and_then(|p| p.probe)
            .expect("auto measured or reused")
    };
    let fresh = probe_of("fresh", "0");
    assert_eq!(fresh.reused_after_s, None, "{fresh:?}");
    let again = probe_of("again", "600");
    let age = again
        .reused_after_s
        .expect("the measurement just made is reused");
    assert!((0.0..=600.0).contains(&age), "{again:?}");
    let forced = probe_of("forced", "0");
    assert_eq!(forced.reused_after_s, None, "{forced:?}");
}

/// The empty-fleet floor with a coordinator step in it (the bench's
/// ceiling of a fleet whose only work is that step) spends the step on
/// every tick: a 200 µs step allows at most 5,000 ticks/s whatever the
/// host, as the ticks are serial. It stops every peer and leaves nothing
/// behind, and a step past its limit is refused with a reason.
#[test]
fn the_floor_spends_its_step_on_every_tick() {
    let fleet = fleet_name("floor-step");
    // `bench-skeleton ... --fleet NAME`, which `run` checks left nothing.
    let floor = |step_ns: &str| {
        Launch::bare(&[
            "bench-skeleton",
            "--role",
            "world",
            "--n",
            "3",
            "--ticks",
            "300",
            "--step-ns",
            step_ns,
        ])
        .fleet(&fleet)
        .deadline(Duration::from_secs(60))
        .run()
    };
    let f = floor("200000");
    assert!(f.status.success(), "{}\n{}", f.status, f.stderr);
    let rate: f64 = f
        .stdout
        .split_whitespace()
        .next()
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {:?}", f.stdout));
    assert!(
        rate > 0.0 && rate <= 5_000.0,
        "{rate} ticks/s with a 200 µs step in every tick"
    );
    assert_nothing_left(&fleet);
    let f = floor("2000000000");
    assert_eq!(f.status.code(), Some(1), "{}", f.stderr);
    assert!(f.stderr.contains("at most 1 s"), "{}", f.stderr);
    assert_nothing_left(&fleet);
}
