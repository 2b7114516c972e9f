//! tuck-resolve: the nodes that touch the world through the backend — `Observe` and `Execute` — and the
//! interference-resolution primitives built on them. The geometry and the safety envelope they use are
//! tuck-scene's, re-exported as [`geometry`], [`safety`] and [`sweep`].

mod bookkeeping;
mod execute;
mod face_covered;
mod face_skin;
mod observe;
mod plan_resolution;
pub mod primitives;
mod spread_band;
#[cfg(test)]
mod test_scene;
mod tuck_up;
mod uncover_face;

pub use tuck_scene::{geometry, safety, sweep};

pub use execute::Execute;
pub use face_covered::FaceCovered;
pub use observe::Observe;
pub use plan_resolution::PlanResolution;
pub use spread_band::SpreadToBand;
pub use tuck_up::TuckUp;
pub use uncover_face::UncoverFace;

use tuck_api::{RegisterError, Registrar};

pub fn register(r: &mut Registrar) -> Result<(), RegisterError> {
    r.node::<Observe>()?;
    r.node::<Execute>()?;
    r.node::<PlanResolution>()?;
    r.node::<FaceCovered>()?;
    r.node::<UncoverFace>()?;
    r.node::<TuckUp>()?;
    r.node::<SpreadToBand>()?;
    Ok(())
}
