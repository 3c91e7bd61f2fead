//! Closed-loop simulations (plant + tracking law at 1 kHz, zero-order hold) against the
//! analysis: convergence rate k_ξ, static errors (2.24c), (2.26), velocity bias and mass
//! mismatch, and the force-lag stability bound k_f > k_ξ / (1 + b k_ξ). The reference for the
//! sampled loop is its exact discretisation, built here from the continuous model with the
//! matrix exponential (independent of the plant's closed-form integrator and of the law's
//! code), with a derived rounding bound.

// core/clippy.toml keeps the library pure; this test prints its tallies.
#![allow(clippy::disallowed_macros)]

use dcm_walking_core::analysis::{AnalysisParams, GainAnalysis, StaticDisturbance};
use dcm_walking_core::plant::{ComPlant, PlantParams};
use dcm_walking_core::tracking::{TrackingLaw, TrackingParams};
use dcm_walking_core::{Vec3, GRAVITY};
use nalgebra::{DMatrix, DVector};

const MASS: f64 = 60.0;
const VRP_HEIGHT: f64 = 0.8;
const DT: f64 = 0.001;

/// The initial CoM [m] of every run (at rest).
fn initial_com() -> Vec3 {
    Vec3::new(0.0, 0.0, 0.8)
}

/// Desired DCM at rest: over the initial CoM, plus an offset so the loop has work to do.
fn desired() -> Vec3 {
    Vec3::new(0.05, -0.03, 0.82)
}

fn law(mass: f64, k_xi: f64) -> TrackingLaw {
    TrackingLaw::new(TrackingParams {
        mass,
        vrp_height: VRP_HEIGHT,
        k_xi,
    })
    .unwrap()
}

/// Runs the loop for `steps` ticks of `DT` and returns the true DCM error ξ − ξ_d after every
/// tick.
fn run(law: &TrackingLaw, params: PlantParams, steps: usize) -> Vec<Vec3> {
    run_at(law, params, steps, DT)
}

/// As [`run`] with the tick `dt` [s].
fn run_at(law: &TrackingLaw, params: PlantParams, steps: usize, dt: f64) -> Vec<Vec3> {
    let mut plant = ComPlant::new(params, initial_com()).unwrap();
    let xi_d = desired();
    let mut errors = Vec::with_capacity(steps);
    for _ in 0..steps {
        let m = plant.measurement();
        let c = law.command(&m.com_position, &m.com_velocity, &xi_d, &Vec3::zeros());
        plant.step(plant.time(), dt, &c.contact_force).unwrap();
        let s = plant.true_state();
        errors.push(law.dcm(&s.com_position, &s.com_velocity) - xi_d);
    }
    errors
}

fn analysis(k_xi: f64, force_lag: Option<f64>, mass_estimate: Option<f64>) -> GainAnalysis {
    GainAnalysis::new(AnalysisParams {
        k_xi,
        vrp_height: VRP_HEIGHT,
        mass: MASS,
        force_lag,
        mass_estimate,
    })
    .unwrap()
}

/// The exact discretisation of the loop, per axis, in deviations from its equilibrium.
///
/// Derivation. Per axis the plant is ẍ = (F_contact + ΔF)/m + g, the contact force either the
/// command (held over the tick) or lagging it, Ḟ = −k_f (F − F_cmd) (2.27). The command
/// (2.19) with (2.17a) and ξ̇_d = 0, ξ̂ = x̂ + b v̂, is F_cmd = (m̂/b²)(x̂ − r) − m̂ g with
/// r = ξ̂ + k_ξ b (ξ̂ − ξ_d), i.e. F_cmd/m = −μ ω k_ξ x − μ (ω + k_ξ) v + const, μ = m̂/m; the
/// estimate biases, ΔF and the weight only move the constant. In deviations z = (u, v[, f])
/// from the equilibrium (u = x − x_eq, f = (F − F_eq)/m) the plant is ż = A z + B c with
/// the held input c = F_cmd/m − its equilibrium value = K z, K = μ [−ωk_ξ, −(ω + k_ξ)(, 0)];
/// A = [[0, 1], [0, 0]], B = (0, 1) without lag, A = [[0, 1, 0], [0, 0, 1], [0, 0, −k_f]],
/// B = (0, 0, k_f) with it. Over a tick, z_{i+1} = Φ z_i + Γ c_i with Φ = e^{A dt},
/// Γ = ∫₀^dt e^{As} ds B, both read off exp([[A, B], [0, 0]] dt); so z_{i+1} = (Φ + Γ K) z_i.
/// The equilibrium is the continuous one (v = 0, ẍ = 0, Ḟ = 0 hold for any dt), so the DCM
/// error tends to the static error e_s of the analysis in the sampled loop too.
fn sampled_loop(k_xi: f64, mu: f64, force_lag: Option<f64>, dt: f64) -> DMatrix<f64> {
    let w = (GRAVITY / VRP_HEIGHT).sqrt();
    let n = if force_lag.is_some() { 3 } else { 2 };
    let mut aug = DMatrix::zeros(n + 1, n + 1);
    aug[(0, 1)] = 1.0;
    match force_lag {
        None => aug[(1, 2)] = 1.0,
        Some(k_f) => {
            aug[(1, 2)] = 1.0;
            aug[(2, 2)] = -k_f;
            aug[(2, 3)] = k_f;
        }
    }
    let e = (aug * dt).exp();
    let phi = e.view((0, 0), (n, n)).into_owned();
    let gamma = e.view((0, n), (n, 1)).into_owned();
    let mut k = DMatrix::zeros(1, n);
    k[(0, 0)] = -mu * w * k_xi;
    k[(0, 1)] = -mu * (w + k_xi);
    phi + gamma * k
}

/// The DCM errors ξ − ξ_d [m] after each of `steps` ticks of the sampled model `m` from rest
/// at the initial CoM, with static error `e_s` (equilibrium x_eq = ξ_d + e_s, at rest) and the
/// initial contact-force deviation f₀ = ΔF/m (the lagged force starts at the weight), and a
/// derived bound on the rounding difference to a simulation: a rounding ≤ ρ per tick and
/// state component (ρ = 64ε (|x_eq| + max|z| + 1 m), a few dozen operations on values of that
/// size per tick, in the simulation or the model) reaches tick i through M^{i−j}, so the two
/// differ by at most ρ Σ_{j<i} ‖M^j‖_∞ (1 + b) per axis in the DCM, ×√3 < 2 for the norm.
fn model_errors(
    m: &DMatrix<f64>,
    e_s: &Vec3,
    external_force: &Vec3,
    steps: usize,
) -> (Vec<Vec3>, Vec<f64>) {
    let b = (VRP_HEIGHT / GRAVITY).sqrt();
    let n = m.nrows();
    let x_eq = desired() + e_s;
    let mut z: Vec<DVector<f64>> = (0..3)
        .map(|axis| {
            let mut v = DVector::zeros(n);
            v[0] = initial_com()[axis] - x_eq[axis];
            if n == 3 {
                v[2] = external_force[axis] / MASS;
            }
            v
        })
        .collect();
    let mut power = DMatrix::identity(n, n);
    let (mut sum, mut size) = (0.0, 0.0f64);
    let eps = f64::EPSILON / 2.0;
    let (mut errors, mut bounds) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    for _ in 0..steps {
        sum += power.abs().row_sum().max();
        power = m * power;
        for v in &mut z {
            *v = m * &*v;
            size = size.max(v.amax());
        }
        errors.push(Vec3::from_fn(|axis, _| z[axis][0] + b * z[axis][1]) + e_s);
        bounds.push(2.0 * 64.0 * eps * (x_eq.norm() + size + 1.0) * sum * (1.0 + b));
    }
    (errors, bounds)
}

/// Checks the simulated errors tick by tick against the sampled model (within its rounding
/// bound) and returns the largest difference relative to its bound.
fn assert_matches_model(label: &str, sim: &[Vec3], model: &(Vec<Vec3>, Vec<f64>)) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, ((s, e), bound)) in sim.iter().zip(&model.0).zip(&model.1).enumerate() {
        let miss = (s - e).norm();
        assert!(
            miss <= *bound,
            "{label}: tick {i}: simulation {s:?} vs sampled model {e:?}: {miss:e} > {bound:e}"
        );
        worst = worst.max(miss / bound);
    }
    worst
}

/// Decay rate [1/s] of the error norm between ticks i1 and i2.
fn decay_rate(e: &[Vec3], i1: usize, i2: usize, dt: f64) -> f64 {
    -(e[i2].norm() / e[i1].norm()).ln() / ((i2 - i1) as f64 * dt)
}

/// ė = −k_ξ e (2.16) in simulation. With a zero-order hold the sampled loop also leaks a
/// little of the CoM mode (rate ω) into the DCM error, O(dt² ẋ / b) per tick; when k_ξ > ω the
/// CoM mode outlives the DCM mode, so the window must end before that residue dominates, and a
/// faster tick is used for the fastest gain. Reference: the sampled model, tick by tick
/// (which also fixes the direction of the error); the model's own rate differs from k_ξ only
/// by the O(dt) effect of the hold, checked to stay below 0.5 % (a property of the model,
/// computed, not of the code).
#[test]
fn error_decays_at_rate_k_xi() {
    for (k_xi, dt, t1, t2) in [
        (1.0, 1e-3, 0.2, 1.2f64),
        (2.0, 1e-3, 0.2, 1.2),
        (4.0, 1e-3, 0.1, 0.6),
        (10.0, 1e-4, 0.05, 0.35),
    ] {
        let steps = (t2 / dt).round() as usize + 10;
        let e = run_at(&law(MASS, k_xi), PlantParams::ideal(MASS), steps, dt);
        let model = model_errors(
            &sampled_loop(k_xi, 1.0, None, dt),
            &Vec3::zeros(),
            &Vec3::zeros(),
            steps,
        );
        let fit = assert_matches_model(&format!("k_xi {k_xi}"), &e, &model);
        let (i1, i2) = ((t1 / dt).round() as usize, (t2 / dt).round() as usize);
        let rate = decay_rate(&e, i1, i2, dt);
        let predicted = decay_rate(&model.0, i1, i2, dt);
        println!(
            "k_xi {k_xi}: simulated decay rate {rate}, sampled model {predicted} \
             (simulation within {fit:.1e} of its rounding bound)"
        );
        assert!(
            (predicted / k_xi - 1.0).abs() < 5e-3,
            "k_xi {k_xi}: {predicted}"
        );
    }
}

/// The static errors of the analysis ((2.24c), (2.26), (P21)) in simulation. Derived
/// bound: the simulation follows the sampled model tick by tick, whose equilibrium is e_s
/// exactly and whose remaining transient after 15 s it computes (negligible: both modes,
/// −ω and −k_ξ, have decayed by e^{−50}); so the final error is within that transient plus the
/// rounding bound of [`model_errors`] of e_s.
#[test]
fn static_errors_match_2_24c_and_2_26() {
    let k_xi = 4.0;
    let a = analysis(k_xi, None, None);
    let cases = [
        StaticDisturbance {
            position_bias: Vec3::new(0.01, -0.02, 0.005),
            ..Default::default()
        },
        StaticDisturbance {
            external_force: Vec3::new(15.0, -8.0, 20.0),
            ..Default::default()
        },
        StaticDisturbance {
            velocity_bias: Vec3::new(0.02, 0.01, -0.01),
            ..Default::default()
        },
        StaticDisturbance {
            external_force: Vec3::new(-5.0, 12.0, 0.0),
            position_bias: Vec3::new(-0.004, 0.0, 0.01),
            velocity_bias: Vec3::new(0.0, -0.03, 0.0),
        },
    ];
    let steps = 15_000;
    let m = sampled_loop(k_xi, 1.0, None, DT);
    for d in cases {
        let params = PlantParams {
            external_force: d.external_force,
            position_bias: d.position_bias,
            velocity_bias: d.velocity_bias,
            ..PlantParams::ideal(MASS)
        };
        let e = run(&law(MASS, k_xi), params, steps);
        let want = a.static_error(&d);
        let model = model_errors(&m, &want, &d.external_force, steps);
        assert_matches_model(&format!("{d:?}"), &e, &model);
        let last = e.last().copied().unwrap();
        let bound = (model.0[steps - 1] - want).norm() + model.1[steps - 1];
        assert!(
            (last - want).norm() <= bound,
            "{d:?}: {last:?} vs {want:?}, bound {bound:e}"
        );
        assert!(want.norm() > 1e-3, "the case must move the DCM: {want:?}");
    }
}

/// The mass-mismatch static error (P20) in simulation, with and without force lag: as
/// [`static_errors_match_2_24c_and_2_26`], against the sampled model.
#[test]
fn mass_mismatch_static_error_matches_simulation() {
    let k_xi = 4.0;
    let steps = 15_000;
    for m_hat in [48.0, 66.0] {
        for lag in [None, Some(30.0)] {
            let a = analysis(k_xi, lag, Some(m_hat));
            let params = PlantParams {
                force_lag: lag,
                ..PlantParams::ideal(MASS)
            };
            let e = run(&law(m_hat, k_xi), params, steps);
            let want = a.mass_error_static_error();
            let m = sampled_loop(k_xi, m_hat / MASS, lag, DT);
            let model = model_errors(&m, &want, &Vec3::zeros(), steps);
            assert_matches_model(&format!("m̂ {m_hat} lag {lag:?}"), &e, &model);
            let last = e.last().copied().unwrap();
            let bound = (model.0[steps - 1] - want).norm() + model.1[steps - 1];
            assert!(
                (last - want).norm() <= bound,
                "m̂ {m_hat} lag {lag:?}: {last:?} vs {want:?}, bound {bound:e}"
            );
            assert!(want.z.abs() > 0.01);
        }
    }
}

/// With m̂ = 0.8 m and k_ξ = 1, the slow eigenvalue moves from −1 to the root of
/// λ² + μ(ω + k)λ + μωk nearest zero (both roots real here). Reference: the sampled model
/// tick by tick; its slow rate is the analysis' up to the O(dt) effect of the hold (checked to
/// stay below 0.5 %, a property of the model).
#[test]
fn mass_mismatch_changes_the_decay_rate_as_predicted() {
    let k_xi = 1.0;
    let m_hat = 0.8 * MASS;
    let a = analysis(k_xi, None, Some(m_hat));
    let slow = a.largest_real_part();
    let steps = 12_000;
    let e = run(&law(m_hat, k_xi), PlantParams::ideal(MASS), steps);
    // Remove the static part; what is left decays at the slow rate.
    let s = a.mass_error_static_error();
    let model = model_errors(
        &sampled_loop(k_xi, 0.8, None, DT),
        &s,
        &Vec3::zeros(),
        steps,
    );
    assert_matches_model("m̂ = 0.8 m", &e, &model);
    let (i1, i2) = (6000, 11_000);
    let rate =
        |e: &[Vec3]| ((e[i2] - s).norm() / (e[i1] - s).norm()).ln() / ((i2 - i1) as f64 * DT);
    let (simulated, sampled) = (rate(&e), rate(&model.0));
    println!(
        "m̂ = 0.8 m: simulated slow rate {simulated}, sampled model {sampled}, predicted {slow}"
    );
    assert!(
        (sampled / slow - 1.0).abs() < 5e-3,
        "rate {sampled} vs {slow}"
    );
    assert!((slow + k_xi).abs() > 0.1, "the case must differ from −k_xi");
}

/// 5 % either side of k_f = k_ξ/(1 + b k_ξ): the oscillation envelope grows or decays, at the
/// rate σ of the sampled model's dominant eigenvalue pair (within 0.015 1/s of the
/// continuous analysis' largest real part, ±0.04 1/s here: the hold's delay of dt/2 shifts
/// it). The simulation follows the sampled model tick by tick. Derived tolerance for the
/// envelope rate: after 10 s the real mode (≈ −2 1/s) is gone and |e| = e^{σt} √g(t) with g
/// periodic of period π/Ω (Ω the pair's frequency), so the peak over a window of several
/// periods is e^{σt*} √max g with t* within π/Ω of the window's end (σ > 0) or start
/// (σ < 0): the two peaks 60 s apart give σ to within |σ| π/(60 Ω), plus 1e-6 1/s for the
/// 1 ms sampling of the peaks.
#[test]
fn force_lag_bound_separates_divergence_from_convergence() {
    let k_xi = 5.0;
    let bound = analysis(k_xi, None, None).force_lag_bound();
    let steps = 80_000;
    let peak = |e: &[Vec3]| e.iter().map(|v| v.norm()).fold(0.0, f64::max);
    for (factor, converges) in [(0.95, false), (1.05, true)] {
        let k_f = bound * factor;
        let a = analysis(k_xi, Some(k_f), None);
        let params = PlantParams {
            force_lag: Some(k_f),
            ..PlantParams::ideal(MASS)
        };
        let e = run(&law(MASS, k_xi), params, steps);
        let m = sampled_loop(k_xi, 1.0, Some(k_f), DT);
        let model = model_errors(&m, &Vec3::zeros(), &Vec3::zeros(), steps);
        assert_matches_model(&format!("k_f {k_f}"), &e, &model);
        // The sampled model's dominant pair.
        let pair = m
            .complex_eigenvalues()
            .iter()
            .copied()
            .max_by(|p, q| p.norm().total_cmp(&q.norm()))
            .expect("eigenvalues");
        let (sigma, omega) = (pair.norm().ln() / DT, pair.arg().abs() / DT);
        // A sanity check of the model against the continuous analysis, not of the code: the
        // hold shifts σ by 0.004–0.005 1/s here.
        let continuous = a.largest_real_part();
        assert!(
            (sigma - continuous).abs() < 0.015,
            "{sigma} vs {continuous}"
        );
        // Envelope over windows of several oscillation periods (2π/4.1 ≈ 1.5 s), 60 s apart.
        let early = peak(&e[10_000..15_000]);
        let late = peak(&e[70_000..75_000]);
        let rate = (late / early).ln() / 60.0;
        let tolerance = sigma.abs() * std::f64::consts::PI / (60.0 * omega) + 1e-6;
        println!(
            "k_f = {factor} × bound: envelope rate {rate}, sampled model {sigma} ± {tolerance:.1e}, \
             continuous {continuous}"
        );
        assert!(
            (rate - sigma).abs() <= tolerance,
            "k_f {k_f}: rate {rate} vs {sigma} ± {tolerance}"
        );
        assert_eq!(sigma < 0.0, converges, "k_f {k_f}: σ = {sigma}");
        assert_eq!(late < early, converges, "k_f {k_f}: {late} vs {early}");
    }
}
