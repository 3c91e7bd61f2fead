//! QoS profiles of every topic, and publishers that never block the control loop.
//!
//! # QoS, and why it matches default `rclcpp`/`rclpy` endpoints
//!
//! ROS 2's default profile (`rmw_qos_profile_default`) is reliable, volatile, keep last 10.
//! A reliable writer matches both reliable and best-effort readers; a transient-local writer
//! matches volatile and transient-local readers; a best-effort reader matches every writer.
//!
//! | topic | direction | reliability | durability | history |
//! |---|---|---|---|---|
//! | `/dcm/com`, `/dcm/dcm`, `/dcm/vrp`, `/dcm/contact_wrench[/left\|/right]`, `/dcm/setpoint` | node publishes | reliable, never blocks (`WhenFull::Fail`) | volatile | keep last 100 |
//! | `/dcm/plan_status` | node publishes | reliable, never blocks | transient local | keep last 10 |
//! | `/dcm/footstep_plan` | node subscribes | reliable | volatile | keep last 10 |
//! | `/dcm/com_state` | node subscribes | best effort | volatile | keep last 1 |
//! | `/diagnostics` | node publishes | reliable, never blocks | volatile | keep last 100 |
//! | `/dcm/com_state` | mock estimator publishes | reliable, never blocks | volatile | keep last 100 |
//! | `/dcm/footstep_plan` | `publish-plan` publishes | reliable (waits ≤ 1 s when full) | volatile | keep last 10 |
//!
//! So a default `rclcpp`/`rclpy` subscriber receives every stream, a default publisher of
//! plans or CoM states reaches the node, and `ros2 topic echo /dcm/plan_status
//! --qos-durability transient_local` also shows the statuses sent before it started. The CoM
//! state is read best effort with depth 1 because only the newest estimate matters; that also
//! accepts estimators that publish with the `sensor_data` profile. The plan subscription stays
//! volatile, since a transient-local reader would not match a default (volatile) publisher; a
//! plan publisher therefore waits until the node's subscription is matched before sending.
//!
//! # Never blocking
//!
//! RustDDS's reliable writers wait up to 100 ms by default when the history is full of
//! unacknowledged samples. The loop's publishers use `WhenFull::Fail`: a full window makes the
//! write fail at once, the sample is dropped and [`CountingPublisher`] counts it.
//!
//! The send window of a reliable writer is counted from the oldest sample that **any**
//! matched reliable reader has not acknowledged (RustDDS keeps the minimum acknowledgement
//! over all reliable readers). In RustDDS 0.15.1 its size is `ResourceLimits.max_samples`,
//! 8192 samples when unset; the keep-last depth only bounds what is retained. So one slow
//! reliable subscriber — a loaded `ros2 topic echo`, a recorder that polls late — limits the
//! writer for **all** its readers once 8192 samples wait for its acknowledgement; and a
//! reliable subscriber killed without leaving stays matched until its lease ends (50 s), so
//! the streams stop for everyone from 8.2 s after its death until then (docs/interfaces.md, known
//! defect; `tests/ros_faults.rs`). A reader that cannot keep up should subscribe best effort:
//! it then never holds the writer back. The streams keep [`STREAM_DEPTH`] = 100 samples for
//! late repairs.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Name, Node, Publisher, QosProfile, Subscription, WriteError};

use super::msg::RosMessage;

/// Depth of the keep-last history of plans and statuses (as ROS 2's default profile)
/// \[samples\].
pub const DEFAULT_DEPTH: usize = 10;

/// Depth of the keep-last history of the streams published every tick \[samples\]: 0.1 s at
/// 1 kHz (see the module docs for the send window).
pub const STREAM_DEPTH: usize = 100;

/// Reliable, volatile, keep last [`STREAM_DEPTH`], never blocking: every stream the control
/// loop publishes.
pub fn stream_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: STREAM_DEPTH,
        })
}

/// Reliable, transient local, keep last 10, never blocking: `/dcm/plan_status` (a late
/// joiner gets the last 10 statuses).
pub fn status_publisher_qos() -> QosProfile {
    stream_publisher_qos()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// Reliable, volatile, keep last 10: subscriptions to plans and statuses (matches default
/// publishers and ours).
pub fn reliable_subscription_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// Best effort, volatile, keep last 1: subscriptions where only the newest sample matters
/// (`/dcm/com_state` in the node, the commanded wrench in the mock estimator).
pub fn latest_only_subscription_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// Reliable, volatile, keep last 10, waiting at most `max_wait` when full: one-shot publishers
/// outside the loop (the plan publisher), where waiting a little is better than dropping.
pub fn one_shot_publisher_qos(max_wait: Duration) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(max_wait))
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// Creating a topic, publisher or subscription failed.
#[derive(Debug, thiserror::Error)]
pub enum EndpointError {
    /// The topic name is not a valid absolute ROS 2 name.
    #[error("invalid topic name {name:?}: {message}")]
    TopicName {
        /// The name.
        name: String,
        /// Why.
        message: String,
    },
    /// `ros2-client` refused to create the endpoint.
    #[error("cannot create {what} on {topic}: {message}")]
    Create {
        /// "topic", "publisher" or "subscription".
        what: &'static str,
        /// The topic name.
        topic: String,
        /// The library's error, printed.
        message: String,
    },
    /// The poll the receiving thread waits on its subscriptions with could not be made or
    /// a subscription could not be registered with it.
    #[error("cannot wait on {topic}: {source}")]
    Wait {
        /// The topic name.
        topic: String,
        /// The system's error.
        source: std::io::Error,
    },
}

/// Parses an absolute topic name such as `/dcm/vrp`. Relative names are refused, because
/// `ros2-client` mangles relative names under the root namespace (`rt//name`).
fn absolute_topic_name(name: &str) -> Result<Name, EndpointError> {
    if !name.starts_with('/') {
        return Err(EndpointError::TopicName {
            name: name.to_owned(),
            message: "must be absolute (start with '/')".to_owned(),
        });
    }
    Name::parse(name).map_err(|e| EndpointError::TopicName {
        name: name.to_owned(),
        message: format!("{e:?}"),
    })
}

/// The DDS topic of `M` on the absolute `topic`.
fn create_topic<M: RosMessage>(
    node: &Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic, EndpointError> {
    let name = absolute_topic_name(topic)?;
    node.create_topic(&name, M::type_name(), qos)
        .map_err(|e| EndpointError::Create {
            what: "topic",
            topic: topic.to_owned(),
            message: e.to_string(),
        })
}

/// Creates a publisher of `M` on the absolute `topic` with `qos`, wrapped so that failed and
/// dropped sends are counted.
pub fn create_publisher<M: RosMessage>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<CountingPublisher<M>, EndpointError> {
    let dds_topic = create_topic::<M>(node, topic, &qos)?;
    let publisher = node
        .create_publisher::<M>(&dds_topic, Some(qos))
        .map_err(|e| EndpointError::Create {
            what: "publisher",
            topic: topic.to_owned(),
            message: e.to_string(),
        })?;
    Ok(CountingPublisher {
        topic: topic.to_owned(),
        publisher,
        counters: Arc::new(PublishCounters::default()),
    })
}

/// Creates a subscription to `M` on the absolute `topic` with `qos`.
pub fn create_subscription<M: RosMessage>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, EndpointError> {
    let dds_topic = create_topic::<M>(node, topic, &qos)?;
    node.create_subscription::<M>(&dds_topic, Some(qos))
        .map_err(|e| EndpointError::Create {
            what: "subscription",
            topic: topic.to_owned(),
            message: e.to_string(),
        })
}

/// Send counters of one publisher, shareable with a diagnostics thread.
#[derive(Debug, Default)]
pub struct PublishCounters {
    sent: AtomicU64,
    dropped: AtomicU64,
    failed: AtomicU64,
}

/// A snapshot of [`PublishCounters`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PublishStats {
    /// Samples handed to DDS.
    pub sent: u64,
    /// Samples dropped because the reliable send window was full (the write would block).
    pub dropped: u64,
    /// Samples lost to any other write error (serialization, I/O, ...).
    pub failed: u64,
}

impl PublishCounters {
    /// The current counts.
    pub fn snapshot(&self) -> PublishStats {
        PublishStats {
            sent: self.sent.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
            failed: self.failed.load(Ordering::Relaxed),
        }
    }
}

/// What became of one [`CountingPublisher::publish`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SendOutcome {
    /// Handed to DDS.
    Sent,
    /// Dropped: the send window was full.
    Dropped,
    /// Lost to another write error (logged once per 1000 failures).
    Failed,
}

/// A publisher that never blocks longer than its QoS allows (zero for the loop's publishers)
/// and counts what it could not send.
pub struct CountingPublisher<M: RosMessage> {
    topic: String,
    publisher: Publisher<M>,
    counters: Arc<PublishCounters>,
}

impl<M: RosMessage> std::fmt::Debug for CountingPublisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CountingPublisher")
            .field("topic", &self.topic)
            .finish_non_exhaustive()
    }
}

impl<M: RosMessage> CountingPublisher<M> {
    /// Publishes `message` and counts the outcome.
    pub fn publish(&self, message: M) -> SendOutcome {
        match self.publisher.publish(message) {
            Ok(()) => {
                self.counters.sent.fetch_add(1, Ordering::Relaxed);
                SendOutcome::Sent
            }
            Err(WriteError::WouldBlock { .. }) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                SendOutcome::Dropped
            }
            Err(e) => {
                let n = self.counters.failed.fetch_add(1, Ordering::Relaxed);
                if n.is_multiple_of(1000) {
                    log::warn!(
                        "publishing on {} failed ({} so far): {e}",
                        self.topic,
                        n + 1
                    );
                }
                SendOutcome::Failed
            }
        }
    }

    /// The topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The counts so far.
    pub fn stats(&self) -> PublishStats {
        self.counters.snapshot()
    }

    /// A handle on the counters (e.g. for a diagnostics thread).
    pub fn counters(&self) -> Arc<PublishCounters> {
        Arc::clone(&self.counters)
    }

    /// Number of matched subscriptions (`node` must be the one that created this publisher).
    pub fn subscription_count(&self, node: &Node) -> usize {
        self.publisher.get_subscription_count(node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn loop_publishers_never_block() {
        for (q, depth) in [(stream_publisher_qos(), 100), (status_publisher_qos(), 10)] {
            assert_eq!(
                q.reliability,
                Reliability::Reliable {
                    when_full: WhenFull::Fail
                }
            );
            assert_eq!(q.history, History::KeepLast { depth });
        }
        assert_eq!(stream_publisher_qos().durability, Durability::Volatile);
        assert_eq!(
            status_publisher_qos().durability,
            Durability::TransientLocal
        );
        assert_eq!(
            latest_only_subscription_qos().reliability,
            Reliability::BestEffort
        );
        assert_eq!(
            one_shot_publisher_qos(Duration::from_secs(1)).reliability,
            Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_secs(1))
            }
        );
        assert_eq!(
            one_shot_publisher_qos(Duration::from_secs(1)).history,
            History::KeepLast { depth: 10 }
        );
    }

    #[test]
    fn only_absolute_topic_names() {
        assert!(absolute_topic_name("/dcm/vrp").is_ok());
        assert!(absolute_topic_name("dcm/vrp").is_err());
        assert!(absolute_topic_name("/dcm//vrp").is_err());
        assert!(absolute_topic_name("/dcm/").is_err());
    }
}
