//! Each message type the fleet publishes, written as CDR in the field order
//! of its definition ([`super::defs`]).

use super::cdr::Cdr;
use super::{base_link, vehicle_ns};
use crate::scene::{self, Samples, Status, VehicleState, FRAME};

/// `builtin_interfaces/Time` of `ns` nanoseconds.
fn time(c: &mut Cdr, ns: u64) {
    c.i32((ns / 1_000_000_000).min(i32::MAX as u64) as i32)
        .u32((ns % 1_000_000_000) as u32);
}

fn header(c: &mut Cdr, t: f64, frame: &str) {
    time(c, scene::nanos(t));
    c.string(frame);
}

fn xyz(c: &mut Cdr, p: [f64; 3]) {
    c.f64(p[0]).f64(p[1]).f64(p[2]);
}

/// A rotation of `yaw` about z as a quaternion (x, y, z, w).
pub fn yaw_quaternion(yaw: f64) -> [f64; 4] {
    [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()]
}

/// `geometry_msgs/Pose` at `p` turned by `yaw` about z.
fn pose(c: &mut Cdr, p: [f64; 3], yaw: f64) {
    xyz(c, p);
    for q in yaw_quaternion(yaw) {
        c.f64(q);
    }
}

/// `geometry_msgs/msg/PoseStamped` of vehicle `v` in `map`, on the surface
/// (z = 0), heading as yaw.
pub fn pose_stamped(t: f64, v: &VehicleState) -> Vec<u8> {
    let mut c = Cdr::new();
    header(&mut c, t, FRAME);
    pose(&mut c, [v.x, v.y, 0.0], v.theta);
    c.finish()
}

/// `nav_msgs/msg/Odometry`: the pose in `map`, the twist in the vehicle's
/// `base_link` (forward speed `v`, turn rate `omega`); covariances zero
/// (the simulation's truth).
pub fn odometry(t: f64, v: &VehicleState) -> Vec<u8> {
    let mut c = Cdr::new();
    header(&mut c, t, FRAME);
    c.string(&base_link(v.id));
    pose(&mut c, [v.x, v.y, 0.0], v.theta);
    for _ in 0..36 {
        c.f64(0.0);
    }
    xyz(&mut c, [v.v, 0.0, 0.0]);
    xyz(&mut c, [0.0, 0.0, v.omega]);
    for _ in 0..36 {
        c.f64(0.0);
    }
    c.finish()
}

/// `std_msgs/msg/Float64`.
pub fn float64(x: f64) -> Vec<u8> {
    let mut c = Cdr::new();
    c.f64(x);
    c.finish()
}

/// `tf2_msgs/msg/TFMessage`: `map` → `vehicle_<i>/base_link` for every
/// vehicle.
pub fn tf_message(t: f64, vehicles: &[VehicleState]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.seq_len(vehicles.len());
    for v in vehicles {
        header(&mut c, t, FRAME);
        c.string(&base_link(v.id));
        xyz(&mut c, [v.x, v.y, 0.0]);
        for q in yaw_quaternion(v.theta) {
            c.f64(q);
        }
    }
    c.finish()
}

/// `nav_msgs/msg/Path` of the formation centre's `points` in `map`.
pub fn path(t: f64, points: &[[f64; 2]]) -> Vec<u8> {
    let mut c = Cdr::new();
    header(&mut c, t, FRAME);
    c.seq_len(points.len());
    for p in points {
        header(&mut c, t, FRAME);
        pose(&mut c, [p[0], p[1], 0.0], 0.0);
    }
    c.finish()
}

/// One `visualization_msgs/Marker` in `map`, with what the fleet uses of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub ns: String,
    pub id: i32,
    pub kind: i32,
    pub action: i32,
    pub position: [f64; 3],
    pub yaw: f64,
    pub scale: [f64; 3],
    pub color: [f32; 4],
    pub points: Vec<[f64; 3]>,
    pub text: String,
}

impl Marker {
    pub const ARROW: i32 = 0;
    pub const SPHERE: i32 = 2;
    pub const LINE_STRIP: i32 = 4;
    pub const TEXT_VIEW_FACING: i32 = 9;
    pub const ADD: i32 = 0;
    pub const DELETEALL: i32 = 3;

    fn new(ns: &str, id: i32, kind: i32, color: [f32; 4]) -> Self {
        Marker {
            ns: ns.into(),
            id,
            kind,
            action: Self::ADD,
            position: [0.0; 3],
            yaw: 0.0,
            scale: [1.0; 3],
            color,
            points: Vec::new(),
            text: String::new(),
        }
    }

    pub fn delete_all() -> Self {
        Marker {
            action: Self::DELETEALL,
            ..Self::new("", 0, Self::ARROW, [0.0; 4])
        }
    }

    /// A line through `points`, `width` wide.
    pub fn line(ns: &str, id: i32, points: Vec<[f64; 3]>, width: f64, color: [f32; 4]) -> Self {
        Marker {
            points,
            scale: [width, 0.0, 0.0],
            ..Self::new(ns, id, Self::LINE_STRIP, color)
        }
    }

    /// Text `height` high at `p` (the height: 1 unit, RViz scales it).
    pub fn text(ns: &str, id: i32, p: [f64; 3], text: String, color: [f32; 4]) -> Self {
        Marker {
            position: p,
            text,
            ..Self::new(ns, id, Self::TEXT_VIEW_FACING, color)
        }
    }

    /// Vehicle `v`'s heading as an arrow `length` long.
    pub fn arrow(ns: &str, id: i32, v: &VehicleState, length: f64, color: [f32; 4]) -> Self {
        Marker {
            position: [v.x, v.y, 3.0],
            yaw: v.theta,
            scale: [length, 0.3 * length, 0.3 * length],
            ..Self::new(ns, id, Self::ARROW, color)
        }
    }

    pub fn sphere(ns: &str, id: i32, p: [f64; 3], size: f64, color: [f32; 4]) -> Self {
        Marker {
            position: p,
            scale: [size; 3],
            ..Self::new(ns, id, Self::SPHERE, color)
        }
    }

    fn write(&self, c: &mut Cdr, t: f64) {
        header(c, t, FRAME);
        c.string(&self.ns)
            .i32(self.id)
            .i32(self.kind)
            .i32(self.action);
        pose(c, self.position, self.yaw);
        xyz(c, self.scale);
        for k in self.color {
            c.f32(k);
        }
        c.i32(0).u32(0); // lifetime: for ever
        c.bool(false); // frame_locked
        c.seq_len(self.points.len());
        for p in &self.points {
            xyz(c, *p);
        }
        c.seq_len(0); // colors
        c.string(""); // texture_resource
        header(c, t, ""); // texture: no image
        c.string("").bytes(&[]);
        c.seq_len(0); // uv_coordinates
        c.string(&self.text);
        c.string(""); // mesh_resource
        c.string("").bytes(&[]); // mesh_file
        c.bool(false); // mesh_use_embedded_materials
    }
}

/// `visualization_msgs/msg/MarkerArray`.
pub fn marker_array(t: f64, markers: &[Marker]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.seq_len(markers.len());
    for m in markers {
        m.write(&mut c, t);
    }
    c.finish()
}

/// The field's range over the samples (finite values), `None` when none is.
pub fn value_range(s: &Samples) -> Option<(f32, f32)> {
    let finite = s.values.iter().copied().filter(|v| v.is_finite());
    finite.fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// A cell's value in an occupancy grid: 0 at the field's lowest value, 100
/// at its highest, linear between; -1 (unknown) on land or off the field.
pub fn occupancy(v: f32, range: Option<(f32, f32)>) -> i8 {
    match range {
        Some((lo, hi)) if v.is_finite() => {
            let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
            (f * 100.0).round().clamp(0.0, 100.0) as i8
        }
        _ => -1,
    }
}

/// `nav_msgs/msg/OccupancyGrid` of the terrain (see [`occupancy`]), row
/// major from the cell at its origin, at t = 0.
pub fn occupancy_grid(s: &Samples) -> Vec<u8> {
    let range = value_range(s);
    let mut c = Cdr::new();
    header(&mut c, 0.0, FRAME);
    time(&mut c, 0);
    c.f32(s.cell as f32).u32(s.cols as u32).u32(s.rows as u32);
    pose(&mut c, [s.origin[0], s.origin[1], 0.0], 0.0);
    let data: Vec<u8> = s
        .values
        .iter()
        .map(|v| occupancy(*v, range) as u8)
        .collect();
    c.bytes(&data);
    c.finish()
}

/// One `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// 0 OK, 1 WARN, 2 ERROR, 3 STALE.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub values: Vec<(String, String)>,
}

fn diagnostic_array(t: f64, statuses: &[Diagnostic]) -> Vec<u8> {
    let mut c = Cdr::new();
    header(&mut c, t, "");
    c.seq_len(statuses.len());
    for s in statuses {
        c.u8(s.level).string(&s.name).string(&s.message).string("");
        c.seq_len(s.values.len());
        for (k, v) in &s.values {
            c.string(k).string(v);
        }
    }
    c.finish()
}

/// A number for a key value: full precision, `nan` when unknown.
fn num(x: Option<f64>) -> String {
    x.filter(|x| x.is_finite())
        .map(|x| format!("{x}"))
        .unwrap_or_else(|| "nan".into())
}

/// `diagnostic_msgs/msg/DiagnosticArray` of one tick: the coordinator
/// (`coordinator`: OK while forming or keeping, WARN while holding or
/// without the isocline, STALE without a status) and each vehicle
/// (`vehicle_<i>`: OK alive, ERROR lost).
pub fn diagnostics(t: f64, vehicles: &[VehicleState], status: Option<&Status>) -> Vec<u8> {
    let mut all = Vec::with_capacity(vehicles.len() + 1);
    all.push(match status {
        None => Diagnostic {
            level: 3,
            name: "coordinator".into(),
            message: "no status".into(),
            values: Vec::new(),
        },
        Some(s) => {
            let phase = scene::phase_name(s.phase);
            let level = if phase == "holding" || !s.isocline_found {
                1
            } else {
                0
            };
            let c = s.centre.unwrap_or([f64::NAN; 2]);
            let active: Vec<String> = s.active.iter().map(|a| a.to_string()).collect();
            let kv = |k: &str, v: String| (k.to_string(), v);
            Diagnostic {
                level,
                name: "coordinator".into(),
                message: phase.into(),
                values: vec![
                    kv("tick", s.tick.to_string()),
                    kv("phase", phase.into()),
                    kv("active", active.join(",")),
                    kv("isocline_found", s.isocline_found.to_string()),
                    kv("centre_x", num(Some(c[0]))),
                    kv("centre_y", num(Some(c[1]))),
                    kv("distance", num(s.distance)),
                    kv("radius", num(s.radius)),
                    kv("field_at_centre", num(s.field_at_centre)),
                ],
            }
        }
    });
    for v in vehicles {
        all.push(Diagnostic {
            level: if v.alive { 0 } else { 2 },
            name: vehicle_ns(v.id),
            message: if v.alive { "alive" } else { "lost" }.into(),
            values: vec![("reading".into(), num(v.reading))],
        });
    }
    diagnostic_array(t, &all)
}

/// The run's end on `/diagnostics`: `run` with its status (OK completed,
/// WARN otherwise) and one key per injected fault.
pub fn run_end(t: f64, summary: &fleet_common::rundir::Summary) -> Vec<u8> {
    let mut values = vec![
        ("scenario".to_string(), summary.scenario.clone()),
        ("ticks".to_string(), summary.ticks.to_string()),
    ];
    for (k, f) in summary.faults.iter().enumerate() {
        values.push((
            format!("fault_{k}"),
            format!("{} {} at t = {} s", f.kind, f.target, f.at_s),
        ));
    }
    let d = Diagnostic {
        level: if summary.status == "completed" { 0 } else { 1 },
        name: "run".into(),
        message: summary.status.clone(),
        values,
    };
    diagnostic_array(t, &[d])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn occupancy_spans_the_field_and_marks_unknown() {
        let r = Some((10.0, 20.0));
        assert_eq!(occupancy(10.0, r), 0);
        assert_eq!(occupancy(20.0, r), 100);
        assert_eq!(occupancy(15.0, r), 50);
        assert_eq!(occupancy(f32::NAN, r), -1);
        assert_eq!(occupancy(3.0, Some((3.0, 3.0))), 0);
    }

    /// A pose's bytes: header, then seven float64 at 8-byte alignment.
    #[test]
    fn a_pose_is_where_the_vehicle_is() {
        let v = VehicleState {
            id: 0,
            x: 1.5,
            y: -2.0,
            theta: std::f64::consts::FRAC_PI_2,
            v: 0.0,
            omega: 0.0,
            reading: None,
            alive: true,
        };
        let b = pose_stamped(2.25, &v);
        // 4 encapsulation + 8 stamp + 4 length + "map\0" = 20: 16 bytes
        // after the encapsulation, so the first float64 needs no padding.
        let f = |k: usize| f64::from_le_bytes(b[20 + 8 * k..28 + 8 * k].try_into().unwrap());
        assert_eq!(b.len(), 20 + 7 * 8);
        assert_eq!((f(0), f(1), f(2)), (1.5, -2.0, 0.0));
        assert!((f(5) - f(6)).abs() < 1e-15, "a quarter turn: z = w");
        assert_eq!(&b[4..8], &2i32.to_le_bytes());
        assert_eq!(&b[8..12], &250_000_000u32.to_le_bytes());
    }
}
