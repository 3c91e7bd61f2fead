//! Recovery from the fault mode over real DDS (issue 20), with the built executables: the
//! mock estimator is killed (SIGKILL) during `config/plans/walk.yaml` and restarted 0.6 s
//! later where the robot really is — at the desired CoM *and moving at the desired CoM
//! velocity* (`initial_com_velocity`), as a restarted estimator reports the walking robot —
//! at three instants of the walk, one of them where the planned CoM moves fastest (0.525 m/s
//! at 2.91 s). The node must fade the feedback back in within `recovery_time`, close the loop,
//! keep every setpoint finite with the commanded eCMP inside the support, and finish the walk
//! standing on its final rest in closed loop, never reporting the DCM error beyond the support.
//!
//! Domains 221–223 belong to these tests; they run one at a time
//! ([`ros_support::serial_dds_test`]) and print their figures
//! (`cargo test --test ros_recovery -- --nocapture`).

mod ros_support;

use std::time::{Duration, Instant};

use dcm_walking::core::plan::Plan;
use dcm_walking::core::planner::Trajectory;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::msg::{ComState, DiagnosticArray, PlanStatus, Setpoint};
use dcm_walking::ros::node::NodeConfig;
use dcm_walking::ros::topics;
use dcm_walking_tools::publish::PlanClient;
use ros_support::walk_checks::{
    all_finite, dcm_error, diag_value, ecmp_margin, largest_gap, stamp, support_check,
    walk_to_standing,
};
use ros_support::{
    crate_path, deep_best_effort_qos, deep_reliable_qos, serial_dds_test, ExeChild, TopicLog,
};

const NODE: &str = env!("CARGO_BIN_EXE_dcm_walking_node");

/// The mock estimator's executable (tools crate).
fn mock_exe() -> &'static str {
    ros_support::exe_support::tools_exe("mock_estimator")
}

/// The node's loop under SCHED_FIFO, as in `tests/ros_faults.rs`.
const NODE_ARGS: &[&str] = &["--ros-args", "-p", "loop_priority:=50"];

/// Longest wait for a process to come up and talk (seconds on a loaded 2-core VM).
const START_TIMEOUT: Duration = Duration::from_secs(15);

/// How long the estimator is away \[s\] (plan time, which runs on the wall clock).
const OUTAGE: f64 = 0.6;

/// Plan id of the walks here.
const PLAN_ID: u32 = 920;

/// Kills the estimator `kill_at` seconds into walk.yaml and restarts it `OUTAGE` later where
/// the robot really is; checks the recovery and the end of the walk.
fn estimator_killed_and_restarted_where_the_robot_is(kill_at: f64, d: u16) {
    let _serial = serial_dds_test();
    let tag = format!("recovery_{:.0}ms", kill_at * 1e3);
    let plan_path = crate_path("config/plans/walk.yaml");
    let plan = Plan::from_yaml_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let config = NodeConfig::default().controller;
    let setpoints = TopicLog::<Setpoint>::start(
        d,
        topics::SETPOINT,
        deep_reliable_qos(),
        &format!("{tag}_sp"),
    );
    let states = TopicLog::<ComState>::start(
        d,
        topics::COM_STATE,
        deep_best_effort_qos(),
        &format!("{tag}_cs"),
    );
    let diagnostics = TopicLog::<DiagnosticArray>::start(
        d,
        topics::DIAGNOSTICS,
        deep_reliable_qos(),
        &format!("{tag}_dg"),
    );
    let mut node = ExeChild::spawn(NODE, NODE_ARGS, &[], d, &format!("{tag}_node"));
    let mut mock = ExeChild::spawn(mock_exe(), &[], &[], d, &format!("{tag}_mock"));
    setpoints.wait_for(0, "standing in closed loop", START_TIMEOUT, |s| {
        s.state == Setpoint::STATE_STANDING && s.feedback == Setpoint::FEEDBACK_CLOSED
    });
    let client = PlanClient::new(
        &DdsConfig::loopback(d).unwrap(),
        &format!("{tag}_client"),
        "world",
    )
    .unwrap();
    client.wait_for_node(START_TIMEOUT).unwrap();
    client.send(&plan, PLAN_ID).unwrap();
    let answer = client.wait_answer(PLAN_ID, START_TIMEOUT).unwrap();
    assert_eq!(answer.status, PlanStatus::ACCEPTED, "{answer:?}");

    let (i_kill, _, at_kill) =
        setpoints.wait_for(0, "the walk reaching the kill", START_TIMEOUT, |s| {
            s.plan_id == PLAN_ID
                && s.state == Setpoint::STATE_WALKING
                && s.plan_time >= kill_at
                && s.feedback == Setpoint::FEEDBACK_CLOSED
        });
    assert!(at_kill.plan_time < kill_at + 0.3, "{tag}: {at_kill:?}");
    mock.kill();
    let (i_fault, _, _) =
        setpoints.wait_for(i_kill, "the fault mode", Duration::from_secs(5), |s| {
            s.feedback == Setpoint::FEEDBACK_FAULT
        });
    // Restart where the robot is: the node runs feed-forward on the plan, so a robot without
    // its estimator is where the plan is, moving as it moves.
    let (i_restart, _, at_restart) = setpoints.wait_for(
        i_fault,
        "the restart instant",
        Duration::from_secs(5),
        |s| s.plan_time >= kill_at + OUTAGE,
    );
    assert_eq!(
        at_restart.feedback,
        Setpoint::FEEDBACK_FAULT,
        "{tag}: {at_restart:?}"
    );
    let (c, v) = (at_restart.com_position, at_restart.com_velocity);
    let position = format!("initial_com:=[{}, {}, {}]", c.x, c.y, c.z);
    let velocity = format!("initial_com_velocity:=[{}, {}, {}]", v.x, v.y, v.z);
    let restarted = Instant::now();
    let old_states = states.len();
    let mut mock = ExeChild::spawn(
        mock_exe(),
        &["--ros-args", "-p", &position, "-p", &velocity],
        &[],
        d,
        &format!("{tag}_mock2"),
    );
    let (i_back, _, first_back) = setpoints.wait_for(
        i_restart,
        "the restarted estimator's states reaching the node",
        START_TIMEOUT,
        |s| s.feedback != Setpoint::FEEDBACK_FAULT,
    );
    let (i_closed, closed_at, first_closed) = setpoints.wait_for(
        i_back,
        "closed loop after the restart",
        Duration::from_secs(5),
        |s| s.feedback == Setpoint::FEEDBACK_CLOSED,
    );
    let i_end = walk_to_standing(&client, PLAN_ID, &setpoints, i_closed);
    let end = stamp(&setpoints.since(i_end)[0].1) + 0.5;
    setpoints.wait_for(i_end, "0.5 s of standing", Duration::from_secs(5), |s| {
        stamp(s) >= end
    });
    // The newest diagnostics after the walk: every fault recovered, nothing beyond the support.
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut diag = None;
    while diag.is_none() && Instant::now() < deadline {
        diag = diagnostics.since(0).into_iter().rev().find_map(|(_, a)| {
            a.status.into_iter().find(|s| {
                diag_value(s, "feedback") == Some("closed")
                    && diag_value(s, "recoveries").is_some_and(|r| r != "0")
                    && diag_value(s, "recoveries") == diag_value(s, "faults")
            })
        });
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(client);
    let node_log = node.interrupt();
    mock.interrupt();
    let diag = diag
        .unwrap_or_else(|| panic!("{tag}: no /diagnostics with every fault recovered\n{node_log}"));

    let all = setpoints.since(0);
    let sp: Vec<&Setpoint> = all.iter().map(|(_, s)| s).collect();
    let mut ecmp_outside: f64 = 0.0;
    let mut cop_outside: f64 = 0.0;
    let mut guard_counts = [0usize; 4];
    for s in &sp[i_kill..] {
        assert!(all_finite(s), "{tag}: a non-finite setpoint: {s:?}");
        let check = support_check(s, &plan);
        ecmp_outside = ecmp_outside.max(check.ecmp_outside);
        cop_outside = cop_outside.max(check.cop_outside);
        assert!(
            check.swing_force == 0.0,
            "{tag}: a swing foot loaded: {s:?}"
        );
        guard_counts[usize::from(s.guard.min(3))] += 1;
    }
    let gap = largest_gap(&sp[i_kill..]);
    let recovering = stamp(&first_closed) - stamp(&first_back);
    // The DCM error of the restarted estimator's first state against the plan at its stamp:
    // what the node had to recover from (the fed error, `dcm_error`, starts from the fault's).
    let b = (config.vrp_height / dcm_walking::core::types::GRAVITY).sqrt();
    let plan_start = stamp(&at_kill) - at_kill.plan_time;
    let first_new = states
        .since(old_states)
        .into_iter()
        .map(|(_, s)| s)
        .find(|s| s.header.stamp.as_secs_f64() > stamp(&at_restart))
        .expect("a state of the restarted estimator");
    let desired = Trajectory::new(&plan)
        .unwrap()
        .sample(first_new.header.stamp.as_secs_f64() - plan_start);
    let returned =
        (first_new.position.to_vec3() + first_new.velocity.to_vec3() * b - desired.dcm).norm();
    let after = sp[i_back..]
        .iter()
        .map(|s| dcm_error(s))
        .fold(0.0, f64::max);
    let last = sp[sp.len() - 1];
    let rest = 0.5 * (plan.footsteps[8].position + plan.footsteps[9].position);
    println!(
        "{tag}: killed at {:.3} s (CoM at {:.3} m/s), restarted at {:.3} s moving at {:.3} m/s; \
         restart -> closed loop {:.3} s; the first new state's DCM error {:.1} mm, the DCM \
         error fed at most {:.1} mm after the return; fade back in {:.1} ms; guard passed/clamped/feed-forward/held \
         {guard_counts:?}; eCMP outside the support max {ecmp_outside:.2e} m; largest stamp \
         gap {:.1} ms; standing at ({:.3}, {:.3}) m, DCM error {:.2} mm",
        at_kill.plan_time,
        at_kill.com_velocity.x.hypot(at_kill.com_velocity.y),
        at_restart.plan_time,
        v.x.hypot(v.y),
        closed_at.duration_since(restarted).as_secs_f64(),
        returned * 1e3,
        after * 1e3,
        recovering * 1e3,
        gap * 1e3,
        last.com_position.x,
        last.com_position.y,
        dcm_error(last) * 1e3,
    );
    assert!(
        ecmp_outside <= ecmp_margin(),
        "{tag}: commanded eCMP {ecmp_outside} m outside the support"
    );
    assert!(
        cop_outside <= 1e-6,
        "{tag}: a CoP {cop_outside} m off its sole"
    );
    assert!(gap <= 0.05, "{tag}: the setpoint stream paused {gap} s");
    assert!(
        recovering <= config.fade.recovery_time + 0.02,
        "{tag}: the feedback took {recovering} s to fade back in"
    );
    assert_eq!(
        diag_value(&diag, "beyond_support_ticks"),
        Some("0"),
        "{diag:?}"
    );
    assert_eq!(
        diag_value(&diag, "estimates_rejected"),
        Some("0"),
        "{diag:?}"
    );
    assert_eq!(
        (last.state, last.plan_id, last.feedback),
        (Setpoint::STATE_STANDING, PLAN_ID, Setpoint::FEEDBACK_CLOSED),
        "{tag}: {last:?}"
    );
    assert!(dcm_error(last) < 1e-3, "{tag}: {last:?}");
    assert!(
        (last.com_position.x - rest.x).hypot(last.com_position.y - rest.y) < 0.01,
        "{tag}: standing at {:?}, the walk ends at {rest:?}",
        last.com_position
    );
}

#[test]
fn estimator_killed_1_5_s_into_walk_yaml_and_restarted_where_the_robot_is() {
    // The instant: the planned CoM at 0.49 m/s at the kill, 0.43 m/s at the restart.
    estimator_killed_and_restarted_where_the_robot_is(1.5, 221);
}

#[test]
fn estimator_restarted_where_the_com_moves_fastest() {
    // Restarted at 2.91 s, where walk.yaml's planned CoM is fastest (0.525 m/s).
    estimator_killed_and_restarted_where_the_robot_is(2.911 - OUTAGE, 222);
}

#[test]
fn estimator_killed_late_in_the_walk_and_restarted_where_the_robot_is() {
    // Killed at 4.4 s, restarted at 5.0 s with the planned CoM at 0.50 m/s, two steps before
    // the end.
    estimator_killed_and_restarted_where_the_robot_is(4.4, 223);
}
