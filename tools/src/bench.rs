//! `dcm_walking bench`: the figures the controller is judged by, measured in one run of under
//! two minutes, as a table or one JSON object ([`BenchReport`]).
//!
//! In process, without DDS (the calling thread only):
//! * `tick_us` — [`Controller::tick`] alone, closed loop with the core plant
//!   ([`ComPlant`], ideal) over a long straight `double` support walk (150 footsteps, some
//!   10⁵ ticks of single and double support), one clock reading around each tick;
//! * `tick_allocations` — allocations per tick, counted by the caller's counting global
//!   allocator ([`BenchOptions::allocations`]: the `dcm_walking` binary installs one),
//!   separately for the ticks that took the clarabel path ([`DistributionMethod::Qp`]) and,
//!   as a reference, for the double-support ticks of a short walk with the fast path off;
//! * `replan_us` — [`PlanBuilder::prepare`] of a 100-footstep plan (validation and
//!   [`Trajectory::rebuild`](crate::core::planner::Trajectory::rebuild) into a recycled
//!   trajectory);
//! * `qp_us` — [`ContactDistributor::distribute`] on the double-support requests of the walk,
//!   replayed in order right after each tick on a distributor of the same configuration
//!   (whatever path it takes), with the path counts of its
//!   [`DistributorStats`](crate::core::contact::DistributorStats).
//!
//! Over DDS (every participant `LOCALHOST`, domain [`BenchOptions::domain_id`]): the real
//! `dcm_walking_node` and `mock_estimator` as child processes (the executables next to this
//! one) at 1 kHz with all publishers on; this process subscribes `/diagnostics` and
//! `/dcm/setpoint` and sends the plan with a [`PlanClient`]. For a standing window and then a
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

use std::collections::HashMap;
use std::fmt;
use std::hint::black_box;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use ros2_client::qos::{Durability, History};
use ros2_client::{QosProfile, Subscription};
use serde::Serialize;

use crate::core::contact::{ContactDistributor, ContactRequest, DistributionMethod};
use crate::core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerState, PlanBuilder, PlanEvent,
};
use crate::core::guard::FeedbackMode;
use crate::core::plan::{EndingMode, Footstep, Plan, StanceForm, StartMode, SupportMode};
use crate::core::plant::{ComPlant, PlantParams};
use crate::core::{Side, Vec3};
use crate::publish::{fresh_plan_id, PlanClient};
use crate::ros::context::{dds_context, new_node, DdsConfig, DiscoveryRange};
use crate::ros::msg::{DiagnosticArray, Header, PlanStatus, Point, PointStamped, Setpoint, Time};
use crate::ros::qos::{
    create_publisher, create_subscription, reliable_subscription_qos, stream_publisher_qos,
};
use crate::ros::rate::FixedRate;
use crate::ros::topics;

/// Control period of the in-process walk \[s\] (1 kHz).
const DT: f64 = 1e-3;
/// Mass of the example biped \[kg\] (`ControllerConfig::default`).
const MASS: f64 = 36.0;
/// VRP height \[m\] (`ControllerConfig::default`).
const VRP_HEIGHT: f64 = 0.8;
/// Footsteps of the timed in-process walk (≈ 10⁵ ticks) and of its quick version.
const WALK_FOOTSTEPS: (usize, usize) = (150, 30);
/// Footsteps of the walk with the fast path off (the clarabel reference).
const CLARABEL_FOOTSTEPS: (usize, usize) = (20, 6);
/// Footsteps of the plan whose preparation `replan_us` times.
const REPLAN_FOOTSTEPS: usize = 100;
/// How long prepares are timed (full, quick).
const REPLAN_TIME: (Duration, Duration) = (Duration::from_secs(2), Duration::from_millis(300));
/// Longest wait for a child process to stop after SIGINT before SIGKILL.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest wait for the node and the mock estimator to talk after they start.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// The default ROS domain of the bench (when neither `--domain` nor `ROS_DOMAIN_ID` says).
pub const DEFAULT_DOMAIN_ID: u16 = 42;
/// Topic of the bare transport measurement.
const TRANSPORT_TOPIC: &str = "/dcm_walking_bench/transport";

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
    /// Of `samples` (sorted in place); all zero for none.
    pub fn of(samples: &mut [f64]) -> Quantiles {
        if samples.is_empty() {
            return Quantiles::default();
        }
        samples.sort_by(f64::total_cmp);
        let n = samples.len();
        let rank = |q: f64| round3(samples[((q * n as f64).ceil() as usize).clamp(1, n) - 1]);
        Quantiles {
            p50: rank(0.5),
            p99: rank(0.99),
            max: round3(samples[n - 1]),
            mean: round3(samples.iter().sum::<f64>() / n as f64),
            samples: n as u64,
        }
    }
}

/// `x` rounded to 3 decimals (the JSON's resolution: 1 ns for µs figures).
fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// The machine the figures come from.
#[derive(Clone, Debug, Serialize)]
pub struct Machine {
    /// CPUs this process may run on.
    pub cores: usize,
    /// `model name` of /proc/cpuinfo.
    pub cpu_model: String,
    /// Kernel release.
    pub kernel: String,
    /// 1-minute load average when the bench started.
    pub load_average: f64,
}

impl Machine {
    fn read() -> Machine {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_owned())
            })
            .unwrap_or_else(|| "unknown".into());
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_owned())
            .unwrap_or_else(|_| "unknown".into());
        Machine {
            cores: std::thread::available_parallelism().map_or(0, std::num::NonZero::get),
            cpu_model,
            kernel,
            load_average: load_average(),
        }
    }
}

fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0.0)
}

/// `Controller::tick` alone in the closed-loop walk \[µs\].
#[derive(Clone, Debug, Serialize)]
pub struct TickReport {
    /// Median \[µs\].
    pub p50: f64,
    /// 99th percentile \[µs\].
    pub p99: f64,
    /// Largest \[µs\].
    pub max: f64,
    /// Mean \[µs\].
    pub mean: f64,
    /// Ticks timed.
    pub ticks: u64,
    /// Footsteps of the walk.
    pub footsteps: usize,
    /// Single-support ticks \[µs\].
    pub single_support: Quantiles,
    /// Double-support ticks \[µs\].
    pub double_support: Quantiles,
}

/// Allocations of a set of ticks.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct AllocationCount {
    /// Ticks counted.
    pub ticks: u64,
    /// Allocations (and reallocations) in them.
    pub allocations: u64,
    /// Allocations per tick.
    pub per_tick: f64,
    /// Most allocations in one tick.
    pub max: u64,
}

impl AllocationCount {
    fn add(&mut self, n: u64) {
        self.ticks += 1;
        self.allocations += n;
        self.max = self.max.max(n);
    }

    fn finish(mut self) -> AllocationCount {
        self.per_tick = if self.ticks > 0 {
            self.allocations as f64 / self.ticks as f64
        } else {
            0.0
        };
        self
    }
}

/// Allocations per tick.
#[derive(Clone, Debug, Serialize)]
pub struct TickAllocations {
    /// Whether a counting allocator was there (otherwise every count is 0).
    pub counted: bool,
    /// Allocations per tick on the fast path (every tick of the walk that did not call clarabel).
    pub per_tick: f64,
    /// Those ticks.
    pub fast_path: AllocationCount,
    /// The ticks of the same walk that took the clarabel path (none on a good walk).
    pub clarabel: AllocationCount,
    /// The double-support ticks of a shorter walk with the fast path off (every one calls
    /// clarabel): what a clarabel tick allocates.
    pub clarabel_forced: AllocationCount,
    /// Those ticks' times \[µs\].
    pub clarabel_forced_tick_us: Quantiles,
}

/// `PlanBuilder::prepare` of a 100-footstep plan \[µs\].
#[derive(Clone, Debug, Serialize)]
pub struct ReplanReport {
    /// Median \[µs\].
    pub p50: f64,
    /// 99th percentile \[µs\].
    pub p99: f64,
    /// Largest \[µs\].
    pub max: f64,
    /// Mean \[µs\].
    pub mean: f64,
    /// Prepares timed.
    pub samples: u64,
    /// Footsteps of the plan.
    pub footsteps: usize,
    /// Allocations per prepare (warm builder).
    pub allocations_per_call: f64,
}

/// Paths the double-support distribution took.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DistributionPaths {
    /// Closed form.
    pub closed_form: u64,
    /// Dense active set.
    pub active_set: u64,
    /// Clarabel calls.
    pub clarabel: u64,
    /// Fast path tried and handed to clarabel.
    pub fast_path_misses: u64,
    /// Ratio split fallbacks (clarabel failed).
    pub fallbacks: u64,
}

/// `ContactDistributor::distribute` on the walk's double-support requests \[µs\].
#[derive(Clone, Debug, Serialize)]
pub struct QpReport {
    /// Median \[µs\].
    pub p50: f64,
    /// 99th percentile \[µs\].
    pub p99: f64,
    /// Largest \[µs\].
    pub max: f64,
    /// Mean \[µs\].
    pub mean: f64,
    /// Calls timed.
    pub calls: u64,
    /// Paths taken (the replaying distributor's counters).
    pub paths: DistributionPaths,
    /// Replayed requests whose path differed from the tick's (the request is rebuilt from the
    /// setpoint; 0 expected).
    pub replay_mismatches: u64,
}

/// The node's loop over one window, from its `/diagnostics`.
#[derive(Clone, Debug, Serialize)]
pub struct WindowReport {
    /// Between the two diagnostics messages (their stamps) \[s\].
    pub seconds: f64,
    /// Ticks per second \[Hz\].
    pub rate_hz: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Deadlines skipped.
    pub deadline_misses: u64,
    /// Ticks that began after the next deadline.
    pub overruns: u64,
    /// Tick start lateness p99 as the node reports it at the window's end \[µs\].
    pub jitter_p99_us: f64,
    /// Largest tick start lateness as reported at the window's end \[µs\].
    pub lateness_max_us: f64,
    /// Whether that largest lateness happened in this window (else before it).
    pub lateness_max_in_window: bool,
    /// Per-second jitter: over the node's `/diagnostics` windows inside this window (about one
    /// second each, `window_lateness_*` keys), the median and the largest of their lateness
    /// p99, and the largest lateness in any of them (exact: this window's own maximum) \[µs\].
    pub per_second: PerSecondJitter,
    /// Longest tick work as reported at the window's end \[µs\].
    pub max_tick_us: f64,
    /// Sends lost in the window (all topics).
    pub lost_sends: u64,
    /// Estimates rejected in the window.
    pub estimates_rejected: u64,
    /// Ticks on a stale estimate in the window.
    pub stale_ticks: u64,
    /// The node process's CPU time over the window's wall time \[% of one core\].
    pub cpu_percent: f64,
    /// Non-idle share of all CPUs of the machine over the window, everything included
    /// (`/proc/stat`) \[%\].
    pub machine_busy_percent: f64,
    /// Time the hypervisor ran something else on this machine's CPUs in the window (steal,
    /// summed over the CPUs) \[ms\].
    pub machine_steal_ms: f64,
}

/// The tick start jitter of the node's one-second `/diagnostics` windows inside a bench window.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct PerSecondJitter {
    /// How many one-second windows.
    pub windows: u64,
    /// Median of their lateness p99 \[µs\].
    pub p99_median_us: f64,
    /// Largest of their lateness p99 \[µs\].
    pub p99_max_us: f64,
    /// Largest lateness in any of them \[µs\].
    pub max_us: f64,
}

impl PerSecondJitter {
    /// From the `/diagnostics` messages that end inside the window (not the one that starts
    /// it).
    fn of(messages: &[Diag]) -> Result<PerSecondJitter> {
        let mut p99 = Vec::with_capacity(messages.len());
        let mut max_us: f64 = 0.0;
        for d in messages {
            p99.push(d.f64("window_lateness_p99_us")?);
            max_us = max_us.max(d.f64("window_lateness_max_us")?);
        }
        if p99.is_empty() {
            return Ok(PerSecondJitter::default());
        }
        let q = Quantiles::of(&mut p99);
        Ok(PerSecondJitter {
            windows: q.samples,
            p99_median_us: round3(q.p50),
            p99_max_us: round3(q.max),
            max_us: round3(max_us),
        })
    }
}

/// The node's loop over the standing and walking windows.
#[derive(Clone, Debug, Serialize)]
pub struct LoopReport {
    /// Ticks per second over both windows \[Hz\].
    pub rate_hz: f64,
    /// Ticks in both windows.
    pub ticks: u64,
    /// Deadlines skipped in both windows.
    pub deadline_misses: u64,
    /// Tick start lateness p99 as reported at the end \[µs\].
    pub jitter_p99_us: f64,
    /// Largest tick start lateness as reported at the end \[µs\].
    pub lateness_max_us: f64,
    /// Standing window.
    pub standing: WindowReport,
    /// Walking window.
    pub walking: WindowReport,
}

/// What `SCHED_FIFO` request the loop made and what it got.
#[derive(Clone, Debug, Serialize)]
pub struct Scheduling {
    /// `loop_priority` parameter.
    pub loop_priority: u8,
    /// The loop thread's policy at the end (`SCHED_OTHER`, `SCHED_FIFO`, ...).
    pub policy: String,
    /// Its real-time priority.
    pub rt_priority: u32,
    /// `SCHED_FIFO` with the requested priority was in force (false for priority 0).
    pub sched_fifo_granted: bool,
    /// The node logged that the system refused it.
    pub refusal_logged: bool,
}

/// One run of the node and the mock estimator.
#[derive(Clone, Debug, Serialize)]
pub struct NodeRun {
    /// The scheduling of the loop thread.
    pub scheduling: Scheduling,
    /// Loop figures.
    #[serde(rename = "loop")]
    pub loop_: LoopReport,
    /// Estimate-to-setpoint latency over both windows \[µs\].
    pub latency_us: Quantiles,
    /// Its two parts \[µs\].
    pub latency_parts: LatencyParts,
    /// The node's CPU over both windows \[% of one core\].
    pub cpu_percent: f64,
    /// The node's resident memory at the end \[MB\].
    pub rss_mb: f64,
    /// Bare transport over both windows \[µs\] (unloaded run only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transport_us: Option<Quantiles>,
}

/// The two parts of the estimate-to-setpoint latency.
#[derive(Clone, Debug, Serialize)]
pub struct LatencyParts {
    /// Setpoint stamp (the tick) to its reception here \[µs\].
    pub delivery_us: Quantiles,
    /// The estimate's age at the tick (`estimate_age` of the setpoint) \[µs\].
    pub estimate_age_us: Quantiles,
}

#[derive(Default)]
struct LatencySamples {
    total: Vec<f64>,
    delivery: Vec<f64>,
    estimate_age: Vec<f64>,
}

/// The loaded runs.
#[derive(Clone, Debug, Serialize)]
pub struct LoadedRuns {
    /// CPU-bound processes beside the node.
    pub load_processes: usize,
    /// Length of each window \[s\].
    pub window_s: f64,
    /// Loop on the normal scheduler.
    pub priority_0: NodeRun,
    /// Loop asking for `SCHED_FIFO` 50.
    pub priority_50: NodeRun,
}

/// A figure against its budget.
#[derive(Clone, Debug, Serialize)]
pub struct Budget {
    /// What.
    pub name: String,
    /// Measured.
    pub value: f64,
    /// Largest acceptable.
    pub limit: f64,
    /// Unit of both.
    pub unit: &'static str,
    /// value ≤ limit.
    pub met: bool,
}

/// Everything the bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// `full` or `quick`.
    pub mode: &'static str,
    /// When (UTC, `YYYY-MM-DD HH:MM`).
    pub date_utc: String,
    /// Wall time of the whole bench \[s\].
    pub duration_s: f64,
    /// Where.
    pub machine: Machine,
    /// ROS domain of the DDS runs (discovery `LOCALHOST`).
    pub domain_id: u16,
    /// Length of the unloaded standing and walking windows \[s\].
    pub window_s: f64,
    /// The control tick alone \[µs\].
    pub tick_us: TickReport,
    /// Allocations per tick.
    pub tick_allocations: TickAllocations,
    /// Preparing a 100-footstep plan \[µs\].
    pub replan_us: ReplanReport,
    /// The double-support distribution \[µs\].
    pub qp_us: QpReport,
    /// The node at 1 kHz, unloaded.
    #[serde(rename = "loop")]
    pub loop_: LoopReport,
    /// Estimate-to-setpoint latency, unloaded \[µs\].
    pub latency_us: Quantiles,
    /// Bare one-way DDS transport in the same run \[µs\].
    pub transport_us: Quantiles,
    /// The node's CPU, unloaded \[% of one core\].
    pub cpu_percent: f64,
    /// The node's resident memory at the end of the unloaded run \[MB\].
    pub rss_mb: f64,
    /// The unloaded run in full (scheduling included).
    pub unloaded: NodeRun,
    /// The loaded runs (`null` with `--no-load`).
    pub loaded: Option<LoadedRuns>,
    /// Figures against their budgets.
    pub budgets: Vec<Budget>,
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
        let mut runs = Vec::new();
        for priority in [0u8, 50] {
            options.progress(&format!(
                "loaded run, loop_priority:={priority}, two CPU-bound processes, {} s windows",
                loaded_window.as_secs()
            ));
            runs.push(node_run(
                options,
                &RunSpec {
                    loop_priority: priority,
                    window: loaded_window,
                    load: true,
                    transport: false,
                },
            )?);
        }
        let priority_50 = runs.pop().context("no loaded run")?;
        let priority_0 = runs.pop().context("no loaded run")?;
        Some(LoadedRuns {
            load_processes: 2,
            window_s: loaded_window.as_secs_f64(),
            priority_0,
            priority_50,
        })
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

// ---------------------------------------------------------------------------------------------
// In process

/// A straight `double` support plan of `n` footholds from the default stance (soles at
/// y = ±0.1 m, x = 0): 0.25 m between consecutive footholds along x, 0.7 s per footstep
/// (0.8 s for the first and last), 0.2 s double support, the last foothold beside the one
/// before it.
pub fn straight_plan(n: usize) -> Plan {
    let n = n.max(3);
    let mut footsteps = Vec::with_capacity(n);
    let mut x = 0.0;
    for k in 0..n {
        if k >= 2 && k + 1 < n {
            x += 0.25;
        }
        let side = if k % 2 == 0 { Side::Left } else { Side::Right };
        let y = if side == Side::Left { 0.1 } else { -0.1 };
        footsteps.push(Footstep {
            side,
            position: Vec3::new(x, y, 0.0),
            yaw: 0.0,
            duration: if k == 0 || k + 1 == n { 0.8 } else { 0.7 },
        });
    }
    Plan {
        support: SupportMode::Double,
        start: StartMode::Rest,
        ending: EndingMode::BetweenFeet,
        stance: StanceForm::Included,
        vrp_height: VRP_HEIGHT,
        double_support_duration: 0.2,
        double_support_ratio: 0.5,
        heel_to_toe_ratio: 0.5,
        heel_offset: 0.06,
        toe_offset: 0.08,
        initial_com: Vec3::new(0.0, 0.0, VRP_HEIGHT),
        footsteps,
    }
}

fn plan_duration(plan: &Plan) -> f64 {
    plan.footsteps.iter().map(|f| f.duration).sum()
}

fn is_double_support(method: DistributionMethod) -> bool {
    matches!(
        method,
        DistributionMethod::ClosedForm
            | DistributionMethod::ActiveSet { .. }
            | DistributionMethod::Qp { .. }
            | DistributionMethod::Fallback
    )
}

/// A controller and the ideal plant, the plan submitted at t = 0 after a first tick.
fn start_walk(config: ControllerConfig, plan: &Plan) -> Result<(Controller, ComPlant)> {
    let mut ctl = Controller::new(config)?;
    let plant = ComPlant::new(PlantParams::ideal(MASS), Vec3::new(0.0, 0.0, VRP_HEIGHT))?;
    ctl.tick(0.0, Some(&ComEstimate::from(plant.measurement())));
    ctl.submit_plan(plan, 1, 0.0)?;
    Ok((ctl, plant))
}

/// Closes the loop of one tick: the plant driven by the realised force; true when the plan
/// finished at this tick.
fn step_plant(
    plant: &mut ComPlant,
    now: f64,
    sp: &crate::core::controller::Setpoint,
) -> Result<bool> {
    let force = sp.contact_wrench.force - sp.distribution.residual.force;
    plant.step(now, DT, &force)?;
    Ok(sp
        .events
        .iter()
        .any(|event| matches!(event, PlanEvent::Finished { .. })))
}

struct WalkFigures {
    tick: TickReport,
    qp: QpReport,
    fast_path: AllocationCount,
    clarabel: AllocationCount,
}

fn counter(allocations: Option<fn() -> u64>) -> impl Fn() -> u64 {
    move || allocations.map_or(0, |f| f())
}

/// The timed closed-loop walk of `footsteps` footholds (after a short untimed one).
fn tick_walk(footsteps: usize, allocations: Option<fn() -> u64>) -> Result<WalkFigures> {
    let count = counter(allocations);
    let config = ControllerConfig::default();
    // Warm-up: code, branch predictors and the allocator, not recorded.
    {
        let plan = straight_plan(8);
        let (mut ctl, mut plant) = start_walk(config.clone(), &plan)?;
        for _ in 0..((plan_duration(&plan) + 0.5) / DT) as usize {
            let now = plant.time();
            let sp = *ctl.tick(now, Some(&ComEstimate::from(plant.measurement())));
            if step_plant(&mut plant, now, &sp)? {
                break;
            }
        }
    }
    let plan = straight_plan(footsteps);
    let (mut ctl, mut plant) = start_walk(config.clone(), &plan)?;
    let mut replay = ContactDistributor::new(config.distribution, config.foot, config.foot)?;
    let max_ticks = ((plan_duration(&plan) + 1.0) / DT) as usize;
    let mut all = Vec::with_capacity(max_ticks);
    let mut single = Vec::with_capacity(max_ticks);
    let mut double = Vec::with_capacity(max_ticks);
    let mut qp = Vec::with_capacity(max_ticks);
    let mut fast_path = AllocationCount::default();
    let mut clarabel = AllocationCount::default();
    let mut mismatches = 0u64;
    let mut finished = false;
    for _ in 0..max_ticks {
        let now = plant.time();
        let estimate = ComEstimate::from(plant.measurement());
        let a0 = count();
        let t0 = Instant::now();
        let sp_ref = ctl.tick(black_box(now), Some(black_box(&estimate)));
        let elapsed = t0.elapsed();
        let a1 = count();
        let sp = *sp_ref;
        let us = elapsed.as_secs_f64() * 1e6;
        all.push(us);
        let method = sp.distribution.method;
        if matches!(method, DistributionMethod::Qp { .. }) {
            clarabel.add(a1 - a0);
        } else {
            fast_path.add(a1 - a0);
        }
        if is_double_support(method) {
            double.push(us);
            // The request the tick distributed, rebuilt from its setpoint (the CoM fed to the
            // tracking law is the estimate in the closed-loop mode).
            let d = &sp.desired;
            let request = ContactRequest {
                contact_force: sp.command.contact_force,
                com_position: if sp.feedback == FeedbackMode::Closed {
                    estimate.com_position
                } else {
                    d.com_position
                },
                ecmp: sp.command.ecmp,
                phase: d.phase,
                feet: d.feet(),
            };
            let t1 = Instant::now();
            let replayed = replay.distribute(black_box(&request));
            qp.push(t1.elapsed().as_secs_f64() * 1e6);
            let same = replayed.is_ok_and(|r| {
                std::mem::discriminant(&r.method) == std::mem::discriminant(&method)
            });
            if !same {
                mismatches += 1;
            }
        } else {
            single.push(us);
        }
        if step_plant(&mut plant, now, &sp)? {
            finished = true;
            break;
        }
    }
    if !finished || ctl.state() != ControllerState::Standing {
        bail!("the in-process walk did not finish within its duration plus 1 s");
    }
    if ctl.distribution_errors() > 0 {
        bail!(
            "the distributor refused {} ticks of the in-process walk",
            ctl.distribution_errors()
        );
    }
    let stats = *replay.stats();
    let t = Quantiles::of(&mut all);
    let q = Quantiles::of(&mut qp);
    Ok(WalkFigures {
        tick: TickReport {
            p50: t.p50,
            p99: t.p99,
            max: t.max,
            mean: t.mean,
            ticks: t.samples,
            footsteps,
            single_support: Quantiles::of(&mut single),
            double_support: Quantiles::of(&mut double),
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
            replay_mismatches: mismatches,
        },
        fast_path: fast_path.finish(),
        clarabel: clarabel.finish(),
    })
}

/// A walk with the fast path off: allocations and times of its clarabel ticks.
fn clarabel_walk(
    footsteps: usize,
    allocations: Option<fn() -> u64>,
) -> Result<(AllocationCount, Quantiles)> {
    let count = counter(allocations);
    let mut config = ControllerConfig::default();
    config.distribution.fast_path = false;
    let plan = straight_plan(footsteps);
    let (mut ctl, mut plant) = start_walk(config, &plan)?;
    let max_ticks = ((plan_duration(&plan) + 1.0) / DT) as usize;
    let mut times = Vec::with_capacity(max_ticks);
    let mut counted = AllocationCount::default();
    for _ in 0..max_ticks {
        let now = plant.time();
        let estimate = ComEstimate::from(plant.measurement());
        let a0 = count();
        let t0 = Instant::now();
        let sp_ref = ctl.tick(black_box(now), Some(black_box(&estimate)));
        let elapsed = t0.elapsed();
        let a1 = count();
        let sp = *sp_ref;
        if matches!(sp.distribution.method, DistributionMethod::Qp { .. }) {
            counted.add(a1 - a0);
            times.push(elapsed.as_secs_f64() * 1e6);
        }
        if step_plant(&mut plant, now, &sp)? {
            break;
        }
    }
    Ok((counted.finish(), Quantiles::of(&mut times)))
}

/// `PlanBuilder::prepare` of a 100-footstep plan, timed for `budget`.
fn replan(budget: Duration, allocations: Option<fn() -> u64>) -> Result<ReplanReport> {
    let count = counter(allocations);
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

// ---------------------------------------------------------------------------------------------
// Child processes

/// A child process that is stopped when dropped: SIGINT, then SIGKILL after [`STOP_TIMEOUT`].
/// Its stderr is collected (last 1000 lines).
struct ChildGuard {
    name: String,
    child: Child,
    log: Arc<Mutex<Vec<String>>>,
    reader: Option<JoinHandle<()>>,
}

/// Asks the kernel to send `signal` to this process when its parent thread exits (called in
/// the child between fork and exec).
fn set_parent_death_signal(signal: libc::c_int) -> std::io::Result<()> {
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes an integer signal number and touches no memory.
    let rc = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, signal as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

impl ChildGuard {
    /// Starts `command` (stdin and stdout null, stderr collected); `death_signal` is what the
    /// child gets should this thread die first. Call from the main thread (the signal follows
    /// the thread that forked).
    fn spawn(name: &str, mut command: Command, death_signal: libc::c_int) -> Result<ChildGuard> {
        command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // SAFETY: the closure only calls prctl, which is async-signal-safe, between fork and
        // exec; it allocates nothing and takes no lock.
        unsafe {
            command.pre_exec(move || set_parent_death_signal(death_signal));
        }
        let mut child = command
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        let log = Arc::new(Mutex::new(Vec::new()));
        let reader = child.stderr.take().map(|stderr| {
            let log = Arc::clone(&log);
            std::thread::spawn(move || {
                for line in BufReader::new(stderr).lines() {
                    let Ok(line) = line else { break };
                    if let Ok(mut log) = log.lock() {
                        if log.len() >= 1000 {
                            log.remove(0);
                        }
                        log.push(line);
                    }
                }
            })
        });
        Ok(ChildGuard {
            name: name.to_owned(),
            child,
            log,
            reader,
        })
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if it has exited.
    fn exited(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    fn log_text(&self) -> String {
        self.log.lock().map(|l| l.join("\n")).unwrap_or_default()
    }

    /// Fails when the child has exited, with its status and stderr.
    fn check_running(&mut self) -> Result<()> {
        if let Some(status) = self.exited() {
            bail!(
                "{} exited early ({status}); its stderr:\n{}",
                self.name,
                self.log_text()
            );
        }
        Ok(())
    }

    /// SIGINT, wait up to `timeout`, then SIGKILL; returns the exit status.
    fn stop(&mut self, timeout: Duration) -> Option<ExitStatus> {
        if let Some(status) = self.exited() {
            return Some(status);
        }
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: kill() with a pid of our own unreaped child and a valid signal number.
            unsafe {
                libc::kill(pid, libc::SIGINT);
            }
        }
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Some(status) = self.exited() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        self.stop(STOP_TIMEOUT);
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

/// utime + stime of a process \[s\] (`/proc/PID/stat`).
fn cpu_seconds(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .with_context(|| format!("cannot read /proc/{pid}/stat"))?;
    let fields = stat_fields(&stat).context("malformed /proc/PID/stat")?;
    // Fields 14 (utime) and 15 (stime), counted from 1; `fields` starts at field 3.
    let ticks: u64 = fields
        .get(11)
        .and_then(|u| u.parse::<u64>().ok())
        .zip(fields.get(12).and_then(|s| s.parse::<u64>().ok()))
        .map(|(u, s)| u + s)
        .context("no utime/stime in /proc/PID/stat")?;
    Ok(ticks as f64 / clock_ticks_per_second())
}

/// The fields of a `/proc/.../stat` line after the command name (field 3 on).
fn stat_fields(stat: &str) -> Option<Vec<&str>> {
    let (_, rest) = stat.rsplit_once(')')?;
    Some(rest.split_whitespace().collect())
}

/// VmRSS of a process \[MB\].
fn rss_mb(pid: u32) -> Result<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .with_context(|| format!("cannot read /proc/{pid}/status"))?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .context("no VmRSS in /proc/PID/status")?;
    Ok(kb / 1024.0)
}

/// Policy name and real-time priority of the node's loop thread (`dcm_walking_loop`).
fn loop_thread_scheduling(pid: u32) -> Option<(String, u32)> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    for task in tasks.flatten() {
        let path = task.path();
        let comm = std::fs::read_to_string(path.join("comm")).unwrap_or_default();
        // The kernel keeps 15 characters of a thread name.
        if !comm.trim().starts_with("dcm_walking_loo") {
            continue;
        }
        let stat = std::fs::read_to_string(path.join("stat")).ok()?;
        let fields = stat_fields(&stat)?;
        // Fields 40 (rt_priority) and 41 (policy), counted from 1.
        let rt: u32 = fields.get(37)?.parse().ok()?;
        let policy: i32 = fields.get(38)?.parse().ok()?;
        let name = match policy {
            libc::SCHED_OTHER => "SCHED_OTHER",
            libc::SCHED_FIFO => "SCHED_FIFO",
            libc::SCHED_RR => "SCHED_RR",
            libc::SCHED_BATCH => "SCHED_BATCH",
            libc::SCHED_IDLE => "SCHED_IDLE",
            _ => "other",
        };
        return Some((name.to_owned(), rt));
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Over DDS

struct RunSpec {
    loop_priority: u8,
    window: Duration,
    load: bool,
    transport: bool,
}

/// One `/diagnostics` message of the node: its stamp and values.
#[derive(Clone, Debug)]
struct Diag {
    stamp: f64,
    values: HashMap<String, String>,
    /// When this process had it (for the CPU figure).
    received: Instant,
}

impl Diag {
    fn from_msg(msg: &DiagnosticArray) -> Option<Diag> {
        let status = msg.status.first()?;
        Some(Diag {
            stamp: msg.header.stamp.as_secs_f64(),
            values: status
                .values
                .iter()
                .map(|kv| (kv.key.clone(), kv.value.clone()))
                .collect(),
            received: Instant::now(),
        })
    }

    fn f64(&self, key: &str) -> Result<f64> {
        self.values
            .get(key)
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .with_context(|| format!("/diagnostics has no numeric value {key:?}"))
    }

    fn u64(&self, key: &str) -> Result<u64> {
        self.values
            .get(key)
            .and_then(|v| v.parse::<u64>().ok())
            .with_context(|| format!("/diagnostics has no count {key:?}"))
    }

    fn state(&self) -> &str {
        self.values.get("state").map_or("", String::as_str)
    }
}

/// The machine-wide CPU counters of `/proc/stat` (first line) \[s\]: busy, idle, steal.
#[derive(Clone, Copy, Debug, Default)]
struct MachineCpu {
    busy: f64,
    idle: f64,
    steal: f64,
}

impl MachineCpu {
    fn read() -> MachineCpu {
        let text = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        let v: Vec<f64> = text
            .lines()
            .next()
            .unwrap_or("")
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap_or(0.0))
            .collect();
        let f = |i: usize| v.get(i).copied().unwrap_or(0.0) / clock_ticks_per_second();
        // user nice system idle iowait irq softirq steal
        MachineCpu {
            busy: f(0) + f(1) + f(2) + f(5) + f(6) + f(7),
            idle: f(3) + f(4),
            steal: f(7),
        }
    }

    /// (busy %, steal ms) from `self` to `later`.
    fn since(&self, later: &MachineCpu) -> (f64, f64) {
        let busy = later.busy - self.busy;
        let total = busy + later.idle - self.idle;
        let percent = if total > 0.0 {
            100.0 * busy / total
        } else {
            0.0
        };
        (round3(percent), round3((later.steal - self.steal) * 1e3))
    }
}

fn clock_ticks_per_second() -> f64 {
    // SAFETY: sysconf only reads a configuration value.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as f64
    } else {
        100.0
    }
}

/// The window between two diagnostics messages; `inside` are the messages after `a` up to
/// and including `b`.
fn window_report(
    a: &Diag,
    b: &Diag,
    inside: &[Diag],
    cpu: f64,
    machine: (f64, f64),
) -> Result<WindowReport> {
    let seconds = b.stamp - a.stamp;
    if seconds <= 0.0 {
        bail!("diagnostics stamps do not advance");
    }
    let delta = |key: &str| -> Result<u64> { Ok(b.u64(key)?.saturating_sub(a.u64(key)?)) };
    let ticks = delta("ticks")?;
    let max_a = a.f64("max_lateness_ms")? * 1e3;
    let max_b = b.f64("max_lateness_ms")? * 1e3;
    Ok(WindowReport {
        seconds: round3(seconds),
        rate_hz: round3(ticks as f64 / seconds),
        ticks,
        deadline_misses: delta("missed_deadlines")?,
        overruns: delta("overruns")?,
        jitter_p99_us: b.f64("lateness_p99_us")?,
        lateness_max_us: max_b,
        lateness_max_in_window: max_b > max_a,
        per_second: PerSecondJitter::of(inside)?,
        max_tick_us: b.f64("max_tick_us")?,
        lost_sends: delta("lost_sends")?,
        estimates_rejected: delta("estimates_rejected")?,
        stale_ticks: delta("stale_ticks")?,
        cpu_percent: round3(cpu),
        machine_busy_percent: machine.0,
        machine_steal_ms: machine.1,
    })
}

/// Best effort, volatile, keep last 100: the bench's own readers of the 1 kHz streams (a best
/// effort reader never holds a reliable writer back).
fn probe_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// Seconds from stamp `a` to stamp `b`.
fn seconds_between(a: &Time, b: &Time) -> f64 {
    f64::from(b.sec - a.sec) + (f64::from(b.nanosec) - f64::from(a.nanosec)) * 1e-9
}

/// Phases of a run, for the receiving threads.
const PHASE_NONE: u8 = 0;
const PHASE_STANDING: u8 = 1;
const PHASE_WALKING: u8 = 2;

/// Receives `M` until `stop`, calling `on` with each message and its receive time.
fn receive_until<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    stop: &AtomicBool,
    mut on: impl FnMut(M, Time),
) {
    smol::block_on(async {
        while !stop.load(Ordering::Relaxed) {
            let next = smol::future::or(async { Some(sub.async_take().await) }, async {
                smol::Timer::after(Duration::from_millis(50)).await;
                None
            })
            .await;
            match next {
                Some(Ok((message, _))) => on(message, Time::now()),
                Some(Err(e)) => log::debug!("bench: undecodable sample: {e:?}"),
                None => {}
            }
        }
    });
}

/// Runs the node and the mock estimator (and the load processes) and measures one standing
/// and one walking window.
fn node_run(options: &BenchOptions, spec: &RunSpec) -> Result<NodeRun> {
    let dds = DdsConfig::new(options.domain_id, DiscoveryRange::Localhost)?;
    let ros_env = |command: &mut Command| {
        command
            .env("ROS_DOMAIN_ID", options.domain_id.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("ROS_LOCALHOST_ONLY")
            .env_remove("ROS_STATIC_PEERS")
            .env("RUST_LOG", "info,rustdds=error,ros2_client=error");
    };
    let node_exe = options.exe_dir.join("dcm_walking_node");
    let mock_exe = options.exe_dir.join("mock_estimator");
    for exe in [&node_exe, &mock_exe] {
        if !exe.exists() {
            bail!(
                "{} not found (build every binary: cargo build --release --bins)",
                exe.display()
            );
        }
    }
    let mut command = Command::new(&node_exe);
    command.args([
        "--ros-args".to_owned(),
        "-p".to_owned(),
        format!("loop_priority:={}", spec.loop_priority),
    ]);
    ros_env(&mut command);
    let mut node = ChildGuard::spawn("dcm_walking_node", command, libc::SIGTERM)?;
    let mut command = Command::new(&mock_exe);
    ros_env(&mut command);
    let mut mock = ChildGuard::spawn("mock_estimator", command, libc::SIGTERM)?;

    let context = dds_context(&dds)?;
    let mut probe = new_node(&context, "/", "dcm_walking_bench")?;
    let diagnostics = create_subscription::<DiagnosticArray>(
        &mut probe,
        topics::DIAGNOSTICS,
        reliable_subscription_qos(),
    )?;
    let setpoints = create_subscription::<Setpoint>(&mut probe, topics::SETPOINT, probe_qos())?;
    let client = PlanClient::new(&dds, "dcm_walking_bench_planner", "world")?;
    // The transport probe: a publisher and a subscriber, each a participant of its own.
    let transport = if spec.transport {
        let pub_context = dds_context(&dds)?;
        let mut pub_node = new_node(&pub_context, "/", "dcm_walking_bench_tx")?;
        let publisher = create_publisher::<PointStamped>(
            &mut pub_node,
            TRANSPORT_TOPIC,
            stream_publisher_qos(),
        )?;
        let sub_context = dds_context(&dds)?;
        let mut sub_node = new_node(&sub_context, "/", "dcm_walking_bench_rx")?;
        let subscription =
            create_subscription::<PointStamped>(&mut sub_node, TRANSPORT_TOPIC, probe_qos())?;
        Some((
            publisher,
            subscription,
            pub_node,
            pub_context,
            sub_node,
            sub_context,
        ))
    } else {
        None
    };

    let stop = AtomicBool::new(false);
    let phase = AtomicU8::new(PHASE_NONE);
    let first_setpoint = AtomicBool::new(false);
    let transport_seen = AtomicBool::new(false);
    let mut burners: Vec<ChildGuard> = Vec::new();

    let result = std::thread::scope(|scope| -> Result<(Measured, LatencySamples, Vec<f64>)> {
        let setpoint_thread = scope.spawn(|| {
            let mut parts = LatencySamples::default();
            receive_until(&setpoints, &stop, |s, received| {
                first_setpoint.store(true, Ordering::Relaxed);
                if s.state == Setpoint::STATE_WAITING_FOR_ESTIMATE {
                    return;
                }
                if phase.load(Ordering::Relaxed) != PHASE_NONE {
                    let delivery = seconds_between(&s.header.stamp, &received);
                    parts.total.push((delivery + s.estimate_age) * 1e6);
                    parts.delivery.push(delivery * 1e6);
                    parts.estimate_age.push(s.estimate_age * 1e6);
                }
            });
            parts
        });
        let transport_threads = transport.as_ref().map(|(publisher, subscription, ..)| {
            let tx = scope.spawn(|| {
                let Ok(mut rate) = FixedRate::new(1000.0) else {
                    return;
                };
                while !stop.load(Ordering::Relaxed) {
                    rate.wait();
                    publisher.publish(PointStamped {
                        header: Header {
                            stamp: Time::now(),
                            frame_id: String::new(),
                        },
                        point: Point::default(),
                    });
                }
            });
            let rx = scope.spawn(|| {
                let mut delays: Vec<f64> = Vec::with_capacity(100_000);
                receive_until(subscription, &stop, |m, received| {
                    transport_seen.store(true, Ordering::Relaxed);
                    if phase.load(Ordering::Relaxed) != PHASE_NONE {
                        delays.push(seconds_between(&m.header.stamp, &received) * 1e6);
                    }
                });
                delays
            });
            (tx, rx)
        });
        let measured = measure(
            options,
            spec,
            &mut node,
            &mut mock,
            &mut burners,
            &diagnostics,
            &client,
            &phase,
            &first_setpoint,
            spec.transport.then_some(&transport_seen),
        );
        phase.store(PHASE_NONE, Ordering::Relaxed);
        stop.store(true, Ordering::Relaxed);
        let latencies = setpoint_thread
            .join()
            .map_err(|_| anyhow::anyhow!("the setpoint probe thread panicked"))?;
        let delays = match transport_threads {
            Some((tx, rx)) => {
                let _ = tx.join();
                rx.join()
                    .map_err(|_| anyhow::anyhow!("the transport probe thread panicked"))?
            }
            None => Vec::new(),
        };
        Ok((measured?, latencies, delays))
    });
    drop(burners);
    drop(client);
    drop(transport);
    drop(setpoints);
    drop(diagnostics);
    drop(probe);
    drop(context);
    let node_status = node.stop(STOP_TIMEOUT);
    let node_log = node.log_text();
    drop(mock);
    let (measured, mut latencies, mut delays) = result?;
    if latencies.total.is_empty() {
        bail!("no setpoint reached the bench in the windows");
    }
    if spec.transport && delays.is_empty() {
        bail!("no transport probe message arrived in the windows");
    }
    if node_status.is_none_or(|s| !s.success()) {
        log::warn!("dcm_walking_node stopped with {node_status:?}:\n{node_log}");
    }
    let refusal_logged = node_log.contains("SCHED_FIFO") && node_log.contains("refused");
    let (policy, rt_priority) = measured
        .scheduling
        .clone()
        .unwrap_or_else(|| ("unknown".into(), 0));
    Ok(NodeRun {
        scheduling: Scheduling {
            loop_priority: spec.loop_priority,
            sched_fifo_granted: spec.loop_priority > 0
                && policy == "SCHED_FIFO"
                && rt_priority == u32::from(spec.loop_priority),
            policy,
            rt_priority,
            refusal_logged,
        },
        loop_: measured.loop_,
        latency_us: Quantiles::of(&mut latencies.total),
        latency_parts: LatencyParts {
            delivery_us: Quantiles::of(&mut latencies.delivery),
            estimate_age_us: Quantiles::of(&mut latencies.estimate_age),
        },
        cpu_percent: measured.cpu_percent,
        rss_mb: measured.rss_mb,
        transport_us: spec.transport.then(|| Quantiles::of(&mut delays)),
    })
}

struct Measured {
    loop_: LoopReport,
    cpu_percent: f64,
    rss_mb: f64,
    scheduling: Option<(String, u32)>,
}

/// One measurement window of `window` seconds while the node is in `state` (its
/// `/diagnostics` state name): waits for the first message in that state, sets `phase` for the
/// latency sampler, reads the node's CPU time and the machine's at both ends. Returns the
/// window's report, its wall time and the node's CPU time in it \[s\].
fn measure_window(
    diagnostics: &Subscription<DiagnosticArray>,
    children: &mut [&mut ChildGuard],
    pid: u32,
    (phase, value): (&AtomicU8, u8),
    state: &str,
    window: f64,
) -> Result<(WindowReport, Duration, f64)> {
    let timeout = Duration::from_secs(5);
    drain(diagnostics);
    let mut first = next_diag(diagnostics, children, timeout)?;
    while first.state() != state {
        first = next_diag(diagnostics, children, timeout)?;
    }
    let cpu0 = cpu_seconds(pid)?;
    let machine0 = MachineCpu::read();
    phase.store(value, Ordering::Relaxed);
    let mut inside = Vec::new();
    let last = loop {
        let d = next_diag(diagnostics, children, timeout)?;
        inside.push(d.clone());
        if d.stamp - first.stamp >= window - 0.5 {
            break d;
        }
    };
    let cpu1 = cpu_seconds(pid)?;
    let machine1 = MachineCpu::read();
    phase.store(PHASE_NONE, Ordering::Relaxed);
    if last.state() != state {
        bail!(
            "the node left {state} inside the {state} window ({})",
            last.state()
        );
    }
    let wall = last.received - first.received;
    let cpu = 100.0 * (cpu1 - cpu0) / wall.as_secs_f64();
    Ok((
        window_report(&first, &last, &inside, cpu, machine0.since(&machine1))?,
        wall,
        cpu1 - cpu0,
    ))
}

/// Reads `/diagnostics` until a message comes (at most `timeout`), checking that the children
/// still run.
fn next_diag(
    diagnostics: &Subscription<DiagnosticArray>,
    children: &mut [&mut ChildGuard],
    timeout: Duration,
) -> Result<Diag> {
    let deadline = Instant::now() + timeout;
    loop {
        check_interrupted()?;
        match diagnostics.take() {
            Ok(Some((msg, _))) => {
                if let Some(d) = Diag::from_msg(&msg) {
                    return Ok(d);
                }
            }
            Ok(None) => {}
            Err(e) => log::debug!("bench: undecodable diagnostics: {e:?}"),
        }
        for child in children.iter_mut() {
            child.check_running()?;
        }
        if Instant::now() > deadline {
            bail!("no /diagnostics message within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Drops the `/diagnostics` messages received so far.
fn drain(diagnostics: &Subscription<DiagnosticArray>) {
    while let Ok(Some(_)) = diagnostics.take() {}
}

/// The main thread's part of a run: startup, windows, figures.
#[allow(clippy::too_many_arguments)]
fn measure(
    options: &BenchOptions,
    spec: &RunSpec,
    node: &mut ChildGuard,
    mock: &mut ChildGuard,
    burners: &mut Vec<ChildGuard>,
    diagnostics: &Subscription<DiagnosticArray>,
    client: &PlanClient,
    phase: &AtomicU8,
    first_setpoint: &AtomicBool,
    transport_seen: Option<&AtomicBool>,
) -> Result<Measured> {
    let start = Instant::now();
    // 1. Node and mock estimator talking, this process hearing the setpoints.
    while !first_setpoint.load(Ordering::Relaxed)
        || transport_seen.is_some_and(|t| !t.load(Ordering::Relaxed))
    {
        check_interrupted()?;
        node.check_running()?;
        mock.check_running()?;
        if start.elapsed() > STARTUP_TIMEOUT {
            bail!(
                "no setpoint{} within {STARTUP_TIMEOUT:?} (node and mock estimator on domain {}); node stderr:\n{}",
                if transport_seen.is_some() { " or transport probe message" } else { "" },
                options.domain_id,
                node.log_text()
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    client.wait_for_node(STARTUP_TIMEOUT)?;
    // 2. The load, bounded in time: it stops by itself shortly after the run.
    if spec.load {
        let seconds = 2.0 * spec.window.as_secs_f64() + 20.0;
        for k in 0..2 {
            let mut command = Command::new(&options.burner);
            command.args(["bench", "--burn", &format!("{seconds:.0}")]);
            burners.push(ChildGuard::spawn(
                &format!("load process {k}"),
                command,
                libc::SIGKILL,
            )?);
        }
    }
    let window = spec.window.as_secs_f64();
    // 3. Settle, then the standing window.
    std::thread::sleep(Duration::from_millis(if options.quick {
        500
    } else {
        1000
    }));
    let pid = node.pid();
    let mut children = [node, mock];
    // Windows start at a fresh message, not one queued during the start-up.
    let (standing, standing_wall, standing_cpu) = measure_window(
        diagnostics,
        &mut children,
        pid,
        (phase, PHASE_STANDING),
        "standing",
        window,
    )?;

    // 4. The plan, then the walking window.
    let steps = ((window + 12.0) / 0.7).ceil() as usize + 3;
    let plan = straight_plan(steps);
    let plan_id = fresh_plan_id();
    client.send(&plan, plan_id)?;
    let answer = client.wait_answer(plan_id, Duration::from_secs(10))?;
    if answer.status != PlanStatus::ACCEPTED {
        bail!("the node rejected the bench plan: {}", answer.reason);
    }
    let (walking, walking_wall, walking_cpu) = measure_window(
        diagnostics,
        &mut children,
        pid,
        (phase, PHASE_WALKING),
        "walking",
        window,
    )?;
    let rss = rss_mb(pid)?;
    let scheduling = loop_thread_scheduling(pid);
    let seconds = standing.seconds + walking.seconds;
    let ticks = standing.ticks + walking.ticks;
    let wall = (standing_wall + walking_wall).as_secs_f64();
    Ok(Measured {
        loop_: LoopReport {
            rate_hz: round3(ticks as f64 / seconds),
            ticks,
            deadline_misses: standing.deadline_misses + walking.deadline_misses,
            jitter_p99_us: walking.jitter_p99_us,
            lateness_max_us: walking.lateness_max_us.max(standing.lateness_max_us),
            standing,
            walking,
        },
        cpu_percent: round3(100.0 * (standing_cpu + walking_cpu) / wall),
        rss_mb: round3(rss),
        scheduling,
    })
}

// ---------------------------------------------------------------------------------------------
// Budgets and the table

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

/// "YYYY-MM-DD HH:MM" of the system clock, UTC.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    let (hh, mm) = ((secs % 86_400) / 3600, (secs % 3600) / 60);
    // Days since 1970-01-01 to a civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {hh:02}:{mm:02}")
}

fn verdict(b: &Budget) -> String {
    if b.met {
        "ok".into()
    } else if b.limit > 0.0 {
        format!(
            "MISS by {} {} (×{:.1})",
            fmt_value(b.value - b.limit),
            b.unit,
            b.value / b.limit
        )
    } else {
        format!("MISS by {} {}", fmt_value(b.value - b.limit), b.unit)
    }
}

fn fmt_value(v: f64) -> String {
    if (v == v.round() && v.abs() < 1e9) || v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn write_window(
    f: &mut fmt::Formatter<'_>,
    run: &str,
    name: &str,
    w: &WindowReport,
) -> fmt::Result {
    writeln!(
        f,
        "  {run:<18} {name:<9} {:>5.1} s {:>8.1} Hz {:>7} {:>6} {:>9.0} µs {:>9.0} µs{} {:>6.0} / {:>5.0} / {:>5.0} µs {:>8.0} µs {:>6} {:>6.1} % {:>6.0} % {:>6.0} ms",
        w.seconds,
        w.rate_hz,
        w.ticks,
        w.deadline_misses,
        w.jitter_p99_us,
        w.lateness_max_us,
        if w.lateness_max_in_window { " " } else { "*" },
        w.per_second.p99_median_us,
        w.per_second.p99_max_us,
        w.per_second.max_us,
        w.max_tick_us,
        w.lost_sends,
        w.cpu_percent,
        w.machine_busy_percent,
        w.machine_steal_ms,
    )
}

fn scheduling_text(s: &Scheduling) -> String {
    if s.loop_priority == 0 {
        format!("loop_priority 0: {}", s.policy)
    } else {
        format!(
            "loop_priority {}: {} {} ({})",
            s.loop_priority,
            s.policy,
            s.rt_priority,
            if s.sched_fifo_granted {
                "granted"
            } else if s.refusal_logged {
                "refused, the node logged it"
            } else {
                "not granted"
            }
        )
    }
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.machine;
        writeln!(
            f,
            "dcm_walking bench ({} mode), {} UTC, {:.0} s",
            self.mode, self.date_utc, self.duration_s
        )?;
        writeln!(
            f,
            "machine: {}, {} cores, Linux {}, load average {:.2} at start",
            m.cpu_model, m.cores, m.kernel, m.load_average
        )?;
        writeln!(f)?;
        let t = &self.tick_us;
        writeln!(
            f,
            "in process: Controller::tick, closed loop with ComPlant, {} footsteps (double support), {} ticks",
            t.footsteps, t.ticks
        )?;
        writeln!(
            f,
            "  all ticks      p50 {:>7.2} µs  p99 {:>7.2} µs  max {:>8.1} µs",
            t.p50, t.p99, t.max
        )?;
        for (name, q) in [
            ("single support", &t.single_support),
            ("double support", &t.double_support),
        ] {
            writeln!(
                f,
                "  {name} p50 {:>7.2} µs  p99 {:>7.2} µs  max {:>8.1} µs  ({} ticks)",
                q.p50, q.p99, q.max, q.samples
            )?;
        }
        let a = &self.tick_allocations;
        if a.counted {
            writeln!(
                f,
                "  allocations: {:.3} per fast-path tick ({} in {} ticks, at most {} in one); clarabel ticks of the walk: {} ({} allocations); with the fast path off: {:.0} per clarabel tick ({} ticks, tick p50 {:.0} µs)",
                a.fast_path.per_tick,
                a.fast_path.allocations,
                a.fast_path.ticks,
                a.fast_path.max,
                a.clarabel.ticks,
                a.clarabel.allocations,
                a.clarabel_forced.per_tick,
                a.clarabel_forced.ticks,
                a.clarabel_forced_tick_us.p50
            )?;
        } else {
            writeln!(f, "  allocations: not counted (no counting allocator)")?;
        }
        let q = &self.qp_us;
        writeln!(
            f,
            "  DS distribution p50 {:>6.2} µs  p99 {:>6.2} µs  max {:>7.1} µs  ({} calls: closed form {}, active set {}, clarabel {}, fallbacks {}; {} replay mismatches)",
            q.p50, q.p99, q.max, q.calls, q.paths.closed_form, q.paths.active_set, q.paths.clarabel, q.paths.fallbacks, q.replay_mismatches
        )?;
        let r = &self.replan_us;
        writeln!(
            f,
            "  PlanBuilder::prepare, {} footsteps: p50 {:.2} µs  p99 {:.2} µs  max {:.1} µs  ({} calls, {:.2} allocations each)",
            r.footsteps, r.p50, r.p99, r.max, r.samples, r.allocations_per_call
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "over DDS (LOCALHOST, domain {}): dcm_walking_node + mock_estimator at 1 kHz, all publishers on",
            self.domain_id
        )?;
        writeln!(
            f,
            "  {:<18} {:<9} {:>7} {:>11} {:>7} {:>6} {:>12} {:>13} {:>23} {:>11} {:>6} {:>8} {:>8} {:>9}",
            "run",
            "window",
            "length",
            "rate",
            "ticks",
            "misses",
            "jitter p99",
            "lateness max",
            "1 s: p99 median/max/max",
            "max tick",
            "lost",
            "CPU",
            "machine",
            "steal"
        )?;
        let mut runs = vec![("unloaded", &self.unloaded)];
        if let Some(l) = &self.loaded {
            runs.push(("loaded, prio 0", &l.priority_0));
            runs.push(("loaded, prio 50", &l.priority_50));
        }
        for (name, run) in &runs {
            write_window(f, name, "standing", &run.loop_.standing)?;
            write_window(f, name, "walking", &run.loop_.walking)?;
        }
        writeln!(
            f,
            "  (jitter p99 and lateness max: the node's figures since its start, * when the largest lateness predates the window; 1 s: over the node's one-second /diagnostics windows inside this one, the median and largest of their p99 and their largest lateness; CPU: the node process, % of one core; machine: all CPUs busy, everything included; steal: hypervisor)"
        )?;
        for (name, run) in &runs {
            writeln!(
                f,
                "  {name:<18} latency p50 {:.0} µs p99 {:.0} µs ({} setpoints; tick to here p50 {:.0} µs p99 {:.0} µs, estimate age p50 {:.0} µs p99 {:.0} µs); node CPU {:.1} %, RSS {:.1} MB; {}",
                run.latency_us.p50,
                run.latency_us.p99,
                run.latency_us.samples,
                run.latency_parts.delivery_us.p50,
                run.latency_parts.delivery_us.p99,
                run.latency_parts.estimate_age_us.p50,
                run.latency_parts.estimate_age_us.p99,
                run.cpu_percent,
                run.rss_mb,
                scheduling_text(&run.scheduling)
            )?;
        }
        writeln!(
            f,
            "  bare transport (PointStamped, 1 kHz, same run): p50 {:.0} µs p99 {:.0} µs ({} messages)",
            self.transport_us.p50, self.transport_us.p99, self.transport_us.samples
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<52} {:>12} {:>12}  verdict",
            "budget", "figure", "limit"
        )?;
        for b in &self.budgets {
            writeln!(
                f,
                "{:<52} {:>12} {:>12}  {}",
                b.name,
                format!("{} {}", fmt_value(b.value), b.unit).trim_end(),
                format!("≤ {} {}", fmt_value(b.limit), b.unit).trim_end(),
                verdict(b)
            )?;
        }
        Ok(())
    }
}

/// The bench's JSON, one object.
pub fn to_json(report: &BenchReport) -> Result<String> {
    Ok(serde_json::to_string_pretty(report)?)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        plan.validate(&crate::core::plan::PlanLimits::default())
            .unwrap();
        assert_eq!(plan.footsteps[0].position, Vec3::new(0.0, 0.1, 0.0));
        assert_eq!(plan.footsteps[1].position, Vec3::new(0.0, -0.1, 0.0));
        assert!(plan_duration(&plan) / DT > 1e5);
    }

    #[test]
    fn stat_fields_skip_a_command_name_with_spaces() {
        let line = "12 (a b) S 1 2 3";
        assert_eq!(stat_fields(line).unwrap(), vec!["S", "1", "2", "3"]);
    }

    #[test]
    fn utc_dates() {
        let s = utc_now();
        assert_eq!(s.len(), 16, "{s}");
        assert!(s.starts_with("20"), "{s}");
    }
}
