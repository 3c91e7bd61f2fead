//! ZMP of CoM motion (P1), centre of pressure of a wrench (P2), net ZMP of two wrenches
//! (docs/theory.md §1).

use super::ContactError;
use crate::check::{finite, finite_vec};
use crate::types::{Vec3, Wrench, GRAVITY};

/// Normal forces \[N\] at or below this give no centre of pressure.
pub const MIN_NORMAL_FORCE_FOR_COP: f64 = 1e-9;

/// ZMP of a CoM motion on the horizontal plane z = `zmp_height` \[m\], (P1) ((1.2) solved for
/// the ZMP): x_ZMP,xy = x_G,xy − (z_G − z_ZMP)/(z̈_G + g) · ẍ_G,xy. `com_position` \[m\] and
/// `com_acceleration` [m/s²] are in the world frame; the result is a world point \[m\] with
/// z = `zmp_height`. The given z̈_G is used as it is, as in (1.2); the seed only assumes a
/// controlled height, z̈_G → 0 (docs/theory.md §5.1 D15). This is exact for a point mass with no
/// change of angular momentum.
pub fn zmp_from_com_motion(
    com_position: &Vec3,
    com_acceleration: &Vec3,
    zmp_height: f64,
) -> Result<Vec3, ContactError> {
    finite_vec("com_position", com_position)?;
    finite_vec("com_acceleration", com_acceleration)?;
    finite("zmp_height", zmp_height)?;
    let load = com_acceleration.z + GRAVITY;
    if load <= 0.0 {
        return Err(ContactError::NoGravityLoad {
            vertical_acceleration: com_acceleration.z,
        });
    }
    let height = com_position.z - zmp_height;
    if height <= 0.0 {
        return Err(ContactError::ComNotAbove {
            com_height: com_position.z,
            point_height: zmp_height,
        });
    }
    // (P1)
    let k = height / load;
    Ok(Vec3::new(
        com_position.x - k * com_acceleration.x,
        com_position.y - k * com_acceleration.y,
        zmp_height,
    ))
}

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

/// Net ZMP [m, world] of two contact wrenches on the plane z = `plane_height` \[m\]: both
/// moved to a common point of the plane and summed, then [`center_of_pressure`]. `a` is about
/// the world point `a_point`, `b` about `b_point`, both in world axes.
pub fn net_zmp(
    a: &Wrench,
    a_point: &Vec3,
    b: &Wrench,
    b_point: &Vec3,
    plane_height: f64,
) -> Result<Vec3, ContactError> {
    finite_vec("a_point", a_point)?;
    finite_vec("b_point", b_point)?;
    finite("plane_height", plane_height)?;
    let o = Vec3::new(0.0, 0.0, plane_height);
    let wa = a.moved_to(a_point, &o);
    let wb = b.moved_to(b_point, &o);
    let sum = Wrench {
        force: wa.force + wb.force,
        torque: wa.torque + wb.torque,
    };
    center_of_pressure(&sum, &o, plane_height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zmp_of_com_motion_hand_case() {
        // z_G − z_ZMP = 0.9, z̈ + g = 9.81 + 0.19 = 10, ẍ = (1, −2): shift −0.09·(1, −2).
        let zmp = zmp_from_com_motion(&Vec3::new(0.1, 0.2, 1.0), &Vec3::new(1.0, -2.0, 0.19), 0.1)
            .unwrap();
        assert!((zmp - Vec3::new(0.01, 0.38, 0.1)).norm() < 1e-12);
        assert!(matches!(
            zmp_from_com_motion(&Vec3::zeros(), &Vec3::new(0.0, 0.0, -10.0), -1.0),
            Err(ContactError::NoGravityLoad { .. })
        ));
        assert!(matches!(
            zmp_from_com_motion(&Vec3::zeros(), &Vec3::zeros(), 0.5),
            Err(ContactError::ComNotAbove { .. })
        ));
    }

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

    #[test]
    fn net_zmp_is_the_force_weighted_mean_of_the_cops() {
        // 300 N at (0, 0.1) and 100 N at (0.2, −0.1): ZMP = (0.05, 0.05).
        let pa = Vec3::new(0.0, 0.1, 0.0);
        let pb = Vec3::new(0.2, -0.1, 0.0);
        let a = Wrench {
            force: Vec3::new(0.0, 0.0, 300.0),
            torque: Vec3::zeros(),
        };
        let b = Wrench {
            force: Vec3::new(0.0, 0.0, 100.0),
            torque: Vec3::zeros(),
        };
        let zmp = net_zmp(&a, &pa, &b, &pb, 0.0).unwrap();
        assert!((zmp - Vec3::new(0.05, 0.05, 0.0)).norm() < 1e-12);
    }
}
