//! The pinhole convention shared by the renderer and ground truth.
//!
//! Camera frame: x right, y down (image rows), z forward along the optical axis. A camera-frame point
//! (X, Y, Z), Z > 0, lands at continuous pixel coordinates u = fx·X/Z + cx, v = fy·Y/Z + cy; pixel
//! (col, row) covers u ∈ [col, col+1), v ∈ [row, row+1) and is sampled at its centre.

use nalgebra::{Matrix4, Vector4};
use tuck_api::Camera;

/// The camera's pose and intrinsics prepared once for many projections.
#[derive(Clone, Debug)]
pub(crate) struct Projector {
    /// Top three rows of camera_from_world (the pose is affine).
    camera_from_world: [[f64; 4]; 3],
    /// The camera centre in world coordinates.
    pub(crate) eye: [f64; 3],
    pub(crate) fx: f64,
    pub(crate) fy: f64,
    pub(crate) cx: f64,
    pub(crate) cy: f64,
}

impl Projector {
    /// `None` when the pose is not finite or not invertible: such a camera sees nothing.
    pub(crate) fn new(camera: &Camera) -> Option<Projector> {
        let world_from_camera = Matrix4::from_fn(|r, c| camera.world_from_camera[r][c]);
        if !world_from_camera.iter().all(|x| x.is_finite()) {
            return None;
        }
        let inverse = world_from_camera.try_inverse()?;
        let mut camera_from_world = [[0.0; 4]; 3];
        for (r, row) in camera_from_world.iter_mut().enumerate() {
            for (c, value) in row.iter_mut().enumerate() {
                *value = inverse[(r, c)];
            }
        }
        let intrinsics = [camera.fx, camera.fy, camera.cx, camera.cy];
        if !intrinsics.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(Projector {
            camera_from_world,
            eye: [
                world_from_camera[(0, 3)],
                world_from_camera[(1, 3)],
                world_from_camera[(2, 3)],
            ],
            fx: camera.fx,
            fy: camera.fy,
            cx: camera.cx,
            cy: camera.cy,
        })
    }

    /// World point to camera frame.
    #[inline(always)]
    pub(crate) fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.camera_from_world;
        let row = |r: usize| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3];
        [row(0), row(1), row(2)]
    }

    /// Camera-frame point to (u, v, Z); `None` at or behind `near` (or for non-finite input).
    #[inline(always)]
    pub(crate) fn to_pixel(&self, c: [f64; 3], near: f64) -> Option<[f64; 3]> {
        if !c.iter().all(|x| x.is_finite()) || c[2] <= near {
            return None;
        }
        let inv_z = 1.0 / c[2];
        Some([
            self.fx * c[0] * inv_z + self.cx,
            self.fy * c[1] * inv_z + self.cy,
            c[2],
        ])
    }
}

/// Projects a world point to (u, v, depth) in continuous pixel coordinates, depth being camera-frame Z.
/// `None` for points at or behind the camera plane (Z ≤ 0), or when the pose is not invertible.
pub fn project(camera: &Camera, world: [f32; 3]) -> Option<[f32; 3]> {
    let projector = Projector::new(camera)?;
    let c = projector.to_camera(world.map(f64::from));
    let [u, v, z] = projector.to_pixel(c, 0.0)?;
    Some([u as f32, v as f32, z as f32])
}

/// The world point at continuous pixel (u, v) and camera-frame depth `depth`: the inverse of [`project`].
pub fn unproject(camera: &Camera, u: f32, v: f32, depth: f32) -> [f32; 3] {
    let z = f64::from(depth);
    let x = (f64::from(u) - camera.cx) / camera.fx * z;
    let y = (f64::from(v) - camera.cy) / camera.fy * z;
    let world_from_camera = Matrix4::from_fn(|r, c| camera.world_from_camera[r][c]);
    let w = world_from_camera * Vector4::new(x, y, z, 1.0);
    [w.x as f32, w.y as f32, w.z as f32]
}

/// A camera at `position` looking straight down (−z), image x along world +x and image rows going toward
/// world −y, so world +y is at the top of the image: world_from_camera rotation diag(1, −1, −1).
/// The principal point is the image centre; fx = fy = `focal_px`.
pub fn overhead_camera(width: u32, height: u32, focal_px: f64, position: [f64; 3]) -> Camera {
    Camera {
        width,
        height,
        fx: focal_px,
        fy: focal_px,
        cx: f64::from(width) / 2.0,
        cy: f64::from(height) / 2.0,
        world_from_camera: [
            [1.0, 0.0, 0.0, position[0]],
            [0.0, -1.0, 0.0, position[1]],
            [0.0, 0.0, -1.0, position[2]],
            [0.0, 0.0, 0.0, 1.0],
        ],
    }
}

/// The overhead colour camera's intrinsics and mounting, and how much its pose varies by seed (a camera is
/// never mounted exactly where the drawing says).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSettings {
    pub width: u32,
    pub height: u32,
    /// Full fields of view along the image's width and height, degrees.
    pub hfov_deg: f64,
    pub vfov_deg: f64,
    /// Lens centre, world metres (z above the mattress); the camera looks straight down, image up = +y.
    pub position: [f64; 3],
    /// Per seed, the position moves by up to ± this in x, y and z, metres.
    pub jitter_m: f64,
    /// Per seed, the camera turns by up to ± this about each axis, degrees.
    pub jitter_deg: f64,
}

impl Default for CameraSettings {
    /// An Intel RealSense D435's colour camera (69° × 42° at 1920 × 1080) at 640 × 360, mounted with its
    /// long side along the crib (so the image is 360 wide, 640 tall) 1.3 m above the mattress, over the
    /// middle of where the quilt can lie: at 1 m its 42° would not take in the whole quilt (0.7 m, turned
    /// and kicked toward the feet) across the crib.
    fn default() -> Self {
        CameraSettings {
            width: 360,
            height: 640,
            hfov_deg: 42.0,
            vfov_deg: 69.0,
            position: [0.03, -0.15, 1.3],
            jitter_m: 0.02,
            jitter_deg: 1.5,
        }
    }
}

impl CameraSettings {
    /// The camera as mounted, without jitter.
    pub fn nominal(&self) -> Camera {
        self.posed(self.position, [0.0; 3])
    }

    /// The camera for `seed`: the mounting moved and turned by the seed's jitter.
    pub fn for_seed(&self, seed: u64) -> Camera {
        let mut h = super::noise::mix64(seed ^ 0xCA3E_7A01);
        let mut draw = || {
            h = super::noise::mix64(h);
            f64::from(super::noise::unit(h)) * 2.0 - 1.0
        };
        let position = [0, 1, 2].map(|k| self.position[k] + self.jitter_m * draw());
        let angles = [0, 1, 2].map(|_| (self.jitter_deg * draw()).to_radians());
        self.posed(position, angles)
    }

    /// Looking down, turned by small (roll about x, pitch about y, yaw about z) in radians.
    fn posed(&self, position: [f64; 3], [rx, ry, rz]: [f64; 3]) -> Camera {
        let half = |fov: f64| (fov.to_radians() / 2.0).tan();
        let fx = f64::from(self.width) / 2.0 / half(self.hfov_deg);
        let fy = f64::from(self.height) / 2.0 / half(self.vfov_deg);
        let down = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        let turn = nalgebra::Rotation3::from_euler_angles(rx, ry, rz);
        let r = turn.matrix() * down;
        let mut camera = overhead_camera(self.width, self.height, fx, position);
        camera.fy = fy;
        for (row, values) in camera.world_from_camera.iter_mut().take(3).enumerate() {
            for (col, value) in values.iter_mut().take(3).enumerate() {
                *value = r[(row, col)];
            }
        }
        camera
    }
}
