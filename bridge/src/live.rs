//! The bridge process: reads the fleet's truth and status services (quiet
//! subscribers: no publisher ever waits for it or wakes it) and serves
//! what it reads over the Foxglove WebSocket protocol.
//!
//! It polls every [`POLL`]: each poll sends the newest tick it found, so a
//! viewer sees at most 1 / POLL frames a second whatever the fleet's tick
//! rate (the fleet's samples it missed were overwritten in its buffers,
//! never held back). A viewer that subscribes to the terrain or the static
//! scene gets them at once, however late it connects.

use crate::scene;
use crate::{Channels, Emitter, StaticScene};
use fleet_bus::ipc::{self, Fleet};
use fleet_bus::msg::{StatusMsg, TruthFrame};
use foxglove::messages::log;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::SinkId;
use std::io::{Read, Seek, SeekFrom};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How often the bridge reads the fleet.
pub const POLL: Duration = Duration::from_millis(20);

/// The bridge's node name in the fleet.
pub const NODE: &str = "bridge";

/// The line the bridge prints on stdout once it listens (the launcher
/// waits for it).
pub const READY: &str = "listening on";

/// What the bridge is asked to do.
#[derive(Debug, Clone)]
pub struct Options {
    pub fleet: String,
    pub addr: SocketAddr,
    /// The run directory: its scenario (the terrain), its process logs.
    pub run_dir: PathBuf,
    /// Exit when this process is gone (the launcher).
    pub parent: Option<u32>,
}

/// Parses `--live`'s address: `HOST:PORT` or `PORT` (on 127.0.0.1).
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    if let Ok(p) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], p)));
    }
    s.parse::<SocketAddr>().map_err(|_| {
        format!(
            "--live {s}: expected HOST:PORT or PORT with a numeric address, e.g. 127.0.0.1:8765"
        )
    })
}

/// Subscriptions to the static channels not yet answered.
#[derive(Default)]
struct Late {
    pending: Mutex<Vec<SinkId>>,
}

impl ServerListener for Late {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == scene::TERRAIN || channel.topic() == scene::STATIC_SCENE {
            if let Some(sink) = client.sink_id() {
                if let Ok(mut p) = self.pending.lock() {
                    if !p.contains(&sink) {
                        p.push(sink);
                    }
                }
            }
        }
    }
}

/// New lines of the run directory's process logs.
struct LogTail {
    dir: PathBuf,
    offsets: std::collections::HashMap<PathBuf, u64>,
    last_scan: Option<Instant>,
}

impl LogTail {
    fn new(dir: &Path) -> Self {
        LogTail {
            dir: dir.to_path_buf(),
            offsets: Default::default(),
            last_scan: None,
        }
    }

    /// `(process, line)` for every line written since the last call (read
    /// at most every 200 ms).
    fn poll(&mut self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if self
            .last_scan
            .is_some_and(|t| t.elapsed() < Duration::from_millis(200))
        {
            return out;
        }
        self.last_scan = Some(Instant::now());
        let Ok(rd) = std::fs::read_dir(&self.dir) else {
            return out;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.extension().is_none_or(|x| x != "log") {
                continue;
            }
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let off = self.offsets.entry(p.clone()).or_insert(0);
            let Ok(mut f) = std::fs::File::open(&p) else {
                continue;
            };
            if f.seek(SeekFrom::Start(*off)).is_err() {
                continue;
            }
            let mut buf = Vec::new();
            if f.take(1 << 20).read_to_end(&mut buf).is_err() {
                continue;
            }
            // Whole lines only; the rest waits for its newline.
            let Some(end) = buf.iter().rposition(|b| *b == b'\n') else {
                continue;
            };
            *off += end as u64 + 1;
            for line in String::from_utf8_lossy(&buf[..end]).lines() {
                if !line.trim().is_empty() {
                    out.push((name.clone(), line.to_string()));
                }
            }
        }
        out
    }
}

fn level_of(line: &str) -> log::Level {
    if line.contains("ERROR") {
        log::Level::Error
    } else if line.contains("WARN") {
        log::Level::Warning
    } else if line.contains("DEBUG") || line.contains("TRACE") {
        log::Level::Debug
    } else {
        log::Level::Info
    }
}

/// Whether process `pid` exists (a bridge's launcher).
pub fn alive(pid: u32) -> bool {
    // SAFETY: kill(2) with signal 0 only checks that the process exists.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

/// Waits for the scenario of the run in `run_dir` (the launcher writes it
/// when the run starts); `None` when the `parent` went away or a stop was
/// asked first. Every bridge (Foxglove, ROS 2) starts with it.
pub fn wait_scenario(
    run_dir: &Path,
    parent: Option<u32>,
) -> Option<fleet_common::scenario::Scenario> {
    let mut warned = false;
    loop {
        if ipc::termination_requested() || parent.is_some_and(|p| !alive(p)) {
            return None;
        }
        match crate::export::read_scenario(run_dir) {
            Ok(sc) => return Some(sc),
            Err(e) => {
                if !warned && run_dir.join(fleet_common::rundir::SCENARIO).exists() {
                    tracing::warn!(error = %e, "the run's scenario is not readable yet");
                    warned = true;
                }
            }
        }
        std::thread::sleep(POLL); // sync-ok: polling for a file another process writes, until told to stop
    }
}

/// Runs the bridge until SIGTERM or SIGINT, or until its parent is gone.
/// Errors are one line (a port in use, the fleet's name).
pub fn run(o: &Options, ready: impl FnOnce(u16)) -> Result<(), String> {
    let fleet = Fleet::new(&o.fleet).map_err(|e| e.to_string())?;
    let ctx = foxglove::Context::new();
    let late = Arc::new(Late::default());
    let server = ctx
        .websocket_server()
        .name(format!("isocline-fleet {}", o.fleet))
        .bind(o.addr.ip().to_string(), o.addr.port())
        .listener(late.clone())
        .start_blocking()
        .map_err(|e| format!("--live {}: {e}", o.addr))?;
    ready(server.port());
    let node = fleet.node(NODE).map_err(|e| e.to_string())?;
    let result = serve(o, &ctx, &node, &late);
    drop(node);
    // The launcher removes the fleet's domain after its own node; if the
    // bridge outlived it, it does.
    fleet.remove_domain_if_unused();
    server.stop().wait_blocking();
    result
}

fn serve(
    o: &Options,
    ctx: &Arc<foxglove::Context>,
    node: &ipc::FleetNode,
    late: &Late,
) -> Result<(), String> {
    let Some(sc) = wait_scenario(&o.run_dir, o.parent) else {
        return Ok(());
    };
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, &o.run_dir)
        .map_err(|e| format!("terrain: {e}"))?;
    let truth = fleet_world::metrics::TrueIsocline::extract(&terrain, sc.level);
    let stat = StaticScene::new(&terrain, sc.level);
    let ch = Channels::new(ctx, sc.vehicles);
    stat.send(&ch, 0, None);
    let mut truth_sub = node
        .quiet_subscriber::<TruthFrame>(&ipc::TRUTH)
        .map_err(|e| e.to_string())?;
    let mut status_sub = node
        .quiet_subscriber::<StatusMsg>(&ipc::STATUS)
        .map_err(|e| e.to_string())?;
    let mut em = Emitter::new(sc.vehicles, sc.formation.radius);
    let mut logs = LogTail::new(&o.run_dir);
    let mut last_tick: Option<u64> = None;
    let mut last_status: Option<StatusMsg> = None;
    let mut last_ns = 0u64;
    while !ipc::termination_requested() && o.parent.is_none_or(alive) {
        let mut newest: Option<TruthFrame> = None;
        let _ = truth_sub.drain(|f, _| {
            if newest.is_none_or(|n| f.tick >= n.tick) {
                newest = Some(*f);
            }
        });
        let _ = status_sub.drain(|s, _| {
            if last_status.is_none_or(|l| s.tick >= l.tick) {
                last_status = Some(*s);
            }
        });
        if let Some(f) = newest.filter(|f| last_tick.is_none_or(|l| f.tick > l)) {
            let t = f.tick as f64 * sc.dt;
            let vehicles = crate::vehicles_of(&f);
            let status = last_status
                .as_ref()
                .map(|s| crate::status_of(s, sc.dt, &truth));
            em.tick(&ch, f.tick, t, &vehicles, status.as_ref(), 1);
            last_tick = Some(f.tick);
            last_ns = scene::nanos(t);
        }
        let pending: Vec<SinkId> = late
            .pending
            .lock()
            .map(|mut p| std::mem::take(&mut *p))
            .unwrap_or_default();
        for sink in pending {
            stat.send(&ch, last_ns, Some(sink));
        }
        for (name, line) in logs.poll() {
            let t = last_ns as f64 / 1e9;
            ch.log
                .log_with_time(&scene::log_line(t, level_of(&line), &name, line), last_ns);
        }
        std::thread::sleep(POLL); // sync-ok: the bridge reads at its own pace; the fleet never waits for it
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_or_say_what_is_expected() {
        assert_eq!(
            parse_addr("127.0.0.1:9000").unwrap(),
            "127.0.0.1:9000".parse().unwrap()
        );
        assert_eq!(parse_addr("9001").unwrap().port(), 9001);
        assert_eq!(parse_addr("[::1]:9002").unwrap().port(), 9002);
        for bad in ["localhost:x", "1.2.3:4", "", "999999", "host"] {
            let e = parse_addr(bad).unwrap_err();
            assert!(e.contains("HOST:PORT") && !e.contains('\n'), "{e}");
        }
    }
}
