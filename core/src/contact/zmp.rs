//! Centre of pressure of a wrench (P2) (docs/theory.md §1).

use super::ContactError;
use crate::check::{finite, finite_vec};
use crate::types::{Vec3, Wrench};

/// Normal forces \[N\] at or below this give no centre of pressure.
pub const MIN_NORMAL_FORCE_FOR_COP: f64 = 1e-9;

/// Centre of pressure (P2) [m, world] of a contact `wrench` (force \[N\], torque [N·m] about the
/// world point `reference`, world axes) on the horizontal plane z = `plane_height` \[m\]: the
/// point of that plane about which the horizontal torque vanishes. With o = (ref_x, ref_y,
/// plane_height) and τ_o = τ + (ref − o) × f: CoP = o + (−τ_o,y / f_z, τ_o,x / f_z, 0).
/// Fails when f_z ≤ [`MIN_NORMAL_FORCE_FOR_COP`].
pub fn center_of_pressure(
    wrench: &Wrench,
    reference: &Vec3,
    plane_height: f64,
) -> Result<Vec3, ContactError> {
    finite_vec("wrench.force", &wrench.force)?;
    finite_vec("wrench.torque", &wrench.torque)?;
    finite_vec("reference", reference)?;
    finite("plane_height", plane_height)?;
    let fz = wrench.force.z;
    if fz <= MIN_NORMAL_FORCE_FOR_COP {
        return Err(ContactError::NoNormalForce { normal_force: fz });
    }
    let o = Vec3::new(reference.x, reference.y, plane_height);
    let tau = wrench.moved_to(reference, &o).torque;
    Ok(Vec3::new(o.x - tau.y / fz, o.y + tau.x / fz, plane_height))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cop_of_a_force_at_a_point() {
        // A force f = (10, 0, 100) N applied at c = (0.05, −0.02, 0): about o = 0 the torque
        // is c × f; the CoP must give back c.
        let c = Vec3::new(0.05, -0.02, 0.0);
        let f = Vec3::new(10.0, 0.0, 100.0);
        let w = Wrench {
            force: f,
            torque: c.cross(&f),
        };
        let cop = center_of_pressure(&w, &Vec3::zeros(), 0.0).unwrap();
        assert!((cop - c).norm() < 1e-12);
        // The same wrench about a point 0.3 m above gives the same CoP on z = 0.
        let up = Vec3::new(0.0, 0.0, 0.3);
        let w_up = w.moved_to(&Vec3::zeros(), &up);
        assert!((center_of_pressure(&w_up, &up, 0.0).unwrap() - c).norm() < 1e-12);
        assert!(matches!(
            center_of_pressure(&Wrench::zero(), &Vec3::zeros(), 0.0),
            Err(ContactError::NoNormalForce { .. })
        ));
    }
}
