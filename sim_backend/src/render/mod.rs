//! A deterministic software rasterizer for the simulated RGB-D camera above the crib: procedurally
//! textured, Lambert-shaded RGB with a little sensor noise and vignetting, perspective-exact depth and an
//! instance buffer.

mod camera;
mod face;
mod material;
mod mesh;
mod noise;
mod png_out;
mod raster;
#[cfg(test)]
mod tests;

pub use camera::{overhead_camera, project, unproject, CameraSettings};
pub(crate) use material::hsv;
pub use material::Material;
pub use mesh::{grid_mesh, quad_mesh, tessellate, Mesh};
pub use png_out::{write_depth_png, write_grid_png, write_instance_png, write_rgb_png};
pub use raster::{render, Frame, RenderOptions};
