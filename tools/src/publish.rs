//! Sending a plan to a running node and reading its answer (`dcm_walking publish-plan`, the
//! demo, the system tests).
//!
//! A [`PlanClient`] is a participant of its own ([`dds_context`]) with a publisher on
//! `/dcm/footstep_plan` and a subscription to `/dcm/plan_status`. The plan topic is volatile
//! (a default ROS 2 publisher must match the node), so a plan sent before the node's
//! subscription is matched is lost: [`PlanClient::wait_for_node`] waits for the match first.
//! The status subscription is transient local ([`plan_status_subscription_qos`]), so an answer
//! the node sent before this participant's reader was matched is still delivered; statuses are
//! told apart by plan id.
//!
//! Matching is only visible through `ros2-client`'s `Spinner`, which a [`PlanClient`] runs on a
//! thread of its own and stops when dropped.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, Node, QosProfile, Subscription};

use crate::core::plan::Plan;

use crate::ros::context::{dds_context, new_node, ContextError, DdsConfig};
use crate::ros::msg::{FootstepPlan, PlanStatus, Time};
use crate::ros::plan_msg::plan_to_msg;
use crate::ros::qos::{
    create_publisher, create_subscription, one_shot_publisher_qos, CountingPublisher,
    EndpointError, SendOutcome, DEFAULT_DEPTH,
};
use crate::ros::topics;

/// Reliable, transient local, keep last 10: a plan-status reader that also receives the
/// statuses the node sent before the reader was matched (the node's status writer is
/// transient local, see [`crate::ros::qos`]).
pub fn plan_status_subscription_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// Why a plan could not be sent or answered.
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// The participant or node could not be created.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// The publisher or subscription could not be created.
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// The node's spinner could not be created.
    #[error("cannot create the discovery spinner: {0}")]
    Spinner(#[source] ros2_client::CreateError),
    /// The spinner thread could not be started.
    #[error("cannot start the discovery thread: {0}")]
    SpinnerThread(#[source] std::io::Error),
    /// No node subscribed to the plan topic in time.
    #[error("no node subscribed to {topic} within {waited:?} (is dcm_walking_node running on domain {domain_id}?)")]
    NoNode {
        /// The plan topic.
        topic: String,
        /// DDS domain searched.
        domain_id: u16,
        /// How long it waited.
        waited: Duration,
    },
    /// The plan could not be written.
    #[error("plan {plan_id} could not be sent on {topic} ({outcome:?})")]
    SendFailed {
        /// The plan's id.
        plan_id: u32,
        /// The plan topic.
        topic: String,
        /// What the publisher reported.
        outcome: SendOutcome,
    },
    /// The node did not answer in time.
    #[error("no {wanted} status for plan {plan_id} arrived on {topic} within {waited:?}")]
    NoAnswer {
        /// The plan's id.
        plan_id: u32,
        /// What was awaited, e.g. "accepted/rejected".
        wanted: &'static str,
        /// The status topic.
        topic: String,
        /// How long it waited.
        waited: Duration,
    },
}

/// A participant that sends plans and reads plan statuses. Drop it to leave the domain.
pub struct PlanClient {
    // Fields drop in this order after `Drop::drop` stopped the spinner.
    publisher: CountingPublisher<FootstepPlan>,
    statuses: Subscription<PlanStatus>,
    node: Node,
    _context: Context,
    spinner: Option<JoinHandle<()>>,
    /// Statuses received and not yet returned, oldest first.
    pending: Mutex<VecDeque<PlanStatus>>,
    world_frame: String,
    domain_id: u16,
    plan_topic: String,
    status_topic: String,
}

impl std::fmt::Debug for PlanClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanClient")
            .field("domain_id", &self.domain_id)
            .field("plan_topic", &self.plan_topic)
            .field("status_topic", &self.status_topic)
            .finish_non_exhaustive()
    }
}

impl PlanClient {
    /// A client named `node_name` on the default topics, sending plans in `world_frame`.
    pub fn new(
        dds: &DdsConfig,
        node_name: &str,
        world_frame: &str,
    ) -> Result<PlanClient, PublishError> {
        PlanClient::with_topics(
            dds,
            node_name,
            world_frame,
            topics::FOOTSTEP_PLAN,
            topics::PLAN_STATUS,
        )
    }

    /// A client on the given (absolute) plan and status topics.
    pub fn with_topics(
        dds: &DdsConfig,
        node_name: &str,
        world_frame: &str,
        plan_topic: &str,
        status_topic: &str,
    ) -> Result<PlanClient, PublishError> {
        let context = dds_context(dds)?;
        let mut node = new_node(&context, "/", node_name)?;
        let publisher = create_publisher::<FootstepPlan>(
            &mut node,
            plan_topic,
            one_shot_publisher_qos(Duration::from_secs(1)),
        )?;
        let statuses = create_subscription::<PlanStatus>(
            &mut node,
            status_topic,
            plan_status_subscription_qos(),
        )?;
        let spinner = node.spinner().map_err(PublishError::Spinner)?;
        let handle = std::thread::Builder::new()
            .name(format!("{node_name}_spinner"))
            .spawn(move || {
                if let Err(e) = smol::block_on(spinner.spin()) {
                    log::warn!("plan client spinner stopped: {e:?}");
                }
            })
            .map_err(PublishError::SpinnerThread)?;
        Ok(PlanClient {
            publisher,
            statuses,
            node,
            _context: context,
            spinner: Some(handle),
            pending: Mutex::new(VecDeque::new()),
            world_frame: world_frame.to_owned(),
            domain_id: dds.domain_id,
            plan_topic: plan_topic.to_owned(),
            status_topic: status_topic.to_owned(),
        })
    }

    /// Waits (at most `timeout`) until a node's subscription to the plan topic is matched.
    pub fn wait_for_node(&self, timeout: Duration) -> Result<(), PublishError> {
        let deadline = Instant::now() + timeout;
        while self.publisher.subscription_count(&self.node) == 0 {
            if Instant::now() >= deadline {
                return Err(PublishError::NoNode {
                    topic: self.plan_topic.clone(),
                    domain_id: self.domain_id,
                    waited: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }

    /// Sends `plan` with id `plan_id`, stamped now.
    pub fn send(&self, plan: &Plan, plan_id: u32) -> Result<(), PublishError> {
        let message = plan_to_msg(plan, plan_id, &self.world_frame, Time::now());
        self.send_message(message)
    }

    /// Sends a prepared message as is (tests send malformed ones).
    pub fn send_message(&self, message: FootstepPlan) -> Result<(), PublishError> {
        let plan_id = message.plan_id;
        match self.publisher.publish(message) {
            SendOutcome::Sent => Ok(()),
            outcome => Err(PublishError::SendFailed {
                plan_id,
                topic: self.plan_topic.clone(),
                outcome,
            }),
        }
    }

    fn drain(&self) {
        let Ok(mut pending) = self.pending.lock() else {
            return;
        };
        loop {
            match self.statuses.take() {
                Ok(Some((status, _))) => pending.push_back(status),
                Ok(None) => break,
                Err(e) => {
                    log::warn!("undecodable PlanStatus on {}: {e}", self.status_topic);
                    break;
                }
            }
        }
    }

    /// The next status about `plan_id` (statuses of other plans are discarded), waiting at
    /// most until `deadline`; `None` when none arrived.
    pub fn next_status(&self, plan_id: u32, deadline: Instant) -> Option<PlanStatus> {
        self.next_matching(deadline, |s| s.plan_id == plan_id)
    }

    /// The next status about any plan, oldest first, waiting at most until `deadline`.
    pub fn next_any_status(&self, deadline: Instant) -> Option<PlanStatus> {
        self.next_matching(deadline, |_| true)
    }

    fn next_matching(
        &self,
        deadline: Instant,
        wanted: impl Fn(&PlanStatus) -> bool,
    ) -> Option<PlanStatus> {
        loop {
            self.drain();
            if let Ok(mut pending) = self.pending.lock() {
                while let Some(status) = pending.pop_front() {
                    if wanted(&status) {
                        return Some(status);
                    }
                }
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Waits (at most `timeout`) for the node's answer to `plan_id`: `ACCEPTED` or `REJECTED`.
    pub fn wait_answer(&self, plan_id: u32, timeout: Duration) -> Result<PlanStatus, PublishError> {
        let deadline = Instant::now() + timeout;
        while let Some(status) = self.next_status(plan_id, deadline) {
            if matches!(status.status, PlanStatus::ACCEPTED | PlanStatus::REJECTED) {
                return Ok(status);
            }
        }
        Err(PublishError::NoAnswer {
            plan_id,
            wanted: "accepted/rejected",
            topic: self.status_topic.clone(),
            waited: timeout,
        })
    }

    /// The status topic.
    pub fn status_topic(&self) -> &str {
        &self.status_topic
    }
}

/// How long dropping a [`PlanClient`] waits for its spinner thread to stop.
pub const SPINNER_STOP_TIMEOUT: Duration = Duration::from_secs(5);

impl Drop for PlanClient {
    /// Stops the spinner and waits for its thread at most [`SPINNER_STOP_TIMEOUT`]; a thread
    /// that does not stop by then is left running (detached) and logged, naming it.
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(handle) = self.spinner.take() {
            let deadline = Instant::now() + SPINNER_STOP_TIMEOUT;
            while !handle.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(2));
            }
            if handle.is_finished() {
                let _ = handle.join();
            } else {
                log::error!(
                    "the spinner thread of plan client {:?} (domain {}) did not stop within {:?}; left running",
                    handle.thread().name().unwrap_or("?"),
                    self.domain_id,
                    SPINNER_STOP_TIMEOUT
                );
            }
        }
    }
}

/// A plan id for a plan sent now: the low 32 bits of the Unix time in milliseconds, never 0
/// (0 means "no plan" in the setpoint bundle).
pub fn fresh_plan_id() -> u32 {
    let millis = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(1);
    let id = (millis & u128::from(u32::MAX)) as u32;
    id.max(1)
}

/// Sends `plan` as `plan_id` to the node on `dds` (waiting at most `timeout` for the node and
/// then for its answer) and returns the answer, `ACCEPTED` or `REJECTED` with its reason.
pub fn publish_plan(
    dds: &DdsConfig,
    plan: &Plan,
    plan_id: u32,
    world_frame: &str,
    timeout: Duration,
) -> Result<PlanStatus, PublishError> {
    let client = PlanClient::new(dds, "dcm_walking_publish_plan", world_frame)?;
    let start = Instant::now();
    client.wait_for_node(timeout)?;
    client.send(plan, plan_id)?;
    let left = timeout
        .saturating_sub(start.elapsed())
        .max(Duration::from_millis(100));
    client.wait_answer(plan_id, left)
}
