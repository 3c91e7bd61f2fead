//! `dcm_walking bench`: the figures the controller is judged by, measured in one run of under
//! two minutes, as a table or one JSON object ([`BenchReport`]).
//!
//! In process, without DDS (the calling thread only):
//! * `tick_us` — [`Controller::tick`](crate::core::controller::Controller::tick) alone, closed loop with the core plant
//!   ([`ComPlant`](crate::core::plant::ComPlant), ideal) over a long straight `double` support walk (150 footsteps, some
//!   10⁵ ticks of single and double support), one clock reading around each tick;
//! * `tick_allocations` — allocations per tick, counted by the caller's counting global
//!   allocator ([`BenchOptions::allocations`]: the `dcm_walking` binary installs one),
//!   separately for the ticks that took the clarabel path ([`DistributionMethod::Qp`](crate::core::contact::DistributionMethod::Qp)) and,
//!   as a reference, for the double-support ticks of a short walk with the fast path off;
//! * `replan_us` — [`PlanBuilder::prepare`](crate::core::controller::PlanBuilder::prepare) of a 100-footstep plan (validation and
//!   [`Trajectory::rebuild`](crate::core::planner::Trajectory::rebuild) into a recycled
//!   trajectory);
//! * `qp_us` — [`ContactDistributor::distribute`](crate::core::contact::ContactDistributor::distribute) on the double-support requests of the walk,
//!   replayed in order after each tick on a distributor of the same configuration
//!   (whatever path it takes), with the path counts of its
//!   [`DistributorStats`](crate::core::contact::DistributorStats).
//!
//! Over DDS (every participant `LOCALHOST`, domain [`BenchOptions::domain_id`]): the real
//! `dcm_walking_node` and `mock_estimator` as child processes (the executables next to this
//! one) at 1 kHz with all publishers on; this process subscribes `/diagnostics` and
//! `/dcm/setpoint` and sends the plan with a [`PlanClient`](crate::publish::PlanClient). For a standing window and then a
//! walking one (the plan lasts beyond the window):
//! * `loop` — rate, ticks, missed deadlines: the difference between the node's `/diagnostics`
//!   messages at the window's start and end; jitter (tick start lateness p99) and the largest
//!   lateness as the node reports them at the window's end (the node's histogram covers every
//!   tick since it started; `lateness_max_in_window` says whether the maximum grew in the
//!   window);
//! * `latency_us` — age of the CoM estimate when the setpoint computed from it reaches this
//!   process: (receive time − setpoint stamp) + setpoint `estimate_age`, system clock;
//! * `transport_us` — a bare one-way `PointStamped` between two more participants of this
//!   process at 1 kHz in the same run (receive time − stamp), the floor under `latency_us`;
//! * `cpu_percent` — the node process's utime + stime (`/proc/PID/stat`) over the windows'
//!   wall time, in % of one core; `rss_mb` — its `VmRSS` at the end.
//!
//! Loaded runs (unless `--no-load`): the same windows (shorter, to stay within two minutes)
//! beside two CPU-bound processes (`dcm_walking bench --burn SECONDS`, which stop by
//! themselves), once with `loop_priority:=0` and once with `loop_priority:=50` (`SCHED_FIFO`;
//! whether it was granted is read from `/proc/PID/task/*/stat` of the loop thread and the
//! node's warning).
//!
//! Every child process is stopped (SIGINT, then SIGKILL after [`STOP_TIMEOUT`]) when its guard
//! is dropped, on every exit path; it also gets a parent-death signal, so it cannot outlive a
//! bench that is killed. Ctrl-C ends the bench through the same path.
//!
//! The parts: [`common`] (what `cargo bench --bench walking` shares: plans, quantiles, the
//! machine's load, the timed tick loop), `in_process` (the figures without DDS), `dds` (node,
//! mock estimator and this process's participants), `child` (child processes), `procfs`
//! (`/proc` readers), `report` (the figures' types, the table, the JSON); this module: the
//! options, the run and the budgets.

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};

use crate::ros::context::{DdsConfig, DiscoveryRange};

mod child;
pub mod common;
mod dds;
mod in_process;
mod procfs;
mod report;

pub use child::STOP_TIMEOUT;
pub use common::{straight_plan, Quantiles};
pub use report::{
    to_json, AllocationCount, BenchReport, Budget, DistributionPaths, LatencyParts, LoadedRuns,
    LoopReport, Machine, NodeRun, PerSecondJitter, QpReport, ReplanReport, Scheduling,
    TickAllocations, TickReport, WindowReport,
};

use common::round3;
use dds::{node_run, RunSpec};
use in_process::{clarabel_walk, replan, tick_walk};
use report::utc_now;

/// Footsteps of the timed in-process walk (≈ 10⁵ ticks) and of its quick version.
const WALK_FOOTSTEPS: (usize, usize) = (150, 30);
/// Footsteps of the walk with the fast path off (the clarabel reference).
const CLARABEL_FOOTSTEPS: (usize, usize) = (20, 6);
/// How long prepares are timed (full, quick).
const REPLAN_TIME: (Duration, Duration) = (Duration::from_secs(2), Duration::from_millis(300));
/// The default ROS domain of the bench (when neither `--domain` nor `ROS_DOMAIN_ID` says).
pub const DEFAULT_DOMAIN_ID: u16 = 42;

/// What to run.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Short windows (3 s instead of 20 s) and a shorter in-process walk, for tests.
    pub quick: bool,
    /// Run the loaded runs (two CPU-bound processes beside the node).
    pub load: bool,
    /// ROS domain of every participant (all `LOCALHOST`).
    pub domain_id: u16,
    /// The directory of `dcm_walking_node` and `mock_estimator`.
    pub exe_dir: PathBuf,
    /// The `dcm_walking` executable, run as `bench --burn SECONDS` for the load processes.
    pub burner: PathBuf,
    /// Allocations made by the calling thread so far, from a counting global allocator;
    /// `None`: not counted (reported as such).
    pub allocations: Option<fn() -> u64>,
    /// Print progress lines on stderr.
    pub progress: bool,
}

impl BenchOptions {
    /// Options for the running executable: node and mock estimator next to it, domain from
    /// `domain`, else `ROS_DOMAIN_ID`, else [`DEFAULT_DOMAIN_ID`].
    pub fn for_current_exe(quick: bool, load: bool, domain: Option<u16>) -> Result<BenchOptions> {
        let exe = std::env::current_exe().context("cannot find the running executable")?;
        let exe_dir = exe
            .parent()
            .context("the running executable has no directory")?
            .to_path_buf();
        let domain_id = match domain {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(v) if !v.trim().is_empty() => v
                    .trim()
                    .parse()
                    .with_context(|| format!("ROS_DOMAIN_ID={v:?} is not a domain id"))?,
                _ => DEFAULT_DOMAIN_ID,
            },
        };
        DdsConfig::new(domain_id, DiscoveryRange::Localhost)?;
        Ok(BenchOptions {
            quick,
            load,
            domain_id,
            exe_dir,
            burner: exe,
            allocations: None,
            progress: true,
        })
    }

    fn progress(&self, what: &str) {
        if self.progress {
            eprintln!("bench: {what}");
        }
    }
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn check_interrupted() -> Result<()> {
    if INTERRUPTED.load(Ordering::Relaxed) {
        bail!("interrupted");
    }
    Ok(())
}

/// Spins on one core for `seconds` \[s\] (at most an hour), then returns: the load process of
/// the loaded runs (`dcm_walking bench --burn SECONDS`).
pub fn burn(seconds: f64) {
    let limit = Duration::from_secs_f64(seconds.clamp(0.0, 3600.0));
    let start = Instant::now();
    let mut x = 0u64;
    while start.elapsed() < limit {
        for _ in 0..100_000 {
            x = black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
        }
    }
    black_box(x);
}

/// Runs the bench (see the module documentation).
pub fn run(options: &BenchOptions) -> Result<BenchReport> {
    // Ctrl-C ends the bench through the error path, so every child is stopped.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
    let started = Instant::now();
    let machine = Machine::read();
    let quick = options.quick;
    let pick = |full: usize, short: usize| if quick { short } else { full };

    options.progress("control tick in process (closed loop, core plant)");
    let walk = tick_walk(
        pick(WALK_FOOTSTEPS.0, WALK_FOOTSTEPS.1),
        options.allocations,
    )?;
    options.progress("clarabel reference walk (fast path off)");
    let forced = clarabel_walk(
        pick(CLARABEL_FOOTSTEPS.0, CLARABEL_FOOTSTEPS.1),
        options.allocations,
    )?;
    options.progress("plan preparation");
    let replan_us = replan(
        if quick { REPLAN_TIME.1 } else { REPLAN_TIME.0 },
        options.allocations,
    )?;
    let tick_allocations = TickAllocations {
        counted: options.allocations.is_some(),
        per_tick: walk.fast_path.per_tick,
        fast_path: walk.fast_path,
        clarabel: walk.clarabel,
        clarabel_forced: forced.0,
        clarabel_forced_tick_us: forced.1,
    };
    check_interrupted()?;

    let window = Duration::from_secs(if quick { 3 } else { 20 });
    let loaded_window = Duration::from_secs(if quick { 3 } else { 10 });
    options.progress(&format!(
        "node + mock estimator on domain {} (LOCALHOST): {} s standing, {} s walking, with the transport probe",
        options.domain_id,
        window.as_secs(),
        window.as_secs()
    ));
    let unloaded = node_run(
        options,
        &RunSpec {
            loop_priority: 0,
            window,
            load: false,
            transport: true,
        },
    )?;
    let loaded = if options.load {
        Some(loaded_runs(options, loaded_window)?)
    } else {
        None
    };
    let transport_us = unloaded.transport_us.unwrap_or_default();
    let mut report = BenchReport {
        mode: if quick { "quick" } else { "full" },
        date_utc: utc_now(),
        duration_s: 0.0,
        machine,
        domain_id: options.domain_id,
        window_s: window.as_secs_f64(),
        tick_us: walk.tick,
        tick_allocations,
        replan_us,
        qp_us: walk.qp,
        loop_: unloaded.loop_.clone(),
        latency_us: unloaded.latency_us,
        transport_us,
        cpu_percent: unloaded.cpu_percent,
        rss_mb: unloaded.rss_mb,
        unloaded,
        loaded,
        budgets: Vec::new(),
    };
    report.budgets = budgets(&report);
    report.duration_s = round3(started.elapsed().as_secs_f64());
    Ok(report)
}

/// The two loaded runs, `loop_priority` 0 and 50, of `window`-second windows.
fn loaded_runs(options: &BenchOptions, window: Duration) -> Result<LoadedRuns> {
    let mut runs = Vec::new();
    for priority in [0u8, 50] {
        options.progress(&format!(
            "loaded run, loop_priority:={priority}, two CPU-bound processes, {} s windows",
            window.as_secs()
        ));
        runs.push(node_run(
            options,
            &RunSpec {
                loop_priority: priority,
                window,
                load: true,
                transport: false,
            },
        )?);
    }
    let priority_50 = runs.pop().context("no loaded run")?;
    let priority_0 = runs.pop().context("no loaded run")?;
    Ok(LoadedRuns {
        load_processes: 2,
        window_s: window.as_secs_f64(),
        priority_0,
        priority_50,
    })
}

// ---------------------------------------------------------------------------------------------
// Budgets

fn budget(name: impl Into<String>, value: f64, limit: f64, unit: &'static str) -> Budget {
    Budget {
        name: name.into(),
        value,
        limit,
        unit,
        met: value <= limit,
    }
}

fn loop_budgets(out: &mut Vec<Budget>, prefix: &str, run: &LoopReport) {
    for (window, w) in [("standing", &run.standing), ("walking", &run.walking)] {
        out.push(budget(
            format!("{prefix}deadline misses, {window} {:.0} s", w.seconds),
            w.deadline_misses as f64,
            0.0,
            "",
        ));
    }
    out.push(budget(
        format!("{prefix}loop jitter p99"),
        run.jitter_p99_us,
        100.0,
        "µs",
    ));
}

/// The figures against the budgets of the issue.
fn budgets(r: &BenchReport) -> Vec<Budget> {
    let mut out = vec![
        budget("tick p50", r.tick_us.p50, 5.0, "µs"),
        budget("tick p99", r.tick_us.p99, 30.0, "µs"),
        budget("tick max", r.tick_us.max, 500.0, "µs"),
        budget(
            "allocations per tick (fast path)",
            r.tick_allocations.per_tick,
            0.0,
            "",
        ),
        budget("replan p99 (100 footsteps)", r.replan_us.p99, 20.0, "µs"),
        budget("DS distribution p99", r.qp_us.p99, 30.0, "µs"),
    ];
    loop_budgets(&mut out, "", &r.loop_);
    out.push(budget(
        "latency p50 (≤ transport p50 + 1000 µs)",
        r.latency_us.p50,
        r.transport_us.p50 + 1000.0,
        "µs",
    ));
    out.push(budget("node CPU", r.cpu_percent, 10.0, "%"));
    out.push(budget("node RSS", r.rss_mb, 30.0, "MB"));
    if let Some(l) = &r.loaded {
        loop_budgets(&mut out, "loaded, priority 0: ", &l.priority_0.loop_);
        loop_budgets(&mut out, "loaded, priority 50: ", &l.priority_50.loop_);
    }
    out
}
