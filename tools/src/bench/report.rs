//! What the bench reports ([`BenchReport`]): the figures' types (their field names are the
//! JSON keys), the table ([`fmt::Display`]) and the JSON ([`to_json`]).

use std::fmt;

use anyhow::Result;
use serde::Serialize;

use super::common::Quantiles;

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
    /// The feet's part of a walking tick, `Walk::feet` replayed at the tick's time (mean of
    /// 8 calls timed together) \[µs\].
    pub feet: Quantiles,
    /// The feet's share of the tick: mean feet time / mean tick time (dimensionless).
    pub feet_share: f64,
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
    pub(super) fn add(&mut self, n: u64) {
        self.ticks += 1;
        self.allocations += n;
        self.max = self.max.max(n);
    }

    pub(super) fn finish(mut self) -> AllocationCount {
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

/// "YYYY-MM-DD HH:MM" of the system clock, UTC.
pub(super) fn utc_now() -> String {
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

/// One run's latency line: the estimate-to-setpoint latency and its parts, the node's CPU
/// and memory, and the loop thread's scheduling.
fn write_latency(f: &mut fmt::Formatter<'_>, name: &str, run: &NodeRun) -> fmt::Result {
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
        )
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write_heading(f)?;
        writeln!(f)?;
        self.write_in_process(f)?;
        writeln!(f)?;
        self.write_over_dds(f)?;
        writeln!(f)?;
        self.write_budgets(f)
    }
}

impl BenchReport {
    /// Mode, date, duration and machine.
    fn write_heading(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
        Ok(())
    }

    /// The tick, its allocations, the distribution and plan preparation.
    fn write_in_process(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
        writeln!(
            f,
            "  feet (Walk::feet) p50 {:>5.3} µs  p99 {:>5.3} µs  max {:>6.2} µs  ({} walking ticks): {:.1} % of the mean tick",
            t.feet.p50,
            t.feet.p99,
            t.feet.max,
            t.feet.samples,
            100.0 * t.feet_share
        )?;
        self.write_allocations(f)?;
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
        Ok(())
    }

    /// The allocation line of the in-process walk.
    fn write_allocations(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
        Ok(())
    }

    /// The runs' windows as a table, then their latency lines and the bare transport.
    fn write_over_dds(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
            write_latency(f, name, run)?;
        }
        writeln!(
            f,
            "  bare transport (PointStamped, 1 kHz, same run): p50 {:.0} µs p99 {:.0} µs ({} messages)",
            self.transport_us.p50, self.transport_us.p99, self.transport_us.samples
        )?;
        Ok(())
    }

    /// The figures against their budgets, with the verdicts.
    fn write_budgets(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
    fn utc_dates() {
        let s = utc_now();
        assert_eq!(s.len(), 16, "{s}");
        assert!(s.starts_with("20"), "{s}");
    }
}
