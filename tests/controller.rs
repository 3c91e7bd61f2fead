//! The walking controller as a pure core: closed loop with the point-mass plant at 1 kHz,
//! static errors against the analysis, continuity of the desired DCM, rejections, estimate
//! handling, the event queue, and the per-foot wrenches of every tick.

mod controller_support;

use controller_support::{plan, standing_com, Loop, DT};
use dcm_walking::core::analysis::{AnalysisParams, GainAnalysis, StaticDisturbance};
use dcm_walking::core::contact::FootGeometry;
use dcm_walking::core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerError, ControllerState, PlanEvent,
    Setpoint,
};
use dcm_walking::core::plan::{Plan, PlanError, StartMode};
use dcm_walking::core::plant::{PlantParams, PlantState};
use dcm_walking::core::{FootContact, FootPose, Side, Vec3};

/// Everything recorded while a plan was walked.
struct Walk {
    /// (true plant state seen by the tick, setpoint) for every tick in `Walking`.
    ticks: Vec<(PlantState, Setpoint)>,
    /// Events with the tick index (from the submission) they were polled at.
    events: Vec<(usize, PlanEvent)>,
    /// The setpoint of the last tick before the submission.
    before: Setpoint,
    /// The setpoints from the tick that ended the walk on, `settle` seconds of them.
    after: Vec<Setpoint>,
}

/// Submits `plan` as `id` at the next tick time and runs the loop until the controller is
/// standing again, then `settle` seconds more (events polled every tick).
fn walk(lp: &mut Loop, plan: &Plan, id: u32, settle: f64) -> Walk {
    let before = *lp.controller.setpoint();
    lp.controller
        .submit_plan(plan, id, lp.now())
        .expect("plan accepted");
    let mut ticks = Vec::new();
    let mut events = Vec::new();
    let mut after = Vec::new();
    let limit = ((plan_duration(plan) + 1.0) / DT) as usize;
    for i in 0..limit {
        let (truth, sp) = lp.tick();
        while let Some(e) = lp.controller.poll_event() {
            events.push((i, e));
        }
        if sp.state != ControllerState::Walking {
            after.push(sp);
            break;
        }
        ticks.push((truth, sp));
    }
    assert_eq!(
        lp.controller.state(),
        ControllerState::Standing,
        "walk did not end"
    );
    for _ in 0..(settle / DT).round() as usize {
        after.push(lp.tick().1);
    }
    Walk {
        ticks,
        events,
        before,
        after,
    }
}

/// The walk's events were exactly Started, then Finished, of plan `id`.
fn assert_started_then_finished(w: &Walk, id: u32) {
    let events: Vec<PlanEvent> = w.events.iter().map(|(_, e)| *e).collect();
    assert_eq!(
        events,
        [
            PlanEvent::Started { plan_id: id },
            PlanEvent::Finished { plan_id: id }
        ]
    );
}

/// Where an `ending: between_feet` plan comes to rest: over the midpoint of the last two
/// footholds, Δz_vrp above [m].
fn end_point(plan: &Plan) -> Vec3 {
    let n = plan.footsteps.len();
    let mid = 0.5 * (plan.footsteps[n - 1].position + plan.footsteps[n - 2].position);
    mid + Vec3::new(0.0, 0.0, plan.vrp_height)
}

fn plan_duration(plan: &Plan) -> f64 {
    plan.footsteps.iter().map(|f| f.duration).sum()
}

fn true_dcm(s: &PlantState, b: f64) -> Vec3 {
    s.com_position + s.com_velocity * b
}

fn b() -> f64 {
    (ControllerConfig::default().vrp_height / dcm_walking::core::GRAVITY).sqrt()
}

#[test]
fn closed_loop_walk_reaches_the_end_point_with_a_small_dcm_error() {
    let mut lp = Loop::ideal();
    lp.run(0.5);
    let walk_plan = plan("walk");
    let w = walk(&mut lp, &walk_plan, 7, 3.0);
    assert_started_then_finished(&w, 7);
    assert_eq!(w.events[0].0, 0, "Started on the first tick");
    let duration = plan_duration(&walk_plan);
    assert!(
        ((w.ticks.len() as f64) * DT - duration).abs() <= 2.0 * DT,
        "walked {} ticks for a {duration} s plan",
        w.ticks.len()
    );
    let b = b();
    let mut worst: f64 = 0.0;
    let mut worst_measured: f64 = 0.0;
    for (truth, sp) in &w.ticks {
        assert_eq!(sp.plan_id, 7);
        worst = worst.max((true_dcm(truth, b) - sp.desired.dcm).norm());
        worst_measured = worst_measured.max(sp.command.dcm_error.norm());
    }
    // Discretisation only (ideal plant, force held over 1 ms): measured 2.48e-4 m.
    assert!(worst < 3e-4, "max DCM error {worst} m");
    assert_eq!(
        worst, worst_measured,
        "ideal plant: the estimate is the truth"
    );
    // At rest over the midpoint of the last two footholds, Δz_vrp above.
    let end_point = end_point(&walk_plan);
    let end = lp.plant.true_state();
    assert!(
        (end.com_position - end_point).norm() < 1e-6,
        "final CoM {:?}, end point {end_point:?}",
        end.com_position
    );
    assert!(end.com_velocity.norm() < 1e-5, "{:?}", end.com_velocity);
    assert_eq!(lp.controller.state(), ControllerState::Standing);
    assert_eq!(lp.controller.poll_event(), None);
    // The desired CoM does not jump when the walk ends (it converges on the walk's tail):
    // per-tick steps stay those of a CoM moving at ≤ 0.1 m/s (it used to jump 2.8 mm onto
    // the end point). The desired DCM is at rest at the end point throughout.
    let mut prev = w.ticks.last().expect("ticks").1.desired;
    for sp in &w.after {
        let d = &sp.desired;
        assert!(
            (d.com_position - prev.com_position).norm() < 1e-4,
            "{:?}",
            d.com_position
        );
        assert!((d.com_velocity - prev.com_velocity).norm() < 1e-3);
        assert!((d.dcm - end_point).norm() < 1e-12 && d.dcm_velocity == Vec3::zeros());
        prev = *d;
    }
    assert!((prev.com_position - end_point).norm() < 1e-6);
}

fn analysis() -> GainAnalysis {
    let c = ControllerConfig::default();
    GainAnalysis::new(AnalysisParams {
        k_xi: c.k_xi,
        vrp_height: c.vrp_height,
        mass: c.mass,
        force_lag: None,
        mass_estimate: None,
    })
    .expect("analysis")
}

/// Stands 4.5 s under the disturbance (both closed-loop poles, −ω and −k_ξ, decay by
/// e^{−15} or more), checks the static true DCM error against the analysis, then walks `walk.yaml`
/// with it: the error stays within `bound` of the static one and the robot comes to rest at
/// the end point shifted by the static error.
fn disturbed_walk(params: PlantParams, disturbance: StaticDisturbance, bound: f64) {
    let config = ControllerConfig::default();
    let mut lp = Loop::new(config, params);
    lp.run(4.5);
    let b = b();
    let expected = analysis().static_error(&disturbance);
    let (truth, sp) = lp.tick();
    let error = true_dcm(&truth, b) - sp.desired.dcm;
    assert!(
        (error - expected).norm() < 1e-7,
        "static DCM error {error:?}, analysis {expected:?}"
    );
    assert!(expected.norm() > 5e-3, "the disturbance must be visible");

    let walk_plan = plan("walk");
    let w = walk(&mut lp, &walk_plan, 3, 4.0);
    assert_started_then_finished(&w, 3);
    let worst = w
        .ticks
        .iter()
        .map(|(t, sp)| (true_dcm(t, b) - sp.desired.dcm - expected).norm())
        .fold(0.0, f64::max);
    assert!(
        worst < bound,
        "DCM error deviates {worst} m from the static one"
    );
    let end_point = end_point(&walk_plan);
    let end = lp.plant.true_state();
    assert!(
        (end.com_position - (end_point + expected)).norm() < 1e-6,
        "final CoM {:?}, end point {end_point:?} + static error {expected:?}",
        end.com_position
    );
}

#[test]
fn constant_external_force_gives_the_static_error_of_2_26() {
    let force = Vec3::new(12.0, -8.0, -30.0);
    let params = PlantParams {
        external_force: force,
        ..PlantParams::ideal(ControllerConfig::default().mass)
    };
    let disturbance = StaticDisturbance {
        external_force: force,
        position_bias: Vec3::zeros(),
        velocity_bias: Vec3::zeros(),
    };
    disturbed_walk(params, disturbance, 3e-4);
}

#[test]
fn com_position_bias_gives_the_static_error_of_2_24c() {
    let bias = Vec3::new(0.015, -0.01, 0.005);
    let params = PlantParams {
        position_bias: bias,
        ..PlantParams::ideal(ControllerConfig::default().mass)
    };
    let disturbance = StaticDisturbance {
        external_force: Vec3::zeros(),
        position_bias: bias,
        velocity_bias: Vec3::zeros(),
    };
    disturbed_walk(params, disturbance, 3e-4);
}

/// Largest change of the desired DCM [m] and its velocity [m/s] between consecutive ticks in
/// the first `n` ticks of a walk, including the step from the last standing tick.
fn start_jumps(w: &Walk, n: usize) -> (f64, f64) {
    let mut prev = w.before.desired;
    let (mut dp, mut dv): (f64, f64) = (0.0, 0.0);
    for (_, sp) in w.ticks.iter().take(n) {
        dp = dp.max((sp.desired.dcm - prev.dcm).norm());
        dv = dv.max((sp.desired.dcm_velocity - prev.dcm_velocity).norm());
        prev = sp.desired;
    }
    (dp, dv)
}

#[test]
fn desired_dcm_is_continuous_across_the_walk_start() {
    let mut lp = Loop::ideal();
    lp.run(0.3);
    let mut first = plan("walk");
    // The controller starts from its desired state, not from the plan's initial CoM.
    first.initial_com += Vec3::new(0.04, -0.03, 0.02);
    let w = walk(&mut lp, &first, 1, 0.2);
    // First walking tick at the submission time: the start state itself.
    let s0 = &w.ticks[0].1.desired;
    assert!((s0.dcm - w.before.desired.dcm).norm() < 1e-12);
    assert!((s0.dcm_velocity - w.before.desired.dcm_velocity).norm() < 1e-12);
    // Within the first 50 ms: per-tick steps of a C¹ trajectory (measured: 4.2e-5 m and
    // 9.3e-4 m/s per tick).
    let (dp, dv) = start_jumps(&w, 50);
    assert!(dp < 6e-5 && dv < 1.5e-3, "start jumps: {dp} m, {dv} m/s");

    // A second walk starts from the rest state the first one ended in (back to the start).
    let n = first.footsteps.len();
    let mut back = first.clone();
    back.footsteps = vec![first.footsteps[n - 1], first.footsteps[n - 2]];
    back.footsteps[0].duration = 0.5;
    back.initial_com = lp.controller.setpoint().desired.dcm + Vec3::new(0.03, 0.0, 0.0);
    let w2 = walk(&mut lp, &back, 2, 0.0);
    let s0 = &w2.ticks[0].1.desired;
    assert!((s0.dcm - w2.before.desired.dcm).norm() < 1e-12);
    let (dp, dv) = start_jumps(&w2, 50);
    assert!(
        dp < 6e-5 && dv < 1.5e-3,
        "second start jumps: {dp} m, {dv} m/s"
    );
}

/// The estimate of a robot at rest with the CoM at `com`, at time `time`.
fn rest_estimate(time: f64, com: Vec3) -> ComEstimate {
    ComEstimate {
        time,
        com_position: com,
        com_velocity: Vec3::zeros(),
    }
}

/// Everything observable of a controller, to compare two of them.
fn observable(c: &Controller) -> String {
    format!(
        "{:?} {:?} {:?} {} {}",
        c.state(),
        c.setpoint(),
        c.distributor().stats(),
        c.dropped_events(),
        c.distribution_errors()
    )
}

/// Runs `n` ticks on both controllers with the same estimates and checks that they agree in
/// everything observable, events included.
fn assert_twins(a: &mut Controller, b: &mut Controller, from: f64, n: usize, com: Vec3) {
    for i in 0..n {
        let now = from + i as f64 * DT;
        let e = rest_estimate(now, com);
        a.tick(now, Some(&e));
        b.tick(now, Some(&e));
        assert_eq!(observable(a), observable(b), "tick {i}");
        assert_eq!(a.poll_event(), b.poll_event(), "tick {i}");
    }
}

fn stance_mismatch(index: usize, side: Side) -> impl Fn(&ControllerError) -> bool {
    move |e| {
        matches!(e, ControllerError::StanceMismatch { index: i, side: s, .. }
            if *i == index && *s == side.as_str())
    }
}

/// Two controllers of the default configuration, and the standing CoM \[m\].
fn twins() -> (Controller, Controller, Vec3) {
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let a = Controller::new(config.clone()).expect("a");
    let b = Controller::new(config).expect("b");
    (a, b, com)
}

/// What a rejection must look like.
type Expected = Box<dyn Fn(&ControllerError) -> bool>;

#[test]
fn rejected_plans_change_nothing_and_a_valid_plan_still_walks() {
    let (mut a, mut b, com) = twins();
    let good = plan("walk");

    // Before any estimate.
    assert_eq!(
        a.submit_plan(&good, 1, 0.0),
        Err(ControllerError::NoEstimate)
    );
    assert_eq!(a.state(), ControllerState::WaitingForEstimate);
    assert_twins(&mut a, &mut b, 0.0, 5, com);
    assert_eq!(a.state(), ControllerState::Standing);

    let mut invalid = good.clone();
    invalid.footsteps[3].duration = -0.1;
    let mut seed = good.clone();
    seed.start = StartMode::Seed;
    let shifted = |index: usize, offset: Vec3, yaw: f64| {
        let mut p = good.clone();
        p.footsteps[index].position += offset;
        p.footsteps[index].yaw += yaw;
        p
    };
    let mut higher = good.clone();
    higher.vrp_height = 0.85;
    let cases: Vec<(Plan, Expected)> = vec![
        (
            invalid,
            Box::new(|e| {
                matches!(
                    e,
                    ControllerError::Plan(PlanError::OutOfRange {
                        footstep: Some(3),
                        field: "duration",
                        ..
                    })
                )
            }),
        ),
        (seed, Box::new(|e| *e == ControllerError::SeedStart)),
        // footsteps[0] is the left foot, footsteps[1] the right one.
        (
            shifted(0, Vec3::new(0.03, 0.0, 0.0), 0.0),
            Box::new(stance_mismatch(0, Side::Left)),
        ),
        (
            shifted(1, Vec3::new(0.0, 0.0, 0.025), 0.0),
            Box::new(stance_mismatch(1, Side::Right)),
        ),
        (
            shifted(1, Vec3::zeros(), 0.08),
            Box::new(stance_mismatch(1, Side::Right)),
        ),
        (
            higher,
            Box::new(|e| {
                *e == ControllerError::VrpHeightMismatch {
                    plan: 0.85,
                    controller: 0.8,
                }
            }),
        ),
    ];
    for (i, (p, expected)) in cases.iter().enumerate() {
        let now = 5.0 * DT + i as f64 * 0.1;
        let err = a.submit_plan(p, 10 + i as u32, now).expect_err("rejected");
        assert!(expected(&err), "case {i}: {err:?}");
        assert_twins(&mut a, &mut b, now, 3, com);
    }
    for now in [f64::NAN, f64::INFINITY] {
        let err = a.submit_plan(&good, 30, now).expect_err("non-finite time");
        assert!(
            matches!(err, ControllerError::NonFiniteTime { .. }),
            "{err:?}"
        );
        assert_twins(&mut a, &mut b, 0.8, 1, com);
    }
    // Within the stance tolerance (2 cm): accepted.
    let within = shifted(0, Vec3::new(0.015, 0.0, 0.0), 0.04);
    let now = 1.0;
    a.submit_plan(&within, 20, now).expect("within tolerance");
    b.submit_plan(&within, 20, now).expect("within tolerance");
    assert_twins(&mut a, &mut b, now, 3, com);

    // Busy while walking: the running plan carries on unchanged.
    let err = a.submit_plan(&good, 21, now + 0.5).expect_err("busy");
    assert_eq!(err, ControllerError::Busy { active: 20 });
    assert_twins(&mut a, &mut b, now + 3.0 * DT, 20, com);
    assert_eq!(a.state(), ControllerState::Walking);
    assert_eq!(a.setpoint().plan_id, 20);
}

#[test]
fn after_rejections_the_controller_walks_a_valid_plan_in_closed_loop() {
    let mut lp = Loop::ideal();
    lp.run(0.1);
    let good = plan("walk");
    let mut seed = good.clone();
    seed.start = StartMode::Seed;
    let mut far = good.clone();
    far.footsteps[1].position.y -= 0.05;
    let now = lp.now();
    assert!(lp.controller.submit_plan(&seed, 1, now).is_err());
    assert!(lp.controller.submit_plan(&far, 2, now).is_err());
    let w = walk(&mut lp, &good, 3, 0.0);
    assert_eq!(w.events.len(), 2);
    assert_eq!(w.events[1].1, PlanEvent::Finished { plan_id: 3 });
    // Walking again from the final stance: the old stance is refused now.
    let err = lp
        .controller
        .submit_plan(&good, 4, lp.now())
        .expect_err("old stance");
    assert!(stance_mismatch(0, Side::Left)(&err), "{err:?}");
}

#[test]
fn non_finite_estimates_are_ignored() {
    let (mut a, mut b, com) = twins();
    let bad = |time: f64, p: Vec3, v: Vec3| ComEstimate {
        time,
        com_position: p,
        com_velocity: v,
    };
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let bads = [
        bad(nan, com, Vec3::zeros()),
        bad(0.0, Vec3::new(nan, 0.0, 0.8), Vec3::zeros()),
        bad(0.0, com, Vec3::new(0.0, -inf, 0.0)),
        bad(inf, com, Vec3::zeros()),
    ];
    // Before any estimate: still waiting.
    for e in &bads {
        a.tick(0.0, Some(e));
        b.tick(0.0, None);
        assert_eq!(a.state(), ControllerState::WaitingForEstimate);
        assert_eq!(observable(&a), observable(&b));
    }
    assert_twins(&mut a, &mut b, 0.0, 2, com + Vec3::new(0.01, 0.0, 0.0));
    // Standing with an estimate: a bad one is as if none had come (the last good one is used).
    for (i, e) in bads.iter().enumerate() {
        let now = 0.01 + i as f64 * DT;
        let sa = *a.tick(now, Some(e));
        b.tick(now, None);
        assert_eq!(observable(&a), observable(&b));
        assert!(sa.contact_wrench.force.iter().all(|v| v.is_finite()));
        assert!(
            (sa.estimate_age - (now - DT)).abs() < 1e-12,
            "age {}",
            sa.estimate_age
        );
    }
    // A tick at a non-finite time changes nothing and returns the last setpoint.
    let before = observable(&a);
    for now in [f64::NAN, f64::NEG_INFINITY] {
        a.tick(now, Some(&rest_estimate(0.5, com)));
        assert_eq!(observable(&a), before);
    }
}

#[test]
fn plan_events_are_queued_oldest_first_and_the_oldest_dropped_when_full() {
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let mut c = Controller::new(config.clone()).expect("controller");
    assert_eq!(c.poll_event(), None);
    // A plan of the two stance feet only: stands 0.02 + 0.02 s.
    let mut stand = plan("walk");
    stand.footsteps.truncate(2);
    stand.footsteps[0].duration = 0.02;
    stand.footsteps[1].duration = 0.02;
    stand.double_support_duration = 0.01;
    let mut now = 0.0;
    c.tick(now, Some(&rest_estimate(now, com)));
    let mut walks = 0;
    // Five walks, nobody polling: 10 events into a queue of 8.
    while walks < 5 {
        if c.state() == ControllerState::Standing {
            c.submit_plan(&stand, 100 + walks, now)
                .expect("stance plan");
            walks += 1;
        }
        while c.state() == ControllerState::Walking || now == 0.0 {
            now += DT;
            c.tick(now, Some(&rest_estimate(now, com)));
        }
    }
    assert_eq!(c.dropped_events(), 2);
    let mut polled = Vec::new();
    while let Some(e) = c.poll_event() {
        polled.push(e);
    }
    let mut expected = Vec::new();
    for id in 101..105 {
        expected.push(PlanEvent::Started { plan_id: id });
        expected.push(PlanEvent::Finished { plan_id: id });
    }
    assert_eq!(polled, expected, "the two oldest (plan 100) dropped");
    assert_eq!(c.poll_event(), None);
    // Polled one at a time while walking: Started on the first tick, Finished at the end.
    c.submit_plan(&stand, 7, now).expect("stance plan");
    assert_eq!(c.poll_event(), None, "no event before the first tick");
    now += DT;
    c.tick(now, Some(&rest_estimate(now, com)));
    assert_eq!(c.poll_event(), Some(PlanEvent::Started { plan_id: 7 }));
    assert_eq!(c.poll_event(), None);
    let started = now;
    let mut finished_at = None;
    for _ in 0..100 {
        now += DT;
        c.tick(now, Some(&rest_estimate(now, com)));
        if let Some(e) = c.poll_event() {
            assert_eq!(e, PlanEvent::Finished { plan_id: 7 });
            finished_at = Some(now);
            break;
        }
    }
    // The plan lasts 0.04 s from its submission (one tick before `started`).
    let walked = finished_at.expect("finished") - (started - DT);
    assert!(
        (walked - 0.04).abs() < 1.5 * DT,
        "finished after {walked} s"
    );
    assert_eq!(c.state(), ControllerState::Standing);
    assert_eq!(c.dropped_events(), 2);
}

/// Position of `p` in the frame of a sole at `pose` (x forward, y left) [m].
fn in_sole(pose: &FootPose, p: &Vec3) -> (f64, f64) {
    let d = p - pose.position;
    (d.dot(&pose.forward()), d.dot(&pose.leftward()))
}

#[test]
fn foot_wrenches_sum_to_the_contact_force_and_cops_stay_on_the_soles_every_tick() {
    let mut lp = Loop::ideal();
    lp.run(0.2);
    let foot: FootGeometry = lp.controller.config().foot;
    let w = walk(&mut lp, &plan("walk"), 5, 0.0);
    let (mut worst_force, mut worst_torque, mut worst_cop): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut single, mut double) = (0, 0);
    for (i, (truth, sp)) in w.ticks.iter().enumerate() {
        let d = &sp.distribution;
        let mut force = Vec3::zeros();
        let mut torque = Vec3::zeros();
        let mut active = 0;
        for side in [Side::Left, Side::Right] {
            let f = d.foot(side);
            let pose = sp.desired.foot(side);
            assert_eq!(
                f.active,
                sp.desired.phase.contact(side).is_loaded(),
                "tick {i}"
            );
            if !f.active {
                assert_eq!(f.world.force, Vec3::zeros(), "tick {i}: swing foot loaded");
                continue;
            }
            active += 1;
            force += f.world.force;
            // About the CoM: the request has no moment there (2.4).
            torque += f.world.torque + (pose.position - truth.com_position).cross(&f.world.force);
            let (x, y) = in_sole(pose, &f.cop);
            let outside = (x.abs() - 0.5 * foot.length).max(y.abs() - 0.5 * foot.width);
            worst_cop = worst_cop.max(outside);
            assert!(
                outside <= 1e-9,
                "tick {i}: {side:?} CoP ({x}, {y}) off the sole"
            );
            assert!(f.normal_force > 0.0, "tick {i}");
        }
        match active {
            1 => single += 1,
            2 => double += 1,
            _ => panic!("tick {i}: {active} feet loaded"),
        }
        let err = (force - sp.contact_wrench.force).norm();
        worst_force = worst_force.max(err);
        worst_torque = worst_torque.max(torque.norm());
        assert!(
            err < 1e-6,
            "tick {i}: foot forces miss the setpoint by {err} N"
        );
        assert!(!d.saturated, "tick {i}: saturated");
    }
    eprintln!(
        "{single} single, {double} double support ticks; worst force {worst_force:e} N, \
         torque about the CoM {worst_torque:e} N·m, CoP outside {worst_cop:e} m"
    );
    assert!(
        worst_torque < 1e-6,
        "moment about the CoM {worst_torque} N·m"
    );
    assert!(single > 1000 && double > 1000, "{single} / {double}");
    assert_eq!(lp.controller.distribution_errors(), 0);
    assert_eq!(lp.controller.distributor().stats().fallbacks, 0);
}

/// What the feet were given over a walk, tick to tick.
#[derive(Debug, Default)]
struct HandOver {
    /// Ticks whose distribution was saturated.
    saturated: usize,
    /// Largest residual force and torque norm [N], [N·m].
    residual_force: f64,
    residual_torque: f64,
    /// Largest per-tick change of one foot's normal force [N] between two ticks with the same
    /// loaded feet, and the walk time [s] it happened at.
    jump: f64,
    jump_at: f64,
    /// The same at lift-off / touchdown (the set of loaded feet changes).
    switch_jump: f64,
    switch_jump_at: f64,
}

/// Measures `w` from the last standing tick before the submission to the end of its settling.
fn hand_over(w: &Walk) -> HandOver {
    let mut h = HandOver::default();
    let sequence: Vec<&Setpoint> = std::iter::once(&w.before)
        .chain(w.ticks.iter().map(|(_, sp)| sp))
        .chain(w.after.iter())
        .collect();
    let t0 = w.ticks.first().map_or(0.0, |(_, sp)| sp.time);
    for pair in sequence.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let d = &b.distribution;
        if d.saturated {
            h.saturated += 1;
        }
        h.residual_force = h.residual_force.max(d.residual.force.norm());
        h.residual_torque = h.residual_torque.max(d.residual.torque.norm());
        let loaded = |sp: &Setpoint| (sp.distribution.left.active, sp.distribution.right.active);
        let switch = loaded(a) != loaded(b);
        for side in [Side::Left, Side::Right] {
            let change = (b.distribution.foot(side).normal_force
                - a.distribution.foot(side).normal_force)
                .abs();
            let (max, at) = if switch {
                (&mut h.switch_jump, &mut h.switch_jump_at)
            } else {
                (&mut h.jump, &mut h.jump_at)
            };
            if change > *max {
                *max = change;
                *at = b.time - t0;
            }
        }
    }
    h
}

/// A `start: rest`, `support: single` plan on the controller's stance: three steps, then
/// standing between the feet.
fn single_rest_plan() -> Plan {
    let mut p = plan("walk");
    p.support = dcm_walking::core::plan::SupportMode::Single;
    p.footsteps.truncate(5);
    p
}

/// The largest per-tick normal-force step \[N\] accepted at every phase boundary: the minimum
/// normal force (a foot is loaded with at least that from touchdown to lift-off) + 2 N.
fn step_bound(lp: &Loop) -> f64 {
    lp.controller.config().distribution.min_normal_force + 2.0
}

#[test]
fn every_accepted_example_plan_hands_the_load_over_without_jumps_or_saturation() {
    // Measured (plant driven by the realised per-foot force sum; max step inside phases /
    // at touchdown or lift-off [N], saturated ticks): before this test existed
    // walk 76.7 / 10.0 / 0, double 76.6 / 10.0 / 0, heel_to_toe 166.5 / 49.1 / 791 ticks;
    // now walk 2.5 / 10.0 / 0, double 2.5 / 10.0 / 0, heel_to_toe 2.5 / 10.3 / 0.
    for name in ["walk", "double", "heel_to_toe"] {
        let mut lp = Loop::ideal();
        lp.run(0.3);
        let w = walk(&mut lp, &plan(name), 1, 1.0);
        let h = hand_over(&w);
        eprintln!("{name}: {h:?}");
        let bound = step_bound(&lp);
        assert_eq!(h.saturated, 0, "{name}: saturated ticks");
        assert!(
            h.residual_force <= 1e-6 && h.residual_torque <= 1e-6,
            "{name}: residual {} N, {} N·m",
            h.residual_force,
            h.residual_torque
        );
        assert!(
            h.jump <= bound,
            "{name}: normal force steps {} N at t = {} s",
            h.jump,
            h.jump_at
        );
        assert!(
            h.switch_jump <= bound,
            "{name}: normal force steps {} N at touchdown / lift-off, t = {} s",
            h.switch_jump,
            h.switch_jump_at
        );
        assert!(h.switch_jump >= 9.9, "{name}: the f_min step must be seen");
        assert_eq!(lp.controller.distribution_errors(), 0);
        assert_eq!(lp.controller.distributor().stats().fallbacks, 0);
    }
}

#[test]
fn a_single_support_rest_plan_hands_over_smoothly_except_at_its_instant_switches() {
    // `single` has no DS windows: the load moves from one foot to the other in one tick
    // (and onto both at the final corner), a step of the whole weight that no share can
    // avoid. Everywhere else (standing, the initial transfer, single supports) the forces
    // are continuous, nothing saturates. Measured: 0.31 N inside phases, 353.2 N at the
    // switches.
    let mut lp = Loop::ideal();
    lp.run(0.3);
    let w = walk(&mut lp, &single_rest_plan(), 1, 1.0);
    let h = hand_over(&w);
    eprintln!("single (rest start): {h:?}");
    assert_eq!(h.saturated, 0);
    assert!(
        h.residual_force <= 1e-6 && h.residual_torque <= 1e-6,
        "{h:?}"
    );
    assert!(h.jump <= step_bound(&lp), "{h:?}");
}

#[test]
fn heel_to_toe_offsets_off_the_sole_are_rejected() {
    let (mut a, mut b, com) = twins();
    assert_twins(&mut a, &mut b, 0.0, 2, com);
    for field in ["heel_offset", "toe_offset"] {
        let mut p = plan("heel_to_toe");
        match field {
            "heel_offset" => p.heel_offset = 0.12,
            _ => p.toe_offset = 0.12,
        }
        let err = a.submit_plan(&p, 1, 0.01).expect_err("off the sole");
        assert_eq!(
            err,
            ControllerError::FootOffsetOffSole {
                field,
                value: 0.12,
                half_length: 0.11
            }
        );
        assert_twins(&mut a, &mut b, 0.01, 3, com);
    }
    assert_eq!(a.state(), ControllerState::Standing);
}

#[test]
fn heel_to_toe_points_inside_the_sole_are_flat_contacts() {
    let mut lp = Loop::ideal();
    lp.run(0.2);
    let w = walk(&mut lp, &plan("heel_to_toe"), 1, 0.0);
    let windows = w
        .ticks
        .iter()
        .filter(|(_, sp)| sp.desired.phase.is_double_support())
        .count();
    assert!(windows > 1000, "{windows} DS ticks");
    for (_, sp) in &w.ticks {
        for side in [Side::Left, Side::Right] {
            let c = sp.desired.phase.contact(side);
            assert!(
                matches!(c, FootContact::Flat | FootContact::Swing),
                "t = {}: {side:?} {c:?}",
                sp.time
            );
            assert_eq!(sp.distribution.foot(side).active, c.is_loaded());
        }
    }
}

#[test]
fn heel_to_toe_points_on_the_sole_edges_walk_on_line_contacts() {
    // Offsets L/2 = 0.11 m: the heel / toe points are on the edges, the DS windows use the
    // line contacts. The eCMP then has to stay in the hull of two lines; the DS cubic's
    // VRP (2.13) is not a straight line between them, so it can leave that hull.
    let mut p = plan("heel_to_toe");
    p.heel_offset = 0.11;
    p.toe_offset = 0.11;
    let mut lp = Loop::ideal();
    lp.run(0.2);
    let w = walk(&mut lp, &p, 1, 1.0);
    let mut lines = 0;
    for (_, sp) in &w.ticks {
        let ph = sp.desired.phase;
        if let Some(t) = ph.transfer {
            if t.start_share == 0.0 {
                assert_eq!(ph.contact(t.from), FootContact::Toe, "t = {}", sp.time);
                assert_eq!(ph.contact(t.from.opposite()), FootContact::Heel);
                lines += 1;
            }
        }
    }
    assert!(lines > 1000, "{lines} line-contact ticks");
    let h = hand_over(&w);
    eprintln!("heel_to_toe on the edges: {h:?}");
    // Saturated ticks and largest residual torque per kind of phase.
    let mut kinds = [(0, 0.0f64); 3]; // single support, transfer windows, standing
    for (_, sp) in &w.ticks {
        let ph = &sp.desired.phase;
        let kind = match (ph.is_double_support(), ph.transfer.is_some()) {
            (false, _) => 0,
            (true, true) => 1,
            (true, false) => 2,
        };
        let d = &sp.distribution;
        kinds[kind].0 += usize::from(d.saturated);
        kinds[kind].1 = kinds[kind].1.max(d.residual.torque.norm());
    }
    eprintln!(
        "saturated ticks, max residual torque [N·m]: single {:?}, windows {:?}, standing {:?}",
        kinds[0], kinds[1], kinds[2]
    );
    // Measured: 2274 saturated ticks (1900 in single support, residual torque ≤ 0.10 N·m;
    // 73 in the windows, ≤ 1.96 N·m; 301 standing on the last heel point, ≤ 0.19 N·m). The
    // VRP sits on the sole edge, so every outward correction of the DCM feedback (2.17a) is
    // beyond the support and is cut (in single support too); in the windows the cubic's
    // VRP also leaves the hull of the two lines for 73 ticks. The forces are still realised
    // (only moments are cut), the load steps stay within the bound and the walk finishes.
    assert!(h.saturated > 0 && h.residual_torque < 2.5, "{h:?}");
    assert!(h.residual_force <= 1e-6, "{h:?}");
    assert!(kinds[0].1 < 0.2 && kinds[2].1 < 0.3, "{kinds:?}");
    assert!(
        h.jump <= step_bound(&lp) && h.switch_jump <= step_bound(&lp),
        "{h:?}"
    );
}
