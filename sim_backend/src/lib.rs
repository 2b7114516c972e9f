//! tuck-sim: a quilt over a sleeping infant. XPBD cloth, a static capsule/ellipsoid body, an RGB-D camera,
//! ground truth, the paper's score, scenarios and datasets, and the `sim` backend.

pub mod arm;
pub mod augment;
pub mod backend;
pub mod body;
pub mod cloth;
pub mod datagen;
pub mod geometry;
pub mod manipulate;
pub mod math;
pub use tuck_npz as npz;
pub mod oracle;
pub mod pick_place;
pub mod render;
pub mod safe_cover;
pub mod scenario;
pub mod truth;
pub mod world;

pub use backend::{register, SimBackend};
