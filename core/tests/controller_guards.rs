//! The safety layer around the control tick (core/src/guard.rs) through `Controller::tick`:
//! the input guard on inbound CoM estimates, the output guard on published setpoints, the
//! fault mode (DCM feedback faded out while the estimate is stale, faded back in when it
//! returns), the hand-off of prepared plans, and that accepting a plan or replacing a setpoint
//! allocates nothing.
//!
//! Numbers used in the derivations (default configuration): Δz_vrp = 0.8 m, so
//! b = √(Δz_vrp/g) = 0.2856 s and ω = 1/b = 3.50 1/s; k_ξ = 4 1/s, so the DCM error gain of the
//! commanded VRP is 1 + k_ξ b = 2.142 (2.17b); soles 0.22 × 0.12 m at y = ±0.1 m, so the
//! standing support polygon is x ∈ [−0.11, 0.11], y ∈ [−0.16, 0.16]; fade rates 0.05 m/s and
//! 0.5 m/s², dt = 1 ms.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod alloc_support;
mod controller_support;
mod finite_support;

use finite_support::non_finite_field;

use alloc_support::{bare_solve_allocations, counted};
use controller_support::{plan, standing_com, support, Loop, DT};
use dcm_walking_core::contact::DistributionMethod;
use dcm_walking_core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerState, GuardAction, PlanBuilder,
    PlanEvent, PlanReference, PlanRefusal, Setpoint, TickEvents,
};
use dcm_walking_core::guard::{
    EstimateContext, EstimateRejection, EstimateRejections, FeedbackMode, OutputCheck,
    OutputViolation,
};
use dcm_walking_core::plan::{Plan, SupportMode};
use dcm_walking_core::plant::{PlantParams, PlantState};
use dcm_walking_core::{Feet, FootContact, Side, Vec3, GRAVITY};
use proptest::prelude::*;
use proptest::test_runner::Config as ProptestConfig;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// b = √(Δz_vrp/g) \[s\] of the default configuration.
fn b() -> f64 {
    (ControllerConfig::default().vrp_height / GRAVITY).sqrt()
}

/// 1 + k_ξ b, the gain of the DCM error in the commanded VRP (2.17b).
fn vrp_gain() -> f64 {
    1.0 + ControllerConfig::default().k_xi * b()
}

/// The output guard, applied from outside to a published setpoint.
fn output_check(c: &Controller, sp: &Setpoint) -> Result<(), OutputViolation> {
    let d = &sp.desired;
    let cmd = &sp.command;
    let polygon = support(c, sp);
    c.config().output_limits.check(
        &OutputCheck {
            desired: [
                &d.com_position,
                &d.com_velocity,
                &d.dcm,
                &d.dcm_velocity,
                &d.vrp,
            ],
            vrp: &cmd.vrp,
            ecmp: &cmd.ecmp,
            contact_force: &sp.contact_wrench.force,
            distribution: &sp.distribution,
            phase: &d.phase,
            feet: Feet::new(&d.left_foot, &d.right_foot),
            support: &polygon,
        },
        c.distributor(),
    )
}

/// Everything observable of a controller except its estimate-rejection record (which is what
/// differs between a controller given a rejected estimate and one given none).
fn observable(c: &Controller) -> String {
    format!(
        "{:?} {:?} {:?} {:?} {} {} {:?} {} {}",
        c.state(),
        c.setpoint(),
        c.feedback(),
        c.distributor().stats(),
        c.stats().guard_interventions,
        c.stats().guard_holds,
        c.last_violation(),
        c.stats().stale_ticks,
        c.stats().distribution_errors,
    )
}

/// The estimate of a robot at rest with the CoM at `com` \[m\], at `time` \[s\].
fn rest(time: f64, com: Vec3) -> ComEstimate {
    ComEstimate {
        time,
        com_position: com,
        com_velocity: Vec3::zeros(),
    }
}

/// One closed-loop period in which the controller is given `estimate` (instead of the plant's
/// own measurement): the true state the tick saw, and the setpoint.
fn tick_with(lp: &mut Loop, estimate: Option<&ComEstimate>) -> (PlantState, Setpoint) {
    let truth = lp.plant.true_state();
    let setpoint = *lp.controller.tick(lp.now(), estimate);
    lp.advance(&setpoint);
    (truth, setpoint)
}

/// A small deterministic generator (xorshift64*), for "random" ticks that are the same on
/// every run.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// `plan` rotated by `yaw` about the origin and then moved by `shift` (z unchanged).
fn moved(plan: &Plan, yaw: f64, shift: Vec3) -> Plan {
    let (s, c) = yaw.sin_cos();
    let map = |p: Vec3| Vec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z) + shift;
    let mut out = plan.clone();
    out.initial_com = map(plan.initial_com);
    for f in &mut out.footsteps {
        f.position = map(f.position);
        f.yaw += yaw;
    }
    out
}

/// `walk.yaml` placed on the stance where `previous` (a walk.yaml-like plan) ends: turned by
/// its final heading, moved to the midpoint of its last two footholds.
fn next_walk(previous: &Plan) -> Plan {
    let n = previous.footsteps.len();
    let (l, r) = (&previous.footsteps[n - 2], &previous.footsteps[n - 1]);
    let mid = 0.5 * (l.position + r.position);
    moved(&plan("walk"), l.yaw, Vec3::new(mid.x, mid.y, 0.0))
}

/// The plan's duration \[s\] (sum of its footstep durations).
fn duration(plan: &Plan) -> f64 {
    plan.footsteps.iter().map(|f| f.duration).sum()
}

// ---------------------------------------------------------------------------------------------
// 1. Input guard
// ---------------------------------------------------------------------------------------------

#[test]
fn an_estimate_at_x_1e308_is_rejected_and_is_as_if_none_had_come() {
    // The issue: "A CoM estimate with finite but absurd values (x = 1e308) was accepted and
    // the node published non-finite VRPs". Every value below is finite; ‖x̂ − x_d‖ (or ‖x̂̇‖)
    // overflows to ∞ or is ~1e308 m, far above max_com_error = 0.25 m (max_com_speed = 2 m/s).
    // The speed is checked before the distance, so an estimate absurd in both counts as
    // too_fast. Twin B is given no estimate at all at those ticks: A must match it exactly.
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let mut a = Controller::new(config.clone()).expect("a");
    let mut b = Controller::new(config).expect("b");
    for i in 0..5u32 {
        let e = rest(f64::from(i) * DT, com);
        a.tick(e.time, Some(&e));
        b.tick(e.time, Some(&e));
    }
    let absurd = |p: Vec3, v: Vec3| ComEstimate {
        time: 0.005,
        com_position: p,
        com_velocity: v,
    };
    let z = Vec3::zeros();
    let cases = [
        (absurd(Vec3::new(1e308, 0.0, 0.8), z), "far_from_desired"),
        (
            absurd(Vec3::new(-1e308, 1e308, f64::MAX), z),
            "far_from_desired",
        ),
        (absurd(Vec3::new(0.0, 0.0, 1e300), z), "far_from_desired"),
        (absurd(com, Vec3::new(1e308, 0.0, 0.0)), "too_fast"),
        (
            absurd(Vec3::repeat(1e308), Vec3::repeat(f64::MAX)),
            "too_fast",
        ),
    ];
    let mut expected = EstimateRejections::default();
    for (i, (e, reason)) in cases.iter().enumerate() {
        let now = 0.005 + i as f64 * DT;
        let sa = *a.tick(now, Some(e));
        b.tick(now, None);
        match *reason {
            "far_from_desired" => expected.far_from_desired += 1,
            _ => expected.too_fast += 1,
        }
        assert_eq!(a.stats().estimate_rejections, expected, "case {i}: {e:?}");
        assert!(
            matches!(
                (a.last_rejection(), *reason),
                (
                    Some(EstimateRejection::FarFromDesired { .. }),
                    "far_from_desired"
                ) | (Some(EstimateRejection::TooFast { .. }), "too_fast")
            ),
            "case {i}: {:?}",
            a.last_rejection()
        );
        assert_eq!(non_finite_field(&sa), None, "case {i}");
        assert_eq!(sa.guard, GuardAction::Passed, "case {i}");
        assert_eq!(observable(&a), observable(&b), "case {i}");
    }
}

/// What an absurd estimate injected into a walk is, and the reason it must be rejected for.
fn absurd_estimate(kind: u64, good: &ComEstimate, now: f64) -> (ComEstimate, &'static str) {
    let mut e = *good;
    let reason = match kind {
        0 => {
            e.com_position.x = 1e308;
            "far_from_desired"
        }
        1 => {
            e.com_position = Vec3::new(-1e308, 1e308, f64::MAX);
            "far_from_desired"
        }
        2 => {
            // Finite and plausible-looking, but 0.3 m off the desired CoM.
            e.com_position.y += 0.3;
            "far_from_desired"
        }
        3 => {
            e.com_velocity.y = 1e308;
            "too_fast"
        }
        4 => {
            e.com_velocity = Vec3::new(3.0, 0.0, 0.0);
            "too_fast"
        }
        5 => {
            e.com_position.z = f64::NAN;
            "non_finite"
        }
        6 => {
            e.com_velocity.x = f64::NEG_INFINITY;
            "non_finite"
        }
        7 => {
            e.time = f64::NAN;
            "non_finite"
        }
        8 => {
            e.time = 1e308;
            "from_the_future"
        }
        9 => {
            e.time = now + 0.5;
            "from_the_future"
        }
        10 => {
            e.time = -1e308;
            "out_of_order"
        }
        _ => {
            e.time = now - 0.5;
            "out_of_order"
        }
    };
    (e, reason)
}

fn count(rejections: &mut EstimateRejections, reason: &str) {
    match reason {
        "non_finite" => rejections.non_finite += 1,
        "far_from_desired" => rejections.far_from_desired += 1,
        "far_from_support" => rejections.far_from_support += 1,
        "too_fast" => rejections.too_fast += 1,
        "out_of_order" => rejections.out_of_order += 1,
        "from_the_future" => rejections.from_the_future += 1,
        other => panic!("{other}"),
    }
}

#[test]
fn a_walk_with_absurd_estimates_at_random_ticks_publishes_finite_setpoints_and_finishes() {
    // Walk walk.yaml in the ideal closed loop; at 5 % of the ticks (chosen by a fixed-seed
    // generator) the plant's measurement is replaced by one of 12 absurd estimates (1e308,
    // f64::MAX, NaN, ±∞, 0.3 m off, 3 m/s, stamped 1e308 s or 0.5 s ahead, −1e308 s or 0.5 s
    // behind). Each must be rejected for its reason, and the controller must behave exactly
    // as twin B, which is given no estimate at those ticks: bitwise the same setpoints.
    let mut lp = Loop::ideal();
    let config = lp.controller.config().clone();
    let mut twin = Controller::new(config).expect("twin");
    let walk = plan("walk");
    for _ in 0..100 {
        let e = lp.estimate();
        let now = lp.now();
        twin.tick(now, Some(&e));
        tick_with(&mut lp, Some(&e));
    }
    let now = lp.now();
    lp.controller.submit_plan(&walk, 1, now).expect("walk");
    twin.submit_plan(&walk, 1, now).expect("walk");
    let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
    let mut expected = EstimateRejections::default();
    let mut events = Vec::new();
    let ticks = ((duration(&walk) + 0.5) / DT) as usize;
    for i in 0..ticks {
        let now = lp.now();
        let good = lp.estimate();
        let injected = rng.below(100) < 5;
        let (e, reason) = absurd_estimate(rng.below(12), &good, now);
        let sp = if injected {
            count(&mut expected, reason);
            twin.tick(now, None);
            tick_with(&mut lp, Some(&e)).1
        } else {
            twin.tick(now, Some(&good));
            tick_with(&mut lp, Some(&good)).1
        };
        assert_eq!(
            lp.controller.stats().estimate_rejections,
            expected,
            "tick {i}: {e:?} must be rejected as {reason}"
        );
        if let Some(field) = non_finite_field(&sp) {
            panic!("tick {i}: published a non-finite {field}");
        }
        assert_eq!(
            observable(&lp.controller),
            observable(&twin),
            "tick {i}: a rejected estimate is as if none had come"
        );
        // The twin's setpoint (events included) is the same: compared above.
        events.extend(sp.events.iter());
    }
    eprintln!("absurd estimates rejected: {expected:?}");
    assert!(
        expected
            .by_reason()
            .iter()
            .all(|&(reason, n)| n > 0 || reason == "far_from_support"),
        "every kind was injected: {expected:?}"
    );
    assert_eq!(
        events,
        [
            PlanEvent::Started { plan_id: 1 },
            PlanEvent::Finished { plan_id: 1 }
        ]
    );
    assert_eq!(lp.controller.state(), ControllerState::Standing);
    assert_eq!(lp.controller.stats().guard_interventions, 0);
    assert_eq!(lp.controller.stats().faults, 0);
}

#[test]
fn each_rejection_reason_is_counted_through_the_tick() {
    // Standing at rest; the polygon is x ∈ [−0.11, 0.11], y ∈ [−0.16, 0.16] around the desired
    // CoM (0, 0, 0.8). With the default max_support_distance (0.25 m) no estimate within
    // max_com_error (0.25 m) of the desired CoM can be 0.25 m outside that polygon (at most
    // 0.25 − 0.11 = 0.14 m), so this controller uses max_support_distance = 0.05 m. Each
    // estimate is given to A while B gets none: a rejected one must change nothing but the
    // rejection record. Then estimates on the accepting side of each bound are used.
    let mut config = ControllerConfig::default();
    config.estimate_limits.max_support_distance = 0.05;
    let limits = config.estimate_limits;
    let com = standing_com(&config);
    let mut a = Controller::new(config.clone()).expect("a");
    let mut b = Controller::new(config).expect("b");
    let mut now = 0.0;
    let first = rest(now, com);
    a.tick(now, Some(&first));
    b.tick(now, Some(&first));
    let mut last_used = now;
    let mut expected = EstimateRejections::default();
    // (reason, the estimate from (now, last used time, standing CoM), the rejection expected)
    type Make = fn(f64, f64, Vec3) -> ComEstimate;
    type Is = fn(&EstimateRejection) -> bool;
    let cases: [(&str, Make, Is); 9] = [
        (
            "non_finite",
            |now, _, com| ComEstimate {
                com_position: Vec3::new(f64::NAN, 0.0, com.z),
                ..rest(now, com)
            },
            |r| {
                *r == EstimateRejection::NonFinite {
                    field: "com_position",
                }
            },
        ),
        (
            "non_finite",
            |now, _, com| ComEstimate {
                com_velocity: Vec3::new(0.0, f64::INFINITY, 0.0),
                ..rest(now, com)
            },
            |r| {
                *r == EstimateRejection::NonFinite {
                    field: "com_velocity",
                }
            },
        ),
        (
            "non_finite",
            |_, _, com| rest(f64::NAN, com),
            |r| *r == EstimateRejection::NonFinite { field: "time" },
        ),
        // 0.26 m from x_d (also 0.15 m outside the polygon: the distance is checked first).
        (
            "far_from_desired",
            |now, _, com| rest(now, com + Vec3::new(0.26, 0.0, 0.0)),
            |r| {
                matches!(r, EstimateRejection::FarFromDesired { distance, limit }
                    if (distance - 0.26).abs() < 1e-12 && *limit == 0.25)
            },
        ),
        // 0.2 m from x_d (allowed), 0.2 − 0.11 = 0.09 m outside the polygon (limit 0.05 m).
        (
            "far_from_support",
            |now, _, com| rest(now, com + Vec3::new(0.2, 0.0, 0.0)),
            |r| {
                matches!(r, EstimateRejection::FarFromSupport { distance, limit }
                    if (distance - 0.09).abs() < 1e-12 && *limit == 0.05)
            },
        ),
        // ‖(1.5, 1.5, 0)‖ = 2.121 m/s > 2 m/s.
        (
            "too_fast",
            |now, _, com| ComEstimate {
                com_velocity: Vec3::new(1.5, 1.5, 0.0),
                ..rest(now, com)
            },
            |r| {
                matches!(r, EstimateRejection::TooFast { speed, limit }
                    if (speed - 1.5 * 2f64.sqrt()).abs() < 1e-12 && *limit == 2.0)
            },
        ),
        // 1 µs before the last estimate used.
        (
            "out_of_order",
            |_, last, com| rest(last - 1e-6, com),
            |r| matches!(r, EstimateRejection::OutOfOrder { .. }),
        ),
        // 5.1 ms ahead of the tick (tolerance 5 ms).
        (
            "from_the_future",
            |now, _, com| rest(now + 0.0051, com),
            |r| {
                matches!(r, EstimateRejection::FromTheFuture { ahead, tolerance }
                    if (ahead - 0.0051).abs() < 1e-12 && *tolerance == 0.005)
            },
        ),
        // Non-finite beats every other rule.
        (
            "non_finite",
            |_, last, _| rest(last - 1.0, Vec3::new(1e308, f64::NAN, 0.0)),
            |r| matches!(r, EstimateRejection::NonFinite { .. }),
        ),
    ];
    for (i, (reason, make, is)) in cases.iter().enumerate() {
        now += DT;
        let e = make(now, last_used, com);
        a.tick(now, Some(&e));
        b.tick(now, None);
        count(&mut expected, reason);
        assert_eq!(
            a.stats().estimate_rejections,
            expected,
            "case {i} ({reason})"
        );
        let got = a.last_rejection().expect("a rejection");
        assert!(is(got), "case {i} ({reason}): {got:?}");
        if *reason == "out_of_order" {
            assert_eq!(
                *got,
                EstimateRejection::OutOfOrder {
                    time: last_used - 1e-6,
                    last: last_used
                }
            );
        }
        assert_eq!(observable(&a), observable(&b), "case {i} ({reason})");
    }
    assert_eq!(expected.total(), 9);
    // On the accepting side of each bound: used (A and B given the same estimate stay equal),
    // and nothing more is counted. 0.15 m ahead is 0.04 m outside the polygon (≤ 0.05 m);
    // 0.249 m up is 0.249 m from x_d (≤ 0.25 m) and horizontally on it; 1.98 m/s (≤ 2 m/s);
    // 4.9 ms ahead of the tick (≤ 5 ms).
    let accepted = [
        rest(now + DT, com + Vec3::new(0.15, 0.0, 0.0)),
        rest(now + 2.0 * DT, com + Vec3::new(0.0, 0.0, 0.249)),
        ComEstimate {
            com_velocity: Vec3::new(1.4, 1.4, 0.0),
            ..rest(now + 3.0 * DT, com)
        },
        rest(now + 4.0 * DT + 0.0049, com),
    ];
    for (i, e) in accepted.iter().enumerate() {
        now += DT;
        a.tick(now, Some(e));
        b.tick(now, Some(e));
        assert_eq!(observable(&a), observable(&b), "boundary {i}");
        assert_eq!(
            a.stats().estimate_rejections,
            expected,
            "boundary {i}: {e:?}"
        );
        last_used = e.time;
        assert!(
            (a.setpoint().estimate_age - (now - last_used)).abs() < 1e-15,
            "boundary {i}: the estimate is used"
        );
    }
    // The estimate 4.9 ms ahead is now the last used: one stamped before it, though after the
    // tick before, is out of order.
    now += DT;
    a.tick(now, Some(&rest(now, com)));
    expected.out_of_order += 1;
    assert_eq!(a.stats().estimate_rejections, expected);
    assert!(
        a.setpoint().estimate_age < 0.0,
        "the future estimate is in use"
    );
    // The input guard's verdict is that of EstimateLimits::check in the tick's context.
    let sp = *a.setpoint();
    let polygon = support(&a, &sp);
    let at = EstimateContext {
        now,
        last_used: Some(last_used),
        desired_com: &sp.desired.com_position,
        support: &polygon,
    };
    assert!(limits
        .check(now, &com, &Vec3::zeros(), &at)
        .is_err_and(|r| matches!(r, EstimateRejection::OutOfOrder { .. })));
}

/// How an estimate of the plant is corrupted at one tick of the property test.
#[derive(Clone, Debug)]
enum Corruption {
    /// Added to the position \[m\] and the velocity \[m/s\]: within or beyond the limits.
    Offset([f64; 3], [f64; 3]),
    /// One position component replaced.
    Position(usize, f64),
    /// One velocity component replaced.
    Velocity(usize, f64),
    /// Added to the time stamp \[s\] (out of order, within or beyond the future tolerance).
    Shift(f64),
    /// The time stamp replaced.
    Time(f64),
    /// The last estimate given is given again (same stamp: stale, not out of order).
    Repeat,
    /// No estimate for this many ticks (the fault mode for more than 50).
    Outage(usize),
}

fn absurd_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(1e308),
        Just(-1e308),
        Just(f64::MIN_POSITIVE),
        any::<f64>(),
        -1e3..1e3f64,
        -1.0..1.0f64,
    ]
}

fn corruption() -> impl Strategy<Value = Corruption> {
    prop_oneof![
        3 => (
            prop::array::uniform3(-0.3..0.3f64),
            prop::array::uniform3(-2.5..2.5f64)
        )
            .prop_map(|(dx, dv)| Corruption::Offset(dx, dv)),
        2 => (0..3usize, absurd_f64()).prop_map(|(i, v)| Corruption::Position(i, v)),
        2 => (0..3usize, absurd_f64()).prop_map(|(i, v)| Corruption::Velocity(i, v)),
        2 => prop_oneof![
            Just(-1e308),
            -1.0..-1e-6f64,
            0.0..0.0049f64,
            0.0051..1.0f64,
            Just(1e308)
        ]
        .prop_map(Corruption::Shift),
        1 => absurd_f64().prop_map(Corruption::Time),
        1 => Just(Corruption::Repeat),
        1 => (1..300usize).prop_map(Corruption::Outage),
    ]
}

/// Applies `c` to the plant's estimate `good`; `last` is the last estimate given.
fn corrupt(c: &Corruption, good: &ComEstimate, last: &ComEstimate) -> ComEstimate {
    let mut e = *good;
    match *c {
        Corruption::Offset(dx, dv) => {
            e.com_position += Vec3::from(dx);
            e.com_velocity += Vec3::from(dv);
        }
        Corruption::Position(i, v) => e.com_position[i] = v,
        Corruption::Velocity(i, v) => e.com_velocity[i] = v,
        Corruption::Shift(dt) => e.time += dt,
        Corruption::Time(t) => e.time = t,
        Corruption::Repeat => e = *last,
        Corruption::Outage(_) => {}
    }
    e
}

/// The setpoint fields the output guard's `Held` overwrites with the current tick's.
fn without_tick_fields(sp: &Setpoint) -> Setpoint {
    Setpoint {
        time: 0.0,
        state: ControllerState::Standing,
        estimate_age: 0.0,
        estimate_stale: false,
        guard: GuardAction::Passed,
        events: TickEvents::NONE,
        ..*sp
    }
}

/// The property of the proptest below, for one sequence of corrupted estimates.
fn random_estimates_during_a_walk(events: &[(usize, Corruption)]) -> Result<(), TestCaseError> {
    let mut lp = Loop::ideal();
    let walk = plan("walk");
    let mut last_given = lp.estimate();
    for _ in 0..50 {
        last_given = lp.estimate();
        tick_with(&mut lp, Some(&last_given));
    }
    let mut last_used = Some(last_given.time);
    lp.controller
        .submit_plan(&walk, 1, lp.now())
        .expect("walk accepted");
    let limits = lp.controller.config().estimate_limits;
    let ticks = ((duration(&walk) + 0.3) / DT) as usize;
    let mut by_tick: Vec<Option<&Corruption>> = vec![None; ticks];
    for (i, c) in events {
        if let Some(slot) = by_tick.get_mut(*i) {
            *slot = Some(c);
        }
    }
    let mut outage_until = 0;
    let mut mirror = lp.controller.stats().estimate_rejections;
    let (mut replaced, mut held) = (0u64, 0u64);
    let mut last_published: Option<Setpoint> = None;
    let mut finished = false;
    for (i, corruption) in by_tick.iter().enumerate() {
        let now = lp.now();
        let good = lp.estimate();
        if let Some(Corruption::Outage(n)) = corruption {
            outage_until = i + n;
        }
        let given = if i < outage_until {
            None
        } else {
            Some(corruption.map_or(good, |c| corrupt(c, &good, &last_given)))
        };
        if let Some(e) = given {
            last_given = e;
        }
        let before = lp.controller.stats().estimate_rejections;
        let (_, sp) = tick_with(&mut lp, given.as_ref());
        let after = lp.controller.stats().estimate_rejections;
        finished |= sp
            .events
            .iter()
            .any(|event| event == PlanEvent::Finished { plan_id: 1 });
        // All outputs finite.
        if let Some(field) = non_finite_field(&sp) {
            return Err(TestCaseError::fail(format!(
                "tick {i}: non-finite {field} (estimate {given:?})"
            )));
        }
        // The input guard's verdict is EstimateLimits::check in the tick's context (desired
        // CoM and support of the tick, last estimate used); a Held setpoint carries an older
        // desired state, so there only the count is checked.
        if let Some(e) = given {
            let rejected = after.total() == before.total() + 1;
            prop_assert!(after.total() - before.total() <= 1);
            if sp.guard != GuardAction::Held {
                let polygon = support(&lp.controller, &sp);
                let at = EstimateContext {
                    now,
                    last_used,
                    desired_com: &sp.desired.com_position,
                    support: &polygon,
                };
                let verdict = limits.check(e.time, &e.com_position, &e.com_velocity, &at);
                prop_assert_eq!(verdict.is_err(), rejected, "tick {}: {:?}", i, verdict);
                if let Err(r) = verdict {
                    mirror.record(&r);
                    prop_assert_eq!(lp.controller.last_rejection(), Some(&r));
                    prop_assert_eq!(after, mirror, "tick {}", i);
                }
            }
            mirror = after;
            if !rejected {
                last_used = Some(e.time);
            }
        }
        // The output guard: what was published passed it, or says what replaced it.
        match sp.guard {
            GuardAction::Passed | GuardAction::Clamped | GuardAction::FeedForward => {
                let verdict = output_check(&lp.controller, &sp);
                prop_assert!(
                    verdict.is_ok(),
                    "tick {}: {:?} published: {:?}",
                    i,
                    sp.guard,
                    verdict
                );
                if sp.guard == GuardAction::Clamped {
                    let sd = support(&lp.controller, &sp).signed_distance(&sp.command.ecmp);
                    prop_assert!(
                        sd.abs() <= 1e-9,
                        "tick {}: clamped eCMP {} m off the boundary",
                        i,
                        sd
                    );
                }
                last_published = Some(sp);
            }
            GuardAction::Held => {
                held += 1;
                let previous = last_published.expect("a setpoint passed before");
                prop_assert_eq!(
                    format!("{:?}", without_tick_fields(&sp)),
                    format!("{:?}", without_tick_fields(&previous))
                );
            }
        }
        if sp.guard != GuardAction::Passed {
            replaced += 1;
        }
    }
    prop_assert_eq!(lp.controller.stats().guard_interventions, replaced);
    prop_assert_eq!(lp.controller.stats().guard_holds, held);
    // The walk ends by time whatever the estimates were.
    prop_assert!(finished, "the walk did not finish");
    prop_assert_eq!(lp.controller.state(), ControllerState::Standing);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random corrupted estimates (absurd, huge, NaN, ±∞, offset within and beyond the limits,
    /// out of order, from the future, repeated, missing for up to 0.3 s) at up to 300 random
    /// ticks of a walk of walk.yaml (7.5 s): every setpoint is finite, and passes the output
    /// guard or is a replacement that says so; every estimate's verdict is the input guard's.
    #[test]
    fn random_estimates_never_reach_the_outputs_unchecked(
        events in prop::collection::vec((0..7500usize, corruption()), 0..300)
    ) {
        random_estimates_during_a_walk(&events)?;
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Output guard
// ---------------------------------------------------------------------------------------------

#[test]
fn an_accepted_estimate_that_pushes_the_ecmp_out_of_the_support_is_clamped_onto_it() {
    // Standing at rest (ξ_d = x_d, ξ̇_d = 0), an estimate at rest offset by Δ from the desired
    // CoM gives by (2.17b) the commanded VRP r_d + (1 + k_ξ b)Δ: with Δ = 0.1 m forward the
    // eCMP is at x = 2.142 · 0.1 = 0.214 m, 0.104 m beyond the toe edges (x = 0.11 m) — more
    // than the margin 0.01 m — while the estimate itself is within max_com_error (0.1 < 0.25)
    // and inside the polygon: accepted. The guard must move the eCMP to the nearest point of
    // the polygon, (0.11, 0, 0) (signed distance 0), recompute the force for it
    // ((m/b²)(x̂ − r_ecmp), (2.8)) and publish that as Clamped. Δ = (0.1, 0.1) sends the eCMP
    // past the corner (0.11, 0.16): clamped onto the corner; Δ = (−0.09, −0.02) past the heel
    // edges, onto (−0.11, −0.0428). Δ = (0.11 + 0.0099)/2.142 = 0.05598 m puts the eCMP
    // 0.0099 m outside: within the margin, passed unchanged.
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let gain = vrp_gain();
    let stiffness = config.mass / (b() * b());
    let mut c = Controller::new(config.clone()).expect("controller");
    let mut now = 0.0;
    c.tick(now, Some(&rest(now, com)));
    let margin = config.output_limits.vrp_margin;
    let cases = [
        (Vec3::new(0.1, 0.0, 0.0), Some(Vec3::new(0.11, 0.0, 0.0))),
        (Vec3::new(0.1, 0.1, 0.0), Some(Vec3::new(0.11, 0.16, 0.0))),
        (
            Vec3::new(-0.09, -0.02, 0.0),
            Some(Vec3::new(-0.11, -0.02 * gain, 0.0)),
        ),
        // Just inside the margin: (0.11 + 0.0099)/2.142 = 0.05598 m.
        (Vec3::new((0.11 + 0.99 * margin) / gain, 0.0, 0.0), None),
    ];
    let mut interventions = 0;
    for (i, (offset, clamped)) in cases.iter().enumerate() {
        now += DT;
        let e = rest(now, com + offset);
        let sp = *c.tick(now, Some(&e));
        assert_eq!(
            c.stats().estimate_rejections.total(),
            0,
            "case {i}: accepted"
        );
        let unclamped = com + offset * gain - Vec3::new(0.0, 0.0, config.vrp_height);
        let polygon = support(&c, &sp);
        match clamped {
            Some(expected) => {
                interventions += 1;
                assert_eq!(sp.guard, GuardAction::Clamped, "case {i}");
                let outside = -polygon.signed_distance(&unclamped);
                assert!(
                    outside > margin,
                    "case {i}: the law's eCMP is {outside} m out"
                );
                assert!(
                    matches!(c.last_violation(),
                        Some(OutputViolation::EcmpOutsideSupport { distance, .. })
                            if (distance - outside).abs() < 1e-12),
                    "case {i}: {:?}",
                    c.last_violation()
                );
                let sd = polygon.signed_distance(&sp.command.ecmp);
                assert!(
                    sd.abs() <= 1e-9,
                    "case {i}: clamped eCMP {sd:e} m off the boundary"
                );
                assert!(
                    (sp.command.ecmp - expected).norm() < 1e-12,
                    "case {i}: eCMP {:?}",
                    sp.command.ecmp
                );
                assert!(
                    (sp.command.vrp - sp.command.ecmp - Vec3::new(0.0, 0.0, 0.8)).norm() < 1e-12
                );
                let force = (e.com_position - sp.command.ecmp) * stiffness;
                assert!((sp.contact_wrench.force - force).norm() < 1e-9, "case {i}");
                // The measured DCM and its error are still those of the estimate.
                assert!((sp.command.dcm - e.com_position).norm() < 1e-15);
                // What was published passes the guard, and the feet realise it.
                assert_eq!(output_check(&c, &sp), Ok(()), "case {i}");
                let realised =
                    sp.distribution.feet.left.world.force + sp.distribution.feet.right.world.force;
                assert!((realised - force).norm() < 1e-6, "case {i}: {realised:?}");
            }
            None => {
                assert_eq!(sp.guard, GuardAction::Passed, "case {i}");
                let outside = -polygon.signed_distance(&sp.command.ecmp);
                assert!(outside > 0.0 && outside <= margin, "case {i}: {outside} m");
                assert!((sp.command.ecmp - unclamped).norm() < 1e-12);
            }
        }
        assert_eq!(c.stats().guard_interventions, interventions, "case {i}");
    }
    assert_eq!(c.stats().guard_holds, 0);
}

/// Walks `plan` in the ideal closed loop from 0.3 s of standing to 1 s after its end; returns
/// (guard interventions, the distinct violations seen, the smallest signed distance of the
/// published eCMP to the support polygon \[m\] (negative: outside)).
fn guard_record(plan: &Plan) -> (u64, Vec<String>, f64) {
    let mut lp = Loop::ideal();
    lp.run(0.3);
    lp.controller
        .submit_plan(plan, 1, lp.now())
        .expect("plan accepted");
    let mut violations = Vec::new();
    let mut closest = f64::INFINITY;
    let mut seen = None;
    for _ in 0..((duration(plan) + 1.0) / DT) as usize {
        let (_, sp) = lp.tick();
        closest = closest.min(support(&lp.controller, &sp).signed_distance(&sp.command.ecmp));
        let v = lp.controller.last_violation().copied();
        if v != seen {
            violations.push(format!("t = {:.3} s: {v:?} ({:?})", sp.time, sp.guard));
            seen = v;
        }
    }
    assert_eq!(lp.controller.state(), ControllerState::Standing);
    // Nor is a nominal error ever reported beyond the support (F6), heel and toe points on the
    // sole edges included: the output guard's margin covers its millimetres.
    assert_eq!(lp.controller.stats().beyond_support_ticks, 0);
    (
        lp.controller.stats().guard_interventions,
        violations,
        closest,
    )
}

#[test]
fn the_example_walks_in_ideal_closed_loop_need_no_guard_intervention() {
    // Every example plan the controller accepts (config/plans/single_seed.yaml uses
    // `start: seed` and is refused), plus the single-support rest variant of walk.yaml and
    // heel_to_toe with its heel / toe points on the sole edges (line contacts). The planned VRP
    // stays in the support (on the edge hull for the line contacts, which the DS cubic can
    // leave slightly, tests/controller.rs) and the DCM error of the ideal loop is ≤ 3e-4 m, so
    // the commanded eCMP is within 2.142 · 3e-4 = 6e-4 m of the planned one: inside the 0.01 m
    // margin. Measured (signed distance of the eCMP to the polygon boundary, smallest over the
    // walk): walk 0.060 m, double 0.060 m, heel_to_toe 0.029 m, single support 0.060 m inside;
    // heel_to_toe on the edges 1.5e-3 m outside (within the margin). 0 interventions in all.
    let mut c = Controller::new(ControllerConfig::default()).expect("controller");
    c.tick(0.0, Some(&rest(0.0, standing_com(c.config()))));
    let refused = c
        .submit_plan(&plan("single_seed"), 1, 0.0)
        .expect_err("seed start");
    assert_eq!(refused, PlanRefusal::SeedStart);
    let mut single = plan("walk");
    single.support = SupportMode::Single;
    single.footsteps.truncate(5);
    let mut edges = plan("heel_to_toe");
    edges.heel_offset = 0.11;
    edges.toe_offset = 0.11;
    let cases = [
        ("walk", plan("walk")),
        ("double", plan("double")),
        ("heel_to_toe", plan("heel_to_toe")),
        ("walk as single support", single),
        ("heel_to_toe on the sole edges", edges),
    ];
    let mut report = Vec::new();
    for (name, p) in &cases {
        let (n, violations, closest) = guard_record(p);
        eprintln!("{name}: {n} guard interventions, eCMP closest to the boundary {closest:e} m");
        for v in &violations {
            eprintln!("    {v}");
        }
        report.push((name, n, violations));
    }
    for (name, n, violations) in &report {
        assert_eq!(*n, 0, "{name}: {violations:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Fault mode
// ---------------------------------------------------------------------------------------------

/// One tick of a fault episode.
#[derive(Clone, Copy, Debug)]
struct Tick {
    truth: PlantState,
    sp: Setpoint,
    /// The estimate the controller holds (the last one given; all are accepted here).
    used: ComEstimate,
    /// An estimate was given at this tick.
    fed: bool,
}

/// Walks walk.yaml in a closed loop with `params`, giving no estimate from `outage.0` to
/// `outage.1` seconds after the submission; returns every tick from the submission to 1 s
/// after the walk's end, and the loop.
fn fault_episode(params: PlantParams, outage: (f64, f64)) -> (Vec<Tick>, Loop) {
    let config = ControllerConfig::default();
    let mut lp = Loop::new(config, params);
    lp.run(0.3);
    let walk = plan("walk");
    lp.controller
        .submit_plan(&walk, 1, lp.now())
        .expect("walk accepted");
    let t0 = lp.now();
    let mut used = lp.estimate();
    let mut ticks = Vec::new();
    for _ in 0..((duration(&walk) + 1.0) / DT) as usize {
        let t = lp.now() - t0;
        let fed = t < outage.0 || t >= outage.1;
        let e = lp.estimate();
        if fed {
            used = e;
        }
        let (truth, sp) = tick_with(&mut lp, fed.then_some(&e));
        ticks.push(Tick {
            truth,
            sp,
            used,
            fed,
        });
    }
    assert_eq!(lp.controller.state(), ControllerState::Standing);
    assert_eq!(lp.controller.stats().estimate_rejections.total(), 0);
    (ticks, lp)
}

/// Ticks a fade of `distance` takes at `rate` per second with steps of DT: it reaches zero on
/// the tick where what is left is at most one step.
fn fade_ticks(distance: f64, rate: f64) -> usize {
    (distance / (rate * DT)).ceil() as usize
}

/// The checks of a fault episode common to the ideal and the noisy estimator; returns
/// (index of the first Fault tick, of the first fed tick after the outage, of the first
/// Closed tick after it).
fn check_fault_episode(ticks: &[Tick], lp: &Loop, label: &str) -> (usize, usize, usize) {
    let config = lp.controller.config();
    let (k, b) = (config.k_xi, b());
    let gain = vrp_gain();
    let rates = config.fade;
    let step_bound = rates.vrp_step_bound(k, b, DT);
    let max_age = config.max_estimate_age;
    let xi = |x: &Vec3, v: &Vec3| x + v * b;
    let off = ticks.iter().position(|t| !t.fed).expect("an outage");
    let back = off
        + ticks[off..]
            .iter()
            .position(|t| t.fed)
            .expect("estimates back");
    let fault = ticks
        .iter()
        .position(|t| t.sp.feedback == FeedbackMode::Fault)
        .expect("fault");
    let closed = back
        + ticks[back..]
            .iter()
            .position(|t| t.sp.feedback == FeedbackMode::Closed)
            .expect("closed again");

    // (a) Closed until the estimate is older than max_estimate_age, Fault from the first tick
    // it is (the same tick: no delay, no hysteresis), for the rest of the outage.
    for (i, t) in ticks.iter().enumerate().take(back) {
        let stale = t.sp.estimate_age > max_age;
        assert_eq!(t.sp.estimate_stale, stale, "{label}: tick {i}");
        let expected = if stale {
            FeedbackMode::Fault
        } else {
            FeedbackMode::Closed
        };
        assert_eq!(
            t.sp.feedback, expected,
            "{label}: tick {i} (age {})",
            t.sp.estimate_age
        );
    }
    assert!(fault > off && ticks[fault - 1].sp.estimate_age <= max_age);
    assert_eq!(lp.controller.stats().stale_ticks, (back - fault) as u64);

    // (b) Feed-forward: the offsets fed at the last Closed tick, x̂ − x_d and x̂̇ − ẋ_d of the
    // held estimate, fade to zero at the rates; from the tick they reach it on, the tracking
    // law is fed the desired state and its VRP (2.17a) is the planned one, r_d = ξ_d − b ξ̇_d,
    // up to rounding: |r_cmd − r_d| ≤ 1e-12 m.
    let last = &ticks[fault - 1];
    let dx = (last.used.com_position - last.sp.desired.com_position).norm();
    let dv = (last.used.com_velocity - last.sp.desired.com_velocity).norm();
    let n_fade = fade_ticks(dx, rates.position_rate).max(fade_ticks(dv, rates.velocity_rate));
    let feed_forward = fault
        + ticks[fault..back]
            .iter()
            .position(|t| (t.sp.command.vrp - t.sp.desired.vrp).norm() <= 1e-12)
            .expect("the commanded VRP reaches the planned one");
    eprintln!(
        "{label}: at the fault, offsets {dx:.4} m and {dv:.4} m/s: fade of {n_fade} ticks, \
         feed-forward {} ticks after the fault",
        feed_forward - fault + 1
    );
    assert!(n_fade > 50, "{label}: the fade must be visible");
    assert!(
        (feed_forward - fault + 1).abs_diff(n_fade) <= 1,
        "{label}: feed-forward after {} ticks, the fade takes {n_fade}",
        feed_forward - fault + 1
    );
    for (i, t) in ticks.iter().enumerate().take(back).skip(feed_forward) {
        assert!(
            (t.sp.command.vrp - t.sp.desired.vrp).norm() <= 1e-12,
            "{label}: tick {i}"
        );
        assert!(
            (t.sp.command.dcm - t.sp.desired.dcm).norm() <= 1e-12,
            "{label}: tick {i}"
        );
    }
    assert!(
        back > feed_forward + 50,
        "{label}: the outage outlasts the fade"
    );

    // (c) The per-tick change of the commanded VRP. With r_cmd = (1 + k_ξ b) ξ_fed − k_ξ b ξ_d
    // − b ξ̇_d (2.17a) and r_d = ξ_d − b ξ̇_d, D = r_cmd − r_d = (1 + k_ξ b)(ξ_fed − ξ_d)
    // exactly, ξ_fed = x_fed + b ẋ_fed the DCM of the state fed to the law. That state is
    // (x_d + Δx, ẋ_d + Δẋ), and x_d + b ẋ_d = ξ_d (the desired CoM solves (2.9)), so
    // ξ_fed − ξ_d = Δx + b Δẋ and ΔD = (1 + k_ξ b)(δΔx + b δΔẋ) per tick. The offsets change
    // by a fade step (‖δΔx‖ ≤ r_x dt, ‖δΔẋ‖ ≤ r_v dt: at most vrp_step_bound in D) and, where
    // they follow the estimate (Closed; Recovering after its first tick), by its motion
    // relative to the plan, δ(ξ̂ − ξ_d). Hence per tick
    //   |Δr_cmd − Δr_d| ≤ vrp_step_bound + (1 + k_ξ b) |δ(ξ̂ − ξ_d)| (+ rounding),
    // and in Fault, where the offsets ignore the estimate, ≤ vrp_step_bound alone.
    for (i, t) in ticks.iter().enumerate() {
        let d = &t.sp.desired;
        assert!(
            (xi(&d.com_position, &d.com_velocity) - d.dcm).norm() < 1e-12,
            "tick {i}"
        );
        assert!(
            (d.dcm - d.dcm_velocity * b - d.vrp).norm() < 1e-12,
            "tick {i}"
        );
        assert_eq!(t.sp.guard, GuardAction::Passed, "{label}: tick {i}");
    }
    // Fading back in, the gap (g_x, g_v) opened at the first fresh tick (the offsets at the
    // last Fault tick are zero: the fade out completed, see (b)) shrinks by ‖g‖ dt / T per
    // tick: (F4) replaces vrp_step_bound there.
    let first = &ticks[back];
    let gx = (first.used.com_position - first.sp.desired.com_position).norm();
    let gv = (first.used.com_velocity - first.sp.desired.com_velocity).norm();
    let recovery_bound = rates.recovery_vrp_step_bound(gx, gv, k, b, DT);
    let (mut worst_fault, mut worst_recovery, mut worst_all): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for i in 1..ticks.len() {
        let (p, t) = (&ticks[i - 1], &ticks[i]);
        let step =
            ((t.sp.command.vrp - t.sp.desired.vrp) - (p.sp.command.vrp - p.sp.desired.vrp)).norm();
        let motion = (xi(&t.used.com_position, &t.used.com_velocity) - t.sp.desired.dcm)
            - (xi(&p.used.com_position, &p.used.com_velocity) - p.sp.desired.dcm);
        let fade_bound = if t.sp.feedback == FeedbackMode::Recovering
            || p.sp.feedback == FeedbackMode::Recovering
        {
            recovery_bound
        } else {
            step_bound
        };
        let bound = fade_bound + gain * motion.norm() + 1e-12;
        assert!(
            step <= bound,
            "{label}: tick {i} ({:?} → {:?}): the commanded VRP moves {step:e} m off the plan's \
             motion, bound {bound:e} m",
            p.sp.feedback,
            t.sp.feedback
        );
        worst_all = worst_all.max(step / bound);
        match (p.sp.feedback, t.sp.feedback) {
            (_, FeedbackMode::Fault) => {
                assert!(
                    step <= step_bound + 1e-12,
                    "{label}: tick {i}: fade step {step:e} m"
                );
                worst_fault = worst_fault.max(step / step_bound);
            }
            (FeedbackMode::Closed, FeedbackMode::Closed) => {
                // The offsets are the estimate's: ΔD = (1 + k_ξ b) δ(ξ̂ − ξ_d) exactly.
                let exact = ((t.sp.command.vrp - t.sp.desired.vrp)
                    - (p.sp.command.vrp - p.sp.desired.vrp))
                    - motion * gain;
                assert!(exact.norm() < 1e-12, "{label}: tick {i}: {exact:?}");
            }
            _ => worst_recovery = worst_recovery.max(step / (bound - 1e-12)),
        }
    }
    eprintln!(
        "{label}: VRP step bound {step_bound:e} m per tick; largest step / bound: fault {:.3}, \
         recovery {:.3}, overall {:.3}",
        worst_fault, worst_recovery, worst_all
    );
    // Not vacuous: while both offsets fade (the velocity one for ~100 ticks here) each moves by
    // its full step, so the VRP moves by at least (1 + k_ξ b)(b r_v − r_x) dt, whatever their
    // directions: a ratio of at least (b r_v − r_x)/(r_x + b r_v) = 0.48 to the bound.
    let floor = (b * rates.velocity_rate - rates.position_rate)
        / (rates.position_rate + b * rates.velocity_rate);
    assert!(
        worst_fault >= floor - 1e-9,
        "{label}: {worst_fault} < {floor}"
    );

    // (d) Recovery. The offsets fed at the last Fault tick are zero (the fade completed); the
    // first fresh estimate opens the gap g₀ = (0 − (x̂ − x_d), 0 − (x̂̇ − ẋ_d)) between them
    // and the estimate's, which then shrinks linearly to zero over recovery_time T while the
    // offsets follow the estimate (F4): Closed on the n-th fresh tick, n = T/dt (±1 for the
    // rounding of dt), with D = (1 + k_ξ b)(ξ̂ − ξ_d + g_x,i + b g_v,i),
    // |g_x,i| ≤ |g_x| max(1 − (i + 1) dt/T, 0) (the same for g_v) on the i-th Recovering tick.
    let n_rec = (rates.recovery_time / DT).round() as usize;
    let n_old = fade_ticks(gx, rates.position_rate).max(fade_ticks(gv, rates.velocity_rate));
    eprintln!(
        "{label}: estimates back with offsets {gx:.4} m, {gv:.4} m/s: {n_rec} ticks to fade \
         in (at the fade-out rates: {n_old}); Closed on fresh tick {}",
        closed - back + 1
    );
    assert!(
        (closed - back + 1).abs_diff(n_rec) <= 1,
        "{label}: Closed on fresh tick {}, the fade-in takes {n_rec}",
        closed - back + 1
    );
    for (j, t) in ticks[back..closed].iter().enumerate() {
        assert_eq!(
            t.sp.feedback,
            FeedbackMode::Recovering,
            "{label}: tick {}",
            back + j
        );
        let left = (1.0 - (j as f64 + 1.0) * DT / rates.recovery_time).max(0.0);
        let gap = (gx + b * gv) * left;
        let fed_gap = (t.sp.command.vrp - t.sp.desired.vrp) / gain
            - (xi(&t.used.com_position, &t.used.com_velocity) - t.sp.desired.dcm);
        assert!(
            fed_gap.norm() <= gap + 1e-9,
            "{label}: recovering tick {j}: gap {:e} m, bound {gap:e} m",
            fed_gap.norm()
        );
    }
    for (i, t) in ticks.iter().enumerate().skip(closed) {
        assert_eq!(t.sp.feedback, FeedbackMode::Closed, "{label}: tick {i}");
    }
    assert_eq!(
        (
            lp.controller.stats().faults,
            lp.controller.stats().recoveries
        ),
        (1, 1)
    );
    (fault, back, closed)
}

#[test]
fn a_lost_estimate_fades_the_feedback_to_the_plan_and_back_with_bounded_vrp_steps() {
    // Ideal plant; no estimate from 2.0 s to 2.6 s into walk.yaml. For the first 50 ms the
    // controller still runs Closed on the held estimate against the moving plan (measured
    // offsets 1.7 cm and 0.05 m/s by then); then Fault: they fade out (344 ticks), the rest
    // of the outage is pure feed-forward. Meanwhile the open-loop DCM error grows as e^{ωt}
    // (to 3.5 cm, 0.073 m/s offsets when the estimates return; 40 ticks to fade back in, the
    // recovery time; 704 at the fade-out rates).
    let (ticks, lp) = fault_episode(PlantParams::ideal(36.0), (2.0, 2.6));
    check_fault_episode(&ticks, &lp, "ideal");
    // The loop recovers physically: the true DCM error, a few cm after the outage, decays as
    // e^{−k_ξ t} once Closed (e^{−16} over the 4 s left) to the ZOH level of the ideal loop
    // (≤ 3.7e-4 m on this walk, tests/controller.rs).
    let b = b();
    let worst = ticks
        .iter()
        .map(|t| (t.truth.com_position + t.truth.com_velocity * b - t.sp.desired.dcm).norm())
        .fold(0.0, f64::max);
    let end = ticks.last().expect("ticks");
    let left = (end.truth.com_position + end.truth.com_velocity * b - end.sp.desired.dcm).norm();
    eprintln!("ideal: largest true DCM error {worst:.4} m, {left:e} m at the end");
    assert!(worst > 0.01 && left < 4e-4, "{worst} {left}");
}

#[test]
fn the_feedback_is_restored_after_a_fault_with_a_noisy_estimator() {
    // The same with the estimator noise of the disturbed plant of tests/no_alloc.rs (σ = 1 mm,
    // 1 cm/s per axis, white): the estimate jumps by ~1e-2 m/s from tick to tick, 20 times
    // the velocity fade step (0.5 m/s² · 1 ms). A fade-in that chased the noisy offsets
    // themselves would never meet them and stay Recovering (then every plan is refused with
    // EstimateFault); the gap to the estimate fades instead, in a bounded number of ticks.
    let params = PlantParams {
        noise_std_position: 1e-3,
        noise_std_velocity: 1e-2,
        seed: 3,
        ..PlantParams::ideal(36.0)
    };
    let (ticks, mut lp) = fault_episode(params, (2.0, 2.6));
    check_fault_episode(&ticks, &lp, "noisy");
    // Walking again is possible.
    let now = lp.now();
    lp.controller
        .submit_plan(&next_walk(&plan("walk")), 2, now)
        .expect("a plan after the recovery");
}

#[test]
fn a_plan_is_refused_while_the_estimate_is_stale_or_fading_back() {
    // Standing with the estimate 2 cm ahead of the desired CoM (VRP 4.3 cm ahead: inside the
    // polygon). No estimate: Fault once it is older than 50 ms; the offset then fades at
    // 0.05 m/s, 0.05 mm per tick. After f Fault ticks the estimate (unchanged) returns: the
    // gap (f · 0.05 mm) closes in recovery_time, 40 ticks, the 40th of which is Closed (±1
    // for the rounding of dt). A plan offered (submitted or prepared) in Fault or Recovering is
    // refused with EstimateFault and changes nothing (twin B is offered nothing); Closed, it
    // is accepted.
    let config = ControllerConfig::default();
    let com = standing_com(&config) + Vec3::new(0.02, 0.0, 0.0);
    let mut a = Controller::new(config.clone()).expect("a");
    let mut b = Controller::new(config.clone()).expect("b");
    let mut builder = PlanBuilder::new(&config).expect("builder");
    let walk = plan("walk");
    let mut k = 0u32;
    let tick = |a: &mut Controller, b: &mut Controller, k: &mut u32, fed: bool| {
        *k += 1;
        let now = f64::from(*k) * DT;
        let e = rest(now, com);
        a.tick(now, fed.then_some(&e));
        b.tick(now, fed.then_some(&e));
        assert_eq!(observable(a), observable(b), "tick {k}");
        now
    };
    for _ in 0..100 {
        tick(&mut a, &mut b, &mut k, true);
    }
    let reference = a.plan_reference().expect("standing");
    let mut prepared = builder
        .prepare(&walk, 5, &reference, 0.0)
        .expect("prepared");
    let mut silent = 0;
    let mut now = 0.0;
    while a.feedback().mode() == FeedbackMode::Closed {
        now = tick(&mut a, &mut b, &mut k, false);
        silent += 1;
        assert!(
            silent <= 51,
            "no fault after {silent} ticks without an estimate"
        );
    }
    assert!(
        silent >= 50 && a.setpoint().estimate_stale,
        "Fault after {silent} ticks"
    );
    assert_eq!(a.feedback().mode(), FeedbackMode::Fault);
    assert_eq!(
        a.submit_plan(&walk, 1, now),
        Err(PlanRefusal::EstimateFault)
    );
    assert_eq!(
        a.accept(&mut prepared, now),
        Err(PlanRefusal::EstimateFault)
    );
    for _ in 0..49 {
        now = tick(&mut a, &mut b, &mut k, false);
    }
    assert_eq!(a.feedback().mode(), FeedbackMode::Fault);
    assert_eq!(
        a.submit_plan(&walk, 2, now),
        Err(PlanRefusal::EstimateFault)
    );
    let faulted: usize = 50;
    let fade_in = (config.fade.recovery_time / DT).round() as usize;
    let mut recovering: usize = 0;
    loop {
        now = tick(&mut a, &mut b, &mut k, true);
        recovering += 1;
        if a.feedback().mode() == FeedbackMode::Closed {
            break;
        }
        assert_eq!(a.feedback().mode(), FeedbackMode::Recovering);
        assert_eq!(
            a.submit_plan(&walk, 3, now),
            Err(PlanRefusal::EstimateFault)
        );
        assert_eq!(
            a.accept(&mut prepared, now),
            Err(PlanRefusal::EstimateFault)
        );
        assert_eq!(a.state(), ControllerState::Standing);
        assert!(
            recovering <= fade_in + 1,
            "still recovering after {recovering} ticks"
        );
    }
    assert!(
        recovering.abs_diff(fade_in) <= 1,
        "Closed on the {recovering}th tick after {faulted} Fault ticks (recovery_time: {fade_in} ticks)"
    );
    assert_eq!((a.stats().faults, a.stats().recoveries), (1, 1));
    assert_eq!(a.accept(&mut prepared, now), Ok(()));
    assert_eq!(a.state(), ControllerState::Walking);
    a.tick(now + DT, Some(&rest(now + DT, com)));
    assert_eq!(a.setpoint().plan_id, 5);
    assert_eq!(
        a.setpoint().events.iter().collect::<Vec<_>>(),
        [PlanEvent::Started { plan_id: 5 }]
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Plan hand-off
// ---------------------------------------------------------------------------------------------

/// `observable` plus the rejection record and the events: everything.
fn everything(c: &Controller) -> String {
    format!(
        "{} {:?} {:?}",
        observable(c),
        c.stats().estimate_rejections,
        c.last_rejection()
    )
}

#[test]
fn a_prepared_and_accepted_plan_gives_bitwise_the_setpoints_of_submit_plan() {
    // A submits walk.yaml, then (on the first walk's tail, 20 ms after it ends) the next walk
    // from where it stands; B prepares each plan with its own PlanBuilder from its
    // plan_reference() and accepts it at the same time. Given the same estimates (the
    // plant driven by A), every tick must agree bitwise (Debug prints each f64 so that it
    // reads back to the same bits), events included.
    let mut lp = Loop::ideal();
    let config = lp.controller.config().clone();
    let mut b = Controller::new(config.clone()).expect("b");
    let mut builder = PlanBuilder::new(&config).expect("builder");
    let step = |lp: &mut Loop, b: &mut Controller| {
        let e = lp.estimate();
        let now = lp.now();
        b.tick(now, Some(&e));
        tick_with(lp, Some(&e));
        assert_eq!(everything(&lp.controller), everything(b), "t = {now}");
        assert_eq!(
            lp.controller.setpoint().events,
            b.setpoint().events,
            "t = {now}"
        );
    };
    for _ in 0..300 {
        step(&mut lp, &mut b);
    }
    let first = plan("walk");
    let second = next_walk(&first);
    for (id, p) in [(1, &first), (2, &second)] {
        let now = lp.now();
        let reference = b.plan_reference().expect("standing");
        let mut prepared = builder.prepare(p, id, &reference, 0.0).expect("prepared");
        lp.controller.submit_plan(p, id, now).expect("submitted");
        b.accept(&mut prepared, now).expect("accepted");
        builder.recycle(prepared);
        while lp.controller.state() == ControllerState::Walking {
            step(&mut lp, &mut b);
        }
        for _ in 0..20 {
            step(&mut lp, &mut b);
        }
    }
}

#[test]
fn a_plan_prepared_for_a_stance_the_robot_has_left_is_refused() {
    // Prepared while standing on the initial stance; then walk.yaml is walked. While walking,
    // accepting the old plan is refused (before its first tick NotYetStarted, then StanceChanged: it was planned for standing); after the walk the feet and the rest DCM are elsewhere:
    // StanceChanged. Neither changes anything (twin B is offered nothing) nor the prepared
    // plan.
    let mut lp = Loop::ideal();
    let config = lp.controller.config().clone();
    let mut b = Controller::new(config.clone()).expect("b");
    let mut builder = PlanBuilder::new(&config).expect("builder");
    let step = |lp: &mut Loop, b: &mut Controller| {
        let e = lp.estimate();
        let now = lp.now();
        b.tick(now, Some(&e));
        tick_with(lp, Some(&e));
        assert_eq!(everything(&lp.controller), everything(b), "t = {now}");
    };
    for _ in 0..100 {
        step(&mut lp, &mut b);
    }
    let walk = plan("walk");
    let reference = lp.controller.plan_reference().expect("standing");
    let mut old = builder
        .prepare(&walk, 9, &reference, 0.0)
        .expect("prepared");
    let old_end = old.trajectory().sample(f64::INFINITY);
    let now = lp.now();
    lp.controller.submit_plan(&walk, 1, now).expect("walk");
    b.submit_plan(&walk, 1, now).expect("walk");
    // Nothing is taken before the tick that starts plan 1.
    assert_eq!(
        lp.controller.plan_reference(),
        Err(PlanRefusal::NotYetStarted)
    );
    assert_eq!(
        lp.controller.accept(&mut old, now),
        Err(PlanRefusal::NotYetStarted)
    );
    step(&mut lp, &mut b);
    assert!(matches!(
        lp.controller.plan_reference(),
        Ok(PlanReference::Walking { plan_id: 1, .. })
    ));
    for i in 0.. {
        step(&mut lp, &mut b);
        if lp.controller.state() != ControllerState::Walking {
            break;
        }
        if i % 1000 == 500 {
            let now = lp.now();
            assert_eq!(
                lp.controller.accept(&mut old, now),
                Err(PlanRefusal::StanceChanged)
            );
        }
    }
    for _ in 0..100 {
        step(&mut lp, &mut b);
        let now = lp.now();
        assert_eq!(
            lp.controller.accept(&mut old, now),
            Err(PlanRefusal::StanceChanged)
        );
    }
    step(&mut lp, &mut b);
    assert_eq!(old.plan_id(), 9);
    assert_eq!(old.trajectory().sample(f64::INFINITY), old_end);
}

#[test]
fn a_plan_accepted_on_the_previous_walks_tail_keeps_the_desired_com_continuous() {
    // After walk.yaml ends the desired DCM rests at E and the desired CoM converges onto E on
    // the walk's tail, x_d − E = c₀ e^{−ω(t − t₀)} (P5). The next walk is planned from rest at
    // E, so it is accepted with the correction c = x_d(t_s) − E, decaying as e^{−ωτ} (the
    // homogeneous solution of (2.9): ξ_d unchanged). At the switch tick the desired CoM and
    // its velocity must be the tail's (twin B, which does not accept, publishes the tail) to
    // rounding, so the step into the switch is the tail's own: ≤ ω dt |x_d − E| for the CoM,
    // ω times that for its velocity (tests/controller.rs). After it, x_d = x_traj + c e^{−ωτ}
    // and ẋ_d = ẋ_traj − ω c e^{−ωτ}, with x_traj the prepared trajectory, and ξ_d = x_d + b ẋ_d
    // still holds.
    let mut lp = Loop::ideal();
    let config = lp.controller.config().clone();
    let mut twin = Controller::new(config.clone()).expect("twin");
    let mut builder = PlanBuilder::new(&config).expect("builder");
    let b = b();
    let omega = 1.0 / b;
    let step = |lp: &mut Loop, twin: &mut Controller| -> (Setpoint, Setpoint) {
        let e = lp.estimate();
        let now = lp.now();
        let other = *twin.tick(now, Some(&e));
        (tick_with(lp, Some(&e)).1, other)
    };
    for _ in 0..100 {
        step(&mut lp, &mut twin);
    }
    let first = plan("walk");
    let now = lp.now();
    lp.controller.submit_plan(&first, 1, now).expect("walk");
    twin.submit_plan(&first, 1, now).expect("walk");
    let mut prev = step(&mut lp, &mut twin).0;
    while lp.controller.state() == ControllerState::Walking {
        prev = step(&mut lp, &mut twin).0;
    }
    for _ in 0..5 {
        prev = step(&mut lp, &mut twin).0;
    }
    let reference = lp.controller.plan_reference().expect("standing");
    let end = reference.rest().expect("standing").com_position;
    let second = next_walk(&first);
    let mut prepared = builder
        .prepare(&second, 2, &reference, 0.0)
        .expect("prepared");
    let traj = prepared.trajectory().clone();
    let now = lp.now();
    lp.controller
        .accept(&mut prepared, now)
        .expect("accepted on the tail");
    let (sa, sb) = step(&mut lp, &mut twin);
    assert_eq!(sa.state, ControllerState::Walking);
    assert_eq!(sb.state, ControllerState::Standing);
    let (a0, tail) = (&sa.desired, &sb.desired);
    let c = tail.com_position - end;
    eprintln!("accepted on the tail with |x_d − E| = {:e} m", c.norm());
    assert!(c.norm() > 1e-5, "the tail must still be visible: {c:?}");
    assert!((a0.com_position - tail.com_position).norm() < 1e-12);
    assert!((a0.com_velocity - tail.com_velocity).norm() < 1e-12);
    assert!((a0.dcm - tail.dcm).norm() < 1e-12);
    assert!((a0.dcm_velocity - tail.dcm_velocity).norm() < 1e-12);
    let tail_step = omega * DT * (prev.desired.com_position - end).norm() + 1e-12;
    let jump = (a0.com_position - prev.desired.com_position).norm();
    let jump_v = (a0.com_velocity - prev.desired.com_velocity).norm();
    eprintln!("switch: desired CoM steps {jump:e} m, {jump_v:e} m/s (tail bound {tail_step:e} m)");
    assert!(
        jump <= tail_step,
        "desired CoM steps {jump:e} m at the switch > {tail_step:e} m"
    );
    assert!(
        jump_v <= omega * tail_step,
        "desired CoM velocity steps {jump_v:e} m/s"
    );
    // Without the correction the desired CoM would jump by |c| onto E.
    assert!(jump < 0.01 * c.norm(), "{jump:e} vs {:e}", c.norm());
    let mut sp = sa;
    for i in 0..2000 {
        let d = &sp.desired;
        let s = traj.sample(d.time);
        let decay = (-omega * d.time).exp();
        assert!(
            (d.com_position - (s.com_position + c * decay)).norm() < 1e-12,
            "tick {i}"
        );
        assert!(
            (d.com_velocity - (s.com_velocity - c * (omega * decay))).norm() < 1e-11,
            "tick {i}"
        );
        assert_eq!(
            d.dcm, s.dcm,
            "tick {i}: the correction leaves the DCM alone"
        );
        assert!(
            (d.com_position + d.com_velocity * b - d.dcm).norm() < 1e-12,
            "tick {i}"
        );
        sp = step(&mut lp, &mut twin).0;
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Allocation
// ---------------------------------------------------------------------------------------------

#[test]
fn accepting_a_plan_and_replacing_a_setpoint_allocate_nothing() {
    let bare = bare_solve_allocations();
    let mut lp = Loop::ideal();
    let config = lp.controller.config().clone();
    let mut builder = PlanBuilder::new(&config).expect("builder");
    lp.run(0.1);
    let walk = plan("walk");
    let reference = lp.controller.plan_reference().expect("standing");
    let mut prepared = builder
        .prepare(&walk, 1, &reference, 0.0)
        .expect("prepared");
    let mut stale = builder
        .prepare(&walk, 2, &reference, 0.0)
        .expect("prepared");
    let now = lp.now();
    let (n, accepted) = counted(|| lp.controller.accept(&mut prepared, now));
    accepted.expect("accepted");
    assert_eq!(n, 0, "accept allocated {n} times");
    // Before the tick that starts plan 1, and after it (planned for the stance it left).
    let (n, busy) = counted(|| lp.controller.accept(&mut stale, now));
    assert_eq!(busy, Err(PlanRefusal::NotYetStarted));
    assert_eq!(n, 0, "a refused accept allocated {n} times");
    lp.tick();
    let now = lp.now();
    let (n, busy) = counted(|| lp.controller.accept(&mut stale, now));
    assert_eq!(busy, Err(PlanRefusal::StanceChanged));
    assert_eq!(n, 0, "a refused accept allocated {n} times");

    // A single-support tick 0.1 s into a single support: an estimate offset by 8 cm from the
    // true CoM outwards (away from the swing foot, across the stance sole) gives a commanded
    // VRP 2.142 · 8 = 17 cm further out from the planned VRP, which sits on the sole centre:
    // past the sole's half-width of 6 cm. Two double-support ticks (after 1 s, 20 ticks
    // apart): 20 cm sideways, the VRP 43 cm: past the hull of the two soles (0.32 m wide
    // across). All these estimates are accepted (within 0.25 m of x_d and of the polygon) and
    // clamped.
    let mut clamped_ss = None;
    let mut clamped_ds = Vec::new();
    let (mut single, mut double) = (0, 0);
    while clamped_ss.is_none() || clamped_ds.len() < 2 {
        let (_, sp) = lp.tick();
        assert_eq!(lp.controller.state(), ControllerState::Walking);
        let phase = sp.desired.phase;
        let swing = [Side::Left, Side::Right]
            .into_iter()
            .find(|&s| phase.contact(s) == FootContact::Swing);
        single = if swing.is_some() { single + 1 } else { 0 };
        double = if swing.is_none() && sp.time > 1.0 {
            double + 1
        } else {
            0
        };
        let offset = match swing {
            Some(s) if single == 100 && clamped_ss.is_none() => {
                let sign = if s == Side::Left { -1.0 } else { 1.0 };
                sp.desired.foot(s.opposite()).leftward() * (0.08 * sign)
            }
            None if double > 0 && double % 20 == 0 && clamped_ds.len() < 2 => {
                sp.desired.left_foot.leftward() * 0.2
            }
            _ => continue,
        };
        let mut e = lp.estimate();
        e.com_position += offset;
        let now = lp.now();
        let (n, sp) = counted(|| *lp.controller.tick(now, Some(&e)));
        lp.advance(&sp);
        assert_eq!(lp.controller.stats().estimate_rejections.total(), 0);
        assert_eq!(sp.guard, GuardAction::Clamped, "swing {swing:?}");
        if swing.is_some() {
            assert!(matches!(
                sp.distribution.method,
                DistributionMethod::SingleSupportDirect
                    | DistributionMethod::SingleSupportProjected
            ));
            clamped_ss = Some(n);
        } else {
            clamped_ds.push((n, sp.distribution.method));
        }
    }
    let ss = clamped_ss.unwrap_or(u64::MAX);
    eprintln!(
        "clamped ticks: single support {ss} allocations; double support {clamped_ds:?} \
         (a bare clarabel solve: {bare})"
    );
    assert_eq!(ss, 0, "a clamped single-support tick allocated");
    // Double support distributes twice (the law's setpoint, then the clamped one); a request
    // that far outside needs the solver (the fast path hands it over), each call at most a
    // bare clarabel solve (tests/no_alloc.rs). The first solver call of a distributor
    // allocates once more (measured: 3 = 2 · 1 + 1): only the second tick is held to 2 · bare.
    assert!(
        clamped_ds[1].0 <= 2 * bare,
        "a clamped double-support tick allocated {} times",
        clamped_ds[1].0
    );

    // The fault mode's ticks in single support: from the start of the next single support
    // (about 0.5 s long), no estimate for 60 ticks (Fault from the 51st), then estimates
    // again (Recovering) for 140.
    while lp.controller.setpoint().desired.phase.is_double_support() {
        lp.tick();
    }
    let mut modes = Vec::new();
    for i in 0..200 {
        let now = lp.now();
        let e = lp.estimate();
        let given = (i >= 60).then_some(e);
        let (n, sp) = counted(|| *lp.controller.tick(now, given.as_ref()));
        lp.advance(&sp);
        assert!(
            !sp.desired.phase.is_double_support(),
            "tick {i} left single support"
        );
        assert_eq!(
            n, 0,
            "{:?} tick in single support allocated {n} times",
            sp.feedback
        );
        modes.push(sp.feedback);
    }
    assert!(modes.contains(&FeedbackMode::Fault) && modes.contains(&FeedbackMode::Recovering));
}
