//! Reading the bus and publishing on DDS. Each topic of
//! `fleet_bridge::ros2::topics` gets a ROS 2 publisher (DDS topic
//! `rt<name>`, type `pkg::msg::dds_::Type_`) with the topic's QoS; each
//! message is the CDR of the rosbag2 export, handed to the DDS writer as it
//! is.

use fleet_bridge::live::{alive, wait_scenario};
use fleet_bridge::ros2::{self, Out, Qos, Ros2Scene};
use fleet_bus::ipc::{self, Fleet};
use fleet_bus::msg::{StatusMsg, TruthFrame};
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions};
use ros2_client::{Publisher, QosProfile};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How often the bridge reads the fleet (the truth service keeps four
/// ticks for it: at 100 ticks a second it reads every tick while it is
/// never more than 40 ms late).
pub(crate) const POLL: Duration = Duration::from_millis(10);

/// At most this many ticks a second of wall time are published: every
/// tick of a realtime fleet at up to 2.5 times real time (10 ms ticks),
/// samples of a faster one; a lockstep fleet is not slowed by a bridge
/// busy with every one of its thousands of ticks a second.
pub(crate) const MAX_TICKS_PER_S: f64 = 250.0;

/// A token bucket of ticks: `rate` a second, at most one second's worth.
#[derive(Debug)]
struct Budget {
    rate: f64,
    tokens: f64,
    at: Instant,
}

impl Budget {
    fn new(rate: f64, now: Instant) -> Self {
        Budget {
            rate,
            tokens: rate,
            at: now,
        }
    }

    /// How many of `n` ticks may go now (taking them).
    fn take(&mut self, n: usize, now: Instant) -> usize {
        let dt = now.saturating_duration_since(self.at).as_secs_f64();
        self.at = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.rate);
        let k = (self.tokens.floor().max(0.0) as usize).min(n);
        self.tokens -= k as f64;
        k
    }
}

/// The bridge's node name in the fleet's bus and on ROS 2.
pub(crate) const NODE: &str = "ros2_bridge";

/// The line printed once the publishers exist (the launcher waits for it).
pub(crate) const READY: &str = "publishing on ROS 2 domain";

#[derive(Debug, Clone)]
pub(crate) struct Options {
    pub(crate) fleet: String,
    pub(crate) run_dir: PathBuf,
    pub(crate) domain: u16,
    pub(crate) parent: Option<u32>,
}

/// A message already in CDR: serialised as its bytes, nothing added (a
/// tuple of bytes has no length in CDR, and its alignment is 1).
#[derive(Debug, Clone)]
pub(crate) struct Raw(pub(crate) Vec<u8>);

impl serde::Serialize for Raw {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(self.0.len())?;
        for b in &self.0 {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

fn profile(q: Qos) -> QosProfile {
    let durability = if q.latched {
        ros2_client::qos::Durability::TransientLocal
    } else {
        ros2_client::qos::Durability::Volatile
    };
    QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::Fail)
        .durability(durability)
        .history(ros2_client::qos::History::KeepLast {
            depth: q.depth as usize,
        })
}

/// `pkg/msg/Type` as ros2-client names it.
fn type_name(ty: &str) -> MessageTypeName {
    let mut p = ty.split('/');
    let pkg = p.next().unwrap_or_default();
    let name = p.next_back().unwrap_or_default();
    MessageTypeName::new(pkg, name)
}

/// Every topic's publisher on `node`.
fn publishers(
    node: &mut ros2_client::Node,
    topics: &[ros2::Topic],
) -> Result<Vec<Publisher<Raw>>, String> {
    topics
        .iter()
        .map(|t| {
            let name = t.name.trim_start_matches('/');
            let (ns, base) = match name.rsplit_once('/') {
                Some((ns, base)) => (format!("/{ns}"), base),
                None => ("/".to_string(), name),
            };
            let n = Name::new(&ns, base).map_err(|e| format!("{}: {e:?}", t.name))?;
            let qos = profile(t.qos);
            let topic = node
                .create_topic(&n, type_name(t.ty), &qos)
                .map_err(|e| format!("{}: {e:?}", t.name))?;
            node.create_publisher::<Raw>(&topic, Some(qos))
                .map_err(|e| format!("{}: {e:?}", t.name))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_passes_its_rate_and_keeps_no_more_than_a_second() {
        let t0 = Instant::now();
        let mut b = Budget::new(100.0, t0);
        assert_eq!(b.take(1000, t0), 100, "one second's worth at first");
        assert_eq!(b.take(5, t0), 0);
        assert_eq!(b.take(5, t0 + Duration::from_millis(30)), 3);
        assert_eq!(b.take(1000, t0 + Duration::from_secs(60)), 100);
        let mut b = Budget::new(100.0, t0);
        b.take(100, t0);
        let mut sent = 0;
        for k in 1..=200 {
            sent += b.take(1, t0 + Duration::from_millis(10 * k));
        }
        assert_eq!(sent, 200, "a tick every 10 ms all goes");
    }
}

/// Counts of what was published and dropped.
#[derive(Debug, Default)]
struct Counts {
    ticks: u64,
    sent: u64,
    failed: u64,
}

fn send(pubs: &[Publisher<Raw>], msgs: Vec<Out>, c: &mut Counts) {
    for m in msgs {
        // The CDR without its 4-byte encapsulation header, which the DDS
        // writer adds (CDR_LE).
        let body = m.data[fleet_bridge::ros2::cdr::CDR_LE.len()..].to_vec();
        match pubs[m.topic].publish(Raw(body)) {
            Ok(()) => c.sent += 1,
            Err(_) => c.failed += 1,
        }
    }
}

/// Runs until SIGTERM or SIGINT, or until the parent is gone.
pub(crate) fn run(o: &Options, ready: impl FnOnce()) -> Result<(), String> {
    let fleet = Fleet::new(&o.fleet).map_err(|e| e.to_string())?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(o.domain))
        .map_err(|e| format!("ROS 2 domain {}: {e:?}", o.domain))?;
    let name = NodeName::new("/", NODE).map_err(|e| format!("{e:?}"))?;
    let mut ros = ctx
        .new_node(name, NodeOptions::new())
        .map_err(|e| format!("ROS 2 node: {e:?}"))?;
    let node = fleet.node(NODE).map_err(|e| e.to_string())?;
    // Ready before the run's scenario exists: the launcher starts the
    // fleet (which writes it) once the bridge is up.
    ready();
    let result = serve(o, &mut ros, &node);
    drop(node);
    fleet.remove_domain_if_unused();
    result
}

fn serve(o: &Options, ros: &mut ros2_client::Node, node: &ipc::FleetNode) -> Result<(), String> {
    let Some(sc) = wait_scenario(&o.run_dir, o.parent) else {
        return Ok(());
    };
    let terrain = fleet_world::terrain::load_terrain(&sc.terrain, &o.run_dir)
        .map_err(|e| format!("terrain: {e}"))?;
    let truth = fleet_world::metrics::TrueIsocline::extract(&terrain, sc.level);
    let pubs = publishers(ros, &ros2::topics(sc.vehicles))?;
    let mut truth_sub = node
        .quiet_subscriber::<TruthFrame>(&ipc::TRUTH)
        .map_err(|e| e.to_string())?;
    let mut status_sub = node
        .quiet_subscriber::<StatusMsg>(&ipc::STATUS)
        .map_err(|e| e.to_string())?;
    let mut counts = Counts::default();
    send(
        &pubs,
        ros2::static_messages(&terrain, sc.level),
        &mut counts,
    );
    let mut scene = Ros2Scene::new(sc.formation.radius);
    let mut last_tick: Option<u64> = None;
    let mut last_status: Option<StatusMsg> = None;
    let mut budget = Budget::new(MAX_TICKS_PER_S, Instant::now());
    while !ipc::termination_requested() && o.parent.is_none_or(alive) {
        let mut frames: Vec<TruthFrame> = Vec::new();
        let _ = truth_sub.drain(|f, _| {
            if f.flags & TruthFrame::STOP == 0 && last_tick.is_none_or(|l| f.tick > l) {
                frames.push(*f);
            }
        });
        let _ = status_sub.drain(|s, _| {
            if last_status.is_none_or(|l| s.tick >= l.tick) {
                last_status = Some(*s);
            }
        });
        frames.sort_by_key(|f| f.tick);
        frames.dedup_by_key(|f| f.tick);
        // The newest ticks the budget allows; the rest are skipped, as the
        // bus would have overwritten them.
        let keep = budget.take(frames.len(), Instant::now());
        if let Some(f) = frames.last() {
            if keep < frames.len() {
                last_tick = Some(f.tick);
            }
        }
        for f in &frames[frames.len() - keep..] {
            let t = f.tick as f64 * sc.dt;
            let vehicles = fleet_bridge::vehicles_of(f);
            let status = last_status
                .as_ref()
                .map(|s| fleet_bridge::status_of(s, sc.dt, &truth));
            let msgs = scene.tick(
                f.tick,
                t,
                &vehicles,
                status.as_ref(),
                fleet_bridge::SCENE_EVERY,
            );
            send(&pubs, msgs, &mut counts);
            counts.ticks += 1;
            last_tick = Some(f.tick);
        }
        std::thread::sleep(POLL); // sync-ok: the bridge reads at its own pace; the fleet never waits for it
    }
    tracing::info!(
        ticks = counts.ticks,
        sent = counts.sent,
        failed = counts.failed,
        "ROS 2 bridge stopped"
    );
    Ok(())
}
