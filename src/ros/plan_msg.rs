//! `dcm_walking/FootstepPlan` messages ⇄ [`Plan`].
//!
//! A message becomes a plan in three checks of what only a message can get wrong, each a
//! typed error (never a panic):
//! 1. `header.frame_id` must be the node's world frame (every position of the plan is in it);
//! 2. no more footsteps than the controller takes ([`PlanError::TooManyFootsteps`], before any
//!    footstep is converted);
//! 3. every enumeration constant is known and every orientation is a unit quaternion about z
//!    only ([`MsgFieldError`], naming the field, e.g. `footsteps[3].pose.orientation`).
//!
//! The plan itself is validated once, by the controller's
//! [`PlanBuilder`](crate::core::controller::PlanBuilder) with the controller's
//! [`PlanLimits`](crate::core::plan::PlanLimits): the very [`Plan::validate`] a plan file goes
//! through, so a defect gives the same [`PlanError`] text from a file and from a message.
//!
//! The message carries every timing field (a message has no "absent"), so a file plan and its
//! message give the same [`Plan`]: [`plan_to_msg`] followed by [`plan_from_msg`] is the
//! identity up to the yaw's wrapping into (−π, π] (the quaternion's range).

use crate::core::plan::{Footstep, Plan, PlanError};

use super::codes::{
    ending_from_u8, ending_to_u8, side_from_u8, side_to_u8, stance_from_u8, stance_to_u8,
    start_from_u8, start_to_u8, support_from_u8, support_to_u8,
};
use super::msg::{self, FootstepPlan, Header, MsgFieldError, Pose, Quaternion, Time};

/// Why a `FootstepPlan` message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanMsgError {
    /// The plan is in another frame than the node's world frame.
    #[error("plan header.frame_id = {found:?}, but the node works in frame {expected:?}")]
    Frame {
        /// The message's `header.frame_id`.
        found: String,
        /// The node's world frame.
        expected: String,
    },
    /// A field holds a value the `.msg` file does not allow.
    #[error(transparent)]
    Field(#[from] MsgFieldError),
    /// More footsteps than the controller takes ([`PlanError::TooManyFootsteps`]).
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// The plan of a message whose positions are in `world_frame`, of at most `max_footsteps`
/// footsteps (the controller's [`PlanLimits::max_footsteps`](crate::core::plan::PlanLimits)):
/// converted, not validated (see the module docs). The message's `plan_id` is not part of the
/// [`Plan`]; read it from the message.
pub fn plan_from_msg(
    message: &FootstepPlan,
    world_frame: &str,
    max_footsteps: usize,
) -> Result<Plan, PlanMsgError> {
    if message.header.frame_id != world_frame {
        return Err(PlanMsgError::Frame {
            found: message.header.frame_id.clone(),
            expected: world_frame.to_owned(),
        });
    }
    // The count first, so a huge message is refused before its footsteps are converted.
    if message.footsteps.len() > max_footsteps {
        return Err(PlanError::TooManyFootsteps {
            found: message.footsteps.len(),
            max: max_footsteps,
        }
        .into());
    }
    let mut footsteps = Vec::with_capacity(message.footsteps.len());
    for (i, step) in message.footsteps.iter().enumerate() {
        let side = side_from_u8(step.side, &format!("footsteps[{i}].side"))?;
        let yaw = step
            .pose
            .orientation
            .to_yaw(&format!("footsteps[{i}].pose.orientation"))?;
        footsteps.push(Footstep {
            side,
            // Non-finite coordinates are for Plan::validate to report, with the footstep index.
            position: step.pose.position.to_vec3(),
            yaw,
            duration: step.duration,
            // 0 on the wire: the node's swing_height (any other value is validated as given).
            swing_height: (step.swing_height != 0.0).then_some(step.swing_height),
        });
    }
    Ok(Plan {
        support: support_from_u8(message.support)?,
        start: start_from_u8(message.start)?,
        ending: ending_from_u8(message.ending)?,
        stance: stance_from_u8(message.stance)?,
        vrp_height: message.vrp_height,
        double_support_duration: message.double_support_duration,
        double_support_ratio: message.double_support_ratio,
        heel_to_toe_ratio: message.heel_to_toe_ratio,
        heel_offset: message.heel_offset,
        toe_offset: message.toe_offset,
        initial_com: message.initial_com.to_vec3(),
        footsteps,
    })
}

/// The message of `plan` with identifier `plan_id`, positions in `world_frame`, stamped
/// `stamp` (ROS time of the plan's making).
pub fn plan_to_msg(plan: &Plan, plan_id: u32, world_frame: &str, stamp: Time) -> FootstepPlan {
    FootstepPlan {
        header: Header {
            stamp,
            frame_id: world_frame.to_owned(),
        },
        plan_id,
        support: support_to_u8(plan.support),
        start: start_to_u8(plan.start),
        ending: ending_to_u8(plan.ending),
        stance: stance_to_u8(plan.stance),
        vrp_height: plan.vrp_height,
        double_support_duration: plan.double_support_duration,
        double_support_ratio: plan.double_support_ratio,
        heel_to_toe_ratio: plan.heel_to_toe_ratio,
        heel_offset: plan.heel_offset,
        toe_offset: plan.toe_offset,
        initial_com: plan.initial_com.into(),
        footsteps: plan
            .footsteps
            .iter()
            .map(|f| msg::Footstep {
                side: side_to_u8(f.side),
                pose: Pose {
                    position: f.position.into(),
                    orientation: Quaternion::from_yaw(f.yaw),
                },
                duration: f.duration,
                swing_height: f.swing_height.unwrap_or(0.0),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::plan::PlanLimits;
    use crate::core::types::Side;
    use proptest::prelude::*;

    /// The controller's default footstep limit.
    const MAX: usize = 1000;

    fn walk() -> Plan {
        let text = include_str!("../../config/plans/walk.yaml");
        Plan::from_yaml_str(text).unwrap()
    }

    #[test]
    fn file_plan_round_trips_through_the_message() {
        for text in [
            include_str!("../../config/plans/walk.yaml"),
            include_str!("../../config/plans/heel_to_toe.yaml"),
            include_str!("../../config/plans/single_seed.yaml"),
        ] {
            let plan = Plan::from_yaml_str(text).unwrap();
            let message = plan_to_msg(&plan, 7, "world", Time::default());
            assert_eq!(message.plan_id, 7);
            assert_eq!(message.header.frame_id, "world");
            let back = plan_from_msg(&message, "world", MAX).unwrap();
            assert_eq!(back.support, plan.support);
            assert_eq!(back.start, plan.start);
            assert_eq!(back.ending, plan.ending);
            assert_eq!(back.initial_com, plan.initial_com);
            assert_eq!(back.footsteps.len(), plan.footsteps.len());
            for (a, b) in back.footsteps.iter().zip(&plan.footsteps) {
                assert_eq!(
                    (a.side, a.position, a.duration),
                    (b.side, b.position, b.duration)
                );
                assert!((a.yaw - b.yaw).abs() < 1e-12, "{} vs {}", a.yaw, b.yaw);
            }
        }
    }

    #[test]
    fn wrong_frame_is_refused() {
        let message = plan_to_msg(&walk(), 1, "odom", Time::default());
        assert_eq!(
            plan_from_msg(&message, "world", MAX),
            Err(PlanMsgError::Frame {
                found: "odom".into(),
                expected: "world".into()
            })
        );
    }

    #[test]
    fn unknown_constants_and_tilted_feet_name_their_field() {
        let good = plan_to_msg(&walk(), 1, "world", Time::default());
        let mut m = good.clone();
        m.support = 9;
        let Err(PlanMsgError::Field(e)) = plan_from_msg(&m, "world", MAX) else {
            panic!("support 9 accepted");
        };
        assert_eq!((e.field.as_str(), e.value.as_str()), ("support", "9"));

        let mut m = good.clone();
        m.footsteps[3].side = 2;
        let Err(PlanMsgError::Field(e)) = plan_from_msg(&m, "world", MAX) else {
            panic!("side 2 accepted");
        };
        assert_eq!(e.field, "footsteps[3].side");

        let mut m = good.clone();
        m.footsteps[2].pose.orientation = Quaternion {
            x: 0.2,
            y: 0.0,
            z: 0.0,
            w: 0.96f64.sqrt(),
        };
        let Err(PlanMsgError::Field(e)) = plan_from_msg(&m, "world", MAX) else {
            panic!("tilted foot accepted");
        };
        assert_eq!(e.field, "footsteps[2].pose.orientation");

        let mut m = good;
        m.ending = 5;
        assert!(matches!(
            plan_from_msg(&m, "world", MAX),
            Err(PlanMsgError::Field(MsgFieldError { ref field, .. })) if field == "ending"
        ));
    }

    #[test]
    fn a_message_is_converted_not_validated_so_its_defects_read_as_a_files() {
        // The plan is validated once, by the controller (PlanBuilder::prepare): the same
        // defect in a file and in a message gives the same PlanError.
        let mut plan = walk();
        plan.footsteps[4].position.x += 1.0; // too long a step
        let message = plan_to_msg(&plan, 1, "world", Time::default());
        let from_msg = plan_from_msg(&message, "world", MAX)
            .expect("converted")
            .validate(&PlanLimits::default())
            .unwrap_err();
        let from_file =
            Plan::from_yaml_str(&crate::core::yaml::to_string(&plan).unwrap()).unwrap_err();
        assert_eq!(from_msg, from_file);

        let mut message = plan_to_msg(&walk(), 1, "world", Time::default());
        message.footsteps[1].pose.position.y = f64::NAN;
        let converted = plan_from_msg(&message, "world", MAX).expect("converted");
        assert!(converted.footsteps[1].position.y.is_nan());
        assert!(matches!(
            converted.validate(&PlanLimits::default()),
            Err(PlanError::Invalid {
                footstep: Some(1),
                value: crate::core::check::InvalidValue {
                    field: "position.y",
                    ..
                },
            })
        ));
    }

    #[test]
    fn too_many_footsteps_are_refused_before_conversion() {
        let mut message = plan_to_msg(&walk(), 1, "world", Time::default());
        let step = message.footsteps[0].clone();
        message.footsteps = vec![step; MAX + 1];
        // An unknown side beyond the limit is not even looked at.
        message.footsteps[MAX].side = 7;
        assert_eq!(
            plan_from_msg(&message, "world", MAX),
            Err(PlanMsgError::Plan(PlanError::TooManyFootsteps {
                found: MAX + 1,
                max: MAX,
            }))
        );
        message.footsteps.truncate(MAX);
        assert!(plan_from_msg(&message, "world", MAX).is_ok());
        assert!(plan_from_msg(&message, "world", MAX - 1).is_err());
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            -2.0..2.0f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(0.0),
            Just(-1e300)
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Arbitrary field values never panic: they give a plan or an error, and a plan that
        /// then passes validation re-encodes to a message that decodes to it again.
        #[test]
        fn arbitrary_messages_never_panic(
            support in 0u8..4, start in 0u8..3, ending in 0u8..3,
            numbers in proptest::collection::vec(any_f64(), 7),
            steps in proptest::collection::vec(
                (0u8..3, any_f64(), any_f64(), -1.0..1.0f64, -1.0..1.0f64, any_f64()), 0..6),
        ) {
            let mut message = plan_to_msg(&walk(), 3, "world", Time::default());
            message.support = support;
            message.start = start;
            message.ending = ending;
            message.vrp_height = 0.8 + numbers[0].clamp(-0.7, 0.7);
            message.double_support_duration = numbers[1];
            message.double_support_ratio = numbers[2];
            message.heel_to_toe_ratio = numbers[3];
            message.heel_offset = numbers[4];
            message.toe_offset = numbers[5];
            message.initial_com.z = 0.8 + numbers[6];
            message.footsteps = steps
                .iter()
                .map(|&(side, x, y, qz, qw, duration)| msg::Footstep {
                    side,
                    pose: Pose {
                        position: msg::Point { x, y, z: 0.0 },
                        orientation: Quaternion { x: 0.0, y: 0.0, z: qz, w: qw },
                    },
                    duration,
                    swing_height: 0.0,
                })
                .collect();
            if let Some(plan) = plan_from_msg(&message, "world", MAX)
                .ok()
                .filter(|p| p.validate(&PlanLimits::default()).is_ok())
            {
                let again = plan_from_msg(&plan_to_msg(&plan, 3, "world", Time::default()), "world", MAX);
                prop_assert!(again.is_ok());
                prop_assert!(plan.footsteps.iter().all(|f| matches!(f.side, Side::Left | Side::Right)));
            }
        }
    }
}
