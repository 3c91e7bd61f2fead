//! The control loop's statistics and health rules (what `/diagnostics` says), kept pure so
//! they are tested here; the node only reads the clock and publishes.
//!
//! * [`LoopStats`] — ticks, overruns, missed deadlines and the distribution of the tick start
//!   lateness (a fixed histogram: 1 µs bins up to 1 ms, 10 µs bins up to 10 ms), from which
//!   percentiles are read without allocating ([`TickStats`]); since the loop started and
//!   since the last [`LoopStats::start_window`] (the node starts one per `/diagnostics`
//!   message, so each message says what the last second was like, not only the whole run).
//!   Recording and starting a window neither allocate nor take longer than a copy of the
//!   histogram.
//! * [`assess`] — the level (`OK` / `WARN` / `ERROR`) and message of one diagnostics period
//!   from the counters now and one period ago:
//!   1. `ERROR` when in the period the DCM error was beyond what any VRP in the support can
//!      reduce ([`crate::guard::dcm_error_beyond_support`]: only a step can catch the robot;
//!      said first, also in the fault mode, whose estimates it may be), while the feedback
//!      runs in the fault mode (the estimate is stale: [`crate::guard::FeedbackBlend`]), or
//!      when the output guard replaced a setpoint in the period;
//!   2. `WARN` while waiting for the first estimate;
//!   3. `WARN` when, in the period, a deadline was missed, a send was lost, the contact
//!      distribution fell back, or an estimate was rejected;
//!   4. `OK` otherwise.

use std::fmt;

use crate::controller::ControllerStats;
use crate::guard::FeedbackMode;

/// Bins of 1 µs below this \[µs\].
const FINE_LIMIT_US: usize = 1000;
/// Bins of 10 µs below this \[µs\]; later ticks go to one overflow bin.
const COARSE_LIMIT_US: usize = 10_000;
const COARSE_BIN_US: usize = 10;
const BINS: usize = FINE_LIMIT_US + (COARSE_LIMIT_US - FINE_LIMIT_US) / COARSE_BIN_US + 1;

/// Timing statistics of a fixed-rate loop: since it started ([`LoopStats::total`]) and over
/// the current window ([`LoopStats::window`]). Recording does not allocate.
#[derive(Clone, Debug, Default)]
pub struct LoopStats {
    total: TickStats,
    window: TickStats,
}

/// Timing statistics of a run of ticks: the loop's since it started, or one window of it
/// (the ticks recorded since the last [`LoopStats::start_window`]).
#[derive(Clone, Debug)]
pub struct TickStats {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that began after the next tick's deadline.
    pub overruns: u64,
    /// Deadlines skipped because of overruns.
    pub missed_deadlines: u64,
    /// Largest tick start lateness \[s\] (exact, not binned).
    pub max_lateness: f64,
    /// Largest time one tick's work took \[s\].
    pub max_work: f64,
    histogram: [u32; BINS],
}

impl Default for TickStats {
    fn default() -> Self {
        TickStats {
            ticks: 0,
            overruns: 0,
            missed_deadlines: 0,
            max_lateness: 0.0,
            max_work: 0.0,
            histogram: [0; BINS],
        }
    }
}

/// What one window says about the loop's start-time jitter, in seconds: what `/diagnostics`
/// publishes for the last period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowSummary {
    /// Ticks in the window.
    pub ticks: u64,
    /// Median tick start lateness \[s\] (upper edge of its histogram bin, see
    /// [`TickStats::lateness_quantile`]).
    pub lateness_p50: f64,
    /// 99th percentile of the tick start lateness \[s\] (the same resolution).
    pub lateness_p99: f64,
    /// Largest tick start lateness \[s\] (exact).
    pub lateness_max: f64,
    /// Deadlines skipped in the window.
    pub missed_deadlines: u64,
    /// Ticks of the window that overran.
    pub overruns: u64,
    /// Longest tick's work in the window \[s\].
    pub max_work: f64,
}

fn bin(seconds: f64) -> usize {
    let us = (seconds.max(0.0) * 1e6) as usize;
    if us < FINE_LIMIT_US {
        us
    } else if us < COARSE_LIMIT_US {
        FINE_LIMIT_US + (us - FINE_LIMIT_US) / COARSE_BIN_US
    } else {
        BINS - 1
    }
}

/// Upper edge \[s\] of a bin.
fn bin_upper(index: usize) -> f64 {
    let us = if index < FINE_LIMIT_US {
        index + 1
    } else {
        FINE_LIMIT_US + (index - FINE_LIMIT_US + 1) * COARSE_BIN_US
    };
    us as f64 * 1e-6
}

/// The `q`-quantile of the values counted in `histogram`, whose largest is `max` \[s\].
fn quantile(histogram: &[u32; BINS], max: f64, q: f64) -> f64 {
    let total: u64 = histogram.iter().map(|&c| u64::from(c)).sum();
    if total == 0 {
        return 0.0;
    }
    let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
    let mut seen = 0u64;
    for (i, &c) in histogram.iter().enumerate() {
        seen += u64::from(c);
        if seen >= rank {
            // Every recorded value is ≥ its bin's lower edge and ≤ the maximum.
            return bin_upper(i).min(max);
        }
    }
    max
}

impl TickStats {
    fn record(&mut self, lateness: f64, skipped: u64, work: f64, bin: usize) {
        self.ticks += 1;
        if skipped > 0 {
            self.overruns += 1;
            self.missed_deadlines += skipped;
        }
        self.max_lateness = self.max_lateness.max(lateness);
        self.max_work = self.max_work.max(work);
        if let Some(count) = self.histogram.get_mut(bin) {
            *count = count.saturating_add(1);
        }
    }

    /// The `q`-quantile (0 ≤ q ≤ 1) of the start lateness of these ticks \[s\]: the upper
    /// edge of its bin (1 µs resolution below 1 ms, 10 µs below 10 ms), at most
    /// `max_lateness`. 0 when there is no tick.
    pub fn lateness_quantile(&self, q: f64) -> f64 {
        quantile(&self.histogram, self.max_lateness, q)
    }

    /// p50, p99 and maximum of the start lateness, misses and overruns of these ticks.
    pub fn summary(&self) -> WindowSummary {
        WindowSummary {
            ticks: self.ticks,
            lateness_p50: self.lateness_quantile(0.5),
            lateness_p99: self.lateness_quantile(0.99),
            lateness_max: self.max_lateness,
            missed_deadlines: self.missed_deadlines,
            overruns: self.overruns,
            max_work: self.max_work,
        }
    }
}

impl LoopStats {
    /// Records one tick that started `lateness` \[s\] after its deadline, after `skipped`
    /// deadlines had to be skipped, and whose work took `work` \[s\]: in the totals and in the
    /// current window.
    pub fn record(&mut self, lateness: f64, skipped: u64, work: f64) {
        let i = bin(lateness);
        self.total.record(lateness, skipped, work, i);
        self.window.record(lateness, skipped, work, i);
    }

    /// Every tick since the loop started.
    pub fn total(&self) -> &TickStats {
        &self.total
    }

    /// The current window: the ticks since the last [`LoopStats::start_window`].
    pub fn window(&self) -> &TickStats {
        &self.window
    }

    /// Ends the current window and starts an empty one; the totals are kept. In place: no
    /// allocation.
    pub fn start_window(&mut self) {
        let w = &mut self.window;
        w.ticks = 0;
        w.overruns = 0;
        w.missed_deadlines = 0;
        w.max_lateness = 0.0;
        w.max_work = 0.0;
        w.histogram.fill(0);
    }
}

/// Severity, as `diagnostic_msgs/DiagnosticStatus` levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Everything as it should be.
    Ok,
    /// Degraded: something was lost or late in the period, or the node waits for input.
    Warn,
    /// The setpoints are not the normal closed-loop ones.
    Error,
}

impl Level {
    /// Lower-case name of the `diagnostic_msgs/DiagnosticStatus` level: "ok", "warn" or
    /// "error".
    pub const fn as_str(self) -> &'static str {
        match self {
            Level::Ok => "ok",
            Level::Warn => "warn",
            Level::Error => "error",
        }
    }
}

/// Monotonic counters the health rules compare across one period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HealthCounters {
    /// Loop overruns.
    pub overruns: u64,
    /// Setpoint or status sends lost (window full or failed, or the hand-off full).
    pub lost_sends: u64,
    /// Contact-distribution fallbacks.
    pub solver_fallbacks: u64,
    /// Ticks on a stale estimate.
    pub stale_ticks: u64,
    /// Estimates rejected (any reason).
    pub estimate_rejections: u64,
    /// Setpoints the output guard replaced.
    pub guard_interventions: u64,
    /// Ticks whose DCM error was beyond what the support can take back.
    pub beyond_support_ticks: u64,
}

impl HealthCounters {
    /// The counters the rules read: the loop's `overruns`, the node's `lost_sends`, and the
    /// rest from the controller's `stats`.
    pub fn new(overruns: u64, lost_sends: u64, stats: &ControllerStats) -> HealthCounters {
        HealthCounters {
            overruns,
            lost_sends,
            solver_fallbacks: stats.distribution.fallbacks,
            stale_ticks: stats.stale_ticks,
            estimate_rejections: stats.estimate_rejections.total(),
            guard_interventions: stats.guard_interventions,
            beyond_support_ticks: stats.beyond_support_ticks,
        }
    }
}

/// The state the health rules look at.
#[derive(Clone, Copy, Debug)]
pub struct HealthInput {
    /// No estimate has arrived yet.
    pub waiting_for_estimate: bool,
    /// How the last tick used the estimate.
    pub feedback: FeedbackMode,
    /// Age of the last accepted estimate at the last tick \[s\].
    pub estimate_age: f64,
    /// The age above which an estimate is stale \[s\].
    pub max_estimate_age: f64,
    /// Counters now.
    pub now: HealthCounters,
    /// Counters one period ago.
    pub before: HealthCounters,
}

/// Why the level is what it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reason {
    /// Nothing to report.
    Running,
    /// No estimate yet.
    WaitingForEstimate,
    /// Feedback faded out: the estimate is stale.
    EstimateFault {
        /// Age of the last accepted estimate \[s\].
        age: f64,
        /// The stale threshold \[s\].
        max_age: f64,
    },
    /// Feedback is fading back in after a fault.
    Recovering,
    /// The DCM error was beyond what any VRP in the support can reduce.
    BeyondSupport {
        /// Ticks of the period on which it was.
        ticks: u64,
    },
    /// The output guard replaced setpoints in the period.
    GuardInterventions {
        /// How many.
        count: u64,
    },
    /// Things lost or late in the period.
    Degraded {
        /// The counters' increase over the period.
        new: HealthCounters,
    },
}

impl Reason {
    /// The reason's name, without its data (the [`fmt::Display`] text carries that):
    /// "running", "waiting_for_estimate", "estimate_fault", "recovering", "beyond_support",
    /// "guard_interventions" or "degraded".
    pub const fn as_str(self) -> &'static str {
        match self {
            Reason::Running => "running",
            Reason::WaitingForEstimate => "waiting_for_estimate",
            Reason::EstimateFault { .. } => "estimate_fault",
            Reason::Recovering => "recovering",
            Reason::BeyondSupport { .. } => "beyond_support",
            Reason::GuardInterventions { .. } => "guard_interventions",
            Reason::Degraded { .. } => "degraded",
        }
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::Running => f.write_str("running"),
            Reason::WaitingForEstimate => f.write_str("waiting for the first CoM estimate"),
            Reason::EstimateFault { age, max_age } => write!(
                f,
                "CoM estimate is stale, {:.0} ms old (max_estimate_age {:.0} ms): DCM feedback faded out, feed-forward on the plan",
                age * 1e3,
                max_age * 1e3
            ),
            Reason::Recovering => f.write_str("estimates back: DCM feedback fading in"),
            Reason::BeyondSupport { ticks } => write!(
                f,
                "DCM error beyond what the support can take back on {ticks} ticks of the last period: no VRP in the support recovers it, a step must"
            ),
            Reason::GuardInterventions { count } => write!(
                f,
                "output guard replaced {count} setpoints in the last period"
            ),
            Reason::Degraded { new } => write!(
                f,
                "in the last period: {} overruns, {} lost sends, {} solver fallbacks, {} stale ticks, {} rejected estimates",
                new.overruns, new.lost_sends, new.solver_fallbacks, new.stale_ticks, new.estimate_rejections
            ),
        }
    }
}

/// The level and reason of one diagnostics period (rules in the module documentation).
pub fn assess(input: &HealthInput) -> (Level, Reason) {
    let n = &input.now;
    let b = &input.before;
    let new = HealthCounters {
        overruns: n.overruns.saturating_sub(b.overruns),
        lost_sends: n.lost_sends.saturating_sub(b.lost_sends),
        solver_fallbacks: n.solver_fallbacks.saturating_sub(b.solver_fallbacks),
        stale_ticks: n.stale_ticks.saturating_sub(b.stale_ticks),
        estimate_rejections: n.estimate_rejections.saturating_sub(b.estimate_rejections),
        guard_interventions: n.guard_interventions.saturating_sub(b.guard_interventions),
        beyond_support_ticks: n
            .beyond_support_ticks
            .saturating_sub(b.beyond_support_ticks),
    };
    if input.waiting_for_estimate {
        return (Level::Warn, Reason::WaitingForEstimate);
    }
    if new.beyond_support_ticks > 0 {
        return (
            Level::Error,
            Reason::BeyondSupport {
                ticks: new.beyond_support_ticks,
            },
        );
    }
    if input.feedback == FeedbackMode::Fault {
        return (
            Level::Error,
            Reason::EstimateFault {
                age: input.estimate_age,
                max_age: input.max_estimate_age,
            },
        );
    }
    if new.guard_interventions > 0 {
        return (
            Level::Error,
            Reason::GuardInterventions {
                count: new.guard_interventions,
            },
        );
    }
    if new.overruns > 0
        || new.lost_sends > 0
        || new.solver_fallbacks > 0
        || new.stale_ticks > 0
        || new.estimate_rejections > 0
    {
        return (Level::Warn, Reason::Degraded { new });
    }
    if input.feedback == FeedbackMode::Recovering {
        return (Level::Warn, Reason::Recovering);
    }
    (Level::Ok, Reason::Running)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_come_from_the_histogram() {
        let mut s = LoopStats::default();
        assert_eq!(s.total().lateness_quantile(0.5), 0.0);
        // 98 ticks 10.5 µs late, one 500.5 µs, one 2.0005 ms (a skipped deadline).
        for _ in 0..98 {
            s.record(10.5e-6, 0, 1e-6);
        }
        s.record(500.5e-6, 0, 1e-6);
        s.record(2.0005e-3, 1, 1e-6);
        assert_eq!(
            (
                s.total().ticks,
                s.total().overruns,
                s.total().missed_deadlines
            ),
            (100, 1, 1)
        );
        assert!((s.total().lateness_quantile(0.5) - 11e-6).abs() < 1e-12);
        assert!((s.total().lateness_quantile(0.99) - 501e-6).abs() < 1e-12);
        // The last bin holds 2.0005 ms: its 10 µs bin [2000, 2010) µs, capped at the max.
        assert!((s.total().lateness_quantile(1.0) - 2.0005e-3).abs() < 1e-12);
        assert_eq!(s.total().max_lateness, 2.0005e-3);
    }

    #[test]
    fn a_window_sees_only_its_own_ticks() {
        let mut s = LoopStats::default();
        // Before any window was started, the window is the whole run.
        for _ in 0..10 {
            s.record(3.2e-3, 2, 40e-6);
        }
        assert_eq!((s.window().ticks, s.window().missed_deadlines), (10, 20));
        assert_eq!(s.window().max_lateness, 3.2e-3);
        s.start_window();
        let empty = s.window().summary();
        assert_eq!(
            empty,
            WindowSummary {
                ticks: 0,
                lateness_p50: 0.0,
                lateness_p99: 0.0,
                lateness_max: 0.0,
                missed_deadlines: 0,
                overruns: 0,
                max_work: 0.0,
            }
        );
        // 1000 ticks: 989 on time to 20.5 µs, 10 at 300.5 µs, one 1.5004 ms late with one
        // deadline skipped. The late ticks of the earlier window are gone from this one.
        for k in 0..989 {
            s.record(0.5e-6 + 20e-6 * f64::from(k % 2), 0, 5e-6);
        }
        for _ in 0..10 {
            s.record(300.5e-6, 0, 5e-6);
        }
        s.record(1.5004e-3, 1, 7e-6);
        let w = s.window().summary();
        assert_eq!((w.ticks, w.missed_deadlines, w.overruns), (1000, 1, 1));
        // p50: the 500th value, 0.5 or 20.5 µs (495 of 989 are 0.5 µs): 20.5 µs, bin [20, 21).
        assert!((w.lateness_p50 - 21e-6).abs() < 1e-12, "{w:?}");
        // p99: the 990th value, the first of the ten 300.5 µs ticks.
        assert!((w.lateness_p99 - 301e-6).abs() < 1e-12, "{w:?}");
        assert_eq!((w.lateness_max, w.max_work), (1.5004e-3, 7e-6));
        // The totals still hold every tick.
        assert_eq!(
            (
                s.total().ticks,
                s.total().missed_deadlines,
                s.total().overruns
            ),
            (1010, 21, 11)
        );
        assert_eq!(s.total().max_lateness, 3.2e-3);
        // A fresh record of only the window's ticks gives the same quantiles.
        let mut alone = LoopStats::default();
        for k in 0..989 {
            alone.record(0.5e-6 + 20e-6 * f64::from(k % 2), 0, 5e-6);
        }
        for _ in 0..10 {
            alone.record(300.5e-6, 0, 5e-6);
        }
        alone.record(1.5004e-3, 1, 7e-6);
        for q in [0.0, 0.25, 0.5, 0.9, 0.99, 0.999, 1.0] {
            assert_eq!(
                s.window().lateness_quantile(q),
                alone.total().lateness_quantile(q),
                "q {q}"
            );
        }
        // The next window starts empty again, the totals go on.
        s.start_window();
        s.record(12.5e-6, 0, 1e-6);
        let w = s.window().summary();
        assert_eq!((w.ticks, w.missed_deadlines), (1, 0));
        assert!((w.lateness_p99 - 12.5e-6).abs() < 1e-12, "{w:?}");
        assert_eq!(s.total().ticks, 1011);
    }

    #[test]
    fn each_rule_gives_its_level() {
        let quiet = HealthInput {
            waiting_for_estimate: false,
            feedback: FeedbackMode::Closed,
            estimate_age: 0.001,
            max_estimate_age: 0.05,
            now: HealthCounters::default(),
            before: HealthCounters::default(),
        };
        assert_eq!(assess(&quiet), (Level::Ok, Reason::Running));
        let waiting = HealthInput {
            waiting_for_estimate: true,
            ..quiet
        };
        assert_eq!(assess(&waiting).0, Level::Warn);
        let fault = HealthInput {
            feedback: FeedbackMode::Fault,
            estimate_age: 0.2,
            ..quiet
        };
        assert_eq!(assess(&fault).0, Level::Error);
        // Beyond the support is said before the fault mode: the refused estimates of a robot
        // far off the plan arrive while it lasts.
        let beyond = HealthInput {
            now: HealthCounters {
                beyond_support_ticks: 7,
                ..HealthCounters::default()
            },
            before: HealthCounters {
                beyond_support_ticks: 2,
                ..HealthCounters::default()
            },
            ..fault
        };
        assert_eq!(
            assess(&beyond),
            (Level::Error, Reason::BeyondSupport { ticks: 5 })
        );
        assert_eq!(assess(&beyond).1.as_str(), "beyond_support");
        let guarded = HealthInput {
            now: HealthCounters {
                guard_interventions: 3,
                ..HealthCounters::default()
            },
            ..quiet
        };
        assert_eq!(
            assess(&guarded),
            (Level::Error, Reason::GuardInterventions { count: 3 })
        );
        let lost = HealthInput {
            now: HealthCounters {
                lost_sends: 5,
                estimate_rejections: 2,
                ..HealthCounters::default()
            },
            before: HealthCounters {
                lost_sends: 4,
                ..HealthCounters::default()
            },
            ..quiet
        };
        let (level, reason) = assess(&lost);
        assert_eq!(level, Level::Warn);
        assert!(reason.to_string().contains("1 lost sends"), "{reason}");
        assert!(
            reason.to_string().contains("2 rejected estimates"),
            "{reason}"
        );
        // Old problems alone are not reported again.
        let old = HealthInput {
            before: lost.now,
            ..lost
        };
        assert_eq!(assess(&old).0, Level::Ok);
    }
}
