//! # dcm_walking
//!
//! A ROS 2 walking controller for humanoids based on the Divergent Component of Motion (DCM).
//!
//! * [`core`] — the pure core: footstep plans, the DCM planner (single support, continuous
//!   double support, heel-to-toe, 3-D), the analytic CoM, the DCM tracking law, its robustness
//!   analysis, contacts (support polygon, ZMP, contact wrench cone, force distribution) and the
//!   robot model from URDF. No DDS, threads, clocks or files.
//! * [`ros`] — the thin ROS 2 adapter over `ros2-client`: messages, QoS, the fixed-rate loop,
//!   the node and the mock estimator.
//!
//! Equation numbers such as "(2.12a)" refer to `shared/spec/equations.md`, which keeps the
//! numbering of the seed document.

pub mod core;
pub mod plot;
pub mod ros;
