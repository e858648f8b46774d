//! `--record` and `coordinator --replay`: a recorded lockstep run replays
//! bit for bit (a plain run and a fault run with a killed vehicle and a
//! restarted coordinator), a changed report is reported as the first
//! difference with its tick and field, and a cut or damaged file is a
//! clear error, never a panic.

use fleet_bus::msg::Report;
use fleet_bus::process::WORLD_NODE;
use fleet_bus::record::{Frame, Payload, Reader, Service, Writer};
use fleet_common::rundir::RunDir;
use fleet_tests::harness::{args, run_launcher, Finished, Launch, Ran};
use fleet_tests::scratch::Scratch;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The coordinator binary cargo built next to the launcher.
fn coordinator() -> String {
    fleet_tests::harness::sibling_exe("coordinator")
}

/// A recorded run of the launcher (`--record`, then `extra`; quiet, its
/// own fleet and run directory); `run` checks that nothing is left behind.
fn launch_recording(tag: &str, extra: &[&str]) -> Ran {
    Launch::new(tag).args(&["--record"]).args(extra).run()
}

/// A lockstep recorded run that must succeed.
fn record(tag: &str, extra: &[&str]) -> Ran {
    let mut a = vec!["--mode", "lockstep"];
    a.extend_from_slice(extra);
    let f = launch_recording(tag, &a);
    assert!(f.status.success(), "{}\n{}", f.status, f.stderr);
    f
}

fn replay(path: &Path) -> Finished {
    run_launcher(
        &coordinator(),
        &args(&["--replay", path.to_str().unwrap()]),
        Duration::from_secs(120),
    )
}

fn frames(path: &Path) -> (fleet_bus::record::Header, Vec<Frame>) {
    let (mut r, h) = Reader::open(path).unwrap();
    let mut v = Vec::new();
    while let Some(f) = r.next_frame().unwrap() {
        v.push(f);
    }
    (h, v)
}

fn rewrite(path: &Path, out: &Path, mut edit: impl FnMut(&mut Frame)) -> PathBuf {
    let (h, mut v) = frames(path);
    let mut w = Writer::create(out, &h).unwrap();
    for f in &mut v {
        edit(f);
        w.write(f).unwrap();
    }
    w.flush().unwrap();
    out.to_path_buf()
}

/// The world's peak resident memory in run directory `dir`
/// (`ipc-world.json`), kB.
fn world_rss_kb(dir: &Path) -> f64 {
    RunDir::new(dir)
        .read_ipc_stats()
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .find(|st| st.node == WORLD_NODE)
        .unwrap_or_else(|| panic!("no ipc-world.json in {}", dir.display()))
        .max_rss_kb as f64
}

/// "… N ticks (a..=b) of M recorded frames …" → N.
fn matched_ticks(stdout: &str) -> u64 {
    let rest = stdout
        .split("replay matched on every tick: ")
        .nth(1)
        .unwrap_or_else(|| panic!("no match line in {stdout:?}"));
    rest.split(' ').next().unwrap().parse().unwrap()
}

#[test]
fn fig5b_replays_exactly_and_a_changed_report_is_the_first_difference() {
    let dir = Scratch::new("rec5b");
    let recorded = record("rec5b", &["--scenario", "paper-fig5b"]);
    let out = &recorded.out;
    let rec = out.join("bus.rec");
    let (header, all) = frames(&rec);
    assert_eq!(header.mode, "lockstep");
    assert!(header.scenario_toml.contains("paper-fig5b"));
    let ticks = 6000u64;
    let count = |s: Service| all.iter().filter(|f| f.payload.service() == s).count() as u64;
    assert!(count(Service::Report) >= 5 * ticks);
    assert!(count(Service::Command) >= 5 * ticks);
    assert!(count(Service::Setpoint) >= ticks && count(Service::Status) >= ticks);
    assert!(count(Service::Truth) > ticks);
    // Recording does not disturb the run (same vehicles.csv as a plain
    // lockstep run) and its memory is bounded: the world's peak RSS grows
    // by far less than the file it wrote.
    let f = Launch::new("rec5b-plain")
        .scenario("paper-fig5b")
        .mode("lockstep")
        .run();
    assert!(f.status.success(), "{}", f.stderr);
    let plain = &f.out;
    assert!(
        std::fs::read(out.join("vehicles.csv")).unwrap()
            == std::fs::read(plain.join("vehicles.csv")).unwrap(),
        "a recorded run differs from a plain one"
    );
    let file_kb = rec.metadata().unwrap().len() as f64 / 1024.0;
    let grew = world_rss_kb(out) - world_rss_kb(plain);
    assert!(
        grew < 0.2 * file_kb,
        "the recording world grew by {grew} kB for a {file_kb} kB file"
    );
    println!("recording world: {grew:+.0} kB peak RSS for a {file_kb:.0} kB bus.rec");

    let r = replay(&rec);
    assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
    assert_eq!(matched_ticks(&r.stdout), ticks, "{}", r.stdout);
    println!(
        "fig5b: {} ({} bytes)",
        r.stdout.trim(),
        rec.metadata().unwrap().len()
    );

    // One recorded report moved by 0.5: the replay names that tick first.
    let (tick, vehicle) = (3000u64, 1u32);
    let bent = rewrite(&rec, &dir.join("bent.rec"), |f| {
        if let Payload::Report(Report {
            tick: t,
            vehicle: v,
            x,
            ..
        }) = &mut f.payload
        {
            if *t == tick && *v == vehicle {
                *x += 0.5;
            }
        }
    });
    let r = replay(&bent);
    assert_eq!(r.status.code(), Some(1), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stderr
            .contains("replay differs at tick 3000: `status.centroid`"),
        "{}",
        r.stderr
    );
    println!("changed report: {}", r.stderr.trim());

    // Cut inside the last record (the world's stop frame): every tick
    // known to be whole (all but the last) is checked, then a clear error.
    let bytes = std::fs::read(&rec).unwrap();
    let cut = dir.join("cut.rec");
    std::fs::write(&cut, &bytes[..bytes.len() - 3]).unwrap();
    let r = replay(&cut);
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("truncated"), "{}", r.stderr);
    assert!(
        r.stderr.contains("matched on every tick up to 5998"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    println!("truncated: {}", r.stderr.trim());

    // A flipped byte in the middle: corrupt, with the record and offset.
    let mut bytes = bytes;
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    let bad = dir.join("bad.rec");
    std::fs::write(&bad, &bytes).unwrap();
    let r = replay(&bad);
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("corrupt at record"), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);

    // Not a recording at all.
    let r = replay(&out.join("summary.json"));
    assert_eq!(r.status.code(), Some(2));
    assert!(r.stderr.contains("not a bus recording"), "{}", r.stderr);
}

#[test]
fn a_fault_run_replays_exactly_through_a_kill_and_a_coordinator_restart() {
    let dir = Scratch::new("recfault");
    let recorded = record(
        "recfault",
        &[
            "--scenario",
            "paper-fig5a",
            "--duration",
            "30",
            "--kill",
            "2@12",
            "--kill",
            "coordinator@18",
            "--restart",
            "coordinator@19",
        ],
    );
    let out = &recorded.out;
    let r = replay(&out.join("bus.rec"));
    assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stdout.contains("1 coordinator restart(s)"),
        "{}",
        r.stdout
    );
    // The coordinator was down for a second: it decided every other tick.
    let n = matched_ticks(&r.stdout);
    assert!((2800..3000).contains(&n), "{}", r.stdout);
    println!("fault run: {}", r.stdout.trim());

    // A kill can land between the coordinator's status and its setpoints:
    // without the setpoint frame of its last tick the replay still matches
    // and says so; without one of a tick it went on from, it is incomplete.
    let (_, all) = frames(&out.join("bus.rec"));
    let first = all
        .iter()
        .find(|f| f.payload.service() == Service::Status)
        .unwrap()
        .sender;
    let last = all
        .iter()
        .filter_map(|f| match &f.payload {
            Payload::Status(s) if f.sender == first => Some(s.tick),
            _ => None,
        })
        .max()
        .unwrap();
    let without = |tick: u64, name: &str| {
        let path = dir.join(name);
        let (h, v) = frames(&out.join("bus.rec"));
        let mut w = Writer::create(&path, &h).unwrap();
        for f in v
            .iter()
            .filter(|f| !matches!(&f.payload, Payload::Setpoint(sp) if sp.tick == tick))
        {
            w.write(f).unwrap();
        }
        w.flush().unwrap();
        replay(&path)
    };
    let r = without(last, "cut-short.rec");
    assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stdout
            .contains("1 tick(s) cut short by a coordinator's death"),
        "{}",
        r.stdout
    );
    assert_eq!(matched_ticks(&r.stdout), n, "{}", r.stdout);
    let r = without(last / 2, "gap.rec");
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    let want = format!(
        "tick {}: a status but no setpoint frame was recorded, and the same coordinator decided again",
        last / 2
    );
    assert!(r.stderr.contains(&want), "{}", r.stderr);

    // A report the coordinator did not decide on (as a restarted vehicle's
    // first can be, sent at a tick already decided) is recorded but left
    // out by the replay: the status's `inputs` names the reports used.
    // Vehicle 2 is dead from 12 s: a report of it at tick 1500, recorded
    // just before that tick's status, was never used.
    let (h, v) = frames(&out.join("bus.rec"));
    let late = v
        .iter()
        .rev()
        .find_map(|f| match &f.payload {
            Payload::Report(r) if r.vehicle == 2 => Some(f.clone()),
            _ => None,
        })
        .unwrap();
    let at = v
        .iter()
        .position(|f| matches!(&f.payload, Payload::Status(s) if s.tick == 1500))
        .unwrap();
    let inputs = match &v[at].payload {
        Payload::Status(s) => s.inputs,
        _ => unreachable!(),
    };
    assert_eq!(
        inputs, 0b11011,
        "vehicle 2 is not among the inputs of tick 1500"
    );
    let mut fake = late.clone();
    if let Payload::Report(r) = &mut fake.payload {
        r.tick = 1500;
    }
    let path = dir.join("unused-report.rec");
    let mut w = Writer::create(&path, &h).unwrap();
    for (k, f) in v.iter().enumerate() {
        if k == at {
            w.write(&fake).unwrap();
        }
        w.write(f).unwrap();
    }
    w.flush().unwrap();
    let r = replay(&path);
    assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
    assert_eq!(matched_ticks(&r.stdout), n, "{}", r.stdout);
    // A late decision (a restarted coordinator deciding a tick the world
    // had already left): tick 1600's setpoints, then its status, recorded
    // after the truth of tick 1601. The replay decides it with its reports,
    // before tick 1601, as the coordinator did.
    let decision = |f: &Frame| {
        matches!(&f.payload, Payload::Status(s) if s.tick == 1600)
            || matches!(&f.payload, Payload::Setpoint(s) if s.tick == 1600)
    };
    let mut moved: Vec<Frame> = v.iter().filter(|f| decision(f)).cloned().collect();
    assert_eq!(
        moved.len(),
        2,
        "tick 1600 has one status and one setpoint frame"
    );
    moved.reverse();
    let path = dir.join("late-decision.rec");
    let mut w = Writer::create(&path, &h).unwrap();
    for f in v.iter().filter(|f| !decision(f)) {
        w.write(f).unwrap();
        if matches!(&f.payload, Payload::Truth(t) if t.tick == 1601) {
            for m in &moved {
                w.write(m).unwrap();
            }
        }
    }
    w.flush().unwrap();
    // Every tick matched, `refused` of them decided though refused.
    let matches_all = |path: &Path, refused: usize| -> String {
        let r = replay(path);
        assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
        assert_eq!(matched_ticks(&r.stdout), n, "{}", r.stdout);
        let want = format!("{refused} decision(s) the world refused as late");
        assert!(r.stdout.contains(&want), "{}", r.stdout);
        r.stdout
    };
    matches_all(&path, 0);
    // A decision the world refused as too old (a coordinator stopped
    // between deciding and sending): it stepped the coordinator all the
    // same, so the replay decides it too. In place, tick 1600's frames
    // marked refused: without it the replay's next decision is one step
    // behind. And the first coordinator's last decision sent just before
    // the restarted one's first, refused: decided on its own tick's reports,
    // before the restart.
    let refused = |f: &Frame| Frame {
        accepted: false,
        ..f.clone()
    };
    let path = dir.join("refused-decision.rec");
    let mut w = Writer::create(&path, &h).unwrap();
    for f in &v {
        w.write(&if decision(f) { refused(f) } else { f.clone() })
            .unwrap();
    }
    w.flush().unwrap();
    matches_all(&path, 1);
    let of_first = |f: &Frame| {
        f.sender == first
            && (matches!(&f.payload, Payload::Status(s) if s.tick == last)
                || matches!(&f.payload, Payload::Setpoint(s) if s.tick == last))
    };
    let second = v
        .iter()
        .position(|f| f.payload.service() == Service::Status && f.sender != first)
        .unwrap();
    let path = dir.join("refused-before-restart.rec");
    let mut w = Writer::create(&path, &h).unwrap();
    for (k, f) in v.iter().enumerate() {
        if k == second {
            for m in v.iter().filter(|f| of_first(f)) {
                w.write(&refused(m)).unwrap();
            }
        }
        if !of_first(f) {
            w.write(f).unwrap();
        }
    }
    w.flush().unwrap();
    let out = matches_all(&path, 1);
    assert!(out.contains("1 coordinator restart(s)"), "{out}");
    // A report it did decide on, missing from the recording: incomplete.
    let path = dir.join("missing-report.rec");
    let mut w = Writer::create(&path, &h).unwrap();
    for f in v
        .iter()
        .filter(|f| !matches!(&f.payload, Payload::Report(r) if r.tick == 1500 && r.vehicle == 3))
    {
        w.write(f).unwrap();
    }
    w.flush().unwrap();
    let r = replay(&path);
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stderr.contains(
            "tick 1500: the coordinator decided on vehicle 3's report, which was not recorded"
        ),
        "{}",
        r.stderr
    );
}

#[test]
fn a_realtime_recording_reads_back_and_replay_says_it_needs_lockstep() {
    // A wall-clock run whose timing is checked: one such fleet at a time.
    let _turn = fleet_tests::harness::wall_clock_turn();
    let f = launch_recording(
        "recrt",
        &["--mode", "realtime", "--speed", "4", "--duration", "14"],
    );
    let out = &f.out;
    // First contact comes at about 12.8 s: a realtime run on a loaded host
    // may end before it (no-contact, exit 3). The recording is what this
    // test is about, and it is whole either way.
    assert!(
        matches!(f.status.code(), Some(0 | 3)),
        "{}\n{}",
        f.status,
        f.stderr
    );
    let (h, all) = frames(&out.join("bus.rec"));
    assert_eq!(h.mode, "realtime");
    assert!(all.iter().any(|f| f.payload.service() == Service::Setpoint));
    assert!(
        all.iter()
            .filter(|f| f.payload.service() == Service::Report)
            .count()
            >= 5 * 250
    );
    let r = replay(&out.join("bus.rec"));
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stderr.contains("lockstep recordings only"),
        "{}",
        r.stderr
    );
}

#[test]
fn a_recording_whose_world_was_killed_replays_up_to_its_last_tick() {
    let f = launch_recording("reckill", &["--mode", "lockstep", "--kill", "world@10"]);
    assert_eq!(f.status.code(), Some(1), "{}", f.stderr);
    // SIGKILLed before tick 1000: the file holds ticks 0..=999, whole.
    let r = replay(&f.file("bus.rec"));
    assert!(r.status.success(), "{}\n{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("1000 ticks (0..=999)"), "{}", r.stdout);
}

#[test]
fn record_needs_a_bus() {
    // No `--fleet`, no `--out`: refused before a run directory is named.
    let f = Launch::bare(&["--mode", "reference", "--record"])
        .quiet()
        .deadline(Duration::from_secs(60))
        .run();
    assert_eq!(f.status.code(), Some(2), "{}", f.stderr);
    assert!(f.stderr.contains("--record"), "{}", f.stderr);
}

/// `--row-period`: a lockstep run keeping one tick in 37 writes the same
/// files as the reference loop with the same option, byte for byte; its
/// recording keeps the accepted messages of those ticks only, and the
/// replay refuses it in one clear line (it needs every tick).
#[test]
fn a_thinned_run_is_the_reference_loops_and_its_recording_is_refused_by_replay() {
    let thin = [
        "--scenario",
        "paper-fig5a",
        "--duration",
        "20",
        "--row-period",
        "0.37",
    ];
    let lockstep = record("recthin", &thin);
    let reference = Launch::new("recthin-ref")
        .args(&thin)
        .mode("reference")
        .run();
    assert!(reference.status.success(), "{}", reference.stderr);
    for file in ["vehicles.csv", "formation.csv"] {
        let a = std::fs::read(lockstep.out.join(file)).unwrap();
        let b = std::fs::read(reference.out.join(file)).unwrap();
        assert!(
            a == b,
            "{file}: lockstep and reference differ with --row-period"
        );
    }
    // 2,000 ticks: 0, 37, ..., 1,998 and the last, 1,999.
    let rows = std::fs::read_to_string(lockstep.out.join("formation.csv")).unwrap();
    assert_eq!(
        rows.lines().count(),
        1 + 55 + 1,
        "header, 55 rows and the last"
    );
    let rec = lockstep.out.join("bus.rec");
    let (_, all) = frames(&rec);
    let accepted: Vec<&Frame> = all.iter().filter(|f| f.accepted).collect();
    assert!(!accepted.is_empty());
    let off: Vec<u64> = accepted
        .iter()
        .map(|f| f.tick)
        .filter(|t| t % 37 != 0)
        .collect();
    assert!(off.is_empty(), "accepted messages of ticks {off:?} kept");
    assert!(
        accepted.iter().any(|f| f.tick == 37 * 54),
        "the last kept tick has no message"
    );
    let r = replay(&rec);
    assert_eq!(r.status.code(), Some(2), "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stderr.contains("keeps one tick in 37") && r.stderr.contains("--every-tick"),
        "{}",
        r.stderr
    );
    assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
}
