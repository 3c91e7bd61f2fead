//! Targets `ros_args` and `params_file`: the command line (`RosArgs::parse`) and ROS 2
//! parameter files (`Parameters::from_params_yaml`), each followed by what the node does with
//! the result: its name, namespace and topics, and its configuration from the parameters.

use dcm_walking::core::controller::{Controller, PlanBuilder};
use dcm_walking::ros::args::{ArgsError, ParamSource, ParamValue, Parameters, RosArgs};
use dcm_walking::ros::node::{NodeConfig, NodeTopics, DEFAULT_NODE_NAME, NODE_PARAMETERS};
use dcm_walking::ros::param_decl;
use dcm_walking::ros::rate::FixedRate;
use dcm_walking_tools::mock::MockConfig;

/// Parameters whose value names a file that `NodeConfig::from_parameters` reads: a harness does
/// no I/O, so a configuration naming one is checked only up to `param_decl::check_all`.
const FILE_PARAMETERS: [&str; 2] = ["robot_description_file", "robot_config_file"];

/// The arguments of `data`: NUL-separated, as the kernel passes `argv`. The node reads them
/// with `std::env::args`, which accepts only UTF-8, so invalid sequences are replaced (a
/// non-UTF-8 argument never reaches the parser).
pub fn argv(data: &[u8]) -> Vec<String> {
    data.split(|b| *b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect()
}

/// Feeds `data` ([`argv`]) to [`RosArgs::parse`] and, when it parses, to what the node does
/// next. Checks:
///
/// * an accepted command line gives a node name and namespace `ros2-client` accepts
///   (`NodeName::new`), and every topic of the node after its `-r` rules
///   ([`NodeTopics::remapped`]) is an absolute name `ros2-client` accepts (`Name::parse`):
///   what the parser let through cannot fail later at start;
/// * `other` is the arguments outside `--ros-args`, in order: a subsequence of the input
///   without `--ros-args`;
/// * the `-p` overrides load without any file ([`RosArgs::load_parameters`]), the last one of a
///   name winning, and the parameters they give pass or fail the node's configuration as
///   [`check_node_parameters`] requires.
pub fn fuzz_ros_args(data: &[u8]) {
    let argv = argv(data);
    let args = match RosArgs::parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let name = args.node_name_or(DEFAULT_NODE_NAME);
    if let Err(e) = ros2_client::NodeName::new(args.namespace(), name) {
        panic!(
            "accepted node name {name:?} in namespace {:?} is refused by ros2-client: {e:?}",
            args.namespace()
        );
    }
    let fqn = args.fully_qualified_name(DEFAULT_NODE_NAME);
    assert!(
        fqn.starts_with('/') && !fqn.contains("//"),
        "node name {fqn}"
    );
    let topics = NodeTopics::remapped(&args, name);
    for topic in topic_names(&topics) {
        assert!(
            topic.starts_with('/'),
            "remapped topic {topic:?} is relative"
        );
        if let Err(e) = ros2_client::Name::parse(topic) {
            panic!("remapped topic {topic:?} is refused by ros2-client: {e:?}");
        }
    }
    let mut rest = argv.iter();
    for kept in &args.other {
        assert_ne!(kept, "--ros-args");
        assert!(
            rest.any(|a| a == kept),
            "other = {:?} is not a subsequence of the input",
            args.other
        );
    }
    let overrides_only = RosArgs {
        param_sources: args
            .param_sources
            .iter()
            .filter(|s| matches!(s, ParamSource::Override(..)))
            .cloned()
            .collect(),
        ..args.clone()
    };
    let params = overrides_only
        .load_parameters(&fqn)
        .unwrap_or_else(|e| panic!("overrides without files fail to load: {e}"));
    for source in &overrides_only.param_sources {
        if let ParamSource::Override(name, _) = source {
            let last = overrides_only
                .param_sources
                .iter()
                .rev()
                .find_map(|s| match s {
                    ParamSource::Override(n, v) if n == name => Some(v),
                    _ => None,
                });
            assert_eq!(params.get(name), last, "-p {name}: the last override wins");
        }
    }
    check_node_parameters(&params);
}

/// Feeds `data` (a parameter file's text; read as UTF-8) to
/// [`Parameters::from_params_yaml`] for the node `/dcm_walking` and the mock estimator
/// `/mock_estimator`. Checks:
///
/// * errors are the file errors ([`ArgsError::ParamsFile`], [`ArgsError::BadName`],
///   [`ArgsError::BadParamValue`]);
/// * every parameter name read is one `-p NAME:=VALUE` accepts too;
/// * the node's parameters pass or fail its configuration as [`check_node_parameters`]
///   requires; the mock estimator's build its configuration or fail with a typed error.
pub fn fuzz_params_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for fqn in ["/dcm_walking", "/mock_estimator"] {
        let params = match Parameters::from_params_yaml(text, fqn, "fuzz.yaml") {
            Ok(p) => p,
            Err(
                e @ (ArgsError::ParamsFile { .. }
                | ArgsError::BadName { .. }
                | ArgsError::BadParamValue { .. }),
            ) => {
                assert!(!e.to_string().is_empty());
                continue;
            }
            Err(e) => panic!("a parameter file fails with a non-file error: {e:?}"),
        };
        for name in params.names() {
            let arg = format!("{name}:=0");
            if let Err(e) = RosArgs::parse(["--ros-args", "-p", &arg]) {
                panic!("parameter {name:?} read from a file is not a valid -p name: {e}");
            }
        }
        if fqn == "/dcm_walking" {
            check_node_parameters(&params);
        } else if let Err(e) = MockConfig::from_parameters(&params) {
            assert!(!e.to_string().is_empty());
        }
    }
}

/// The node's configuration from `params`, as `NodeConfig::from_parameters` and `run` build it
/// before any DDS: the declarations' check ([`param_decl::check_all`]) fails on exactly the
/// inputs it should (an unknown name or a value its declaration refuses) and gives values
/// that pass their declarations, and a configuration `from_parameters` accepts starts: its
/// controller, plan builder and loop clock accept it (the documented promise "a
/// configuration that passes starts"). Parameters that name files are checked up to
/// `check_all`; a set of checked values already configured in this process is not
/// configured again.
pub fn check_node_parameters(params: &Parameters) {
    let unknown = params
        .names()
        .any(|n| param_decl::find(NODE_PARAMETERS, n).is_none());
    let invalid = params.names().any(|n| {
        param_decl::find(NODE_PARAMETERS, n)
            .is_some_and(|d| params.get(n).is_some_and(|v| d.check(v).is_err()))
    });
    let checked = match param_decl::check_all(NODE_PARAMETERS, params) {
        Ok(c) => {
            assert!(
                !unknown && !invalid,
                "check_all accepts an unknown parameter or an invalid value"
            );
            c
        }
        Err(e) => {
            assert!(
                unknown || invalid,
                "check_all refuses parameters that are all declared and valid: {e}"
            );
            return;
        }
    };
    for (name, value) in checked.values() {
        let decl = param_decl::find(NODE_PARAMETERS, name).expect("checked names are declared");
        assert_eq!(
            decl.check(value).as_ref(),
            Ok(value),
            "{name}: a checked value does not pass its own check"
        );
    }
    let names_a_file = FILE_PARAMETERS
        .iter()
        .any(|n| matches!(params.get(n), Some(ParamValue::String(s)) if !s.is_empty()));
    if names_a_file {
        return;
    }
    // The configuration depends on the checked values only; most inputs repeat a few sets of
    // them, and building the controller is what makes these targets slow: each set is built
    // once per process.
    let key = format!("{:?}", checked.values());
    if CONFIGURED.with(|done| done.borrow().contains(&key)) {
        return;
    }
    match NodeConfig::from_parameters(params) {
        Ok(config) => {
            if let Err(e) = Controller::new(config.controller.clone()) {
                panic!("from_parameters accepts a configuration the controller refuses: {e}");
            }
            if let Err(e) = PlanBuilder::new(&config.controller) {
                panic!("from_parameters accepts a configuration the plan builder refuses: {e}");
            }
            if let Err(e) = FixedRate::new(config.rate) {
                panic!("from_parameters accepts a rate the loop refuses: {e}");
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    CONFIGURED.with(|done| {
        let mut done = done.borrow_mut();
        if done.len() >= CONFIGURED_MAX {
            done.clear();
        }
        done.insert(key);
    });
}

/// How many checked parameter sets [`check_node_parameters`] remembers as configured.
const CONFIGURED_MAX: usize = 4096;

thread_local! {
    /// The checked parameter sets whose configuration passed (printed).
    static CONFIGURED: std::cell::RefCell<std::collections::HashSet<String>> =
        std::cell::RefCell::new(std::collections::HashSet::new());
}

fn topic_names(t: &NodeTopics) -> [&str; 15] {
    [
        &t.footstep_plan,
        &t.com_state,
        &t.com,
        &t.dcm,
        &t.vrp,
        &t.contact_wrench,
        &t.contact_wrench_left,
        &t.contact_wrench_right,
        &t.foot_left,
        &t.foot_right,
        &t.setpoint,
        &t.plan_status,
        &t.diagnostics,
        &t.markers,
        &t.robot_description,
    ]
}
