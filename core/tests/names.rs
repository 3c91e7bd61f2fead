//! The text names of the core's enums (`as_str`): the exact strings the node, the tools and
//! the plan files use for them.

use dcm_walking_core::controller::{ControllerState, GuardAction};
use dcm_walking_core::guard::{EstimateRejection, EstimateRejections, FeedbackMode};
use dcm_walking_core::health::{HealthCounters, Level, Reason};
use dcm_walking_core::plan::{EndingMode, StanceForm, StartMode, SupportMode};
use dcm_walking_core::{FootContact, Side};

/// Each value's `as_str` (given as `as_str`) is its name, and so is its YAML (plan-file)
/// serialization.
fn check_serialized<T: serde::Serialize + Copy>(
    names: &[(T, &str)],
    as_str: fn(T) -> &'static str,
) {
    for &(value, name) in names {
        let yaml = dcm_walking_core::yaml::to_string(&value).expect("serialises");
        assert_eq!((as_str(value), yaml.trim()), (name, name));
    }
}

#[test]
fn controller_and_guard_names_are_those_of_the_diagnostics_and_the_csv() {
    assert_eq!(
        [
            ControllerState::WaitingForEstimate,
            ControllerState::Standing,
            ControllerState::Walking,
        ]
        .map(ControllerState::as_str),
        ["waiting_for_estimate", "standing", "walking"]
    );
    assert_eq!(
        [
            FeedbackMode::Closed,
            FeedbackMode::Fault,
            FeedbackMode::Recovering,
        ]
        .map(FeedbackMode::as_str),
        ["closed", "fault", "recovering"]
    );
    assert_eq!(
        [
            GuardAction::Passed,
            GuardAction::Clamped,
            GuardAction::FeedForward,
            GuardAction::Held,
        ]
        .map(GuardAction::as_str),
        ["passed", "clamped", "feed_forward", "held"]
    );
}

#[test]
fn plan_file_names_are_the_serialized_ones() {
    use SupportMode::{Double, HeelToToe, Single};
    check_serialized(
        &[
            (Single, "single"),
            (Double, "double"),
            (HeelToToe, "heel_to_toe"),
        ],
        SupportMode::as_str,
    );
    check_serialized(
        &[(StartMode::Rest, "rest"), (StartMode::Seed, "seed")],
        StartMode::as_str,
    );
    check_serialized(
        &[
            (EndingMode::BetweenFeet, "between_feet"),
            (EndingMode::LastFoot, "last_foot"),
        ],
        EndingMode::as_str,
    );
    check_serialized(
        &[
            (StanceForm::Included, "included"),
            (StanceForm::Current, "current"),
        ],
        StanceForm::as_str,
    );
    check_serialized(
        &[(Side::Left, "left"), (Side::Right, "right")],
        Side::as_str,
    );
    use FootContact::{Flat, Heel, Swing, Toe};
    check_serialized(
        &[
            (Swing, "swing"),
            (Flat, "flat"),
            (Heel, "heel"),
            (Toe, "toe"),
        ],
        FootContact::as_str,
    );
}

#[test]
fn health_and_rejection_names() {
    assert_eq!(
        [Level::Ok, Level::Warn, Level::Error].map(Level::as_str),
        ["ok", "warn", "error"]
    );
    let reasons = [
        Reason::Running,
        Reason::WaitingForEstimate,
        Reason::EstimateFault {
            age: 0.1,
            max_age: 0.05,
        },
        Reason::Recovering,
        Reason::GuardInterventions { count: 2 },
        Reason::Degraded {
            new: HealthCounters::default(),
        },
    ];
    assert_eq!(
        reasons.map(Reason::as_str),
        [
            "running",
            "waiting_for_estimate",
            "estimate_fault",
            "recovering",
            "guard_interventions",
            "degraded",
        ]
    );
    // One rejection of each reason: each is counted under its own name.
    let rejections = [
        EstimateRejection::NonFinite { field: "time" },
        EstimateRejection::FarFromDesired {
            distance: 1.0,
            limit: 0.5,
        },
        EstimateRejection::FarFromSupport {
            distance: 1.0,
            limit: 0.5,
        },
        EstimateRejection::TooFast {
            speed: 9.0,
            limit: 5.0,
        },
        EstimateRejection::OutOfOrder {
            time: 1.0,
            last: 2.0,
        },
        EstimateRejection::FromTheFuture {
            ahead: 1.0,
            tolerance: 0.01,
        },
    ];
    for rejection in rejections {
        let mut counts = EstimateRejections::default();
        counts.record(&rejection);
        let counted: Vec<_> = counts
            .by_reason()
            .into_iter()
            .filter(|&(_, n)| n == 1)
            .map(|(name, _)| name)
            .collect();
        assert_eq!(counted, [rejection.as_str()]);
    }
}
