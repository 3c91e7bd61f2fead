//! The control loop stays on time whatever arrives on its topics: a plan far too large, a
//! burst of plans, a subscriber that never reads and then vanishes. Over real DDS on
//! loopback (domain 161), with the loop's own timing figures ([`NodeReport::timing`]) and the
//! setpoint stream a prompt subscriber sees.
//!
//! Before the loop thread was decoupled from DDS, a 60 000-footstep plan was decoded and
//! validated on it and stopped the setpoint stream for 74 ms. The bounds below are an order of
//! magnitude under that and far above what a tick takes (tens of µs): they fail if any of the
//! disturbances runs on the loop thread again, not because the machine is slow.

mod ros_support;

use std::time::{Duration, Instant};

use dcm_walking::core::plan::{Footstep, Plan};
use dcm_walking::core::types::{Side, Vec3};
use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{PlanStatus, Setpoint, Time};
use dcm_walking::ros::node::{NodeConfig, DEFAULT_ESTIMATE_LEAD_S};
use dcm_walking::ros::plan_msg::plan_to_msg;
use dcm_walking::ros::qos::{create_subscription, reliable_subscription_qos};
use dcm_walking::ros::topics;
use dcm_walking_tools::mock::MockConfig;
use dcm_walking_tools::publish::PlanClient;
use ros_support::{serial_dds_test, Running, SetpointRecorder};

const DOMAIN: u16 = 161;

/// The longest a tick may take while the disturbances arrive \[s\]: 1/15 of the 74 ms stall.
const MAX_TICK_WORK: f64 = 5e-3;
/// The longest gap between two setpoints the prompt subscriber may see \[s\].
const MAX_SETPOINT_GAP: f64 = 0.02;

/// `n` footsteps straight ahead from the default stance, 0.1 m per step.
fn straight_plan(n: usize) -> Plan {
    let mut plan = Plan::from_yaml_str(
        &std::fs::read_to_string(ros_support::crate_path("config/plans/walk.yaml")).unwrap(),
    )
    .unwrap();
    plan.footsteps = (0..n)
        .map(|i| {
            let side = if i % 2 == 0 { Side::Left } else { Side::Right };
            let y = if i % 2 == 0 { 0.1 } else { -0.1 };
            Footstep {
                side,
                position: Vec3::new(0.1 * (i.saturating_sub(1) / 2) as f64, y, 0.0),
                yaw: 0.0,
                duration: 0.6,
                swing_height: None,
            }
        })
        .collect();
    plan
}

#[test]
fn huge_plans_bursts_and_stuck_subscribers_do_not_delay_a_tick() {
    let _serial = serial_dds_test();
    // SCHED_FIFO for the loop (granted to root, as the tests run in CI): the machine's other
    // work cannot preempt it, so a gap in the stream can only come from the node itself.
    let config = NodeConfig {
        loop_priority: 50,
        ..NodeConfig::default()
    };
    let mut running = Running::start_with(DOMAIN, config);
    let recorder = SetpointRecorder::new(DOMAIN);
    let first = recorder.wait_first(Duration::from_secs(10));
    assert_eq!(first.state, Setpoint::STATE_STANDING);
    running.assert_alive();
    let dds = DdsConfig::loopback(DOMAIN).unwrap();

    // A subscriber that matches the setpoint stream reliably and never reads.
    let context = dds_context(&dds).unwrap();
    let mut node = new_node(&context, "/", "stuck_reader").unwrap();
    let stuck =
        create_subscription::<Setpoint>(&mut node, topics::SETPOINT, reliable_subscription_qos())
            .unwrap();

    let client = PlanClient::new(&dds, "realtime_test_client", "world").unwrap();
    client.wait_for_node(Duration::from_secs(10)).unwrap();
    let start = Instant::now();
    // 60 000 footsteps (the limit is 1000): about 3 MB of CDR.
    client
        .send_message(plan_to_msg(&straight_plan(60_000), 1, "world", Time::now()))
        .unwrap();
    // A burst of 20 plans: the first is walked, the others are refused while it is.
    for id in 100..120 {
        client
            .send_message(plan_to_msg(&straight_plan(8), id, "world", Time::now()))
            .unwrap();
    }
    let during = recorder.record_for(Duration::from_millis(1500));
    // The stuck subscriber vanishes.
    drop(stuck);
    drop(node);
    drop(context);
    let after = recorder.record_for(Duration::from_millis(500));

    // Every plan is answered (the answers of the burst may overtake the huge plan's: it is
    // refused by the receiving thread, the burst's first plan is accepted by the loop).
    let mut answers = std::collections::BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while answers.len() < 21 {
        let Some(status) = client.next_any_status(deadline) else {
            panic!("answers within 10 s: only {answers:?}");
        };
        if matches!(status.status, PlanStatus::ACCEPTED | PlanStatus::REJECTED) {
            answers.insert(status.plan_id, status);
        }
    }
    let huge = &answers[&1];
    assert_eq!(huge.status, PlanStatus::REJECTED, "{huge:?}");
    assert!(huge.reason.contains("60000"), "{}", huge.reason);
    let accepted = (100..120)
        .filter(|id| answers[id].status == PlanStatus::ACCEPTED)
        .count();
    assert_eq!(accepted, 1, "exactly one plan of the burst is walked");

    // The setpoint stream never paused.
    let all: Vec<&Setpoint> = during.iter().chain(&after).collect();
    assert!(all.len() > 1500, "only {} setpoints in 2 s", all.len());
    let largest_gap = all
        .windows(2)
        .map(|w| w[1].header.stamp.as_secs_f64() - w[0].header.stamp.as_secs_f64())
        .fold(0.0, f64::max);
    assert!(
        largest_gap <= MAX_SETPOINT_GAP,
        "the setpoint stream paused {:.1} ms",
        largest_gap * 1e3
    );
    assert!(
        during.iter().any(|s| s.state == Setpoint::STATE_WALKING),
        "the accepted plan was not walked"
    );
    drop(client);
    running.assert_alive();
    let report = running.stop();
    // The loop's own figures: no tick took long, whatever arrived.
    assert!(
        report.timing.total().max_work <= MAX_TICK_WORK,
        "a tick took {:.3} ms\n{report}",
        report.timing.total().max_work * 1e3
    );
    assert_eq!(report.handoff_drops.setpoints, 0, "{report}");
    println!(
        "disturbances over {:.1} s: longest tick {:.0} µs, lateness p99 {:.0} µs, largest setpoint gap {:.1} ms",
        start.elapsed().as_secs_f64(),
        report.timing.total().max_work * 1e6,
        report.timing.total().lateness_quantile(0.99) * 1e6,
        largest_gap * 1e3
    );
}

/// The loop's phase follows the estimator's (`estimate_lead`), even on another clock: with
/// the mock estimator at 1000.5 Hz against the loop's 1000 Hz, a loop that kept its own
/// phase would see the age of the estimate it uses sweep a whole period every 2 s (p10 to
/// p90 some 800 µs); locked, each tick starts `estimate_lead` after an estimate arrived, so
/// the age stays that plus the transport.
#[test]
fn the_loop_phase_follows_an_estimator_on_another_clock() {
    let _serial = serial_dds_test();
    let config = NodeConfig {
        loop_priority: 50,
        ..NodeConfig::default()
    };
    let mock = MockConfig {
        rate: 1000.5,
        ..MockConfig::default()
    };
    let mut running = Running::start_both(DOMAIN, config, mock);
    let recorder = SetpointRecorder::new(DOMAIN);
    recorder.wait_first(Duration::from_secs(10));
    // Locked within some 50 ticks from any phase; 0.5 s leaves room for the start-up.
    let _settling = recorder.record_for(Duration::from_millis(500));
    let mut ages: Vec<f64> = recorder
        .record_for(Duration::from_secs(2))
        .iter()
        .map(|s| s.estimate_age)
        .collect();
    running.assert_alive();
    assert!(ages.len() > 1500, "only {} setpoints in 2 s", ages.len());
    ages.sort_by(f64::total_cmp);
    let at = |q: f64| ages[((ages.len() - 1) as f64 * q).round() as usize];
    let (p10, p50, p90) = (at(0.1), at(0.5), at(0.9));
    println!(
        "estimate age over 2 s: p10 {:.0} µs, p50 {:.0} µs, p90 {:.0} µs ({} setpoints)",
        p10 * 1e6,
        p50 * 1e6,
        p90 * 1e6,
        ages.len()
    );
    assert!(
        p90 - p10 < 300e-6,
        "the age swept {:.0} µs (p10 {:.0}, p90 {:.0} µs): the phase is not locked",
        (p90 - p10) * 1e6,
        p10 * 1e6,
        p90 * 1e6
    );
    assert!(
        p50 > DEFAULT_ESTIMATE_LEAD_S && p50 < DEFAULT_ESTIMATE_LEAD_S + 600e-6,
        "estimate age p50 {:.0} µs",
        p50 * 1e6
    );
    running.stop();
}
