//! What a viewer sees, as Foxglove messages: built from plain values (a
//! tick's vehicles, the coordinator's status, the terrain and its true
//! isocline), the same for the live bridge and for an MCAP file.
//!
//! Every message is in the frame `map`: x east, y north, in the terrain's
//! field units; the terrain lies at z = 0, the drawings a little above it.

use fleet_common::control::Phase;
use fleet_world::terrain::Terrain;
use foxglove::messages::{
    line_primitive, log, packed_element_field, ArrowPrimitive, Color, Grid, LinePrimitive, Log,
    PackedElementField, Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, TextPrimitive, Timestamp, Vector2, Vector3,
};

/// The frame of every message.
pub const FRAME: &str = "map";

/// Topics (docs/live.md lists them with their schemas).
pub const TERRAIN: &str = "/terrain";
pub const STATIC_SCENE: &str = "/scene/static";
pub const SCENE: &str = "/scene";
pub const STATUS: &str = "/coordinator/status";
pub const FAULTS: &str = "/faults";
pub const LOG: &str = "/log";

/// `/vehicle/<i>/pose`.
pub fn pose_topic(i: usize) -> String {
    format!("/vehicle/{i}/pose")
}

/// `/vehicle/<i>/reading`.
pub fn reading_topic(i: usize) -> String {
    format!("/vehicle/{i}/reading")
}

/// Largest side of the terrain grid sent to viewers, in cells.
pub const GRID_CELLS: usize = 200;

/// Points of the centre's path kept in the scene (older ones are thinned).
pub const PATH_POINTS: usize = 500;

/// One vehicle at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    pub id: usize,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Speed along the heading and turn rate over the last tick.
    pub v: f64,
    pub omega: f64,
    /// The field value it read, if any.
    pub reading: Option<f64>,
    pub alive: bool,
}

/// The coordinator's view at one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    pub tick: u64,
    pub t: f64,
    /// 1 forming, 2 keeping, 3 holding (see [`Phase`]).
    pub phase: u32,
    pub active: Vec<u32>,
    pub centre: Option<[f64; 2]>,
    pub desired: Option<[f64; 2]>,
    /// Distance of the centre to the true isocline.
    pub distance: Option<f64>,
    /// The commanded formation radius.
    pub radius: Option<f64>,
    pub field_at_centre: Option<f64>,
    pub isocline_found: bool,
    /// The reconstructed isocline near the centre (empty when unknown).
    pub curve: Vec<[f64; 2]>,
}

/// Nanoseconds of simulated time `t` s (what every message is stamped with:
/// a run starts at the epoch).
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

pub fn stamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

pub fn phase_name(phase: u32) -> &'static str {
    Phase::from_u32(phase).map(Phase::as_str).unwrap_or("-")
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn p3(x: f64, y: f64, z: f64) -> Point3 {
    Point3 { x, y, z }
}

fn pose_at(x: f64, y: f64, z: f64, yaw: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: (yaw / 2.0).sin(),
            w: (yaw / 2.0).cos(),
        }),
    })
}

fn identity() -> Option<Pose> {
    pose_at(0.0, 0.0, 0.0, 0.0)
}

/// The terrain sampled on at most [`GRID_CELLS`] cells a side: row-major
/// from the cell at `origin` (the lower left corner), x along a row.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    pub cols: usize,
    pub rows: usize,
    pub cell: f64,
    pub origin: [f64; 2],
    /// NaN on land or off the field.
    pub values: Vec<f32>,
}

pub fn terrain_samples(terrain: &Terrain) -> Samples {
    let b = terrain.bounds();
    let (w, h) = (b.max.x - b.min.x, b.max.y - b.min.y);
    let cell = (w.max(h) / GRID_CELLS as f64).max(1e-9);
    let cols = ((w / cell).ceil() as usize).max(1);
    let rows = ((h / cell).ceil() as usize).max(1);
    let mut values = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        for c in 0..cols {
            let p = fleet_common::geom::v2(
                b.min.x + (c as f64 + 0.5) * cell,
                b.min.y + (r as f64 + 0.5) * cell,
            );
            values.push(terrain.value(p).map(|v| v as f32).unwrap_or(f32::NAN));
        }
    }
    Samples {
        cols,
        rows,
        cell,
        origin: [b.min.x, b.min.y],
        values,
    }
}

/// The terrain as a grid, one `float32` field `value` (NaN on land or off
/// the field).
pub fn terrain_grid(terrain: &Terrain) -> Grid {
    let s = terrain_samples(terrain);
    let data: Vec<u8> = s.values.iter().flat_map(|v| v.to_le_bytes()).collect();
    Grid {
        timestamp: Some(stamp(0.0)),
        frame_id: FRAME.into(),
        pose: pose_at(s.origin[0], s.origin[1], 0.0, 0.0),
        column_count: s.cols as u32,
        cell_size: Some(Vector2 {
            x: s.cell,
            y: s.cell,
        }),
        row_stride: (s.cols * 4) as u32,
        cell_stride: 4,
        fields: vec![PackedElementField {
            name: "value".into(),
            offset: 0,
            r#type: packed_element_field::NumericType::Float32 as i32,
        }],
        data: data.into(),
    }
}

/// The static part of the scene: the true isocline at `level` (one line
/// per piece) and a label with the level.
pub fn static_scene(lines: &[fleet_world::contour::Polyline], level: f64) -> SceneUpdate {
    let mut iso = SceneEntity {
        timestamp: Some(stamp(0.0)),
        frame_id: FRAME.into(),
        id: "isocline".into(),
        ..Default::default()
    };
    for l in lines {
        iso.lines.push(LinePrimitive {
            r#type: if l.closed {
                line_primitive::Type::LineLoop
            } else {
                line_primitive::Type::LineStrip
            } as i32,
            pose: identity(),
            thickness: 3.0,
            scale_invariant: true,
            points: l.points.iter().map(|p| p3(p.x, p.y, 1.0)).collect(),
            color: color(1.0, 1.0, 1.0, 1.0),
            ..Default::default()
        });
    }
    if let Some(p) = lines.iter().flat_map(|l| l.points.first()).next() {
        iso.texts.push(TextPrimitive {
            pose: pose_at(p.x, p.y, 2.0, 0.0),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: color(1.0, 1.0, 1.0, 1.0),
            text: format!("isocline c = {level}"),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![iso],
    }
}

/// The scene of one tick: each vehicle as an arrow with its id (a killed
/// one grey and marked ✕), the polygon of the live vehicles, the formation
/// centre and its path, the reconstructed curve. `scale` sets the size of
/// the markers (the formation radius is a good one).
pub fn tick_scene(
    t: f64,
    vehicles: &[VehicleState],
    status: Option<&Status>,
    path: &[[f64; 2]],
    scale: f64,
) -> SceneUpdate {
    let ts = Some(stamp(t));
    let mut out: Vec<SceneEntity> = vehicles
        .iter()
        .map(|v| vehicle_entity(ts, v, scale))
        .collect();
    out.push(polygon_entity(ts, vehicles));
    out.push(centre_entity(ts, status, path, scale));
    out.push(curve_entity(ts, status));
    SceneUpdate {
        deletions: Vec::new(),
        entities: out,
    }
}

/// An empty entity `id` of the scene at time stamp `ts`, in [`FRAME`].
fn entity(ts: Option<Timestamp>, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: ts,
        frame_id: FRAME.into(),
        id,
        ..Default::default()
    }
}

/// Vehicle `v` as an arrow of its heading with its id above it: orange,
/// or grey and marked ✕ once killed; `scale` sets the arrow's size.
fn vehicle_entity(ts: Option<Timestamp>, v: &VehicleState, scale: f64) -> SceneEntity {
    let mut e = entity(ts, format!("vehicle-{}", v.id));
    let (c, label) = if v.alive {
        (color(1.0, 0.6, 0.0, 1.0), format!("{}", v.id))
    } else {
        (color(0.5, 0.5, 0.5, 0.8), format!("{} ✕ killed", v.id))
    };
    e.arrows.push(ArrowPrimitive {
        pose: pose_at(v.x, v.y, 3.0, v.theta),
        shaft_length: 0.3 * scale,
        shaft_diameter: 0.06 * scale,
        head_length: 0.15 * scale,
        head_diameter: 0.15 * scale,
        color: c,
    });
    e.texts.push(TextPrimitive {
        pose: pose_at(v.x, v.y, 4.0, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: c,
        text: label,
    });
    e
}

/// The polygon of the live vehicles (empty with fewer than two).
fn polygon_entity(ts: Option<Timestamp>, vehicles: &[VehicleState]) -> SceneEntity {
    let live: Vec<&VehicleState> = vehicles.iter().filter(|v| v.alive).collect();
    let mut poly = entity(ts, "polygon".into());
    if live.len() >= 2 {
        poly.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineLoop as i32,
            pose: identity(),
            thickness: 1.5,
            scale_invariant: true,
            points: live.iter().map(|v| p3(v.x, v.y, 2.0)).collect(),
            color: color(1.0, 0.6, 0.0, 0.6),
            ..Default::default()
        });
    }
    poly
}

/// The formation centre of `status` as a green sphere (`scale` sets its
/// size) and the centre's `path` as a line.
fn centre_entity(
    ts: Option<Timestamp>,
    status: Option<&Status>,
    path: &[[f64; 2]],
    scale: f64,
) -> SceneEntity {
    let mut centre = entity(ts, "centre".into());
    if let Some([x, y]) = status.and_then(|s| s.centre) {
        centre.spheres.push(SpherePrimitive {
            pose: pose_at(x, y, 3.0, 0.0),
            size: Some(Vector3 {
                x: 0.15 * scale,
                y: 0.15 * scale,
                z: 0.15 * scale,
            }),
            color: color(0.2, 0.9, 0.2, 1.0),
        });
    }
    if path.len() >= 2 {
        centre.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: identity(),
            thickness: 2.0,
            scale_invariant: true,
            points: path.iter().map(|p| p3(p[0], p[1], 1.5)).collect(),
            color: color(0.2, 0.9, 0.2, 0.8),
            ..Default::default()
        });
    }
    centre
}

/// The isocline the coordinator reconstructed, as a blue line (empty
/// without one).
fn curve_entity(ts: Option<Timestamp>, status: Option<&Status>) -> SceneEntity {
    let mut curve = entity(ts, "reconstructed".into());
    if let Some(s) = status.filter(|s| s.curve.len() >= 2) {
        curve.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: identity(),
            thickness: 2.0,
            scale_invariant: true,
            points: s.curve.iter().map(|p| p3(p[0], p[1], 2.5)).collect(),
            color: color(0.2, 0.6, 1.0, 1.0),
            ..Default::default()
        });
    }
    curve
}

/// A vehicle's pose (heading as a rotation about z).
pub fn vehicle_pose(t: f64, v: &VehicleState) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(stamp(t)),
        frame_id: FRAME.into(),
        pose: pose_at(v.x, v.y, 0.0, v.theta),
    }
}

/// JSON schema of `/vehicle/<i>/reading`.
pub const READING_SCHEMA: &str = r#"{"type":"object","properties":{"t":{"type":"number"},"vehicle":{"type":"integer"},"value":{"type":["number","null"]},"alive":{"type":"boolean"}}}"#;

/// JSON schema of `/coordinator/status`.
pub const STATUS_SCHEMA: &str = r#"{"type":"object","properties":{"t":{"type":"number"},"tick":{"type":"integer"},"phase":{"type":"string"},"active":{"type":"array","items":{"type":"integer"}},"n_active":{"type":"integer"},"distance":{"type":["number","null"]},"radius":{"type":["number","null"]},"field_at_centre":{"type":["number","null"]},"isocline_found":{"type":"boolean"}}}"#;

pub fn reading_json(t: f64, v: &VehicleState) -> Vec<u8> {
    serde_json::json!({
        "t": t,
        "vehicle": v.id,
        "value": v.reading,
        "alive": v.alive,
    })
    .to_string()
    .into_bytes()
}

pub fn status_json(s: &Status) -> Vec<u8> {
    serde_json::json!({
        "t": s.t,
        "tick": s.tick,
        "phase": phase_name(s.phase),
        "active": s.active,
        "n_active": s.active.len(),
        "distance": s.distance.filter(|d| d.is_finite()),
        "radius": s.radius,
        "field_at_centre": s.field_at_centre,
        "isocline_found": s.isocline_found,
    })
    .to_string()
    .into_bytes()
}

/// A log line (`name`: the process or `faults`).
pub fn log_line(t: f64, level: log::Level, name: &str, message: String) -> Log {
    Log {
        timestamp: Some(stamp(t)),
        level: level as i32,
        message,
        name: name.into(),
        file: String::new(),
        line: 0,
    }
}

/// Keeps the centre's path short: past `max` points every second point
/// is dropped (the path keeps its shape, older parts more coarsely).
pub fn push_path(path: &mut Vec<[f64; 2]>, p: [f64; 2], max: usize) {
    path.push(p);
    if path.len() > max.max(4) {
        let last = *path.last().expect("not empty");
        let mut k = 0;
        path.retain(|_| {
            k += 1;
            k % 2 == 1
        });
        if path.last() != Some(&last) {
            path.push(last);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;

    fn v(id: usize, alive: bool) -> VehicleState {
        VehicleState {
            id,
            x: id as f64 * 10.0,
            y: 5.0,
            theta: 0.5,
            v: 1.0,
            omega: 0.0,
            reading: Some(3.0),
            alive,
        }
    }

    #[test]
    fn a_tick_scene_has_every_vehicle_and_marks_the_killed() {
        let vs = [v(0, true), v(1, false), v(2, true)];
        let s = tick_scene(1.5, &vs, None, &[], 100.0);
        let mut bytes = Vec::new();
        foxglove::Encode::encode(&s, &mut bytes).unwrap();
        let back = SceneUpdate::decode(bytes.as_slice()).unwrap();
        let ids: Vec<&str> = back.entities.iter().map(|e| e.id.as_str()).collect();
        for i in 0..3 {
            assert!(ids.contains(&format!("vehicle-{i}").as_str()), "{ids:?}");
        }
        let killed = back.entities.iter().find(|e| e.id == "vehicle-1").unwrap();
        assert!(killed.texts[0].text.contains("killed"));
        let poly = back.entities.iter().find(|e| e.id == "polygon").unwrap();
        assert_eq!(poly.lines[0].points.len(), 2, "only the live vehicles");
    }

    #[test]
    fn the_terrain_grid_covers_the_field() {
        let g = terrain_grid(&Terrain::Hills);
        let cols = g.column_count as usize;
        let rows = g.data.len() / g.row_stride as usize;
        assert!(cols <= GRID_CELLS && rows <= GRID_CELLS && cols * rows > 0);
        assert_eq!(g.data.len(), cols * rows * 4);
        let b = Terrain::Hills.bounds();
        let cell = g.cell_size.unwrap().x;
        assert!(cols as f64 * cell >= b.max.x - b.min.x - 1e-6);
    }

    #[test]
    fn the_path_stays_short_and_ends_at_the_newest_point() {
        let mut p = Vec::new();
        for i in 0..10_000 {
            push_path(&mut p, [i as f64, 0.0], 100);
            assert!(p.len() <= 101);
            assert_eq!(p.last().unwrap()[0], i as f64);
        }
        assert_eq!(p[0][0], 0.0);
    }

    #[test]
    fn timestamps_are_simulated_nanoseconds() {
        assert_eq!(nanos(1.25), 1_250_000_000);
        let s = stamp(2.5);
        assert_eq!((s.sec(), s.nsec()), (2, 500_000_000));
    }
}

#[cfg(test)]
mod layout {
    use super::*;

    /// Every topic the Foxglove layout in docs/ names is one the bridge
    /// sends.
    #[test]
    fn the_layout_names_only_topics_the_bridge_sends() {
        let text = include_str!("../../docs/foxglove-layout.json");
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        let mut topics: Vec<String> = Vec::new();
        for (_, panel) in v["configById"].as_object().unwrap() {
            if let Some(t) = panel["topics"].as_object() {
                topics.extend(t.keys().cloned());
            }
            if let Some(t) = panel["topicToRender"].as_str() {
                topics.push(t.into());
            }
            for p in panel["paths"].as_array().into_iter().flatten() {
                let path = p["value"].as_str().unwrap();
                topics.push(path.split('.').next().unwrap().into());
            }
        }
        let known: Vec<String> = [TERRAIN, STATIC_SCENE, SCENE, STATUS, FAULTS, LOG]
            .iter()
            .map(|s| s.to_string())
            .chain((0..5).flat_map(|i| [pose_topic(i), reading_topic(i)]))
            .collect();
        assert!(topics.len() >= 6);
        for t in &topics {
            assert!(known.contains(t), "{t} is not a topic of the bridge");
        }
        for want in [SCENE, STATUS, LOG] {
            assert!(topics.iter().any(|t| t == want), "{want} not in the layout");
        }
    }
}
