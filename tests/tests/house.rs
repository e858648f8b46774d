//! The run directory as a contract: the same `vehicles.csv` as the release
//! these checksums were recorded from, and one writer for every file.

use fleet_tests::harness::{
    args, assert_nothing_left, fleet_exe, fleet_name, run_launcher, run_launcher_with,
};
use fleet_tests::scratch::Scratch;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// sha256 of `vehicles.csv`, recorded from the release before the launcher
/// got its own crate and the run directory its own module (`sha256sum`
/// of the files these runs wrote then). Any change to them is a change in
/// behaviour and must be explained, not re-recorded.
const PAPER_FIG5A: &str = "0e6d1c305ad8d8ea214a05ffdd6faf99e377fba540a560c88a5b437f283d8a2a";
const PAPER_FIG5B: &str = "6616d07313fa605b75e3246f2503fcb99225de5da9a8db2eb6e83b1d2c82b851";
/// `paper-fig5a --kill 2@30` (lockstep; the reference loop's vehicle kill
/// writes the same file).
const PAPER_FIG5A_KILL_2_AT_30: &str =
    "a78f35891ab6994db983e2c077693b30663f99db1f0b5fa8e8a5aa9677cd454c";

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Runs the launcher with `extra`, expects exit 0, returns its stderr.
fn run_ok(out: &Path, extra: &[&str]) -> String {
    let mut a = args(extra);
    a.extend(args(&["--quiet", "--out", out.to_str().unwrap()]));
    let f = run_launcher(fleet_exe(), &a, Duration::from_secs(300));
    assert!(f.status.success(), "{a:?}: {}\n{}", f.status, f.stderr);
    f.stderr
}

#[test]
fn vehicles_csv_is_unchanged_in_every_mode() {
    let dir = Scratch::new("checksums");
    let cases: [(&str, &[&str], &str); 6] = [
        (
            "5a-ref",
            &["--scenario", "paper-fig5a", "--mode", "reference"],
            PAPER_FIG5A,
        ),
        (
            "5a-lock",
            &["--scenario", "paper-fig5a", "--mode", "lockstep"],
            PAPER_FIG5A,
        ),
        (
            "5b-ref",
            &["--scenario", "paper-fig5b", "--mode", "reference"],
            PAPER_FIG5B,
        ),
        (
            "5b-lock",
            &["--scenario", "paper-fig5b", "--mode", "lockstep"],
            PAPER_FIG5B,
        ),
        (
            "kill-lock",
            &[
                "--scenario",
                "paper-fig5a",
                "--mode",
                "lockstep",
                "--kill",
                "2@30",
            ],
            PAPER_FIG5A_KILL_2_AT_30,
        ),
        (
            "kill-ref",
            &[
                "--scenario",
                "paper-fig5a",
                "--mode",
                "reference",
                "--kill",
                "2@30",
            ],
            PAPER_FIG5A_KILL_2_AT_30,
        ),
    ];
    for (tag, extra, want) in cases {
        let out = dir.join(tag);
        let fleet = fleet_name(&format!("sum-{tag}"));
        let mut a = extra.to_vec();
        a.extend(["--fleet", &fleet]);
        run_ok(&out, &a);
        assert_eq!(sha256(&out.join("vehicles.csv")), want, "{tag}: {extra:?}");
        assert_nothing_left(&fleet);
    }
}

/// Lockstep writes the same bytes wherever its processes run: `auto`
/// (which measures the floor and chooses), one core named explicitly, and
/// unpinned; the summary says where they ran and, for `auto`, what it
/// measured, and the choice follows that measurement.
#[test]
fn lockstep_is_the_same_under_every_placement() {
    let dir = Scratch::new("placement");
    let first = fleet_launcher::placement::allowed_cpus()[0].to_string();
    let one_core = format!("cpu {first}");
    let cases: [(&str, &str, Option<&str>); 3] = [
        ("auto", "auto", None),
        ("one", first.as_str(), Some(one_core.as_str())),
        ("all", "all", Some("unpinned")),
    ];
    for (tag, cpus, label) in cases {
        let out = dir.join(tag);
        let fleet = fleet_name(&format!("place-{tag}"));
        run_ok(
            &out,
            &[
                "--scenario",
                "paper-fig5b",
                "--mode",
                "lockstep",
                "--cpus",
                cpus,
                "--fleet",
                &fleet,
            ],
        );
        assert_eq!(
            sha256(&out.join("vehicles.csv")),
            PAPER_FIG5B,
            "--cpus {cpus}"
        );
        let p = fleet_tests::harness::summary(&out)
            .placement
            .expect("placement");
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
        assert_nothing_left(&fleet);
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
    let dir = Scratch::new("reuse");
    let probe_of = |tag: &str, reuse_s: &str| {
        let out = dir.join(tag);
        let fleet = fleet_name(&format!("reuse-{tag}"));
        let mut a = args(&["--scenario", "paper-fig5a", "--set", "duration=0.3"]);
        a.extend(args(&[
            "--fleet",
            &fleet,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]));
        let env = [(fleet_launcher::placement::REUSE_ENV, reuse_s)];
        let f = run_launcher_with(fleet_exe(), &a, &env, Duration::from_secs(120));
        // Too short to reach the isocline: the outcome is no-contact.
        assert_eq!(
            f.status.code(),
            Some(3),
            "{a:?}: {}\n{}",
            f.status,
            f.stderr
        );
        assert_nothing_left(&fleet);
        let placement = fleet_tests::harness::summary(&out).placement;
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

/// The files each process says it writes ("run directory: writes FILE"
/// in its log; the launcher's on its stderr).
fn writers(dir: &Path, launcher_stderr: &str) -> BTreeMap<String, Vec<String>> {
    let mut logs = vec![("launcher".to_string(), launcher_stderr.to_string())];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(node) = name.strip_suffix(".log") {
            logs.push((node.to_string(), std::fs::read_to_string(e.path()).unwrap()));
        }
    }
    let mut by_file: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (who, text) in logs {
        for line in text.lines() {
            if let Some(rest) = line.split("run directory: writes ").nth(1) {
                let file = rest.split_whitespace().next().unwrap_or("").to_string();
                by_file.entry(file).or_default().push(who.clone());
            }
        }
    }
    by_file
}

/// Who must write each file of a lockstep run with `--record`.
fn owner(file: &str) -> Option<String> {
    match file {
        "scenario.toml" | "summary.json" | "plot.svg" | "plot.png" | "tracking.svg" => {
            Some("launcher".into())
        }
        "vehicles.csv" | "formation.csv" | "metrics.json" | "bus.rec" => Some("world".into()),
        f => f
            .strip_prefix("ipc-")
            .and_then(|n| n.strip_suffix(".json"))
            .map(str::to_string),
    }
}

#[test]
fn every_run_directory_file_has_one_writer() {
    let dir = Scratch::new("writers");
    let out = dir.join("run");
    let fleet = fleet_name("writers");
    let stderr = run_ok(
        &out,
        &[
            "--scenario",
            "paper-fig5a",
            "--duration",
            "30",
            "--mode",
            "lockstep",
            "--record",
            "--kill",
            "1@2",
            "--restart",
            "1@3",
            "--fleet",
            &fleet,
        ],
    );
    let by_file = writers(&out, &stderr);
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    for f in &files {
        if f.ends_with(".log") {
            continue; // each process's own log, written by its logger
        }
        let want = owner(f).unwrap_or_else(|| panic!("{f}: a file nobody should write"));
        let got = by_file.get(f).cloned().unwrap_or_default();
        assert_eq!(got, vec![want], "{f}: writers {got:?}");
    }
    for (f, who) in &by_file {
        assert!(
            files.contains(f),
            "{who:?} said it writes {f}, which is not there"
        );
    }
    assert!(files.iter().any(|f| f == "metrics.json"), "{files:?}");
    assert_nothing_left(&fleet);
}

/// The workspace's shape: the launcher's crate owns the `fleet` binary,
/// the tests crate holds only what tests need, and the world does not
/// plot.
#[test]
fn each_crate_holds_what_it_is_named_for() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let manifest =
        |krate: &str| std::fs::read_to_string(root.join(krate).join("Cargo.toml")).unwrap();
    let launcher = manifest("launcher");
    assert!(launcher.contains("name = \"fleet-launcher\""), "{launcher}");
    assert!(launcher.contains("[[bin]]\nname = \"fleet\""), "{launcher}");
    let world = manifest("world");
    for dep in ["plotters", "ab_glyph"] {
        assert!(!world.contains(dep), "the world depends on {dep}");
    }
    let mut files: Vec<String> = Vec::new();
    let mut dirs = vec![root.join("tests/src")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else {
                let rel = p.strip_prefix(root.join("tests/src")).unwrap();
                files.push(rel.to_string_lossy().into_owned());
            }
        }
    }
    files.sort();
    assert_eq!(
        files,
        ["bin/rogue.rs", "harness.rs", "lib.rs", "scratch.rs"],
        "tests/src holds only the test helpers"
    );
}

/// The empty-fleet floor with a coordinator step in it (the bench's
/// ceiling of a fleet whose only work is that step) spends the step on
/// every tick: a 200 µs step allows at most 5,000 ticks/s whatever the
/// host, as the ticks are serial. It stops every peer and leaves nothing
/// behind, and a step past its limit is refused with a reason.
#[test]
fn the_floor_spends_its_step_on_every_tick() {
    let fleet = fleet_name("floor-step");
    let floor = |step_ns: &str| {
        let a = [
            "bench-skeleton",
            "--role",
            "world",
            "--n",
            "3",
            "--ticks",
            "300",
            "--step-ns",
            step_ns,
            "--fleet",
            &fleet,
        ];
        run_launcher(fleet_exe(), &args(&a), Duration::from_secs(60))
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
