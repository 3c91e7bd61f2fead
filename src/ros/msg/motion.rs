//! The message types of the feet's motion: `geometry_msgs/Twist`, `Accel`, `PoseStamped` and
//! `dcm_walking/FootMotion` (see `msg/FootMotion.msg`).

use serde::{Deserialize, Serialize};

use super::{Header, Point, Pose, Quaternion, RosMessage, Vector3};
use crate::core::swing;

/// `geometry_msgs/Twist`: linear velocity \[m/s\] and angular velocity \[rad/s\]; frame and
/// reference point as stated by the enclosing message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity \[m/s\].
    pub linear: Vector3,
    /// Angular velocity \[rad/s\].
    pub angular: Vector3,
}
ros_message!(Twist, "geometry_msgs", "Twist");

/// `geometry_msgs/Accel`: linear acceleration \[m/s²\] and angular acceleration \[rad/s²\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Accel {
    /// Linear acceleration \[m/s²\].
    pub linear: Vector3,
    /// Angular acceleration \[rad/s²\].
    pub angular: Vector3,
}
ros_message!(Accel, "geometry_msgs", "Accel");

/// `geometry_msgs/PoseStamped`: a pose in `header.frame_id` at `header.stamp` (used for
/// /dcm/foot/left, /dcm/foot/right: the sole centre and yaw).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}
ros_message!(PoseStamped, "geometry_msgs", "PoseStamped");

/// `dcm_walking/FootMotion`: the desired motion of one sole, world frame (see
/// `msg/FootMotion.msg`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FootMotion {
    /// `STATE_*` constant.
    pub state: u8,
    /// Progress through the swing \[0, 1\]; 0 in stance.
    pub swing_phase: f64,
    /// Sole centre \[m\] and yaw.
    pub pose: Pose,
    /// Sole centre velocity \[m/s\], angular velocity (0, 0, ψ̇) \[rad/s\].
    pub twist: Twist,
    /// Sole centre acceleration \[m/s²\], angular acceleration (0, 0, ψ̈) \[rad/s²\].
    pub accel: Accel,
}
ros_message!(FootMotion, "dcm_walking", "FootMotion");

impl FootMotion {
    /// `STATE_STANCE`.
    pub const STATE_STANCE: u8 = 0;
    /// `STATE_SWING`.
    pub const STATE_SWING: u8 = 1;
}

impl From<&swing::FootMotion> for FootMotion {
    fn from(m: &swing::FootMotion) -> FootMotion {
        let about_z = |value: f64| Vector3 {
            x: 0.0,
            y: 0.0,
            z: value,
        };
        FootMotion {
            state: if m.swinging {
                FootMotion::STATE_SWING
            } else {
                FootMotion::STATE_STANCE
            },
            swing_phase: m.swing_phase,
            pose: Pose {
                position: Point::from(m.position),
                orientation: Quaternion::from_yaw(m.yaw),
            },
            twist: Twist {
                linear: m.velocity.into(),
                angular: about_z(m.yaw_rate),
            },
            accel: Accel {
                linear: m.acceleration.into(),
                angular: about_z(m.yaw_acceleration),
            },
        }
    }
}
