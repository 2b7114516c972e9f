//! An example tuck plugin, written as a third party would: it depends on `tuck-api` only, registers its
//! nodes in one function, and exports it with `declare_plugin!`.
//!
//! Build: `cargo build -p tuck-example` → `target/debug/libtuck_example.so`;
//! use: `tuck nodes --plugin target/debug/libtuck_example.so`.

mod countdown;
mod faulty;

pub use countdown::ExampleCountdown;
pub use faulty::ExampleFaulty;

use tuck_api::{RegisterError, Registrar};

pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<ExampleCountdown>()?;
    r.node::<ExampleFaulty>()?;
    Ok(())
}

tuck_api::declare_plugin!(register);
