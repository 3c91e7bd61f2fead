//! # dcm_walking_tools
//!
//! The programs around the `dcm_walking` node, and what they share. The node itself (the ROS 2
//! adapter and `dcm_walking_node`) is the crate `dcm_walking`; the pure core is
//! `dcm_walking_core`. Both are re-exported here as [`ros`] and [`core`].
//!
//! * [`mock`] — the mock CoM estimator node (executable `mock_estimator`): the point-mass plant
//!   under the commanded contact force, over DDS.
//! * [`publish`] — sending a plan to a running node and reading its answer (`publish-plan`).
//! * [`demo`] — node, mock estimator, plan publisher and recorder walking a plan on loopback
//!   (`demo`).
//! * [`simulate`] — the controller in closed loop with the point-mass plant, offline, with the
//!   disturbances of the robustness analysis (§2.4, §4) (`simulate`).
//! * [`bench`](mod@bench) — the tick, planning, distribution and node-over-DDS figures against
//!   their budgets (`bench`).
//! * [`plot`] — PNG plots of planned and executed walks; [`picture`] — a PNG of a marker array.
//! * [`fsutil`] — writing output files atomically (temporary file and rename).
//!
//! The executables are `dcm_walking` (`src/main.rs`) and `mock_estimator`
//! (`src/bin/mock_estimator.rs`). Equation numbers such as "(2.12a)" refer to
//! `docs/theory.md`.

pub use dcm_walking::core;
pub use dcm_walking::ros;

pub mod bench;
pub mod demo;
pub mod fsutil;
pub mod mock;
pub mod picture;
pub mod plot;
pub mod publish;
pub mod simulate;
