//! The ROS 2 package files checked by independent tools (Python, from scripts/setup's venv):
//! package.xml by catkin_pkg; msg/*.msg by rosbags, which also decodes the CDR bytes the Rust
//! structs produce and must re-encode them to the very same bytes (this pins field order and
//! types); the parameter file by this crate's own parser.

mod ros_support;

use std::collections::BTreeMap;
use std::process::Command;

use dcm_walking::ros::args::Parameters;
use dcm_walking::ros::msg::*;
use dcm_walking::ros::rate::RATE_RANGE_HZ;
use ros_support::{
    assert_same, cdr_case, crate_path, interop_script, python, to_value, write_cdr_cases, CdrCase,
};
use serde_json::Value;

fn run_python(args: &[&str]) -> String {
    let out = Command::new(python())
        .args(args)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("cannot run the interop Python");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "python {args:?} failed:\nstdout:\n{stdout}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn package_xml_is_a_valid_format_3_ament_cmake_interface_package() {
    let out = run_python(&[
        interop_script("check_package.py").to_str().unwrap(),
        crate_path("package.xml").to_str().unwrap(),
    ]);
    let lines: Vec<&str> = out.lines().collect();
    for needed in [
        "name dcm_walking",
        "format 3",
        "build_type ament_cmake",
        "group rosidl_interface_packages",
        "dep buildtool_depends ament_cmake",
        "dep buildtool_depends rosidl_default_generators",
        "dep build_depends std_msgs",
        "dep build_depends geometry_msgs",
        "dep build_depends builtin_interfaces",
        "dep exec_depends rosidl_default_runtime",
        "dep exec_depends launch_ros",
        "valid",
    ] {
        assert!(lines.contains(&needed), "missing {needed:?} in:\n{out}");
    }
}

#[test]
fn cmake_generates_every_msg_and_installs_executables_where_ros2_run_looks() {
    let cmake = std::fs::read_to_string(crate_path("CMakeLists.txt")).unwrap();
    for needed in [
        "project(dcm_walking",
        "find_package(ament_cmake REQUIRED)",
        "rosidl_generate_interfaces(${PROJECT_NAME}",
        "msg/*.msg",
        "DEPENDENCIES builtin_interfaces std_msgs geometry_msgs",
        "DESTINATION lib/${PROJECT_NAME}",
        "install(DIRECTORY launch config DESTINATION share/${PROJECT_NAME})",
        "ament_package()",
        // find_program(REQUIRED) needs 3.18.
        "cmake_minimum_required(VERSION 3.18)",
        // cargo runs on every build (it is incremental), so a Rust change is always rebuilt.
        "add_custom_target(${PROJECT_NAME}_rust ALL\n  COMMAND \"${CARGO_EXECUTABLE}\" build",
    ] {
        assert!(cmake.contains(needed), "CMakeLists.txt lacks {needed:?}");
    }
    assert!(
        !cmake.contains("add_custom_command("),
        "a custom command with outputs and no DEPENDS never reruns after a Rust change"
    );
    // The launch file at least compiles (launch_ros itself is not installed here).
    run_python(&[
        "-c",
        "import sys; compile(open(sys.argv[1]).read(), sys.argv[1], 'exec')",
        crate_path("launch/dcm_walking.launch.py").to_str().unwrap(),
    ]);
}

#[test]
fn params_file_parses_for_both_nodes() {
    let text = std::fs::read_to_string(crate_path("config/dcm_walking.yaml")).unwrap();
    for node in ["/dcm_walking", "/mock_estimator"] {
        let p = Parameters::from_params_yaml(&text, node, "config/dcm_walking.yaml").unwrap();
        let rate = p.f64_or("rate", f64::NAN).unwrap();
        assert!(
            rate >= RATE_RANGE_HZ.0 && rate <= RATE_RANGE_HZ.1,
            "{node}: rate {rate}"
        );
        assert_eq!(p.string_or("world_frame", "").unwrap(), "world");
    }
}

// ------------------------------------------------------------------------------------------
// Messages

fn header(k: i32) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000 + k,
            nanosec: 123_456_789,
        },
        frame_id: "world_frame".to_owned(),
    }
}

fn point(a: f64) -> Point {
    Point {
        x: a,
        y: a + 0.25,
        z: a - 0.5,
    }
}

fn vector(a: f64) -> Vector3 {
    Vector3 {
        x: -a,
        y: 2.0 * a,
        z: a + 1.0,
    }
}

fn foot_wrench(a: f64, contact: u8) -> FootWrench {
    FootWrench {
        contact,
        wrench: Wrench {
            force: vector(a),
            torque: vector(a + 0.5),
        },
        reference_point: point(a + 1.0),
        cop: point(a + 1.5),
    }
}

fn footstep(side: u8, a: f64) -> Footstep {
    Footstep {
        side,
        pose: Pose {
            position: point(a),
            orientation: Quaternion::from_yaw(a),
        },
        duration: 0.7 + a,
        swing_height: 0.04 + a,
    }
}

fn foot_motion(a: f64, state: u8) -> FootMotion {
    FootMotion {
        state,
        swing_phase: 0.25 + a,
        pose: Pose {
            position: point(a),
            orientation: Quaternion::from_yaw(a),
        },
        twist: Twist {
            linear: vector(a + 0.1),
            angular: vector(a + 0.2),
        },
        accel: Accel {
            linear: vector(a + 0.3),
            angular: vector(a + 0.4),
        },
    }
}

/// One sample of every type, with distinct values in every field so a swapped field or a
/// wrong width cannot decode to the same thing.
fn cases() -> Vec<CdrCase> {
    vec![
        cdr_case(PointStamped {
            header: header(1),
            point: point(0.125),
        }),
        cdr_case(WrenchStamped {
            header: header(2),
            wrench: Wrench {
                force: vector(3.0),
                torque: vector(-4.0),
            },
        }),
        cdr_case(Pose {
            position: point(1.0),
            orientation: Quaternion::from_yaw(0.3),
        }),
        cdr_case(DiagnosticArray {
            header: header(3),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "dcm_walking: loop".to_owned(),
                message: "2 overruns".to_owned(),
                hardware_id: "".to_owned(),
                values: vec![
                    KeyValue {
                        key: "overruns".to_owned(),
                        value: "2".to_owned(),
                    },
                    KeyValue {
                        key: "dropped".to_owned(),
                        value: "0".to_owned(),
                    },
                ],
            }],
        }),
        cdr_case(FootstepPlan {
            header: header(4),
            plan_id: 77,
            support: FootstepPlan::SUPPORT_HEEL_TO_TOE,
            start: FootstepPlan::START_SEED,
            ending: FootstepPlan::ENDING_LAST_FOOT,
            stance: FootstepPlan::STANCE_CURRENT,
            vrp_height: 0.8,
            double_support_duration: 0.2,
            double_support_ratio: 0.4,
            heel_to_toe_ratio: 0.3,
            heel_offset: 0.05,
            toe_offset: 0.07,
            initial_com: point(0.01),
            footsteps: vec![
                footstep(Footstep::SIDE_LEFT, 0.0),
                footstep(Footstep::SIDE_RIGHT, 0.1),
                footstep(Footstep::SIDE_LEFT, 0.2),
            ],
        }),
        cdr_case(FootstepPlan {
            footsteps: Vec::new(),
            ..FootstepPlan::default()
        }),
        cdr_case(ComState {
            header: header(5),
            position: point(0.3),
            velocity: vector(0.1),
        }),
        cdr_case(PlanStatus {
            header: header(6),
            plan_id: 9,
            status: PlanStatus::REJECTED,
            reason: "footsteps[2].duration = -1: must be positive".to_owned(),
        }),
        cdr_case(Setpoint {
            header: header(7),
            state: Setpoint::STATE_WALKING,
            plan_id: 3,
            footstep_index: 5,
            plan_time: 1.75,
            com_position: point(1.0),
            com_velocity: vector(1.1),
            dcm: point(1.2),
            dcm_velocity: vector(1.3),
            planned_vrp: point(1.4),
            commanded_vrp: point(1.5),
            ecmp: point(1.6),
            measured_dcm: point(1.7),
            dcm_error: vector(1.8),
            contact_force: vector(1.9),
            left: foot_wrench(2.0, FootWrench::CONTACT_TOE),
            right: foot_wrench(3.0, FootWrench::CONTACT_HEEL),
            in_transfer: true,
            transfer_from: Footstep::SIDE_RIGHT,
            transfer_progress: 0.375,
            saturated: true,
            estimate_age: 0.0625,
            estimate_stale: false,
            feedback: Setpoint::FEEDBACK_RECOVERING,
            guard: Setpoint::GUARD_CLAMPED,
            left_foot: foot_motion(4.0, FootMotion::STATE_SWING),
            right_foot: foot_motion(5.0, FootMotion::STATE_STANCE),
        }),
    ]
}

#[test]
fn msg_files_parse_and_rust_structs_encode_the_same_cdr_as_rosbags() {
    let cases = cases();
    let (dir, cases_file) = write_cdr_cases("msgs", &cases);
    let out = run_python(&[
        interop_script("check_msgs.py").to_str().unwrap(),
        crate_path("msg").to_str().unwrap(),
        cases_file.to_str().unwrap(),
    ]);
    std::fs::remove_dir_all(&dir).unwrap();

    // Every msg file parsed, with the fields of the Rust struct.
    let types: BTreeMap<&str, Vec<&str>> = out
        .lines()
        .filter_map(|l| l.strip_prefix("type "))
        .filter_map(|l| l.split_once(' '))
        .map(|(name, fields)| (name, fields.split(',').collect()))
        .collect();
    let names: Vec<&str> = types.keys().copied().collect();
    assert_eq!(
        names,
        [
            "dcm_walking/msg/ComState",
            "dcm_walking/msg/FootMotion",
            "dcm_walking/msg/FootWrench",
            "dcm_walking/msg/Footstep",
            "dcm_walking/msg/FootstepPlan",
            "dcm_walking/msg/PlanStatus",
            "dcm_walking/msg/Setpoint",
        ]
    );
    let field_names =
        |v: Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    let expected_fields = [
        (
            "dcm_walking/msg/ComState",
            field_names(to_value(&ComState::default())),
        ),
        (
            "dcm_walking/msg/FootMotion",
            field_names(to_value(&FootMotion::default())),
        ),
        (
            "dcm_walking/msg/FootWrench",
            field_names(to_value(&FootWrench::default())),
        ),
        (
            "dcm_walking/msg/Footstep",
            field_names(to_value(&Footstep::default())),
        ),
        (
            "dcm_walking/msg/FootstepPlan",
            field_names(to_value(&FootstepPlan::default())),
        ),
        (
            "dcm_walking/msg/PlanStatus",
            field_names(to_value(&PlanStatus::default())),
        ),
        (
            "dcm_walking/msg/Setpoint",
            field_names(to_value(&Setpoint::default())),
        ),
    ];
    for (name, fields) in expected_fields {
        assert_eq!(types[name], fields, "{name}: fields of .msg vs Rust struct");
    }

    // Constants agree with the Rust ones.
    let consts: BTreeMap<(String, String), i64> = out
        .lines()
        .filter_map(|l| l.strip_prefix("const "))
        .map(|l| {
            let parts: Vec<&str> = l.split(' ').collect();
            (
                (parts[0].to_owned(), parts[1].to_owned()),
                parts[2].parse().unwrap(),
            )
        })
        .collect();
    let rust_consts: [(&str, &str, u8); 31] = [
        ("Footstep", "SIDE_LEFT", Footstep::SIDE_LEFT),
        ("Footstep", "SIDE_RIGHT", Footstep::SIDE_RIGHT),
        (
            "FootstepPlan",
            "SUPPORT_SINGLE",
            FootstepPlan::SUPPORT_SINGLE,
        ),
        (
            "FootstepPlan",
            "SUPPORT_DOUBLE",
            FootstepPlan::SUPPORT_DOUBLE,
        ),
        (
            "FootstepPlan",
            "SUPPORT_HEEL_TO_TOE",
            FootstepPlan::SUPPORT_HEEL_TO_TOE,
        ),
        ("FootstepPlan", "START_REST", FootstepPlan::START_REST),
        ("FootstepPlan", "START_SEED", FootstepPlan::START_SEED),
        (
            "FootstepPlan",
            "STANCE_INCLUDED",
            FootstepPlan::STANCE_INCLUDED,
        ),
        (
            "FootstepPlan",
            "STANCE_CURRENT",
            FootstepPlan::STANCE_CURRENT,
        ),
        (
            "FootstepPlan",
            "ENDING_BETWEEN_FEET",
            FootstepPlan::ENDING_BETWEEN_FEET,
        ),
        (
            "FootstepPlan",
            "ENDING_LAST_FOOT",
            FootstepPlan::ENDING_LAST_FOOT,
        ),
        ("FootMotion", "STATE_STANCE", FootMotion::STATE_STANCE),
        ("FootMotion", "STATE_SWING", FootMotion::STATE_SWING),
        ("FootWrench", "CONTACT_SWING", FootWrench::CONTACT_SWING),
        ("FootWrench", "CONTACT_FLAT", FootWrench::CONTACT_FLAT),
        ("FootWrench", "CONTACT_HEEL", FootWrench::CONTACT_HEEL),
        ("FootWrench", "CONTACT_TOE", FootWrench::CONTACT_TOE),
        ("PlanStatus", "ACCEPTED", PlanStatus::ACCEPTED),
        ("PlanStatus", "REJECTED", PlanStatus::REJECTED),
        ("PlanStatus", "STARTED", PlanStatus::STARTED),
        ("PlanStatus", "FINISHED", PlanStatus::FINISHED),
        ("PlanStatus", "REPLACED", PlanStatus::REPLACED),
        (
            "Setpoint",
            "STATE_WAITING_FOR_ESTIMATE",
            Setpoint::STATE_WAITING_FOR_ESTIMATE,
        ),
        ("Setpoint", "STATE_STANDING", Setpoint::STATE_STANDING),
        ("Setpoint", "FEEDBACK_CLOSED", Setpoint::FEEDBACK_CLOSED),
        ("Setpoint", "FEEDBACK_FAULT", Setpoint::FEEDBACK_FAULT),
        (
            "Setpoint",
            "FEEDBACK_RECOVERING",
            Setpoint::FEEDBACK_RECOVERING,
        ),
        ("Setpoint", "GUARD_PASSED", Setpoint::GUARD_PASSED),
        ("Setpoint", "GUARD_CLAMPED", Setpoint::GUARD_CLAMPED),
        (
            "Setpoint",
            "GUARD_FEED_FORWARD",
            Setpoint::GUARD_FEED_FORWARD,
        ),
        ("Setpoint", "GUARD_HELD", Setpoint::GUARD_HELD),
    ];
    for (ty, name, value) in rust_consts {
        let key = (format!("dcm_walking/msg/{ty}"), name.to_owned());
        assert_eq!(consts.get(&key), Some(&i64::from(value)), "{ty}.{name}");
    }
    assert_eq!(
        consts.get(&(
            "dcm_walking/msg/Setpoint".to_owned(),
            "STATE_WALKING".to_owned()
        )),
        Some(&i64::from(Setpoint::STATE_WALKING))
    );
    assert_eq!(
        consts.len(),
        rust_consts.len() + 1,
        "constants in .msg files: {consts:?}"
    );

    // Every case decoded by rosbags to the values the Rust struct holds (and re-encoded to the
    // same bytes, checked by the script).
    let decoded: Vec<(&str, Value)> = out
        .lines()
        .filter_map(|l| l.strip_prefix("case "))
        .filter_map(|l| l.split_once(' '))
        .map(|(name, json)| (name, serde_json::from_str(json).unwrap()))
        .collect();
    assert_eq!(decoded.len(), cases.len(), "output:\n{out}");
    for ((name, _, rust), (py_name, ros)) in cases.iter().zip(&decoded) {
        assert_eq!(name, py_name);
        assert_same(rust, ros, name);
    }
}
