//! Thin helpers over `ros2-client`: a participant on a chosen domain, QoS profiles from
//! `node.toml`, topics from absolute ROS names.

use super::config::{split_topic, Reliability};
use super::error::DdsError;
use super::msg::TypeName;
use ros2_client::dds::{Context, ContextOptions, Node, Publisher, Subscription};
use ros2_client::qos::{Durability, History, QosProfile, Reliability as R, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::time::Duration;

/// A ROS 2 node named `name` on DDS domain `domain_id`.
pub fn node(domain_id: u16, name: &str) -> Result<Node, DdsError> {
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain_id))
        .map_err(|e| DdsError::new(format!("DDS participant on domain {domain_id}"), e))?;
    ctx.new_node(
        NodeName::new("/", name).map_err(|e| DdsError::new(format!("node name {name}"), e))?,
        NodeOptions::new().enable_rosout(false),
    )
    .map_err(|e| DdsError::new(format!("ROS 2 node {name}"), e))
}

/// Keep-last `depth`, volatile (or transient-local when `latched`), with `reliability`. A
/// reliable writer waits at most 2 ms for room, so a stalled reader cannot stall the loop.
pub fn qos(reliability: Reliability, depth: u32, latched: bool) -> QosProfile {
    let r = match reliability {
        Reliability::BestEffort => R::BestEffort,
        Reliability::Reliable => R::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(2)),
        },
    };
    QosProfile::subscription_default()
        .reliability(r)
        .durability(if latched {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast {
            depth: depth.max(1) as usize,
        })
}

fn topic(
    node: &Node,
    name: &str,
    t: TypeName,
    q: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, DdsError> {
    let what = || format!("topic {name}");
    let (ns, base) = split_topic(name).map_err(|e| DdsError {
        what: what(),
        detail: e,
    })?;
    let n = Name::new(&ns, &base).map_err(|e| DdsError::new(what(), e))?;
    node.create_topic(&n, MessageTypeName::new(t.0, t.1), q)
        .map_err(|e| DdsError::new(what(), e))
}

/// A publisher of `M` on topic `name`.
pub fn publisher<M: Serialize>(
    node: &mut Node,
    name: &str,
    t: TypeName,
    q: &QosProfile,
) -> Result<Publisher<M>, DdsError> {
    let tp = topic(node, name, t, q)?;
    node.create_publisher(&tp, Some(q.clone()))
        .map_err(|e| DdsError::new(format!("publisher {name}"), e))
}

/// A subscription to `M` on topic `name`.
pub fn subscription<M: DeserializeOwned + 'static>(
    node: &mut Node,
    name: &str,
    t: TypeName,
    q: &QosProfile,
) -> Result<Subscription<M>, DdsError> {
    let tp = topic(node, name, t, q)?;
    node.create_subscription(&tp, Some(q.clone()))
        .map_err(|e| DdsError::new(format!("subscription {name}"), e))
}
