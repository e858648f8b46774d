//! The fleet as ROS 2 messages (docs/ros2.md). `--rosbag` and
//! `export-rosbag` write a rosbag2 directory that an independent reader,
//! the Python `rosbags` library (installed with pip when missing), opens
//! with the bag's own message definitions: every topic with its type and
//! count, the definitions equal to ROS 2 Humble's, every pose, velocity
//! and reading equal to `vehicles.csv` at every tick. The run's own files
//! are the same with and without the bag, and bad input is one line and
//! exit 2 with nothing written.

use fleet_bridge::ros2;
use fleet_bridge::scene::nanos;
use fleet_common::rundir::{self, VehicleRecord};
use fleet_tests::harness::{Launch, Ran};
use fleet_tests::scratch::Scratch;
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const DEADLINE: Duration = Duration::from_secs(300);

/// A lockstep run of `duration` s with `extra`, which must succeed.
fn lockstep(tag: &str, duration: &str, extra: &[&str]) -> Ran {
    let f = Launch::new(tag)
        .mode("lockstep")
        .args(&["--duration", duration, "--seed", "7"])
        .args(extra)
        .deadline(DEADLINE)
        .run();
    assert!(
        f.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}\n{}",
        f.status,
        f.stderr
    );
    f
}

/// `fleet export-rosbag ARGS...`.
fn export_rosbag(args: &[&str]) -> Ran {
    Launch::bare(&["export-rosbag"])
        .args(args)
        .deadline(DEADLINE)
        .run()
}

/// The Python package `package` (importing `module`), installed with pip
/// when it is missing, once per test process; otherwise the test says what
/// it is needed `for` and what to install.
fn ensure_python(package: &str, module: &str, what_for: &str) {
    static DONE: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
    if done.iter().any(|p| p == package) {
        return;
    }
    let have = || {
        Command::new("python3")
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let mut why = String::new();
    if !have() {
        match Command::new("python3")
            .args(["-m", "pip", "install", "--quiet", package])
            .output()
        {
            Ok(o) => why = String::from_utf8_lossy(&o.stderr).into_owned(),
            Err(e) => why = e.to_string(),
        }
    }
    assert!(
        have(),
        "the Python package {package} is needed {what_for} and could not be installed \
         (python3 -m pip install {package}): {why}"
    );
    done.push(package.to_string());
}

/// The Python `rosbags` package, the bag's independent reader.
fn ensure_rosbags() {
    ensure_python(
        "rosbags",
        "rosbags.highlevel",
        "to read the bag independently",
    );
}

/// What `tests/scripts/read_rosbag.py` read of the bag at `bag`.
fn read_bag(bag: &Path) -> Value {
    ensure_rosbags();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/read_rosbag.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(bag)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "rosbags could not read {}: {}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader's JSON")
}

/// Every row of vehicles.csv.
fn rows(dir: &Path) -> Vec<VehicleRecord> {
    let mut v = Vec::new();
    rundir::RunDir::new(dir)
        .for_each_vehicle(|r| v.push(*r))
        .unwrap();
    v
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The smallest angle between `a` and `b`.
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Each vehicle's poses, odometry and readings in the bag `b` are its rows
/// of vehicles.csv, to 1e-9, stamped with each row's time. With
/// `from_csv` (a bag of the CSVs) the odometry's twist is the rows' `v` and
/// `omega` and the readings their `measured` too; the bus's truth frames
/// carry the velocity applied over the tick before and the true value.
fn check_vehicles(b: &Value, rows: &[VehicleRecord], n: usize, from_csv: bool) {
    for i in 0..n {
        let ns = ros2::vehicle_ns(i);
        let mine: Vec<&VehicleRecord> = rows.iter().filter(|r| r.row.id == i).collect();
        let poses = b["poses"][format!("/{ns}/pose")].as_array().unwrap();
        let odom = b["odom"][format!("/{ns}/odom")].as_array().unwrap();
        assert_eq!(poses.len(), mine.len(), "poses of {i}");
        assert_eq!(odom.len(), mine.len(), "odometry of {i}");
        for ((p, o), r) in poses.iter().zip(odom).zip(&mine) {
            let t = nanos(r.t);
            assert_eq!((p[0].as_u64(), p[1].as_u64()), (Some(t), Some(t)), "{i}");
            assert_eq!(p[2], "map");
            assert!((f(&p[3]) - r.row.x).abs() <= 1e-9, "x of {i} at {}", r.t);
            assert!((f(&p[4]) - r.row.y).abs() <= 1e-9, "y of {i} at {}", r.t);
            assert_eq!(f(&p[5]), 0.0);
            assert!(angle_diff(f(&p[6]), r.row.theta) <= 1e-9, "yaw {i} {}", r.t);
            assert_eq!(o[2].as_str(), Some(ros2::base_link(i).as_str()));
            assert!((f(&o[3]) - r.row.x).abs() <= 1e-9);
            if from_csv {
                assert!((f(&o[5]) - r.row.v).abs() <= 1e-9, "v {i} {}", r.t);
                assert!((f(&o[6]) - r.row.omega).abs() <= 1e-9, "ω {i} {}", r.t);
            }
        }
        if !from_csv {
            continue;
        }
        let want: Vec<(u64, f64)> = mine
            .iter()
            .filter_map(|r| r.row.measured.map(|m| (nanos(r.t), m)))
            .collect();
        let got: Vec<(u64, f64)> = b["readings"][format!("/{ns}/reading")]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|x| (x[0].as_u64().unwrap(), f(&x[1])))
                    .collect()
            })
            .unwrap_or_default();
        assert_eq!(got.len(), want.len(), "readings of {i}");
        if let Some(k) = (0..got.len()).find(|&k| got[k] != want[k]) {
            panic!(
                "reading {k} of {i}: {:?} in the bag, {:?} on file",
                got[k], want[k]
            );
        }
    }
}

/// The topics of the bag `b`: each with its type, a schema of its own in
/// the `ros2msg` format whose hash is that of ROS 2 Humble's definition,
/// reliable QoS, and as many messages in the file as its metadata says.
fn check_topics(b: &Value, n: usize, ticks: usize) {
    let topics = b["topics"].as_object().unwrap();
    let want = ros2::topics(n);
    let names: Vec<&String> = topics.keys().collect();
    assert_eq!(topics.len(), want.len(), "{names:?}");
    for t in &want {
        let got = &topics[&t.name];
        assert_eq!(got["type"], t.ty, "{}", t.name);
        assert_eq!(got["format"], "MSG", "{}: the bag's own definition", t.name);
        assert_eq!(got["reliability"][0], "RELIABLE", "{}", t.name);
        let durability = if t.qos.latched {
            "TRANSIENT_LOCAL"
        } else {
            "VOLATILE"
        };
        assert_eq!(got["durability"][0], durability, "{}", t.name);
        assert_eq!(got["count"], b["counted"][&t.name], "{}", t.name);
    }
    for (ty, h) in b["hashes"].as_object().unwrap() {
        assert_eq!(h[0], h[1], "{ty}: the bag's definition is not Humble's");
    }
    let count = |name: &str| b["counted"][name].as_u64().unwrap_or(0) as usize;
    assert_eq!(count("/tf"), ticks);
    assert_eq!(
        count("/diagnostics"),
        ticks + 1,
        "a tick's and the run's end"
    );
    assert_eq!((count("/terrain"), count("/scene/static")), (1, 1));
    assert!(b["in_order"].as_bool().unwrap(), "messages out of order");
    for c in b["tf_count"].as_array().unwrap() {
        assert_eq!(c.as_u64(), Some(n as u64));
    }
    let frames = b["tf_frames"].as_array().unwrap();
    for (i, fr) in frames.iter().enumerate() {
        assert_eq!(fr[0], "map");
        assert_eq!(fr[1].as_str(), Some(ros2::base_link(i).as_str()));
    }
}

/// Point 1: a lockstep run with `--rosbag`, one vehicle killed, has a bag
/// that rosbags reads with the bag's own definitions, equal to the run's
/// files; the run's files are byte for byte those of a run without it;
/// `export-rosbag --from bus` of its recording gives the same poses and
/// the reconstructed isocline.
#[test]
fn a_rosbag_of_a_run_reads_back_in_rosbags_equal_to_its_files() {
    let kill = ["--kill", "2@14", "--record"];
    let plain = lockstep("r2plain", "20", &kill);
    let bagged = lockstep("r2bag", "20", &[&kill[..], &["--rosbag"]].concat());
    for f in [rundir::VEHICLES, rundir::FORMATION] {
        let a = std::fs::read(plain.file(f)).unwrap();
        let b = std::fs::read(bagged.file(f)).unwrap();
        assert!(a == b, "{f} differs with --rosbag");
    }
    let dir = &bagged.out;
    let rows = rows(dir);
    let mut ticks: Vec<f64> = rows.iter().map(|r| r.t).collect();
    ticks.dedup();
    let n = 5;
    let b = read_bag(&dir.join(ros2::bag::BAG_DIR));
    check_topics(&b, n, ticks.len());
    check_vehicles(&b, &rows, n, true);

    let terrain = &b["terrain"];
    assert_eq!(terrain["frame"], "map");
    let cells = terrain["width"].as_u64().unwrap() * terrain["height"].as_u64().unwrap();
    assert_eq!(terrain["cells"].as_u64(), Some(cells));
    assert_eq!(
        (terrain["min"].as_i64(), terrain["max"].as_i64()),
        (Some(0), Some(100))
    );
    assert!(b["static"]["strips"].as_u64().unwrap() >= 1);
    assert!(b["static"]["texts"][0].as_str().unwrap().contains("4000"));
    // Vehicle 2 killed at 14 s: a killed marker, and lost at the end.
    let scene = &b["scene_namespaces"];
    assert!(scene["killed"].as_u64().unwrap() > 0, "{scene}");
    assert!(scene["polygon"].as_u64().unwrap() > 0, "{scene}");
    let last = b["last_scene"].as_array().unwrap();
    assert!(
        last.iter().any(|m| m[0] == "killed" && m[1] == 2),
        "{last:?}"
    );
    let diag = b["diagnostics_last"].as_array().unwrap();
    let v2 = diag.iter().find(|d| d[0] == "vehicle_2").unwrap();
    assert_eq!((v2[1].as_u64(), v2[2].as_str()), (Some(2), Some("lost")));
    let end = &b["run_end"];
    assert_eq!(end[0], "run");
    assert!(
        end[3]["fault_0"].as_str().unwrap().contains("kill"),
        "{end}"
    );
    assert!(
        b["path_lengths"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .as_u64()
            > Some(10)
    );

    // From the bus recording: the same poses, and the coordinator's curve.
    let bus_bag = dir.join("bus-bag");
    let out = export_rosbag(&[
        dir.to_str().unwrap(),
        "--from",
        "bus",
        "--out",
        bus_bag.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", out.stderr);
    let bb = read_bag(&bus_bag);
    check_vehicles(&bb, &rows, n, false);
    assert!(bb["scene_namespaces"]["reconstructed"].as_u64().unwrap() >= 10);
    assert!(
        b["scene_namespaces"].get("reconstructed").is_none(),
        "the CSVs have no curve"
    );
}

/// Bad input: not a directory, a directory that is not a run, an output
/// that exists: one line, exit 2, nothing written.
#[test]
fn export_rosbag_refuses_bad_input_in_one_line() {
    let s = Scratch::new("r2bad");
    let empty = s.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let existing = s.join("existing");
    std::fs::create_dir(&existing).unwrap();
    let none = s.join("none");
    let cases: [(&[&str], &str); 3] = [
        (&[none.to_str().unwrap()], "not a directory"),
        (&[empty.to_str().unwrap()], "not a run directory"),
        (
            &[empty.to_str().unwrap(), "--out", existing.to_str().unwrap()],
            "exists already",
        ),
    ];
    for (args, want) in cases {
        let out = export_rosbag(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", out.stderr);
        let lines: Vec<&str> = out.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{args:?}: {}", out.stderr);
        assert!(lines[0].contains(want), "{args:?}: {}", lines[0]);
    }
    assert!(!empty.join(ros2::bag::BAG_DIR).exists());
    assert!(std::fs::read_dir(&empty).unwrap().next().is_none());
    assert!(std::fs::read_dir(&existing).unwrap().next().is_none());
}

/// The Python package `cyclonedds` (Eclipse Cyclone DDS, with its own
/// library in the wheel), the independent DDS subscriber.
fn ensure_cyclonedds() {
    ensure_python(
        "cyclonedds",
        "cyclonedds.domain",
        "as an independent DDS subscriber",
    );
}

/// A ROS 2 domain of this test process's own for its test `k` (0-2),
/// 10 to 207: two tests publishing on one domain would mix their poses.
fn domain(k: u32) -> String {
    (10 + 3 * (std::process::id() % 66) + k).to_string()
}

/// `tests/scripts/dds_listen.py` on `domain` for `n` vehicles, once its
/// readers exist; its stdout after the `ready` line comes from
/// [`stop_listener`].
fn start_listener(
    domain: &str,
    n: usize,
) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    use std::io::{BufRead, BufReader, Read};
    ensure_cyclonedds();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/dds_listen.py");
    let mut child = Command::new("python3")
        .arg(&script)
        .args([domain, &n.to_string()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::inherit())
        .spawn()
        .expect("python3 runs");
    let stdout = child.stdout.take().unwrap();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(stdout);
        let mut first = String::new();
        let _ = r.read_line(&mut first);
        let _ = ready_tx.send(first);
        let mut rest = String::new();
        let _ = r.read_to_string(&mut rest);
        let _ = tx.send(rest);
    });
    let first = ready_rx.recv_timeout(Duration::from_secs(60));
    assert_eq!(
        first.as_deref().map(str::trim),
        Ok("ready"),
        "the DDS listener did not start"
    );
    (child, rx)
}

/// SIGTERM to the listener, and what it received.
fn stop_listener(child: std::process::Child, rx: std::sync::mpsc::Receiver<String>) -> Value {
    fleet_tests::harness::signal(child.id() as i32, libc::SIGTERM);
    let status = fleet_tests::harness::wait_exit(child, Duration::from_secs(30));
    assert!(status.success(), "the DDS listener failed: {status}");
    let text = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("its output");
    serde_json::from_str(&text).expect("the listener's JSON")
}

/// Point 2: a 30 s realtime run with `--ros2 DOMAIN` publishes every
/// vehicle's pose on DDS; an independent subscriber (Cyclone DDS, with the
/// QoS a ROS 2 subscriber has by default) receives them at the run's tick
/// rate, each equal to the run's vehicles.csv at its stamp.
#[test]
fn a_cyclone_dds_subscriber_receives_the_poses_of_a_live_run() {
    let d = domain(0);
    let n = 5;
    let (listener, rx) = start_listener(&d, n);
    let ran = {
        let _turn = fleet_tests::harness::wall_clock_turn();
        Launch::new("r2live")
            .mode("realtime")
            .args(&["--duration", "30", "--seed", "7", "--ros2", &d])
            .deadline(DEADLINE)
            .run()
    };
    let got = stop_listener(listener, rx);
    assert!(
        ran.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        ran.stderr
    );
    let rows = rows(&ran.out);
    let at: std::collections::HashMap<(usize, u64), &VehicleRecord> =
        rows.iter().map(|r| ((r.row.id, nanos(r.t)), r)).collect();
    let ticks = rows.iter().filter(|r| r.row.id == 0).count();
    for i in 0..n {
        let poses = got[format!("/{}/pose", ros2::vehicle_ns(i))]
            .as_array()
            .unwrap();
        let mut stamps: Vec<u64> = poses.iter().map(|p| p[0].as_u64().unwrap()).collect();
        stamps.dedup();
        let share = stamps.len() as f64 / ticks as f64;
        eprintln!(
            "vehicle {i}: {} poses of {ticks} ticks ({:.1} %)",
            stamps.len(),
            100.0 * share
        );
        assert!(
            share >= 0.8,
            "vehicle {i}: {} poses of {ticks} ticks",
            stamps.len()
        );
        for p in poses {
            let r = at[&(i, p[0].as_u64().unwrap())];
            assert_eq!(p[1], "map");
            assert!((f(&p[2]) - r.row.x).abs() <= 1e-9, "x of {i} at {}", r.t);
            assert!((f(&p[3]) - r.row.y).abs() <= 1e-9, "y of {i} at {}", r.t);
            let yaw = 2.0 * f(&p[5]).atan2(f(&p[6]));
            assert!(
                angle_diff(yaw, r.row.theta) <= 1e-9,
                "yaw of {i} at {}",
                r.t
            );
        }
    }
}

/// A lockstep run with `--ros2` has the same files as one without, byte
/// for byte: the bridge only reads the bus.
#[test]
fn a_run_is_the_same_with_the_ros2_bridge() {
    let d = domain(1);
    let plain = lockstep("r2lsplain", "12", &[]);
    let bridged = lockstep("r2lsdds", "12", &["--ros2", &d]);
    for f in [rundir::VEHICLES, rundir::FORMATION] {
        let a = std::fs::read(plain.file(f)).unwrap();
        let b = std::fs::read(bridged.file(f)).unwrap();
        assert!(a == b, "{f} differs with --ros2");
    }
}

/// A domain outside 0-232, from the flag or ROS_DOMAIN_ID, is one line and
/// exit 2 before the fleet starts.
#[test]
fn a_bad_ros2_domain_is_refused_in_one_line() {
    for (args, env, want) in [
        (&["--ros2", "233"][..], None, "--ros2 233"),
        (&["--ros2", "x"], None, "--ros2 x"),
        (&["--ros2"], Some("nine"), "ROS_DOMAIN_ID nine"),
    ] {
        let mut l = Launch::new("r2baddom")
            .mode("lockstep")
            .args(&["--duration", "1"])
            .args(args);
        if let Some(e) = env {
            l = l.env("ROS_DOMAIN_ID", e);
        }
        let out = l.run();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", out.stderr);
        let lines: Vec<&str> = out.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{args:?}: {}", out.stderr);
        assert!(
            lines[0].contains(want) && lines[0].contains("0 to 232"),
            "{}",
            lines[0]
        );
        assert!(!out.file(rundir::VEHICLES).exists());
    }
}
