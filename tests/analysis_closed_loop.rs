//! Closed-loop simulations (plant + tracking law at 1 kHz, zero-order hold) against the
//! analysis: convergence rate k_ξ, static errors (2.24c), (2.26), velocity bias and mass
//! mismatch, and the force-lag stability bound k_f > k_ξ / (1 + b k_ξ).

use dcm_walking::core::analysis::{AnalysisParams, GainAnalysis, StaticDisturbance};
use dcm_walking::core::plant::{ComPlant, PlantParams};
use dcm_walking::core::tracking::{TrackingLaw, TrackingParams};
use dcm_walking::core::Vec3;

const MASS: f64 = 60.0;
const VRP_HEIGHT: f64 = 0.8;
const DT: f64 = 0.001;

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
    let mut plant = ComPlant::new(params, Vec3::new(0.0, 0.0, 0.8)).unwrap();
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

/// ė = −k_ξ e (2.16) in simulation. With a zero-order hold the sampled loop also leaks a
/// little of the CoM mode (rate ω) into the DCM error, O(dt² ẋ / b) per tick; when k_ξ > ω the
/// CoM mode outlives the DCM mode, so the window must end before that residue dominates, and a
/// faster tick is used for the fastest gain.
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
        let (i1, i2) = ((t1 / dt).round() as usize, (t2 / dt).round() as usize);
        let rate = -(e[i2].norm() / e[i1].norm()).ln() / ((i2 - i1) as f64 * dt);
        println!("k_xi {k_xi}: simulated decay rate {rate}");
        assert!((rate / k_xi - 1.0).abs() < 5e-3, "k_xi {k_xi}: rate {rate}");
        // Straight-line decay: the direction of the error does not change.
        let dir = e[i1].normalize();
        assert!((e[i2].normalize() - dir).norm() < 1e-3, "k_xi {k_xi}");
    }
}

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
    for d in cases {
        let params = PlantParams {
            external_force: d.external_force,
            position_bias: d.position_bias,
            velocity_bias: d.velocity_bias,
            ..PlantParams::ideal(MASS)
        };
        let e = run(&law(MASS, k_xi), params, 15_000);
        let last = e.last().copied().unwrap();
        let want = a.static_error(&d);
        assert!((last - want).norm() < 1e-6, "{d:?}: {last:?} vs {want:?}");
        assert!(want.norm() > 1e-3, "the case must move the DCM: {want:?}");
    }
}

#[test]
fn mass_mismatch_static_error_matches_simulation() {
    let k_xi = 4.0;
    for m_hat in [48.0, 66.0] {
        for lag in [None, Some(30.0)] {
            let a = analysis(k_xi, lag, Some(m_hat));
            let params = PlantParams {
                force_lag: lag,
                ..PlantParams::ideal(MASS)
            };
            let e = run(&law(m_hat, k_xi), params, 15_000);
            let last = e.last().copied().unwrap();
            let want = a.mass_error_static_error();
            assert!(
                (last - want).norm() < 1e-6,
                "m̂ {m_hat} lag {lag:?}: {last:?} vs {want:?}"
            );
            assert!(want.z.abs() > 0.01);
        }
    }
}

#[test]
fn mass_mismatch_changes_the_decay_rate_as_predicted() {
    // With m̂ = 0.8 m and k_ξ = 1, the slow eigenvalue moves from −1 to the root of
    // λ² + μ(ω + k)λ + μωk nearest zero (both roots real here).
    let k_xi = 1.0;
    let m_hat = 0.8 * MASS;
    let a = analysis(k_xi, None, Some(m_hat));
    let slow = a.largest_real_part();
    let e = run(&law(m_hat, k_xi), PlantParams::ideal(MASS), 12_000);
    // Remove the static part; what is left decays at the slow rate.
    let s = a.mass_error_static_error();
    let (i1, i2) = (6000, 11_000);
    let rate = ((e[i2] - s).norm() / (e[i1] - s).norm()).ln() / ((i2 - i1) as f64 * DT);
    println!("m̂ = 0.8 m: simulated slow rate {rate}, predicted {slow}");
    assert!((rate / slow - 1.0).abs() < 5e-3, "rate {rate} vs {slow}");
    assert!((slow + k_xi).abs() > 0.1, "the case must differ from −k_xi");
}

/// 5 % either side of k_f = k_ξ/(1 + b k_ξ): the oscillation envelope grows or decays, at the
/// rate of the largest real part (±0.04 1/s here).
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
        // Envelope over windows of several oscillation periods (2π/4.1 ≈ 1.5 s), 60 s apart.
        let early = peak(&e[10_000..15_000]);
        let late = peak(&e[70_000..75_000]);
        let rate = (late / early).ln() / 60.0;
        let predicted = a.largest_real_part();
        println!("k_f = {factor} × bound: envelope rate {rate}, predicted {predicted}");
        assert!(
            (rate - predicted).abs() < 0.15 * predicted.abs(),
            "k_f {k_f}: rate {rate} vs {predicted}"
        );
        if converges {
            assert!(late < 0.2 * early, "k_f {k_f}: {late} vs {early}");
        } else {
            assert!(late > 5.0 * early, "k_f {k_f}: {late} vs {early}");
        }
    }
}
