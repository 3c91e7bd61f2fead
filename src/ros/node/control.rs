//! The control loop thread and the wiring of the node's three threads ([`run_threads`]).
//!
//! The loop only ticks: every value it exchanges with the DDS threads goes through a
//! single-producer single-consumer ring (`rtrb`, wait-free, allocated before the loop
//! starts). It never allocates, frees, locks, blocks or calls DDS; plans arrive boxed and go
//! back to the receiving thread to be recycled there.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rtrb::{Consumer, Producer};

use crate::core::controller::{
    Controller, ControllerState, PlanBuilder, PlanEvent, PlanReference, PlanRefusal, Setpoint,
    Tuning,
};
use crate::core::health::LoopStats;
use crate::ros::msg::Time;
use crate::ros::rate::{set_realtime_priority, set_timer_slack, FixedRate, PhaseLock};
use crate::ros::rosout::RosoutHandle;

use super::handoff::{connect, HandoffDrops, LoopEvent, LoopRings, Received, Snapshot};
use super::io::{self, inbound, outbound, Endpoints, InboundCounts};
use super::{NodeConfig, NodeError, NodeReport, TopicStats};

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
    let initial = Snapshot::of(&controller, LoopStats::default(), Time::default());
    let (loop_rings, inbound_rings, outbound_rings) =
        connect(&initial, services.tuning, services.stance_tolerances);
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
        let published = published.map_err(|_| NodeError::ThreadPanicked {
            name: "dcm_walking_out",
        })?;
        Ok(node_report(&snapshot, &counts, published))
    })
}

/// The node's report from the loop's final snapshot, the receiving thread's counts and the
/// publishing thread's (per-topic counts, plans answered `ACCEPTED` and `REJECTED`).
fn node_report(
    snapshot: &Snapshot,
    counts: &InboundCounts,
    (publishers, accepted, rejected): (Vec<TopicStats>, u64, u64),
) -> NodeReport {
    NodeReport {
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
        controller: snapshot.controller,
        final_state: snapshot.state,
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
    configure_loop_thread(config);
    // Validated by `run`.
    let Ok(mut rate) = FixedRate::starting_at(config.rate, start) else {
        let snapshot = Box::new(Snapshot::of(
            &controller,
            LoopStats::default(),
            Time::default(),
        ));
        return (controller, snapshot);
    };
    let lock = phase_lock(&rate, config);
    let mut counts = LoopCounts::default();
    let mut gate = controller.plan_reference();
    let _ = rings.reference.push(gate.clone());
    let diagnostics_every = (config.rate.round() as u64).max(1);
    let mut last_period = 0;
    while !shutdown.load(Ordering::Relaxed) {
        let tick = rate.wait();
        let began = Instant::now();
        let now = began.duration_since(start).as_secs_f64();
        let stamp = Time::from_secs_f64(io::system_seconds());
        apply_tuning(&mut controller, &mut rings);
        let received = newest_estimate(&mut rings, &mut counts);
        let estimate = received.map(|r| r.estimate);
        take_plan(&mut controller, &mut rings, now, stamp, &mut counts.drops);
        let setpoint = *controller.tick(now, estimate.as_ref());
        pass_on(
            &controller,
            &setpoint,
            stamp,
            &mut gate,
            &mut rings,
            &mut counts,
        );
        let period = tick.index / diagnostics_every;
        if period != last_period {
            last_period = period;
            send_snapshot(&controller, stamp, &mut rings, &mut counts);
        }
        publisher.unpark();
        if let (Some(lock), Some(r)) = (&lock, &received) {
            rate.shift(lock.correction(tick.deadline, r.at));
        }
        let work = began.elapsed().as_secs_f64();
        counts
            .timing
            .record(tick.lateness.as_secs_f64(), tick.skipped, work);
    }
    let mut last = Box::new(Snapshot::of(
        &controller,
        counts.timing.clone(),
        Time::default(),
    ));
    counts.fill(&mut last);
    (controller, last)
}

/// What the loop counts itself, on its own stack (nothing is allocated).
#[derive(Debug, Default)]
struct LoopCounts {
    /// Tick timing.
    timing: LoopStats,
    /// What the loop's hand-offs dropped.
    drops: HandoffDrops,
    /// Setpoints produced.
    published_ticks: u64,
    /// Estimates taken from the ring.
    estimates_used: u64,
}

impl LoopCounts {
    /// Writes the loop's own counts into `snapshot`.
    #[inline]
    fn fill(&self, snapshot: &mut Snapshot) {
        snapshot.published_ticks = self.published_ticks;
        snapshot.estimates_used = self.estimates_used;
        snapshot.drops = self.drops;
    }
}

/// Before the first tick: `SCHED_FIFO` at `loop_priority` if asked for, and a 1 µs timer
/// slack; a refusal is logged and the loop runs on.
fn configure_loop_thread(config: &NodeConfig) {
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
}

/// The lock of the loop's phase onto the estimates, `estimate_lead` after each; `None` (free
/// phase) when the lead is 0 or the clock's period refuses it (logged).
fn phase_lock(rate: &FixedRate, config: &NodeConfig) -> Option<PhaseLock> {
    // Checked by `NodeConfig::from_parameters` against 1/rate; the clock's period is that
    // rounded to whole nanoseconds.
    match PhaseLock::new(rate.period().as_secs_f64(), config.estimate_lead) {
        Ok(lock) => lock,
        Err(e) => {
            log::warn!("loop phase left free: {e}");
            None
        }
    }
}

/// Applies the gains and limits set through the parameter services since the last tick.
#[inline]
fn apply_tuning(controller: &mut Controller, rings: &mut LoopRings) {
    // Validated by the parameter service exactly as `retune` validates, so it is taken;
    // a refusal would change nothing.
    while let Ok(tuning) = rings.tuning.pop() {
        let _ = controller.retune(&tuning);
    }
}

/// The newest estimate in the ring (the older ones are dropped), counted.
#[inline]
fn newest_estimate(rings: &mut LoopRings, counts: &mut LoopCounts) -> Option<Received> {
    let mut received = None;
    while let Ok(r) = rings.estimates.pop() {
        received = Some(r);
        counts.estimates_used += 1;
    }
    received
}

/// Accepts at most one prepared plan at controller time `now` \[s\], reports it accepted or
/// refused, and hands the box back to the receiving thread.
#[inline]
fn take_plan(
    controller: &mut Controller,
    rings: &mut LoopRings,
    now: f64,
    stamp: Time,
    drops: &mut HandoffDrops,
) {
    let Ok(mut plan) = rings.plans.pop() else {
        return;
    };
    let plan_id = plan.plan_id();
    let event = match controller.accept(&mut plan, now) {
        Ok(()) => LoopEvent::Accepted { plan_id, stamp },
        Err(error) => LoopEvent::Refused {
            plan_id,
            error,
            stamp,
        },
    };
    push_event(&mut rings.events, event, drops);
    // SPENT_RING holds every plan in flight, so this cannot fail; if it ever did, the
    // box would be freed here, which is only slow, not wrong.
    let _ = rings.spent.push(plan);
}

/// Passes on what the tick made: its plan events, the plan reference when it changed (`gate`
/// is the last one passed on) and the setpoint (once an estimate has arrived).
#[inline]
fn pass_on(
    controller: &Controller,
    setpoint: &Setpoint,
    stamp: Time,
    gate: &mut Result<PlanReference, PlanRefusal>,
    rings: &mut LoopRings,
    counts: &mut LoopCounts,
) {
    for event in setpoint.events.iter() {
        let event = match event {
            PlanEvent::Started { plan_id } => LoopEvent::Started { plan_id, stamp },
            PlanEvent::Finished { plan_id } => LoopEvent::Finished { plan_id, stamp },
            PlanEvent::Replaced { plan_id } => LoopEvent::Replaced { plan_id, stamp },
            PlanEvent::Dropped { plan_id } => LoopEvent::Dropped { plan_id, stamp },
        };
        push_event(&mut rings.events, event, &mut counts.drops);
    }
    let reference = controller.plan_reference();
    if reference != *gate {
        *gate = reference;
        let _ = rings.reference.push(gate.clone());
    }
    if setpoint.state != ControllerState::WaitingForEstimate {
        counts.published_ticks += 1;
        if rings.setpoints.push((*setpoint, stamp)).is_err() {
            counts.drops.setpoints += 1;
        }
    }
}

/// Fills a recycled snapshot box and passes it to the publishing thread; the timing window
/// restarts once it is on its way.
fn send_snapshot(
    controller: &Controller,
    stamp: Time,
    rings: &mut LoopRings,
    counts: &mut LoopCounts,
) {
    while let Ok(back) = rings.snapshot_returns.pop() {
        rings.snapshot_boxes.push(back);
    }
    if let Some(mut snapshot) = rings.snapshot_boxes.pop() {
        // Overwritten in place: the histogram is copied, nothing is allocated.
        *snapshot = Snapshot::of(controller, counts.timing.clone(), stamp);
        counts.fill(&mut snapshot);
        // The window of the next snapshot starts once this one is on its way (a
        // snapshot that could not be passed on leaves its ticks to the next one).
        match rings.snapshots.push(snapshot) {
            Ok(()) => counts.timing.start_window(),
            Err(rtrb::PushError::Full(back)) => rings.snapshot_boxes.push(back),
        }
    }
}

#[inline]
fn push_event(events: &mut Producer<LoopEvent>, event: LoopEvent, drops: &mut HandoffDrops) {
    if events.push(event).is_err() {
        drops.events += 1;
    }
}
