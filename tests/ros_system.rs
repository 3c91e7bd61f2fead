//! System tests over real DDS on loopback: the node, the mock estimator, a plan publisher and a
//! recorder as separate participants (threads of this process, each with its own context).
//! Every test has its own ROS domain (143–160 belong to these tests and tests/ros_interop.rs);
//! every wait is bounded and says what never arrived. The tests run one at a time
//! ([`ros_support::serial_dds_test`]): two 1 kHz loops at once on a loaded 2-core machine would
//! starve each other.

mod ros_support;

use std::time::{Duration, Instant};

use dcm_walking::core::plan::Plan;
use dcm_walking::core::planner::Trajectory;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::context::{dds_context, new_node};
use dcm_walking::ros::msg::{DiagnosticArray, DiagnosticStatus, PlanStatus, Setpoint, Time};
use dcm_walking::ros::plan_msg::plan_to_msg;
use dcm_walking::ros::qos::{create_subscription, reliable_subscription_qos};
use dcm_walking::ros::topics;
use dcm_walking_tools::demo::{self, DemoOptions};
use dcm_walking_tools::publish::{publish_plan, PlanClient};
use ros_support::{assert_refuses_parameter, serial_dds_test, Running, SetpointRecorder};

const DOMAIN_WALK: u16 = 143;
const DOMAIN_REJECT: u16 = 144;
const DOMAIN_STALE: u16 = 147;

/// Two steps from the default stance (feet at y = ±0.1 m), 2.2 s in all.
const SHORT_PLAN: &str = "
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.2,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.2, -0.1, 0.0], yaw: 0.0, duration: 0.4}
";

#[test]
fn node_walks_a_plan_to_the_end_at_the_configured_rate() {
    let _serial = serial_dds_test();
    let plan = Plan::from_yaml_str(SHORT_PLAN).unwrap();
    let duration = Trajectory::new(&plan).unwrap().duration();
    let mut options = DemoOptions::new(DdsConfig::loopback(DOMAIN_WALK).unwrap(), plan, "short");
    options.plan_id = 17;
    options.finish_margin = Duration::from_secs(5);
    let report = match demo::run(&options) {
        Ok(r) => r,
        Err(e) => panic!(
            "the walk failed: {e}\n{}",
            match &e {
                demo::DemoError::WalkFailed { report, .. } => report.to_string(),
                _ => String::new(),
            }
        ),
    };
    // Status sequence, in order and complete.
    assert_eq!(
        report.statuses,
        vec![
            PlanStatus::ACCEPTED,
            PlanStatus::STARTED,
            PlanStatus::FINISHED
        ],
        "{report}"
    );
    // Setpoints at the configured rate: the recorded walk spans the plan's duration in real
    // time and at least 95 % of its 1 kHz ticks reached the subscriber.
    let span = report.executed.last().unwrap().time - report.executed.first().unwrap().time;
    assert!(
        (span - duration).abs() < 0.05,
        "walk spans {span} s, plan {duration} s"
    );
    assert!(
        report.received_fraction() >= 0.95,
        "only {} of {} ticks seen\n{report}",
        report.received,
        report.expected
    );
    // Bounded DCM error (the bound the demo uses) and every footstep walked.
    assert!(
        report.max_dcm_error < demo::DEFAULT_MAX_DCM_ERROR,
        "{report}"
    );
    let indices: Vec<usize> = report.steps.iter().map(|s| s.index).collect();
    assert_eq!(indices, vec![1, 2, 3], "{report}");
    // The robot ends between its last two feet (x = 0.2 m), at rest.
    let last = report.executed.last().unwrap();
    assert!((last.com_position.x - 0.2).abs() < 0.01, "{last:?}");
    assert!(last.com_position.y.abs() < 0.01, "{last:?}");
    let node = report.node.as_ref().unwrap();
    assert_eq!((node.plans_accepted, node.plans_rejected), (1, 0));
    assert_eq!(node.controller.distribution_errors, 0);
    assert!(
        node.publishers.iter().all(|t| t.stats.failed == 0),
        "{node}"
    );
}

#[test]
fn rejected_plans_are_answered_with_their_reason_and_the_robot_keeps_standing() {
    let _serial = serial_dds_test();
    let mut running = Running::start(DOMAIN_REJECT);
    let recorder = SetpointRecorder::new(DOMAIN_REJECT);
    let first = recorder.wait_first(Duration::from_secs(10));
    assert_eq!(first.state, Setpoint::STATE_STANDING);
    running.assert_alive();

    // A plan whose stance is not where the feet stand.
    let dds = DdsConfig::loopback(DOMAIN_REJECT).unwrap();
    let text = SHORT_PLAN.replace("[0.0,  0.1, 0.0]", "[0.0,  0.3, 0.0]");
    let wide = Plan::from_yaml_str(&text).unwrap();
    let answer = publish_plan(&dds, &wide, 5, "world", Duration::from_secs(10)).unwrap();
    assert_eq!(answer.status, PlanStatus::REJECTED, "{answer:?}");
    assert!(
        answer.reason.contains("footsteps[0] (left)")
            && answer.reason.contains("where the left foot stands"),
        "{}",
        answer.reason
    );

    // A malformed message (unknown side) and one in another frame.
    let client = PlanClient::new(&dds, "test_bad_plans", "world").unwrap();
    client.wait_for_node(Duration::from_secs(10)).unwrap();
    let good = Plan::from_yaml_str(SHORT_PLAN).unwrap();
    let mut bad = plan_to_msg(&good, 6, "world", Time::now());
    bad.footsteps[2].side = 7;
    client.send_message(bad).unwrap();
    let answer = client.wait_answer(6, Duration::from_secs(10)).unwrap();
    assert_eq!(answer.status, PlanStatus::REJECTED);
    assert!(
        answer.reason.contains("footsteps[2].side"),
        "{}",
        answer.reason
    );
    client
        .send_message(plan_to_msg(&good, 7, "odom", Time::now()))
        .unwrap();
    let answer = client.wait_answer(7, Duration::from_secs(10)).unwrap();
    assert_eq!(answer.status, PlanStatus::REJECTED);
    assert!(answer.reason.contains("odom"), "{}", answer.reason);

    // Nothing changed: the robot stands over its stance, holding its DCM.
    let standing = recorder.record_for(Duration::from_millis(500));
    assert!(
        standing.len() > 300,
        "only {} setpoints in 0.5 s",
        standing.len()
    );
    for s in &standing {
        assert_eq!(s.state, Setpoint::STATE_STANDING);
        assert_eq!(s.plan_id, 0);
        let e = (s.dcm_error.x.powi(2) + s.dcm_error.y.powi(2) + s.dcm_error.z.powi(2)).sqrt();
        assert!(e < 1e-3, "DCM error {e} m while standing");
        assert!(s.dcm.x.abs() < 1e-9 && s.dcm.y.abs() < 1e-9, "{:?}", s.dcm);
    }
    // No status other than the three rejections was sent for these ids.
    let deadline = Instant::now() + Duration::from_millis(200);
    for id in [5, 6, 7] {
        assert!(
            client.next_status(id, deadline).is_none(),
            "plan {id} got a second status"
        );
    }
    drop(client);
    running.assert_alive();
    let node = running.stop();
    assert_eq!((node.plans_accepted, node.plans_rejected), (0, 3), "{node}");
}

#[test]
fn setpoints_are_flagged_stale_when_the_estimator_stops() {
    let _serial = serial_dds_test();
    let mut running = Running::start(DOMAIN_STALE);
    let recorder = SetpointRecorder::new(DOMAIN_STALE);
    let context = dds_context(&DdsConfig::loopback(DOMAIN_STALE).unwrap()).unwrap();
    let mut node = new_node(&context, "/", "test_diagnostics_reader").unwrap();
    let diagnostics = create_subscription::<DiagnosticArray>(
        &mut node,
        topics::DIAGNOSTICS,
        reliable_subscription_qos(),
    )
    .unwrap();
    // 50 ms: the node's default max_estimate_age.
    let max_age = 0.05;

    // Standing on fresh estimates.
    let fresh = recorder.wait_for(
        "a standing setpoint on a fresh estimate",
        Duration::from_secs(10),
        |s| s.state == Setpoint::STATE_STANDING && !s.estimate_stale,
    );
    assert!(fresh.estimate_age <= max_age, "{}", fresh.estimate_age);
    running.assert_alive();

    // Every /diagnostics message has the jitter of its window: the ticks since the previous
    // message. Three in a row: the totals grow by exactly what each window counts.
    let windows: Vec<DiagnosticStatus> = (0..3)
        .map(|_| next_diagnostics(&diagnostics, Duration::from_secs(5)))
        .collect();
    let number = |s: &DiagnosticStatus, key: &str| -> f64 {
        let v = s.values.iter().find(|kv| kv.key == key);
        let v = v.unwrap_or_else(|| panic!("no {key} in {:?}", s.values));
        v.value
            .parse()
            .unwrap_or_else(|e| panic!("{key} = {:?}: {e}", v.value))
    };
    for pair in windows.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let ticks = number(b, "window_ticks");
        assert_eq!(ticks, number(b, "ticks") - number(a, "ticks"));
        assert_eq!(
            number(b, "window_missed_deadlines"),
            number(b, "missed_deadlines") - number(a, "missed_deadlines")
        );
        // About one second of the 1 kHz loop.
        let deadlines = ticks + number(b, "window_missed_deadlines");
        assert!((900.0..=1100.0).contains(&deadlines), "{deadlines}");
        let (p50, p99, max) = (
            number(b, "window_lateness_p50_us"),
            number(b, "window_lateness_p99_us"),
            number(b, "window_lateness_max_us"),
        );
        assert!(p50 <= p99 && p99 <= max, "{p50} {p99} {max}");
        assert!(max <= number(b, "max_lateness_ms") * 1e3 + 1.0, "{max}");
    }

    // The estimator stops: the node keeps publishing on the last estimate, flagged stale.
    let mock = running.stop_mock();
    assert!(mock.steps > 0, "{mock:?}");
    let stale = recorder.wait_for(
        "a setpoint flagged stale after the estimator stopped",
        Duration::from_secs(5),
        |s| s.estimate_stale,
    );
    assert!(stale.estimate_age > max_age, "{}", stale.estimate_age);
    assert_eq!(stale.state, Setpoint::STATE_STANDING);
    // From then on every setpoint is stale, with an age growing with the tick stamps.
    let later = recorder.record_for(Duration::from_millis(200));
    assert!(later.len() > 50, "only {} setpoints in 0.2 s", later.len());
    for pair in later.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert!(a.estimate_stale && b.estimate_stale, "{a:?}");
        // The fault mode: DCM feedback faded out, the node runs feed-forward on its plan.
        assert_eq!(b.feedback, Setpoint::FEEDBACK_FAULT, "{b:?}");
        let dt = b.header.stamp.as_secs_f64() - a.header.stamp.as_secs_f64();
        assert!(
            (b.estimate_age - a.estimate_age - dt).abs() < 1e-3,
            "age {} -> {} over {dt} s",
            a.estimate_age,
            b.estimate_age
        );
    }

    // /diagnostics says ERROR, and why (published about once a second).
    let deadline = Instant::now() + Duration::from_secs(5);
    let error = loop {
        if let Ok(Some((array, _))) = diagnostics.take() {
            if let Some(s) = array
                .status
                .into_iter()
                .find(|s| s.level == DiagnosticStatus::ERROR)
            {
                break s;
            }
        }
        assert!(
            Instant::now() < deadline,
            "no ERROR on /diagnostics within 5 s of the estimator stopping"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(error.message.contains("stale"), "{}", error.message);
    let value = |key: &str| {
        error
            .values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.clone())
    };
    assert_eq!(value("estimate_stale").as_deref(), Some("true"));
    assert_eq!(value("feedback").as_deref(), Some("fault"));
    drop(diagnostics);
    drop(node);
    drop(context);

    let report = running.stop();
    assert!(
        report.controller.stale_ticks >= later.len() as u64,
        "{report}"
    );
    assert_eq!(
        report.final_state,
        dcm_walking::core::controller::ControllerState::Standing
    );
}

/// The next `/diagnostics` status (waiting at most `timeout`).
fn next_diagnostics(
    diagnostics: &ros2_client::Subscription<DiagnosticArray>,
    timeout: Duration,
) -> DiagnosticStatus {
    let deadline = Instant::now() + timeout;
    loop {
        if let Ok(Some((array, _))) = diagnostics.take() {
            if let Some(status) = array.status.into_iter().next() {
                return status;
            }
        }
        assert!(
            Instant::now() < deadline,
            "no /diagnostics message within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn node_binary_refuses_sim_time_and_bad_estimate_age_with_one_line() {
    for (param, needle) in [
        ("use_sim_time:=true", "use_sim_time"),
        ("max_estimate_age:=-0.1", "max_estimate_age"),
    ] {
        assert_refuses_parameter(
            env!("CARGO_BIN_EXE_dcm_walking_node"),
            "dcm_walking_node",
            param,
            needle,
            148,
        );
    }
}
