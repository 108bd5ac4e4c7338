//! ROS 2 message types as serde structs, field for field the ROS 2 IDL (CDR on the wire:
//! fields in declaration order, `T[]` a sequence, `T[N]` a fixed array). Only the messages
//! the node and the simulator exchange.
//!
//! Wire type names follow the ROS 2 convention `pkg::msg::dds_::Name_`, e.g.
//! `sensor_msgs::msg::dds_::JointState_`; see [`type_name`].

use serde::{Deserialize, Serialize};

/// The package and name of a message type, e.g. `("sensor_msgs", "JointState")`.
pub type TypeName = (&'static str, &'static str);

/// The DDS type name ROS 2 uses on the wire for `(package, name)`.
pub fn type_name(t: TypeName) -> String {
    format!("{}::msg::dds_::{}_", t.0, t.1)
}

/// `builtin_interfaces/Time`: seconds and nanoseconds since the Unix epoch (or since the
/// start of a simulated clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0 ..= 999 999 999.
    pub nanosec: u32,
}

impl Time {
    /// The time `s` seconds after the epoch, rounded to the nanosecond; `None` if not
    /// representable (negative, non-finite, past 2038).
    pub fn from_secs(s: f64) -> Option<Time> {
        if !(s.is_finite() && s >= 0.0 && s < i32::MAX as f64) {
            return None;
        }
        let mut sec = s.floor();
        let mut nanosec = ((s - sec) * 1e9).round();
        if nanosec >= 1e9 {
            sec += 1.0;
            nanosec -= 1e9;
        }
        Some(Time {
            sec: sec as i32,
            nanosec: nanosec as u32,
        })
    }

    /// Seconds since the epoch; `None` if `nanosec` is out of range.
    pub fn to_secs(self) -> Option<f64> {
        (self.nanosec < 1_000_000_000).then_some(self.sec as f64 + self.nanosec as f64 * 1e-9)
    }

    /// Seconds since `origin_sec` (whole seconds since the epoch), exact to the nanosecond
    /// for decades: the node's clock. `None` if `nanosec` is out of range.
    pub fn secs_since(self, origin_sec: i64) -> Option<f64> {
        (self.nanosec < 1_000_000_000)
            .then(|| (self.sec as i64 - origin_sec) as f64 + self.nanosec as f64 * 1e-9)
    }
}

/// `rosgraph_msgs/Clock`: the simulated time, published on `/clock` by a simulator (Gazebo,
/// Isaac Sim, `gazestab sim --ros2 --publish-clock`) for nodes with `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The simulated time now.
    pub clock: Time,
}

impl Clock {
    /// Type name (`rosgraph_msgs::msg::dds_::Clock_` on the wire).
    pub const TYPE: TypeName = ("rosgraph_msgs", "Clock");
}

/// `builtin_interfaces/Duration`: a signed span of seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RosDuration {
    /// Whole seconds (may be negative).
    pub sec: i32,
    /// Nanoseconds, 0 ..= 999 999 999, added to `sec`.
    pub nanosec: u32,
}

impl RosDuration {
    /// Seconds; `None` if `nanosec` is out of range.
    pub fn to_secs(self) -> Option<f64> {
        (self.nanosec < 1_000_000_000).then_some(self.sec as f64 + self.nanosec as f64 * 1e-9)
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time of the data.
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Measurement time and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), one per name.
    pub position: Vec<f64>,
    /// Velocities (rad/s or m/s), one per name, or empty.
    pub velocity: Vec<f64>,
    /// Efforts (N·m or N), one per name, or empty.
    pub effort: Vec<f64>,
}

impl JointState {
    /// Type name.
    pub const TYPE: TypeName = ("sensor_msgs", "JointState");
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Point` (m).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Point {
    /// Type name.
    pub const TYPE: TypeName = ("geometry_msgs", "Point");
}

/// `geometry_msgs/PointStamped`: a point in the frame `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointStamped {
    /// Time and frame of the point.
    pub header: Header,
    /// The point (m).
    pub point: Point,
}

/// `sensor_msgs/Imu`. Covariances are row-major 3×3; element 0 = −1 means "not provided".
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Imu {
    /// Measurement time and the IMU frame.
    pub header: Header,
    /// Orientation (unused by the node).
    pub orientation: Quaternion,
    /// Orientation covariance.
    pub orientation_covariance: [f64; 9],
    /// Angular velocity (rad/s) in the IMU frame: what the VOR uses.
    pub angular_velocity: Vector3,
    /// Angular velocity covariance.
    pub angular_velocity_covariance: [f64; 9],
    /// Linear acceleration (m/s², unused).
    pub linear_acceleration: Vector3,
    /// Linear acceleration covariance.
    pub linear_acceleration_covariance: [f64; 9],
}

impl Imu {
    /// Type name.
    pub const TYPE: TypeName = ("sensor_msgs", "Imu");
}

/// `sensor_msgs/Image`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Image {
    /// Capture time (mid-exposure) and the camera frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding: the node reads `mono8`, `rgb8`, `bgr8`.
    pub encoding: String,
    /// 1 if multi-byte values are big-endian.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// Pixels, `step × height` bytes.
    pub data: Vec<u8>,
}

impl Image {
    /// Type name.
    pub const TYPE: TypeName = ("sensor_msgs", "Image");
}

/// `sensor_msgs/RegionOfInterest`: a window of the full image (all zero: the full image).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Leftmost pixel of the window.
    pub x_offset: u32,
    /// Topmost pixel of the window.
    pub y_offset: u32,
    /// Rows of the window.
    pub height: u32,
    /// Columns of the window.
    pub width: u32,
    /// True if the window is to be rectified.
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`: the calibration of the camera that publishes the images. `k`,
/// `r` and `p` are row-major; `k = [fx, 0, cx, 0, fy, cy, 0, 0, 1]` (pixels, OpenCV
/// convention). The node reads `k`, `width` and `height`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Capture time of the matching image and the camera's optical frame.
    pub header: Header,
    /// Rows of the calibrated images.
    pub height: u32,
    /// Columns of the calibrated images.
    pub width: u32,
    /// Distortion model of `d` (`plumb_bob`, `rational_polynomial`, …).
    pub distortion_model: String,
    /// Distortion coefficients, as many as the model needs.
    pub d: Vec<f64>,
    /// Intrinsic matrix of the raw images, 3×3 row-major.
    pub k: [f64; 9],
    /// Rectification rotation, 3×3 row-major.
    pub r: [f64; 9],
    /// Projection matrix of the rectified images, 3×4 row-major.
    pub p: [f64; 12],
    /// Horizontal binning (0 or 1: none).
    pub binning_x: u32,
    /// Vertical binning (0 or 1: none).
    pub binning_y: u32,
    /// Region of interest (all zero: the full image).
    pub roi: RegionOfInterest,
}

impl CameraInfo {
    /// Type name.
    pub const TYPE: TypeName = ("sensor_msgs", "CameraInfo");
}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Number of elements.
    pub size: u32,
    /// Stride of the dimension.
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

/// `std_msgs/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout (the node fills one dimension, labelled).
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    /// Type name.
    pub const TYPE: TypeName = ("std_msgs", "Float64MultiArray");

    /// A one-dimensional array with a labelled dimension.
    pub fn vector(label: &str, data: Vec<f64>) -> Float64MultiArray {
        let n = data.len() as u32;
        Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: label.to_string(),
                    size: n,
                    stride: n,
                }],
                data_offset: 0,
            },
            data,
        }
    }
}

/// `std_msgs/String`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl StringMsg {
    /// Type name.
    pub const TYPE: TypeName = ("std_msgs", "String");
}

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// What the value is, e.g. `rate_hz`.
    pub key: String,
    /// The value, as text.
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`: the state of one part of the system.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], [`DiagnosticStatus::WARN`], [`DiagnosticStatus::ERROR`] or
    /// [`DiagnosticStatus::STALE`] (a `byte` on the wire).
    pub level: u8,
    /// The part's name, e.g. `gazestab: gyro / VOR`.
    pub name: String,
    /// A short human-readable summary, e.g. `ok`.
    pub message: String,
    /// The hardware the part belongs to (the node gives the robot's name).
    pub hardware_id: String,
    /// Details, as key–value pairs.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level: working as intended.
    pub const OK: u8 = 0;
    /// Level: working, but degraded, limited or recovering.
    pub const WARN: u8 = 1;
    /// Level: not working (the pathway is off).
    pub const ERROR: u8 = 2;
    /// Level: no information.
    pub const STALE: u8 = 3;

    /// The value of `key`, if present.
    pub fn value(&self, key: &str) -> Option<&str> {
        self.values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.as_str())
    }
}

/// `diagnostic_msgs/DiagnosticArray`: what `/diagnostics` carries.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the statuses were made.
    pub header: Header,
    /// One status per part.
    pub status: Vec<DiagnosticStatus>,
}

impl DiagnosticArray {
    /// Type name.
    pub const TYPE: TypeName = ("diagnostic_msgs", "DiagnosticArray");
}

impl ros2_client::Message for DiagnosticArray {}

macro_rules! impl_message {
    ($($t:ty),*) => { $(impl ros2_client::Message for $t {})* };
}
impl_message!(
    JointState,
    Imu,
    Image,
    CameraInfo,
    Float64MultiArray,
    StringMsg,
    Point
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_round_trips_and_rejects_bad_nanoseconds() {
        let t = Time::from_secs(12.25).unwrap();
        assert_eq!(
            t,
            Time {
                sec: 12,
                nanosec: 250_000_000
            }
        );
        assert_eq!(t.to_secs(), Some(12.25));
        assert_eq!(t.secs_since(10), Some(2.25));
        assert_eq!(Time::from_secs(f64::NAN), None);
        assert_eq!(Time::from_secs(-1.0), None);
        let bad = Time {
            sec: 1,
            nanosec: 1_000_000_000,
        };
        assert_eq!(bad.to_secs(), None);
        assert_eq!(Time::from_secs(0.9999999999).unwrap().nanosec, 0);
    }

    #[test]
    fn clock_is_a_bare_time_on_the_wire() {
        use byteorder::LittleEndian;
        use ros2_client::dds::rustdds::cdr_encoding::{from_bytes, to_vec};
        let m = Clock {
            clock: Time {
                sec: 12,
                nanosec: 345,
            },
        };
        let b = to_vec::<_, LittleEndian>(&m).unwrap();
        assert_eq!(b, [12, 0, 0, 0, 89, 1, 0, 0]);
        assert_eq!(from_bytes::<Clock, LittleEndian>(&b).unwrap(), (m, 8));
        assert_eq!(type_name(Clock::TYPE), "rosgraph_msgs::msg::dds_::Clock_");
    }

    #[test]
    fn wire_type_names_follow_ros2() {
        assert_eq!(
            type_name(JointState::TYPE),
            "sensor_msgs::msg::dds_::JointState_"
        );
        assert_eq!(
            type_name(Float64MultiArray::TYPE),
            "std_msgs::msg::dds_::Float64MultiArray_"
        );
    }

    #[test]
    fn camera_info_has_the_ros2_field_order_on_the_wire() {
        use byteorder::LittleEndian;
        use ros2_client::dds::rustdds::cdr_encoding::{from_bytes, to_vec};
        let m = CameraInfo {
            header: Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: "cam".into(),
            },
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.1, 0.2, 0.3, 0.4, 0.5],
            k: [500.0, 0.0, 319.5, 0.0, 501.0, 239.5, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                500.0, 0.0, 319.5, 0.0, 0.0, 501.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            binning_x: 2,
            binning_y: 3,
            roi: RegionOfInterest {
                x_offset: 11,
                y_offset: 12,
                height: 13,
                width: 14,
                do_rectify: true,
            },
        };
        let b = to_vec::<_, LittleEndian>(&m).unwrap();
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let f64_at = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        // header: sec, nanosec, frame_id (length 4 with the NUL, "cam\0").
        assert_eq!((u32_at(0), u32_at(4), u32_at(8)), (7, 9, 4));
        assert_eq!(&b[12..16], b"cam\0");
        assert_eq!((u32_at(16), u32_at(20)), (480, 640));
        assert_eq!(u32_at(24), 10);
        assert_eq!(&b[28..38], b"plumb_bob\0");
        // d: length at 40, the doubles aligned to 8 from 48.
        assert_eq!(u32_at(40), 5);
        assert_eq!(f64_at(48), 0.1);
        assert_eq!(
            (f64_at(88), f64_at(88 + 16), f64_at(88 + 32)),
            (500.0, 319.5, 501.0)
        );
        assert_eq!(f64_at(160), 1.0);
        assert_eq!(f64_at(232 + 8 * 6), 239.5);
        assert_eq!((u32_at(328), u32_at(332)), (2, 3));
        assert_eq!(
            (u32_at(336), u32_at(340), u32_at(344), u32_at(348)),
            (11, 12, 13, 14)
        );
        assert_eq!((b[352], b.len()), (1, 353));
        let (back, n) = from_bytes::<CameraInfo, LittleEndian>(&b).unwrap();
        assert_eq!((back, n), (m, 353));
        assert_eq!(
            type_name(CameraInfo::TYPE),
            "sensor_msgs::msg::dds_::CameraInfo_"
        );
    }
}
