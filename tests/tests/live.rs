//! Watching a fleet (docs/live.md): `--mcap` and `export-mcap` write the
//! run's channels to run.mcap (read back with the `mcap` crate), `--live`
//! serves them over the Foxglove WebSocket protocol to several viewers
//! (a late one still gets the terrain), `top` draws a live fleet, and none
//! of it changes the run: the CSVs are byte for byte those of a run
//! without them, a SIGKILLed bridge leaves the fleet unaffected, and bad
//! input is one line and exit 2 with nothing created.

use fleet_bridge::foxglove::messages::{Grid, PoseInFrame, SceneUpdate};
use fleet_bridge::foxglove::Decode;
use fleet_bridge::scene;
use fleet_common::rundir;
use fleet_tests::harness::{
    assert_nothing_left, interrupt, pids_of, signal, wait_exit, wait_for_tick, Launch, Ran,
};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const DEADLINE: Duration = Duration::from_secs(300);

/// The lockstep run of these tests, `duration` s with `extra` (`--quiet`,
/// its own fleet and dir).
fn lockstep_run(tag: &str, duration: &str, extra: &[&str]) -> Launch {
    Launch::new(tag)
        .mode("lockstep")
        .args(&["--duration", duration, "--seed", "7"])
        .args(extra)
        .deadline(DEADLINE)
}

/// [`lockstep_run`], which must succeed (and leave nothing behind).
fn lockstep(tag: &str, duration: &str, extra: &[&str]) -> Ran {
    let f = lockstep_run(tag, duration, extra).run();
    assert!(
        f.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}\n{}",
        f.status,
        f.stderr
    );
    f
}

/// `fleet export-mcap DIR` with `extra`.
fn export_mcap(dir: &Path, extra: &[&str]) -> Ran {
    Launch::bare(&["export-mcap", dir.to_str().unwrap()])
        .args(extra)
        .deadline(DEADLINE)
        .run()
}

/// The distinct times of vehicles.csv: the run's ticks on file.
fn ticks_on_file(dir: &Path) -> Vec<f64> {
    let mut ts: Vec<f64> = Vec::new();
    rundir::RunDir::new(dir)
        .for_each_vehicle(|r| {
            if ts.last() != Some(&r.t) {
                ts.push(r.t);
            }
        })
        .unwrap();
    ts
}

struct McapContents {
    /// topic → (schema name, schema encoding, message encoding)
    channels: BTreeMap<String, (String, String, String)>,
    counts: HashMap<String, usize>,
    first_scene: Option<Vec<u8>>,
    terrain: Option<Vec<u8>>,
    in_order: bool,
    last_scene_time: u64,
    /// Scenes whose reconstructed curve γ has at least two points.
    scenes_with_curve: usize,
}

fn read_mcap(path: &Path) -> McapContents {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut c = McapContents {
        channels: BTreeMap::new(),
        counts: HashMap::new(),
        first_scene: None,
        terrain: None,
        in_order: true,
        last_scene_time: 0,
        scenes_with_curve: 0,
    };
    let mut last = 0u64;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| (s.name.clone(), s.encoding.clone()))
            .unwrap_or_default();
        c.channels.entry(topic.clone()).or_insert((
            schema.0,
            schema.1,
            m.channel.message_encoding.clone(),
        ));
        *c.counts.entry(topic.clone()).or_default() += 1;
        if m.log_time < last {
            c.in_order = false;
        }
        last = m.log_time;
        if topic == scene::SCENE {
            if c.first_scene.is_none() {
                c.first_scene = Some(m.data.to_vec());
            }
            c.last_scene_time = m.log_time;
            let sc = SceneUpdate::decode(&m.data[..]).unwrap();
            if sc
                .entities
                .iter()
                .any(|e| e.id == "reconstructed" && e.lines.iter().any(|l| l.points.len() >= 2))
            {
                c.scenes_with_curve += 1;
            }
        }
        if topic == scene::TERRAIN {
            c.terrain = Some(m.data.to_vec());
        }
    }
    c
}

/// Points 1 and 3: a lockstep run with `--live --mcap` has the same CSVs
/// as one without, byte for byte; its run.mcap has every channel with the
/// SDK's schemas, one pose, reading and status a tick, one scene every
/// `SCENE_EVERY` ticks, timestamps in order, a decodable scene and
/// terrain; `export-mcap` of the plain run writes the same messages.
#[test]
fn mcap_of_a_lockstep_run_and_the_run_unchanged() {
    let plain_run = lockstep("lvplain", "12", &[]);
    let watched_run = lockstep("lvwatch", "12", &["--live", "127.0.0.1:0", "--mcap"]);
    let (plain, watched) = (&plain_run.out, &watched_run.out);
    for f in [rundir::VEHICLES, rundir::FORMATION] {
        let a = std::fs::read(plain.join(f)).unwrap();
        let b = std::fs::read(watched.join(f)).unwrap();
        assert!(a == b, "{f} differs with --live --mcap");
    }
    assert!(!plain.join("run.mcap").exists());
    let c = read_mcap(&watched.join("run.mcap"));
    let ticks = ticks_on_file(watched);
    let n = 5;
    let want: Vec<(String, &str)> = [
        (scene::TERRAIN.to_string(), "foxglove.Grid"),
        (scene::STATIC_SCENE.to_string(), "foxglove.SceneUpdate"),
        (scene::SCENE.to_string(), "foxglove.SceneUpdate"),
        (scene::FAULTS.to_string(), "foxglove.Log"),
        (scene::STATUS.to_string(), "isofl.Status"),
    ]
    .into_iter()
    .chain((0..n).map(|i| (scene::pose_topic(i), "foxglove.PoseInFrame")))
    .chain((0..n).map(|i| (scene::reading_topic(i), "isofl.Reading")))
    .collect();
    for (topic, schema) in &want {
        let Some((name, enc, msg_enc)) = c.channels.get(topic) else {
            // A channel without messages is not in the stream (faults in a
            // run without faults).
            assert_eq!(
                topic,
                scene::FAULTS,
                "{topic} missing: {:?}",
                c.channels.keys()
            );
            continue;
        };
        assert_eq!(name, schema, "{topic}");
        if schema.starts_with("foxglove.") {
            assert_eq!(
                (enc.as_str(), msg_enc.as_str()),
                ("protobuf", "protobuf"),
                "{topic}"
            );
        } else {
            assert_eq!(
                (enc.as_str(), msg_enc.as_str()),
                ("jsonschema", "json"),
                "{topic}"
            );
        }
    }
    for i in 0..n {
        assert_eq!(c.counts[&scene::pose_topic(i)], ticks.len(), "poses of {i}");
        assert_eq!(
            c.counts[&scene::reading_topic(i)],
            ticks.len(),
            "readings of {i}"
        );
    }
    assert_eq!(c.counts[scene::STATUS], ticks.len());
    let dt = fleet_bridge::export::read_scenario(watched).unwrap().dt;
    let scene_ticks = ticks
        .iter()
        .enumerate()
        .filter(|(k, t)| {
            *k == 0 || ((**t / dt).round() as u64).is_multiple_of(fleet_bridge::SCENE_EVERY)
        })
        .count();
    assert_eq!(c.counts[scene::SCENE], scene_ticks);
    assert_eq!(c.counts[scene::TERRAIN], 1);
    assert!(c.in_order, "timestamps out of order");
    assert!(c.last_scene_time <= scene::nanos(*ticks.last().unwrap()));
    let sc = SceneUpdate::decode(c.first_scene.unwrap().as_slice()).unwrap();
    for i in 0..n {
        assert!(
            sc.entities.iter().any(|e| e.id == format!("vehicle-{i}")),
            "vehicle-{i} not in the scene"
        );
    }
    let g = Grid::decode(c.terrain.unwrap().as_slice()).unwrap();
    assert!(g.column_count > 0 && !g.data.is_empty());

    // export-mcap of the run without --mcap: the same messages.
    let out = export_mcap(plain, &[]);
    assert!(out.status.success(), "{}", out.stderr);
    let e = read_mcap(&plain.join("run.mcap"));
    assert_eq!(e.counts, c.counts);
    assert_eq!(e.channels, c.channels);
}

/// `export-mcap --from bus` reads the bus recording of `--record`: the
/// same channels and message counts as the export from the CSVs, and its
/// scenes also carry the coordinator's reconstructed curve, which the CSVs
/// do not hold. Asking for a recording a run does not have is an error.
#[test]
fn mcap_from_the_bus_recording_has_the_reconstructed_curve() {
    let recorded = lockstep("lvbus", "20", &["--record"]);
    let dir = &recorded.out;
    let export = |from: &str| {
        let out = export_mcap(dir, &["--from", from]);
        assert!(out.status.success(), "--from {from}: {}", out.stderr);
        read_mcap(&dir.join("run.mcap"))
    };
    let csv = export("csv");
    let bus = export("bus");
    assert_eq!(bus.channels, csv.channels);
    assert_eq!(bus.counts, csv.counts);
    assert!(bus.in_order, "timestamps out of order");
    assert_eq!(csv.scenes_with_curve, 0);
    // The fleet meets the isocline about 13 s into this run.
    assert!(
        bus.scenes_with_curve >= 10,
        "{} scenes with a curve of {}",
        bus.scenes_with_curve,
        bus.counts[scene::SCENE]
    );

    let nobus = lockstep("lvnobus", "2", &[]);
    let plain = &nobus.out;
    let out = export_mcap(plain, &["--from", "bus"]);
    assert_eq!(out.status.code(), Some(2), "{}", out.stderr);
    assert!(out.stderr.contains("bus.rec"), "{}", out.stderr);
    assert!(!plain.join("run.mcap").exists());
}

/// A launcher started in the background with stderr read line by line.
struct Background {
    child: Child,
    lines: mpsc::Receiver<String>,
}

/// Starts `launch`, which the caller keeps while it runs (its scratch
/// folder holds the run directory).
fn start(launch: &Launch) -> Background {
    let mut child = launch
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    Background { child, lines: rx }
}

/// The bridge's address, from the launcher's `live: ws://ADDR` line.
fn live_addr(b: &Background) -> String {
    let end = Instant::now() + Duration::from_secs(60);
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match b.lines.recv_timeout(left) {
            Ok(l) => {
                if let Some(rest) = l.strip_prefix("live: ws://") {
                    return rest.split_whitespace().next().unwrap().to_string();
                }
            }
            Err(_) => break,
        }
    }
    panic!("the launcher never said where the bridge listens");
}

type Ws = tungstenite::WebSocket<TcpStream>;

/// The Foxglove WebSocket protocol's subprotocol as the SDK's server
/// negotiates it (the successor of `foxglove.websocket.v1`, the same
/// messages; docs/live.md).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

fn connect(addr: &str) -> Ws {
    use tungstenite::client::IntoClientRequest;
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().unwrap());
    let stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let (ws, resp) = tungstenite::client(req, stream).unwrap();
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some(SUBPROTOCOL)
    );
    ws
}

/// A viewer: the channels the server advertised, and the messages of its
/// subscriptions by topic.
struct Viewer {
    ws: Ws,
    channels: HashMap<String, u64>,
    subs: HashMap<u32, String>,
    got: HashMap<String, Vec<Vec<u8>>>,
}

impl Viewer {
    fn new(addr: &str) -> Self {
        Viewer {
            ws: connect(addr),
            channels: HashMap::new(),
            subs: HashMap::new(),
            got: HashMap::new(),
        }
    }

    /// Reads one message (or times out after 500 ms).
    fn pump(&mut self) {
        match self.ws.read() {
            Ok(tungstenite::Message::Text(t)) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                // A subscription the server refused because it came
                // between a channel's advertisement and the server's note
                // of it (the SDK's order): asked again, as `fleet-bridge
                // view` does.
                let subscribed: HashMap<u64, u32> = self
                    .subs
                    .iter()
                    .filter_map(|(sub, t)| self.channels.get(t).map(|c| (*c, *sub)))
                    .collect();
                if let Some(again) = fleet_bridge::viewer::refused_subscription(&v, &subscribed) {
                    self.ws
                        .send(tungstenite::Message::Text(again.to_string().into()))
                        .unwrap();
                }
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        self.channels.insert(
                            c["topic"].as_str().unwrap().to_string(),
                            c["id"].as_u64().unwrap(),
                        );
                    }
                }
            }
            Ok(tungstenite::Message::Binary(b)) => {
                // opcode 1: message data, u32 subscription id, u64 time.
                if b.first() == Some(&1) && b.len() >= 13 {
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    if let Some(topic) = self.subs.get(&sub) {
                        self.got
                            .entry(topic.clone())
                            .or_default()
                            .push(b[13..].to_vec());
                    }
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("viewer: {e}"),
        }
    }

    /// Waits until `topics` are advertised, then subscribes to them.
    fn subscribe(&mut self, topics: &[String], deadline: Instant) {
        while topics.iter().any(|t| !self.channels.contains_key(t)) {
            assert!(
                Instant::now() < deadline,
                "not advertised: {topics:?} (have {:?})",
                self.channels.keys()
            );
            self.pump();
        }
        let base = self.subs.len() as u32;
        let mut subs = Vec::new();
        for (k, t) in topics.iter().enumerate() {
            let id = base + k as u32 + 1;
            subs.push(serde_json::json!({"id": id, "channelId": self.channels[t]}));
            self.subs.insert(id, t.clone());
        }
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        self.ws
            .send(tungstenite::Message::Text(msg.to_string().into()))
            .unwrap();
    }

    fn count(&self, topic: &str) -> usize {
        self.got.get(topic).map_or(0, Vec::len)
    }
}

/// Point 2: two viewers of a realtime fleet's bridge; the first decodes
/// at least 50 scenes and 50 poses of vehicle 0, the second, connecting
/// late, receives the terrain.
#[test]
fn viewers_of_a_realtime_fleet() {
    // Longer than the test needs (it interrupts the fleet when done): a
    // fleet that ended first would close the viewers' connections while a
    // loaded machine still delivered the first scenes.
    let launch = Launch::new("lvws").loud().mode("realtime").args(&[
        "--duration",
        "300",
        "--speed",
        "2",
        "--live",
        "127.0.0.1:0",
    ]);
    let fleet = launch.fleet_name().to_string();
    let b = start(&launch);
    let addr = live_addr(&b);
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut v1 = Viewer::new(&addr);
    let pose = scene::pose_topic(0);
    v1.subscribe(&[scene::SCENE.to_string(), pose.clone()], deadline);
    while v1.count(scene::SCENE) < 50 || v1.count(&pose) < 50 {
        assert!(
            Instant::now() < deadline,
            "scenes {} poses {}",
            v1.count(scene::SCENE),
            v1.count(&pose)
        );
        v1.pump();
    }
    for m in &v1.got[scene::SCENE] {
        let sc = SceneUpdate::decode(m.as_slice()).unwrap();
        assert!(sc.entities.iter().any(|e| e.id == "vehicle-0"));
    }
    let mut last = None;
    for m in &v1.got[&pose] {
        let p = PoseInFrame::decode(m.as_slice()).unwrap();
        assert_eq!(p.frame_id, scene::FRAME);
        let ts = p.timestamp.unwrap();
        let ns = ts.sec() as u64 * 1_000_000_000 + ts.nsec() as u64;
        assert!(last.is_none_or(|l| ns > l), "pose times must increase");
        last = Some(ns);
    }
    // A late viewer gets the terrain at once, though it was sent long ago.
    let mut v2 = Viewer::new(&addr);
    v2.subscribe(&[scene::TERRAIN.to_string()], deadline);
    while v2.count(scene::TERRAIN) < 1 {
        assert!(Instant::now() < deadline, "the late viewer got no terrain");
        v2.pump();
    }
    let g = Grid::decode(v2.got[scene::TERRAIN][0].as_slice()).unwrap();
    assert!(g.column_count > 0);
    // Both still served.
    let before = v1.count(scene::SCENE);
    while v1.count(scene::SCENE) < before + 5 {
        assert!(Instant::now() < deadline);
        v1.pump();
    }
    drop(v1);
    drop(v2);
    let st = interrupt(b.child, Duration::from_secs(60));
    assert!(st.code().is_some(), "{st}");
    assert!(pids_of(&fleet, "fleet-bridge", None).is_empty());
    assert_nothing_left(&fleet);
}

/// Point 4: the bridge SIGKILLed in the middle of a lockstep run: the run
/// completes with the CSVs of a run without the bridge, and nothing is
/// left; a monitor attached to a fleet that ends exits 0.
#[test]
fn a_killed_bridge_and_an_ending_fleet_leave_the_run_alone() {
    // 40 000 ticks: long enough, on a host that runs 30 000 lockstep ticks
    // a second, for the monitor (which looks every 250 ms) to attach and
    // see the fleet before it ends.
    let plain_run = lockstep("lvkplain", "400", &[]);
    let plain = &plain_run.out;
    let launch = lockstep_run("lvkill", "400", &["--live", "127.0.0.1:0"]);
    let fleet = launch.fleet_name().to_string();
    // The monitor attaches before the fleet exists and waits for it.
    let top = Launch::bare(&["top"])
        .fleet(&fleet)
        .args(&["--wait", "120"])
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let launcher = launch
        .command()
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        wait_for_tick(&fleet, 2000, Duration::from_secs(120)),
        "no tick 2000"
    );
    let bridge = pids_of(&fleet, "fleet-bridge", None)
        .into_iter()
        .filter(|p| {
            std::fs::read(format!("/proc/{p}/cmdline"))
                .is_ok_and(|c| c.split(|b| *b == 0).any(|x| x == b"live"))
        })
        .collect::<Vec<_>>();
    assert_eq!(bridge.len(), 1, "{bridge:?}");
    signal(bridge[0], libc::SIGKILL);
    let st = wait_exit(launcher, DEADLINE);
    assert!(st.code().is_some_and(|c| c == 0 || c == 3), "{st}");
    for f in [rundir::VEHICLES, rundir::FORMATION] {
        let x = std::fs::read(plain.join(f)).unwrap();
        let y = std::fs::read(launch.out_dir().join(f)).unwrap();
        assert!(x == y, "{f} differs after the bridge was killed");
    }
    let top_out = top.wait_with_output().unwrap();
    assert_eq!(
        top_out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&top_out.stderr)
    );
    assert!(String::from_utf8_lossy(&top_out.stdout).contains("vehicle-4"));
    assert_nothing_left(&fleet);
}

/// Point 5: `top` drawn off screen from a live fleet shows the five
/// vehicles, their states, the phase and the tick rate.
#[test]
fn top_draws_a_live_fleet() {
    let launch = Launch::new("lvtop")
        .mode("realtime")
        .args(&["--duration", "40"]);
    let fleet = launch.fleet_name().to_string();
    let b = start(&launch);
    assert!(wait_for_tick(&fleet, 50, Duration::from_secs(120)));
    let mut m = fleet_bridge::top::Monitor::new(&fleet).unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let snap = loop {
        let s = m.poll();
        if s.vehicles.len() == 5
            && s.ticks_per_s.is_some_and(|r| r > 0.0)
            && s.phase.is_some()
            && s.vehicles.iter().all(|v| v.last_message.is_some())
        {
            break s;
        }
        assert!(Instant::now() < deadline, "incomplete: {s:?}");
        // The monitor's own refresh: it reads what arrived since.
        std::thread::sleep(Duration::from_millis(250)); // sync-ok: the monitor polls at its own pace
    };
    let text = fleet_bridge::top::render_to_string(&snap, 110, 30);
    for i in 0..5 {
        assert!(text.contains(&format!("vehicle-{i}")), "{text}");
    }
    assert!(text.contains("ticks/s"), "{text}");
    assert!(text.contains(snap.phase.unwrap()), "{text}");
    let states: BTreeSet<&str> = snap.vehicles.iter().map(|v| v.state).collect();
    for st in states {
        assert!(text.contains(st), "{st}: {text}");
    }
    for p in ["world", "coordinator", "vehicle-0"] {
        assert!(snap.processes.iter().any(|r| r.name == p && r.alive), "{p}");
    }
    m.detach();
    let st = interrupt(b.child, Duration::from_secs(60));
    assert!(st.code().is_some(), "{st}");
    assert_nothing_left(&fleet);
}

/// Point 6: `--live` on a port in use, or an address that does not parse:
/// one line, exit 2, no run directory, nothing left.
#[test]
fn bad_live_addresses_are_one_line_and_exit_2() {
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = busy.local_addr().unwrap().port();
    let in_use = format!("127.0.0.1:{port}");
    for (k, addr) in [in_use.as_str(), "nonsense:1", "127.0.0.1:70000", "1.2.3"]
        .iter()
        .enumerate()
    {
        let f = Launch::new(&format!("lvbad{k}"))
            .args(&["--live", addr])
            .deadline(DEADLINE)
            .run();
        let (fleet, out) = (&f.fleet, &f.out);
        assert_eq!(f.status.code(), Some(2), "{addr}: {}", f.stderr);
        let lines: Vec<&str> = f.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{addr}: {}", f.stderr);
        assert!(lines[0].starts_with("error: --live"), "{}", lines[0]);
        assert!(!out.exists(), "{addr}: the run directory was created");
        assert!(pids_of(fleet, "fleet-bridge", None).is_empty());
        assert_nothing_left(fleet);
    }
    drop(busy);
}
