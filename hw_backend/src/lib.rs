//! tuck-hw: the robot over zenoh.
//!
//! - [`protocol`]: the wire protocol (`PROTOCOL.md` describes it for driver authors);
//! - [`ZenohBackend`]: tuck's `Backend` over a robot's camera and arm nodes;
//! - [`twin`]: the simulator served over the same protocol (the `tuck-twin` binary), for end-to-end tests.

pub mod backend;
pub mod link;
pub mod protocol;
pub mod twin;
mod twin_query;

pub use backend::{register, ZenohBackend, ZenohSettings, SETTINGS};
