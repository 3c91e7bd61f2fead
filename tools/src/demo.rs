//! The demo walk (`dcm_walking demo`): the node, the mock estimator, a plan publisher and a
//! recorder as four DDS participants (separate `Context`s, threads of one process), on
//! `LOCALHOST` unless the environment sets a discovery range ([`dds_config`]).
//!
//! [`run`] starts the node ([`node::run`]) and the mock estimator ([`mock::run`]) on threads of
//! their own, waits for the first setpoints on `/dcm/setpoint`, sends the plan
//! ([`PlanClient`]), records every `/dcm/setpoint` of that plan until the node reports
//! `FINISHED` (bounded by the plan's duration plus [`DemoOptions::finish_margin`]), stops the
//! two nodes and evaluates the walk as executed, footstep by footstep ([`StepStats`]): DCM
//! error (max, RMS), margin of the commanded VRP to the support polygon of the loaded feet
//! ([`SupportPolygon`]; x–y distance, positive inside), normal forces of the loaded feet, and
//! ticks missing from the recorded stream. It returns `Ok` only when the walk finished, no tick
//! of it is missing beyond [`DemoOptions::min_received_fraction`], and the DCM error stayed
//! below [`DemoOptions::max_dcm_error`]; otherwise the error carries the report.
//!
//! While it runs, every DDS participant on the same domain sees the topics
//! (`ros2 topic echo /dcm/vrp`).

use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

use crate::core::contact::{FootGeometry, SupportPolygon};
use crate::core::plan::{Plan, PlanError};
use crate::core::planner::Trajectory;
use crate::core::types::{Feet, FootPose, Side, SupportPhase, TrajectorySample, Vec3, GRAVITY};
use crate::plot::{plot_walk, ExecutedSample, PlotError, WalkPlot};

use crate::mock::{self, MockConfig, MockError, MockReport};
use crate::publish::{PlanClient, PublishError};
use crate::ros::context::{
    dds_context, new_node, ContextError, DdsConfig, DdsConfigError, DiscoveryRange,
};
use crate::ros::msg::{self, contact_from_u8, FootWrench, PlanStatus};
use crate::ros::node::{self, NodeConfig, NodeError, NodeReport};
use crate::ros::qos::{create_subscription, EndpointError};
use crate::ros::topics;

/// What the demo walks and how it judges the walk.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// Domain and discovery range ([`dds_config`]: `LOCALHOST` unless the environment sets one).
    pub dds: DdsConfig,
    /// The plan.
    pub plan: Plan,
    /// Where the plan came from (for the picture's title).
    pub plan_name: String,
    /// Id the plan is sent with.
    pub plan_id: u32,
    /// The node's configuration.
    pub node: NodeConfig,
    /// The mock estimator's configuration.
    pub mock: MockConfig,
    /// Longest wait for the first setpoints and for the node's answer.
    pub startup_timeout: Duration,
    /// Longest wait for `FINISHED` beyond the plan's duration.
    pub finish_margin: Duration,
    /// Largest DCM error |ξ − ξ_d| \[m\] of an acceptable walk.
    pub max_dcm_error: f64,
    /// Least fraction of the walk's ticks that must reach the recorder \[-\].
    pub min_received_fraction: f64,
    /// Where to write the PNG of the walk (none when `None`).
    pub plot: Option<PathBuf>,
}

/// Default bound on the DCM error of the demo walk \[m\]: 2 cm.
pub const DEFAULT_MAX_DCM_ERROR: f64 = 0.02;

/// The demo's DDS configuration: the environment's (`ROS_DOMAIN_ID`,
/// `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`, `ROS_STATIC_PEERS`), except that the
/// range is `LOCALHOST` when no variable sets one (the demo is self-contained: its four
/// participants are on this machine), and `domain`, when given, replaces `ROS_DOMAIN_ID`.
pub fn dds_config(domain: Option<u16>) -> Result<DdsConfig, DdsConfigError> {
    let mut dds = DdsConfig::from_env_or(DiscoveryRange::Localhost)?;
    if let Some(id) = domain {
        dds.domain_id = DdsConfig::new(id, dds.discovery_range)?.domain_id;
    }
    Ok(dds)
}

impl DemoOptions {
    /// `plan` on `dds` with the default node and mock configurations, plan id 1, 10 s startup
    /// timeout, 10 s finish margin, DCM error bound [`DEFAULT_MAX_DCM_ERROR`], 95 % of the
    /// ticks received, no picture.
    pub fn new(dds: DdsConfig, plan: Plan, plan_name: &str) -> DemoOptions {
        DemoOptions {
            dds,
            plan,
            plan_name: plan_name.to_owned(),
            plan_id: 1,
            // The loop asks for SCHED_FIFO 50 (kept off the normal scheduler's queue when the
            // machine is busy); without the privilege it runs normally, with a warning.
            node: NodeConfig {
                loop_priority: 50,
                ..NodeConfig::default()
            },
            mock: MockConfig::default(),
            startup_timeout: Duration::from_secs(10),
            finish_margin: Duration::from_secs(10),
            max_dcm_error: DEFAULT_MAX_DCM_ERROR,
            min_received_fraction: 0.95,
            plot: None,
        }
    }
}

/// The executed walk over one footstep index (the index of the desired state's support).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Footstep index of the desired state.
    pub index: usize,
    /// Its foot.
    pub side: Option<Side>,
    /// Setpoints recorded.
    pub samples: usize,
    /// Plan time of the first and last of them \[s\].
    pub time_span: (f64, f64),
    /// Largest |ξ − ξ_d| \[m\].
    pub max_dcm_error: f64,
    /// RMS of |ξ − ξ_d| \[m\].
    pub rms_dcm_error: f64,
    /// Smallest signed x–y distance of the commanded VRP to the support polygon of the loaded
    /// feet \[m\] (positive inside).
    pub min_vrp_margin: f64,
    /// Smallest normal force of a loaded foot \[N\].
    pub min_normal_force: f64,
    /// Largest normal force of a loaded foot \[N\].
    pub max_normal_force: f64,
    /// Ticks missing from the recorded stream (gaps in the stamps longer than 1.5 periods):
    /// missed deadlines of the loop plus samples dropped on the way.
    pub missing_ticks: u64,
}

/// What the demo saw.
#[derive(Clone, Debug)]
pub struct DemoReport {
    /// Plan status values received for the plan, in order.
    pub statuses: Vec<u8>,
    /// The rejection reason, if the plan was rejected.
    pub rejection: Option<String>,
    /// Per footstep.
    pub steps: Vec<StepStats>,
    /// The executed walk (measured CoM and DCM, commanded VRP) on the plan's clock.
    pub executed: Vec<ExecutedSample>,
    /// Setpoints of the plan recorded.
    pub received: u64,
    /// Ticks the node ran during the recorded walk (its duration × rate, +1).
    pub expected: u64,
    /// Largest DCM error of the walk \[m\].
    pub max_dcm_error: f64,
    /// The bound it was judged against \[m\].
    pub dcm_error_bound: f64,
    /// The node's own report.
    pub node: Option<NodeReport>,
    /// The mock estimator's report.
    pub mock: Option<MockReport>,
    /// The picture written.
    pub plot: Option<PathBuf>,
}

impl DemoReport {
    /// True when `FINISHED` was received.
    pub fn finished(&self) -> bool {
        self.statuses.contains(&PlanStatus::FINISHED)
    }

    /// Fraction of the walk's ticks the recorder received \[-\].
    pub fn received_fraction(&self) -> f64 {
        if self.expected == 0 {
            0.0
        } else {
            self.received as f64 / self.expected as f64
        }
    }
}

impl fmt::Display for DemoReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self
            .statuses
            .iter()
            .map(|s| PlanStatus::status_name(*s))
            .collect();
        writeln!(f, "plan status: {}", names.join(" -> "))?;
        if let Some(reason) = &self.rejection {
            writeln!(f, "rejected: {reason}")?;
        }
        writeln!(
            f,
            "{:>4} {:>5} {:>7} {:>15} {:>9} {:>9} {:>10} {:>8} {:>8} {:>7}",
            "step",
            "foot",
            "samples",
            "plan time [s]",
            "max e_ξ",
            "RMS e_ξ",
            "VRP margin",
            "min Fz",
            "max Fz",
            "missing"
        )?;
        writeln!(
            f,
            "{:>4} {:>5} {:>7} {:>15} {:>9} {:>9} {:>10} {:>8} {:>8} {:>7}",
            "", "", "", "", "[mm]", "[mm]", "[mm]", "[N]", "[N]", "[ticks]"
        )?;
        for s in &self.steps {
            writeln!(
                f,
                "{:>4} {:>5} {:>7} {:>7.3}–{:<7.3} {:>9.2} {:>9.2} {:>10.1} {:>8.1} {:>8.1} {:>7}",
                s.index,
                s.side.map(Side::as_str).unwrap_or("-"),
                s.samples,
                s.time_span.0,
                s.time_span.1,
                s.max_dcm_error * 1e3,
                s.rms_dcm_error * 1e3,
                s.min_vrp_margin * 1e3,
                s.min_normal_force,
                s.max_normal_force,
                s.missing_ticks
            )?;
        }
        writeln!(
            f,
            "setpoints received {} of {} ticks ({:.1} %); max DCM error {:.2} mm (bound {:.1} mm)",
            self.received,
            self.expected,
            100.0 * self.received_fraction(),
            self.max_dcm_error * 1e3,
            self.dcm_error_bound * 1e3
        )?;
        if let Some(node) = &self.node {
            write!(f, "node: {node}")?;
        }
        if let Some(m) = &self.mock {
            writeln!(
                f,
                "mock estimator: steps {}, commands {} (rejected {}), overruns {}, dropped sends {}",
                m.steps, m.commands_received, m.commands_rejected, m.overruns, m.dropped_sends
            )?;
        }
        if let Some(p) = &self.plot {
            writeln!(f, "picture: {}", p.display())?;
        }
        Ok(())
    }
}

/// Why the demo failed.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The plan cannot be planned offline (for the evaluation).
    #[error("the demo plan is invalid: {0}")]
    Plan(#[from] PlanError),
    /// The node failed.
    #[error("node: {0}")]
    Node(#[from] NodeError),
    /// The mock estimator failed.
    #[error("mock estimator: {0}")]
    Mock(#[from] MockError),
    /// The plan could not be sent or was not answered.
    #[error("plan publisher: {0}")]
    Publish(#[from] PublishError),
    /// The recorder's participant could not be created.
    #[error("recorder: {0}")]
    Context(#[from] ContextError),
    /// The recorder's subscription could not be created.
    #[error("recorder: {0}")]
    Endpoint(#[from] EndpointError),
    /// A thread of the demo died.
    #[error("{0} thread panicked")]
    Thread(&'static str),
    /// No setpoint arrived before the plan was to be sent.
    #[error(
        "no setpoint arrived on {topic} within {waited:?} (node and mock estimator not talking?)"
    )]
    NoSetpoints {
        /// The setpoint topic.
        topic: &'static str,
        /// How long it waited.
        waited: Duration,
    },
    /// The walk was not acceptable (rejected, unfinished, too large an error or too many
    /// missing ticks); the report says what happened.
    #[error("the walk failed: {reason}")]
    WalkFailed {
        /// What was wrong.
        reason: String,
        /// What was seen.
        report: Box<DemoReport>,
    },
    /// The picture could not be written.
    #[error("cannot write the picture: {0}")]
    Plot(#[from] PlotError),
}

/// Reliable, volatile, keep last 1000: the recorder's subscription, deep enough that polling
/// every millisecond never loses a 1 kHz sample to its own history.
fn recorder_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1000 })
}

/// Runs the demo (see the module docs).
pub fn run(options: &DemoOptions) -> Result<DemoReport, DemoError> {
    let trajectory = Trajectory::new(&options.plan)?;
    let node_stop = AtomicBool::new(false);
    let mock_stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let node_handle = std::thread::Builder::new()
            .name("demo_node".into())
            .spawn_scoped(scope, || {
                node::run(&options.dds, options.node.clone(), &node_stop)
            })
            .map_err(|_| DemoError::Thread("node"))?;
        let mock_handle = std::thread::Builder::new()
            .name("demo_mock".into())
            .spawn_scoped(scope, || {
                mock::run(&options.dds, options.mock.clone(), &mock_stop)
            })
            .map_err(|_| DemoError::Thread("mock estimator"))?;
        let walked = walk(options, &trajectory, &|| {
            node_handle.is_finished() || mock_handle.is_finished()
        });
        node_stop.store(true, Ordering::Relaxed);
        mock_stop.store(true, Ordering::Relaxed);
        let node_report = node_handle
            .join()
            .map_err(|_| DemoError::Thread("node"))??;
        let mock_report = mock_handle
            .join()
            .map_err(|_| DemoError::Thread("mock estimator"))??;
        let mut report = walked?;
        report.node = Some(node_report);
        report.mock = Some(mock_report);
        judge(options, &trajectory, report)
    })
}

/// The recorded part of one setpoint.
struct Recorded {
    stamp: f64,
    setpoint: msg::Setpoint,
}

/// At most this many setpoints are reserved before the walk (65.5 s at 1 kHz, about 40 MB at
/// some 600 bytes per record); a longer walk grows the buffer while recording. Reserving the
/// whole walk up front could mean tens of GB for a long valid plan.
const MAX_INITIAL_RECORDS: usize = 1 << 16;

/// The initial capacity of the record buffer for `expected` records (any float, even NaN).
fn initial_record_capacity(expected: f64) -> usize {
    if expected.is_finite() && expected > 0.0 {
        // In range after the clamp, so the cast is exact up to rounding.
        expected.min(MAX_INITIAL_RECORDS as f64) as usize
    } else {
        0
    }
}

/// Sends the plan, records the walk, returns the report (no node reports yet).
fn walk(
    options: &DemoOptions,
    trajectory: &Trajectory,
    stopped: &dyn Fn() -> bool,
) -> Result<DemoReport, DemoError> {
    let recorder_context = dds_context(&options.dds)?;
    let mut recorder_node = new_node(&recorder_context, "/", "dcm_walking_demo_recorder")?;
    let setpoints = create_subscription::<msg::Setpoint>(
        &mut recorder_node,
        &options.node.topics.setpoint,
        recorder_qos(),
    )?;
    let client = PlanClient::with_topics(
        &options.dds,
        "dcm_walking_demo_planner",
        &options.node.world_frame,
        &options.node.topics.footstep_plan,
        &options.node.topics.plan_status,
    )?;

    // 1. The first setpoints (node and mock estimator are talking).
    let start = Instant::now();
    loop {
        if let Ok(Some(_)) = setpoints.take() {
            break;
        }
        if stopped() || start.elapsed() > options.startup_timeout {
            return Err(DemoError::NoSetpoints {
                topic: topics::SETPOINT,
                waited: start.elapsed(),
            });
        }
        std::thread::sleep(Duration::from_millis(2));
    }

    // 2. The plan and the answer.
    client.wait_for_node(options.startup_timeout)?;
    client.send(&options.plan, options.plan_id)?;
    let mut statuses = Vec::new();
    let mut rejection = None;
    // Room for the expected ticks plus 20 %, but at most MAX_INITIAL_RECORDS up front: a long
    // (valid) plan at a high rate would otherwise reserve gigabytes; beyond that it grows.
    let expected_records = trajectory.duration() * options.node.rate * 1.2 + 1000.0;
    let mut recorded: Vec<Recorded> = Vec::with_capacity(initial_record_capacity(expected_records));
    let walk_deadline = Instant::now()
        + options.startup_timeout
        + Duration::from_secs_f64(trajectory.duration())
        + options.finish_margin;
    // 3. Record until FINISHED (or REJECTED, or the deadline).
    'record: loop {
        loop {
            match setpoints.take() {
                Ok(Some((s, _))) => {
                    if s.plan_id == options.plan_id && s.state == msg::Setpoint::STATE_WALKING {
                        recorded.push(Recorded {
                            stamp: s.header.stamp.as_secs_f64(),
                            setpoint: s,
                        });
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    log::warn!("undecodable setpoint: {e}");
                    break;
                }
            }
        }
        while let Some(status) = client.next_status(options.plan_id, Instant::now()) {
            statuses.push(status.status);
            match status.status {
                PlanStatus::REJECTED => {
                    rejection = Some(status.reason);
                    break 'record;
                }
                PlanStatus::FINISHED => break 'record,
                _ => {}
            }
        }
        if Instant::now() > walk_deadline || stopped() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // The last setpoints of the walk may still be on their way.
    let tail = Instant::now() + Duration::from_millis(100);
    while Instant::now() < tail {
        while let Ok(Some((s, _))) = setpoints.take() {
            if s.plan_id == options.plan_id && s.state == msg::Setpoint::STATE_WALKING {
                recorded.push(Recorded {
                    stamp: s.header.stamp.as_secs_f64(),
                    setpoint: s,
                });
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    drop(client);
    drop(setpoints);
    drop(recorder_node);
    drop(recorder_context);
    Ok(evaluate(
        options, trajectory, statuses, rejection, &recorded,
    ))
}

fn foot_is_loaded(w: &FootWrench) -> bool {
    w.contact != FootWrench::CONTACT_SWING
}

fn evaluate(
    options: &DemoOptions,
    trajectory: &Trajectory,
    statuses: Vec<u8>,
    rejection: Option<String>,
    recorded: &[Recorded],
) -> DemoReport {
    let foot: FootGeometry = options.node.controller.foot;
    let period = 1.0 / options.node.rate;
    // x̂ = r_ecmp + (b²/m̂) F (2.8), b² = Δz_vrp / g: the measured CoM from the setpoint.
    let b2_over_m = options.node.controller.vrp_height / GRAVITY / options.node.controller.mass;
    let mut steps: Vec<StepStats> = Vec::new();
    let mut sum_sq: Vec<f64> = Vec::new();
    let mut executed = Vec::with_capacity(recorded.len());
    let mut max_error: f64 = 0.0;
    let mut previous_stamp: Option<f64> = None;
    for r in recorded {
        let s = &r.setpoint;
        let error = s.dcm_error.to_vec3().norm();
        max_error = max_error.max(error);
        let planned: TrajectorySample = trajectory.sample(s.plan_time);
        let phase = SupportPhase {
            left: contact_from_u8(s.left.contact, "left.contact").unwrap_or(planned.phase.left),
            right: contact_from_u8(s.right.contact, "right.contact").unwrap_or(planned.phase.right),
            transfer: None,
        };
        let vrp = s.commanded_vrp.to_vec3();
        let ecmp = s.ecmp.to_vec3();
        let com = ecmp + s.contact_force.to_vec3() * b2_over_m;
        let margin = support_margin(&phase, &planned.feet(), &foot, &com, &vrp);
        let loaded: Vec<f64> = [&s.left, &s.right]
            .into_iter()
            .filter(|w| foot_is_loaded(w))
            .map(|w| w.wrench.force.z)
            .collect();
        let missing = match previous_stamp {
            Some(p) if r.stamp - p > 1.5 * period => ((r.stamp - p) / period).round() as u64 - 1,
            _ => 0,
        };
        previous_stamp = Some(r.stamp);
        let index = s.footstep_index as usize;
        if steps.last().map(|l| l.index) != Some(index) {
            steps.push(StepStats {
                index,
                side: options.plan.footsteps.get(index).map(|f| f.side),
                samples: 0,
                time_span: (s.plan_time, s.plan_time),
                max_dcm_error: 0.0,
                rms_dcm_error: 0.0,
                min_vrp_margin: f64::INFINITY,
                min_normal_force: f64::INFINITY,
                max_normal_force: f64::NEG_INFINITY,
                missing_ticks: 0,
            });
            sum_sq.push(0.0);
        }
        if let (Some(step), Some(sq)) = (steps.last_mut(), sum_sq.last_mut()) {
            step.samples += 1;
            step.time_span.1 = s.plan_time;
            step.max_dcm_error = step.max_dcm_error.max(error);
            *sq += error * error;
            step.min_vrp_margin = step.min_vrp_margin.min(margin);
            for fz in loaded {
                step.min_normal_force = step.min_normal_force.min(fz);
                step.max_normal_force = step.max_normal_force.max(fz);
            }
            step.missing_ticks += missing;
        }
        executed.push(ExecutedSample {
            time: s.plan_time,
            com_position: com,
            dcm: s.measured_dcm.to_vec3(),
            commanded_vrp: vrp,
        });
    }
    for (step, sq) in steps.iter_mut().zip(&sum_sq) {
        step.rms_dcm_error = (sq / step.samples.max(1) as f64).sqrt();
    }
    let expected = match (recorded.first(), recorded.last()) {
        (Some(a), Some(b)) => ((b.stamp - a.stamp) / period).round() as u64 + 1,
        _ => 0,
    };
    DemoReport {
        statuses,
        rejection,
        steps,
        executed,
        received: recorded.len() as u64,
        expected,
        max_dcm_error: max_error,
        dcm_error_bound: options.max_dcm_error,
        node: None,
        mock: None,
        plot: None,
    }
}

/// Signed x–y distance \[m\] of `vrp` to the support polygon of the loaded feet (on the ground:
/// the polygon's plane through the soles), −∞ when no foot is loaded or the polygon cannot be
/// formed.
fn support_margin(
    phase: &SupportPhase,
    feet: &Feet<FootPose>,
    foot: &FootGeometry,
    com: &Vec3,
    vrp: &Vec3,
) -> f64 {
    // Flat ground under both soles: the VHP at the lower sole's height leaves the points
    // where they are (seed 1.2).
    let ground = feet.left.position.z.min(feet.right.position.z);
    match SupportPolygon::of_contacts(phase, feet, &Feet::splat(*foot), com, ground) {
        Ok(polygon) => polygon.signed_distance(vrp),
        Err(_) => f64::NEG_INFINITY,
    }
}

/// Draws the picture (if asked) and decides.
fn judge(
    options: &DemoOptions,
    trajectory: &Trajectory,
    mut report: DemoReport,
) -> Result<DemoReport, DemoError> {
    if let Some(path) = &options.plot {
        if !report.executed.is_empty() {
            let dt = 0.01;
            let n = (trajectory.duration() / dt).floor() as usize + 1;
            let planned: Vec<TrajectorySample> =
                (0..n).map(|k| trajectory.sample(k as f64 * dt)).collect();
            let footprints: Vec<(Side, FootPose)> = options
                .plan
                .footsteps
                .iter()
                .map(|f| (f.side, f.pose()))
                .collect();
            let title = format!(
                "{} — executed over DDS (node + mock estimator), max DCM error {:.1} mm",
                options.plan_name,
                report.max_dcm_error * 1e3
            );
            let walk = WalkPlot {
                title: &title,
                footprints: &footprints,
                foot_length: options.node.controller.foot.length,
                foot_width: options.node.controller.foot.width,
                planned: &planned,
                executed: Some(&report.executed),
                feet: &[],
            };
            plot_walk(path, &walk)?;
            report.plot = Some(path.clone());
        }
    }
    let fail = |reason: String, report: DemoReport| {
        Err(DemoError::WalkFailed {
            reason,
            report: Box::new(report),
        })
    };
    if let Some(reason) = &report.rejection {
        return fail(
            format!("plan {} was rejected: {reason}", options.plan_id),
            report,
        );
    }
    if !report.finished() {
        return fail(
            format!(
                "no FINISHED status within the plan's {:.1} s plus {:?}",
                trajectory.duration(),
                options.finish_margin
            ),
            report,
        );
    }
    if report.received_fraction() < options.min_received_fraction {
        return fail(
            format!(
                "only {:.1} % of the walk's setpoints were received (at least {:.0} % required)",
                100.0 * report.received_fraction(),
                100.0 * options.min_received_fraction
            ),
            report,
        );
    }
    // A NaN error fails too.
    if report.max_dcm_error.is_nan() || report.max_dcm_error > options.max_dcm_error {
        return fail(
            format!(
                "DCM error reached {:.2} mm (bound {:.1} mm)",
                report.max_dcm_error * 1e3,
                options.max_dcm_error * 1e3
            ),
            report,
        );
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_record_buffer_reserves_at_most_the_cap() {
        assert_eq!(initial_record_capacity(3400.0), 3400);
        assert_eq!(initial_record_capacity(1e12), MAX_INITIAL_RECORDS);
        for bad in [f64::NAN, f64::INFINITY, -1.0] {
            assert_eq!(initial_record_capacity(bad), 0, "{bad}");
        }
        // The cap is what the constant's doc says it is in memory (well under 100 MB).
        let bytes = MAX_INITIAL_RECORDS * size_of::<Recorded>();
        assert!(bytes < 100 << 20, "{bytes} bytes");
    }
}
