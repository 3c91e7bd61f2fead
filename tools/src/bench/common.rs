//! What the two benchmark harnesses share: the `bench` command ([`crate::bench`]) and
//! `cargo bench --bench walking` (`tools/benches/walking.rs`).
//!
//! * plans: [`straight_plan`] (the bench's walks and the plan it sends the node),
//!   [`winding_plan`] (the long 3-D plans of the walking benchmarks), [`plan_duration`];
//! * summaries of timed samples: [`nearest_rank`] and [`Quantiles`];
//! * the machine's load: [`visible_cores`], [`load_average`], [`load_average_field`];
//! * the timed tick loop: [`ClosedLoop`], the controller walking a plan at 1 kHz in closed loop
//!   with the ideal core plant, each tick timed (and its allocations counted) alone.

use std::hint::black_box;
use std::time::{Duration, Instant};

use anyhow::Result;
use serde::Serialize;

use crate::core::contact::DistributionMethod;
use crate::core::controller::{ComEstimate, Controller, ControllerConfig, PlanEvent, Setpoint};
use crate::core::plan::{Footstep, Plan, SupportMode};
use crate::core::plant::{ComPlant, PlantParams};
use crate::core::{Side, Vec3};

/// Control period of the in-process walks \[s\] (1 kHz, `config/dcm_walking.yaml`).
pub const DT: f64 = 1e-3;
/// Mass of the example biped \[kg\] (`ControllerConfig::default`).
pub const MASS: f64 = 36.0;
/// VRP height Δz_vrp \[m\] (`ControllerConfig::default`).
pub const VRP_HEIGHT: f64 = 0.8;

// ---------------------------------------------------------------------------------------------
// Plans

/// A straight `double` support plan of `n` footholds (at least 3) from the default stance
/// (soles at y = ±0.1 m, x = 0): 0.25 m between consecutive footholds along x, 0.7 s per
/// footstep (0.8 s for the first and last), 0.2 s double support, the last foothold beside the
/// one before it.
pub fn straight_plan(n: usize) -> Plan {
    let n = n.max(3);
    let mut footsteps = Vec::with_capacity(n);
    let mut x = 0.0;
    for k in 0..n {
        if k >= 2 && k + 1 < n {
            x += 0.25;
        }
        let side = side_of(k);
        footsteps.push(Footstep {
            side,
            position: Vec3::new(x, lateral_offset(side), 0.0),
            yaw: 0.0,
            duration: footstep_duration(k, n),
            swing_height: None,
        });
    }
    rest_plan(SupportMode::Double, footsteps)
}

/// A `start: rest` plan of `n` footholds in `support` mode: 0.25 m between consecutive
/// footholds along a gently winding heading (±0.3 rad), feet ±0.1 m off the path, a 2 cm stair
/// every fifth foothold (3-D VRPs), the last foothold beside the one before it; footstep
/// durations and double support as in [`straight_plan`].
pub fn winding_plan(support: SupportMode, n: usize) -> Plan {
    let mut footsteps = Vec::with_capacity(n);
    let mut path = Vec3::zeros();
    for k in 0..n {
        let heading = 0.3 * (k as f64 / 10.0).sin();
        if k >= 2 && k + 1 < n {
            path += Vec3::new(heading.cos(), heading.sin(), 0.0) * 0.25;
        }
        if k >= 2 && k % 5 == 0 {
            path.z += 0.02;
        }
        let side = side_of(k);
        let left_axis = Vec3::new(-heading.sin(), heading.cos(), 0.0);
        footsteps.push(Footstep {
            side,
            position: path + left_axis * lateral_offset(side),
            yaw: heading,
            duration: footstep_duration(k, n),
            swing_height: None,
        });
    }
    rest_plan(support, footsteps)
}

/// Left on even footholds, right on odd ones.
fn side_of(k: usize) -> Side {
    if k.is_multiple_of(2) {
        Side::Left
    } else {
        Side::Right
    }
}

/// A sole's offset from the path, to its left \[m\].
fn lateral_offset(side: Side) -> f64 {
    if side == Side::Left {
        0.1
    } else {
        -0.1
    }
}

/// 0.8 s for the first and last of `n` footsteps, 0.7 s for the others.
fn footstep_duration(k: usize, n: usize) -> f64 {
    if k == 0 || k + 1 == n {
        0.8
    } else {
        0.7
    }
}

/// The generated plans' settings around their `footsteps`: start at rest, end between the
/// feet, stance included, 0.2 s double support.
fn rest_plan(support: SupportMode, footsteps: Vec<Footstep>) -> Plan {
    Plan {
        support,
        vrp_height: VRP_HEIGHT,
        initial_com: Vec3::new(0.0, 0.0, VRP_HEIGHT),
        footsteps,
        ..Plan::default()
    }
}

/// Sum of the footstep durations \[s\].
pub fn plan_duration(plan: &Plan) -> f64 {
    plan.footsteps.iter().map(|f| f.duration).sum()
}

// ---------------------------------------------------------------------------------------------
// Summaries

/// The `q`-quantile of `sorted` (ascending) by nearest rank; `None` for no samples.
pub fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    Some(sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1])
}

/// p50 / p99 / max / mean of a set of samples (nearest rank), and how many there were.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Quantiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Number of samples.
    pub samples: u64,
}

impl Quantiles {
    /// Of `samples` (sorted in place), rounded to 3 decimals ([`round3`]); all zero for none.
    pub fn of(samples: &mut [f64]) -> Quantiles {
        if samples.is_empty() {
            return Quantiles::default();
        }
        samples.sort_by(f64::total_cmp);
        let n = samples.len();
        let rank = |q: f64| round3(nearest_rank(samples, q).unwrap_or(0.0));
        Quantiles {
            p50: rank(0.5),
            p99: rank(0.99),
            max: round3(samples[n - 1]),
            mean: round3(samples.iter().sum::<f64>() / n as f64),
            samples: n as u64,
        }
    }
}

/// `x` rounded to 3 decimals (the bench JSON's resolution: 1 ns for µs figures).
pub fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

// ---------------------------------------------------------------------------------------------
// The machine's load

/// CPUs this process may run on (0 if unknown).
pub fn visible_cores() -> usize {
    std::thread::available_parallelism().map_or(0, std::num::NonZero::get)
}

/// The 1-minute load average as `/proc/loadavg` writes it (Linux); `None` elsewhere.
pub fn load_average_field() -> Option<String> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_owned))
}

/// The 1-minute load average; 0 where it cannot be read.
pub fn load_average() -> f64 {
    load_average_field()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0)
}

// ---------------------------------------------------------------------------------------------
// The timed tick loop

/// Whether a tick took a double-support distribution path.
pub fn is_double_support(method: DistributionMethod) -> bool {
    matches!(
        method,
        DistributionMethod::ClosedForm
            | DistributionMethod::ActiveSet { .. }
            | DistributionMethod::Qp { .. }
            | DistributionMethod::Fallback
    )
}

/// The calling thread's allocations so far from `allocations` (a counting global
/// allocator's), 0 without one.
pub fn allocation_counter(allocations: Option<fn() -> u64>) -> impl Fn() -> u64 {
    move || allocations.map_or(0, |f| f())
}

/// How many ticks walking `plan` may take: its duration plus `margin` \[s\], at [`DT`].
pub fn walk_ticks(plan: &Plan, margin: f64) -> usize {
    ((plan_duration(plan) + margin) / DT) as usize
}

/// One tick of [`ClosedLoop::walk`].
#[derive(Clone, Copy, Debug)]
pub struct TimedTick {
    /// Controller (and plant) time of the tick \[s\].
    pub now: f64,
    /// The estimate the tick was given (the plant's measurement).
    pub estimate: ComEstimate,
    /// What the tick computed.
    pub setpoint: Setpoint,
    /// [`Controller::tick`] alone (one clock reading on each side).
    pub tick: Duration,
    /// Allocations in the tick (0 when not counted).
    pub allocations: u64,
    /// [`ComPlant::step`] under the realised force.
    pub plant_step: Duration,
}

impl TimedTick {
    /// The tick's time \[µs\].
    pub fn tick_us(&self) -> f64 {
        self.tick.as_secs_f64() * 1e6
    }
}

/// A controller walking in closed loop with the ideal core plant ([`PlantParams::ideal`] of
/// [`MASS`]), from the default stance.
pub struct ClosedLoop {
    /// The controller.
    pub controller: Controller,
    /// The plant, driven by the realised contact force.
    pub plant: ComPlant,
}

impl std::fmt::Debug for ClosedLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("state", &self.controller.state())
            .field("plant", &self.plant)
            .finish_non_exhaustive()
    }
}

impl ClosedLoop {
    /// A controller of `config` and the plant at rest (CoM at [`VRP_HEIGHT`] above the
    /// origin); one first tick, then `plan` submitted at t = 0 (plan id 1).
    pub fn start(config: ControllerConfig, plan: &Plan) -> Result<ClosedLoop> {
        let mut controller = Controller::new(config)?;
        let plant = ComPlant::new(PlantParams::ideal(MASS), Vec3::new(0.0, 0.0, VRP_HEIGHT))?;
        controller.tick(0.0, Some(&ComEstimate::from(plant.measurement())));
        controller.submit_plan(plan, 1, 0.0)?;
        Ok(ClosedLoop { controller, plant })
    }

    /// Runs at most `max_ticks` ticks at [`DT`], each timed alone (its allocations counted by
    /// `allocations`, the calling thread's count so far, when given), then the plant stepped
    /// under the realised force (commanded minus the distributor's residual), then `each`
    /// called with the tick. Returns whether the plan finished (at the last tick run).
    pub fn walk(
        &mut self,
        max_ticks: usize,
        allocations: Option<fn() -> u64>,
        mut each: impl FnMut(&TimedTick) -> Result<()>,
    ) -> Result<bool> {
        let count = allocation_counter(allocations);
        for _ in 0..max_ticks {
            let now = self.plant.time();
            let estimate = ComEstimate::from(self.plant.measurement());
            let a0 = count();
            let t0 = Instant::now();
            let setpoint = self
                .controller
                .tick(black_box(now), Some(black_box(&estimate)));
            let tick = t0.elapsed();
            let a1 = count();
            let setpoint = *black_box(setpoint);
            let force = setpoint.contact_wrench.force - setpoint.distribution.residual.force;
            let t1 = Instant::now();
            black_box(self.plant.step(black_box(now), DT, black_box(&force)))?;
            let plant_step = t1.elapsed();
            each(&TimedTick {
                now,
                estimate,
                setpoint,
                tick,
                allocations: a1 - a0,
                plant_step,
            })?;
            let finished = setpoint
                .events
                .iter()
                .any(|event| matches!(event, PlanEvent::Finished { .. }));
            if finished {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::plan::PlanLimits;

    #[test]
    fn quantiles_by_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let q = Quantiles::of(&mut v);
        assert_eq!((q.p50, q.p99, q.max, q.samples), (50.0, 99.0, 100.0, 100));
        assert_eq!(Quantiles::of(&mut []).samples, 0);
    }

    #[test]
    fn the_straight_plan_is_valid_and_starts_on_the_default_stance() {
        let plan = straight_plan(150);
        plan.validate(&PlanLimits::default()).unwrap();
        assert_eq!(plan.footsteps[0].position, Vec3::new(0.0, 0.1, 0.0));
        assert_eq!(plan.footsteps[1].position, Vec3::new(0.0, -0.1, 0.0));
        assert!(plan_duration(&plan) / DT > 1e5);
    }
}
