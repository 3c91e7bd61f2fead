//! The node's DDS side: its endpoints, the receiving thread ([`inbound`]) and the publishing
//! thread ([`outbound`]), and the conversions between messages and controller types.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{Node, Subscription};

use crate::core::contact::FootWrenchResult;
use crate::core::controller::{
    ComEstimate, ControllerState, PlanBuilder, PlanReference, PlanRefusal, PreparedPlan, Setpoint,
};
use crate::core::types::{FootContact, FootPose, Side, Vec3, Wrench};

use super::diagnostics::{diagnostics, DiagnosticsState};
use super::handoff::{InboundAnswer, InboundRings, LoopEvent, OutboundRings, Received};
use super::{NodeConfig, NodeTopics, TopicStats};
use crate::ros::codes::{contact_to_u8, feedback_to_u8, guard_to_u8, side_to_u8, state_to_u8};
use crate::ros::markers::{marker_period, markers, PlanPreview, PreviewSelector};
use crate::ros::msg::{
    self, ComState, DiagnosticArray, FootstepPlan, Header, MarkerArray, PlanStatus, PointStamped,
    Time, WrenchStamped,
};
use crate::ros::plan_msg::{plan_from_msg, PlanMsgError};
use crate::ros::qos::{
    create_publisher, create_subscription, latest_only_subscription_qos, reliable_subscription_qos,
    status_publisher_qos, stream_publisher_qos, CountingPublisher, EndpointError,
};

/// The node's subscriptions and publishers.
#[derive(Debug)]
pub struct Endpoints {
    inputs: Inputs,
    out: Outputs,
}

/// The node's subscriptions, registered with the poll the receiving thread waits on.
pub struct Inputs {
    plans: Subscription<FootstepPlan>,
    estimates: Subscription<ComState>,
    poll: mio::Poll,
}

/// The poll tokens of the two subscriptions.
const PLANS: mio::Token = mio::Token(0);
const ESTIMATES: mio::Token = mio::Token(1);

/// The node's publishers.
#[derive(Debug)]
pub struct Outputs {
    com: CountingPublisher<PointStamped>,
    dcm: CountingPublisher<PointStamped>,
    vrp: CountingPublisher<PointStamped>,
    contact_wrench: CountingPublisher<WrenchStamped>,
    left: CountingPublisher<WrenchStamped>,
    right: CountingPublisher<WrenchStamped>,
    foot_left: CountingPublisher<msg::PoseStamped>,
    foot_right: CountingPublisher<msg::PoseStamped>,
    setpoint: CountingPublisher<msg::Setpoint>,
    status: CountingPublisher<PlanStatus>,
    diagnostics: CountingPublisher<DiagnosticArray>,
    markers: CountingPublisher<MarkerArray>,
}

impl std::fmt::Debug for Inputs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Inputs")
            .field("poll", &self.poll)
            .finish_non_exhaustive()
    }
}

impl Endpoints {
    /// Creates every endpoint of the node on `node`.
    pub fn create(node: &mut Node, t: &NodeTopics) -> Result<Endpoints, EndpointError> {
        let wait = |topic: &str| {
            let topic = topic.to_owned();
            move |source| EndpointError::Wait { topic, source }
        };
        let mut plans = create_subscription(node, &t.footstep_plan, reliable_subscription_qos())?;
        let mut estimates =
            create_subscription(node, &t.com_state, latest_only_subscription_qos())?;
        let poll = mio::Poll::new().map_err(wait(&t.footstep_plan))?;
        poll.registry()
            .register(&mut plans, PLANS, mio::Interest::READABLE)
            .map_err(wait(&t.footstep_plan))?;
        poll.registry()
            .register(&mut estimates, ESTIMATES, mio::Interest::READABLE)
            .map_err(wait(&t.com_state))?;
        Ok(Endpoints {
            inputs: Inputs {
                plans,
                estimates,
                poll,
            },
            out: Outputs {
                com: create_publisher(node, &t.com, stream_publisher_qos())?,
                dcm: create_publisher(node, &t.dcm, stream_publisher_qos())?,
                vrp: create_publisher(node, &t.vrp, stream_publisher_qos())?,
                contact_wrench: create_publisher(node, &t.contact_wrench, stream_publisher_qos())?,
                left: create_publisher(node, &t.contact_wrench_left, stream_publisher_qos())?,
                right: create_publisher(node, &t.contact_wrench_right, stream_publisher_qos())?,
                foot_left: create_publisher(node, &t.foot_left, stream_publisher_qos())?,
                foot_right: create_publisher(node, &t.foot_right, stream_publisher_qos())?,
                setpoint: create_publisher(node, &t.setpoint, stream_publisher_qos())?,
                status: create_publisher(node, &t.plan_status, status_publisher_qos())?,
                diagnostics: create_publisher(node, &t.diagnostics, stream_publisher_qos())?,
                markers: create_publisher(node, &t.markers, stream_publisher_qos())?,
            },
        })
    }

    /// The subscriptions, for the receiving thread, and the publishers, for the publishing
    /// thread.
    pub fn split(&mut self) -> (&mut Inputs, &Outputs) {
        (&mut self.inputs, &self.out)
    }
}

impl Outputs {
    fn stats(&self) -> Vec<TopicStats> {
        let t = |p: (&str, crate::ros::qos::PublishStats)| TopicStats {
            topic: p.0.to_owned(),
            stats: p.1,
        };
        vec![
            t((self.com.topic(), self.com.stats())),
            t((self.dcm.topic(), self.dcm.stats())),
            t((self.vrp.topic(), self.vrp.stats())),
            t((self.contact_wrench.topic(), self.contact_wrench.stats())),
            t((self.left.topic(), self.left.stats())),
            t((self.right.topic(), self.right.stats())),
            t((self.setpoint.topic(), self.setpoint.stats())),
            t((self.status.topic(), self.status.stats())),
            t((self.diagnostics.topic(), self.diagnostics.stats())),
            t((self.markers.topic(), self.markers.stats())),
        ]
    }

    fn lost(&self) -> u64 {
        self.stats()
            .iter()
            .map(|t| t.stats.dropped + t.stats.failed)
            .sum()
    }
}

/// Why a plan message is answered `REJECTED` by the receiving thread.
#[derive(Debug, thiserror::Error)]
enum PlanRejection {
    /// The message does not convert into a plan (frame, count, enumerations, orientations).
    #[error(transparent)]
    Invalid(#[from] PlanMsgError),
    /// The controller's rules refuse the plan.
    #[error(transparent)]
    Refused(#[from] PlanRefusal),
    /// The loop is not taking plans fast enough.
    #[error("plan rejected: {0} plans are already waiting for the control loop")]
    Backlog(usize),
    /// The message could not be decoded.
    #[error("plan message could not be decoded: {0}")]
    Undecodable(ros2_client::ReadError),
}

/// What the receiving thread counted.
#[derive(Clone, Copy, Debug, Default)]
pub struct InboundCounts {
    /// Estimates passed to the loop.
    pub estimates: u64,
    /// Estimates dropped here (wrong frame, non-finite, undecodable).
    pub estimates_undecodable: u64,
    /// Estimates the full ring could not take.
    pub estimates_dropped: u64,
    /// Plans rejected here.
    pub plans_rejected: u64,
    /// Plans the full ring could not take.
    pub plans_dropped: u64,
}

/// System time now, as seconds since the Unix epoch \[s\].
pub fn system_seconds() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// How often the receiving thread looks at the shutdown flag and the rings from the loop
/// when no message arrives in between.
const INBOUND_IDLE: Duration = Duration::from_millis(20);

/// The receiving thread: waits for estimates and plans on one poll (no polling loop: woken
/// by the DDS thread when a sample arrives, and every 20 ms to look at the rings
/// from the loop and at `shutdown`), converts and checks them, prepares plans for the loop's
/// current stance, hands everything to the loop. `start` is the controller clock's origin.
/// Returns its counts when `shutdown` is set.
pub fn inbound(
    inputs: &mut Inputs,
    config: &NodeConfig,
    mut builder: PlanBuilder,
    mut rings: InboundRings,
    start: Instant,
    shutdown: &AtomicBool,
) -> InboundCounts {
    let mut counts = InboundCounts::default();
    let mut reference: Result<PlanReference, PlanRefusal> = Err(PlanRefusal::NoEstimate);
    let lead = replan_lead(config.rate);
    let mut events = mio::Events::with_capacity(2);
    while !shutdown.load(Ordering::Relaxed) {
        // Both subscriptions are drained after every wake, whichever token woke it (and after
        // a timeout too): a sample is never left behind by a lost or merged edge.
        if let Err(e) = inputs.poll.poll(&mut events, Some(INBOUND_IDLE)) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                log::error!("receiving thread: poll failed: {e}");
                std::thread::sleep(INBOUND_IDLE);
            }
        }
        while let Ok(spent) = rings.spent.pop() {
            builder.recycle(*spent);
        }
        while let Ok((position, yaw)) = rings.stance_tolerances.pop() {
            if let Err(e) = builder.set_stance_tolerances(position, yaw) {
                log::warn!("stance tolerances not changed: {e}");
            }
        }
        while let Ok(r) = rings.reference.pop() {
            reference = r;
        }
        // A take that fails has consumed its sample (RustDDS advances the read pointer on
        // errors), so each loop ends.
        loop {
            match inputs.estimates.take() {
                Ok(None) => break,
                Ok(Some((state, _))) => {
                    let clock_offset = system_seconds() - start.elapsed().as_secs_f64();
                    match estimate_from_msg(&state, &config.world_frame, clock_offset) {
                        Some(estimate) => {
                            let received = Received {
                                estimate,
                                at: Instant::now(),
                            };
                            if rings.estimates.push(received).is_ok() {
                                counts.estimates += 1;
                            } else {
                                counts.estimates_dropped += 1;
                            }
                        }
                        None => counts.estimates_undecodable += 1,
                    }
                }
                Err(e) => {
                    counts.estimates_undecodable += 1;
                    if counts.estimates_undecodable.is_power_of_two() {
                        log::warn!(
                            "undecodable ComState ({} so far): {e}",
                            counts.estimates_undecodable
                        );
                    }
                }
            }
        }
        loop {
            let (plan_id, result) = match inputs.plans.take() {
                Ok(None) => break,
                Ok(Some((message, _))) => {
                    let switch = start.elapsed().as_secs_f64() + lead;
                    let prepared = prepare(&mut builder, &message, config, &reference, switch);
                    (message.plan_id, prepared)
                }
                // No plan id can be read from an undecodable message: answer for id 0.
                Err(e) => (0, Err(PlanRejection::Undecodable(e))),
            };
            hand_over(&mut builder, &mut rings, &mut counts, plan_id, result);
        }
    }
    counts
}

/// Hands a prepared plan to the loop (its preview to the publishing thread first), or answers
/// its rejection `REJECTED` through the publishing thread.
fn hand_over(
    builder: &mut PlanBuilder,
    rings: &mut InboundRings,
    counts: &mut InboundCounts,
    plan_id: u32,
    result: Result<Box<PreparedPlan>, PlanRejection>,
) {
    let result = result.inspect(|prepared| {
        // Ahead of the plan, so the publishing thread has it when the loop accepts.
        let preview = Box::new(PlanPreview::of_prepared(prepared));
        if rings.previews.push(preview).is_err() {
            log::warn!("plan {plan_id}: no markers preview (hand-off full)");
        }
    });
    let result = result.and_then(|prepared| {
        rings
            .plans
            .push(prepared)
            .map_err(|rtrb::PushError::Full(p)| {
                builder.recycle(*p);
                counts.plans_dropped += 1;
                PlanRejection::Backlog(rings.plans.buffer().capacity())
            })
    });
    if let Err(rejection) = result {
        counts.plans_rejected += 1;
        log::warn!("plan {plan_id} rejected: {rejection}");
        let answer = InboundAnswer {
            plan_id,
            reason: rejection.to_string(),
            stamp: Time::from_secs_f64(system_seconds()),
        };
        if rings.answers.push(answer).is_err() {
            log::warn!("plan {plan_id}: answer lost (status hand-off full)");
        }
    }
}

/// How far ahead \[s\] of its preparation a replacement is switched in: the time the hand-off
/// to the loop takes, with room (10 ms, or three loop periods at a loop rate \[Hz\] below
/// 300 Hz). A replacement the loop takes after its switch time is answered `REJECTED`.
pub fn replan_lead(rate: f64) -> f64 {
    (3.0 / rate).max(0.01)
}

/// A plan message converted, validated and planned for `reference` (a replacement of the
/// walk switched in at controller time `switch` \[s\]).
fn prepare(
    builder: &mut PlanBuilder,
    message: &FootstepPlan,
    config: &NodeConfig,
    reference: &Result<PlanReference, PlanRefusal>,
    switch: f64,
) -> Result<Box<PreparedPlan>, PlanRejection> {
    // Converted here, validated once by the builder with the controller's limits.
    let max_footsteps = config.controller.plan_limits.max_footsteps;
    let plan = plan_from_msg(message, &config.world_frame, max_footsteps)?;
    let reference = reference.as_ref().map_err(|e| e.clone())?;
    Ok(Box::new(builder.prepare(
        &plan,
        message.plan_id,
        reference,
        switch,
    )?))
}

/// The estimate of a `ComState` in `world_frame`, its stamp mapped onto the controller clock
/// by subtracting `clock_offset` = system time − controller time \[s\]; `None` for another
/// frame or non-finite values.
pub fn estimate_from_msg(
    state: &ComState,
    world_frame: &str,
    clock_offset: f64,
) -> Option<ComEstimate> {
    if state.header.frame_id != world_frame {
        return None;
    }
    let com_position = state.position.to_finite_vec3("position").ok()?;
    let com_velocity = state.velocity.to_finite_vec3("velocity").ok()?;
    Some(ComEstimate {
        time: state.header.stamp.as_secs_f64() - clock_offset,
        com_position,
        com_velocity,
    })
}

/// The publishing thread: woken (unparked) by the loop after each tick, publishes what the
/// rings hold, oldest first: every setpoint on `/dcm/setpoint` and `/dcm/contact_wrench`, the
/// per-value topics of every [`NodeConfig::auxiliary_period`]-th one (`auxiliary_rate`,
/// 100 Hz by default) and the markers of every [`marker_period`]-th one (about 10 Hz) with the
/// preview of the plan the loop accepted; exits once `loop_done` is set and the rings are
/// drained. Returns the publishers' counts and the plans it answered `ACCEPTED` and
/// `REJECTED`.
pub fn outbound(
    out: &Outputs,
    config: &NodeConfig,
    mut rings: OutboundRings,
    loop_done: &AtomicBool,
) -> (Vec<TopicStats>, u64, u64) {
    let frame = config.world_frame.as_str();
    let mut accepted = 0;
    let mut rejected = 0;
    let mut diag = DiagnosticsState::default();
    let mut previews = PreviewSelector::default();
    let marker_every = marker_period(config.rate);
    let auxiliary_every = config.auxiliary_period();
    let mut setpoints: u64 = 0;
    let mut state_log = super::state_log::StateLog::default();
    loop {
        let done = loop_done.load(Ordering::Acquire);
        while let Ok(preview) = rings.previews.pop() {
            previews.offer(preview);
        }
        while let Ok((setpoint, stamp)) = rings.setpoints.pop() {
            state_log.observe(&setpoint);
            publish_setpoint(out, &setpoint, frame, stamp);
            if auxiliary_every.is_some_and(|n| setpoints.is_multiple_of(n)) {
                publish_auxiliary(out, &setpoint, frame, stamp);
            }
            if setpoints.is_multiple_of(marker_every) {
                publish_markers(out, &setpoint, &mut previews, config, stamp);
            }
            setpoints += 1;
        }
        while let Ok(event) = rings.events.pop() {
            let (plan_id, status, reason, stamp) = match event {
                LoopEvent::Accepted { plan_id, stamp } => {
                    accepted += 1;
                    previews.accepted(plan_id);
                    log::info!("plan {plan_id} accepted");
                    (plan_id, PlanStatus::ACCEPTED, String::new(), stamp)
                }
                LoopEvent::Refused {
                    plan_id,
                    error,
                    stamp,
                } => {
                    rejected += 1;
                    previews.refused(plan_id);
                    log::warn!("plan {plan_id} rejected: {error}");
                    (plan_id, PlanStatus::REJECTED, error.to_string(), stamp)
                }
                LoopEvent::Started { plan_id, stamp } => {
                    (plan_id, PlanStatus::STARTED, String::new(), stamp)
                }
                LoopEvent::Finished { plan_id, stamp } => {
                    log::info!("plan {plan_id} finished");
                    (plan_id, PlanStatus::FINISHED, String::new(), stamp)
                }
                LoopEvent::Replaced { plan_id, stamp } => {
                    log::info!("plan {plan_id} replaced");
                    (plan_id, PlanStatus::REPLACED, String::new(), stamp)
                }
                LoopEvent::Dropped { plan_id, stamp } => {
                    rejected += 1;
                    let reason =
                        "plan rejected: the walk it was to replace ended first; send it again";
                    log::warn!("plan {plan_id}: {reason}");
                    (plan_id, PlanStatus::REJECTED, reason.to_owned(), stamp)
                }
            };
            publish_status(&out.status, frame, stamp, plan_id, status, reason);
        }
        while let Ok(a) = rings.answers.pop() {
            rejected += 1;
            publish_status(
                &out.status,
                frame,
                a.stamp,
                a.plan_id,
                PlanStatus::REJECTED,
                a.reason,
            );
        }
        while let Ok(snapshot) = rings.snapshots.pop() {
            let lost = out.lost();
            out.diagnostics
                .publish(diagnostics(config, &snapshot, lost, &mut diag));
            // The loop allocated the box; it gets it back to reuse.
            let _ = rings.snapshot_returns.push(snapshot);
        }
        if done {
            break;
        }
        std::thread::park_timeout(Duration::from_millis(50));
    }
    (out.stats(), accepted, rejected)
}

/// The markers of `setpoint`: of the plan it walks if its preview is known, else of the
/// current stance.
fn publish_markers(
    out: &Outputs,
    setpoint: &Setpoint,
    previews: &mut PreviewSelector,
    config: &NodeConfig,
    stamp: Time,
) {
    let foot = &config.controller.foot;
    let frame = config.world_frame.as_str();
    let array = match previews.for_setpoint(setpoint) {
        Some(preview) => markers(setpoint, preview, frame, stamp, foot),
        None => {
            let standing = PlanPreview::standing(
                setpoint.plan_id,
                &setpoint.desired,
                config.controller.vrp_height,
            );
            markers(setpoint, &standing, frame, stamp, foot)
        }
    };
    out.markers.publish(array);
}

fn publish_status(
    publisher: &CountingPublisher<PlanStatus>,
    world_frame: &str,
    stamp: Time,
    plan_id: u32,
    status: u8,
    reason: String,
) {
    publisher.publish(PlanStatus {
        header: Header {
            stamp,
            frame_id: world_frame.to_owned(),
        },
        plan_id,
        status,
        reason,
    });
}

fn header(stamp: Time, frame: &str) -> Header {
    Header {
        stamp,
        frame_id: frame.to_owned(),
    }
}

fn point(stamp: Time, frame: &str, p: &Vec3) -> PointStamped {
    PointStamped {
        header: header(stamp, frame),
        point: (*p).into(),
    }
}

fn wrench(stamp: Time, frame: &str, w: &Wrench) -> WrenchStamped {
    WrenchStamped {
        header: header(stamp, frame),
        wrench: w.into(),
    }
}

fn foot_wrench(
    contact: FootContact,
    result: &FootWrenchResult,
    pose: &FootPose,
) -> msg::FootWrench {
    msg::FootWrench {
        contact: contact_to_u8(contact),
        wrench: (&result.world).into(),
        reference_point: pose.position.into(),
        cop: result.cop.into(),
    }
}

/// The `/dcm/setpoint` bundle of a controller setpoint, stamped `stamp` in `world_frame`.
fn setpoint_msg(s: &Setpoint, world_frame: &str, stamp: Time) -> msg::Setpoint {
    let d = &s.desired;
    let transfer = d.phase.transfer;
    msg::Setpoint {
        header: header(stamp, world_frame),
        state: state_to_u8(s.state),
        plan_id: s.plan_id,
        footstep_index: u32::try_from(d.footstep_index).unwrap_or(u32::MAX),
        plan_time: if s.state == ControllerState::Walking {
            d.time
        } else {
            0.0
        },
        com_position: d.com_position.into(),
        com_velocity: d.com_velocity.into(),
        dcm: d.dcm.into(),
        dcm_velocity: d.dcm_velocity.into(),
        planned_vrp: d.vrp.into(),
        commanded_vrp: s.command.vrp.into(),
        ecmp: s.command.ecmp.into(),
        measured_dcm: s.command.dcm.into(),
        dcm_error: s.command.dcm_error.into(),
        contact_force: s.contact_wrench.force.into(),
        left: foot_wrench(d.phase.left, &s.distribution.feet.left, &d.left_foot),
        right: foot_wrench(d.phase.right, &s.distribution.feet.right, &d.right_foot),
        in_transfer: transfer.is_some(),
        transfer_from: transfer.map_or(side_to_u8(Side::Left), |t| side_to_u8(t.from)),
        transfer_progress: transfer.map_or(0.0, |t| t.progress),
        saturated: s.distribution.saturated,
        estimate_age: s.estimate_age,
        estimate_stale: s.estimate_stale,
        feedback: feedback_to_u8(s.feedback),
        guard: guard_to_u8(s.guard),
        left_foot: (&s.feet.left).into(),
        right_foot: (&s.feet.right).into(),
    }
}

/// The topics of every tick: the bundle (the whole-body controller's input) first, then the
/// total contact wrench (the mock estimator's, or a force-controlled robot's, command).
fn publish_setpoint(out: &Outputs, s: &Setpoint, frame: &str, stamp: Time) {
    out.setpoint.publish(setpoint_msg(s, frame, stamp));
    out.contact_wrench
        .publish(wrench(stamp, frame, &s.contact_wrench));
}

/// The per-value topics (`auxiliary_rate`): desired CoM and DCM, commanded VRP, foot wrenches,
/// sole poses.
/// Each is a field of the bundle too; they are there for RViz, plots and `ros2 topic echo`.
fn publish_auxiliary(out: &Outputs, s: &Setpoint, frame: &str, stamp: Time) {
    out.com
        .publish(point(stamp, frame, &s.desired.com_position));
    out.dcm.publish(point(stamp, frame, &s.desired.dcm));
    out.vrp.publish(point(stamp, frame, &s.command.vrp));
    out.left
        .publish(wrench(stamp, frame, &s.distribution.feet.left.world));
    out.right
        .publish(wrench(stamp, frame, &s.distribution.feet.right.world));
    for (publisher, foot) in [
        (&out.foot_left, &s.feet.left),
        (&out.foot_right, &s.feet.right),
    ] {
        publisher.publish(msg::PoseStamped {
            header: header(stamp, frame),
            pose: msg::FootMotion::from(foot).pose,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::controller::GuardAction;
    use crate::core::guard::FeedbackMode;

    #[test]
    fn estimates_map_onto_the_controller_clock() {
        let state = ComState {
            header: Header {
                stamp: Time {
                    sec: 1_700_000_010,
                    nanosec: 500_000_000,
                },
                frame_id: "world".into(),
            },
            position: msg::Point {
                x: 0.1,
                y: 0.0,
                z: 0.8,
            },
            velocity: msg::Vector3::default(),
        };
        // System time 1_700_000_000 s was controller time 0.
        let e = estimate_from_msg(&state, "world", 1_700_000_000.0).unwrap();
        assert!((e.time - 10.5).abs() < 1e-6, "{}", e.time);
        assert_eq!(e.com_position, Vec3::new(0.1, 0.0, 0.8));
        assert!(estimate_from_msg(&state, "odom", 0.0).is_none());
        let mut nan = state;
        nan.velocity.y = f64::NAN;
        assert!(estimate_from_msg(&nan, "world", 0.0).is_none());
    }

    /// A message is validated once, with the controller's limits: a step the default limits
    /// refuse is taken by a node whose limits allow it, and refused with the controller's
    /// limit in the reason by one whose limits do not.
    #[test]
    fn plan_messages_are_validated_with_the_controllers_limits() {
        use crate::core::plan::{Plan, PlanError};
        use crate::ros::plan_msg::plan_to_msg;
        let mut plan = Plan::from_yaml_str(include_str!("../../../config/plans/walk.yaml"))
            .expect("the example walk");
        plan.footsteps[4].position.x += 0.6; // a 0.87 m step; the default reach is 0.8 m
        let message = plan_to_msg(&plan, 4, "world", Time::default());
        for reach in [0.8, 1.0] {
            let mut config = NodeConfig::default();
            config.controller.plan_limits.max_step_reach = reach;
            let c = &config.controller;
            let mut controller =
                crate::core::controller::Controller::new(c.clone()).expect("the controller");
            let com = 0.5 * (c.initial_left_foot.position + c.initial_right_foot.position)
                + Vec3::new(0.0, 0.0, c.vrp_height);
            controller.tick(
                0.0,
                Some(&ComEstimate {
                    time: 0.0,
                    com_position: com,
                    com_velocity: Vec3::zeros(),
                }),
            );
            let mut builder = PlanBuilder::new(c).expect("the builder");
            let reference = controller.plan_reference();
            match (
                reach,
                prepare(&mut builder, &message, &config, &reference, 0.01),
            ) {
                (1.0, Ok(prepared)) => assert_eq!(prepared.plan_id(), 4),
                (
                    0.8,
                    Err(PlanRejection::Refused(PlanRefusal::Plan(PlanError::StepTooLong {
                        footstep: 4,
                        limit,
                        ..
                    }))),
                ) => assert_eq!(limit, 0.8),
                (reach, other) => panic!("reach {reach}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_setpoint_message_carries_the_fault_mode_and_the_guard() {
        let controller =
            crate::core::controller::Controller::new(NodeConfig::default().controller).unwrap();
        let mut s = *controller.setpoint();
        s.feedback = FeedbackMode::Fault;
        s.guard = GuardAction::Held;
        s.estimate_stale = true;
        s.estimate_age = 0.06;
        let m = setpoint_msg(&s, "world", Time::default());
        assert_eq!(
            (m.feedback, m.guard),
            (msg::Setpoint::FEEDBACK_FAULT, msg::Setpoint::GUARD_HELD)
        );
        assert!(m.estimate_stale && (m.estimate_age - 0.06).abs() < 1e-12);
    }
}
