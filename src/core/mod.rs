//! The pure core: mathematics and data, no I/O.
//!
//! Every public item names its physical quantity, unit and frame. The world frame has z up;
//! units are SI.

pub mod analysis;
pub mod contact;
pub mod controller;
pub mod plan;
pub mod planner;
pub mod plant;
pub mod robot;
pub mod tracking;
pub mod types;

pub use types::*;
