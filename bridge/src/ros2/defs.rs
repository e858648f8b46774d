//! The ROS 2 message definitions of the types the fleet publishes (as in
//! the `.msg` files of ROS 2 Humble and later, comments left out), and
//! their `ros2msg` schema text as rosbag2 writes it: the type's own
//! definition, then each type it uses, depth first and once each, after a
//! line of 80 `=` and a line `MSG: package/Type`.

/// `package/Type` (the form field declarations use) and its fields.
const DEFS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec"),
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id",
    ),
    ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a"),
    ("std_msgs/Float64", "float64 data"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z"),
    (
        "geometry_msgs/Quaternion",
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w",
    ),
    (
        "geometry_msgs/Pose",
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    ),
    (
        "geometry_msgs/PoseStamped",
        "std_msgs/Header header\ngeometry_msgs/Pose pose",
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose pose\nfloat64[36] covariance",
    ),
    (
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist twist\nfloat64[36] covariance",
    ),
    (
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    ),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform",
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms",
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist",
    ),
    (
        "nav_msgs/Path",
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    ),
    (
        "nav_msgs/MapMetaData",
        "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin",
    ),
    (
        "nav_msgs/OccupancyGrid",
        "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data",
    ),
    (
        "sensor_msgs/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data",
    ),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v"),
    ("visualization_msgs/MeshFile", "string filename\nuint8[] data"),
    (
        "visualization_msgs/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\n\
int32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\n\
int32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
visualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials",
    ),
    (
        "visualization_msgs/MarkerArray",
        "visualization_msgs/Marker[] markers",
    ),
    (
        "diagnostic_msgs/KeyValue",
        "string key\nstring value",
    ),
    (
        "diagnostic_msgs/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n\
string message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values",
    ),
    (
        "diagnostic_msgs/DiagnosticArray",
        "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status",
    ),
];

/// `package/msg/Type` → `package/Type`.
fn short(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}

fn body(short: &str) -> Option<&'static str> {
    DEFS.iter().find(|(n, _)| *n == short).map(|(_, b)| *b)
}

/// The complex types a definition's fields use, in field order.
fn uses(body: &str) -> impl Iterator<Item = &str> {
    body.lines().filter_map(|l| {
        let ty = l.split_whitespace().next()?;
        let ty = ty.split('[').next()?;
        (ty.contains('/') && !l.contains('=')).then_some(ty)
    })
}

/// The `ros2msg` schema of `name` (`package/msg/Type`), or `None` for a
/// type not in the table.
pub fn schema(name: &str) -> Option<String> {
    let top = short(name);
    let mut text = body(&top)?.to_string();
    text.push('\n');
    let mut seen: Vec<&str> = Vec::new();
    let mut stack: Vec<&str> = uses(body(&top)?).collect();
    stack.reverse();
    while let Some(t) = stack.pop() {
        if seen.contains(&t) {
            continue;
        }
        seen.push(t);
        let b = body(t)?;
        text.push_str(&"=".repeat(80));
        text.push_str("\nMSG: ");
        text.push_str(t);
        text.push('\n');
        text.push_str(b);
        text.push('\n');
        let mut inner: Vec<&str> = uses(b).collect();
        inner.reverse();
        stack.extend(inner);
    }
    Some(text)
}

/// The DDS type name of `package/msg/Type`: `package::msg::dds_::Type_`.
pub fn dds_type_name(name: &str) -> String {
    let mut parts: Vec<&str> = name.split('/').collect();
    let last = parts.pop().unwrap_or_default();
    format!("{}::dds_::{last}_", parts.join("::"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schema_lists_each_used_type_once_depth_first() {
        let s = schema("geometry_msgs/msg/PoseStamped").unwrap();
        let msgs: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            msgs,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion"
            ]
        );
        assert!(s.starts_with("std_msgs/Header header\n"));
        let odom = schema("nav_msgs/msg/Odometry").unwrap();
        assert_eq!(odom.matches("MSG: geometry_msgs/Pose\n").count(), 1);
        assert!(schema("nav_msgs/msg/Nothing").is_none());
    }

    #[test]
    fn every_used_type_is_in_the_table() {
        for (name, b) in DEFS {
            for t in uses(b) {
                assert!(body(t).is_some(), "{name} uses {t}, not in the table");
            }
        }
    }

    #[test]
    fn dds_names() {
        assert_eq!(
            dds_type_name("geometry_msgs/msg/PoseStamped"),
            "geometry_msgs::msg::dds_::PoseStamped_"
        );
    }
}
