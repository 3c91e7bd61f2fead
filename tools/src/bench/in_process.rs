//! The in-process figures, without DDS (the calling thread only): the timed closed-loop walk
//! (`tick_us`, `qp_us`, `tick_allocations`), the walk with the fast path off (the clarabel
//! reference) and plan preparation (`replan_us`).

use std::hint::black_box;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};

use super::common::{
    allocation_counter, is_double_support, straight_plan, walk_ticks, ClosedLoop, Quantiles,
    TimedTick, VRP_HEIGHT,
};
use super::report::{AllocationCount, DistributionPaths, QpReport, ReplanReport, TickReport};
use crate::core::contact::{ContactDistributor, ContactRequest, DistributionMethod};
use crate::core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerState, PlanBuilder, Walk,
};
use crate::core::guard::FeedbackMode;
use crate::core::Vec3;

/// Calls of `Walk::feet` per walking tick timed together (one alone is near the clock's
/// resolution); the report gives their mean.
pub(super) const FEET_REPEATS: u32 = 8;

/// Footsteps of the plan whose preparation `replan_us` times.
pub(super) const REPLAN_FOOTSTEPS: usize = 100;

/// What the timed walk measured.
pub(super) struct WalkFigures {
    pub(super) tick: TickReport,
    pub(super) qp: QpReport,
    pub(super) fast_path: AllocationCount,
    pub(super) clarabel: AllocationCount,
}

/// The timed closed-loop walk of `footsteps` footholds (after a short untimed one).
pub(super) fn tick_walk(footsteps: usize, allocations: Option<fn() -> u64>) -> Result<WalkFigures> {
    let config = ControllerConfig::default();
    // Warm-up: code, branch predictors and the allocator, not recorded.
    {
        let plan = straight_plan(8);
        let mut walk = ClosedLoop::start(config.clone(), &plan)?;
        walk.walk(walk_ticks(&plan, 0.5), None, |_| Ok(()))?;
    }
    let plan = straight_plan(footsteps);
    let mut walk = ClosedLoop::start(config.clone(), &plan)?;
    let max_ticks = walk_ticks(&plan, 1.0);
    let mut samples = WalkSamples::new(&config, max_ticks, walk.controller.walk().clone())?;
    let finished = walk.walk(max_ticks, allocations, |t| {
        samples.record(t);
        Ok(())
    })?;
    let ctl = &walk.controller;
    if !finished || ctl.state() != ControllerState::Standing {
        bail!("the in-process walk did not finish within its duration plus 1 s");
    }
    if ctl.stats().distribution_errors > 0 {
        bail!(
            "the distributor refused {} ticks of the in-process walk",
            ctl.stats().distribution_errors
        );
    }
    Ok(samples.figures(footsteps))
}

/// The samples of the timed walk, and the distributor that replays its double-support
/// requests.
struct WalkSamples {
    replay: ContactDistributor,
    all: Vec<f64>,
    single: Vec<f64>,
    double: Vec<f64>,
    qp: Vec<f64>,
    feet: Vec<f64>,
    walk: Walk,
    fast_path: AllocationCount,
    clarabel: AllocationCount,
    mismatches: u64,
}

impl WalkSamples {
    /// Room for `ticks` ticks; the replaying distributor of `config`'s distribution.
    fn new(config: &ControllerConfig, ticks: usize, walk: Walk) -> Result<WalkSamples> {
        Ok(WalkSamples {
            replay: ContactDistributor::new(config.distribution, config.foot, config.foot)?,
            all: Vec::with_capacity(ticks),
            single: Vec::with_capacity(ticks),
            double: Vec::with_capacity(ticks),
            qp: Vec::with_capacity(ticks),
            feet: Vec::with_capacity(ticks),
            walk,
            fast_path: AllocationCount::default(),
            clarabel: AllocationCount::default(),
            mismatches: 0,
        })
    }

    fn record(&mut self, t: &TimedTick) {
        let us = t.tick_us();
        self.all.push(us);
        if t.setpoint.state == ControllerState::Walking {
            let sp = &t.setpoint;
            let stance = sp.desired.feet();
            let t1 = Instant::now();
            for _ in 0..FEET_REPEATS {
                black_box(self.walk.feet(black_box(sp.time), &stance));
            }
            self.feet
                .push(t1.elapsed().as_secs_f64() * 1e6 / f64::from(FEET_REPEATS));
        }
        let method = t.setpoint.distribution.method;
        if matches!(method, DistributionMethod::Qp { .. }) {
            self.clarabel.add(t.allocations);
        } else {
            self.fast_path.add(t.allocations);
        }
        if is_double_support(method) {
            self.double.push(us);
            self.replay(t);
        } else {
            self.single.push(us);
        }
    }

    /// Times the distribution of the request the tick distributed, rebuilt from its setpoint
    /// (the CoM fed to the tracking law is the estimate in the closed-loop mode), and checks
    /// that it took the tick's path.
    fn replay(&mut self, t: &TimedTick) {
        let sp = &t.setpoint;
        let d = &sp.desired;
        let request = ContactRequest {
            contact_force: sp.command.contact_force,
            com_position: if sp.feedback == FeedbackMode::Closed {
                t.estimate.com_position
            } else {
                d.com_position
            },
            ecmp: sp.command.ecmp,
            phase: d.phase,
            feet: d.feet(),
        };
        let t1 = Instant::now();
        let replayed = self.replay.distribute(black_box(&request));
        self.qp.push(t1.elapsed().as_secs_f64() * 1e6);
        let method = sp.distribution.method;
        let same = replayed
            .is_ok_and(|r| std::mem::discriminant(&r.method) == std::mem::discriminant(&method));
        if !same {
            self.mismatches += 1;
        }
    }

    fn figures(mut self, footsteps: usize) -> WalkFigures {
        let stats = *self.replay.stats();
        let t = Quantiles::of(&mut self.all);
        let q = Quantiles::of(&mut self.qp);
        let feet = Quantiles::of(&mut self.feet);
        WalkFigures {
            tick: TickReport {
                p50: t.p50,
                p99: t.p99,
                max: t.max,
                mean: t.mean,
                ticks: t.samples,
                footsteps,
                single_support: Quantiles::of(&mut self.single),
                double_support: Quantiles::of(&mut self.double),
                feet_share: if t.mean > 0.0 {
                    feet.mean / t.mean
                } else {
                    0.0
                },
                feet,
            },
            qp: QpReport {
                p50: q.p50,
                p99: q.p99,
                max: q.max,
                mean: q.mean,
                calls: q.samples,
                paths: DistributionPaths {
                    closed_form: stats.closed_form,
                    active_set: stats.active_set,
                    clarabel: stats.solver_calls,
                    fast_path_misses: stats.fast_path_misses,
                    fallbacks: stats.fallbacks,
                },
                replay_mismatches: self.mismatches,
            },
            fast_path: self.fast_path.finish(),
            clarabel: self.clarabel.finish(),
        }
    }
}

/// A walk with the fast path off: allocations and times of its clarabel ticks.
pub(super) fn clarabel_walk(
    footsteps: usize,
    allocations: Option<fn() -> u64>,
) -> Result<(AllocationCount, Quantiles)> {
    let mut config = ControllerConfig::default();
    config.distribution.fast_path = false;
    let plan = straight_plan(footsteps);
    let mut walk = ClosedLoop::start(config, &plan)?;
    let max_ticks = walk_ticks(&plan, 1.0);
    let mut times = Vec::with_capacity(max_ticks);
    let mut counted = AllocationCount::default();
    walk.walk(max_ticks, allocations, |t| {
        if matches!(
            t.setpoint.distribution.method,
            DistributionMethod::Qp { .. }
        ) {
            counted.add(t.allocations);
            times.push(t.tick_us());
        }
        Ok(())
    })?;
    Ok((counted.finish(), Quantiles::of(&mut times)))
}

/// `PlanBuilder::prepare` of a [`REPLAN_FOOTSTEPS`]-footstep plan, timed for `budget`.
pub(super) fn replan(budget: Duration, allocations: Option<fn() -> u64>) -> Result<ReplanReport> {
    let count = allocation_counter(allocations);
    let config = ControllerConfig::default();
    let mut ctl = Controller::new(config.clone())?;
    ctl.tick(
        0.0,
        Some(&ComEstimate {
            time: 0.0,
            com_position: Vec3::new(0.0, 0.0, VRP_HEIGHT),
            com_velocity: Vec3::zeros(),
        }),
    );
    let reference = ctl.plan_reference()?;
    let mut builder = PlanBuilder::new(&config)?;
    let plan = straight_plan(REPLAN_FOOTSTEPS);
    for _ in 0..20 {
        let prepared = builder.prepare_from(&plan, 1, &reference, None, 0.0)?;
        builder.recycle(prepared);
    }
    let mut times = Vec::with_capacity(200_000);
    let mut allocated = 0u64;
    let start = Instant::now();
    while start.elapsed() < budget && times.len() < 200_000 {
        let a0 = count();
        let t0 = Instant::now();
        let prepared = builder.prepare_from(black_box(&plan), 1, &reference, None, 0.0);
        let elapsed = t0.elapsed();
        let a1 = count();
        allocated += a1 - a0;
        builder.recycle(prepared?);
        times.push(elapsed.as_secs_f64() * 1e6);
    }
    let q = Quantiles::of(&mut times);
    Ok(ReplanReport {
        p50: q.p50,
        p99: q.p99,
        max: q.max,
        mean: q.mean,
        samples: q.samples,
        footsteps: REPLAN_FOOTSTEPS,
        allocations_per_call: allocated as f64 / q.samples.max(1) as f64,
    })
}
