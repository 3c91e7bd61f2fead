//! The node's ROS 2 side beyond its topics, over DDS on loopback:
//! * its parameter services in the request form of rmw_fastrtps (ros2-client's own client,
//!   `ServiceMapping::Enhanced`) — list, describe, get, get types, set, set atomically — and a
//!   gain set while it stands taking effect from the next tick on, bad values refused with
//!   their reason and nothing changed;
//! * the same services in the form of rmw_cyclonedds (16-byte header; a Cyclone DDS client in
//!   Python), also for the mock estimator;
//! * `ros_discovery_info` read by Cyclone DDS (what `ros2 node list` / `ros2 node info` read):
//!   the node under its remapped name and namespace with its readers and writers;
//! * `/rosout`: state changes, plan answers and parameter changes, with the node's name;
//! * the robot description from `/robot_description` (transient local), waited for at start.

mod ros_support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use dcm_walking::core::types::{Vec3, GRAVITY};
use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{self, Setpoint};
use dcm_walking::ros::node::{
    robot_description_qos, NodeConfig, NodeReport, RobotDescriptionMsg, RobotSource,
    NODE_PARAMETERS,
};
use dcm_walking::ros::qos::{create_publisher, reliable_subscription_qos};
use dcm_walking_tools::mock::{MockConfig, MockEndpoints};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::*;
use ros2_client::{Client, Context, Message, Name, Node, ServiceMapping, ServiceTypeName};
use ros_support::{interop_script, join_within, serial_dds_test, PythonChild, STOP_TIMEOUT};

const DOMAIN_FASTRTPS: u16 = 191;
const DOMAIN_CYCLONE: u16 = 192;
const DOMAIN_NODE_INFO: u16 = 193;
const DOMAIN_ROSOUT: u16 = 194;
const DOMAIN_DESCRIPTION: u16 = 195;

/// A node (and optionally a mock estimator) on threads of their own on `domain`.
struct Nodes {
    stop: Arc<AtomicBool>,
    node: Option<JoinHandle<Result<NodeReport, String>>>,
    mock: Option<JoinHandle<Result<(), String>>>,
}

impl Nodes {
    fn start(domain: u16, config: NodeConfig, mock: Option<(MockConfig, MockEndpoints)>) -> Nodes {
        let dds = DdsConfig::loopback(domain).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let node = std::thread::spawn(move || {
            dcm_walking::ros::node::run(&dds, config, &flag).map_err(|e| e.to_string())
        });
        let mock = mock.map(|(config, endpoints)| {
            let flag = Arc::clone(&stop);
            std::thread::spawn(move || {
                dcm_walking_tools::mock::run_with(&dds, &config, &endpoints, &flag)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            })
        });
        Nodes {
            stop,
            node: Some(node),
            mock,
        }
    }

    fn stop(mut self) -> NodeReport {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(m) = self.mock.take() {
            join_within(m, STOP_TIMEOUT, "mock estimator")
                .unwrap()
                .unwrap();
        }
        let n = self.node.take().unwrap();
        join_within(n, STOP_TIMEOUT, "node").unwrap().unwrap()
    }
}

impl Drop for Nodes {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(m) = self.mock.take() {
            let _ = join_within(m, STOP_TIMEOUT, "mock estimator");
        }
        if let Some(n) = self.node.take() {
            let _ = join_within(n, STOP_TIMEOUT, "node");
        }
    }
}

/// A parameter client of node `target` in the fastrtps form (ros2-client's Enhanced mapping).
struct ParamClient {
    list: Client<ListParametersRequest, ListParametersResponse>,
    describe: Client<DescribeParametersRequest, DescribeParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    types: Client<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Client<SetParametersRequest, SetParametersResponse>,
    set_atomically: Client<SetParametersRequest, SetParametersAtomicallyResponse>,
    _node: Node,
    _context: Context,
}

fn client<Req: Message + Clone + 'static, Resp: Message + 'static>(
    node: &mut Node,
    target: &str,
    service: &str,
    type_name: &str,
) -> Client<Req, Resp> {
    node.create_client(
        ServiceMapping::Enhanced,
        &Name::new(target, service).unwrap(),
        &ServiceTypeName::new("rcl_interfaces", type_name),
        reliable_subscription_qos(),
        reliable_subscription_qos(),
    )
    .unwrap()
}

impl ParamClient {
    fn new(domain: u16, target: &str) -> ParamClient {
        let context = dds_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
        let mut node = new_node(&context, "/", "test_param_client").unwrap();
        ParamClient {
            list: client(&mut node, target, "list_parameters", "ListParameters"),
            describe: client(
                &mut node,
                target,
                "describe_parameters",
                "DescribeParameters",
            ),
            get: client(&mut node, target, "get_parameters", "GetParameters"),
            types: client(
                &mut node,
                target,
                "get_parameter_types",
                "GetParameterTypes",
            ),
            set: client(&mut node, target, "set_parameters", "SetParameters"),
            set_atomically: client(
                &mut node,
                target,
                "set_parameters_atomically",
                "SetParametersAtomically",
            ),
            _node: node,
            _context: context,
        }
    }
}

/// Calls `client`, re-sending every 0.5 s (a request sent before discovery matched is lost)
/// for at most 20 s.
fn call<Req: Message + Clone + 'static, Resp: Message + 'static>(
    client: &Client<Req, Resp>,
    request: Req,
) -> Resp {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        let answer = smol::block_on(smol::future::or(
            async { client.async_call_service(request.clone()).await.ok() },
            async {
                smol::Timer::after(Duration::from_millis(500)).await;
                None
            },
        ));
        if let Some(a) = answer {
            return a;
        }
    }
    panic!("no answer from the parameter service within 20 s");
}

fn double(name: &str, x: f64) -> raw::Parameter {
    raw::Parameter {
        name: name.to_owned(),
        value: ros2_client::ParameterValue::Double(x).into(),
    }
}

fn get_f64(c: &ParamClient, name: &str) -> f64 {
    let r = call(
        &c.get,
        GetParametersRequest {
            names: vec![name.to_owned()],
        },
    );
    assert_eq!(r.values[0].ptype, raw::ParameterType::DOUBLE, "{name}");
    r.values[0].double_value
}

/// The k_ξ a setpoint was computed with, from (2.17a): r_vrp = ξ + k_ξ b e − b ξ̇_d, when its
/// DCM error is large enough to tell and the output guard passed it.
fn gain_of(s: &Setpoint, b: f64) -> Option<f64> {
    let e = s.dcm_error.x;
    (s.guard == Setpoint::GUARD_PASSED && e.abs() > 2e-3)
        .then(|| (s.commanded_vrp.x - s.measured_dcm.x + b * s.dcm_velocity.x) / (b * e))
}

fn stamp(s: &Setpoint) -> f64 {
    s.header.stamp.as_secs_f64()
}

fn now() -> f64 {
    dcm_walking::ros::node::io::system_seconds()
}

#[test]
fn fastrtps_form_services_and_a_gain_set_while_standing_takes_effect_at_the_next_tick() {
    let _serial = serial_dds_test();
    // A constant push on the plant keeps a steady DCM error e = ΔF b / (m k_ξ), so every
    // setpoint tells the gain it was computed with.
    let mut mock = MockConfig::default();
    mock.plant.external_force = Vec3::new(10.0, 0.0, 0.0);
    let nodes = Nodes::start(
        DOMAIN_FASTRTPS,
        NodeConfig::default(),
        Some((mock, MockEndpoints::default())),
    );
    let recorder = std::thread::spawn(|| {
        let r = ros_support::SetpointRecorder::new(DOMAIN_FASTRTPS);
        r.wait_first(Duration::from_secs(20));
        r.record_for(Duration::from_secs(4))
    });
    let c = ParamClient::new(DOMAIN_FASTRTPS, "/dcm_walking");

    let listed = call(
        &c.list,
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    );
    let declared: Vec<&str> = NODE_PARAMETERS.iter().map(|d| d.name).collect();
    assert_eq!(listed.result.names, declared);

    let described = call(
        &c.describe,
        DescribeParametersRequest {
            names: vec!["k_xi".into(), "rate".into()],
        },
    );
    let (k, rate) = (&described.values[0], &described.values[1]);
    assert_eq!((k.name.as_str(), k.r#type, k.read_only), ("k_xi", 3, false));
    assert!(k.description.contains("[1/s]") && k.description.contains("[0.001, 1000.0]"));
    assert_eq!(
        (
            k.floating_point_range[0].from_value,
            k.floating_point_range[0].to_value
        ),
        (0.001, 1000.0)
    );
    assert!(
        rate.read_only && rate.description.contains("[Hz]"),
        "{rate:?}"
    );

    let got = call(
        &c.get,
        GetParametersRequest {
            names: vec!["k_xi".into(), "world_frame".into(), "nope".into()],
        },
    );
    assert_eq!(got.values[0].double_value, 4.0);
    assert_eq!(got.values[1].string_value, "world");
    assert_eq!(got.values[2].ptype, raw::ParameterType::NOT_SET);
    let types = call(
        &c.types,
        GetParameterTypesRequest {
            names: vec!["loop_priority".into(), "initial_left_foot".into()],
        },
    );
    assert_eq!(
        types.values,
        [
            raw::ParameterType::INTEGER,
            raw::ParameterType::DOUBLE_ARRAY
        ]
    );

    // Let the robot stand a while on k_ξ = 4, then set 2.5.
    std::thread::sleep(Duration::from_secs(2));
    let before_set = now();
    let set = call(
        &c.set,
        SetParametersRequest {
            parameter: vec![
                double("k_xi", 2.5),
                double("rate", 500.0),
                double("k_xi", -1.0),
            ],
        },
    );
    let answered = now();
    let ok: Vec<bool> = set.results.iter().map(|r| r.successful).collect();
    assert_eq!(ok, [true, false, false], "{:?}", set.results);
    assert!(
        set.results[1].reason.contains("read-only"),
        "{:?}",
        set.results[1]
    );
    assert!(
        set.results[2].reason.contains("[0.001, 1000.0]"),
        "{:?}",
        set.results[2]
    );
    assert_eq!(get_f64(&c, "k_xi"), 2.5);

    // Atomically: one bad value refuses all; good ones change together.
    let r = call(
        &c.set_atomically,
        SetParametersRequest {
            parameter: vec![double("k_xi", 3.0), double("mass", -2.0)],
        },
    );
    assert!(
        !r.result.successful && r.result.reason.contains("mass"),
        "{r:?}"
    );
    assert_eq!(get_f64(&c, "k_xi"), 2.5);
    assert_eq!(get_f64(&c, "mass"), 36.0);
    let r = call(
        &c.set_atomically,
        SetParametersRequest {
            parameter: vec![
                double("max_estimate_age", 0.08),
                double("stance_position_tolerance", 0.03),
            ],
        },
    );
    assert!(r.result.successful, "{r:?}");
    assert_eq!(get_f64(&c, "max_estimate_age"), 0.08);

    let setpoints = recorder.join().unwrap();
    let report = nodes.stop();
    assert!(report.published_ticks > 1000, "{report}");
    let b = (0.8 / GRAVITY).sqrt();
    let old: Vec<f64> = setpoints
        .iter()
        .filter(|s| stamp(s) < before_set)
        .filter_map(|s| gain_of(s, b))
        .collect();
    let new: Vec<f64> = setpoints
        .iter()
        .filter(|s| stamp(s) > answered)
        .filter_map(|s| gain_of(s, b))
        .collect();
    assert!(
        old.len() > 100 && new.len() > 100,
        "{} {}",
        old.len(),
        new.len()
    );
    for k in &old {
        assert!((k - 4.0).abs() < 1e-6, "before the set: k_xi {k}");
    }
    for k in &new {
        assert!(
            (k - 2.5).abs() < 1e-6,
            "after the set was answered: k_xi {k}"
        );
    }
    // The steady DCM error grew as 1/k_ξ.
    let last = setpoints.last().unwrap();
    let expected = 10.0 * b / (36.0 * 2.5);
    assert!(
        (last.dcm_error.x - expected).abs() < 0.3 * expected,
        "{} vs {expected}",
        last.dcm_error.x
    );
}

fn lines(out: &str, prefix: &str) -> Vec<String> {
    out.lines()
        .filter(|l| l.starts_with(prefix))
        .map(str::to_owned)
        .collect()
}

#[test]
fn cyclone_form_services_of_the_node_and_the_mock_estimator() {
    let _serial = serial_dds_test();
    let nodes = Nodes::start(
        DOMAIN_CYCLONE,
        NodeConfig::default(),
        Some((MockConfig::default(), MockEndpoints::default())),
    );
    let script = interop_script("param_client.py");
    let node = PythonChild::spawn(
        DOMAIN_CYCLONE,
        &script,
        &[
            "/dcm_walking",
            "25",
            "list",
            "--",
            "get",
            "k_xi",
            "rate",
            "--",
            "describe",
            "k_xi",
            "--",
            "set",
            "k_xi=3.0",
            "rate=10.0",
            "mass=-1",
            "--",
            "get",
            "k_xi",
        ],
    )
    .finish();
    let out = &node.stdout;
    let names = lines(out, "names ");
    assert_eq!(names.len(), 1, "{out}");
    assert!(
        names[0].contains("k_xi,") && names[0].contains("use_sim_time"),
        "{out}"
    );
    let values = lines(out, "value ");
    assert_eq!(
        values,
        [
            "value k_xi 3 4.0",
            "value rate 3 1000.0",
            "value k_xi 3 3.0"
        ],
        "{out}"
    );
    let described = lines(out, "descriptor ");
    assert!(
        described[0].starts_with("descriptor k_xi 3 False 0.001 1000.0 | DCM feedback gain"),
        "{out}"
    );
    let set = lines(out, "set ");
    assert_eq!(set[0], "set k_xi ok", "{out}");
    assert!(
        set[1].starts_with("set rate refused parameter rate is read-only"),
        "{out}"
    );
    assert!(
        set[2].starts_with("set mass refused") && set[2].contains("0.001"),
        "{out}"
    );

    // The mock estimator: every parameter read-only.
    let mock = PythonChild::spawn(
        DOMAIN_CYCLONE,
        &script,
        &[
            "/mock_estimator",
            "25",
            "get",
            "mass",
            "--",
            "describe",
            "force_lag",
            "--",
            "set",
            "mass=40.0",
        ],
    )
    .finish();
    let out = &mock.stdout;
    assert_eq!(lines(out, "value "), ["value mass 3 36.0"], "{out}");
    assert!(
        lines(out, "descriptor ")[0].starts_with("descriptor force_lag 3 True 0.0 1000000.0"),
        "{out}"
    );
    assert!(
        lines(out, "set ")[0].starts_with("set mass refused parameter mass is read-only"),
        "{out}"
    );
    nodes.stop();
}

#[test]
fn ros_discovery_info_shows_the_remapped_node_with_its_readers_and_writers() {
    let _serial = serial_dds_test();
    let args = dcm_walking::ros::args::RosArgs::parse([
        "--ros-args",
        "-r",
        "__node:=walker",
        "-r",
        "__ns:=/robot",
        "-r",
        "/dcm/vrp:=/robot/vrp_cmd",
    ])
    .unwrap();
    let config = NodeConfig::from_ros_args(&args).unwrap();
    let nodes = Nodes::start(DOMAIN_NODE_INFO, config, None);
    let out = PythonChild::spawn(
        DOMAIN_NODE_INFO,
        &interop_script("node_info.py"),
        &["/robot/walker", "25"],
    )
    .finish()
    .stdout;
    assert!(out.lines().any(|l| l == "node /robot walker"), "{out}");
    for needed in [
        "reader rt/dcm/com_state",
        "reader rt/dcm/footstep_plan",
        "writer rt/robot/vrp_cmd",
        "writer rt/dcm/setpoint",
        "writer rt/dcm/plan_status",
        "writer rt/rosout",
        "writer rt/parameter_events",
        "reader rq/robot/walker/get_parametersRequest",
        "writer rr/robot/walker/get_parametersReply",
        "reader rq/robot/walker/set_parametersRequest",
        "writer rr/robot/walker/describe_parametersReply",
        "writer ros_discovery_info",
    ] {
        assert!(
            out.lines().any(|l| l == needed),
            "missing {needed:?} in:\n{out}"
        );
    }
    assert!(!out.contains("unknown:"), "{out}");
    assert!(!out.contains("rt/dcm/vrp\n"), "{out}");
    nodes.stop();
}

#[test]
fn rosout_carries_state_changes_plan_answers_and_parameter_changes_with_the_node_name() {
    let _serial = serial_dds_test();
    // What the executables install (`exe::main_with`); stderr quiet.
    dcm_walking::ros::rosout::install("off");
    let dds = DdsConfig::loopback(DOMAIN_ROSOUT).unwrap();
    let context = dds_context(&dds).unwrap();
    let mut listener = new_node(&context, "/", "test_rosout_listener").unwrap();
    let rosout = listener
        .create_subscription::<ros2_client::Log>(&context.get_rosout_topic(), None)
        .unwrap();
    let config = NodeConfig {
        namespace: "/robot".into(),
        ..NodeConfig::default()
    };
    let nodes = Nodes::start(
        DOMAIN_ROSOUT,
        config,
        Some((MockConfig::default(), MockEndpoints::default())),
    );
    let c = ParamClient::new(DOMAIN_ROSOUT, "/robot/dcm_walking");
    let mut log = RosoutLog {
        subscription: rosout,
        lines: Vec::new(),
    };
    log.wait("first CoM estimate: controller standing");
    let r = call(
        &c.set,
        SetParametersRequest {
            parameter: vec![double("k_xi", 3.0), double("vrp_height", 0.9)],
        },
    );
    assert!(r.results[0].successful && !r.results[1].successful);
    log.wait("parameter k_xi set");
    log.wait("parameter vrp_height refused");
    // A plan for a stance the robot does not stand in is rejected, with the reason.
    let plan = dcm_walking::core::plan::Plan::from_yaml_str(
        &std::fs::read_to_string(ros_support::crate_path("config/plans/walk.yaml")).unwrap(),
    )
    .unwrap();
    let mut shifted = plan.clone();
    for step in &mut shifted.footsteps {
        step.position.x += 0.5;
    }
    let answer = dcm_walking_tools::publish::publish_plan(
        &dds,
        &shifted,
        7,
        "world",
        Duration::from_secs(20),
    )
    .unwrap();
    assert_eq!(answer.status, msg::PlanStatus::REJECTED);
    log.wait("plan 7 rejected");
    let answer =
        dcm_walking_tools::publish::publish_plan(&dds, &plan, 8, "world", Duration::from_secs(20))
            .unwrap();
    assert_eq!(
        answer.status,
        msg::PlanStatus::ACCEPTED,
        "{}",
        answer.reason
    );
    log.wait("plan 8 accepted");
    log.wait("controller standing -> walking (plan 8)");
    nodes.stop();
    log.take();
    let logs = &log.lines;
    let ours: Vec<_> = logs
        .iter()
        .filter(|(n, _, _)| n == "robot.dcm_walking")
        .collect();
    assert!(ours.len() >= 5, "{logs:?}");
    // Warnings at warn level (30), information at info (20).
    assert!(logs
        .iter()
        .any(|(_, l, m)| *l == 30 && m.contains("plan 7 rejected")));
    assert!(logs
        .iter()
        .any(|(_, l, m)| *l == 20 && m.contains("plan 8 accepted")));
    drop(log);
    drop(listener);
}

/// `/rosout` lines received: logger name, level, message.
struct RosoutLog {
    subscription: ros2_client::Subscription<ros2_client::Log>,
    lines: Vec<(String, u8, String)>,
}

impl RosoutLog {
    fn take(&mut self) {
        while let Ok(Some((l, _))) = self.subscription.take() {
            self.lines
                .push((l.name().to_owned(), l.get_level(), l.get_msg().to_owned()));
        }
    }

    /// Waits (at most 20 s) for a line containing `what`.
    fn wait(&mut self, what: &str) {
        let deadline = Instant::now() + Duration::from_secs(20);
        while !self.lines.iter().any(|(_, _, m)| m.contains(what)) {
            assert!(
                Instant::now() < deadline,
                "no {what:?} on /rosout: {:?}",
                self.lines
            );
            self.take();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

#[test]
fn the_robot_description_is_taken_from_the_topic_and_explicit_parameters_win() {
    let _serial = serial_dds_test();
    let urdf = std::fs::read_to_string(ros_support::crate_path("config/robot/biped.urdf")).unwrap();
    let config_file = ros_support::crate_path("config/robot/biped.yaml");
    // robot_state_publisher: transient local, so a node that starts later still gets it.
    let context = dds_context(&DdsConfig::loopback(DOMAIN_DESCRIPTION).unwrap()).unwrap();
    let mut publisher_node = new_node(&context, "/", "robot_state_publisher").unwrap();
    let publisher = create_publisher::<RobotDescriptionMsg>(
        &mut publisher_node,
        "/robot_description",
        robot_description_qos()
            .reliability_reliable(ros2_client::qos::WhenFull::Wait(Duration::from_millis(100))),
    )
    .unwrap();
    publisher.publish(RobotDescriptionMsg { data: urdf.clone() });

    let mut params = dcm_walking::ros::args::Parameters::default();
    use dcm_walking::ros::args::ParamValue;
    params.set("robot_description_timeout", ParamValue::Double(20.0));
    params.set(
        "robot_config_file",
        ParamValue::String(config_file.display().to_string()),
    );
    params.set("foot_width", ParamValue::Double(0.1));
    let config = NodeConfig::from_parameters(&params).unwrap();
    assert_eq!(config.robot, RobotSource::Topic { timeout_ms: 20_000 });
    let nodes = Nodes::start(DOMAIN_DESCRIPTION, config, None);
    let c = ParamClient::new(DOMAIN_DESCRIPTION, "/dcm_walking");
    let robot: dcm_walking::core::robot::RobotConfig =
        dcm_walking::core::yaml::from_str(&std::fs::read_to_string(&config_file).unwrap()).unwrap();
    let model = dcm_walking::core::robot::RobotModel::from_urdf_str(&urdf, &robot).unwrap();
    assert!((get_f64(&c, "mass") - model.mass()).abs() < 1e-9);
    assert!((get_f64(&c, "vrp_height") - model.nominal_com_height()).abs() < 1e-9);
    assert!((get_f64(&c, "foot_length") - model.foot_length()).abs() < 1e-9);
    assert_eq!(get_f64(&c, "foot_width"), 0.1);
    nodes.stop();

    // Nothing on the topic: the node refuses to start once the timeout is over.
    let mut params = dcm_walking::ros::args::Parameters::default();
    params.set("robot_description_timeout", ParamValue::Double(0.5));
    params.set(
        "robot_config_file",
        ParamValue::String(config_file.display().to_string()),
    );
    let config = NodeConfig::from_parameters(&params).unwrap();
    let flag = AtomicBool::new(false);
    let e = dcm_walking::ros::node::run(
        &DdsConfig::loopback(DOMAIN_DESCRIPTION + 1).unwrap(),
        config,
        &flag,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("no robot description arrived on /robot_description within 0.5 s"),
        "{e}"
    );
    drop(publisher);
    drop(publisher_node);
}
