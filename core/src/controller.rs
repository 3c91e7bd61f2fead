//! The walking controller: what the node does at every tick, as a pure state machine.
//!
//! States ([`ControllerState`]):
//! * `WaitingForEstimate` — no CoM estimate has arrived yet; nothing is commanded.
//! * `Standing` — the desired DCM is held at rest over the stance (at first the configured
//!   initial stance: midpoint of the two soles, Δz_vrp above them, CoM at rest there; after
//!   a walk, the end point E of that walk, with the desired CoM continuing on the walk's
//!   closed-form tail (2.9) as it converges onto E, so that it does not jump when the walk
//!   ends).
//! * `Walking` — a plan is being executed: the desired state is sampled from its
//!   [`Trajectory`], built from the desired state at the instant the plan was accepted, so the
//!   desired DCM is continuous in position and velocity when a walk begins.
//!
//! At every tick: the latest estimate (x̂, x̂̇) and the desired (ξ_d, ξ̇_d) give the commanded
//! VRP (2.17a), eCMP (2.6) and total force (2.19); the contact force F_c − m̂ **g** is then
//! distributed to the loaded feet ([`ContactDistributor`]). The tick does not allocate.
//!
//! Plans: accepted or rejected as a whole. A plan is rejected (nothing changes) when it is
//! invalid ([`PlanError`]), when it uses `start: seed` (its initial DCM ξ_ini,1 is not the
//! robot's state, so the desired DCM would jump), when its VRP height is not the controller's
//! (the plan's DCM dynamics (2.7) would use another ω than the tracking law (2.17a), which
//! then commands an eCMP away from the planned one), when its two stance footholds are not
//! where the feet stand, or while another plan is being walked (no replanning during a walk:
//! the seed leaves it open and a silent replacement would be unsafe). The plan's
//! `initial_com` is validated but not used: the walk starts from the desired state.
//!
//! Heel-to-toe contacts: a `heel_to_toe` plan whose `heel_offset` or `toe_offset` exceeds
//! half the sole length L/2 is rejected ([`ControllerError::FootOffsetOffSole`]): its VRP
//! would leave the sole. The planner labels the DS windows' trailing foot `Toe` and the
//! leading one `Heel`, which the distributor models as line contacts on the sole edges
//! (±L/2). A heel (toe) point inside the sole (offset < L/2 − 1 mm,
//! [`EDGE_CONTACT_TOLERANCE`]) is then a CoP target on a flat foot, not an edge: the
//! controller replaces `Heel` (`Toe`) by `Flat` in the desired sample's phase itself, so the
//! published phase and the distribution agree. With offsets on the edges the line contacts
//! are kept.
//!
//! Time: a non-finite `now` is refused by [`Controller::submit_plan`] and ignored by
//! [`Controller::tick`] (which then returns the previous setpoint unchanged).

use super::contact::{
    ContactDistributor, ContactError, ContactRequest, Distribution, DistributionParams,
    FootGeometry,
};
use super::plan::{EndingMode, Footstep, Plan, PlanError, PlanLimits, StartMode, SupportMode};
use super::planner::{StartState, Trajectory};
use super::robot::RobotModel;
use super::tracking::{TrackingCommand, TrackingError, TrackingLaw, TrackingParams};
use super::types::{FootContact, FootPose, Side, SupportPhase, TrajectorySample, Vec3, Wrench};

/// Configuration of the controller, validated by [`Controller::new`].
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// Mass estimate m̂ used by the tracking law \[kg\].
    pub mass: f64,
    /// VRP height Δz_vrp above the eCMP \[m\] (b = √(Δz_vrp/g)).
    pub vrp_height: f64,
    /// DCM feedback gain k_ξ of (2.16) \[1/s\].
    pub k_xi: f64,
    /// Where the left sole stands before any plan (world frame).
    pub initial_left_foot: FootPose,
    /// Where the right sole stands before any plan (world frame).
    pub initial_right_foot: FootPose,
    /// Sole rectangle of both feet.
    pub foot: FootGeometry,
    /// Contact-force distribution parameters.
    pub distribution: DistributionParams,
    /// Limits every plan is validated against.
    pub plan_limits: PlanLimits,
    /// How far a plan's stance footholds (`footsteps[0]`, `footsteps[1]`) may be from where the feet stand,
    /// in position \[m\].
    pub stance_position_tolerance: f64,
    /// The same for yaw \[rad\].
    pub stance_yaw_tolerance: f64,
    /// An estimate older than this \[s\] at a tick is stale: the tick still runs on it (there
    /// is nothing newer) but the setpoint says so ([`Setpoint::estimate_stale`]) and the
    /// stale ticks are counted, for the node to report.
    pub max_estimate_age: f64,
}

impl Default for ControllerConfig {
    /// The example biped of `config/robot/biped.urdf` (36 kg, 0.22 × 0.12 m soles) standing with
    /// its soles at y = ±0.1 m (the stance of `config/plans/walk.yaml`), Δz_vrp = 0.8 m,
    /// k_ξ = 4 1/s, default distribution and plan limits, stance tolerance 2 cm / 0.05 rad.
    fn default() -> Self {
        ControllerConfig {
            mass: 36.0,
            vrp_height: 0.8,
            k_xi: 4.0,
            initial_left_foot: FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            initial_right_foot: FootPose {
                position: Vec3::new(0.0, -0.1, 0.0),
                yaw: 0.0,
            },
            foot: FootGeometry {
                length: 0.22,
                width: 0.12,
            },
            distribution: DistributionParams::default(),
            plan_limits: PlanLimits::default(),
            stance_position_tolerance: 0.02,
            stance_yaw_tolerance: 0.05,
            max_estimate_age: 0.05,
        }
    }
}

impl ControllerConfig {
    /// The configuration for a robot model: m̂ = the model's mass, Δz_vrp = its nominal CoM
    /// height above the soles, the soles' rectangle, and the initial stance where the soles
    /// stand at the nominal configuration, placed in the world with the sole midpoint at the
    /// origin on z = 0 and the feet facing +x (the root frame's yaw is taken as the world's).
    /// Everything else as in [`ControllerConfig::default`].
    pub fn for_robot(model: &RobotModel) -> ControllerConfig {
        let mid = model.sole_midpoint();
        let stance = |side: Side| {
            let sole = model.sole(side);
            let forward = sole.rotation * Vec3::x();
            FootPose {
                position: Vec3::new(sole.position.x - mid.x, sole.position.y - mid.y, 0.0),
                yaw: forward.y.atan2(forward.x),
            }
        };
        ControllerConfig {
            mass: model.mass(),
            vrp_height: model.nominal_com_height(),
            initial_left_foot: stance(Side::Left),
            initial_right_foot: stance(Side::Right),
            foot: FootGeometry {
                length: model.foot_length(),
                width: model.foot_width(),
            },
            ..ControllerConfig::default()
        }
    }
}

/// What the controller is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerState {
    /// No CoM estimate yet.
    WaitingForEstimate,
    /// Holding the DCM at rest over the stance.
    Standing,
    /// Executing a plan.
    Walking,
}

/// A CoM state estimate, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComEstimate {
    /// Time the estimate refers to \[s\], on the controller's clock.
    pub time: f64,
    /// Estimated CoM position x̂ \[m\].
    pub com_position: Vec3,
    /// Estimated CoM velocity x̂̇ \[m/s\].
    pub com_velocity: Vec3,
}

/// Something that happened to a plan, for the plan-status topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanEvent {
    /// The plan's first tick was executed.
    Started {
        /// Id the plan was submitted with.
        plan_id: u32,
    },
    /// The plan's trajectory ended; the controller is standing again.
    Finished {
        /// Id the plan was submitted with.
        plan_id: u32,
    },
}

/// Why a configuration or a plan was refused.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ControllerError {
    /// A controller parameter is out of range.
    #[error("controller parameter `{field}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Parameter name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The tracking law refused its parameters.
    #[error(transparent)]
    Tracking(#[from] TrackingError),
    /// The contact distributor refused its parameters.
    #[error(transparent)]
    Contact(#[from] ContactError),
    /// The plan is invalid.
    #[error("plan rejected: {0}")]
    Plan(#[from] PlanError),
    /// `start: seed` plans are offline-only.
    #[error("plan rejected: `start: seed` is for offline reproduction of the seed only; the node needs `start: rest`")]
    SeedStart,
    /// A stance foothold of the plan is not where that foot stands.
    #[error("plan rejected: footsteps[{index}] ({side}) is {distance:.3} m / {yaw_error:.3} rad from where the {side} foot stands")]
    StanceMismatch {
        /// Footstep index (0 or 1).
        index: usize,
        /// Which foot.
        side: &'static str,
        /// Position distance \[m\].
        distance: f64,
        /// Yaw difference \[rad\].
        yaw_error: f64,
    },
    /// The plan's first two footholds must be one left and one right.
    #[error(
        "plan rejected: footsteps[0] and footsteps[1] must be the two feet (one left, one right)"
    )]
    StanceSides,
    /// Another plan is being walked.
    #[error("plan rejected: plan {active} is being walked; send the next plan after it finishes")]
    Busy {
        /// Id of the plan being walked.
        active: u32,
    },
    /// No estimate yet: the robot state is unknown.
    #[error("plan rejected: no CoM estimate has arrived yet")]
    NoEstimate,
    /// The plan's Δz_vrp differs from the controller's.
    #[error("plan rejected: vrp_height = {plan} m differs from the controller's {controller} m")]
    VrpHeightMismatch {
        /// The plan's Δz_vrp \[m\].
        plan: f64,
        /// The controller's Δz_vrp \[m\].
        controller: f64,
    },
    /// A `heel_to_toe` plan's heel or toe VRP point lies off the sole: its offset from the
    /// sole centre exceeds half the sole length.
    #[error("plan rejected: {field} = {value} m puts the VRP off the sole (half length {half_length} m)")]
    FootOffsetOffSole {
        /// `heel_offset` or `toe_offset`.
        field: &'static str,
        /// The plan's offset \[m\].
        value: f64,
        /// Half the sole length L/2 \[m\].
        half_length: f64,
    },
    /// The submission time is NaN or infinite.
    #[error("plan rejected: submission time now = {value} s is not finite")]
    NonFiniteTime {
        /// The offending time \[s\].
        value: f64,
    },
}

/// Everything the controller commands at one tick. Points in the world frame \[m\].
#[derive(Clone, Copy, Debug)]
pub struct Setpoint {
    /// Controller time of the tick \[s\].
    pub time: f64,
    /// State during the tick.
    pub state: ControllerState,
    /// Id of the plan being walked, or of the last one walked; 0 before any.
    pub plan_id: u32,
    /// Desired state (CoM, DCM, planned VRP, phase, feet).
    pub desired: TrajectorySample,
    /// Tracking law output: measured DCM, DCM error, commanded VRP and eCMP, total and contact
    /// force (2.17a), (2.19).
    pub command: TrackingCommand,
    /// Total contact wrench setpoint about the estimated CoM: force F_c − m̂ **g** \[N\], torque
    /// zero (its line of action passes through the CoM and the commanded eCMP, (2.4)).
    pub contact_wrench: Wrench,
    /// The contact wrench distributed to the feet.
    pub distribution: Distribution,
    /// Age of the estimate used, now − estimate.time \[s\].
    pub estimate_age: f64,
    /// The estimate is older than [`ControllerConfig::max_estimate_age`].
    pub estimate_stale: bool,
}

const EVENT_CAPACITY: usize = 8;

/// A heel or toe offset within this distance \[m\] of the sole edge (L/2) counts as on the
/// edge (line contact kept); further inside, the foot is modelled `Flat` (1 mm).
pub const EDGE_CONTACT_TOLERANCE: f64 = 1e-3;

/// Offsets up to this much \[m\] beyond L/2 count as L/2 (rounding of L/2 itself).
const OFFSET_ROUNDING: f64 = 1e-12;

/// Plans of up to this many footsteps (or the plan limit, if lower) are planned into buffers
/// allocated by [`Controller::new`]; larger ones allocate once when submitted.
pub const RESERVED_FOOTSTEPS: usize = 1000;

/// The walking controller. See the module docs.
pub struct Controller {
    config: ControllerConfig,
    tracking: TrackingLaw,
    distributor: ContactDistributor,
    trajectory: Trajectory,
    state: ControllerState,
    /// Plan time origin on the controller clock \[s\].
    plan_start: f64,
    plan_id: u32,
    started_reported: bool,
    /// Desired state while standing (after a walk: its final rest, feet at their last
    /// footholds).
    standing: TrajectorySample,
    /// After a walk: the desired CoM while standing follows the walk's tail
    /// (`trajectory.sample(now − plan_start)`), which converges onto `standing`.
    standing_on_tail: bool,
    estimate: Option<ComEstimate>,
    setpoint: Setpoint,
    events: [Option<PlanEvent>; EVENT_CAPACITY],
    event_head: usize,
    event_len: usize,
    dropped_events: u64,
    distribution_errors: u64,
    stale_ticks: u64,
    /// The walked plan's heel (toe) point is inside the sole: `Heel` (`Toe`) contacts are
    /// modelled `Flat`.
    flat_heel: bool,
    flat_toe: bool,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("state", &self.state)
            .field("plan_id", &self.plan_id)
            .field("plan_start", &self.plan_start)
            .finish_non_exhaustive()
    }
}

impl Controller {
    /// Validates the configuration and allocates everything the ticks need.
    pub fn new(config: ControllerConfig) -> Result<Controller, ControllerError> {
        for (field, value) in [
            (
                "stance_position_tolerance",
                config.stance_position_tolerance,
            ),
            ("stance_yaw_tolerance", config.stance_yaw_tolerance),
            ("max_estimate_age", config.max_estimate_age),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControllerError::InvalidParameter {
                    field,
                    value,
                    reason: "must be finite and non-negative",
                });
            }
        }
        for (field, pose) in [
            ("initial_left_foot", &config.initial_left_foot),
            ("initial_right_foot", &config.initial_right_foot),
        ] {
            let bad = pose
                .position
                .iter()
                .copied()
                .chain([pose.yaw])
                .find(|v| !v.is_finite());
            if let Some(value) = bad {
                return Err(ControllerError::InvalidParameter {
                    field,
                    value,
                    reason: "pose must be finite",
                });
            }
        }
        let tracking = TrackingLaw::new(TrackingParams {
            mass: config.mass,
            vrp_height: config.vrp_height,
            k_xi: config.k_xi,
        })?;
        let distributor = ContactDistributor::new(config.distribution, config.foot, config.foot)?;
        let standing = standing_sample(
            &config.initial_left_foot,
            &config.initial_right_foot,
            config.vrp_height,
        );
        // A trajectory object to rebuild into later: its buffers are sized once here for the
        // largest accepted plan (up to RESERVED_FOOTSTEPS), so submitting a plan does not
        // allocate.
        let mut trajectory = Trajectory::new(&stance_plan(&standing, config.vrp_height))?;
        trajectory.reserve(config.plan_limits.max_footsteps.min(RESERVED_FOOTSTEPS));
        let zero_command = tracking.command(
            &standing.com_position,
            &Vec3::zeros(),
            &standing.dcm,
            &Vec3::zeros(),
        );
        let setpoint = Setpoint {
            time: 0.0,
            state: ControllerState::WaitingForEstimate,
            plan_id: 0,
            desired: standing,
            command: zero_command,
            contact_wrench: Wrench::zero(),
            distribution: Distribution::default(),
            estimate_age: 0.0,
            estimate_stale: false,
        };
        Ok(Controller {
            config,
            tracking,
            distributor,
            trajectory,
            state: ControllerState::WaitingForEstimate,
            plan_start: 0.0,
            plan_id: 0,
            started_reported: false,
            standing,
            standing_on_tail: false,
            estimate: None,
            setpoint,
            events: [None; EVENT_CAPACITY],
            event_head: 0,
            event_len: 0,
            dropped_events: 0,
            distribution_errors: 0,
            stale_ticks: 0,
            flat_heel: false,
            flat_toe: false,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Current state.
    pub fn state(&self) -> ControllerState {
        self.state
    }

    /// The tracking law in use.
    pub fn tracking(&self) -> &TrackingLaw {
        &self.tracking
    }

    /// The contact distributor (for its solver statistics).
    pub fn distributor(&self) -> &ContactDistributor {
        &self.distributor
    }

    /// The last setpoint computed by [`Controller::tick`].
    pub fn setpoint(&self) -> &Setpoint {
        &self.setpoint
    }

    /// Plan events dropped because nobody polled them (the queue holds 8).
    pub fn dropped_events(&self) -> u64 {
        self.dropped_events
    }

    /// Ticks whose contact request the distributor refused (nothing was sent to the feet).
    pub fn distribution_errors(&self) -> u64 {
        self.distribution_errors
    }

    /// Ticks that ran on a stale estimate (see [`ControllerConfig::max_estimate_age`]).
    pub fn stale_ticks(&self) -> u64 {
        self.stale_ticks
    }

    /// Offers a plan at controller time `now` \[s\]. On success the plan starts at once from the
    /// current desired state; on error nothing changes.
    pub fn submit_plan(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        now: f64,
    ) -> Result<(), ControllerError> {
        if !now.is_finite() {
            return Err(ControllerError::NonFiniteTime { value: now });
        }
        plan.validate(&self.config.plan_limits)?;
        match self.state {
            ControllerState::WaitingForEstimate => return Err(ControllerError::NoEstimate),
            ControllerState::Walking => {
                return Err(ControllerError::Busy {
                    active: self.plan_id,
                })
            }
            ControllerState::Standing => {}
        }
        if plan.start == StartMode::Seed {
            return Err(ControllerError::SeedStart);
        }
        let height_tolerance = 1e-9 * self.config.vrp_height.max(1.0);
        if (plan.vrp_height - self.config.vrp_height).abs() > height_tolerance {
            return Err(ControllerError::VrpHeightMismatch {
                plan: plan.vrp_height,
                controller: self.config.vrp_height,
            });
        }
        self.check_stance(plan)?;
        let (flat_heel, flat_toe) = self.heel_toe_contacts(plan)?;
        let start = StartState::from_sample(&self.standing_desired(now));
        self.trajectory.rebuild(plan, Some(&start))?;
        self.flat_heel = flat_heel;
        self.flat_toe = flat_toe;
        self.standing_on_tail = false;
        self.plan_start = now;
        self.plan_id = plan_id;
        self.started_reported = false;
        self.state = ControllerState::Walking;
        Ok(())
    }

    /// For a `heel_to_toe` plan: refuses heel / toe offsets beyond L/2 (VRP off the sole) and
    /// says whether the heel and the toe point are inside the sole (then modelled `Flat`).
    fn heel_toe_contacts(&self, plan: &Plan) -> Result<(bool, bool), ControllerError> {
        if plan.support != SupportMode::HeelToToe {
            return Ok((false, false));
        }
        let half_length = 0.5 * self.config.foot.length;
        let mut inside = [false; 2];
        for (flag, (field, value)) in inside.iter_mut().zip([
            ("heel_offset", plan.heel_offset),
            ("toe_offset", plan.toe_offset),
        ]) {
            if value > half_length + OFFSET_ROUNDING {
                return Err(ControllerError::FootOffsetOffSole {
                    field,
                    value,
                    half_length,
                });
            }
            *flag = value < half_length - EDGE_CONTACT_TOLERANCE;
        }
        Ok((inside[0], inside[1]))
    }

    /// The contact model of the walked plan applied to a planned phase: heel / toe points
    /// inside the sole are CoP targets on a flat foot.
    fn model_contacts(&self, phase: &mut SupportPhase) {
        for contact in [&mut phase.left, &mut phase.right] {
            let flat = match *contact {
                FootContact::Heel => self.flat_heel,
                FootContact::Toe => self.flat_toe,
                _ => false,
            };
            if flat {
                *contact = FootContact::Flat;
            }
        }
    }

    fn check_stance(&self, plan: &Plan) -> Result<(), ControllerError> {
        let [first, second, ..] = plan.footsteps.as_slice() else {
            return Err(ControllerError::StanceSides);
        };
        if first.side == second.side {
            return Err(ControllerError::StanceSides);
        }
        for (index, step) in [(0, first), (1, second)] {
            let stands = self.standing.foot(step.side);
            let distance = (step.position - stands.position).norm();
            let yaw_error = wrap_angle(step.yaw - stands.yaw).abs();
            if distance > self.config.stance_position_tolerance
                || yaw_error > self.config.stance_yaw_tolerance
            {
                return Err(ControllerError::StanceMismatch {
                    index,
                    side: step.side.as_str(),
                    distance,
                    yaw_error,
                });
            }
        }
        Ok(())
    }

    /// The desired state while standing at controller time `now` \[s\].
    fn standing_desired(&self, now: f64) -> TrajectorySample {
        if self.standing_on_tail {
            let mut s = self.trajectory.sample(now - self.plan_start);
            s.time = 0.0;
            s
        } else {
            self.standing
        }
    }

    /// Next plan event, oldest first.
    pub fn poll_event(&mut self) -> Option<PlanEvent> {
        if self.event_len == 0 {
            return None;
        }
        let event = self.events[self.event_head].take();
        self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
        self.event_len -= 1;
        event
    }

    fn push_event(&mut self, event: PlanEvent) {
        if self.event_len == EVENT_CAPACITY {
            // Drop the oldest.
            self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
            self.event_len -= 1;
            self.dropped_events += 1;
        }
        let slot = (self.event_head + self.event_len) % EVENT_CAPACITY;
        self.events[slot] = Some(event);
        self.event_len += 1;
    }

    /// One control tick at controller time `now` \[s\] with the latest estimate, if a new one
    /// arrived (otherwise the previous one is used). Allocation-free.
    pub fn tick(&mut self, now: f64, estimate: Option<&ComEstimate>) -> &Setpoint {
        if !now.is_finite() {
            return &self.setpoint;
        }
        if let Some(e) = estimate {
            let finite = e.time.is_finite()
                && e.com_position.iter().all(|v| v.is_finite())
                && e.com_velocity.iter().all(|v| v.is_finite());
            if finite {
                self.estimate = Some(*e);
            }
        }
        let Some(estimate) = self.estimate else {
            self.setpoint.time = now;
            self.setpoint.state = ControllerState::WaitingForEstimate;
            return &self.setpoint;
        };
        if self.state == ControllerState::WaitingForEstimate {
            self.state = ControllerState::Standing;
        }

        let mut desired = match self.state {
            ControllerState::Walking => {
                let t = now - self.plan_start;
                if !self.started_reported {
                    self.started_reported = true;
                    self.push_event(PlanEvent::Started {
                        plan_id: self.plan_id,
                    });
                }
                let sample = self.trajectory.sample(t);
                if t > self.trajectory.duration() {
                    // Back to standing at the plan's final rest, the desired CoM on its tail.
                    self.standing = self.trajectory.sample(f64::INFINITY);
                    self.standing.time = 0.0;
                    self.standing_on_tail = true;
                    self.state = ControllerState::Standing;
                    self.push_event(PlanEvent::Finished {
                        plan_id: self.plan_id,
                    });
                }
                sample
            }
            _ => self.standing_desired(now),
        };
        self.model_contacts(&mut desired.phase);

        let estimate_age = now - estimate.time;
        let estimate_stale = estimate_age > self.config.max_estimate_age;
        if estimate_stale {
            self.stale_ticks += 1;
        }
        let command = self.tracking.command(
            &estimate.com_position,
            &estimate.com_velocity,
            &desired.dcm,
            &desired.dcm_velocity,
        );
        let request = ContactRequest {
            contact_force: command.contact_force,
            com_position: estimate.com_position,
            ecmp: command.ecmp,
            phase: desired.phase,
            left_foot: desired.left_foot,
            right_foot: desired.right_foot,
        };
        // The request is built from finite, validated values; should the distributor still
        // refuse it (e.g. a CoM estimate below the soles), nothing is sent to the feet and
        // the refusal is counted.
        let distribution = match self.distributor.distribute(&request) {
            Ok(d) => d,
            Err(_) => {
                self.distribution_errors += 1;
                Distribution::default()
            }
        };
        self.setpoint = Setpoint {
            time: now,
            state: self.state,
            plan_id: self.plan_id,
            desired,
            command,
            contact_wrench: Wrench {
                force: command.contact_force,
                torque: Vec3::zeros(),
            },
            distribution,
            estimate_age,
            estimate_stale,
        };
        &self.setpoint
    }
}

/// Standing at rest over the midpoint of two soles: ξ = x = midpoint + (0, 0, Δz_vrp), both
/// feet flat.
fn standing_sample(left: &FootPose, right: &FootPose, vrp_height: f64) -> TrajectorySample {
    let mid = 0.5 * (left.position + right.position);
    let dcm = mid + Vec3::new(0.0, 0.0, vrp_height);
    TrajectorySample {
        time: 0.0,
        com_position: dcm,
        com_velocity: Vec3::zeros(),
        dcm,
        dcm_velocity: Vec3::zeros(),
        vrp: dcm,
        phase: SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Flat,
            transfer: None,
        },
        footstep_index: 0,
        left_foot: *left,
        right_foot: *right,
    }
}

/// A plan that only stands on the two feet of `standing` (two stance footholds, 1 s each);
/// the controller's trajectory object is first built from it so that later plans rebuild
/// into its buffers.
fn stance_plan(standing: &TrajectorySample, vrp_height: f64) -> Plan {
    let foot = |side: Side, pose: &FootPose| Footstep {
        side,
        position: pose.position,
        yaw: pose.yaw,
        duration: 1.0,
    };
    Plan {
        support: SupportMode::Double,
        start: StartMode::Rest,
        ending: EndingMode::BetweenFeet,
        vrp_height,
        double_support_duration: 0.2,
        double_support_ratio: 0.5,
        heel_to_toe_ratio: 0.5,
        heel_offset: 0.0,
        toe_offset: 0.0,
        initial_com: standing.com_position,
        footsteps: vec![
            foot(Side::Left, &standing.left_foot),
            foot(Side::Right, &standing.right_foot),
        ],
    }
}

/// Angle wrapped into (−π, π] \[rad\].
fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut w = a.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w -= two_pi;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotConfig;

    fn biped() -> RobotModel {
        let urdf = include_str!("../../config/robot/biped.urdf");
        let yaml = include_str!("../../config/robot/biped.yaml");
        let config: RobotConfig = crate::yaml::from_str(yaml).unwrap();
        RobotModel::from_urdf_str(urdf, &config).unwrap()
    }

    #[test]
    fn the_default_configuration_is_the_example_biped() {
        let model = biped();
        let from_robot = ControllerConfig::for_robot(&model);
        let default = ControllerConfig::default();
        assert!((from_robot.mass - default.mass).abs() < 1e-9);
        assert!((from_robot.vrp_height - default.vrp_height).abs() < 1e-3);
        assert_eq!(from_robot.foot, default.foot);
        // The biped's soles are 0.18 m apart, the default stance (that of walk.yaml) 0.20 m:
        // within the stance tolerance, so walk.yaml is accepted by both.
        for (a, b) in [
            (from_robot.initial_left_foot, default.initial_left_foot),
            (from_robot.initial_right_foot, default.initial_right_foot),
        ] {
            assert!((a.position - b.position).norm() <= default.stance_position_tolerance);
            assert!(a.yaw.abs() < 1e-12);
        }
        assert!(Controller::new(from_robot).is_ok());
    }

    #[test]
    fn an_old_estimate_is_flagged_stale_and_counted() {
        let mut c = Controller::new(ControllerConfig::default()).unwrap();
        let estimate = ComEstimate {
            time: 1.0,
            com_position: Vec3::new(0.0, 0.0, 0.8),
            com_velocity: Vec3::zeros(),
        };
        let sp = *c.tick(1.01, Some(&estimate));
        assert!(!sp.estimate_stale && (sp.estimate_age - 0.01).abs() < 1e-12);
        assert!(!c.tick(1.049, None).estimate_stale);
        let sp = *c.tick(1.0501, None);
        assert!(sp.estimate_stale && (sp.estimate_age - 0.0501).abs() < 1e-12);
        assert_eq!(c.stale_ticks(), 1);
        // A fresh estimate clears it.
        let fresh = ComEstimate {
            time: 1.06,
            ..estimate
        };
        assert!(!c.tick(1.061, Some(&fresh)).estimate_stale);
        assert_eq!(c.stale_ticks(), 1);
        let bad = ControllerConfig {
            max_estimate_age: f64::NAN,
            ..ControllerConfig::default()
        };
        assert!(matches!(
            Controller::new(bad),
            Err(ControllerError::InvalidParameter {
                field: "max_estimate_age",
                ..
            })
        ));
    }

    #[test]
    fn wrap_angle_maps_into_minus_pi_pi() {
        use std::f64::consts::PI;
        for (a, w) in [
            (0.0, 0.0),
            (3.0 * PI, PI),
            (-3.0 * PI, PI),
            (PI / 2.0 + 2.0 * PI, PI / 2.0),
        ] {
            assert!(
                (wrap_angle(a) - w).abs() < 1e-12,
                "{a} -> {}",
                wrap_angle(a)
            );
        }
    }
}
