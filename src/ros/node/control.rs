//! The control loop thread and the wiring of the node's three threads ([`run_threads`]).
//!
//! The loop only ticks: every value it exchanges with the DDS threads goes through a
//! single-producer single-consumer ring (`rtrb`, wait-free, allocated before the loop
//! starts). It never allocates, frees, locks, blocks or calls DDS; plans arrive boxed and go
//! back to the receiving thread to be recycled there.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rtrb::{Consumer, Producer, RingBuffer};

use crate::core::contact::DistributorStats;
use crate::core::controller::{
    Controller, ControllerState, PlanBuilder, PlanEvent, PlanReference, PlanRefusal, PreparedPlan,
    Setpoint, Tuning,
};
use crate::core::guard::{EstimateRejections, FeedbackMode, OutputViolation};
use crate::core::health::LoopStats;
use crate::ros::msg::Time;
use crate::ros::rate::{set_realtime_priority, set_timer_slack, FixedRate, PhaseLock};
use crate::ros::rosout::RosoutHandle;

use super::io::{self, inbound, outbound, Endpoints, InboundRings, OutboundRings, Received};
use super::{HandoffDrops, NodeConfig, NodeError, NodeReport};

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
    /// Ticks on a stale estimate so far.
    pub stale_ticks: u64,
    /// Estimates rejected by the input guard.
    pub rejections: EstimateRejections,
    /// Setpoints replaced by the output guard, and of those held.
    pub guard: (u64, u64),
    /// The last output-guard violation.
    pub last_violation: Option<OutputViolation>,
    /// Fault mode entered / left.
    pub faults: (u64, u64),
    /// Distributor counters.
    pub solver: DistributorStats,
    /// Ticks the distributor refused.
    pub distribution_errors: u64,
    /// Setpoints produced.
    pub published_ticks: u64,
    /// Estimates taken from the ring.
    pub estimates_used: u64,
    /// What the loop's own hand-offs dropped.
    pub drops: HandoffDrops,
}

/// Ring capacities: a few seconds of setpoints would be pointless (they are stale by then);
/// 256 ticks ride out a 250 ms stall of the publishing thread.
const SETPOINT_RING: usize = 256;
const EVENT_RING: usize = 64;
const ESTIMATE_RING: usize = 64;
const PLAN_RING: usize = 4;
/// Every plan in flight fits: the loop can always hand a plan back.
const SPENT_RING: usize = PLAN_RING + 4;
const REFERENCE_RING: usize = 16;
const SNAPSHOT_RING: usize = 4;
/// Snapshot boxes in circulation (loop → publisher → loop).
const SNAPSHOT_BOXES: usize = SNAPSHOT_RING + 2;
const ANSWER_RING: usize = 64;
/// Previews of prepared plans for the markers (receiving → publishing thread): one per plan
/// in flight and a few more.
const PREVIEW_RING: usize = PLAN_RING + 4;

/// The loop thread's ends of the rings.
struct LoopRings {
    estimates: Consumer<Received>,
    plans: Consumer<Box<PreparedPlan>>,
    spent: Producer<Box<PreparedPlan>>,
    reference: Producer<Result<PlanReference, PlanRefusal>>,
    setpoints: Producer<(Setpoint, Time)>,
    events: Producer<LoopEvent>,
    snapshots: Producer<Box<Snapshot>>,
    /// Snapshot boxes the publishing thread is done with.
    snapshot_returns: Consumer<Box<Snapshot>>,
    /// Boxes for the snapshots, allocated before the loop starts and reused.
    snapshot_boxes: Vec<Box<Snapshot>>,
    /// Gains and limits set through the parameter services, applied at the start of a tick.
    tuning: Consumer<Tuning>,
}

/// What the node's service side hands to its threads: the consumer ends of the rings from the
/// parameter services (`dcm_walking_params`) — the validated [`Tuning`] for the loop and the
/// stance tolerances (position \[m\], yaw \[rad\]) for the receiving thread's plan builder;
/// each item is a whole set of values, so the values of one `set_parameters_atomically` arrive
/// together — and the `/rosout` handles of the two DDS threads (the loop gets none).
#[derive(Debug)]
pub struct NodeServices {
    /// New gains and limits for the controller.
    pub tuning: Consumer<Tuning>,
    /// New stance tolerances for the plan builder.
    pub stance_tolerances: Consumer<(f64, f64)>,
    /// `/rosout` of the receiving thread.
    pub inbound_log: Option<RosoutHandle>,
    /// `/rosout` of the publishing thread.
    pub outbound_log: Option<RosoutHandle>,
}

/// Starts the receiving, publishing and control threads on `endpoints` and runs them until
/// `shutdown` is set; then stops the control loop first, lets the publisher drain, and
/// collects everything into the report.
pub fn run_threads(
    config: &NodeConfig,
    controller: Controller,
    builder: PlanBuilder,
    endpoints: &mut Endpoints,
    services: NodeServices,
    shutdown: &AtomicBool,
) -> Result<NodeReport, NodeError> {
    let (inputs, out) = endpoints.split();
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
    let initial = Snapshot::of(&controller, LoopStats::default(), Time::default());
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
        tuning: services.tuning,
    };
    let inbound_rings = InboundRings {
        estimates: est_tx,
        plans: plan_tx,
        spent: spent_rx,
        reference: ref_rx,
        answers: ans_tx,
        previews: preview_tx,
        stance_tolerances: services.stance_tolerances,
    };
    let outbound_rings = OutboundRings {
        setpoints: sp_rx,
        events: ev_rx,
        snapshots: snap_rx,
        snapshot_returns: snap_ret_tx,
        answers: ans_rx,
        previews: preview_rx,
    };
    let start = Instant::now();
    let loop_done = AtomicBool::new(false);
    let inbound_done = AtomicBool::new(false);
    let spawn = |name: &'static str| std::thread::Builder::new().name(name.into());
    std::thread::scope(|scope| {
        let out = spawn("dcm_walking_out")
            .spawn_scoped(scope, || {
                let _rosout = services.outbound_log.map(RosoutHandle::attach);
                outbound(out, config, outbound_rings, &loop_done)
            })
            .map_err(|source| NodeError::ThreadSpawn {
                name: "dcm_walking_out",
                source,
            })?;
        let publisher = out.thread().clone();
        let input = spawn("dcm_walking_in")
            .spawn_scoped(scope, || {
                let _rosout = services.inbound_log.map(RosoutHandle::attach);
                inbound(inputs, config, builder, inbound_rings, start, &inbound_done)
            })
            .map_err(|source| NodeError::ThreadSpawn {
                name: "dcm_walking_in",
                source,
            });
        let control = input.and_then(|input| {
            spawn("dcm_walking_loop")
                .spawn_scoped(scope, move || {
                    control_loop(config, controller, loop_rings, start, &publisher, shutdown)
                })
                .map(|c| (input, c))
                .map_err(|source| NodeError::ThreadSpawn {
                    name: "dcm_walking_loop",
                    source,
                })
        });
        let joined = control.map(|(input, control)| {
            let report = control.join();
            inbound_done.store(true, Ordering::Relaxed);
            (report, input.join())
        });
        loop_done.store(true, Ordering::Release);
        out.thread().unpark();
        let published = out.join();
        let (report, counts) = joined?;
        let (_controller, snapshot) = report.map_err(|_| NodeError::ThreadPanicked {
            name: "dcm_walking_loop",
        })?;
        let counts = counts.map_err(|_| NodeError::ThreadPanicked {
            name: "dcm_walking_in",
        })?;
        let (publishers, accepted, rejected) =
            published.map_err(|_| NodeError::ThreadPanicked {
                name: "dcm_walking_out",
            })?;
        Ok(NodeReport {
            timing: snapshot.timing.clone(),
            published_ticks: snapshot.published_ticks,
            publishers,
            handoff_drops: HandoffDrops {
                estimates: counts.estimates_dropped,
                plans: counts.plans_dropped,
                ..snapshot.drops
            },
            plans_accepted: accepted,
            plans_rejected: rejected,
            estimates_received: counts.estimates,
            estimates_undecodable: counts.estimates_undecodable,
            estimate_rejections: snapshot.rejections,
            guard_interventions: snapshot.guard,
            faults: snapshot.faults,
            solver: snapshot.solver,
            distribution_errors: snapshot.distribution_errors,
            stale_ticks: snapshot.stale_ticks,
            final_state: snapshot.state,
        })
    })
}

impl Snapshot {
    pub(super) fn of(controller: &Controller, timing: LoopStats, stamp: Time) -> Snapshot {
        let s = controller.setpoint();
        Snapshot {
            timing,
            stamp,
            state: controller.state(),
            plan_id: s.plan_id,
            feedback: s.feedback,
            estimate_age: s.estimate_age,
            stale_ticks: controller.stale_ticks(),
            rejections: *controller.estimate_rejections(),
            guard: (controller.guard_interventions(), controller.guard_holds()),
            last_violation: controller.last_violation().copied(),
            faults: (
                controller.feedback().faults(),
                controller.feedback().recoveries(),
            ),
            solver: *controller.distributor().stats(),
            distribution_errors: controller.distribution_errors(),
            published_ticks: 0,
            estimates_used: 0,
            drops: HandoffDrops::default(),
        }
    }
}

/// The control loop: runs until `shutdown` is set, then returns the controller and a final
/// snapshot.
fn control_loop(
    config: &NodeConfig,
    mut controller: Controller,
    mut rings: LoopRings,
    start: Instant,
    publisher: &std::thread::Thread,
    shutdown: &AtomicBool,
) -> (Controller, Box<Snapshot>) {
    if config.loop_priority > 0 {
        if let Err(why) = set_realtime_priority(config.loop_priority) {
            log::warn!(
                "loop thread stays on the normal scheduler (SCHED_FIFO {} refused: {why})",
                config.loop_priority
            );
        }
    }
    if let Err(why) = set_timer_slack(1_000) {
        log::warn!("loop thread keeps the default timer slack ({why})");
    }
    // Validated by `run`.
    let Ok(mut rate) = FixedRate::starting_at(config.rate, start) else {
        let snapshot = Box::new(Snapshot::of(
            &controller,
            LoopStats::default(),
            Time::default(),
        ));
        return (controller, snapshot);
    };
    // Checked by `NodeConfig::from_parameters` against 1/rate; the clock's period is that
    // rounded to whole nanoseconds.
    let lock = match PhaseLock::new(rate.period().as_secs_f64(), config.estimate_lead) {
        Ok(lock) => lock,
        Err(e) => {
            log::warn!("loop phase left free: {e}");
            None
        }
    };
    let mut timing = LoopStats::default();
    let mut drops = HandoffDrops::default();
    let mut published_ticks = 0u64;
    let mut estimates_used = 0u64;
    let mut gate = controller.plan_reference();
    let _ = rings.reference.push(gate.clone());
    let diagnostics_every = (config.rate.round() as u64).max(1);
    let mut last_period = 0;
    while !shutdown.load(Ordering::Relaxed) {
        let tick = rate.wait();
        let began = Instant::now();
        let now = began.duration_since(start).as_secs_f64();
        let stamp = Time::from_secs_f64(io::system_seconds());
        // Validated by the parameter service exactly as `retune` validates, so it is taken;
        // a refusal would change nothing.
        while let Ok(tuning) = rings.tuning.pop() {
            let _ = controller.retune(&tuning);
        }

        let mut received = None;
        while let Ok(r) = rings.estimates.pop() {
            received = Some(r);
            estimates_used += 1;
        }
        let estimate = received.map(|r| r.estimate);
        if let Ok(mut plan) = rings.plans.pop() {
            let plan_id = plan.plan_id();
            let event = match controller.accept(&mut plan, now) {
                Ok(()) => LoopEvent::Accepted { plan_id, stamp },
                Err(error) => LoopEvent::Refused {
                    plan_id,
                    error,
                    stamp,
                },
            };
            push_event(&mut rings.events, event, &mut drops);
            // SPENT_RING holds every plan in flight, so this cannot fail; if it ever did, the
            // box would be freed here, which is only slow, not wrong.
            let _ = rings.spent.push(plan);
        }
        let setpoint = *controller.tick(now, estimate.as_ref());
        for event in setpoint.events.iter() {
            let event = match event {
                PlanEvent::Started { plan_id } => LoopEvent::Started { plan_id, stamp },
                PlanEvent::Finished { plan_id } => LoopEvent::Finished { plan_id, stamp },
                PlanEvent::Replaced { plan_id } => LoopEvent::Replaced { plan_id, stamp },
                PlanEvent::Dropped { plan_id } => LoopEvent::Dropped { plan_id, stamp },
            };
            push_event(&mut rings.events, event, &mut drops);
        }
        let reference = controller.plan_reference();
        if reference != gate {
            gate = reference;
            let _ = rings.reference.push(gate.clone());
        }
        if setpoint.state != ControllerState::WaitingForEstimate {
            published_ticks += 1;
            if rings.setpoints.push((setpoint, stamp)).is_err() {
                drops.setpoints += 1;
            }
        }
        let period = tick.index / diagnostics_every;
        if period != last_period {
            last_period = period;
            while let Ok(back) = rings.snapshot_returns.pop() {
                rings.snapshot_boxes.push(back);
            }
            if let Some(mut snapshot) = rings.snapshot_boxes.pop() {
                // Overwritten in place: the histogram is copied, nothing is allocated.
                *snapshot = Snapshot::of(&controller, timing.clone(), stamp);
                snapshot.published_ticks = published_ticks;
                snapshot.estimates_used = estimates_used;
                snapshot.drops = drops;
                // The window of the next snapshot starts once this one is on its way (a
                // snapshot that could not be passed on leaves its ticks to the next one).
                match rings.snapshots.push(snapshot) {
                    Ok(()) => timing.start_window(),
                    Err(rtrb::PushError::Full(back)) => rings.snapshot_boxes.push(back),
                }
            }
        }
        publisher.unpark();
        if let (Some(lock), Some(r)) = (&lock, &received) {
            rate.shift(lock.correction(tick.deadline, r.at));
        }
        let work = began.elapsed().as_secs_f64();
        timing.record(tick.lateness.as_secs_f64(), tick.skipped, work);
    }
    let mut last = Box::new(Snapshot::of(&controller, timing.clone(), Time::default()));
    last.published_ticks = published_ticks;
    last.estimates_used = estimates_used;
    last.drops = drops;
    (controller, last)
}

fn push_event(events: &mut Producer<LoopEvent>, event: LoopEvent, drops: &mut HandoffDrops) {
    if events.push(event).is_err() {
        drops.events += 1;
    }
}
