//! The node's parameters and topic names: [`NodeConfig`] from `--ros-args`.

use std::collections::BTreeSet;

use crate::core::controller::{Controller, ControllerConfig};
use crate::core::robot::{RobotConfig, RobotError, RobotModel};
use crate::core::types::{FootPose, Vec3};

use super::NodeError;
use crate::ros::args::{ParamValue, Parameters, RosArgs};
use crate::ros::param_decl::{
    self, Access, DefaultValue, Length, Param, ParamDecl, ParamKind, Range,
};
use crate::ros::rate::{PhaseLock, RATE_RANGE_HZ};
use crate::ros::topics;

/// Where robot_state_publisher publishes the URDF.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";

/// Default node base name.
pub const DEFAULT_NODE_NAME: &str = "dcm_walking";

/// The node's topic names after remapping (absolute).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeTopics {
    /// Plans in.
    pub footstep_plan: String,
    /// CoM estimates in.
    pub com_state: String,
    /// Desired CoM out.
    pub com: String,
    /// Desired DCM out.
    pub dcm: String,
    /// Commanded VRP out.
    pub vrp: String,
    /// Total contact wrench out.
    pub contact_wrench: String,
    /// Left foot wrench out.
    pub contact_wrench_left: String,
    /// Right foot wrench out.
    pub contact_wrench_right: String,
    /// Left sole pose out.
    pub foot_left: String,
    /// Right sole pose out.
    pub foot_right: String,
    /// Setpoint bundle out.
    pub setpoint: String,
    /// Plan status out.
    pub plan_status: String,
    /// Diagnostics out.
    pub diagnostics: String,
    /// RViz markers out (`visualization_msgs/MarkerArray`).
    pub markers: String,
    /// The robot's URDF in (`std_msgs/String`, transient local), read at start when
    /// `robot_description_timeout` > 0.
    pub robot_description: String,
}

impl Default for NodeTopics {
    /// The names of [`topics`].
    fn default() -> Self {
        NodeTopics {
            footstep_plan: topics::FOOTSTEP_PLAN.into(),
            com_state: topics::COM_STATE.into(),
            com: topics::COM.into(),
            dcm: topics::DCM.into(),
            vrp: topics::VRP.into(),
            contact_wrench: topics::CONTACT_WRENCH.into(),
            contact_wrench_left: topics::CONTACT_WRENCH_LEFT.into(),
            contact_wrench_right: topics::CONTACT_WRENCH_RIGHT.into(),
            foot_left: topics::FOOT_LEFT.into(),
            foot_right: topics::FOOT_RIGHT.into(),
            setpoint: topics::SETPOINT.into(),
            plan_status: topics::PLAN_STATUS.into(),
            diagnostics: topics::DIAGNOSTICS.into(),
            markers: topics::MARKERS.into(),
            robot_description: ROBOT_DESCRIPTION_TOPIC.into(),
        }
    }
}

impl NodeTopics {
    /// The default names with the `-r` rules of `args` for the node `node_base_name` applied.
    pub fn remapped(args: &RosArgs, node_base_name: &str) -> NodeTopics {
        let d = NodeTopics::default();
        let r = |name: &str| args.resolve_topic(node_base_name, name);
        NodeTopics {
            footstep_plan: r(&d.footstep_plan),
            com_state: r(&d.com_state),
            com: r(&d.com),
            dcm: r(&d.dcm),
            vrp: r(&d.vrp),
            contact_wrench: r(&d.contact_wrench),
            contact_wrench_left: r(&d.contact_wrench_left),
            contact_wrench_right: r(&d.contact_wrench_right),
            foot_left: r(&d.foot_left),
            foot_right: r(&d.foot_right),
            setpoint: r(&d.setpoint),
            plan_status: r(&d.plan_status),
            diagnostics: r(&d.diagnostics),
            markers: r(&d.markers),
            robot_description: r(&d.robot_description),
        }
    }
}

/// Configuration of the node, validated by [`NodeConfig::from_parameters`] and again by
/// [`run`](super::run).
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// Node base name (`__node:=`).
    pub node_name: String,
    /// Node namespace (`__ns:=`), absolute.
    pub namespace: String,
    /// Control loop rate \[Hz\], in [`RATE_RANGE_HZ`].
    pub rate: f64,
    /// Rate of the per-value topics `/dcm/com`, `/dcm/dcm`, `/dcm/vrp`,
    /// `/dcm/contact_wrench/left` and `/right` \[Hz\], in [0, [`RATE_RANGE_HZ`].1]; 0: not
    /// published. `/dcm/setpoint` and `/dcm/contact_wrench` go out every tick whatever it is
    /// ([`NodeConfig::auxiliary_period`]).
    pub auxiliary_rate: f64,
    /// `frame_id` of every published message and required of every plan and estimate.
    pub world_frame: String,
    /// The controller's parameters.
    pub controller: ControllerConfig,
    /// Topic names.
    pub topics: NodeTopics,
    /// Real-time priority of the loop thread: 0 keeps the normal scheduler, 1–99 asks for
    /// `SCHED_FIFO` with that priority (a warning is logged when the system refuses).
    pub loop_priority: u8,
    /// Lock the process's memory (`mlockall`) at start, so no page of the loop is ever
    /// swapped out or faulted in late (a warning is logged when the system refuses).
    pub lock_memory: bool,
    /// How long \[s\] after the newest CoM estimate was received each tick starts: the
    /// loop locks its phase onto the estimates ([`PhaseLock`]); 0 leaves the phase free.
    /// Less than one period.
    pub estimate_lead: f64,
    /// Where the robot's description came from, or that `run` waits for it on
    /// `/robot_description`.
    pub robot: RobotSource,
    /// The parameters that name the robot's description.
    pub robot_description: RobotDescriptionParams,
    /// The parameters given explicitly (not defaulted): the names of [`NODE_PARAMETERS`] rows.
    /// A robot description sets the others of its rows ([`ParamDecl::from_robot`]).
    pub explicit: BTreeSet<&'static str>,
}

/// The parameters that name the robot's description: `robot_description`,
/// `robot_description_file`, `robot_description_timeout` and `robot_config_file`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotDescriptionParams {
    /// The URDF text (`robot_description`; `None`: the parameter is empty).
    pub urdf: Option<String>,
    /// Path of a URDF file, read when `urdf` is `None` (`robot_description_file`).
    pub urdf_file: Option<String>,
    /// With neither: how long to wait at start for `/robot_description` \[s\]
    /// (`robot_description_timeout`); 0: do not wait.
    pub timeout: f64,
    /// Path of the robot configuration (YAML) the URDF needs (`robot_config_file`).
    pub config_file: Option<String>,
}

impl Default for NodeConfig {
    /// Every parameter at its declared default ([`NODE_PARAMETERS`]: 1000 Hz in frame
    /// `world`, the values of [`ControllerConfig::default`]), default topic names, no robot.
    fn default() -> Self {
        let mut config = NodeConfig {
            node_name: DEFAULT_NODE_NAME.into(),
            namespace: "/".into(),
            controller: ControllerConfig::default(),
            topics: NodeTopics::default(),
            robot: RobotSource::None,
            explicit: BTreeSet::new(),
            // Each of these is a parameter: set to its declared default below.
            rate: 0.0,
            auxiliary_rate: 0.0,
            world_frame: String::new(),
            loop_priority: 0,
            lock_memory: false,
            estimate_lead: 0.0,
            robot_description: RobotDescriptionParams::default(),
        };
        // Every row's default has the row's type (checked by the tests), so this sets all.
        let _ = param_decl::apply_defaults(NODE_PARAMETERS, &mut config);
        config
    }
}

const PI: f64 = std::f64::consts::PI;

/// Default [`NodeConfig::estimate_lead`] \[s\]: the receiving thread's wake-up and the
/// transport's jitter (p99 − p50 some 30 µs on loopback) with room to spare.
pub const DEFAULT_ESTIMATE_LEAD_S: f64 = 200e-6;

/// Default rate of the per-value topics \[Hz\] (parameter `auxiliary_rate`): enough for RViz,
/// plots and a person watching; a whole-body controller reads `/dcm/setpoint`, which goes out
/// every tick.
pub const DEFAULT_AUXILIARY_RATE_HZ: f64 = 100.0;

/// `mass`: set while running, it reaches the loop in a [`Tuning`](crate::core::controller::Tuning).
pub const MASS: Param<NodeConfig> = Param {
    decl: ParamDecl {
        name: "mass",
        kind: ParamKind::Double,
        unit: "kg",
        default: DefaultValue::Double(36.0),
        range: Range::Double {
            min: 0.001,
            max: 100000.0,
        },
        length: Length::Any,
        description: "mass estimate m̂ of the tracking law (2.19)",
        read_only: false,
        from_robot: true,
    },
    access: Access::Double {
        get: |c| c.controller.mass,
        set: |c, x| c.controller.mass = x,
    },
};

/// `k_xi`: set while running, it reaches the loop in a [`Tuning`](crate::core::controller::Tuning).
pub const K_XI: Param<NodeConfig> = Param {
    decl: ParamDecl {
        name: "k_xi",
        kind: ParamKind::Double,
        unit: "1/s",
        default: DefaultValue::Double(4.0),
        range: Range::Double {
            min: 0.001,
            max: 1000.0,
        },
        length: Length::Any,
        description: "DCM feedback gain k_ξ of (2.16)",
        read_only: false,
        from_robot: false,
    },
    access: Access::Double {
        get: |c| c.controller.k_xi,
        set: |c, x| c.controller.k_xi = x,
    },
};

/// `stance_position_tolerance`: set while running, it reaches the receiving thread's plan builder.
pub const STANCE_POSITION_TOLERANCE: Param<NodeConfig> = Param {
    decl: ParamDecl {
        name: "stance_position_tolerance",
        kind: ParamKind::Double,
        unit: "m",
        default: DefaultValue::Double(0.02),
        range: Range::Double { min: 0.0, max: 1.0 },
        length: Length::Any,
        description: "how far a plan's footsteps[0..2] may be from where the feet stand",
        read_only: false,
        from_robot: false,
    },
    access: Access::Double {
        get: |c| c.controller.stance_position_tolerance,
        set: |c, x| c.controller.stance_position_tolerance = x,
    },
};

/// `stance_yaw_tolerance`: set while running, it reaches the receiving thread's plan builder.
pub const STANCE_YAW_TOLERANCE: Param<NodeConfig> = Param {
    decl: ParamDecl {
        name: "stance_yaw_tolerance",
        kind: ParamKind::Double,
        unit: "rad",
        default: DefaultValue::Double(0.05),
        range: Range::Double { min: 0.0, max: PI },
        length: Length::Any,
        description: "the same for yaw",
        read_only: false,
        from_robot: false,
    },
    access: Access::Double {
        get: |c| c.controller.stance_yaw_tolerance,
        set: |c, x| c.controller.stance_yaw_tolerance = x,
    },
};

/// `max_estimate_age`: set while running, it reaches the loop in a [`Tuning`](crate::core::controller::Tuning).
pub const MAX_ESTIMATE_AGE: Param<NodeConfig> = Param {
    decl: ParamDecl {
        name: "max_estimate_age",
        kind: ParamKind::Double,
        unit: "s",
        default: DefaultValue::Double(0.05),
        range: Range::Double {
            min: 0.0,
            max: 10.0,
        },
        length: Length::Any,
        description: "a CoM estimate older than this makes the tick stale (fault mode)",
        read_only: false,
        from_robot: false,
    },
    access: Access::Double {
        get: |c| c.controller.max_estimate_age,
        set: |c, x| c.controller.max_estimate_age = x,
    },
};

/// `use_sim_time`: `true` is refused ([`NodeError::SimTime`]) before any other check.
pub const USE_SIM_TIME: Param<NodeConfig> =
    param_decl::use_sim_time("accepted for launch files; the node runs on the system clock");

/// Every parameter of the node: the one table that `from_parameters`, the parameter services
/// (`ros2 param describe/set`), `--help`, the tables of docs/interfaces.md and `config/dcm_walking.yaml` come from.
/// Parameters that are not read-only may be set while the node runs; they take effect at the
/// next tick ([`crate::ros::node`]).
pub const NODE_PARAMETERS: &[Param<NodeConfig>] = &[
    Param {
        decl: ParamDecl {
            name: "rate",
            kind: ParamKind::Double,
            unit: "Hz",
            default: DefaultValue::Double(1000.0),
            range: Range::Double {
                min: RATE_RANGE_HZ.0,
                max: RATE_RANGE_HZ.1,
            },
            length: Length::Any,
            description: "control loop rate",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.rate,
            set: |c, x| c.rate = x,
        },
    },
    Param {
        decl: ParamDecl {
            name: "auxiliary_rate",
            kind: ParamKind::Double,
            unit: "Hz",
            default: DefaultValue::Double(DEFAULT_AUXILIARY_RATE_HZ),
            range: Range::Double {
                min: 0.0,
                max: RATE_RANGE_HZ.1,
            },
            length: Length::Any,
            description: "rate of /dcm/com, /dcm/dcm, /dcm/vrp, /dcm/contact_wrench/left and /right: \
                          on every round(rate / auxiliary_rate)-th tick (at most every tick); 0: not \
                          published. /dcm/setpoint and /dcm/contact_wrench go out every tick",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.auxiliary_rate,
            set: |c, x| c.auxiliary_rate = x,
        },
    },
    param_decl::world_frame(
        "frame_id of every published message, required of every plan and estimate",
        |c| &c.world_frame,
        |c, s| c.world_frame = s.to_owned(),
    ),
    Param {
        decl: ParamDecl {
            name: "robot_description",
            kind: ParamKind::String,
            unit: "",
            default: DefaultValue::String(""),
            range: Range::Any,
            length: Length::Any,
            description: "URDF of the robot (as robot_state_publisher takes it); when set, mass, \
                          vrp_height, foot_length, foot_width and the initial feet come from it \
                          unless given explicitly (needs robot_config_file); empty: not used",
            read_only: true,
            from_robot: false,
        },
        access: Access::String {
            get: |c| text(&c.robot_description.urdf),
            set: |c, s| c.robot_description.urdf = given(s),
        },
    },
    Param {
        decl: ParamDecl {
            name: "robot_description_file",
            kind: ParamKind::String,
            unit: "",
            default: DefaultValue::String(""),
            range: Range::Any,
            length: Length::Any,
            description: "path of a URDF file, read when robot_description is empty",
            read_only: true,
            from_robot: false,
        },
        access: Access::String {
            get: |c| text(&c.robot_description.urdf_file),
            set: |c, s| c.robot_description.urdf_file = given(s),
        },
    },
    Param {
        decl: ParamDecl {
            name: "robot_description_timeout",
            kind: ParamKind::Double,
            unit: "s",
            default: DefaultValue::Double(0.0),
            range: Range::Double {
                min: 0.0,
                max: 600.0,
            },
            length: Length::Any,
            description: "with neither robot_description nor robot_description_file: wait this \
                          long at start for /robot_description (std_msgs/String, transient local, \
                          as robot_state_publisher publishes it); 0: do not wait",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.robot_description.timeout,
            set: |c, x| c.robot_description.timeout = x,
        },
    },
    Param {
        decl: ParamDecl {
            name: "robot_config_file",
            kind: ParamKind::String,
            unit: "",
            default: DefaultValue::String(""),
            range: Range::Any,
            length: Length::Any,
            description: "robot configuration (YAML) for the URDF: foot link names, nominal joint \
                          positions, optional sole rectangle (e.g. config/robot/biped.yaml)",
            read_only: true,
            from_robot: false,
        },
        access: Access::String {
            get: |c| text(&c.robot_description.config_file),
            set: |c, s| c.robot_description.config_file = given(s),
        },
    },
    MASS,
    Param {
        decl: ParamDecl {
            name: "vrp_height",
            kind: ParamKind::Double,
            unit: "m",
            default: DefaultValue::Double(0.8),
            range: Range::Double {
                min: 0.01,
                max: 10.0,
            },
            length: Length::Any,
            description: "VRP height Δz_vrp above the eCMP; plans must use the same value",
            read_only: true,
            from_robot: true,
        },
        access: Access::Double {
            get: |c| c.controller.vrp_height,
            set: |c, x| c.controller.vrp_height = x,
        },
    },
    K_XI,
    Param {
        decl: ParamDecl {
            name: "initial_left_foot",
            kind: ParamKind::DoubleArray,
            unit: "m, rad",
            default: DefaultValue::DoubleArray(&[0.0, 0.1, 0.0, 0.0]),
            range: Range::Double {
                min: -1000.0,
                max: 1000.0,
            },
            length: Length::Exactly(4),
            description: "left sole centre [x, y, z] and yaw before any plan (world frame)",
            read_only: true,
            from_robot: true,
        },
        access: Access::DoubleArray {
            get: |c| pose_values(&c.controller.initial_left_foot),
            set: |c, v| set_pose(&mut c.controller.initial_left_foot, v),
        },
    },
    Param {
        decl: ParamDecl {
            name: "initial_right_foot",
            kind: ParamKind::DoubleArray,
            unit: "m, rad",
            default: DefaultValue::DoubleArray(&[0.0, -0.1, 0.0, 0.0]),
            range: Range::Double {
                min: -1000.0,
                max: 1000.0,
            },
            length: Length::Exactly(4),
            description: "right sole centre [x, y, z] and yaw before any plan (world frame)",
            read_only: true,
            from_robot: true,
        },
        access: Access::DoubleArray {
            get: |c| pose_values(&c.controller.initial_right_foot),
            set: |c, v| set_pose(&mut c.controller.initial_right_foot, v),
        },
    },
    Param {
        decl: ParamDecl {
            name: "foot_length",
            kind: ParamKind::Double,
            unit: "m",
            default: DefaultValue::Double(0.22),
            range: Range::Double {
                min: 0.01,
                max: 2.0,
            },
            length: Length::Any,
            description: "sole rectangle length (heel to toe)",
            read_only: true,
            from_robot: true,
        },
        access: Access::Double {
            get: |c| c.controller.foot.length,
            set: |c, x| c.controller.foot.length = x,
        },
    },
    Param {
        decl: ParamDecl {
            name: "foot_width",
            kind: ParamKind::Double,
            unit: "m",
            default: DefaultValue::Double(0.12),
            range: Range::Double {
                min: 0.01,
                max: 2.0,
            },
            length: Length::Any,
            description: "sole rectangle width",
            read_only: true,
            from_robot: true,
        },
        access: Access::Double {
            get: |c| c.controller.foot.width,
            set: |c, x| c.controller.foot.width = x,
        },
    },
    Param {
        decl: ParamDecl {
            name: "friction",
            kind: ParamKind::Double,
            unit: "",
            default: DefaultValue::Double(0.7),
            range: Range::Double {
                min: 0.01,
                max: 10.0,
            },
            length: Length::Any,
            description: "friction coefficient μ (inscribed pyramid μ/√2)",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.controller.distribution.friction,
            set: |c, x| c.controller.distribution.friction = x,
        },
    },
    Param {
        decl: ParamDecl {
            name: "min_normal_force",
            kind: ParamKind::Double,
            unit: "N",
            default: DefaultValue::Double(10.0),
            range: Range::Double {
                min: 0.0,
                max: 100000.0,
            },
            length: Length::Any,
            description: "least normal force of each loaded foot in double support",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.controller.distribution.min_normal_force,
            set: |c, x| c.controller.distribution.min_normal_force = x,
        },
    },
    param_decl::read_only_double(
        "swing_height",
        "m",
        0.05,
        (0.001, 0.5),
        "swing apex above the higher of its two footholds (a footstep's swing_height overrides it)",
        (|c| c.controller.swing.height, |c, x| c.controller.swing.height = x),
    ),
    param_decl::read_only_double(
        "swing_touchdown_velocity",
        "m/s",
        0.0,
        (-1.0, 0.0),
        "vertical sole velocity at touchdown (≤ 0: downwards)",
        (
            |c| c.controller.swing.touchdown_velocity,
            |c, x| c.controller.swing.touchdown_velocity = x,
        ),
    ),
    param_decl::read_only_double(
        "swing_lateral_clearance",
        "m",
        0.02,
        (0.0, 0.3),
        "least gap between the swing and the stance sole across the stance foot; closer plans are refused",
        (
            |c| c.controller.swing.lateral_clearance,
            |c, x| c.controller.swing.lateral_clearance = x,
        ),
    ),
    STANCE_POSITION_TOLERANCE,
    STANCE_YAW_TOLERANCE,
    MAX_ESTIMATE_AGE,
    Param {
        decl: ParamDecl {
            name: "loop_priority",
            kind: ParamKind::Integer,
            unit: "",
            default: DefaultValue::Integer(0),
            range: Range::Integer { min: 0, max: 99 },
            length: Length::Any,
            description: "0: normal scheduler; 1-99: SCHED_FIFO priority of the loop thread",
            read_only: true,
            from_robot: false,
        },
        access: Access::Integer {
            get: |c| i64::from(c.loop_priority),
            set: |c, i| c.loop_priority = u8::try_from(i).unwrap_or(0),
        },
    },
    Param {
        decl: ParamDecl {
            name: "lock_memory",
            kind: ParamKind::Bool,
            unit: "",
            default: DefaultValue::Bool(false),
            range: Range::Any,
            length: Length::Any,
            description: "lock the process's memory at start (mlockall: no page faults in the loop)",
            read_only: true,
            from_robot: false,
        },
        access: Access::Bool {
            get: |c| c.lock_memory,
            set: |c, b| c.lock_memory = b,
        },
    },
    Param {
        decl: ParamDecl {
            name: "estimate_lead",
            kind: ParamKind::Double,
            unit: "s",
            default: DefaultValue::Double(DEFAULT_ESTIMATE_LEAD_S),
            range: Range::Double { min: 0.0, max: 1.0 },
            length: Length::Any,
            description: "each tick starts this long after the newest CoM estimate arrived (the loop \
                          locks its phase onto the estimates; less than one period); 0: free phase",
            read_only: true,
            from_robot: false,
        },
        access: Access::Double {
            get: |c| c.estimate_lead,
            set: |c, x| c.estimate_lead = x,
        },
    },
    USE_SIM_TIME,
];

/// Every parameter name the node declares, in table order.
pub fn parameter_names() -> Vec<&'static str> {
    param_decl::names(NODE_PARAMETERS)
}

/// The text of an optional string parameter (`""` for `None`).
fn text(value: &Option<String>) -> &str {
    value.as_deref().unwrap_or("")
}

/// An optional string parameter: `None` for the empty string.
fn given(text: &str) -> Option<String> {
    (!text.is_empty()).then(|| text.to_owned())
}

/// A robot description that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum RobotDescriptionError {
    /// A file could not be read.
    #[error("{param} {path}: {message}")]
    File {
        /// `robot_description_file` or `robot_config_file`.
        param: &'static str,
        /// The path.
        path: String,
        /// Why.
        message: String,
    },
    /// The robot configuration is not valid YAML of a `RobotConfig`.
    #[error("robot_config_file {path}: {message}")]
    Config {
        /// The path.
        path: String,
        /// Why.
        message: String,
    },
    /// A URDF without a robot configuration.
    #[error(
        "a robot description needs robot_config_file (foot link names, nominal joint positions; \
         e.g. config/robot/biped.yaml)"
    )]
    NoConfig,
    /// The URDF was refused.
    #[error("robot description from {origin} refused: {error}")]
    Urdf {
        /// Where it came from (`robot_description`, a file, `/robot_description`).
        origin: String,
        /// Why.
        error: RobotError,
    },
    /// Nothing arrived on `/robot_description` in time.
    #[error("no robot description arrived on {topic} within {timeout} s")]
    Timeout {
        /// The topic.
        topic: String,
        /// The timeout \[s\].
        timeout: f64,
    },
}

/// Sets `pose` from `[x, y, z, yaw]` (\[m\], \[rad\]); another length changes nothing (the
/// declaration's length check refuses it first).
fn set_pose(pose: &mut FootPose, v: &[f64]) {
    if let [x, y, z, yaw] = *v {
        *pose = FootPose {
            position: Vec3::new(x, y, z),
            yaw,
        };
    }
}

fn pose_values(p: &FootPose) -> Vec<f64> {
    vec![p.position.x, p.position.y, p.position.z, p.yaw]
}

/// Where the robot's description comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RobotSource {
    /// None: the parameters (or their defaults) describe the robot.
    None,
    /// The URDF text (from `robot_description` or `robot_description_file`) was used.
    Loaded {
        /// `robot_description` or the file's path.
        origin: String,
    },
    /// Wait this long \[ms\] at start for the URDF on `/robot_description`.
    Topic {
        /// Timeout \[ms\].
        timeout_ms: u64,
    },
}

impl NodeConfig {
    /// The configuration from ROS parameters, checked against [`NODE_PARAMETERS`] (unknown
    /// names, wrong types and out-of-range values are errors; missing ones take their
    /// defaults; see docs/interfaces.md or `--help` for the table). With a robot description
    /// (`robot_description` or `robot_description_file`, plus `robot_config_file`) the
    /// mass, Δz_vrp, sole size and initial feet come from the URDF
    /// ([`ControllerConfig::for_robot`]) unless given explicitly. The controller's own checks
    /// run here too, so a configuration that passes starts.
    pub fn from_parameters(params: &Parameters) -> Result<NodeConfig, NodeError> {
        if params.get(USE_SIM_TIME.name) == Some(&ParamValue::Bool(true)) {
            return Err(NodeError::SimTime);
        }
        let checked = param_decl::check_all(NODE_PARAMETERS, params)?;
        let mut config = NodeConfig::default();
        checked.apply(NODE_PARAMETERS, &mut config)?;
        config.explicit = checked.given_names().collect();
        let files = &config.robot_description;
        let (model, robot) = if let Some(urdf) = &files.urdf {
            let model = load_model(files, urdf, "robot_description")?;
            let origin = "robot_description".to_owned();
            (Some(model), RobotSource::Loaded { origin })
        } else if let Some(file) = &files.urdf_file {
            let text = std::fs::read_to_string(file).map_err(|e| RobotDescriptionError::File {
                param: "robot_description_file",
                path: file.clone(),
                message: e.to_string(),
            })?;
            let model = load_model(files, &text, file)?;
            (
                Some(model),
                RobotSource::Loaded {
                    origin: file.clone(),
                },
            )
        } else if files.timeout > 0.0 {
            // Checked now so that a missing configuration is a usage error, before DDS.
            robot_config(files)?;
            let timeout_ms = (files.timeout * 1000.0).round() as u64;
            (None, RobotSource::Topic { timeout_ms })
        } else {
            (None, RobotSource::None)
        };
        config.robot = robot;
        PhaseLock::new(1.0 / config.rate, config.estimate_lead)?;
        if let Some(model) = &model {
            config.controller = config.controller_for(model);
        }
        Controller::new(config.controller.clone())?;
        Ok(config)
    }

    /// Every how many setpoints the per-value topics are published (the setpoints numbered
    /// 0, n, 2n, … since the first): `round(rate / auxiliary_rate)`, at least 1 (every tick);
    /// `None` when `auxiliary_rate` is 0 (not published).
    pub fn auxiliary_period(&self) -> Option<u64> {
        if self.auxiliary_rate <= 0.0 {
            return None;
        }
        let period = (self.rate / self.auxiliary_rate).round();
        Some(if period.is_finite() && period >= 1.0 {
            period as u64
        } else {
            1
        })
    }

    /// This configuration with the robot described by `urdf` (from `origin`, e.g. the
    /// `/robot_description` topic), the explicit parameters still winning. A malformed URDF
    /// is refused with its reason.
    pub fn with_robot_description(
        &self,
        urdf: &str,
        origin: &str,
    ) -> Result<NodeConfig, NodeError> {
        let model = load_model(&self.robot_description, urdf, origin)?;
        let mut config = self.clone();
        config.controller = self.controller_for(&model);
        Controller::new(config.controller.clone())?;
        config.robot = RobotSource::Loaded {
            origin: origin.to_owned(),
        };
        Ok(config)
    }

    /// The controller configuration for `model` ([`ControllerConfig::for_robot`]) with this
    /// configuration's parameters: every row that is not [`ParamDecl::from_robot`], and
    /// those that are where given explicitly.
    fn controller_for(&self, model: &RobotModel) -> ControllerConfig {
        let mut robot = self.clone();
        robot.controller = ControllerConfig::for_robot(model);
        for row in NODE_PARAMETERS {
            if !row.from_robot || self.explicit.contains(row.name) {
                row.access.copy(self, &mut robot);
            }
        }
        robot.controller
    }

    /// The value of every declared parameter as the node runs with it: the given ones, the
    /// defaults, and what the robot description set.
    pub fn parameter_values(&self) -> Vec<(&'static str, ParamValue)> {
        param_decl::values_of(NODE_PARAMETERS, self)
    }

    /// The configuration of a node started with `args`: its name and namespace, its
    /// parameters (files and `-p`, for its fully qualified name) and its topic remappings.
    pub fn from_ros_args(args: &RosArgs) -> Result<NodeConfig, NodeError> {
        let name = args.node_name_or(DEFAULT_NODE_NAME).to_owned();
        let params = args.load_parameters(&args.fully_qualified_name(DEFAULT_NODE_NAME))?;
        let mut config = NodeConfig::from_parameters(&params)?;
        config.topics = NodeTopics::remapped(args, &name);
        config.namespace = args.namespace().to_owned();
        config.node_name = name;
        Ok(config)
    }
}

/// The robot configuration named by `robot_config_file`.
fn robot_config(files: &RobotDescriptionParams) -> Result<RobotConfig, RobotDescriptionError> {
    let Some(path) = &files.config_file else {
        return Err(RobotDescriptionError::NoConfig);
    };
    let text = std::fs::read_to_string(path).map_err(|e| RobotDescriptionError::File {
        param: "robot_config_file",
        path: path.clone(),
        message: e.to_string(),
    })?;
    crate::core::yaml::from_str::<RobotConfig>(&text).map_err(|e| RobotDescriptionError::Config {
        path: path.clone(),
        message: e.to_string(),
    })
}

fn load_model(
    files: &RobotDescriptionParams,
    urdf: &str,
    origin: &str,
) -> Result<RobotModel, NodeError> {
    let config = robot_config(files)?;
    RobotModel::from_urdf_str(urdf, &config).map_err(|error| {
        RobotDescriptionError::Urdf {
            origin: origin.to_owned(),
            error,
        }
        .into()
    })
}

#[cfg(test)]
mod tests;
