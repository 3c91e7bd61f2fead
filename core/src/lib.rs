//! The pure core of `dcm_walking`: mathematics and data, no I/O.
//!
//! Every public item names its physical quantity, unit and frame. The world frame has z up;
//! units are SI.
//!
//! Equation numbers in the docs, such as (2.14b) or (P1), and section numbers such as §3.3 refer
//! to the project's theory document, `docs/theory.md`; its §5.1 lists where the code departs
//! from the seed paper (D1–D20).

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// No panics on input: a bad plan, message or URDF is an error value (tests may unwrap).
#![warn(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod analysis;
pub mod check;
pub mod contact;
pub mod controller;
pub mod guard;
pub mod health;
pub mod plan;
pub mod planner;
pub mod plant;
pub mod robot;
pub mod swing;
pub mod tracking;
pub mod types;
pub mod yaml;

pub use types::*;
