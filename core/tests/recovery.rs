//! Recovery from the fault mode (docs/theory.md §2.3, "Recovery"), in simulated time: the
//! controller in closed loop with the point-mass plant at 1 kHz, the estimate lost for
//! 0.1–1 s at random instants of random walks (every support mode), then returning.
//!
//! What must hold, from (F4)–(F6):
//! * returning with the true state: the loop is closed again within `recovery_time` of the
//!   first fresh estimate (F4), the DCM error seen while the feedback fades in stays within
//!   |e₀| + ω (1 + k_ξ b) |G| T / 2 (F5), the output guard at most clamps the eCMP onto the
//!   support (the saturated law), the commanded eCMP is in the support on every tick, and the
//!   walk finishes standing on its final rest;
//! * pushed while the estimate was lost (returning errors from nothing to what the input
//!   guard still accepts): the commanded eCMP is in the support on every tick, and either the
//!   robot is recovered (closed loop, standing on the final rest) or the controller said, on
//!   a tick after the return, that no VRP in the support could take the DCM error back (F6);
//! * standing, an error within the support's reach is taken back and one beyond it is
//!   reported at once, by the shortfall (F6) computed by hand.
//!
//! Numbers (default configuration): b = 0.2856 s, ω = 3.50 1/s, k_ξ = 4 1/s, 1 + k_ξ b =
//! 2.142, recovery_time T = 40 ms, so ω (1 + k_ξ b) T / 2 = 0.15; standing support polygon
//! x ∈ [−0.11, 0.11] m, y ∈ [−0.16, 0.16] m; output guard margin 1 cm.

// core/clippy.toml keeps the library pure; this test reads the example plans (through
// controller_support) and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod controller_support;

use controller_support::{random_walk, standing_com, support, uniform, Loop, DT};
use dcm_walking_core::controller::{ControllerConfig, ControllerState, GuardAction, Setpoint};
use dcm_walking_core::guard::FeedbackMode;
use dcm_walking_core::plan::{Plan, SupportMode};
use dcm_walking_core::plant::{splitmix64, PlantParams, PlantState, Push};
use dcm_walking_core::Vec3;

/// b = √(Δz_vrp/g) \[s\] of the default configuration.
fn b() -> f64 {
    (ControllerConfig::default().vrp_height / dcm_walking_core::GRAVITY).sqrt()
}

/// What one episode did.
#[derive(Debug)]
struct Episode {
    /// DCM error seen at the first fresh tick after the outage, |ξ̂ − ξ_d| \[m\].
    returned_error: f64,
    /// The bound (F5) on the DCM error seen while the feedback fades in \[m\].
    fade_in_bound: f64,
    /// The largest DCM error seen from the return until Closed \[m\].
    fade_in_error: f64,
    /// Ticks from the first fresh one to the first Closed one (inclusive), if Closed again.
    recovering_ticks: Option<usize>,
    /// Largest distance \[m\] of a published eCMP outside the support of its phase.
    ecmp_outside: f64,
    /// Setpoints the output guard replaced.
    guard_interventions: u64,
    /// Of those, setpoints it could not clamp (feed-forward or held instead).
    guard_unclamped: u64,
    /// Ticks on which the controller reported the DCM error beyond the support.
    beyond_support_ticks: u64,
    /// Estimates the input guard refused.
    rejections: u64,
    /// The last tick: state, feedback, true DCM error \[m\], true CoM − final rest \[m\].
    end: (ControllerState, FeedbackMode, f64, f64),
}

impl Episode {
    /// Closed loop at the end, standing on the plan's final rest with the DCM on the plan:
    /// the walk finished standing.
    fn recovered(&self) -> bool {
        self.end.0 == ControllerState::Standing
            && self.end.1 == FeedbackMode::Closed
            && self.end.2 < 1e-3
            && self.end.3 < 0.01
    }
}

/// The true DCM x + b ẋ \[m\].
fn true_dcm(s: &PlantState) -> Vec3 {
    s.com_position + s.com_velocity * b()
}

/// Walks `plan` in closed loop with `params` (ideal plant, perhaps pushed), giving no
/// estimate from `outage.0` to `outage.1` seconds after the submission, and on to 1 s after
/// the walk's end.
fn episode(plan: &Plan, params: PlantParams, outage: (f64, f64)) -> Episode {
    let config = ControllerConfig::default();
    let b = b();
    let (omega, gain, t_rec) = (1.0 / b, 1.0 + config.k_xi * b, config.fade.recovery_time);
    let mut lp = Loop::new(config, params);
    lp.run(0.3);
    lp.controller
        .submit_plan(plan, 1, lp.now())
        .expect("walk accepted");
    let t0 = lp.now();
    let end = lp.controller.walk().end_time() + 1.0;
    let mut ecmp_outside: f64 = 0.0;
    let mut guard_unclamped = 0;
    let mut last_fault: Option<Setpoint> = None;
    let mut back: Option<(usize, f64, f64)> = None;
    let (mut fade_in_error, mut recovering_ticks): (f64, Option<usize>) = (0.0, None);
    let mut last = None;
    let mut i = 0;
    while lp.now() < end {
        let t = lp.now() - t0;
        let fed = t < outage.0 || t >= outage.1;
        let truth = lp.plant.true_state();
        let estimate = lp.estimate();
        let sp = *lp.controller.tick(lp.now(), fed.then_some(&estimate));
        lp.advance(&sp);
        assert!(
            [sp.command.vrp, sp.command.ecmp, sp.contact_wrench.force]
                .iter()
                .all(|v| v.iter().all(|c| c.is_finite())),
            "tick {i}: {sp:?}"
        );
        guard_unclamped += u64::from(!matches!(
            sp.guard,
            GuardAction::Passed | GuardAction::Clamped
        ));
        ecmp_outside =
            ecmp_outside.max(-support(&lp.controller, &sp).signed_distance(&sp.command.ecmp));
        let seen = (lp
            .controller
            .tracking()
            .dcm(&estimate.com_position, &estimate.com_velocity)
            - sp.desired.dcm)
            .norm();
        match (sp.feedback, back) {
            (FeedbackMode::Fault, _) => last_fault = Some(sp),
            (FeedbackMode::Recovering | FeedbackMode::Closed, None) if last_fault.is_some() => {
                // (F5): the gap G between the DCM fed at the last Fault tick and the estimate's,
                // G = (r_cmd − r_d)/(1 + k_ξ b) − (ξ̂ − ξ_d) by (F2).
                let f = last_fault.expect("a fault");
                let fed_offset = (f.command.vrp - f.desired.vrp) / gain;
                let e0 = lp
                    .controller
                    .tracking()
                    .dcm(&estimate.com_position, &estimate.com_velocity)
                    - sp.desired.dcm;
                let g = (fed_offset - e0).norm();
                back = Some((i, e0.norm(), e0.norm() + omega * gain * g * t_rec / 2.0));
            }
            _ => {}
        }
        if let Some((j, _, _)) = back {
            if recovering_ticks.is_none() {
                fade_in_error = fade_in_error.max(seen);
                if sp.feedback == FeedbackMode::Closed {
                    recovering_ticks = Some(i - j + 1);
                }
            }
        }
        last = Some((truth, sp));
        i += 1;
    }
    let (truth, sp) = last.expect("ticks");
    let rest = lp.controller.walk().trajectory().sample(f64::INFINITY);
    let stats = lp.controller.stats();
    let (_, returned_error, fade_in_bound) = back.expect("the estimates came back");
    Episode {
        returned_error,
        fade_in_bound,
        fade_in_error,
        recovering_ticks,
        ecmp_outside,
        guard_interventions: stats.guard_interventions,
        guard_unclamped,
        beyond_support_ticks: stats.beyond_support_ticks,
        rejections: stats.estimate_rejections.total(),
        end: (
            sp.state,
            sp.feedback,
            (true_dcm(&truth) - sp.desired.dcm).norm(),
            (truth.com_position - rest.com_position).norm(),
        ),
    }
}

/// A random walk of 3–6 steps in a random support mode, and an outage of 0.1–1 s starting at
/// a random instant of it (from its first tick to its last).
fn random_case(rng: &mut u64) -> (Plan, (f64, f64)) {
    let support = [
        SupportMode::Single,
        SupportMode::Double,
        SupportMode::HeelToToe,
    ][(splitmix64(rng) % 3) as usize];
    let steps = 3 + (splitmix64(rng) % 4) as usize;
    let plan = random_walk(rng, support, steps);
    let duration: f64 = plan.footsteps.iter().map(|f| f.duration).sum();
    let off = uniform(rng, 0.0, duration);
    let length = uniform(rng, 0.1, 1.0);
    (plan, (off, off + length))
}

#[test]
fn an_estimate_lost_at_random_instants_of_random_walks_and_back_with_the_truth_is_recovered() {
    let mass = ControllerConfig::default().mass;
    let margin = ControllerConfig::default().output_limits.vrp_margin;
    let ticks_bound = (ControllerConfig::default().fade.recovery_time / DT).round() as usize + 1;
    let mut rng = 20u64;
    let (mut worst_return, mut worst_ratio): (f64, f64) = (0.0, 0.0);
    let mut clamped = 0;
    for case in 0..40 {
        let (plan, outage) = random_case(&mut rng);
        let e = episode(&plan, PlantParams::ideal(mass), outage);
        let label = format!("case {case} ({:?}, outage {outage:.3?} s)", plan.support);
        assert!(e.ecmp_outside <= margin + 1e-12, "{label}: {e:?}");
        // The saturated law (a clamped eCMP) where the error asks for more VRP than the
        // phase's support has; never the feed-forward or a held setpoint.
        assert_eq!(e.guard_unclamped, 0, "{label}: {e:?}");
        clamped += usize::from(e.guard_interventions > 0);
        assert_eq!(
            (e.beyond_support_ticks, e.rejections),
            (0, 0),
            "{label}: {e:?}"
        );
        let n = e.recovering_ticks.expect("Closed again");
        assert!(n <= ticks_bound, "{label}: Closed on fresh tick {n}: {e:?}");
        assert!(
            e.fade_in_error <= e.fade_in_bound + 2e-4,
            "{label}: DCM error {} m while fading in, bound (F5) {} m",
            e.fade_in_error,
            e.fade_in_bound
        );
        assert!(e.recovered(), "{label}: {e:?}");
        worst_return = worst_return.max(e.returned_error);
        if e.returned_error > 1e-3 {
            worst_ratio = worst_ratio.max(e.fade_in_error / e.returned_error);
        }
    }
    eprintln!(
        "40 walks: largest DCM error at the return {:.2} mm; largest growth while fading in \
         {worst_ratio:.3} (F5 allows up to 1.15 from a completed fade); {clamped} walks with \
         the eCMP clamped onto the support for a while",
        worst_return * 1e3
    );
    assert!(
        worst_return > 0.005,
        "the outages must leave an error to recover from"
    );
}

#[test]
fn pushed_while_the_estimate_was_lost_the_robot_is_recovered_or_reported_beyond_support() {
    let mass = ControllerConfig::default().mass;
    let margin = ControllerConfig::default().output_limits.vrp_margin;
    let mut rng = 7u64;
    let (mut recovered, mut reported, mut largest_recovered) = (0, 0, 0.0f64);
    let mut transient = 0;
    for case in 0..40 {
        let (plan, outage) = random_case(&mut rng);
        // A horizontal push in a random direction, 20–100 ms long, starting in the outage's
        // first half, of an impulse up to 0.4 m/s of CoM velocity.
        let heading = uniform(&mut rng, -std::f64::consts::PI, std::f64::consts::PI);
        let duration = uniform(&mut rng, 0.02, 0.1);
        let dv = uniform(&mut rng, 0.0, 0.4);
        let start = uniform(&mut rng, outage.0, 0.5 * (outage.0 + outage.1));
        let push = Push {
            force: Vec3::new(heading.cos(), heading.sin(), 0.0) * (mass * dv / duration),
            // On the plant clock: the loop stands 0.3 s before the submission.
            start: start + 0.3,
            duration,
        };
        let params = PlantParams {
            pushes: vec![push],
            ..PlantParams::ideal(mass)
        };
        let e = episode(&plan, params, outage);
        let label = format!(
            "case {case} ({:?}, outage {outage:.3?} s, push {dv:.2} m/s at {heading:.2} rad)",
            plan.support
        );
        assert!(e.ecmp_outside <= margin + 1e-12, "{label}: {e:?}");
        if e.recovered() {
            // (F6) speaks of the present phase: a robot beyond one phase's support may be
            // caught by the next touchdown.
            transient += usize::from(e.beyond_support_ticks > 0);
            recovered += 1;
            largest_recovered = largest_recovered.max(e.returned_error);
        } else {
            assert!(
                e.beyond_support_ticks > 0,
                "{label}: lost and not reported: {e:?}"
            );
            reported += 1;
        }
    }
    eprintln!(
        "40 pushed walks: {recovered} recovered (DCM error at the return up to {:.1} mm; \
         {transient} of them beyond a phase's support for a while), {reported} not, each \
         reported beyond the support",
        largest_recovered * 1e3
    );
    assert!(recovered >= 10 && reported >= 1, "{recovered} {reported}");
}

/// Standing, estimate lost from 0.1 s to 0.4 s; the plant pushed forward (+x) at 0.15 s for
/// 50 ms to `dv` \[m/s\]. Returns the DCM error (x) seen at the return, the controller's
/// shortfall there, and the episode's end: recovered or not.
fn standing_push(dv: f64) -> (f64, Option<f64>, bool, Vec<Setpoint>) {
    let config = ControllerConfig::default();
    let mass = config.mass;
    let rest = standing_com(&config);
    let params = PlantParams {
        pushes: vec![Push {
            force: Vec3::new(mass * dv / 0.05, 0.0, 0.0),
            start: 0.3 + 0.15,
            duration: 0.05,
        }],
        ..PlantParams::ideal(mass)
    };
    let mut lp = Loop::new(config, params);
    lp.run(0.3);
    let t0 = lp.now();
    let (mut returned, mut shortfall) = (None, None);
    let mut sps = Vec::new();
    while lp.now() < t0 + 3.0 {
        let t = lp.now() - t0;
        let fed = !(0.1..0.4).contains(&t);
        let estimate = lp.estimate();
        let sp = *lp.controller.tick(lp.now(), fed.then_some(&estimate));
        lp.advance(&sp);
        if fed && t >= 0.4 && returned.is_none() {
            let seen = lp
                .controller
                .tracking()
                .dcm(&estimate.com_position, &estimate.com_velocity)
                - sp.desired.dcm;
            returned = Some(seen.x);
            shortfall = lp.controller.beyond_support();
        }
        sps.push(sp);
    }
    let truth = lp.plant.true_state();
    let back = (true_dcm(&truth) - rest).norm() < 1e-3
        && lp.controller.feedback().mode() == FeedbackMode::Closed;
    (returned.expect("returned"), shortfall, back, sps)
}

#[test]
fn standing_an_error_within_the_support_is_taken_back_and_one_beyond_it_is_reported() {
    // The standing support reaches 0.11 m ahead of the planned VRP (the stance midpoint), the
    // output guard lets the eCMP 1 cm further: (F6) reports a DCM error ahead beyond 0.12 m
    // by its excess, at the first fresh tick.
    let reach = 0.11 + ControllerConfig::default().output_limits.vrp_margin;
    let (e_small, s_small, back_small, sps) = standing_push(0.12);
    eprintln!("push to 0.12 m/s: DCM error {e_small:.4} m at the return, shortfall {s_small:?}");
    assert!(e_small > 0.03 && e_small < reach / 1.15, "{e_small}");
    assert_eq!(s_small, None);
    assert!(back_small, "not recovered from {e_small} m");
    // 2.142 · 1.15 · 6 cm asks for more than 11 cm: the law saturates, clamped, and recovers.
    assert!(sps
        .iter()
        .all(|s| matches!(s.guard, GuardAction::Passed | GuardAction::Clamped)));
    let (e_large, s_large, back_large, sps) = standing_push(0.6);
    eprintln!("push to 0.6 m/s: DCM error {e_large:.4} m at the return, shortfall {s_large:?}");
    assert!(e_large > reach + 0.02, "{e_large}");
    let shortfall = s_large.expect("reported beyond the support");
    assert!(
        (shortfall - (e_large - reach)).abs() < 1e-9,
        "{shortfall} {e_large}"
    );
    // No VRP in the support could stop it: with the eCMP clamped on the front edge the DCM
    // still runs away (the output guard holds the eCMP in the support all the same).
    assert!(!back_large);
    assert!(sps.iter().any(|s| s.guard == GuardAction::Clamped));
}
