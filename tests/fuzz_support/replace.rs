//! The replacement logic under fuzzed plans: a plan received while a walk is walked
//! (`PlanBuilder::prepare_from` with the walk, as the node's receiving thread calls it),
//! joined onto one of the example walks at a fuzzed instant (docs/theory.md §2.5).

use std::sync::OnceLock;

use dcm_walking::core::controller::{PlanBuilder, PlanReference, PlanRefusal, PreparedPlan, Walk};
use dcm_walking::core::plan::{Plan, SupportMode};
use dcm_walking::core::{TrajectorySample, Vec3};

use super::twin::{assert_finite_sample, config, rest_sample};

/// The example walk plans replaced, one per support mode: `config/plans/walk.yaml` walked in
/// single support, `double.yaml` and `heel_to_toe.yaml`. Read at compile time: the harnesses
/// do no I/O.
pub fn example_walks() -> [(&'static str, Plan); 3] {
    let plan = |name: &str, text: &str| {
        Plan::from_yaml_str(text).unwrap_or_else(|e| panic!("config/plans/{name}.yaml: {e}"))
    };
    let mut single = plan("walk", include_str!("../../config/plans/walk.yaml"));
    single.support = SupportMode::Single;
    [
        ("single", single),
        (
            "double",
            plan("double", include_str!("../../config/plans/double.yaml")),
        ),
        (
            "heel_to_toe",
            plan(
                "heel_to_toe",
                include_str!("../../config/plans/heel_to_toe.yaml"),
            ),
        ),
    ]
}

/// Plan id of the walks replaced (a fuzzed plan with this id is an update of the walk).
pub const WALKED_ID: u32 = 1;

/// How far \[m, m/s\] the desired DCM and CoM may move at the switch, relative to their size.
const CONTINUITY: f64 = 1e-9;

/// Samples of a replacement's trajectory checked to be finite.
const SAMPLES: u32 = 16;

/// Each example walk, prepared from rest at the configured stance at controller time 0.
fn walks() -> &'static [Walk] {
    static WALKED: OnceLock<Vec<Walk>> = OnceLock::new();
    WALKED.get_or_init(|| {
        let config = config();
        let mut builder = PlanBuilder::new(&config).expect("the default builder");
        let reference = PlanReference::Standing {
            rest: rest_sample(&config),
        };
        example_walks()
            .iter()
            .map(|(name, plan)| {
                builder
                    .prepare(plan, WALKED_ID, &reference, 0.0)
                    .unwrap_or_else(|e| panic!("{name}: {e}"))
                    .walk()
                    .clone()
            })
            .collect()
    })
}

/// Offers `plan` (id `plan_id`) as the replacement of example walk `which % 3`
/// ([`example_walks`]) at the fraction `at` ∈ [0, 1) of a span from 0.1 s before that walk
/// starts to 0.1 s after it ends. Returns the refusal, if any. Checks:
///
/// * a refusal is a typed error with a message (the walk itself is untouched: it is shared);
/// * an accepted replacement switches at the time asked; at the switch its desired DCM, DCM
///   velocity, CoM and CoM velocity equal the walk's (relative [`CONTINUITY`]), in the same
///   support phase on the same footstep (the step in progress is kept); its plan passes the
///   controller's validation and the planner's structure check and ends with the plan's
///   footsteps; its trajectory is finite from the switch to its end, and at rest afterwards on
///   its end point.
pub fn check_replacement(
    plan: &Plan,
    plan_id: u32,
    which: u32,
    at: f64,
) -> Result<(), PlanRefusal> {
    let walks = walks();
    let walk = &walks[which as usize % walks.len()];
    let switch = walk.origin() - 0.1 + at * (walk.end_time() - walk.origin() + 0.2);
    let config = config();
    let mut builder = PlanBuilder::new(&config).expect("the default builder");
    let reference = PlanReference::Walking {
        ticket: 0,
        plan_id: walk.plan_id(),
        origin: walk.origin(),
        blend: *walk.blend(),
    };
    let prepared = match builder.prepare_from(plan, plan_id, &reference, Some(walk), switch) {
        Ok(p) => p,
        Err(e) => {
            assert!(!e.to_string().is_empty(), "{e:?} has no message");
            return Err(e);
        }
    };
    check_joined(plan, plan_id, walk, switch, &prepared);
    let limits = config.plan_limits;
    let walked = prepared.walk().plan();
    assert!(
        walked.validate(&limits).is_ok() && walked.check_structure().is_ok(),
        "the replacement walks an invalid plan: {:?} / {:?}",
        walked.validate(&limits),
        walked.check_structure()
    );
    builder.recycle(prepared);
    Ok(())
}

fn check_joined(plan: &Plan, plan_id: u32, walk: &Walk, switch: f64, prepared: &PreparedPlan) {
    assert_eq!(prepared.plan_id(), plan_id);
    assert_eq!(prepared.switch_time(), Some(switch));
    let new = prepared.walk();
    let (before, after) = (walk.sample(switch), new.sample(switch));
    let close = |a: &Vec3, b: &Vec3| (a - b).norm() <= CONTINUITY * (1.0 + a.norm().max(b.norm()));
    for (field, a, b) in [
        ("dcm", before.dcm, after.dcm),
        ("dcm_velocity", before.dcm_velocity, after.dcm_velocity),
        ("com_position", before.com_position, after.com_position),
        ("com_velocity", before.com_velocity, after.com_velocity),
    ] {
        assert!(
            close(&a, &b),
            "the desired {field} jumps at the switch ({switch} s) from {a:?} to {b:?}"
        );
    }
    let phase = |s: &TrajectorySample| {
        let transfer = s.phase.transfer.map(|t| t.from);
        (s.phase.left, s.phase.right, transfer, s.footstep_index)
    };
    let progress = |s: &TrajectorySample| s.phase.transfer.map_or(0.0, |t| t.progress);
    assert!(
        phase(&before) == phase(&after) && (progress(&before) - progress(&after)).abs() <= 1e-9,
        "the step in progress at the switch ({switch} s) was not kept: {:?} became {:?}",
        (before.phase, before.footstep_index),
        (after.phase, after.footstep_index)
    );
    assert!(
        new.plan().footsteps.ends_with(&plan.footsteps),
        "the replacement's footsteps do not end with the plan's"
    );
    let end = new.end_time();
    assert!(
        end.is_finite() && end >= switch,
        "the replacement ends at {end} s"
    );
    for k in 0..=SAMPLES {
        let t = switch + (end - switch) * f64::from(k) / f64::from(SAMPLES);
        assert_finite_sample(&new.sample(t), &format!("replacement at {t} s"));
    }
    let rest: TrajectorySample = new.sample(end + 1.0);
    let target = new.trajectory().end_point();
    assert!(
        close(&rest.dcm, &target),
        "after the replacement the DCM rests at {:?}, not at its end point {target:?}",
        rest.dcm
    );
}
