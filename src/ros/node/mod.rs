//! The `dcm_walking` node: the [`Controller`] at a fixed
//! rate over DDS.
//!
//! # Threads
//!
//! [`run`] creates the participant, the node and its endpoints, then runs four threads until
//! the shutdown flag is set:
//!
//! * `dcm_walking_loop` ([`control`]) — the control tick only, at [`NodeConfig::rate`] with
//!   absolute deadlines: it takes the newest estimate and at most one prepared plan from
//!   wait-free rings, runs [`Controller::tick`](crate::core::controller::Controller::tick),
//!   and pushes the setpoint, the plan events and (about once a second) a statistics snapshot
//!   into wait-free rings. No DDS call, no lock, no allocation, no I/O: a slow or stuck
//!   publisher, a huge plan or a burst of messages cannot delay a tick. What a full ring
//!   could not take is counted.
//! * `dcm_walking_in` ([`io::inbound`]) — receives `/dcm/com_state` and `/dcm/footstep_plan`,
//!   decodes and checks them (frame, finite values), maps estimate stamps onto the controller
//!   clock, validates plans and plans their trajectories
//!   ([`PlanBuilder`]) for the stance the loop reports,
//!   and hands them to the loop, each preceded by its markers preview
//!   ([`PlanPreview`](crate::ros::markers::PlanPreview)) to `dcm_walking_out`. Invalid plans
//!   are answered `REJECTED` from here.
//! * `dcm_walking_out` ([`io::outbound`]) — woken by the loop after every tick, publishes the
//!   setpoints (`/dcm/setpoint` and `/dcm/contact_wrench` every tick, the per-value topics at
//!   [`NodeConfig::auxiliary_rate`]), plan statuses, diagnostics and (every 100th setpoint at
//!   1 kHz) the markers.
//!   Publishing never blocks (`WhenFull::Fail`);
//!   what could not be sent is counted per topic.
//! * `dcm_walking_params` — the node's ros2-client `Spinner` and its parameter services
//!   ([`ParamServer`]); accepted changes of m̂, k_ξ and `max_estimate_age` go to the loop as a
//!   [`Tuning`] through a wait-free ring (applied at the start of the next tick), stance
//!   tolerances to `dcm_walking_in`.
//!
//! The three DDS threads log to `/rosout` ([`crate::ros::rosout`]); the loop never does.
//!
//! This is the pattern of ros2_control's `realtime_tools` (`RealtimeBuffer`,
//! `RealtimePublisher`) with single-producer single-consumer rings in place of try-locks.
//!
//! # Topics
//!
//! * `/dcm/com`, `/dcm/dcm` (`PointStamped`): desired CoM x_d and DCM ξ_d \[m\]; these two,
//!   `/dcm/vrp` and the two foot wrenches at [`NodeConfig::auxiliary_rate`] \[Hz\] (100 Hz by
//!   default), `/dcm/contact_wrench` and `/dcm/setpoint` every tick;
//! * `/dcm/vrp` (`PointStamped`): the **commanded** VRP of (2.17a) \[m\] (the planned VRP is
//!   in the bundle);
//! * `/dcm/contact_wrench` (`WrenchStamped`): the total contact wrench setpoint, force
//!   F_c − m̂ **g** (2.8) \[N\] in world axes, torque \[N·m\] **about the CoM fed to the tracking
//!   law** (zero: the line of action passes through the CoM and the commanded eCMP);
//! * `/dcm/contact_wrench/left`, `/right` (`WrenchStamped`): the wrench the ground applies to
//!   each foot, force \[N\] in **world-aligned axes**, torque \[N·m\] **about that sole's
//!   centre**; zero for a swing foot;
//! * `/dcm/setpoint` (`dcm_walking/Setpoint`): all of the tick, with the fault mode and what the
//!   output guard did;
//! * `/dcm/plan_status` (`dcm_walking/PlanStatus`): `ACCEPTED` / `REJECTED` (with the reason),
//!   then `STARTED` and `FINISHED`;
//! * `/diagnostics` (`DiagnosticArray`), about once a second: tick timing since the start and
//!   over the window since the previous message ([`diagnostics`]), lost sends, solver
//!   paths, estimate rejections by reason, guard interventions, fault mode; level and message
//!   by the rules of [`crate::core::health::assess`];
//! * `/dcm/markers` (`visualization_msgs/MarkerArray`), about 10 Hz: footholds, support
//!   polygon, DCM and CoM paths ahead, commanded VRP, foot forces at 1 mm/N, for RViz
//!   ([`crate::ros::markers`]).
//!
//! Every message has `frame_id` = [`NodeConfig::world_frame`] and the stamp of the tick (ROS
//! time: the system clock).
//!
//! # Clocks
//!
//! The controller clock is the seconds since the loop started, read from the monotonic clock
//! (`Instant`). An estimate's header stamp is ROS time (system clock); it is mapped onto the
//! controller clock as `stamp − (system_now − controller_now)`, both clocks read when the
//! estimate is received. So the estimate age the controller sees is `system_now − stamp`,
//! measured on the clock that stamped it, and a step of the system clock cannot move the
//! controller's time.
//!
//! # Parameters
//!
//! One table, [`NODE_PARAMETERS`], declares them (see [`crate::ros::param_decl`]); see
//! [`NodeConfig::from_parameters`]; unknown names are refused.

pub mod control;
pub mod diagnostics;
pub mod handoff;
pub mod io;
pub mod params;
pub mod state_log;

use std::collections::BTreeMap;
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{Node, NodeOptions};
use rtrb::{Producer, RingBuffer};

use crate::core::controller::{
    ConfigError, Controller, ControllerState, ControllerStats, PlanBuilder, Tuning,
};
use crate::core::health::LoopStats;

use super::args::{ArgsError, ParamValue};
use super::context::{dds_context, new_node_with, ContextError, DdsConfig};
use super::msg::RosMessage;
use super::param_decl::{self, Param};
use super::param_server::{
    serve_with_spinner, ParamHandler, ParamServer, ParamServerError, ParamStore,
};
use super::qos::{create_subscription, reliable_subscription_qos, EndpointError, PublishStats};
use super::rate::{FixedRate, PhaseLockError, RateError};
use super::rosout::{logger_name, RosoutHandle};
use super::watchdog::{DdsThreadEnded, DdsWatchdog};

pub use handoff::HandoffDrops;
pub use params::{
    parameter_names, NodeConfig, NodeTopics, RobotDescriptionError, RobotDescriptionParams,
    RobotSource, DEFAULT_ESTIMATE_LEAD_S, DEFAULT_NODE_NAME, K_XI, MASS, MAX_ESTIMATE_AGE,
    NODE_PARAMETERS, STANCE_POSITION_TOLERANCE, STANCE_YAW_TOLERANCE,
};

/// Why the node could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A parameter or argument is malformed or out of range.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// The controller refused its configuration.
    #[error(transparent)]
    Controller(#[from] ConfigError),
    /// The loop rate is invalid.
    #[error(transparent)]
    Rate(#[from] RateError),
    /// `estimate_lead` is not shorter than the loop period.
    #[error(transparent)]
    PhaseLock(#[from] PhaseLockError),
    /// The DDS participant or node could not be created.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// A publisher or subscription could not be created.
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// The parameter services could not be created.
    #[error(transparent)]
    Services(#[from] ParamServerError),
    /// The node's `Spinner` could not be created.
    #[error("cannot create the node's spinner: {0}")]
    Spinner(String),
    /// The robot description could not be read or was refused.
    #[error(transparent)]
    Robot(#[from] RobotDescriptionError),
    /// `use_sim_time` is true: the node runs on the system clock only.
    #[error("parameter use_sim_time = true is not supported: the node runs on the system clock")]
    SimTime,
    /// A thread of the node could not be started.
    #[error("node thread {name}: {source}")]
    ThreadSpawn {
        /// The thread's name.
        name: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A DDS thread ended while the node ran: it stopped (see [`DdsWatchdog`]).
    #[error(transparent)]
    DdsThreadEnded(#[from] DdsThreadEnded),
    /// A thread of the node panicked.
    #[error("node thread {name} panicked")]
    ThreadPanicked {
        /// The thread's name.
        name: &'static str,
    },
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
    /// Loop timing: ticks, overruns, missed deadlines, lateness distribution.
    pub timing: LoopStats,
    /// Ticks on which setpoints were produced (after the first estimate).
    pub published_ticks: u64,
    /// Sent / dropped (window full) / failed counts per published topic.
    pub publishers: Vec<TopicStats>,
    /// What the hand-offs between the threads dropped.
    pub handoff_drops: HandoffDrops,
    /// Plans accepted.
    pub plans_accepted: u64,
    /// Plans rejected (invalid, or refused by the controller, or undecodable).
    pub plans_rejected: u64,
    /// CoM estimates passed to the loop.
    pub estimates_received: u64,
    /// Estimates dropped by the receiving thread (wrong frame, non-finite, undecodable).
    pub estimates_undecodable: u64,
    /// The controller's counters at exit: estimate rejections by reason, stale ticks, output
    /// guard interventions, faults and recoveries, the distributor's paths and errors.
    pub controller: ControllerStats,
    /// Controller state at exit.
    pub final_state: ControllerState,
}

impl fmt::Display for NodeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.timing.total();
        writeln!(
            f,
            "ticks {} (published {}), overruns {}, missed deadlines {}, lateness p50 {:.0} µs p99 {:.0} µs max {:.3} ms, longest tick {:.0} µs",
            t.ticks,
            self.published_ticks,
            t.overruns,
            t.missed_deadlines,
            t.lateness_quantile(0.5) * 1e6,
            t.lateness_quantile(0.99) * 1e6,
            t.max_lateness * 1e3,
            t.max_work * 1e6,
        )?;
        let c = &self.controller;
        let d = &c.distribution;
        writeln!(
            f,
            "plans accepted {}, rejected {}; estimates received {}, undecodable {}, rejected {}; stale ticks {}; faults {} (recovered {})",
            self.plans_accepted,
            self.plans_rejected,
            self.estimates_received,
            self.estimates_undecodable,
            c.estimate_rejections.total(),
            c.stale_ticks,
            c.faults,
            c.recoveries,
        )?;
        writeln!(
            f,
            "distribution: closed form {}, active set {}, QP calls {}, failures {}, fallbacks {}; errors {}; guard interventions {} (held {})",
            d.closed_form,
            d.active_set,
            d.solver_calls,
            d.solver_failures,
            d.fallbacks,
            c.distribution_errors,
            c.guard_interventions,
            c.guard_holds,
        )?;
        let h = &self.handoff_drops;
        writeln!(
            f,
            "hand-off drops: setpoints {}, events {}, estimates {}, plans {}",
            h.setpoints, h.events, h.estimates, h.plans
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

/// Capacity of the rings from the parameter services to the loop and the receiving thread: a
/// set is refused ("try again") while this many are waiting, which takes a loop that has
/// stopped ticking.
const PARAM_RING: usize = 8;

/// A `std_msgs/String`: the URDF on `/robot_description`, as robot_state_publisher
/// publishes it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotDescriptionMsg {
    /// The URDF text.
    pub data: String,
}

impl RosMessage for RobotDescriptionMsg {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "String";
}

/// Reliable, transient local, keep last 1: robot_state_publisher's `/robot_description`.
pub fn robot_description_qos() -> ros2_client::QosProfile {
    reliable_subscription_qos()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 })
}

/// Waits up to `timeout` for the URDF on `config.topics.robot_description` and returns the
/// configuration with that robot (explicit parameters still winning).
fn wait_for_robot_description(
    node: &mut Node,
    config: &NodeConfig,
    timeout: Duration,
) -> Result<NodeConfig, NodeError> {
    let topic = config.topics.robot_description.clone();
    let subscription =
        create_subscription::<RobotDescriptionMsg>(node, &topic, robot_description_qos())?;
    log::info!(
        "waiting up to {:.1} s for the robot description on {topic}",
        timeout.as_secs_f64()
    );
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let taken = smol::block_on(smol::future::or(
            async { Some(subscription.async_take().await) },
            async {
                smol::Timer::after(left).await;
                None
            },
        ));
        match taken {
            Some(Ok((msg, _))) => {
                let config = config.with_robot_description(&msg.data, &topic)?;
                log::info!(
                    "robot description from {topic}: mass {} kg, vrp_height {:.3} m, soles {} x {} m",
                    config.controller.mass,
                    config.controller.vrp_height,
                    config.controller.foot.length,
                    config.controller.foot.width
                );
                return Ok(config);
            }
            Some(Err(e)) => log::warn!("undecodable message on {topic}: {e}"),
            None => {
                return Err(RobotDescriptionError::Timeout {
                    topic,
                    timeout: timeout.as_secs_f64(),
                }
                .into())
            }
        }
    }
}

/// The node's [`ParamHandler`]: a change of m̂, k_ξ or `max_estimate_age` is validated as the
/// controller validates it ([`Tuning::validate`]) and goes to the loop as a whole [`Tuning`];
/// a change of a stance tolerance goes to the receiving thread. When a ring is full the set is
/// refused and nothing changes.
pub fn runtime_handler(
    vrp_height: f64,
    mut tuning: Producer<Tuning>,
    mut stance: Producer<(f64, f64)>,
) -> impl ParamHandler {
    const BUSY: &str = "the control loop has not taken the previous changes yet; try again";
    const TUNING: [&Param<NodeConfig>; 3] = [&MASS, &K_XI, &MAX_ESTIMATE_AGE];
    const STANCE: [&Param<NodeConfig>; 2] = [&STANCE_POSITION_TOLERANCE, &STANCE_YAW_TOLERANCE];
    // The values after the change, read through the table's accessors.
    let mut next = NodeConfig::default();
    move |changes: &[(&'static str, ParamValue)],
          values: &BTreeMap<&'static str, ParamValue>|
          -> Result<(), String> {
        param_decl::apply_values(NODE_PARAMETERS, values, &mut next).map_err(|e| e.to_string())?;
        let touches = |rows: &[&Param<NodeConfig>]| {
            changes
                .iter()
                .any(|(n, _)| rows.iter().any(|row| row.name == *n))
        };
        let c = &next.controller;
        let new_tuning = touches(&TUNING).then_some(Tuning {
            mass: c.mass,
            k_xi: c.k_xi,
            max_estimate_age: c.max_estimate_age,
        });
        let new_stance =
            touches(&STANCE).then_some((c.stance_position_tolerance, c.stance_yaw_tolerance));
        if let Some(t) = &new_tuning {
            t.validate(vrp_height).map_err(|e| e.to_string())?;
            if tuning.slots() == 0 {
                return Err(BUSY.to_owned());
            }
        }
        if let Some((position, yaw)) = new_stance {
            if !(position >= 0.0 && yaw >= 0.0) {
                return Err(format!(
                    "stance tolerances ({position}, {yaw}) must be >= 0"
                ));
            }
            if stance.slots() == 0 {
                return Err(BUSY.to_owned());
            }
        }
        if let Some(t) = new_tuning {
            let _ = tuning.push(t);
        }
        if let Some(s) = new_stance {
            let _ = stance.push(s);
        }
        Ok(())
    }
}

/// Runs the node until `shutdown` is set; returns what it did. The participant follows the
/// discovery settings of `dds` ([`dds_context`]). Besides the three threads of
/// [`control::run_threads`], a fourth, `dcm_walking_params`, runs the node's `Spinner` and
/// its parameter services ([`ParamServer`]): gains and limits set while it runs reach the
/// loop through a wait-free ring and take effect at the next tick. With
/// [`RobotSource::Topic`] the node first waits for `/robot_description`. The DDS threads log
/// to `/rosout` ([`crate::ros::rosout`]). Every endpoint, the node and the context are
/// dropped before this returns, so peers see the node leave at once.
pub fn run(
    dds: &DdsConfig,
    config: NodeConfig,
    shutdown: &AtomicBool,
) -> Result<NodeReport, NodeError> {
    // Checked before DDS is set up (a robot description from the topic is checked again
    // once it arrived); the clock itself starts once the threads run.
    Controller::new(config.controller.clone())?;
    FixedRate::new(config.rate)?;
    if config.lock_memory {
        if let Err(why) = super::rate::lock_memory() {
            log::warn!("memory stays unlocked (mlockall refused: {why})");
        }
    }
    let context = dds_context(dds)?;
    let options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false);
    let mut node = new_node_with(&context, &config.namespace, &config.node_name, options)?;
    let logger = logger_name(&config.namespace, &config.node_name);
    // Dropped (detached) before the node: declared after it.
    let main_log = RosoutHandle::new(&node, logger.clone()).attach();
    let config = match config.robot {
        RobotSource::Topic { timeout_ms } => {
            wait_for_robot_description(&mut node, &config, Duration::from_millis(timeout_ms))?
        }
        _ => config,
    };
    let controller = Controller::new(config.controller.clone())?;
    let builder = PlanBuilder::new(&config.controller)?;
    let mut endpoints = io::Endpoints::create(&mut node, &config.topics)?;
    let spinner = node
        .spinner()
        .map_err(|e| NodeError::Spinner(e.to_string()))?;
    let store = ParamStore::new(NODE_PARAMETERS, config.parameter_values());
    let mut params = ParamServer::create(&mut node, &context, store)?;
    let (tuning_tx, tuning_rx) = RingBuffer::new(PARAM_RING);
    let (stance_tx, stance_rx) = RingBuffer::new(PARAM_RING);
    let mut handler = runtime_handler(config.controller.vrp_height, tuning_tx, stance_tx);
    let services = control::NodeServices {
        tuning: tuning_rx,
        stance_tolerances: stance_rx,
        inbound_log: Some(RosoutHandle::new(&node, logger.clone())),
        outbound_log: Some(RosoutHandle::new(&node, logger.clone())),
    };
    let params_log = RosoutHandle::new(&node, logger.clone());
    let watch_log = RosoutHandle::new(&node, logger);
    let watchdog = DdsWatchdog::new(&context);
    log::info!(
        "{} running at {} Hz on domain {} (frame {}, mass {} kg, k_xi {} 1/s)",
        node.fully_qualified_name(),
        config.rate,
        dds.domain_id,
        config.world_frame,
        config.controller.mass,
        config.controller.k_xi
    );
    let stop_services = AtomicBool::new(false);
    let report = std::thread::scope(|scope| {
        let service = std::thread::Builder::new()
            .name("dcm_walking_params".into())
            .spawn_scoped(scope, || {
                let _rosout = params_log.attach();
                serve_with_spinner(spinner, &mut params, &mut handler, &stop_services);
            })
            .map_err(|source| NodeError::ThreadSpawn {
                name: "dcm_walking_params",
                source,
            })?;
        let watch = std::thread::Builder::new()
            .name("dcm_walking_watch".into())
            .spawn_scoped(scope, || {
                let _rosout = watch_log.attach();
                watchdog.watch(&stop_services, shutdown)
            })
            .map_err(|source| NodeError::ThreadSpawn {
                name: "dcm_walking_watch",
                source,
            })?;
        let report = control::run_threads(
            &config,
            controller,
            builder,
            &mut endpoints,
            services,
            shutdown,
        );
        stop_services.store(true, Ordering::Relaxed);
        let joined = service.join();
        let watched = watch.join();
        let report = report?;
        joined.map_err(|_| NodeError::ThreadPanicked {
            name: "dcm_walking_params",
        })?;
        watched.map_err(|_| NodeError::ThreadPanicked {
            name: "dcm_walking_watch",
        })??;
        Ok(report)
    });
    log::info!("{} stopped", config.node_name);
    // The rosout writer, the services and endpoints first, then the node, then the context
    // (peers see the participant leave).
    drop(main_log);
    drop(params);
    drop(endpoints);
    drop(node);
    drop(watchdog);
    drop(context);
    report
}
