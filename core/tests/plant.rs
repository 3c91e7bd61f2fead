//! CoM plant: exact integration, pushes, lag, noise, delay, determinism, errors.

use dcm_walking_core::check::{InvalidValue, Rule};
use dcm_walking_core::plant::{ComPlant, PlantError, PlantParams, Push};
use dcm_walking_core::{Vec3, GRAVITY};

const MASS: f64 = 60.0;

fn weight() -> Vec3 {
    Vec3::new(0.0, 0.0, MASS * GRAVITY)
}

#[test]
fn free_fall_is_exact() {
    let x0 = Vec3::new(0.1, -0.2, 1.0);
    let mut plant = ComPlant::new(PlantParams::ideal(MASS), x0).unwrap();
    let dt = 0.01;
    for _ in 0..50 {
        plant.step(plant.time(), dt, &Vec3::zeros()).unwrap();
    }
    let s = plant.true_state();
    let t = s.time;
    assert!((t - 0.5).abs() < 1e-12);
    let want = x0 + Vec3::new(0.0, 0.0, -0.5 * GRAVITY * t * t);
    assert!(
        (s.com_position - want).norm() < 1e-12,
        "{:?}",
        s.com_position
    );
    assert!((s.com_velocity - Vec3::new(0.0, 0.0, -GRAVITY * t)).norm() < 1e-12);
    // One big step gives the same state.
    let mut one = ComPlant::new(PlantParams::ideal(MASS), x0).unwrap();
    one.step(0.0, 0.05, &Vec3::zeros()).unwrap();
    let want = x0 + Vec3::new(0.0, 0.0, -0.5 * GRAVITY * 0.05 * 0.05);
    assert!((one.true_state().com_position - want).norm() < 1e-15);
}

#[test]
fn constant_force_parabola_with_initial_velocity() {
    // Start at rest, accelerate, then coast: x(t) follows x0 + ½ a t² exactly.
    let mut plant = ComPlant::new(PlantParams::ideal(MASS), Vec3::zeros()).unwrap();
    let a = Vec3::new(0.3, -0.1, 0.2);
    let cmd = a * MASS + weight();
    for _ in 0..100 {
        plant.step(plant.time(), 0.001, &cmd).unwrap();
    }
    let t = plant.time();
    let s = plant.true_state();
    assert!((s.com_position - a * (0.5 * t * t)).norm() < 1e-13);
    assert!((s.com_velocity - a * t).norm() < 1e-13);
    assert_eq!(s.contact_force, cmd);
}

#[test]
fn a_plant_started_in_motion_measures_and_moves_from_its_initial_velocity() {
    // Started at x0 moving at v0 (a restarted estimator, where the robot really is): the first
    // measurement says so, and holding the weight it coasts, x = x0 + v0 t, exactly.
    let (x0, v0) = (Vec3::new(0.2, -0.05, 0.8), Vec3::new(0.35, -0.1, 0.0));
    let mut plant = ComPlant::in_motion(PlantParams::ideal(MASS), x0, v0).unwrap();
    let m = plant.measurement();
    assert_eq!((m.time, m.com_position, m.com_velocity), (0.0, x0, v0));
    assert_eq!(plant.true_state().contact_force, weight());
    for _ in 0..200 {
        plant.step(plant.time(), 0.001, &weight()).unwrap();
    }
    let s = plant.true_state();
    assert!(
        (s.com_position - (x0 + v0 * s.time)).norm() < 1e-13,
        "{s:?}"
    );
    assert_eq!(s.com_velocity, v0);
    // At rest it is ComPlant::new; a non-finite velocity is refused.
    let rest = ComPlant::in_motion(PlantParams::ideal(MASS), x0, Vec3::zeros()).unwrap();
    let new = ComPlant::new(PlantParams::ideal(MASS), x0).unwrap();
    assert_eq!(rest.true_state(), new.true_state());
    let bad = ComPlant::in_motion(PlantParams::ideal(MASS), x0, Vec3::new(f64::NAN, 0.0, 0.0));
    assert!(
        matches!(&bad, Err(PlantError::Invalid(InvalidValue { field, .. })) if *field == "initial_velocity"),
        "{bad:?}"
    );
}

#[test]
fn push_impulse_is_force_times_duration() {
    let force = Vec3::new(120.0, -40.0, 10.0);
    // Boundaries that do not fall on step boundaries.
    let push = Push {
        force,
        start: 0.01234,
        duration: 0.0567,
    };
    let params = PlantParams {
        pushes: vec![push],
        ..PlantParams::ideal(MASS)
    };
    let mut plant = ComPlant::new(params, Vec3::zeros()).unwrap();
    let dt = 0.002;
    for _ in 0..50 {
        plant.step(plant.time(), dt, &weight()).unwrap();
    }
    let s = plant.true_state();
    let dv = force * (push.duration / MASS);
    assert!((s.com_velocity - dv).norm() < 1e-13, "{:?}", s.com_velocity);
    // Position: accelerate during the push, then coast to t = 0.1.
    let t_end = push.start + push.duration;
    let want = dv * (0.5 * push.duration) + dv * (s.time - t_end);
    assert!((s.com_position - want).norm() < 1e-13);
    assert_eq!(plant.disturbance_force(0.02), force);
    assert_eq!(plant.disturbance_force(t_end), Vec3::zeros());
}

#[test]
fn external_force_accelerates() {
    let ext = Vec3::new(6.0, 0.0, -12.0);
    let params = PlantParams {
        external_force: ext,
        ..PlantParams::ideal(MASS)
    };
    let mut plant = ComPlant::new(params, Vec3::zeros()).unwrap();
    plant.step(0.0, 0.1, &weight()).unwrap();
    let v = plant.true_state().com_velocity;
    assert!((v - ext * (0.1 / MASS)).norm() < 1e-15);
}

#[test]
fn force_lag_follows_the_exponential() {
    let k_f = 20.0;
    let params = PlantParams {
        force_lag: Some(k_f),
        ..PlantParams::ideal(MASS)
    };
    let mut plant = ComPlant::new(params, Vec3::zeros()).unwrap();
    assert_eq!(plant.true_state().contact_force, weight());
    let cmd = weight() + Vec3::new(30.0, 0.0, 60.0);
    let dt = 0.005;
    for _ in 0..40 {
        plant.step(plant.time(), dt, &cmd).unwrap();
    }
    let t = plant.time();
    let s = plant.true_state();
    // Net force (F(t) − weight) = Δ (1 − e^{−k t}), Δ = (30, 0, 60).
    let delta = Vec3::new(30.0, 0.0, 60.0);
    let decay = (-k_f * t).exp();
    assert!((s.contact_force - (weight() + delta * (1.0 - decay))).norm() < 1e-10);
    let v = delta / MASS * (t - (1.0 - decay) / k_f);
    let x = delta / MASS * (0.5 * t * t - t / k_f + (1.0 - decay) / (k_f * k_f));
    assert!(
        (s.com_velocity - v).norm() < 1e-13,
        "{:?} vs {v:?}",
        s.com_velocity
    );
    assert!((s.com_position - x).norm() < 1e-13);
}

#[test]
fn noise_statistics_and_bias() {
    let bias_p = Vec3::new(0.01, -0.02, 0.005);
    let bias_v = Vec3::new(-0.1, 0.0, 0.05);
    let (sp, sv) = (0.003, 0.02);
    let params = PlantParams {
        position_bias: bias_p,
        velocity_bias: bias_v,
        noise_std_position: sp,
        noise_std_velocity: sv,
        seed: 7,
        ..PlantParams::ideal(MASS)
    };
    let x0 = Vec3::new(0.0, 0.0, 0.9);
    let mut plant = ComPlant::new(params, x0).unwrap();
    let n = 20_000usize;
    let (mut sum_p, mut sum_v) = (Vec3::zeros(), Vec3::zeros());
    let (mut sq_p, mut sq_v) = (Vec3::zeros(), Vec3::zeros());
    for _ in 0..n {
        plant.step(plant.time(), 0.001, &weight()).unwrap();
        let m = plant.measurement();
        let s = plant.true_state();
        assert_eq!(m.time, s.time);
        let ep = m.com_position - s.com_position - bias_p;
        let ev = m.com_velocity - s.com_velocity - bias_v;
        sum_p += ep;
        sum_v += ev;
        sq_p += ep.component_mul(&ep);
        sq_v += ev.component_mul(&ev);
    }
    let nf = n as f64;
    for axis in 0..3 {
        let mean_p = sum_p[axis] / nf;
        let mean_v = sum_v[axis] / nf;
        // Derived statistical bounds (the stream is seeded, so the test is deterministic):
        // the mean of n samples has the standard error σ/√n, allowed 4 of them; the sample
        // standard deviation has the relative standard error 1/√(2n) = 0.5 % for n = 20 000,
        // so 3 % is 6 of them.
        assert!(
            mean_p.abs() < 4.0 * sp / nf.sqrt(),
            "axis {axis} mean {mean_p}"
        );
        assert!(
            mean_v.abs() < 4.0 * sv / nf.sqrt(),
            "axis {axis} mean {mean_v}"
        );
        let std_p = (sq_p[axis] / nf - mean_p * mean_p).sqrt();
        let std_v = (sq_v[axis] / nf - mean_v * mean_v).sqrt();
        assert!((std_p / sp - 1.0).abs() < 0.03, "axis {axis} std {std_p}");
        assert!((std_v / sv - 1.0).abs() < 0.03, "axis {axis} std {std_v}");
    }
    // The true state is not disturbed by the noise.
    assert!((plant.true_state().com_position - x0).norm() < 1e-12);
}

fn noisy(seed: u64) -> PlantParams {
    PlantParams {
        noise_std_position: 0.01,
        noise_std_velocity: 0.1,
        seed,
        ..PlantParams::ideal(MASS)
    }
}

fn stream(plant: &mut ComPlant, steps: usize) -> Vec<(Vec3, Vec3)> {
    (0..steps)
        .map(|_| {
            plant.step(plant.time(), 0.001, &weight()).unwrap();
            let m = plant.measurement();
            (m.com_position, m.com_velocity)
        })
        .collect()
}

#[test]
fn same_seed_same_stream_and_reset_replays() {
    let mut a = ComPlant::new(noisy(99), Vec3::zeros()).unwrap();
    let mut b = ComPlant::new(noisy(99), Vec3::zeros()).unwrap();
    let mut c = ComPlant::new(noisy(100), Vec3::zeros()).unwrap();
    let sa = stream(&mut a, 200);
    assert_eq!(sa, stream(&mut b, 200));
    let sc = stream(&mut c, 200);
    assert!(sa.iter().zip(&sc).all(|(p, q)| p != q));
    a.reset(Vec3::zeros()).unwrap();
    assert_eq!(a.time(), 0.0);
    assert_eq!(sa, stream(&mut a, 200));
}

#[test]
fn delay_is_exact() {
    let delay = 0.013;
    let dt = 0.001;
    let params = PlantParams {
        delay,
        min_step: dt,
        ..PlantParams::ideal(MASS)
    };
    let mut plant = ComPlant::new(params, Vec3::zeros()).unwrap();
    let cmd = weight() + Vec3::new(50.0, -20.0, 5.0);
    let mut history = vec![plant.true_state()];
    for k in 0..200usize {
        plant.step(plant.time(), dt, &cmd).unwrap();
        history.push(plant.true_state());
        let m = plant.measurement();
        let lag = (delay / dt).round() as usize;
        let index = (k + 1).saturating_sub(lag);
        let then = history[index];
        assert!(
            (m.time - then.time).abs() < 1e-12,
            "step {k}: {} vs {}",
            m.time,
            then.time
        );
        assert_eq!(m.com_position, then.com_position, "step {k}");
        assert_eq!(m.com_velocity, then.com_velocity, "step {k}");
    }
}

#[test]
fn delay_with_uneven_steps() {
    // Steps alternate 1 ms and 3 ms; the measurement is the newest sample at or before t − d.
    let delay = 0.01;
    let params = PlantParams {
        delay,
        min_step: 0.001,
        ..PlantParams::ideal(MASS)
    };
    let mut plant = ComPlant::new(params, Vec3::zeros()).unwrap();
    let mut history = vec![plant.true_state()];
    let cmd = weight() + Vec3::new(10.0, 0.0, 0.0);
    for k in 0..100 {
        let dt = if k % 2 == 0 { 0.001 } else { 0.003 };
        plant.step(plant.time(), dt, &cmd).unwrap();
        history.push(plant.true_state());
        let target = plant.time() - delay + 1e-9;
        let want = history
            .iter()
            .rev()
            .find(|s| s.time <= target)
            .unwrap_or(&history[0]);
        let m = plant.measurement();
        assert_eq!(m.time, want.time, "step {k}");
        assert_eq!(m.com_position, want.com_position);
    }
}

#[test]
fn invalid_parameters_give_typed_errors() {
    let x0 = Vec3::zeros();
    let bad = |p: PlantParams| ComPlant::new(p, x0).unwrap_err();
    let ideal = PlantParams::ideal(MASS);
    assert_eq!(
        bad(PlantParams::ideal(0.0)),
        PlantError::Invalid(InvalidValue {
            field: "mass",
            value: 0.0,
            rule: Rule::Positive
        })
    );
    assert!(matches!(
        bad(PlantParams {
            force_lag: Some(f64::NAN),
            ..ideal.clone()
        }),
        PlantError::Invalid(InvalidValue {
            field: "force_lag",
            rule: Rule::Finite,
            ..
        })
    ));
    assert!(matches!(
        bad(PlantParams {
            external_force: Vec3::new(0.0, f64::INFINITY, 0.0),
            ..ideal.clone()
        }),
        PlantError::Invalid(InvalidValue {
            field: "external_force",
            rule: Rule::Finite,
            ..
        })
    ));
    let push = Push {
        force: Vec3::zeros(),
        start: 0.1,
        duration: 0.1,
    };
    assert_eq!(
        bad(PlantParams {
            pushes: vec![
                push,
                Push {
                    duration: -1.0,
                    ..push
                }
            ],
            ..ideal.clone()
        }),
        PlantError::InvalidPush {
            index: 1,
            invalid: InvalidValue {
                field: "duration",
                value: -1.0,
                rule: Rule::Positive
            }
        }
    );
    assert!(matches!(
        bad(PlantParams {
            pushes: vec![Push {
                force: Vec3::new(f64::NAN, 0.0, 0.0),
                ..push
            }],
            ..ideal.clone()
        }),
        PlantError::InvalidPush {
            index: 0,
            invalid: InvalidValue {
                field: "force",
                rule: Rule::Finite,
                ..
            }
        }
    ));
    assert_eq!(
        bad(PlantParams {
            noise_std_velocity: -0.1,
            ..ideal.clone()
        }),
        PlantError::Invalid(InvalidValue {
            field: "noise_std_velocity",
            value: -0.1,
            rule: Rule::NonNegative
        })
    );
    assert!(matches!(
        bad(PlantParams {
            delay: -0.01,
            ..ideal.clone()
        }),
        PlantError::Invalid(InvalidValue {
            field: "delay",
            rule: Rule::NonNegative,
            ..
        })
    ));
    assert!(matches!(
        bad(PlantParams {
            min_step: 0.2,
            ..ideal.clone()
        }),
        PlantError::StepBounds { .. }
    ));
    assert!(matches!(
        bad(PlantParams {
            delay: 100.0,
            min_step: 1e-6,
            ..ideal.clone()
        }),
        PlantError::DelayTooLong { .. }
    ));
    assert!(matches!(
        ComPlant::new(ideal.clone(), Vec3::new(f64::NAN, 0.0, 0.0)),
        Err(PlantError::Invalid(InvalidValue {
            field: "initial_com",
            rule: Rule::Finite,
            ..
        }))
    ));
    let msg = bad(PlantParams::ideal(-3.0)).to_string();
    assert!(msg.contains("mass") && msg.contains("-3"), "{msg}");
}

#[test]
fn bad_step_inputs_change_nothing() {
    let mut plant = ComPlant::new(PlantParams::ideal(MASS), Vec3::zeros()).unwrap();
    plant.step(0.0, 0.01, &Vec3::zeros()).unwrap();
    let before = plant.true_state();
    let meas = plant.measurement();
    let t = plant.time();
    assert!(matches!(
        plant.step(t, 0.0, &weight()),
        Err(PlantError::StepOutOfRange { .. })
    ));
    assert!(matches!(
        plant.step(t, 1.0, &weight()),
        Err(PlantError::StepOutOfRange { .. })
    ));
    assert!(matches!(
        plant.step(t, f64::NAN, &weight()),
        Err(PlantError::Invalid(InvalidValue {
            field: "dt",
            rule: Rule::Finite,
            ..
        }))
    ));
    assert!(matches!(
        plant.step(t + 0.5, 0.01, &weight()),
        Err(PlantError::TimeMismatch { .. })
    ));
    assert!(matches!(
        plant.step(f64::NAN, 0.01, &weight()),
        Err(PlantError::Invalid(InvalidValue {
            field: "t",
            rule: Rule::Finite,
            ..
        }))
    ));
    assert!(matches!(
        plant.step(t, 0.01, &Vec3::new(0.0, 0.0, f64::NAN)),
        Err(PlantError::Invalid(InvalidValue {
            field: "commanded_contact_force",
            rule: Rule::Finite,
            ..
        }))
    ));
    assert!(plant.reset(Vec3::new(f64::INFINITY, 0.0, 0.0)).is_err());
    assert_eq!(plant.true_state(), before);
    assert_eq!(plant.measurement(), meas);
}
