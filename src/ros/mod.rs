//! The ROS 2 adapter over `ros2-client` (RustDDS): it only translates and schedules.
//!
//! * [`msg`] — wire structs of `msg/*.msg` and of the standard types (std_msgs, geometry_msgs,
//!   diagnostic_msgs, visualization_msgs), with conversions to core types.
//! * [`context`] — `ROS_DOMAIN_ID`, discovery range and static peers, and the participant
//!   built to match them.
//! * [`qos`] — the QoS of every topic (matching default `rclcpp`/`rclpy` endpoints) and
//!   publishers that never block and count what they drop.
//! * [`args`] — `--ros-args` (`-p`, `--params-file`, `-r`, `__node`, `__ns`) and parameters.
//! * [`rate`] — the fixed-rate loop clock with absolute deadlines.
//! * [`plan_msg`] — `FootstepPlan` messages ⇄ plans, validated like plan files.
//! * [`node`] — the `dcm_walking` node: the controller at a fixed rate over DDS.
//! * [`markers`] — the RViz `MarkerArray` of a setpoint and the plan being walked.
//! * [`exe`] — what the executables share (logging, `--ros-args`, signals, exit statuses).
//! * [`watchdog`] — a process whose DDS threads have died stops (exit status 1).
//!
//! Topic names in code are absolute (`/dcm/...`); users remap them with `--ros-args -r`.

pub mod args;
pub mod codes;
pub mod context;
pub mod exe;
pub mod markers;
pub mod msg;
pub mod node;
pub mod param_decl;
pub mod param_server;
pub mod plan_msg;
pub mod qos;
pub mod rate;
pub mod rosout;
pub mod watchdog;

/// Absolute names of the node's topics.
pub mod topics {
    /// Footstep plans in (`dcm_walking/FootstepPlan`).
    pub const FOOTSTEP_PLAN: &str = "/dcm/footstep_plan";
    /// CoM estimates in (`dcm_walking/ComState`).
    pub const COM_STATE: &str = "/dcm/com_state";
    /// Desired CoM out (`geometry_msgs/PointStamped`).
    pub const COM: &str = "/dcm/com";
    /// Desired DCM out (`geometry_msgs/PointStamped`).
    pub const DCM: &str = "/dcm/dcm";
    /// Commanded VRP (2.17a) out (`geometry_msgs/PointStamped`).
    pub const VRP: &str = "/dcm/vrp";
    /// Total contact wrench setpoint out (`geometry_msgs/WrenchStamped`).
    pub const CONTACT_WRENCH: &str = "/dcm/contact_wrench";
    /// Left foot contact wrench setpoint out (`geometry_msgs/WrenchStamped`).
    pub const CONTACT_WRENCH_LEFT: &str = "/dcm/contact_wrench/left";
    /// Right foot contact wrench setpoint out (`geometry_msgs/WrenchStamped`).
    pub const CONTACT_WRENCH_RIGHT: &str = "/dcm/contact_wrench/right";
    /// Left sole's desired pose out (`geometry_msgs/PoseStamped`, `auxiliary_rate`): the sole
    /// centre and yaw, world frame (docs/theory.md §2.6).
    pub const FOOT_LEFT: &str = "/dcm/foot/left";
    /// Right sole's desired pose out (`geometry_msgs/PoseStamped`, `auxiliary_rate`).
    pub const FOOT_RIGHT: &str = "/dcm/foot/right";
    /// The per-tick bundle out (`dcm_walking/Setpoint`).
    pub const SETPOINT: &str = "/dcm/setpoint";
    /// Plan status out (`dcm_walking/PlanStatus`).
    pub const PLAN_STATUS: &str = "/dcm/plan_status";
    /// Diagnostics out (`diagnostic_msgs/DiagnosticArray`).
    pub const DIAGNOSTICS: &str = "/diagnostics";
    /// RViz markers out (`visualization_msgs/MarkerArray`, about 10 Hz): footholds, support
    /// polygon, DCM and CoM paths ahead, commanded VRP, per-foot contact forces
    /// ([`markers`](super::markers)).
    pub const MARKERS: &str = "/dcm/markers";
}
