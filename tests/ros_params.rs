//! The shipped parameter file is what the nodes run with by default: every parameter of
//! `config/dcm_walking.yaml` is accepted, and the values equal the built-in defaults.

use std::path::Path;

use dcm_walking::ros::args::Parameters;
use dcm_walking::ros::mock::MockConfig;
use dcm_walking::ros::node::NodeConfig;

fn params(node: &str) -> Parameters {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/dcm_walking.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    Parameters::from_params_yaml(&text, node, "config/dcm_walking.yaml").unwrap()
}

#[test]
fn the_params_file_states_the_node_defaults() {
    let from_file = NodeConfig::from_parameters(&params("/dcm_walking")).unwrap();
    let default = NodeConfig::default();
    assert_eq!(from_file.rate, default.rate);
    assert_eq!(from_file.world_frame, default.world_frame);
    assert_eq!(from_file.loop_priority, default.loop_priority);
    let (f, d) = (&from_file.controller, &default.controller);
    assert_eq!(
        (f.mass, f.vrp_height, f.k_xi, f.foot),
        (d.mass, d.vrp_height, d.k_xi, d.foot)
    );
    assert_eq!(f.initial_left_foot, d.initial_left_foot);
    assert_eq!(f.initial_right_foot, d.initial_right_foot);
    assert_eq!(f.distribution.friction, d.distribution.friction);
    assert_eq!(
        f.distribution.min_normal_force,
        d.distribution.min_normal_force
    );
    assert_eq!(
        (f.stance_position_tolerance, f.stance_yaw_tolerance),
        (d.stance_position_tolerance, d.stance_yaw_tolerance)
    );
    assert_eq!(f.max_estimate_age, d.max_estimate_age);
}

#[test]
fn the_params_file_states_the_mock_defaults() {
    let from_file = MockConfig::from_parameters(&params("/mock_estimator")).unwrap();
    let default = MockConfig::default();
    assert_eq!(format!("{from_file:?}"), format!("{default:?}"));
}
