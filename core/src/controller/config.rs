//! The controller's configuration ([`ControllerConfig`]) and the part of it that may change
//! while it runs ([`Tuning`]).

use super::ConfigError;
#[cfg(doc)]
use super::{Controller, Setpoint};
use crate::check::non_negative;
use crate::contact::{DistributionParams, FootGeometry};
#[cfg(doc)]
use crate::guard::FeedbackBlend;
use crate::guard::{EstimateLimits, FadeRates, OutputLimits};
use crate::plan::PlanLimits;
use crate::robot::RobotModel;
use crate::swing::SwingParams;
use crate::tracking::{TrackingLaw, TrackingParams};
use crate::types::{FootPose, Side, Vec3};

/// Configuration of the controller, validated by [`Controller::new`].
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// Mass estimate m̂ used by the tracking law \[kg\].
    pub mass: f64,
    /// VRP height Δz_vrp above the eCMP \[m\] (b = √(Δz_vrp/g)).
    pub vrp_height: f64,
    /// DCM feedback gain k_ξ of (2.16) \[1/s\].
    pub k_xi: f64,
    /// Where the left sole stands before any plan (world frame).
    pub initial_left_foot: FootPose,
    /// Where the right sole stands before any plan (world frame).
    pub initial_right_foot: FootPose,
    /// Sole rectangle of both feet.
    pub foot: FootGeometry,
    /// Contact-force distribution parameters.
    pub distribution: DistributionParams,
    /// Limits every plan is validated against.
    pub plan_limits: PlanLimits,
    /// How far a plan's stance footholds (`footsteps[0]`, `footsteps[1]`) may be from where the
    /// feet stand, in position \[m\].
    pub stance_position_tolerance: f64,
    /// The same for yaw \[rad\].
    pub stance_yaw_tolerance: f64,
    /// An estimate older than this \[s\] at a tick is stale: the setpoint says so
    /// ([`Setpoint::estimate_stale`]), the stale ticks are counted, and the fault mode fades
    /// the DCM feedback out until fresh estimates return ([`FeedbackBlend`]).
    pub max_estimate_age: f64,
    /// Bounds an inbound estimate must meet to be used ([`EstimateLimits`]).
    pub estimate_limits: EstimateLimits,
    /// Bounds every setpoint must meet before it is published ([`OutputLimits`]).
    pub output_limits: OutputLimits,
    /// Rates at which the fault mode fades the DCM feedback out, and the time it takes to fade
    /// it back in ([`FadeRates`]).
    pub fade: FadeRates,
    /// How the feet swing: apex height, touchdown velocity, lateral clearance
    /// (docs/theory.md §2.6).
    pub swing: SwingParams,
}

impl Default for ControllerConfig {
    /// The example biped of `config/robot/biped.urdf` (36 kg, 0.22 × 0.12 m soles) standing with
    /// its soles at y = ±0.1 m (the stance of `config/plans/walk.yaml`), Δz_vrp = 0.8 m,
    /// k_ξ = 4 1/s, default distribution and plan limits, stance tolerance 2 cm / 0.05 rad.
    fn default() -> Self {
        ControllerConfig {
            mass: 36.0,
            vrp_height: 0.8,
            k_xi: 4.0,
            initial_left_foot: FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            initial_right_foot: FootPose {
                position: Vec3::new(0.0, -0.1, 0.0),
                yaw: 0.0,
            },
            foot: FootGeometry {
                length: 0.22,
                width: 0.12,
            },
            distribution: DistributionParams::default(),
            plan_limits: PlanLimits::default(),
            stance_position_tolerance: 0.02,
            stance_yaw_tolerance: 0.05,
            max_estimate_age: 0.05,
            estimate_limits: EstimateLimits::default(),
            output_limits: OutputLimits::default(),
            fade: FadeRates::default(),
            swing: SwingParams::default(),
        }
    }
}

impl ControllerConfig {
    /// The configuration for a robot model: m̂ = the model's mass, Δz_vrp = its nominal CoM
    /// height above the soles, the soles' rectangle, and the initial stance where the soles
    /// stand at the nominal configuration, placed in the world with the sole midpoint at the
    /// origin on z = 0 and the feet facing +x (the root frame's yaw is taken as the world's).
    /// Everything else as in [`ControllerConfig::default`].
    pub fn for_robot(model: &RobotModel) -> ControllerConfig {
        let mid = model.sole_midpoint();
        let stance = |side: Side| {
            let sole = model.sole(side);
            let forward = sole.rotation * Vec3::x();
            FootPose {
                position: Vec3::new(sole.position.x - mid.x, sole.position.y - mid.y, 0.0),
                yaw: forward.y.atan2(forward.x),
            }
        };
        ControllerConfig {
            mass: model.mass(),
            vrp_height: model.nominal_com_height(),
            initial_left_foot: stance(Side::Left),
            initial_right_foot: stance(Side::Right),
            foot: FootGeometry {
                length: model.foot_length(),
                width: model.foot_width(),
            },
            ..ControllerConfig::default()
        }
    }
}

/// The gains and limits of a running controller that may change between two ticks
/// ([`Controller::retune`]); everything else of [`ControllerConfig`] is fixed at
/// [`Controller::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Mass estimate m̂ of the tracking law \[kg\] (finite, > 0).
    pub mass: f64,
    /// DCM feedback gain k_ξ of (2.16) \[1/s\] (finite, > 0).
    pub k_xi: f64,
    /// [`ControllerConfig::max_estimate_age`] \[s\] (finite, ≥ 0).
    pub max_estimate_age: f64,
}

impl Tuning {
    /// The tuning of a configuration.
    pub fn of(config: &ControllerConfig) -> Tuning {
        Tuning {
            mass: config.mass,
            k_xi: config.k_xi,
            max_estimate_age: config.max_estimate_age,
        }
    }

    /// Checks the values as [`Controller::new`] does, for a controller with VRP height
    /// `vrp_height` \[m\], and returns the tracking law they give.
    pub fn validate(&self, vrp_height: f64) -> Result<TrackingLaw, ConfigError> {
        non_negative("max_estimate_age", self.max_estimate_age)?;
        Ok(TrackingLaw::new(TrackingParams {
            mass: self.mass,
            vrp_height,
            k_xi: self.k_xi,
        })?)
    }
}
