//! tuck-resolve: the nodes that touch the world through the backend — `Observe` and `Execute` — and the
//! interference-resolution primitives built on them; [`geometry`] maps pixels, world and grid.

mod execute;
pub mod geometry;
mod observe;
pub mod safety;

pub use execute::Execute;
pub use observe::Observe;

use tuck_api::{RegisterError, Registrar};

pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<Observe>()?;
    r.node::<Execute>()?;
    Ok(())
}
