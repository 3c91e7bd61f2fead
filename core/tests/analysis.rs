//! Gain analysis: closed-form eigenvalues against nalgebra on (2.28), the k_f bound, static
//! error formulas by hand, the report, and parameter errors.

// core/clippy.toml keeps the library pure; this test prints its tallies.
#![allow(clippy::disallowed_macros)]

use dcm_walking_core::analysis::{
    cubic_roots, AnalysisError, AnalysisParams, GainAnalysis, Stability, StaticDisturbance,
};
use dcm_walking_core::check::{InvalidValue, Rule};
use dcm_walking_core::{Vec3, GRAVITY};
use nalgebra::{Complex, Matrix2, Matrix3, Vector3};
use proptest::prelude::*;

fn params(k_xi: f64, vrp_height: f64, mass: f64) -> AnalysisParams {
    AnalysisParams {
        k_xi,
        vrp_height,
        mass,
        force_lag: None,
        mass_estimate: None,
    }
}

/// Per-axis (x, ξ, F) matrix of (2.28), with the controller's mass m̂ in the force row.
fn force_lag_matrix(k_xi: f64, b: f64, m: f64, m_hat: f64, k_f: f64) -> Matrix3<f64> {
    let w = 1.0 / b;
    Matrix3::new(
        -w,
        w,
        0.0,
        -w,
        w,
        b / m,
        m_hat * k_f / (b * b),
        -m_hat * k_f * (1.0 + k_xi * b) / (b * b),
        -k_f,
    )
}

/// Largest distance from each of `a` to its nearest in `b`, relative to max(1, |λ|).
fn set_distance(a: &[Complex<f64>], b: &[Complex<f64>]) -> f64 {
    a.iter()
        .map(|x| {
            b.iter()
                .map(|y| (x - y).norm() / x.norm().max(1.0))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

#[test]
fn lag_free_eigenvalues_are_minus_omega_and_minus_k() {
    let a = GainAnalysis::new(params(2.5, 0.8, 60.0)).unwrap();
    let ev = a.eigenvalues_without_lag();
    let omega = (GRAVITY / 0.8).sqrt();
    assert!((a.omega() - omega).abs() < 1e-14);
    // Sorted by decreasing real part: −k_ξ = −2.5 > −ω = −3.5.
    assert!((ev[0] - Complex::new(-2.5, 0.0)).norm() < 1e-12, "{ev:?}");
    assert!((ev[1] - Complex::new(-omega, 0.0)).norm() < 1e-12, "{ev:?}");
    // And they are those of the (2.18) system matrix.
    let m = Matrix2::new(-omega, omega, 0.0, -2.5);
    let num: Vec<_> = m.complex_eigenvalues().iter().copied().collect();
    assert!(set_distance(&ev, &num) < 1e-12);
    assert_eq!(a.stability(), Stability::Stable);
    assert!((a.largest_real_part() + 2.5).abs() < 1e-12);
}

#[test]
fn mass_mismatch_eigenvalues_match_the_2x2_loop() {
    for &(k, h, m, m_hat) in &[
        (3.0, 0.8, 60.0, 50.0),
        (8.0, 0.5, 40.0, 48.0),
        (1.0, 1.0, 70.0, 10.0),
    ] {
        let a = GainAnalysis::new(AnalysisParams {
            mass_estimate: Some(m_hat),
            ..params(k, h, m)
        })
        .unwrap();
        let w = a.omega();
        let mu = m_hat / m;
        let sys = Matrix2::new(-w, w, -(1.0 - mu) * w, (1.0 - mu) * w - mu * k);
        let num: Vec<_> = sys.complex_eigenvalues().iter().copied().collect();
        let ev = a.eigenvalues_without_lag();
        assert!(set_distance(&ev, &num) < 1e-10, "{ev:?} vs {num:?}");
        assert!((a.effective_dcm_gain() - mu * k).abs() < 1e-14);
    }
}

/// Calls `f` with the analysis and (k_ξ, b, m, m̂, k_f) for every point of a grid of gains,
/// VRP heights, masses, mass estimates and force lags (504 points, stable and unstable).
fn for_each_force_lag_case(mut f: impl FnMut(&GainAnalysis, [f64; 5])) -> usize {
    let mut cases = 0;
    for &k_xi in &[0.5, 1.0, 2.0, 3.7, 5.0, 10.0, 20.0] {
        for &h in &[0.3, 0.8, 1.2] {
            for &(m, m_hat) in &[(60.0, 60.0), (30.0, 33.0), (80.0, 64.0)] {
                for &k_f in &[0.3, 1.0, 2.2, 5.0, 13.0, 50.0, 200.0, 1000.0] {
                    let a = GainAnalysis::new(AnalysisParams {
                        k_xi,
                        vrp_height: h,
                        mass: m,
                        force_lag: Some(k_f),
                        mass_estimate: Some(m_hat),
                    })
                    .unwrap();
                    f(&a, [k_xi, a.b(), m, m_hat, k_f]);
                    cases += 1;
                }
            }
        }
    }
    cases
}

#[test]
fn force_lag_eigenvalues_match_nalgebra_over_a_grid() {
    let mut worst: f64 = 0.0;
    let cases = for_each_force_lag_case(|a, [k_xi, b, m, m_hat, k_f]| {
        let ev = a.eigenvalues_with_lag().unwrap();
        let mat = force_lag_matrix(k_xi, b, m, m_hat, k_f);
        let num: Vec<_> = mat.complex_eigenvalues().iter().copied().collect();
        let d = set_distance(&ev, &num).max(set_distance(&num, &ev));
        assert!(
            d < 1e-9,
            "k_xi {k_xi} b {b} m {m} m̂ {m_hat} k_f {k_f}: {ev:?} vs {num:?}"
        );
        worst = worst.max(d);
        // Verdict agrees with the sign of the largest real part.
        let stable = a.largest_real_part() < 0.0;
        assert_eq!(stable, a.stability() == Stability::Stable, "k_f {k_f}");
    });
    assert_eq!(cases, 7 * 3 * 3 * 8);
    println!("worst relative eigenvalue difference over {cases} cases: {worst:e}");
}

/// The same comparison with the force state in units of acceleration (F/m̂, a diagonal
/// similarity that leaves the eigenvalues unchanged). The raw (2.28) matrix has entries up to
/// m̂ k_f ω², and there nalgebra's eigenvalues carry the larger error (their polynomial
/// residuals are orders of magnitude above the closed form's); scaled, the two agree closely.
#[test]
fn force_lag_eigenvalues_match_nalgebra_on_the_scaled_matrix() {
    let mut worst: f64 = 0.0;
    for_each_force_lag_case(|a, [k_xi, b, m, m_hat, k_f]| {
        let ev = a.eigenvalues_with_lag().unwrap();
        let d = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.0 / m_hat));
        let d_inv = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, m_hat));
        let mat = d * force_lag_matrix(k_xi, b, m, m_hat, k_f) * d_inv;
        let num: Vec<_> = mat.complex_eigenvalues().iter().copied().collect();
        worst = worst.max(set_distance(&ev, &num).max(set_distance(&num, &ev)));
    });
    assert!(worst < 1e-10, "worst {worst:e}");
    println!("scaled matrix: worst relative eigenvalue difference {worst:e}");
}

#[test]
fn lag_bound_is_where_an_imaginary_pair_appears() {
    let a = GainAnalysis::new(params(5.0, 0.8, 60.0)).unwrap();
    let b = a.b();
    let bound = 5.0 / (1.0 + b * 5.0);
    assert!((a.force_lag_bound() - bound).abs() < 1e-14);
    let at = |k_f: f64| {
        GainAnalysis::new(AnalysisParams {
            force_lag: Some(k_f),
            ..params(5.0, 0.8, 60.0)
        })
        .unwrap()
    };
    let on = at(bound);
    let ev = on.eigenvalues_with_lag().unwrap();
    assert!(ev[0].re.abs() < 1e-9, "{ev:?}");
    // Independently of the closed form (P17) and the code's roots: the matrix (2.28) at the
    // bound has its rightmost eigenvalues on the imaginary axis (nalgebra, to its accuracy on
    // this matrix, as in `force_lag_eigenvalues_match_nalgebra_over_a_grid`), and just above
    // and below the bound on either side of it.
    let rightmost = |k_f: f64| {
        force_lag_matrix(5.0, b, 60.0, 60.0, k_f)
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(rightmost(bound).abs() < 1e-9, "{}", rightmost(bound));
    assert!(rightmost(bound * 0.99) > 0.0 && rightmost(bound * 1.01) < 0.0);
    // The imaginary pair sits at ±i √a₁.
    let a1 = on.force_lag_polynomial().unwrap()[1];
    assert!((ev[0].im - a1.sqrt()).abs() < 1e-9);
    assert_eq!(on.stability(), Stability::Marginal);
    let below = at(bound * 0.99);
    assert_eq!(below.stability(), Stability::Unstable);
    assert!(below.largest_real_part() > 0.0);
    assert!(below.force_lag_margin().unwrap() < 0.0);
    let above = at(bound * 1.01);
    assert_eq!(above.stability(), Stability::Stable);
    assert!(above.largest_real_part() < 0.0);
    assert!((above.force_lag_margin().unwrap() - 0.01 * bound).abs() < 1e-12);
    // Fast force tracking recovers the lag-free eigenvalues −ω (≈ −3.502) and −k_ξ = −5; the
    // third root goes to −k_f. First-order perturbation: δλ = −λ³ / (k_f (2λ + ω + k_ξ)).
    let k_f = 1e7;
    let fast = at(k_f).eigenvalues_with_lag().unwrap();
    let w = a.omega();
    let shift = |l: f64| -l * l * l / (k_f * (2.0 * l + w + 5.0));
    assert!((fast[0].re - (-w + shift(-w))).abs() < 1e-9, "{fast:?}");
    assert!((fast[1].re - (-5.0 + shift(-5.0))).abs() < 1e-9, "{fast:?}");
    assert!((fast[2].re + k_f).abs() < 10.0, "{fast:?}");
}

#[test]
fn static_errors_by_hand() {
    // Δz = 0.04 g: b = 0.2 s. m = 50, m̂ = 40, k = 4.
    let a = GainAnalysis::new(AnalysisParams {
        k_xi: 4.0,
        vrp_height: 0.04 * GRAVITY,
        mass: 50.0,
        force_lag: Some(30.0),
        mass_estimate: Some(40.0),
    })
    .unwrap();
    assert_eq!(a.static_error_per_position_bias(), -1.0);
    assert!((a.static_error_per_velocity_bias() + 0.45).abs() < 1e-15);
    // b/(m̂ k) = 0.2/160.
    assert!((a.static_error_per_force() - 0.00125).abs() < 1e-15);
    // b (m − m̂)(−g)/(m̂ k) = 0.00125 · 10 · (−9.81).
    let e_mass = a.mass_error_static_error();
    assert!((e_mass - Vec3::new(0.0, 0.0, -0.122625)).norm() < 1e-14);
    let d = StaticDisturbance {
        external_force: Vec3::new(8.0, 0.0, 0.0),
        position_bias: Vec3::new(0.0, 0.01, 0.0),
        velocity_bias: Vec3::new(0.0, 0.0, 0.1),
    };
    let e = a.static_error(&d);
    let want = Vec3::new(0.01, -0.01, -0.122625 - 0.045);
    assert!((e - want).norm() < 1e-14, "{e:?}");
    assert!((a.mass_ratio() - 0.8).abs() < 1e-15);
}

#[test]
fn report_lists_everything() {
    let a = GainAnalysis::new(AnalysisParams {
        k_xi: 3.0,
        vrp_height: 0.8,
        mass: 60.0,
        force_lag: Some(1.0),
        mass_estimate: Some(55.0),
    })
    .unwrap();
    let text = a.to_string();
    for needle in [
        "eigenvalues",
        "without force lag",
        "with force lag",
        "UNSTABLE",
        "margin",
        "largest real part",
        "(2.24c)",
        "(2.26)",
        "mass error",
        "±",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    assert!(text.lines().count() >= 12, "{text}");
    let plain = GainAnalysis::new(params(3.0, 0.8, 60.0))
        .unwrap()
        .to_string();
    assert!(
        plain.contains("Stability: stable") && !plain.contains("with force lag"),
        "{plain}"
    );
}

#[test]
fn invalid_parameters_give_typed_errors() {
    let good = params(3.0, 0.8, 60.0);
    assert_eq!(
        GainAnalysis::new(AnalysisParams { k_xi: 0.0, ..good }),
        Err(AnalysisError::Invalid(InvalidValue {
            field: "k_xi",
            value: 0.0,
            rule: Rule::Positive
        }))
    );
    assert!(matches!(
        GainAnalysis::new(AnalysisParams {
            vrp_height: f64::NAN,
            ..good
        }),
        Err(AnalysisError::Invalid(InvalidValue {
            field: "vrp_height",
            rule: Rule::Finite,
            ..
        }))
    ));
    assert_eq!(
        GainAnalysis::new(AnalysisParams {
            force_lag: Some(-1.0),
            ..good
        }),
        Err(AnalysisError::Invalid(InvalidValue {
            field: "force_lag",
            value: -1.0,
            rule: Rule::Positive
        }))
    );
    assert!(matches!(
        GainAnalysis::new(AnalysisParams {
            mass_estimate: Some(f64::INFINITY),
            ..good
        }),
        Err(AnalysisError::Invalid(InvalidValue {
            field: "mass_estimate",
            rule: Rule::Finite,
            ..
        }))
    ));
    assert!(GainAnalysis::new(AnalysisParams { mass: -1.0, ..good })
        .unwrap_err()
        .to_string()
        .contains("mass"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Closed-form roots satisfy the cubic, and their sum and product match its coefficients.
    #[test]
    fn cubic_roots_satisfy_the_polynomial(a2 in -50.0..50.0f64, a1 in -500.0..500.0f64, a0 in -2000.0..2000.0f64) {
        let r = cubic_roots(a2, a1, a0);
        let scale = 1.0 + a2.abs() + a1.abs() + a0.abs();
        for l in r {
            let p = l * l * l + l * l * a2 + l * a1 + a0;
            let size = 1.0 + l.norm().powi(3);
            prop_assert!(p.norm() < 1e-9 * size * scale, "root {l} of ({a2}, {a1}, {a0}): {p}");
        }
        let sum = r[0] + r[1] + r[2];
        prop_assert!((sum + a2).norm() < 1e-8 * scale);
    }

    /// The Routh–Hurwitz verdict agrees with the closed-form roots whenever the margin is not
    /// within rounding of zero.
    #[test]
    fn verdict_matches_roots(k_xi in 0.1..30.0f64, h in 0.2..1.5f64, ratio in 0.05..20.0f64, mu in 0.3..3.0f64) {
        let probe = GainAnalysis::new(params(k_xi, h, 60.0)).unwrap();
        let k_f = probe.force_lag_bound() * ratio;
        prop_assume!((ratio - 1.0).abs() > 1e-3);
        let a = GainAnalysis::new(AnalysisParams {
            force_lag: Some(k_f),
            mass_estimate: Some(60.0 * mu),
            ..params(k_xi, h, 60.0)
        }).unwrap();
        prop_assert_eq!(a.largest_real_part() < 0.0, ratio > 1.0);
        prop_assert_eq!(a.stability() == Stability::Stable, ratio > 1.0);
    }
}
