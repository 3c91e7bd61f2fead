//! The pure core of `dcm_walking`: mathematics and data, no I/O.
//!
//! Every public item names its physical quantity, unit and frame. The world frame has z up;
//! units are SI.

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// No panics on input: a bad plan, message or URDF is an error value (tests may unwrap).
#![warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod analysis;
pub mod contact;
pub mod controller;
pub mod plan;
pub mod planner;
pub mod plant;
pub mod robot;
pub mod tracking;
pub mod types;
pub mod yaml;

pub use types::*;
