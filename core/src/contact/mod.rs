//! Contacts: foot geometry, support polygon and ZMP (docs/theory.md §1), the contact wrench
//! cone of a rectangular sole (docs/theory.md §3.2, after Caron, Pham and Nakamura 2015) and the
//! distribution of the total contact force over the feet (single support in closed form, double
//! support by a QP with clarabel; docs/theory.md §3.3).
//!
//! Frames used here:
//! * **world**: z up, gravity (0, 0, −g) (docs/theory.md, "Conventions").
//! * **sole frame** of a foot: origin at the sole centre ([`FootPose::position`]), x along
//!   [`FootPose::forward`], y along [`FootPose::leftward`], z the contact normal pointing into
//!   the robot (world up: soles are horizontal, a [`FootPose`] only carries a yaw).
//! * A wrench as a 6-vector is ordered (f_x, f_y, f_z, τ_x, τ_y, τ_z), \[N\] and [N·m].

mod active_set;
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
pub use zmp::{center_of_pressure, MIN_NORMAL_FORCE_FOR_COP};

use crate::check::{positive, InvalidValue};
use crate::types::{FootContact, FootPose, Vec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the contact module. Each names the offending field and its value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A parameter or input is out of its range or not finite.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A CoP / ZMP is undefined because the normal force is (nearly) zero or pulls.
    #[error("normal force {normal_force} N is too small for a centre of pressure")]
    NoNormalForce {
        /// The normal force \[N\].
        normal_force: f64,
    },
    /// The CoM is not above a plane or contact point it must be above: the VHP or a contact
    /// point of the VHP projection (docs/theory.md §1).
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
        positive("foot.length", self.length)?;
        positive("foot.width", self.width)?;
        Ok(())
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
        use crate::check::Rule;
        assert!(FootGeometry::new(0.2, 0.1).is_ok());
        assert!(matches!(
            FootGeometry::new(0.0, 0.1),
            Err(ContactError::Invalid(InvalidValue {
                field: "foot.length",
                rule: Rule::Positive,
                ..
            }))
        ));
        assert!(matches!(
            FootGeometry::new(0.2, f64::NAN),
            Err(ContactError::Invalid(InvalidValue {
                field: "foot.width",
                rule: Rule::Finite,
                ..
            }))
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
