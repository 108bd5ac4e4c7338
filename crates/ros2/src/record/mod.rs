//! MCAP record and replay, as ROS 2 stores bags (`ros2 bag record -s mcap`): each topic a
//! channel with message encoding `cdr`, each type a schema with encoding `ros2msg` and its
//! `.msg` definition ([`schemas`]); messages in CDR with the encapsulation header ([`cdr`]);
//! log time = when the node received or published it, publish time = the header stamp where
//! the message has one. The container is the `mcap` crate's.
//!
//! * [`writer`]: [`McapFile`] writes a file; [`Recorder`] does it on its own thread behind a
//!   bounded queue, so that the node's control thread never waits on the disk (a full queue
//!   drops the message, counts it and says so);
//! * [`reader`]: [`Recording`] reads a file back, skipping (and listing) topics of unknown
//!   types, with clear errors for a file that is not MCAP or is truncated;
//! * [`mod@replay`]: runs the node's logic ([`crate::NodeCore`], the [`crate::SlipTracker`] on the
//!   recorded images, eq. 9 on them) offline over a recording (`gazestab replay`);
//! * [`simrun`]: writes a simulated run (`gazestab run --mcap`) for Foxglove.
//!
//! What is recorded and how to open it: `docs/ros2.md`, "Recording and replay".

pub mod cdr;
pub mod reader;
pub mod replay;
pub mod schemas;
pub mod simrun;
pub mod writer;

pub use reader::{Recorded, Recording, SkippedTopic};

/// The `mcap` crate (its reader and writer), for callers that need the container itself.
pub use mcap;
pub use replay::{replay, ReplayLog, ReplayOptions, ReplayTick, NODE_METADATA};
pub use writer::{McapFile, RecordHandle, RecordSummary, Recorder};

use crate::msg::{
    CameraInfo, DiagnosticArray, Float64MultiArray, Image, Imu, JointState, Point, StringMsg, Time,
    TypeName,
};
use serde::Serialize;
use std::fmt;
use std::path::PathBuf;

/// A message type the recorder writes and the reader decodes.
pub trait Recordable: Serialize {
    /// Its ROS 2 package and name.
    const TYPE: TypeName;
    /// The header stamp, for messages that have a header.
    fn stamp(&self) -> Option<Time> {
        None
    }
    /// About how many bytes its CDR takes (for the recorder's queue limit before encoding).
    fn approx_len(&self) -> usize {
        256
    }
}

macro_rules! recordable {
    ($($t:ty: $header:tt),* $(,)?) => { $(recordable!(@one $t, $header);)* };
    (@one $t:ty, header) => {
        impl Recordable for $t {
            const TYPE: TypeName = <$t>::TYPE;
            fn stamp(&self) -> Option<Time> {
                Some(self.header.stamp)
            }
        }
    };
    (@one $t:ty, none) => {
        impl Recordable for $t {
            const TYPE: TypeName = <$t>::TYPE;
        }
    };
}

impl Recordable for Image {
    const TYPE: TypeName = <Image>::TYPE;
    fn stamp(&self) -> Option<Time> {
        Some(self.header.stamp)
    }
    fn approx_len(&self) -> usize {
        64 + self.header.frame_id.len() + self.encoding.len() + self.data.len()
    }
}

recordable!(
    JointState: header,
    Imu: header,
    CameraInfo: header,
    DiagnosticArray: header,
    Float64MultiArray: none,
    StringMsg: none,
    Point: none,
);

/// A decoded message of any recordable type.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyMessage {
    /// `sensor_msgs/JointState`.
    JointState(JointState),
    /// `sensor_msgs/Imu`.
    Imu(Imu),
    /// `sensor_msgs/Image`.
    Image(Image),
    /// `sensor_msgs/CameraInfo`.
    CameraInfo(CameraInfo),
    /// `std_msgs/Float64MultiArray`.
    Float64MultiArray(Float64MultiArray),
    /// `std_msgs/String`.
    String(StringMsg),
    /// `geometry_msgs/Point`.
    Point(Point),
    /// `diagnostic_msgs/DiagnosticArray`.
    DiagnosticArray(DiagnosticArray),
}

/// The top-level types [`AnyMessage`] holds.
pub const MESSAGE_TYPES: [TypeName; 8] = [
    JointState::TYPE,
    Imu::TYPE,
    Image::TYPE,
    CameraInfo::TYPE,
    Float64MultiArray::TYPE,
    StringMsg::TYPE,
    Point::TYPE,
    DiagnosticArray::TYPE,
];

impl AnyMessage {
    /// Decodes CDR `data` as type `t`; `Err` for a type that is not one of
    /// [`MESSAGE_TYPES`] or bad data.
    pub fn decode(t: TypeName, data: &[u8]) -> Result<AnyMessage, String> {
        use cdr::decode;
        Ok(match t {
            JointState::TYPE => AnyMessage::JointState(decode(data)?),
            Imu::TYPE => AnyMessage::Imu(decode(data)?),
            Image::TYPE => AnyMessage::Image(decode(data)?),
            CameraInfo::TYPE => AnyMessage::CameraInfo(decode(data)?),
            Float64MultiArray::TYPE => AnyMessage::Float64MultiArray(decode(data)?),
            StringMsg::TYPE => AnyMessage::String(decode(data)?),
            Point::TYPE => AnyMessage::Point(decode(data)?),
            DiagnosticArray::TYPE => AnyMessage::DiagnosticArray(decode(data)?),
            _ => return Err(format!("no decoder for {}/msg/{}", t.0, t.1)),
        })
    }

    /// Its type.
    pub fn type_name(&self) -> TypeName {
        match self {
            AnyMessage::JointState(_) => JointState::TYPE,
            AnyMessage::Imu(_) => Imu::TYPE,
            AnyMessage::Image(_) => Image::TYPE,
            AnyMessage::CameraInfo(_) => CameraInfo::TYPE,
            AnyMessage::Float64MultiArray(_) => Float64MultiArray::TYPE,
            AnyMessage::String(_) => StringMsg::TYPE,
            AnyMessage::Point(_) => Point::TYPE,
            AnyMessage::DiagnosticArray(_) => DiagnosticArray::TYPE,
        }
    }

    /// Its CDR with the encapsulation header.
    pub fn encode(&self) -> Result<Vec<u8>, String> {
        match self {
            AnyMessage::JointState(m) => cdr::encode(m),
            AnyMessage::Imu(m) => cdr::encode(m),
            AnyMessage::Image(m) => cdr::encode(m),
            AnyMessage::CameraInfo(m) => cdr::encode(m),
            AnyMessage::Float64MultiArray(m) => cdr::encode(m),
            AnyMessage::String(m) => cdr::encode(m),
            AnyMessage::Point(m) => cdr::encode(m),
            AnyMessage::DiagnosticArray(m) => cdr::encode(m),
        }
    }

    /// The header stamp, for types that have a header.
    pub fn stamp(&self) -> Option<Time> {
        match self {
            AnyMessage::JointState(m) => m.stamp(),
            AnyMessage::Imu(m) => m.stamp(),
            AnyMessage::Image(m) => m.stamp(),
            AnyMessage::CameraInfo(m) => m.stamp(),
            AnyMessage::DiagnosticArray(m) => m.stamp(),
            AnyMessage::Float64MultiArray(_) | AnyMessage::String(_) | AnyMessage::Point(_) => None,
        }
    }
}

/// Nanoseconds since the epoch of a ROS time (0 for a negative one).
pub fn time_ns(t: Time) -> u64 {
    (t.sec.max(0) as u64) * 1_000_000_000 + t.nanosec.min(999_999_999) as u64
}

/// The ROS time of `ns` nanoseconds since the epoch (saturating past 2038).
pub fn ns_time(ns: u64) -> Time {
    let sec = (ns / 1_000_000_000).min(i32::MAX as u64);
    Time {
        sec: sec as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

/// Nanoseconds since the epoch, now (the log time of what the node records).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// `gazestab ros2 --record`: where to record, and the node configuration's text (kept in the
/// file's metadata so that a replay runs with the same settings).
#[derive(Debug, Clone, Default)]
pub struct RecordOptions {
    /// The MCAP file (created or truncated).
    pub path: PathBuf,
    /// The `node.toml` text the node runs with (empty: the built-in configuration).
    pub config_toml: String,
}

impl RecordOptions {
    /// Starts the node's recorder: the file with the node's set-up ([`NODE_METADATA`]: robot,
    /// method, clock origin, configuration, command joints) first.
    pub fn start(
        &self,
        robot: &str,
        method: gazestab_core::control::Method,
        origin_sec: i64,
        command_joints: &[String],
        use_sim_time: bool,
    ) -> Result<Recorder, RecordError> {
        let mut meta =
            replay::node_metadata(robot, method, origin_sec, &self.config_toml, command_joints);
        meta.insert("use_sim_time".into(), use_sim_time.to_string());
        Recorder::start(&self.path, vec![(NODE_METADATA.to_string(), meta)])
    }
}

/// Hands `m` (received or published on `topic` now) to the recorder, if there is one; never
/// blocks (see [`RecordHandle::record`]).
pub fn tap<M: Recordable>(recorder: &Option<RecordHandle>, topic: &str, m: &M) {
    if let Some(r) = recorder {
        r.record(topic, m, now_ns());
    }
}

/// Hands `m`, received on `topic` at `log_time_ns`, to the recorder, if there is one, to be
/// encoded on the writer thread (for images: see [`RecordHandle::record_owned`]).
pub fn tap_owned<M: Recordable + Send + 'static>(
    recorder: &Option<RecordHandle>,
    topic: &str,
    m: M,
    log_time_ns: u64,
) {
    if let Some(r) = recorder {
        r.record_owned(topic, m, log_time_ns);
    }
}

/// The topic of the node's slip events in a recording (not published on DDS): when the slip
/// thread stored the slip of a frame in the core, so that a replay stores it at the same
/// moment (the slip thread lags the images by its flow and skips frames when busy).
pub const SLIP_TOPIC: &str = "/gazestab/record/slip";

/// One frame processed by the node's slip thread: a `Float64MultiArray` on [`SLIP_TOPIC`],
/// `[t_frame_s, result]` (the frame's capture time on the node clock; result 0: a slip was
/// stored, 1: none (first frame, size change), 2: the flow failed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipEvent {
    /// The frame's capture time (s, node clock).
    pub t_frame: f64,
    /// 0 slip stored, 1 none, 2 flow failed.
    pub result: u8,
}

impl SlipEvent {
    /// The event of a frame at `t_frame` whose tracker result is `r`.
    pub fn of<T, E>(t_frame: f64, r: &Result<Option<T>, E>) -> SlipEvent {
        let result = match r {
            Ok(Some(_)) => 0,
            Ok(None) => 1,
            Err(_) => 2,
        };
        SlipEvent { t_frame, result }
    }

    /// The message.
    pub fn message(&self) -> Float64MultiArray {
        Float64MultiArray::vector("t_frame_s,result", vec![self.t_frame, self.result as f64])
    }

    /// From the message, if it is one.
    pub fn from_message(m: &Float64MultiArray) -> Option<SlipEvent> {
        match m.data.as_slice() {
            [t, r] if t.is_finite() && (0.0..=2.0).contains(r) => Some(SlipEvent {
                t_frame: *t,
                result: *r as u8,
            }),
            _ => None,
        }
    }

    /// Records it (log time `at`) if there is a recorder.
    pub fn record(&self, recorder: &Option<RecordHandle>, at: u64) {
        if let Some(r) = recorder {
            r.record(SLIP_TOPIC, &self.message(), at);
        }
    }
}

/// A failure to write or read a recording, naming the file.
#[derive(Debug)]
pub enum RecordError {
    /// The file cannot be created, read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        error: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What its first bytes are instead.
        found: String,
    },
    /// The file is MCAP but broken off or damaged after some messages.
    Damaged {
        /// The file.
        path: PathBuf,
        /// Messages read before the damage.
        messages: u64,
        /// The `mcap` crate's error.
        error: String,
    },
    /// Writing a record failed (the `mcap` crate's error).
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        error: String,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            RecordError::NotMcap { path, found } => write!(
                f,
                "{}: not an MCAP file (it starts with {found}, not the MCAP magic 89 4d 43 41 50 30 0d 0a)",
                path.display()
            ),
            RecordError::Damaged {
                path,
                messages,
                error,
            } => write!(
                f,
                "{}: truncated or damaged after {messages} messages ({error}); a recording whose \
                 writer was killed has no footer: --allow-truncated replays the messages before \
                 the damage",
                path.display()
            ),
            RecordError::Write { path, error } => {
                write!(f, "{}: cannot write MCAP: {error}", path.display())
            }
        }
    }
}

impl std::error::Error for RecordError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_type_has_a_schema_and_a_decoder() {
        for t in MESSAGE_TYPES {
            assert!(schemas::definition(t).is_some(), "{t:?}");
            assert!(
                !AnyMessage::decode(t, &[0, 1, 0, 0])
                    .err()
                    .unwrap_or_default()
                    .contains("no decoder"),
                "{t:?}"
            );
        }
        assert!(
            AnyMessage::decode(("sensor_msgs", "PointCloud2"), &[0, 1, 0, 0])
                .unwrap_err()
                .contains("no decoder")
        );
    }

    #[test]
    fn nanosecond_times_convert_both_ways() {
        let t = Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        };
        assert_eq!(time_ns(t), 1_700_000_000_123_456_789);
        assert_eq!(ns_time(time_ns(t)), t);
        assert_eq!(
            time_ns(Time {
                sec: -5,
                nanosec: 1
            }),
            1
        );
    }
}
