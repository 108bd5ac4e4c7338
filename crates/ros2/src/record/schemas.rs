//! The ROS 2 message definitions of the recorded types, as `ros2 bag record -s mcap` stores
//! them in an MCAP schema record: schema name `pkg/msg/Name`, encoding `ros2msg`, data the
//! type's `.msg` text followed by every type it depends on, each after a line of 80 `=` and a
//! `MSG: pkg/Name` line (depth first, each type once). Readers (Foxglove, the Python
//! `mcap-ros2-support` decoder) parse these texts to decode the CDR.
//!
//! The texts are those of ROS 2 (Jazzy) without their comments; field names, types, order
//! and constants are the wire format and match [`crate::msg`].

use crate::msg::TypeName;

/// The schema encoding of ROS 2 message definitions in MCAP.
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// The line between a definition and each dependency.
const SEPARATOR: &str =
    "================================================================================";

/// `(package, name, .msg text, dependencies)` of every type the recorder knows.
const DEFINITIONS: &[(&str, &str, &str, &[TypeName])] = &[
    (
        "builtin_interfaces",
        "Time",
        "int32 sec\nuint32 nanosec\n",
        &[],
    ),
    (
        "std_msgs",
        "Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        &[("builtin_interfaces", "Time")],
    ),
    (
        "sensor_msgs",
        "JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        &[("std_msgs", "Header")],
    ),
    (
        "geometry_msgs",
        "Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        &[],
    ),
    (
        "geometry_msgs",
        "Vector3",
        "float64 x\nfloat64 y\nfloat64 z\n",
        &[],
    ),
    (
        "geometry_msgs",
        "Point",
        "float64 x\nfloat64 y\nfloat64 z\n",
        &[],
    ),
    (
        "sensor_msgs",
        "Imu",
        "std_msgs/Header header\n\
         geometry_msgs/Quaternion orientation\n\
         float64[9] orientation_covariance\n\
         geometry_msgs/Vector3 angular_velocity\n\
         float64[9] angular_velocity_covariance\n\
         geometry_msgs/Vector3 linear_acceleration\n\
         float64[9] linear_acceleration_covariance\n",
        &[
            ("std_msgs", "Header"),
            ("geometry_msgs", "Quaternion"),
            ("geometry_msgs", "Vector3"),
        ],
    ),
    (
        "sensor_msgs",
        "Image",
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
         uint8 is_bigendian\nuint32 step\nuint8[] data\n",
        &[("std_msgs", "Header")],
    ),
    (
        "sensor_msgs",
        "RegionOfInterest",
        "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
        &[],
    ),
    (
        "sensor_msgs",
        "CameraInfo",
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n\
         float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n\
         uint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
        &[
            ("std_msgs", "Header"),
            ("sensor_msgs", "RegionOfInterest"),
        ],
    ),
    (
        "std_msgs",
        "MultiArrayDimension",
        "string label\nuint32 size\nuint32 stride\n",
        &[],
    ),
    (
        "std_msgs",
        "MultiArrayLayout",
        "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
        &[("std_msgs", "MultiArrayDimension")],
    ),
    (
        "std_msgs",
        "Float64MultiArray",
        "std_msgs/MultiArrayLayout layout\nfloat64[] data\n",
        &[("std_msgs", "MultiArrayLayout")],
    ),
    ("std_msgs", "String", "string data\n", &[]),
    (
        "diagnostic_msgs",
        "KeyValue",
        "string key\nstring value\n",
        &[],
    ),
    (
        "diagnostic_msgs",
        "DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\
         byte level\nstring name\nstring message\nstring hardware_id\n\
         diagnostic_msgs/KeyValue[] values\n",
        &[("diagnostic_msgs", "KeyValue")],
    ),
    (
        "diagnostic_msgs",
        "DiagnosticArray",
        "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n",
        &[
            ("std_msgs", "Header"),
            ("diagnostic_msgs", "DiagnosticStatus"),
        ],
    ),
];

/// The MCAP schema name of a type, e.g. `sensor_msgs/msg/Imu`.
pub fn schema_name(t: TypeName) -> String {
    format!("{}/msg/{}", t.0, t.1)
}

/// The type named by an MCAP schema name (`pkg/msg/Name`, or `pkg/Name` as some writers
/// give it), if the recorder knows it.
pub fn parse_schema_name(name: &str) -> Option<TypeName> {
    let parts: Vec<&str> = name.split('/').collect();
    let (pkg, msg) = match parts.as_slice() {
        [p, "msg", n] | [p, n] => (*p, *n),
        _ => return None,
    };
    find((pkg, msg)).map(|d| (d.0, d.1))
}

/// The schema data of a type: its `.msg` text and its dependencies', in the format
/// `ros2 bag record` writes; `None` for a type the recorder does not know.
pub fn definition(t: TypeName) -> Option<String> {
    let main = find(t)?;
    let mut text = main.2.to_string();
    let mut done: Vec<TypeName> = vec![t];
    append_dependencies(main.3, &mut done, &mut text);
    Some(text)
}

/// A type's entry of [`DEFINITIONS`].
type Definition = (
    &'static str,
    &'static str,
    &'static str,
    &'static [TypeName],
);

fn find(t: (&str, &str)) -> Option<&'static Definition> {
    DEFINITIONS.iter().find(|d| d.0 == t.0 && d.1 == t.1)
}

fn append_dependencies(deps: &[TypeName], done: &mut Vec<TypeName>, text: &mut String) {
    for &d in deps {
        if done.contains(&d) {
            continue;
        }
        done.push(d);
        let Some(def) = find(d) else { continue };
        text.push_str(SEPARATOR);
        text.push('\n');
        text.push_str(&format!("MSG: {}/{}\n", d.0, d.1));
        text.push_str(def.2);
        append_dependencies(def.3, done, text);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{CameraInfo, DiagnosticArray, Imu, JointState};

    #[test]
    fn every_dependency_is_defined_and_appended_once() {
        for d in DEFINITIONS {
            for dep in d.3 {
                assert!(find(*dep).is_some(), "{}/{} needs {dep:?}", d.0, d.1);
            }
            let text = definition((d.0, d.1)).unwrap();
            // Every complex field type of the text appears as a MSG: block exactly once.
            for line in text.lines() {
                let ty = line.split_whitespace().next().unwrap_or("");
                let ty = ty.split('[').next().unwrap();
                if ty.contains('/') {
                    let n = text.matches(&format!("MSG: {ty}\n")).count();
                    assert_eq!(n, 1, "{ty} in {}/{}:\n{text}", d.0, d.1);
                }
            }
        }
    }

    #[test]
    fn imu_definition_is_the_ros2_bag_layout() {
        let text = definition(Imu::TYPE).unwrap();
        assert!(text.starts_with("std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"));
        let blocks: Vec<&str> = text.split(&format!("{SEPARATOR}\n")).collect();
        assert_eq!(blocks.len(), 5, "{text}");
        assert!(blocks[1].starts_with("MSG: std_msgs/Header\n"));
        assert!(blocks[2].starts_with("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"));
        assert!(blocks[3].starts_with("MSG: geometry_msgs/Quaternion\n"));
        assert!(blocks[4].starts_with("MSG: geometry_msgs/Vector3\n"));
        assert_eq!(schema_name(Imu::TYPE), "sensor_msgs/msg/Imu");
    }

    #[test]
    fn schema_names_parse_back() {
        for t in [
            JointState::TYPE,
            Imu::TYPE,
            CameraInfo::TYPE,
            DiagnosticArray::TYPE,
        ] {
            assert_eq!(parse_schema_name(&schema_name(t)), Some(t));
        }
        assert_eq!(
            parse_schema_name("sensor_msgs/Imu"),
            Some(("sensor_msgs", "Imu"))
        );
        assert_eq!(parse_schema_name("sensor_msgs/msg/PointCloud2"), None);
        assert_eq!(parse_schema_name("sensor_msgs/msg/Imu/x"), None);
        assert_eq!(parse_schema_name(""), None);
    }
}
