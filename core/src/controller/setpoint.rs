//! What one tick commands ([`Setpoint`]) and reports ([`TickEvents`], [`PlanEvent`],
//! [`GuardAction`]).

use super::ControllerState;
#[cfg(doc)]
use super::{Controller, ControllerConfig, PlanRefusal};
use crate::contact::Distribution;
use crate::guard::FeedbackMode;
#[cfg(doc)]
use crate::guard::OutputLimits;
use crate::swing::FootMotion;
use crate::tracking::TrackingCommand;
use crate::types::{Feet, TrajectorySample, Wrench};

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
    /// Desired motion of each sole (pose, velocity, acceleration, world frame; swinging or
    /// standing on its foothold at rest), docs/theory.md §2.6. Planned: the output guard does
    /// not change it.
    pub feet: Feet<FootMotion>,
}

/// The plan events of one tick, in the order they happened; fixed capacity, no allocation
/// (a [`Setpoint`] is `Copy`).
///
/// Why [`TickEvents::CAPACITY`] = 3 is enough. A tick reports what happened since the
/// previous tick: in [`Controller::accept`] or [`Controller::submit_plan`] calls in between
/// (which report nothing themselves: the next tick reports what they changed) and in the tick
/// itself. A walk's start is reported by its first tick, and until then no plan is taken
/// ([`PlanRefusal::NotYetStarted`]). Hence:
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
    pub(super) fn push(&mut self, event: PlanEvent) {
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

impl GuardAction {
    /// Snake-case name, as in the simulation CSV: "passed", "clamped", "feed_forward" or
    /// "held".
    pub const fn as_str(self) -> &'static str {
        match self {
            GuardAction::Passed => "passed",
            GuardAction::Clamped => "clamped",
            GuardAction::FeedForward => "feed_forward",
            GuardAction::Held => "held",
        }
    }
}
