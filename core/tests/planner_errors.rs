//! Every `PlanError` variant, triggered from plan files and from edited plans: the error
//! names the footstep, the field and the value, and nothing panics.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment.
#![allow(clippy::disallowed_methods)]

use dcm_walking_core::check::{InvalidValue, Rule};
use dcm_walking_core::plan::{Plan, PlanError, PlanLimits, SupportMode};
use dcm_walking_core::planner::{StartState, Trajectory};
use dcm_walking_core::types::{Side, Vec3};

fn read(path: &str) -> String {
    let full = format!("{}/{}", env!("CARGO_MANIFEST_DIR"), path);
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{full}: {e}"))
}

fn bad_file(name: &str) -> PlanError {
    match Plan::from_yaml_str(&read(&format!("tests/data/plans/{name}.yaml"))) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e,
    }
}

fn walk() -> Plan {
    Plan::from_yaml_str(&read("../config/plans/walk.yaml")).expect("walk")
}

fn refused(plan: &Plan) -> PlanError {
    let e = plan
        .validate(&PlanLimits::default())
        .expect_err("plan was accepted");
    // Whatever validate refuses for structural reasons the planner refuses too.
    if plan.check_structure().is_err() {
        assert_eq!(Trajectory::new(plan).err(), Some(e.clone()));
    }
    e
}

#[test]
fn unknown_keys_and_wrong_types_are_parse_errors_with_the_parser_message() {
    match bad_file("unknown_key") {
        PlanError::Parse { message } => assert!(message.contains("step_width"), "{message}"),
        e => panic!("{e}"),
    }
    match bad_file("wrong_type") {
        PlanError::Parse { message } => assert!(message.contains("vrp_height"), "{message}"),
        e => panic!("{e}"),
    }
    let e = Plan::from_yaml_str("support: double\nfootsteps: [").expect_err("syntax");
    assert!(matches!(e, PlanError::Parse { .. }));
    let e = Plan::from_yaml_str("").expect_err("empty");
    assert!(matches!(e, PlanError::Parse { .. }));
    let mut text = read("../config/plans/walk.yaml");
    text = text.replacen("duration: 0.8}", "duration: 0.8, heading: 1.0}", 1);
    match Plan::from_yaml_str(&text).expect_err("unknown footstep key") {
        PlanError::Parse { message } => assert!(message.contains("heading"), "{message}"),
        e => panic!("{e}"),
    }
    let text = read("../config/plans/walk.yaml").replacen("[0.0, 0.0, 0.8]", "[0.0, 0.8]", 1);
    assert!(matches!(
        Plan::from_yaml_str(&text),
        Err(PlanError::Parse { .. })
    ));
}

#[test]
fn too_few_and_too_many_footsteps() {
    assert_eq!(
        bad_file("one_footstep"),
        PlanError::TooFewFootsteps {
            found: 1,
            required: 2
        }
    );
    let mut plan = walk();
    plan.footsteps.clear();
    assert!(matches!(
        Trajectory::new(&plan),
        Err(PlanError::TooFewFootsteps { found: 0, .. })
    ));
    let plan = walk();
    let limits = PlanLimits {
        max_footsteps: 4,
        ..PlanLimits::default()
    };
    assert_eq!(
        plan.validate(&limits),
        Err(PlanError::TooManyFootsteps { found: 10, max: 4 })
    );
}

#[test]
fn non_finite_numbers_name_footstep_and_component() {
    match bad_file("nan_position") {
        PlanError::Invalid { footstep, value } => {
            assert_eq!(
                (footstep, value.field, value.rule),
                (Some(1), "position.y", Rule::Finite)
            );
            assert!(value.value.is_nan());
        }
        e => panic!("{e}"),
    }
    let mut plan = walk();
    plan.footsteps[4].yaw = f64::INFINITY;
    let e = refused(&plan);
    assert_eq!(
        e,
        PlanError::Invalid {
            footstep: Some(4),
            value: InvalidValue {
                field: "yaw",
                value: f64::INFINITY,
                rule: Rule::Finite
            }
        }
    );
    assert_eq!(e.to_string(), "footstep 4: `yaw` must be finite, got inf");
    let mut plan = walk();
    plan.initial_com.z = f64::NEG_INFINITY;
    assert!(matches!(
        refused(&plan),
        PlanError::Invalid {
            footstep: None,
            value: InvalidValue {
                field: "initial_com.z",
                rule: Rule::Finite,
                ..
            }
        }
    ));
}

#[test]
fn out_of_range_values() {
    match bad_file("negative_duration") {
        PlanError::Invalid { footstep, value } => assert_eq!(
            (footstep, value.field, value.value, value.rule),
            (Some(2), "duration", -0.5, Rule::Positive)
        ),
        e => panic!("{e}"),
    }
    type Edit = fn(&mut Plan);
    let l = PlanLimits::default();
    let cases: Vec<(Edit, &str, Rule)> = vec![
        (|p| p.vrp_height = 0.0, "vrp_height", Rule::Positive),
        (
            |p| p.vrp_height = 5.0,
            "vrp_height",
            Rule::InRange {
                min: l.min_vrp_height,
                max: l.max_vrp_height,
            },
        ),
        (
            |p| p.double_support_ratio = 1.5,
            "double_support_ratio",
            Rule::InRange { min: 0.0, max: 1.0 },
        ),
        (
            |p| p.double_support_duration = -0.1,
            "double_support_duration",
            Rule::AtLeast { min: 1e-3 },
        ),
        (
            |p| {
                p.support = SupportMode::HeelToToe;
                p.heel_to_toe_ratio = 1.0;
            },
            "heel_to_toe_ratio",
            Rule::Between { min: 0.0, max: 1.0 },
        ),
        (
            |p| {
                p.support = SupportMode::HeelToToe;
                p.heel_offset = -0.01;
            },
            "heel_offset",
            Rule::NonNegative,
        ),
        (
            |p| {
                p.support = SupportMode::HeelToToe;
                p.toe_offset = 0.5;
            },
            "toe_offset",
            Rule::AtMost {
                max: l.max_foot_offset,
            },
        ),
        (
            |p| p.footsteps[3].duration = 100.0,
            "duration",
            Rule::InRange {
                min: l.min_duration,
                max: l.max_duration,
            },
        ),
    ];
    for (edit, name, rule) in cases {
        let mut plan = walk();
        edit(&mut plan);
        match refused(&plan) {
            PlanError::Invalid { value, .. } => assert_eq!((value.field, value.rule), (name, rule)),
            e => panic!("{name}: {e}"),
        }
    }
    let mut plan = walk();
    plan.double_support_ratio = -0.25;
    assert_eq!(
        refused(&plan).to_string(),
        "`double_support_ratio` must be in [0, 1], got -0.25"
    );
}

#[test]
fn feet_must_alternate() {
    let mut plan = walk();
    plan.footsteps[5].side = Side::Left;
    assert_eq!(
        refused(&plan),
        PlanError::SidesNotAlternating {
            footstep: 5,
            side: Side::Left
        }
    );
}

#[test]
fn double_support_window_longer_than_its_step() {
    match bad_file("ds_too_long") {
        PlanError::DoubleSupportTooLong {
            footstep,
            duration,
            window,
            part,
        } => {
            assert_eq!((footstep, duration, part), (2, 0.4, "step"));
            assert!((window - 0.5).abs() < 1e-15);
        }
        e => panic!("{e}"),
    }
    // The final stand must hold the part of the last window after its corner.
    let mut plan = walk();
    let last = plan.footsteps.len() - 1;
    plan.footsteps[last].duration = 0.1;
    assert!(matches!(
        refused(&plan),
        PlanError::DoubleSupportTooLong { footstep, part: "final stand", .. } if footstep == last
    ));
    // Heel-to-toe: the toe phase holds the part before the next heel corner.
    let mut plan = walk();
    plan.support = SupportMode::HeelToToe;
    for (ratio, index, name) in [(0.9, 1, "toe phase"), (0.1, 2, "heel phase")] {
        plan.heel_to_toe_ratio = ratio;
        match refused(&plan) {
            PlanError::DoubleSupportTooLong { footstep, part, .. } => {
                assert_eq!((footstep, part), (index, name));
            }
            e => panic!("{e}"),
        }
    }
}

#[test]
fn reach_height_turn_and_initial_com_limits() {
    match bad_file("too_far") {
        PlanError::StepTooLong {
            footstep, distance, ..
        } => {
            assert_eq!(footstep, 2);
            assert!((distance - (1.5f64.powi(2) + 0.2f64.powi(2)).sqrt()).abs() < 1e-12);
        }
        e => panic!("{e}"),
    }
    let mut plan = walk();
    plan.footsteps[6].position.z = 0.5;
    assert!(matches!(
        refused(&plan),
        PlanError::StepTooHigh { footstep: 6, height, .. } if height == 0.5
    ));
    let mut plan = walk();
    plan.footsteps[7].yaw = 2.5;
    assert!(matches!(
        refused(&plan),
        PlanError::TurnTooLarge { footstep: 7, .. }
    ));
    // A full turn is no turn.
    let mut plan = walk();
    plan.footsteps[7].yaw += std::f64::consts::TAU;
    plan.validate(&PlanLimits::default()).expect("wrapped yaw");
    let mut plan = walk();
    plan.initial_com = Vec3::new(1.0, 0.0, 0.8);
    assert!(matches!(
        refused(&plan),
        PlanError::InitialComTooFar { distance, .. } if (distance - 1.0).abs() < 1e-12
    ));
    // Limits are policy: the planner itself builds such plans.
    Trajectory::new(&plan).expect("planner accepts plausibility violations");
}

#[test]
fn start_state_errors() {
    let plan = walk();
    let seed = Plan::from_yaml_str(&read("../config/plans/single_seed.yaml")).expect("seed");
    let rest = StartState::at_rest(plan.initial_com);
    assert_eq!(
        Trajectory::from_state(&seed, &rest).err(),
        Some(PlanError::StartStateWithSeedStart)
    );
    let mut nan = rest;
    nan.dcm_velocity.y = f64::NAN;
    match Trajectory::from_state(&plan, &nan) {
        Err(PlanError::InvalidStartState { field, value, .. }) => {
            assert_eq!(field, "dcm_velocity.y");
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
    let mut inconsistent = rest;
    inconsistent.com_velocity.x = 0.3; // but ω(ξ − x) = 0
    assert!(matches!(
        Trajectory::from_state(&plan, &inconsistent),
        Err(PlanError::InvalidStartState {
            field: "com_velocity.x",
            value,
            ..
        }) if value == 0.3
    ));
    let mut traj = Trajectory::new(&plan).expect("walk");
    let before = traj.sample(1.0);
    assert!(traj.rebuild(&plan, Some(&inconsistent)).is_err());
    assert_eq!(traj.sample(1.0), before);
}

#[test]
fn every_message_names_what_is_wrong() {
    // Display strings carry index, field and value (spot checks on the formats).
    let e = PlanError::DoubleSupportTooLong {
        footstep: 3,
        duration: 0.1,
        window: 0.2,
        part: "step",
    };
    assert!(e.to_string().contains("footstep 3") && e.to_string().contains("0.1"));
    let e = PlanError::StepTooLong {
        footstep: 2,
        distance: 1.2,
        limit: 0.8,
    };
    assert!(e.to_string().contains("footstep 2") && e.to_string().contains("1.2"));
    let e = PlanError::SidesNotAlternating {
        footstep: 5,
        side: Side::Left,
    };
    assert!(e.to_string().contains("side = left"));
}
