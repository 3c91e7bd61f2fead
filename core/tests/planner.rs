//! Tests of the plan parser and the DCM planner against hand-computed values, the seed's
//! equations (2.10)–(2.15), and consistency checks ((2.9) by RK4, (2.13) and (2.9) by finite
//! differences, continuity), with derived error bounds.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod planner_support;

use dcm_walking_core::plan::{
    EndingMode, Footstep, Plan, PlanError, PlanLimits, StartMode, SupportMode,
};
use dcm_walking_core::planner::{
    Segment, SegmentKind, SegmentPhase, StartState, Trajectory, VrpPoint,
};
use dcm_walking_core::types::{FootContact, Side, TrajectorySample, Vec3};
use planner_support::{dcm_derivative_bounds, sample_rounding, segment_at, EPS};

fn read(path: &str) -> String {
    let full = format!("{}/{}", env!("CARGO_MANIFEST_DIR"), path);
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{full}: {e}"))
}

fn example(name: &str) -> Plan {
    Plan::from_yaml_str(&read(&format!("../config/plans/{name}.yaml")))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

const EXAMPLES: [&str; 4] = ["single_seed", "double", "heel_to_toe", "walk"];

fn step(side: Side, x: f64, y: f64, z: f64, yaw: f64, duration: f64) -> Footstep {
    Footstep {
        side,
        position: Vec3::new(x, y, z),
        yaw,
        duration,
        swing_height: None,
    }
}

fn base_plan(support: SupportMode, start: StartMode, ending: EndingMode) -> Plan {
    Plan {
        support,
        start,
        ending,
        footsteps: vec![
            step(Side::Left, 0.0, 0.1, 0.0, 0.0, 0.7),
            step(Side::Right, 0.0, -0.1, 0.0, 0.0, 0.7),
            step(Side::Left, 0.2, 0.1, 0.0, 0.0, 0.7),
            step(Side::Right, 0.4, -0.1, 0.0, 0.0, 0.7),
            step(Side::Left, 0.4, 0.1, 0.0, 0.0, 0.8),
        ],
        ..Plan::default()
    }
}

fn all_mode_plans() -> Vec<Plan> {
    let mut plans = Vec::new();
    for support in [
        SupportMode::Single,
        SupportMode::Double,
        SupportMode::HeelToToe,
    ] {
        for start in [StartMode::Rest, StartMode::Seed] {
            for ending in [EndingMode::BetweenFeet, EndingMode::LastFoot] {
                plans.push(base_plan(support, start, ending));
            }
        }
    }
    plans.extend(EXAMPLES.iter().map(|n| example(n)));
    plans
}

// ---------------------------------------------------------------------------------------
// Hand-computed values and the seed's equations.

#[test]
fn two_step_seed_plan_matches_hand_computed_values() {
    // r_vrp,1 = (0, 0.1, 0.8), r_vrp,2 = (0.2, −0.1, 0.8), t_step,1 = 0.6 s, ω = √(9.81/0.8).
    // (2.11): ξ_ini,1 = r1 + e^{−0.6ω}(r2 − r1), e^{−0.6ω} = 0.12232532861674032.
    let mut plan = base_plan(SupportMode::Single, StartMode::Seed, EndingMode::LastFoot);
    plan.footsteps = vec![
        step(Side::Left, 0.0, 0.1, 0.0, 0.0, 0.6),
        step(Side::Right, 0.2, -0.1, 0.0, 0.0, 0.5),
    ];
    plan.validate(&PlanLimits::default()).expect("valid");
    let traj = Trajectory::new(&plan).expect("build");
    assert!((traj.omega() - 3.5017852589786256).abs() < 1e-15);
    assert!((traj.duration() - 1.1).abs() < 1e-15);
    let s0 = traj.sample(0.0);
    let xi_ini = Vec3::new(0.024465065723348067, 0.07553493427665194, 0.8);
    assert!((s0.dcm - xi_ini).norm() < 1e-15, "{}", s0.dcm);
    // (2.2): ẋ_0 = ω(ξ_ini,1 − x_0) with x_0 = (0, 0, 0.8).
    let v0 = Vec3::new(0.08567140650996351, 0.26450711938789906, 0.0);
    assert!((s0.com_velocity - v0).norm() < 1e-14);
    assert!((s0.com_position - plan.initial_com).norm() < 1e-15);
    // (2.12a) at t = 0.3: ξ = r1 + e^{ω(0.3 − 0.6)}(r2 − r1).
    let s = traj.sample(0.3);
    let expected = Vec3::new(0.06995007608766135, 0.030049923912338655, 0.8);
    assert!((s.dcm - expected).norm() < 1e-15, "{}", s.dcm);
    assert!((s.vrp - Vec3::new(0.0, 0.1, 0.8)).norm() < 1e-15);
    assert_eq!(s.phase.left, FootContact::Flat);
    assert_eq!(s.phase.right, FootContact::Swing);
    // (2.12b)
    let dv = (expected - Vec3::new(0.0, 0.1, 0.8)) * traj.omega();
    assert!((s.dcm_velocity - dv).norm() < 1e-14);
    // After the last corner the DCM stands on r2.
    let s = traj.sample(0.8);
    assert!((s.dcm - Vec3::new(0.2, -0.1, 0.8)).norm() < 1e-15);
    assert_eq!(s.dcm_velocity, Vec3::zeros());
    assert_eq!(s.footstep_index, 1);
    assert!(s.phase.transfer.is_none());
}

/// The seed's trajectory computed directly from (2.10)–(2.12), independently of the planner.
fn seed_dcm(plan: &Plan, t: f64) -> (Vec3, Vec3) {
    let w = plan.omega();
    let lift = Vec3::new(0.0, 0.0, plan.vrp_height);
    let r: Vec<Vec3> = plan.footsteps.iter().map(|f| f.position + lift).collect();
    let n = r.len();
    let mut eos = vec![Vec3::zeros(); n];
    eos[n - 2] = r[n - 1];
    for i in (0..n - 2).rev() {
        // (2.11): ξ_eos,i = ξ_ini,i+1 = r_i+1 + e^{−ω t_i+1}(ξ_eos,i+1 − r_i+1)
        eos[i] = r[i + 1] + (eos[i + 1] - r[i + 1]) * (-w * plan.footsteps[i + 1].duration).exp();
    }
    let mut t0 = 0.0;
    for i in 0..n - 1 {
        let ts = plan.footsteps[i].duration;
        if t < t0 + ts {
            let e = (w * (t - t0 - ts)).exp();
            return (r[i] + (eos[i] - r[i]) * e, (eos[i] - r[i]) * (w * e)); // (2.12)
        }
        t0 += ts;
    }
    (r[n - 1], Vec3::zeros())
}

#[test]
fn single_seed_last_foot_reproduces_the_seed_equations() {
    let plan = example("single_seed");
    assert_eq!(
        (plan.support, plan.start, plan.ending),
        (SupportMode::Single, StartMode::Seed, EndingMode::LastFoot)
    );
    let traj = Trajectory::new(&plan).expect("build");
    let mut worst: f64 = 0.0;
    let n = (traj.duration() / 0.001) as usize;
    for k in 0..=n {
        let t = k as f64 * 0.001;
        let (dcm, dcm_velocity) = seed_dcm(&plan, t);
        let s = traj.sample(t);
        worst = worst
            .max((s.dcm - dcm).norm())
            .max((s.dcm_velocity - dcm_velocity).norm());
    }
    assert!(
        worst < 1e-12,
        "largest deviation from (2.10)–(2.12): {worst:e}"
    );
    println!("seed reproduction: {worst:e}");
    // Corner points of the skeleton are the seed's ξ_ini,i.
    for (i, phase) in traj.phases().iter().enumerate() {
        let (dcm, _) = seed_dcm(&plan, phase.t0 + 1e-12);
        assert!((phase.dcm_start - dcm).norm() < 1e-11, "corner {i}");
    }
}

#[test]
fn double_support_windows_follow_2_14_and_are_cubic() {
    let plan = base_plan(SupportMode::Double, StartMode::Seed, EndingMode::LastFoot);
    let traj = Trajectory::new(&plan).expect("build");
    let single = {
        let mut p = plan.clone();
        p.support = SupportMode::Single;
        Trajectory::new(&p).expect("single")
    };
    let w = traj.omega();
    let windows: Vec<_> = traj
        .segments()
        .iter()
        .filter(|s| matches!(s.phase, SegmentPhase::DoubleSupport { .. }))
        .collect();
    // A window around every corner from the second support on, including the final one.
    assert_eq!(windows.len(), plan.footsteps.len() - 1);
    for (phase, window) in traj.phases().iter().skip(1).zip(&windows) {
        assert_eq!(window.kind, SegmentKind::Cubic);
        assert!((window.t0 - (phase.t0 - 0.1)).abs() < 1e-12);
        assert!((window.t1 - (phase.t0 + 0.1)).abs() < 1e-12);
        // (2.14a, c) at the window start: the SS solution of the previous phase.
        let s = single.sample(window.t0);
        assert!((traj.sample(window.t0).dcm - s.dcm).norm() < 1e-12);
        assert!((window.dcm_velocity_start - s.dcm_velocity).norm() < 1e-11);
        let s = single.sample(window.t1);
        assert!((window.dcm_end - s.dcm).norm() < 1e-12);
        assert!((window.dcm_velocity_end - s.dcm_velocity).norm() < 1e-11);
        let corner = phase.dcm_start;
        let prev = window.vrp_start;
        let expected = prev + (corner - prev) * (-w * 0.1f64).exp();
        assert!((window.dcm_start - expected).norm() < 1e-14);
    }
    // Outside the windows the DCM is exactly the single-support solution.
    for k in 0..400 {
        let t = f64::from(k) * 0.01;
        let inside = windows.iter().any(|s| t >= s.t0 && t < s.t1);
        if !inside {
            let d = (traj.sample(t).dcm - single.sample(t).dcm).norm();
            assert!(d < 1e-12, "t = {t}: {d:e}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Consistency.

fn boundaries(traj: &Trajectory) -> Vec<f64> {
    traj.segments().iter().map(|s| s.t1).collect()
}

/// Whether the VRP may jump at the boundary `t` (single support corners, heel-to-toe toe
/// corners and the final heel → rest corner).
fn vrp_may_jump(traj: &Trajectory, t: f64) -> bool {
    match traj.support() {
        SupportMode::Single => true,
        SupportMode::Double => false,
        SupportMode::HeelToToe => traj
            .phases()
            .iter()
            .any(|p| !p.window_at_start && (p.t0 - t).abs() < 1e-9 && p.t0 > 1e-9),
    }
}

fn check_continuity(traj: &Trajectory, label: &str) {
    let h = 1e-7;
    let segs = traj.segments();
    for pair in segs.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert!((a.t1 - b.t0).abs() < 1e-12, "{label}: gap at {}", a.t1);
        assert!(a.t1 > a.t0, "{label}: empty segment at {}", a.t0);
        assert!(
            (a.dcm_end - b.dcm_start).norm() < 1e-12,
            "{label}: DCM jump at {}",
            a.t1
        );
        assert!((traj.sample(b.t0).com_position - b.com_start).norm() < 1e-15);
    }
    for t in boundaries(traj) {
        let (l, r) = (traj.sample(t - h), traj.sample(t + h));
        assert!((l.dcm - r.dcm).norm() < 1e-5, "{label}: DCM C0 at {t}");
        assert!(
            (l.com_position - r.com_position).norm() < 1e-6,
            "{label}: CoM C0 at {t}"
        );
        let vrp_jumps = vrp_may_jump(traj, t);
        if !vrp_jumps {
            assert!(
                (l.dcm_velocity - r.dcm_velocity).norm() < 1e-4,
                "{label}: DCM C1 at {t}: {} vs {}",
                l.dcm_velocity,
                r.dcm_velocity
            );
            assert!((l.vrp - r.vrp).norm() < 1e-4, "{label}: VRP C0 at {t}");
        }
    }
}

#[test]
fn dcm_is_continuous_and_c1_with_a_continuous_vrp_in_double_support() {
    for plan in all_mode_plans() {
        let traj = Trajectory::new(&plan).expect("build");
        check_continuity(
            &traj,
            &format!("{:?}/{:?}/{:?}", plan.support, plan.start, plan.ending),
        );
    }
}

#[test]
fn single_support_vrp_really_jumps_at_corners() {
    // The continuity check is not vacuous: in single support the VRP jumps by a step.
    let traj = Trajectory::new(&example("single_seed")).expect("build");
    let t = traj.phases()[1].t0;
    let jump = (traj.sample(t + 1e-7).vrp - traj.sample(t - 1e-7).vrp).norm();
    assert!(jump > 0.2, "{jump}");
}

/// (2.13) and (2.9) against central differences of the sampled DCM and CoM (the sampler's
/// VRP and CoM velocity are not used to build the reference). Derived bound, as in
/// `planner_props`: |(f(t + h) − f(t − h))/2h − f'(t)| ≤ (h²/6) M₃ + δ/h for a third-derivative
/// bound M₃ and a per-sample rounding δ (`sample_rounding`); for the DCM M₃ from the segment's
/// shape (`dcm_derivative_bounds`), so the VRP from the difference, ξ − b·FD, is within
/// b((h²/6) M₃ + δ/h) + 2δ of the sampled one; for the CoM x''' = ωξ'' − ω²ξ' + ω³(ξ − x),
/// with |ξ − x| over the stencil bounded by Grönwall.
#[test]
fn vrp_from_2_13_matches_the_sampled_vrp() {
    for plan in all_mode_plans() {
        let traj = Trajectory::new(&plan).expect("build");
        let w = traj.omega();
        let b = 1.0 / w;
        let h = 1e-6;
        let n = ((traj.duration() + 0.5) / 0.0037) as usize;
        for k in 0..n {
            let t = 0.0011 + k as f64 * 0.0037;
            // Away from corners: the stencil stays in one segment.
            if boundaries(&traj).iter().any(|c| (c - t).abs() < 2.0 * h) {
                continue;
            }
            let s = traj.sample(t);
            let [m1, m2, m3] = dcm_derivative_bounds(segment_at(&traj, t), w);
            let delta = sample_rounding(&s, t, m1);
            let fd = (traj.sample(t + h).dcm - traj.sample(t - h).dcm) / (2.0 * h);
            let vrp = s.dcm - fd * b;
            let bound = b * (h * h / 6.0 * m3 + delta / h) + 2.0 * delta;
            let miss = (vrp - s.vrp).norm();
            assert!(
                miss <= bound,
                "{:?} t = {t}: (2.13) by FD misses the sampled VRP by {miss:e} > {bound:e}",
                plan.support
            );
            // (2.9)
            let gap = ((s.dcm - s.com_position).norm() + m1 * h) * (w * h).exp();
            let m3x = w * m2 + w * w * m1 + w * w * w * gap;
            let fd =
                (traj.sample(t + h).com_position - traj.sample(t - h).com_position) / (2.0 * h);
            let bound = h * h / 6.0 * m3x + delta / h + 2.0 * w * delta;
            let miss = (fd - s.com_velocity).norm();
            assert!(
                miss <= bound,
                "{:?} t = {t}: FD of the CoM misses ω(ξ − x) by {miss:e} > {bound:e}",
                plan.support
            );
        }
    }
}

/// RK4 for ẋ = ω(ξ(t) − x) (2.9) from the sampled DCM, with steps of about `step` aligned to
/// the segment boundaries (the DCM is only C0 at single-support corners): the CoM at each
/// segment end, and the largest |x| met.
fn rk4_com(traj: &Trajectory, step: f64) -> (Vec<Vec3>, f64) {
    let w = traj.omega();
    let mut x = traj.sample(0.0).com_position;
    let mut size = x.norm();
    let f = |t: f64, x: Vec3| (traj.sample(t).dcm - x) * w;
    let mut ends = Vec::new();
    for seg in traj.segments() {
        let t1 = seg.t1;
        let n = ((t1 - seg.t0) / step).ceil().max(1.0) as usize;
        let h = (t1 - seg.t0) / n as f64;
        for k in 0..n {
            let t = seg.t0 + k as f64 * h;
            // Sample inside the segment: its right end is taken just inside.
            let te = if k + 1 == n { t1 - 1e-13 } else { t + h };
            let k1 = f(t, x);
            let k2 = f(t + h / 2.0, x + k1 * (h / 2.0));
            let k3 = f(t + h / 2.0, x + k2 * (h / 2.0));
            let k4 = f(te, x + k3 * h);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            size = size.max(x.norm());
        }
        ends.push(x);
    }
    (ends, size)
}

/// The closed-form CoM (P3)–(P5) against RK4 integration of (2.9), an independent algorithm.
/// Derived bound on |x_closed − x_RK4(h)| at every segment end:
/// * rounding: each step rounds x at size |x| (the increment is only ωh |ξ − x| in size), and
///   the step map x ↦ R(−ωh) x + … does not amplify earlier errors (|R(z)| ≤ 1 for
///   −2.78 < z < 0, here z = −ωh ≈ −3.5e-4), so N steps add R_N ≤ 4εN max|x|;
/// * truncation: RK4 is of order 4, so its error e(h) ≈ C h⁴ and
///   x_RK4(h) − x_RK4(h/2) ≈ (15/16) e(h) (Richardson): e(h) ≤ 2 · (16/15)
///   (|x_RK4(h) − x_RK4(h/2)| + R_N + R_2N), with a factor 2 for the higher-order terms;
/// * the closed form's own rounding at the segment end, and the last stage of each segment
///   sampled 1e-13 s inside it (≤ 1e-13 · ω · M₁ · h per segment, negligible).
#[test]
fn rk4_integration_of_the_com_agrees_with_the_closed_form() {
    let step = 1e-4;
    for name in EXAMPLES {
        let traj = Trajectory::new(&example(name)).expect("build");
        let w = traj.omega();
        let (coarse, size) = rk4_com(&traj, step);
        let (fine, _) = rk4_com(&traj, step / 2.0);
        let steps = traj.duration() / step + traj.segments().len() as f64;
        let (r_coarse, r_fine) = (4.0 * EPS * steps * size, 8.0 * EPS * steps * size);
        let rounding = r_coarse + 2.0 * 16.0 / 15.0 * (r_coarse + r_fine);
        let mut worst: f64 = 0.0;
        for ((seg, x), x_fine) in traj.segments().iter().zip(&coarse).zip(&fine) {
            let s = traj.sample(seg.t1);
            let [m1, _, _] = dcm_derivative_bounds(seg, w);
            let bound = 2.0 * 16.0 / 15.0 * (x - x_fine).norm()
                + rounding
                + sample_rounding(&s, seg.t1, m1)
                + 1e-13 * w * m1 * step;
            let miss = (s.com_position - x).norm();
            assert!(
                miss <= bound,
                "{name}: RK4 vs closed form at t = {}: {miss:e} > {bound:e}",
                seg.t1
            );
            worst = worst.max(miss);
        }
        println!("{name}: RK4 vs closed form {worst:e}, rounding allowance {rounding:e}");
    }
}

#[test]
fn comes_to_rest_at_the_right_point_for_both_endings() {
    for plan in all_mode_plans() {
        let (support, ending) = (plan.support, plan.ending);
        let traj = Trajectory::new(&plan).expect("build");
        let n = plan.footsteps.len();
        let lift = Vec3::new(0.0, 0.0, 0.8);
        let last = plan.footsteps[n - 1].position + lift;
        let before = plan.footsteps[n - 2].position + lift;
        let expected = match ending {
            EndingMode::LastFoot => last,
            EndingMode::BetweenFeet => (last + before) * 0.5,
        };
        assert!((traj.end_point() - expected).norm() < 1e-15);
        for t in [traj.duration(), traj.duration() + 0.5, 1e6, f64::INFINITY] {
            let s = traj.sample(t);
            assert!((s.dcm - expected).norm() < 1e-12, "{support:?} {ending:?}");
            assert!((s.vrp - expected).norm() < 1e-12);
            assert_eq!(s.dcm_velocity, Vec3::zeros());
            assert_eq!(s.footstep_index, n - 1);
            assert!(s.phase.transfer.is_none());
            assert_eq!(s.phase.left, FootContact::Flat);
            assert_eq!(s.phase.right, FootContact::Flat);
        }
        // The CoM converges onto the end point and stops: (P5) decays its offset (< 1 m) by
        // e^{−30ω} < 1e-45 in 30 s, so only rounding of a few ε · |E| is left.
        let s = traj.sample(traj.duration() + 30.0);
        assert!((s.com_position - expected).norm() < 1e-12);
        assert!(s.com_velocity.norm() < 1e-11);
        assert!((traj.sample(1e300).com_position - expected).norm() < 1e-15);
        assert_eq!(traj.sample(f64::INFINITY).com_velocity, Vec3::zeros());
    }
}

#[test]
fn before_the_start_the_start_state_holds() {
    for plan in all_mode_plans() {
        let traj = Trajectory::new(&plan).expect("build");
        let s0 = traj.sample(0.0);
        for t in [-1e-9, -1.0, -1e300, f64::NAN] {
            let s = traj.sample(t);
            assert!(
                (s.dcm - s0.dcm).norm() == 0.0 && (s.com_position - s0.com_position).norm() == 0.0
            );
            assert_eq!(s.dcm_velocity, s0.dcm_velocity);
        }
        if plan.start == StartMode::Rest {
            assert_eq!(s0.com_velocity, Vec3::zeros());
            assert_eq!(s0.dcm, plan.initial_com);
            let s = traj.sample(-0.5);
            assert!(s.phase.transfer.is_none());
            assert_eq!(s.footstep_index, 1);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Support phases, feet, 3-D.

#[test]
fn support_phases_in_double_support_walking() {
    let plan = base_plan(
        SupportMode::Double,
        StartMode::Rest,
        EndingMode::BetweenFeet,
    );
    let traj = Trajectory::new(&plan).expect("build");
    // Initial transfer: both flat, load leaving footsteps[0] (left) for footsteps[1].
    let s = traj.sample(0.35);
    assert_eq!(
        (s.phase.left, s.phase.right),
        (FootContact::Flat, FootContact::Flat)
    );
    let tr = s.phase.transfer.expect("transfer");
    assert_eq!(tr.from, Side::Left);
    assert!((tr.progress - 0.5).abs() < 1e-12);
    assert_eq!(s.footstep_index, 1);
    // First support (right, footsteps[1]) from 0.7 s: left swings at 1.0 s.
    let s = traj.sample(1.0);
    assert_eq!(
        (s.phase.left, s.phase.right),
        (FootContact::Swing, FootContact::Flat)
    );
    assert_eq!(s.footstep_index, 1);
    assert!(s.phase.transfer.is_none());
    assert_eq!(s.left_foot.position, plan.footsteps[0].position);
    // DS window around the corner at 1.4 s: [1.3, 1.5], load leaving the right foot.
    let s = traj.sample(1.35);
    assert!(s.phase.is_double_support());
    let tr = s.phase.transfer.expect("transfer");
    assert_eq!(tr.from, Side::Right);
    assert!((tr.progress - 0.25).abs() < 1e-9);
    assert_eq!(s.footstep_index, 2);
    assert_eq!(s.left_foot.position, plan.footsteps[2].position);
    // The final window (around the last corner, into the final stance).
    let last_window = traj
        .segments()
        .iter()
        .rev()
        .find(|s| matches!(s.phase, SegmentPhase::DoubleSupport { .. }))
        .expect("final window");
    assert_eq!(
        last_window.phase,
        SegmentPhase::DoubleSupport {
            trailing: 3,
            leading: 4
        }
    );
    assert!((last_window.t1 + 0.8 - 0.1 - traj.duration()).abs() < 1e-12);
}

#[test]
fn heel_to_toe_phases_and_points() {
    let mut plan = base_plan(
        SupportMode::HeelToToe,
        StartMode::Rest,
        EndingMode::LastFoot,
    );
    for (k, f) in plan.footsteps.iter_mut().enumerate() {
        f.yaw = 0.1 * k as f64;
    }
    let traj = Trajectory::new(&plan).expect("build");
    for phase in traj.phases() {
        let f = &plan.footsteps[phase.footstep];
        let centre = f.position + Vec3::new(0.0, 0.0, 0.8);
        let fwd = Vec3::new(f.yaw.cos(), f.yaw.sin(), 0.0);
        let expected = match phase.point {
            VrpPoint::Heel => centre - fwd * 0.06,
            VrpPoint::Toe => centre + fwd * 0.08,
            VrpPoint::Centre => centre,
            VrpPoint::Rest => traj.end_point(),
        };
        assert!((phase.vrp - expected).norm() < 1e-15);
    }
    let windows: Vec<_> = traj
        .segments()
        .iter()
        .filter(|s| matches!(s.phase, SegmentPhase::DoubleSupport { .. }))
        .collect();
    assert_eq!(windows.len(), 3);
    for w in &windows {
        let s = traj.sample(0.5 * (w.t0 + w.t1));
        let tr = s.phase.transfer.expect("transfer");
        assert_eq!(s.phase.contact(tr.from), FootContact::Toe);
        assert_eq!(s.phase.contact(tr.from.opposite()), FootContact::Heel);
    }
    // After the last window the VRP is the last foot's heel point and then its centre: it
    // never leaves the final foot (the seed's flaw).
    let last = plan.footsteps.last().expect("last");
    let fwd = Vec3::new(last.yaw.cos(), last.yaw.sin(), 0.0);
    let centre = last.position + Vec3::new(0.0, 0.0, 0.8);
    let mut t = windows[2].t1;
    while t < traj.duration() + 1.0 {
        let s = traj.sample(t);
        let along = (s.vrp - centre).dot(&fwd);
        let across = (s.vrp - centre) - fwd * along;
        assert!((-0.06 - 1e-12..=0.08).contains(&along), "t = {t}: {along}");
        assert!(across.norm() < 1e-12);
        assert!(s.phase.transfer.is_none());
        t += 0.001;
    }
}

#[test]
fn footstep_height_and_yaw_are_honoured() {
    let plan = example("double");
    let traj = Trajectory::new(&plan).expect("build");
    for phase in traj.phases().iter().filter(|p| p.point == VrpPoint::Centre) {
        let f = &plan.footsteps[phase.footstep];
        let s = traj.sample(0.5 * (phase.t0 + phase.t1));
        assert!((s.vrp.z - (f.position.z + 0.8)).abs() < 1e-12);
    }
    let end = traj.sample(traj.duration() + 40.0);
    assert!((end.com_position.z - 0.85).abs() < 1e-12);
    let walk = Trajectory::new(&example("walk")).expect("walk");
    let s = walk.sample(walk.duration());
    // The feet stand on the last footholds as given (yaw 0.5 rad in the plan): exactly.
    assert!((s.left_foot.yaw - 0.5).abs() < 1e-12 && (s.right_foot.yaw - 0.5).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------
// Start states, rebuilding.

#[test]
fn from_state_starts_exactly_at_the_given_state_and_joins_continuously() {
    let old = Trajectory::new(&example("walk")).expect("walk");
    let t_switch = 2.345;
    let at = old.sample(t_switch);
    let state = StartState::from_sample(&at);
    let mut plan = example("double");
    // Re-anchor the new plan where the robot stands.
    let shift = Vec3::new(at.dcm.x, 0.0, 0.0);
    for f in &mut plan.footsteps {
        f.position += shift;
    }
    plan.initial_com += shift;
    let new = Trajectory::from_state(&plan, &state).expect("from_state");
    let s0 = new.sample(0.0);
    assert!((s0.com_position - state.com_position).norm() < 1e-15);
    assert!((s0.dcm - state.dcm).norm() < 1e-15);
    assert!((s0.dcm_velocity - state.dcm_velocity).norm() < 1e-15);
    assert!((s0.com_velocity - state.com_velocity).norm() < 1e-14);
    assert!((s0.vrp - at.vrp).norm() < 1e-12);
    check_continuity(&new, "from_state");
    // Seed plans refuse a start state.
    let seed = example("single_seed");
    assert_eq!(
        Trajectory::from_state(&seed, &state).err(),
        Some(PlanError::StartStateWithSeedStart)
    );
}

#[test]
fn failed_rebuild_leaves_the_trajectory_intact() {
    let mut traj = Trajectory::new(&example("walk")).expect("walk");
    let before: Vec<TrajectorySample> =
        (0..100).map(|k| traj.sample(f64::from(k) * 0.08)).collect();
    let mut bad = example("double");
    bad.footsteps[3].duration = 0.1; // shorter than its DS windows
    assert!(matches!(
        traj.rebuild(&bad, None),
        Err(PlanError::DoubleSupportTooLong { footstep: 3, .. })
    ));
    let after: Vec<TrajectorySample> = (0..100).map(|k| traj.sample(f64::from(k) * 0.08)).collect();
    assert_eq!(before, after);
    // A good rebuild replaces it; rebuilding back reproduces the original exactly.
    traj.rebuild(&example("heel_to_toe"), None).expect("ht");
    assert_eq!(traj.support(), SupportMode::HeelToToe);
    traj.rebuild(&example("walk"), None).expect("walk");
    let again: Vec<TrajectorySample> = (0..100).map(|k| traj.sample(f64::from(k) * 0.08)).collect();
    assert_eq!(before, again);
}

#[test]
fn two_stance_feet_plan_stands_still() {
    let mut plan = base_plan(
        SupportMode::Double,
        StartMode::Rest,
        EndingMode::BetweenFeet,
    );
    plan.footsteps.truncate(2);
    plan.initial_com = Vec3::new(0.0, 0.0, 0.8);
    for support in [
        SupportMode::Single,
        SupportMode::Double,
        SupportMode::HeelToToe,
    ] {
        plan.support = support;
        let traj = Trajectory::new(&plan).expect("build");
        assert!((traj.duration() - 1.4).abs() < 1e-15);
        for k in 0..200 {
            let s = traj.sample(f64::from(k) * 0.01);
            assert!((s.dcm - plan.initial_com).norm() < 1e-15);
            assert!((s.com_position - plan.initial_com).norm() < 1e-15);
        }
    }
}

/// The right foot's planned share of the normal load at a sample: the transfer's share in a
/// DS window, the standing ratio split of the planned eCMP (VRP − Δz_vrp) on both feet
/// without a transfer, all or nothing in single support.
fn right_share(s: &TrajectorySample, vrp_height: f64) -> f64 {
    use dcm_walking_core::contact::{ratio_share, transfer_share};
    match (
        s.phase.transfer,
        s.phase.left.is_loaded(),
        s.phase.right.is_loaded(),
    ) {
        (Some(t), _, _) => {
            let leading = transfer_share(&t);
            if t.from == Side::Left {
                leading
            } else {
                1.0 - leading
            }
        }
        (None, true, true) => {
            let ecmp = s.vrp - Vec3::new(0.0, 0.0, vrp_height);
            ratio_share(&ecmp, &s.left_foot.position, &s.right_foot.position)
        }
        (None, _, right) => f64::from(u8::from(right)),
    }
}

/// Largest rate [1/s] of the right foot's planned share (`right_share`) over a segment,
/// derived from the profiles: in a transfer a₀ + (a₁ − a₀) s(p), s = 3p² − 2p³ with slope ≤ 1.5
/// at p = ½, p = τ/T, so ≤ 1.5 |a₁ − a₀| / T (P13); standing, the ratio split (P14) of the
/// eCMP moves at most |ṙ_vrp| / |r_R − r_L|, with |ṙ_vrp| = |ξ̇ − ξ̈/ω| ≤ M₁ + M₂/ω (2.13) from
/// the segment's shape (`dcm_derivative_bounds`); in single support it is constant.
fn share_rate_bound(traj: &Trajectory, seg: &Segment) -> f64 {
    let mid = traj.sample(0.5 * (seg.t0 + seg.t1.min(seg.t0 + 1.0)));
    match (mid.phase.transfer, mid.phase.is_double_support()) {
        (Some(t), _) => 1.5 * (t.end_share - t.start_share).abs() / seg.length(),
        (None, true) => {
            let w = traj.omega();
            let [m1, m2, _] = dcm_derivative_bounds(seg, w);
            (m1 + m2 / w) / (mid.right_foot.position - mid.left_foot.position).norm()
        }
        (None, false) => 0.0,
    }
}

#[test]
fn load_shares_are_continuous_across_every_phase_boundary() {
    let mut plans: Vec<(String, Plan)> = ["double", "heel_to_toe", "walk"]
        .iter()
        .map(|n| (n.to_string(), example(n)))
        .collect();
    for support in [SupportMode::Double, SupportMode::HeelToToe] {
        for ending in [EndingMode::LastFoot, EndingMode::BetweenFeet] {
            let p = base_plan(support, StartMode::Rest, ending);
            plans.push((format!("{support:?} {ending:?}"), p.clone()));
            let mut two = p;
            two.footsteps.truncate(2);
            plans.push((format!("{support:?} {ending:?}, two footholds"), two));
        }
    }
    let mut checked = 0;
    for (name, plan) in &plans {
        let mut trajectories = vec![Trajectory::new(plan).expect("build")];
        // From a moving start state off the midpoint: the initial transfer starts at the
        // standing share of that state's planned eCMP.
        let mut start = StartState::at_rest(plan.initial_com + Vec3::new(0.0, 0.03, 0.0));
        start.dcm_velocity = Vec3::new(0.01, -0.02, 0.0);
        start.dcm = start.com_position;
        trajectories.push(Trajectory::from_state(plan, &start).expect("from state"));
        for traj in &trajectories {
            let mut prev = right_share(&traj.sample(-0.01), plan.vrp_height);
            let mut t = -0.01;
            let dt = 1e-3;
            while t < traj.duration() + 0.5 {
                t += dt;
                let s = traj.sample(t);
                let share = right_share(&s, plan.vrp_height);
                // Derived: a share continuous across the boundaries changes over dt by at most
                // dt times its largest rate on the segments that [t − dt, t] touches
                // (`share_rate_bound`; 1.5 per 0.2 s window = 7.5e-3 per ms at most for the
                // example plans), plus rounding. A jump at a boundary exceeds it.
                let rate = traj
                    .segments()
                    .iter()
                    .filter(|seg| seg.t0 <= t && seg.t1 >= t - dt)
                    .map(|seg| share_rate_bound(traj, seg))
                    .fold(0.0, f64::max);
                let bound = rate * dt + 1e-12;
                assert!(
                    (share - prev).abs() <= bound,
                    "{name}: t = {t}: share {prev} -> {share} by more than {bound} ({:?})",
                    s.phase
                );
                prev = share;
                checked += 1;
            }
        }
    }
    assert!(checked > 50_000, "{checked}");
    // Hand-computed ends: walk.yaml starts over the midpoint (0.5 → 1), steps 0 → 1 and ends
    // between the feet (0 → 0.5).
    let walk = Trajectory::new(&example("walk")).expect("walk");
    let shares: Vec<(f64, f64)> = walk
        .segments()
        .iter()
        .filter_map(|s| {
            let mid = walk.sample(0.5 * (s.t0 + s.t1));
            mid.phase.transfer.map(|t| (t.start_share, t.end_share))
        })
        .collect();
    assert_eq!(shares.len(), 9);
    assert!((shares[0].0 - 0.5).abs() < 1e-12 && shares[0].1 == 1.0);
    assert!(shares[1..8].iter().all(|&s| s == (0.0, 1.0)));
    assert!(shares[8].0 == 0.0 && (shares[8].1 - 0.5).abs() < 1e-12);
}
