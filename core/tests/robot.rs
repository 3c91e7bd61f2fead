//! Robot model from URDF: mass, CoM and soles against hand computations, and one distinct
//! error per malformed input.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment.
#![allow(clippy::disallowed_methods)]

use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

use approx::assert_relative_eq;
use dcm_walking_core::check::{InvalidValue, Rule};
use dcm_walking_core::robot::{RobotConfig, RobotError, RobotModel, SoleConfig};
use dcm_walking_core::{Side, Vec3};
use proptest::prelude::*;

const BIPED: &str = include_str!("../../config/robot/biped.urdf");
const BIPED_CONFIG: &str = include_str!("../../config/robot/biped.yaml");
const TWO_LINK: &str = include_str!("data/urdf/two_link.urdf");
const MINI: &str = include_str!("data/urdf/mini.urdf");

fn biped_config() -> RobotConfig {
    dcm_walking_core::yaml::from_str(BIPED_CONFIG).expect("config/robot/biped.yaml parses")
}

fn mini_config() -> RobotConfig {
    RobotConfig {
        left_foot_link: "l_foot".into(),
        right_foot_link: "r_foot".into(),
        nominal_joint_positions: BTreeMap::new(),
        sole: None,
    }
}

/// The two-link chain: base, arm on revolute `j1`, tip on prismatic `j2`; the soles are
/// configured on the base 1 m below its origin (the example has no feet of its own).
fn two_link_config(q1: f64, d2: f64) -> RobotConfig {
    RobotConfig {
        left_foot_link: "base".into(),
        right_foot_link: "base".into(),
        nominal_joint_positions: BTreeMap::from([("j1".to_owned(), q1), ("j2".to_owned(), d2)]),
        sole: Some(SoleConfig {
            length: 0.2,
            width: 0.1,
            offset: Vec3::new(0.0, 0.0, -1.0),
        }),
    }
}

#[test]
fn biped_mass_com_and_soles_match_a_hand_computation() {
    let model = RobotModel::from_urdf_str(BIPED, &biped_config()).expect("biped loads");

    // Hand computation in the pelvis frame. Hip pitch −θ, knee 2θ, ankle pitch −θ with
    // θ = 0.3 rad: the thigh leans forward by θ, the shank back by θ, the foot is level.
    let (s, c) = 0.3_f64.sin_cos();
    let hip = -0.08 - 0.05; // hip pitch joint height below the pelvis origin [m]
    let leg: [(f64, f64, f64); 6] = [
        // (mass [kg], x [m], z [m]) of each leg link's CoM
        (0.5, 0.0, -0.08 - 0.025),       // hip yaw link
        (1.0, 0.0, hip),                 // hip roll link
        (3.5, 0.18 * s, hip - 0.18 * c), // thigh, CoM mid-length
        (2.5, 0.36 * s - 0.18 * s, hip - 0.36 * c - 0.18 * c), // shank, CoM mid-length
        (0.4, 0.0, hip - 0.72 * c),      // ankle link, at the ankle
        (1.1, 0.02, hip - 0.72 * c - 0.045), // foot
    ];
    let leg_mass: f64 = leg.iter().map(|l| l.0).sum();
    let mass = 6.0 + 12.0 + 2.0 * leg_mass;
    let com_x = 2.0 * leg.iter().map(|l| l.0 * l.1).sum::<f64>() / mass;
    let com_z = (12.0 * (0.075 + 0.38) + 2.0 * leg.iter().map(|l| l.0 * l.2).sum::<f64>()) / mass;

    assert_relative_eq!(leg_mass, 9.0, epsilon = 1e-12);
    assert_relative_eq!(model.mass(), 36.0, epsilon = 1e-12);
    assert_relative_eq!(model.mass(), mass, epsilon = 1e-12);
    assert_relative_eq!(model.com(), Vec3::new(com_x, 0.0, com_z), epsilon = 1e-12);

    let sole_z = hip - 0.72 * c - 0.06;
    for (side, y) in [(Side::Left, 0.09), (Side::Right, -0.09)] {
        let sole = model.sole(side);
        assert_relative_eq!(sole.position, Vec3::new(0.02, y, sole_z), epsilon = 1e-12);
        assert_relative_eq!(sole.normal(), Vec3::z(), epsilon = 1e-12);
        assert_relative_eq!(sole.rotation * Vec3::x(), Vec3::x(), epsilon = 1e-12);
        assert_relative_eq!(sole.length, 0.22);
        assert_relative_eq!(sole.width, 0.12);
    }
    assert_relative_eq!(model.nominal_com_height(), com_z - sole_z, epsilon = 1e-12);
    assert!((0.78..0.82).contains(&model.nominal_com_height()));
    assert_relative_eq!(model.sole_separation(), 0.18, epsilon = 1e-12);
    assert_relative_eq!(model.foot_length(), 0.22);
    assert_relative_eq!(model.foot_width(), 0.12);
    assert_eq!(model.root_link(), "pelvis");
    assert_eq!(model.name(), "dcm_biped");

    // The massless sole frame links sit where the box-derived sole centres are.
    let l_sole = model.link_pose("l_sole").expect("l_sole exists");
    assert_relative_eq!(
        l_sole.translation.vector,
        model.left_sole().position,
        epsilon = 1e-12
    );
}

#[test]
fn configured_sole_overrides_the_collision_box() {
    let mut config = biped_config();
    config.sole = Some(SoleConfig {
        length: 0.25,
        width: 0.1,
        offset: Vec3::new(0.03, 0.0, -0.06),
    });
    let model = RobotModel::from_urdf_str(BIPED, &config).expect("biped loads");
    let ankle = model
        .link_pose("l_foot")
        .expect("l_foot")
        .translation
        .vector;
    assert_relative_eq!(
        model.left_sole().position,
        ankle + Vec3::new(0.03, 0.0, -0.06),
        epsilon = 1e-12
    );
    assert_relative_eq!(model.foot_length(), 0.25);
    assert_relative_eq!(model.foot_width(), 0.1);
}

/// Hand FK of the two-link chain (see the comment in two_link.urdf): the arm frame is
/// Trans(0.1, 0, 0.5)·Rz(π/2)·Rx(q1), so its z axis is (sin q1, 0, cos q1); the arm CoM is
/// 0.4 m along it, the tip 0.8 + d2 along it.
fn two_link_hand(q1: f64, d2: f64) -> (Vec3, Vec3, Vec3) {
    let joint = Vec3::new(0.1, 0.0, 0.5);
    let arm_z = Vec3::new(q1.sin(), 0.0, q1.cos());
    let arm_com = joint + 0.4 * arm_z;
    let tip = joint + (0.8 + d2) * arm_z;
    let com = (2.0 * Vec3::zeros() + 1.0 * arm_com + 1.0 * tip) / 4.0;
    (arm_com, tip, com)
}

#[test]
fn two_link_forward_kinematics_matches_the_hand_example() {
    let model = RobotModel::from_urdf_str(TWO_LINK, &two_link_config(FRAC_PI_2, 0.2))
        .expect("two-link example loads");
    // q1 = π/2: arm z along world x; arm CoM (0.5, 0, 0.5), tip (1.1, 0, 0.5).
    let arm = model.link_pose("arm").expect("arm");
    assert_relative_eq!(
        arm.translation.vector,
        Vec3::new(0.1, 0.0, 0.5),
        epsilon = 1e-12
    );
    assert_relative_eq!(arm * Vec3::x(), Vec3::new(0.0, 1.0, 0.0), epsilon = 1e-12);
    assert_relative_eq!(arm * Vec3::z(), Vec3::new(1.0, 0.0, 0.0), epsilon = 1e-12);
    let tip = model.link_pose("tip").expect("tip").translation.vector;
    assert_relative_eq!(tip, Vec3::new(1.1, 0.0, 0.5), epsilon = 1e-12);
    assert_relative_eq!(model.mass(), 4.0);
    assert_relative_eq!(model.com(), Vec3::new(0.4, 0.0, 0.25), epsilon = 1e-12);
    assert_relative_eq!(model.nominal_com_height(), 1.25, epsilon = 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn two_link_fk_matches_the_hand_formula_at_any_configuration(
        q1 in -3.0f64..3.0,
        d2 in 0.0f64..0.3,
    ) {
        let model = RobotModel::from_urdf_str(TWO_LINK, &two_link_config(q1, d2))
            .expect("two-link example loads");
        let (_, tip, com) = two_link_hand(q1, d2);
        let got_tip = model.link_pose("tip").expect("tip").translation.vector;
        prop_assert!((got_tip - tip).norm() < 1e-12);
        prop_assert!((model.com() - com).norm() < 1e-12);
    }

    /// Truncated or corrupted text never panics: it loads or gives an error.
    #[test]
    fn any_prefix_or_byte_corruption_gives_a_result_not_a_panic(
        cut in 0usize..BIPED.len(),
        at in 0usize..BIPED.len(),
        byte in prop::sample::select(vec![b'<', b'>', b'"', b'/', b'-', b'e', b'0', b' ']),
    ) {
        let config = biped_config();
        let prefix = BIPED.get(..cut).unwrap_or("");
        let _ = RobotModel::from_urdf_str(prefix, &config);
        let mut bytes = BIPED.as_bytes().to_vec();
        if let Some(b) = bytes.get_mut(at) {
            *b = byte;
        }
        if let Ok(text) = String::from_utf8(bytes) {
            let _ = RobotModel::from_urdf_str(&text, &config);
        }
    }
}

#[test]
fn mini_robot_loads() {
    let model = RobotModel::from_urdf_str(MINI, &mini_config()).expect("mini loads");
    assert_relative_eq!(model.mass(), 7.0);
    assert_relative_eq!(
        model.nominal_com_height(),
        0.8 + 0.02 - 2.0 * 0.81 / 7.0,
        epsilon = 1e-12
    );
}

fn mini_error(text: &str, config: &RobotConfig) -> RobotError {
    match RobotModel::from_urdf_str(text, config) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

/// Whether an error is the one a case expects.
type Expect = fn(&RobotError) -> bool;

#[test]
fn every_malformed_urdf_gives_its_own_error() {
    let config = mini_config();
    let file = |name: &str| -> String {
        std::fs::read_to_string(format!(
            "{}/tests/data/urdf/{name}.urdf",
            env!("CARGO_MANIFEST_DIR")
        ))
        .expect("test file exists")
    };
    let cases: Vec<(&str, Expect)> = vec![
        ("malformed_xml", |e| {
            matches!(e, RobotError::MalformedXml { .. })
        }),
        ("no_links", |e| matches!(e, RobotError::MissingLink)),
        (
            "zero_mass",
            |e| matches!(e, RobotError::NonPositiveMass { link, mass } if link == "r_foot" && *mass == 0.0),
        ),
        (
            "negative_mass",
            |e| matches!(e, RobotError::NonPositiveMass { link, mass } if link == "base" && *mass == -5.0),
        ),
        (
            "missing_inertial",
            |e| matches!(e, RobotError::MissingInertial { link, joint } if link == "r_foot" && joint == "r_hip"),
        ),
        (
            "unknown_parent",
            |e| matches!(e, RobotError::UnknownJointLink { joint, role: "parent", link } if joint == "r_hip" && link == "pelvis"),
        ),
        (
            "unknown_child",
            |e| matches!(e, RobotError::UnknownJointLink { joint, role: "child", link } if joint == "r_hip" && link == "r_sole"),
        ),
        (
            "kinematic_loop",
            |e| matches!(e, RobotError::KinematicLoop { link } if link == "r_foot"),
        ),
        (
            "several_roots",
            |e| matches!(e, RobotError::SeveralRoots { roots } if roots.contains(&"ghost".to_owned()) && roots.contains(&"base".to_owned())),
        ),
        (
            "no_box_foot",
            |e| matches!(e, RobotError::NoSoleGeometry { side: Side::Right, link } if link == "r_foot"),
        ),
        (
            "non_finite",
            |e| matches!(e, RobotError::NonFinite { field, value } if field.contains("l_hip") && value.is_infinite()),
        ),
        (
            "duplicate_link",
            |e| matches!(e, RobotError::DuplicateLink { link } if link == "r_foot"),
        ),
        (
            "duplicate_joint",
            |e| matches!(e, RobotError::DuplicateJoint { joint } if joint == "l_hip"),
        ),
        (
            "zero_axis",
            |e| matches!(e, RobotError::ZeroAxis { joint } if joint == "l_hip"),
        ),
        (
            "com_below_soles",
            |e| matches!(e, RobotError::ComNotAboveSoles { height } if *height < 0.0),
        ),
    ];
    let mut seen = std::collections::HashSet::new();
    for (name, expected) in &cases {
        let err = mini_error(&file(name), &config);
        assert!(expected(&err), "{name}: unexpected error {err:?}");
        assert!(!err.to_string().is_empty());
        seen.insert(std::mem::discriminant(&err));
    }
    // Zero and negative mass share a variant, as do unknown parent and unknown child (the
    // fields tell them apart); every other case has a variant of its own.
    assert_eq!(seen.len(), cases.len() - 2);
}

#[test]
fn every_bad_configuration_gives_its_own_error() {
    let with = |f: fn(&mut RobotConfig)| {
        let mut c = mini_config();
        f(&mut c);
        mini_error(MINI, &c)
    };
    let e = with(|c| c.left_foot_link = "l_toe".into());
    assert!(
        matches!(&e, RobotError::UnknownFootLink { side: Side::Left, link } if link == "l_toe"),
        "{e:?}"
    );
    let e = with(|c| c.right_foot_link = "nope".into());
    assert!(
        matches!(
            &e,
            RobotError::UnknownFootLink {
                side: Side::Right,
                ..
            }
        ),
        "{e:?}"
    );
    let e = with(|c| {
        c.nominal_joint_positions.insert("knee".into(), 0.1);
    });
    assert!(
        matches!(&e, RobotError::UnknownJoint { joint } if joint == "knee"),
        "{e:?}"
    );
    let e = with(|c| {
        c.nominal_joint_positions.insert("l_hip".into(), 1.5);
    });
    assert!(
        matches!(&e, RobotError::OutsideLimits { joint, value, lower, upper }
            if joint == "l_hip" && *value == 1.5 && *lower == -1.0 && *upper == 1.0),
        "{e:?}"
    );
    let e = with(|c| {
        c.nominal_joint_positions.insert("l_hip".into(), f64::NAN);
    });
    assert!(matches!(&e, RobotError::NonFinite { .. }), "{e:?}");
    let e = with(|c| {
        c.sole = Some(SoleConfig {
            length: 0.2,
            width: 0.0,
            offset: Vec3::zeros(),
        });
    });
    assert!(
        matches!(
            &e,
            RobotError::InvalidSole(InvalidValue {
                field: "width",
                value: 0.0,
                rule: Rule::Positive
            })
        ),
        "{e:?}"
    );
    let e = with(|c| {
        c.sole = Some(SoleConfig {
            length: 0.2,
            width: 0.1,
            offset: Vec3::new(0.0, f64::INFINITY, 0.0),
        });
    });
    assert!(matches!(&e, RobotError::NonFinite { .. }), "{e:?}");
    // A position for a fixed joint is refused (the biped's torso joint is fixed).
    let mut config = biped_config();
    config
        .nominal_joint_positions
        .insert("torso_fixed".into(), 0.1);
    let e = RobotModel::from_urdf_str(BIPED, &config).expect_err("fixed joint position");
    assert!(
        matches!(&e, RobotError::NotSingleDof { joint } if joint == "torso_fixed"),
        "{e:?}"
    );
}

#[test]
fn robot_config_refuses_unknown_keys() {
    let text = format!("{BIPED_CONFIG}\nheight: 0.8\n");
    assert!(dcm_walking_core::yaml::from_str::<RobotConfig>(&text).is_err());
}
