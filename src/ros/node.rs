//! The `dcm_walking` node: the [`Controller`] at a fixed rate over DDS.
//!
//! [`run`] creates a loopback participant, the node, its endpoints and the controller on a
//! dedicated loop thread (`dcm_walking_loop`), then ticks at [`NodeConfig::rate`] with absolute
//! deadlines ([`FixedRate`]) until the shutdown flag is set. Each tick:
//!
//! 1. drains `/dcm/com_state` without blocking and keeps the newest estimate;
//! 2. drains `/dcm/footstep_plan`: each plan is converted and validated like a plan file
//!    ([`plan_from_msg`]) and offered to [`Controller::submit_plan`]; the answer goes to
//!    `/dcm/plan_status` as `ACCEPTED`, or `REJECTED` with the error text;
//! 3. runs [`Controller::tick`] and publishes its plan events as `STARTED` / `FINISHED`;
//! 4. publishes the setpoint (nothing while waiting for the first estimate):
//!    * `/dcm/com`, `/dcm/dcm` (`PointStamped`): desired CoM x_d and DCM ξ_d \[m\];
//!    * `/dcm/vrp` (`PointStamped`): the **commanded** VRP of (2.17a) \[m\] (the planned VRP is
//!      in the bundle);
//!    * `/dcm/contact_wrench` (`WrenchStamped`): the total contact wrench setpoint, force
//!      F_c − m̂ **g** (2.8) \[N\] in world axes, torque \[N·m\] **about the estimated CoM**
//!      (zero: the line of action passes through the CoM and the commanded eCMP);
//!    * `/dcm/contact_wrench/left`, `/right` (`WrenchStamped`): the wrench the ground applies
//!      to each foot, force \[N\] in **world-aligned axes**, torque \[N·m\] **about that sole's
//!      centre** (not about the frame origin, as `WrenchStamped` would usually mean); zero for a
//!      swing foot;
//!    * `/dcm/setpoint` (`dcm_walking/Setpoint`): all of the tick.
//!
//!    Every message has `frame_id` = [`NodeConfig::world_frame`] and the stamp of the tick
//!    (ROS time: the system clock). Publishing never blocks (`WhenFull::Fail`); what could not be
//!    sent is counted per topic ([`NodeReport::publishers`]).
//! 5. about once a second, `/diagnostics` (`DiagnosticArray`): tick statistics, overruns,
//!    drops, solver fallbacks, stale ticks. Level `ERROR` while the tick runs on a stale
//!    estimate (older than `max_estimate_age`: the estimator stopped or lags), `WARN` while
//!    waiting for the first estimate or after new overruns, lost sends, fallbacks or stale
//!    ticks in the last second, else `OK`.
//!
//! # Clocks
//!
//! The controller clock is the seconds since the loop started, read from the monotonic clock
//! (`Instant`). An estimate's header stamp is ROS time (system clock); at every tick it is
//! mapped onto the controller clock as `stamp − (system_now − controller_now)`, both clocks read
//! at that tick. So the estimate age the controller sees is `system_now − stamp`, measured on
//! the clock that stamped it, and a step of the system clock cannot move the controller's time.
//!
//! # Parameters
//!
//! See [`NodeConfig::from_parameters`]; unknown names are refused.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use ros2_client::Subscription;

use crate::core::contact::{DistributorStats, FootGeometry, FootWrenchResult};
use crate::core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerError, ControllerState, PlanEvent,
    Setpoint,
};
use crate::core::types::{FootContact, FootPose, Side, Vec3};

use super::args::{ArgsError, Parameters, RosArgs};
use super::context::{loopback_context, new_node, ContextError, DdsConfig};
use super::msg::{
    self, contact_to_u8, side_to_u8, ComState, DiagnosticArray, DiagnosticStatus, FootstepPlan,
    Header, KeyValue, PlanStatus, PointStamped, Time, WrenchStamped,
};
use super::plan_msg::plan_from_msg;
use super::qos::{
    create_publisher, create_subscription, latest_only_subscription_qos, reliable_subscription_qos,
    status_publisher_qos, stream_publisher_qos, CountingPublisher, EndpointError, PublishStats,
};
use super::rate::{FixedRate, RateError, RateStats, RATE_RANGE_HZ};
use super::topics;

/// Default node base name.
pub const DEFAULT_NODE_NAME: &str = "dcm_walking";

/// The node's topic names after remapping (absolute).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeTopics {
    /// Plans in.
    pub footstep_plan: String,
    /// CoM estimates in.
    pub com_state: String,
    /// Desired CoM out.
    pub com: String,
    /// Desired DCM out.
    pub dcm: String,
    /// Commanded VRP out.
    pub vrp: String,
    /// Total contact wrench out.
    pub contact_wrench: String,
    /// Left foot wrench out.
    pub contact_wrench_left: String,
    /// Right foot wrench out.
    pub contact_wrench_right: String,
    /// Setpoint bundle out.
    pub setpoint: String,
    /// Plan status out.
    pub plan_status: String,
    /// Diagnostics out.
    pub diagnostics: String,
}

impl Default for NodeTopics {
    /// The names of [`topics`].
    fn default() -> Self {
        NodeTopics {
            footstep_plan: topics::FOOTSTEP_PLAN.into(),
            com_state: topics::COM_STATE.into(),
            com: topics::COM.into(),
            dcm: topics::DCM.into(),
            vrp: topics::VRP.into(),
            contact_wrench: topics::CONTACT_WRENCH.into(),
            contact_wrench_left: topics::CONTACT_WRENCH_LEFT.into(),
            contact_wrench_right: topics::CONTACT_WRENCH_RIGHT.into(),
            setpoint: topics::SETPOINT.into(),
            plan_status: topics::PLAN_STATUS.into(),
            diagnostics: topics::DIAGNOSTICS.into(),
        }
    }
}

impl NodeTopics {
    /// The default names with the `-r` rules of `args` for the node `node_base_name` applied.
    pub fn remapped(args: &RosArgs, node_base_name: &str) -> NodeTopics {
        let d = NodeTopics::default();
        let r = |name: &str| args.resolve_topic(node_base_name, name);
        NodeTopics {
            footstep_plan: r(&d.footstep_plan),
            com_state: r(&d.com_state),
            com: r(&d.com),
            dcm: r(&d.dcm),
            vrp: r(&d.vrp),
            contact_wrench: r(&d.contact_wrench),
            contact_wrench_left: r(&d.contact_wrench_left),
            contact_wrench_right: r(&d.contact_wrench_right),
            setpoint: r(&d.setpoint),
            plan_status: r(&d.plan_status),
            diagnostics: r(&d.diagnostics),
        }
    }
}

/// Configuration of the node, validated by [`NodeConfig::from_parameters`] and again by
/// [`run`].
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// Node base name (`__node:=`).
    pub node_name: String,
    /// Node namespace (`__ns:=`), absolute.
    pub namespace: String,
    /// Control loop rate \[Hz\], in [`RATE_RANGE_HZ`].
    pub rate: f64,
    /// `frame_id` of every published message and required of every plan and estimate.
    pub world_frame: String,
    /// The controller's parameters.
    pub controller: ControllerConfig,
    /// Topic names.
    pub topics: NodeTopics,
    /// Real-time priority of the loop thread: 0 keeps the normal scheduler, 1–99 asks for
    /// `SCHED_FIFO` with that priority (a warning is logged when the system refuses).
    pub loop_priority: u8,
}

impl Default for NodeConfig {
    /// 1000 Hz in frame `world`, [`ControllerConfig::default`], default topic names.
    fn default() -> Self {
        NodeConfig {
            node_name: DEFAULT_NODE_NAME.into(),
            namespace: "/".into(),
            rate: 1000.0,
            world_frame: "world".into(),
            controller: ControllerConfig::default(),
            topics: NodeTopics::default(),
            loop_priority: 0,
        }
    }
}

/// Every parameter the node declares.
pub const PARAMETER_NAMES: [&str; 16] = [
    "rate",
    "world_frame",
    "mass",
    "vrp_height",
    "k_xi",
    "initial_left_foot",
    "initial_right_foot",
    "foot_length",
    "foot_width",
    "friction",
    "min_normal_force",
    "stance_position_tolerance",
    "stance_yaw_tolerance",
    "max_estimate_age",
    "loop_priority",
    // Accepted by every ROS 2 node (launch files may set it); only `false` is supported.
    "use_sim_time",
];

fn pose_param(params: &Parameters, name: &str, default: &FootPose) -> Result<FootPose, ArgsError> {
    let d = [
        default.position.x,
        default.position.y,
        default.position.z,
        default.yaw,
    ];
    let v = params.f64_array_or(name, &d)?;
    match v.as_slice() {
        [x, y, z, yaw] if v.iter().all(|c| c.is_finite()) => Ok(FootPose {
            position: Vec3::new(*x, *y, *z),
            yaw: *yaw,
        }),
        _ => Err(ArgsError::ParamRange {
            name: name.to_owned(),
            value: format!("{v:?}"),
            reason: "expected [x, y, z, yaw] (sole centre [m] and yaw [rad], world frame), finite"
                .to_owned(),
        }),
    }
}

impl NodeConfig {
    /// The configuration from ROS parameters (missing ones keep [`NodeConfig::default`]):
    ///
    /// | name | type | unit | meaning |
    /// |---|---|---|---|
    /// | `rate` | double | Hz | loop rate, 1–10000 (1000) |
    /// | `world_frame` | string | | frame of plans, estimates and outputs (`world`) |
    /// | `mass` | double | kg | mass estimate m̂ (36) |
    /// | `vrp_height` | double | m | Δz_vrp (0.8) |
    /// | `k_xi` | double | 1/s | DCM gain k_ξ of (2.16) (4) |
    /// | `initial_left_foot`, `initial_right_foot` | double\[4\] | m, rad | initial sole pose \[x, y, z, yaw\] (\[0, ±0.1, 0, 0\]) |
    /// | `foot_length`, `foot_width` | double | m | sole rectangle (0.22, 0.12) |
    /// | `friction` | double | – | friction coefficient μ (0.7) |
    /// | `min_normal_force` | double | N | least normal force per loaded foot in double support (10) |
    /// | `stance_position_tolerance` | double | m | plan stance vs feet, position (0.02) |
    /// | `stance_yaw_tolerance` | double | rad | plan stance vs feet, yaw (0.05) |
    /// | `max_estimate_age` | double | s | an older CoM estimate makes the tick stale (0.05) |
    /// | `loop_priority` | integer | | 0: normal scheduling; 1–99: `SCHED_FIFO` priority of the loop thread (0) |
    /// | `use_sim_time` | bool | | accepted for launch files; only `false` (the node runs on the system clock) |
    ///
    /// Unknown names, wrong types and out-of-range values are errors; the controller's own
    /// checks run here too, so a configuration that passes starts.
    pub fn from_parameters(params: &Parameters) -> Result<NodeConfig, NodeError> {
        params.refuse_unknown(&PARAMETER_NAMES)?;
        if params.bool_or("use_sim_time", false)? {
            return Err(NodeError::SimTime);
        }
        let mut config = NodeConfig::default();
        config.rate = params.f64_in("rate", config.rate, RATE_RANGE_HZ.0, RATE_RANGE_HZ.1)?;
        config.world_frame = params.string_or("world_frame", &config.world_frame)?;
        let priority = params.i64_or("loop_priority", 0)?;
        config.loop_priority = u8::try_from(priority)
            .ok()
            .filter(|p| *p <= 99)
            .ok_or_else(|| ArgsError::ParamRange {
                name: "loop_priority".into(),
                value: priority.to_string(),
                reason: "must be an integer in 0..=99".into(),
            })?;
        if config.world_frame.trim().is_empty() {
            return Err(ArgsError::ParamRange {
                name: "world_frame".into(),
                value: format!("{:?}", config.world_frame),
                reason: "must not be empty".into(),
            }
            .into());
        }
        let c = &mut config.controller;
        c.mass = params.f64_or("mass", c.mass)?;
        c.vrp_height = params.f64_or("vrp_height", c.vrp_height)?;
        c.k_xi = params.f64_or("k_xi", c.k_xi)?;
        c.initial_left_foot = pose_param(params, "initial_left_foot", &c.initial_left_foot)?;
        c.initial_right_foot = pose_param(params, "initial_right_foot", &c.initial_right_foot)?;
        c.foot = FootGeometry {
            length: params.f64_or("foot_length", c.foot.length)?,
            width: params.f64_or("foot_width", c.foot.width)?,
        };
        c.distribution.friction = params.f64_or("friction", c.distribution.friction)?;
        c.distribution.min_normal_force =
            params.f64_or("min_normal_force", c.distribution.min_normal_force)?;
        c.stance_position_tolerance =
            params.f64_or("stance_position_tolerance", c.stance_position_tolerance)?;
        c.stance_yaw_tolerance = params.f64_or("stance_yaw_tolerance", c.stance_yaw_tolerance)?;
        c.max_estimate_age = params.f64_or("max_estimate_age", c.max_estimate_age)?;
        Controller::new(config.controller.clone())?;
        Ok(config)
    }

    /// The configuration of a node started with `args`: its name and namespace, its
    /// parameters (files and `-p`, for its fully qualified name) and its topic remappings.
    pub fn from_ros_args(args: &RosArgs) -> Result<NodeConfig, NodeError> {
        let name = args.node_name_or(DEFAULT_NODE_NAME).to_owned();
        let params = args.load_parameters(&args.fully_qualified_name(DEFAULT_NODE_NAME))?;
        let mut config = NodeConfig::from_parameters(&params)?;
        config.topics = NodeTopics::remapped(args, &name);
        config.namespace = args.namespace().to_owned();
        config.node_name = name;
        Ok(config)
    }
}

/// Why the node could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A parameter or argument is malformed or out of range.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// The controller refused its configuration.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The loop rate is invalid.
    #[error(transparent)]
    Rate(#[from] RateError),
    /// The DDS participant or node could not be created.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// A publisher or subscription could not be created.
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// `use_sim_time` is true: the node runs on the system clock only.
    #[error("parameter use_sim_time = true is not supported: the node runs on the system clock")]
    SimTime,
    /// The loop thread could not be started or died.
    #[error("control loop thread: {0}")]
    Thread(String),
}

/// Send counts of one topic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicStats {
    /// Topic name.
    pub topic: String,
    /// Its counts.
    pub stats: PublishStats,
}

/// What the node did, returned by [`run`] when it stops.
#[derive(Clone, Debug)]
pub struct NodeReport {
    /// Loop timing: ticks, overruns, missed deadlines, largest lateness.
    pub rate: RateStats,
    /// Ticks on which setpoints were published (after the first estimate).
    pub published_ticks: u64,
    /// Sent / dropped (window full) / failed counts per published topic.
    pub publishers: Vec<TopicStats>,
    /// Plans accepted.
    pub plans_accepted: u64,
    /// Plans rejected (invalid, or refused by the controller, or undecodable).
    pub plans_rejected: u64,
    /// CoM estimates taken from the topic.
    pub estimates_received: u64,
    /// Estimates ignored (wrong frame, non-finite values, undecodable).
    pub estimates_rejected: u64,
    /// Contact distributor counters (QP calls, failures, fallbacks).
    pub solver: DistributorStats,
    /// Ticks whose contact request the distributor refused.
    pub distribution_errors: u64,
    /// Plan events lost because the controller's queue overflowed.
    pub dropped_events: u64,
    /// Ticks that ran on an estimate older than `max_estimate_age`
    /// ([`Controller::stale_ticks`]).
    pub stale_ticks: u64,
    /// Controller state at exit.
    pub final_state: ControllerState,
}

impl NodeReport {
    /// Sum of dropped plus failed sends over every topic.
    pub fn lost_sends(&self) -> u64 {
        self.publishers
            .iter()
            .map(|t| t.stats.dropped + t.stats.failed)
            .sum()
    }
}

impl fmt::Display for NodeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "ticks {} (published {}), overruns {}, missed deadlines {}, max lateness {:.3} ms",
            self.rate.ticks,
            self.published_ticks,
            self.rate.overruns,
            self.rate.missed_ticks,
            self.rate.max_lateness.as_secs_f64() * 1e3
        )?;
        writeln!(
            f,
            "plans accepted {}, rejected {}; estimates received {}, rejected {}; stale ticks {}",
            self.plans_accepted,
            self.plans_rejected,
            self.estimates_received,
            self.estimates_rejected,
            self.stale_ticks
        )?;
        writeln!(
            f,
            "QP calls {}, failures {}, fallbacks {}; distribution errors {}",
            self.solver.solver_calls,
            self.solver.solver_failures,
            self.solver.fallbacks,
            self.distribution_errors
        )?;
        for t in &self.publishers {
            writeln!(
                f,
                "  {:<28} sent {:>7}  dropped {:>5}  failed {:>5}",
                t.topic, t.stats.sent, t.stats.dropped, t.stats.failed
            )?;
        }
        Ok(())
    }
}

/// Runs the node until `shutdown` is set, on a dedicated loop thread; returns what it did.
/// The participant is restricted to loopback ([`loopback_context`]); every endpoint, the node
/// and the context are dropped before this returns.
pub fn run(
    dds: &DdsConfig,
    config: NodeConfig,
    shutdown: &AtomicBool,
) -> Result<NodeReport, NodeError> {
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new()
            .name("dcm_walking_loop".into())
            .spawn_scoped(scope, || run_loop(dds, &config, shutdown))
            .map_err(|e| NodeError::Thread(e.to_string()))?;
        handle
            .join()
            .map_err(|_| NodeError::Thread("the control loop panicked".into()))?
    })
}

/// The node's publishers.
struct Outputs {
    com: CountingPublisher<PointStamped>,
    dcm: CountingPublisher<PointStamped>,
    vrp: CountingPublisher<PointStamped>,
    contact_wrench: CountingPublisher<WrenchStamped>,
    left: CountingPublisher<WrenchStamped>,
    right: CountingPublisher<WrenchStamped>,
    setpoint: CountingPublisher<msg::Setpoint>,
    status: CountingPublisher<PlanStatus>,
    diagnostics: CountingPublisher<DiagnosticArray>,
}

impl Outputs {
    fn stats(&self) -> Vec<TopicStats> {
        let t = |topic: &str, stats: PublishStats| TopicStats {
            topic: topic.to_owned(),
            stats,
        };
        vec![
            t(self.com.topic(), self.com.stats()),
            t(self.dcm.topic(), self.dcm.stats()),
            t(self.vrp.topic(), self.vrp.stats()),
            t(self.contact_wrench.topic(), self.contact_wrench.stats()),
            t(self.left.topic(), self.left.stats()),
            t(self.right.topic(), self.right.stats()),
            t(self.setpoint.topic(), self.setpoint.stats()),
            t(self.status.topic(), self.status.stats()),
            t(self.diagnostics.topic(), self.diagnostics.stats()),
        ]
    }

    fn lost(&self) -> u64 {
        self.stats()
            .iter()
            .map(|t| t.stats.dropped + t.stats.failed)
            .sum()
    }
}

/// Counters of the loop other than the rate's.
#[derive(Default)]
struct Counters {
    published_ticks: u64,
    plans_accepted: u64,
    plans_rejected: u64,
    estimates_received: u64,
    estimates_rejected: u64,
}

/// System time now, as seconds since the Unix epoch \[s\].
fn system_seconds() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

fn run_loop(
    dds: &DdsConfig,
    config: &NodeConfig,
    shutdown: &AtomicBool,
) -> Result<NodeReport, NodeError> {
    let mut controller = Controller::new(config.controller.clone())?;
    if config.loop_priority > 0 {
        if let Err(why) = crate::ros::rate::set_realtime_priority(config.loop_priority) {
            log::warn!(
                "loop thread stays on the normal scheduler (SCHED_FIFO {} refused: {why})",
                config.loop_priority
            );
        }
    }
    // Checked before DDS is set up; the clock itself starts after the setup (below), or the
    // first wait would count the setup time as overruns and missed ticks.
    FixedRate::new(config.rate)?;
    let context = loopback_context(dds)?;
    let mut node = new_node(&context, &config.namespace, &config.node_name, false)?;
    let t = &config.topics;
    let plans = create_subscription::<FootstepPlan>(
        &mut node,
        &t.footstep_plan,
        reliable_subscription_qos(),
    )?;
    let estimates =
        create_subscription::<ComState>(&mut node, &t.com_state, latest_only_subscription_qos())?;
    let out = Outputs {
        com: create_publisher(&mut node, &t.com, stream_publisher_qos())?,
        dcm: create_publisher(&mut node, &t.dcm, stream_publisher_qos())?,
        vrp: create_publisher(&mut node, &t.vrp, stream_publisher_qos())?,
        contact_wrench: create_publisher(&mut node, &t.contact_wrench, stream_publisher_qos())?,
        left: create_publisher(&mut node, &t.contact_wrench_left, stream_publisher_qos())?,
        right: create_publisher(&mut node, &t.contact_wrench_right, stream_publisher_qos())?,
        setpoint: create_publisher(&mut node, &t.setpoint, stream_publisher_qos())?,
        status: create_publisher(&mut node, &t.plan_status, status_publisher_qos())?,
        diagnostics: create_publisher(&mut node, &t.diagnostics, stream_publisher_qos())?,
    };
    log::info!(
        "{} running at {} Hz on domain {} (frame {})",
        config.node_name,
        config.rate,
        dds.domain_id,
        config.world_frame
    );

    let start = Instant::now();
    let mut rate = FixedRate::starting_at(config.rate, start)?;
    let mut counters = Counters::default();
    // About once a second.
    let diagnostics_every = (config.rate.round() as u64).max(1);
    let mut last_diag = DiagSnapshot::default();
    while !shutdown.load(Ordering::Relaxed) {
        let tick = rate.wait();
        let now = start.elapsed().as_secs_f64();
        let stamp_seconds = system_seconds();
        // Controller time of system time s: s − (system_now − controller_now).
        let clock_offset = stamp_seconds - now;

        let estimate =
            take_latest_estimate(&estimates, &config.world_frame, clock_offset, &mut counters);
        if estimate.is_some() {
            counters.estimates_received += 1;
        }
        let stamp = Time::from_secs_f64(stamp_seconds);
        handle_plans(
            &plans,
            &mut controller,
            now,
            &config.world_frame,
            stamp,
            &out.status,
            &mut counters,
        );

        let setpoint = *controller.tick(now, estimate.as_ref());
        while let Some(event) = controller.poll_event() {
            let (plan_id, status) = match event {
                PlanEvent::Started { plan_id } => (plan_id, PlanStatus::STARTED),
                PlanEvent::Finished { plan_id } => (plan_id, PlanStatus::FINISHED),
            };
            publish_status(&out.status, &config.world_frame, stamp, plan_id, status, "");
        }
        if setpoint.state != ControllerState::WaitingForEstimate {
            publish_setpoint(&out, &setpoint, &config.world_frame, stamp);
            counters.published_ticks += 1;
        }
        if tick.index / diagnostics_every != last_diag.period_index {
            let snapshot = DiagSnapshot {
                period_index: tick.index / diagnostics_every,
                rate: rate.stats(),
                lost: out.lost(),
                fallbacks: controller.distributor().stats().fallbacks,
                stale_ticks: controller.stale_ticks(),
            };
            out.diagnostics.publish(diagnostics(
                config,
                &controller,
                &setpoint,
                &counters,
                &snapshot,
                &last_diag,
                stamp,
            ));
            last_diag = snapshot;
        }
    }
    let report = NodeReport {
        rate: rate.stats(),
        published_ticks: counters.published_ticks,
        publishers: out.stats(),
        plans_accepted: counters.plans_accepted,
        plans_rejected: counters.plans_rejected,
        estimates_received: counters.estimates_received,
        estimates_rejected: counters.estimates_rejected,
        solver: *controller.distributor().stats(),
        distribution_errors: controller.distribution_errors(),
        dropped_events: controller.dropped_events(),
        stale_ticks: controller.stale_ticks(),
        final_state: controller.state(),
    };
    // Endpoints first, then the node, then the context (peers see the participant leave).
    drop(out);
    drop(plans);
    drop(estimates);
    drop(node);
    drop(context);
    log::info!("{} stopped", config.node_name);
    Ok(report)
}

/// Drains `/dcm/com_state` and returns the newest valid estimate on the controller clock.
fn take_latest_estimate(
    estimates: &Subscription<ComState>,
    world_frame: &str,
    clock_offset: f64,
    counters: &mut Counters,
) -> Option<ComEstimate> {
    let mut latest = None;
    loop {
        match estimates.take() {
            Ok(Some((state, _info))) => {
                match estimate_from_msg(&state, world_frame, clock_offset) {
                    Some(e) => latest = Some(e),
                    None => counters.estimates_rejected += 1,
                }
            }
            Ok(None) => break,
            Err(e) => {
                counters.estimates_rejected += 1;
                if counters.estimates_rejected.is_power_of_two() {
                    log::warn!(
                        "undecodable ComState ({} so far): {e}",
                        counters.estimates_rejected
                    );
                }
                break;
            }
        }
    }
    latest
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

fn publish_status(
    publisher: &CountingPublisher<PlanStatus>,
    world_frame: &str,
    stamp: Time,
    plan_id: u32,
    status: u8,
    reason: &str,
) {
    publisher.publish(PlanStatus {
        header: Header {
            stamp,
            frame_id: world_frame.to_owned(),
        },
        plan_id,
        status,
        reason: reason.to_owned(),
    });
}

fn handle_plans(
    plans: &Subscription<FootstepPlan>,
    controller: &mut Controller,
    now: f64,
    world_frame: &str,
    stamp: Time,
    status: &CountingPublisher<PlanStatus>,
    counters: &mut Counters,
) {
    loop {
        let (plan_id, result) = match plans.take() {
            Ok(Some((message, _info))) => {
                let result = plan_from_msg(&message, world_frame)
                    .map_err(|e| e.to_string())
                    .and_then(|plan| {
                        controller
                            .submit_plan(&plan, message.plan_id, now)
                            .map_err(|e| e.to_string())
                    });
                (message.plan_id, result)
            }
            Ok(None) => return,
            // No plan id can be read from an undecodable message: answer for id 0.
            Err(e) => (0, Err(format!("plan message could not be decoded: {e}"))),
        };
        let (code, reason) = match &result {
            Ok(()) => {
                counters.plans_accepted += 1;
                log::info!("plan {plan_id} accepted");
                (PlanStatus::ACCEPTED, "")
            }
            Err(reason) => {
                counters.plans_rejected += 1;
                log::warn!("plan {plan_id} rejected: {reason}");
                (PlanStatus::REJECTED, reason.as_str())
            }
        };
        publish_status(status, world_frame, stamp, plan_id, code, reason);
    }
}

fn point(stamp: Time, frame: &str, p: &Vec3) -> PointStamped {
    PointStamped {
        header: Header {
            stamp,
            frame_id: frame.to_owned(),
        },
        point: (*p).into(),
    }
}

fn wrench(stamp: Time, frame: &str, w: &crate::core::types::Wrench) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp,
            frame_id: frame.to_owned(),
        },
        wrench: w.into(),
    }
}

fn state_to_u8(state: ControllerState) -> u8 {
    match state {
        ControllerState::WaitingForEstimate => msg::Setpoint::STATE_WAITING_FOR_ESTIMATE,
        ControllerState::Standing => msg::Setpoint::STATE_STANDING,
        ControllerState::Walking => msg::Setpoint::STATE_WALKING,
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
pub fn setpoint_msg(s: &Setpoint, world_frame: &str, stamp: Time) -> msg::Setpoint {
    let d = &s.desired;
    let transfer = d.phase.transfer;
    msg::Setpoint {
        header: Header {
            stamp,
            frame_id: world_frame.to_owned(),
        },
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
        left: foot_wrench(d.phase.left, &s.distribution.left, &d.left_foot),
        right: foot_wrench(d.phase.right, &s.distribution.right, &d.right_foot),
        in_transfer: transfer.is_some(),
        transfer_from: transfer
            .map(|t| side_to_u8(t.from))
            .unwrap_or(side_to_u8(Side::Left)),
        transfer_progress: transfer.map(|t| t.progress).unwrap_or(0.0),
        saturated: s.distribution.saturated,
        estimate_age: s.estimate_age,
        estimate_stale: s.estimate_stale,
    }
}

fn publish_setpoint(out: &Outputs, s: &Setpoint, frame: &str, stamp: Time) {
    out.com
        .publish(point(stamp, frame, &s.desired.com_position));
    out.dcm.publish(point(stamp, frame, &s.desired.dcm));
    out.vrp.publish(point(stamp, frame, &s.command.vrp));
    out.contact_wrench
        .publish(wrench(stamp, frame, &s.contact_wrench));
    out.left
        .publish(wrench(stamp, frame, &s.distribution.left.world));
    out.right
        .publish(wrench(stamp, frame, &s.distribution.right.world));
    out.setpoint.publish(setpoint_msg(s, frame, stamp));
}

/// What the previous diagnostics message reported, to tell new problems from old ones.
#[derive(Clone, Copy, Default)]
struct DiagSnapshot {
    period_index: u64,
    rate: RateStats,
    lost: u64,
    fallbacks: u64,
    stale_ticks: u64,
}

fn diagnostics(
    config: &NodeConfig,
    controller: &Controller,
    setpoint: &Setpoint,
    counters: &Counters,
    now: &DiagSnapshot,
    before: &DiagSnapshot,
    stamp: Time,
) -> DiagnosticArray {
    let solver = controller.distributor().stats();
    let new_overruns = now.rate.overruns - before.rate.overruns;
    let new_lost = now.lost - before.lost;
    let new_fallbacks = now.fallbacks - before.fallbacks;
    let new_stale = now.stale_ticks - before.stale_ticks;
    let (level, message) = if controller.state() == ControllerState::WaitingForEstimate {
        (
            DiagnosticStatus::WARN,
            "waiting for the first CoM estimate".to_owned(),
        )
    } else if setpoint.estimate_stale {
        (
            DiagnosticStatus::ERROR,
            format!(
                "CoM estimate is {:.0} ms old (max_estimate_age {:.0} ms): running on a stale estimate",
                setpoint.estimate_age * 1e3,
                config.controller.max_estimate_age * 1e3
            ),
        )
    } else if new_overruns > 0 || new_lost > 0 || new_fallbacks > 0 || new_stale > 0 {
        (
            DiagnosticStatus::WARN,
            format!(
                "in the last second: {new_overruns} overruns, {new_lost} lost sends, {new_fallbacks} solver fallbacks, {new_stale} stale ticks"
            ),
        )
    } else {
        (DiagnosticStatus::OK, "running".to_owned())
    };
    let kv = |key: &str, value: String| KeyValue {
        key: key.to_owned(),
        value,
    };
    let state = match controller.state() {
        ControllerState::WaitingForEstimate => "waiting_for_estimate",
        ControllerState::Standing => "standing",
        ControllerState::Walking => "walking",
    };
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: control loop", config.node_name),
            message,
            hardware_id: String::new(),
            values: vec![
                kv("state", state.to_owned()),
                kv("rate_hz", config.rate.to_string()),
                kv("ticks", now.rate.ticks.to_string()),
                kv("overruns", now.rate.overruns.to_string()),
                kv("missed_deadlines", now.rate.missed_ticks.to_string()),
                kv(
                    "max_lateness_ms",
                    format!("{:.3}", now.rate.max_lateness.as_secs_f64() * 1e3),
                ),
                kv("lost_sends", now.lost.to_string()),
                kv(
                    "estimate_age_ms",
                    format!("{:.3}", setpoint.estimate_age * 1e3),
                ),
                kv("estimate_stale", setpoint.estimate_stale.to_string()),
                kv("stale_ticks", now.stale_ticks.to_string()),
                kv(
                    "estimates_received",
                    counters.estimates_received.to_string(),
                ),
                kv(
                    "estimates_rejected",
                    counters.estimates_rejected.to_string(),
                ),
                kv("plans_accepted", counters.plans_accepted.to_string()),
                kv("plans_rejected", counters.plans_rejected.to_string()),
                kv("plan_id", setpoint.plan_id.to_string()),
                kv("qp_calls", solver.solver_calls.to_string()),
                kv("qp_failures", solver.solver_failures.to_string()),
                kv("solver_fallbacks", solver.fallbacks.to_string()),
                kv(
                    "distribution_errors",
                    controller.distribution_errors().to_string(),
                ),
            ],
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::args::ParamValue;

    #[test]
    fn parameters_set_the_config_and_unknown_ones_are_refused() {
        let mut p = Parameters::default();
        p.set("rate", ParamValue::Integer(500));
        p.set("world_frame", ParamValue::String("odom".into()));
        p.set("k_xi", ParamValue::Double(3.0));
        p.set(
            "initial_left_foot",
            ParamValue::DoubleArray(vec![0.0, 0.12, 0.0, 0.0]),
        );
        p.set("min_normal_force", ParamValue::Double(5.0));
        let c = NodeConfig::from_parameters(&p).unwrap();
        assert_eq!(c.rate, 500.0);
        assert_eq!(c.world_frame, "odom");
        assert_eq!(c.controller.k_xi, 3.0);
        assert_eq!(c.controller.initial_left_foot.position.y, 0.12);
        assert_eq!(c.controller.distribution.min_normal_force, 5.0);
        assert_eq!(c.controller.mass, ControllerConfig::default().mass);

        let mut bad = Parameters::default();
        bad.set("kxi", ParamValue::Double(3.0));
        assert!(matches!(
            NodeConfig::from_parameters(&bad),
            Err(NodeError::Args(ArgsError::UnknownParam { .. }))
        ));
        for (name, value) in [
            ("rate", ParamValue::Double(0.0)),
            ("world_frame", ParamValue::String(" ".into())),
            (
                "initial_right_foot",
                ParamValue::DoubleArray(vec![0.0, 1.0]),
            ),
            ("mass", ParamValue::String("heavy".into())),
        ] {
            let mut p = Parameters::default();
            p.set(name, value);
            assert!(
                matches!(NodeConfig::from_parameters(&p), Err(NodeError::Args(_))),
                "{name}"
            );
        }
        // The controller's own checks run too.
        let mut p = Parameters::default();
        p.set("k_xi", ParamValue::Double(-1.0));
        assert!(matches!(
            NodeConfig::from_parameters(&p),
            Err(NodeError::Controller(_))
        ));
    }

    #[test]
    fn max_estimate_age_and_use_sim_time_parameters() {
        let mut p = Parameters::default();
        p.set("max_estimate_age", ParamValue::Double(0.02));
        p.set("use_sim_time", ParamValue::Bool(false));
        let c = NodeConfig::from_parameters(&p).unwrap();
        assert_eq!(c.controller.max_estimate_age, 0.02);
        let mut p = Parameters::default();
        p.set("use_sim_time", ParamValue::Bool(true));
        assert!(matches!(
            NodeConfig::from_parameters(&p),
            Err(NodeError::SimTime)
        ));
        let mut p = Parameters::default();
        p.set("max_estimate_age", ParamValue::Double(-0.1));
        assert!(matches!(
            NodeConfig::from_parameters(&p),
            Err(NodeError::Controller(ControllerError::InvalidParameter {
                field: "max_estimate_age",
                ..
            }))
        ));
    }

    #[test]
    fn diagnostics_are_an_error_while_the_estimate_is_stale() {
        let config = NodeConfig::default();
        let mut controller = Controller::new(config.controller.clone()).unwrap();
        let estimate = ComEstimate {
            time: 1.0,
            com_position: Vec3::new(0.0, 0.0, 0.8),
            com_velocity: Vec3::zeros(),
        };
        let counters = Counters::default();
        let before = DiagSnapshot::default();
        let status = |controller: &Controller, setpoint: &Setpoint| {
            let now = DiagSnapshot {
                stale_ticks: controller.stale_ticks(),
                ..DiagSnapshot::default()
            };
            let array = diagnostics(
                &config,
                controller,
                setpoint,
                &counters,
                &now,
                &before,
                Time::default(),
            );
            array.status.into_iter().next().unwrap()
        };
        let value = |s: &DiagnosticStatus, key: &str| {
            s.values
                .iter()
                .find(|kv| kv.key == key)
                .map(|kv| kv.value.clone())
        };
        let fresh = *controller.tick(1.01, Some(&estimate));
        let s = status(&controller, &fresh);
        assert_eq!(
            (s.level, s.message.as_str()),
            (DiagnosticStatus::OK, "running")
        );
        assert_eq!(value(&s, "estimate_stale").as_deref(), Some("false"));
        // 60 ms without an estimate: older than the 50 ms default.
        let stale = *controller.tick(1.06, None);
        let s = status(&controller, &stale);
        assert_eq!(s.level, DiagnosticStatus::ERROR, "{}", s.message);
        assert!(s.message.contains("60 ms old"), "{}", s.message);
        assert_eq!(value(&s, "estimate_stale").as_deref(), Some("true"));
        assert_eq!(value(&s, "stale_ticks").as_deref(), Some("1"));
        assert_eq!(value(&s, "estimate_age_ms").as_deref(), Some("60.000"));
        // Fresh again: the stale tick of the last second is still a warning.
        let again = *controller.tick(
            1.07,
            Some(&ComEstimate {
                time: 1.07,
                ..estimate
            }),
        );
        let s = status(&controller, &again);
        assert_eq!(s.level, DiagnosticStatus::WARN, "{}", s.message);
        assert!(s.message.contains("1 stale ticks"), "{}", s.message);
        let m = setpoint_msg(&stale, "world", Time::default());
        assert!(m.estimate_stale && (m.estimate_age - 0.06).abs() < 1e-12);
    }

    #[test]
    fn ros_args_give_name_namespace_parameters_and_remaps() {
        let args = RosArgs::parse([
            "--ros-args",
            "-r",
            "__node:=walker",
            "-r",
            "/dcm/vrp:=/robot/vrp",
            "-p",
            "rate:=250.0",
        ])
        .unwrap();
        let c = NodeConfig::from_ros_args(&args).unwrap();
        assert_eq!(c.node_name, "walker");
        assert_eq!(c.rate, 250.0);
        assert_eq!(c.topics.vrp, "/robot/vrp");
        assert_eq!(c.topics.com, "/dcm/com");
    }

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
}
