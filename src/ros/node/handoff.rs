//! The real-time hand-off between the node's three threads: the single-producer
//! single-consumer rings (`rtrb`, wait-free, allocated before the loop starts) and everything
//! that travels on them.
//!
//! * receiving thread → loop: [`Received`] estimates and boxed prepared plans; loop →
//!   receiving thread: the spent plans (recycled there) and the standing plan reference;
//! * loop → publishing thread: setpoints, [`LoopEvent`]s and boxed [`Snapshot`]s (the boxes go
//!   back to the loop for reuse); receiving → publishing thread: [`InboundAnswer`]s and plan
//!   previews;
//! * parameter services → loop and receiving thread: [`Tuning`] and stance tolerances.
//!
//! [`connect`] makes every ring and hands out the three threads' ends ([`LoopRings`],
//! [`InboundRings`], [`OutboundRings`]). What a full ring could not take is counted in
//! [`HandoffDrops`]. This module imports from none of the threads' modules (`control`, `io`,
//! `diagnostics`); they all import from it.

use std::time::Instant;

use rtrb::{Consumer, Producer, RingBuffer};

use crate::core::controller::{
    ComEstimate, Controller, ControllerState, ControllerStats, PlanReference, PlanRefusal,
    PreparedPlan, Setpoint, Tuning,
};
use crate::core::guard::{FeedbackMode, OutputViolation};
use crate::core::health::LoopStats;
use crate::ros::markers::PlanPreview;
use crate::ros::msg::Time;

/// A plan event for the status topic, produced by the loop.
#[derive(Debug)]
pub enum LoopEvent {
    /// The loop started the plan (it is walked from this tick on).
    Accepted {
        /// The plan's id.
        plan_id: u32,
        /// When.
        stamp: Time,
    },
    /// The loop refused a prepared plan (the state changed since it was prepared).
    Refused {
        /// The plan's id.
        plan_id: u32,
        /// Why.
        error: PlanRefusal,
        /// When.
        stamp: Time,
    },
    /// The plan's first tick ran.
    Started {
        /// The plan's id.
        plan_id: u32,
        /// When.
        stamp: Time,
    },
    /// The plan's trajectory ended.
    Finished {
        /// The plan's id.
        plan_id: u32,
        /// When.
        stamp: Time,
    },
    /// A later plan replaced the plan's steps not yet begun.
    Replaced {
        /// The plan's id.
        plan_id: u32,
        /// When.
        stamp: Time,
    },
    /// An accepted replacement was dropped: the walk it was to join ended first.
    Dropped {
        /// The plan's id.
        plan_id: u32,
        /// When.
        stamp: Time,
    },
}

/// What the loop reports about once a second (and at the end).
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Tick timing so far, and in its window the ticks since the previous snapshot that was
    /// passed on.
    pub timing: LoopStats,
    /// Stamp of the tick that made it.
    pub stamp: Time,
    /// Controller state.
    pub state: ControllerState,
    /// Plan being (or last) walked.
    pub plan_id: u32,
    /// Fault mode of the last tick.
    pub feedback: FeedbackMode,
    /// Age of the estimate at the last tick \[s\].
    pub estimate_age: f64,
    /// The controller's counters so far.
    pub controller: ControllerStats,
    /// The last output-guard violation.
    pub last_violation: Option<OutputViolation>,
    /// At the last tick, how far \[m\] the DCM error was beyond what the support can take
    /// back (`Controller::beyond_support`).
    pub beyond_support: Option<f64>,
    /// Setpoints produced.
    pub published_ticks: u64,
    /// Estimates taken from the ring.
    pub estimates_used: u64,
    /// What the loop's own hand-offs dropped.
    pub drops: HandoffDrops,
}

impl Snapshot {
    /// The controller's counters and state now, with `timing` and the tick's `stamp`; the
    /// loop's own counts (published ticks, estimates used, drops) start at zero.
    pub(super) fn of(controller: &Controller, timing: LoopStats, stamp: Time) -> Snapshot {
        let s = controller.setpoint();
        Snapshot {
            timing,
            stamp,
            state: controller.state(),
            plan_id: s.plan_id,
            feedback: s.feedback,
            estimate_age: s.estimate_age,
            controller: controller.stats(),
            last_violation: controller.last_violation().copied(),
            beyond_support: controller.beyond_support(),
            published_ticks: 0,
            estimates_used: 0,
            drops: HandoffDrops::default(),
        }
    }
}

/// Items the wait-free hand-offs between the threads could not take (the ring was full).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HandoffDrops {
    /// Setpoints the loop could not pass to the publishing thread.
    pub setpoints: u64,
    /// Plan events (statuses) the loop could not pass on.
    pub events: u64,
    /// Estimates the receiving thread could not pass to the loop (the loop keeps the newest).
    pub estimates: u64,
    /// Prepared plans the receiving thread could not pass to the loop (answered REJECTED).
    pub plans: u64,
}

/// A CoM estimate and when the receiving thread had it (monotonic clock), for the loop's
/// [`PhaseLock`](crate::ros::rate::PhaseLock).
#[derive(Clone, Copy, Debug)]
pub struct Received {
    /// The estimate.
    pub estimate: ComEstimate,
    /// When it was received and converted.
    pub at: Instant,
}

/// A plan answer decided on the receiving thread (invalid plans), for the publishing thread.
#[derive(Debug)]
pub struct InboundAnswer {
    /// The plan's id (0 when the message could not be decoded).
    pub plan_id: u32,
    /// Why it was rejected.
    pub reason: String,
    /// When.
    pub stamp: Time,
}

/// Ring capacities: a few seconds of setpoints would be pointless (they are stale by then);
/// 256 ticks ride out a 250 ms stall of the publishing thread.
pub const SETPOINT_RING: usize = 256;
/// Plan events (loop → publishing thread).
pub const EVENT_RING: usize = 64;
/// Estimates (receiving thread → loop).
pub const ESTIMATE_RING: usize = 64;
/// Prepared plans waiting for the loop.
pub const PLAN_RING: usize = 4;
/// Every plan in flight fits: the loop can always hand a plan back.
pub const SPENT_RING: usize = PLAN_RING + 4;
/// Plan references (loop → receiving thread).
pub const REFERENCE_RING: usize = 16;
/// Snapshots (loop → publishing thread).
pub const SNAPSHOT_RING: usize = 4;
/// Snapshot boxes in circulation (loop → publisher → loop).
pub const SNAPSHOT_BOXES: usize = SNAPSHOT_RING + 2;
/// Plan answers (receiving → publishing thread).
pub const ANSWER_RING: usize = 64;
/// Previews of prepared plans for the markers (receiving → publishing thread): one per plan
/// in flight and a few more.
pub const PREVIEW_RING: usize = PLAN_RING + 4;

/// The loop thread's ends of the rings.
#[derive(Debug)]
pub struct LoopRings {
    /// Estimates from the receiving thread.
    pub estimates: Consumer<Received>,
    /// Prepared plans from the receiving thread.
    pub plans: Consumer<Box<PreparedPlan>>,
    /// Plans back to the receiving thread, to be recycled there.
    pub spent: Producer<Box<PreparedPlan>>,
    /// The standing reference (or why no plan can start) whenever it changes.
    pub reference: Producer<Result<PlanReference, PlanRefusal>>,
    /// Setpoints to the publishing thread, with their stamps.
    pub setpoints: Producer<(Setpoint, Time)>,
    /// Plan events to the publishing thread.
    pub events: Producer<LoopEvent>,
    /// Statistics to the publishing thread.
    pub snapshots: Producer<Box<Snapshot>>,
    /// Snapshot boxes the publishing thread is done with.
    pub snapshot_returns: Consumer<Box<Snapshot>>,
    /// Boxes for the snapshots, allocated before the loop starts and reused.
    pub snapshot_boxes: Vec<Box<Snapshot>>,
    /// Gains and limits set through the parameter services, applied at the start of a tick.
    pub tuning: Consumer<Tuning>,
}

/// The ends of the rings the receiving thread uses.
#[derive(Debug)]
pub struct InboundRings {
    /// Estimates to the loop, with when they were received.
    pub estimates: Producer<Received>,
    /// Prepared plans to the loop.
    pub plans: Producer<Box<PreparedPlan>>,
    /// Plans coming back from the loop (accepted: holding the replaced trajectory).
    pub spent: Consumer<Box<PreparedPlan>>,
    /// The standing reference (or why no plan can start) whenever it changes.
    pub reference: Consumer<Result<PlanReference, PlanRefusal>>,
    /// Rejections to the publishing thread.
    pub answers: Producer<InboundAnswer>,
    /// Previews (footholds, paths) of the prepared plans to the publishing thread, each
    /// pushed before its plan goes to the loop.
    pub previews: Producer<Box<PlanPreview>>,
    /// Stance tolerances (position \[m\], yaw \[rad\]) set through the parameter services.
    pub stance_tolerances: Consumer<(f64, f64)>,
}

/// The ends of the rings the publishing thread uses.
#[derive(Debug)]
pub struct OutboundRings {
    /// Setpoints from the loop, with their stamps.
    pub setpoints: Consumer<(Setpoint, Time)>,
    /// Plan events from the loop.
    pub events: Consumer<LoopEvent>,
    /// Statistics from the loop, about once a second.
    pub snapshots: Consumer<Box<Snapshot>>,
    /// Snapshot boxes back to the loop, for reuse.
    pub snapshot_returns: Producer<Box<Snapshot>>,
    /// Rejections from the receiving thread.
    pub answers: Consumer<InboundAnswer>,
    /// Previews of the prepared plans from the receiving thread (for the markers).
    pub previews: Consumer<Box<PlanPreview>>,
}

/// Makes every ring between the three threads, and [`SNAPSHOT_BOXES`] snapshot boxes filled
/// with `initial`; `tuning` and `stance_tolerances` are the parameter services' rings to the
/// loop and to the receiving thread.
pub fn connect(
    initial: &Snapshot,
    tuning: Consumer<Tuning>,
    stance_tolerances: Consumer<(f64, f64)>,
) -> (LoopRings, InboundRings, OutboundRings) {
    let (est_tx, est_rx) = RingBuffer::new(ESTIMATE_RING);
    let (plan_tx, plan_rx) = RingBuffer::new(PLAN_RING);
    let (spent_tx, spent_rx) = RingBuffer::new(SPENT_RING);
    let (ref_tx, ref_rx) = RingBuffer::new(REFERENCE_RING);
    let (sp_tx, sp_rx) = RingBuffer::new(SETPOINT_RING);
    let (ev_tx, ev_rx) = RingBuffer::new(EVENT_RING);
    let (snap_tx, snap_rx) = RingBuffer::new(SNAPSHOT_RING);
    let (snap_ret_tx, snap_ret_rx) = RingBuffer::new(SNAPSHOT_BOXES);
    let (ans_tx, ans_rx) = RingBuffer::new(ANSWER_RING);
    let (preview_tx, preview_rx) = RingBuffer::new(PREVIEW_RING);
    let loop_rings = LoopRings {
        estimates: est_rx,
        plans: plan_rx,
        spent: spent_tx,
        reference: ref_tx,
        setpoints: sp_tx,
        events: ev_tx,
        snapshots: snap_tx,
        snapshot_returns: snap_ret_rx,
        snapshot_boxes: (0..SNAPSHOT_BOXES)
            .map(|_| Box::new(initial.clone()))
            .collect(),
        tuning,
    };
    let inbound_rings = InboundRings {
        estimates: est_tx,
        plans: plan_tx,
        spent: spent_rx,
        reference: ref_rx,
        answers: ans_tx,
        previews: preview_tx,
        stance_tolerances,
    };
    let outbound_rings = OutboundRings {
        setpoints: sp_rx,
        events: ev_rx,
        snapshots: snap_rx,
        snapshot_returns: snap_ret_tx,
        answers: ans_rx,
        previews: preview_rx,
    };
    (loop_rings, inbound_rings, outbound_rings)
}
