//! tuck-scene: the scene maths the resolution and the spreading plugins share, so neither depends on the
//! other — the camera–bed–grid geometry and the safety envelope every manipulation passes.
//!
//! - [`geometry`]: pixels and depth to the world, the world to the 64×64 grid, level grids from depth.
//! - [`safety`]: the envelope (bed, lift, face keep-outs) and the drag rule over a plan's pulls.
//! - [`sweep`]: where a dragged quilt can end up (the drag rule's geometry, in any unit).

pub mod geometry;
pub mod safety;
pub mod sweep;
