//! The text names of the core's enums (`as_str`): the exact strings the node, the tools and
//! the plan files use for them.

use dcm_walking_core::controller::{ControllerState, GuardAction};
use dcm_walking_core::guard::{EstimateRejection, EstimateRejections, FeedbackMode};
use dcm_walking_core::health::{HealthCounters, Level, Reason};
use dcm_walking_core::plan::{EndingMode, StanceForm, StartMode, SupportMode};
use dcm_walking_core::{FootContact, Side};

/// The YAML (plan-file) spelling of a serialized enum value.
fn yaml_name<T: serde::Serialize>(value: &T) -> String {
    dcm_walking_core::yaml::to_string(value)
        .expect("serialises")
        .trim()
        .to_owned()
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
    for (value, name) in [
        (SupportMode::Single, "single"),
        (SupportMode::Double, "double"),
        (SupportMode::HeelToToe, "heel_to_toe"),
    ] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
    for (value, name) in [(StartMode::Rest, "rest"), (StartMode::Seed, "seed")] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
    for (value, name) in [
        (EndingMode::BetweenFeet, "between_feet"),
        (EndingMode::LastFoot, "last_foot"),
    ] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
    for (value, name) in [
        (StanceForm::Included, "included"),
        (StanceForm::Current, "current"),
    ] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
    for (value, name) in [(Side::Left, "left"), (Side::Right, "right")] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
    for (value, name) in [
        (FootContact::Swing, "swing"),
        (FootContact::Flat, "flat"),
        (FootContact::Heel, "heel"),
        (FootContact::Toe, "toe"),
    ] {
        assert_eq!((value.as_str(), yaml_name(&value).as_str()), (name, name));
    }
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
