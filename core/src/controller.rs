//! The walking controller: what the node does at every tick, as a pure state machine.
//!
//! States ([`ControllerState`]):
//! * `WaitingForEstimate` — no CoM estimate has arrived yet; nothing is commanded.
//! * `Standing` — the desired DCM is held at rest over the stance (at first the configured
//!   initial stance: midpoint of the two soles, Δz_vrp above them, CoM at rest there; after
//!   a walk, the end point E of that walk, with the desired CoM continuing on the walk's
//!   closed-form tail (2.9) as it converges onto E, so that it does not jump when the walk
//!   ends; docs/theory.md §5.1 D7).
//! * `Walking` — a plan is being executed: the desired state is sampled from its [`Walk`] (a
//!   [`Trajectory`] placed on the controller clock, with the [`Blend`] that continues the
//!   desired state it started or replaced from), so the desired DCM is continuous in position
//!   and velocity when a walk begins and whenever a later plan replaces its steps.
//!
//! At every tick ([`Controller::tick`]): a new estimate passes the input guard or is counted
//! and ignored ([`crate::guard`]); the fault mode gives the CoM state fed to the tracking law
//! (the estimate, or a fade to the desired state while it is stale); that state and the desired
//! (ξ_d, ξ̇_d) give the commanded VRP (2.17a), eCMP (2.6) and total force (2.19)
//! (docs/theory.md §2.3); the contact force F_c − m̂ **g** is distributed to the loaded feet
//! ([`ContactDistributor`], docs/theory.md §3.3); the output guard checks the result and
//! replaces it if it fails ([`GuardAction`]). The tick does not allocate.
//!
//! Plans are prepared off the control thread ([`PlanBuilder::prepare`]: validation and the
//! walk, for the [`PlanReference`] the controller reports) and handed over in O(1) by
//! [`Controller::accept`]; [`Controller::submit_plan`] does both on one thread.
//! Plans are accepted or rejected as a whole; a rejected plan changes nothing. Rejected: an
//! invalid plan ([`PlanError`]); `start: seed` (its initial DCM ξ_ini,1 is not the robot's
//! state, so the desired DCM would jump); a VRP height other than the controller's (the plan's
//! DCM dynamics (2.7) would use another ω than the tracking law (2.17a), which then commands an
//! eCMP away from the planned one); while standing, a plan listing its stance
//! ([`StanceForm::Included`]) whose stance footholds are not where the feet stand, or any plan
//! in the fault mode. A `stance: current` plan lists only the steps to take: standing, the
//! stance is prepended; walking, it *replaces* every step not yet begun, keeping the step in
//! progress, with the desired DCM and CoM continuous in position and velocity
//! (docs/theory.md §2.5, [`Walk`], [`Blend`]); it is refused when it cannot be joined at this
//! instant, and an empty one is a stop. The plan's `initial_com` is validated but not used:
//! the walk starts from the desired state. These rules are docs/theory.md §5.1 D18–D19.
//!
//! Heel-to-toe contacts: a `heel_to_toe` plan whose `heel_offset` or `toe_offset` exceeds
//! half the sole length L/2 is rejected ([`ControllerError::FootOffsetOffSole`]): its VRP
//! would leave the sole. The planner labels the DS windows' trailing foot `Toe` and the
//! leading one `Heel`, which the distributor models as line contacts on the sole edges
//! (±L/2). A heel (toe) point inside the sole (offset < L/2 − 1 mm,
//! [`EDGE_CONTACT_TOLERANCE`]) is then a CoP target on a flat foot, not an edge: the
//! controller replaces `Heel` (`Toe`) by `Flat` in the desired sample's phase itself, so the
//! published phase and the distribution agree. With offsets on the edges the line contacts
//! are kept (docs/theory.md §3.3, §5.1 D10).
//!
//! Plan events ([`PlanEvent`]) are returned with the setpoint of the tick they happened in
//! ([`Setpoint::events`], [`TickEvents`]): nothing is queued, so nothing can be lost or
//! reported late. A walk's start is reported by its first tick (with the `Replaced` of the
//! walk it replaced, if any, and its `Finished` if it is already over); until that tick no
//! other plan can take its place ([`ControllerError::NotYetStarted`]), which bounds the events
//! of one tick by [`TickEvents::CAPACITY`].
//!
//! Time: a non-finite `now` is refused by [`Controller::submit_plan`] and ignored by
//! [`Controller::tick`] (which then returns the previous setpoint unchanged, but with no
//! events: they were reported by the tick that produced them).

mod replan;

pub use replan::{Blend, Walk, REPLAN_SUPPORT_MARGIN};

use super::check::{finite, finite_vec, non_negative, InvalidValue};
use super::contact::{
    ContactDistributor, ContactError, ContactRequest, Distribution, DistributionParams,
    FootGeometry, SupportPolygon,
};
use super::guard::{
    EstimateContext, EstimateLimits, EstimateRejection, EstimateRejections, FadeRates,
    FeedbackBlend, FeedbackMode, OutputCheck, OutputLimits, OutputViolation,
};
use super::plan::{
    EndingMode, Footstep, Plan, PlanError, PlanLimits, StanceForm, StartMode, SupportMode,
};
use super::planner::{StartState, Trajectory};
use super::robot::RobotModel;
use super::tracking::{TrackingCommand, TrackingError, TrackingLaw, TrackingParams};
use super::types::{
    heading_difference, Feet, FootContact, FootPose, Side, SupportPhase, TrajectorySample, Vec3,
    Wrench,
};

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
    /// How far a plan's stance footholds (`footsteps[0]`, `footsteps[1]`) may be from where the
    /// feet stand, in position \[m\].
    pub stance_position_tolerance: f64,
    /// The same for yaw \[rad\].
    pub stance_yaw_tolerance: f64,
    /// An estimate older than this \[s\] at a tick is stale: the setpoint says so
    /// ([`Setpoint::estimate_stale`]), the stale ticks are counted, and the fault mode fades
    /// the DCM feedback out until fresh estimates return ([`FeedbackBlend`]).
    pub max_estimate_age: f64,
    /// Bounds an inbound estimate must meet to be used ([`EstimateLimits`]).
    pub estimate_limits: EstimateLimits,
    /// Bounds every setpoint must meet before it is published ([`OutputLimits`]).
    pub output_limits: OutputLimits,
    /// Rates at which the fault mode fades the DCM feedback out and back in ([`FadeRates`]).
    pub fade: FadeRates,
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
            estimate_limits: EstimateLimits::default(),
            output_limits: OutputLimits::default(),
            fade: FadeRates::default(),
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

/// What the controller is doing ([`Controller::state`]; published on ROS messages as a `u8`).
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

/// A simulated plant's measurement as an estimate (plant clock = controller clock).
impl From<crate::plant::ComMeasurement> for ComEstimate {
    fn from(m: crate::plant::ComMeasurement) -> ComEstimate {
        ComEstimate {
            time: m.time,
            com_position: m.com_position,
            com_velocity: m.com_velocity,
        }
    }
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
    /// The plan was replaced during its walk by a later one (which reports `Started` with the
    /// same tick).
    Replaced {
        /// Id the replaced plan was submitted with.
        plan_id: u32,
    },
    /// An accepted replacement could not be switched in: the walk it was to join ended first
    /// (reported with that walk's `Finished`).
    Dropped {
        /// Id the dropped plan was submitted with.
        plan_id: u32,
    },
}

/// Why a configuration or a plan was refused.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ControllerError {
    /// A field of [`ControllerConfig`] is out of range or not finite.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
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
    /// A plan listing the stance arrived during a walk: while walking, a plan lists only the
    /// steps to take (`stance: current`).
    #[error("plan rejected: plan {active} is being walked; a plan sent during a walk lists only the steps to take (stance: current / STANCE_CURRENT), which replace every step not yet begun")]
    StanceWhileWalking {
        /// Id of the plan being walked.
        active: u32,
    },
    /// A replacement's timing or VRP parameter differs from the walk's.
    #[error("plan rejected: {field} = {plan} differs from the walked plan's {walked}; a replacement keeps the walk's support mode and timing")]
    ReplanParameter {
        /// The parameter.
        field: &'static str,
        /// The walked plan's value.
        walked: f64,
        /// The replacement's value.
        plan: f64,
    },
    /// The walk is in its final transfer or rest, or ends before the plan could join it.
    #[error("plan rejected: the walk is coming to rest (its last foothold is down); send the plan after it finishes")]
    WalkEnding,
    /// The support phase the plan would have at the switch is not the one being walked.
    #[error("plan rejected: it cannot be joined at this instant (its support phase now would differ from the one being walked)")]
    JoinPhase,
    /// No join keeps the VRP in the support polygon.
    #[error("plan rejected: it cannot be joined at this instant: joining it would put the VRP {excess:.4} m closer to the support edge than allowed (the step in progress is too near its end, or the new first step too far)")]
    JoinInfeasible {
        /// Largest shortfall of the blended VRP from the required margin \[m\].
        excess: f64,
    },
    /// A stop (no steps) while standing.
    #[error("plan rejected: it lists no steps and the robot is standing: nothing to stop")]
    NothingToStop,
    /// A replacement is waiting for its switch time.
    #[error("plan rejected: a replacement is being switched in; send again")]
    ReplacementPending,
    /// The plan accepted last has not had its first tick yet (its start is not reported):
    /// only one plan can be taken between two ticks.
    #[error("plan rejected: the plan accepted last has not had its first tick yet; send again after the next tick")]
    NotYetStarted,
    /// A replacement reached the control loop after its switch time.
    #[error(
        "plan rejected: it reached the control loop {late:.4} s after its switch time; send again"
    )]
    ReplanLate {
        /// How late \[s\].
        late: f64,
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
    /// The estimate is stale (fault mode): no walk starts without a trusted CoM state.
    #[error("plan rejected: the CoM estimate is stale (DCM feedback faded out); send the plan when estimates are back")]
    EstimateFault,
    /// The plan was prepared for a stance the robot no longer stands in, or a walk that has
    /// ended or been replaced (between preparation and hand-over).
    #[error(
        "plan rejected: it was planned from a stance or walk the robot has left; send it again"
    )]
    StanceChanged,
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
    /// How the tick used the estimate (closed loop, fault mode, fading back in).
    pub feedback: FeedbackMode,
    /// What the output guard did to this setpoint.
    pub guard: GuardAction,
    /// What happened to plans at this tick, in order (at most [`TickEvents::CAPACITY`]).
    pub events: TickEvents,
}

/// The plan events of one tick, in the order they happened; fixed capacity, no allocation
/// (a [`Setpoint`] is `Copy`).
///
/// Why [`TickEvents::CAPACITY`] = 3 is enough. A tick reports what happened since the
/// previous tick: in [`Controller::accept`] or [`Controller::submit_plan`] calls in between
/// (which report nothing themselves: the next tick reports what they changed) and in the tick
/// itself. A walk's start is reported by its first tick, and until then no plan is taken
/// ([`ControllerError::NotYetStarted`]). Hence:
/// * `Started`: at most one. A walk becomes current only by `accept` while standing or by
///   switching in a replacement (in the tick, or in `submit_plan`), and after either no other
///   plan is taken before the first tick of that walk, which reports it.
/// * `Replaced`: at most one, and only just before a `Started`: the walk switched in reports
///   the walk it replaced with its own start, on its first tick.
/// * `Finished`: at most one: the tick that reports it turns to standing.
/// * `Dropped`: at most one, and only just after a `Finished`: a replacement waits only while
///   walking, and the tick that ends the walk drops it. Never with a `Started`: a replacement
///   is taken only during a walk already started, so none waits at a walk's first tick.
///
/// So a tick reports part of `Replaced, Started, Finished` or of `Finished, Dropped`, in that
/// order: at most 3. All three happen together when a replacement is already over by the tick
/// that switches it in (`one_tick_reports_replaced_started_and_finished_together` in
/// `core/tests/controller.rs`).
#[derive(Clone, Copy, Default, PartialEq, Eq)]
pub struct TickEvents {
    /// The events, first in the first slots; `None` after the last.
    events: [Option<PlanEvent>; TickEvents::CAPACITY],
}

impl TickEvents {
    /// The most events a single tick can report (see the type's docs).
    pub const CAPACITY: usize = 3;

    /// No events.
    pub const NONE: TickEvents = TickEvents {
        events: [None; TickEvents::CAPACITY],
    };

    /// The events in the order they happened.
    pub fn iter(&self) -> impl Iterator<Item = PlanEvent> + '_ {
        self.events.iter().map_while(|e| *e)
    }

    /// How many events there are.
    pub fn len(&self) -> usize {
        self.iter().count()
    }

    /// No event happened.
    pub fn is_empty(&self) -> bool {
        self.events[0].is_none()
    }

    /// Appends `event`. By the capacity argument of the type's docs there is always room;
    /// were there none, the event would be lost (and a debug build panics), never the tick.
    fn push(&mut self, event: PlanEvent) {
        let slot = self.events.iter_mut().find(|e| e.is_none());
        debug_assert!(
            slot.is_some(),
            "more than {} events in a tick",
            TickEvents::CAPACITY
        );
        if let Some(slot) = slot {
            *slot = Some(event);
        }
    }
}

impl std::fmt::Debug for TickEvents {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// What the output guard did to a tick's setpoint ([`OutputLimits::check`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GuardAction {
    /// The computed setpoint passed.
    #[default]
    Passed,
    /// It failed; the commanded eCMP was moved to the nearest point of the support polygon
    /// (force and distribution recomputed, (2.19), (2.8)) and that passed.
    Clamped,
    /// That failed too; the feed-forward setpoint of the plan (the tracking law fed the
    /// desired CoM state: commanded VRP = planned VRP) passed.
    FeedForward,
    /// Everything failed; the last setpoint that passed is repeated.
    Held,
}

/// The support polygon of no contact (a phase with no loaded foot).
const EMPTY_POLYGON: SupportPolygon = SupportPolygon::EMPTY;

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
    /// The walk being walked, or the last one (its tail while standing).
    walk: Walk,
    /// A replacement waiting for its switch time (`pending`), or a spare.
    next: Walk,
    /// Controller time \[s\] at which `next` replaces `walk`.
    pending: Option<f64>,
    /// What the controller is doing, with that state's data.
    mode: Mode,
    estimate: Option<ComEstimate>,
    setpoint: Setpoint,
    distribution_errors: u64,
    stale_ticks: u64,
    /// Plans the controller prepares itself ([`Controller::submit_plan`]).
    builder: PlanBuilder,
    blend: FeedbackBlend,
    rejections: EstimateRejections,
    last_rejection: Option<EstimateRejection>,
    last_violation: Option<OutputViolation>,
    guard_interventions: u64,
    guard_holds: u64,
    /// The last setpoint that passed the output guard.
    last_safe: Option<Setpoint>,
    last_tick: Option<f64>,
}

/// What the controller is doing, with the data of that state ([`ControllerState`] is its
/// public, data-free face). (Its size does not matter: there is one, inside the
/// [`Controller`]; boxing the rest would allocate when a walk ends, in the tick.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
enum Mode {
    /// No estimate yet: the desired state is the initial rest ([`Controller::initial_rest`]).
    WaitingForEstimate,
    /// Standing.
    Standing {
        /// The rest: desired DCM at rest, feet where they stand (the initial stance, or after
        /// a walk its end point E with the feet on its last footholds).
        rest: TrajectorySample,
        /// After a walk: the desired CoM follows the walk's tail (`walk.sample(now)`, (2.9)),
        /// which converges onto `rest`, instead of `rest` itself.
        on_tail: bool,
    },
    /// Walking `Controller::walk` (whose `plan_id` says which plan).
    Walking {
        /// Controller time \[s\] the walk began: when it was accepted standing (a
        /// replacement keeps it, so the desired sample's time runs on).
        since: f64,
        /// The walk's start, if its first tick has not run yet: that tick reports it.
        unreported: Option<Start>,
    },
}

/// How a walk that has not had its first tick began: what that tick reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// From standing: `Started`.
    FromStanding,
    /// By replacing the walk of plan `replaced`: `Replaced { replaced }`, then `Started`.
    Replacing {
        /// Id of the replaced plan.
        replaced: u32,
    },
}

/// Which of a plan's edge contacts are modelled `Flat`: a heel (toe) VRP point inside the sole
/// is a CoP target on a flat foot, not a line contact on the sole's edge.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct EdgeContacts {
    /// `Heel` contacts are modelled `Flat` (the heel point is inside the sole).
    flat_heel: bool,
    /// `Toe` contacts are modelled `Flat` (the toe point is inside the sole).
    flat_toe: bool,
}

impl EdgeContacts {
    /// The contact model applied to a planned phase: heel / toe points inside the sole are
    /// CoP targets on a flat foot.
    fn model(self, phase: &mut SupportPhase) {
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
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("mode", &self.mode)
            .field("plan_id", &self.walk.plan_id)
            .field("walk_origin", &self.walk.origin)
            .field("pending", &self.pending)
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
            non_negative(field, value)?;
        }
        config.estimate_limits.validate()?;
        config.output_limits.validate()?;
        config.fade.validate()?;
        for (field, pose) in [
            ("initial_left_foot", &config.initial_left_foot),
            ("initial_right_foot", &config.initial_right_foot),
        ] {
            finite_vec(field, &pose.position)?;
            finite(field, pose.yaw)?;
        }
        let tracking = TrackingLaw::new(TrackingParams {
            mass: config.mass,
            vrp_height: config.vrp_height,
            k_xi: config.k_xi,
        })?;
        let distributor = ContactDistributor::new(config.distribution, config.foot, config.foot)?;
        let standing = initial_rest(&config);
        let builder = PlanBuilder::new(&config)?;
        let walk = builder.new_walk()?;
        let next = builder.new_walk()?;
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
            feedback: FeedbackMode::Closed,
            guard: GuardAction::Passed,
            events: TickEvents::NONE,
        };
        Ok(Controller {
            config,
            tracking,
            distributor,
            walk,
            next,
            pending: None,
            mode: Mode::WaitingForEstimate,
            estimate: None,
            setpoint,
            distribution_errors: 0,
            stale_ticks: 0,
            builder,
            blend: FeedbackBlend::default(),
            rejections: EstimateRejections::default(),
            last_rejection: None,
            last_violation: None,
            guard_interventions: 0,
            guard_holds: 0,
            last_safe: None,
            last_tick: None,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Current state.
    pub fn state(&self) -> ControllerState {
        match self.mode {
            Mode::WaitingForEstimate => ControllerState::WaitingForEstimate,
            Mode::Standing { .. } => ControllerState::Standing,
            Mode::Walking { .. } => ControllerState::Walking,
        }
    }

    /// While walking, the controller time \[s\] the walk began (when its plan was accepted
    /// standing; replacements keep it, [`TrajectorySample::time`] of the desired state counts
    /// from it); `None` otherwise. The plan is [`Walk::plan_id`] of [`Controller::walk`].
    pub fn walking_since(&self) -> Option<f64> {
        match self.mode {
            Mode::Walking { since, .. } => Some(since),
            _ => None,
        }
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

    /// Ticks whose contact request the distributor refused (nothing was sent to the feet).
    pub fn distribution_errors(&self) -> u64 {
        self.distribution_errors
    }

    /// Ticks that ran on a stale estimate (see [`ControllerConfig::max_estimate_age`]).
    pub fn stale_ticks(&self) -> u64 {
        self.stale_ticks
    }

    /// Estimates rejected by the input guard, by reason.
    pub fn estimate_rejections(&self) -> &EstimateRejections {
        &self.rejections
    }

    /// The most recent estimate rejection.
    pub fn last_rejection(&self) -> Option<&EstimateRejection> {
        self.last_rejection.as_ref()
    }

    /// Setpoints the output guard replaced (clamped, feed-forward or held).
    pub fn guard_interventions(&self) -> u64 {
        self.guard_interventions
    }

    /// Of those, setpoints for which the last safe one was repeated.
    pub fn guard_holds(&self) -> u64 {
        self.guard_holds
    }

    /// The most recent output-guard violation.
    pub fn last_violation(&self) -> Option<&OutputViolation> {
        self.last_violation.as_ref()
    }

    /// The fault-mode state machine (mode, faults entered, recoveries).
    pub fn feedback(&self) -> &FeedbackBlend {
        &self.blend
    }

    /// The gains and limits in force that may change while the controller runs.
    pub fn tuning(&self) -> Tuning {
        Tuning {
            mass: self.tracking.mass(),
            k_xi: self.tracking.k_xi(),
            max_estimate_age: self.config.max_estimate_age,
        }
    }

    /// Changes m̂, k_ξ and the maximum estimate age from the next tick on. Validated as
    /// [`Controller::new`] validates them ([`Tuning::validate`]); on error nothing changes.
    /// Allocation-free, O(1): callable on the control thread between ticks.
    pub fn retune(&mut self, tuning: &Tuning) -> Result<(), ControllerError> {
        let tracking = tuning.validate(self.config.vrp_height)?;
        self.tracking = tracking;
        self.config.mass = tuning.mass;
        self.config.k_xi = tuning.k_xi;
        self.config.max_estimate_age = tuning.max_estimate_age;
        Ok(())
    }

    /// Offers a plan at controller time `now` \[s\]: [`PlanBuilder::prepare`] then
    /// [`Controller::accept`] on this thread. On success the plan starts at once: from the
    /// current desired state while standing; while walking it replaces every step not yet
    /// begun from `now` on (docs/theory.md §2.5). On error nothing changes.
    pub fn submit_plan(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        now: f64,
    ) -> Result<(), ControllerError> {
        if !now.is_finite() {
            return Err(ControllerError::NonFiniteTime { value: now });
        }
        let reference = self.plan_reference()?;
        let walk = match reference {
            PlanReference::Walking { .. } => Some(&self.walk),
            PlanReference::Standing { .. } => None,
        };
        let mut prepared = self
            .builder
            .prepare_from(plan, plan_id, &reference, walk, now)?;
        let accepted = self.accept(&mut prepared, now);
        if accepted.is_ok() && self.pending.is_some() {
            // Switch now rather than at the next tick, so that `walk()` is the new one (the
            // next tick reports it).
            self.switch(now);
        }
        self.builder.recycle(prepared);
        accepted
    }

    /// What a plan is planned from now: the stance and rest DCM while standing, or the walk
    /// being walked (a replacement joins it); or why no plan can be taken now (no estimate
    /// yet, a replacement being switched in, a walk not yet started by a tick, or standing in
    /// the fault mode). It changes only when the walk, the state, the feedback mode or
    /// whether the walk has started does.
    pub fn plan_reference(&self) -> Result<PlanReference, ControllerError> {
        match self.mode {
            Mode::WaitingForEstimate => Err(ControllerError::NoEstimate),
            Mode::Walking { .. } if self.pending.is_some() => {
                Err(ControllerError::ReplacementPending)
            }
            Mode::Walking {
                unreported: Some(_),
                ..
            } => Err(ControllerError::NotYetStarted),
            Mode::Walking { .. } => Ok(PlanReference::Walking {
                ticket: self.walk.ticket,
                plan_id: self.walk.plan_id,
                origin: self.walk.origin,
                blend: self.walk.blend,
            }),
            Mode::Standing { .. } if self.blend.mode() != FeedbackMode::Closed => {
                Err(ControllerError::EstimateFault)
            }
            Mode::Standing { rest, .. } => Ok(PlanReference::Standing { rest }),
        }
    }

    /// The walk being walked (or the last one walked).
    pub fn walk(&self) -> &Walk {
        &self.walk
    }

    /// Hands a prepared plan to the controller at controller time `now` \[s\] in O(1),
    /// without allocating or freeing: its walk is swapped with one of the controller's, so on
    /// success `prepared` holds a spare (recycle it off the control thread,
    /// [`PlanBuilder::recycle`]).
    ///
    /// A plan prepared while standing starts at once; a replacement is switched in by the
    /// first tick at or after its switch time. Refused (nothing changes) while waiting for an
    /// estimate; when the plan was prepared for another stance or walk than the current one
    /// ([`ControllerError::StanceChanged`]); standing in the fault mode; while another
    /// replacement waits; before the tick that starts the plan accepted last
    /// ([`ControllerError::NotYetStarted`]); or after a replacement's switch time. It reports
    /// no event: the tick that starts the walk does.
    pub fn accept(&mut self, prepared: &mut PreparedPlan, now: f64) -> Result<(), ControllerError> {
        if !now.is_finite() {
            return Err(ControllerError::NonFiniteTime { value: now });
        }
        let reference = self.plan_reference()?;
        match (&prepared.base, reference) {
            (Prepared::Standing { rest }, PlanReference::Standing { rest: current })
                if same_stance(rest, &current) =>
            {
                // The trajectory starts at rest at the standing DCM; the desired CoM may still
                // be on the previous walk's tail, converging onto it: carry the difference,
                // which decays by (2.9).
                let now_desired = self.standing_desired(now);
                let walk = &mut prepared.walk;
                walk.origin = now;
                walk.blend = Blend::com_only(0.0, now_desired.com_position - rest.com_position);
                std::mem::swap(&mut self.walk, walk);
                self.mode = Mode::Walking {
                    since: now,
                    unreported: Some(Start::FromStanding),
                };
                Ok(())
            }
            (
                Prepared::Walking { ticket, switch },
                PlanReference::Walking {
                    ticket: current, ..
                },
            ) if *ticket == current => {
                if now > *switch {
                    return Err(ControllerError::ReplanLate {
                        late: now - *switch,
                    });
                }
                std::mem::swap(&mut self.next, &mut prepared.walk);
                self.pending = Some(*switch);
                Ok(())
            }
            _ => Err(ControllerError::StanceChanged),
        }
    }

    /// Switches the waiting replacement in at `now` \[s\] if its time has come; its first tick
    /// reports that (`Replaced`, `Started`). A replacement waits only while walking: the tick
    /// that ends the walk drops it ([`Controller::walking_desired`]).
    fn switch(&mut self, now: f64) {
        let Some(at) = self.pending else {
            return;
        };
        if let Mode::Walking { since, .. } = self.mode {
            if now >= at {
                self.pending = None;
                std::mem::swap(&mut self.walk, &mut self.next);
                self.mode = Mode::Walking {
                    since,
                    unreported: Some(Start::Replacing {
                        replaced: self.next.plan_id,
                    }),
                };
            }
        }
    }

    /// The rest before any plan: on the configured initial stance.
    fn initial_rest(&self) -> TrajectorySample {
        initial_rest(&self.config)
    }

    /// The desired state while waiting for an estimate or standing at controller time `now`
    /// \[s\].
    fn standing_desired(&self, now: f64) -> TrajectorySample {
        match self.mode {
            Mode::Standing { on_tail: true, .. } => {
                let mut s = self.walk.sample(now);
                s.time = 0.0;
                s
            }
            Mode::Standing { rest, .. } => rest,
            _ => self.initial_rest(),
        }
    }

    /// One control tick at controller time `now` \[s\] with the latest estimate, if a new one
    /// arrived (otherwise the previous one is used). Allocation-free. The setpoint carries
    /// the plan events of the tick ([`Setpoint::events`]).
    ///
    /// 1. The desired state (walking: the walk at `now`, a waiting replacement switched in
    ///    first if its time has come; standing: the
    ///    rest, or the previous walk's tail).
    /// 2. A new estimate is checked ([`EstimateLimits::check`]) against the desired CoM and
    ///    the support polygon of the desired phase; a rejected one is counted and not used.
    /// 3. The fault mode ([`FeedbackBlend`]) gives the CoM state fed to the tracking law: the
    ///    estimate while it is fresh (age ≤ `max_estimate_age`), fading to the desired state
    ///    while it is stale and back once fresh ones return.
    /// 4. The tracking law (2.16)–(2.19) and the contact distribution.
    /// 5. The output guard ([`OutputLimits::check`]); a failing setpoint is replaced
    ///    ([`GuardAction`]).
    pub fn tick(&mut self, now: f64, estimate: Option<&ComEstimate>) -> &Setpoint {
        if !now.is_finite() {
            self.setpoint.events = TickEvents::NONE;
            return &self.setpoint;
        }
        self.switch(now);
        let mut events = TickEvents::NONE;
        let mut desired = match self.mode {
            Mode::Walking { since, unreported } => {
                self.walking_desired(now, since, unreported, &mut events)
            }
            _ => self.standing_desired(now),
        };
        self.walk.edges.model(&mut desired.phase);
        let ground = desired.vrp.z - self.config.vrp_height;
        let support = SupportPolygon::of_contacts(
            &desired.phase,
            &desired.feet(),
            &Feet::splat(self.config.foot),
            &desired.com_position,
            ground,
        )
        .unwrap_or(EMPTY_POLYGON);

        if let Some(e) = estimate {
            let at = EstimateContext {
                now,
                last_used: self.estimate.map(|e| e.time),
                desired_com: &desired.com_position,
                support: &support,
            };
            match self
                .config
                .estimate_limits
                .check(e.time, &e.com_position, &e.com_velocity, &at)
            {
                Ok(()) => self.estimate = Some(*e),
                Err(rejection) => {
                    self.rejections.record(&rejection);
                    self.last_rejection = Some(rejection);
                }
            }
        }
        let Some(estimate) = self.estimate else {
            self.setpoint.time = now;
            self.setpoint.state = ControllerState::WaitingForEstimate;
            // Nothing can happen to a plan before the first estimate (none is taken).
            self.setpoint.events = events;
            return &self.setpoint;
        };
        if let Mode::WaitingForEstimate = self.mode {
            self.mode = Mode::Standing {
                rest: self.initial_rest(),
                on_tail: false,
            };
        }

        let estimate_age = now - estimate.time;
        let estimate_stale = estimate_age > self.config.max_estimate_age;
        if estimate_stale {
            self.stale_ticks += 1;
        }
        let dt = self.last_tick.map_or(0.0, |t| now - t);
        self.last_tick = Some(now);
        let (com_position, com_velocity) = self.blend.step(
            (&estimate.com_position, &estimate.com_velocity),
            !estimate_stale,
            (&desired.com_position, &desired.com_velocity),
            dt,
            &self.config.fade,
        );
        let command = self.tracking.command(
            &com_position,
            &com_velocity,
            &desired.dcm,
            &desired.dcm_velocity,
        );
        let mut setpoint = Setpoint {
            time: now,
            state: self.state(),
            plan_id: self.walk.plan_id,
            desired,
            command,
            contact_wrench: Wrench::zero(),
            distribution: Distribution::default(),
            estimate_age,
            estimate_stale,
            feedback: self.blend.mode(),
            guard: GuardAction::Passed,
            events,
        };
        self.complete(&mut setpoint, &com_position);
        if let Err(violation) = self.check_output(&setpoint, &support) {
            self.last_violation = Some(violation);
            self.guard_interventions += 1;
            self.replace_unsafe(&mut setpoint, &com_position, &support);
        }
        if setpoint.guard == GuardAction::Held {
            self.guard_holds += 1;
        } else {
            self.last_safe = Some(setpoint);
        }
        self.setpoint = setpoint;
        &self.setpoint
    }

    /// The desired state while walking at `now` \[s\] (`time`: since the walk began, at
    /// `since`). On the walk's first tick (`unreported`) reports its start (after the
    /// `Replaced` of the walk it replaced); past the end, turns to standing at the plan's
    /// final rest (the desired CoM on its tail), reports `Finished` and drops a replacement
    /// still waiting to join the walk (`Dropped`).
    fn walking_desired(
        &mut self,
        now: f64,
        since: f64,
        unreported: Option<Start>,
        events: &mut TickEvents,
    ) -> TrajectorySample {
        let plan_id = self.walk.plan_id;
        if let Some(start) = unreported {
            if let Start::Replacing { replaced } = start {
                events.push(PlanEvent::Replaced { plan_id: replaced });
            }
            events.push(PlanEvent::Started { plan_id });
            self.mode = Mode::Walking {
                since,
                unreported: None,
            };
        }
        let mut sample = self.walk.sample(now);
        sample.time = now - since;
        if now > self.walk.end_time() {
            let mut rest = self.walk.trajectory.sample(f64::INFINITY);
            rest.time = 0.0;
            rest.footstep_index += self.walk.base;
            self.mode = Mode::Standing {
                rest,
                on_tail: true,
            };
            events.push(PlanEvent::Finished { plan_id });
            if self.pending.take().is_some() {
                events.push(PlanEvent::Dropped {
                    plan_id: self.next.plan_id,
                });
            }
        }
        sample
    }

    /// Fills the contact wrench and its distribution from the setpoint's command, for the
    /// CoM at `com_position` \[m\] (the one fed to the tracking law).
    fn complete(&mut self, setpoint: &mut Setpoint, com_position: &Vec3) {
        let d = &setpoint.desired;
        let request = ContactRequest {
            contact_force: setpoint.command.contact_force,
            com_position: *com_position,
            ecmp: setpoint.command.ecmp,
            phase: d.phase,
            feet: d.feet(),
        };
        // Should the distributor refuse the request (non-finite values), nothing is sent to
        // the feet, the refusal is counted, and the output guard then rejects the setpoint.
        setpoint.distribution = match self.distributor.distribute(&request) {
            Ok(d) => d,
            Err(_) => {
                self.distribution_errors += 1;
                Distribution::default()
            }
        };
        setpoint.contact_wrench = Wrench {
            force: setpoint.command.contact_force,
            torque: Vec3::zeros(),
        };
    }

    fn check_output(
        &self,
        setpoint: &Setpoint,
        support: &SupportPolygon,
    ) -> Result<(), OutputViolation> {
        let d = &setpoint.desired;
        let c = &setpoint.command;
        self.config.output_limits.check(
            &OutputCheck {
                desired: [
                    &d.com_position,
                    &d.com_velocity,
                    &d.dcm,
                    &d.dcm_velocity,
                    &d.vrp,
                ],
                vrp: &c.vrp,
                ecmp: &c.ecmp,
                contact_force: &setpoint.contact_wrench.force,
                distribution: &setpoint.distribution,
                phase: &d.phase,
                feet: Feet::new(&d.left_foot, &d.right_foot),
                support,
            },
            &self.distributor,
        )
    }

    /// Replaces a setpoint that failed the output guard, trying in turn: the commanded eCMP
    /// moved to the nearest point of the support polygon; the feed-forward setpoint of the
    /// plan; the last setpoint that passed.
    fn replace_unsafe(
        &mut self,
        setpoint: &mut Setpoint,
        com_position: &Vec3,
        support: &SupportPolygon,
    ) {
        if let Some(ecmp) = support.closest_point(&setpoint.command.ecmp) {
            let vrp = ecmp + Vec3::new(0.0, 0.0, self.config.vrp_height);
            setpoint.command = self
                .tracking
                .with_vrp(&setpoint.command, com_position, &vrp);
            self.complete(setpoint, com_position);
            setpoint.guard = GuardAction::Clamped;
            if self.check_output(setpoint, support).is_ok() {
                return;
            }
        }
        let d = setpoint.desired;
        setpoint.command =
            self.tracking
                .command(&d.com_position, &d.com_velocity, &d.dcm, &d.dcm_velocity);
        self.complete(setpoint, &d.com_position);
        setpoint.guard = GuardAction::FeedForward;
        if self.check_output(setpoint, support).is_ok() {
            return;
        }
        let fresh = (
            setpoint.time,
            setpoint.state,
            setpoint.estimate_age,
            setpoint.estimate_stale,
            setpoint.events,
        );
        *setpoint = self.last_safe.unwrap_or(self.setpoint);
        (
            setpoint.time,
            setpoint.state,
            setpoint.estimate_age,
            setpoint.estimate_stale,
            setpoint.events,
        ) = fresh;
        setpoint.guard = GuardAction::Held;
    }
}

/// The gains and limits of a running controller that may change between two ticks
/// ([`Controller::retune`]); everything else of [`ControllerConfig`] is fixed at
/// [`Controller::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Mass estimate m̂ of the tracking law \[kg\] (finite, > 0).
    pub mass: f64,
    /// DCM feedback gain k_ξ of (2.16) \[1/s\] (finite, > 0).
    pub k_xi: f64,
    /// [`ControllerConfig::max_estimate_age`] \[s\] (finite, ≥ 0).
    pub max_estimate_age: f64,
}

impl Tuning {
    /// The tuning of a configuration.
    pub fn of(config: &ControllerConfig) -> Tuning {
        Tuning {
            mass: config.mass,
            k_xi: config.k_xi,
            max_estimate_age: config.max_estimate_age,
        }
    }

    /// Checks the values as [`Controller::new`] does, for a controller with VRP height
    /// `vrp_height` \[m\], and returns the tracking law they give.
    pub fn validate(&self, vrp_height: f64) -> Result<TrackingLaw, ControllerError> {
        non_negative("max_estimate_age", self.max_estimate_age)?;
        Ok(TrackingLaw::new(TrackingParams {
            mass: self.mass,
            vrp_height,
            k_xi: self.k_xi,
        })?)
    }
}

/// What a plan is planned from ([`Controller::plan_reference`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlanReference {
    /// Standing: the rest sample (stance feet, DCM = CoM at rest Δz_vrp above the stance
    /// midpoint or at the last walk's end point).
    Standing {
        /// The rest state (desired CoM and DCM at rest, feet).
        rest: TrajectorySample,
    },
    /// Walking: the walk a replacement joins, known to the [`PlanBuilder`] that prepared it
    /// by its ticket; its clock origin and blend as the controller set them.
    Walking {
        /// The walk's ticket (set by the builder that prepared it).
        ticket: u64,
        /// Its plan id.
        plan_id: u32,
        /// Controller time \[s\] of its trajectory time 0.
        origin: f64,
        /// Its blend.
        blend: Blend,
    },
}

impl PlanReference {
    /// The rest sample while standing.
    pub fn rest(&self) -> Option<&TrajectorySample> {
        match self {
            PlanReference::Standing { rest } => Some(rest),
            PlanReference::Walking { .. } => None,
        }
    }
}

/// Same feet and rest DCM (exactly: both come from the same controller state).
fn same_stance(a: &TrajectorySample, b: &TrajectorySample) -> bool {
    a.dcm == b.dcm && a.left_foot == b.left_foot && a.right_foot == b.right_foot
}

/// What a prepared plan was prepared for. (Its size does not matter: it lives in a
/// [`PreparedPlan`], which is boxed to cross threads.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
enum Prepared {
    /// To start from this rest.
    Standing { rest: TrajectorySample },
    /// To replace the walk `ticket` at controller time `switch` \[s\].
    Walking { ticket: u64, switch: f64 },
}

/// A plan validated and planned for a [`PlanReference`], ready for [`Controller::accept`].
/// Box it to hand it between threads by moving a pointer.
#[derive(Debug)]
pub struct PreparedPlan {
    base: Prepared,
    walk: Walk,
}

impl PreparedPlan {
    /// The id the plan was sent with.
    pub fn plan_id(&self) -> u32 {
        self.walk.plan_id
    }

    /// Its walk (after [`Controller::accept`]: a spare).
    pub fn walk(&self) -> &Walk {
        &self.walk
    }

    /// Its trajectory (after [`Controller::accept`]: a spare's).
    pub fn trajectory(&self) -> &Trajectory {
        &self.walk.trajectory
    }

    /// For a replacement, the controller time \[s\] it is switched in at.
    pub fn switch_time(&self) -> Option<f64> {
        match self.base {
            Prepared::Walking { switch, .. } => Some(switch),
            Prepared::Standing { .. } => None,
        }
    }
}

/// Validates footstep plans and plans their walks off the control thread (docs/theory.md
/// §5.1 D18 and §2.5 list the rules). Walks handed back with [`PlanBuilder::recycle`] are
/// rebuilt in place, so once warm, preparing a plan of up to [`RESERVED_FOOTSTEPS`]
/// footsteps reuses their buffers. The builder keeps a copy of each walk it prepared, so
/// that a later plan can replace it when the controller reports it walked
/// ([`PlanReference::Walking`]).
#[derive(Debug)]
pub struct PlanBuilder {
    vrp_height: f64,
    foot: FootGeometry,
    plan_limits: PlanLimits,
    stance_position_tolerance: f64,
    stance_yaw_tolerance: f64,
    spare: Vec<Walk>,
    /// Copies of the walks prepared by [`PlanBuilder::prepare`], oldest first.
    shadows: Vec<Walk>,
    next_ticket: u64,
}

/// Spare walks a [`PlanBuilder`] keeps.
const SPARE_WALKS: usize = 4;

/// Copies of prepared walks a [`PlanBuilder`] keeps.
const SHADOWS: usize = 8;

impl PlanBuilder {
    /// A builder for the controller configuration `config` (validated by
    /// [`Controller::new`]).
    pub fn new(config: &ControllerConfig) -> Result<PlanBuilder, ControllerError> {
        let mut builder = PlanBuilder {
            vrp_height: config.vrp_height,
            foot: config.foot,
            plan_limits: config.plan_limits,
            stance_position_tolerance: config.stance_position_tolerance,
            stance_yaw_tolerance: config.stance_yaw_tolerance,
            spare: Vec::with_capacity(SPARE_WALKS),
            shadows: Vec::with_capacity(SHADOWS + 1),
            next_ticket: 1,
        };
        let warm = builder.new_walk()?;
        builder.spare.push(warm);
        Ok(builder)
    }

    /// A walk (standing on the initial stance, ticket 0, plan id 0) whose buffers hold the
    /// largest accepted plan (up to [`RESERVED_FOOTSTEPS`]).
    fn new_walk(&self) -> Result<Walk, ControllerError> {
        let standing = standing_sample(
            &FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            &FootPose {
                position: Vec3::new(0.0, -0.1, 0.0),
                yaw: 0.0,
            },
            self.vrp_height,
        );
        let mut plan = stance_plan(&standing, self.vrp_height);
        let room = self.plan_limits.max_footsteps.min(RESERVED_FOOTSTEPS);
        plan.footsteps.reserve(room);
        let mut trajectory = Trajectory::new(&plan)?;
        trajectory.reserve(room);
        Ok(Walk {
            ticket: 0,
            plan_id: 0,
            start: StartState::at_rest(standing.com_position),
            plan,
            trajectory,
            origin: 0.0,
            base: 0,
            blend: Blend::com_only(0.0, Vec3::zeros()),
            edges: EdgeContacts::default(),
        })
    }

    /// Validates `plan` (sent with `plan_id`) for `reference` and plans its walk: from rest
    /// at the stance while standing; while walking, joined onto the walk (which this builder
    /// prepared) at controller time `switch` \[s\] (docs/theory.md §2.5). Errors say which
    /// rule the plan breaks; nothing changes.
    pub fn prepare(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        reference: &PlanReference,
        switch: f64,
    ) -> Result<PreparedPlan, ControllerError> {
        let walk = match *reference {
            PlanReference::Standing { .. } => None,
            PlanReference::Walking {
                ticket,
                origin,
                blend,
                ..
            } => {
                let Some(k) = self.shadows.iter().position(|w| w.ticket == ticket) else {
                    return Err(ControllerError::StanceChanged);
                };
                // Older walks can no longer be referenced.
                self.shadows.drain(..k);
                if let Some(w) = self.shadows.first_mut() {
                    w.origin = origin;
                    w.blend = blend;
                }
                self.shadows.first().cloned()
            }
        };
        let prepared = self.prepare_from(plan, plan_id, reference, walk.as_ref(), switch)?;
        if self.shadows.len() >= SHADOWS {
            self.shadows.remove(1.min(self.shadows.len() - 1));
        }
        self.shadows.push(prepared.walk.clone());
        Ok(prepared)
    }

    /// [`PlanBuilder::prepare`] with the walked walk `walk` given (required while walking).
    pub fn prepare_from(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        reference: &PlanReference,
        walk: Option<&Walk>,
        switch: f64,
    ) -> Result<PreparedPlan, ControllerError> {
        if let (Some(walk), StanceForm::Included) = (walk, plan.stance) {
            return Err(ControllerError::StanceWhileWalking {
                active: walk.plan_id,
            });
        }
        plan.validate(&self.plan_limits)?;
        if plan.start == StartMode::Seed {
            return Err(ControllerError::SeedStart);
        }
        let height_tolerance = 1e-9 * self.vrp_height.max(1.0);
        if (plan.vrp_height - self.vrp_height).abs() > height_tolerance {
            return Err(ControllerError::VrpHeightMismatch {
                plan: plan.vrp_height,
                controller: self.vrp_height,
            });
        }
        let mut spare = match self.spare.pop() {
            Some(w) => w,
            None => self.new_walk()?,
        };
        let result = match (reference, walk) {
            (PlanReference::Standing { rest }, _) => self.plan_standing(plan, rest, &mut spare),
            (PlanReference::Walking { ticket, .. }, Some(walk)) => self
                .plan_replacement(plan, walk, switch, &mut spare)
                .map(|()| Prepared::Walking {
                    ticket: *ticket,
                    switch,
                }),
            (PlanReference::Walking { .. }, None) => Err(ControllerError::StanceChanged),
        };
        match result {
            Ok(base) => {
                spare.ticket = self.next_ticket;
                self.next_ticket += 1;
                spare.plan_id = plan_id;
                Ok(PreparedPlan { base, walk: spare })
            }
            Err(e) => {
                self.spare.push(spare);
                Err(e)
            }
        }
    }

    /// A plan started from rest at `rest`: its stance checked (or prepended), its trajectory
    /// planned into `into`.
    fn plan_standing(
        &self,
        plan: &Plan,
        rest: &TrajectorySample,
        into: &mut Walk,
    ) -> Result<Prepared, ControllerError> {
        match plan.stance {
            StanceForm::Included => {
                self.check_stance(plan, rest)?;
                into.plan.clone_from(plan);
                into.plan.initial_com = rest.com_position;
            }
            StanceForm::Current if plan.footsteps.is_empty() => {
                return Err(ControllerError::NothingToStop)
            }
            StanceForm::Current => {
                replan::with_stance(plan, rest, &mut into.plan);
                into.plan.validate(&self.plan_limits)?;
            }
        }
        into.edges = self.edge_contacts(&into.plan)?;
        into.start = StartState::from_sample(rest);
        // Validated above (by `prepare_from`, or after the stance was prepended).
        into.trajectory
            .rebuild_checked(&into.plan, Some(&into.start))?;
        into.origin = 0.0;
        into.base = 0;
        into.blend = Blend::com_only(0.0, Vec3::zeros());
        Ok(Prepared::Standing { rest: *rest })
    }

    /// A replacement of `walk` at controller time `switch` \[s\], planned into `into`.
    fn plan_replacement(
        &self,
        plan: &Plan,
        walk: &Walk,
        switch: f64,
        into: &mut Walk,
    ) -> Result<(), ControllerError> {
        let walked = &walk.plan;
        if !plan.footsteps.is_empty() {
            if plan.support != walked.support {
                return Err(ControllerError::ReplanParameter {
                    field: "support",
                    walked: f64::from(walked.support as u8),
                    plan: f64::from(plan.support as u8),
                });
            }
            let windows = walked.support != SupportMode::Single;
            let heel_to_toe = walked.support == SupportMode::HeelToToe;
            for (field, used, w, p) in [
                (
                    "double_support_duration",
                    windows,
                    walked.double_support_duration,
                    plan.double_support_duration,
                ),
                (
                    "double_support_ratio",
                    windows,
                    walked.double_support_ratio,
                    plan.double_support_ratio,
                ),
                (
                    "heel_to_toe_ratio",
                    heel_to_toe,
                    walked.heel_to_toe_ratio,
                    plan.heel_to_toe_ratio,
                ),
                (
                    "heel_offset",
                    heel_to_toe,
                    walked.heel_offset,
                    plan.heel_offset,
                ),
                (
                    "toe_offset",
                    heel_to_toe,
                    walked.toe_offset,
                    plan.toe_offset,
                ),
            ] {
                if used && (w - p).abs() > 1e-12 * w.abs().max(1.0) {
                    return Err(ControllerError::ReplanParameter {
                        field,
                        walked: w,
                        plan: p,
                    });
                }
            }
        }
        replan::join(
            walk,
            plan,
            switch,
            into,
            &replan::JoinContext {
                limits: &self.plan_limits,
                foot: &self.foot,
            },
        )
    }

    /// Takes back a prepared plan's walk (an accepted plan returns a spare) to rebuild into
    /// later.
    pub fn recycle(&mut self, plan: PreparedPlan) {
        if self.spare.len() < SPARE_WALKS {
            self.spare.push(plan.walk);
        }
    }

    /// How far \[m\] and \[rad\] a plan's stance footholds may be from where the feet stand,
    /// from the next plan on. Both must be finite and ≥ 0; on error nothing changes.
    pub fn set_stance_tolerances(
        &mut self,
        position: f64,
        yaw: f64,
    ) -> Result<(), ControllerError> {
        non_negative("stance_position_tolerance", position)?;
        non_negative("stance_yaw_tolerance", yaw)?;
        self.stance_position_tolerance = position;
        self.stance_yaw_tolerance = yaw;
        Ok(())
    }

    /// The stance tolerances in force (position \[m\], yaw \[rad\]).
    pub fn stance_tolerances(&self) -> (f64, f64) {
        (self.stance_position_tolerance, self.stance_yaw_tolerance)
    }

    /// For a `heel_to_toe` plan: refuses heel / toe offsets beyond L/2 (VRP off the sole) and
    /// says whether the heel and the toe point are inside the sole (then modelled `Flat`).
    fn edge_contacts(&self, plan: &Plan) -> Result<EdgeContacts, ControllerError> {
        let mut edges = EdgeContacts::default();
        if plan.support != SupportMode::HeelToToe {
            return Ok(edges);
        }
        let half_length = 0.5 * self.foot.length;
        for (flag, field, value) in [
            (&mut edges.flat_heel, "heel_offset", plan.heel_offset),
            (&mut edges.flat_toe, "toe_offset", plan.toe_offset),
        ] {
            if value > half_length + OFFSET_ROUNDING {
                return Err(ControllerError::FootOffsetOffSole {
                    field,
                    value,
                    half_length,
                });
            }
            *flag = value < half_length - EDGE_CONTACT_TOLERANCE;
        }
        Ok(edges)
    }

    fn check_stance(
        &self,
        plan: &Plan,
        standing: &TrajectorySample,
    ) -> Result<(), ControllerError> {
        let [first, second, ..] = plan.footsteps.as_slice() else {
            return Err(ControllerError::StanceSides);
        };
        if first.side == second.side {
            return Err(ControllerError::StanceSides);
        }
        for (index, step) in [(0, first), (1, second)] {
            let stands = standing.foot(step.side);
            let distance = (step.position - stands.position).norm();
            let yaw_error = heading_difference(stands.yaw, step.yaw).abs();
            if distance > self.stance_position_tolerance || yaw_error > self.stance_yaw_tolerance {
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
}

/// The rest before any plan: on the configured initial stance.
fn initial_rest(config: &ControllerConfig) -> TrajectorySample {
    standing_sample(
        &config.initial_left_foot,
        &config.initial_right_foot,
        config.vrp_height,
    )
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
        stance: StanceForm::Included,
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
            Err(ControllerError::Invalid(InvalidValue {
                field: "max_estimate_age",
                rule: crate::check::Rule::Finite,
                ..
            }))
        ));
    }

    #[test]
    fn tick_events_keep_their_order_up_to_the_capacity() {
        let mut events = TickEvents::NONE;
        assert!(events.is_empty());
        assert_eq!(events.len(), 0);
        assert_eq!(format!("{events:?}"), "[]");
        let all = [
            PlanEvent::Replaced { plan_id: 1 },
            PlanEvent::Started { plan_id: 2 },
            PlanEvent::Finished { plan_id: 2 },
        ];
        assert_eq!(all.len(), TickEvents::CAPACITY);
        for (n, e) in all.iter().enumerate() {
            events.push(*e);
            assert_eq!(events.len(), n + 1);
        }
        assert!(!events.is_empty());
        assert_eq!(events.iter().collect::<Vec<_>>(), all);
        assert_eq!(TickEvents::default(), TickEvents::NONE);
    }

    /// The rest estimate of the default configuration at `time`.
    fn at_rest(time: f64) -> ComEstimate {
        ComEstimate {
            time,
            com_position: Vec3::new(0.0, 0.0, 0.8),
            com_velocity: Vec3::zeros(),
        }
    }

    #[test]
    fn a_replacement_still_waiting_when_its_walk_ends_is_dropped_with_the_finished() {
        // Unreachable through `accept` (a replacement's switch time lies before the end of
        // the walk it joins, so it is switched in first); the state is set by hand.
        let mut c = Controller::new(ControllerConfig::default()).unwrap();
        c.tick(0.0, Some(&at_rest(0.0)));
        let plan = Plan::from_yaml_str(include_str!("../../config/plans/walk.yaml")).unwrap();
        c.submit_plan(&plan, 1, 0.0).unwrap();
        let sp = *c.tick(1e-3, Some(&at_rest(1e-3)));
        assert_eq!(
            sp.events.iter().collect::<Vec<_>>(),
            [PlanEvent::Started { plan_id: 1 }]
        );
        c.next.plan_id = 2;
        c.pending = Some(f64::INFINITY);
        let end = c.walk.end_time();
        let sp = *c.tick(end + 1e-3, None);
        assert_eq!(
            sp.events.iter().collect::<Vec<_>>(),
            [
                PlanEvent::Finished { plan_id: 1 },
                PlanEvent::Dropped { plan_id: 2 }
            ]
        );
        assert_eq!(c.state(), ControllerState::Standing);
        assert_eq!(c.pending, None, "nothing left to switch in later");
        assert!(c.tick(end + 2e-3, None).events.is_empty());
    }
}
