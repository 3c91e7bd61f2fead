//! Why the controller refused something: its configuration or tuning ([`ConfigError`],
//! returned by [`Controller::new`], [`Controller::retune`], [`Tuning::validate`],
//! [`PlanBuilder::new`] and [`PlanBuilder::set_stance_tolerances`]), or a plan offered to it
//! ([`PlanRefusal`], returned by [`PlanBuilder::prepare`], [`Controller::accept`],
//! [`Controller::submit_plan`] and [`Controller::plan_reference`]). The node publishes a
//! refusal's text as the plan status reason.

#[cfg(doc)]
use super::{Controller, ControllerConfig, PlanBuilder, Tuning};
use crate::check::InvalidValue;
use crate::contact::ContactError;
use crate::plan::PlanError;
use crate::tracking::TrackingError;

/// Why a configuration ([`ControllerConfig`]) or a tuning ([`Tuning`]) was refused.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ConfigError {
    /// A field of [`ControllerConfig`] is out of range or not finite.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// The tracking law refused its parameters.
    #[error(transparent)]
    Tracking(#[from] TrackingError),
    /// The contact distributor refused its parameters.
    #[error(transparent)]
    Contact(#[from] ContactError),
    /// The plan a [`PlanBuilder`] builds its spare walks from (standing on the initial
    /// stance, Δz_vrp of the configuration) cannot be planned: a Δz_vrp that
    /// [`Controller::new`] would refuse, given to [`PlanBuilder::new`] directly.
    #[error("plan rejected: {0}")]
    Plan(#[from] PlanError),
}

/// Why a plan was refused when it was offered (prepared or handed over); nothing changed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PlanRefusal {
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
