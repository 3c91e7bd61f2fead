//! Interop with an independent DDS implementation (Eclipse Cyclone DDS from PyPI, Python
//! scripts in tests/interop/) over loopback, with ROS 2 naming: `rt/<topic>` and
//! `<pkg>::msg::dds_::<Type>_`. Each test has its own ROS_DOMAIN_ID; every wait is bounded
//! and says what never arrived. The tests run one at a time ([`ros_support::serial_dds_test`]):
//! node and estimator loops of parallel tests would starve each other on a small machine.
//!
//! The Python is `$DCM_WALKING_PYTHON`, default `.venv/bin/python` (made by scripts/setup).
//! A missing interpreter fails the test: it is never skipped.

mod ros_support;

use std::time::{Duration, Instant};

use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{
    FootMotion, FootstepPlan, Header, PlanStatus, Point, PointStamped, Setpoint, Time,
};
use dcm_walking::ros::qos::{
    create_publisher, create_subscription, reliable_subscription_qos, stream_publisher_qos,
};
use dcm_walking::ros::topics;
use ros_support::{interop_script, serial_dds_test, PythonChild, Running, SetpointRecorder};

/// Domain ids of this file (distinct from every other DDS test in the suite).
const DOMAIN_POINT_STAMPED: u16 = 141;
const DOMAIN_FOOTSTEP_PLAN: u16 = 142;
const DOMAIN_NODE_PLAN: u16 = 145;
const DOMAIN_NODE_VRP: u16 = 146;

#[test]
fn cyclone_subscriber_decodes_point_stamped_from_rust() {
    let _serial = serial_dds_test();
    let wanted = 20;
    let mut child = PythonChild::spawn(
        DOMAIN_POINT_STAMPED,
        &interop_script("sub_point_stamped.py"),
        &[topics::VRP, &wanted.to_string(), "20"],
    );
    let context = dds_context(&DdsConfig::loopback(DOMAIN_POINT_STAMPED).unwrap()).unwrap();
    let mut node = new_node(&context, "/", "interop_vrp_publisher").unwrap();
    let publisher =
        create_publisher::<PointStamped>(&mut node, topics::VRP, stream_publisher_qos()).unwrap();

    // Publish at 100 Hz until the subscriber has what it wants and exits (bounded).
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut k: u32 = 0;
    while child.is_running() {
        assert!(
            Instant::now() < deadline,
            "the Cyclone subscriber did not finish within 30 s; its output so far:\n{}",
            child.kill_and_output()
        );
        publisher.publish(sample_point(k));
        k += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.finish();
    let samples = sample_lines(&out.stdout);
    assert!(
        samples.len() >= wanted,
        "expected {wanted} samples, got:\n{}",
        out.stdout
    );
    for fields in &samples {
        // Every decoded sample must be one that was sent: reconstruct it from its x.
        let [frame, sec, nanosec, x, y, z] = fields[..] else {
            panic!("malformed line {fields:?}");
        };
        let x: f64 = x.parse().unwrap();
        let sent_k = (x * 1000.0).round() as u32;
        let expected = sample_point(sent_k);
        assert_eq!(frame, expected.header.frame_id);
        assert_eq!(sec.parse::<i32>().unwrap(), expected.header.stamp.sec);
        assert_eq!(
            nanosec.parse::<u32>().unwrap(),
            expected.header.stamp.nanosec
        );
        assert_eq!(x, expected.point.x);
        assert_eq!(y.parse::<f64>().unwrap(), expected.point.y);
        assert_eq!(z.parse::<f64>().unwrap(), expected.point.z);
    }
    let stats = publisher.stats();
    assert_eq!(stats.failed, 0, "{stats:?}");
    drop(publisher);
    drop(node);
    drop(context);
}

fn sample_point(k: u32) -> PointStamped {
    PointStamped {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000 + k as i32,
                nanosec: 1000 * k,
            },
            frame_id: "world".to_owned(),
        },
        point: Point {
            x: f64::from(k) * 1e-3,
            y: 0.5,
            z: -0.25,
        },
    }
}

#[test]
fn rust_decodes_footstep_plan_from_cyclone_publisher() {
    let _serial = serial_dds_test();
    let context = dds_context(&DdsConfig::loopback(DOMAIN_FOOTSTEP_PLAN).unwrap()).unwrap();
    let mut node = new_node(&context, "/", "interop_plan_listener").unwrap();
    let subscription = create_subscription::<FootstepPlan>(
        &mut node,
        topics::FOOTSTEP_PLAN,
        reliable_subscription_qos(),
    )
    .unwrap();
    let mut child = PythonChild::spawn(
        DOMAIN_FOOTSTEP_PLAN,
        &interop_script("pub_footstep_plan.py"),
        &[topics::FOOTSTEP_PLAN, "42", "20"],
    );
    let deadline = Instant::now() + Duration::from_secs(30);
    let plan = loop {
        match subscription.take() {
            Ok(Some((plan, _info))) => break plan,
            Ok(None) => {}
            Err(e) => panic!("decoding the Cyclone FootstepPlan failed: {e}"),
        }
        assert!(
            Instant::now() < deadline,
            "no FootstepPlan from the Cyclone publisher arrived on rt{} within 30 s; its output:\n{}",
            topics::FOOTSTEP_PLAN,
            child.kill_and_output()
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let out = child.finish();
    assert!(out.stdout.contains("sent 42"), "{}", out.stdout);

    // The values written by tests/interop/pub_footstep_plan.py.
    assert_eq!(plan.header.frame_id, "world");
    assert_eq!(
        plan.header.stamp,
        Time {
            sec: 1_700_000_000,
            nanosec: 250
        }
    );
    assert_eq!(plan.plan_id, 42);
    assert_eq!(
        (plan.support, plan.start, plan.ending),
        (
            FootstepPlan::SUPPORT_DOUBLE,
            FootstepPlan::START_REST,
            FootstepPlan::ENDING_BETWEEN_FEET
        )
    );
    assert_eq!(plan.vrp_height, 0.8);
    assert_eq!(plan.double_support_duration, 0.2);
    assert_eq!(plan.double_support_ratio, 0.5);
    assert_eq!(plan.heel_to_toe_ratio, 0.3);
    assert_eq!(plan.heel_offset, 0.05);
    assert_eq!(plan.toe_offset, 0.07);
    assert_eq!(
        plan.initial_com,
        Point {
            x: 0.0,
            y: 0.0,
            z: 0.8
        }
    );
    let steps: Vec<(u8, f64, f64, f64, f64)> = plan
        .footsteps
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let yaw = f
                .pose
                .orientation
                .to_yaw(&format!("footsteps[{i}]"))
                .unwrap();
            (
                f.side,
                f.pose.position.x,
                f.pose.position.y,
                yaw,
                f.duration,
            )
        })
        .collect();
    let expected = [
        (0, 0.0, 0.1, 0.0, 0.7),
        (1, 0.0, -0.1, 0.0, 0.7),
        (0, 0.2, 0.1, 0.25, 0.65),
    ];
    assert_eq!(steps.len(), expected.len());
    for (got, want) in steps.iter().zip(expected) {
        assert_eq!(
            (got.0, got.1, got.2, got.4),
            (want.0, want.1, want.2, want.4)
        );
        assert!(
            (got.3 - want.3).abs() < 1e-12,
            "yaw {} vs {}",
            got.3,
            want.3
        );
    }
    drop(subscription);
    drop(node);
    drop(context);
}

#[test]
fn node_accepts_and_walks_a_footstep_plan_from_a_cyclone_publisher() {
    let _serial = serial_dds_test();
    use dcm_walking_tools::publish::PlanClient;
    let dds = DdsConfig::loopback(DOMAIN_NODE_PLAN).unwrap();
    let mut running = Running::start(DOMAIN_NODE_PLAN);
    let recorder = SetpointRecorder::new(DOMAIN_NODE_PLAN);
    recorder.wait_first(Duration::from_secs(10));
    // A status reader (transient local: it also gets statuses sent before it matched).
    let statuses = PlanClient::new(&dds, "interop_status_reader", "world").unwrap();
    let child = PythonChild::spawn(
        DOMAIN_NODE_PLAN,
        &interop_script("pub_footstep_plan.py"),
        &[topics::FOOTSTEP_PLAN, "42", "20"],
    );
    let out = child.finish();
    assert!(out.stdout.contains("sent 42"), "{}", out.stdout);
    // The plan of pub_footstep_plan.py lasts 0.7 + 0.7 + 0.65 s.
    let deadline = Instant::now() + Duration::from_secs(15);
    let mut seen = Vec::new();
    while seen.last() != Some(&PlanStatus::FINISHED) {
        let Some(status) = statuses.next_status(42, deadline) else {
            panic!(
                "plan 42 from the Cyclone publisher: statuses {:?} on {} within 15 s, FINISHED never arrived",
                seen.iter().map(|s| PlanStatus::status_name(*s)).collect::<Vec<_>>(),
                statuses.status_topic()
            );
        };
        assert_ne!(
            status.status,
            PlanStatus::REJECTED,
            "rejected: {}",
            status.reason
        );
        seen.push(status.status);
    }
    assert_eq!(
        seen,
        vec![
            PlanStatus::ACCEPTED,
            PlanStatus::STARTED,
            PlanStatus::FINISHED
        ]
    );
    // It was walked: the robot now stands past the first stance, between the last two feet.
    let after = recorder.record_for(Duration::from_millis(100));
    let last = after.last().expect("setpoints after the walk");
    assert_eq!((last.state, last.plan_id), (Setpoint::STATE_STANDING, 42));
    assert!((last.dcm.x - 0.1).abs() < 0.02, "{:?}", last.dcm);
    drop(statuses);
    running.assert_alive();
    let node = running.stop();
    assert_eq!((node.plans_accepted, node.plans_rejected), (1, 0), "{node}");
}

#[test]
fn cyclone_subscriber_decodes_the_nodes_vrp() {
    let _serial = serial_dds_test();
    let mut running = Running::start(DOMAIN_NODE_VRP);
    let recorder = SetpointRecorder::new(DOMAIN_NODE_VRP);
    recorder.wait_first(Duration::from_secs(10));
    let wanted = 200;
    let child = PythonChild::spawn(
        DOMAIN_NODE_VRP,
        &interop_script("sub_point_stamped.py"),
        &[topics::VRP, &wanted.to_string(), "20"],
    );
    let out = child.finish();
    running.assert_alive();
    let node = running.stop();
    let samples = sample_lines(&out.stdout);
    assert!(samples.len() >= wanted, "{}", out.stdout);
    let now = Time::now().sec;
    for fields in &samples {
        let [frame, sec, _nanosec, x, y, z] = fields[..] else {
            panic!("malformed line {fields:?}");
        };
        assert_eq!(frame, "world");
        // Stamped with ROS time (the system clock) of the tick.
        let sec: i32 = sec.parse().unwrap();
        assert!((now - sec).abs() <= 60, "stamp {sec} vs now {now}");
        // Standing over the default stance: the commanded VRP is the DCM, Δz_vrp above the
        // midpoint of the soles.
        let (x, y, z): (f64, f64, f64) =
            (x.parse().unwrap(), y.parse().unwrap(), z.parse().unwrap());
        assert!(x.abs() < 1e-3 && y.abs() < 1e-3, "VRP ({x}, {y})");
        assert!((z - 0.8).abs() < 1e-3, "VRP z {z}");
    }
    let vrp = node
        .publishers
        .iter()
        .find(|t| t.topic == topics::VRP)
        .unwrap();
    assert!(vrp.stats.sent >= wanted as u64, "{node}");
}

/// The fields of every `sample …` line a Python peer printed.
fn sample_lines(stdout: &str) -> Vec<Vec<&str>> {
    prefixed_lines(stdout, "sample ")
}

/// The fields after `prefix` of every line a Python peer printed that starts with it.
fn prefixed_lines<'a>(stdout: &'a str, prefix: &str) -> Vec<Vec<&'a str>> {
    stdout
        .lines()
        .filter_map(|l| l.strip_prefix(prefix))
        .map(|l| l.split(' ').collect())
        .collect()
}

const DOMAIN_NODE_FEET: u16 = 147;

#[test]
fn cyclone_subscriber_reads_the_feet_of_a_demo_walk() {
    // The node and the mock estimator walk config/plans/walk.yaml; an independent Cyclone DDS
    // reader decodes each setpoint's left_foot / right_foot (dcm_walking/FootMotion) and the
    // /dcm/foot/left PoseStamped, with types written from msg/*.msg (tests/interop/).
    let _serial = serial_dds_test();
    use dcm_walking::core::plan::Plan;
    use dcm_walking_tools::publish::PlanClient;
    let dds = DdsConfig::loopback(DOMAIN_NODE_FEET).unwrap();
    let mut running = Running::start(DOMAIN_NODE_FEET);
    let recorder = SetpointRecorder::new(DOMAIN_NODE_FEET);
    recorder.wait_first(Duration::from_secs(10));
    let plan = Plan::from_yaml_str(include_str!("../config/plans/walk.yaml")).unwrap();
    let client = PlanClient::new(&dds, "interop_feet_client", "world").unwrap();
    client.wait_for_node(Duration::from_secs(10)).unwrap();
    client.send(&plan, 43).unwrap();
    // The reader joins once the left foot swings (after the 0.8 s transfer and the first right
    // swing): RustDDS delivers the 1 kHz setpoints to a Cyclone reader at a few tens a second
    // here, so it reads the walk from there on.
    recorder.wait_for(
        "the left foot swinging in plan 43",
        Duration::from_secs(10),
        |s| s.plan_id == 43 && s.left_foot.state == FootMotion::STATE_SWING,
    );
    let child = PythonChild::spawn(
        DOMAIN_NODE_FEET,
        &interop_script("sub_feet.py"),
        &["43", "40", "25"],
    );
    let out = child.finish();
    assert!(out.stdout.contains("done"), "{}", out.stdout);
    let feet = prefixed_lines(&out.stdout, "foot ");
    let mut apex: f64 = 0.0;
    let (mut swinging, mut standing) = (0, 0);
    for fields in &feet {
        let v: Vec<f64> = fields[1..].iter().map(|x| x.parse().unwrap()).collect();
        let [state, phase, _x, _y, z, qz, qw, vx, vy, vz, wz, ax, ay, az, alpha, _t] = v[..] else {
            panic!("malformed line {fields:?}");
        };
        assert!(
            (qz * qz + qw * qw - 1.0).abs() < 1e-9,
            "yaw quaternion {qz} {qw}"
        );
        if state == 1.0 {
            swinging += 1;
            assert!((0.0..=1.0).contains(&phase), "swing phase {phase}");
            assert!((-1e-9..=0.05 + 1e-9).contains(&z), "swing height {z}");
            apex = apex.max(z);
        } else {
            assert_eq!(state, 0.0);
            standing += 1;
            // On the (flat) ground, at rest.
            assert_eq!((phase, z), (0.0, 0.0), "{fields:?}");
            assert_eq!([vx, vy, vz, wz, ax, ay, az, alpha], [0.0; 8], "{fields:?}");
        }
    }
    // At least 40 setpoints with a foot in the air (the other one stands on its foothold).
    assert!(
        swinging >= 40 && standing >= 40,
        "{swinging} swinging, {standing} standing"
    );
    assert!(apex > 0.0, "highest swing sample {apex}");
    let poses = prefixed_lines(&out.stdout, "pose ");
    assert!(!poses.is_empty(), "no PoseStamped on /dcm/foot/left");
    for fields in &poses {
        assert_eq!(fields[0], "world");
        let z: f64 = fields[3].parse().unwrap();
        assert!((-1e-9..=0.05 + 1e-9).contains(&z), "pose z {z}");
    }
    drop(client);
    running.assert_alive();
    let node = running.stop();
    assert_eq!((node.plans_accepted, node.plans_rejected), (1, 0), "{node}");
}
