//! # dcm_walking
//!
//! A ROS 2 walking controller for humanoids based on the Divergent Component of Motion (DCM).
//!
//! * [`core`] — the pure core, the crate `dcm_walking_core` (re-exported here): footstep
//!   plans, the DCM planner (single support, continuous double support, heel-to-toe, 3-D), the
//!   analytic CoM, the DCM tracking law, its robustness analysis, contacts (support polygon,
//!   ZMP, contact wrench cone, force distribution) and the robot model from URDF. No DDS,
//!   threads, clocks or files: its own manifest and lints make that a build error.
//! * [`ros`] — the thin ROS 2 adapter over `ros2-client`: messages, QoS, the fixed-rate loop,
//!   the node and the mock estimator.
//! * [`plot`] — PNG plots of planned and executed walks.
//! * [`bench`](mod@bench) — `dcm_walking bench`: the tick, planning, distribution and node-over-DDS
//!   figures against their budgets.
//! * [`fsutil`] — writing output files atomically (temporary file and rename).
//! * [`simulate`] — `dcm_walking simulate`: the controller in closed loop with the point-mass
//!   plant, offline, with the disturbances of the robustness analysis (§2.4, §4).
//!
//! Equation numbers such as "(2.12a)" refer to `docs/theory.md`, which keeps the numbering of
//! the seed document.

pub use dcm_walking_core as core;
pub mod bench;
pub mod fsutil;
pub mod plot;
pub mod ros;
pub mod simulate;
