//! Property tests over random valid plans in all three support modes, both starts and both
//! endings: the trajectory is finite, continuous (and C1 with a continuous VRP in double
//! support) and bounded, the DCM and CoM obey (2.7) and (2.9) (finite differences of the
//! samples, with a derived error bound), and it starts at a given start state.

mod planner_support;

use dcm_walking_core::plan::{EndingMode, Footstep, Plan, PlanLimits, StartMode, SupportMode};
use dcm_walking_core::planner::{SegmentKind, StartState, Trajectory};
use dcm_walking_core::types::{Side, Vec3};
use planner_support::{best_step, dcm_derivative_bounds, sample_rounding, EPS};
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
                        swing_height: None,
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
                    ..Plan::default()
                }
            },
        )
}

/// Bounding box of the VRP points (sole centres, and in heel-to-toe the heel and toe points,
/// Δz_vrp up) and the initial CoM, grown by `margin` [m].
fn in_box(plan: &Plan, p: &Vec3, margin: f64) -> bool {
    let lift = Vec3::new(0.0, 0.0, plan.vrp_height);
    let mut lo = plan.initial_com;
    let mut hi = plan.initial_com;
    for f in &plan.footsteps {
        let centre = f.position + lift;
        let forward = Vec3::new(f.yaw.cos(), f.yaw.sin(), 0.0);
        let mut points = vec![centre];
        if plan.support == SupportMode::HeelToToe {
            points.push(centre - forward * plan.heel_offset);
            points.push(centre + forward * plan.toe_offset);
        }
        for q in points {
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
    }
    (0..3).all(|i| p[i] >= lo[i] - margin && p[i] <= hi[i] + margin)
}

/// How far [m] the DCM and the VRP may leave the box of [`in_box`], derived from the shape of
/// the trajectory, not from its samples.
///
/// Exponential and constant segments, and the corner points of the recursion (2.11) and the
/// window ends (2.14), are convex combinations of the VRPs, E and the start state (the DCM
/// moves on a straight line from r towards ξ_eos), so they stay in the box, with their VRP.
/// A cubic Hermite segment (2.15) on [0, T], s = τ/T, is
/// ξ = p₀ + H₀₁(s)(p₁ − p₀) + T H₁₀(s) v₀ + T H₁₁(s) v₁ with H₀₁ = 3s² − 2s³ ∈ [0, 1],
/// H₁₀ = s³ − 2s² + s, H₁₁ = s³ − s², and p₀, p₁ are such corner points; its VRP (2.13) is
/// r = ξ − ξ̇/ω = p₀ + α(p₁ − p₀) + β v₀ + γ v₁ with α = H₀₁ − H₀₁'/(ωT),
/// β = T H₁₀ − H₁₀'/ω, γ = T H₁₁ − H₁₁'/ω (primes d/ds). So the DCM leaves the box by at most
/// max_s T(|H₁₀||v₀| + |H₁₁||v₁|), the VRP by
/// max_s (max(−α, α − 1, 0)|p₁ − p₀| + |β||v₀| + |γ||v₁|). Both maxima are taken on a grid of N = 1000 intervals plus the Lipschitz
/// slack of the functions over half an interval (|H'| ≤ 1.5 or 1, |H''| ≤ 6 or 4 on [0, 1]).
/// The CoM is a weighted mean of its start and the DCM's past ((2.9) is a stable first-order
/// filter), so it stays within the DCM's margin. A 1 µm allowance covers rounding.
fn box_margins(traj: &Trajectory) -> (f64, f64) {
    const N: u32 = 1000;
    let w = traj.omega();
    let (mut dcm, mut vrp): (f64, f64) = (0.0, 0.0);
    for seg in traj
        .segments()
        .iter()
        .filter(|s| s.kind == SegmentKind::Cubic)
    {
        let t = seg.length();
        let dp = (seg.dcm_end - seg.dcm_start).norm();
        let (v0, v1) = (seg.dcm_velocity_start.norm(), seg.dcm_velocity_end.norm());
        let (mut d_max, mut r_max): (f64, f64) = (0.0, 0.0);
        for k in 0..=N {
            let s = f64::from(k) / f64::from(N);
            let (h01, h10, h11) = (
                3.0 * s * s - 2.0 * s * s * s,
                s * (1.0 - s) * (1.0 - s),
                s * s * (s - 1.0),
            );
            let (d01, d10, d11) = (
                6.0 * s * (1.0 - s),
                3.0 * s * s - 4.0 * s + 1.0,
                3.0 * s * s - 2.0 * s,
            );
            let alpha = h01 - d01 / (w * t);
            let beta = t * h10 - d10 / w;
            let gamma = t * h11 - d11 / w;
            d_max = d_max.max(t * (h10.abs() * v0 + h11.abs() * v1));
            r_max = r_max
                .max((-alpha).max(alpha - 1.0).max(0.0) * dp + beta.abs() * v0 + gamma.abs() * v1);
        }
        let half = 0.5 / f64::from(N);
        let d_slack = half * t * (v0 + v1);
        let r_slack = half * ((1.5 + 6.0 / (w * t)) * dp + (t + 4.0 / w) * (v0 + v1));
        dcm = dcm.max(d_max + d_slack);
        vrp = vrp.max(r_max + r_slack);
    }
    (dcm + 1e-6, vrp + 1e-6)
}

/// The defining ODEs checked on the sampled trajectory against an independent reference, the
/// finite difference of the samples, instead of the formulas the sampler uses:
/// * the DCM (2.7): (ξ(t + h) − ξ(t − h)) / 2h = ω (ξ(t) − r_vrp(t)), r_vrp the sampled VRP;
/// * the CoM (2.9): (x(t + h) − x(t − h)) / 2h = ω (ξ(t) − x(t)).
///
/// Derived bound. For f ∈ C³ on [t − h, t + h], Taylor's theorem gives
/// |(f(t + h) − f(t − h)) / 2h − f'(t)| ≤ (h²/6) max|f'''|, and samples carrying a rounding
/// error ≤ δ each add ≤ δ/h. The third derivatives: for the DCM M₃ of
/// [`dcm_derivative_bounds`]; for the CoM, differentiating ẋ = ω(ξ − x) twice,
/// x''' = ω ξ'' − ω² ξ' + ω³ (ξ − x), so |x'''| ≤ ω M₂ + ω² M₁ + ω³ max|ξ − x|, with
/// max|ξ − x| over the stencil ≤ (|ξ(t) − x(t)| + M₁h) e^{ωh} (Grönwall on
/// |d(ξ − x)/dt| ≤ M₁ + ω|ξ − x|). Rounding δ per sample of [`sample_rounding`], and 2ωδ for
/// the right-hand sides. The stencil stays inside one segment, where the trajectory is smooth
/// (its ends are only C⁰ or C¹).
fn check_odes_by_finite_differences(traj: &Trajectory) -> Result<(), TestCaseError> {
    let w = traj.omega();
    let segments = traj.segments();
    let last = segments.len().saturating_sub(1);
    for (i, seg) in segments.iter().enumerate() {
        // The final constant segment holds beyond its end: probe it there too.
        let length = if i == last {
            seg.length().max(1.0)
        } else {
            seg.length()
        };
        let [m1, m2, m3] = dcm_derivative_bounds(seg, w);
        for fraction in [0.2, 0.5, 0.8] {
            let t = seg.t0 + fraction * length;
            let s = traj.sample(t);
            let delta = sample_rounding(&s, t, m1);
            let room = 0.1 * length;

            let h = best_step(m3, delta, room);
            let (tp, tm) = (t + h, t - h);
            let fd = (traj.sample(tp).dcm - traj.sample(tm).dcm) / (tp - tm);
            let rhs = (s.dcm - s.vrp) * w;
            let bound = h * h / 6.0 * m3 + delta / h + 2.0 * w * delta;
            let miss = (fd - rhs).norm();
            prop_assert!(
                miss <= bound,
                "(2.7) at t = {t} ({:?}): FD of the DCM misses ω(ξ − r_vrp) by {miss:e} > {bound:e}",
                seg.kind
            );

            let gap = ((s.dcm - s.com_position).norm() + m1 * room) * (w * room).exp();
            let m3x = w * m2 + w * w * m1 + w * w * w * gap;
            let h = best_step(m3x, delta, room);
            let (tp, tm) = (t + h, t - h);
            let fd = (traj.sample(tp).com_position - traj.sample(tm).com_position) / (tp - tm);
            let rhs = (s.dcm - s.com_position) * w;
            let bound = h * h / 6.0 * m3x + delta / h + 2.0 * w * delta;
            let miss = (fd - rhs).norm();
            prop_assert!(
                miss <= bound,
                "(2.9) at t = {t} ({:?}): FD of the CoM misses ω(ξ − x) by {miss:e} > {bound:e}",
                seg.kind
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn random_plans_give_finite_continuous_bounded_trajectories(plan in plan_strategy()) {
        prop_assert!(plan.validate(&PlanLimits::default()).is_ok(), "{:?}", plan.validate(&PlanLimits::default()));
        let traj = Trajectory::new(&plan).expect("valid plan builds");
        let (dcm_margin, vrp_margin) = box_margins(&traj);
        let n = 600;
        for k in 0..=n {
            let t = -0.5 + (traj.duration() + 1.5) * f64::from(k) / f64::from(n);
            let s = traj.sample(t);
            for v in [s.com_position, s.com_velocity, s.dcm, s.dcm_velocity, s.vrp] {
                prop_assert!(v.iter().all(|c| c.is_finite()), "t = {}", t);
            }
            prop_assert!(in_box(&plan, &s.dcm, dcm_margin), "DCM {} at t = {}", s.dcm, t);
            prop_assert!(in_box(&plan, &s.com_position, dcm_margin), "CoM at t = {}", t);
            prop_assert!(in_box(&plan, &s.vrp, vrp_margin), "VRP {} at t = {}", s.vrp, t);
            prop_assert!(s.footstep_index < plan.footsteps.len());
            if let Some(tr) = s.phase.transfer {
                prop_assert!((0.0..=1.0).contains(&tr.progress));
                prop_assert!(s.phase.is_double_support());
            }
        }
        // (2.7) and (2.9) against finite differences of the sampled DCM and CoM.
        check_odes_by_finite_differences(&traj)?;
        // Continuity at every segment boundary, h either side of it. Derived bounds: a function
        // continuous at t₁ with |f'| ≤ M_a before and ≤ M_b after moves by at most
        // h (M_a + M_b) from t₁ − h to t₁ + h (bounds of `dcm_derivative_bounds`: M₁ for the
        // DCM, M₂ for its velocity, M₁ + M₂/ω for the VRP ξ − ξ̇/ω); the CoM's rate is
        // ω|ξ − x| ≤ ω (max of |ξ − x| at the two samples + 2h max M₁) e^{2ωh} (Grönwall, as
        // in `check_odes_by_finite_differences`); plus the rounding 2δ of the two samples.
        let w = traj.omega();
        let h = 1e-7;
        for pair in traj.segments().windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            prop_assert!(a.t1 > a.t0);
            prop_assert!((a.t1 - b.t0).abs() < 1e-12);
            prop_assert!((a.dcm_end - b.dcm_start).norm() < 1e-12);
            let (l, r) = (traj.sample(a.t1 - h), traj.sample(a.t1 + h));
            let [a1, a2, _] = dcm_derivative_bounds(a, w);
            let [b1, b2, _] = dcm_derivative_bounds(b, w);
            let delta = sample_rounding(&l, a.t1, a1.max(b1)).max(sample_rounding(&r, a.t1, a1.max(b1)));
            let jump = (l.dcm - r.dcm).norm();
            let bound = h * (a1 + b1) + 2.0 * delta;
            prop_assert!(jump <= bound, "DCM C0 at {}: {jump:e} > {bound:e}", a.t1);
            let gap = (l.dcm - l.com_position).norm().max((r.dcm - r.com_position).norm());
            let com_rate = w * (gap + 2.0 * h * a1.max(b1)) * (2.0 * w * h).exp();
            let jump = (l.com_position - r.com_position).norm();
            let bound = 2.0 * h * com_rate + 2.0 * delta;
            prop_assert!(jump <= bound, "CoM C0 at {}: {jump:e} > {bound:e}", a.t1);
            let smooth_corner = match plan.support {
                SupportMode::Single => false,
                SupportMode::Double => true,
                // Heel-to-toe: smooth at the DS windows' ends only.
                SupportMode::HeelToToe => a.kind == SegmentKind::Cubic || b.kind == SegmentKind::Cubic,
            };
            if smooth_corner {
                // The velocities are evaluated directly (c₁ + 2c₂τ + 3c₃τ², ω e^{…}(ξ(T) − r)), with
                // a rounding ≤ ωδ per sample; the VRP ξ − ξ̇/ω then ≤ 2δ per sample.
                let jump = (l.dcm_velocity - r.dcm_velocity).norm();
                let bound = h * (a2 + b2) + 2.0 * w * delta;
                prop_assert!(jump <= bound, "C1 at {}: {jump:e} > {bound:e}", a.t1);
                let jump = (l.vrp - r.vrp).norm();
                let bound = h * (a1 + b1 + (a2 + b2) / w) + 4.0 * delta;
                prop_assert!(jump <= bound, "VRP at {}: {jump:e} > {bound:e}", a.t1);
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
        // The CoM at τ = 0 of the transfer is x_p(0) + (x₀ − x_p(0)) (P4), with x_p(0) summed
        // twice in different orders: rounding ≤ 8ε (|x₀| + |c₀| + |c₁|b + 2|c₂|b² + 6|c₃|b³)
        // (a handful of roundings, each ≤ ε of the largest term); the velocity ω(ξ − x) adds ω
        // times that and ε of itself.
        let [c0, c1, c2, c3] = traj.segments()[0].cubic.map(|c| c.norm());
        let b = 1.0 / w;
        let terms = c0 + c1 * b + 2.0 * c2 * b * b + 6.0 * c3 * b * b * b;
        let x_round = 8.0 * EPS * (state.com_position.norm() + terms);
        let miss = (s0.com_position - state.com_position).norm();
        prop_assert!(miss <= x_round, "CoM at t = 0 misses by {miss:e} > {x_round:e}");
        let miss = (s0.com_velocity - state.com_velocity).norm();
        let v_round = 2.0 * w * x_round + 4.0 * EPS * state.com_velocity.norm();
        prop_assert!(miss <= v_round, "CoM velocity at t = 0 misses by {miss:e} > {v_round:e}");
        // It joins the plan: after the transfer it equals the plain trajectory's DCM.
        let plain = Trajectory::new(&plan).expect("plain");
        let t = plan.footsteps[0].duration + 1e-9;
        prop_assert!((traj.sample(t).dcm - plain.sample(t).dcm).norm() < 1e-9);
        prop_assert!((traj.sample(traj.duration() + 2.0).dcm - traj.end_point()).norm() < 1e-12);
    }
}
