//! Target `plan_yaml`: plan files (`Plan::from_yaml_str`, `Plan::validate` with
//! `PlanLimits`) and the controller's acceptance of the plan (`Controller::submit_plan`), and
//! the checks every accepted plan must pass, shared with the message target.

use dcm_walking::core::plan::{Plan, PlanError, PlanLimits};
use dcm_walking::core::planner::Trajectory;
use dcm_walking::core::yaml::{self, YamlError};
use dcm_walking::ros::msg::{FootstepPlan, Quaternion, Time};
use dcm_walking::ros::plan_msg::{plan_from_msg, plan_to_msg};
use rustdds::RepresentationIdentifier;

use super::cdr;
use super::twin::{assert_finite_sample, Twins, WORLD};

/// Id the fuzzed plans are submitted with.
const PLAN_ID: u32 = 7;

/// Largest accepted difference \[m\] of DCM positions that must agree (segment joins, rest).
const DCM_TOLERANCE: f64 = 1e-6;

/// How far \[rad\] beyond its limit a yaw turn refused after the message round trip may be: the
/// quaternion gives back each yaw to within rounding, so a turn exactly at the limit may end
/// up one rounding beyond it.
const TURN_ROUNDING: f64 = 1e-9;

/// Feeds `data` (a plan file's text; plan files are read as UTF-8, so other bytes are no
/// input) to the plan parser and the controller. Checks:
///
/// * parsing and validating never panics and errors are typed: text that does not parse into
///   a [`Plan`] is [`PlanError::Parse`] with the parser's one-line message;
///   [`Plan::from_yaml_str`] is exactly parse-then-[`Plan::validate`] with
///   [`PlanLimits::default`];
/// * an accepted plan passes [`check_accepted_plan`] (YAML and message round trips, the
///   planner builds a finite, continuous trajectory for it);
/// * every plan that parses (valid or not) is offered to a standing controller that has had
///   one estimate ([`Controller::submit_plan`](dcm_walking::core::controller::Controller::submit_plan)):
///   accepted only if it validates, then walked with finite setpoints; refused, the controller
///   is unchanged (its next setpoint equals its twin's).
pub fn fuzz_plan_yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let parsed: Result<Plan, YamlError> = yaml::from_str(text);
    let validated = Plan::from_yaml_str(text);
    // Errors carry the offending value, which may be NaN: compared as printed.
    let expected = match &parsed {
        Err(e) => {
            assert!(!e.message.contains('\n'), "a multi-line parse error: {e}");
            Err(PlanError::Parse {
                message: e.message.clone(),
            })
        }
        Ok(plan) => plan.validate(&PlanLimits::default()).map(|()| plan.clone()),
    };
    assert_eq!(
        format!("{validated:?}"),
        format!("{expected:?}"),
        "from_yaml_str differs from parse + validate"
    );
    if let Ok(plan) = &validated {
        check_accepted_plan(plan);
    }
    if let Ok(plan) = &parsed {
        let mut twins = Twins::standing();
        let accepted = twins.submit(plan, PLAN_ID);
        if accepted {
            assert!(
                plan.validate(&twins.config().plan_limits).is_ok(),
                "the controller walks a plan that fails validation"
            );
        }
    }
}

/// What every plan that passed [`Plan::validate`] with the default limits must satisfy:
///
/// * it is written back as YAML that parses and validates to the same plan;
/// * when it passes [`Plan::check_structure`] (what the planner needs), [`Trajectory::new`]
///   builds it: finite samples over the whole walk, contiguous segments with a continuous
///   DCM, and the DCM at rest on the end point once the walk is over; otherwise the planner
///   refuses it with that same error;
/// * its `FootstepPlan` message, CDR-encoded and decoded the node's way, converts back to
///   the same plan ([`plan_from_msg`]), with every foot heading the same rotation, which
///   validates too (only a turn that lay exactly on the limit may be refused, by rounding).
pub fn check_accepted_plan(plan: &Plan) {
    let text = yaml::to_string(plan).unwrap_or_else(|e| panic!("a valid plan does not write: {e}"));
    assert_eq!(
        Plan::from_yaml_str(&text).as_ref(),
        Ok(plan),
        "YAML round trip of a valid plan:\n{text}"
    );
    match plan.check_structure() {
        Ok(()) => check_trajectory(plan),
        Err(e) => assert_eq!(
            Trajectory::new(plan).err(),
            Some(e),
            "the planner does not refuse a plan its structure check refuses"
        ),
    }
    check_message_round_trip(plan);
}

fn check_trajectory(plan: &Plan) {
    let trajectory = Trajectory::new(plan)
        .unwrap_or_else(|e| panic!("a plan that passes validation is not plannable: {e}"));
    let duration = trajectory.duration();
    assert!(
        duration.is_finite() && duration > 0.0,
        "trajectory duration {duration}"
    );
    let close = |a: &dcm_walking::core::Vec3, b: &dcm_walking::core::Vec3| {
        (a - b).norm() <= DCM_TOLERANCE * (1.0 + a.norm().max(b.norm()))
    };
    let segments = trajectory.segments();
    for (i, s) in segments.iter().enumerate() {
        assert!(
            s.t0.is_finite() && s.t1.is_finite() && s.t0 <= s.t1,
            "segment {i}: [{}, {}]",
            s.t0,
            s.t1
        );
        if let Some(next) = segments.get(i + 1) {
            assert_eq!(s.t1, next.t0, "segments {i} and {} do not join", i + 1);
            assert!(
                close(&s.dcm_end, &next.dcm_start),
                "DCM jumps from {:?} to {:?} between segments {i} and {}",
                s.dcm_end,
                next.dcm_start,
                i + 1
            );
        }
    }
    let samples = 16;
    for k in 0..=samples + 1 {
        let t = duration * f64::from(k) / f64::from(samples);
        assert_finite_sample(&trajectory.sample(t), &format!("sample at t = {t} s"));
    }
    let rest = trajectory.sample(duration + 1.0);
    assert!(
        close(&rest.dcm, &trajectory.end_point()),
        "after the walk the DCM is at {:?}, not at the end point {:?}",
        rest.dcm,
        trajectory.end_point()
    );
}

/// The quaternions of two headings describe the same rotation (q and −q alike).
fn same_heading(a: f64, b: f64) -> bool {
    let (p, q) = (Quaternion::from_yaw(a), Quaternion::from_yaw(b));
    let d = |s: f64| (p.z - s * q.z).abs().max((p.w - s * q.w).abs());
    d(1.0).min(d(-1.0)) <= TURN_ROUNDING
}

fn check_message_round_trip(plan: &Plan) {
    let message = plan_to_msg(plan, PLAN_ID, WORLD, Time::default());
    let bytes = cdr::encode(&message, RepresentationIdentifier::CDR_LE);
    let (decoded, _) = cdr::decode_topic::<FootstepPlan>(&bytes)
        .unwrap_or_else(|e| panic!("the message of a valid plan does not decode: {e:?}"));
    let mut back = plan_from_msg(&decoded, WORLD, PlanLimits::default().max_footsteps)
        .unwrap_or_else(|e| panic!("the message of a valid plan is not converted: {e}"));
    match back.validate(&PlanLimits::default()) {
        Ok(()) => {}
        Err(PlanError::TurnTooLarge { turn, limit, .. }) if turn.abs() - limit <= TURN_ROUNDING => {
        }
        Err(e) => panic!("the message of a valid plan gives an invalid plan: {e}"),
    }
    assert_eq!(back.footsteps.len(), plan.footsteps.len());
    for (i, (b, p)) in back.footsteps.iter_mut().zip(&plan.footsteps).enumerate() {
        assert!(
            same_heading(b.yaw, p.yaw),
            "footsteps[{i}].yaw {} came back as {}",
            p.yaw,
            b.yaw
        );
        b.yaw = p.yaw;
    }
    assert_eq!(&back, plan, "plan → message → plan changed the plan");
}
