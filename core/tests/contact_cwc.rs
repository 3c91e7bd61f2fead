//! The 16-row contact wrench cone is sound (corner forces inside the friction pyramids never
//! violate a row) and tight (every row is reached by some extreme corner-force combination).

use dcm_walking_core::contact::{ContactWrenchCone, Pyramid, CWC_ROWS};
use dcm_walking_core::{Vec3, Wrench};
use proptest::prelude::*;

/// Corner positions of a rectangle of half-lengths (x, y), sole frame.
fn corners(x: f64, y: f64) -> [Vec3; 4] {
    [
        Vec3::new(x, y, 0.0),
        Vec3::new(-x, y, 0.0),
        Vec3::new(-x, -y, 0.0),
        Vec3::new(x, -y, 0.0),
    ]
}

/// Net wrench about the centre of forces f_i applied at the corners p_i: τ = Σ p_i × f_i.
fn net_wrench(points: &[Vec3; 4], forces: &[Vec3; 4]) -> Wrench {
    let mut w = Wrench::zero();
    for (p, f) in points.iter().zip(forces) {
        w.force += f;
        w.torque += p.cross(f);
    }
    w
}

fn scale(w: &Wrench) -> f64 {
    w.force.norm().max(1.0)
}

fn corner_force_strategy() -> impl Strategy<Value = (f64, f64, f64)> {
    // (f_z [N], tangential fractions in [−1, 1] of μ_p f_z).
    (0.0..500.0f64, -1.0..=1.0f64, -1.0..=1.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn rows_are_sound(
        half_length in prop_oneof![Just(0.0), 0.01..0.2f64],
        half_width in 0.01..0.1f64,
        friction in 0.1..1.2f64,
        circumscribed in any::<bool>(),
        c0 in corner_force_strategy(),
        c1 in corner_force_strategy(),
        c2 in corner_force_strategy(),
        c3 in corner_force_strategy(),
    ) {
        let pyramid = if circumscribed { Pyramid::Circumscribed } else { Pyramid::Inscribed };
        let cone = ContactWrenchCone::new(half_length, half_width, friction, pyramid).unwrap();
        let mu = cone.effective_friction();
        let forces = [c0, c1, c2, c3].map(|(fz, a, b)| Vec3::new(a * mu * fz, b * mu * fz, fz));
        let w = net_wrench(&corners(half_length, half_width), &forces);
        let values = cone.row_values(&w);
        for (i, v) in values.iter().enumerate() {
            prop_assert!(*v <= 1e-9 * scale(&w), "row {i} violated: {v}");
        }
        prop_assert!(cone.contains(&w, 1e-9));
        // The closed-form saturation leaves a feasible wrench unchanged.
        let s = cone.saturate(&w);
        prop_assert!((s.force - w.force).norm() + (s.torque - w.torque).norm() < 1e-9 * scale(&w));
    }

    #[test]
    fn saturation_lands_inside(
        fx in -300.0..300.0f64, fy in -300.0..300.0f64, fz in -50.0..500.0f64,
        tx in -60.0..60.0f64, ty in -60.0..60.0f64, tz in -30.0..30.0f64,
        half_length in prop_oneof![Just(0.0), 0.01..0.2f64],
    ) {
        let cone = ContactWrenchCone::new(half_length, 0.05, 0.7, Pyramid::Inscribed).unwrap();
        let w = Wrench { force: Vec3::new(fx, fy, fz), torque: Vec3::new(tx, ty, tz) };
        let s = cone.saturate(&w);
        prop_assert!(cone.contains(&s, 1e-12), "margin {}", cone.margin(&s));
    }
}

/// Every row is reached (value 0 with f_z > 0) by an extreme combination: each corner carries
/// either nothing or a unit normal force on one of the 4 edges of its pyramid (5⁴ cases).
#[test]
fn rows_are_tight() {
    for &(x, y) in &[(0.1, 0.05), (0.0, 0.05), (0.12, 0.12)] {
        for pyramid in [Pyramid::Inscribed, Pyramid::Circumscribed] {
            let cone = ContactWrenchCone::new(x, y, 0.6, pyramid).unwrap();
            let mu = cone.effective_friction();
            let choices = [
                None,
                Some((1.0, 1.0)),
                Some((1.0, -1.0)),
                Some((-1.0, 1.0)),
                Some((-1.0, -1.0)),
            ];
            let mut reached = [false; CWC_ROWS];
            let pts = corners(x, y);
            for code in 0..625usize {
                let mut forces = [Vec3::zeros(); 4];
                let mut c = code;
                for f in forces.iter_mut() {
                    if let Some((a, b)) = choices[c % 5] {
                        *f = Vec3::new(a * mu, b * mu, 1.0);
                    }
                    c /= 5;
                }
                let w = net_wrench(&pts, &forces);
                if w.force.z <= 0.0 {
                    continue;
                }
                let values = cone.row_values(&w);
                for (i, v) in values.iter().enumerate() {
                    assert!(*v <= 1e-12, "unsound row {i}: {v}");
                    if v.abs() <= 1e-12 {
                        reached[i] = true;
                    }
                }
            }
            for (i, r) in reached.iter().enumerate() {
                assert!(r, "row {i} never reached for X={x}, Y={y}, {pyramid:?}");
            }
        }
    }
}

/// A wrench just outside a face (the CoP 1 mm beyond the front edge) violates exactly that
/// face, so the cone is not larger than the rows say.
#[test]
fn cop_beyond_the_edge_is_outside() {
    let cone = ContactWrenchCone::new(0.1, 0.05, 0.6, Pyramid::Inscribed).unwrap();
    let f = Vec3::new(0.0, 0.0, 100.0);
    let on_edge = Wrench {
        force: f,
        torque: Vec3::new(0.1, 0.0, 0.0).cross(&f),
    };
    let beyond = Wrench {
        force: f,
        torque: Vec3::new(0.101, 0.0, 0.0).cross(&f),
    };
    assert!(cone.margin(&on_edge).abs() < 1e-12);
    assert!(cone.margin(&beyond) < 0.0);
    assert!(!cone.contains(&beyond, 1e-7));
}
