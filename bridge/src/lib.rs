//! Watching a fleet: the Foxglove channels of a run ([`scene`]), written to
//! an MCAP file ([`export`]) or served live over the Foxglove WebSocket
//! protocol ([`live`]), the same run as ROS 2 messages in a rosbag2
//! directory ([`ros2`]), and a terminal monitor ([`top`]). Everything here
//! only reads the fleet (docs/live.md).

pub mod export;
pub mod live;
pub mod ros2;
pub mod scene;
pub mod top;
pub mod viewer;

/// The SDK, for readers of what the bridge writes (its message types).
pub use foxglove;

use foxglove::messages::{log, Grid, Log, PoseInFrame, SceneUpdate};
use foxglove::{Channel, Context, RawChannel, Schema, SinkId};
use scene::{Status, VehicleState};
use std::sync::Arc;

/// The scene is sent once every this many ticks (the poses, readings and
/// the status every tick).
pub const SCENE_EVERY: u64 = 10;

/// Every channel of a fleet of `vehicles` vehicles on one context.
#[derive(Debug)]
pub struct Channels {
    pub terrain: Channel<Grid>,
    pub static_scene: Channel<SceneUpdate>,
    pub scene: Channel<SceneUpdate>,
    pub poses: Vec<Channel<PoseInFrame>>,
    pub readings: Vec<Arc<RawChannel>>,
    pub status: Arc<RawChannel>,
    pub faults: Channel<Log>,
    pub log: Channel<Log>,
}

fn json_channel(
    ctx: &Arc<Context>,
    topic: &str,
    name: &str,
    schema: &'static str,
) -> Arc<RawChannel> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.as_bytes()))
        .build_raw()
        .expect("a topic of its own on a fresh context")
}

impl Channels {
    pub fn new(ctx: &Arc<Context>, vehicles: usize) -> Self {
        Channels {
            terrain: ctx.channel_builder(scene::TERRAIN).build(),
            static_scene: ctx.channel_builder(scene::STATIC_SCENE).build(),
            scene: ctx.channel_builder(scene::SCENE).build(),
            poses: (0..vehicles)
                .map(|i| ctx.channel_builder(scene::pose_topic(i)).build())
                .collect(),
            readings: (0..vehicles)
                .map(|i| {
                    json_channel(
                        ctx,
                        &scene::reading_topic(i),
                        "isofl.Reading",
                        scene::READING_SCHEMA,
                    )
                })
                .collect(),
            status: json_channel(ctx, scene::STATUS, "isofl.Status", scene::STATUS_SCHEMA),
            faults: ctx.channel_builder(scene::FAULTS).build(),
            log: ctx.channel_builder(scene::LOG).build(),
        }
    }
}

/// The static scene: the terrain grid and the true isocline.
#[derive(Debug)]
pub struct StaticScene {
    pub grid: Grid,
    pub scene: SceneUpdate,
}

impl StaticScene {
    pub fn new(terrain: &fleet_world::terrain::Terrain, level: f64) -> Self {
        let truth = fleet_world::metrics::TrueIsocline::extract(terrain, level);
        StaticScene {
            grid: scene::terrain_grid(terrain),
            scene: scene::static_scene(truth.lines(), level),
        }
    }

    /// Sends it at `t_ns` to every sink, or to `sink` only.
    pub fn send(&self, ch: &Channels, t_ns: u64, sink: Option<SinkId>) {
        let meta = foxglove::PartialMetadata::with_log_time(t_ns);
        ch.terrain.log_with_meta_to_sink(&self.grid, meta, sink);
        ch.static_scene
            .log_with_meta_to_sink(&self.scene, meta, sink);
    }
}

/// Turns ticks into messages: keeps the centre's path and the vehicles'
/// liveness (a vehicle that dies is a fault).
#[derive(Debug)]
pub struct Emitter {
    pub path: Vec<[f64; 2]>,
    alive: Vec<Option<bool>>,
    pub scale: f64,
    last_scene: Option<u64>,
    /// Messages sent per topic kind (for tests and the bridge's log).
    pub scenes: u64,
    pub ticks: u64,
}

impl Emitter {
    pub fn new(vehicles: usize, scale: f64) -> Self {
        Emitter {
            path: Vec::new(),
            alive: vec![None; vehicles],
            scale,
            last_scene: None,
            scenes: 0,
            ticks: 0,
        }
    }

    /// One tick. `every`: send the scene on ticks that are multiples of it
    /// (and on the first tick seen), 1 for every tick.
    pub fn tick(
        &mut self,
        ch: &Channels,
        tick: u64,
        t: f64,
        vehicles: &[VehicleState],
        status: Option<&Status>,
        every: u64,
    ) {
        let ns = scene::nanos(t);
        self.ticks += 1;
        for v in vehicles {
            if let Some(p) = ch.poses.get(v.id) {
                p.log_with_time(&scene::vehicle_pose(t, v), ns);
            }
            if let Some(r) = ch.readings.get(v.id) {
                r.log_with_meta(
                    &scene::reading_json(t, v),
                    foxglove::PartialMetadata::with_log_time(ns),
                );
            }
            if let Some(prev) = self.alive.get_mut(v.id) {
                match (*prev, v.alive) {
                    (Some(true), false) => ch.faults.log_with_time(
                        &scene::log_line(
                            t,
                            log::Level::Error,
                            "faults",
                            format!("vehicle-{} lost at t = {t:.2} s (tick {tick})", v.id),
                        ),
                        ns,
                    ),
                    (Some(false), true) => ch.faults.log_with_time(
                        &scene::log_line(
                            t,
                            log::Level::Warning,
                            "faults",
                            format!("vehicle-{} back at t = {t:.2} s (tick {tick})", v.id),
                        ),
                        ns,
                    ),
                    _ => {}
                }
                *prev = Some(v.alive);
            }
        }
        if let Some(s) = status {
            ch.status.log_with_meta(
                &scene::status_json(s),
                foxglove::PartialMetadata::with_log_time(ns),
            );
        }
        let due = self.last_scene.is_none() || every <= 1 || tick.is_multiple_of(every);
        if due && self.last_scene != Some(tick) {
            if let Some(c) = status.and_then(|s| s.centre) {
                scene::push_path(&mut self.path, c, scene::PATH_POINTS);
            }
            ch.scene.log_with_time(
                &scene::tick_scene(t, vehicles, status, &self.path, self.scale),
                ns,
            );
            self.last_scene = Some(tick);
            self.scenes += 1;
        }
    }
}

/// The vehicles of a truth frame, as the scene shows them.
pub fn vehicles_of(f: &fleet_bus::msg::TruthFrame) -> Vec<VehicleState> {
    let n = (f.n as usize).min(f.vehicles.len());
    f.vehicles[..n]
        .iter()
        .enumerate()
        .map(|(id, v)| VehicleState {
            id,
            x: v.x,
            y: v.y,
            theta: v.theta,
            v: v.v,
            omega: v.omega,
            reading: v.value(),
            alive: v.alive(),
        })
        .collect()
}

/// The coordinator's status message as the scene shows it, with the
/// centre's true distance to the isocline.
pub fn status_of(
    s: &fleet_bus::msg::StatusMsg,
    dt: f64,
    truth: &fleet_world::metrics::TrueIsocline,
) -> Status {
    let n = (s.n_active as usize).min(s.active.len());
    let c = s.centroid;
    let curve_len = (s.curve_len as usize).min(s.curve.len());
    Status {
        tick: s.tick,
        t: s.tick as f64 * dt,
        phase: s.phase,
        active: s.active[..n].to_vec(),
        centre: (c[0].is_finite() && c[1].is_finite()).then_some(c),
        desired: (s.desired[0].is_finite() && s.desired[1].is_finite()).then_some(s.desired),
        distance: Some(truth.index.distance(fleet_common::geom::v2(c[0], c[1])))
            .filter(|d| d.is_finite()),
        radius: Some(s.radius).filter(|r| r.is_finite() && *r > 0.0),
        field_at_centre: (s.flags & fleet_bus::msg::StatusMsg::HAS_FIELD != 0)
            .then_some(s.field_at_centre),
        isocline_found: s.isocline_found(),
        curve: s.curve[..curve_len].to_vec(),
    }
}
