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
//! half the sole length L/2 is rejected ([`PlanRefusal::FootOffsetOffSole`]): its VRP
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
//! other plan can take its place ([`PlanRefusal::NotYetStarted`]), which bounds the events
//! of one tick by [`TickEvents::CAPACITY`].
//!
//! Time: a non-finite `now` is refused by [`Controller::submit_plan`] and ignored by
//! [`Controller::tick`] (which then returns the previous setpoint unchanged, but with no
//! events: they were reported by the tick that produced them).

mod builder;
mod config;
mod error;
mod setpoint;
mod stats;
#[cfg(test)]
mod tests;
mod walk;

pub use builder::{
    PlanBuilder, PreparedPlan, EDGE_CONTACT_TOLERANCE, REPLAN_SUPPORT_MARGIN, RESERVED_FOOTSTEPS,
};
pub use config::{ControllerConfig, Tuning};
pub use error::{ConfigError, PlanRefusal};
pub use setpoint::{GuardAction, PlanEvent, Setpoint, TickEvents};
pub use stats::ControllerStats;
pub use walk::{Blend, Walk};

use builder::{standing_sample, Prepared};

use super::check::{finite, finite_vec, non_negative};
use super::contact::{ContactDistributor, ContactRequest, Distribution, SupportPolygon};
use super::guard::{
    dcm_error_beyond_support, EstimateContext, EstimateRejection, FeedbackBlend, FeedbackMode,
    OutputCheck, OutputViolation,
};
#[cfg(doc)]
use super::guard::{EstimateLimits, OutputLimits};
use super::plan::Plan;
#[cfg(doc)]
use super::plan::{PlanError, StanceForm};
#[cfg(doc)]
use super::planner::Trajectory;
use super::swing::FootMotion;
use super::tracking::{TrackingLaw, TrackingParams};
use super::types::{Feet, TrajectorySample, Vec3, Wrench};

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

impl ControllerState {
    /// Snake-case name: "waiting_for_estimate", "standing" or "walking" (the diagnostics'
    /// `state` value, the node's state log and the simulation CSV).
    pub const fn as_str(self) -> &'static str {
        match self {
            ControllerState::WaitingForEstimate => "waiting_for_estimate",
            ControllerState::Standing => "standing",
            ControllerState::Walking => "walking",
        }
    }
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

/// The support polygon of no contact (a phase with no loaded foot).
const EMPTY_POLYGON: SupportPolygon = SupportPolygon::EMPTY;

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
    /// The controller's own counters; [`Controller::stats`] adds the distributor's and the
    /// fault mode's.
    stats: ControllerStats,
    /// Plans the controller prepares itself ([`Controller::submit_plan`]).
    builder: PlanBuilder,
    blend: FeedbackBlend,
    last_rejection: Option<EstimateRejection>,
    last_violation: Option<OutputViolation>,
    /// The last tick's shortfall of the support against the DCM error seen \[m\]
    /// ([`Controller::beyond_support`]).
    beyond_support: Option<f64>,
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
    pub fn new(config: ControllerConfig) -> Result<Controller, ConfigError> {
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
        config.swing.validate()?;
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
            feet: standing.feet().map(|pose| FootMotion::stance(&pose)),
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
            stats: ControllerStats::default(),
            builder,
            blend: FeedbackBlend::default(),
            last_rejection: None,
            last_violation: None,
            beyond_support: None,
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

    /// Every counter of the controller (its own, the distributor's and the fault mode's), as
    /// one value.
    pub fn stats(&self) -> ControllerStats {
        ControllerStats {
            distribution: *self.distributor.stats(),
            faults: self.blend.faults(),
            recoveries: self.blend.recoveries(),
            ..self.stats
        }
    }

    /// The most recent estimate rejection.
    pub fn last_rejection(&self) -> Option<&EstimateRejection> {
        self.last_rejection.as_ref()
    }

    /// The most recent output-guard violation.
    pub fn last_violation(&self) -> Option<&OutputViolation> {
        self.last_violation.as_ref()
    }

    /// At the last tick, how far \[m\] the DCM error of the CoM state seen was beyond what any
    /// VRP in the support can reduce ([`crate::guard::dcm_error_beyond_support`]; the state
    /// seen: the fresh estimate, or one the input guard refused as too far from the desired
    /// CoM or the support); `None` when the support can take the error back, or no state was
    /// seen fresh. Beyond, the robot can only be caught by a step: the node reports it on
    /// `/diagnostics` (docs/theory.md §2.3, "Recovery").
    pub fn beyond_support(&self) -> Option<f64> {
        self.beyond_support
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
    pub fn retune(&mut self, tuning: &Tuning) -> Result<(), ConfigError> {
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
    pub fn submit_plan(&mut self, plan: &Plan, plan_id: u32, now: f64) -> Result<(), PlanRefusal> {
        if !now.is_finite() {
            return Err(PlanRefusal::NonFiniteTime { value: now });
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
    pub fn plan_reference(&self) -> Result<PlanReference, PlanRefusal> {
        match self.mode {
            Mode::WaitingForEstimate => Err(PlanRefusal::NoEstimate),
            Mode::Walking { .. } if self.pending.is_some() => Err(PlanRefusal::ReplacementPending),
            Mode::Walking {
                unreported: Some(_),
                ..
            } => Err(PlanRefusal::NotYetStarted),
            Mode::Walking { .. } => Ok(PlanReference::Walking {
                ticket: self.walk.ticket,
                plan_id: self.walk.plan_id,
                origin: self.walk.origin,
                blend: self.walk.blend,
            }),
            Mode::Standing { .. } if self.blend.mode() != FeedbackMode::Closed => {
                Err(PlanRefusal::EstimateFault)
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
    /// ([`PlanRefusal::StanceChanged`]); standing in the fault mode; while another
    /// replacement waits; before the tick that starts the plan accepted last
    /// ([`PlanRefusal::NotYetStarted`]); or after a replacement's switch time. It reports
    /// no event: the tick that starts the walk does.
    pub fn accept(&mut self, prepared: &mut PreparedPlan, now: f64) -> Result<(), PlanRefusal> {
        if !now.is_finite() {
            return Err(PlanRefusal::NonFiniteTime { value: now });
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
                    return Err(PlanRefusal::ReplanLate {
                        late: now - *switch,
                    });
                }
                std::mem::swap(&mut self.next, &mut prepared.walk);
                self.pending = Some(*switch);
                Ok(())
            }
            _ => Err(PlanRefusal::StanceChanged),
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
        let feet = match self.mode {
            Mode::Walking { .. } => self.walk.feet(now, &desired.feet()),
            _ => desired.feet().map(|pose| FootMotion::stance(&pose)),
        };
        let ground = desired.vrp.z - self.config.vrp_height;
        let support = SupportPolygon::of_contacts(
            &desired.phase,
            &desired.feet(),
            &Feet::splat(self.config.foot),
            &desired.com_position,
            ground,
        )
        .unwrap_or(EMPTY_POLYGON);

        let far = estimate.and_then(|e| self.take_estimate(now, e, &desired, &support));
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
            self.stats.stale_ticks += 1;
        }
        self.judge_recoverable(
            far.or((!estimate_stale).then_some(estimate)),
            &desired,
            &support,
        );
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
            feet,
        };
        self.complete(&mut setpoint, &com_position);
        if let Err(violation) = self.check_output(&setpoint, &support) {
            self.last_violation = Some(violation);
            self.stats.guard_interventions += 1;
            self.replace_unsafe(&mut setpoint, &com_position, &support);
        }
        if setpoint.guard == GuardAction::Held {
            self.stats.guard_holds += 1;
        } else {
            self.last_safe = Some(setpoint);
        }
        self.setpoint = setpoint;
        &self.setpoint
    }

    /// Step 2 of [`Controller::tick`]: the input guard on `estimate` at `now` \[s\] against the
    /// `desired` state and its `support`; an accepted estimate becomes the one used, a refused
    /// one is counted. Returns a refused estimate that is too far from the plan or the support,
    /// for the beyond-support check (F6).
    fn take_estimate(
        &mut self,
        now: f64,
        estimate: &ComEstimate,
        desired: &TrajectorySample,
        support: &SupportPolygon,
    ) -> Option<ComEstimate> {
        let at = EstimateContext {
            now,
            last_used: self.estimate.map(|e| e.time),
            desired_com: &desired.com_position,
            support,
        };
        let e = estimate;
        match self
            .config
            .estimate_limits
            .check(e.time, &e.com_position, &e.com_velocity, &at)
        {
            Ok(()) => {
                self.estimate = Some(*e);
                None
            }
            Err(rejection) => {
                self.stats.estimate_rejections.record(&rejection);
                self.last_rejection = Some(rejection);
                matches!(
                    rejection,
                    EstimateRejection::FarFromDesired { .. }
                        | EstimateRejection::FarFromSupport { .. }
                )
                .then_some(*e)
            }
        }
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

    /// Whether the DCM error of the CoM state `seen` (if any) can be reduced by a VRP in the
    /// `support` of the `desired` phase; sets [`Controller::beyond_support`] and counts the
    /// ticks it cannot (F6).
    fn judge_recoverable(
        &mut self,
        seen: Option<ComEstimate>,
        desired: &TrajectorySample,
        support: &SupportPolygon,
    ) {
        self.beyond_support = seen.and_then(|e| {
            let error = self.tracking.dcm(&e.com_position, &e.com_velocity) - desired.dcm;
            dcm_error_beyond_support(
                support,
                &desired.vrp,
                &error,
                self.config.output_limits.vrp_margin,
            )
        });
        if self.beyond_support.is_some() {
            self.stats.beyond_support_ticks += 1;
        }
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
                self.stats.distribution_errors += 1;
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
        // The feet's motion is planned, not commanded from the estimate: it stays the tick's.
        let fresh = (
            setpoint.time,
            setpoint.state,
            setpoint.estimate_age,
            setpoint.estimate_stale,
            setpoint.events,
            setpoint.feet,
        );
        *setpoint = self.last_safe.unwrap_or(self.setpoint);
        (
            setpoint.time,
            setpoint.state,
            setpoint.estimate_age,
            setpoint.estimate_stale,
            setpoint.events,
            setpoint.feet,
        ) = fresh;
        setpoint.guard = GuardAction::Held;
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

/// The rest before any plan: on the configured initial stance.
fn initial_rest(config: &ControllerConfig) -> TrajectorySample {
    standing_sample(
        &config.initial_left_foot,
        &config.initial_right_foot,
        config.vrp_height,
    )
}
