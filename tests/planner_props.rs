//! Property tests over random valid plans in all three support modes, both starts and both
//! endings: the trajectory is finite, continuous (and C1 with a continuous VRP in double
//! support) and bounded, (2.13) and (2.9) hold, and it starts at a given start state.

use dcm_walking::core::plan::{EndingMode, Footstep, Plan, PlanLimits, StartMode, SupportMode};
use dcm_walking::core::planner::{StartState, Trajectory};
use dcm_walking::core::types::{Side, Vec3};
use proptest::prelude::*;

#[derive(Clone, Debug)]
struct StepDraw {
    forward: f64,
    width: f64,
    rise: f64,
    turn: f64,
    extra: f64,
}

fn step_draw() -> impl Strategy<Value = StepDraw> {
    (
        -0.1..0.3f64,
        0.15..0.25f64,
        -0.1..0.1f64,
        -0.3..0.3f64,
        0.0..0.8f64,
    )
        .prop_map(|(forward, width, rise, turn, extra)| StepDraw {
            forward,
            width,
            rise,
            turn,
            extra,
        })
}

fn plan_strategy() -> impl Strategy<Value = Plan> {
    (
        (0usize..3, any::<bool>(), any::<bool>(), any::<bool>()),
        (0.5..1.2f64, 0.05..0.3f64, 0.0..=1.0f64, 0.2..0.8f64),
        (0.0..0.1f64, 0.0..0.1f64),
        (-0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64),
        prop::collection::vec(step_draw(), 2..12),
    )
        .prop_map(
            |(
                (mode, rest, last_foot, left_first),
                (h, ds, alpha, alpha_ht),
                (heel, toe),
                com,
                draws,
            )| {
                let support = [
                    SupportMode::Single,
                    SupportMode::Double,
                    SupportMode::HeelToToe,
                ][mode];
                let min_duration = ds / alpha_ht.min(1.0 - alpha_ht) + 0.02;
                let mut side = if left_first { Side::Left } else { Side::Right };
                let (mut x, mut y, mut z, mut yaw) = (0.0, 0.0, 0.0, 0.0);
                let mut footsteps = Vec::new();
                for (k, d) in draws.iter().enumerate() {
                    if k > 0 {
                        yaw += d.turn;
                        x += d.forward * f64::cos(yaw);
                        y += d.forward * f64::sin(yaw);
                        z += d.rise;
                    }
                    let sign = if side == Side::Left { 0.5 } else { -0.5 };
                    footsteps.push(Footstep {
                        side,
                        position: Vec3::new(
                            x - sign * d.width * yaw.sin(),
                            y + sign * d.width * yaw.cos(),
                            z,
                        ),
                        yaw,
                        duration: min_duration + d.extra,
                    });
                    side = side.opposite();
                }
                let mid = (footsteps[0].position + footsteps[1].position) * 0.5;
                Plan {
                    support,
                    start: if rest {
                        StartMode::Rest
                    } else {
                        StartMode::Seed
                    },
                    ending: if last_foot {
                        EndingMode::LastFoot
                    } else {
                        EndingMode::BetweenFeet
                    },
                    vrp_height: h,
                    double_support_duration: ds,
                    double_support_ratio: alpha,
                    heel_to_toe_ratio: alpha_ht,
                    heel_offset: heel,
                    toe_offset: toe,
                    initial_com: mid + Vec3::new(com.0, com.1, h + com.2),
                    footsteps,
                }
            },
        )
}

/// Bounding box of the VRP points and the initial CoM, grown by `margin` [m].
fn in_box(plan: &Plan, p: &Vec3, margin: f64) -> bool {
    let lift = Vec3::new(0.0, 0.0, plan.vrp_height);
    let mut lo = plan.initial_com;
    let mut hi = plan.initial_com;
    for f in &plan.footsteps {
        lo = lo.inf(&(f.position + lift));
        hi = hi.sup(&(f.position + lift));
    }
    (0..3).all(|i| p[i] >= lo[i] - margin && p[i] <= hi[i] + margin)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn random_plans_give_finite_continuous_bounded_trajectories(plan in plan_strategy()) {
        prop_assert!(plan.validate(&PlanLimits::default()).is_ok(), "{:?}", plan.validate(&PlanLimits::default()));
        let traj = Trajectory::new(&plan).expect("valid plan builds");
        let w = traj.omega();
        let n = 600;
        for k in 0..=n {
            let t = -0.5 + (traj.duration() + 1.5) * f64::from(k) / f64::from(n);
            let s = traj.sample(t);
            for v in [s.com_position, s.com_velocity, s.dcm, s.dcm_velocity, s.vrp] {
                prop_assert!(v.iter().all(|c| c.is_finite()), "t = {}", t);
            }
            prop_assert!(in_box(&plan, &s.dcm, 0.3), "DCM {} at t = {}", s.dcm, t);
            prop_assert!(in_box(&plan, &s.com_position, 0.3), "CoM at t = {}", t);
            prop_assert!(in_box(&plan, &s.vrp, 0.5), "VRP at t = {}", t);
            prop_assert!((s.vrp - (s.dcm - s.dcm_velocity / w)).norm() < 1e-12); // (2.13)
            prop_assert!((s.com_velocity - (s.dcm - s.com_position) * w).norm() < 1e-12); // (2.9)
            prop_assert!(s.footstep_index < plan.footsteps.len());
            if let Some(tr) = s.phase.transfer {
                prop_assert!((0.0..=1.0).contains(&tr.progress));
                prop_assert!(s.phase.is_double_support());
            }
        }
        // Continuity at every segment boundary.
        let h = 1e-7;
        for pair in traj.segments().windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            prop_assert!(a.t1 > a.t0);
            prop_assert!((a.t1 - b.t0).abs() < 1e-12);
            prop_assert!((a.dcm_end - b.dcm_start).norm() < 1e-12);
            let (l, r) = (traj.sample(a.t1 - h), traj.sample(a.t1 + h));
            prop_assert!((l.dcm - r.dcm).norm() < 1e-5);
            prop_assert!((l.com_position - r.com_position).norm() < 1e-6);
            let smooth_corner = match plan.support {
                SupportMode::Single => false,
                SupportMode::Double => true,
                // Heel-to-toe: smooth at the DS windows' ends only.
                SupportMode::HeelToToe => a.kind == dcm_walking::core::planner::SegmentKind::Cubic
                    || b.kind == dcm_walking::core::planner::SegmentKind::Cubic,
            };
            if smooth_corner {
                prop_assert!((l.dcm_velocity - r.dcm_velocity).norm() < 1e-4, "C1 at {}", a.t1);
                prop_assert!((l.vrp - r.vrp).norm() < 1e-4, "VRP at {}", a.t1);
            }
        }
        let end = traj.sample(traj.duration() + 1.0);
        prop_assert!((end.dcm - traj.end_point()).norm() < 1e-12);
    }

    #[test]
    fn rest_plans_start_at_any_consistent_start_state(
        plan in plan_strategy(),
        dcm_offset in prop::array::uniform3(-0.1..0.1f64),
        com_offset in prop::array::uniform3(-0.05..0.05f64),
        dcm_velocity in prop::array::uniform3(-0.5..0.5f64),
    ) {
        let mut plan = plan;
        plan.start = StartMode::Rest;
        prop_assume!(plan.check_structure().is_ok());
        let w = plan.omega();
        let dcm = plan.initial_com + Vec3::from(dcm_offset);
        let com_position = plan.initial_com + Vec3::from(com_offset);
        let state = StartState {
            com_position,
            com_velocity: (dcm - com_position) * w,
            dcm,
            dcm_velocity: Vec3::from(dcm_velocity),
        };
        let mut traj = Trajectory::new(&plan).expect("build");
        traj.rebuild(&plan, Some(&state)).expect("rebuild from state");
        let s0 = traj.sample(0.0);
        prop_assert!((s0.dcm - state.dcm).norm() < 1e-15);
        prop_assert!((s0.dcm_velocity - state.dcm_velocity).norm() < 1e-15);
        prop_assert!((s0.com_position - state.com_position).norm() < 1e-15);
        prop_assert!((s0.com_velocity - state.com_velocity).norm() < 1e-14);
        // It joins the plan: after the transfer it equals the plain trajectory's DCM.
        let plain = Trajectory::new(&plan).expect("plain");
        let t = plan.footsteps[0].duration + 1e-9;
        prop_assert!((traj.sample(t).dcm - plain.sample(t).dcm).norm() < 1e-9);
        prop_assert!((traj.sample(traj.duration() + 2.0).dcm - traj.end_point()).norm() < 1e-12);
    }
}
