//! Contacts: foot geometry, support polygon and ZMP (seed section 1), the contact wrench cone
//! of a rectangular sole (spec 3.2, Caron, Pham and Nakamura 2015) and the distribution of the
//! total contact force over the feet (single support closed form, double support QP with
//! clarabel).
//!
//! Frames used here:
//! * **world**: z up (spec "Conventions").
//! * **sole frame** of a foot: origin at the sole centre ([`FootPose::position`]), x along
//!   [`FootPose::forward`], y along [`FootPose::leftward`], z the contact normal pointing into
//!   the robot (world up: soles are horizontal, a [`FootPose`] only carries a yaw).
//! * A wrench as a 6-vector is ordered (f_x, f_y, f_z, τ_x, τ_y, τ_z), \[N\] and [N·m].

mod cwc;
mod distribution;
mod polygon;
mod zmp;

pub use cwc::{ContactWrenchCone, Pyramid, CWC_ROWS};
pub use distribution::{
    ratio_share, smooth_transfer_share, transfer_share, ContactDistributor, ContactRequest,
    Distribution, DistributionMethod, DistributionParams, DistributorStats, FootWrenchResult,
};
pub use polygon::{ContactPoints, SupportPolygon, MAX_POLYGON_VERTICES};
pub use zmp::{center_of_pressure, net_zmp, zmp_from_com_motion, MIN_NORMAL_FORCE_FOR_COP};

use crate::types::{FootContact, FootPose, Vec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the contact module. Each names the offending field and its value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A parameter is out of its range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// An input quantity is NaN or infinite.
    #[error("input `{field}` is not finite (value {value})")]
    NonFinite {
        /// Name of the input field.
        field: &'static str,
        /// The rejected value (the first non-finite component).
        value: f64,
    },
    /// A CoP / ZMP is undefined because the normal force is (nearly) zero or pulls.
    #[error("normal force {normal_force} N is too small for a centre of pressure")]
    NoNormalForce {
        /// The normal force \[N\].
        normal_force: f64,
    },
    /// The ZMP of CoM motion (1.2) is undefined: z̈_G + g ≤ 0 (falling faster than gravity).
    #[error(
        "vertical CoM acceleration {vertical_acceleration} m/s² gives z̈ + g ≤ 0: ZMP undefined"
    )]
    NoGravityLoad {
        /// The vertical CoM acceleration z̈_G [m/s²].
        vertical_acceleration: f64,
    },
    /// The CoM is not above a plane or contact point it must be above (1.2), VHP projection.
    #[error("CoM height {com_height} m is not above the point at height {point_height} m")]
    ComNotAbove {
        /// CoM height z_G \[m\].
        com_height: f64,
        /// Height of the plane or contact point \[m\].
        point_height: f64,
    },
    /// More points than the fixed-capacity polygon can hold.
    #[error("{count} points given, at most {capacity} fit in a support polygon")]
    TooManyPoints {
        /// Number of points given.
        count: usize,
        /// Capacity ([`MAX_POLYGON_VERTICES`]).
        capacity: usize,
    },
    /// The QP solver could not be set up (construction only).
    #[error("QP solver setup failed: {0}")]
    SolverSetup(String),
}

/// Checks that a value is finite.
pub(crate) fn check_finite(field: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ContactError::NonFinite { field, value })
    }
}

/// Checks that every component of a vector is finite.
pub(crate) fn check_finite_vec(field: &'static str, v: &Vec3) -> Result<(), ContactError> {
    v.iter().try_for_each(|&c| check_finite(field, c))
}

/// Checks a strictly positive, finite parameter.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ContactError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Checks a non-negative, finite parameter.
pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ContactError::InvalidParameter {
            name,
            value,
            reason: "must be finite and ≥ 0",
        })
    }
}

/// The sole of a foot: a rectangle of `length` × `width` \[m\] centred on the sole centre
/// ([`FootPose::position`]), its long axis along [`FootPose::forward`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootGeometry {
    /// Sole length along the foot's forward axis \[m\], > 0.
    pub length: f64,
    /// Sole width along the foot's leftward axis \[m\], > 0.
    pub width: f64,
}

/// The contact area of one foot in its sole frame: a rectangle of half-lengths
/// (`half_length`, `half_width`) \[m\] centred `offset` \[m\] ahead of the sole centre along the
/// forward axis. A line contact (heel or toe) is the degenerate rectangle of zero length
/// centred on that edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRegion {
    /// Position of the region centre (the cone's reference point) along the sole x axis \[m\].
    pub offset: f64,
    /// Half-length X along the sole x axis \[m\] (0 for a line contact).
    pub half_length: f64,
    /// Half-width Y along the sole y axis \[m\].
    pub half_width: f64,
}

impl FootGeometry {
    /// A validated sole rectangle: `length` and `width` \[m\] finite and > 0.
    pub fn new(length: f64, width: f64) -> Result<FootGeometry, ContactError> {
        let g = FootGeometry { length, width };
        g.validate()?;
        Ok(g)
    }

    /// Checks the fields (for values built with the public fields).
    pub fn validate(&self) -> Result<(), ContactError> {
        check_positive("foot.length", self.length)?;
        check_positive("foot.width", self.width)
    }

    /// The four sole corners in the world frame \[m\], counter-clockwise seen from above:
    /// rear-right, front-right, front-left, rear-left.
    pub fn corners(&self, pose: &FootPose) -> [Vec3; 4] {
        let fx = pose.forward() * (0.5 * self.length);
        let ly = pose.leftward() * (0.5 * self.width);
        let c = pose.position;
        [c - fx - ly, c + fx - ly, c + fx + ly, c - fx + ly]
    }

    /// The contact region of a contact state in the sole frame; `None` for a swing foot.
    /// Flat: the whole rectangle. Heel / Toe: the rear / front edge as a zero-length
    /// rectangle centred on it.
    pub fn contact_region(&self, contact: FootContact) -> Option<ContactRegion> {
        let half_length = 0.5 * self.length;
        let half_width = 0.5 * self.width;
        match contact {
            FootContact::Swing => None,
            FootContact::Flat => Some(ContactRegion {
                offset: 0.0,
                half_length,
                half_width,
            }),
            FootContact::Heel => Some(ContactRegion {
                offset: -half_length,
                half_length: 0.0,
                half_width,
            }),
            FootContact::Toe => Some(ContactRegion {
                offset: half_length,
                half_length: 0.0,
                half_width,
            }),
        }
    }

    /// The active contact points in the world frame \[m\]: Flat the 4 corners
    /// (counter-clockwise), Heel / Toe the 2 corners of the rear / front edge, Swing none.
    pub fn contact_points(&self, pose: &FootPose, contact: FootContact) -> ContactPoints {
        let [rr, fr, fl, rl] = self.corners(pose);
        match contact {
            FootContact::Swing => ContactPoints::from_slice(&[]),
            FootContact::Flat => ContactPoints::from_slice(&[rr, fr, fl, rl]),
            FootContact::Heel => ContactPoints::from_slice(&[rr, rl]),
            FootContact::Toe => ContactPoints::from_slice(&[fr, fl]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foot_geometry_rejects_bad_sizes() {
        assert!(FootGeometry::new(0.2, 0.1).is_ok());
        assert!(matches!(
            FootGeometry::new(0.0, 0.1),
            Err(ContactError::InvalidParameter {
                name: "foot.length",
                ..
            })
        ));
        assert!(matches!(
            FootGeometry::new(0.2, f64::NAN),
            Err(ContactError::InvalidParameter {
                name: "foot.width",
                ..
            })
        ));
    }

    #[test]
    fn corners_follow_yaw_and_contact_state() {
        let g = FootGeometry::new(0.2, 0.1).unwrap();
        let pose = FootPose {
            position: Vec3::new(1.0, 2.0, 0.3),
            yaw: std::f64::consts::FRAC_PI_2,
        };
        // Forward is world +y, leftward world −x.
        let c = g.corners(&pose);
        assert!((c[0] - Vec3::new(1.05, 1.9, 0.3)).norm() < 1e-12); // rear-right
        assert!((c[2] - Vec3::new(0.95, 2.1, 0.3)).norm() < 1e-12); // front-left
        let toe = g.contact_points(&pose, FootContact::Toe);
        assert_eq!(toe.len(), 2);
        assert!(toe.as_slice().iter().all(|p| (p.y - 2.1).abs() < 1e-12));
        assert!(g.contact_points(&pose, FootContact::Swing).is_empty());
        let heel = g.contact_region(FootContact::Heel).unwrap();
        assert_eq!(heel.offset, -0.1);
        assert_eq!(heel.half_length, 0.0);
    }
}
