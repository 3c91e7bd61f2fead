//! Process faults (issue 9), over real DDS with the built executables: `dcm_walking_node` and
//! `mock_estimator` run as child processes on a loopback domain; plans come from
//! `dcm_walking publish-plan`, from this test binary run as a helper process
//! ([`helper_lingering_plan_client`]) or from a `PlanClient` in the test process; recorders in
//! the test process take `/dcm/setpoint`, `/dcm/com_state` and `/diagnostics` on threads of
//! their own ([`ros_support::TopicLog`]). A process is killed with SIGKILL: nothing of it is
//! cleaned up, its participant stays known to its peers until its lease runs out (RustDDS:
//! 5 × its 10 s announcement period), exactly what a crash leaves behind.
//!
//! * [`estimator_killed_and_restarted_mid_walk`]: the node runs feed-forward on its plan
//!   while the estimate is missing (FEEDBACK_FAULT, `/diagnostics` ERROR), its setpoints stay
//!   finite and inside the support, it fades the feedback back in by itself when the restarted
//!   estimator's states arrive, and the walk finishes.
//! * [`node_killed_and_restarted_while_the_estimator_runs`]: the estimator keeps simulating
//!   and publishing on the last command; a new node finds it, stands, accepts a plan and walks
//!   it in closed loop through it.
//! * [`plan_client_vanishing_mid_walk`]: the sender of a plan exits, or is killed, right after
//!   ACCEPTED; the walk is finished; while the killed sender is still matched, new clients get
//!   more answers than the status history holds, and a new plan is accepted and walked.
//! * [`peers_see_a_stopped_node_leave_at_once`]: after SIGINT the node's and the estimator's
//!   endpoints disappear from a peer within a bound far below the lease; after SIGKILL they
//!   stay (the contrast shows the first measurement can fail).
//! * [`a_killed_reliable_subscriber_does_not_stop_the_streams_of_the_others`] (ignored, a known
//!   defect): a SIGKILLed reliable subscriber stops the node's and the estimator's streams for
//!   everyone once a send window of unacknowledged samples has piled up behind it.
//!
//! Domains 201–208 belong to these tests. Every wait is bounded and says what never came; the
//! tests run one at a time ([`ros_support::serial_dds_test`]) and print their figures
//! (`cargo test --test ros_faults -- --nocapture`).

mod ros_support;

use std::time::{Duration, Instant};

use dcm_walking::core::plan::Plan;
use dcm_walking::core::planner::Trajectory;
use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{
    ComState, DiagnosticArray, DiagnosticStatus, FootstepPlan, PlanStatus, Setpoint, Time,
};
use dcm_walking::ros::node::NodeConfig;
use dcm_walking::ros::qos::{
    create_publisher, create_subscription, latest_only_subscription_qos, one_shot_publisher_qos,
    CountingPublisher, DEFAULT_DEPTH,
};
use dcm_walking::ros::topics;
use dcm_walking_tools::demo::DEFAULT_MAX_DCM_ERROR;
use dcm_walking_tools::publish::PlanClient;
use ros_support::walk_checks::{
    all_finite, dcm_error, diag_value, ecmp_margin, largest_gap, open_loop_ticks, stamp,
    support_check, wait_status, walk_to_standing,
};
use ros_support::{
    deep_best_effort_qos, deep_reliable_qos, join_within, serial_dds_test, ExeChild, TopicLog,
};

const NODE: &str = env!("CARGO_BIN_EXE_dcm_walking_node");

/// The mock estimator's executable (tools crate).
fn mock_exe() -> &'static str {
    ros_support::exe_support::tools_exe("mock_estimator")
}

/// The `dcm_walking` tool's executable (tools crate).
fn tool_exe() -> &'static str {
    ros_support::exe_support::tools_exe("dcm_walking")
}

const DOMAIN_ESTIMATOR_RESTART: u16 = 201;
const DOMAIN_NODE_RESTART: u16 = 202;
const DOMAIN_CLIENT_VANISHES: u16 = 203;
const DOMAIN_LEAVE: u16 = 204;
const DOMAIN_DEAD_SUBSCRIBER: u16 = 205;
const DOMAIN_NODE_STOPPED: u16 = 206;
const DOMAIN_NODE_STOPPED_LONG: u16 = 207;
const DOMAIN_ESTIMATOR_STOPPED: u16 = 208;

/// The node's command line in these tests: its loop under SCHED_FIFO (granted to root, as the
/// tests run in CI; otherwise the node warns and keeps the normal scheduler), so the machine's
/// other work does not make its setpoint stream the thing measured.
const NODE_ARGS: &[&str] = &["--ros-args", "-p", "loop_priority:=50"];

/// Longest wait for a process to come up and talk: process start, DDS participant, discovery
/// (a few hundred ms on an idle machine; seconds on a loaded 2-core VM).
const START_TIMEOUT: Duration = Duration::from_secs(15);

/// Two steps of 0.2 m from feet at x = `x0` (y = ±0.1 m; the node's default stance for
/// x0 = 0), 2.2 s in all; the robot ends at rest at x0 + 0.2.
fn short_plan(x0: f64) -> String {
    let x1 = x0 + 0.2;
    format!(
        "
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [{x0}, 0.0, 0.8]
footsteps:
  - {{side: left,  position: [{x0},  0.1, 0.0], yaw: 0.0, duration: 0.6}}
  - {{side: right, position: [{x0}, -0.1, 0.0], yaw: 0.0, duration: 0.6}}
  - {{side: left,  position: [{x1},  0.1, 0.0], yaw: 0.0, duration: 0.6}}
  - {{side: right, position: [{x1}, -0.1, 0.0], yaw: 0.0, duration: 0.4}}
"
    )
}

/// Five steps with a long single support on footstep 3 (the right foot at x = 0.2 m, 3.6 s):
/// 7.6 s in all. On that foot the planned CoM comes almost to rest over it (0.7 mm/s at
/// 3.6 s into the plan, below 12 mm/s from 2.79 s to 4.42 s: `dcm_walking plan`), so an
/// estimator restarted there at rest on the desired CoM starts where the robot is meant to
/// be; before it the CoM moves at up to 0.3 m/s.
const FAULT_PLAN: &str = "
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
  - {side: left,  position: [0.1,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.2, -0.1, 0.0], yaw: 0.0, duration: 3.6}
  - {side: left,  position: [0.3,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.4, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.4,  0.1, 0.0], yaw: 0.0, duration: 1.0}
";

// ---------------------------------------------------------------------------------------------
// What a setpoint must satisfy, checked from the message alone

/// Sends plan file `file` as plan `plan_id` with `dcm_walking publish-plan` on domain `domain`,
/// which must exit cleanly once the plan is accepted.
fn publish_plan(file: &str, plan_id: u32, domain: u16) {
    let id = plan_id.to_string();
    let mut publish = ExeChild::spawn(
        tool_exe(),
        &["publish-plan", file, "--id", &id],
        &[],
        domain,
        &format!("publish_{plan_id}"),
    );
    let status = publish.wait_exit(START_TIMEOUT);
    assert!(status.success(), "{}", publish.output());
    assert!(
        publish
            .stdout()
            .contains(&format!("plan {plan_id}: accepted")),
        "{}",
        publish.output()
    );
}

/// (sent, dropped, failed) of `topic` in a node's final report (its stderr after SIGINT).
fn topic_counts(report: &str, topic: &str) -> [u64; 3] {
    let line = report
        .lines()
        .find(|l| l.split_whitespace().next() == Some(topic))
        .unwrap_or_else(|| panic!("no line for {topic} in {report}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let count = |key: &str| -> u64 {
        let at = words.iter().position(|w| *w == key).unwrap();
        words[at + 1].parse().unwrap()
    };
    [count("sent"), count("dropped"), count("failed")]
}

/// (faults, recoveries) in a node's final report ("faults F (recovered R)").
fn report_faults(report: &str) -> (u64, u64) {
    let rest = report
        .split("; faults ")
        .nth(1)
        .unwrap_or_else(|| panic!("no fault count in {report}"));
    let mut numbers = rest
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse::<u64>().unwrap());
    (numbers.next().unwrap(), numbers.next().unwrap())
}

/// The plan file `text` written where child processes can read it.
fn plan_file(tag: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!(
        "dcm_walking_faults_{tag}_{}.yaml",
        std::process::id()
    ));
    std::fs::write(&path, text).unwrap();
    path
}

// ---------------------------------------------------------------------------------------------
// 1. The estimator killed and restarted mid-walk

/// Plan id of the walk of [`estimator_killed_and_restarted_mid_walk`].
const FAULT_PLAN_ID: u32 = 901;
/// Plan time at which the estimator is killed \[s\]: the end of the first single support,
/// the CoM moving at 0.16 m/s.
const KILL_AT: f64 = 1.0;
/// Plan time at which it is restarted \[s\]: on footstep 3, the planned CoM at 6 mm/s.
const RESTART_AT: f64 = 2.9;

#[test]
fn estimator_killed_and_restarted_mid_walk() {
    let _serial = serial_dds_test();
    let d = DOMAIN_ESTIMATOR_RESTART;
    let config = NodeConfig::default().controller;
    let b = (config.vrp_height / dcm_walking::core::types::GRAVITY).sqrt();
    let plan = Plan::from_yaml_str(FAULT_PLAN).unwrap();
    let trajectory = Trajectory::new(&plan).unwrap();
    let setpoints =
        TopicLog::<Setpoint>::start(d, topics::SETPOINT, deep_reliable_qos(), "faults_sp");
    let states =
        TopicLog::<ComState>::start(d, topics::COM_STATE, deep_best_effort_qos(), "faults_cs");
    let diagnostics = TopicLog::<DiagnosticArray>::start(
        d,
        topics::DIAGNOSTICS,
        deep_reliable_qos(),
        "faults_dg",
    );
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "estimator_restart_node");
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, "estimator_restart_mock");
    setpoints.wait_for(0, "standing in closed loop", START_TIMEOUT, |s| {
        s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED
    });

    let client =
        PlanClient::new(&DdsConfig::loopback(d).unwrap(), "faults_client", "world").unwrap();
    client.wait_for_node(START_TIMEOUT).unwrap();
    client.send(&plan, FAULT_PLAN_ID).unwrap();
    let answer = client.wait_answer(FAULT_PLAN_ID, START_TIMEOUT).unwrap();
    assert_eq!(answer.status, PlanStatus::ACCEPTED, "{answer:?}");

    // Kill the estimator at KILL_AT into the walk.
    let (i_kill, _, at_kill) =
        setpoints.wait_for(0, "the walk reaching KILL_AT", START_TIMEOUT, |s| {
            s.plan_id == FAULT_PLAN_ID
                && s.state == Setpoint::STATE_WALKING
                && s.plan_time >= KILL_AT
                && s.feedback == Setpoint::FEEDBACK_CLOSED
        });
    assert!(at_kill.plan_time < KILL_AT + 0.5, "{at_kill:?}");
    mock.kill();
    let killed_wall = Time::now().as_secs_f64();
    let old_states = states.len();
    let last_old_stamp = states
        .since(0)
        .last()
        .map(|(_, s)| s.header.stamp.as_secs_f64())
        .unwrap();

    // The fault mode, at the first tick on which the last estimate is older than
    // max_estimate_age: its age is then above the limit by less than a tick (20 ms allow
    // for ticks a loaded machine made the loop skip), and the tick before ran on a fresh one.
    let (i_fault, _, first_fault) = setpoints.wait_for(
        i_kill,
        "the fault mode after the kill",
        Duration::from_secs(5),
        |s| s.feedback == Setpoint::FEEDBACK_FAULT,
    );
    assert!(first_fault.estimate_stale, "{first_fault:?}");
    let fault_age = first_fault.estimate_age;
    assert!(
        fault_age > config.max_estimate_age && fault_age < config.max_estimate_age + 0.02,
        "fault mode entered on an estimate {fault_age} s old"
    );
    let before_fault = setpoints.since(i_fault - 1)[0].1.clone();
    assert!(!before_fault.estimate_stale, "{before_fault:?}");
    let fault_after = stamp(&first_fault) - last_old_stamp;

    // Restart it at RESTART_AT, at rest on the desired CoM.
    let (_, _, at_restart) = setpoints.wait_for(
        i_fault,
        "the walk reaching RESTART_AT",
        Duration::from_secs(10),
        |s| s.plan_id == FAULT_PLAN_ID && s.plan_time >= RESTART_AT,
    );
    assert_eq!(at_restart.state, Setpoint::STATE_WALKING, "{at_restart:?}");
    assert_eq!(at_restart.footstep_index, 3, "{at_restart:?}");
    let c = at_restart.com_position;
    let initial_com = format!("initial_com:=[{}, {}, {}]", c.x, c.y, c.z);
    let restarted = Instant::now();
    let restarted_wall = Time::now().as_secs_f64();
    let mut mock = ExeChild::spawn(
        mock_exe(),
        &["--ros-args", "-p", &initial_com],
        &[],
        d,
        "estimator_restart_mock2",
    );

    // Its first state: stamped on the wall clock, after the last one of the killed estimator
    // (the node's input guard refuses a state older than the last one used).
    let (_, first_new_at, first_new) = states.wait_for(
        old_states,
        "a state of the restarted estimator",
        START_TIMEOUT,
        |s| s.header.stamp.as_secs_f64() > killed_wall,
    );
    let first_new_stamp = first_new.header.stamp.as_secs_f64();
    assert!(first_new_stamp > last_old_stamp);
    assert!(
        first_new_stamp >= restarted_wall - 0.01 && first_new_stamp <= Time::now().as_secs_f64() + 0.01,
        "the restarted estimator's stamps are not on the wall clock: {first_new_stamp} (restarted at {restarted_wall})"
    );

    // The node fades the feedback back in, then closes the loop.
    let (i_recovering, _, first_recovering) =
        setpoints.wait_for(i_fault, "the feedback fading back in", START_TIMEOUT, |s| {
            s.feedback != Setpoint::FEEDBACK_FAULT
        });
    assert_eq!(
        first_recovering.feedback,
        Setpoint::FEEDBACK_RECOVERING,
        "{first_recovering:?}"
    );
    let (i_closed, closed_at, first_closed) = setpoints.wait_for(
        i_recovering,
        "closed loop after the restart",
        Duration::from_secs(5),
        |s| s.feedback == Setpoint::FEEDBACK_CLOSED,
    );

    let plan_start = stamp(&at_kill) - at_kill.plan_time;
    let finish_deadline = Instant::now()
        + Duration::from_secs_f64(
            (plan_start + trajectory.duration() - Time::now().as_secs_f64()).max(0.0) + 10.0,
        );
    wait_status(
        &client,
        FAULT_PLAN_ID,
        PlanStatus::FINISHED,
        finish_deadline,
    );
    let (i_standing, _, _) = setpoints.wait_for(
        i_closed,
        "standing after the walk",
        Duration::from_secs(5),
        |s| s.state == Setpoint::STATE_STANDING,
    );
    // Half a second of standing at the end.
    let end = stamp(&setpoints.since(i_standing)[0].1) + 0.5;
    setpoints.wait_for(
        i_standing,
        "0.5 s of standing",
        Duration::from_secs(5),
        |s| stamp(s) >= end,
    );
    let mut diag_error = None;
    let mut diag_closed = None;
    let deadline = Instant::now() + Duration::from_secs(5);
    while diag_closed.is_none() && Instant::now() < deadline {
        for (_, array) in diagnostics.since(0) {
            for s in array.status {
                let feedback = diag_value(&s, "feedback").map(str::to_owned);
                if s.level == DiagnosticStatus::ERROR
                    && feedback.as_deref() == Some("fault")
                    && diag_error.is_none()
                {
                    diag_error = Some(s);
                } else if feedback.as_deref() == Some("closed")
                    && diag_value(&s, "recoveries").is_some_and(|r| r != "0")
                    && diag_value(&s, "recoveries") == diag_value(&s, "faults")
                {
                    diag_closed = Some(s);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let report = node.interrupt();
    mock.interrupt();

    let all = setpoints.since(0);
    let sp: Vec<&Setpoint> = all.iter().map(|(_, s)| s).collect();

    // /diagnostics said ERROR while the estimate was missing, and why; and later that the loop
    // is closed again, every fault recovered, no estimate refused (as out of order or else).
    let error = diag_error.expect("no /diagnostics ERROR with feedback = fault during the gap");
    assert!(error.message.contains("stale"), "{}", error.message);
    assert_eq!(diag_value(&error, "estimate_stale"), Some("true"));
    let closed = diag_closed
        .expect("no /diagnostics with feedback = closed and every fault recovered after the gap");
    assert_eq!(
        diag_value(&closed, "estimates_rejected.out_of_order"),
        Some("0")
    );
    assert_eq!(diag_value(&closed, "estimates_rejected"), Some("0"));
    let (faults, recoveries) = report_faults(&report);
    assert!(faults >= 1 && recoveries == faults, "{report}");

    // The gap: from the kill to the first closed-loop tick. The node kept publishing at its
    // rate, walking its plan, every setpoint finite and inside the support.
    let gap = &sp[i_kill..=i_closed];
    let gap_span = stamp(gap[gap.len() - 1]) - stamp(gap[0]);
    let gap_ticks = gap_span * NodeConfig::default().rate;
    let faulty = gap
        .iter()
        .filter(|s| s.feedback != Setpoint::FEEDBACK_CLOSED)
        .count();
    assert!(
        gap.len() as f64 >= 0.9 * gap_ticks,
        "only {} setpoints over a {gap_span:.3} s gap ({gap_ticks:.0} ticks)",
        gap.len()
    );
    let gap_largest = largest_gap(gap);
    assert!(
        gap_largest <= 0.05,
        "the setpoint stream paused {gap_largest} s in the gap"
    );
    for s in gap {
        assert_eq!(
            (s.state, s.plan_id),
            (Setpoint::STATE_WALKING, FAULT_PLAN_ID),
            "{s:?}"
        );
    }
    let mut max_ecmp_outside: f64 = 0.0;
    let mut max_cop_outside: f64 = 0.0;
    let mut guard_counts = [0usize; 4];
    for s in &sp[i_kill..] {
        assert!(all_finite(s), "a non-finite setpoint: {s:?}");
        let check = support_check(s, &plan);
        max_ecmp_outside = max_ecmp_outside.max(check.ecmp_outside);
        max_cop_outside = max_cop_outside.max(check.cop_outside);
        assert!(check.swing_force == 0.0, "a swing foot loaded: {s:?}");
        guard_counts[usize::from(s.guard.min(3))] += 1;
    }
    assert!(
        max_ecmp_outside <= ecmp_margin(),
        "commanded eCMP {max_ecmp_outside} m outside the support"
    );
    assert!(
        max_cop_outside <= 1e-6,
        "a CoP {max_cop_outside} m off its sole"
    );

    // Feed-forward: while in FAULT the DCM offset fed to the law fades out at the rates of
    // FadeRates, so the commanded VRP approaches the planned one by at most
    // (1 + k_ξ b)(position_rate + b velocity_rate) per second of tick time (FadeRates::
    // vrp_step_bound: the VRP is affine in the fed x + b ẋ with gain 1 + k_ξ b); 50 µs of
    // slack for the stamp of a tick against its controller time. By the end of the gap the
    // command is the plan's own (1 µm).
    let per_second = config.fade.vrp_step_bound(config.k_xi, b, 1.0);
    let offset = |s: &Setpoint| {
        let (c, p) = (s.commanded_vrp, s.planned_vrp);
        ((c.x - p.x).powi(2) + (c.y - p.y).powi(2) + (c.z - p.z).powi(2)).sqrt()
    };
    // The largest step as a fraction of the bound, and the ticks on which the fade moved it
    // (more than rounding).
    let mut largest_fade_rate: f64 = 0.0;
    let mut fade_steps = 0;
    for w in sp[i_kill..i_recovering].windows(2) {
        if w[1].feedback != Setpoint::FEEDBACK_FAULT {
            continue;
        }
        let step = (offset(w[1]) - offset(w[0])).abs();
        let dt = stamp(w[1]) - stamp(w[0]);
        assert!(
            step <= per_second * (dt + 50e-6) + 1e-12,
            "the commanded VRP moved {step} m against the plan's in {dt} s of fault mode"
        );
        largest_fade_rate = largest_fade_rate.max(step / (per_second * dt));
        fade_steps += usize::from(step > 1e-9);
    }
    let last_fault = sp[i_recovering - 1];
    assert_eq!(last_fault.feedback, Setpoint::FEEDBACK_FAULT);
    assert!(
        offset(last_fault) < 1e-6,
        "still {} m off the plan's VRP at the end of the fault",
        offset(last_fault)
    );

    // The fade back in lasts recovery_time whatever the gap between the state it left off at
    // (the plan's, after this long a fault) and the restarted estimator's (the gap computed
    // from the first new state and the plan at its stamp, for the figures). 20 ms for the tick
    // grid and a loaded machine.
    let t_first = first_new_stamp - plan_start;
    let desired = trajectory.sample(t_first);
    let dx = (first_new.position.to_vec3() - desired.com_position).norm();
    let dv = (first_new.velocity.to_vec3() - desired.com_velocity).norm();
    let predicted = config.fade.recovery_time;
    let recovering = stamp(&first_closed) - stamp(&first_recovering);
    assert!(
        (recovering - predicted).abs() <= 0.02,
        "the feedback took {recovering:.3} s to fade back in, the gap ({dx:.4} m, {dv:.4} m/s) needs {predicted:.3} s"
    );
    // Restart to closed loop: process start, DDS discovery, the fade. The bound is loose (a
    // loaded VM); a node that cannot take the new estimator (stamps, discovery waiting for the
    // 10 s periodic announcement) fails it.
    let restart_to_closed = closed_at.duration_since(restarted).as_secs_f64();
    let restart_to_first_state = first_new_at.duration_since(restarted).as_secs_f64();
    assert!(
        restart_to_closed < 8.0,
        "closed loop {restart_to_closed} s after the restart"
    );

    // After the recovery and to the end: the DCM error of the closed-loop ticks within the
    // bound of a nominal walk (the demo's; ticks outside closed loop: [`open_loop_ticks`]);
    // standing at the end, in closed loop, on the plan's final rest.
    let after: Vec<&Setpoint> = sp[i_closed..].to_vec();
    let open_after = open_loop_ticks(after.iter().copied());
    let max_after = after
        .iter()
        .filter(|s| s.feedback == Setpoint::FEEDBACK_CLOSED)
        .map(|s| dcm_error(s))
        .fold(0.0, f64::max);
    let max_before = sp[..i_kill]
        .iter()
        .map(|s| dcm_error(s))
        .fold(0.0, f64::max);
    assert!(
        max_after < DEFAULT_MAX_DCM_ERROR,
        "DCM error {max_after} m after the recovery"
    );
    let last = sp[sp.len() - 1];
    assert_eq!(
        (last.state, last.plan_id),
        (Setpoint::STATE_STANDING, FAULT_PLAN_ID)
    );
    assert!(
        sp[i_standing..]
            .iter()
            .any(|s| s.feedback == Setpoint::FEEDBACK_CLOSED),
        "never in closed loop while standing after the walk"
    );
    assert!(dcm_error(last) < 1e-3, "{last:?}");
    assert!(
        (last.com_position.x - 0.4).abs() < 0.01 && last.com_position.y.abs() < 0.01,
        "{last:?}"
    );

    println!(
        "estimator restart: fault mode {:.0} ms after the last estimate; gap {gap_span:.3} s, {} setpoints ({faulty} not closed loop, {gap_ticks:.0} ticks), largest stamp gap {:.1} ms; \
         restart -> first state {:.3} s -> closed loop {restart_to_closed:.3} s (fade back in {recovering:.3} s, predicted {predicted:.3} s for {:.2} mm, {:.2} mm/s); \
         fade out over {fade_steps} ticks at up to {:.2} of the bound {:.3} mm/ms; eCMP outside the support max {:.2e} m, CoP off sole max {:.1e} m; guard passed/clamped/feed-forward/held {guard_counts:?}; \
         max DCM error {:.2} mm before the kill, {:.2} mm after the recovery ({open_after} setpoints after it not in closed loop; faults {faults}, recovered {recoveries}); stamps: last old {last_old_stamp:.3}, first new {first_new_stamp:.3}",
        fault_after * 1e3,
        gap.len(),
        gap_largest * 1e3,
        restart_to_first_state,
        dx * 1e3,
        dv * 1e3,
        largest_fade_rate,
        per_second,
        max_ecmp_outside,
        max_cop_outside,
        max_before * 1e3,
        max_after * 1e3,
    );
}

// ---------------------------------------------------------------------------------------------
// 2. The node killed and restarted while the estimator runs

#[test]
fn node_killed_and_restarted_while_the_estimator_runs() {
    let _serial = serial_dds_test();
    let d = DOMAIN_NODE_RESTART;
    let setpoints =
        TopicLog::<Setpoint>::start(d, topics::SETPOINT, deep_reliable_qos(), "faults_sp");
    let states =
        TopicLog::<ComState>::start(d, topics::COM_STATE, deep_best_effort_qos(), "faults_cs");
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, "node_restart_mock");
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "node_restart_node");
    let (i_standing, _, _) = setpoints.wait_for(
        0,
        "the first node standing in closed loop",
        START_TIMEOUT,
        |s| s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED,
    );
    // A quarter of a second of standing, then SIGKILL.
    let settle = stamp(&setpoints.since(i_standing)[0].1) + 0.25;
    setpoints.wait_for(
        i_standing,
        "0.25 s of standing",
        Duration::from_secs(5),
        |s| stamp(s) >= settle,
    );
    node.kill();
    let killed_wall = Time::now().as_secs_f64();
    let first_node_setpoints = setpoints.len();
    let last_command = setpoints.since(first_node_setpoints - 1)[0].1.contact_force;
    let (i_state_at_kill, _, at_kill) =
        states.wait_for(0, "a state at the kill", Duration::from_secs(5), |s| {
            s.header.stamp.as_secs_f64() >= killed_wall
        });

    // The estimator keeps going without its command source: it keeps simulating and
    // publishing at its rate on the last command it got (zero-order hold). A standing command
    // balances gravity up to the standing DCM error (µm: the horizontal force is
    // (m / b²) · (x − eCMP) ≈ 441 N/m · 1 µm), so over 1.5 s the CoM moves less than
    // 0.5 · (0.5 mN / 36 kg) · (1.5 s)² ≈ 0.02 mm: 1 mm is a bound with room; a walking command
    // held would move it by metres.
    let watch = 1.5;
    states.wait_for(
        i_state_at_kill,
        "1.5 s of states without a node",
        Duration::from_secs(10),
        |s| s.header.stamp.as_secs_f64() >= killed_wall + watch,
    );
    let alone: Vec<ComState> = states
        .since(i_state_at_kill)
        .into_iter()
        .map(|(_, s)| s)
        .filter(|s| s.header.stamp.as_secs_f64() <= killed_wall + watch)
        .collect();
    let rate = dcm_walking_tools::mock::MockConfig::default().rate;
    for w in alone.windows(2) {
        assert!(
            w[1].header.stamp.as_secs_f64() > w[0].header.stamp.as_secs_f64(),
            "stamps not increasing"
        );
    }
    assert!(
        alone.len() as f64 >= 0.8 * watch * rate,
        "only {} states in {watch} s without a node",
        alone.len()
    );
    let drift = alone
        .iter()
        .map(|s| (s.position.to_vec3() - at_kill.position.to_vec3()).norm())
        .fold(0.0, f64::max);
    assert!(
        drift < 1e-3,
        "the CoM moved {drift} m while no node commanded it"
    );
    assert!(
        mock.is_running(),
        "the estimator stopped: {}",
        mock.output()
    );

    // A new node: it finds the estimator, takes its states and stands on them.
    let restarted = Instant::now();
    let restarted_wall = Time::now().as_secs_f64();
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "node_restart_node2");
    let (i_new, new_at, first_new) = setpoints.wait_for(
        first_node_setpoints,
        "a setpoint of the new node",
        START_TIMEOUT,
        |s| stamp(s) > restarted_wall,
    );
    let restart_to_standing = new_at.duration_since(restarted).as_secs_f64();
    assert_eq!(first_new.state, Setpoint::STATE_STANDING, "{first_new:?}");
    assert_eq!(
        first_new.feedback,
        Setpoint::FEEDBACK_CLOSED,
        "{first_new:?}"
    );
    assert!(!first_new.estimate_stale, "{first_new:?}");
    let standing_end = stamp(&first_new) + 0.3;
    setpoints.wait_for(i_new, "0.3 s of standing", Duration::from_secs(5), |s| {
        stamp(s) >= standing_end
    });
    let standing: Vec<(Instant, Setpoint)> = setpoints.since(i_new);
    let max_standing_error = standing
        .iter()
        .map(|(_, s)| dcm_error(s))
        .fold(0.0, f64::max);
    assert!(
        max_standing_error < 1e-3,
        "DCM error {max_standing_error} m standing on the new node"
    );

    // It accepts a plan and walks it in closed loop through the estimator: had the estimator
    // not taken the new node's commands, its CoM would stay put and the DCM error would grow
    // to the size of the steps (0.1 m and more).
    let plan = Plan::from_yaml_str(&short_plan(0.0)).unwrap();
    let plan_id = 902;
    let client =
        PlanClient::new(&DdsConfig::loopback(d).unwrap(), "faults_client", "world").unwrap();
    client.wait_for_node(START_TIMEOUT).unwrap();
    client.send(&plan, plan_id).unwrap();
    let answer = client.wait_answer(plan_id, START_TIMEOUT).unwrap();
    assert_eq!(answer.status, PlanStatus::ACCEPTED, "{answer:?}");
    let i_end = walk_to_standing(&client, plan_id, &setpoints, i_new);
    let walk: Vec<Setpoint> = setpoints
        .since(i_new)
        .into_iter()
        .map(|(_, s)| s)
        .filter(|s| s.plan_id == plan_id)
        .collect();
    let max_walk_error = walk.iter().map(dcm_error).fold(0.0, f64::max);
    assert!(
        max_walk_error < DEFAULT_MAX_DCM_ERROR,
        "DCM error {max_walk_error} m walking on the new node"
    );
    let open_walk = open_loop_ticks(&walk);
    let last = &setpoints.since(i_end)[0].1;
    assert!((last.com_position.x - 0.2).abs() < 0.01, "{last:?}");
    // The estimator's own CoM walked there: it took the new node's commands.
    let simulated = states.since(states.len() - 1)[0].1.position;
    assert!(
        (simulated.x - 0.2).abs() < 0.01 && simulated.y.abs() < 0.01,
        "the estimator's CoM is at {simulated:?} after the walk"
    );
    drop(client);

    let report = node.interrupt();
    assert!(report.contains("plans accepted 1, rejected 0"), "{report}");
    let published: u64 = report
        .split("(published ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no published count in {report}"));
    let mock_log = mock.interrupt();
    let commands: u64 = mock_log
        .lines()
        .find(|l| l.contains("stopped after"))
        .and_then(|l| l.split(" steps: ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no command count in {mock_log}"));
    println!(
        "node restart: estimator alone {watch} s, {} states, CoM drift {:.4} mm (held command {:?} N); \
         restart -> first setpoint (standing, closed loop) {restart_to_standing:.3} s; standing DCM error max {:.3} mm; \
         walk max DCM error {:.2} mm ({open_walk} setpoints not in closed loop); estimator commands {commands} (first node {first_node_setpoints} setpoints, second {published})",
        alone.len(),
        drift * 1e3,
        last_command,
        max_standing_error * 1e3,
        max_walk_error * 1e3,
    );
}

// ---------------------------------------------------------------------------------------------
// 3. The plan client vanishing mid-walk

/// The helper's environment: the plan id to send (set only when a test starts it).
const HELPER_PLAN_ID: &str = "DCM_WALKING_FAULTS_HELPER_PLAN_ID";
/// The helper's plan file.
const HELPER_PLAN_FILE: &str = "DCM_WALKING_FAULTS_HELPER_PLAN_FILE";

/// Not a test: run by [`plan_client_vanishing_mid_walk`] as a process of its own (this test
/// binary with `--ignored --exact helper_lingering_plan_client`). Sends the plan of
/// `$DCM_WALKING_FAULTS_HELPER_PLAN_FILE` as `$DCM_WALKING_FAULTS_HELPER_PLAN_ID`, prints
/// `client: accepted` (or the other answer) and lingers until it is killed (at most 60 s).
/// Without the variables it does nothing.
#[test]
#[ignore = "helper process of plan_client_vanishing_mid_walk"]
fn helper_lingering_plan_client() {
    let (Ok(id), Ok(file)) = (
        std::env::var(HELPER_PLAN_ID),
        std::env::var(HELPER_PLAN_FILE),
    ) else {
        return;
    };
    let plan = Plan::from_yaml_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    let id: u32 = id.parse().unwrap();
    let dds = DdsConfig::from_env().unwrap();
    let client = PlanClient::new(&dds, "faults_lingering_client", "world").unwrap();
    client.wait_for_node(START_TIMEOUT).unwrap();
    client.send(&plan, id).unwrap();
    let answer = client.wait_answer(id, START_TIMEOUT).unwrap();
    // On a line of its own: libtest has printed "test NAME ... " without a newline.
    println!(
        "\nclient: {} {}",
        PlanStatus::status_name(answer.status),
        answer.reason
    );
    std::thread::sleep(Duration::from_secs(60));
}

#[test]
fn plan_client_vanishing_mid_walk() {
    let _serial = serial_dds_test();
    let d = DOMAIN_CLIENT_VANISHES;
    // Three walks one after the other, each from where the previous one ended.
    let files: Vec<std::path::PathBuf> = (0..3)
        .map(|k| plan_file(&format!("client{k}"), &short_plan(0.2 * f64::from(k))))
        .collect();
    let file_args: Vec<&str> = files.iter().map(|f| f.to_str().unwrap()).collect();
    let setpoints =
        TopicLog::<Setpoint>::start(d, topics::SETPOINT, deep_reliable_qos(), "faults_sp");
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, "client_mock");
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "client_node");
    setpoints.wait_for(0, "standing in closed loop", START_TIMEOUT, |s| {
        s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED
    });
    // The statuses, watched from a participant that stays.
    let watcher =
        PlanClient::new(&DdsConfig::loopback(d).unwrap(), "faults_watcher", "world").unwrap();
    watcher.wait_for_node(START_TIMEOUT).unwrap();

    // Walks `plan_id` (the walk from x0), sent by `send` (which returns once the sender is
    // gone), to its end and checks the walk from the sender's departure on. Returns (largest
    // stamp gap, max DCM error).
    let walk = |plan_id: u32, x0: f64, send: &mut dyn FnMut()| {
        let from = setpoints.len();
        send();
        let gone = Time::now().as_secs_f64();
        wait_status(
            &watcher,
            plan_id,
            PlanStatus::ACCEPTED,
            Instant::now() + START_TIMEOUT,
        );
        let i_end = walk_to_standing(&watcher, plan_id, &setpoints, from);
        let after: Vec<Setpoint> = setpoints
            .since(from)
            .into_iter()
            .map(|(_, s)| s)
            .filter(|s| stamp(s) >= gone)
            .collect();
        let refs: Vec<&Setpoint> = after.iter().collect();
        assert!(
            after
                .iter()
                .any(|s| s.plan_id == plan_id && s.state == Setpoint::STATE_WALKING),
            "plan {plan_id}: no walking setpoint after its sender left"
        );
        for s in &after {
            assert!(all_finite(s), "{s:?}");
        }
        let open_loop = open_loop_ticks(&after);
        let gap = largest_gap(&refs);
        assert!(
            gap <= 0.05,
            "plan {plan_id}: the setpoint stream paused {gap} s"
        );
        let max_error = after.iter().map(dcm_error).fold(0.0, f64::max);
        assert!(
            max_error < DEFAULT_MAX_DCM_ERROR,
            "plan {plan_id}: DCM error {max_error} m"
        );
        let end = &setpoints.since(i_end)[0].1;
        assert!((end.com_position.x - x0 - 0.2).abs() < 0.01, "{end:?}");
        (gap, max_error, open_loop)
    };

    // (a) `dcm_walking publish-plan` exits (cleanly) right after ACCEPTED.
    let (gap_a, error_a, open_a) = walk(903, 0.0, &mut || publish_plan(file_args[0], 903, d));

    // (b) A client killed (SIGKILL) right after ACCEPTED: its participant, with a reliable
    // reader of /dcm/plan_status, stays matched to the node until its lease runs out.
    let (gap_b, error_b, open_b) = walk(904, 0.2, &mut || {
        let me = std::env::current_exe().unwrap();
        let mut helper = ExeChild::spawn(
            me.to_str().unwrap(),
            &[
                "--exact",
                "helper_lingering_plan_client",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ],
            &[(HELPER_PLAN_ID, "904"), (HELPER_PLAN_FILE, file_args[1])],
            d,
            "lingering_client_904",
        );
        helper.wait_stdout_line("client: ", START_TIMEOUT, "the lingering client's answer");
        helper.kill();
        assert!(
            helper.stdout().contains("client: accepted"),
            "{}",
            helper.output()
        );
    });

    // (c) Later, new clients while the killed one is still matched: first more answers than
    // the status writer keeps (its history, DEFAULT_DEPTH) — a writer whose send window were
    // that history, counted from the oldest sample any matched reliable reader has not
    // acknowledged, would stop answering here for everyone until the dead reader's lease ran
    // out — then a plan to walk.
    let dds = DdsConfig::loopback(d).unwrap();
    let newcomer = PlanClient::new(&dds, "faults_newcomer", "world").unwrap();
    newcomer.wait_for_node(START_TIMEOUT).unwrap();
    // Its stance (x = 0) is not where the feet stand (x = 0.4).
    let misplaced = Plan::from_yaml_str(&short_plan(0.0)).unwrap();
    let rejections = DEFAULT_DEPTH + 2;
    for id in (910..).take(rejections) {
        newcomer.send(&misplaced, id).unwrap();
        let answer = newcomer.wait_answer(id, START_TIMEOUT).unwrap();
        assert_eq!(answer.status, PlanStatus::REJECTED, "{answer:?}");
        assert!(answer.reason.contains("stands"), "{}", answer.reason);
    }
    drop(newcomer);
    let (gap_c, error_c, open_c) = walk(905, 0.4, &mut || publish_plan(file_args[2], 905, d));
    drop(watcher);
    let report = node.interrupt();
    assert!(
        report.contains(&format!("plans accepted 3, rejected {rejections}")),
        "{report}"
    );
    assert_eq!(
        topic_counts(&report, topics::PLAN_STATUS),
        [9 + rejections as u64, 0, 0],
        "{report}"
    );
    mock.interrupt();
    for f in &files {
        let _ = std::fs::remove_file(f);
    }
    println!(
        "plan client vanishing: largest setpoint gap {:.1} / {:.1} / {:.1} ms, max DCM error {:.2} / {:.2} / {:.2} mm, \
         setpoints not in closed loop {open_a} / {open_b} / {open_c} (sender exited / sender killed / new sender); \
         {rejections} rejections answered while the killed sender was matched",
        gap_a * 1e3,
        gap_b * 1e3,
        gap_c * 1e3,
        error_a * 1e3,
        error_b * 1e3,
        error_c * 1e3
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Peers see a stopped node leave at once

/// A participant of the test's own that sees the node's plan subscription (through a plan
/// publisher) and the estimator's state publisher (through a state subscription). ros2-client
/// reports matches through its `Spinner`, which runs on a thread here.
struct GraphPeer {
    plans: CountingPublisher<FootstepPlan>,
    states: ros2_client::Subscription<ComState>,
    node: ros2_client::Node,
    _context: ros2_client::Context,
    spinner: Option<std::thread::JoinHandle<()>>,
}

impl GraphPeer {
    fn new(domain: u16) -> GraphPeer {
        let context = dds_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
        let mut node = new_node(&context, "/", "faults_graph_peer").unwrap();
        let plans = create_publisher::<FootstepPlan>(
            &mut node,
            topics::FOOTSTEP_PLAN,
            one_shot_publisher_qos(Duration::from_secs(1)),
        )
        .unwrap();
        let states = create_subscription::<ComState>(
            &mut node,
            topics::COM_STATE,
            latest_only_subscription_qos(),
        )
        .unwrap();
        let spinner = node.spinner().unwrap();
        let spinner = Some(std::thread::spawn(move || {
            let _ = smol::block_on(spinner.spin());
        }));
        GraphPeer {
            plans,
            states,
            node,
            _context: context,
            spinner,
        }
    }

    /// Subscriptions to `/dcm/footstep_plan` matched (the node's).
    fn node_subscriptions(&self) -> usize {
        self.plans.subscription_count(&self.node)
    }

    /// Publishers of `/dcm/com_state` matched (the estimator's).
    fn estimator_publishers(&self) -> usize {
        self.states.get_publisher_count(&self.node)
    }

    /// Waits (at most `timeout`) until `count()` is `wanted`; returns how long that took, or
    /// `None` if it did not happen.
    fn wait_count(
        &self,
        count: impl Fn(&GraphPeer) -> usize,
        wanted: usize,
        timeout: Duration,
    ) -> Option<Duration> {
        let start = Instant::now();
        loop {
            if count(self) == wanted {
                return Some(start.elapsed());
            }
            if start.elapsed() >= timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for GraphPeer {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(spinner) = self.spinner.take() {
            let _ = join_within(spinner, ros_support::STOP_TIMEOUT, "graph peer spinner");
        }
    }
}

/// How soon after SIGINT a peer must no longer see the node's or the estimator's endpoints:
/// the executable's shutdown (the loop and DDS threads stop within a tick and a 20 ms poll,
/// then the participant is dropped, which announces its departure) and the announcement
/// reaching the peer. 3 s is generous for a loaded VM and still more than ten times below
/// the 40–50 s a peer waits for an unannounced departure (the lease).
const LEAVE_BOUND: Duration = Duration::from_secs(3);
/// How long a SIGKILLed node must stay visible for the contrast: well within its lease.
const GHOST_WATCH: Duration = Duration::from_secs(3);

#[test]
fn peers_see_a_stopped_node_leave_at_once() {
    let _serial = serial_dds_test();
    let d = DOMAIN_LEAVE;
    let peer = GraphPeer::new(d);
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "leave_node");
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, "leave_mock");
    assert!(
        peer.wait_count(GraphPeer::node_subscriptions, 1, START_TIMEOUT)
            .is_some(),
        "the peer never saw the node: {}",
        node.output()
    );
    assert!(
        peer.wait_count(GraphPeer::estimator_publishers, 1, START_TIMEOUT)
            .is_some(),
        "the peer never saw the estimator: {}",
        mock.output()
    );

    // SIGINT: gone at once.
    let stop = Instant::now();
    let node_log = node.interrupt();
    let node_exit = stop.elapsed();
    let node_left = peer
        .wait_count(GraphPeer::node_subscriptions, 0, LEAVE_BOUND)
        .map(|_| stop.elapsed())
        .unwrap_or_else(|| {
            panic!("the node still seen {LEAVE_BOUND:?} after SIGINT; its log:\n{node_log}")
        });
    let stop = Instant::now();
    let mock_log = mock.interrupt();
    let mock_exit = stop.elapsed();
    let mock_left = peer
        .wait_count(GraphPeer::estimator_publishers, 0, LEAVE_BOUND)
        .map(|_| stop.elapsed())
        .unwrap_or_else(|| {
            panic!("the estimator still seen {LEAVE_BOUND:?} after SIGINT; its log:\n{mock_log}")
        });

    // SIGKILL: nothing announces the departure; the peer keeps the node until its lease ends.
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "leave_node_killed");
    assert!(peer
        .wait_count(GraphPeer::node_subscriptions, 1, START_TIMEOUT)
        .is_some());
    node.kill();
    let killed = Instant::now();
    while killed.elapsed() < GHOST_WATCH {
        assert_eq!(
            peer.node_subscriptions(),
            1,
            "the killed node disappeared after {:?}: the measurement above cannot tell an announced departure",
            killed.elapsed()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    println!(
        "leaving: node exit {:.0} ms / gone for the peer {:.0} ms after SIGINT; estimator exit {:.0} ms / gone {:.0} ms; \
         a SIGKILLed node still seen after {:.1} s",
        node_exit.as_secs_f64() * 1e3,
        node_left.as_secs_f64() * 1e3,
        mock_exit.as_secs_f64() * 1e3,
        mock_left.as_secs_f64() * 1e3,
        GHOST_WATCH.as_secs_f64()
    );
}

// ---------------------------------------------------------------------------------------------
// 5. A subscriber killed: the others keep their streams (known defect)

/// The helper's environment: set only when a test starts it.
const HELPER_SUBSCRIBER: &str = "DCM_WALKING_FAULTS_HELPER_SUBSCRIBER";

/// Not a test: run by [`a_killed_reliable_subscriber_does_not_stop_the_streams_of_the_others`]
/// as a process of its own. Subscribes reliably (as a default `rclcpp` subscriber does) to
/// `/dcm/setpoint` and `/dcm/com_state`, takes what comes, prints `subscriber: receiving`
/// once both arrive and goes on until it is killed (at most 60 s). Without the variable it
/// does nothing.
#[test]
#[ignore = "helper process of a_killed_reliable_subscriber_does_not_stop_the_streams_of_the_others"]
fn helper_reliable_subscriber() {
    if std::env::var(HELPER_SUBSCRIBER).is_err() {
        return;
    }
    let context = dds_context(&DdsConfig::from_env().unwrap()).unwrap();
    let mut node = new_node(&context, "/", "faults_reliable_subscriber").unwrap();
    let qos = dcm_walking::ros::qos::reliable_subscription_qos;
    let setpoints = create_subscription::<Setpoint>(&mut node, topics::SETPOINT, qos()).unwrap();
    let states = create_subscription::<ComState>(&mut node, topics::COM_STATE, qos()).unwrap();
    let (mut got_setpoints, mut got_states, mut told) = (0u64, 0u64, false);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        while let Ok(Some(_)) = setpoints.take() {
            got_setpoints += 1;
        }
        while let Ok(Some(_)) = states.take() {
            got_states += 1;
        }
        if !told && got_setpoints > 100 && got_states > 100 {
            // On a line of its own: libtest has printed "test NAME ... " without a newline.
            println!("\nsubscriber: receiving");
            told = true;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// How long the others' streams are watched after the kill \[s\]: RustDDS gives a reliable
/// writer a send window of 8192 samples (`DEFAULT_WRITER_MAX_SAMPLES`, no resource limits
/// being set), counted from the oldest sample any matched reliable reader has not
/// acknowledged; a dead reader acknowledges nothing, so at 1 kHz the window is full 8.2 s
/// after the kill, and the dead reader stays matched until its lease ends (40–50 s later).
/// 12 s shows whether the streams outlive a full window.
const DEAD_SUBSCRIBER_WATCH: f64 = 12.0;

/// A reliable subscriber of the node's setpoints and of the estimator's states is killed
/// (SIGKILL: a crash, the OOM killer, `kill -9` of `ros2 topic echo`). The node's and the
/// estimator's other subscribers must keep their streams, and the node its estimates.
///
/// Measured (domain 205, RustDDS 0.15.1 as locked): the setpoint stream stops for every
/// subscriber 8.19 s after the kill and resumes 51.8 s after it (a 43.6 s gap; the node
/// counted 43 544 setpoints dropped); the estimator's state stream the same, so the node
/// falls into its fault mode. Nothing in this crate can shorten it today: the window and
/// the lease (5 × the 10 s announcement period) are RustDDS constants, and best-effort
/// writers would not match default (reliable) ROS 2 subscribers.
#[test]
#[ignore = "known defect: a SIGKILLed reliable subscriber stops the node's and the estimator's streams for every subscriber from 8.2 s after its death until its lease ends (~50 s); see the doc comment"]
fn a_killed_reliable_subscriber_does_not_stop_the_streams_of_the_others() {
    let _serial = serial_dds_test();
    let d = DOMAIN_DEAD_SUBSCRIBER;
    let setpoints =
        TopicLog::<Setpoint>::start(d, topics::SETPOINT, deep_reliable_qos(), "faults_sp");
    let states =
        TopicLog::<ComState>::start(d, topics::COM_STATE, deep_best_effort_qos(), "faults_cs");
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, "dead_subscriber_mock");
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, "dead_subscriber_node");
    setpoints.wait_for(0, "standing in closed loop", START_TIMEOUT, |s| {
        s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED
    });
    let me = std::env::current_exe().unwrap();
    let mut subscriber = ExeChild::spawn(
        me.to_str().unwrap(),
        &[
            "--exact",
            "helper_reliable_subscriber",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ],
        &[(HELPER_SUBSCRIBER, "1")],
        d,
        "reliable_subscriber",
    );
    subscriber.wait_stdout_line(
        "subscriber: receiving",
        START_TIMEOUT,
        "the subscriber receiving both streams",
    );
    subscriber.kill();
    let killed = Time::now().as_secs_f64();
    let from = setpoints.len();
    let end = killed + DEAD_SUBSCRIBER_WATCH;
    // The recorder's own stream ends at the kill + the watch, or stops: either way the wait
    // ends by then (plus the time for the last samples to arrive).
    let deadline = Instant::now() + Duration::from_secs_f64(DEAD_SUBSCRIBER_WATCH + 2.0);
    while Instant::now() < deadline
        && setpoints
            .since(setpoints.len().saturating_sub(1))
            .first()
            .is_none_or(|(_, s)| stamp(s) < end)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    let after: Vec<Setpoint> = setpoints
        .since(from)
        .into_iter()
        .map(|(_, s)| s)
        .filter(|s| stamp(s) <= end)
        .collect();
    let last = after.last().map_or(killed, stamp);
    let refs: Vec<&Setpoint> = after.iter().collect();
    let gap = largest_gap(&refs).max(end - last);
    let open_loop = after
        .iter()
        .filter(|s| s.feedback != Setpoint::FEEDBACK_CLOSED)
        .count();
    let state_stamps: Vec<f64> = states
        .since(0)
        .into_iter()
        .map(|(_, s)| s.header.stamp.as_secs_f64())
        .filter(|t| (killed..=end).contains(t))
        .collect();
    let last_state = state_stamps.last().copied().unwrap_or(killed);
    let state_gap = state_stamps
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(end - last_state, f64::max);
    let report = node.interrupt();
    let mock_log = mock.interrupt();
    let stale = report
        .split("stale ticks ")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .unwrap_or("?");
    let mock_dropped = mock_log
        .lines()
        .find(|l| l.contains("stopped after"))
        .and_then(|l| l.split(", ").find(|p| p.ends_with("sends dropped")))
        .unwrap_or("?");
    println!(
        "dead subscriber: {} setpoints in {DEAD_SUBSCRIBER_WATCH} s after the kill, the last {:.3} s after it, largest gap {gap:.3} s; \
         {} states, the last {:.3} s after the kill, largest gap {state_gap:.3} s; node: {open_loop} setpoints seen not in closed loop, stale ticks {stale}, /dcm/setpoint sent/dropped/failed {:?}; estimator: {mock_dropped}",
        after.len(),
        last - killed,
        state_stamps.len(),
        last_state - killed,
        topic_counts(&report, topics::SETPOINT)
    );
    assert!(
        gap <= 0.05,
        "the setpoint stream stopped for {gap:.3} s after a subscriber was killed"
    );
    assert!(
        state_gap <= 0.05,
        "the estimator's state stream stopped for {state_gap:.3} s after a subscriber was killed"
    );
    assert_eq!(open_loop, 0, "the node lost its estimates");
    assert!(
        stale.starts_with('0'),
        "the node ran {stale} ticks on a stale estimate"
    );
    assert_eq!(topic_counts(&report, topics::SETPOINT)[1], 0, "{report}");
}

// ---------------------------------------------------------------------------------------------
// 6. A process stopped and continued (SIGSTOP, SIGCONT) mid-walk
//
// On Linux `epoll_wait` returns EINTR after a stop and continue even without a signal handler
// (signal(7)); RustDDS 0.15.1 ended its event loop and its discovery loop on that error, and
// the process went on ticking deaf and mute (vendor/README.md). These tests stop a process in
// the middle of a walk, continue it, and require its stream back within [`RESUME_WITHIN`], its
// stream still flowing a second later, and the walk finished: standing in closed loop after
// 100 ms; after the node's 1 s stop the estimator's plant is far off the plan (it ran on the
// node's last force), and the node must report it beyond the support ([`Expect`]).

/// Longest time from the continue to the stopped process's next sample received here.
const RESUME_WITHIN: Duration = Duration::from_millis(50);

/// Which process is stopped.
#[derive(Clone, Copy, Debug)]
enum Stopped {
    Node,
    Estimator,
}

/// How a stopped-and-continued walk must end.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    /// Standing on the plan's final rest in closed loop.
    Recovered,
    /// The robot is beyond what any VRP in the support can take back (the estimator's plant
    /// ran on the node's last force for the whole stop): the node says so on /diagnostics.
    BeyondSupport,
}

/// Walks [`FAULT_PLAN`], stops `which` for `pause` 1.2 s into the walk (the CoM moving at
/// about 0.25 m/s), continues it, and checks its stream resumes, the walk finishes, and the
/// end is what `expect` says.
fn stopped_and_continued_mid_walk(which: Stopped, pause: Duration, d: u16, expect: Expect) {
    let _serial = serial_dds_test();
    let setpoints =
        TopicLog::<Setpoint>::start(d, topics::SETPOINT, deep_reliable_qos(), "stop_sp");
    let states =
        TopicLog::<ComState>::start(d, topics::COM_STATE, deep_best_effort_qos(), "stop_cs");
    let diagnostics =
        TopicLog::<DiagnosticArray>::start(d, topics::DIAGNOSTICS, deep_reliable_qos(), "stop_dg");
    let tag = format!("stopped_{which:?}_{}ms", pause.as_millis());
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, &format!("{tag}_mock"));
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, &format!("{tag}_node"));
    setpoints.wait_for(0, "the node standing in closed loop", START_TIMEOUT, |s| {
        s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED
    });
    let plan = Plan::from_yaml_str(FAULT_PLAN).unwrap();
    let plan_id = 906;
    let client = PlanClient::new(&DdsConfig::loopback(d).unwrap(), "stop_client", "world").unwrap();
    client.wait_for_node(START_TIMEOUT).unwrap();
    client.send(&plan, plan_id).unwrap();
    let (i_walk, _, first) = setpoints.wait_for(0, "the walk", START_TIMEOUT, |s| {
        s.plan_id == plan_id && s.state == Setpoint::STATE_WALKING
    });
    let stop_at = stamp(&first) + 1.2;
    setpoints.wait_for(i_walk, "1.2 s of walking", Duration::from_secs(5), |s| {
        stamp(s) >= stop_at
    });

    let victim = match which {
        Stopped::Node => &mut node,
        Stopped::Estimator => &mut mock,
    };
    victim.signal(libc::SIGSTOP);
    std::thread::sleep(pause);
    let (n_setpoints, n_states) = (setpoints.len(), states.len());
    victim.signal(libc::SIGCONT);
    let continued = Instant::now();
    // The stopped process's own stream: the node's setpoints, the estimator's states.
    let resumed_at = match which {
        Stopped::Node => {
            setpoints
                .wait_for(
                    n_setpoints,
                    "a setpoint after the continue",
                    Duration::from_secs(2),
                    |_| true,
                )
                .1
        }
        Stopped::Estimator => {
            states
                .wait_for(
                    n_states,
                    "a CoM state after the continue",
                    Duration::from_secs(2),
                    |_| true,
                )
                .1
        }
    };
    let resume = resumed_at.saturating_duration_since(continued);
    // Still flowing a second later (the defect: a stream that came back for a moment from
    // buffers and then stopped for good).
    std::thread::sleep(Duration::from_secs(1));
    let later = (setpoints.len() - n_setpoints, states.len() - n_states);
    assert!(
        later.0 >= 800 && later.1 >= 800,
        "{tag}: in the second after the continue {} setpoints and {} states arrived",
        later.0,
        later.1
    );
    let i_end = walk_to_standing(&client, plan_id, &setpoints, i_walk);
    let last = setpoints.since(i_end)[0].1.clone();
    // Where the robot is after the continue: the DCM error of the first state stamped after
    // it against the plan at its stamp.
    let b =
        (NodeConfig::default().controller.vrp_height / dcm_walking::core::types::GRAVITY).sqrt();
    let plan_start = stamp(&first) - first.plan_time;
    let after_continue = stamp(&setpoints.since(n_setpoints)[0].1);
    let state = states
        .since(0)
        .into_iter()
        .map(|(_, s)| s)
        .find(|s| s.header.stamp.as_secs_f64() >= after_continue)
        .expect("a state after the continue");
    let planned = Trajectory::new(&plan)
        .unwrap()
        .sample(state.header.stamp.as_secs_f64() - plan_start);
    let returned = (state.position.to_vec3() + state.velocity.to_vec3() * b - planned.dcm).norm();
    let beyond = diagnostics.since(0).into_iter().find_map(|(_, a)| {
        a.status.into_iter().find(|s| {
            s.level == DiagnosticStatus::ERROR
                && diag_value(s, "beyond_support_ticks").is_some_and(|t| t != "0")
        })
    });
    drop(client);
    let node_log = node.interrupt();
    let mock_log = mock.interrupt();
    for (who, log) in [("node", &node_log), ("estimator", &mock_log)] {
        assert!(
            !log.contains("poll failed") && !log.contains("Failed in waiting of poll"),
            "{tag}: the {who}'s DDS loops ended: {log}"
        );
    }
    println!(
        "{tag}: stopped {} ms, its stream back {:.1} ms after the continue; {} setpoints and {} \
         states in the next second; DCM error {:.1} mm after the continue; walk finished, \
         standing at x = {:.3} m, feedback {}; beyond the support reported: {}",
        pause.as_millis(),
        resume.as_secs_f64() * 1e3,
        later.0,
        later.1,
        returned * 1e3,
        last.com_position.x,
        last.feedback,
        beyond
            .as_ref()
            .map_or("no".to_owned(), |s| format!("{:?}", s.message)),
    );
    match expect {
        Expect::Recovered => {
            assert_eq!(
                last.feedback,
                Setpoint::FEEDBACK_CLOSED,
                "{tag}: not in closed loop after the walk: {last:?}\nnode: {node_log}"
            );
            assert!(
                (last.com_position.x - 0.4).abs() < 0.02,
                "{tag}: standing at {:?} after the walk",
                last.com_position
            );
        }
        Expect::BeyondSupport => {
            // Farther off the plan than any VRP of the stance can take back (the soles are
            // 0.22 m long), and the node says so.
            assert!(returned > 0.3, "{tag}: only {returned} m off the plan");
            let status = beyond.unwrap_or_else(|| {
                panic!("{tag}: no /diagnostics ERROR with beyond_support_ticks\n{node_log}")
            });
            assert!(status.message.contains("beyond"), "{}", status.message);
        }
    }
    assert!(
        resume <= RESUME_WITHIN,
        "{tag}: the stream came back {resume:?} after the continue (at most {RESUME_WITHIN:?})"
    );
}

#[test]
fn node_stopped_100_ms_and_continued_mid_walk() {
    stopped_and_continued_mid_walk(
        Stopped::Node,
        Duration::from_millis(100),
        DOMAIN_NODE_STOPPED,
        Expect::Recovered,
    );
}

#[test]
#[ignore = "issue 20, open: after a 1 s stop the outcome depends on the instant and on the mock's plant, which applies the last force for the whole second (no command timeout yet, issue 18): mostly 0.4 m off the plan and reported beyond the support, but one CI run returned 0.2 mm off and still reported beyond the support 653 ticks later; the expectation needs the mock's command timeout and a walk paused over the node's own stall"]
fn node_stopped_1_s_and_continued_mid_walk() {
    // Stopped 1 s, the node leaves the estimator's plant under its last force for that long:
    // the point mass travels far off the plan (a robot whose controller froze for a second
    // falls). No VRP in the support brings it back, so the node must not claim to, and must
    // say so: the streams resume, the walk's plan finishes, and /diagnostics reports the DCM
    // error beyond the support (the hand-over to a capture step).
    stopped_and_continued_mid_walk(
        Stopped::Node,
        Duration::from_secs(1),
        DOMAIN_NODE_STOPPED_LONG,
        Expect::BeyondSupport,
    );
}

#[test]
fn estimator_stopped_100_ms_and_continued_mid_walk() {
    stopped_and_continued_mid_walk(
        Stopped::Estimator,
        Duration::from_millis(100),
        DOMAIN_ESTIMATOR_STOPPED,
        Expect::Recovered,
    );
}
