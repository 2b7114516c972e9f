//! tuck-hw: the robot over zenoh.
//!
//! - [`protocol`]: the wire protocol (`PROTOCOL.md` describes it for driver authors);
//! - [`ZenohBackend`]: tuck's `Backend` over a robot's camera and arm nodes;
//!
//! The simulator served over the same protocol (`tuck-twin`, for end-to-end tests) is its own crate,
//! `hw_backend/twin`, so the robot client links no simulator.

pub mod backend;
pub mod link;
pub mod protocol;
mod twin_query;

pub use backend::{register, ZenohBackend, ZenohSettings, SETTINGS};
