//! An example tuck plugin, written as a third party would: it depends on `tuck-api` (and, for its planner,
//! the shared planning rules in `tuck-planning`), registers its nodes, planner and pose model in one
//! function, and exports it with `declare_plugin!`.
//!
//! Build: `cargo build -p tuck-example` → `target/debug/libtuck_example.so`;
//! use: `tuck nodes --plugin target/debug/libtuck_example.so`.

mod countdown;
mod faulty;
mod lattice;
mod skin;

pub use countdown::ExampleCountdown;
pub use faulty::ExampleFaulty;

use tuck_api::{RegisterError, Registrar};

pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<ExampleCountdown>()?;
    r.node::<ExampleFaulty>()?;
    r.planner(
        "example.lattice",
        "a third party's planner: grasp × release on an 8-cell lattice, one step",
        || Ok(lattice::Lattice),
    )?;
    // DetectPose(model: "example.skin") picks it; the factory gets DetectPose's parameters, and reads its
    // own settings from `model_options`.
    r.pose_model(
        "example.skin",
        "a third party's pose model: the nose at the centroid of the skin-coloured pixels, nothing else (model_options: min_pixels)",
        skin::Skin::from_params,
    )?;
    Ok(())
}

tuck_api::declare_plugin!(register);
