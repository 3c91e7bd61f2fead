//! Unit tests of the controller that reach into its private state.

use super::*;
use crate::check::InvalidValue;
use crate::robot::{RobotConfig, RobotModel};

fn biped() -> RobotModel {
    let urdf = include_str!("../../../config/robot/biped.urdf");
    let yaml = include_str!("../../../config/robot/biped.yaml");
    let config: RobotConfig = crate::yaml::from_str(yaml).unwrap();
    RobotModel::from_urdf_str(urdf, &config).unwrap()
}

#[test]
fn the_default_configuration_is_the_example_biped() {
    let model = biped();
    let from_robot = ControllerConfig::for_robot(&model);
    let default = ControllerConfig::default();
    assert!((from_robot.mass - default.mass).abs() < 1e-9);
    assert!((from_robot.vrp_height - default.vrp_height).abs() < 1e-3);
    assert_eq!(from_robot.foot, default.foot);
    // The biped's soles are 0.18 m apart, the default stance (that of walk.yaml) 0.20 m:
    // within the stance tolerance, so walk.yaml is accepted by both.
    for (a, b) in [
        (from_robot.initial_left_foot, default.initial_left_foot),
        (from_robot.initial_right_foot, default.initial_right_foot),
    ] {
        assert!((a.position - b.position).norm() <= default.stance_position_tolerance);
        assert!(a.yaw.abs() < 1e-12);
    }
    assert!(Controller::new(from_robot).is_ok());
}

#[test]
fn an_old_estimate_is_flagged_stale_and_counted() {
    let mut c = Controller::new(ControllerConfig::default()).unwrap();
    let estimate = ComEstimate {
        time: 1.0,
        com_position: Vec3::new(0.0, 0.0, 0.8),
        com_velocity: Vec3::zeros(),
    };
    let sp = *c.tick(1.01, Some(&estimate));
    assert!(!sp.estimate_stale && (sp.estimate_age - 0.01).abs() < 1e-12);
    assert!(!c.tick(1.049, None).estimate_stale);
    let sp = *c.tick(1.0501, None);
    assert!(sp.estimate_stale && (sp.estimate_age - 0.0501).abs() < 1e-12);
    assert_eq!(c.stats().stale_ticks, 1);
    // A fresh estimate clears it.
    let fresh = ComEstimate {
        time: 1.06,
        ..estimate
    };
    assert!(!c.tick(1.061, Some(&fresh)).estimate_stale);
    assert_eq!(c.stats().stale_ticks, 1);
    let bad = ControllerConfig {
        max_estimate_age: f64::NAN,
        ..ControllerConfig::default()
    };
    assert!(matches!(
        Controller::new(bad),
        Err(ConfigError::Invalid(InvalidValue {
            field: "max_estimate_age",
            rule: crate::check::Rule::Finite,
            ..
        }))
    ));
}

#[test]
fn tick_events_keep_their_order_up_to_the_capacity() {
    let mut events = TickEvents::NONE;
    assert!(events.is_empty());
    assert_eq!(events.len(), 0);
    assert_eq!(format!("{events:?}"), "[]");
    let all = [
        PlanEvent::Replaced { plan_id: 1 },
        PlanEvent::Started { plan_id: 2 },
        PlanEvent::Finished { plan_id: 2 },
    ];
    assert_eq!(all.len(), TickEvents::CAPACITY);
    for (n, e) in all.iter().enumerate() {
        events.push(*e);
        assert_eq!(events.len(), n + 1);
    }
    assert!(!events.is_empty());
    assert_eq!(events.iter().collect::<Vec<_>>(), all);
    assert_eq!(TickEvents::default(), TickEvents::NONE);
}

/// The rest estimate of the default configuration at `time`.
fn at_rest(time: f64) -> ComEstimate {
    ComEstimate {
        time,
        com_position: Vec3::new(0.0, 0.0, 0.8),
        com_velocity: Vec3::zeros(),
    }
}

#[test]
fn a_replacement_still_waiting_when_its_walk_ends_is_dropped_with_the_finished() {
    // Unreachable through `accept` (a replacement's switch time lies before the end of
    // the walk it joins, so it is switched in first); the state is set by hand.
    let mut c = Controller::new(ControllerConfig::default()).unwrap();
    c.tick(0.0, Some(&at_rest(0.0)));
    let plan = Plan::from_yaml_str(include_str!("../../../config/plans/walk.yaml")).unwrap();
    c.submit_plan(&plan, 1, 0.0).unwrap();
    let sp = *c.tick(1e-3, Some(&at_rest(1e-3)));
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [PlanEvent::Started { plan_id: 1 }]
    );
    c.next.plan_id = 2;
    c.pending = Some(f64::INFINITY);
    let end = c.walk.end_time();
    let sp = *c.tick(end + 1e-3, None);
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [
            PlanEvent::Finished { plan_id: 1 },
            PlanEvent::Dropped { plan_id: 2 }
        ]
    );
    assert_eq!(c.state(), ControllerState::Standing);
    assert_eq!(c.pending, None, "nothing left to switch in later");
    assert!(c.tick(end + 2e-3, None).events.is_empty());
}
