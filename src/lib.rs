//! # dcm_walking
//!
//! A ROS 2 walking controller for humanoids based on the Divergent Component of Motion (DCM).
//!
//! * [`core`] — the pure core, the crate `dcm_walking_core` (re-exported here): footstep
//!   plans, the DCM planner (single support, continuous double support, heel-to-toe, 3-D), the
//!   analytic CoM, the DCM tracking law, its robustness analysis, contacts (support polygon,
//!   ZMP, contact wrench cone, force distribution) and the robot model from URDF. No DDS,
//!   threads, clocks or files: its own manifest and lints make that a build error.
//! * [`ros`] — the thin ROS 2 adapter over `ros2-client`: messages, DDS context, QoS,
//!   `--ros-args` and parameters, the fixed-rate loop, and the node itself
//!   ([`ros::node`], run by the executable `dcm_walking_node`).
//!
//! This crate is the node and only the node. The programs around it — the `dcm_walking`
//! command-line tool (plan, analyze, simulate, demo, publish-plan, bench) and the mock CoM
//! estimator — are the crate `dcm_walking_tools` (`tools/`), which builds on this one.
//!
//! Equation numbers such as "(2.12a)" refer to `docs/theory.md`, which keeps the numbering of
//! the seed document.

pub use dcm_walking_core as core;
pub mod ros;
