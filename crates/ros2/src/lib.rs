//! ROS 2: the stabilizer as a node for real robots ([`node`]) and the simulator as a ROS 2
//! robot ([`sim`]), over `ros2-client` (pure Rust DDS, no ROS installation). Topics, types,
//! QoS and rates: `docs/ros2.md`.
//!
//! The node's logic is transport-free ([`core::NodeCore`]) so it can be tested by feeding
//! its message handlers directly; [`node::run`] wires it to DDS.

pub mod clock;
pub mod config;
pub mod core;
pub mod dds;
pub mod error;
pub mod msg;
pub mod node;
pub mod point_head;
pub mod point_head_action;
pub mod record;
pub mod ros_diagnostics;
pub mod sim;
pub mod stats;
pub mod texture;

pub use self::config::NodeConfig;
pub use self::core::{NodeCore, NodeFaults, SlipTracker, TickOutput, DIAGNOSTICS_LAYOUT};
pub use self::error::{ConfigError, DdsError, NodeError, SimError};
pub use self::ros_diagnostics::DiagnosticsAggregator;
pub use self::texture::TextureCamera;
