//! Swing feet (docs/theory.md §2.6), against independent references: the boundary values the
//! swing is defined by (apex height, lift-off and touchdown states), finite differences of the
//! sampled position, one-sided limits at every phase boundary of the example plans and of
//! random plans, the stairs plan's edges, the stance feet, a mid-swing re-target, a crossing
//! plan, and the closed-form peaks (S2) against a dense sampling.

// The shared closed loop reads the example plans from config/plans/ (test support only).
#![allow(clippy::disallowed_methods)]

use dcm_walking_core::contact::FootGeometry;
use dcm_walking_core::plan::{Footstep, Plan, PlanError, StartMode, SupportMode};
use dcm_walking_core::planner::Trajectory;
use dcm_walking_core::swing::{
    rest_to_rest_peak_acceleration, rest_to_rest_peak_speed, FootMotion, Quintic, Swing,
    SwingParams, SwingPlan,
};
use dcm_walking_core::types::{heading_difference, Feet, FootPose, Side, Vec3};
use proptest::prelude::*;

const FOOT: FootGeometry = FootGeometry {
    length: 0.22,
    width: 0.12,
};

fn example(name: &str) -> Plan {
    let text = match name {
        "walk" => include_str!("../../config/plans/walk.yaml"),
        "double" => include_str!("../../config/plans/double.yaml"),
        "heel_to_toe" => include_str!("../../config/plans/heel_to_toe.yaml"),
        "single_seed" => include_str!("../../config/plans/single_seed.yaml"),
        "stairs" => include_str!("../../config/plans/stairs.yaml"),
        _ => unreachable!(),
    };
    Plan::from_yaml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

const EXAMPLES: [&str; 5] = ["walk", "double", "heel_to_toe", "single_seed", "stairs"];

fn swings_of(plan: &Plan, params: &SwingParams) -> (Trajectory, SwingPlan) {
    let trajectory = Trajectory::new(plan).expect("trajectory");
    let mut swings = SwingPlan::default();
    swings
        .rebuild(&trajectory, params, &FOOT)
        .expect("swing plan");
    (trajectory, swings)
}

/// The motion of both feet at `t`: the swing plan with the trajectory's stance poses.
fn feet_at(trajectory: &Trajectory, swings: &SwingPlan, t: f64) -> Feet<FootMotion> {
    swings.sample(t, &trajectory.sample(t).feet())
}

/// |a − b| of two motions, separately for position, velocity, acceleration (the yaw by its
/// heading: a swing turns along the shortest way, so its yaw may end 2π from the foothold's).
fn gaps(a: &FootMotion, b: &FootMotion) -> [f64; 3] {
    [
        (a.position - b.position)
            .norm()
            .max(heading_difference(a.yaw, b.yaw).abs()),
        (a.velocity - b.velocity)
            .norm()
            .max((a.yaw_rate - b.yaw_rate).abs()),
        (a.acceleration - b.acceleration)
            .norm()
            .max((a.yaw_acceleration - b.yaw_acceleration).abs()),
    ]
}

/// Checks C2 at every lift-off, apex and touchdown of `swings`: the one-sided values (the
/// stance motion before lift-off and after touchdown, each piece of the profile at its ends)
/// agree to `tol`.
fn assert_c2(trajectory: &Trajectory, swings: &SwingPlan, tol: f64, what: &str) {
    for side in Side::BOTH {
        for s in swings.swings(side) {
            let before = FootMotion::stance(&trajectory.sample(s.lift_off - 1e-12).feet()[side]);
            let start = s.eval(s.lift_off);
            let end = s.eval(s.touchdown);
            let after = FootMotion::stance(&trajectory.sample(s.touchdown).feet()[side]);
            for (label, [p, v, a]) in [
                ("lift-off", gaps(&before, &start)),
                ("touchdown", gaps(&end, &after)),
            ] {
                assert!(
                    p < tol && v < tol && a < tol,
                    "{what}: {side:?} swing onto {} at {label}: jumps {p:e} m, {v:e} m/s, {a:e} m/s²",
                    s.footstep
                );
            }
            let apex = s.vertical.apex_time;
            let [below, above] = s.vertical.pieces.map(|q| q.eval(apex));
            for (x, y) in [(below.p, above.p), (below.v, above.v), (below.a, above.a)] {
                assert!(
                    (x - y).abs() < tol,
                    "{what}: apex of the swing onto {}: {x} vs {y}",
                    s.footstep
                );
            }
        }
    }
}

#[test]
fn apex_height_and_the_lift_off_and_touchdown_states_are_exact() {
    for touchdown_velocity in [0.0, -0.1, -0.3] {
        let params = SwingParams {
            touchdown_velocity,
            ..SwingParams::default()
        };
        for name in EXAMPLES {
            let plan = example(name);
            let (_, swings) = swings_of(&plan, &params);
            let mut count = 0;
            for side in Side::BOTH {
                for s in swings.swings(side) {
                    count += 1;
                    let height = plan.footsteps[s.footstep]
                        .swing_height
                        .unwrap_or(params.height);
                    // The apex: at mid-swing, `height` above the higher foothold, at rest
                    // vertically; nowhere higher.
                    let mid = 0.5 * (s.lift_off + s.touchdown);
                    let top = s.eval(mid);
                    let want = s.from.position.z.max(s.to.position.z) + height;
                    assert!(
                        (top.position.z - want).abs() < 1e-9,
                        "{name}: apex {}",
                        top.position.z
                    );
                    assert!(
                        top.velocity.z.abs() < 1e-9,
                        "{name}: apex velocity {}",
                        top.velocity.z
                    );
                    let n = 2000usize;
                    for k in 0..=n {
                        let t = s.lift_off + (s.touchdown - s.lift_off) * k as f64 / n as f64;
                        assert!(
                            s.eval(t).position.z <= want + 1e-12,
                            "{name}: above the apex at {t}"
                        );
                    }
                    // Lift-off: on the foothold at rest; touchdown: on the next, at rest except
                    // the vertical touchdown velocity.
                    let (a, b) = (s.eval(s.lift_off), s.eval(s.touchdown));
                    assert!((a.position - s.from.position).norm() < 1e-9);
                    assert!(a.velocity.norm() < 1e-9 && a.acceleration.norm() < 1e-9);
                    assert!(
                        (b.position - s.to.position).norm() < 1e-9,
                        "{name}: {:?}",
                        b.position
                    );
                    let v_td = Vec3::new(0.0, 0.0, touchdown_velocity);
                    assert!(
                        (b.velocity - v_td).norm() < 1e-9,
                        "{name}: {:?}",
                        b.velocity
                    );
                    assert!(b.acceleration.norm() < 1e-9, "{name}: {:?}", b.acceleration);
                    assert!(heading_difference(b.yaw, s.to.yaw).abs() < 1e-9);
                    assert!(b.yaw_rate.abs() < 1e-9 && b.yaw_acceleration.abs() < 1e-9);
                }
            }
            // One swing per foothold after the stance (two for a seed start's first support).
            let first = plan.first_support();
            assert_eq!(count, plan.footsteps.len() - 1 - first, "{name}");
        }
    }
}

/// Largest |q'''| and |q''''| of a quintic over [start, start + length]: bounds by the
/// coefficients, Σ k!/(k−3)! |c_k| L^{k−3} and Σ k!/(k−4)! |c_k| L^{k−4}.
fn derivative_bounds(q: &Quintic, length: f64) -> (f64, f64) {
    let c = q.c.map(f64::abs);
    (
        6.0 * c[3] + 24.0 * c[4] * length + 60.0 * c[5] * length * length,
        24.0 * c[4] + 120.0 * c[5] * length,
    )
}

#[test]
fn velocity_and_acceleration_are_the_derivatives_of_the_position() {
    // Central differences with step h: |(p(t+h) − p(t−h))/2h − p'| ≤ h² max|p'''|/6 and
    // |(p(t+h) − 2p(t) + p(t−h))/h² − p''| ≤ h² max|p''''|/12, plus the rounding of the
    // differences, ≤ 2ε·max|p|/(2h) and 4ε·max|p|/h² (with |p| ≤ 2 m, rad here).
    let h = 1e-4;
    let eps = f64::EPSILON;
    for name in EXAMPLES {
        let (_, swings) = swings_of(&example(name), &SwingParams::default());
        for side in Side::BOTH {
            for s in swings.swings(side) {
                let mut third: f64 = 0.0;
                let mut fourth: f64 = 0.0;
                let length = s.touchdown - s.lift_off;
                for q in s.horizontal.iter().chain(s.vertical.pieces.iter()) {
                    let (j, k) = derivative_bounds(q, length);
                    third = third.max(j);
                    fourth = fourth.max(k);
                }
                let v_bound = h * h * third / 6.0 + 2.0 * eps * 2.0 / (2.0 * h) + 1e-12;
                let a_bound = h * h * fourth / 12.0 + 4.0 * eps * 2.0 / (h * h) + 1e-9;
                let apex = s.vertical.apex_time;
                let n = 200usize;
                for k in 1..n {
                    let t = s.lift_off + length * k as f64 / n as f64;
                    if (t - apex).abs() <= h {
                        continue; // the difference would straddle two pieces
                    }
                    let (m, l, r) = (s.eval(t), s.eval(t - h), s.eval(t + h));
                    let pos = |f: &FootMotion| [f.position.x, f.position.y, f.position.z, f.yaw];
                    let vel = [m.velocity.x, m.velocity.y, m.velocity.z, m.yaw_rate];
                    let acc = [
                        m.acceleration.x,
                        m.acceleration.y,
                        m.acceleration.z,
                        m.yaw_acceleration,
                    ];
                    let (pl, pm, pr) = (pos(&l), pos(&m), pos(&r));
                    for i in 0..4 {
                        let v = (pr[i] - pl[i]) / (2.0 * h);
                        let a = (pr[i] - 2.0 * pm[i] + pl[i]) / (h * h);
                        assert!(
                            (v - vel[i]).abs() <= v_bound,
                            "{name} t {t} axis {i}: v {v} vs {}",
                            vel[i]
                        );
                        assert!(
                            (a - acc[i]).abs() <= a_bound,
                            "{name} t {t} axis {i}: a {a} vs {}",
                            acc[i]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn every_phase_boundary_of_the_example_plans_is_c2() {
    for name in EXAMPLES {
        let (trajectory, swings) = swings_of(&example(name), &SwingParams::default());
        assert_c2(&trajectory, &swings, 1e-9, name);
    }
}

#[test]
fn no_stance_foot_moves() {
    for name in EXAMPLES {
        let plan = example(name);
        let (trajectory, swings) = swings_of(&plan, &SwingParams::default());
        // Before a seed start the trajectory reports its first support (a foot in the air
        // that has not lifted off yet); the node refuses seed starts.
        let start = if plan.start == StartMode::Rest {
            -0.1
        } else {
            0.0
        };
        let n = ((trajectory.duration() - start) / 1e-3) as usize;
        for k in 0..=n {
            let t = start + k as f64 * 1e-3;
            let sample = trajectory.sample(t);
            let feet = swings.sample(t, &sample.feet());
            for side in Side::BOTH {
                let loaded = sample.phase.contact(side).is_loaded();
                let m = &feet[side];
                assert_eq!(m.swinging, !loaded, "{name} t {t} {side:?}");
                if loaded {
                    let pose = sample.feet()[side];
                    assert_eq!(m.position, pose.position, "{name} t {t}");
                    assert_eq!(m.yaw, pose.yaw);
                    assert_eq!(m.velocity, Vec3::zeros());
                    assert_eq!(m.acceleration, Vec3::zeros());
                    assert_eq!(
                        (m.yaw_rate, m.yaw_acceleration, m.swing_phase),
                        (0.0, 0.0, 0.0)
                    );
                } else {
                    assert!((0.0..=1.0).contains(&m.swing_phase));
                }
            }
        }
    }
}

#[test]
fn the_stairs_plan_clears_every_step_edge_by_the_swing_height() {
    // The stairs' edges lie halfway between a swing's two footholds (config/plans/stairs.yaml).
    let plan = example("stairs");
    let params = SwingParams::default();
    let (_, swings) = swings_of(&plan, &params);
    let mut edges = 0;
    for side in Side::BOTH {
        for s in swings.swings(side) {
            let rise = s.to.position.z - s.from.position.z;
            if rise <= 0.0 {
                continue;
            }
            edges += 1;
            let x_edge = 0.5 * (s.from.position.x + s.to.position.x);
            // Where the sole centre crosses the edge: x is monotone, bisect.
            let (mut lo, mut hi) = (s.lift_off, s.touchdown);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if s.eval(mid).position.x < x_edge {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let z = s.eval(0.5 * (lo + hi)).position.z;
            let height = plan.footsteps[s.footstep]
                .swing_height
                .unwrap_or(params.height);
            let clearance = z - s.to.position.z;
            assert!(
                clearance >= height - 1e-9,
                "onto {}: {clearance} m over the edge",
                s.footstep
            );
        }
    }
    assert_eq!(edges, 6);
}

#[test]
fn a_mid_swing_retarget_is_c2_and_lands_on_the_new_target() {
    let (trajectory, mut swings) = swings_of(&example("walk"), &SwingParams::default());
    let original = swings.swings(Side::Left)[1];
    let length = original.touchdown - original.lift_off;
    // Before the apex, after it, and close to touchdown; later and earlier touchdowns.
    for (fraction, delay) in [(0.3, 0.1), (0.6, -0.05), (0.9, 0.0), (0.45, -0.1)] {
        let t = original.lift_off + fraction * length;
        let mut s = original;
        let before = s.eval(t);
        let to = FootPose {
            position: original.to.position + Vec3::new(0.07, -0.03, 0.02),
            yaw: original.to.yaw + 0.2,
        };
        let touchdown = original.touchdown + delay;
        s.retarget(t, to, touchdown).expect("retarget");
        let after = s.eval(t);
        let [p, v, a] = gaps(&before, &after);
        assert!(
            p < 1e-9 && v < 1e-9 && a < 1e-9,
            "at {fraction}: {p:e} {v:e} {a:e}"
        );
        let end = s.eval(touchdown);
        assert!((end.position - to.position).norm() < 1e-9);
        assert!(end.velocity.norm() < 1e-9 && end.acceleration.norm() < 1e-9);
        assert!(heading_difference(end.yaw, to.yaw).abs() < 1e-9);
    }
    // Through the plan: the re-targeted swing is what the feet follow.
    let t = original.lift_off + 0.4 * length;
    let target = FootPose {
        position: original.to.position + Vec3::new(0.05, 0.0, 0.0),
        yaw: original.to.yaw,
    };
    swings
        .swing_at_mut(Side::Left, t)
        .expect("in swing")
        .retarget(t, target, original.touchdown)
        .expect("retarget");
    let later = swings.sample(original.touchdown - 1e-9, &trajectory.sample(t).feet());
    assert!((later.left.position - target.position).norm() < 1e-6);
    // Outside the swing, or touching down in the past: refused.
    let mut s = original;
    assert!(s
        .retarget(original.touchdown, target, original.touchdown + 1.0)
        .is_err());
    assert!(s.retarget(t, target, t).is_err());
    assert_eq!(s, original);
}

#[test]
fn a_crossing_plan_is_refused_naming_the_footstep() {
    let mut plan = example("double");
    // The left foot's second step lands right of the right foot's next foothold line.
    plan.footsteps[4].position.y = -0.05;
    plan.validate(&Default::default())
        .expect("the DCM plan itself is valid");
    let trajectory = Trajectory::new(&plan).expect("trajectory");
    let err = SwingPlan::default()
        .rebuild(&trajectory, &SwingParams::default(), &FOOT)
        .expect_err("crossing");
    let PlanError::FeetTooClose {
        footstep,
        gap,
        clearance,
    } = err
    else {
        panic!("{err}");
    };
    assert_eq!(footstep, 4);
    assert!(gap < 0.0 && clearance == 0.02, "{gap}");
    let text = err.to_string();
    assert!(
        text.starts_with("footstep 4:") && text.contains("cross"),
        "{text}"
    );
    // The clearance itself: the example has 0.08 m between the soles, so 0.081 is refused.
    let trajectory = Trajectory::new(&example("double")).expect("trajectory");
    let tight = SwingParams {
        lateral_clearance: 0.081,
        ..SwingParams::default()
    };
    assert!(SwingPlan::default()
        .rebuild(&trajectory, &tight, &FOOT)
        .is_err());
    let loose = SwingParams {
        lateral_clearance: 0.079,
        ..SwingParams::default()
    };
    SwingPlan::default()
        .rebuild(&trajectory, &loose, &FOOT)
        .expect("0.079 m fits");
}

#[test]
fn the_closed_form_peaks_match_the_sampled_swing() {
    // A 0.4 m, 0.5 s swing: 15/8 · 0.4/0.5 = 1.5 m/s, 10/√3 · 0.4/0.25 = 9.2376 m/s² (S2).
    let from = FootPose {
        position: Vec3::new(0.0, 0.1, 0.0),
        yaw: 0.0,
    };
    let to = FootPose {
        position: Vec3::new(0.4, 0.1, 0.0),
        yaw: 0.0,
    };
    let s = Swing::new(Side::Left, 2, 1.0, 1.5, from, to, 0.05, 0.0);
    let (speed, accel) = (
        rest_to_rest_peak_speed(0.4, 0.5),
        rest_to_rest_peak_acceleration(0.4, 0.5),
    );
    assert!((speed - 1.5).abs() < 1e-12);
    assert!((accel - 9.2376).abs() < 1e-4);
    let n = 500_000usize;
    let (mut v_max, mut a_max): (f64, f64) = (0.0, 0.0);
    for k in 0..=n {
        let m = s.eval(1.0 + 0.5 * k as f64 / n as f64);
        v_max = v_max.max(m.velocity.x.abs());
        a_max = a_max.max(m.acceleration.x.abs());
    }
    // Sampling every 1 µs misses a peak by at most ½ max|q'''| (0.5 µs)² (flat at the peak).
    assert!((v_max - speed).abs() < 1e-9, "{v_max}");
    assert!((a_max - accel).abs() < 1e-6, "{a_max}");
}

#[test]
fn replanning_keeps_the_swing_in_progress() {
    // A swing plan of another trajectory keeps the old swing where it overlaps.
    let (_, old) = swings_of(&example("walk"), &SwingParams::default());
    let (_, mut new) = swings_of(&example("double"), &SwingParams::default());
    let kept = old.swings(Side::Left)[1];
    let shift = 0.25;
    let t = kept.lift_off + shift + 0.1;
    new.keep_in_progress(&old, shift, t);
    let now = new.swing_at(Side::Left, t).expect("kept");
    assert_eq!(now.eval(t).position, kept.eval(t - shift).position);
    assert_eq!(now.touchdown, kept.touchdown + shift);
}

/// The lateral gap of docs/theory.md §2.6 evaluated on the sampled swing (400 instants), each
/// instant with its own relative yaw: the reference the closed form bounds from below.
fn sampled_gap(s: &Swing, stance: &FootPose, clearance: f64) -> f64 {
    let (x, y) = (0.5 * FOOT.length, 0.5 * FOOT.width);
    let outward = if s.side == Side::Left { 1.0 } else { -1.0 };
    (0..=400u32)
        .map(|k| {
            let m = s.eval(s.lift_off + (s.touchdown - s.lift_off) * f64::from(k) / 400.0);
            let (sin, cos) = (m.yaw - stance.yaw).sin_cos();
            let offset = m.position - stance.position;
            let centre = outward * offset.dot(&stance.leftward());
            let along = offset.dot(&stance.forward()).abs();
            if centre < 0.0 {
                centre
            } else if along >= x + x * cos.abs() + y * sin.abs() + clearance {
                f64::INFINITY
            } else {
                centre - x * sin.abs() - y * cos.abs() - y
            }
        })
        .fold(f64::INFINITY, f64::min)
}

fn random_plan() -> impl Strategy<Value = Plan> {
    (
        0usize..3,
        prop::collection::vec(
            (0.0..0.3f64, 0.18..0.3f64, -0.1..0.1f64, -0.25..0.25f64),
            2..10,
        ),
        (0.5..0.9f64, 0.0..0.12f64),
    )
        .prop_map(|(mode, draws, (duration, height))| {
            let support = [
                SupportMode::Single,
                SupportMode::Double,
                SupportMode::HeelToToe,
            ][mode];
            let mut footsteps = vec![
                Footstep {
                    side: Side::Left,
                    position: Vec3::new(0.0, 0.1, 0.0),
                    yaw: 0.0,
                    duration,
                    swing_height: None,
                },
                Footstep {
                    side: Side::Right,
                    position: Vec3::new(0.0, -0.1, 0.0),
                    yaw: 0.0,
                    duration,
                    swing_height: None,
                },
            ];
            let (mut x, mut z, mut yaw) = (0.0, 0.0, 0.0);
            for (k, (forward, width, rise, turn)) in draws.into_iter().enumerate() {
                let side = if k % 2 == 0 { Side::Left } else { Side::Right };
                let sign = if side == Side::Left { 1.0 } else { -1.0 };
                x += forward;
                z += rise;
                yaw += turn;
                let centre = Vec3::new(x, 0.0, z);
                let lateral = Vec3::new(-yaw.sin(), yaw.cos(), 0.0) * (0.5 * width * sign);
                footsteps.push(Footstep {
                    side,
                    position: centre + lateral,
                    yaw,
                    duration,
                    swing_height: (height > 0.01).then_some(height),
                });
            }
            Plan {
                support,
                footsteps,
                ..Plan::default()
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_plans_are_c2_or_refused_for_their_clearance(plan in random_plan()) {
        prop_assume!(plan.validate(&Default::default()).is_ok());
        let trajectory = Trajectory::new(&plan).expect("trajectory");
        let mut swings = SwingPlan::default();
        let params = SwingParams { touchdown_velocity: 0.0, ..SwingParams::default() };
        match swings.rebuild(&trajectory, &params, &FOOT) {
            Ok(()) => {
                assert_c2(&trajectory, &swings, 1e-9, "random");
                for side in Side::BOTH {
                    for s in swings.swings(side) {
                        let stance = trajectory.sample(s.lift_off).feet()[side.opposite()];
                        let clearance = params.lateral_clearance;
                        let gap = s.lateral_gap(&stance, &FOOT, clearance);
                        prop_assert!(gap >= clearance);
                        // The closed form is conservative: never above the gap of the sampled
                        // swing (the exact rectangles' rule at 400 instants).
                        let sampled = sampled_gap(s, &stance, clearance);
                        prop_assert!(gap <= sampled + 1e-12, "closed form {gap} > sampled {sampled}");
                    }
                }
                // Continuity through the whole walk, sampled: no step beyond what the
                // derivatives allow over 1 ms.
                let mut last = feet_at(&trajectory, &swings, -1e-3);
                let n = (trajectory.duration() / 1e-3) as usize;
                for k in 0..=n {
                    let now = feet_at(&trajectory, &swings, k as f64 * 1e-3);
                    for side in Side::BOTH {
                        let step = (now[side].position - last[side].position).norm();
                        prop_assert!(step < 1e-3 * 5.0, "{side:?} jumps {step} m at {k} ms");
                    }
                    last = now;
                }
            }
            Err(PlanError::FeetTooClose { gap, clearance, .. }) => {
                prop_assert!(gap < clearance);
            }
            Err(e) => panic!("{e}"),
        }
    }
}

mod controller_support;

#[test]
fn the_controller_publishes_the_walks_feet_every_tick() {
    // Closed loop through the example walk: each tick's feet are the walk's swing plan at the
    // tick (swinging exactly when the desired phase has the foot in the air), the stance
    // feet at rest on their footholds, and standing before and after.
    let mut lp = controller_support::Loop::ideal();
    lp.run(0.1);
    let plan = example("walk");
    lp.controller
        .submit_plan(&plan, 1, lp.now())
        .expect("accepted");
    let walk = lp.controller.walk().clone();
    let mut swinging_ticks = 0u32;
    let end = walk.end_time() + 0.1;
    while lp.now() < end {
        let now = lp.now();
        let (_, sp) = lp.tick();
        for side in Side::BOTH {
            let m = sp.feet[side];
            let in_air = !sp.desired.phase.contact(side).is_loaded();
            assert_eq!(m.swinging, in_air, "t {now} {side:?}");
            if in_air {
                swinging_ticks += 1;
                let want = walk.feet(now, &sp.desired.feet())[side];
                assert_eq!(m, want);
            } else {
                assert_eq!(m, FootMotion::stance(sp.desired.foot(side)));
            }
        }
    }
    // Eight swings (0.6 s of single support on the first support, 0.5 s on the others): each
    // swing's ticks, within one at each end.
    let swings: Vec<_> = Side::BOTH
        .iter()
        .flat_map(|&side| walk.swings().swings(side).to_vec())
        .collect();
    let expected: f64 = swings
        .iter()
        .map(|s| (s.touchdown - s.lift_off) / 1e-3)
        .sum();
    assert_eq!(swings.len(), 8);
    assert!(
        (f64::from(swinging_ticks) - expected).abs() <= 2.0 * 8.0,
        "{swinging_ticks} vs {expected}"
    );
}

#[test]
fn a_controller_refuses_a_crossing_plan_with_the_footstep() {
    let mut lp = controller_support::Loop::ideal();
    lp.run(0.1);
    let mut plan = example("double");
    plan.footsteps[4].position.y = -0.05;
    let err = lp
        .controller
        .submit_plan(&plan, 1, lp.now())
        .expect_err("crossing");
    assert!(err.to_string().contains("footstep 4:"), "{err}");
}
