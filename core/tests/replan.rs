//! Plans that change during a walk (docs/theory.md §2.5): random walks in every support mode
//! replaced at random instants by random steps, stops, updates and `stance: current` plans,
//! in closed loop with the ideal plant at 1 kHz.
//!
//! What must hold, from the construction of the blend:
//! * at the switch, the desired DCM, DCM velocity, CoM, CoM velocity and VRP of the new walk
//!   equal those of the old one (the blend starts from them exactly);
//! * on the blend the desired CoM and DCM move as their velocities say (central differences),
//!   the CoM by (2.9);
//! * every tick's desired VRP lies in its support polygon (the join is checked at every
//!   millisecond to keep it at least min(1 cm, the plan's own margin) inside);
//! * from the join time on, the new walk's DCM, DCM velocity, VRP, phase, feet and footstep
//!   index equal those of the *equivalent plan* (the footholds begun and the new steps) sent
//!   before the walk, and its CoM differs from that plan's by a term decaying as e^{−ω(t − t_j)}
//!   ((2.9): both CoMs follow the same DCM);
//! * a refused replacement changes nothing (a twin controller that never saw it agrees tick
//!   for tick).

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod controller_support;

use controller_support::{random_walk, uniform, Loop, DT};
use dcm_walking_core::contact::SupportPolygon;
use dcm_walking_core::controller::{
    Controller, ControllerState, PlanEvent, PlanRefusal, Setpoint, Walk,
};
use dcm_walking_core::plan::{Footstep, Plan, PlanError, StanceForm, SupportMode};
use dcm_walking_core::plant::splitmix64;
use dcm_walking_core::{Feet, FootContact, Side, TrajectorySample, Vec3};

/// `count` random steps after `from` (which is `side`'s opposite foot), as a
/// `stance: current` plan with the walk's parameters.
fn random_steps(rng: &mut u64, walked: &Plan, from: &Footstep, count: usize) -> Plan {
    let mut steps = Vec::new();
    let mut prev = *from;
    for k in 0..count {
        let side = prev.side.opposite();
        let yaw = prev.yaw + uniform(rng, -0.25, 0.25);
        let forward = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
        let left = Vec3::new(-yaw.sin(), yaw.cos(), 0.0);
        let width = if side == Side::Left { 0.2 } else { -0.2 };
        let position = prev.position
            + forward * uniform(rng, -0.1, 0.3)
            + left * (width + uniform(rng, -0.03, 0.03));
        let last = k + 1 == count;
        let duration = if last { 0.8 } else { uniform(rng, 0.6, 0.9) };
        let step = Footstep {
            side,
            position: Vec3::new(position.x, position.y, 0.0),
            yaw,
            duration,
            swing_height: None,
        };
        steps.push(step);
        prev = step;
    }
    Plan {
        stance: StanceForm::Current,
        footsteps: steps,
        ..walked.clone()
    }
}

/// The walk's footholds already begun at `sample` (the swing target in single support):
/// `Some(index)` of the last one, `None` when the walk is coming to rest.
fn last_begun(sample: &TrajectorySample) -> Option<usize> {
    let p = &sample.phase;
    if p.left == FootContact::Swing || p.right == FootContact::Swing {
        Some(sample.footstep_index + 1)
    } else if p.transfer.is_some() {
        Some(sample.footstep_index)
    } else {
        None
    }
}

/// Margin \[m\] of the desired VRP's eCMP in the support polygon of the desired phase.
fn support_margin(c: &Controller, s: &Setpoint) -> f64 {
    let d = &s.desired;
    let config = c.config();
    let ecmp = d.vrp - Vec3::new(0.0, 0.0, config.vrp_height);
    let polygon = SupportPolygon::of_contacts(
        &d.phase,
        &d.feet(),
        &Feet::splat(config.foot),
        &d.com_position,
        ecmp.z,
    )
    .expect("polygon");
    polygon.signed_distance(&ecmp)
}

/// A standing controller in closed loop, `plan` submitted as id 1 at 0.1 s.
fn walking(plan: &Plan) -> Loop {
    let mut lp = Loop::ideal();
    lp.run(0.1);
    lp.controller
        .submit_plan(plan, 1, lp.now())
        .expect("base walk accepted");
    lp
}

fn assert_close(a: &Vec3, b: &Vec3, tol: f64, what: &str) {
    assert!(
        (a - b).norm() <= tol,
        "{what}: {a:?} vs {b:?} (|Δ| = {:e})",
        (a - b).norm()
    );
}

/// The same desired state (positions and velocities) within `tol`.
fn assert_same_state(a: &TrajectorySample, b: &TrajectorySample, tol: f64, what: &str) {
    assert_close(&a.dcm, &b.dcm, tol, &format!("{what}: dcm"));
    assert_close(
        &a.dcm_velocity,
        &b.dcm_velocity,
        tol,
        &format!("{what}: dcm velocity"),
    );
    assert_close(
        &a.com_position,
        &b.com_position,
        tol,
        &format!("{what}: com"),
    );
    assert_close(
        &a.com_velocity,
        &b.com_velocity,
        tol,
        &format!("{what}: com velocity"),
    );
    assert_close(&a.vrp, &b.vrp, tol, &format!("{what}: vrp"));
}

/// The swing in progress at controller time `now` \[s\] of `old` goes on unchanged in `new`
/// until its touchdown (docs/theory.md §2.6).
fn assert_swing_kept(old: &Walk, new: &Walk, now: f64) {
    let stance = old.sample(now).feet();
    for side in Side::BOTH {
        let Some(swing) = old.swings().swing_at(side, now - old.origin()) else {
            continue;
        };
        let touchdown = swing.touchdown + old.origin();
        let mut t = now;
        while t < touchdown {
            let (a, b) = (old.feet(t, &stance)[side], new.feet(t, &stance)[side]);
            assert!(b.swinging, "{side:?} no longer swings at {t}");
            assert_close(&a.position, &b.position, 1e-9, "kept swing");
            assert_close(&a.velocity, &b.velocity, 1e-9, "kept swing velocity");
            assert_close(
                &a.acceleration,
                &b.acceleration,
                1e-9,
                "kept swing acceleration",
            );
            t += 1e-3;
        }
    }
}

/// What one random replacement did.
enum Outcome {
    Accepted,
    Refused(PlanRefusal),
}

/// Walks a random plan, replaces it at a random instant with random steps, and checks the
/// properties of the module docs until the walk ends.
fn replace_once(rng: &mut u64, support: SupportMode) -> Outcome {
    let steps = 3 + (splitmix64(rng) % 5) as usize;
    let base = random_walk(rng, support, steps);
    let mut lp = walking(&base);
    let mut twin = walking(&base);
    let started = lp.now();
    let duration: f64 = base.footsteps.iter().map(|f| f.duration).sum();
    let at = started + uniform(rng, 0.05, duration - 0.05);
    while lp.now() < at {
        let e = lp.estimate();
        twin.controller.tick(lp.now(), Some(&e));
        lp.tick();
    }
    let now = lp.now();
    let before = lp.controller.walk().sample(now);
    let count = (splitmix64(rng) % 5) as usize;
    let Some(begun) = last_begun(&before) else {
        let plan = random_steps(rng, &base, &base.footsteps[0], count.max(1));
        let err = lp
            .controller
            .submit_plan(&plan, 2, now)
            .expect_err("walk ending");
        assert!(
            matches!(err, PlanRefusal::WalkEnding | PlanRefusal::Plan(_)),
            "{err:?}"
        );
        return Outcome::Refused(err);
    };
    let new = random_steps(rng, &base, &base.footsteps[begun], count);
    let old_walk = lp.controller.walk().clone();
    match lp.controller.submit_plan(&new, 2, now) {
        Err(err) => {
            // Nothing changed: the twin, which never saw the plan, agrees tick for tick.
            for _ in 0..50 {
                let e = lp.estimate();
                let a = *twin.controller.tick(lp.now(), Some(&e));
                let (_, b) = lp.tick();
                assert_eq!(
                    format!("{a:?}"),
                    format!("{b:?}"),
                    "refused ({err}) but changed"
                );
            }
            Outcome::Refused(err)
        }
        Ok(()) => {
            let walk = lp.controller.walk().clone();
            let after = walk.sample(now);
            assert_same_state(&before, &after, 1e-9, "at the switch");
            assert_swing_kept(&old_walk, &walk, now);
            assert_eq!(before.phase.left, after.phase.left);
            assert_eq!(before.phase.right, after.phase.right);
            assert_eq!(before.footstep_index, after.footstep_index);
            if new.footsteps.is_empty() {
                // A stop: the walk ends on the footholds begun or the next one.
                let kept = walk.plan().footsteps.len() + walk.base();
                assert!(
                    kept == begun + 1 || kept == begun + 2,
                    "kept {kept}, begun {begun}"
                );
            } else {
                assert_eq!(
                    walk.base() + walk.plan().footsteps.len(),
                    begun + 1 + new.footsteps.len(),
                    "the footholds begun and the new steps"
                );
                assert_eq!(
                    walk.plan().footsteps[walk.plan().footsteps.len() - new.footsteps.len()..],
                    new.footsteps[..]
                );
            }
            check_equivalent(&base, &walk, started);
            run_to_rest(&mut lp, now);
            Outcome::Accepted
        }
    }
}

/// The equivalent plan (the walk's footholds since it began) sent before the walk, at
/// `started`: equal from the join time on.
fn check_equivalent(base: &Plan, walk: &Walk, started: f64) {
    let offset = walk.base();
    let mut footsteps: Vec<Footstep> = base.footsteps[..offset].to_vec();
    footsteps.extend_from_slice(&walk.plan().footsteps);
    let equivalent = Plan {
        footsteps,
        ending: walk.plan().ending,
        ..base.clone()
    };
    let mut reference = Loop::ideal();
    reference.run(0.1);
    assert_eq!(reference.now(), started);
    reference
        .controller
        .submit_plan(&equivalent, 9, started)
        .expect("the equivalent plan is valid");
    let eq = reference.controller.walk();
    let omega = walk.trajectory().omega();
    let join = walk.origin() + walk.blend().join_time();
    let end = walk.end_time() + 0.5;
    // On the blend, the CoM and the DCM move as their velocities say ((2.9) for the CoM):
    // central differences over h agree to h²/6 |ξ⃛|; a blend as short as 20 ms offsetting the
    // DCM by 1 cm has |ξ⃛| = 6|c₃| ≈ 1.5e4 m/s³, so h = 1e-5 s keeps that below 3e-7 m/s
    // (rounding adds 1e-16/h ≈ 1e-11).
    let h = 1e-5;
    let mut t = walk.origin() + walk.blend().start_time() + h;
    // Away from segment boundaries (in `single` ξ̇ jumps at corners).
    let near_boundary = |t: f64| {
        let local = t - walk.origin();
        walk.trajectory()
            .segments()
            .iter()
            .any(|s| (s.t0 - local).abs() <= 2.0 * h || (s.t1 - local).abs() <= 2.0 * h)
    };
    while t < join - h {
        if near_boundary(t) {
            t += 0.0031;
            continue;
        }
        let (before, at, after) = (walk.sample(t - h), walk.sample(t), walk.sample(t + h));
        let what = format!("t = {:.4} s before the join", join - t);
        let com_rate = (after.com_position - before.com_position) / (2.0 * h);
        assert_close(
            &com_rate,
            &at.com_velocity,
            1e-6,
            &format!("{what}: CoM rate"),
        );
        let dcm_rate = (after.dcm - before.dcm) / (2.0 * h);
        assert_close(
            &dcm_rate,
            &at.dcm_velocity,
            1e-6,
            &format!("{what}: DCM rate"),
        );
        t += 0.0031;
    }
    let d0 = walk.sample(join).com_position - eq.sample(join).com_position;
    // From just after the join: at a segment boundary itself the two trajectories (their times
    // summed in another order) may pick the two sides of a corner, where `single` has a jump
    // in ξ̇.
    let mut t = join + 1e-7;
    while t < end {
        let (a, b) = (walk.sample(t), eq.sample(t));
        let what = format!("t = {:.4} s after the join", t - join);
        assert_close(&a.dcm, &b.dcm, 1e-9, &what);
        assert_close(&a.dcm_velocity, &b.dcm_velocity, 1e-8, &what);
        assert_close(&a.vrp, &b.vrp, 1e-8, &what);
        assert_eq!(a.phase.left, b.phase.left, "{what}");
        assert_eq!(a.phase.right, b.phase.right, "{what}");
        assert_eq!(a.footstep_index, b.footstep_index, "{what}");
        assert_eq!(a.left_foot.position, b.left_foot.position, "{what}");
        assert_eq!(a.right_foot.position, b.right_foot.position, "{what}");
        // (2.9): the CoM difference is the homogeneous solution.
        let expected = d0 * (-omega * (t - join)).exp();
        assert_close(&(a.com_position - b.com_position), &expected, 1e-9, &what);
        t += 0.0137;
    }
}

/// Ticks until the walk ends and checks every tick: VRP in support, DCM continuous.
fn run_to_rest(lp: &mut Loop, from: f64) {
    let mut prev: Option<Setpoint> = None;
    while lp.controller.state() == ControllerState::Walking {
        let (_, sp) = lp.tick();
        assert!(lp.now() - from < 30.0, "walk never ended");
        if sp.state != ControllerState::Walking {
            break;
        }
        let margin = support_margin(&lp.controller, &sp);
        assert!(
            margin >= -1e-6,
            "desired VRP {margin} m outside the support at t = {}",
            sp.time
        );
        if let Some(p) = prev {
            // C¹: the step is the velocity times the tick, up to the curvature.
            let step = (sp.desired.dcm - p.desired.dcm).norm();
            let speed = sp
                .desired
                .dcm_velocity
                .norm()
                .max(p.desired.dcm_velocity.norm());
            assert!(
                step <= speed * DT * 1.05 + 1e-6,
                "DCM step {step} m at speed {speed} m/s"
            );
        }
        prev = Some(sp);
    }
}

#[test]
fn random_replacements_at_random_instants_keep_the_desired_state_continuous_and_in_support() {
    let mut rng = 0x5eed_2026_u64;
    for support in [
        SupportMode::Single,
        SupportMode::Double,
        SupportMode::HeelToToe,
    ] {
        let (mut accepted, mut refused) = (0, Vec::new());
        for _ in 0..60 {
            match replace_once(&mut rng, support) {
                Outcome::Accepted => accepted += 1,
                Outcome::Refused(e) => refused.push(e.to_string()),
            }
        }
        eprintln!("{support:?}: {accepted} accepted, refused: {refused:#?}");
        assert!(
            accepted >= 40,
            "{support:?}: only {accepted} of 60 accepted: {refused:#?}"
        );
    }
}

#[test]
fn a_stop_ends_the_walk_standing_on_the_footholds_begun() {
    let mut rng = 77u64;
    let base = random_walk(&mut rng, SupportMode::Double, 8);
    let mut lp = walking(&base);
    lp.run(1.6);
    let now = lp.now();
    let before = lp.controller.walk().sample(now);
    let begun = last_begun(&before).expect("walking");
    let stop = Plan {
        stance: StanceForm::Current,
        footsteps: Vec::new(),
        ..base.clone()
    };
    lp.controller
        .submit_plan(&stop, 2, now)
        .expect("stop accepted");
    let mut events = Vec::new();
    while lp.controller.state() == ControllerState::Walking {
        let (_, sp) = lp.tick();
        events.extend(sp.events.iter());
    }
    assert_eq!(
        events,
        [
            PlanEvent::Replaced { plan_id: 1 },
            PlanEvent::Started { plan_id: 2 },
            PlanEvent::Finished { plan_id: 2 }
        ]
    );
    let rest = lp.controller.setpoint().desired;
    let kept = rest.footstep_index;
    assert!(
        kept == begun || kept == begun + 1,
        "stood on {kept}, begun {begun}"
    );
    let mid = 0.5 * (base.footsteps[kept].position + base.footsteps[kept - 1].position);
    assert_close(
        &rest.dcm,
        &(mid + Vec3::new(0.0, 0.0, 0.8)),
        1e-9,
        "rest DCM",
    );
    assert!(lp.now() - now < base.footsteps.iter().map(|f| f.duration).sum::<f64>());
}

#[test]
fn a_stance_current_plan_while_standing_is_the_plan_with_the_stance_prepended() {
    let mut rng = 5u64;
    let full = random_walk(&mut rng, SupportMode::Double, 4);
    let steps = Plan {
        stance: StanceForm::Current,
        footsteps: full.footsteps[2..].to_vec(),
        ..full.clone()
    };
    // The prepended stance: the stepping foot first, both with the first step's duration.
    let mut expected = full.clone();
    expected.footsteps[0].duration = full.footsteps[2].duration;
    expected.footsteps[1].duration = full.footsteps[2].duration;
    let a = walking(&steps);
    let b = walking(&expected);
    let end = a.controller.walk().end_time() + 0.5;
    let mut t = a.now();
    while t < end {
        assert_same_state(
            &a.controller.walk().sample(t),
            &b.controller.walk().sample(t),
            1e-12,
            "stance current vs included",
        );
        t += 0.01;
    }
}

#[test]
fn replacements_that_cannot_be_taken_say_why_and_change_nothing() {
    let mut rng = 11u64;
    let base = random_walk(&mut rng, SupportMode::Double, 6);
    let mut lp = walking(&base);
    lp.run(1.3);
    let now = lp.now();
    let before = lp.controller.walk().sample(now);
    let begun = last_begun(&before).expect("walking");
    // Two straight steps from the foothold begun: a replacement the controller takes (random
    // steps may pass the swing sole within the lateral clearance of the stance sole, which is
    // refused, docs/theory.md §2.6).
    let from = base.footsteps[begun];
    let good = Plan {
        stance: StanceForm::Current,
        footsteps: (1..=2u8)
            .map(|k| {
                let side = if k == 1 {
                    from.side.opposite()
                } else {
                    from.side
                };
                let lateral = if side == from.side { 0.0 } else { -0.2 };
                let lateral = if from.side == Side::Left {
                    lateral
                } else {
                    -lateral
                };
                Footstep {
                    side,
                    position: from.position + Vec3::new(0.15 * f64::from(k), lateral, 0.0),
                    duration: 0.8,
                    ..from
                }
            })
            .collect(),
        ..base.clone()
    };

    let included = Plan {
        stance: StanceForm::Included,
        ..good.clone()
    };
    assert_eq!(
        lp.controller.submit_plan(&included, 2, now),
        Err(PlanRefusal::StanceWhileWalking { active: 1 })
    );
    let other_timing = Plan {
        double_support_duration: 0.25,
        ..good.clone()
    };
    assert!(matches!(
        lp.controller.submit_plan(&other_timing, 2, now),
        Err(PlanRefusal::ReplanParameter {
            field: "double_support_duration",
            ..
        })
    ));
    let mut far = good.clone();
    for f in &mut far.footsteps {
        f.position.y += 2.0;
    }
    let err = lp.controller.submit_plan(&far, 2, now);
    assert!(
        matches!(
            err,
            Err(PlanRefusal::Plan(PlanError::StepTooLong {
                footstep: 0,
                ..
            }))
        ),
        "{err:?}"
    );
    let mut same_side = good.clone();
    for f in &mut same_side.footsteps {
        f.side = f.side.opposite();
    }
    assert!(matches!(
        lp.controller.submit_plan(&same_side, 2, now),
        Err(PlanRefusal::Plan(PlanError::SidesNotAlternating {
            footstep: 0,
            ..
        }))
    ));
    assert_eq!(lp.controller.walk().plan_id(), 1);
    assert_same_state(&lp.controller.walk().sample(now), &before, 0.0, "unchanged");

    // An update: the same id, handled the same way; the tick after it reports the
    // replacement and the start together.
    lp.controller
        .submit_plan(&good, 1, now)
        .expect("update accepted");
    let (_, sp) = lp.tick();
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [
            PlanEvent::Replaced { plan_id: 1 },
            PlanEvent::Started { plan_id: 1 }
        ]
    );

    // A stop while standing: nothing to stop.
    let mut standing = Loop::ideal();
    standing.run(0.1);
    let stop = Plan {
        footsteps: Vec::new(),
        ..good
    };
    assert_eq!(
        standing.controller.submit_plan(&stop, 3, standing.now()),
        Err(PlanRefusal::NothingToStop)
    );
}

mod arbitrary {
    //! The replacement logic on arbitrary input (a fuzzing harness in proptest form; the
    //! `fuzz/` targets cover the decoders): whatever the steps and parameters, a submission
    //! never panics; a refusal changes nothing; an acceptance is continuous at the switch and
    //! every later setpoint is finite.

    use super::*;
    use proptest::prelude::*;

    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -1.0..1.0f64,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(-1e308),
            1 => Just(0.0),
        ]
    }

    fn step() -> impl Strategy<Value = (bool, f64, f64, f64, f64)> {
        (
            any::<bool>(),
            number(),
            number(),
            number(),
            prop_oneof![4 => 0.3..1.2f64, 1 => number()],
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: std::env::var("DCM_WALKING_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
            ..ProptestConfig::default()
        })]
        #[test]
        fn arbitrary_replacements_never_panic_and_refusals_change_nothing(
            seed in any::<u64>(),
            mode in 0usize..3,
            at in 0.05..4.0f64,
            steps in proptest::collection::vec(step(), 0..6),
            tweak in prop_oneof![6 => Just(None), 1 => number().prop_map(Some)],
            plausible in any::<bool>(),
            corrupt in prop_oneof![3 => Just(None), 1 => (0usize..6, 0usize..3, number()).prop_map(Some)],
        ) {
            let support = [SupportMode::Single, SupportMode::Double, SupportMode::HeelToToe][mode];
            let mut rng = seed;
            let base = random_walk(&mut rng, support, 4);
            let mut lp = walking(&base);
            let mut twin = walking(&base);
            let end = lp.now() + at;
            while lp.now() < end {
                let e = lp.estimate();
                twin.controller.tick(lp.now(), Some(&e));
                lp.tick();
            }
            let now = lp.now();
            let before = lp.controller.walk().sample(now);
            let mut plan = Plan {
                stance: StanceForm::Current,
                footsteps: steps
                    .iter()
                    .map(|&(left, x, y, yaw, duration)| Footstep {
                        side: if left { Side::Left } else { Side::Right },
                        position: before.left_foot.position + Vec3::new(x, y, 0.0),
                        yaw,
                        duration,
                        swing_height: None,
                    })
                    .collect(),
                ..base.clone()
            };
            if let (true, Some(begun)) = (plausible, last_begun(&before)) {
                if let Some(from) = base.footsteps.get(begun) {
                    plan = random_steps(&mut rng, &base, from, steps.len());
                }
            }
            if let Some(v) = tweak {
                plan.double_support_ratio = v;
            }
            if let Some((i, field, v)) = corrupt {
                let n = plan.footsteps.len();
                if let Some(f) = plan.footsteps.get_mut(i % n.max(1)) {
                    match field {
                        0 => f.position.x += v,
                        1 => f.yaw = v,
                        _ => f.duration = v,
                    }
                }
            }
            match lp.controller.submit_plan(&plan, 2, now) {
                Err(_) => {
                    for _ in 0..20 {
                        let e = lp.estimate();
                        let a = *twin.controller.tick(lp.now(), Some(&e));
                        let (_, b) = lp.tick();
                        prop_assert_eq!(format!("{a:?}"), format!("{b:?}"));
                    }
                }
                Ok(()) => {
                    let after = lp.controller.walk().sample(now);
                    assert_same_state(&before, &after, 1e-9, "at the switch");
                    for _ in 0..6000 {
                        if lp.controller.state() != ControllerState::Walking {
                            break;
                        }
                        let (_, sp) = lp.tick();
                        let d = &sp.desired;
                        prop_assert!(d.dcm.iter().chain(d.com_position.iter()).chain(d.vrp.iter()).all(|v| v.is_finite()));
                        prop_assert!(sp.command.vrp.iter().all(|v| v.is_finite()));
                    }
                }
            }
        }
    }
}
