//! The fleet as ROS 2 topics (docs/ros2.md): the topics, their standard
//! types and QoS, and each message as little-endian CDR, built from the
//! same plain values as the Foxglove scene. A rosbag2 directory holds them
//! ([`bag`]); the same bytes can go over DDS.
//!
//! Every message is in the frame `map` (x east, y north, z up, in the
//! terrain's units: metres for grids) or a vehicle's `vehicle_<i>/base_link`
//! (x forward, z up). Times are simulated time from the epoch.

pub mod bag;
pub mod cdr;
pub mod defs;
mod msgs;

use crate::scene::{self, Status, VehicleState};
use fleet_world::contour::Polyline;
use fleet_world::terrain::Terrain;
pub use msgs::*;

/// How a topic's messages are offered. Every topic is reliable with
/// automatic liveliness and keeps the last `depth` messages; a latched
/// topic (the terrain, the true isocline) is transient-local, so that a
/// subscriber that comes late gets it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub latched: bool,
    pub depth: u32,
}

impl Qos {
    /// Reliable, volatile, keep last 10: what a ROS 2 subscriber asks by
    /// default.
    pub const DEFAULT: Qos = Qos {
        latched: false,
        depth: 10,
    };
    /// Reliable, transient local, keep last 1 (a "latched" map topic).
    pub const LATCHED: Qos = Qos {
        latched: true,
        depth: 1,
    };
}

/// One topic: its name, `package/msg/Type` and QoS.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic {
    pub name: String,
    pub ty: &'static str,
    pub qos: Qos,
}

pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
pub const FLOAT64: &str = "std_msgs/msg/Float64";
pub const PATH: &str = "nav_msgs/msg/Path";
pub const MARKER_ARRAY: &str = "visualization_msgs/msg/MarkerArray";
pub const OCCUPANCY_GRID: &str = "nav_msgs/msg/OccupancyGrid";
pub const DIAGNOSTIC_ARRAY: &str = "diagnostic_msgs/msg/DiagnosticArray";
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// The fixed topics, in the order of [`topics`]; then three per vehicle.
pub const TERRAIN: usize = 0;
pub const STATIC_SCENE: usize = 1;
pub const TF: usize = 2;
pub const SCENE: usize = 3;
pub const PATH_TOPIC: usize = 4;
pub const DIAGNOSTICS: usize = 5;
const FIXED: usize = 6;

/// Index in [`topics`] of vehicle `i`'s pose (its odometry and reading follow).
pub fn pose_index(i: usize) -> usize {
    FIXED + 3 * i
}

/// `vehicle_<i>`: a ROS 2 name token may not start with a digit.
pub fn vehicle_ns(i: usize) -> String {
    format!("vehicle_{i}")
}

/// `vehicle_<i>/base_link`.
pub fn base_link(i: usize) -> String {
    format!("vehicle_{i}/base_link")
}

/// Every topic of a fleet of `vehicles` vehicles.
pub fn topics(vehicles: usize) -> Vec<Topic> {
    let t = |name: &str, ty, qos| Topic {
        name: name.into(),
        ty,
        qos,
    };
    let mut v = vec![
        t("/terrain", OCCUPANCY_GRID, Qos::LATCHED),
        t("/scene/static", MARKER_ARRAY, Qos::LATCHED),
        t("/tf", TF_MESSAGE, Qos::DEFAULT),
        t("/scene", MARKER_ARRAY, Qos::DEFAULT),
        t("/formation/path", PATH, Qos::DEFAULT),
        t("/diagnostics", DIAGNOSTIC_ARRAY, Qos::DEFAULT),
    ];
    for i in 0..vehicles {
        let ns = vehicle_ns(i);
        v.push(t(&format!("/{ns}/pose"), POSE_STAMPED, Qos::DEFAULT));
        v.push(t(&format!("/{ns}/odom"), ODOMETRY, Qos::DEFAULT));
        v.push(t(&format!("/{ns}/reading"), FLOAT64, Qos::DEFAULT));
    }
    v
}

/// One message: the index of its topic in [`topics`], its time (ns) and
/// its CDR bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Out {
    pub topic: usize,
    pub t_ns: u64,
    pub data: Vec<u8>,
}

/// The messages sent once, at t = 0: the terrain and the true isocline.
pub fn static_messages(terrain: &Terrain, level: f64) -> Vec<Out> {
    let truth = fleet_world::metrics::TrueIsocline::extract(terrain, level);
    let b = terrain.bounds();
    let width = 0.003 * (b.max.x - b.min.x).max(b.max.y - b.min.y);
    vec![
        Out {
            topic: TERRAIN,
            t_ns: 0,
            data: occupancy_grid(&scene::terrain_samples(terrain)),
        },
        Out {
            topic: STATIC_SCENE,
            t_ns: 0,
            data: static_markers(truth.lines(), level, width),
        },
    ]
}

/// Turns ticks into messages, keeping the centre's path.
#[derive(Debug)]
pub struct Ros2Scene {
    pub path: Vec<[f64; 2]>,
    pub scale: f64,
    last_scene: Option<u64>,
}

impl Ros2Scene {
    /// `scale`: the size of the markers (the formation radius is a good one).
    pub fn new(scale: f64) -> Self {
        Ros2Scene {
            path: Vec::new(),
            scale,
            last_scene: None,
        }
    }

    /// One tick's messages: every vehicle's pose, odometry and reading (a
    /// vehicle that read nothing has no reading), the transforms, the
    /// diagnostics; and on ticks that are multiples of `every` (and the
    /// first) the scene's markers and the centre's path.
    pub fn tick(
        &mut self,
        tick: u64,
        t: f64,
        vehicles: &[VehicleState],
        status: Option<&Status>,
        every: u64,
    ) -> Vec<Out> {
        let ns = scene::nanos(t);
        let out = |topic, data| Out {
            topic,
            t_ns: ns,
            data,
        };
        let mut v = Vec::with_capacity(3 * vehicles.len() + 4);
        for s in vehicles {
            v.push(out(pose_index(s.id), pose_stamped(t, s)));
            v.push(out(pose_index(s.id) + 1, odometry(t, s)));
            if let Some(r) = s.reading {
                v.push(out(pose_index(s.id) + 2, float64(r)));
            }
        }
        v.push(out(TF, tf_message(t, vehicles)));
        v.push(out(DIAGNOSTICS, diagnostics(t, vehicles, status)));
        let due = self.last_scene.is_none() || every <= 1 || tick.is_multiple_of(every);
        if due && self.last_scene != Some(tick) {
            if let Some(c) = status.and_then(|s| s.centre) {
                scene::push_path(&mut self.path, c, scene::PATH_POINTS);
            }
            v.push(out(SCENE, tick_markers(t, vehicles, status, self.scale)));
            v.push(out(PATH_TOPIC, path(t, &self.path)));
            self.last_scene = Some(tick);
        }
        v
    }
}

/// The true isocline's pieces as line strips `width` wide (namespace
/// `isocline`) and a label with the level.
pub fn static_markers(lines: &[Polyline], level: f64, width: f64) -> Vec<u8> {
    let white = [1.0, 1.0, 1.0, 1.0];
    let mut ms: Vec<Marker> = lines
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let mut pts: Vec<[f64; 3]> = l.points.iter().map(|p| [p.x, p.y, 1.0]).collect();
            if l.closed {
                pts.extend(pts.first().copied());
            }
            Marker::line("isocline", k as i32, pts, width, white)
        })
        .collect();
    if let Some(p) = lines.iter().flat_map(|l| l.points.first()).next() {
        ms.push(Marker::text(
            "isocline_label",
            0,
            [p.x, p.y, 2.0],
            format!("isocline c = {level}"),
            white,
        ));
    }
    marker_array(0.0, &ms)
}

/// The scene of one tick: a DELETEALL, then the polygon of the live
/// vehicles (`polygon`), the reconstructed isocline (`reconstructed`),
/// each vehicle as an arrow (`vehicles`) and each killed one as a grey
/// sphere with a label (`killed`, id = the vehicle).
pub fn tick_markers(
    t: f64,
    vehicles: &[VehicleState],
    status: Option<&Status>,
    scale: f64,
) -> Vec<u8> {
    let orange = [1.0, 0.6, 0.0, 1.0];
    let grey = [0.5, 0.5, 0.5, 0.8];
    let mut ms = vec![Marker::delete_all()];
    let live: Vec<[f64; 3]> = vehicles
        .iter()
        .filter(|v| v.alive)
        .map(|v| [v.x, v.y, 2.0])
        .collect();
    if live.len() >= 2 {
        let mut pts = live.clone();
        pts.push(live[0]);
        ms.push(Marker::line("polygon", 0, pts, 0.02 * scale, orange));
    }
    if let Some(s) = status.filter(|s| s.curve.len() >= 2) {
        let pts = s.curve.iter().map(|p| [p[0], p[1], 2.5]).collect();
        let blue = [0.2, 0.6, 1.0, 1.0];
        ms.push(Marker::line("reconstructed", 0, pts, 0.02 * scale, blue));
    }
    for v in vehicles {
        if v.alive {
            ms.push(Marker::arrow(
                "vehicles",
                v.id as i32,
                v,
                0.3 * scale,
                orange,
            ));
        } else {
            let p = [v.x, v.y, 3.0];
            ms.push(Marker::sphere("killed", v.id as i32, p, 0.15 * scale, grey));
            let label = format!("{} killed", v.id);
            let lp = [v.x, v.y, 4.0];
            ms.push(Marker::text("killed_label", v.id as i32, lp, label, grey));
        }
    }
    marker_array(t, &ms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_schema_and_a_ros_name() {
        for t in topics(3) {
            assert!(defs::schema(t.ty).is_some(), "{}", t.ty);
            for token in t.name.split('/').skip(1) {
                let first = token.chars().next().unwrap();
                assert!(first.is_ascii_alphabetic(), "{}", t.name);
            }
        }
        assert_eq!(topics(3)[pose_index(2)].name, "/vehicle_2/pose");
        assert_eq!(topics(3)[pose_index(2) + 2].ty, FLOAT64);
    }

    /// Every topic the RViz configuration in docs/ names is one the fleet
    /// publishes, with the type its display reads.
    #[test]
    fn the_rviz_config_names_only_topics_of_the_fleet() {
        let text = include_str!("../../../docs/ros2.rviz");
        let known = topics(5);
        let mut class = "";
        let mut seen = 0;
        for line in text.lines().map(str::trim) {
            if let Some(c) = line.strip_prefix("- Class: rviz_default_plugins/") {
                class = c;
            }
            if let Some(t) = line.strip_prefix("Value: /") {
                let t = known.iter().find(|k| k.name[1..] == *t);
                let t = t.unwrap_or_else(|| panic!("/{line} is not a topic of the fleet"));
                let want = match class {
                    "Map" => OCCUPANCY_GRID,
                    "MarkerArray" => MARKER_ARRAY,
                    "Path" => PATH,
                    "Pose" => POSE_STAMPED,
                    other => panic!("display {other} on {}", t.name),
                };
                assert_eq!(t.ty, want, "{}", t.name);
                seen += 1;
            }
        }
        assert_eq!(seen, 5);
    }

    #[test]
    fn the_scene_comes_every_few_ticks_and_readings_only_when_read() {
        let v = |id, reading| VehicleState {
            id,
            x: 1.0,
            y: 2.0,
            theta: 0.0,
            v: 1.0,
            omega: 0.0,
            reading,
            alive: true,
        };
        let vs = [v(0, Some(1.0)), v(1, None)];
        let mut s = Ros2Scene::new(10.0);
        let count = |o: &[Out], topic| o.iter().filter(|m| m.topic == topic).count();
        let first = s.tick(3, 0.3, &vs, None, 10);
        assert_eq!(count(&first, SCENE), 1);
        assert_eq!(count(&first, pose_index(0) + 2), 1);
        assert_eq!(count(&first, pose_index(1) + 2), 0);
        assert_eq!(count(&s.tick(4, 0.4, &vs, None, 10), SCENE), 0);
        assert_eq!(count(&s.tick(10, 1.0, &vs, None, 10), SCENE), 1);
    }
}
