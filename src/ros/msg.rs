//! Message structs for the wire: this package's `msg/*.msg` and the standard ROS 2 types the
//! node uses, as serde structs in `.msg` field order (the CDR encoding is the field order; the
//! field names do not travel).
//!
//! `ros2-client` ships no std_msgs/geometry_msgs types, so they are written here (the
//! visualization_msgs ones after ROS 2 Jazzy, `ros2-client`'s default `jazzy` feature). No `Option`
//! and no Rust enum travels on the wire: a `.msg` type has neither optional fields nor tagged
//! unions, and CDR encodes the fields by position only, so serde's encoding of either would
//! give bytes no other ROS 2 node can decode. Enumerations are `u8` constants as in the `.msg`
//! files, with typed conversions to the core enums; sequences are `Vec<T>` (a CDR `uint32`
//! length, then the elements).
//!
//! The per-tick messages carry a `String` frame id, so building one allocates; RustDDS also
//! allocates while serializing, so publishing is not allocation-free in any case (the control
//! tick itself is; the adapter cannot avoid these allocations with this library).
//!
//! `tests/ros_packaging.rs` checks that every struct serializes to the same CDR bytes as `rosbags`
//! does from the `.msg` definitions, which pins the field order.
//! `tests/ros_markers.rs` does the same for the visualization_msgs structs against rosbags'
//! Jazzy type store.

use ros2_client::MessageTypeName;
use serde::{Deserialize, Serialize};

use crate::core::types::{wrap_angle, Vec3};

/// A ROS 2 message type: its package and type name, for `ros2_client::MessageTypeName`
/// (the DDS type name is `PACKAGE::msg::dds_::NAME_`).
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> + 'static {
    /// ROS package of the type, e.g. `geometry_msgs`.
    const PACKAGE: &'static str;
    /// Type name inside the package, e.g. `PointStamped`.
    const NAME: &'static str;

    /// The name `ros2-client` needs to create a topic of this type.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }

    /// The DDS type name, e.g. `geometry_msgs::msg::dds_::PointStamped_`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($ty:ty, $package:literal, $name:literal) => {
        impl RosMessage for $ty {
            const PACKAGE: &'static str = $package;
            const NAME: &'static str = $name;
        }
        impl ros2_client::Message for $ty {}
    };
}

/// A message field held a value outside what the `.msg` file allows (an unknown enumeration
/// constant, a non-finite number, a rotation that is not a pure yaw, ...).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("message field `{field}` has invalid value {value}: {reason}")]
pub struct MsgFieldError {
    /// Path of the field in the message, e.g. `footsteps[3].side`.
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// What was expected.
    pub reason: &'static str,
}

impl MsgFieldError {
    /// An error for `field` holding `value`.
    pub fn new(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: &'static str,
    ) -> Self {
        MsgFieldError {
            field: field.into(),
            value: value.to_string(),
            reason,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// builtin_interfaces, std_msgs

/// `builtin_interfaces/Time`: a time point as whole seconds plus nanoseconds (since the Unix
/// epoch for wall-clock stamps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds \[s\].
    pub sec: i32,
    /// Nanoseconds within the second \[ns\], in 0..1e9.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces", "Time");

impl Time {
    /// The stamp of `seconds` \[s\], rounded down to the nanosecond; saturates at the `i32`
    /// range and maps non-finite input to zero (a stamp is informative, never a reason to fail).
    pub fn from_secs_f64(seconds: f64) -> Time {
        if !seconds.is_finite() {
            return Time::default();
        }
        let s = seconds.clamp(f64::from(i32::MIN), f64::from(i32::MAX));
        let sec = s.floor();
        // In [0, 1e9) up to rounding; clamp so the invariant holds exactly.
        let nanosec = ((s - sec) * 1e9).floor().clamp(0.0, 999_999_999.0);
        Time {
            sec: sec as i32,
            nanosec: nanosec as u32,
        }
    }

    /// The time as seconds \[s\].
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// Wall-clock now (system time since the Unix epoch), as ROS stamps are.
    pub fn now() -> Time {
        let since_epoch = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time {
            sec: i32::try_from(since_epoch.as_secs()).unwrap_or(i32::MAX),
            nanosec: since_epoch.subsec_nanos(),
        }
    }
}

/// `std_msgs/Header`: when a stamped value holds and the frame its coordinates are in.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time the value refers to.
    pub stamp: Time,
    /// Coordinate frame of every point and vector in the message (e.g. the world frame).
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

// ---------------------------------------------------------------------------------------------
// geometry_msgs

/// `geometry_msgs/Point`: a position \[m\] in the frame of the enclosing message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate \[m\].
    pub x: f64,
    /// y coordinate \[m\].
    pub y: f64,
    /// z coordinate \[m\].
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point");

/// `geometry_msgs/Vector3`: a free vector (velocity \[m/s\], force \[N\], torque \[N·m\], ... as the
/// field says) in the frame of the enclosing message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3");

impl From<Vec3> for Point {
    fn from(v: Vec3) -> Point {
        Point {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<Vec3> for Vector3 {
    fn from(v: Vec3) -> Vector3 {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl Point {
    /// The point as a core vector \[m\].
    pub fn to_vec3(&self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }

    /// The point as a core vector, or an error naming `field` if a coordinate is not finite.
    pub fn to_finite_vec3(&self, field: &str) -> Result<Vec3, MsgFieldError> {
        finite_vec3(self.x, self.y, self.z, field)
    }
}

impl Vector3 {
    /// The vector as a core vector.
    pub fn to_vec3(&self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }

    /// The vector as a core vector, or an error naming `field` if a component is not finite.
    pub fn to_finite_vec3(&self, field: &str) -> Result<Vec3, MsgFieldError> {
        finite_vec3(self.x, self.y, self.z, field)
    }
}

fn finite_vec3(x: f64, y: f64, z: f64, field: &str) -> Result<Vec3, MsgFieldError> {
    for (axis, value) in [("x", x), ("y", y), ("z", z)] {
        if !value.is_finite() {
            return Err(MsgFieldError::new(
                format!("{field}.{axis}"),
                value,
                "must be finite",
            ));
        }
    }
    Ok(Vec3::new(x, y, z))
}

/// `geometry_msgs/Quaternion`: a rotation as a unit quaternion (x, y, z, w) \[-\].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// Vector part, x.
    pub x: f64,
    /// Vector part, y.
    pub y: f64,
    /// Vector part, z.
    pub z: f64,
    /// Scalar part.
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs", "Quaternion");

impl Default for Quaternion {
    /// The identity rotation (w = 1), as in the `.msg` default.
    fn default() -> Quaternion {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// Largest accepted deviation of a quaternion's norm from 1, and of its roll/pitch part
/// (|q_x|, |q_y| of the normalised quaternion) from 0, when reading a pure yaw \[-\].
pub const QUATERNION_TOLERANCE: f64 = 1e-6;

impl Quaternion {
    /// The rotation by `yaw` \[rad\] about z.
    pub fn from_yaw(yaw: f64) -> Quaternion {
        let half = 0.5 * yaw;
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }

    /// The yaw angle \[rad\] in (−π, π] of a rotation about z only. Errors (naming `field`)
    /// when the quaternion is not finite, not of unit norm, or has a roll/pitch part.
    pub fn to_yaw(&self, field: &str) -> Result<f64, MsgFieldError> {
        let q = [self.x, self.y, self.z, self.w];
        if q.iter().any(|c| !c.is_finite()) {
            return Err(MsgFieldError::new(field, self.display(), "must be finite"));
        }
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
            return Err(MsgFieldError::new(
                field,
                self.display(),
                "must be a unit quaternion",
            ));
        }
        if self.x.abs() / norm > QUATERNION_TOLERANCE || self.y.abs() / norm > QUATERNION_TOLERANCE
        {
            return Err(MsgFieldError::new(
                field,
                self.display(),
                "must be a rotation about z only (no roll or pitch)",
            ));
        }
        // Pure yaw: q = (0, 0, sin(ψ/2), cos(ψ/2)), so ψ = 2 atan2(q_z, q_w) in (−2π, 2π].
        let yaw = 2.0 * self.z.atan2(self.w);
        Ok(wrap_angle(yaw))
    }

    fn display(&self) -> String {
        format!("({}, {}, {}, {})", self.x, self.y, self.z, self.w)
    }
}

/// `geometry_msgs/Pose`: position \[m\] and orientation of a body in the enclosing frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position of the body origin \[m\].
    pub position: Point,
    /// Orientation of the body.
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs", "Pose");

/// `geometry_msgs/Wrench`: force \[N\] and torque \[N·m\]; the reference point and axes are those
/// stated by the enclosing message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force \[N\].
    pub force: Vector3,
    /// Torque \[N·m\] about the stated reference point.
    pub torque: Vector3,
}
ros_message!(Wrench, "geometry_msgs", "Wrench");

impl From<&crate::core::types::Wrench> for Wrench {
    fn from(w: &crate::core::types::Wrench) -> Wrench {
        Wrench {
            force: w.force.into(),
            torque: w.torque.into(),
        }
    }
}

/// `geometry_msgs/PointStamped`: a point \[m\] in `header.frame_id` at `header.stamp`
/// (used for /dcm/com, /dcm/dcm, /dcm/vrp).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The point \[m\].
    pub point: Point,
}
ros_message!(PointStamped, "geometry_msgs", "PointStamped");

/// `geometry_msgs/WrenchStamped`: a wrench whose axes are those of `header.frame_id`; the
/// reference point is documented by the topic (used for /dcm/contact_wrench\[/left|/right\]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}
ros_message!(WrenchStamped, "geometry_msgs", "WrenchStamped");

// ---------------------------------------------------------------------------------------------
// diagnostic_msgs

/// `diagnostic_msgs/KeyValue`: one named value of a diagnostic status.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Name of the value.
    pub key: String,
    /// The value, printed.
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");

/// `diagnostic_msgs/DiagnosticStatus`: the health of one component.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of [`DiagnosticStatus::OK`], `WARN`, `ERROR`, `STALE` (a `byte` in the `.msg`).
    pub level: u8,
    /// Name of the component, e.g. `dcm_walking: loop`.
    pub name: String,
    /// Human-readable summary.
    pub message: String,
    /// Hardware identifier (empty for software components).
    pub hardware_id: String,
    /// Named values (counters, timings, ...).
    pub values: Vec<KeyValue>,
}
ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

impl DiagnosticStatus {
    /// Level: all is well.
    pub const OK: u8 = 0;
    /// Level: degraded.
    pub const WARN: u8 = 1;
    /// Level: failing.
    pub const ERROR: u8 = 2;
    /// Level: no recent data.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`, published on `/diagnostics`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp (frame unused).
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

// ---------------------------------------------------------------------------------------------
// dcm_walking (msg/*.msg)

/// Wire value of a foot side (`Footstep.SIDE_*`).
pub mod side {
    /// `SIDE_LEFT`.
    pub const LEFT: u8 = 0;
    /// `SIDE_RIGHT`.
    pub const RIGHT: u8 = 1;
}

// The conversions of `side` and of `FootWrench.CONTACT_*` live with the other enumerations
// in `codes`; kept reachable here for the tools that import them from `msg`.
pub use super::codes::{contact_from_u8, contact_to_u8, side_from_u8, side_to_u8};

/// `dcm_walking/Footstep`: one foothold of a plan (see `msg/Footstep.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Footstep {
    /// Which foot, `Footstep::SIDE_LEFT` or `SIDE_RIGHT`.
    pub side: u8,
    /// Sole centre \[m\] and heading (rotation about z only) in the plan's frame.
    pub pose: Pose,
    /// Time attached to this foothold \[s\] (the plan file's `duration`, same meaning).
    pub duration: f64,
    /// Apex height of the swing landing here \[m\] (the plan file's `swing_height`); 0: the
    /// node's `swing_height`.
    pub swing_height: f64,
}
ros_message!(Footstep, "dcm_walking", "Footstep");

impl Footstep {
    /// `SIDE_LEFT`.
    pub const SIDE_LEFT: u8 = side::LEFT;
    /// `SIDE_RIGHT`.
    pub const SIDE_RIGHT: u8 = side::RIGHT;
}

/// `dcm_walking/FootstepPlan`: a whole plan, mirroring the plan files (see
/// `msg/FootstepPlan.msg`). Timing fields are required here (a message has no "absent").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FootstepPlan {
    /// `frame_id`: the world frame of every position; `stamp`: when the plan was made.
    pub header: Header,
    /// Identifier echoed in every [`PlanStatus`] about this plan.
    pub plan_id: u32,
    /// `SUPPORT_*` constant.
    pub support: u8,
    /// `START_*` constant.
    pub start: u8,
    /// `ENDING_*` constant.
    pub ending: u8,
    /// `STANCE_*` constant: whether `footsteps` starts with the stance.
    pub stance: u8,
    /// VRP height Δz_vrp above the eCMP \[m\].
    pub vrp_height: f64,
    /// Double-support window length \[s\].
    pub double_support_duration: f64,
    /// Fraction of a DS window before its corner point \[-\].
    pub double_support_ratio: f64,
    /// Fraction of a step on the heel VRP (heel-to-toe) \[-\].
    pub heel_to_toe_ratio: f64,
    /// Sole centre to heel VRP, along the foot \[m\].
    pub heel_offset: f64,
    /// Sole centre to toe VRP, along the foot \[m\].
    pub toe_offset: f64,
    /// Initial CoM position \[m\] (start = rest).
    pub initial_com: Point,
    /// The footholds in order; with `STANCE_INCLUDED` the first two are the initial stance.
    pub footsteps: Vec<Footstep>,
}
ros_message!(FootstepPlan, "dcm_walking", "FootstepPlan");

impl FootstepPlan {
    /// `SUPPORT_SINGLE`: point-contact single support, instantaneous switch.
    pub const SUPPORT_SINGLE: u8 = 0;
    /// `SUPPORT_DOUBLE`: continuous double support (2.14).
    pub const SUPPORT_DOUBLE: u8 = 1;
    /// `SUPPORT_HEEL_TO_TOE`: heel and toe VRPs per foot.
    pub const SUPPORT_HEEL_TO_TOE: u8 = 2;
    /// `START_REST`: start at rest over `initial_com`.
    pub const START_REST: u8 = 0;
    /// `START_SEED`: the seed's start (DCM at the first VRP corner).
    pub const START_SEED: u8 = 1;
    /// `STANCE_INCLUDED`: `footsteps[0]` and `footsteps[1]` are where the feet stand (only
    /// while the robot stands).
    pub const STANCE_INCLUDED: u8 = 0;
    /// `STANCE_CURRENT`: `footsteps` are only the steps to take; the node prepends the stance
    /// or, during a walk, the steps already begun. Empty during a walk: stop.
    pub const STANCE_CURRENT: u8 = 1;
    /// `ENDING_BETWEEN_FEET`: end at rest between the last two feet.
    pub const ENDING_BETWEEN_FEET: u8 = 0;
    /// `ENDING_LAST_FOOT`: end at rest over the last foot.
    pub const ENDING_LAST_FOOT: u8 = 1;
}

/// `dcm_walking/ComState`: an estimate of the CoM state (see `msg/ComState.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ComState {
    /// Stamp of the estimate and the world frame.
    pub header: Header,
    /// CoM position x \[m\].
    pub position: Point,
    /// CoM velocity ẋ \[m/s\].
    pub velocity: Vector3,
}
ros_message!(ComState, "dcm_walking", "ComState");

/// `dcm_walking/FootWrench`: contact setpoint of one foot (see `msg/FootWrench.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FootWrench {
    /// `CONTACT_*` constant.
    pub contact: u8,
    /// Ground-on-foot wrench: force \[N\] in world axes, torque \[N·m\] about `reference_point`.
    pub wrench: Wrench,
    /// Sole centre, world frame \[m\]: the torque's reference point.
    pub reference_point: Point,
    /// Centre of pressure on the sole plane, world frame \[m\].
    pub cop: Point,
}
ros_message!(FootWrench, "dcm_walking", "FootWrench");

impl FootWrench {
    /// `CONTACT_SWING`.
    pub const CONTACT_SWING: u8 = 0;
    /// `CONTACT_FLAT`.
    pub const CONTACT_FLAT: u8 = 1;
    /// `CONTACT_HEEL`.
    pub const CONTACT_HEEL: u8 = 2;
    /// `CONTACT_TOE`.
    pub const CONTACT_TOE: u8 = 3;
}

/// `dcm_walking/Setpoint`: everything of one controller tick (see `msg/Setpoint.msg`). All
/// points \[m\] and vectors in `header.frame_id` (world, z up).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Setpoint {
    /// Tick stamp and world frame.
    pub header: Header,
    /// `STATE_*` constant.
    pub state: u8,
    /// Plan being walked (0 before any plan).
    pub plan_id: u32,
    /// Footstep index of the desired state.
    pub footstep_index: u32,
    /// Time since the plan started \[s\].
    pub plan_time: f64,
    /// Desired CoM position x_d \[m\].
    pub com_position: Point,
    /// Desired CoM velocity \[m/s\].
    pub com_velocity: Vector3,
    /// Desired DCM ξ_d \[m\].
    pub dcm: Point,
    /// Desired DCM velocity \[m/s\].
    pub dcm_velocity: Vector3,
    /// Planned VRP (2.13) \[m\].
    pub planned_vrp: Point,
    /// Commanded VRP (2.17a) \[m\].
    pub commanded_vrp: Point,
    /// Commanded eCMP (2.6) \[m\].
    pub ecmp: Point,
    /// Measured DCM (2.1) \[m\].
    pub measured_dcm: Point,
    /// DCM error ξ − ξ_d \[m\].
    pub dcm_error: Vector3,
    /// Total contact force setpoint (2.8) \[N\].
    pub contact_force: Vector3,
    /// Left foot contact setpoint.
    pub left: FootWrench,
    /// Right foot contact setpoint.
    pub right: FootWrench,
    /// A load transfer is in progress.
    pub in_transfer: bool,
    /// Foot being unloaded (`Footstep::SIDE_*`), meaningful when `in_transfer`.
    pub transfer_from: u8,
    /// Progress through the transfer window \[0, 1\].
    pub transfer_progress: f64,
    /// The commanded VRP or force distribution was limited this tick.
    pub saturated: bool,
    /// Age of the CoM estimate the tick ran on, tick time − estimate stamp \[s\].
    pub estimate_age: f64,
    /// `estimate_age` exceeds the node's `max_estimate_age`: the tick ran on an old estimate.
    pub estimate_stale: bool,
    /// How the tick used the estimate (`FEEDBACK_*`).
    pub feedback: u8,
    /// What the output guard did (`GUARD_*`).
    pub guard: u8,
    /// Desired motion of the left sole, world frame.
    pub left_foot: FootMotion,
    /// Desired motion of the right sole, world frame.
    pub right_foot: FootMotion,
}
ros_message!(Setpoint, "dcm_walking", "Setpoint");

mod motion;
pub use motion::{Accel, FootMotion, PoseStamped, Twist};

impl Setpoint {
    /// `STATE_WAITING_FOR_ESTIMATE`.
    pub const STATE_WAITING_FOR_ESTIMATE: u8 = 0;
    /// `STATE_STANDING`.
    pub const STATE_STANDING: u8 = 1;
    /// `STATE_WALKING`.
    pub const STATE_WALKING: u8 = 2;
    /// `FEEDBACK_CLOSED`: closed loop on the estimate.
    pub const FEEDBACK_CLOSED: u8 = 0;
    /// `FEEDBACK_FAULT`: stale estimate, feedback fading out.
    pub const FEEDBACK_FAULT: u8 = 1;
    /// `FEEDBACK_RECOVERING`: feedback fading back in.
    pub const FEEDBACK_RECOVERING: u8 = 2;
    /// `GUARD_PASSED`.
    pub const GUARD_PASSED: u8 = 0;
    /// `GUARD_CLAMPED`: eCMP moved into the support polygon.
    pub const GUARD_CLAMPED: u8 = 1;
    /// `GUARD_FEED_FORWARD`: the plan's feed-forward setpoint.
    pub const GUARD_FEED_FORWARD: u8 = 2;
    /// `GUARD_HELD`: the last safe setpoint repeated.
    pub const GUARD_HELD: u8 = 3;
}

/// `dcm_walking/PlanStatus`: what the node did with a plan (see `msg/PlanStatus.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanStatus {
    /// When it happened.
    pub header: Header,
    /// The plan it is about.
    pub plan_id: u32,
    /// `ACCEPTED`, `REJECTED`, `STARTED`, `FINISHED` or `REPLACED`.
    pub status: u8,
    /// The validation error for `REJECTED`, else empty.
    pub reason: String,
}
ros_message!(PlanStatus, "dcm_walking", "PlanStatus");

impl PlanStatus {
    /// The plan passed validation and will be walked.
    pub const ACCEPTED: u8 = 0;
    /// The plan failed validation; nothing changed.
    pub const REJECTED: u8 = 1;
    /// The node began walking the plan.
    pub const STARTED: u8 = 2;
    /// The walk ended; the robot stands.
    pub const FINISHED: u8 = 3;
    /// A newer plan took over before this one finished.
    pub const REPLACED: u8 = 4;

    /// Lower-case name of a status value (`"accepted"`, ...), `"unknown"` otherwise.
    pub fn status_name(status: u8) -> &'static str {
        match status {
            Self::ACCEPTED => "accepted",
            Self::REJECTED => "rejected",
            Self::STARTED => "started",
            Self::FINISHED => "finished",
            Self::REPLACED => "replaced",
            _ => "unknown",
        }
    }
}

// ---------------------------------------------------------------------------------------------
// visualization_msgs (RViz markers), ROS 2 Jazzy definitions

/// `builtin_interfaces/Duration`: a signed span as whole seconds plus nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds \[s\].
    pub sec: i32,
    /// Nanoseconds within the second \[ns\], in 0..1e9.
    pub nanosec: u32,
}
ros_message!(Duration, "builtin_interfaces", "Duration");

/// `std_msgs/ColorRGBA`: a colour, each channel in \[0, 1\] (`float32` on the wire).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity (0 is invisible in RViz).
    pub a: f32,
}
ros_message!(ColorRGBA, "std_msgs", "ColorRGBA");

/// `sensor_msgs/CompressedImage` (Jazzy: header, format, data), the texture field of a
/// [`Marker`]; the node leaves it empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp and optical frame.
    pub header: Header,
    /// Format of `data` (e.g. `jpeg`, `png`).
    pub format: String,
    /// The compressed image.
    pub data: Vec<u8>,
}
ros_message!(CompressedImage, "sensor_msgs", "CompressedImage");

/// `visualization_msgs/UVCoordinate` (Jazzy: `float32` u, v; Rolling later made them
/// `float64`): a texture coordinate of a marker vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// Horizontal ratio \[0, 1\].
    pub u: f32,
    /// Vertical ratio \[0, 1\].
    pub v: f32,
}
ros_message!(UVCoordinate, "visualization_msgs", "UVCoordinate");

/// `visualization_msgs/MeshFile`: a mesh sent inside a marker; the node leaves it empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (its extension picks the parser).
    pub filename: String,
    /// The raw file.
    pub data: Vec<u8>,
}
ros_message!(MeshFile, "visualization_msgs", "MeshFile");

/// `visualization_msgs/Marker` with the fields of ROS 2 **Jazzy** (`ros2-client`'s default
/// `jazzy` feature), in `.msg` order: header, ns, id, type, action, pose, scale, color,
/// lifetime, frame_locked, points, colors, texture_resource, texture, uv_coordinates, text,
/// mesh_resource, mesh_file, mesh_use_embedded_materials. Humble's wire fields are the same
/// (it lacks only the `ARROW_STRIP` constant); distributions before the texture and mesh
/// fields cannot decode it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and the frame of `pose` and `points`.
    pub header: Header,
    /// Namespace: with `id`, names the marker (a marker of the same name replaces it).
    pub ns: String,
    /// Identifier within `ns`.
    pub id: i32,
    /// Shape, a `Marker::ARROW`, ... constant.
    pub r#type: i32,
    /// `Marker::ADD`, `DELETE` or `DELETEALL`.
    pub action: i32,
    /// Pose of the shape in the header's frame (identity for point-list shapes).
    pub pose: Pose,
    /// Size \[m\]; for lines `x` is the line width, for an arrow given by two points `x` the
    /// shaft diameter, `y` the head diameter, `z` the head length.
    pub scale: Vector3,
    /// Colour of the whole marker.
    pub color: ColorRGBA,
    /// Time before RViz deletes the marker (zero: never).
    pub lifetime: Duration,
    /// Re-transform into the frame every frame.
    pub frame_locked: bool,
    /// Vertices (lines, point lists, an arrow's start and end) \[m\].
    pub points: Vec<Point>,
    /// Per-vertex colours (empty, or one per point).
    pub colors: Vec<ColorRGBA>,
    /// Texture URI (unused here).
    pub texture_resource: String,
    /// Embedded texture (unused here).
    pub texture: CompressedImage,
    /// Per-vertex texture coordinates (unused here).
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of a `TEXT_VIEW_FACING` marker.
    pub text: String,
    /// Mesh URI of a `MESH_RESOURCE` marker.
    pub mesh_resource: String,
    /// Embedded mesh (unused here).
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials.
    pub mesh_use_embedded_materials: bool,
}
ros_message!(Marker, "visualization_msgs", "Marker");

impl Marker {
    /// An arrow (from `pose`, or from `points[0]` to `points[1]`).
    pub const ARROW: i32 = 0;
    /// A box.
    pub const CUBE: i32 = 1;
    /// A sphere (ellipsoid of diameters `scale`).
    pub const SPHERE: i32 = 2;
    /// A cylinder.
    pub const CYLINDER: i32 = 3;
    /// A polyline through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Segments between consecutive pairs of `points`.
    pub const LINE_LIST: i32 = 5;
    /// A box at each point.
    pub const CUBE_LIST: i32 = 6;
    /// A sphere at each point.
    pub const SPHERE_LIST: i32 = 7;
    /// A square at each point.
    pub const POINTS: i32 = 8;
    /// Text facing the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// A mesh.
    pub const MESH_RESOURCE: i32 = 10;
    /// Triangles of consecutive point triples.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Arrows between consecutive points.
    pub const ARROW_STRIP: i32 = 12;
    /// Add or replace the marker `ns`/`id`.
    pub const ADD: i32 = 0;
    /// Same as `ADD`.
    pub const MODIFY: i32 = 0;
    /// Delete the marker `ns`/`id`.
    pub const DELETE: i32 = 2;
    /// Delete every marker (of `ns`, if set).
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/MarkerArray`, published on `/dcm/markers`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers, each with its own header.
    pub markers: Vec<Marker>,
}
ros_message!(MarkerArray, "visualization_msgs", "MarkerArray");

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn dds_type_names_follow_ros2_mangling() {
        assert_eq!(
            PointStamped::dds_type_name(),
            "geometry_msgs::msg::dds_::PointStamped_"
        );
        assert_eq!(
            FootstepPlan::type_name().dds_msg_type(),
            "dcm_walking::msg::dds_::FootstepPlan_"
        );
        assert_eq!(
            FootstepPlan::dds_type_name(),
            FootstepPlan::type_name().dds_msg_type()
        );
    }

    #[test]
    fn time_round_trips_and_saturates() {
        let t = Time::from_secs_f64(12.25);
        assert_eq!(
            t,
            Time {
                sec: 12,
                nanosec: 250_000_000
            }
        );
        assert!((t.as_secs_f64() - 12.25).abs() < 1e-12);
        let neg = Time::from_secs_f64(-1.5);
        assert_eq!(
            neg,
            Time {
                sec: -2,
                nanosec: 500_000_000
            }
        );
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::default());
        assert_eq!(Time::from_secs_f64(1e300).sec, i32::MAX);
    }

    #[test]
    fn yaw_round_trips_through_quaternion() {
        for yaw in [0.0, 0.3, -1.2, PI, -PI + 1e-9, 3.0] {
            let back = Quaternion::from_yaw(yaw).to_yaw("q").unwrap();
            // π and −π are the same heading; the result is in (−π, π].
            let diff = (back - yaw).rem_euclid(2.0 * PI);
            assert!(
                diff.min(2.0 * PI - diff) < 1e-12,
                "yaw {yaw} came back as {back}"
            );
            assert!(back > -PI && back <= PI);
        }
        // q and −q are the same rotation.
        let q = Quaternion::from_yaw(0.5);
        let minus = Quaternion {
            x: -q.x,
            y: -q.y,
            z: -q.z,
            w: -q.w,
        };
        assert!((minus.to_yaw("q").unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn quaternion_with_tilt_or_wrong_norm_is_rejected() {
        let tilted = Quaternion {
            x: 0.1,
            y: 0.0,
            z: 0.0,
            w: (1.0f64 - 0.01).sqrt(),
        };
        let e = tilted.to_yaw("footsteps[2].pose.orientation").unwrap_err();
        assert_eq!(e.field, "footsteps[2].pose.orientation");
        assert!(e.reason.contains("about z"));
        let zero = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(zero.to_yaw("q").unwrap_err().reason.contains("unit"));
        let nan = Quaternion {
            x: 0.0,
            y: 0.0,
            z: f64::NAN,
            w: 1.0,
        };
        assert!(nan.to_yaw("q").unwrap_err().reason.contains("finite"));
    }

    #[test]
    fn non_finite_points_are_rejected_with_the_axis() {
        let p = Point {
            x: 0.0,
            y: f64::INFINITY,
            z: 0.0,
        };
        let e = p.to_finite_vec3("initial_com").unwrap_err();
        assert_eq!(e.field, "initial_com.y");
        let v = Vector3 {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        };
        assert_eq!(v.to_finite_vec3("v").unwrap(), Vec3::new(1.0, 2.0, 3.0));
    }
}
