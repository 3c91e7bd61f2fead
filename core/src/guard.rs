//! Safety around the control tick: what comes in, what goes out, and what the controller does
//! while it has no estimate it can trust.
//!
//! * [`EstimateLimits::check`] — every CoM estimate is checked before use: finite, close enough
//!   to the desired CoM and to the support polygon, not faster than a bound, stamped no earlier
//!   than the last one used and not in the future. A rejected estimate is not used and is
//!   counted by reason ([`EstimateRejections`]).
//! * [`OutputLimits::check`] — every setpoint is checked before it is published: finite, the
//!   commanded eCMP (the VRP lowered by Δz_vrp, (2.6)) inside the support polygon up to a
//!   margin, every loaded foot's CoP on its sole and its wrench inside its contact wrench cone
//!   (docs/theory.md §3.2), swing feet unloaded. The controller replaces a setpoint that fails
//!   by a safe one ([`crate::controller`]).
//! * [`FeedbackBlend`] — the fault mode. While the last accepted estimate is older than
//!   `max_estimate_age` the DCM feedback is faded out and the tick runs feed-forward on the
//!   plan (the state fed to the tracking law tends to the desired one, so the commanded VRP
//!   tends to the planned VRP, which the planner keeps inside the support); when good estimates
//!   return the feedback is faded back in. Fading out moves the state fed to the tracking law
//!   by at most `position_rate · dt` and `velocity_rate · dt` per tick; fading in closes the
//!   gap to the estimate linearly within `recovery_time`, fast against the DCM's divergence,
//!   so by at most ‖gap‖ · dt / `recovery_time` per tick beyond what the estimate itself moves
//!   (the fed state follows the estimate's motion as in closed loop). Both bound the step of
//!   every published setpoint (docs/theory.md §2.3, "Fault mode", "Recovery").
//! * [`dcm_error_beyond_support`] — whether any VRP in the support can still reduce the DCM
//!   error (F6); beyond, only a step can catch the robot, and the controller says so.

use crate::check::{non_negative, positive, InvalidValue};
use crate::contact::{ContactDistributor, Distribution, FootWrenchResult, SupportPolygon};
use crate::types::{Feet, FootContact, FootPose, Side, SupportPhase, Vec3};

/// Bounds an inbound CoM estimate must meet to be used. Distances \[m\] in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateLimits {
    /// Largest distance ‖x̂ − x_d‖ \[m\] of the estimated CoM from the desired CoM (0.25).
    pub max_com_error: f64,
    /// Largest horizontal distance \[m\] of the estimated CoM outside the support polygon of the
    /// desired phase (0.25).
    pub max_support_distance: f64,
    /// Largest estimated CoM speed ‖x̂̇‖ \[m/s\] (2).
    pub max_com_speed: f64,
    /// How far \[s\] an estimate's time may be ahead of the tick's (0.005): more is a clock
    /// error, not a measurement.
    pub future_tolerance: f64,
}

impl Default for EstimateLimits {
    fn default() -> Self {
        EstimateLimits {
            max_com_error: 0.25,
            max_support_distance: 0.25,
            max_com_speed: 2.0,
            future_tolerance: 0.005,
        }
    }
}

/// Why an estimate was not used. Each variant carries the offending value and the bound.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum EstimateRejection {
    /// A component (or the time) is NaN or infinite.
    #[error("estimate {field} is not finite")]
    NonFinite {
        /// `time`, `com_position` or `com_velocity`.
        field: &'static str,
    },
    /// The estimated CoM is too far from the desired CoM.
    #[error("estimated CoM is {distance:.3} m from the desired CoM (limit {limit} m)")]
    FarFromDesired {
        /// ‖x̂ − x_d‖ \[m\].
        distance: f64,
        /// [`EstimateLimits::max_com_error`] \[m\].
        limit: f64,
    },
    /// The estimated CoM is too far outside the support polygon.
    #[error("estimated CoM is {distance:.3} m outside the support polygon (limit {limit} m)")]
    FarFromSupport {
        /// Horizontal distance outside the polygon \[m\].
        distance: f64,
        /// [`EstimateLimits::max_support_distance`] \[m\].
        limit: f64,
    },
    /// The estimated CoM speed is above the bound.
    #[error("estimated CoM speed {speed:.3} m/s is above {limit} m/s")]
    TooFast {
        /// ‖x̂̇‖ \[m/s\].
        speed: f64,
        /// [`EstimateLimits::max_com_speed`] \[m/s\].
        limit: f64,
    },
    /// The estimate is older than the one already used.
    #[error("estimate time {time} s is before the last one used ({last} s)")]
    OutOfOrder {
        /// The estimate's time \[s\], controller clock.
        time: f64,
        /// The last used estimate's time \[s\].
        last: f64,
    },
    /// The estimate's time is ahead of the tick by more than the tolerance.
    #[error("estimate time is {ahead:.4} s ahead of the tick (tolerance {tolerance} s)")]
    FromTheFuture {
        /// Estimate time − tick time \[s\].
        ahead: f64,
        /// [`EstimateLimits::future_tolerance`] \[s\].
        tolerance: f64,
    },
}

impl EstimateRejection {
    /// The reason's name, as in [`EstimateRejections::by_reason`]: "non_finite",
    /// "far_from_desired", "far_from_support", "too_fast", "out_of_order" or "from_the_future".
    pub const fn as_str(self) -> &'static str {
        match self {
            EstimateRejection::NonFinite { .. } => "non_finite",
            EstimateRejection::FarFromDesired { .. } => "far_from_desired",
            EstimateRejection::FarFromSupport { .. } => "far_from_support",
            EstimateRejection::TooFast { .. } => "too_fast",
            EstimateRejection::OutOfOrder { .. } => "out_of_order",
            EstimateRejection::FromTheFuture { .. } => "from_the_future",
        }
    }
}

/// Estimates rejected since start, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EstimateRejections {
    /// [`EstimateRejection::NonFinite`].
    pub non_finite: u64,
    /// [`EstimateRejection::FarFromDesired`].
    pub far_from_desired: u64,
    /// [`EstimateRejection::FarFromSupport`].
    pub far_from_support: u64,
    /// [`EstimateRejection::TooFast`].
    pub too_fast: u64,
    /// [`EstimateRejection::OutOfOrder`].
    pub out_of_order: u64,
    /// [`EstimateRejection::FromTheFuture`].
    pub from_the_future: u64,
}

impl EstimateRejections {
    /// Counts one rejection.
    pub fn record(&mut self, rejection: &EstimateRejection) {
        let counter = match rejection {
            EstimateRejection::NonFinite { .. } => &mut self.non_finite,
            EstimateRejection::FarFromDesired { .. } => &mut self.far_from_desired,
            EstimateRejection::FarFromSupport { .. } => &mut self.far_from_support,
            EstimateRejection::TooFast { .. } => &mut self.too_fast,
            EstimateRejection::OutOfOrder { .. } => &mut self.out_of_order,
            EstimateRejection::FromTheFuture { .. } => &mut self.from_the_future,
        };
        *counter += 1;
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.non_finite
            + self.far_from_desired
            + self.far_from_support
            + self.too_fast
            + self.out_of_order
            + self.from_the_future
    }

    /// (name, count) of every reason, for reports and diagnostics.
    pub fn by_reason(&self) -> [(&'static str, u64); 6] {
        [
            ("non_finite", self.non_finite),
            ("far_from_desired", self.far_from_desired),
            ("far_from_support", self.far_from_support),
            ("too_fast", self.too_fast),
            ("out_of_order", self.out_of_order),
            ("from_the_future", self.from_the_future),
        ]
    }
}

/// What an estimate is checked against at a tick.
#[derive(Clone, Copy, Debug)]
pub struct EstimateContext<'a> {
    /// Tick time \[s\], controller clock.
    pub now: f64,
    /// Time of the last estimate used \[s\], if any.
    pub last_used: Option<f64>,
    /// Desired CoM x_d \[m\], world frame.
    pub desired_com: &'a Vec3,
    /// Support polygon of the desired phase (horizontal), world frame.
    pub support: &'a SupportPolygon,
}

impl EstimateLimits {
    /// Checks every field (all ≥ 0 and finite).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        positive("max_com_error", self.max_com_error)?;
        positive("max_support_distance", self.max_support_distance)?;
        positive("max_com_speed", self.max_com_speed)?;
        non_negative("future_tolerance", self.future_tolerance)?;
        Ok(())
    }

    /// Checks an estimate (time \[s\], CoM position \[m\] and velocity \[m/s\], world frame)
    /// against these limits at a tick.
    pub fn check(
        &self,
        time: f64,
        com_position: &Vec3,
        com_velocity: &Vec3,
        at: &EstimateContext<'_>,
    ) -> Result<(), EstimateRejection> {
        for (field, ok) in [
            ("time", time.is_finite()),
            ("com_position", com_position.iter().all(|v| v.is_finite())),
            ("com_velocity", com_velocity.iter().all(|v| v.is_finite())),
        ] {
            if !ok {
                return Err(EstimateRejection::NonFinite { field });
            }
        }
        if let Some(last) = at.last_used {
            if time < last {
                return Err(EstimateRejection::OutOfOrder { time, last });
            }
        }
        let ahead = time - at.now;
        if ahead > self.future_tolerance {
            return Err(EstimateRejection::FromTheFuture {
                ahead,
                tolerance: self.future_tolerance,
            });
        }
        let speed = com_velocity.norm();
        if speed > self.max_com_speed {
            return Err(EstimateRejection::TooFast {
                speed,
                limit: self.max_com_speed,
            });
        }
        let distance = (com_position - at.desired_com).norm();
        if distance > self.max_com_error {
            return Err(EstimateRejection::FarFromDesired {
                distance,
                limit: self.max_com_error,
            });
        }
        if !at.support.is_empty() {
            let outside = -at.support.signed_distance(com_position);
            if outside > self.max_support_distance {
                return Err(EstimateRejection::FarFromSupport {
                    distance: outside,
                    limit: self.max_support_distance,
                });
            }
        }
        Ok(())
    }
}

/// Bounds every published setpoint must meet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputLimits {
    /// How far \[m\] the commanded eCMP may lie outside the support polygon of the desired
    /// phase, horizontally (0.01).
    pub vrp_margin: f64,
    /// How far \[m\] a loaded foot's CoP may lie outside its sole rectangle (1e-6: rounding).
    pub cop_tolerance: f64,
    /// Relative tolerance of the contact wrench cone test (1e-6, see
    /// [`crate::contact::ContactWrenchCone::contains`]).
    pub cone_tolerance: f64,
}

impl Default for OutputLimits {
    fn default() -> Self {
        OutputLimits {
            vrp_margin: 0.01,
            cop_tolerance: 1e-6,
            cone_tolerance: 1e-6,
        }
    }
}

/// Why a computed setpoint may not be published.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum OutputViolation {
    /// A published quantity is NaN or infinite.
    #[error("setpoint {field} is not finite")]
    NonFinite {
        /// The quantity.
        field: &'static str,
    },
    /// The commanded eCMP is outside the support polygon by more than the margin.
    #[error("commanded eCMP is {distance:.4} m outside the support polygon (margin {margin} m)")]
    EcmpOutsideSupport {
        /// Horizontal distance outside \[m\] (∞ with no loaded foot).
        distance: f64,
        /// [`OutputLimits::vrp_margin`] \[m\].
        margin: f64,
    },
    /// A loaded foot's CoP is off its sole.
    #[error("{} CoP is {distance:.2e} m off the sole", side.as_str())]
    CopOffSole {
        /// Which foot.
        side: Side,
        /// Distance outside the sole rectangle \[m\].
        distance: f64,
    },
    /// A loaded foot's wrench is outside its contact wrench cone.
    #[error("{} foot wrench is outside its contact wrench cone (margin {margin:.3e})", side.as_str())]
    OutsideCone {
        /// Which foot.
        side: Side,
        /// Cone margin (negative outside), mixed N / N·m.
        margin: f64,
    },
    /// A swing foot is given a wrench.
    #[error("{} foot is in swing but given {force:.3} N", side.as_str())]
    SwingLoaded {
        /// Which foot.
        side: Side,
        /// Norm of its force \[N\].
        force: f64,
    },
}

/// The published quantities of one tick that the output guard looks at (world frame).
#[derive(Clone, Copy, Debug)]
pub struct OutputCheck<'a> {
    /// Desired CoM, DCM and planned VRP \[m\] and their velocities.
    pub desired: [&'a Vec3; 5],
    /// Commanded VRP (2.17a) \[m\].
    pub vrp: &'a Vec3,
    /// Commanded eCMP (2.6) \[m\].
    pub ecmp: &'a Vec3,
    /// Total contact force (2.8) \[N\].
    pub contact_force: &'a Vec3,
    /// The distributed foot wrenches.
    pub distribution: &'a Distribution,
    /// Contact state of the desired phase.
    pub phase: &'a SupportPhase,
    /// Sole pose of each foot: sole centre \[m\] and yaw \[rad\], world frame.
    pub feet: Feet<&'a FootPose>,
    /// Support polygon of the desired phase (horizontal).
    pub support: &'a SupportPolygon,
}

impl OutputLimits {
    /// Checks every field (all ≥ 0 and finite).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        non_negative("vrp_margin", self.vrp_margin)?;
        non_negative("cop_tolerance", self.cop_tolerance)?;
        non_negative("cone_tolerance", self.cone_tolerance)?;
        Ok(())
    }

    /// Checks a tick's outputs; the first violation found is returned. `distributor` supplies
    /// the soles and contact wrench cones.
    pub fn check(
        &self,
        out: &OutputCheck<'_>,
        distributor: &ContactDistributor,
    ) -> Result<(), OutputViolation> {
        let d = out.distribution;
        let vectors: [(&'static str, &Vec3); 13] = [
            ("desired.com_position", out.desired[0]),
            ("desired.com_velocity", out.desired[1]),
            ("desired.dcm", out.desired[2]),
            ("desired.dcm_velocity", out.desired[3]),
            ("desired.vrp", out.desired[4]),
            ("vrp", out.vrp),
            ("ecmp", out.ecmp),
            ("contact_force", out.contact_force),
            ("left.force", &d.feet.left.world.force),
            ("left.torque", &d.feet.left.world.torque),
            ("right.force", &d.feet.right.world.force),
            ("right.torque", &d.feet.right.world.torque),
            ("cops", &(d.feet.left.cop + d.feet.right.cop)),
        ];
        for (field, v) in vectors {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(OutputViolation::NonFinite { field });
            }
        }
        let distance = -out.support.signed_distance(out.ecmp);
        if distance > self.vrp_margin {
            return Err(OutputViolation::EcmpOutsideSupport {
                distance,
                margin: self.vrp_margin,
            });
        }
        for (side, foot) in &d.feet {
            let contact = out.phase.contact(side);
            self.check_foot(side, contact, foot, out.feet[side], distributor)?;
        }
        Ok(())
    }

    fn check_foot(
        &self,
        side: Side,
        contact: FootContact,
        foot: &FootWrenchResult,
        pose: &FootPose,
        distributor: &ContactDistributor,
    ) -> Result<(), OutputViolation> {
        let geometry = distributor.geometry(side);
        let (Some(cone), Some(region)) = (
            distributor.cone(side, contact),
            geometry.contact_region(contact),
        ) else {
            let force = foot.world.force.norm();
            if force > 0.0 {
                return Err(OutputViolation::SwingLoaded { side, force });
            }
            return Ok(());
        };
        // CoP in sole coordinates: outside distance of the rectangle.
        let rel = foot.cop - pose.position;
        let (s, c) = pose.yaw.sin_cos();
        let local = [c * rel.x + s * rel.y, -s * rel.x + c * rel.y];
        let half = [0.5 * geometry.length, 0.5 * geometry.width];
        let out = [
            (local[0].abs() - half[0]).max(0.0),
            (local[1].abs() - half[1]).max(0.0),
        ];
        let distance = out[0].hypot(out[1]);
        if distance > self.cop_tolerance {
            return Err(OutputViolation::CopOffSole { side, distance });
        }
        // The cone is about the contact centre, `offset` ahead of the sole centre.
        let about_contact = foot
            .sole
            .moved_to(&Vec3::zeros(), &Vec3::new(region.offset, 0.0, 0.0));
        if !cone.contains(&about_contact, self.cone_tolerance) {
            return Err(OutputViolation::OutsideCone {
                side,
                margin: cone.margin(&about_contact),
            });
        }
        Ok(())
    }
}

/// How far a DCM error is beyond what any VRP in the support can take back \[m\], or `None`
/// when some VRP in the support reduces it.
///
/// With the DCM error e = ξ̂ − ξ_d and the VRP offset Δr = r − r_d from the planned VRP,
/// (2.7) gives ė = ω (e − Δr), so d‖e‖/dt = ω (‖e‖ − Δr · ê): the error shrinks if and only
/// if the VRP is put more than ‖e‖ beyond the planned one in the error's direction ê. The
/// farthest the support polygon S reaches that way is its support function
/// h = max over the vertices v of (v − r_d) · ê, horizontally (F6). The result is
/// ‖e‖ − (h + `margin`) when that is ≥ 0: no VRP in the support (widened by `margin` \[m\],
/// the output guard's [`OutputLimits::vrp_margin`], which lets the eCMP that far out) stops
/// the error from growing; only a step can (the capture step of push recovery). The margin
/// also keeps a plan whose VRP lies on a sole edge (heel and toe points) from reporting the
/// millimetres of a nominal error. `support` is the polygon of the desired phase,
/// `planned_vrp` r_d and `dcm_error` e in the world frame \[m\] (only x, y are used). An
/// empty polygon (no loaded foot) reports nothing.
pub fn dcm_error_beyond_support(
    support: &SupportPolygon,
    planned_vrp: &Vec3,
    dcm_error: &Vec3,
    margin: f64,
) -> Option<f64> {
    let error = dcm_error.xy().norm();
    if support.is_empty() || !error.is_finite() || error <= 1e-12 {
        return None;
    }
    let direction = dcm_error.xy() / error;
    let reach = (0..support.len())
        .filter_map(|i| support.vertex(i))
        .map(|v| (v.xy() - planned_vrp.xy()).dot(&direction))
        .fold(f64::NEG_INFINITY, f64::max)
        + margin;
    (error >= reach).then_some(error - reach)
}

/// How the estimate is used this tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FeedbackMode {
    /// Full DCM feedback on the estimate.
    #[default]
    Closed,
    /// The estimate is stale: the feedback fades out and the tick runs on the plan.
    Fault,
    /// Good estimates returned: the feedback fades back in.
    Recovering,
}

impl FeedbackMode {
    /// Lower-case name, as in the diagnostics and the simulation CSV: "closed", "fault" or
    /// "recovering".
    pub const fn as_str(self) -> &'static str {
        match self {
            FeedbackMode::Closed => "closed",
            FeedbackMode::Fault => "fault",
            FeedbackMode::Recovering => "recovering",
        }
    }
}

/// Rates of the feedback fades of the fault mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FadeRates {
    /// Largest change per second of the CoM position offset fed to the tracking law while the
    /// feedback fades out \[m/s\] (0.05: 0.05 mm per 1 ms tick).
    pub position_rate: f64,
    /// Largest change per second of the CoM velocity offset while it fades out \[m/s²\] (0.5).
    pub velocity_rate: f64,
    /// How long \[s\] the feedback takes to fade back in once fresh estimates return (0.04):
    /// the gap between the state fed at the last `Fault` tick and the estimate's shrinks
    /// linearly to zero over this time, whatever its size. It must be short against the DCM's
    /// divergence: a DCM error e₀ at the return grows to at most e₀ (1 + ω (1 + k_ξ b) T / 2)
    /// while the feedback fades in (F5), 1.15 e₀ with the defaults (docs/theory.md §2.3,
    /// "Recovery").
    pub recovery_time: f64,
}

impl Default for FadeRates {
    fn default() -> Self {
        FadeRates {
            position_rate: 0.05,
            velocity_rate: 0.5,
            recovery_time: 0.04,
        }
    }
}

impl FadeRates {
    /// Checks every field (> 0, finite).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        positive("fade_position_rate", self.position_rate)?;
        positive("fade_velocity_rate", self.velocity_rate)?;
        positive("recovery_time", self.recovery_time)?;
        Ok(())
    }

    /// Bound on the per-tick change of the commanded VRP (2.17a) caused by the fade out \[m\]:
    /// the VRP is affine in the CoM state fed to the law with gain (1 + k_ξ b) on
    /// x + b ẋ, so a fade step (δx, δẋ) with ‖δx‖ ≤ `position_rate` dt and ‖δẋ‖ ≤
    /// `velocity_rate` dt moves it by at most (1 + k_ξ b)(`position_rate` + b
    /// `velocity_rate`) dt (F3, docs/theory.md §2.3, "Fault mode").
    pub fn vrp_step_bound(&self, k_xi: f64, b: f64, dt: f64) -> f64 {
        (1.0 + k_xi * b) * (self.position_rate + b * self.velocity_rate) * dt
    }

    /// Bound on the per-tick change of the commanded VRP, beyond the estimate's own motion,
    /// while the feedback fades back in from a gap of `position_gap` \[m\] and
    /// `velocity_gap` \[m/s\] (norms): (1 + k_ξ b)(‖g_x‖ + b ‖g_v‖) dt / T (F4).
    pub fn recovery_vrp_step_bound(
        &self,
        position_gap: f64,
        velocity_gap: f64,
        k_xi: f64,
        b: f64,
        dt: f64,
    ) -> f64 {
        (1.0 + k_xi * b) * (position_gap + b * velocity_gap) * dt / self.recovery_time
    }
}

/// The fault-mode state machine: gives the CoM state the tracking law is fed at each tick.
///
/// The state fed is x_d + Δx, ẋ_d + Δẋ with offsets (Δx, Δẋ) from the desired CoM. `Closed`:
/// the offsets are those of the estimate (x̂ − x_d, x̂̇ − ẋ_d), so the law sees the estimate
/// itself. `Fault` (the last accepted estimate is stale): the offsets move towards zero by at
/// most the [`FadeRates`] per tick, so the law tends to feed-forward on the plan. `Recovering`
/// (a fresh estimate again): the offsets are the estimate's plus the gap that separated them
/// when it returned; the gap shrinks linearly to zero over [`FadeRates::recovery_time`]
/// (each component at its own constant rate, ‖g₀‖ / T), and the mode is `Closed` again once
/// it has (F4, F5). (The gap, not the offsets, is faded: offsets chasing a noisy estimate at a
/// bounded rate would never meet it.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeedbackBlend {
    mode: FeedbackMode,
    position_offset: Vec3,
    velocity_offset: Vec3,
    /// While `Recovering`: fed offsets minus the estimate's \[m\], \[m/s\].
    position_gap: Vec3,
    velocity_gap: Vec3,
    /// While `Recovering`: how fast each gap shrinks, ‖g₀‖ / T \[m/s\], \[m/s²\].
    gap_rates: (f64, f64),
    faults: u64,
    recoveries: u64,
}

/// Moves `from` towards `to` by at most `step` (Euclidean norm).
fn approach(from: &Vec3, to: &Vec3, step: f64) -> Vec3 {
    let d = to - from;
    let n = d.norm();
    if n <= step {
        *to
    } else {
        from + d * (step / n)
    }
}

impl FeedbackBlend {
    /// The mode of the last tick.
    pub fn mode(&self) -> FeedbackMode {
        self.mode
    }

    /// Times the fault mode was entered.
    pub fn faults(&self) -> u64 {
        self.faults
    }

    /// Times the feedback was fully restored after a fault.
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    /// One tick: `estimate` is the latest accepted (position \[m\], velocity \[m/s\]) and
    /// whether it is fresh; `desired` the desired CoM (position, velocity); `dt` the time since
    /// the last tick \[s\]. Returns the CoM (position, velocity) to feed the tracking law.
    pub fn step(
        &mut self,
        estimate: (&Vec3, &Vec3),
        fresh: bool,
        desired: (&Vec3, &Vec3),
        dt: f64,
        rates: &FadeRates,
    ) -> (Vec3, Vec3) {
        let live = (estimate.0 - desired.0, estimate.1 - desired.1);
        let dt = dt.clamp(0.0, 1.0);
        let (dp, dv) = (rates.position_rate * dt, rates.velocity_rate * dt);
        // Rounding: a gap within a billionth of a step of zero is zero.
        let slack = 1.0 + 1e-9;
        match (self.mode, fresh) {
            (FeedbackMode::Closed, true) => {
                self.position_offset = live.0;
                self.velocity_offset = live.1;
            }
            (FeedbackMode::Closed | FeedbackMode::Recovering, false) => {
                self.mode = FeedbackMode::Fault;
                self.faults += 1;
                self.fade(&Vec3::zeros(), &Vec3::zeros(), dp, dv);
            }
            (FeedbackMode::Fault, false) => self.fade(&Vec3::zeros(), &Vec3::zeros(), dp, dv),
            (FeedbackMode::Fault | FeedbackMode::Recovering, true) => {
                if self.mode == FeedbackMode::Fault {
                    self.mode = FeedbackMode::Recovering;
                    self.position_gap = self.position_offset - live.0;
                    self.velocity_gap = self.velocity_offset - live.1;
                    // (F4): each gap shrinks at the constant rate that closes it in T.
                    self.gap_rates = (
                        self.position_gap.norm() / rates.recovery_time,
                        self.velocity_gap.norm() / rates.recovery_time,
                    );
                }
                let zero = Vec3::zeros();
                let (gp, gv) = (self.gap_rates.0 * dt, self.gap_rates.1 * dt);
                self.position_gap = approach(&self.position_gap, &zero, gp * slack);
                self.velocity_gap = approach(&self.velocity_gap, &zero, gv * slack);
                self.position_offset = live.0 + self.position_gap;
                self.velocity_offset = live.1 + self.velocity_gap;
                if self.position_gap == zero && self.velocity_gap == zero {
                    self.mode = FeedbackMode::Closed;
                    self.recoveries += 1;
                }
            }
        }
        (
            desired.0 + self.position_offset,
            desired.1 + self.velocity_offset,
        )
    }

    fn fade(&mut self, position: &Vec3, velocity: &Vec3, dp: f64, dv: f64) {
        self.position_offset = approach(&self.position_offset, position, dp);
        self.velocity_offset = approach(&self.velocity_offset, velocity, dv);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> SupportPolygon {
        SupportPolygon::from_points(
            &[
                Vec3::new(-0.1, -0.1, 0.0),
                Vec3::new(0.1, -0.1, 0.0),
                Vec3::new(0.1, 0.1, 0.0),
                Vec3::new(-0.1, 0.1, 0.0),
            ],
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn each_estimate_rule_rejects_with_its_reason() {
        let limits = EstimateLimits::default();
        let support = square();
        let desired = Vec3::new(0.0, 0.0, 0.8);
        let at = EstimateContext {
            now: 1.0,
            last_used: Some(0.99),
            desired_com: &desired,
            support: &support,
        };
        let ok = |t: f64, x: Vec3, v: Vec3| limits.check(t, &x, &v, &at);
        let z = Vec3::zeros();
        assert_eq!(ok(0.995, desired, z), Ok(()));
        assert!(matches!(
            ok(f64::NAN, desired, z),
            Err(EstimateRejection::NonFinite { field: "time" })
        ));
        assert!(matches!(
            ok(1.0, Vec3::new(1e308, 0.0, 0.8), z),
            Err(EstimateRejection::FarFromDesired { .. })
        ));
        assert!(matches!(
            ok(0.98, desired, z),
            Err(EstimateRejection::OutOfOrder { .. })
        ));
        assert!(matches!(
            ok(1.01, desired, z),
            Err(EstimateRejection::FromTheFuture { .. })
        ));
        assert!(matches!(
            ok(1.0, desired, Vec3::new(2.5, 0.0, 0.0)),
            Err(EstimateRejection::TooFast { .. })
        ));
        // 0.2 m from the desired CoM (within 0.25) but 0.25 + 0.1 m outside a smaller polygon.
        let small = SupportPolygon::from_points(&[Vec3::new(-0.1, 0.0, 0.0)], 0.0).unwrap();
        let at_small = EstimateContext {
            support: &small,
            desired_com: &Vec3::new(0.1, 0.0, 0.8),
            ..at
        };
        assert!(matches!(
            limits.check(1.0, &Vec3::new(0.3, 0.0, 0.8), &z, &at_small),
            Err(EstimateRejection::FarFromSupport { .. })
        ));
        let mut counts = EstimateRejections::default();
        counts.record(&EstimateRejection::TooFast {
            speed: 3.0,
            limit: 2.0,
        });
        assert_eq!((counts.too_fast, counts.total()), (1, 1));
    }

    #[test]
    fn the_fade_moves_at_most_the_rates_and_restores_the_estimate() {
        let rates = FadeRates::default();
        let dt = 1e-3;
        let mut blend = FeedbackBlend::default();
        let desired = (Vec3::new(0.0, 0.0, 0.8), Vec3::zeros());
        let estimate = (Vec3::new(0.004, -0.003, 0.8), Vec3::new(0.02, 0.0, 0.0));
        // Closed: the estimate itself.
        let fed = blend.step(
            (&estimate.0, &estimate.1),
            true,
            (&desired.0, &desired.1),
            dt,
            &rates,
        );
        assert_eq!(fed, estimate);
        // Fault: offsets shrink by at most the rates per tick, to zero.
        let mut prev = fed;
        let mut ticks = 0;
        loop {
            let fed = blend.step(
                (&estimate.0, &estimate.1),
                false,
                (&desired.0, &desired.1),
                dt,
                &rates,
            );
            assert!((fed.0 - prev.0).norm() <= rates.position_rate * dt * (1.0 + 1e-12));
            assert!((fed.1 - prev.1).norm() <= rates.velocity_rate * dt * (1.0 + 1e-12));
            prev = fed;
            ticks += 1;
            if fed == desired {
                break;
            }
            assert!(ticks < 1000, "the fade never reached the plan");
        }
        assert_eq!(blend.mode(), FeedbackMode::Fault);
        // 5 mm at 0.05 m/s: 100 ticks; 0.02 m/s at 0.5 m/s²: 40 ticks.
        assert!((100..=101).contains(&ticks), "{ticks}");
        // Recovery: back to the estimate in recovery_time (40 ticks), each gap at its own
        // constant rate ‖g₀‖ / T, then Closed.
        let gap = (estimate.0 - desired.0, estimate.1 - desired.1);
        let mut ticks = 0;
        while blend.mode() != FeedbackMode::Closed || ticks == 0 {
            let fed = blend.step(
                (&estimate.0, &estimate.1),
                true,
                (&desired.0, &desired.1),
                dt,
                &rates,
            );
            let slack = 1.0 + 1e-6;
            let steps = (
                gap.0.norm() * dt / rates.recovery_time,
                gap.1.norm() * dt / rates.recovery_time,
            );
            assert!((fed.0 - prev.0).norm() <= steps.0 * slack, "tick {ticks}");
            assert!((fed.1 - prev.1).norm() <= steps.1 * slack, "tick {ticks}");
            prev = fed;
            ticks += 1;
            assert!(ticks <= 41, "not Closed after {ticks} ticks");
        }
        assert!((40..=41).contains(&ticks), "{ticks}");
        assert_eq!(prev, estimate);
        assert_eq!((blend.faults(), blend.recoveries()), (1, 1));
    }
}
