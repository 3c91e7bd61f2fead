//! Tracking law (2.16)–(2.19): hand-computed values, and (2.17b) against (2.17a).

use dcm_walking_core::check::{InvalidValue, Rule};
use dcm_walking_core::tracking::{TrackingError, TrackingLaw, TrackingParams};
use dcm_walking_core::{Vec3, GRAVITY};
use proptest::prelude::*;

/// Δz_vrp = 0.04 g gives b = 0.2 s, ω = 5 1/s.
fn law(mass: f64, k_xi: f64) -> TrackingLaw {
    TrackingLaw::new(TrackingParams {
        mass,
        vrp_height: 0.04 * GRAVITY,
        k_xi,
    })
    .expect("valid parameters")
}

fn close(a: &Vec3, b: &Vec3, tol: f64) -> bool {
    (a - b).norm() <= tol
}

#[test]
fn command_matches_hand_computation() {
    let law = law(50.0, 2.0);
    assert!((law.b() - 0.2).abs() < 1e-15);
    assert!((law.omega() - 5.0).abs() < 1e-13);
    assert_eq!(law.mass(), 50.0);
    assert_eq!(law.k_xi(), 2.0);
    let x = Vec3::new(0.1, 0.0, 0.4);
    let v = Vec3::new(0.5, 0.0, 0.0);
    let xi_d = Vec3::new(0.15, 0.01, 0.4);
    let xi_d_dot = Vec3::new(0.25, 0.0, 0.0);
    let c = law.command(&x, &v, &xi_d, &xi_d_dot);
    // ξ = x + b ẋ = (0.2, 0, 0.4); e = (0.05, −0.01, 0).
    assert!(close(&c.dcm, &Vec3::new(0.2, 0.0, 0.4), 1e-15));
    assert!(close(&c.dcm_error, &Vec3::new(0.05, -0.01, 0.0), 1e-15));
    // r_vrp = ξ + k b e − b ξ̇_d = (0.2 + 0.02 − 0.05, −0.004, 0.4).
    assert!(close(&c.vrp, &Vec3::new(0.17, -0.004, 0.4), 1e-15));
    // r_ecmp = r_vrp − (0, 0, 0.3924).
    assert!(close(
        &c.ecmp,
        &Vec3::new(0.17, -0.004, 0.4 - 0.3924),
        1e-15
    ));
    // F = m/b² (x − r_vrp) = 1250 (−0.07, 0.004, 0).
    assert!(close(&c.total_force, &Vec3::new(-87.5, 5.0, 0.0), 1e-11));
    // F − m g = (−87.5, 5, 50 · 9.81).
    assert!(close(
        &c.contact_force,
        &Vec3::new(-87.5, 5.0, 490.5),
        1e-11
    ));
}

#[test]
fn at_rest_on_the_plan_the_feet_carry_the_weight() {
    let law = law(60.0, 3.0);
    let x = Vec3::new(0.3, -0.1, 0.9);
    let c = law.command(&x, &Vec3::zeros(), &x, &Vec3::zeros());
    assert!(close(&c.vrp, &x, 1e-15));
    assert!(close(&c.total_force, &Vec3::zeros(), 1e-12));
    assert!(close(
        &c.contact_force,
        &Vec3::new(0.0, 0.0, 60.0 * GRAVITY),
        1e-12
    ));
    assert!(close(
        &c.ecmp,
        &Vec3::new(0.3, -0.1, 0.9 - law.vrp_height()),
        1e-15
    ));
}

#[test]
fn invalid_parameters_give_typed_errors() {
    let good = TrackingParams {
        mass: 60.0,
        vrp_height: 0.8,
        k_xi: 3.0,
    };
    assert_eq!(
        TrackingLaw::new(TrackingParams {
            vrp_height: 0.0,
            ..good
        }),
        Err(TrackingError::Invalid(InvalidValue {
            field: "vrp_height",
            value: 0.0,
            rule: Rule::Positive
        }))
    );
    assert!(matches!(
        TrackingLaw::new(TrackingParams {
            k_xi: f64::INFINITY,
            ..good
        }),
        Err(TrackingError::Invalid(InvalidValue {
            field: "k_xi",
            rule: Rule::Finite,
            ..
        }))
    ));
    let msg = TrackingLaw::new(TrackingParams { mass: -2.0, ..good })
        .unwrap_err()
        .to_string();
    assert!(msg.contains("mass") && msg.contains("-2"), "{msg}");
}

fn vec3(range: f64) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// For a constant planned VRP r_vrp,d the desired DCM obeys ξ̇_d = ω (ξ_d − r_vrp,d) (2.7),
    /// and then (2.17b) equals (2.17a). For any desired state the law imposes ė = −k_ξ e on the
    /// ideal plant m ẍ = F_c (with ξ̇ = ẋ + b ẍ), and the contact force points from the
    /// commanded eCMP to the CoM (2.8).
    #[test]
    fn law_properties(
        mass in 10.0..150.0f64,
        vrp_height in 0.2..1.5f64,
        k_xi in 0.1..20.0f64,
        x in vec3(2.0), v in vec3(2.0), xi_d in vec3(2.0), vrp_d in vec3(2.0), xi_d_dot in vec3(2.0),
    ) {
        let law = TrackingLaw::new(TrackingParams { mass, vrp_height, k_xi }).unwrap();
        let planned_rate = (xi_d - vrp_d) * law.omega(); // (2.7)
        let c = law.command(&x, &v, &xi_d, &planned_rate);
        let r = law.vrp_for_constant_planned_vrp(&c.dcm, &xi_d, &vrp_d);
        prop_assert!((c.vrp - r).norm() < 1e-12, "{:?} vs {:?}", c.vrp, r);

        let c = law.command(&x, &v, &xi_d, &xi_d_dot);
        let accel = c.total_force / mass;
        let dcm_rate = v + accel * law.b();
        let e_dot = dcm_rate - xi_d_dot;
        prop_assert!((e_dot + c.dcm_error * k_xi).norm() < 1e-9 * (1.0 + e_dot.norm()));
        let along = (x - c.ecmp) * (mass / (law.b() * law.b()));
        prop_assert!((c.contact_force - along).norm() < 1e-9 * (1.0 + along.norm()));
    }
}
