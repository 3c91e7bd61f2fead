//! The walking controller as a pure core: closed loop with the point-mass plant at 1 kHz,
//! static errors against the analysis, continuity of the desired DCM, rejections, estimate
//! handling, the plan events each tick reports, and the per-foot wrenches of every tick.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod controller_support;

use controller_support::{plan, realised_force, standing_com, Loop, DT};
use dcm_walking_core::analysis::{AnalysisParams, GainAnalysis, StaticDisturbance};
use dcm_walking_core::check::InvalidValue;
use dcm_walking_core::contact::FootGeometry;
use dcm_walking_core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerState, PlanEvent, PlanReference,
    PlanRefusal, Setpoint, TickEvents,
};
use dcm_walking_core::plan::{Plan, PlanError, StanceForm, StartMode};
use dcm_walking_core::planner::{StartState, Trajectory};
use dcm_walking_core::plant::{PlantParams, PlantState};
use dcm_walking_core::{FootContact, FootPose, Side, Vec3};

/// Everything recorded while a plan was walked.
struct Walk {
    /// (true plant state seen by the tick, setpoint) for every tick in `Walking`.
    ticks: Vec<(PlantState, Setpoint)>,
    /// Events with the index (from the submission) of the tick that reported them.
    events: Vec<(usize, PlanEvent)>,
    /// The setpoint of the last tick before the submission.
    before: Setpoint,
    /// (true plant state seen by the tick, setpoint) from the tick that ended the walk on,
    /// `settle` seconds of them.
    after: Vec<(PlantState, Setpoint)>,
}

/// Submits `plan` as `id` at the next tick time and runs the loop until the controller is
/// standing again, then `settle` seconds more (the events of the ticks until it stands).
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
        events.extend(sp.events.iter().map(|e| (i, e)));
        if sp.state != ControllerState::Walking {
            after.push((truth, sp));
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
        after.push(lp.tick());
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
    (ControllerConfig::default().vrp_height / dcm_walking_core::GRAVITY).sqrt()
}

/// The discretisation bound on the true DCM error in closed loop: 1 kHz ticks, the contact
/// force held over each tick (zero-order hold), the plant integrated exactly. `ticks` are
/// consecutive (true state seen by the tick, setpoint) pairs of one run, `next` the true state
/// after the last of them (if known), `static_error` e_s the analysis' static error.
///
/// Derivation. Over a tick of length dt the total acceleration a_i is constant, so the exact
/// plant step gives x_{i+1} = x_i + v_i dt + a_i dt²/2, v_{i+1} = v_i + a_i dt and, for the
/// DCM ξ = x + b v, ξ_{i+1} = ξ_i + dt (v_i + b a_i) + a_i dt²/2. With the command (2.19)
/// from the estimate x̂ = x + Δx (ideal velocity) and the controller's mass equal to the
/// plant's, b a_i = ω(x̂_i − r_i) + (b/m)(ΔF + δF_i), r_i the commanded VRP (2.17a), for
/// which ω(ξ̂_i − r_i) = −k_ξ(ξ̂_i − ξ_d,i) + ξ̇_d,i; ΔF the external force, δF_i the realised
/// minus the commanded contact force. Hence, exactly,
///   e_{i+1} − e_s = (1 − k_ξ dt)(e_i − e_s) + d_i,
///   d_i = (ξ_d,i + dt ξ̇_d,i − ξ_d,i+1) + a_i dt²/2 + dt (b/m) δF_i,
/// e_i = ξ_i − ξ_d,i and e_s = −Δx + bΔF/(m k_ξ) the static error of (2.24c), (2.26). The
/// first term of d_i is the hold error of the feed-forward ξ̇_d (≤ dt²/2 max|ξ̈_d|), the
/// second that of the held force. With 0 < k_ξ dt < 1 the triangle inequality gives
/// |e_i − e_s| ≤ E_i, E_0 = |e_0 − e_s|, E_{i+1} = (1 − k_ξ dt) E_i + |d_i| + ρ_i, with
/// ρ_i = 16ε(|x_i| + b|v_i| + |ξ_d,i| + 1 m) for the rounding of one step. In steady state
/// E ≤ max|d|/(k_ξ dt) ≈ (dt / 2k_ξ)(max|ξ̈_d| + max|ẍ|): the error is O(dt).
///
/// Checks |e_i − e_s| ≤ E_i on every tick (and on `next`), and returns E_i per tick (and for
/// `next`).
fn assert_within_zoh_envelope(
    ticks: &[(PlantState, Setpoint)],
    next: Option<&PlantState>,
    static_error: &Vec3,
    label: &str,
) -> Vec<f64> {
    let config = ControllerConfig::default();
    let b = b();
    let k = config.k_xi;
    let eps = f64::EPSILON / 2.0;
    let error = |s: &PlantState, xi_d: &Vec3| true_dcm(s, b) - xi_d - static_error;
    let Some((s0, sp0)) = ticks.first() else {
        return Vec::new();
    };
    let mut envelope = error(s0, &sp0.desired.dcm).norm();
    let mut envelopes = vec![envelope];
    for (i, (s0, sp0)) in ticks.iter().enumerate() {
        // The state after this tick, and the desired DCM it is compared with there (the last
        // tick's own, held: only while standing, where it does not move).
        let (s1, xi_d1) = match (ticks.get(i + 1), next) {
            (Some((s1, sp1)), _) => (s1, sp1.desired.dcm),
            (None, Some(s1)) => (s1, sp0.desired.dcm),
            (None, None) => break,
        };
        let dt = s1.time - s0.time;
        let a = (s1.com_velocity - s0.com_velocity) / dt;
        let delta_f = realised_force(sp0) - sp0.contact_wrench.force;
        let d0 = &sp0.desired;
        let hold = d0.dcm + d0.dcm_velocity * dt - xi_d1;
        let d = hold + a * (0.5 * dt * dt) + delta_f * (dt * b / config.mass);
        let rho = 16.0
            * eps
            * (s0.com_position.norm() + b * s0.com_velocity.norm() + d0.dcm.norm() + 1.0);
        envelope = (1.0 - k * dt) * envelope + d.norm() + rho;
        let e = error(s1, &xi_d1).norm();
        assert!(
            e <= envelope,
            "{label}: tick {}: |e − e_s| = {e:e} m above the ZOH envelope {envelope:e} m",
            i + 1
        );
        envelopes.push(envelope);
    }
    envelopes
}

/// The CoM of a robot standing after a walk, bounded from the DCM: for the true state
/// ẋ = ω(ξ − x) holds exactly (it defines ξ), so with the desired DCM at rest at `end`,
/// x(t) − E = e^{−ωt}(x(0) − E) + ∫₀ᵗ ω e^{−ω(t−s)}(ξ(s) − E) ds, and over a tick
/// U_{i+1} = e^{−ω dt} U_i + (1 − e^{−ω dt}) G_i bounds |x − E|, with U_0 = |x_0 − E| and
/// G_i ≥ max |ξ − E| over the tick: the DCM envelope E_i of [`assert_within_zoh_envelope`]
/// plus how far the DCM moves within the tick, dt |v_i + b a_i| + |a_i| dt²/2 (exact plant
/// step), plus rounding. Checks |x_i − E| ≤ U_i on every state and returns the last U.
fn assert_com_settles(states: &[PlantState], dcm_envelope: &[f64], end: &Vec3) -> f64 {
    let (w, b) = (1.0 / b(), b());
    let eps = f64::EPSILON / 2.0;
    let mut bound = (states[0].com_position - end).norm();
    for (pair, dcm) in states.windows(2).zip(dcm_envelope) {
        let (s0, s1) = (&pair[0], &pair[1]);
        let dt = s1.time - s0.time;
        let a = (s1.com_velocity - s0.com_velocity) / dt;
        let drift = dt * (s0.com_velocity + a * b).norm() + a.norm() * dt * dt / 2.0;
        let decay = (-w * dt).exp();
        bound = decay * bound + (1.0 - decay) * (dcm + drift) + 16.0 * eps * (end.norm() + 1.0);
        let off = (s1.com_position - end).norm();
        assert!(
            off <= bound,
            "t = {}: CoM {off:e} m from the end point, bound {bound:e}",
            s1.time
        );
    }
    bound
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
    for (truth, sp) in &w.ticks {
        assert_eq!(sp.plan_id, 7);
        assert_eq!(
            true_dcm(truth, b) - sp.desired.dcm,
            sp.command.dcm_error,
            "ideal plant: the estimate is the truth"
        );
    }
    // Discretisation only (ideal plant, force held over 1 ms): within the derived ZOH
    // envelope on every tick of the walk and of the standing after it.
    let end = lp.plant.true_state();
    let run: Vec<(PlantState, Setpoint)> = w.ticks.iter().chain(&w.after).copied().collect();
    let envelope = assert_within_zoh_envelope(&run, Some(&end), &Vec3::zeros(), "walk");
    let widest = envelope.iter().fold(0.0, |a: f64, &b| a.max(b));
    eprintln!("walk: ZOH envelope of the DCM error up to {widest:e} m");
    // At rest over the midpoint of the last two footholds, Δz_vrp above: the CoM follows the
    // DCM by (2.9), which is within its envelope of the end point while standing.
    let end_point = end_point(&walk_plan);
    let mut states: Vec<PlantState> = w.after.iter().map(|(s, _)| *s).collect();
    states.push(end);
    let settled = assert_com_settles(&states, &envelope[w.ticks.len()..], &end_point);
    let dcm_left = envelope.last().copied().unwrap_or(f64::INFINITY);
    eprintln!(
        "after {} s: CoM bound {settled:e} m, DCM bound {dcm_left:e} m",
        w.after.len() as f64 * DT
    );
    // ẋ = ω(ξ − x): |ẋ| ≤ ω(|ξ − E| + |x − E|).
    let v_bound = (dcm_left + settled) / b;
    assert!(
        end.com_velocity.norm() <= v_bound,
        "{:?} vs {v_bound:e}",
        end.com_velocity
    );
    // Non-vacuous: the bounds say the robot has settled.
    assert!(
        settled < 1e-6 && v_bound < 1e-5,
        "{settled:e} m, {v_bound:e} m/s"
    );
    assert_eq!(lp.controller.state(), ControllerState::Standing);
    // Standing after the walk, no tick reports an event (the first one reported `Finished`).
    for (_, sp) in &w.after[1..] {
        assert!(sp.events.is_empty(), "t = {}: {:?}", sp.time, sp.events);
    }
    // The desired CoM does not jump when the walk ends (it used to jump 2.8 mm onto the end
    // point): from the last walking tick on, the desired DCM is at rest at E and the desired
    // CoM on the tail (P5), x_d − E = (x_d,0 − E) e^{−ω(t − t₀)}, so per tick it moves by
    // (1 − e^{−ω dt}) |x_d − E| ≤ ω dt |x_d − E| and its velocity −ω(x_d − E) by ω times
    // that (plus rounding).
    let w_rate = 1.0 / b;
    let mut prev = w.ticks.last().expect("ticks").1.desired;
    for (_, sp) in &w.after {
        let d = &sp.desired;
        let offset = (prev.com_position - end_point).norm();
        let step = w_rate * DT * offset + 1e-12;
        assert!(
            (d.com_position - prev.com_position).norm() <= step,
            "t = {}: desired CoM steps {:e} m > {step:e} m",
            sp.time,
            (d.com_position - prev.com_position).norm()
        );
        assert!((d.com_velocity - prev.com_velocity).norm() <= w_rate * step);
        assert!((d.dcm - end_point).norm() < 1e-12 && d.dcm_velocity == Vec3::zeros());
        prev = *d;
    }
    // (P5) over the whole standing time: the offset decays exactly as e^{−ω t}.
    let (first, last) = (
        &w.after.first().expect("after").1,
        &w.after.last().expect("after").1,
    );
    let span = last.time - first.time;
    let tail = (first.desired.com_position - end_point).norm() * (-w_rate * span).exp();
    assert!(
        ((prev.com_position - end_point).norm() - tail).abs() <= 1e-12,
        "desired CoM tail {:e} m vs (P5) {tail:e} m",
        (prev.com_position - end_point).norm()
    );
}

/// Measured on 2026-12-16: the largest true DCM error over `walk.yaml` in the ideal closed
/// loop is 2.48e-4 m. Guards against regressions; not a derived bound (the derived one, the
/// ZOH envelope of [`assert_within_zoh_envelope`], reaches 3.7e-4 m on this walk).
#[test]
fn closed_loop_walk_dcm_error_regression_guard() {
    let mut lp = Loop::ideal();
    lp.run(0.5);
    let w = walk(&mut lp, &plan("walk"), 7, 0.0);
    let b = b();
    let worst = w
        .ticks
        .iter()
        .map(|(truth, sp)| (true_dcm(truth, b) - sp.desired.dcm).norm())
        .fold(0.0, f64::max);
    assert!(worst < 3e-4, "max DCM error {worst} m");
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

/// Stands 4.5 s under the disturbance, checks the static true DCM error against the analysis,
/// then walks `walk.yaml` with it and stands 4 s more. Derived bounds throughout: the true
/// DCM error stays within the ZOH envelope of [`assert_within_zoh_envelope`] around the static
/// error e_s (the disturbances only shift the equilibrium of the sampled loop, which is exactly
/// e_s: the same recursion holds for e − e_s), from the first standing tick, where it is
/// |0 − e_s|, to the end; the envelope has decayed as (1 − k_ξ dt)ⁿ (e^{−18} after 4.5 s) when
/// the static error is checked. At the end the robot rests at the end point shifted by e_s,
/// within the bound of [`assert_com_settles`].
fn disturbed_walk(params: PlantParams, disturbance: StaticDisturbance) {
    let config = ControllerConfig::default();
    let mut lp = Loop::new(config, params);
    let b = b();
    let expected = analysis().static_error(&disturbance);
    let standing: Vec<(PlantState, Setpoint)> = (0..4501).map(|_| lp.tick()).collect();
    let envelope = assert_within_zoh_envelope(&standing, None, &expected, "standing");
    let (truth, sp) = standing.last().expect("ticks");
    let error = true_dcm(truth, b) - sp.desired.dcm;
    let left = envelope.last().copied().unwrap_or(f64::INFINITY);
    assert!(
        (error - expected).norm() <= left,
        "static DCM error {error:?}, analysis {expected:?}, envelope {left:e} m"
    );
    assert!(left < 1e-7, "the transient must have decayed: {left:e} m");
    assert!(expected.norm() > 5e-3, "the disturbance must be visible");

    let walk_plan = plan("walk");
    let w = walk(&mut lp, &walk_plan, 3, 4.0);
    assert_started_then_finished(&w, 3);
    let end = lp.plant.true_state();
    let run: Vec<(PlantState, Setpoint)> = standing
        .iter()
        .chain(&w.ticks)
        .chain(&w.after)
        .copied()
        .collect();
    let envelope = assert_within_zoh_envelope(&run, Some(&end), &expected, "disturbed walk");
    let mut states: Vec<PlantState> = w.after.iter().map(|(s, _)| *s).collect();
    states.push(end);
    let rest = end_point(&walk_plan) + expected;
    let settled = assert_com_settles(&states, &envelope[run.len() - w.after.len()..], &rest);
    assert!(
        settled < 1e-6,
        "the bound must say the robot has settled: {settled:e} m"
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
    disturbed_walk(params, disturbance);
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
    disturbed_walk(params, disturbance);
}

/// Largest change of the desired DCM [m] and its velocity [m/s] between consecutive ticks in
/// the first `n` ticks of a walk, including the step from the last standing tick, each
/// against its derived bound: the walk's trajectory starts with the initial transfer, a cubic
/// c₀ + c₁τ + c₂τ² + c₃τ³ (2.15) from the desired state at the submission, so over
/// τ ∈ [0, τ_n] it moves at most |c₁| + 2|c₂|τ_n + 3|c₃|τ_n² [m/s] with an acceleration of at
/// most 2|c₂| + 6|c₃|τ_n [m/s²]; a tick changes the DCM and its velocity by at most dt times
/// those (plus rounding). Standing before it, the desired DCM is at rest. The trajectory is
/// rebuilt here from the first walking tick's desired state, as the controller builds it
/// (D18), and must agree with the controller's samples. Returns the largest steps.
fn assert_smooth_start(w: &Walk, plan: &Plan, n: usize) -> (f64, f64) {
    let start = StartState::from_sample(&w.ticks[0].1.desired);
    let traj = Trajectory::from_state(plan, &start).expect("the walk's trajectory");
    let transfer = &traj.segments()[0];
    let tau_n = n as f64 * DT;
    assert!(
        transfer.length() > tau_n,
        "the first {n} ticks are in the initial transfer"
    );
    let [_, c1, c2, c3] = transfer.cubic.map(|c| c.norm());
    let rate = c1 + 2.0 * c2 * tau_n + 3.0 * c3 * tau_n * tau_n;
    let accel = 2.0 * c2 + 6.0 * c3 * tau_n;
    let (step_bound, velocity_bound) = (rate * DT + 1e-12, accel * DT + 1e-12);
    let mut prev = w.before.desired;
    let (mut dp, mut dv): (f64, f64) = (0.0, 0.0);
    for (i, (_, sp)) in w.ticks.iter().take(n).enumerate() {
        let s = traj.sample(i as f64 * DT);
        assert!(
            (s.dcm - sp.desired.dcm).norm() < 1e-12
                && (s.dcm_velocity - sp.desired.dcm_velocity).norm() < 1e-12,
            "tick {i}: the controller's desired DCM is not the trajectory's"
        );
        let (step, jump) = (
            (sp.desired.dcm - prev.dcm).norm(),
            (sp.desired.dcm_velocity - prev.dcm_velocity).norm(),
        );
        assert!(
            step <= step_bound,
            "tick {i}: DCM steps {step:e} m > {step_bound:e} m"
        );
        assert!(
            jump <= velocity_bound,
            "tick {i}: DCM velocity steps {jump:e} m/s > {velocity_bound:e} m/s"
        );
        dp = dp.max(step);
        dv = dv.max(jump);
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
    // Within the first 50 ms: per-tick steps of the C¹ trajectory, within their derived bounds
    // (measured: 4.2e-5 m and 9.3e-4 m/s per tick).
    let (dp, dv) = assert_smooth_start(&w, &first, 50);
    eprintln!("start: steps up to {dp:e} m, {dv:e} m/s per tick");

    // A second walk starts from the rest state the first one ended in (back to the start).
    let n = first.footsteps.len();
    let mut back = first.clone();
    back.footsteps = vec![first.footsteps[n - 1], first.footsteps[n - 2]];
    back.footsteps[0].duration = 0.5;
    back.initial_com = lp.controller.setpoint().desired.dcm + Vec3::new(0.03, 0.0, 0.0);
    let w2 = walk(&mut lp, &back, 2, 0.0);
    let s0 = &w2.ticks[0].1.desired;
    assert!((s0.dcm - w2.before.desired.dcm).norm() < 1e-12);
    let (dp, dv) = assert_smooth_start(&w2, &back, 50);
    eprintln!("second start: steps up to {dp:e} m, {dv:e} m/s per tick");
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
        "{:?} {:?} {:?} {}",
        c.state(),
        c.setpoint(),
        c.distributor().stats(),
        c.stats().distribution_errors
    )
}

/// Runs `n` ticks on both controllers with the same estimates and checks that they agree in
/// everything observable, events included.
fn assert_twins(a: &mut Controller, b: &mut Controller, from: f64, n: usize, com: Vec3) {
    for i in 0..n {
        let now = from + i as f64 * DT;
        let e = rest_estimate(now, com);
        let sa = *a.tick(now, Some(&e));
        let sb = *b.tick(now, Some(&e));
        assert_eq!(observable(a), observable(b), "tick {i}");
        assert_eq!(sa.events, sb.events, "tick {i}");
    }
}

fn stance_mismatch(index: usize, side: Side) -> impl Fn(&PlanRefusal) -> bool {
    move |e| {
        matches!(e, PlanRefusal::StanceMismatch { index: i, side: s, .. }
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
type Expected = Box<dyn Fn(&PlanRefusal) -> bool>;

#[test]
fn rejected_plans_change_nothing_and_a_valid_plan_still_walks() {
    let (mut a, mut b, com) = twins();
    let good = plan("walk");

    // Before any estimate.
    assert_eq!(a.submit_plan(&good, 1, 0.0), Err(PlanRefusal::NoEstimate));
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
                    PlanRefusal::Plan(PlanError::Invalid {
                        footstep: Some(3),
                        value: InvalidValue {
                            field: "duration",
                            ..
                        },
                    })
                )
            }),
        ),
        (seed, Box::new(|e| *e == PlanRefusal::SeedStart)),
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
                *e == PlanRefusal::VrpHeightMismatch {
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
        assert!(matches!(err, PlanRefusal::NonFiniteTime { .. }), "{err:?}");
        assert_twins(&mut a, &mut b, 0.8, 1, com);
    }
    // Within the stance tolerance (2 cm): accepted.
    let within = shifted(0, Vec3::new(0.015, 0.0, 0.0), 0.04);
    let now = 1.0;
    a.submit_plan(&within, 20, now).expect("within tolerance");
    b.submit_plan(&within, 20, now).expect("within tolerance");
    assert_twins(&mut a, &mut b, now, 3, com);

    // A plan listing the stance while walking: refused, the running plan carries on unchanged.
    let err = a
        .submit_plan(&good, 21, now + 0.5)
        .expect_err("stance while walking");
    assert_eq!(err, PlanRefusal::StanceWhileWalking { active: 20 });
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

/// A plan of the two stance feet of the default configuration only: stands 0.02 + 0.02 s.
fn short_stand() -> Plan {
    let mut stand = plan("walk");
    stand.footsteps.truncate(2);
    stand.footsteps[0].duration = 0.02;
    stand.footsteps[1].duration = 0.02;
    stand.double_support_duration = 0.01;
    stand
}

#[test]
fn each_tick_reports_its_plan_events_with_its_setpoint_and_none_are_lost() {
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let mut c = Controller::new(config.clone()).expect("controller");
    let stand = short_stand();
    let mut now = 0.0;
    assert!(c.tick(now, None).events.is_empty(), "waiting: no events");
    assert!(c
        .tick(now, Some(&rest_estimate(now, com)))
        .events
        .is_empty());
    // Twenty walks (40 events: more than the old queue of 8 held): every event comes with the
    // setpoint of the tick it happened in, and nothing else does.
    let mut reported = Vec::new();
    for walk in 0..20u32 {
        let id = 100 + walk;
        c.submit_plan(&stand, id, now).expect("stance plan");
        assert_eq!(c.walking_since(), Some(now));
        let submitted = now;
        // A non-finite tick reports nothing (and starts nothing).
        assert!(c.tick(f64::NAN, None).events.is_empty());
        let mut ticks = 0usize;
        loop {
            now += DT;
            ticks += 1;
            let sp = *c.tick(now, Some(&rest_estimate(now, com)));
            for e in sp.events.iter() {
                reported.push((ticks, e));
            }
            if sp.state == ControllerState::Standing {
                assert_eq!(c.walking_since(), None);
                break;
            }
            assert_eq!(c.walking_since(), Some(submitted));
            assert!(ticks < 100, "plan {id} did not end");
        }
        let expected_ticks = (0.04 / DT).round() as usize;
        // Derived tolerance: the end is seen on the first tick after it, at most one tick
        // late; one more for the rounding of the tick times.
        assert!(
            ticks.abs_diff(expected_ticks) <= 2,
            "plan {id} finished after {ticks} ticks"
        );
        assert_eq!(
            reported[reported.len() - 2..],
            [
                (1, PlanEvent::Started { plan_id: id }),
                (ticks, PlanEvent::Finished { plan_id: id })
            ],
            "Started on the first tick, Finished on the last"
        );
        // Standing: quiet.
        for _ in 0..3 {
            now += DT;
            assert!(c
                .tick(now, Some(&rest_estimate(now, com)))
                .events
                .is_empty());
        }
    }
    assert_eq!(reported.len(), 40);
}

#[test]
fn a_plan_is_reported_by_its_first_tick_and_none_is_taken_before_it() {
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let mut c = Controller::new(config).expect("controller");
    c.tick(0.0, Some(&rest_estimate(0.0, com)));
    let stand = short_stand();
    c.submit_plan(&stand, 7, 0.0).expect("stance plan");
    // Accepting reports nothing: the setpoint is still the last tick's.
    assert!(c.setpoint().events.is_empty());
    // Until the tick that starts plan 7, no other plan is taken (so a tick never has more than
    // one start to report).
    assert_eq!(
        c.plan_reference(),
        Err(PlanRefusal::NotYetStarted),
        "plan reference before the first tick"
    );
    let mut current = stand.clone();
    current.stance = StanceForm::Current;
    current.footsteps.clear();
    assert_eq!(
        c.submit_plan(&current, 8, 0.0),
        Err(PlanRefusal::NotYetStarted)
    );
    assert_eq!(c.walk().plan_id(), 7);
    let sp = *c.tick(DT, Some(&rest_estimate(DT, com)));
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [PlanEvent::Started { plan_id: 7 }]
    );
    assert!(matches!(
        c.plan_reference(),
        Ok(PlanReference::Walking { plan_id: 7, .. })
    ));
}

#[test]
fn a_plan_already_over_at_its_first_tick_reports_started_and_finished_together() {
    let config = ControllerConfig::default();
    let com = standing_com(&config);
    let mut c = Controller::new(config).expect("controller");
    c.tick(0.0, Some(&rest_estimate(0.0, com)));
    c.submit_plan(&short_stand(), 7, 0.0).expect("stance plan");
    // The loop stalls longer than the whole plan (0.04 s): its first tick is past its end.
    let now = 0.1;
    let sp = *c.tick(now, Some(&rest_estimate(now, com)));
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [
            PlanEvent::Started { plan_id: 7 },
            PlanEvent::Finished { plan_id: 7 }
        ]
    );
    assert_eq!(sp.events.len(), 2);
    assert_eq!(sp.state, ControllerState::Standing);
    assert_eq!(sp.plan_id, 7);
    let next = *c.tick(now + DT, Some(&rest_estimate(now + DT, com)));
    assert!(next.events.is_empty());
}

#[test]
fn one_tick_reports_replaced_started_and_finished_together() {
    // The most one tick can report (TickEvents::CAPACITY): a stop switched in, and over, by
    // the same tick.
    let mut lp = Loop::ideal();
    lp.run(0.1);
    let walk = plan("walk");
    lp.controller
        .submit_plan(&walk, 1, lp.now())
        .expect("walk accepted");
    let (_, first) = lp.tick();
    assert_eq!(
        first.events.iter().collect::<Vec<_>>(),
        [PlanEvent::Started { plan_id: 1 }]
    );
    lp.run(0.8);
    let mut stop = walk.clone();
    stop.stance = StanceForm::Current;
    stop.footsteps.clear();
    // A stop cannot be joined at every instant: offer it at the next ticks until it is taken.
    let mut offers = 0;
    while let Err(e) = lp.controller.submit_plan(&stop, 2, lp.now()) {
        offers += 1;
        assert!(offers < 1000, "stop never accepted: {e}");
        lp.tick();
    }
    assert_eq!(lp.controller.walk().plan_id(), 2, "switched in at once");
    // No second replacement before the tick that reports this one.
    assert_eq!(
        lp.controller.submit_plan(&stop, 3, lp.now()),
        Err(PlanRefusal::NotYetStarted)
    );
    // The loop stalls past the end of the stop's walk: the next tick reports all three.
    let later = lp.controller.walk().end_time() + 0.1;
    let e = lp.estimate();
    let sp = *lp.controller.tick(later, Some(&e));
    assert_eq!(
        sp.events.iter().collect::<Vec<_>>(),
        [
            PlanEvent::Replaced { plan_id: 1 },
            PlanEvent::Started { plan_id: 2 },
            PlanEvent::Finished { plan_id: 2 }
        ]
    );
    assert_eq!(sp.events.len(), TickEvents::CAPACITY);
    assert_eq!(lp.controller.state(), ControllerState::Standing);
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
    assert_eq!(lp.controller.stats().distribution_errors, 0);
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
        .chain(w.after.iter().map(|(_, sp)| sp))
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
        let loaded = |sp: &Setpoint| {
            (
                sp.distribution.feet.left.active,
                sp.distribution.feet.right.active,
            )
        };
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
    p.support = dcm_walking_core::plan::SupportMode::Single;
    p.footsteps.truncate(5);
    p
}

/// Derived bounds [N] on the per-tick change of one foot's normal force over a walk: within a
/// phase (the same feet loaded) and at touchdown / lift-off.
///
/// Each loaded foot is given the normal-force target t = f_min + a (F_z − 2 f_min) (P12),
/// F_z the requested vertical contact force and a its share; in single support the one foot
/// carries F_z. Per tick, |Δt| ≤ |Δa| (max F_z − 2 f_min) + max |ΔF_z| (a ∈ [0, 1]) with
/// * in a load transfer a = a₀ + (a₁ − a₀) s(p), s = 3p² − 2p³ (P13), whose slope is at most
///   1.5 (at p = ½): |Δa| ≤ 1.5 |a₁ − a₀| |Δp| (the progress p runs 0 → 1 over the window);
/// * standing (both feet down, no transfer), the eCMP ratio split (P14), a projection onto the
///   segment between the contact centres r_L, r_R: |Δa| ≤ |Δr_ecmp| / |r_R − r_L|, with the
///   commanded eCMP the distributor is given;
/// * at a change of phase with the same feet loaded (a transfer ending in standing, …) the
///   shares meet (the planner makes them continuous, D9), so the larger of the two sides'
///   rates applies: the largest |Δa| over the walk is used for every tick.
///
/// In a transfer the QP does not meet its targets exactly: it trades the load-target cost
/// against the CoP cost (§3.3, D12), whose minimum is the eCMP split, where the net moment
/// needs no CoP offset. Its forces lie between the two splits, so their step is bounded by
/// the larger of the two splits' steps (the eCMP split carrying F_z without the f_min
/// offsets), assuming the trade-off's weight varies slowly. At touchdown (lift-off) a foot
/// goes from 0 to (from) at least f_min, its target there, so the step is f_min plus the same
/// bound. A violation means the realised forces no longer follow their smooth targets.
fn load_step_bounds(w: &Walk, lp: &Loop) -> (f64, f64) {
    let config = lp.controller.config();
    let f_min = config.distribution.min_normal_force;
    let foot = config.foot;
    let sequence: Vec<&Setpoint> = std::iter::once(&w.before)
        .chain(w.ticks.iter().map(|(_, sp)| sp))
        .chain(w.after.iter().map(|(_, sp)| sp))
        .collect();
    let f_z = |sp: &Setpoint| sp.contact_wrench.force.z;
    let centre = |sp: &Setpoint, side: Side| {
        let pose = sp.desired.foot(side);
        let offset = foot
            .contact_region(sp.desired.phase.contact(side))
            .map_or(0.0, |r| r.offset);
        pose.position + pose.forward() * offset
    };
    let (mut fz_max, mut dfz_max): (f64, f64) = (0.0, 0.0);
    let (mut da_target, mut da_ecmp): (f64, f64) = (0.0, 0.0);
    for pair in sequence.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        fz_max = fz_max.max(f_z(a)).max(f_z(b));
        dfz_max = dfz_max.max((f_z(b) - f_z(a)).abs());
        let (pa, pb) = (&a.desired.phase, &b.desired.phase);
        if let (Some(ta), Some(tb)) = (pa.transfer, pb.transfer) {
            if ta.from == tb.from && tb.progress >= ta.progress {
                let slope = 1.5 * (tb.end_share - tb.start_share).abs();
                da_target = da_target.max(slope * (tb.progress - ta.progress));
            }
        }
        if pa.is_double_support() && pb.is_double_support() {
            let span = (centre(b, Side::Right) - centre(b, Side::Left)).norm();
            da_ecmp = da_ecmp.max((b.command.ecmp - a.command.ecmp).norm() / span);
        }
    }
    // Standing, the target is the eCMP split; in a transfer the QP's forces lie between the
    // target split and the eCMP split (which needs no CoP moment, and carries F_z without the
    // f_min offsets).
    let split_step = (da_target * (fz_max - 2.0 * f_min)).max(da_ecmp * fz_max);
    let inside = split_step + dfz_max + 1e-9;
    (inside, f_min + inside)
}

#[test]
fn every_accepted_example_plan_hands_the_load_over_without_jumps_or_saturation() {
    // Measured (plant driven by the realised per-foot force sum; max step inside phases /
    // at touchdown or lift-off [N], saturated ticks): before this test existed
    // walk 76.7 / 10.0 / 0, double 76.6 / 10.0 / 0, heel_to_toe 166.5 / 49.1 / 791 ticks;
    // now walk 2.5 / 10.0 / 0, double 2.5 / 10.0 / 0, heel_to_toe 2.5 / 10.3 / 0, against
    // the derived bounds of `load_step_bounds` (2.50 / 12.50 N, 2.65 / 12.65 N, 2.50 / 12.50 N).
    for name in ["walk", "double", "heel_to_toe"] {
        let mut lp = Loop::ideal();
        lp.run(0.3);
        let w = walk(&mut lp, &plan(name), 1, 1.0);
        let h = hand_over(&w);
        let (inside, switch) = load_step_bounds(&w, &lp);
        eprintln!("{name}: {h:?}; bounds {inside} N inside phases, {switch} N at switches");
        assert_eq!(h.saturated, 0, "{name}: saturated ticks");
        assert!(
            h.residual_force <= 1e-6 && h.residual_torque <= 1e-6,
            "{name}: residual {} N, {} N·m",
            h.residual_force,
            h.residual_torque
        );
        assert!(
            h.jump <= inside,
            "{name}: normal force steps {} N at t = {} s",
            h.jump,
            h.jump_at
        );
        assert!(
            h.switch_jump <= switch,
            "{name}: normal force steps {} N at touchdown / lift-off, t = {} s",
            h.switch_jump,
            h.switch_jump_at
        );
        // Not vacuous: a foot touching down carries at least f_min at once (a hard constraint
        // of the QP, (P11), met to the solver's accuracy).
        let f_min = lp.controller.config().distribution.min_normal_force;
        assert!(
            h.switch_jump >= f_min - 1e-6,
            "{name}: the f_min step must be seen"
        );
        assert_eq!(lp.controller.stats().distribution_errors, 0);
        assert_eq!(lp.controller.distributor().stats().fallbacks, 0);
    }
}

#[test]
fn a_single_support_rest_plan_hands_over_smoothly_except_at_its_instant_switches() {
    // `single` has no DS windows: the load moves from one foot to the other in one tick
    // (and onto both at the final corner), a step of the whole weight that no share can
    // avoid. Everywhere else (standing, the initial transfer, single supports) the forces
    // are continuous, nothing saturates. Measured: 0.31 N inside phases (derived bound of
    // `load_step_bounds`: 0.49 N), 353.2 N at the switches.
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
    let (inside, _) = load_step_bounds(&w, &lp);
    eprintln!("single: bound {inside} N inside phases");
    assert!(h.jump <= inside, "{h:?}");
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
            PlanRefusal::FootOffsetOffSole {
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
fn heel_to_toe_points_on_the_sole_edges_walk_on_line_contacts_regression_guard() {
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
    let (inside, switch) = load_step_bounds(&w, &lp);
    eprintln!("heel_to_toe on the edges: {h:?}; bounds {inside} N, {switch} N");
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
    // Regression guard, not derived bounds: the residual torque limits below are the values
    // measured on 2026-12-16 with some room: 2274 saturated ticks (1900 in single support,
    // residual torque ≤ 0.10 N·m; 73 in the windows, ≤ 1.96 N·m; 301 standing on the last
    // heel point, ≤ 0.19 N·m). The
    // VRP sits on the sole edge, so every outward correction of the DCM feedback (2.17a) is
    // beyond the support and is cut (in single support too); in the windows the cubic's
    // VRP also leaves the hull of the two lines for 73 ticks. The forces are still realised
    // (only moments are cut), the load steps stay within their derived bounds
    // (`load_step_bounds`) and the walk finishes.
    assert!(h.saturated > 0 && h.residual_torque < 2.5, "{h:?}");
    assert!(h.residual_force <= 1e-6, "{h:?}");
    assert!(kinds[0].1 < 0.2 && kinds[2].1 < 0.3, "{kinds:?}");
    assert!(h.jump <= inside && h.switch_jump <= switch, "{h:?}");
}
