//! DCM tracking law (2.16)–(2.19) (docs/theory.md §2.3).
//!
//! From the estimated CoM position x̂ and velocity, and the desired DCM state (ξ_d, ξ̇_d) of a
//! planned trajectory, the law gives the commanded VRP (2.17a), the commanded eCMP (2.6), the
//! total force command (2.19) and the contact-force setpoint F_c − m̂ **g** that the feet must
//! produce. The law imposes the DCM error dynamics ė_ξ = −k_ξ e_ξ (2.16) on the ideal plant
//! m ẍ = F; its robustness to estimate errors, force lag and mass errors is in
//! [`crate::analysis`].
//!
//! Everything is in the world frame (z up), SI units.

use thiserror::Error;

use super::check::{positive, InvalidValue};
use super::types::{gravity_vector, Vec3, GRAVITY};

/// Parameters of the tracking law, validated by [`TrackingLaw::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingParams {
    /// Robot mass as the controller knows it, m̂ \[kg\]; must be finite and > 0.
    pub mass: f64,
    /// VRP height above the eCMP, Δz_vrp \[m\] (sets b = √(Δz_vrp / g)); finite and > 0.
    pub vrp_height: f64,
    /// DCM feedback gain k_ξ [1/s] of (2.16); finite and > 0 (the loop needs k_ξ > 0, (2.18)).
    pub k_xi: f64,
}

/// Invalid tracking parameters: the field and its value.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum TrackingError {
    /// A field of [`TrackingParams`] is not finite and > 0.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
}

/// Output of one evaluation of the tracking law. All points in the world frame \[m\], forces in
/// world axes \[N\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingCommand {
    /// Measured DCM ξ = x̂ + b x̂̇ (2.1) \[m\].
    pub dcm: Vec3,
    /// DCM error e_ξ = ξ − ξ_d (2.16) \[m\].
    pub dcm_error: Vec3,
    /// Commanded VRP r_vrp = ξ + k_ξ b (ξ − ξ_d) − b ξ̇_d (2.17a) \[m\].
    pub vrp: Vec3,
    /// Commanded eCMP r_ecmp = r_vrp − (0, 0, Δz_vrp) (2.6) \[m\].
    pub ecmp: Vec3,
    /// Total force command F_c = (m̂/b²)(x̂ − r_vrp) (2.19) \[N\]: contact force plus gravity.
    pub total_force: Vec3,
    /// Contact-force setpoint F_c − m̂ **g** = (m̂/b²)(x̂ − r_ecmp) (2.8) \[N\]: what the feet
    /// must push on the robot with, along the line from the commanded eCMP through the CoM.
    pub contact_force: Vec3,
}

/// The DCM tracking law (2.16)–(2.19), with parameters validated once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingLaw {
    params: TrackingParams,
    /// b = √(Δz_vrp / g) \[s\].
    b: f64,
    /// ω = 1/b [1/s].
    omega: f64,
}

impl TrackingLaw {
    /// Validates the parameters (all finite and > 0) and precomputes b and ω.
    pub fn new(params: TrackingParams) -> Result<TrackingLaw, TrackingError> {
        positive("mass", params.mass)?;
        positive("vrp_height", params.vrp_height)?;
        positive("k_xi", params.k_xi)?;
        let b = (params.vrp_height / GRAVITY).sqrt();
        Ok(TrackingLaw {
            params,
            b,
            omega: 1.0 / b,
        })
    }

    /// The parameters the law was built with.
    pub fn params(&self) -> &TrackingParams {
        &self.params
    }

    /// ω = √(g / Δz_vrp) [1/s], the natural frequency of the CoM dynamics.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// b = 1/ω = √(Δz_vrp / g) \[s\], the DCM time constant.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Mass used by the law, m̂ \[kg\].
    pub fn mass(&self) -> f64 {
        self.params.mass
    }

    /// DCM feedback gain k_ξ [1/s].
    pub fn k_xi(&self) -> f64 {
        self.params.k_xi
    }

    /// VRP height Δz_vrp \[m\].
    pub fn vrp_height(&self) -> f64 {
        self.params.vrp_height
    }

    /// Measured DCM ξ = x + b ẋ (2.1) \[m\] from a CoM position \[m\] and velocity [m/s].
    pub fn dcm(&self, com_position: &Vec3, com_velocity: &Vec3) -> Vec3 {
        com_position + com_velocity * self.b
    }

    /// Evaluates the law for the estimated CoM position \[m\] and velocity [m/s] and the desired
    /// DCM \[m\] and DCM velocity [m/s]. Does not allocate.
    pub fn command(
        &self,
        com_position: &Vec3,
        com_velocity: &Vec3,
        desired_dcm: &Vec3,
        desired_dcm_velocity: &Vec3,
    ) -> TrackingCommand {
        let b = self.b;
        let m = self.params.mass;
        let dcm = self.dcm(com_position, com_velocity); // (2.1)
        let dcm_error = dcm - desired_dcm; // (2.16)
        let vrp = dcm + dcm_error * (self.params.k_xi * b) - desired_dcm_velocity * b; // (2.17a)
        let ecmp = vrp - Vec3::new(0.0, 0.0, self.params.vrp_height); // (2.6)
        let stiffness = m / (b * b);
        let total_force = (com_position - vrp) * stiffness; // (2.19) = (2.8) with the commanded VRP
        let contact_force = total_force - gravity_vector() * m; // F_c − m̂ g
        TrackingCommand {
            dcm,
            dcm_error,
            vrp,
            ecmp,
            total_force,
            contact_force,
        }
    }

    /// The same command with the VRP replaced by `vrp` \[m\] (world frame) for the CoM at
    /// `com_position` \[m\]: eCMP (2.6) and forces (2.19), (2.8) follow the new VRP; the measured
    /// DCM and its error stay those of `command`. The output guard uses it to move a VRP into
    /// the support polygon.
    pub fn with_vrp(
        &self,
        command: &TrackingCommand,
        com_position: &Vec3,
        vrp: &Vec3,
    ) -> TrackingCommand {
        let m = self.params.mass;
        let total_force = (com_position - vrp) * (m / (self.b * self.b));
        TrackingCommand {
            vrp: *vrp,
            ecmp: vrp - Vec3::new(0.0, 0.0, self.params.vrp_height),
            total_force,
            contact_force: total_force - gravity_vector() * m,
            ..*command
        }
    }

    /// Commanded VRP by (2.17b), r_vrp = r_vrp,d + (1 + k_ξ b)(ξ − ξ_d) \[m\], valid when the
    /// planned VRP r_vrp,d is constant over the current segment, so that the desired DCM obeys
    /// ξ̇_d = ω (ξ_d − r_vrp,d) (2.7). Under that condition it equals the VRP of
    /// [`TrackingLaw::command`] (2.17a); the general law is (2.17a).
    pub fn vrp_for_constant_planned_vrp(
        &self,
        dcm: &Vec3,
        desired_dcm: &Vec3,
        planned_vrp: &Vec3,
    ) -> Vec3 {
        planned_vrp + (dcm - desired_dcm) * (1.0 + self.params.k_xi * self.b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Rule;

    #[test]
    fn rejects_each_bad_parameter_with_its_name() {
        let good = TrackingParams {
            mass: 60.0,
            vrp_height: 0.8,
            k_xi: 3.0,
        };
        assert!(TrackingLaw::new(good).is_ok());
        let e = TrackingLaw::new(TrackingParams { mass: 0.0, ..good });
        assert_eq!(
            e,
            Err(TrackingError::Invalid(InvalidValue {
                field: "mass",
                value: 0.0,
                rule: Rule::Positive
            }))
        );
        let e = TrackingLaw::new(TrackingParams {
            vrp_height: f64::NAN,
            ..good
        });
        assert!(matches!(
            e,
            Err(TrackingError::Invalid(InvalidValue {
                field: "vrp_height",
                rule: Rule::Finite,
                ..
            }))
        ));
        let e = TrackingLaw::new(TrackingParams { k_xi: -1.0, ..good });
        assert_eq!(
            e,
            Err(TrackingError::Invalid(InvalidValue {
                field: "k_xi",
                value: -1.0,
                rule: Rule::Positive
            }))
        );
    }
}
