//! Benchmarks of the planning and per-tick paths, as a dedicated binary (no criterion, to keep
//! the build light).
//!
//! ```text
//! cargo bench --bench walking               # full run, well under a minute
//! cargo bench --bench walking -- --quick    # a few seconds
//! cargo bench --bench walking -- sample     # only the rows whose name contains "sample"
//! ```
//!
//! Every loop is bounded both in time and in count. Calls much shorter than a microsecond are
//! timed in batches (the `batch` column: calls per clock reading, chosen so that a batch lasts
//! about 1 µs), and the statistics are over the per-call average of each batch; longer calls are
//! timed one by one, so their p99 and max include the scheduling noise of the machine.
//! Inputs cycle through precomputed sets (random times, states, requests) so that branch
//! prediction and caches do not see one repeated call. Inputs and outputs go through
//! [`std::hint::black_box`].
//!
//! Without `--bench` (which `cargo bench` passes), e.g. when built and run by
//! `cargo test --benches`, the quick mode is used.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use dcm_walking::core::contact::{
    ContactDistributor, ContactRequest, DistributionMethod, DistributionParams, FootGeometry,
};
use dcm_walking::core::controller::{ControllerConfig, ControllerState};
use dcm_walking::core::plan::{Plan, PlanLimits, SupportMode};
use dcm_walking::core::planner::Trajectory;
use dcm_walking::core::plant::{splitmix64, ComPlant, PlantParams, Push};
use dcm_walking::core::tracking::{TrackingLaw, TrackingParams};
use dcm_walking::core::{Feet, FootContact, FootPose, SupportPhase, Vec3};
use dcm_walking_tools::bench::common::{
    is_double_support, load_average_field, nearest_rank, plan_duration, visible_cores, walk_ticks,
    winding_plan, ClosedLoop, TimedTick, DT, MASS, VRP_HEIGHT,
};

/// The demo walk of the node (10 footholds, continuous double support).
const WALK_YAML: &str = include_str!("../../config/plans/walk.yaml");

/// Footholds of the long generated plans.
const LONG_PLAN_FOOTSTEPS: usize = 100;
/// Size of the precomputed input sets (a power of two: the index is masked).
const INPUTS: usize = 1024;

/// How long and how often one row may run.
#[derive(Clone, Copy)]
struct Budget {
    /// Wall-clock time of the measured loop (warm-up not included).
    time: Duration,
    /// Warm-up and batch calibration time.
    warmup: Duration,
    /// Largest number of timed samples (batches).
    max_samples: usize,
}

impl Budget {
    fn micro(quick: bool) -> Budget {
        if quick {
            Budget {
                time: Duration::from_millis(150),
                warmup: Duration::from_millis(20),
                max_samples: 20_000,
            }
        } else {
            Budget {
                time: Duration::from_millis(2_500),
                warmup: Duration::from_millis(200),
                max_samples: 1_000_000,
            }
        }
    }
}

/// One line of the table: per-call times \[ns\] of each sample.
struct Row {
    name: String,
    batch: usize,
    calls: u64,
    samples: Vec<f64>,
    note: String,
}

impl Row {
    fn print(&mut self) {
        self.samples.sort_by(f64::total_cmp);
        let s = &self.samples;
        let quantile = |q: f64| nearest_rank(s, q).unwrap_or(f64::NAN);
        println!(
            "{:<50} {:>10} {:>10} {:>10} {:>9} {:>6}  {}",
            self.name,
            fmt_time(quantile(0.5)),
            fmt_time(quantile(0.99)),
            fmt_time(s.last().copied().unwrap_or(f64::NAN)),
            self.calls,
            self.batch,
            self.note
        );
    }
}

fn print_header() {
    println!(
        "{:<50} {:>10} {:>10} {:>10} {:>9} {:>6}  notes",
        "benchmark", "median", "p99", "max", "calls", "batch"
    );
    println!("{}", "-".repeat(114));
}

/// A time in ns, printed in ns below 1 µs and in µs above.
fn fmt_time(ns: f64) -> String {
    if !ns.is_finite() {
        "-".into()
    } else if ns < 1_000.0 {
        format!("{ns:.1} ns")
    } else {
        format!("{:.2} µs", ns / 1_000.0)
    }
}

/// Times `f(i)` for i = 0, 1, 2, ... within `budget`: warm-up, then batches of calls sized to
/// last about 1 µs (at least 1 call), one clock reading per batch.
fn bench(name: &str, budget: Budget, mut f: impl FnMut(usize)) -> Row {
    let mut i = 0usize;
    let warm_start = Instant::now();
    let mut warm_calls = 0u64;
    while warm_start.elapsed() < budget.warmup && warm_calls < 10_000_000 {
        f(i);
        i = i.wrapping_add(1);
        warm_calls += 1;
    }
    let per_call = warm_start.elapsed().as_secs_f64() * 1e9 / warm_calls.max(1) as f64;
    let batch = ((1_000.0 / per_call).ceil() as usize).clamp(1, 10_000);
    let mut samples = Vec::with_capacity(budget.max_samples.min(1 << 20));
    let start = Instant::now();
    while samples.len() < budget.max_samples && start.elapsed() < budget.time {
        let t0 = Instant::now();
        for _ in 0..batch {
            f(i);
            i = i.wrapping_add(1);
        }
        samples.push(t0.elapsed().as_secs_f64() * 1e9 / batch as f64);
    }
    Row {
        name: name.into(),
        batch,
        calls: (samples.len() * batch) as u64,
        samples,
        note: String::new(),
    }
}

/// [`splitmix64`], for reproducible inputs.
struct Rng(u64);

impl Rng {
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (splitmix64(&mut self.0) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }

    fn vec3(&mut self, half: f64) -> Vec3 {
        Vec3::new(
            self.uniform(-half, half),
            self.uniform(-half, half),
            self.uniform(-half, half),
        )
    }
}

fn mode_name(support: SupportMode) -> &'static str {
    match support {
        SupportMode::Single => "single",
        SupportMode::Double => "double",
        SupportMode::HeelToToe => "heel_to_toe",
    }
}

const MODES: [SupportMode; 3] = [
    SupportMode::Single,
    SupportMode::Double,
    SupportMode::HeelToToe,
];

fn tracking_law() -> Result<TrackingLaw, String> {
    TrackingLaw::new(TrackingParams {
        mass: MASS,
        vrp_height: VRP_HEIGHT,
        k_xi: 4.0,
    })
    .map_err(|e| e.to_string())
}

/// The default distributor; `fast_path: false` sends every double-support tick to clarabel.
fn distributor(fast_path: bool) -> Result<ContactDistributor, String> {
    let foot = FootGeometry::new(0.22, 0.12).map_err(|e| e.to_string())?;
    let params = DistributionParams {
        fast_path,
        ..DistributionParams::default()
    };
    ContactDistributor::new(params, foot, foot).map_err(|e| e.to_string())
}

/// The request the controller builds from a desired sample and an estimate.
fn request_for(
    law: &TrackingLaw,
    desired: &dcm_walking::core::TrajectorySample,
    com: &Vec3,
    com_velocity: &Vec3,
) -> ContactRequest {
    let c = law.command(com, com_velocity, &desired.dcm, &desired.dcm_velocity);
    ContactRequest {
        contact_force: c.contact_force,
        com_position: *com,
        ecmp: c.ecmp,
        phase: desired.phase,
        feet: desired.feet(),
    }
}

/// Iteration counts of the QP calls of a row: (min, median, max, mean).
fn iteration_summary(histogram: &[u64]) -> Option<(usize, usize, usize, f64)> {
    let total: u64 = histogram.iter().sum();
    if total == 0 {
        return None;
    }
    let min = histogram.iter().position(|&c| c > 0)?;
    let max = histogram.iter().rposition(|&c| c > 0)?;
    let mut seen = 0;
    let mut median = max;
    for (k, &c) in histogram.iter().enumerate() {
        seen += c;
        if 2 * seen >= total {
            median = k;
            break;
        }
    }
    let mean = histogram
        .iter()
        .enumerate()
        .map(|(k, &c)| k as f64 * c as f64)
        .sum::<f64>()
        / total as f64;
    Some((min, median, max, mean))
}

fn iteration_note(histogram: &[u64]) -> String {
    match iteration_summary(histogram) {
        Some((min, med, max, mean)) => {
            format!("QP iterations min/median/max {min}/{med}/{max}, mean {mean:.1}")
        }
        None => "no QP call".into(),
    }
}

/// One group of rows; an error stops the run with a message.
type Step = fn(&Runner) -> Result<(), String>;

struct Runner {
    quick: bool,
    filter: Option<String>,
}

impl Runner {
    fn wants(&self, name: &str) -> bool {
        self.filter.as_deref().is_none_or(|f| name.contains(f))
    }
}

fn bench_rebuild(r: &Runner) -> Result<(), String> {
    for mode in MODES {
        let name = format!(
            "Trajectory::rebuild {LONG_PLAN_FOOTSTEPS} steps, {}",
            mode_name(mode)
        );
        if !r.wants(&name) {
            continue;
        }
        let plan = winding_plan(mode, LONG_PLAN_FOOTSTEPS);
        plan.validate(&PlanLimits::default())
            .map_err(|e| format!("{name}: generated plan invalid: {e}"))?;
        let mut traj = Trajectory::new(&plan).map_err(|e| e.to_string())?;
        let segments = traj.segments().len();
        let mut failures = 0u64;
        let mut row = bench(&name, Budget::micro(r.quick), |_| {
            if black_box(traj.rebuild(black_box(&plan), None)).is_err() {
                failures += 1;
            }
        });
        if failures > 0 {
            return Err(format!("{name}: {failures} rebuilds failed"));
        }
        row.note = format!(
            "{} phases, {segments} segments, {:.1} s",
            traj.phases().len(),
            traj.duration()
        );
        row.print();
    }
    Ok(())
}

fn bench_sample(r: &Runner) -> Result<(), String> {
    for mode in MODES {
        let name = format!(
            "Trajectory::sample {LONG_PLAN_FOOTSTEPS} steps, {}",
            mode_name(mode)
        );
        if !r.wants(&name) {
            continue;
        }
        let traj =
            Trajectory::new(&winding_plan(mode, LONG_PLAN_FOOTSTEPS)).map_err(|e| e.to_string())?;
        let mut rng = Rng(7);
        let d = traj.duration();
        let times: Vec<f64> = (0..INPUTS).map(|_| rng.uniform(-0.1, d + 0.1)).collect();
        let mut row = bench(&name, Budget::micro(r.quick), |i| {
            black_box(traj.sample(black_box(times[i & (INPUTS - 1)])));
        });
        row.note = format!("random t over the plan, {} segments", traj.segments().len());
        row.print();
    }
    Ok(())
}

fn bench_tracking(r: &Runner) -> Result<(), String> {
    let name = "TrackingLaw::command";
    if !r.wants(name) {
        return Ok(());
    }
    let law = tracking_law()?;
    let mut rng = Rng(11);
    let base = Vec3::new(0.0, 0.0, VRP_HEIGHT);
    let inputs: Vec<[Vec3; 4]> = (0..INPUTS)
        .map(|_| {
            [
                base + rng.vec3(0.05),
                rng.vec3(0.3),
                base + rng.vec3(0.05),
                rng.vec3(0.3),
            ]
        })
        .collect();
    let mut row = bench(name, Budget::micro(r.quick), |i| {
        let [x, v, xi, xi_dot] = &inputs[i & (INPUTS - 1)];
        black_box(law.command(black_box(x), black_box(v), black_box(xi), black_box(xi_dot)));
    });
    row.note = "(2.17a), (2.19)".into();
    row.print();
    Ok(())
}

/// Single-support requests on the left foot: the eCMP `inside` the sole (within 80 % of its
/// half-extents) or 3–12 cm outside its front or side edge.
fn single_support_requests(inside: bool) -> Vec<ContactRequest> {
    let mut rng = Rng(if inside { 21 } else { 22 });
    let stiffness = MASS / (VRP_HEIGHT / dcm_walking::core::GRAVITY);
    (0..INPUTS)
        .map(|_| {
            let foot = FootPose {
                position: Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.0),
                yaw: rng.uniform(-3.0, 3.0),
            };
            let (dx, dy) = if inside {
                (rng.uniform(-0.088, 0.088), rng.uniform(-0.048, 0.048))
            } else if rng.uniform(0.0, 1.0) < 0.5 {
                (0.11 + rng.uniform(0.03, 0.12), rng.uniform(-0.06, 0.06))
            } else {
                (rng.uniform(-0.11, 0.11), -(0.06 + rng.uniform(0.03, 0.12)))
            };
            let ecmp = foot.position + foot.forward() * dx + foot.leftward() * dy;
            let com = ecmp + Vec3::new(rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), 0.8);
            ContactRequest {
                contact_force: (com - ecmp) * stiffness, // (2.8)
                com_position: com,
                ecmp,
                phase: SupportPhase {
                    left: FootContact::Flat,
                    right: FootContact::Swing,
                    transfer: None,
                },
                feet: Feet::new(
                    foot,
                    FootPose {
                        position: foot.position + foot.leftward() * -0.2,
                        yaw: foot.yaw,
                    },
                ),
            }
        })
        .collect()
}

fn bench_single_support(r: &Runner) -> Result<(), String> {
    for (inside, name, expected) in [
        (
            true,
            "ContactDistributor::distribute SS, in cone",
            DistributionMethod::SingleSupportDirect,
        ),
        (
            false,
            "ContactDistributor::distribute SS, projected",
            DistributionMethod::SingleSupportProjected,
        ),
    ] {
        if !r.wants(name) {
            continue;
        }
        let requests = single_support_requests(inside);
        let mut dist = distributor(true)?;
        for q in &requests {
            let d = dist.distribute(q).map_err(|e| format!("{name}: {e}"))?;
            if d.method != expected {
                return Err(format!("{name}: got {:?}, expected {expected:?}", d.method));
            }
        }
        let mut row = bench(name, Budget::micro(r.quick), |i| {
            black_box(dist.distribute(black_box(&requests[i & (INPUTS - 1)]))).ok();
        });
        row.note = if inside {
            "eCMP inside the sole: cone check only".into()
        } else {
            "eCMP 3-12 cm outside: closed-form saturation".into()
        };
        row.print();
    }
    Ok(())
}

/// Double-support requests from the DS windows of `traj`, with the estimate off the desired
/// state by up to 2 cm and 5 cm/s.
fn double_support_requests(law: &TrackingLaw, traj: &Trajectory) -> Vec<ContactRequest> {
    let mut rng = Rng(31);
    let mut out = Vec::with_capacity(INPUTS);
    let mut attempts = 0;
    while out.len() < INPUTS && attempts < 1_000_000 {
        attempts += 1;
        let s = traj.sample(rng.uniform(0.0, traj.duration()));
        if s.phase.transfer.is_none() || s.phase.left == FootContact::Swing {
            continue;
        }
        if s.phase.right == FootContact::Swing {
            continue;
        }
        let com = s.com_position + rng.vec3(0.02);
        let vel = s.com_velocity + rng.vec3(0.05);
        out.push(request_for(law, &s, &com, &vel));
    }
    out
}

/// Double-support distribution on requests from the DS windows of a long plan: the fast path
/// (closed form or active set, clarabel when it cannot serve a tick), then clarabel alone
/// (`fast_path: false`) on the same requests.
fn bench_double_support(r: &Runner) -> Result<(), String> {
    let law = tracking_law()?;
    for mode in [SupportMode::Double, SupportMode::HeelToToe] {
        for fast_path in [true, false] {
            let name = format!(
                "ContactDistributor::distribute DS {}, {}",
                if fast_path { "fast path" } else { "QP" },
                mode_name(mode)
            );
            if !r.wants(&name) {
                continue;
            }
            let traj = Trajectory::new(&winding_plan(mode, LONG_PLAN_FOOTSTEPS))
                .map_err(|e| e.to_string())?;
            let requests = double_support_requests(&law, &traj);
            if requests.len() != INPUTS {
                return Err(format!("{name}: only {} DS requests", requests.len()));
            }
            let mut dist = distributor(fast_path)?;
            let mut histogram = [0u64; 256];
            let mut steps = [0u64; 256];
            let mut fallbacks = 0u64;
            let mut errors = 0u64;
            let saturated = requests
                .iter()
                .filter(|q| dist.distribute(q).is_ok_and(|d| d.saturated))
                .count();
            let budget = Budget::micro(r.quick);
            let mut row = bench(&name, budget, |i| {
                match black_box(dist.distribute(black_box(&requests[i & (INPUTS - 1)]))) {
                    Ok(d) => match d.method {
                        DistributionMethod::Qp { iterations } => {
                            histogram[(iterations as usize).min(255)] += 1;
                        }
                        DistributionMethod::ClosedForm => steps[0] += 1,
                        DistributionMethod::ActiveSet { iterations } => {
                            steps[(iterations as usize).min(255)] += 1;
                        }
                        _ => fallbacks += 1,
                    },
                    Err(_) => errors += 1,
                }
            });
            if errors > 0 {
                return Err(format!("{name}: {errors} requests refused"));
            }
            let stats = dist.stats();
            row.note = if fast_path {
                let max_steps = steps.iter().rposition(|&c| c > 0).unwrap_or(0);
                format!(
                    "closed form {}, active set {} (<= {max_steps} steps), clarabel {} of {} \
                     ticks; {saturated} of {INPUTS} requests saturated; {fallbacks} fallbacks",
                    stats.closed_form,
                    stats.active_set,
                    stats.solver_calls,
                    stats.closed_form + stats.active_set + stats.solver_calls
                )
            } else {
                format!(
                    "{}; {saturated} of {INPUTS} requests saturated; {fallbacks} fallbacks, {} \
                     almost-solved of {} calls",
                    iteration_note(&histogram),
                    stats.almost_solved,
                    stats.solver_calls
                )
            };
            row.print();
        }
    }
    Ok(())
}

/// Per-tick times of closed-loop walks.
struct WalkTimes {
    single: Vec<f64>,
    double: Vec<f64>,
    plant: Vec<f64>,
    histogram: [u64; 256],
    walks: usize,
    closed_form: u64,
    active_set: u64,
    fallbacks: u64,
    distribution_errors: u64,
    worst_final_error: f64,
}

impl WalkTimes {
    /// One tick of a walk: its time by support, its distribution path, the plant step's time.
    fn record(&mut self, t: &TimedTick) {
        let tick_ns = t.tick.as_secs_f64() * 1e9;
        let method = t.setpoint.distribution.method;
        match method {
            DistributionMethod::Qp { iterations } => {
                self.histogram[(iterations as usize).min(255)] += 1;
            }
            DistributionMethod::ClosedForm => self.closed_form += 1,
            DistributionMethod::ActiveSet { .. } => self.active_set += 1,
            DistributionMethod::Fallback => self.fallbacks += 1,
            _ => {}
        }
        if is_double_support(method) {
            self.double.push(tick_ns);
        } else {
            self.single.push(tick_ns);
        }
        self.plant.push(t.plant_step.as_secs_f64() * 1e9);
    }
}

/// Walks `plan` once from its stance with the controller at 1 kHz and the ideal plant driven
/// by the realised contact force (commanded minus the distributor's residual).
fn walk_once(plan: &Plan, times: &mut WalkTimes) -> Result<(), String> {
    let mut walk =
        ClosedLoop::start(ControllerConfig::default(), plan).map_err(|e| e.to_string())?;
    let finished = walk
        .walk(walk_ticks(plan, 1.0), None, |t| {
            times.record(t);
            Ok(())
        })
        .map_err(|e| e.to_string())?;
    let ctl = &walk.controller;
    if !finished || ctl.state() != ControllerState::Standing {
        return Err("walk did not finish within its duration plus 1 s".into());
    }
    let s = walk.plant.true_state();
    let law = ctl.tracking();
    let error = (law.dcm(&s.com_position, &s.com_velocity) - ctl.setpoint().desired.dcm).norm();
    times.worst_final_error = times.worst_final_error.max(error);
    times.distribution_errors += ctl.stats().distribution_errors;
    times.walks += 1;
    Ok(())
}

fn bench_controller(r: &Runner) -> Result<(), String> {
    let names = [
        "Controller::tick walk.yaml, SS ticks",
        "Controller::tick walk.yaml, DS ticks",
        "ComPlant::step in the walk, ideal",
    ];
    if !names.iter().any(|n| r.wants(n)) {
        return Ok(());
    }
    let plan = Plan::from_yaml_str(WALK_YAML).map_err(|e| e.to_string())?;
    let (budget, max_walks) = if r.quick {
        (Duration::from_millis(300), 3)
    } else {
        (Duration::from_secs(10), 500)
    };
    let ticks_per_walk = (plan_duration(&plan) / DT) as usize;
    let capacity = ticks_per_walk * max_walks.min(60);
    let mut times = WalkTimes {
        single: Vec::with_capacity(capacity),
        double: Vec::with_capacity(capacity),
        plant: Vec::with_capacity(capacity),
        histogram: [0; 256],
        walks: 0,
        closed_form: 0,
        active_set: 0,
        fallbacks: 0,
        distribution_errors: 0,
        worst_final_error: 0.0,
    };
    // One warm-up walk, not recorded.
    walk_once(&plan, &mut times)?;
    times.single.clear();
    times.double.clear();
    times.plant.clear();
    times.histogram = [0; 256];
    times.walks = 0;
    times.closed_form = 0;
    times.active_set = 0;
    let start = Instant::now();
    while times.walks < max_walks && start.elapsed() < budget {
        walk_once(&plan, &mut times)?;
    }
    if times.distribution_errors > 0 {
        return Err(format!(
            "{} ticks refused by the distributor",
            times.distribution_errors
        ));
    }
    let walks = times.walks;
    let rows = [
        (
            names[0],
            std::mem::take(&mut times.single),
            format!("{walks} walks of {ticks_per_walk} ticks at 1 kHz, closed loop"),
        ),
        (
            names[1],
            std::mem::take(&mut times.double),
            format!(
                "closed form {}, active set {}, clarabel {} ({}); {} fallbacks",
                times.closed_form,
                times.active_set,
                times.histogram.iter().sum::<u64>(),
                iteration_note(&times.histogram),
                times.fallbacks
            ),
        ),
        (
            names[2],
            std::mem::take(&mut times.plant),
            format!("final |DCM error| <= {:.1e} m", times.worst_final_error),
        ),
    ];
    for (name, samples, note) in rows {
        if r.wants(name) {
            let mut row = Row {
                name: name.into(),
                batch: 1,
                calls: samples.len() as u64,
                samples,
                note,
            };
            row.print();
        }
    }
    Ok(())
}

fn bench_plant(r: &Runner) -> Result<(), String> {
    let name = "ComPlant::step lag+noise+delay+push";
    if !r.wants(name) {
        return Ok(());
    }
    let params = PlantParams {
        force_lag: Some(50.0),
        external_force: Vec3::new(2.0, -1.0, 0.0),
        pushes: vec![Push {
            force: Vec3::new(30.0, 0.0, 0.0),
            start: 0.5,
            duration: 0.1,
        }],
        noise_std_position: 1e-3,
        noise_std_velocity: 1e-2,
        seed: 5,
        delay: 0.005,
        min_step: DT,
        max_step: 0.1,
        ..PlantParams::ideal(MASS)
    };
    let x0 = Vec3::new(0.0, 0.0, VRP_HEIGHT);
    let mut plant = ComPlant::new(params, x0).map_err(|e| e.to_string())?;
    let hold = Vec3::new(0.0, 0.0, MASS * dcm_walking::core::GRAVITY);
    let mut failures = 0u64;
    let mut row = bench(name, Budget::micro(r.quick), |i| {
        // Restart every 10 s of plant time, so the push is crossed now and then.
        if i % 10_000 == 0 && plant.reset(x0).is_err() {
            failures += 1;
        }
        let now = plant.time();
        if black_box(plant.step(now, DT, black_box(&hold))).is_err() {
            failures += 1;
        }
        black_box(plant.measurement());
    });
    if failures > 0 {
        return Err(format!("{name}: {failures} steps failed"));
    }
    row.note = "1 ms step + measurement(), lag 50 1/s, 5 ms delay".into();
    row.print();
    Ok(())
}

fn timer_overhead() -> f64 {
    let n = 100_000;
    let start = Instant::now();
    for _ in 0..n {
        black_box(Instant::now());
    }
    start.elapsed().as_secs_f64() * 1e9 / f64::from(n)
}

fn main() -> ExitCode {
    let mut quick = false;
    let mut bench_flag = false;
    let mut filter = None;
    for arg in std::env::args().skip(1) {
        match arg.as_str() {
            "--quick" => quick = true,
            "--bench" => bench_flag = true,
            "--help" | "-h" => {
                println!("usage: cargo bench --bench walking -- [--quick] [FILTER]");
                return ExitCode::SUCCESS;
            }
            a if a.starts_with('-') => {
                eprintln!("walking bench: unknown option `{a}` (try --help)");
                return ExitCode::from(2);
            }
            a => filter = Some(a.to_string()),
        }
    }
    // Run by `cargo test --benches` (no `--bench`): keep it short.
    let quick = quick || !bench_flag;
    let runner = Runner { quick, filter };
    let cores = visible_cores();
    println!(
        "dcm_walking benchmarks ({} mode, {} profile, {cores} cores visible, load average {}); \
         clock read ≈ {:.0} ns",
        if quick { "quick" } else { "full" },
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        // The 1-minute load average, to tell a quiet machine from a busy one; "?" off Linux.
        load_average_field().unwrap_or_else(|| "?".into()),
        timer_overhead()
    );
    print_header();
    let started = Instant::now();
    let steps: [Step; 7] = [
        bench_rebuild,
        bench_sample,
        bench_tracking,
        bench_single_support,
        bench_double_support,
        bench_controller,
        bench_plant,
    ];
    for step in steps {
        if let Err(e) = step(&runner) {
            eprintln!("walking bench failed: {e}");
            return ExitCode::FAILURE;
        }
    }
    println!("total {:.1} s", started.elapsed().as_secs_f64());
    ExitCode::SUCCESS
}
