//! `/diagnostics`: one `DiagnosticStatus` per loop snapshot, its level and message from the
//! core's health rules ([`crate::core::health::assess`]), its values the loop's counters.
//!
//! Tick timing comes twice: since the node started (`ticks`, `overruns`, `missed_deadlines`,
//! `lateness_p99_us`, `max_lateness_ms`, `max_tick_us`) and over the window since the previous
//! message, about one second ([`crate::core::health::LoopStats::window`]): `window_ticks`,
//! `window_lateness_p50_us`, `window_lateness_p99_us` and `window_lateness_max_us` (the tick
//! start-time jitter \[µs\]: p50 and p99 to 1 µs below 1 ms and 10 µs below 10 ms, the
//! maximum exact), `window_missed_deadlines`, `window_overruns` and `window_max_tick_us` (the
//! longest tick's work \[µs\]).

use crate::core::controller::ControllerState;
use crate::core::health::{assess, HealthCounters, HealthInput};
use crate::ros::codes::level_to_u8;
use crate::ros::msg::{DiagnosticArray, DiagnosticStatus, Header, KeyValue};

use super::handoff::Snapshot;
use super::NodeConfig;

/// The keys of the values that programs read back (`dcm_walking bench` reads the node's
/// loop figures from `/diagnostics`, the node running as a process of its own), so that a key
/// is spelled in one place.
pub mod keys {
    /// Controller state ([`ControllerState::as_str`](crate::core::controller::ControllerState::as_str)).
    pub const STATE: &str = "state";
    /// Ticks since the start.
    pub const TICKS: &str = "ticks";
    /// Loop overruns since the start.
    pub const OVERRUNS: &str = "overruns";
    /// Missed deadlines since the start.
    pub const MISSED_DEADLINES: &str = "missed_deadlines";
    /// Tick start lateness p99 since the start \[µs\].
    pub const LATENESS_P99_US: &str = "lateness_p99_us";
    /// Largest tick start lateness since the start \[ms\].
    pub const MAX_LATENESS_MS: &str = "max_lateness_ms";
    /// Longest tick (its work) since the start \[µs\].
    pub const MAX_TICK_US: &str = "max_tick_us";
    /// Tick start lateness p99 over the window \[µs\].
    pub const WINDOW_LATENESS_P99_US: &str = "window_lateness_p99_us";
    /// Largest tick start lateness over the window \[µs\].
    pub const WINDOW_LATENESS_MAX_US: &str = "window_lateness_max_us";
    /// Setpoint and status sends lost since the start.
    pub const LOST_SENDS: &str = "lost_sends";
    /// Estimates the input guard rejected since the start.
    pub const ESTIMATES_REJECTED: &str = "estimates_rejected";
    /// Ticks on a stale estimate since the start.
    pub const STALE_TICKS: &str = "stale_ticks";
    /// Ticks since the start whose DCM error no VRP in the support could reduce
    /// (`Controller::beyond_support`).
    pub const BEYOND_SUPPORT_TICKS: &str = "beyond_support_ticks";
    /// At the last tick, by how much \[m\] the DCM error was beyond what the support can take
    /// back; empty when it was not.
    pub const BEYOND_SUPPORT_M: &str = "beyond_support_m";
}

/// The counters of the previous diagnostics message, to tell new problems from old ones.
#[derive(Clone, Copy, Debug, Default)]
pub struct DiagnosticsState {
    before: HealthCounters,
}

/// The diagnostics message of a snapshot; `lost_sends` counts the publishers' dropped and
/// failed sends. Updates `state` for the next one.
pub fn diagnostics(
    config: &NodeConfig,
    s: &Snapshot,
    lost_sends: u64,
    state: &mut DiagnosticsState,
) -> DiagnosticArray {
    let now = HealthCounters::new(
        s.timing.total().overruns,
        lost_sends + s.drops.setpoints + s.drops.events,
        &s.controller,
    );
    let (level, reason) = assess(&HealthInput {
        waiting_for_estimate: s.state == ControllerState::WaitingForEstimate,
        feedback: s.feedback,
        estimate_age: s.estimate_age,
        max_estimate_age: config.controller.max_estimate_age,
        now,
        before: state.before,
    });
    state.before = now;
    let mut values = timing_values(config, s);
    values.extend(counter_values(config, s, &now));
    DiagnosticArray {
        header: Header {
            stamp: s.stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: level_to_u8(level),
            name: format!("{}: control loop", config.node_name),
            message: reason.to_string(),
            hardware_id: String::new(),
            values,
        }],
    }
}

fn kv(key: &str, value: String) -> KeyValue {
    KeyValue {
        key: key.to_owned(),
        value,
    }
}

/// State, fault mode, rate and tick timing: since the start, then over the window since the
/// previous message (about one second); lateness and work in µs or ms as the keys say.
fn timing_values(config: &NodeConfig, s: &Snapshot) -> Vec<KeyValue> {
    let t = s.timing.total();
    let w = s.timing.window().summary();
    vec![
        kv(keys::STATE, s.state.as_str().to_owned()),
        kv("feedback", s.feedback.as_str().to_owned()),
        kv("rate_hz", config.rate.to_string()),
        kv(keys::TICKS, t.ticks.to_string()),
        kv(keys::OVERRUNS, t.overruns.to_string()),
        kv(keys::MISSED_DEADLINES, t.missed_deadlines.to_string()),
        kv(
            keys::LATENESS_P99_US,
            format!("{:.0}", t.lateness_quantile(0.99) * 1e6),
        ),
        kv(
            keys::MAX_LATENESS_MS,
            format!("{:.3}", t.max_lateness * 1e3),
        ),
        kv(keys::MAX_TICK_US, format!("{:.1}", t.max_work * 1e6)),
        // The window: the ticks since the previous message (about one second).
        kv("window_ticks", w.ticks.to_string()),
        kv(
            "window_lateness_p50_us",
            format!("{:.0}", w.lateness_p50 * 1e6),
        ),
        kv(
            keys::WINDOW_LATENESS_P99_US,
            format!("{:.0}", w.lateness_p99 * 1e6),
        ),
        kv(
            keys::WINDOW_LATENESS_MAX_US,
            format!("{:.0}", w.lateness_max * 1e6),
        ),
        kv("window_missed_deadlines", w.missed_deadlines.to_string()),
        kv("window_overruns", w.overruns.to_string()),
        kv("window_max_tick_us", format!("{:.1}", w.max_work * 1e6)),
    ]
}

/// Lost sends (`now`), the estimate's age and rejections (by reason), the output guard, the
/// fault mode's entries and exits, the plan and the distributor's counters.
fn counter_values(config: &NodeConfig, s: &Snapshot, now: &HealthCounters) -> Vec<KeyValue> {
    let c = &s.controller;
    let mut values = vec![
        kv(keys::LOST_SENDS, now.lost_sends.to_string()),
        kv("estimate_age_ms", format!("{:.3}", s.estimate_age * 1e3)),
        kv(
            "estimate_stale",
            (s.estimate_age > config.controller.max_estimate_age).to_string(),
        ),
        kv(keys::STALE_TICKS, c.stale_ticks.to_string()),
        kv("estimates_used", s.estimates_used.to_string()),
        kv(
            keys::ESTIMATES_REJECTED,
            c.estimate_rejections.total().to_string(),
        ),
    ];
    for (reason, count) in c.estimate_rejections.by_reason() {
        values.push(kv(
            &format!("estimates_rejected.{reason}"),
            count.to_string(),
        ));
    }
    values.extend([
        kv("guard_interventions", c.guard_interventions.to_string()),
        kv("guard_holds", c.guard_holds.to_string()),
        kv(
            "guard_last_violation",
            s.last_violation.map(|v| v.to_string()).unwrap_or_default(),
        ),
        kv("faults", c.faults.to_string()),
        kv("recoveries", c.recoveries.to_string()),
        kv(
            keys::BEYOND_SUPPORT_TICKS,
            c.beyond_support_ticks.to_string(),
        ),
        kv(
            keys::BEYOND_SUPPORT_M,
            s.beyond_support
                .map(|m| format!("{m:.4}"))
                .unwrap_or_default(),
        ),
        kv("plan_id", s.plan_id.to_string()),
        kv("ds_closed_form", c.distribution.closed_form.to_string()),
        kv("ds_active_set", c.distribution.active_set.to_string()),
        kv("qp_calls", c.distribution.solver_calls.to_string()),
        kv("qp_failures", c.distribution.solver_failures.to_string()),
        kv("solver_fallbacks", c.distribution.fallbacks.to_string()),
        kv("distribution_errors", c.distribution_errors.to_string()),
    ]);
    values
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::controller::{ComEstimate, Controller};
    use crate::core::health::LoopStats;
    use crate::core::types::Vec3;
    use crate::ros::msg::Time;

    #[test]
    fn the_window_keys_cover_the_ticks_since_the_previous_message() {
        let config = NodeConfig::default();
        let controller = Controller::new(config.controller.clone()).unwrap();
        let mut timing = LoopStats::default();
        // An earlier window with a 5 ms tick, then a window of 100 ticks 10.5 µs late and one
        // 2.0004 ms late that skipped a deadline.
        timing.record(5e-3, 4, 1e-6);
        timing.start_window();
        for _ in 0..100 {
            timing.record(10.5e-6, 0, 3e-6);
        }
        timing.record(2.0004e-3, 1, 4.5e-6);
        let snapshot = Snapshot::of(&controller, timing, Time::default());
        let array = diagnostics(&config, &snapshot, 0, &mut DiagnosticsState::default());
        let status = &array.status[0];
        let value = |key: &str| {
            status
                .values
                .iter()
                .find(|kv| kv.key == key)
                .map(|kv| kv.value.as_str())
        };
        for (key, expected) in [
            ("window_ticks", "101"),
            ("window_lateness_p50_us", "11"),
            ("window_lateness_p99_us", "11"),
            ("window_lateness_max_us", "2000"),
            ("window_missed_deadlines", "1"),
            ("window_overruns", "1"),
            ("window_max_tick_us", "4.5"),
            // Since the start: every tick.
            ("ticks", "102"),
            ("missed_deadlines", "5"),
            ("max_lateness_ms", "5.000"),
        ] {
            assert_eq!(value(key), Some(expected), "{key}");
        }
    }

    #[test]
    fn diagnostics_are_an_error_in_the_fault_mode_and_a_warning_after_it() {
        let config = NodeConfig::default();
        let mut controller = Controller::new(config.controller.clone()).unwrap();
        let estimate = ComEstimate {
            time: 1.0,
            com_position: Vec3::new(0.0, 0.0, 0.8),
            com_velocity: Vec3::zeros(),
        };
        let mut state = DiagnosticsState::default();
        let mut status = |controller: &Controller| {
            let snapshot = Snapshot::of(controller, LoopStats::default(), Time::default());
            let array = diagnostics(&config, &snapshot, 0, &mut state);
            array.status.into_iter().next().unwrap()
        };
        let value = |s: &DiagnosticStatus, key: &str| {
            s.values
                .iter()
                .find(|kv| kv.key == key)
                .map(|kv| kv.value.clone())
        };
        controller.tick(1.0, Some(&estimate));
        controller.tick(1.01, None);
        let s = status(&controller);
        assert_eq!(
            (s.level, s.message.as_str()),
            (DiagnosticStatus::OK, "running")
        );
        assert_eq!(value(&s, "estimate_stale").as_deref(), Some("false"));
        // 60 ms without an estimate: older than the 50 ms default, the fault mode.
        controller.tick(1.06, None);
        let s = status(&controller);
        assert_eq!(s.level, DiagnosticStatus::ERROR, "{}", s.message);
        assert!(s.message.contains("60 ms old"), "{}", s.message);
        assert_eq!(value(&s, "feedback").as_deref(), Some("fault"));
        assert_eq!(value(&s, "estimate_stale").as_deref(), Some("true"));
        assert_eq!(value(&s, "stale_ticks").as_deref(), Some("1"));
        assert_eq!(value(&s, "estimate_age_ms").as_deref(), Some("60.000"));
        // Fresh again, on the desired state: the feedback is restored at once (nothing to fade)
        // and the stale tick was reported in the previous period already.
        controller.tick(
            1.07,
            Some(&ComEstimate {
                time: 1.07,
                ..estimate
            }),
        );
        let s = status(&controller);
        assert_eq!(s.level, DiagnosticStatus::OK, "{}", s.message);
        assert_eq!(value(&s, "recoveries").as_deref(), Some("1"));
        // An absurd estimate is rejected and counted by reason.
        controller.tick(
            1.08,
            Some(&ComEstimate {
                time: 1.08,
                com_position: Vec3::new(1e308, 0.0, 0.8),
                ..estimate
            }),
        );
        let s = status(&controller);
        assert_eq!(s.level, DiagnosticStatus::WARN, "{}", s.message);
        assert_eq!(value(&s, "estimates_rejected").as_deref(), Some("1"));
        assert_eq!(
            value(&s, "estimates_rejected.far_from_desired").as_deref(),
            Some("1")
        );
    }
}
