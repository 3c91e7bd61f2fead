//! Tests of the node's parameters: defaults, `--ros-args`, the robot description, topics.

use super::*;
use crate::ros::args::ArgsError;

#[test]
fn parameters_set_the_config_and_unknown_ones_are_refused() {
    let mut p = Parameters::default();
    p.set("rate", ParamValue::Integer(500));
    p.set("world_frame", ParamValue::String("odom".into()));
    p.set("k_xi", ParamValue::Double(3.0));
    p.set(
        "initial_left_foot",
        ParamValue::DoubleArray(vec![0.0, 0.12, 0.0, 0.0]),
    );
    p.set("min_normal_force", ParamValue::Double(5.0));
    let c = NodeConfig::from_parameters(&p).unwrap();
    assert_eq!(c.rate, 500.0);
    assert_eq!(c.world_frame, "odom");
    assert_eq!(c.controller.k_xi, 3.0);
    assert_eq!(c.controller.initial_left_foot.position.y, 0.12);
    assert_eq!(c.controller.distribution.min_normal_force, 5.0);
    assert_eq!(c.controller.mass, ControllerConfig::default().mass);

    let mut bad = Parameters::default();
    bad.set("kxi", ParamValue::Double(3.0));
    assert!(matches!(
        NodeConfig::from_parameters(&bad),
        Err(NodeError::Args(ArgsError::UnknownParam { .. }))
    ));
    for (name, value) in [
        ("rate", ParamValue::Double(0.0)),
        ("world_frame", ParamValue::String(" ".into())),
        (
            "initial_right_foot",
            ParamValue::DoubleArray(vec![0.0, 1.0]),
        ),
        ("mass", ParamValue::String("heavy".into())),
    ] {
        let mut p = Parameters::default();
        p.set(name, value);
        assert!(
            matches!(NodeConfig::from_parameters(&p), Err(NodeError::Args(_))),
            "{name}"
        );
    }
    // The declared range says why.
    let mut p = Parameters::default();
    p.set("k_xi", ParamValue::Double(-1.0));
    let e = NodeConfig::from_parameters(&p).unwrap_err().to_string();
    assert!(
        e.contains("k_xi") && e.contains("[0.001, 1000.0] [1/s]"),
        "{e}"
    );
}

#[test]
fn the_declared_defaults_are_the_controller_defaults() {
    let c = NodeConfig::from_parameters(&Parameters::default()).unwrap();
    let d = ControllerConfig::default();
    assert_eq!(format!("{:?}", c.controller), format!("{d:?}"));
    assert_eq!((c.rate, c.world_frame.as_str()), (1000.0, "world"));
    assert_eq!(c.robot, RobotSource::None);
    // Every declared name has a value, in table order.
    let values = c.parameter_values();
    assert_eq!(
        values.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
        parameter_names()
    );
    for (name, value) in values {
        let decl = param_decl::find(NODE_PARAMETERS, name).unwrap();
        assert_eq!(decl.check(&value).unwrap(), value, "{name}");
        assert_eq!(decl.default.value(), value, "{name}");
        // Each row reads and writes its declared type.
        assert_eq!(decl.access.kind(), decl.kind, "{name}");
    }
    let mut d = NodeConfig::default();
    assert!(param_decl::apply_defaults(NODE_PARAMETERS, &mut d).is_ok());
}

fn robot_files() -> (String, String) {
    let root = env!("CARGO_MANIFEST_DIR");
    (
        format!("{root}/config/robot/biped.urdf"),
        format!("{root}/config/robot/biped.yaml"),
    )
}

#[test]
fn a_robot_description_sets_mass_soles_and_stance_unless_given() {
    let (urdf_path, config_path) = robot_files();
    let urdf = std::fs::read_to_string(&urdf_path).unwrap();
    let mut p = Parameters::default();
    p.set("robot_description", ParamValue::String(urdf.clone()));
    p.set("robot_config_file", ParamValue::String(config_path.clone()));
    p.set("k_xi", ParamValue::Double(3.0));
    let c = NodeConfig::from_parameters(&p).unwrap();
    let config: RobotConfig =
        crate::core::yaml::from_str(&std::fs::read_to_string(&config_path).unwrap()).unwrap();
    let model = RobotModel::from_urdf_str(&urdf, &config).unwrap();
    let expected = ControllerConfig::for_robot(&model);
    assert_eq!(c.controller.mass, expected.mass);
    assert_eq!(c.controller.vrp_height, expected.vrp_height);
    assert_eq!(c.controller.foot, expected.foot);
    assert_eq!(c.controller.initial_left_foot, expected.initial_left_foot);
    assert_eq!(c.controller.k_xi, 3.0);
    assert_eq!(
        c.robot,
        RobotSource::Loaded {
            origin: "robot_description".into()
        }
    );
    // An explicit parameter wins over the URDF; the file parameter works the same.
    let mut p = Parameters::default();
    p.set(
        "robot_description_file",
        ParamValue::String(urdf_path.clone()),
    );
    p.set("robot_config_file", ParamValue::String(config_path.clone()));
    p.set("mass", ParamValue::Double(40.0));
    let c = NodeConfig::from_parameters(&p).unwrap();
    assert_eq!(c.controller.mass, 40.0);
    assert_eq!(c.controller.foot, expected.foot);
    let values = c.parameter_values();
    assert!(values.contains(&("mass", ParamValue::Double(40.0))));
    assert!(values.contains(&("vrp_height", ParamValue::Double(expected.vrp_height))));
}

#[test]
fn a_malformed_robot_description_is_refused_with_its_reason() {
    let (_, config_path) = robot_files();
    let mut p = Parameters::default();
    p.set(
        "robot_description",
        ParamValue::String("<robot name='x'><link".into()),
    );
    p.set("robot_config_file", ParamValue::String(config_path));
    let e = NodeConfig::from_parameters(&p).unwrap_err();
    assert!(
        matches!(e, NodeError::Robot(RobotDescriptionError::Urdf { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("robot_description refused"), "{e}");
    // No robot configuration: said so.
    let mut p = Parameters::default();
    p.set("robot_description_timeout", ParamValue::Double(1.0));
    assert!(matches!(
        NodeConfig::from_parameters(&p),
        Err(NodeError::Robot(RobotDescriptionError::NoConfig))
    ));
    let mut p = Parameters::default();
    p.set(
        "robot_description_file",
        ParamValue::String("/nonexistent.urdf".into()),
    );
    assert!(matches!(
        NodeConfig::from_parameters(&p),
        Err(NodeError::Robot(RobotDescriptionError::File { .. }))
    ));
}

#[test]
fn the_auxiliary_rate_decimates_the_per_value_topics() {
    let config = |rate: f64, auxiliary: f64| {
        let mut p = Parameters::default();
        p.set("rate", ParamValue::Double(rate));
        p.set("auxiliary_rate", ParamValue::Double(auxiliary));
        NodeConfig::from_parameters(&p).unwrap()
    };
    // The default: 100 Hz of a 1 kHz loop, every 10th tick.
    let d = NodeConfig::from_parameters(&Parameters::default()).unwrap();
    assert_eq!((d.auxiliary_rate, d.auxiliary_period()), (100.0, Some(10)));
    assert_eq!(config(1000.0, 50.0).auxiliary_period(), Some(20));
    assert_eq!(config(500.0, 30.0).auxiliary_period(), Some(17));
    // At or above the loop rate (and anything rounding to one tick): every tick.
    assert_eq!(config(1000.0, 1000.0).auxiliary_period(), Some(1));
    assert_eq!(config(200.0, 10000.0).auxiliary_period(), Some(1));
    assert_eq!(config(1000.0, 700.0).auxiliary_period(), Some(1));
    // 0: not published.
    assert_eq!(config(1000.0, 0.0).auxiliary_period(), None);
    let mut p = Parameters::default();
    p.set("auxiliary_rate", ParamValue::Double(-1.0));
    assert!(matches!(
        NodeConfig::from_parameters(&p),
        Err(NodeError::Args(ArgsError::ParamRange { .. }))
    ));
}

#[test]
fn the_estimate_lead_is_shorter_than_the_period_or_off() {
    let config = |rate: f64, lead: f64| {
        let mut p = Parameters::default();
        p.set("rate", ParamValue::Double(rate));
        p.set("estimate_lead", ParamValue::Double(lead));
        NodeConfig::from_parameters(&p)
    };
    let d = NodeConfig::from_parameters(&Parameters::default()).unwrap();
    assert_eq!(d.estimate_lead, 200e-6);
    assert_eq!(config(1000.0, 0.0).unwrap().estimate_lead, 0.0);
    assert_eq!(config(250.0, 0.003).unwrap().estimate_lead, 0.003);
    match config(2000.0, 0.0005) {
        Err(NodeError::PhaseLock(e)) => {
            assert_eq!((e.lead, e.period), (0.0005, 0.0005));
            assert!(e.to_string().contains("estimate_lead 0.0005 s"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        config(1000.0, -1e-4),
        Err(NodeError::Args(ArgsError::ParamRange { .. }))
    ));
}

#[test]
fn max_estimate_age_and_use_sim_time_parameters() {
    let mut p = Parameters::default();
    p.set("max_estimate_age", ParamValue::Double(0.02));
    p.set("use_sim_time", ParamValue::Bool(false));
    let c = NodeConfig::from_parameters(&p).unwrap();
    assert_eq!(c.controller.max_estimate_age, 0.02);
    let mut p = Parameters::default();
    p.set("use_sim_time", ParamValue::Bool(true));
    assert!(matches!(
        NodeConfig::from_parameters(&p),
        Err(NodeError::SimTime)
    ));
    let mut p = Parameters::default();
    p.set("max_estimate_age", ParamValue::Double(-0.1));
    assert!(matches!(
        NodeConfig::from_parameters(&p),
        Err(NodeError::Args(ArgsError::ParamRange { .. }))
    ));
}

#[test]
fn ros_args_give_name_namespace_parameters_and_remaps() {
    let args = RosArgs::parse([
        "--ros-args",
        "-r",
        "__node:=walker",
        "-r",
        "/dcm/vrp:=/robot/vrp",
        "-p",
        "rate:=250.0",
    ])
    .unwrap();
    let c = NodeConfig::from_ros_args(&args).unwrap();
    assert_eq!(c.node_name, "walker");
    assert_eq!(c.rate, 250.0);
    assert_eq!(c.topics.vrp, "/robot/vrp");
    assert_eq!(c.topics.com, "/dcm/com");
}
