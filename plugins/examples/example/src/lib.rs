//! An example tuck plugin, written as a third party would: it depends on `tuck-api` (and, for its planner,
//! the shared planning rules in `tuck-planning`), registers its nodes and planner in one function, and
//! exports it with `declare_plugin!`.
//!
//! Build: `cargo build -p tuck-example` → `target/debug/libtuck_example.so`;
//! use: `tuck nodes --plugin target/debug/libtuck_example.so`.

mod countdown;
mod faulty;
mod lattice;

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
    Ok(())
}

tuck_api::declare_plugin!(register);
